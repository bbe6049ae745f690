// solve: one invocation per (setup, speed sample) evaluation of the chunk. Generates the
// sample's belt speeds, solves the equilibrium in f32, writes the evaluation record and
// folds |ω| into the coverage map (atomicMax on the f32 bits, for +axis and −axis).
// CPU twin: src/sweep/cpu/solve.rs (same steps, same constants).
//
// SAMPLE_COUNT (contact samples per setup, the same for every setup of a sweep) is a
// constant generated at assembly, so the per-sample loops have a fixed trip count and
// the samples live in private arrays that the compiler can keep in registers. TWIST
// (also generated) compiles the twist-mode solve in; rotation sweeps go without it.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> evals: array<Eval>;
@group(0) @binding(2) var<storage, read_write> map_bits: array<atomic<u32>>;
@group(0) @binding(3) var<storage, read_write> stats: array<atomic<u32>>;
// Twist mode: per setup × pixel, the largest |v| (f32 bits) with v̂ in the pixel.
@group(0) @binding(4) var<storage, read_write> translation_bits: array<atomic<u32>>;
// Per setup × pixel: the largest |ω| (f32 bits) reached by an unambiguous solve (one whose
// equally good axes span at most AMBIGUOUS_SOLVE_DEG).
@group(0) @binding(5) var<storage, read_write> unambiguous_bits: array<atomic<u32>>;
// List mode: (setup of the batch, sample, parent) per entry, each setup's entries padded
// to whole workgroups with sample 0xffffffff (one word when not in list mode); the parent
// is the entry of the warm store that holds its parent's ω (a pass's store holds its
// parents' ω first).
@group(0) @binding(6) var<storage, read> level_list: array<u32>;
// Per setup × pixel: the least energy per radian (energy_key words) over the solves
// whose axis lies in the pixel (MODEL.md §8).
@group(0) @binding(7) var<storage, read_write> energy_keys: array<atomic<u32>>;
// The batch's setups, contact samples and rings' largest belt speeds, as texels (see
// texel(); llvmpipe fetches texels far faster than it loads storage words).
@group(0) @binding(8) var setup_table: texture_2d<u32>;
@group(0) @binding(9) var sample_table: texture_2d<u32>;
@group(0) @binding(10) var max_speed_table: texture_2d<u32>;
// The warm store (params.warm_start): ω (rad/s, xyz) of every dissipation solve, written
// at warm_write_start + its evaluation, read as a child's start (one entry when off).
@group(0) @binding(11) var<storage, read_write> warm: array<vec4<f32>>;

fn load_setup(i: u32) -> Setup {
    let a = textureLoad(setup_table, texel(2u * i), 0);
    let b = textureLoad(setup_table, texel(2u * i + 1u), 0);
    return Setup(a.x, a.y, a.z, a.w, bitcast<f32>(b.x), bitcast<f32>(b.y), bitcast<f32>(b.z), b.w);
}

fn load_sample(i: u32) -> Sample {
    let point = textureLoad(sample_table, texel(6u * i), 0);
    let normal = textureLoad(sample_table, texel(6u * i + 1u), 0);
    let belt = textureLoad(sample_table, texel(6u * i + 2u), 0);
    let gram_diag = textureLoad(sample_table, texel(6u * i + 3u), 0);
    let gram_off = textureLoad(sample_table, texel(6u * i + 4u), 0);
    let alone = textureLoad(sample_table, texel(6u * i + 5u), 0);
    return Sample(
        bitcast<vec3<f32>>(point.xyz),
        bitcast<f32>(point.w),
        bitcast<vec3<f32>>(normal.xyz),
        normal.w,
        bitcast<vec3<f32>>(belt.xyz),
        bitcast<f32>(belt.w),
        bitcast<vec3<f32>>(gram_diag.xyz),
        0.0,
        bitcast<vec3<f32>>(gram_off.xyz),
        0.0,
        bitcast<vec3<f32>>(alone.xyz),
        0.0,
    );
}

fn max_speed_of(ring: u32) -> f32 {
    return bitcast<f32>(word_at(max_speed_table, ring));
}

// This invocation's contact samples: point q, normal n, belt velocity u = s û (its own
// speeds), weight c, G = BᵀB (diagonal, off-diagonal), and the paper's r and ω_i.
var<private> q: array<vec3<f32>, SAMPLE_COUNT>;
var<private> n: array<vec3<f32>, SAMPLE_COUNT>;
var<private> u: array<vec3<f32>, SAMPLE_COUNT>;
var<private> c: array<f32, SAMPLE_COUNT>;
var<private> gram_diag: array<vec3<f32>, SAMPLE_COUNT>;
var<private> gram_off: array<vec3<f32>, SAMPLE_COUNT>;
var<private> radius: array<f32, SAMPLE_COUNT>;
var<private> alone: array<vec3<f32>, SAMPLE_COUNT>;

struct Outcome {
    omega: vec3<f32>,
    iterations: u32,
    converged: bool,
    // Angle between the axes of equally good motions (degrees; 0: unique or not checked).
    ambiguity_deg: f32,
}

