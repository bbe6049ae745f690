// gap: one round of jump flooding for the far targets of the metric stage. Each far
// (target, setup) — one without a key: no axis within 10° — keeps the nearest (by |cos|
// to its centre) of its own seed pixel and those its eight neighbours at this round's
// jump distance hold (seed pixel + 1; 0: none); a target with a key holds its key's
// seed pixel throughout (its distance is its key's, exactly). Round 0 starts from the
// targets' keys. x: target, y: setup of the batch. CPU twin:
// sweep::cover::CoverTables::flood.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> cover: CoverParams;
@group(0) @binding(2) var<storage, read> target_dirs: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> jumps: array<u32>;
@group(0) @binding(4) var<storage, read> seed_centres: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> flood_in: array<u32>;
@group(0) @binding(6) var<storage, read_write> flood_out: array<u32>;
@group(0) @binding(7) var<storage, read> target_keys: array<u32>;

// Seed pixel + 1 of a flooding value (round 0 reads keys: their low 16 bits).
fn seed_of(value: u32) -> u32 {
    if (cover.step == 0u) {
        return select(0u, (value & 0xffffu) + 1u, value != 0u);
    }
    return value;
}

fn score(seed: u32, t: vec3<f32>) -> f32 {
    if (seed == 0u) {
        return -1.0;
    }
    return abs(dot(seed_centres[seed - 1u].xyz, t));
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let t = gid.x;
    if (t >= params.target_count) {
        return;
    }
    let base = gid.y * params.target_count;
    let key = target_keys[base + t];
    if (key != 0u) {
        flood_out[base + t] = (key & 0xffffu) + 1u;
        return;
    }
    let direction = target_dirs[t].xyz;
    var best = seed_of(flood_in[base + t]);
    var best_score = score(best, direction);
    let row = (cover.step * params.target_count + t) * 8u;
    for (var q = 0u; q < 8u; q = q + 1u) {
        let candidate = seed_of(flood_in[base + jumps[row + q]]);
        // The seed it holds already, or none, cannot score higher (neighbours share
        // their seeds after the first rounds: this skips most centre loads).
        if (candidate != best && candidate != 0u) {
            let s = score(candidate, direction);
            if (s > best_score) {
                best_score = s;
                best = candidate;
            }
        }
    }
    flood_out[base + t] = best;
}
