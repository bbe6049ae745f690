// solve: one invocation per (setup, speed sample) evaluation of the chunk. Generates the
// sample's belt speeds, solves the equilibrium in f32, writes the evaluation record and
// folds |ω| into the coverage map (atomicMax on the f32 bits, for +axis and −axis).
// CPU twin: src/sweep/solve.rs (same steps, same constants).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> setups: array<Setup>;
@group(0) @binding(2) var<storage, read> samples: array<Sample>;
@group(0) @binding(3) var<storage, read> max_speeds: array<f32>;
@group(0) @binding(4) var<storage, read_write> evals: array<Eval>;
@group(0) @binding(5) var<storage, read_write> map_bits: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read_write> stats: array<atomic<u32>>;

var<private> speeds: array<f32, MAX_RINGS>;

struct Outcome {
    omega: vec3<f32>,
    iterations: u32,
    converged: bool,
}

fn fill_speeds(setup: Setup, sample: u32) {
    let rings = setup.ring_count;
    let face = random_bits(params.seed_lo, params.seed_hi, setup.setup_index, sample, 0u) % (2u * rings);
    for (var i = 0u; i < rings; i = i + 1u) {
        let max_speed = max_speeds[setup.ring_start + i];
        if (i == face / 2u) {
            if (face % 2u == 0u) {
                speeds[i] = max_speed;
            } else {
                speeds[i] = -max_speed;
            }
        } else {
            let u = random_unit(random_bits(params.seed_lo, params.seed_hi, setup.setup_index, sample, i + 1u));
            speeds[i] = (2.0 * u - 1.0) * max_speed;
        }
    }
}

fn slip(s: Sample, omega: vec3<f32>) -> vec3<f32> {
    let u = s.belt_dir * speeds[s.ring];
    let relative = u - cross(omega, s.point_mm);
    return relative - s.normal * dot(relative, s.normal);
}

fn smoothed_power(setup: Setup, omega: vec3<f32>, eps: f32) -> f32 {
    var total = 0.0;
    for (var j = 0u; j < setup.sample_count; j = j + 1u) {
        let s = samples[setup.sample_start + j];
        let sigma = slip(s, omega);
        total = total + s.weight_n * sqrt(dot(sigma, sigma) + eps * eps);
    }
    return total;
}

fn power_gradient(setup: Setup, omega: vec3<f32>, eps: f32) -> vec3<f32> {
    var g = vec3<f32>(0.0);
    for (var j = 0u; j < setup.sample_count; j = j + 1u) {
        let s = samples[setup.sample_start + j];
        let sigma = slip(s, omega);
        let k = s.weight_n / sqrt(dot(sigma, sigma) + eps * eps);
        g = g + cross(sigma, s.point_mm) * k;
    }
    return g;
}

fn max_belt_speed(setup: Setup) -> f32 {
    var m = 0.0;
    for (var i = 0u; i < setup.ring_count; i = i + 1u) {
        m = max(m, abs(speeds[i]));
    }
    return m;
}

// [a b c; b d e; c e f] x = r by cofactors.
fn solve_symmetric(a: f32, b: f32, c: f32, d: f32, e: f32, f: f32, r: vec3<f32>) -> vec3<f32> {
    let c00 = d * f - e * e;
    let c01 = c * e - b * f;
    let c02 = b * e - c * d;
    let c11 = a * f - c * c;
    let c12 = b * c - a * e;
    let c22 = a * d - b * b;
    let det = a * c00 + b * c01 + c * c02;
    if (det == 0.0) {
        return vec3<f32>(0.0);
    }
    return vec3<f32>(
        c00 * r.x + c01 * r.y + c02 * r.z,
        c01 * r.x + c11 * r.y + c12 * r.z,
        c02 * r.x + c12 * r.y + c22 * r.z,
    ) / det;
}