// Belt speeds of `sample` (twin: sweep::solve::speed_vector), then the samples with their
// belt velocities. Returns the largest |belt speed|.
fn load_samples(setup: Setup, sample: u32) -> f32 {
    var speeds: array<f32, MAX_RINGS>;
    let rings = setup.ring_count;
    var max_speed = 0.0;
    if (params.grid_m > 0u) {
        let unit = grid_unit_speeds(rings, params.grid_m, params.grid_max_level, sample);
        for (var i = 0u; i < MAX_RINGS; i = i + 1u) {
            var speed = 0.0;
            if (i < rings) {
                speed = unit[i] * max_speed_of(setup.ring_start + i);
            }
            speeds[i] = speed;
            max_speed = max(max_speed, abs(speed));
        }
    } else {
        let face = umod(random_bits(params.seed_lo, params.seed_hi, setup.setup_index, sample, 0u), 2u * rings);
        for (var i = 0u; i < MAX_RINGS; i = i + 1u) {
            var speed = 0.0;
            if (i < rings) {
                let limit = max_speed_of(setup.ring_start + i);
                if (i == face / 2u) {
                    speed = select(-limit, limit, face % 2u == 0u);
                } else {
                    let x = random_unit(random_bits(params.seed_lo, params.seed_hi, setup.setup_index, sample, i + 1u));
                    speed = (2.0 * x - 1.0) * limit;
                }
            }
            speeds[i] = speed;
            max_speed = max(max_speed, abs(speed));
        }
    }
    for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
        let s = load_sample(setup.sample_start + j);
        q[j] = s.point_mm;
        n[j] = s.normal;
        u[j] = s.belt_dir * speeds[s.ring];
        c[j] = s.weight_n;
        gram_diag[j] = s.gram_diag;
        gram_off[j] = s.gram_off;
        radius[j] = s.radius_mm;
        alone[j] = s.alone_per_speed * speeds[s.ring];
    }
    return max_speed;
}

fn slip(j: u32, omega: vec3<f32>) -> vec3<f32> {
    let relative = u[j] - cross(omega, q[j]);
    return relative - n[j] * dot(relative, n[j]);
}

// The frictional power Σ c |σ| (hard Coulomb friction, N·mm/s = mW) of the motion
// (ω, v): v = 0 outside twist mode (twin: sweep::solve::frictional_power).
fn frictional_power(omega: vec3<f32>, v: vec3<f32>) -> f32 {
    var total = 0.0;
    for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
        let relative = (u[j] - v) - cross(omega, q[j]);
        total = total + c[j] * length(relative - n[j] * dot(relative, n[j]));
    }
    return total;
}

fn smoothed_power(omega: vec3<f32>, eps: f32) -> f32 {
    var total = 0.0;
    for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
        let sigma = slip(j, omega);
        total = total + c[j] * sqrt(dot(sigma, sigma) + eps * eps);
    }
    return total;
}

fn power_gradient(omega: vec3<f32>, eps: f32) -> vec3<f32> {
    var g = vec3<f32>(0.0);
    for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
        let sigma = slip(j, omega);
        let k = c[j] / sqrt(dot(sigma, sigma) + eps * eps);
        g = g + cross(sigma, q[j]) * k;
    }
    return g;
}

// [a b c; b d e; c e f] x = r by cofactors.
fn solve_symmetric(a: f32, b: f32, c3: f32, d: f32, e: f32, f: f32, r: vec3<f32>) -> vec3<f32> {
    let c00 = d * f - e * e;
    let c01 = c3 * e - b * f;
    let c02 = b * e - c3 * d;
    let c11 = a * f - c3 * c3;
    let c12 = b * c3 - a * e;
    let c22 = a * d - b * b;
    let det = a * c00 + b * c01 + c3 * c02;
    if (det == 0.0) {
        return vec3<f32>(0.0);
    }
    return vec3<f32>(
        c00 * r.x + c01 * r.y + c02 * r.z,
        c01 * r.x + c11 * r.y + c12 * r.z,
        c02 * r.x + c12 * r.y + c22 * r.z,
    ) / det;
}

// The sample whose smoothed friction is stiffest, largest k = c / sqrt(|σ|² + ε²): the one
// nearest to sticking. Twin: sweep::cpu::solve::most_stuck.
fn most_stuck(omega: vec3<f32>, eps: f32) -> u32 {
    var stuck = 0u;
    var stiffest = -1.0;
    for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
        let sigma = slip(j, omega);
        let k = c[j] / sqrt(dot(sigma, sigma) + eps * eps);
        if (k > stiffest) {
            stiffest = k;
            stuck = j;
        }
    }
    return stuck;
}

// Sample j's part of the Newton system at ω: k = c / sqrt(|σ|² + ε²), k / s² and
// t = σ × q, and its Hessian term k G − (k / s²) t tᵀ as (xx, xy, xz, yy, yz, zz). Its
// gradient is k t and its part of the IRLS trace k tr(G). Twin:
// sweep::cpu::solve::friction_term.
struct FrictionTerm {
    k: f32,
    k_per_s2: f32,
    t: vec3<f32>,
    hessian: array<f32, 6>,
}

