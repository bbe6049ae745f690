// pairs: for each reached axis of the chunk, the most nearly orthogonal reached axis among
// the setup's partner samples in the chunk (every step-th sample, PAIR_PARTNERS of them); the setup's orthogonality
// max sin(angle) is folded with atomicMax on the f32 bits. Each invocation takes
// AXES_PER_INVOCATION consecutive evaluations of one setup (setups are padded to whole
// workgroups, so a block never straddles two). CPU twin: sweep::coverage::pairs.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> stats: array<atomic<u32>>;
// The chunk's evaluations (a copy in texels, see texel()).
@group(0) @binding(2) var evals: texture_2d<u32>;

fn axis_or_none(local: u32) -> vec4<f32> {
    if (local >= params.eval_count) {
        return vec4<f32>(0.0);
    }
    return load_axis_speed(evals, local);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let first = gid.x * AXES_PER_INVOCATION;
    if (first >= params.eval_count) {
        return;
    }
    let n = params.setup_stride;
    let setup_local = udiv(params.eval_start + first, n);
    // Nothing can raise an orthogonality of exactly 1 (two axes orthogonal in f32).
    let stat = setup_local * STATS_PER_SETUP + STAT_ORTHOGONALITY;
    if (atomicLoad(&stats[stat]) == bitcast<u32>(1.0)) {
        return;
    }
    // Partners: samples p · step, p < PAIR_PARTNERS (twin: coverage::pair_step), those
    // of this chunk.
    let step = max(params.samples_per_setup / PAIR_PARTNERS, 1u);
    var a: array<vec4<f32>, AXES_PER_INVOCATION>;
    var any_reached = false;
    for (var k = 0u; k < AXES_PER_INVOCATION; k = k + 1u) {
        a[k] = axis_or_none(first + k);
        any_reached = any_reached || a[k].w > 0.0;
    }
    if (!any_reached) {
        return;
    }
    var smallest_lo = vec4<f32>(1.0);
    var smallest_hi = vec4<f32>(1.0);
    for (var p = 0u; p < PAIR_PARTNERS; p = p + 1u) {
        let partner = p * step;
        let j = setup_local * n + partner;
        if (partner >= params.samples_per_setup || j >= params.eval_start + params.eval_count) {
            break;
        }
        if (j < params.eval_start) {
            continue;
        }
        let b = load_axis_speed(evals, j - params.eval_start);
        if (b.w > 0.0) {
            let x = b.xyz;
            smallest_lo = min(smallest_lo, abs(vec4<f32>(dot(a[0].xyz, x), dot(a[1].xyz, x), dot(a[2].xyz, x), dot(a[3].xyz, x))));
            smallest_hi = min(smallest_hi, abs(vec4<f32>(dot(a[4].xyz, x), dot(a[5].xyz, x), dot(a[6].xyz, x), dot(a[7].xyz, x))));
        }
    }
    var best = 0.0;
    for (var k = 0u; k < AXES_PER_INVOCATION; k = k + 1u) {
        if (a[k].w > 0.0) {
            let m = select(smallest_hi[k & 3u], smallest_lo[k & 3u], k < 4u);
            best = max(best, sqrt(max(1.0 - m * m, 0.0)));
        }
    }
    atomicMax(&stats[stat], bitcast<u32>(best));
}
