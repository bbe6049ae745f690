//! The minimum-power core (MODEL.md §2 and §6): the motion of least ε-smoothed frictional
//! power P = Σ c sqrt(|σ|² + ε²), over the unknowns x = (ω, β) with the translation
//! v = Σ β_k t_k along an orthonormal basis t_k of the free directions. The rotation solve
//! is the case of no free directions (`equilibrium::solve_dissipation`); twist mode passes
//! its 1 to 3 directions (`twist::solve_twist`).
//!
//! Slip σ = P(u − v − ω × q) = P u + J x with J = \[P \[q\]×, −P t_1, …\]. With the IRLS
//! weights k = c / s, s = sqrt(|σ|² + ε²), the gradient of the smoothed power is
//! g = Σ k Jᵀσ (minus the net friction torque and force) and the IRLS matrix is
//! A = Σ k JᵀJ; the plain IRLS step −A⁻¹g converges slowly whenever contacts slip, because
//! A overstates the curvature along each slip. So each iteration takes the Newton step of
//! the same objective, H = A − Σ (k/s²)(Jᵀσ)(Jᵀσ)ᵀ, regularised as H + λ tr(A) I (the
//! minimum-norm answer when a motion is free), with a backtracking line search.
//!
//! Continuation in ε: the first stage smooths with ε = 0.1 max|u|, where the power is
//! gently curved and Newton converges in a few steps; each further stage divides ε by 10
//! and starts from the last answer, until ε = `smoothing_rel` · max|u|. Intermediate
//! stages stop at a loose step tolerance; only the last one has to converge. The start is
//! the paper's average with equal slips for ω ([`paper_first_iterate`]) and v = 0.
//!
//! [`least_power_motion`] then checks the answer for uniqueness
//! ([`minimiser_set::measure`] at a minimiser polished to a far smaller ε).

use glam::{DMat3, DVec3};

use super::equilibrium::{SolverSettings, paper_first_iterate, scales, slip_mm_s};
use super::layout::ContactSample;
use super::linalg::{MAX_UNKNOWNS, cholesky_solve, skew, tangent_projector};
use super::minimiser_set::{self, Ambiguity, POLISH_SMOOTHING_REL};

/// The first smoothing stage's ε as a fraction of the largest belt speed; each stage
/// divides it by 1/CONTINUATION_FACTOR until it reaches `smoothing_rel`.
pub const CONTINUATION_START_REL: f64 = 1e-1;
/// Ratio of successive smoothing stages.
pub const CONTINUATION_FACTOR: f64 = 0.1;
/// Step tolerance of the intermediate stages.
pub const CONTINUATION_STAGE_TOLERANCE: f64 = 3e-2;
/// Armijo constant of the backtracking line search.
pub const LINE_SEARCH_ARMIJO: f64 = 1e-4;
/// Relative size of rounding in the summed power (f64), below which the line search
/// compares net torques and forces instead.
pub const POWER_ROUNDING_REL: f64 = 1e-12;
/// Most halvings of the step in one line search.
pub const LINE_SEARCH_HALVINGS: u32 = 40;

/// Most free translation directions.
const MAX_FREE: usize = MAX_UNKNOWNS - 3;

/// The least-power motion the Newton iteration found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeastPower {
    /// Angular velocity ω (rad/s, hand frame).
    pub omega_rad_s: DVec3,
    /// Translation velocity v (mm/s, hand frame), in the free subspace (zero for rotation).
    pub velocity_mm_s: DVec3,
    /// Iterations taken.
    pub iterations: u32,
    /// Whether a stopping criterion was met before the cap (and every step was finite).
    pub converged: bool,
    /// The last stage's ε (mm/s).
    pub smoothing_mm_s: f64,
}

/// The unknowns: ω and the coordinates β of v in the basis.
#[derive(Clone, Copy)]
struct Unknowns {
    omega: DVec3,
    beta: [f64; MAX_FREE],
}

impl Unknowns {
    fn velocity(&self, basis: &[DVec3]) -> DVec3 {
        basis.iter().zip(self.beta).map(|(t, b)| *t * b).sum()
    }

