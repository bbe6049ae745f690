//! Twist mode (MODEL.md §6): the object may also translate along free directions the
//! grasp allows; (ω, v) with v in that subspace minimises the same frictional power.
//!
//! Unknowns x = (ω, β) with v = Σ β_k t_k over an orthonormal basis t_k of the free
//! subspace (1 to 3 directions), solved by the same minimum-power core as the rotation
//! case (`min_power`): the rotation solve is its case with no free directions.

use glam::DVec3;

use super::equilibrium::SolverSettings;
use super::layout::ContactSample;
use super::min_power::{LeastPower, least_power_motion, slip_with_velocity};
use super::minimiser_set::Ambiguity;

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

/// Minimum-dissipation twist (ω, v) with v in the span of `free_directions`, checked for
/// uniqueness like the rotation solve (`equilibrium::solve_dissipation`): when the
/// least-power motions form a segment, (ω, v) is its midpoint.
pub fn solve_twist(
    samples: &[ContactSample],
    free_directions: &[DVec3],
    settings: &SolverSettings,
) -> TwistEquilibrium {
    let basis = orthonormal_basis(free_directions);
    let (newton, ambiguity) = least_power_motion(samples, &basis, settings);
    let mut answer = diagnose(samples, &basis, &newton);
    if let Some(middle) = ambiguity.midpoint() {
        // The residuals certify the Newton answer; the midpoint has the same power.
        let (torque, force) = (answer.residual_torque_rel, answer.residual_force_rel);
        let midpoint = LeastPower {
            omega_rad_s: middle.omega_rad_s,
            velocity_mm_s: middle.velocity_mm_s,
            ..newton
        };
        answer = diagnose(samples, &basis, &midpoint);
        answer.residual_torque_rel = torque;
        answer.residual_force_rel = force;
    }
    answer.ambiguity = ambiguity;
    answer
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

/// The answer (ω, v) with its residuals (net friction torque and force along the free
/// directions, as fractions of Σ c |q| and Σ c) and slips.
fn diagnose(samples: &[ContactSample], basis: &[DVec3], motion: &LeastPower) -> TwistEquilibrium {
    let (omega, velocity) = (motion.omega_rad_s, motion.velocity_mm_s);
    let eps = motion.smoothing_mm_s;
    let (lever, force_scale) = residual_scales(samples);
    let slips: Vec<DVec3> = samples
        .iter()
        .map(|s| slip_with_velocity(s, omega, velocity))
        .collect();
    let (torque, force) = samples.iter().zip(&slips).fold(
        (DVec3::ZERO, DVec3::ZERO),
        |(torque, force), (s, slip)| {
            let friction = s.weight_n * *slip / (slip.length_squared() + eps * eps).sqrt();
            (torque + s.point_mm.cross(friction), force + friction)
        },
    );
    let free_force: f64 = basis
        .iter()
        .map(|t| t.dot(force).powi(2))
        .sum::<f64>()
        .sqrt();
    TwistEquilibrium {
        omega_rad_s: omega,
        velocity_mm_s: velocity,
        iterations: motion.iterations,
        // A non-finite answer is never converged.
        converged: motion.converged && omega.is_finite() && velocity.is_finite(),
        residual_torque_rel: if lever > 0.0 {
            torque.length() / lever
        } else {
            0.0
        },
        residual_force_rel: if force_scale > 0.0 {
            free_force / force_scale
        } else {
            0.0
        },
        slip_mm_s: slips,
        smoothing_mm_s: eps,
        ambiguity: Ambiguity::default(),
    }
}
