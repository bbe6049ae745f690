// gap: one round of jump flooding for the far targets of the metric stage. Each far
// (target, setup) — one without a key: no axis within 10° — keeps the nearest (by |cos|
// to its centre) of its own seed pixel and those its eight neighbours at this round's
// jump distance hold (seed pixel + 1; 0: none); a target with a key holds its key's
// seed pixel throughout (its distance is its key's, exactly). Round 0 starts from the
// targets' keys. x: target, y: the setups flooded (flood_setups: those reduced that have
// far targets). CPU twin: sweep::cover::CoverTables::flood.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> cover: CoverParams;
// The batch-local setups this reduction floods: those whose keys changed since the last
// and that have far targets.
@group(0) @binding(2) var<storage, read> flood_setups: array<u32>;
// Texels (see texel()): the targets' directions (f32 bits), their jumps (two texels of
// four per round and target), the seed pixels' centres (f32 bits), the targets' keys
// (copied), the last round's seeds (unread in round 0) and this round's: seed pixel + 1
// (0: none) and its centre's f32 bits, so that a neighbour's seed is scored with one
// load.
@group(0) @binding(3) var target_dirs: texture_2d<u32>;
@group(0) @binding(4) var jumps: texture_2d<u32>;
@group(0) @binding(5) var seed_centres: texture_2d<u32>;
@group(0) @binding(6) var target_keys: texture_2d<u32>;
@group(0) @binding(7) var flood_in: texture_2d<u32>;
@group(0) @binding(8) var flood_out: texture_storage_2d<rgba32uint, write>;

// A seed pixel with its centre, as the flooding textures hold it.
fn held(seed: u32) -> vec4<u32> {
    return vec4<u32>(seed + 1u, textureLoad(seed_centres, texel(seed), 0).xyz);
}

// What (target, setup) j holds after the last round (round 0: its key's seed; 0: none).
fn seed_at(j: u32) -> vec4<u32> {
    if (cover.step == 0u) {
        let key = word_at(target_keys, j);
        if (key == 0u) {
            return vec4<u32>(0u);
        }
        return held(key & 0xffffu);
    }
    return textureLoad(flood_in, texel(j), 0);
}

fn score(seed: vec4<u32>, t: vec3<f32>) -> f32 {
    if (seed.x == 0u) {
        return -1.0;
    }
    return abs(dot(bitcast<vec3<f32>>(seed.yzw), t));
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let t = gid.x;
    if (t >= params.target_count) {
        return;
    }
    let base = flood_setups[gid.y] * params.target_count;
    let key = word_at(target_keys, base + t);
    if (key != 0u) {
        // Rounds 0 and 1 leave it in both textures; it holds it throughout.
        if (cover.step < 2u) {
            textureStore(flood_out, texel(base + t), held(key & 0xffffu));
        }
        return;
    }
    let direction = bitcast<vec3<f32>>(textureLoad(target_dirs, texel(t), 0).xyz);
    var best = seed_at(base + t);
    var best_score = score(best, direction);
    let row = (cover.step * params.target_count + t) * 2u;
    let near = textureLoad(jumps, texel(row), 0);
    let far = textureLoad(jumps, texel(row + 1u), 0);
    for (var q = 0u; q < 8u; q = q + 1u) {
        let jump = select(far[q & 3u], near[q & 3u], q < 4u);
        let candidate = seed_at(base + jump);
        // The seed it holds already, or none, cannot score higher (neighbours share
        // their seeds after the first rounds: this skips most centre loads).
        if (candidate.x != best.x && candidate.x != 0u) {
            let s = score(candidate, direction);
            if (s > best_score) {
                best_score = s;
                best = candidate;
            }
        }
    }
    textureStore(flood_out, texel(base + t), best);
}