    fn step(&self, direction: &Unknowns, step: f64, free: usize) -> Unknowns {
        let mut next = *self;
        next.omega = self.omega + direction.omega * step;
        for k in 0..free {
            next.beta[k] = self.beta[k] + direction.beta[k] * step;
        }
        next
    }
}

/// Slip of the belt relative to the object moving with (ω, v), in the tangent plane.
pub fn slip_with_velocity(sample: &ContactSample, omega: DVec3, velocity: DVec3) -> DVec3 {
    let moved = ContactSample {
        belt_velocity_mm_s: sample.belt_velocity_mm_s - velocity,
        ..*sample
    };
    slip_mm_s(&moved, omega)
}

fn smoothed_power(samples: &[ContactSample], basis: &[DVec3], x: &Unknowns, eps: f64) -> f64 {
    let velocity = x.velocity(basis);
    samples
        .iter()
        .map(|s| {
            let slip = slip_with_velocity(s, x.omega, velocity);
            s.weight_n * (slip.length_squared() + eps * eps).sqrt()
        })
        .sum()
}

/// The net friction on the object moving with x: the torque Σ q × f and the force along
/// each free direction Σ t_k · f, with f = c σ / sqrt(|σ|² + ε²). Its length is that of
/// the gradient g (g = minus the net friction), and stays measurable down to the minimum.
fn net_friction(
    samples: &[ContactSample],
    basis: &[DVec3],
    x: &Unknowns,
    eps: f64,
) -> (DVec3, [f64; MAX_FREE]) {
    let velocity = x.velocity(basis);
    let mut torque = DVec3::ZERO;
    let mut force = [0.0; MAX_FREE];
    for s in samples {
        let slip = slip_with_velocity(s, x.omega, velocity);
        let friction = s.weight_n * slip / (slip.length_squared() + eps.powi(2)).sqrt();
        torque += s.point_mm.cross(friction);
        for (f, t) in force.iter_mut().zip(basis) {
            *f += t.dot(friction);
        }
    }
    (torque, force)
}

/// |(a, b)|² over every unknown.
fn length_squared(a: DVec3, b: &[f64; MAX_FREE]) -> f64 {
    a.length_squared() + b.iter().map(|x| x * x).sum::<f64>()
}

/// The ω block of J: P \[q\]×, so that σ = P u + J_ω ω for a pure rotation.
pub fn slip_jacobian(sample: &ContactSample) -> DMat3 {
    tangent_projector(sample.normal) * skew(sample.point_mm)
}

/// a bᵀ.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

fn trace(m: DMat3) -> f64 {
    m.x_axis.x + m.y_axis.y + m.z_axis.z
}

/// The Newton system at x: H + λ tr(A) I and g, by blocks (ω, β).
struct NewtonSystem {
    h_omega: DMat3,
    /// H_ωβ: column k is ∂²P/∂ω∂β_k.
    h_cross: [DVec3; MAX_FREE],
    h_beta: [[f64; MAX_FREE]; MAX_FREE],
    g_omega: DVec3,
    g_beta: [f64; MAX_FREE],
}

fn newton_system(
    samples: &[ContactSample],
    basis: &[DVec3],
    x: &Unknowns,
    eps: f64,
    regularisation: f64,
) -> NewtonSystem {
    let free = basis.len();
    let velocity = x.velocity(basis);
    let mut irls_omega = DMat3::ZERO;
    let mut irls_beta_trace = 0.0;
    let mut system = NewtonSystem {
        h_omega: DMat3::ZERO,
        h_cross: [DVec3::ZERO; MAX_FREE],
        h_beta: [[0.0; MAX_FREE]; MAX_FREE],
        g_omega: DVec3::ZERO,
        g_beta: [0.0; MAX_FREE],
    };
    for s in samples {
        let jacobian = slip_jacobian(s);
        let slip = slip_with_velocity(s, x.omega, velocity);
        let slip_sq = slip.length_squared() + eps * eps;
        let k = s.weight_n / slip_sq.sqrt();
        let gram = jacobian.transpose() * jacobian * k;
        let torque_dir = jacobian.transpose() * slip;
        irls_omega += gram;
        system.h_omega += gram - outer(torque_dir, torque_dir) * (k / slip_sq);
        system.g_omega += torque_dir * k;
        if free == 0 {
            continue;
        }
        // ∂σ/∂β_k = −P t_k.
        let projector = tangent_projector(s.normal);
        let mut columns = [DVec3::ZERO; MAX_FREE];
        let mut force_dir = [0.0; MAX_FREE];
        for (c, t) in basis.iter().enumerate() {
            columns[c] = -(projector * *t);
            force_dir[c] = columns[c].dot(slip);
            system.g_beta[c] += k * force_dir[c];
        }
        for a in 0..free {
            let cross = jacobian.transpose() * columns[a];
            system.h_cross[a] += cross * k - torque_dir * (force_dir[a] * k / slip_sq);
            for b in 0..free {
                system.h_beta[a][b] +=
                    k * (columns[a].dot(columns[b]) - force_dir[a] * force_dir[b] / slip_sq);
            }
            irls_beta_trace += k * columns[a].length_squared();
        }
    }
    let lambda = regularisation * (trace(irls_omega) + irls_beta_trace);
    system.h_omega += DMat3::from_diagonal(DVec3::splat(lambda));
    for (a, row) in system.h_beta.iter_mut().enumerate().take(free) {
        row[a] += lambda;
    }
    system
}

