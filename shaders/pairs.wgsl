// pairs: for each reached axis of the chunk, the most nearly orthogonal reached axis of
// the same setup in the chunk; the setup's orthogonality max sin(angle) is folded with
// atomicMax on the f32 bits. CPU twin: sweep::coverage::pairs.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> evals: array<Eval>;
@group(0) @binding(2) var<storage, read_write> stats: array<atomic<u32>>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let local = gid.x;
    if (local >= params.eval_count) {
        return;
    }
    let a = evals[local];
    if (a.speed_rad_s <= 0.0) {
        return;
    }
    let n = params.setup_stride;
    let e = params.eval_start + local;
    let setup_local = e / n;
    let setup_begin = max(setup_local * n, params.eval_start);
    let setup_end = min((setup_local + 1u) * n, params.eval_start + params.eval_count);
    var smallest_cos = 1.0;
    for (var j = setup_begin; j < setup_end; j = j + 1u) {
        let b = evals[j - params.eval_start];
        if (b.speed_rad_s > 0.0) {
            smallest_cos = min(smallest_cos, abs(dot(a.axis, b.axis)));
        }
    }
    let sine = sqrt(max(1.0 - smallest_cos * smallest_cos, 0.0));
    atomicMax(&stats[setup_local * STATS_PER_SETUP + 3u], bitcast<u32>(sine));
}