fn friction_term(j: u32, omega: vec3<f32>, eps: f32) -> FrictionTerm {
    let sigma = slip(j, omega);
    let s2 = dot(sigma, sigma) + eps * eps;
    let k = c[j] / sqrt(s2);
    let t = cross(sigma, q[j]);
    let kt = k / s2;
    let gd = gram_diag[j];
    let go = gram_off[j];
    return FrictionTerm(k, kt, t, array<f32, 6>(
        k * gd.x - kt * t.x * t.x,
        k * go.x - kt * t.x * t.y,
        k * go.y - kt * t.x * t.z,
        k * gd.y - kt * t.y * t.y,
        k * go.z - kt * t.y * t.z,
        k * gd.z - kt * t.z * t.z));
}

// tr(G) of sample j.
fn gram_trace(j: u32) -> f32 {
    let gd = gram_diag[j];
    return gd.x + gd.y + gd.z;
}

// H⁻¹ g for the Newton step, H = Σ k (G − t tᵀ / s²) + λ tr(A) I, with the term of the
// most stuck sample kept apart and solved in the frame (ẑ = q̂, e₁, e₂) where it lives in
// the (e₁, e₂) block only, by the Schur complement on ẑ: in f32 that term's rounding
// would otherwise swamp the other contacts' curvature along ẑ, turning about the stuck
// point. While the stuck term outweighs the others less than STUCK_SPLIT_RATIO times (by
// trace), the plain solve in the world frame. Taken after SPLIT_AFTER_ITERATIONS of the
// last stage only. Twin (and the reasons): sweep::cpu::solve::split_newton_solve.
fn split_newton_solve(omega: vec3<f32>, eps: f32, g: vec3<f32>, trace: f32) -> vec3<f32> {
    let stuck = most_stuck(omega, eps);
    // The Hessian and IRLS trace of the other samples.
    var rest = array<f32, 6>(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    var trace_rest = 0.0;
    for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
        if (j == stuck) {
            continue;
        }
        let term_j = friction_term(j, omega, eps);
        for (var i = 0u; i < 6u; i = i + 1u) {
            rest[i] = rest[i] + term_j.hessian[i];
        }
        trace_rest = trace_rest + term_j.k * gram_trace(j);
    }
    let lambda = REGULARISATION * trace;
    let qs = q[stuck];
    let term = friction_term(stuck, omega, eps);
    let k = term.k;
    let kt = term.k_per_s2;
    let t = term.t;
    if (trace - trace_rest <= STUCK_SPLIT_RATIO * trace_rest) {
        // The plain solve in the world frame.
        let h = term.hessian;
        return solve_symmetric(
            rest[0] + h[0] + lambda,
            rest[1] + h[1],
            rest[2] + h[2],
            rest[3] + h[3] + lambda,
            rest[4] + h[4],
            rest[5] + h[5] + lambda,
            g);
    }
    // tr(G) > 0, so q ≠ 0.
    let q_length = length(qs);
    let z = qs / q_length;
    // Any unit vector ⟂ ẑ (the same choice as the twin's).
    var helper = vec3<f32>(0.0, 1.0, 0.0);
    if (abs(z.x) < 0.9) {
        helper = vec3<f32>(1.0, 0.0, 0.0);
    }
    let e1 = normalize(cross(z, helper));
    let e2 = cross(z, e1);
    let row0 = vec3<f32>(rest[0], rest[1], rest[2]);
    let row1 = vec3<f32>(rest[1], rest[3], rest[4]);
    let row2 = vec3<f32>(rest[2], rest[4], rest[5]);
    let rz = vec3<f32>(dot(row0, z), dot(row1, z), dot(row2, z));
    let r1 = vec3<f32>(dot(row0, e1), dot(row1, e1), dot(row2, e1));
    let r2 = vec3<f32>(dot(row0, e2), dot(row1, e2), dot(row2, e2));
    // The stuck term in the (e₁, e₂) block: k (|q|² I − m mᵀ) − (k / s²) t tᵀ, m = n × q.
    let m = cross(n[stuck], qs);
    let m1 = dot(m, e1);
    let m2 = dot(m, e2);
    let t1 = dot(t, e1);
    let t2 = dot(t, e2);
    let q2 = q_length * q_length;
    let a11 = dot(r1, e1) + k * (q2 - m1 * m1) - kt * t1 * t1 + lambda;
    let a12 = dot(r1, e2) - k * m1 * m2 - kt * t1 * t2;
    let a22 = dot(r2, e2) + k * (q2 - m2 * m2) - kt * t2 * t2 + lambda;
    let hzz = dot(rz, z) + REGULARISATION * trace_rest;
    let hz1 = dot(rz, e1);
    let hz2 = dot(rz, e2);
    let gz = dot(g, z);
    let g1 = dot(g, e1);
    let g2 = dot(g, e2);
    let det = a11 * a22 - a12 * a12;
    if (det == 0.0) {
        return vec3<f32>(0.0);
    }
    // A⁻¹ applied to (b1, b2), A the (e₁, e₂) block.
    let y1 = (a22 * hz1 - a12 * hz2) / det;
    let y2 = (a11 * hz2 - a12 * hz1) / det;
    let w1 = (a22 * g1 - a12 * g2) / det;
    let w2 = (a11 * g2 - a12 * g1) / det;
    let schur = hzz - (hz1 * y1 + hz2 * y2);
    var dz = 0.0;
    if (schur > 0.0) {
        dz = (gz - (hz1 * w1 + hz2 * w2)) / schur;
    }
    let b1 = g1 - hz1 * dz;
    let b2 = g2 - hz2 * dz;
    let d1 = (a22 * b1 - a12 * b2) / det;
    let d2 = (a11 * b2 - a12 * b1) / det;
    return z * dz + e1 * d1 + e2 * d2;
}

