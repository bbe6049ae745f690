// cover: the exact near distances of the metric stage. One invocation per evaluation of
// the chunk: the reached axis a and −a each visit the targets in the neighbourhood list
// of their own lookup pixel (the parent of their seed pixel at SEED_NSIDE; every target
// within NEAR_DEG = 10° of them is there) and, for those within 10°, fold ((65535 − q) << 16 | seed pixel) into the
// target's key with atomicMax, q = round((1 − cos) · KEY_SCALE): the nearest axis's
// distance code and where it is. CPU twin: sweep::cover::CoverTables::fold.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> evals: array<Eval>;
@group(0) @binding(2) var<storage, read> target_dirs: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> near_offsets: array<u32>;
@group(0) @binding(4) var<storage, read> near: array<u32>;
@group(0) @binding(5) var<storage, read_write> target_keys: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read> level_list: array<u32>;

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
    for (var s = 0u; s < 2u; s = s + 1u) {
        let a = select(eval.axis, -eval.axis, s == 1u);
        let seed = healpix_pixel(SEED_NSIDE, a);
        let p = seed >> 2u;
        for (var k = near_offsets[p]; k < near_offsets[p + 1u]; k = k + 1u) {
            let j = near[k];
            let c = dot(a, target_dirs[j].xyz);
            if (c < COS_10DEG) {
                continue;
            }
            let q = u32(round(clamp((1.0 - c) * KEY_SCALE, 0.0, 65534.0)));
            let key = ((65535u - q) << 16u) | seed;
            if (key > atomicLoad(&target_keys[base + j])) {
                atomicMax(&target_keys[base + j], key);
            }
        }
    }
}
