// targets: for each (setup of the chunk, target direction), the largest |cos| between
// the target and the setup's reached axes in this chunk (±axis), folded across chunks
// with atomicMax on the non-negative f32 bits. Each invocation takes TARGETS_PER_INVOCATION
// consecutive targets, so every evaluation it loads serves several dot products.
// x: target block, y: setup within the chunk. CPU twin: sweep::coverage::targets.

const TARGETS_PER_INVOCATION: u32 = 8u;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> evals: array<Eval>;
@group(0) @binding(2) var<storage, read> target_dirs: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> target_best: array<atomic<u32>>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let first_target = gid.x * TARGETS_PER_INVOCATION;
    if (first_target >= params.target_count) {
        return;
    }
    let n = params.setup_stride;
    let setup_local = params.eval_start / n + gid.y;
    // This setup's evaluations within the chunk, as chunk-local indices.
    let setup_begin = max(setup_local * n, params.eval_start);
    let setup_end = min((setup_local + 1u) * n, params.eval_start + params.eval_count);
    if (setup_begin >= setup_end) {
        return;
    }
    // Targets past the end repeat the last one (their result is not stored).
    let last = params.target_count - 1u;
    let d0 = target_dirs[min(first_target, last)].xyz;
    let d1 = target_dirs[min(first_target + 1u, last)].xyz;
    let d2 = target_dirs[min(first_target + 2u, last)].xyz;
    let d3 = target_dirs[min(first_target + 3u, last)].xyz;
    let d4 = target_dirs[min(first_target + 4u, last)].xyz;
    let d5 = target_dirs[min(first_target + 5u, last)].xyz;
    let d6 = target_dirs[min(first_target + 6u, last)].xyz;
    let d7 = target_dirs[min(first_target + 7u, last)].xyz;
    var best = vec4<f32>(0.0);
    var best_hi = vec4<f32>(0.0);
    for (var e = setup_begin; e < setup_end; e = e + 1u) {
        let eval = evals[e - params.eval_start];
        if (eval.speed_rad_s > 0.0) {
            let a = eval.axis;
            best = max(best, abs(vec4<f32>(dot(a, d0), dot(a, d1), dot(a, d2), dot(a, d3))));
            best_hi = max(best_hi, abs(vec4<f32>(dot(a, d4), dot(a, d5), dot(a, d6), dot(a, d7))));
        }
    }
    let out = setup_local * params.target_count;
    for (var k = 0u; k < TARGETS_PER_INVOCATION; k = k + 1u) {
        if (first_target + k < params.target_count) {
            let value = select(best_hi[k & 3u], best[k & 3u], k < 4u);
            atomicMax(&target_best[out + first_target + k], bitcast<u32>(value));
        }
    }
}