/// The Newton direction −H⁻¹g; `None` when the system cannot be solved (not positive
/// definite, or a non-finite answer).
#[allow(clippy::needless_range_loop)] // indices as in the block matrix [H_ωω H_ωβ; H_βω H_ββ]
fn newton_direction(system: &NewtonSystem, free: usize) -> Option<Unknowns> {
    let direction = if free == 0 {
        Unknowns {
            omega: -(system.h_omega.inverse() * system.g_omega),
            beta: [0.0; MAX_FREE],
        }
    } else {
        let n = 3 + free;
        let mut h = [[0.0; MAX_UNKNOWNS]; MAX_UNKNOWNS];
        let mut r = [0.0; MAX_UNKNOWNS];
        for i in 0..3 {
            for j in 0..3 {
                h[i][j] = system.h_omega.col(j)[i];
            }
            r[i] = -system.g_omega[i];
        }
        for a in 0..free {
            for i in 0..3 {
                h[i][3 + a] = system.h_cross[a][i];
                h[3 + a][i] = system.h_cross[a][i];
            }
            for b in 0..free {
                h[3 + a][3 + b] = system.h_beta[a][b];
            }
            r[3 + a] = -system.g_beta[a];
        }
        let solution = cholesky_solve(&h, &r, n)?;
        let mut beta = [0.0; MAX_FREE];
        beta[..free].copy_from_slice(&solution[3..n]);
        Unknowns {
            omega: DVec3::new(solution[0], solution[1], solution[2]),
            beta,
        }
    };
    let finite = direction.omega.is_finite() && direction.beta.iter().all(|b| b.is_finite());
    finite.then_some(direction)
}