// Cold start Σ r c ω_i / Σ r c; twin: sweep::solve::paper_first_iterate.
fn paper_first_iterate() -> vec3<f32> {
    var sum = vec3<f32>(0.0);
    var total = 0.0;
    for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
        let w = radius[j] * c[j];
        sum = sum + alone[j] * w;
        total = total + w;
    }
    return sum / total;
}

// Newton on the smoothed power with continuation in ε, from the paper's average (`start`
// zero: cold) or from `start` in the last smoothing stage (warm: a refinement level's
// parent's ω); twin: sweep::solve::solve_dissipation_from.
fn solve_dissipation(setup: Setup, max_speed: f32, start: vec3<f32>) -> Outcome {
    var out = Outcome(vec3<f32>(0.0), 0u, false, 0.0);
    if (max_speed == 0.0) {
        out.converged = true;
        return out;
    }
    let final_eps = SMOOTHING_REL * max_speed;
    var eps = CONTINUATION_START_REL * max_speed;
    let floor_rad_s = OMEGA_FLOOR_REL * max_speed / setup.max_radius_mm;
    var omega = paper_first_iterate();
    var warm = any(start != vec3<f32>(0.0));
    if (warm) {
        omega = start;
        eps = final_eps;
    }
    var power = smoothed_power(omega, eps);
    var iterations = 0u;
    var converged = false;
    // Iterations of the last smoothing stage so far.
    var last_stage_iterations = 0u;
    // The last stage's residual and power when it last made progress, and the iterations
    // since (STALL_ITERATIONS).
    var stall_residual = 0.0;
    var stall_power = 0.0;
    var stalled = 0u;
    loop {
        if (iterations >= DISSIPATION_MAX_ITERATIONS) {
            break;
        }
        iterations = iterations + 1u;
        var h0 = 0.0; var h1 = 0.0; var h2 = 0.0; var h3 = 0.0; var h4 = 0.0; var h5 = 0.0;
        var g = vec3<f32>(0.0);
        var trace = 0.0;
        for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
            let term = friction_term(j, omega, eps);
            h0 = h0 + term.hessian[0];
            h1 = h1 + term.hessian[1];
            h2 = h2 + term.hessian[2];
            h3 = h3 + term.hessian[3];
            h4 = h4 + term.hessian[4];
            h5 = h5 + term.hessian[5];
            g = g + term.t * term.k;
            trace = trace + term.k * gram_trace(j);
        }
        let last_stage = eps <= final_eps;
        if (last_stage && length(g) <= RESIDUAL_TOLERANCE * setup.lever_n_mm) {
            converged = true;
            break;
        }
        if (last_stage) {
            last_stage_iterations = last_stage_iterations + 1u;
            let residual = length(g);
            let progress = residual < 0.5 * stall_residual
                || power < stall_power * (1.0 - POWER_ROUNDING_REL);
            if (last_stage_iterations == 1u || progress) {
                stall_residual = residual;
                stall_power = power;
                stalled = 0u;
            } else {
                stalled = stalled + 1u;
                if (stalled >= STALL_ITERATIONS) {
                    // The f32 floor: the steps jitter at the answer.
                    converged = true;
                    break;
                }
            }
        }
        var direction: vec3<f32>;
        // Point contacts only (patches do not crawl: none of the tilt sweep's patch solves
        // reached the cap), so that patch kernels carry no split code: lavapipe runs the
        // point kernel about a quarter slower for it, taken or not.
        if (POINT_CONTACTS && last_stage_iterations > SPLIT_AFTER_ITERATIONS) {
            direction = -split_newton_solve(omega, eps, g, trace);
        } else {
            let lambda = REGULARISATION * trace;
            direction = -solve_symmetric(h0 + lambda, h1, h2, h3 + lambda, h4, h5 + lambda, g);
        }
        let slope = dot(g, direction);
        var step = 1.0;
        var accepted = false;
        for (var halving = 0u; halving < LINE_SEARCH_HALVINGS; halving = halving + 1u) {
            let trial = omega + direction * step;
            let trial_power = smoothed_power(trial, eps);
            let decreases = trial_power <= power + LINE_SEARCH_ARMIJO * step * slope;
            let within_rounding = trial_power <= power * (1.0 + POWER_ROUNDING_REL);
            var better = decreases;
            if (!better && within_rounding) {
                let gt = power_gradient(trial, eps);
                better = dot(gt, gt) < dot(g, g);
            }
            if (better) {
                power = trial_power;
                accepted = true;
                break;
            }
            step = step * 0.5;
        }
        if (warm && !accepted) {
            // A warm solve whose line search fails (the smoothed power flat in f32 far
            // from the answer, where a step from the parent's ω may land): start again,
            // cold; twin: sweep::solve::solve_dissipation_from.
            warm = false;
            omega = paper_first_iterate();
            eps = CONTINUATION_START_REL * max_speed;
            power = smoothed_power(omega, eps);
            last_stage_iterations = 0u;
            continue;
        }
        var stage_done = true;
        if (accepted) {
            let delta = direction * step;
            omega = omega + delta;
            var tolerance = CONTINUATION_STAGE_TOLERANCE;
            if (last_stage) {
                tolerance = STEP_TOLERANCE;
            }
            stage_done = length(delta) <= tolerance * max(length(omega), floor_rad_s);
        }
        if (stage_done) {
            if (last_stage) {
                converged = true;
                break;
            }
            eps = max(final_eps, eps * CONTINUATION_FACTOR);
            power = smoothed_power(omega, eps);
        }
    }
    let least = least_power_set(omega, max_speed);
    out.omega = least.xyz;
    out.ambiguity_deg = least.w;
    out.iterations = iterations;
    out.converged = converged;
    return out;
}

