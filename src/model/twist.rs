//! Twist mode (MODEL.md §6): the object may also translate along free directions the
//! grasp allows; (ω, v) with v in that subspace minimises the same frictional power.
//!
//! Unknowns x = (ω, β) with v = Σ β_k t_k over an orthonormal basis t_k of the free
//! subspace (1 to 3 directions). Slip σ = P(u − v − ω × q) = P u + J x with
//! J = \[P \[q\]×, −P t_1, …\]. Solved like the rotation case (`equilibrium.rs`): Newton on the
//! ε-smoothed power with continuation in ε, backtracking line search, λ·tr(A)
//! regularisation for free motions, warm start from the paper's average for ω and v = 0.

use glam::DVec3;

use super::equilibrium::{
    CONTINUATION_FACTOR, CONTINUATION_STAGE_TOLERANCE, CONTINUATION_START_REL, LINE_SEARCH_ARMIJO,
    LINE_SEARCH_HALVINGS, POWER_ROUNDING_REL, SolverSettings, paper_first_iterate, slip_mm_s,
};
use super::layout::ContactSample;
use super::linalg::MAX_UNKNOWNS;
use super::minimiser_set::{self, Ambiguity, POLISH_SMOOTHING_REL};

/// How the object may move (`[model] motion`).
#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    /// Rotation about the fixed centre only (the default).
    Rotation,
    /// Rotation and translation along these hand-frame directions (orthonormal, 1 to 3).
    Twist(Vec<DVec3>),
}

/// A twist-mode answer.
#[derive(Clone, Debug, PartialEq)]
pub struct TwistEquilibrium {
    /// Angular velocity ω (rad/s, hand frame).
    pub omega_rad_s: DVec3,
    /// Translation velocity v (mm/s, hand frame), in the free subspace.
    pub velocity_mm_s: DVec3,
    /// Iterations taken.
    pub iterations: u32,
    /// Whether a stopping criterion was met before the cap.
    pub converged: bool,
    /// |Σ q × f| / Σ c |q|.
    pub residual_torque_rel: f64,
    /// |projection of Σ f onto the free subspace| / Σ c.
    pub residual_force_rel: f64,
    /// Slip of every sample (mm/s).
    pub slip_mm_s: Vec<DVec3>,
    /// Slip smoothing ε (mm/s).
    pub smoothing_mm_s: f64,
    /// How far the least-power motions reach; when they form a segment, (ω, v) is its
    /// midpoint.
    pub ambiguity: Ambiguity,
}

/// An orthonormal basis of the span of `directions` (Gram–Schmidt); directions within
/// 1e-6 of the span of the earlier ones are dropped.
pub fn orthonormal_basis(directions: &[DVec3]) -> Vec<DVec3> {
    let mut basis: Vec<DVec3> = Vec::new();
    for d in directions {
        let mut v = *d;
        for b in &basis {
            v -= b * v.dot(*b);
        }
        if v.length() > 1e-6 * d.length().max(1e-300) {
            basis.push(v.normalize());
        }
    }
    basis
}

/// Row j of Jᵀ for a sample: ∂σ/∂x_j as a 3-vector.
fn jacobian_columns(sample: &ContactSample, basis: &[DVec3]) -> ([DVec3; MAX_UNKNOWNS], usize) {
    let n = sample.normal;
    let project = |v: DVec3| v - n * v.dot(n);
    let q = sample.point_mm;
    let mut columns = [DVec3::ZERO; MAX_UNKNOWNS];
    // σ = P(u − ω × q − v): ∂σ/∂ω_j = P(q × e_j), ∂σ/∂β_k = −P t_k.
    for (j, e) in [DVec3::X, DVec3::Y, DVec3::Z].into_iter().enumerate() {
        columns[j] = project(q.cross(e));
    }
    for (k, t) in basis.iter().enumerate() {
        columns[3 + k] = -project(*t);
    }
    (columns, 3 + basis.len())
}

fn twist_slip(sample: &ContactSample, omega: DVec3, velocity: DVec3) -> DVec3 {
    let moved = ContactSample {
        belt_velocity_mm_s: sample.belt_velocity_mm_s - velocity,
        ..*sample
    };
    slip_mm_s(&moved, omega)
}

fn unpack(x: &[f64; MAX_UNKNOWNS], basis: &[DVec3]) -> (DVec3, DVec3) {
    let omega = DVec3::new(x[0], x[1], x[2]);
    let velocity = basis.iter().enumerate().map(|(k, t)| *t * x[3 + k]).sum();
    (omega, velocity)
}

fn smoothed_power(
    samples: &[ContactSample],
    basis: &[DVec3],
    x: &[f64; MAX_UNKNOWNS],
    eps: f64,
) -> f64 {
    let (omega, velocity) = unpack(x, basis);
    samples
        .iter()
        .map(|s| s.weight_n * (twist_slip(s, omega, velocity).length_squared() + eps * eps).sqrt())
        .sum()
}

