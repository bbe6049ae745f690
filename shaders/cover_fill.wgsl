// cover_fill: one invocation per evaluation of the chunk puts a and −a, each with its
// own seed pixel and its negation's, at the slots select took in their buckets. Setup s's
// records start at twice the chunk-local index of its first evaluation (setup_first:
// per setup of the batch, the index of its first evaluation in the level), so that the
// regions of the chunk's setups do not overlap.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> cover: CoverParams;
@group(0) @binding(2) var<storage, read> evals: array<Eval>;
@group(0) @binding(3) var<storage, read> level_list: array<u32>;
@group(0) @binding(4) var<storage, read> buckets: array<u32>;
@group(0) @binding(5) var<storage, read> slots: array<vec4<u32>>;
@group(0) @binding(6) var<storage, read> setup_first: array<u32>;
// Per record: the axis's f32 bits (xyz) and its seed pixel | its negation's << 16.
@group(0) @binding(7) var<storage, read_write> records: array<vec4<u32>>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let local = gid.x;
    if (local >= params.eval_count) {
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
    let base = 2u * (max(setup_first[setup_local], params.eval_start) - params.eval_start);
    let s = slots[local];
    records[base + buckets[row + (s.z >> 2u)] + s.x] =
        vec4<u32>(bitcast<vec3<u32>>(eval.axis), s.z | (s.w << 16u));
    records[base + buckets[row + (s.w >> 2u)] + s.y] =
        vec4<u32>(bitcast<vec3<u32>>(-eval.axis), s.w | (s.z << 16u));
}