// Smallest eigenvalue of a positive semi-definite matrix with these rows when it is much
// smaller than the others: det / (sum of the principal 2×2 minors); twin:
// sweep::solve::small_eigenvalue.
fn small_eigenvalue(row0: vec3<f32>, row1: vec3<f32>, row2: vec3<f32>) -> f32 {
    let det = dot(row0, cross(row1, row2));
    let minors = row0.x * row1.y - row0.y * row1.x + row0.x * row2.z - row0.z * row2.x
        + row1.y * row2.z - row1.z * row2.y;
    if (minors > 0.0) {
        return det / minors;
    }
    return 0.0;
}

// The uniqueness check (MODEL.md §2): (midpoint of the least-power set, angle between its
// ends' axes in degrees); twin: sweep::solve::least_power_set.
fn least_power_set(omega: vec3<f32>, max_speed: f32) -> vec4<f32> {
    let slipping = AMBIGUITY_SLIP_REL * max_speed;
    var m0 = 0.0; var m1 = 0.0; var m2 = 0.0; var m3 = 0.0; var m4 = 0.0; var m5 = 0.0;
    for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
        let sigma = slip(j, omega);
        let slip_mm_s = length(sigma);
        if (slip_mm_s > slipping) {
            let r = cross(cross(n[j], sigma / slip_mm_s), q[j]) / radius[j];
            m0 = m0 + r.x * r.x;
            m1 = m1 + r.x * r.y;
            m2 = m2 + r.x * r.z;
            m3 = m3 + r.y * r.y;
            m4 = m4 + r.y * r.z;
            m5 = m5 + r.z * r.z;
        } else {
            let scale = 1.0 / (radius[j] * radius[j]);
            m0 = m0 + gram_diag[j].x * scale;
            m1 = m1 + gram_off[j].x * scale;
            m2 = m2 + gram_off[j].y * scale;
            m3 = m3 + gram_diag[j].y * scale;
            m4 = m4 + gram_off[j].z * scale;
            m5 = m5 + gram_diag[j].z * scale;
        }
    }
    let trace = m0 + m3 + m5;
    let row0 = vec3<f32>(m0, m1, m2);
    let row1 = vec3<f32>(m1, m3, m4);
    let row2 = vec3<f32>(m2, m4, m5);
    if (trace == 0.0 || small_eigenvalue(row0, row1, row2) > AMBIGUITY_EIGENVALUE_REL * trace) {
        return vec4<f32>(omega, 0.0);
    }
    var d = cross(row0, row1);
    let d02 = cross(row0, row2);
    if (dot(d02, d02) > dot(d, d)) {
        d = d02;
    }
    let d12 = cross(row1, row2);
    if (dot(d12, d12) > dot(d, d)) {
        d = d12;
    }
    if (length(d) <= AMBIGUITY_NULL_REL * trace * trace) {
        return vec4<f32>(omega, 0.0);
    }
    d = normalize(d);
    var forward = AMBIGUITY_NO_END;
    var backward = AMBIGUITY_NO_END;
    for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
        let sigma = slip(j, omega);
        let slip_mm_s = length(sigma);
        if (slip_mm_s > slipping) {
            let rate = dot(sigma, cross(q[j], d)) / slip_mm_s;
            if (rate < -AMBIGUITY_SLOPE_REL * radius[j]) {
                forward = min(forward, slip_mm_s / -rate);
            } else if (rate > AMBIGUITY_SLOPE_REL * radius[j]) {
                backward = min(backward, slip_mm_s / rate);
            }
        }
    }
    if (forward == AMBIGUITY_NO_END || backward == AMBIGUITY_NO_END) {
        return vec4<f32>(omega, 180.0);
    }
    let ahead = omega + d * forward;
    let behind = omega - d * backward;
    let angle_deg = degrees(atan2(length(cross(ahead, behind)), dot(ahead, behind)));
    return vec4<f32>((ahead + behind) * 0.5, angle_deg);
}

