//! Equilibrium solvers (MODEL.md §2 and §3), in f64: the CPU reference every other
//! implementation is checked against.
//!
//! - [`solve_dissipation`]: the object's angular velocity ω minimises the frictional power
//!   P(ω) = Σ c |σ(ω)| (smoothed by ε): the minimum-power core (`min_power`) with no free
//!   translation, the same core twist mode solves with.
//! - [`solve_paper`]: the paper's averaging model ω* = Σ r k ω_i / Σ r k (Eq. 7, 9).
//!
//! Both take the same contact samples, so a patch contact is simply more samples.

use glam::{DMat3, DVec3};

use super::layout::ContactSample;
use super::linalg::smallest_eigenvalue_symmetric;
use super::min_power::{least_power_motion, slip_jacobian};
use super::minimiser_set::Ambiguity;

/// Which equilibrium model to solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EquilibriumModel {
    /// Minimum frictional power (the default; MODEL.md §2).
    Dissipation,
    /// The paper's averaging model (MODEL.md §3).
    Paper,
}

impl EquilibriumModel {
    /// The name used in presets and on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            EquilibriumModel::Dissipation => "dissipation",
            EquilibriumModel::Paper => "paper",
        }
    }

    /// Parses a preset / command-line name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "dissipation" => Some(EquilibriumModel::Dissipation),
            "paper" => Some(EquilibriumModel::Paper),
            _ => None,
        }
    }
}

/// Convergence and smoothing controls, all relative so they do not depend on units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSettings {
    /// Iteration cap. Newton (dissipation) needs tens; the paper's fixed-point iteration
    /// converges linearly and can need a thousand when one contact nearly sticks.
    pub max_iterations: u32,
    /// Stop when |Δω| ≤ tolerance · max(|ω|, ω_floor).
    pub tolerance: f64,
    /// ω_floor as a fraction of the natural scale max|u| / max|q| (rad/s).
    pub omega_floor_rel: f64,
    /// Also stop when the relative net torque |Σ q × f| / Σ c |q| is at most this (the
    /// answer is a torque balance to working precision; steps are then rounding noise).
    pub residual_tolerance: f64,
    /// Slip smoothing ε as a fraction of the largest belt speed.
    pub smoothing_rel: f64,
    /// λ in H + λ·trace(A)·I, which picks the minimum-norm answer when a spin is free.
    pub regularisation: f64,
    /// `underdetermined` when the smallest eigenvalue of A/trace(A) is below this.
    pub underdetermined_eigenvalue_rel: f64,
    /// A ring sticks when every sample's slip is at most this fraction of the largest
    /// belt speed.
    pub sticking_slip_rel: f64,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            max_iterations: 2000,
            tolerance: 1e-10,
            omega_floor_rel: 1e-3,
            residual_tolerance: 1e-13,
            smoothing_rel: 1e-4,
            regularisation: 1e-9,
            underdetermined_eigenvalue_rel: 1e-6,
            sticking_slip_rel: 1e-3,
        }
    }
}

/// The result of one equilibrium solve.
#[derive(Clone, Debug, PartialEq)]
pub struct Equilibrium {
    /// Which model produced it.
    pub model: EquilibriumModel,
    /// Object angular velocity ω (rad/s, hand frame).
    pub omega_rad_s: DVec3,
    /// Iterations taken.
    pub iterations: u32,
    /// Whether the step criterion was met before the iteration cap.
    pub converged: bool,
    /// |Σ q × f| / Σ c |q| with the (smoothed) sliding friction f at the Newton answer
    /// (when the answer is the midpoint of a set of equally good motions, the torque
    /// balance certified is that of the Newton answer, a member of the same set).
    pub residual_torque_rel: f64,
    /// The model has no single answer: the contacts leave a spin free (smallest eigenvalue
    /// of A/trace(A) below the limit; ω is then the minimum-norm answer), or equally good
    /// motions have axes more than `minimiser_set::AMBIGUOUS_DEG` apart.
    pub underdetermined: bool,
    /// How far the least-power motions reach (dissipation model; the default, unique, for
    /// the paper's model). When they form a segment, ω is its midpoint.
    pub ambiguity: Ambiguity,
    /// Smallest eigenvalue of A/trace(A) with A = Σ c BᵀB (a weight-free measure: the null
    /// space of A is the same for any positive weights).
    pub smallest_eigenvalue_rel: f64,
    /// Slip σ = P(u − ω × q) of every sample (mm/s), same order as the samples.
    pub slip_mm_s: Vec<DVec3>,
    /// Slip smoothing ε used (mm/s).
    pub smoothing_mm_s: f64,
}

