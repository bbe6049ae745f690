// detour: one Jacobi sweep of the least-time value iteration over SO(3) (MODEL.md §5),
// one invocation per grid cell: D ← min_a D(exp(−δ â) R) + δ τ_a outside the terminal
// ball, with D interpolated trilinearly at the canonical rotation vector. Records the
// largest change (atomicMax on the non-negative f32 bits).
// CPU twin: sweep::detour::relax (same grid, same steps). Keep the structs in sync with
// GpuDetourParams and GpuDetourAxis in src/sweep/detour.rs.

struct DetourParams {
    n: u32,
    axis_count: u32,
    spacing_rad: f32,
    terminal_radius_rad: f32,
}

struct DetourAxis {
    step_back: vec4<f32>,
    step_cost: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}


@group(0) @binding(0) var<uniform> detour: DetourParams;
@group(0) @binding(1) var<storage, read_write> values_out: array<f32>;
@group(0) @binding(2) var<storage, read_write> change: array<atomic<u32>>;
// As texels (see texel(); llvmpipe fetches texels far faster than it loads storage
// words): the axes (two each: step_back, then step_cost) and the last sweep's values.
@group(0) @binding(3) var detour_axes: texture_2d<u32>;
@group(0) @binding(4) var values_in: texture_2d<u32>;

fn load_axis(a: u32) -> DetourAxis {
    let step_back = bitcast<vec4<f32>>(textureLoad(detour_axes, texel(2u * a), 0));
    let cost = bitcast<f32>(textureLoad(detour_axes, texel(2u * a + 1u), 0).x);
    return DetourAxis(step_back, cost, 0.0, 0.0, 0.0);
}

fn value_in(index: u32) -> f32 {
    return bitcast<f32>(word_at(values_in, index));
}

fn rotation_vector_of_cell(index: u32) -> vec3<f32> {
    let n = detour.n;
    let c = f32((n - 1u) / 2u);
    let i = index % n;
    let j = (index / n) % n;
    let k = index / (n * n);
    return vec3<f32>(f32(i) - c, f32(j) - c, f32(k) - c) * detour.spacing_rad;
}

fn quat_from_rotation_vector(r: vec3<f32>) -> vec4<f32> {
    let theta = length(r);
    if (theta < 1e-12) {
        return vec4<f32>(0.0, 0.0, 0.0, 1.0);
    }
    let s = sin(0.5 * theta) / theta;
    return vec4<f32>(r * s, cos(0.5 * theta));
}

// Hamilton product a ⊗ b.
fn quat_mul(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    let v = b.xyz * a.w + a.xyz * b.w + cross(a.xyz, b.xyz);
    return vec4<f32>(v, a.w * b.w - dot(a.xyz, b.xyz));
}

fn rotation_vector_from_quat(q_in: vec4<f32>) -> vec3<f32> {
    var q = q_in;
    if (q.w < 0.0) {
        q = -q;
    }
    let s = length(q.xyz);
    if (s < 1e-12) {
        return q.xyz * 2.0;
    }
    return q.xyz * (2.0 * atan2(s, q.w) / s);
}

fn value_at(i: i32, j: i32, k: i32) -> f32 {
    let n = i32(detour.n);
    return value_in(u32(i + n * (j + n * k)));
}

fn interpolate(r: vec3<f32>) -> f32 {
    let n = i32(detour.n);
    let c = f32((detour.n - 1u) / 2u);
    let g = r / detour.spacing_rad + vec3<f32>(c);
    let base = floor(g);
    let f = g - base;
    let i0 = clamp(i32(base.x), 0, n - 2);
    let j0 = clamp(i32(base.y), 0, n - 2);
    let k0 = clamp(i32(base.z), 0, n - 2);
    let x00 = value_at(i0, j0, k0) * (1.0 - f.x) + value_at(i0 + 1, j0, k0) * f.x;
    let x10 = value_at(i0, j0 + 1, k0) * (1.0 - f.x) + value_at(i0 + 1, j0 + 1, k0) * f.x;
    let x01 = value_at(i0, j0, k0 + 1) * (1.0 - f.x) + value_at(i0 + 1, j0, k0 + 1) * f.x;
    let x11 = value_at(i0, j0 + 1, k0 + 1) * (1.0 - f.x) + value_at(i0 + 1, j0 + 1, k0 + 1) * f.x;
    let y0 = x00 * (1.0 - f.y) + x10 * f.y;
    let y1 = x01 * (1.0 - f.y) + x11 * f.y;
    return y0 * (1.0 - f.z) + y1 * f.z;
}

@compute @workgroup_size(DETOUR_WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let index = gid.x;
    if (index >= detour.n * detour.n * detour.n) {
        return;
    }
    let old = value_in(index);
    let r = rotation_vector_of_cell(index);
    if (length(r) <= detour.terminal_radius_rad) {
        values_out[index] = old;
        return;
    }
    let q = quat_from_rotation_vector(r);
    var best = DETOUR_UNREACHABLE;
    for (var a = 0u; a < detour.axis_count; a = a + 1u) {
        let axis = load_axis(a);
        let previous = quat_mul(axis.step_back, q);
        best = min(best, interpolate(rotation_vector_from_quat(previous)) + axis.step_cost);
    }
    values_out[index] = best;
    atomicMax(&change[0], bitcast<u32>(abs(best - old)));
}