/// Gradient Σ k Jᵀσ (and the sums needed for the Hessian when `hessian` is given).
fn gradient_and_hessian(
    samples: &[ContactSample],
    basis: &[DVec3],
    x: &[f64; MAX_UNKNOWNS],
    eps: f64,
    mut hessian: Option<(&mut [[f64; MAX_UNKNOWNS]; MAX_UNKNOWNS], &mut f64)>,
) -> [f64; MAX_UNKNOWNS] {
    let (omega, velocity) = unpack(x, basis);
    let mut g = [0.0; MAX_UNKNOWNS];
    for s in samples {
        let sigma = twist_slip(s, omega, velocity);
        let s2 = sigma.length_squared() + eps * eps;
        let k = s.weight_n / s2.sqrt();
        let (columns, n) = jacobian_columns(s, basis);
        let mut jt_sigma = [0.0; MAX_UNKNOWNS];
        for j in 0..n {
            jt_sigma[j] = columns[j].dot(sigma);
            g[j] += k * jt_sigma[j];
        }
        if let Some((h, trace)) = hessian.as_mut() {
            for a in 0..n {
                for b in 0..n {
                    h[a][b] += k * (columns[a].dot(columns[b]) - jt_sigma[a] * jt_sigma[b] / s2);
                }
                **trace += k * columns[a].length_squared();
            }
        }
    }
    g
}

