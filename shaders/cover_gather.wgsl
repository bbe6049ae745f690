// cover_gather: 2^gather_lane_bits invocations per (pair of antipodal targets, setup of
// the chunk, window of its records) fold the chunk's axes near the lower target t into its key and its antipode's: the largest
// ((65535 − q) << 16 | seed pixel) over the axes x within 10° of t and the key it had,
// q = round((1 − cos) · KEY_SCALE), with x's seed pixel for t and −x's for the antipode
// (−x is as far from it as x from t, and the axes come in pairs ±a). The target's tiles
// (TILE_NSIDE pixels, by increasing least code) and in each its lookup pixels whose
// neighbourhood list holds the target (by increasing least code) are walked, skipping
// tiles that hold no axis, until a tile's or a pixel's least code exceeds the key's (10°'s
// without a key): no axis there can beat it; an axis below the key's floor_of is skipped
// before its code is computed. The same keys as folding every axis into every target of
// its neighbourhood list (CPU twin: sweep::cover::CoverTables::fold;
// CoverTables::gather_walk mirrors this kernel). Its workgroups, one per block of pairs
// and setup, are spread over them (spread_group): the walks beside a band cost many times
// the others, and llvmpipe gives each thread one contiguous run of workgroups.
//
// A pair is walked by 2^gather_lane_bits lanes (consecutive invocations), each reading
// every lanes-th record of a pixel; they share their best key through the target's word
// after each pixel (any key found is a lower bound of the final one, so each bounds every
// lane's walk). The workgroups of row y of the dispatch read only window y of each setup's
// records (gather_window records from the setup's first): llvmpipe ends every loop of a
// SIMD vector once the vector has run 65 535 iterations in all, silently, and the windows
// keep each vector's walks under that; or, where the records are few to a pixel (the
// refinement levels), a walk that takes more loop trips than gather_step_limit sets
// `overflow`, and the host gathers the chunk again with safe windows
// (sweep::cover::GatherSplit says how). Keys are maxima, so the windows', the lanes' and
// a second gather's walks may run in any order.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> cover: CoverParams;
@group(0) @binding(2) var<storage, read> setup_first: array<u32>;
@group(0) @binding(3) var<storage, read_write> target_keys: array<atomic<u32>>;
// The chunk's setups (batch-local, ascending; y indexes them): those with evaluations in it.
@group(0) @binding(4) var<storage, read> chunk_setups: array<u32>;
// The tables and the records are texels (see texel()).
// cover_scan's bucket offsets.
@group(0) @binding(5) var buckets: texture_2d<u32>;
// The targets' directions (f32 bits).
@group(0) @binding(6) var targets: texture_2d<u32>;
// Per pair: the lower target and its antipode.
@group(0) @binding(7) var gather_targets: texture_2d<u32>;
@group(0) @binding(8) var tile_offsets: texture_2d<u32>;
// Per entry: tile, least code, first and end of its pixels in `gather`.
@group(0) @binding(9) var tiles: texture_2d<u32>;
// Per entry: lookup pixel, least code.
@group(0) @binding(10) var gather: texture_2d<u32>;
// cover_fill's records.
@group(0) @binding(11) var records: texture_2d<u32>;
// Set when a walk takes more than params.gather_step_limit loop trips (0: no limit), or
// its loops were cut short (loops_were_cut).
@group(0) @binding(12) var<storage, read_write> overflow: atomic<u32>;

// The distance code of a key; 65535 for no key.
fn code_of(key: u32) -> u32 {
    return 65535u - (key >> 16u);
}

// The walk stops at a tile or pixel whose least code exceeds this: the key's code, and
// without a key 10°'s (an axis farther than 10° keys nothing).
fn bound_of(key: u32) -> u32 {
    return min(code_of(key), CODE_10DEG);
}

