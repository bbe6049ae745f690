// refine: which cells of the speed grid refine, one invocation per evaluation of the
// chunk. A cell refines when it and a neighbour both turn and their ω are more than the
// angle of params.refine_cos apart; when they are more than the angle of params.fan_cos
// apart (an unresolved fan), word setup_local of `flags` is set to 1 (the flag bits
// follow the batch_setups fan words). Level 0
// (setup-major layout): the neighbours are the cells ±1 in one coordinate on the same
// face, sample s ± m^j. A refinement list (list mode): the neighbours are the siblings
// whose rank differs in one bit, in the same block of 2^D entries. The flag of entry e
// is bit e of `flags`. CPU twin: sweep::speed_grid::level0_flags and sibling_flags.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> setups: array<Setup>;
@group(0) @binding(2) var<storage, read_write> flags: array<atomic<u32>>;
// Texels (see texel()): the chunk's evaluations and the level's list (copies).
@group(0) @binding(3) var evals: texture_2d<u32>;
@group(0) @binding(4) var level_list: texture_2d<u32>;

// Both turn and their ω are further apart than the refinement angle; twin:
// sweep::speed_grid::differs.
fn differs(a: Eval, b: Eval) -> bool {
    return a.speed_rad_s > 0.0 && b.speed_rad_s > 0.0 && dot(a.axis, b.axis) < params.refine_cos;
}

// Both unique and further apart than the fan angle (an ambiguous solve reports the
// midpoint of a set, which can jump between neighbours without a near-stall); twin:
// sweep::cpu::refine::fan.
fn fan(a: Eval, b: Eval) -> bool {
    return a.ambiguous == 0.0 && b.ambiguous == 0.0 && a.speed_rad_s > 0.0 && b.speed_rad_s > 0.0 && dot(a.axis, b.axis) < params.fan_cos;
}

// Flags both ends of a neighbour pair that differs (each pair is examined once, by its
// lower end: the same flags as every cell looking at all its neighbours).
fn compare(eval: Eval, entry: u32, other: Eval, other_entry: u32, setup_of_entry: u32) {
    if (differs(eval, other)) {
        atomicOr(&flags[params.batch_setups + entry / 32u], 1u << (entry % 32u));
        atomicOr(&flags[params.batch_setups + other_entry / 32u], 1u << (other_entry % 32u));
    }
    if (fan(eval, other) && atomicLoad(&flags[setup_of_entry]) == 0u) {
        atomicOr(&flags[setup_of_entry], 1u);
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let local = gid.x;
    if (local >= params.eval_count) {
        return;
    }
    let entry = params.eval_start + local;
    let eval = load_eval(evals, local);
    if (params.list_mode == 0u) {
        let setup_local = udiv(entry, params.setup_stride);
        let sample = entry - setup_local * params.setup_stride;
        if (sample >= params.samples_per_setup) {
            return;
        }
        let dims = setups[setup_local].ring_count - 1u;
        let m = params.grid_m;
        var stride = 1u;
        // The sample's digits in base m, lowest first: coordinate j is k.
        var rest = sample;
        for (var j = 0u; j < dims; j = j + 1u) {
            let next = udiv(rest, m);
            let k = rest - next * m;
            rest = next;
            let n = entry + stride;
            if (k + 1u < m && n < params.eval_start + params.eval_count) {
                compare(eval, entry, load_eval(evals, n - params.eval_start), n, setup_local);
            }
            stride = stride * m;
        }
    } else {
        let listed = list_entry(level_list, entry);
        if (listed.y == 0xffffffffu) {
            return;
        }
        let setup_local = listed.x;
        let dims = setups[setup_local].ring_count - 1u;
        let block = 1u << dims;
        let rank = local & (block - 1u);
        let start = local - rank;
        for (var j = 0u; j < dims; j = j + 1u) {
            let bit = 1u << j;
            if ((rank & bit) == 0u) {
                let other = start + (rank | bit);
                compare(eval, entry, load_eval(evals, other), params.eval_start + other, setup_local);
            }
        }
    }
}
