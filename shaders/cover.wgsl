// cover: the exact near distances of the metric stage. One invocation per evaluation of
// the chunk: the reached axis a visits the targets in the neighbourhood list of its
// lookup pixel (the parent of its seed pixel at SEED_NSIDE; every target within
// NEAR_DEG = 10° of a is there) and, for those within 10°, folds
// ((65535 − q) << 16 | seed pixel) into the target's key with atomicMax,
// q = round((1 − cos) · KEY_SCALE): the nearest axis's distance code and where it is.
// −a folds the same q, with its own seed pixel, into the antipodal target (the target
// grid is exactly antipodal). CPU twin: sweep::cover::CoverTables::fold.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> evals: array<Eval>;
@group(0) @binding(2) var<storage, read> near_offsets: array<u32>;
// Per entry: the target's direction (xyz) and bitcast(index | antipode index << 16).
@group(0) @binding(3) var<storage, read> near: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> target_keys: array<atomic<u32>>;
@group(0) @binding(5) var<storage, read> level_list: array<u32>;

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
    var setup_local = (params.eval_start + local) / params.setup_stride;
    if (params.list_mode != 0u) {
        setup_local = level_list[2u * (params.eval_start + local)];
    }
    let base = setup_local * params.target_count;
    let a = eval.axis;
    let seed = healpix_pixel(SEED_NSIDE, a);
    let seed_opposite = healpix_pixel(SEED_NSIDE, -a);
    let p = seed >> 2u;
    for (var k = near_offsets[p]; k < near_offsets[p + 1u]; k = k + 1u) {
        let entry = near[k];
        // The same cos for −a and the antipode (its direction is the negation).
        let c = dot(a, entry.xyz);
        if (c < COS_10DEG) {
            continue;
        }
        let q = u32(round(clamp((1.0 - c) * KEY_SCALE, 0.0, 65534.0)));
        let indices = bitcast<u32>(entry.w);
        let j = base + (indices & 0xffffu);
        let key = ((65535u - q) << 16u) | seed;
        if (key > atomicLoad(&target_keys[j])) {
            atomicMax(&target_keys[j], key);
        }
        let opposite = base + (indices >> 16u);
        let key_opposite = ((65535u - q) << 16u) | seed_opposite;
        if (key_opposite > atomicLoad(&target_keys[opposite])) {
            atomicMax(&target_keys[opposite], key_opposite);
        }
    }
}