// Below this cos an axis is farther than 10° or its code exceeds the key's by at least
// one (1 − c > (q + 1) / KEY_SCALE rounds to q + 1 or more), so it can raise neither the
// key nor the antipode's (they have the same code): it is skipped before its code is
// computed. Twin: sweep::cover::floor_cos.
fn floor_of(key: u32) -> f32 {
    return max(COS_10DEG, 1.0 - (f32(code_of(key)) + 1.0) / KEY_SCALE);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    // Workgroup k (spread) of row y gathers block k % blocks of the pairs for the chunk's
    // setup k / blocks, from window y of its records.
    let lane_bits = params.gather_lane_bits;
    let lanes = 1u << lane_bits;
    let lane = lid & (lanes - 1u);
    let pairs_per_group = WORKGROUP_SIZE >> lane_bits;
    let blocks = (params.target_count / 2u + pairs_per_group - 1u) / pairs_per_group;
    let k = spread_group(wid.x, groups.x, params.gather_stride);
    let block = k % blocks;
    let row_of_setup = k / blocks;
    let pair_index = block * pairs_per_group + (lid >> lane_bits);
    if (pair_index >= params.target_count / 2u) {
        return;
    }
    let pair = textureLoad(gather_targets, texel(pair_index), 0).xy;
    let t = pair.x;
    let setup_local = chunk_setups[row_of_setup];
    let row = (setup_local - cover.first_setup) * BUCKET_ROW;
    let base = 2u * (max(setup_first[setup_local], params.eval_start) - params.eval_start);
    // This window of the setup's records.
    let window_first = base + wid.y * params.gather_window;
    let window_end = window_first + params.gather_window;
    let j = setup_local * params.target_count + t;
    let j_antipode = setup_local * params.target_count + pair.y;
    let direction = bitcast<vec3<f32>>(textureLoad(targets, texel(t), 0).xyz);
    let old = atomicLoad(&target_keys[j]);
    let old_antipode = atomicLoad(&target_keys[j_antipode]);
    var best = old;
    var best_antipode = old_antipode;
    var floor_cos = floor_of(best);
    var trips = 0u;
    let tiles_end = word_at(tile_offsets, t + 1u);
    for (var k = word_at(tile_offsets, t); k < tiles_end; k = k + 1u) {
        trips = trips + 1u;
        let tile = textureLoad(tiles, texel(k), 0);
        if (tile.y > bound_of(best)) {
            break;
        }
        let first = row + tile.x * TILE_PIXELS;
        if (min(base + word_at(buckets, first + TILE_PIXELS), window_end) <= max(base + word_at(buckets, first), window_first)) {
            continue;
        }
        for (var e = tile.z; e < tile.w; e = e + 1u) {
            trips = trips + 1u;
            let entry = textureLoad(gather, texel(e), 0).xy;
            if (entry.y > bound_of(best)) {
                break;
            }
            let end = min(base + word_at(buckets, row + entry.x + 1u), window_end);
            for (var r = max(base + word_at(buckets, row + entry.x), window_first) + lane; r < end; r = r + lanes) {
                trips = trips + 1u;
                let record = textureLoad(records, texel(r), 0);
                let c = dot(bitcast<vec3<f32>>(record.xyz), direction);
                if (c < floor_cos) {
                    continue;
                }
                let code = (65535u - u32(round(clamp((1.0 - c) * KEY_SCALE, 0.0, 65534.0)))) << 16u;
                best = max(best, code | (record.w & 0xffffu));
                best_antipode = max(best_antipode, code | (record.w >> 16u));
                floor_cos = floor_of(best);
            }
            if (lanes > 1u) {
                atomicMax(&target_keys[j], best);
                best = atomicLoad(&target_keys[j]);
                floor_cos = floor_of(best);
            }
        }
    }
    // A walk over its step limit might have reached the loop limit; a walk whose loops
    // were cut short did (loops_were_cut, last).
    let over = params.gather_step_limit != 0u && trips > params.gather_step_limit;
    if (loops_were_cut(params.loop_canary) || over) {
        atomicStore(&overflow, 1u);
    }
    if (best != old) {
        atomicMax(&target_keys[j], best);
    }
    if (best_antipode != old_antipode) {
        atomicMax(&target_keys[j_antipode], best_antipode);
    }
}