/// Newton with continuation in ε (module docs) down to `settings.smoothing_rel`, over ω
/// and the coordinates of v in `basis` (orthonormal, at most 3 directions; empty: rotation).
pub fn minimise_power(
    samples: &[ContactSample],
    basis: &[DVec3],
    settings: &SolverSettings,
) -> LeastPower {
    let free = basis.len().min(MAX_FREE);
    let basis = &basis[..free];
    let (max_speed, max_radius) = scales(samples);
    if max_speed == 0.0 || max_radius == 0.0 {
        return LeastPower {
            omega_rad_s: DVec3::ZERO,
            velocity_mm_s: DVec3::ZERO,
            iterations: 0,
            converged: true,
            smoothing_mm_s: 0.0,
        };
    }
    let final_smoothing = settings.smoothing_rel * max_speed;
    let mut smoothing = final_smoothing.max(CONTINUATION_START_REL * max_speed);
    let omega_floor = settings.omega_floor_rel * max_speed / max_radius;
    let lever: f64 = samples
        .iter()
        .map(|s| s.weight_n * s.point_mm.length())
        .sum();
    let force_scale: f64 = samples.iter().map(|s| s.weight_n).sum();
    // Step sizes compare ω (rad/s) and v / max radius (rad/s) on one scale.
    let scaled_length = |x: &Unknowns| {
        let beta: f64 = x.beta[..free]
            .iter()
            .map(|b| (b / max_radius).powi(2))
            .sum();
        (x.omega.length_squared() + beta).sqrt()
    };
    let mut x = Unknowns {
        omega: paper_first_iterate(samples),
        beta: [0.0; MAX_FREE],
    };
    let mut power = smoothed_power(samples, basis, &x, smoothing);
    let mut iterations = 0;
    let mut converged = false;
    while iterations < settings.max_iterations {
        iterations += 1;
        let system = newton_system(samples, basis, &x, smoothing, settings.regularisation);
        let last_stage = smoothing <= final_smoothing;
        let force_residual = system.g_beta.iter().map(|g| g * g).sum::<f64>().sqrt();
        if last_stage
            && system.g_omega.length() <= settings.residual_tolerance * lever
            && force_residual <= settings.residual_tolerance * force_scale
        {
            converged = true;
            break;
        }
        let Some(direction) = newton_direction(&system, free) else {
            break;
        };
        let slope = system.g_omega.dot(direction.omega)
            + (0..free)
                .map(|k| system.g_beta[k] * direction.beta[k])
                .sum::<f64>();
        let gradient_sq = length_squared(system.g_omega, &system.g_beta);
        // Backtracking from the full Newton step (along a slip the power is nearly
        // linear, so a Newton step can overshoot).
        let mut step = 1.0;
        let mut chosen = None;
        for _ in 0..LINE_SEARCH_HALVINGS {
            let trial_x = x.step(&direction, step, free);
            let trial = smoothed_power(samples, basis, &trial_x, smoothing);
            // Armijo decrease; or, once power differences drown in rounding, a smaller
            // net torque and force (the gradient), which stays measurable down to the
            // minimum.
            let decreases = trial <= power + LINE_SEARCH_ARMIJO * step * slope;
            let within_rounding = trial <= power * (1.0 + POWER_ROUNDING_REL);
            if decreases
                || (within_rounding && {
                    let (torque, force) = net_friction(samples, basis, &trial_x, smoothing);
                    length_squared(torque, &force) < gradient_sq
                })
            {
                chosen = Some((step, trial_x, trial));
                break;
            }
            step *= 0.5;
        }
        let stage_done = match chosen {
            Some((step, trial_x, trial)) => {
                power = trial;
                x = trial_x;
                let tolerance = if last_stage {
                    settings.tolerance
                } else {
                    CONTINUATION_STAGE_TOLERANCE
                };
                let delta = Unknowns::step(
                    &Unknowns {
                        omega: DVec3::ZERO,
                        beta: [0.0; MAX_FREE],
                    },
                    &direction,
                    step,
                    free,
                );
                scaled_length(&delta) <= tolerance * scaled_length(&x).max(omega_floor)
            }
            // No decrease is measurable any more: x is at this stage's minimum.
            None => true,
        };
        if stage_done {
            if last_stage {
                converged = true;
                break;
            }
            smoothing = final_smoothing.max(smoothing * CONTINUATION_FACTOR);
            power = smoothed_power(samples, basis, &x, smoothing);
        }
    }
    LeastPower {
        omega_rad_s: x.omega,
        velocity_mm_s: x.velocity(basis),
        iterations,
        converged: converged && x.omega.is_finite(),
        smoothing_mm_s: final_smoothing,
    }
}

/// The least-power motion and how far the equally good motions reach: the Newton answer
/// of [`minimise_power`], and the set of least-power motions measured at an answer
/// polished to a far smaller ε (`minimiser_set::POLISH_SMOOTHING_REL`). When the set is
/// a segment, the caller reports its midpoint (`Ambiguity::midpoint`), whose power equals
/// the Newton answer's.
pub fn least_power_motion(
    samples: &[ContactSample],
    basis: &[DVec3],
    settings: &SolverSettings,
) -> (LeastPower, Ambiguity) {
    let newton = minimise_power(samples, basis, settings);
    let polished = minimise_power(
        samples,
        basis,
        &SolverSettings {
            smoothing_rel: POLISH_SMOOTHING_REL.min(settings.smoothing_rel),
            ..*settings
        },
    );
    let ambiguity =
        minimiser_set::measure(samples, basis, polished.omega_rad_s, polished.velocity_mm_s);
    (newton, ambiguity)
}