/// The natural scales of a contact set: largest belt speed (mm/s) and largest lever arm
/// (mm).
pub fn scales(samples: &[ContactSample]) -> (f64, f64) {
    let max_speed = samples
        .iter()
        .map(|s| s.belt_velocity_mm_s.length())
        .fold(0.0, f64::max);
    let max_radius = samples
        .iter()
        .map(|s| s.point_mm.length())
        .fold(0.0, f64::max);
    (max_speed, max_radius)
}

/// Slip of the belt relative to the object at a sample, in the tangent plane (mm/s).
pub fn slip_mm_s(sample: &ContactSample, omega_rad_s: DVec3) -> DVec3 {
    let relative = sample.belt_velocity_mm_s - omega_rad_s.cross(sample.point_mm);
    relative - relative.dot(sample.normal) * sample.normal
}

/// Frictional power P(ω) = Σ c |σ| (N·mm/s), with hard Coulomb friction.
pub fn frictional_power(samples: &[ContactSample], omega_rad_s: DVec3) -> f64 {
    samples
        .iter()
        .map(|s| s.weight_n * slip_mm_s(s, omega_rad_s).length())
        .sum()
}

/// Smoothed frictional power Σ c sqrt(|σ|² + ε²), the objective the solver minimises.
pub fn smoothed_power(samples: &[ContactSample], omega_rad_s: DVec3, smoothing_mm_s: f64) -> f64 {
    samples
        .iter()
        .map(|s| {
            let slip = slip_mm_s(s, omega_rad_s);
            s.weight_n * (slip.length_squared() + smoothing_mm_s * smoothing_mm_s).sqrt()
        })
        .sum()
}

/// Net friction torque on the object Σ q × c σ / sqrt(|σ|² + ε²) (N·mm).
pub fn friction_torque(
    samples: &[ContactSample],
    omega_rad_s: DVec3,
    smoothing_mm_s: f64,
) -> DVec3 {
    samples
        .iter()
        .map(|s| {
            let slip = slip_mm_s(s, omega_rad_s);
            let force = s.weight_n * slip / (slip.length_squared() + smoothing_mm_s.powi(2)).sqrt();
            s.point_mm.cross(force)
        })
        .sum()
}

/// |net friction torque| / Σ c |q|: 0 at a torque balance, at most 1.
pub fn residual_torque_rel(
    samples: &[ContactSample],
    omega_rad_s: DVec3,
    smoothing_mm_s: f64,
) -> f64 {
    let lever: f64 = samples
        .iter()
        .map(|s| s.weight_n * s.point_mm.length())
        .sum();
    if lever > 0.0 {
        friction_torque(samples, omega_rad_s, smoothing_mm_s).length() / lever
    } else {
        0.0
    }
}

fn trace(m: DMat3) -> f64 {
    m.x_axis.x + m.y_axis.y + m.z_axis.z
}

/// Smallest eigenvalue of A/trace(A), A = Σ c BᵀB.
fn smallest_eigenvalue_rel(samples: &[ContactSample]) -> f64 {
    let a = samples.iter().fold(DMat3::ZERO, |acc, s| {
        let b = slip_jacobian(s);
        acc + b.transpose() * b * s.weight_n
    });
    let t = trace(a);
    if t > 0.0 {
        smallest_eigenvalue_symmetric(a * (1.0 / t))
    } else {
        0.0
    }
}

/// What a solver found, before the diagnostics of [`finish`].
struct Minimum {
    omega_rad_s: DVec3,
    iterations: u32,
    converged: bool,
    smoothing_mm_s: f64,
}

fn finish(
    model: EquilibriumModel,
    samples: &[ContactSample],
    settings: &SolverSettings,
    minimum: Minimum,
    ambiguity: Ambiguity,
) -> Equilibrium {
    let Minimum {
        omega_rad_s,
        iterations,
        converged,
        smoothing_mm_s,
    } = minimum;
    let smallest = smallest_eigenvalue_rel(samples);
    Equilibrium {
        model,
        omega_rad_s,
        iterations,
        // A non-finite answer is never converged.
        converged: converged && omega_rad_s.is_finite(),
        residual_torque_rel: residual_torque_rel(samples, omega_rad_s, smoothing_mm_s),
        underdetermined: smallest < settings.underdetermined_eigenvalue_rel
            || ambiguity.is_ambiguous(),
        ambiguity,
        smallest_eigenvalue_rel: smallest,
        slip_mm_s: samples.iter().map(|s| slip_mm_s(s, omega_rad_s)).collect(),
        smoothing_mm_s,
    }
}