// Newton on the smoothed power with continuation in ε; twin: sweep::solve::solve_dissipation.
fn solve_dissipation(setup: Setup) -> Outcome {
    var out = Outcome(vec3<f32>(0.0), 0u, false);
    let max_speed = max_belt_speed(setup);
    if (max_speed == 0.0) {
        out.converged = true;
        return out;
    }
    let final_eps = SMOOTHING_REL * max_speed;
    var eps = CONTINUATION_START_REL * max_speed;
    let floor_rad_s = OMEGA_FLOOR_REL * max_speed / setup.max_radius_mm;
    var omega = vec3<f32>(0.0);
    var power = smoothed_power(setup, omega, eps);
    var iterations = 0u;
    var converged = false;
    loop {
        if (iterations >= DISSIPATION_MAX_ITERATIONS) {
            break;
        }
        iterations = iterations + 1u;
        var h0 = 0.0; var h1 = 0.0; var h2 = 0.0; var h3 = 0.0; var h4 = 0.0; var h5 = 0.0;
        var g = vec3<f32>(0.0);
        var trace = 0.0;
        for (var j = 0u; j < setup.sample_count; j = j + 1u) {
            let s = samples[setup.sample_start + j];
            let sigma = slip(s, omega);
            let s2 = dot(sigma, sigma) + eps * eps;
            let k = s.weight_n / sqrt(s2);
            let t = cross(sigma, s.point_mm);
            let kt = k / s2;
            h0 = h0 + (k * s.gram_diag.x - kt * t.x * t.x);
            h1 = h1 + (k * s.gram_off.x - kt * t.x * t.y);
            h2 = h2 + (k * s.gram_off.y - kt * t.x * t.z);
            h3 = h3 + (k * s.gram_diag.y - kt * t.y * t.y);
            h4 = h4 + (k * s.gram_off.z - kt * t.y * t.z);
            h5 = h5 + (k * s.gram_diag.z - kt * t.z * t.z);
            g = g + t * k;
            trace = trace + k * (s.gram_diag.x + s.gram_diag.y + s.gram_diag.z);
        }
        let last_stage = eps <= final_eps;
        if (last_stage && length(g) <= RESIDUAL_TOLERANCE * setup.lever_n_mm) {
            converged = true;
            break;
        }
        let lambda = REGULARISATION * trace;
        let direction = -solve_symmetric(h0 + lambda, h1, h2, h3 + lambda, h4, h5 + lambda, g);
        let slope = dot(g, direction);
        var step = 1.0;
        var accepted = false;
        for (var halving = 0u; halving < LINE_SEARCH_HALVINGS; halving = halving + 1u) {
            let trial = omega + direction * step;
            let trial_power = smoothed_power(setup, trial, eps);
            let decreases = trial_power <= power + LINE_SEARCH_ARMIJO * step * slope;
            let within_rounding = trial_power <= power * (1.0 + POWER_ROUNDING_REL);
            var better = decreases;
            if (!better && within_rounding) {
                let gt = power_gradient(setup, trial, eps);
                better = dot(gt, gt) < dot(g, g);
            }
            if (better) {
                power = trial_power;
                accepted = true;
                break;
            }
            step = step * 0.5;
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
            power = smoothed_power(setup, omega, eps);
        }
    }
    out.omega = omega;
    out.iterations = iterations;
    out.converged = converged;
    return out;
}

fn solve_paper(setup: Setup) -> Outcome {
    var out = Outcome(vec3<f32>(0.0), 0u, false);
    let max_speed = max_belt_speed(setup);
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
        for (var j = 0u; j < setup.sample_count; j = j + 1u) {
            let s = samples[setup.sample_start + j];
            let speed = speeds[s.ring];
            let relative = s.belt_dir * speed - cross(omega, s.point_mm);
            let w = s.radius_mm * s.weight_n / sqrt(dot(relative, relative) + eps * eps);
            sum = sum + s.alone_per_speed * (speed * w);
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

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let local = gid.x;
    if (local >= params.eval_count) {
        return;
    }
    let e = params.eval_start + local;
    let setup_local = e / params.samples_per_setup;
    let sample = e % params.samples_per_setup;
    let setup = setups[setup_local];
    fill_speeds(setup, sample);
    var outcome: Outcome;
    if (params.model == MODEL_PAPER) {
        outcome = solve_paper(setup);
    } else {
        outcome = solve_dissipation(setup);
    }
    let speed = length(outcome.omega);
    var eval = Eval(vec3<f32>(0.0), 0.0);
    let stat = setup_local * STATS_PER_SETUP;
    if (speed >= setup.stall_rad_s && speed > 0.0) {
        let axis = outcome.omega / speed;
        eval = Eval(axis, speed);
        let bits = bitcast<u32>(speed);
        let base = setup_local * params.pixel_count;
        atomicMax(&map_bits[base + healpix_pixel(params.nside, axis)], bits);
        atomicMax(&map_bits[base + healpix_pixel(params.nside, -axis)], bits);
    } else {
        atomicAdd(&stats[stat], 1u);
    }
    if (!outcome.converged) {
        atomicAdd(&stats[stat + 1u], 1u);
    }
    atomicMax(&stats[stat + 2u], outcome.iterations);
    evals[local] = eval;
}
