// targets: for each (setup of the chunk, target direction), the largest |cos| between
// the target and the setup's reached axes in this chunk (±axis), folded across chunks
// with atomicMax on the non-negative f32 bits. x: target, y: setup within the chunk.
// CPU twin: sweep::coverage::targets.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> evals: array<Eval>;
@group(0) @binding(2) var<storage, read> target_dirs: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> target_best: array<atomic<u32>>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let t = gid.x;
    if (t >= params.target_count) {
        return;
    }
    let n = params.setup_stride;
    let first_setup = params.eval_start / n;
    let setup_local = first_setup + gid.y;
    // This setup's evaluations within the chunk, as chunk-local indices.
    let setup_begin = max(setup_local * n, params.eval_start);
    let setup_end = min((setup_local + 1u) * n, params.eval_start + params.eval_count);
    if (setup_begin >= setup_end) {
        return;
    }
    let dir = target_dirs[t].xyz;
    var best = 0.0;
    for (var e = setup_begin; e < setup_end; e = e + 1u) {
        let eval = evals[e - params.eval_start];
        if (eval.speed_rad_s > 0.0) {
            best = max(best, abs(dot(eval.axis, dir)));
        }
    }
    atomicMax(&target_best[setup_local * params.target_count + t], bitcast<u32>(best));
}