// The paper's fixed point; twin: sweep::solve::solve_paper.
fn solve_paper(setup: Setup, max_speed: f32) -> Outcome {
    var out = Outcome(vec3<f32>(0.0), 0u, false, 0.0);
    if (max_speed == 0.0) {
        out.converged = true;
        return out;
    }
    let eps = SMOOTHING_REL * max_speed;
    let floor_rad_s = OMEGA_FLOOR_REL * max_speed / setup.max_radius_mm;
    var omega = vec3<f32>(0.0);
    var iterations = 0u;
    var converged = false;
    var previous_step = 0.0;
    loop {
        if (iterations >= PAPER_MAX_ITERATIONS) {
            break;
        }
        iterations = iterations + 1u;
        var sum = vec3<f32>(0.0);
        var total = 0.0;
        for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
            let relative = u[j] - cross(omega, q[j]);
            let w = radius[j] * c[j] / sqrt(dot(relative, relative) + eps * eps);
            sum = sum + alone[j] * w;
            total = total + w;
        }
        let next = sum / total;
        let step = length(next - omega);
        omega = next;
        // Linear convergence at rate r leaves an error below step / (1 − r).
        var rate = 0.0;
        if (previous_step > 0.0) {
            rate = min(step / previous_step, PAPER_MAX_RATE);
        }
        previous_step = step;
        if (step / (1.0 - rate) <= STEP_TOLERANCE * max(length(omega), floor_rad_s)) {
            converged = true;
            break;
        }
    }
    out.omega = omega;
    out.iterations = iterations;
    out.converged = converged;
    return out;
}

// --- Twist mode (twin: sweep::solve::solve_twist) ----------------------------------

// Column a of J = ∂σ/∂(ω, β) at sample j.
fn twist_column(j: u32, a: u32) -> vec3<f32> {
    let p = q[j];
    var column: vec3<f32>;
    if (a == 0u) {
        column = vec3<f32>(0.0, p.z, -p.y);
    } else if (a == 1u) {
        column = vec3<f32>(-p.z, 0.0, p.x);
    } else if (a == 2u) {
        column = vec3<f32>(p.y, -p.x, 0.0);
    } else {
        column = -params.free_dirs[a - 3u].xyz;
    }
    return column - n[j] * dot(column, n[j]);
}

fn twist_velocity(x: ptr<function, array<f32, 6>>) -> vec3<f32> {
    var v = vec3<f32>(0.0);
    for (var k = 0u; k < params.free_count; k = k + 1u) {
        v = v + params.free_dirs[k].xyz * (*x)[3u + k];
    }
    return v;
}

fn twist_slip(j: u32, omega: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let relative = (u[j] - v) - cross(omega, q[j]);
    return relative - n[j] * dot(relative, n[j]);
}

fn twist_power(x: ptr<function, array<f32, 6>>, eps: f32) -> f32 {
    let omega = vec3<f32>((*x)[0], (*x)[1], (*x)[2]);
    let v = twist_velocity(x);
    var total = 0.0;
    for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
        let sigma = twist_slip(j, omega, v);
        total = total + c[j] * sqrt(dot(sigma, sigma) + eps * eps);
    }
    return total;
}