/// Solves the symmetric positive definite n×n system H x = r by Cholesky; `None` if H is
/// not positive definite.
fn cholesky_solve(
    h: &[[f64; MAX_UNKNOWNS]; MAX_UNKNOWNS],
    r: &[f64; MAX_UNKNOWNS],
    n: usize,
) -> Option<[f64; MAX_UNKNOWNS]> {
    let mut l = [[0.0; MAX_UNKNOWNS]; MAX_UNKNOWNS];
    for i in 0..n {
        for j in 0..=i {
            let sum = h[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                if sum <= 0.0 {
                    return None;
                }
                l[i][i] = sum.sqrt();
            } else {
                l[i][j] = sum / l[j][j];
            }
        }
    }
    let mut y = [0.0; MAX_UNKNOWNS];
    for i in 0..n {
        y[i] = (r[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = [0.0; MAX_UNKNOWNS];
    for i in (0..n).rev() {
        x[i] = (y[i] - (i + 1..n).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    Some(x)
}

fn norm(v: &[f64; MAX_UNKNOWNS], n: usize) -> f64 {
    v[..n].iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Minimum-dissipation twist (ω, v) with v in the span of `free_directions`, checked for
/// uniqueness like the rotation solve (`equilibrium::solve_dissipation`): when the
/// least-power motions form a segment, (ω, v) is its midpoint.
pub fn solve_twist(
    samples: &[ContactSample],
    free_directions: &[DVec3],
    settings: &SolverSettings,
) -> TwistEquilibrium {
    let basis = orthonormal_basis(free_directions);
    let mut answer = minimise_twist(samples, &basis, settings);
    let polished = minimise_twist(
        samples,
        &basis,
        &SolverSettings {
            smoothing_rel: POLISH_SMOOTHING_REL.min(settings.smoothing_rel),
            ..*settings
        },
    );
    let ambiguity = minimiser_set::measure(
        samples,
        &basis,
        polished.omega_rad_s,
        polished.velocity_mm_s,
    );
    if let Some(middle) = ambiguity.midpoint() {
        // The residuals certify the Newton answer; the midpoint has the same power.
        let (torque, force) = (answer.residual_torque_rel, answer.residual_force_rel);
        answer = diagnose(
            samples,
            &basis,
            middle.omega_rad_s,
            middle.velocity_mm_s,
            answer.iterations,
            answer.converged,
            answer.smoothing_mm_s,
        );
        answer.residual_torque_rel = torque;
        answer.residual_force_rel = force;
    }
    answer.ambiguity = ambiguity;
    answer
}

/// Newton with continuation in ε down to `settings.smoothing_rel`, over ω and β.
fn minimise_twist(
    samples: &[ContactSample],
    basis: &[DVec3],
    settings: &SolverSettings,
) -> TwistEquilibrium {
    let n = 3 + basis.len().min(3);
    let (max_speed, max_radius) = super::equilibrium::scales(samples);
    let (lever, force_scale) = residual_scales(samples);
    let mut x = [0.0; MAX_UNKNOWNS];
    let final_eps = settings.smoothing_rel * max_speed;
    let mut iterations = 0;
    let mut converged = max_speed == 0.0 || max_radius == 0.0;
    if !converged {
        let start = paper_first_iterate(samples);
        x[..3].copy_from_slice(&start.to_array());
        let mut eps = final_eps.max(CONTINUATION_START_REL * max_speed);
        let floor = settings.omega_floor_rel * max_speed / max_radius;
        // Step sizes compare ω (rad/s) and v / max radius (rad/s) on one scale.
        let scaled = |d: &[f64; MAX_UNKNOWNS]| {
            let mut m = *d;
            for v in m.iter_mut().skip(3) {
                *v /= max_radius;
            }
            norm(&m, n)
        };
        let mut power = smoothed_power(samples, basis, &x, eps);
        while iterations < settings.max_iterations {
            iterations += 1;
            let mut h = [[0.0; MAX_UNKNOWNS]; MAX_UNKNOWNS];
            let mut trace = 0.0;
            let g = gradient_and_hessian(samples, basis, &x, eps, Some((&mut h, &mut trace)));
            let last_stage = eps <= final_eps;
            let torque_residual = norm(&g, 3) / lever;
            let force_residual = g[3..n].iter().map(|v| v * v).sum::<f64>().sqrt() / force_scale;
            if last_stage && torque_residual.max(force_residual) <= settings.residual_tolerance {
                converged = true;
                break;
            }
            for (i, row) in h.iter_mut().enumerate().take(n) {
                row[i] += settings.regularisation * trace;
            }
            let neg_g = g.map(|v| -v);
            let Some(direction) = cholesky_solve(&h, &neg_g, n) else {
                break;
            };
            let slope: f64 = (0..n).map(|i| g[i] * direction[i]).sum();
            let mut step = 1.0;
            let mut accepted = None;
            for _ in 0..LINE_SEARCH_HALVINGS {
                let mut trial = x;
                for i in 0..n {
                    trial[i] += step * direction[i];
                }
                let trial_power = smoothed_power(samples, basis, &trial, eps);
                let decreases = trial_power <= power + LINE_SEARCH_ARMIJO * step * slope;
                let within_rounding = trial_power <= power * (1.0 + POWER_ROUNDING_REL);
                let smaller_gradient = || {
                    let gt = gradient_and_hessian(samples, basis, &trial, eps, None);
                    norm(&gt, n) < norm(&g, n)
                };
                if decreases || (within_rounding && smaller_gradient()) {
                    accepted = Some((trial, trial_power));
                    break;
                }
                step *= 0.5;
            }
            let stage_done = match accepted {
                Some((trial, trial_power)) => {
                    let mut delta = [0.0; MAX_UNKNOWNS];
                    for i in 0..n {
                        delta[i] = trial[i] - x[i];
                    }
                    x = trial;
                    power = trial_power;
                    let tolerance = if last_stage {
                        settings.tolerance
                    } else {
                        CONTINUATION_STAGE_TOLERANCE
                    };
                    scaled(&delta) <= tolerance * scaled(&x).max(floor)
                }
                None => true,
            };
            if stage_done {
                if last_stage {
                    converged = true;
                    break;
                }
                eps = final_eps.max(eps * CONTINUATION_FACTOR);
                power = smoothed_power(samples, basis, &x, eps);
            }
        }
    }
    let (omega, velocity) = unpack(&x, basis);
    diagnose(
        samples, basis, omega, velocity, iterations, converged, final_eps,
    )
}

/// The scales of the residuals: Σ c |q| (torque) and Σ c (force).
fn residual_scales(samples: &[ContactSample]) -> (f64, f64) {
    let lever = samples
        .iter()
        .map(|s| s.weight_n * s.point_mm.length())
        .sum();
    let force_scale = samples.iter().map(|s| s.weight_n).sum();
    (lever, force_scale)
}

/// The answer (ω, v) with its residuals and slips.
fn diagnose(
    samples: &[ContactSample],
    basis: &[DVec3],
    omega: DVec3,
    velocity: DVec3,
    iterations: u32,
    converged: bool,
    final_eps: f64,
) -> TwistEquilibrium {
    let n = 3 + basis.len().min(3);
    let (lever, force_scale) = residual_scales(samples);
    let mut x = [0.0; MAX_UNKNOWNS];
    x[..3].copy_from_slice(&omega.to_array());
    for (k, t) in basis.iter().enumerate() {
        x[3 + k] = velocity.dot(*t);
    }
    let g = gradient_and_hessian(samples, basis, &x, final_eps, None);
    TwistEquilibrium {
        omega_rad_s: omega,
        velocity_mm_s: velocity,
        iterations,
        // A non-finite answer is never converged.
        converged: converged && omega.is_finite() && velocity.is_finite(),
        residual_torque_rel: if lever > 0.0 {
            norm(&g, 3) / lever
        } else {
            0.0
        },
        residual_force_rel: if force_scale > 0.0 {
            g[3..n].iter().map(|v| v * v).sum::<f64>().sqrt() / force_scale
        } else {
            0.0
        },
        slip_mm_s: samples
            .iter()
            .map(|s| twist_slip(s, omega, velocity))
            .collect(),
        smoothing_mm_s: final_eps,
        ambiguity: Ambiguity::default(),
    }
}