/// Σ r c ω_i / Σ r c with ω_i = q × u / |q|², r = |q|: the paper's average with equal
/// slips, the dissipation solver's warm start.
pub fn paper_first_iterate(samples: &[ContactSample]) -> DVec3 {
    let (sum, total) = samples.iter().fold((DVec3::ZERO, 0.0), |(sum, total), s| {
        let r = s.point_mm.length();
        let w = r * s.weight_n;
        (
            sum + s.point_mm.cross(s.belt_velocity_mm_s) / (r * r) * w,
            total + w,
        )
    });
    if total > 0.0 {
        sum / total
    } else {
        DVec3::ZERO
    }
}

/// Solves `model` on `samples`.
pub fn solve(
    model: EquilibriumModel,
    samples: &[ContactSample],
    settings: &SolverSettings,
) -> Equilibrium {
    match model {
        EquilibriumModel::Dissipation => solve_dissipation(samples, settings),
        EquilibriumModel::Paper => solve_paper(samples, settings),
    }
}

/// Minimum-dissipation equilibrium (MODEL.md §2): Newton on the ε-smoothed power with
/// continuation in ε from the paper's average (`min_power`, whose module docs give the
/// iteration), over ω alone.
///
/// The answer is then checked for uniqueness (`minimiser_set::measure` at a minimiser
/// polished to a far smaller ε): when the least-power motions form a segment, ω is its
/// midpoint and `ambiguity` says how far the segment reaches.
pub fn solve_dissipation(samples: &[ContactSample], settings: &SolverSettings) -> Equilibrium {
    let model = EquilibriumModel::Dissipation;
    let (newton, ambiguity) = least_power_motion(samples, &[], settings);
    let mut minimum = Minimum {
        omega_rad_s: newton.omega_rad_s,
        iterations: newton.iterations,
        converged: newton.converged,
        smoothing_mm_s: newton.smoothing_mm_s,
    };
    // The residual torque certifies the Newton answer; the midpoint has the same power.
    let residual = residual_torque_rel(samples, minimum.omega_rad_s, minimum.smoothing_mm_s);
    if let Some(middle) = ambiguity.midpoint() {
        minimum.omega_rad_s = middle.omega_rad_s;
    }
    let mut answer = finish(model, samples, settings, minimum, ambiguity);
    answer.residual_torque_rel = residual;
    answer
}

/// The paper's averaging model (MODEL.md §3): ω_i = q × u / |q|², r = |q|,
/// ω* = Σ r k ω_i / Σ r k with k = c / sqrt(|u − ω* × q|² + ε²), iterated from ω* = 0.
pub fn solve_paper(samples: &[ContactSample], settings: &SolverSettings) -> Equilibrium {
    let model = EquilibriumModel::Paper;
    let (max_speed, max_radius) = scales(samples);
    if max_speed == 0.0 || max_radius == 0.0 {
        let minimum = Minimum {
            omega_rad_s: DVec3::ZERO,
            iterations: 0,
            converged: true,
            smoothing_mm_s: 0.0,
        };
        return finish(model, samples, settings, minimum, Ambiguity::default());
    }
    let smoothing = settings.smoothing_rel * max_speed;
    let omega_floor = settings.omega_floor_rel * max_speed / max_radius;
    let mut omega = DVec3::ZERO;
    let mut iterations = 0;
    let mut converged = false;
    while iterations < settings.max_iterations {
        iterations += 1;
        let mut weighted_sum = DVec3::ZERO;
        let mut weight_total = 0.0;
        for s in samples {
            let radius = s.point_mm.length();
            let alone = s.point_mm.cross(s.belt_velocity_mm_s) / (radius * radius);
            let relative = s.belt_velocity_mm_s - omega.cross(s.point_mm);
            let k = s.weight_n / (relative.length_squared() + smoothing * smoothing).sqrt();
            weighted_sum += radius * k * alone;
            weight_total += radius * k;
        }
        let next = weighted_sum / weight_total;
        let step = (next - omega).length();
        omega = next;
        if step <= settings.tolerance * omega.length().max(omega_floor) {
            converged = true;
            break;
        }
    }
    let minimum = Minimum {
        omega_rad_s: omega,
        iterations,
        converged,
        smoothing_mm_s: smoothing,
    };
    finish(model, samples, settings, minimum, Ambiguity::default())
}
