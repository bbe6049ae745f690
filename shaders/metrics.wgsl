// metrics: one workgroup per setup of the reduction (reduce_setups, as gap) reduces its target bests (coverage
// counts within 2°, 5°, 10°), the flooded nearest axes (the worst target) and its coverage
// map (pixels reached, largest and summed |ω|). CPU twin: sweep::coverage::metrics. The
// output words follow struct GpuMetrics in src/sweep/kernel_types.rs.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> metrics_out: array<u32>;
@group(0) @binding(2) var<storage, read> reduce_setups: array<u32>;
// Texels (see texel()): the targets' keys and the speed map (copies), the flooded seeds
// (with their centres, as gap holds them) and the targets' directions (f32 bits).
@group(0) @binding(3) var target_best: texture_2d<u32>;
@group(0) @binding(4) var map_bits: texture_2d<u32>;
@group(0) @binding(5) var flooded: texture_2d<u32>;
@group(0) @binding(6) var target_dirs: texture_2d<u32>;

// Twin: sweep::cover::key_within.
fn key_within(key: u32, code: u32) -> bool {
    return key != 0u && 65535u - (key >> 16u) <= code;
}

// Twin: sweep::cover::key_cos.
fn key_cos(key: u32) -> f32 {
    return select(1.0 - f32(65535u - (key >> 16u)) / KEY_SCALE, 0.0, key == 0u);
}

var<workgroup> count2: array<u32, METRICS_WORKGROUP_SIZE>;
var<workgroup> count5: array<u32, METRICS_WORKGROUP_SIZE>;
var<workgroup> count10: array<u32, METRICS_WORKGROUP_SIZE>;
var<workgroup> worst: array<f32, METRICS_WORKGROUP_SIZE>;
var<workgroup> reached: array<u32, METRICS_WORKGROUP_SIZE>;
var<workgroup> speed_max: array<f32, METRICS_WORKGROUP_SIZE>;
var<workgroup> speed_sum: array<f32, METRICS_WORKGROUP_SIZE>;

@compute @workgroup_size(METRICS_WORKGROUP_SIZE)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let setup_local = reduce_setups[wid.x];
    var c2 = 0u;
    var c5 = 0u;
    var c10 = 0u;
    var w = 1.0;
    for (var t = lid; t < params.target_count; t = t + METRICS_WORKGROUP_SIZE) {
        let key = word_at(target_best, setup_local * params.target_count + t);
        c2 = c2 + select(0u, 1u, key_within(key, CODE_2DEG));
        c5 = c5 + select(0u, 1u, key_within(key, CODE_5DEG));
        c10 = c10 + select(0u, 1u, key_within(key, CODE_10DEG));
        let seed = textureLoad(flooded, texel(setup_local * params.target_count + t), 0);
        var far = 0.0;
        if (seed.x > 0u) {
            far = abs(dot(bitcast<vec3<f32>>(seed.yzw), bitcast<vec3<f32>>(textureLoad(target_dirs, texel(t), 0).xyz)));
        }
        // A target with a key is as far as its key says (exactly); one without, as its
        // flooded seed.
        w = min(w, select(far, key_cos(key), key != 0u));
    }
    var r = 0u;
    var m = 0.0;
    var s = 0.0;
    for (var p = lid; p < params.pixel_count; p = p + METRICS_WORKGROUP_SIZE) {
        let bits = word_at(map_bits, setup_local * params.pixel_count + p);
        if (bits > 0u) {
            let speed = bitcast<f32>(bits);
            r = r + 1u;
            m = max(m, speed);
            s = s + speed;
        }
    }
    count2[lid] = c2;
    count5[lid] = c5;
    count10[lid] = c10;
    worst[lid] = w;
    reached[lid] = r;
    speed_max[lid] = m;
    speed_sum[lid] = s;
    workgroupBarrier();
    for (var stride = METRICS_WORKGROUP_SIZE / 2u; stride > 0u; stride = stride / 2u) {
        if (lid < stride) {
            count2[lid] = count2[lid] + count2[lid + stride];
            count5[lid] = count5[lid] + count5[lid + stride];
            count10[lid] = count10[lid] + count10[lid + stride];
            worst[lid] = min(worst[lid], worst[lid + stride]);
            reached[lid] = reached[lid] + reached[lid + stride];
            speed_max[lid] = max(speed_max[lid], speed_max[lid + stride]);
            speed_sum[lid] = speed_sum[lid] + speed_sum[lid + stride];
        }
        workgroupBarrier();
    }
    if (lid == 0u) {
        let out = setup_local * METRIC_WORDS;
        metrics_out[out] = count2[0];
        metrics_out[out + 1u] = count5[0];
        metrics_out[out + 2u] = count10[0];
        metrics_out[out + 3u] = bitcast<u32>(worst[0]);
        metrics_out[out + 4u] = reached[0];
        metrics_out[out + 5u] = bitcast<u32>(speed_max[0]);
        metrics_out[out + 6u] = bitcast<u32>(speed_sum[0]);
        metrics_out[out + 7u] = 0u;
    }
}