// h x = r for symmetric positive definite h (dim×dim, row stride 6), by Cholesky; zero if
// h is not positive definite.
fn cholesky_solve(h: ptr<function, array<f32, 36>>, r: ptr<function, array<f32, 6>>, dim: u32) -> array<f32, 6> {
    var l: array<f32, 36>;
    var x: array<f32, 6>;
    for (var i = 0u; i < dim; i = i + 1u) {
        for (var j = 0u; j <= i; j = j + 1u) {
            var sum = (*h)[i * 6u + j];
            for (var k = 0u; k < j; k = k + 1u) {
                sum = sum - l[i * 6u + k] * l[j * 6u + k];
            }
            if (i == j) {
                if (sum <= 0.0) {
                    return array<f32, 6>(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
                }
                l[i * 6u + i] = sqrt(sum);
            } else {
                l[i * 6u + j] = sum / l[j * 6u + j];
            }
        }
    }
    var y: array<f32, 6>;
    for (var i = 0u; i < dim; i = i + 1u) {
        var sum = (*r)[i];
        for (var k = 0u; k < i; k = k + 1u) {
            sum = sum - l[i * 6u + k] * y[k];
        }
        y[i] = sum / l[i * 6u + i];
    }
    for (var back = 0u; back < dim; back = back + 1u) {
        let i = dim - 1u - back;
        var sum = y[i];
        for (var k = i + 1u; k < dim; k = k + 1u) {
            sum = sum - l[k * 6u + i] * x[k];
        }
        x[i] = sum / l[i * 6u + i];
    }
    return x;
}

// |d| with translations measured against the largest lever (rad/s).
fn twist_scaled(d: ptr<function, array<f32, 6>>, dim: u32, radius: f32) -> f32 {
    var total = 0.0;
    for (var i = 0u; i < dim; i = i + 1u) {
        var value = (*d)[i];
        if (i >= 3u) {
            value = value / radius;
        }
        total = total + value * value;
    }
    return sqrt(total);
}

struct TwistOutcome {
    omega: vec3<f32>,
    velocity: vec3<f32>,
    iterations: u32,
    converged: bool,
}

fn solve_twist(setup: Setup, max_speed: f32) -> TwistOutcome {
    var out = TwistOutcome(vec3<f32>(0.0), vec3<f32>(0.0), 0u, false);
    if (max_speed == 0.0) {
        out.converged = true;
        return out;
    }
    let dim = 3u + params.free_count;
    var force_scale = 0.0;
    for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
        force_scale = force_scale + c[j];
    }
    let final_eps = SMOOTHING_REL * max_speed;
    var eps = CONTINUATION_START_REL * max_speed;
    let floor_rad_s = OMEGA_FLOOR_REL * max_speed / setup.max_radius_mm;
    let start = paper_first_iterate();
    var x = array<f32, 6>(start.x, start.y, start.z, 0.0, 0.0, 0.0);
    var power = twist_power(&x, eps);
    var iterations = 0u;
    var converged = false;
    loop {
        if (iterations >= DISSIPATION_MAX_ITERATIONS) {
            break;
        }
        iterations = iterations + 1u;
        let omega = vec3<f32>(x[0], x[1], x[2]);
        let v = twist_velocity(&x);
        var h: array<f32, 36>;
        var g: array<f32, 6>;
        var trace = 0.0;
        for (var j = 0u; j < SAMPLE_COUNT; j = j + 1u) {
            let sigma = twist_slip(j, omega, v);
            let s2 = dot(sigma, sigma) + eps * eps;
            let k = c[j] / sqrt(s2);
            var columns: array<vec3<f32>, 6>;
            var jts: array<f32, 6>;
            for (var a = 0u; a < dim; a = a + 1u) {
                columns[a] = twist_column(j, a);
                jts[a] = dot(columns[a], sigma);
                g[a] = g[a] + k * jts[a];
                trace = trace + k * dot(columns[a], columns[a]);
            }
            for (var a = 0u; a < dim; a = a + 1u) {
                for (var b = 0u; b < dim; b = b + 1u) {
                    h[a * 6u + b] = h[a * 6u + b] + k * (dot(columns[a], columns[b]) - jts[a] * jts[b] / s2);
                }
            }
        }
        let torque = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        var force_sq = 0.0;
        for (var i = 3u; i < dim; i = i + 1u) {
            force_sq = force_sq + g[i] * g[i];
        }
        let last_stage = eps <= final_eps;
        if (last_stage && torque <= RESIDUAL_TOLERANCE * setup.lever_n_mm && sqrt(force_sq) <= RESIDUAL_TOLERANCE * force_scale) {
            converged = true;
            break;
        }
        for (var i = 0u; i < dim; i = i + 1u) {
            h[i * 6u + i] = h[i * 6u + i] + REGULARISATION * trace;
        }
        var neg_g: array<f32, 6>;
        for (var i = 0u; i < 6u; i = i + 1u) {
            neg_g[i] = -g[i];
        }
        var direction = cholesky_solve(&h, &neg_g, dim);
        var slope = 0.0;
        for (var i = 0u; i < dim; i = i + 1u) {
            slope = slope + g[i] * direction[i];
        }
        var step = 1.0;
        var accepted = false;
        for (var halving = 0u; halving < LINE_SEARCH_HALVINGS; halving = halving + 1u) {
            var trial = x;
            for (var i = 0u; i < dim; i = i + 1u) {
                trial[i] = trial[i] + direction[i] * step;
            }
            let trial_power = twist_power(&trial, eps);
            if (trial_power <= power + LINE_SEARCH_ARMIJO * step * slope) {
                power = trial_power;
                accepted = true;
                break;
            }
            step = step * 0.5;
        }
        var stage_done = true;
        if (accepted) {
            var delta: array<f32, 6>;
            for (var i = 0u; i < dim; i = i + 1u) {
                delta[i] = direction[i] * step;
                x[i] = x[i] + delta[i];
            }
            var tolerance = CONTINUATION_STAGE_TOLERANCE;
            if (last_stage) {
                tolerance = STEP_TOLERANCE;
            }
            stage_done = twist_scaled(&delta, dim, setup.max_radius_mm) <= tolerance * max(twist_scaled(&x, dim, setup.max_radius_mm), floor_rad_s);
        }
        if (stage_done) {
            if (last_stage) {
                converged = true;
                break;
            }
            eps = max(final_eps, eps * CONTINUATION_FACTOR);
            power = twist_power(&x, eps);
        }
    }
    out.omega = vec3<f32>(x[0], x[1], x[2]);
    out.velocity = twist_velocity(&x);
    out.iterations = iterations;
    out.converged = converged;
    return out;
}

