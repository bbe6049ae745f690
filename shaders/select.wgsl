// select: after solve has settled the chunk's maxima, each evaluation whose |ω| equals
// its pixel's maximum offers its code 1 + 2·sample + sign; the largest code wins
// (later chunks have larger samples, so a raised maximum also takes its winner). The
// same for the energy map: the evaluation with the least energy per radian wins.
// CPU twin: sweep::coverage::select.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> evals: array<Eval>;
@group(0) @binding(2) var<storage, read> map_bits: array<u32>;
@group(0) @binding(3) var<storage, read_write> map_winner: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read> level_list: array<u32>;
// The energy map (solve's energy_keys) and its winners, chosen the same way.
@group(0) @binding(5) var<storage, read> energy_keys: array<u32>;
@group(0) @binding(6) var<storage, read_write> energy_winner: array<atomic<u32>>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    // This dispatch covers the part [part_start, part_start + part_count) of the chunk.
    let local = params.part_start + gid.x;
    if (gid.x >= params.part_count || local >= params.eval_count) {
        return;
    }
    let eval = evals[local];
    if (eval.speed_rad_s <= 0.0) {
        return;
    }
    let e = params.eval_start + local;
    var setup_local = e / params.setup_stride;
    var sample = e % params.setup_stride;
    if (params.list_mode != 0u) {
        setup_local = level_list[2u * e];
        sample = level_list[2u * e + 1u];
    }
    let bits = bitcast<u32>(eval.speed_rad_s);
    let base = setup_local * params.pixel_count;
    let plus = base + healpix_pixel(params.nside, eval.axis);
    if (map_bits[plus] == bits) {
        atomicMax(&map_winner[plus], 1u + 2u * sample);
    }
    let minus = base + healpix_pixel(params.nside, -eval.axis);
    if (map_bits[minus] == bits) {
        atomicMax(&map_winner[minus], 2u + 2u * sample);
    }
    let key = energy_key(eval.energy_mj_per_rad);
    if (energy_keys[plus] == key) {
        atomicMax(&energy_winner[plus], 1u + 2u * sample);
    }
    if (energy_keys[minus] == key) {
        atomicMax(&energy_winner[minus], 2u + 2u * sample);
    }
}
