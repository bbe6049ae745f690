// cover_count: the first of the four kernels of the metric stage's exact near distances
// (cover_count, cover_scan, cover_fill, cover_gather; sweep::cover describes the stage).
// One invocation per evaluation of the part: a reached axis a goes into the bucket of
// its lookup pixel (the parent of its seed pixel at SEED_NSIDE) and −a into that of −a's,
// in its setup's row of bucket counts; the slots it took and both seed pixels are kept
// for cover_fill. Together the four kernels compute exactly the keys of the CPU twin
// sweep::cover::CoverTables::fold.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> cover: CoverParams;
@group(0) @binding(2) var<storage, read> evals: array<Eval>;
@group(0) @binding(3) var<storage, read> level_list: array<u32>;
// Per setup of the chunk (from cover.first_setup), BUCKET_ROW words.
@group(0) @binding(4) var<storage, read_write> buckets: array<atomic<u32>>;
// Per evaluation of the chunk: (slot of a, slot of −a, seed pixel of a, of −a).
@group(0) @binding(5) var<storage, read_write> slots: array<vec4<u32>>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let local = params.part_start + gid.x;
    if (gid.x >= params.part_count || local >= params.eval_count) {
        return;
    }
    let eval = evals[local];
    if (eval.speed_rad_s <= 0.0) {
        return;
    }
    var setup_local = (params.eval_start + local) / params.setup_stride;
    if (params.list_mode != 0u) {
        setup_local = level_list[2u * (params.eval_start + local)];
    }
    let row = (setup_local - cover.first_setup) * BUCKET_ROW;
    let seed = healpix_pixel(SEED_NSIDE, eval.axis);
    let seed_opposite = healpix_pixel(SEED_NSIDE, -eval.axis);
    let slot = atomicAdd(&buckets[row + (seed >> 2u)], 1u);
    let slot_opposite = atomicAdd(&buckets[row + (seed_opposite >> 2u)], 1u);
    slots[local] = vec4<u32>(slot, slot_opposite, seed, seed_opposite);
}