// Twist mode: bins ±v̂ by |v| and counts pure translations (|ω| max|q| at most
// PURE_TRANSLATION_REL |v|, |v| above the floor); twin: sweep::coverage::record_translation.
fn record_translation(setup_local: u32, setup: Setup, omega: vec3<f32>, velocity: vec3<f32>) {
    let speed = length(velocity);
    let floor_mm_s = setup.stall_rad_s * setup.max_radius_mm;
    if (speed < floor_mm_s || speed == 0.0) {
        return;
    }
    let bits = bitcast<u32>(speed);
    let direction = velocity / speed;
    let base = setup_local * params.pixel_count;
    atomicMax(&translation_bits[base + healpix_pixel(params.nside, direction)], bits);
    atomicMax(&translation_bits[base + healpix_pixel(params.nside, -direction)], bits);
    if (length(omega) * setup.max_radius_mm <= PURE_TRANSLATION_REL * speed) {
        let stat = setup_local * STATS_PER_SETUP;
        atomicAdd(&stats[stat + STAT_PURE_TRANSLATIONS], 1u);
        atomicMax(&stats[stat + STAT_PURE_TRANSLATION_SPEED_MAX], bits);
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    // This dispatch solves the part [part_start, part_start + part_count) of the chunk.
    let local = params.part_start + gid.x;
    if (gid.x >= params.part_count || local >= params.eval_count) {
        return;
    }
    let group_first = params.part_start + wid.x * WORKGROUP_SIZE;
    // The setup comes from the workgroup (uniform), the sample from the invocation.
    var setup_local: u32;
    var sample: u32;
    if (params.list_mode != 0u) {
        setup_local = level_list[3u * (params.eval_start + group_first)];
        sample = level_list[3u * (params.eval_start + local) + 1u];
        if (sample == 0xffffffffu) {
            evals[local] = Eval(vec3<f32>(0.0), 0.0, 0.0, 0.0, 0u, 0u);
            return;
        }
    } else {
        setup_local = udiv(params.eval_start + group_first, params.setup_stride);
        sample = umod(params.eval_start + local, params.setup_stride);
        if (sample >= params.samples_per_setup) {
            evals[local] = Eval(vec3<f32>(0.0), 0.0, 0.0, 0.0, 0u, 0u);
            return;
        }
    }
    let setup = load_setup(setup_local);
    let max_speed = load_samples(setup, sample);
    var outcome: Outcome;
    var velocity = vec3<f32>(0.0);
    if (params.model == MODEL_PAPER) {
        outcome = solve_paper(setup, max_speed);
    } else if (TWIST) {
        let twist = solve_twist(setup, max_speed);
        outcome = Outcome(twist.omega, twist.iterations, twist.converged, 0.0);
        velocity = twist.velocity;
        record_translation(setup_local, setup, twist.omega, twist.velocity);
    } else {
        var start = vec3<f32>(0.0);
        if (params.warm_start != 0u && params.list_mode != 0u) {
            let parent = level_list[3u * (params.eval_start + local) + 2u];
            start = warm[parent].xyz;
        }
        outcome = solve_dissipation(setup, max_speed, start);
        if (params.warm_start != 0u) {
            warm[params.warm_write_start + params.eval_start + local] = vec4<f32>(outcome.omega, 0.0);
        }
    }
    let speed = length(outcome.omega);
    var eval = Eval(vec3<f32>(0.0), 0.0, 0.0, 0.0, 0u, 0u);
    let stat = setup_local * STATS_PER_SETUP;
    if (speed >= setup.stall_rad_s && speed > 0.0) {
        let axis = outcome.omega / speed;
        let energy = frictional_power(outcome.omega, velocity) / speed;
        // The pixels at the finer nside once; the map's are their ancestors (exact).
        let fine = eval_pixel_nside(params.nside);
        let fine_plus = healpix_pixel(fine, axis);
        let fine_minus = healpix_pixel(fine, -axis);
        eval = Eval(axis, speed, energy, select(0.0, 1.0, outcome.ambiguity_deg > AMBIGUOUS_SOLVE_DEG), fine_plus, fine_minus);
        let bits = bitcast<u32>(speed);
        let base = setup_local * params.pixel_count;
        let pixel_plus = base + ancestor(fine_plus, fine, params.nside);
        let pixel_minus = base + ancestor(fine_minus, fine, params.nside);
        atomicMax(&map_bits[pixel_plus], bits);
        atomicMax(&map_bits[pixel_minus], bits);
        let key = energy_key(energy);
        atomicMax(&energy_keys[pixel_plus], key);
        atomicMax(&energy_keys[pixel_minus], key);
        if (outcome.ambiguity_deg <= AMBIGUOUS_SOLVE_DEG) {
            atomicMax(&unambiguous_bits[pixel_plus], bits);
            atomicMax(&unambiguous_bits[pixel_minus], bits);
        }
    } else {
        atomicAdd(&stats[stat + STAT_STALLED], 1u);
    }
    if (!outcome.converged) {
        atomicAdd(&stats[stat + STAT_UNCONVERGED], 1u);
    }
    atomicMax(&stats[stat + STAT_MAX_ITERATIONS], outcome.iterations);
    if (outcome.ambiguity_deg > AMBIGUOUS_SOLVE_DEG) {
        atomicAdd(&stats[stat + STAT_AMBIGUOUS], 1u);
    }
    if (loops_were_cut(params.loop_canary)) {
        atomicAdd(&stats[stat + STAT_LOOPS_CUT], 1u);
    }
    evals[local] = eval;
}
