// cover_fill: one invocation per evaluation of the chunk puts a and −a, each with its
// own seed pixel and its negation's, at the slots select took in their buckets. Setup s's
// records start at twice the chunk-local index of its first evaluation (setup_first:
// per setup of the batch, the index of its first evaluation in the level), so that the
// regions of the chunk's setups do not overlap. The records are texels (cover_gather
// fetches them: llvmpipe fetches a texel far faster than it loads storage words).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> cover: CoverParams;
@group(0) @binding(2) var<storage, read> slots: array<vec4<u32>>;
@group(0) @binding(3) var<storage, read> setup_first: array<u32>;
// Texels (see texel()): the chunk's evaluations and the level's list, cover_scan's bucket
// offsets (copies), and the records written.
@group(0) @binding(4) var evals: texture_2d<u32>;
@group(0) @binding(5) var level_list: texture_2d<u32>;
@group(0) @binding(6) var buckets: texture_2d<u32>;
// Per record: the axis's f32 bits (xyz) and its seed pixel | its negation's << 16.
@group(0) @binding(7) var records: texture_storage_2d<rgba32uint, write>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let local = gid.x;
    if (local >= params.eval_count) {
        return;
    }
    let eval = load_axis_speed(evals, local);
    if (eval.w <= 0.0) {
        return;
    }
    var setup_local = udiv(params.eval_start + local, params.setup_stride);
    if (params.list_mode != 0u) {
        setup_local = list_entry(level_list, params.eval_start + local).x;
    }
    let row = (setup_local - cover.first_setup) * BUCKET_ROW;
    let base = 2u * (max(setup_first[setup_local], params.eval_start) - params.eval_start);
    let s = slots[local];
    textureStore(
        records,
        texel(base + word_at(buckets, row + (s.z >> 2u)) + s.x),
        vec4<u32>(bitcast<vec3<u32>>(eval.xyz), s.z | (s.w << 16u)),
    );
    textureStore(
        records,
        texel(base + word_at(buckets, row + (s.w >> 2u)) + s.y),
        vec4<u32>(bitcast<vec3<u32>>(-eval.xyz), s.w | (s.z << 16u)),
    );
}
