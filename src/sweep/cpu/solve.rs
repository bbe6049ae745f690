//! CPU twin of `shaders/solve.wgsl`: the f32 equilibrium solve of one (setup, speed
//! sample) evaluation, step for step as the shader does it, and its binning of twist
//! mode's translations. The f64 reference in `model::equilibrium` is what both are checked
//! against; this twin is what the GPU is checked against and the fallback without one.

use glam::Vec3;

use crate::healpix::vec_to_pixel_nest;
use crate::sweep::kernel_types::*;

/// PCG hash (O'Neill; "Hash Functions for GPU Rendering", Jarzynski & Olano 2020).
pub fn pcg_hash(v: u32) -> u32 {
    let state = v.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277_803_737);
    (word >> 22) ^ word
}

/// 32 random bits for (seed, setup, sample, dim).
pub fn random_bits(params: &GpuParams, setup_index: u32, sample: u32, dim: u32) -> u32 {
    pcg_hash(
        params.seed_lo
            ^ pcg_hash(params.seed_hi ^ pcg_hash(setup_index ^ pcg_hash(sample ^ pcg_hash(dim)))),
    )
}

/// Uniform in [0, 1), exact in f32 (24 bits).
pub fn random_unit(bits: u32) -> f32 {
    (bits >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Belt speeds of speed sample `sample` of a setup: a point on the surface of the box
/// |s_i| ≤ max_i. With a speed grid (`params.grid_m` > 0) the centre of grid cell
/// `sample` ([`crate::sweep::speed_grid`]); otherwise uniform over the 2R faces in normalised
/// coordinates: one ring (chosen with its sign) at full speed, every other ring uniform
/// in [−max_i, max_i).
pub fn speed_vector(
    params: &GpuParams,
    setup: &GpuSetup,
    max_speeds_mm_s: &[f32],
    sample: u32,
) -> [f32; MAX_RINGS] {
    let rings = setup.ring_count;
    let mut speeds = [0.0f32; MAX_RINGS];
    if params.grid_m > 0 {
        let grid = crate::sweep::speed_grid::SpeedGrid {
            rings,
            m: params.grid_m,
            max_level: params.grid_max_level,
        };
        let unit = grid.unit_speeds(sample);
        for i in 0..rings as usize {
            speeds[i] = unit[i] * max_speeds_mm_s[i];
        }
        return speeds;
    }
    let face = random_bits(params, setup.setup_index, sample, 0) % (2 * rings);
    for i in 0..rings {
        let max = max_speeds_mm_s[i as usize];
        speeds[i as usize] = if i == face / 2 {
            if face.is_multiple_of(2) { max } else { -max }
        } else {
            let u = random_unit(random_bits(params, setup.setup_index, sample, i + 1));
            (2.0 * u - 1.0) * max
        };
    }
    speeds
}

/// Outcome of one f32 solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveOutcome {
    /// ω (rad/s).
    pub omega_rad_s: Vec3,
    /// Iterations taken.
    pub iterations: u32,
    /// Whether a stopping criterion was met before the cap.
    pub converged: bool,
    /// Translation velocity v (mm/s; twist mode, zero otherwise).
    pub velocity_mm_s: Vec3,
    /// How far apart the axes of equally good motions are (degrees; 0 when unique or not
    /// checked, 180 when unbounded), from [`least_power_set`].
    pub ambiguity_deg: f32,
}

fn v3(a: [f32; 3]) -> Vec3 {
    Vec3::from_array(a)
}

fn belt_velocity(sample: &GpuSample, speeds: &[f32; MAX_RINGS]) -> Vec3 {
    v3(sample.belt_dir) * speeds[sample.ring as usize]
}

fn slip(sample: &GpuSample, u: Vec3, omega: Vec3) -> Vec3 {
    let n = v3(sample.normal);
    let relative = u - omega.cross(v3(sample.point_mm));
    relative - n * relative.dot(n)
}

/// The frictional power Σ c |σ| (hard Coulomb friction, N·mm/s = mW; MODEL.md §8) of the
/// motion (ω, v), v = 0 outside twist mode. Twin of `frictional_power` in solve.wgsl.
pub fn frictional_power(
    samples: &[GpuSample],
    speeds: &[f32; MAX_RINGS],
    omega: Vec3,
    velocity_mm_s: Vec3,
) -> f32 {
    let mut total = 0.0;
    for s in samples {
        let sigma = slip(s, belt_velocity(s, speeds) - velocity_mm_s, omega);
        total += s.weight_n * sigma.length();
    }
    total
}

fn smoothed_power(samples: &[GpuSample], speeds: &[f32; MAX_RINGS], omega: Vec3, eps: f32) -> f32 {
    let mut total = 0.0;
    for s in samples {
        let sigma = slip(s, belt_velocity(s, speeds), omega);
        total += s.weight_n * (sigma.length_squared() + eps * eps).sqrt();
    }
    total
}

/// Σ k σ × q, the gradient of the smoothed power (minus the net friction torque).
fn power_gradient(samples: &[GpuSample], speeds: &[f32; MAX_RINGS], omega: Vec3, eps: f32) -> Vec3 {
    let mut g = Vec3::ZERO;
    for s in samples {
        let sigma = slip(s, belt_velocity(s, speeds), omega);
        let k = s.weight_n / (sigma.length_squared() + eps * eps).sqrt();
        g += sigma.cross(v3(s.point_mm)) * k;
    }
    g
}

/// Solves the symmetric system [a b c; b d e; c e f] x = r by cofactors.
fn solve_symmetric(m: [f32; 6], r: Vec3) -> Vec3 {
    let [a, b, c, d, e, f] = m;
    let c00 = d * f - e * e;
    let c01 = c * e - b * f;
    let c02 = b * e - c * d;
    let c11 = a * f - c * c;
    let c12 = b * c - a * e;
    let c22 = a * d - b * b;
    let det = a * c00 + b * c01 + c * c02;
    if det == 0.0 {
        return Vec3::ZERO;
    }
    Vec3::new(
        c00 * r.x + c01 * r.y + c02 * r.z,
        c01 * r.x + c11 * r.y + c12 * r.z,
        c02 * r.x + c12 * r.y + c22 * r.z,
    ) / det
}

/// Sample `s`'s part of the Newton system at ω: k = c / sqrt(|σ|² + ε²), k / s² and
/// t = σ × q, and its Hessian term k G − (k / s²) t tᵀ as (xx, xy, xz, yy, yz, zz). Its
/// gradient is k t and its part of the IRLS trace k tr(G). Twin of `friction_term` in
/// solve.wgsl.
struct FrictionTerm {
    k: f32,
    k_per_s2: f32,
    t: Vec3,
    hessian: [f32; 6],
}

fn friction_term(s: &GpuSample, speeds: &[f32; MAX_RINGS], omega: Vec3, eps: f32) -> FrictionTerm {
    let sigma = slip(s, belt_velocity(s, speeds), omega);
    let s2 = sigma.length_squared() + eps * eps;
    let k = s.weight_n / s2.sqrt();
    let t = sigma.cross(v3(s.point_mm));
    let kt = k / s2;
    FrictionTerm {
        k,
        k_per_s2: kt,
        t,
        hessian: [
            k * s.gram_diag[0] - kt * t.x * t.x,
            k * s.gram_off[0] - kt * t.x * t.y,
            k * s.gram_off[1] - kt * t.x * t.z,
            k * s.gram_diag[1] - kt * t.y * t.y,
            k * s.gram_off[2] - kt * t.y * t.z,
            k * s.gram_diag[2] - kt * t.z * t.z,
        ],
    }
}

/// tr(G) of sample `s`.
fn gram_trace(s: &GpuSample) -> f32 {
    s.gram_diag[0] + s.gram_diag[1] + s.gram_diag[2]
}

/// `sum += term`, element by element.
fn add_hessian(sum: &mut [f32; 6], term: &[f32; 6]) {
    for (total, part) in sum.iter_mut().zip(term) {
        *total += part;
    }
}

/// The sample whose smoothed friction is stiffest, largest k = c / sqrt(|σ|² + ε²): the
/// one nearest to sticking. Twin of `most_stuck` in solve.wgsl.
fn most_stuck(samples: &[GpuSample], speeds: &[f32; MAX_RINGS], omega: Vec3, eps: f32) -> usize {
    let mut stuck = 0;
    let mut stiffest = -1.0f32;
    for (j, s) in samples.iter().enumerate() {
        let sigma = slip(s, belt_velocity(s, speeds), omega);
        let k = s.weight_n / (sigma.length_squared() + eps * eps).sqrt();
        if k > stiffest {
            stiffest = k;
            stuck = j;
        }
    }
    stuck
}

/// H⁻¹ g for the Newton step, H = Σ k (G − t tᵀ / s²) + λ tr(A) I, with the term of the
/// most stuck sample (`most_stuck`) kept apart. A sticking contact's term is of order
/// c |q|² / ε, so in f32 its rounding swamps the other contacts' curvature along the one
/// direction it does not stiffen: turning about its own point, ẑ = q̂ (G q = 0 and
/// t · q = 0 exactly). The plain Newton step along that line is then far too short and
/// the solve crawls (measured on the point-contact tilt sweep: 11 % of the refinement
/// solves ran into the iteration cap, some 44° from the f64 answer). So the system is
/// solved in the frame (ẑ, e₁, e₂), where the stuck term lives in the (e₁, e₂) block
/// only, by the Schur complement on ẑ. The regularisation is λ tr(A) on the (e₁, e₂)
/// block and λ tr(A of the other samples) along ẑ, the scale of the curvature there
/// (`trace`: tr(A) of all). While the stuck term outweighs the others less than
/// STUCK_SPLIT_RATIO times, f32 keeps their curvature and the plain solve in the world
/// frame is taken. `solve_dissipation` calls this only for point contacts (patches do not
/// crawl: none of the tilt sweep's patch solves reached the cap) and after
/// SPLIT_AFTER_ITERATIONS of the last stage: it costs two more passes over the samples.
/// Twin of `split_newton_solve` in solve.wgsl.
fn split_newton_solve(
    samples: &[GpuSample],
    speeds: &[f32; MAX_RINGS],
    omega: Vec3,
    eps: f32,
    g: Vec3,
    trace: f32,
) -> Vec3 {
    let stuck_index = most_stuck(samples, speeds, omega, eps);
    // The Hessian and IRLS trace of the other samples.
    let mut rest = [0.0f32; 6];
    let mut trace_rest = 0.0;
    for (j, s) in samples.iter().enumerate() {
        if j == stuck_index {
            continue;
        }
        let term = friction_term(s, speeds, omega, eps);
        add_hessian(&mut rest, &term.hessian);
        trace_rest += term.k * gram_trace(s);
    }
    let stuck = &samples[stuck_index];
    let lambda = REGULARISATION * trace;
    let q = v3(stuck.point_mm);
    let term = friction_term(stuck, speeds, omega, eps);
    let (k, kt, t) = (term.k, term.k_per_s2, term.t);
    if trace - trace_rest <= STUCK_SPLIT_RATIO * trace_rest {
        let mut h = rest;
        add_hessian(&mut h, &term.hessian);
        h[0] += lambda;
        h[3] += lambda;
        h[5] += lambda;
        return solve_symmetric(h, g);
    }
    // tr(G) > 0, so q ≠ 0.
    let q_length = q.length();
    let z = q / q_length;
    // Any unit vector ⟂ ẑ (the same choice as the shader's).
    let helper = if z.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
    let e1 = z.cross(helper).normalize();
    let e2 = z.cross(e1);
    let apply = |v: Vec3| {
        Vec3::new(
            rest[0] * v.x + rest[1] * v.y + rest[2] * v.z,
            rest[1] * v.x + rest[3] * v.y + rest[4] * v.z,
            rest[2] * v.x + rest[4] * v.y + rest[5] * v.z,
        )
    };
    let (rz, r1, r2) = (apply(z), apply(e1), apply(e2));
    // The stuck term in the (e₁, e₂) block: k (|q|² I − m mᵀ) − (k / s²) t tᵀ, m = n × q.
    let m = v3(stuck.normal).cross(q);
    let (m1, m2, t1, t2) = (m.dot(e1), m.dot(e2), t.dot(e1), t.dot(e2));
    let q2 = q_length * q_length;
    let a11 = r1.dot(e1) + k * (q2 - m1 * m1) - kt * t1 * t1 + lambda;
    let a12 = r1.dot(e2) - k * m1 * m2 - kt * t1 * t2;
    let a22 = r2.dot(e2) + k * (q2 - m2 * m2) - kt * t2 * t2 + lambda;
    let hzz = rz.dot(z) + REGULARISATION * trace_rest;
    let (hz1, hz2) = (rz.dot(e1), rz.dot(e2));
    let (gz, g1, g2) = (g.dot(z), g.dot(e1), g.dot(e2));
    let det = a11 * a22 - a12 * a12;
    if det == 0.0 {
        return Vec3::ZERO;
    }
    // A⁻¹ applied to (b1, b2), A the (e₁, e₂) block.
    let block_solve = |b1: f32, b2: f32| ((a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det);
    let (y1, y2) = block_solve(hz1, hz2);
    let (w1, w2) = block_solve(g1, g2);
    let schur = hzz - (hz1 * y1 + hz2 * y2);
    let dz = if schur > 0.0 {
        (gz - (hz1 * w1 + hz2 * w2)) / schur
    } else {
        0.0
    };
    let (d1, d2) = block_solve(g1 - hz1 * dz, g2 - hz2 * dz);
    z * dz + e1 * d1 + e2 * d2
}

fn max_belt_speed(samples: &[GpuSample], speeds: &[f32; MAX_RINGS]) -> f32 {
    samples
        .iter()
        .map(|s| speeds[s.ring as usize].abs())
        .fold(0.0, f32::max)
}

/// The cold start Σ r c ω_i / Σ r c: the paper's average with equal slips, a cheap guess
/// that is usually near the answer.
fn paper_first_iterate(samples: &[GpuSample], speeds: &[f32; MAX_RINGS]) -> Vec3 {
    let mut sum = Vec3::ZERO;
    let mut total = 0.0;
    for s in samples {
        let w = s.radius_mm * s.weight_n;
        sum += (v3(s.alone_per_speed) * speeds[s.ring as usize]) * w;
        total += w;
    }
    sum / total
}

/// Newton on the smoothed power with continuation in ε from the paper's average (a cold
/// start; the f64 reference: `model::equilibrium::solve_dissipation`).
pub fn solve_dissipation(
    samples: &[GpuSample],
    setup: &GpuSetup,
    speeds: &[f32; MAX_RINGS],
) -> SolveOutcome {
    solve_dissipation_from(samples, setup, speeds, Vec3::ZERO)
}

/// [`solve_dissipation`] from `start` instead, in the last smoothing stage (a warm start:
/// a refinement level's child from its parent's ω, which is near its own), as
/// `solve_dissipation` in solve.wgsl; `start` zero is the cold start.
pub fn solve_dissipation_from(
    samples: &[GpuSample],
    setup: &GpuSetup,
    speeds: &[f32; MAX_RINGS],
    start: Vec3,
) -> SolveOutcome {
    let max_speed = max_belt_speed(samples, speeds);
    if max_speed == 0.0 {
        return SolveOutcome {
            converged: true,
            ..Default::default()
        };
    }
    let final_eps = SMOOTHING_REL * max_speed;
    let mut eps = CONTINUATION_START_REL * max_speed;
    let floor = OMEGA_FLOOR_REL * max_speed / setup.max_radius_mm;
    let mut omega = paper_first_iterate(samples, speeds);
    let mut warm = start != Vec3::ZERO;
    if warm {
        omega = start;
        eps = final_eps;
    }
    let mut power = smoothed_power(samples, speeds, omega, eps);
    let mut iterations = 0;
    let mut converged = false;
    // Iterations of the last smoothing stage so far.
    let mut last_stage_iterations = 0;
    // The last stage's residual and power when it last made progress, and the iterations
    // since (STALL_ITERATIONS).
    let (mut stall_residual, mut stall_power, mut stalled) = (0.0f32, 0.0f32, 0u32);
    while iterations < DISSIPATION_MAX_ITERATIONS {
        iterations += 1;
        // Hessian (xx, xy, xz, yy, yz, zz), gradient, trace of the IRLS matrix.
        let mut h = [0.0f32; 6];
        let mut g = Vec3::ZERO;
        let mut trace = 0.0;
        for s in samples {
            let term = friction_term(s, speeds, omega, eps);
            add_hessian(&mut h, &term.hessian);
            g += term.t * term.k;
            trace += term.k * gram_trace(s);
        }
        let last_stage = eps <= final_eps;
        if last_stage && g.length() <= RESIDUAL_TOLERANCE * setup.lever_n_mm {
            converged = true;
            break;
        }
        if last_stage {
            last_stage_iterations += 1;
            let residual = g.length();
            let progress =
                residual < 0.5 * stall_residual || power < stall_power * (1.0 - POWER_ROUNDING_REL);
            if last_stage_iterations == 1 || progress {
                (stall_residual, stall_power, stalled) = (residual, power, 0);
            } else {
                stalled += 1;
                if stalled >= STALL_ITERATIONS {
                    // The f32 floor: the steps jitter at the answer.
                    converged = true;
                    break;
                }
            }
        }
        let lambda = REGULARISATION * trace;
        // Point contacts only (one sample per ring), as the shader's POINT_CONTACTS.
        let point_contacts = setup.sample_count == setup.ring_count;
        let direction = if point_contacts && last_stage_iterations > SPLIT_AFTER_ITERATIONS {
            -split_newton_solve(samples, speeds, omega, eps, g, trace)
        } else {
            h[0] += lambda;
            h[3] += lambda;
            h[5] += lambda;
            -solve_symmetric(h, g)
        };
        let slope = g.dot(direction);
        let mut step = 1.0;
        let mut accepted = false;
        for _ in 0..LINE_SEARCH_HALVINGS {
            let trial = omega + direction * step;
            let trial_power = smoothed_power(samples, speeds, trial, eps);
            let decreases = trial_power <= power + LINE_SEARCH_ARMIJO * step * slope;
            let within_rounding = trial_power <= power * (1.0 + POWER_ROUNDING_REL);
            if decreases
                || (within_rounding
                    && power_gradient(samples, speeds, trial, eps).length_squared()
                        < g.length_squared())
            {
                power = trial_power;
                accepted = true;
                break;
            }
            step *= 0.5;
        }
        if warm && !accepted {
            // A warm solve whose line search fails: at the final ε the smoothed power can
            // be flat in f32 far from the answer (a ring slipping fast beside slow ones),
            // and a step from the parent's ω may land there and stay. Start again, cold
            // (the continuation's stages smooth that flatness away).
            warm = false;
            omega = paper_first_iterate(samples, speeds);
            eps = CONTINUATION_START_REL * max_speed;
            power = smoothed_power(samples, speeds, omega, eps);
            last_stage_iterations = 0;
            continue;
        }
        let mut stage_done = true;
        if accepted {
            let delta = direction * step;
            omega += delta;
            let tolerance = if last_stage {
                STEP_TOLERANCE
            } else {
                CONTINUATION_STAGE_TOLERANCE
            };
            stage_done = delta.length() <= tolerance * omega.length().max(floor);
        }
        if stage_done {
            if last_stage {
                converged = true;
                break;
            }
            eps = final_eps.max(eps * CONTINUATION_FACTOR);
            power = smoothed_power(samples, speeds, omega, eps);
        }
    }
    let (omega, ambiguity_deg) = least_power_set(samples, speeds, omega, max_speed);
    SolveOutcome {
        omega_rad_s: omega,
        iterations,
        converged,
        velocity_mm_s: Vec3::ZERO,
        ambiguity_deg,
    }
}

/// Smallest eigenvalue of a positive semi-definite [a b c; b d e; c e f] when it is much
/// smaller than the others: det / (sum of the principal 2×2 minors), as
/// `small_eigenvalue` in solve.wgsl (no trigonometry, so GPU and CPU round alike).
fn small_eigenvalue(rows: [Vec3; 3]) -> f32 {
    let det = rows[0].dot(rows[1].cross(rows[2]));
    let minors = rows[0].x * rows[1].y - rows[0].y * rows[1].x + rows[0].x * rows[2].z
        - rows[0].z * rows[2].x
        + rows[1].y * rows[2].z
        - rows[1].z * rows[2].y;
    if minors > 0.0 { det / minors } else { 0.0 }
}

/// The uniqueness check of a rotation-mode solve, as `least_power_set` in solve.wgsl: a
/// closed-form version of `model::minimiser_set::measure` (MODEL.md §2, "Uniqueness").
///
/// Along a direction d in which the least-power set extends, each slipping sample's slip
/// changes parallel to itself and each sticking sample's not at all: d spans the null
/// space of M = Σ_slipping r rᵀ + Σ_sticking G / |q|², r = ((n × σ̂) × q) / |q|. Along d,
/// |σ_j(t)| = |σ_j| + t σ̂_j·(q_j × d) until a slip reaches zero: the ends. Returns the
/// midpoint of the ends (the reported answer; `omega` when unique) and the angle between
/// their axes (0 when unique, 180 when a free spin leaves the set unbounded).
pub fn least_power_set(
    samples: &[GpuSample],
    speeds: &[f32; MAX_RINGS],
    omega: Vec3,
    max_speed: f32,
) -> (Vec3, f32) {
    let slipping = AMBIGUITY_SLIP_REL * max_speed;
    let mut m = [0.0f32; 6];
    for s in samples {
        let sigma = slip(s, belt_velocity(s, speeds), omega);
        let slip_mm_s = sigma.length();
        if slip_mm_s > slipping {
            let r = v3(s.normal).cross(sigma / slip_mm_s).cross(v3(s.point_mm)) / s.radius_mm;
            m[0] += r.x * r.x;
            m[1] += r.x * r.y;
            m[2] += r.x * r.z;
            m[3] += r.y * r.y;
            m[4] += r.y * r.z;
            m[5] += r.z * r.z;
        } else {
            let scale = 1.0 / (s.radius_mm * s.radius_mm);
            m[0] += s.gram_diag[0] * scale;
            m[1] += s.gram_off[0] * scale;
            m[2] += s.gram_off[1] * scale;
            m[3] += s.gram_diag[1] * scale;
            m[4] += s.gram_off[2] * scale;
            m[5] += s.gram_diag[2] * scale;
        }
    }
    let trace = m[0] + m[3] + m[5];
    let rows = [
        Vec3::new(m[0], m[1], m[2]),
        Vec3::new(m[1], m[3], m[4]),
        Vec3::new(m[2], m[4], m[5]),
    ];
    if trace == 0.0 || small_eigenvalue(rows) > AMBIGUITY_EIGENVALUE_REL * trace {
        return (omega, 0.0);
    }
    // The null direction: the largest cross product of two rows (a column of adj M).
    let mut d = rows[0].cross(rows[1]);
    for candidate in [rows[0].cross(rows[2]), rows[1].cross(rows[2])] {
        if candidate.length_squared() > d.length_squared() {
            d = candidate;
        }
    }
    // A null space of two or more dimensions (one slipping sample) is no segment.
    if d.length() <= AMBIGUITY_NULL_REL * trace * trace {
        return (omega, 0.0);
    }
    let d = d.normalize();
    let mut forward = AMBIGUITY_NO_END;
    let mut backward = AMBIGUITY_NO_END;
    for s in samples {
        let sigma = slip(s, belt_velocity(s, speeds), omega);
        let slip_mm_s = sigma.length();
        if slip_mm_s > slipping {
            let rate = sigma.dot(v3(s.point_mm).cross(d)) / slip_mm_s;
            if rate < -AMBIGUITY_SLOPE_REL * s.radius_mm {
                forward = forward.min(slip_mm_s / -rate);
            } else if rate > AMBIGUITY_SLOPE_REL * s.radius_mm {
                backward = backward.min(slip_mm_s / rate);
            }
        }
    }
    if forward == AMBIGUITY_NO_END || backward == AMBIGUITY_NO_END {
        return (omega, 180.0);
    }
    let ahead = omega + d * forward;
    let behind = omega - d * backward;
    let angle_deg = ahead
        .cross(behind)
        .length()
        .atan2(ahead.dot(behind))
        .to_degrees();
    ((ahead + behind) * 0.5, angle_deg)
}

/// The paper's fixed point, as `solve_paper` in solve.wgsl.
pub fn solve_paper(
    samples: &[GpuSample],
    setup: &GpuSetup,
    speeds: &[f32; MAX_RINGS],
) -> SolveOutcome {
    let max_speed = max_belt_speed(samples, speeds);
    if max_speed == 0.0 {
        return SolveOutcome {
            converged: true,
            ..Default::default()
        };
    }
    let eps = SMOOTHING_REL * max_speed;
    let floor = OMEGA_FLOOR_REL * max_speed / setup.max_radius_mm;
    let mut omega = Vec3::ZERO;
    let mut iterations = 0;
    let mut converged = false;
    let mut previous_step = 0.0f32;
    while iterations < PAPER_MAX_ITERATIONS {
        iterations += 1;
        let mut sum = Vec3::ZERO;
        let mut total = 0.0;
        for s in samples {
            let speed = speeds[s.ring as usize];
            let relative = v3(s.belt_dir) * speed - omega.cross(v3(s.point_mm));
            let w = s.radius_mm * s.weight_n / (relative.length_squared() + eps * eps).sqrt();
            // Same association as the shader: (ω_i per speed · speed) · w.
            sum += (v3(s.alone_per_speed) * speed) * w;
            total += w;
        }
        let next = sum / total;
        let step = (next - omega).length();
        omega = next;
        // Linear convergence at rate r leaves an error below step / (1 − r); the rate is
        // estimated from successive steps.
        let rate = if previous_step > 0.0 {
            (step / previous_step).min(PAPER_MAX_RATE)
        } else {
            0.0
        };
        previous_step = step;
        if step / (1.0 - rate) <= STEP_TOLERANCE * omega.length().max(floor) {
            converged = true;
            break;
        }
    }
    SolveOutcome {
        omega_rad_s: omega,
        iterations,
        converged,
        velocity_mm_s: Vec3::ZERO,
        ambiguity_deg: 0.0,
    }
}

/// Most twist unknowns: ω and three translations.
const TWIST_UNKNOWNS: usize = 6;

/// Solves the symmetric positive definite n×n system `h` x = `r` by Cholesky (zero if not
/// positive definite); as `cholesky_solve` in solve.wgsl.
fn cholesky_solve(h: &[f32; 36], r: &[f32; 6], n: usize) -> [f32; 6] {
    let mut l = [0.0f32; 36];
    for i in 0..n {
        for j in 0..=i {
            let mut sum = h[i * 6 + j];
            for k in 0..j {
                sum -= l[i * 6 + k] * l[j * 6 + k];
            }
            if i == j {
                if sum <= 0.0 {
                    return [0.0; 6];
                }
                l[i * 6 + i] = sum.sqrt();
            } else {
                l[i * 6 + j] = sum / l[j * 6 + j];
            }
        }
    }
    let mut y = [0.0f32; 6];
    for i in 0..n {
        let mut sum = r[i];
        for k in 0..i {
            sum -= l[i * 6 + k] * y[k];
        }
        y[i] = sum / l[i * 6 + i];
    }
    let mut x = [0.0f32; 6];
    for i in (0..n).rev() {
        let mut sum = y[i];
        for k in i + 1..n {
            sum -= l[k * 6 + i] * x[k];
        }
        x[i] = sum / l[i * 6 + i];
    }
    x
}

/// Columns of J = ∂σ/∂(ω, β): P(q × e_j) for ω, −P t_k for the free directions.
fn twist_columns(s: &GpuSample, free: &[Vec3]) -> [Vec3; TWIST_UNKNOWNS] {
    let n = v3(s.normal);
    let q = v3(s.point_mm);
    let project = |c: Vec3| c - n * c.dot(n);
    let mut columns = [Vec3::ZERO; TWIST_UNKNOWNS];
    columns[0] = project(Vec3::new(0.0, q.z, -q.y));
    columns[1] = project(Vec3::new(-q.z, 0.0, q.x));
    columns[2] = project(Vec3::new(q.y, -q.x, 0.0));
    for (k, t) in free.iter().enumerate() {
        columns[3 + k] = -project(*t);
    }
    columns
}

fn twist_velocity(x: &[f32; 6], free: &[Vec3]) -> Vec3 {
    free.iter().enumerate().map(|(k, t)| *t * x[3 + k]).sum()
}

fn twist_power(
    samples: &[GpuSample],
    speeds: &[f32; MAX_RINGS],
    free: &[Vec3],
    x: &[f32; 6],
    eps: f32,
) -> f32 {
    let omega = Vec3::new(x[0], x[1], x[2]);
    let v = twist_velocity(x, free);
    let mut total = 0.0;
    for s in samples {
        let sigma = slip(s, belt_velocity(s, speeds) - v, omega);
        total += s.weight_n * (sigma.length_squared() + eps * eps).sqrt();
    }
    total
}

/// Minimum-dissipation twist in f32, as `solve_twist` in solve.wgsl (the f64 reference:
/// `model::twist::solve_twist`): Newton with continuation in ε over ω and β.
pub fn solve_twist(
    samples: &[GpuSample],
    setup: &GpuSetup,
    speeds: &[f32; MAX_RINGS],
    free: &[Vec3],
) -> SolveOutcome {
    let max_speed = max_belt_speed(samples, speeds);
    if max_speed == 0.0 {
        return SolveOutcome {
            converged: true,
            ..Default::default()
        };
    }
    let n = 3 + free.len();
    let force_scale: f32 = samples.iter().map(|s| s.weight_n).sum();
    let final_eps = SMOOTHING_REL * max_speed;
    let mut eps = CONTINUATION_START_REL * max_speed;
    let floor = OMEGA_FLOOR_REL * max_speed / setup.max_radius_mm;
    let start = paper_first_iterate(samples, speeds);
    let mut x = [start.x, start.y, start.z, 0.0, 0.0, 0.0];
    let mut power = twist_power(samples, speeds, free, &x, eps);
    let scaled = |d: &[f32; 6]| -> f32 {
        (0..n)
            .map(|i| {
                if i < 3 {
                    d[i] * d[i]
                } else {
                    (d[i] / setup.max_radius_mm).powi(2)
                }
            })
            .sum::<f32>()
            .sqrt()
    };
    let mut iterations = 0;
    let mut converged = false;
    while iterations < DISSIPATION_MAX_ITERATIONS {
        iterations += 1;
        let omega = Vec3::new(x[0], x[1], x[2]);
        let v = twist_velocity(&x, free);
        let mut h = [0.0f32; 36];
        let mut g = [0.0f32; 6];
        let mut trace = 0.0;
        for s in samples {
            let sigma = slip(s, belt_velocity(s, speeds) - v, omega);
            let s2 = sigma.length_squared() + eps * eps;
            let k = s.weight_n / s2.sqrt();
            let columns = twist_columns(s, free);
            let mut jts = [0.0f32; 6];
            for a in 0..n {
                jts[a] = columns[a].dot(sigma);
                g[a] += k * jts[a];
                trace += k * columns[a].length_squared();
            }
            for a in 0..n {
                for b in 0..n {
                    h[a * 6 + b] += k * (columns[a].dot(columns[b]) - jts[a] * jts[b] / s2);
                }
            }
        }
        let torque = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        let force = (3..n).map(|i| g[i] * g[i]).sum::<f32>().sqrt();
        let last_stage = eps <= final_eps;
        if last_stage
            && torque <= RESIDUAL_TOLERANCE * setup.lever_n_mm
            && force <= RESIDUAL_TOLERANCE * force_scale
        {
            converged = true;
            break;
        }
        for i in 0..n {
            h[i * 6 + i] += REGULARISATION * trace;
        }
        let neg_g = g.map(|v| -v);
        let direction = cholesky_solve(&h, &neg_g, n);
        let slope: f32 = (0..n).map(|i| g[i] * direction[i]).sum();
        let mut step = 1.0;
        let mut accepted = false;
        for _ in 0..LINE_SEARCH_HALVINGS {
            let mut trial = x;
            for i in 0..n {
                trial[i] += direction[i] * step;
            }
            let trial_power = twist_power(samples, speeds, free, &trial, eps);
            if trial_power <= power + LINE_SEARCH_ARMIJO * step * slope {
                power = trial_power;
                accepted = true;
                break;
            }
            step *= 0.5;
        }
        let mut stage_done = true;
        if accepted {
            let mut delta = [0.0f32; 6];
            for i in 0..n {
                delta[i] = direction[i] * step;
                x[i] += delta[i];
            }
            let tolerance = if last_stage {
                STEP_TOLERANCE
            } else {
                CONTINUATION_STAGE_TOLERANCE
            };
            stage_done = scaled(&delta) <= tolerance * scaled(&x).max(floor);
        }
        if stage_done {
            if last_stage {
                converged = true;
                break;
            }
            eps = final_eps.max(eps * CONTINUATION_FACTOR);
            power = twist_power(samples, speeds, free, &x, eps);
        }
    }
    SolveOutcome {
        omega_rad_s: Vec3::new(x[0], x[1], x[2]),
        iterations,
        converged,
        velocity_mm_s: twist_velocity(&x, free),
        ambiguity_deg: 0.0,
    }
}

/// The free translation directions of `params` (empty in rotation mode).
pub fn free_directions(params: &GpuParams) -> Vec<Vec3> {
    params.free_dirs[..params.free_count.min(3) as usize]
        .iter()
        .map(|d| Vec3::new(d[0], d[1], d[2]))
        .collect()
}

/// One evaluation: speeds of `sample`, the solve, and its record (a stall is all zero).
pub fn evaluate(
    params: &GpuParams,
    setup: &GpuSetup,
    samples: &[GpuSample],
    max_speeds_mm_s: &[f32],
    sample: u32,
) -> (GpuEval, SolveOutcome) {
    evaluate_from(params, setup, samples, max_speeds_mm_s, sample, Vec3::ZERO)
}

/// [`evaluate`] with the dissipation solve started from `start` (rotation mode;
/// [`solve_dissipation_from`]: zero is the cold start; the other solves ignore it).
pub fn evaluate_from(
    params: &GpuParams,
    setup: &GpuSetup,
    samples: &[GpuSample],
    max_speeds_mm_s: &[f32],
    sample: u32,
    start: Vec3,
) -> (GpuEval, SolveOutcome) {
    let speeds = speed_vector(params, setup, max_speeds_mm_s, sample);
    let outcome = if params.model == MODEL_PAPER {
        solve_paper(samples, setup, &speeds)
    } else if params.free_count > 0 {
        solve_twist(samples, setup, &speeds, &free_directions(params))
    } else {
        solve_dissipation_from(samples, setup, &speeds, start)
    };
    let speed = outcome.omega_rad_s.length();
    let eval = if speed >= setup.stall_rad_s && speed > 0.0 {
        let power_mw =
            frictional_power(samples, &speeds, outcome.omega_rad_s, outcome.velocity_mm_s);
        GpuEval::reached(
            (outcome.omega_rad_s / speed).to_array(),
            speed,
            power_mw / speed,
            outcome.ambiguity_deg > AMBIGUOUS_SOLVE_DEG,
            params.nside,
        )
    } else {
        GpuEval::default()
    };
    (eval, outcome)
}

/// Twin of `record_translation` in solve.wgsl: bins ±v̂ by |v| into the translation map
/// and counts pure translations (|ω| max|q| ≤ PURE_TRANSLATION_REL |v|, |v| at least the
/// floor stall_rel · max belt speed).
pub fn record_translation(
    setup: &GpuSetup,
    omega_rad_s: Vec3,
    velocity_mm_s: Vec3,
    nside: u32,
    map: &mut [u32],
    stats: &mut SetupCounters,
) {
    let speed = velocity_mm_s.length();
    let floor = setup.stall_rad_s * setup.max_radius_mm;
    if speed < floor || speed == 0.0 {
        return;
    }
    let bits = speed.to_bits();
    let direction = velocity_mm_s / speed;
    for d in [direction, -direction] {
        let pixel = vec_to_pixel_nest(nside, d) as usize;
        map[pixel] = map[pixel].max(bits);
    }
    if omega_rad_s.length() * setup.max_radius_mm <= PURE_TRANSLATION_REL * speed {
        stats.pure_translations += 1;
        stats.pure_translation_speed_max_bits = stats.pure_translation_speed_max_bits.max(bits);
    }
}
