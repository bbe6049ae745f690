// select: once solve has settled the chunk's maxima, each evaluation whose |ω| equals
// its pixel's maximum offers its code 1 + 2·sample + sign; the largest code wins
// (later chunks have larger samples, so a raised maximum also takes its winner). The
// same for the energy map: the evaluation with the least energy per radian wins.
// CPU twin: sweep::coverage::select.
//
// In the same pass, the first of the metric stage's kernels for exact near distances
// (this, cover_scan, cover_fill, cover_gather; sweep::cover describes the stage): a
// reached axis a goes into the bucket of its lookup pixel (the parent of its seed pixel
// at SEED_NSIDE) and −a into that of −a's, in its setup's row of bucket counts; the
// slots it took and both seed pixels are kept for cover_fill. Together the four compute
// exactly the keys of the CPU twin sweep::cover::CoverTables::fold.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> map_winner: array<atomic<u32>>;
// The energy map's winners (solve's energy_keys), chosen the same way.
@group(0) @binding(2) var<storage, read_write> energy_winner: array<atomic<u32>>;
@group(0) @binding(3) var<uniform> cover: CoverParams;
// Per setup of the chunk (from cover.first_setup), BUCKET_ROW words.
@group(0) @binding(4) var<storage, read_write> buckets: array<atomic<u32>>;
// Per evaluation of the chunk: (slot of a, slot of −a, seed pixel of a, of −a).
@group(0) @binding(5) var<storage, read_write> slots: array<vec4<u32>>;
// Texels (see texel()), copied once the chunk is solved: its evaluations, the speed and
// energy maps, and the level's list.
@group(0) @binding(6) var evals: texture_2d<u32>;
@group(0) @binding(7) var map_bits: texture_2d<u32>;
@group(0) @binding(8) var energy_keys: texture_2d<u32>;
@group(0) @binding(9) var level_list: texture_2d<u32>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let local = gid.x;
    if (local >= params.eval_count) {
        return;
    }
    let eval = load_eval(evals, local);
    if (eval.speed_rad_s <= 0.0) {
        return;
    }
    let e = params.eval_start + local;
    var setup_local = udiv(e, params.setup_stride);
    var sample = e - setup_local * params.setup_stride;
    if (params.list_mode != 0u) {
        let entry = list_entry(level_list, e);
        setup_local = entry.x;
        sample = entry.y;
    }
    let row = (setup_local - cover.first_setup) * BUCKET_ROW;
    // The solve's pixels: the seed and map pixels are their ancestors.
    let fine = eval_pixel_nside(params.nside);
    let seed = ancestor(eval.pixel_plus, fine, SEED_NSIDE);
    let seed_opposite = ancestor(eval.pixel_minus, fine, SEED_NSIDE);
    let slot = atomicAdd(&buckets[row + (seed >> 2u)], 1u);
    let slot_opposite = atomicAdd(&buckets[row + (seed_opposite >> 2u)], 1u);
    slots[local] = vec4<u32>(slot, slot_opposite, seed, seed_opposite);

    let bits = bitcast<u32>(eval.speed_rad_s);
    let base = setup_local * params.pixel_count;
    let plus = base + ancestor(eval.pixel_plus, fine, params.nside);
    if (word_at(map_bits, plus) == bits) {
        atomicMax(&map_winner[plus], 1u + 2u * sample);
    }
    let minus = base + ancestor(eval.pixel_minus, fine, params.nside);
    if (word_at(map_bits, minus) == bits) {
        atomicMax(&map_winner[minus], 2u + 2u * sample);
    }
    let key = energy_key(eval.energy_mj_per_rad);
    if (word_at(energy_keys, plus) == key) {
        atomicMax(&energy_winner[plus], 1u + 2u * sample);
    }
    if (word_at(energy_keys, minus) == key) {
        atomicMax(&energy_winner[minus], 2u + 2u * sample);
    }
}
