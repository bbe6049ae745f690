//! The inverse command: the belt speeds that turn the object about a given hand-frame axis,
//! as fast as the rings allow (MODEL.md §4: the coverage map is also a controller).
//!
//! The coverage map gives a start: the winners of the reached pixels near the axis. Each
//! start is refined on the f64 model beyond the map's pixel:
//! 1. Gauss–Newton on the axis error. With â(s) = ω(s)/|ω(s)| and e₁, e₂ ⊥ the requested
//!    axis, the residual r = (â·e₁, â·e₂) is the error's sine in two directions; the damped
//!    minimum-norm step Δs = −Jᵀ(JJᵀ + λI)⁻¹r (J by finite differences) removes it.
//! 2. Speed ascent along the directions that keep the axis (the null space of J): with
//!    four or more rings many speed directions give the same axis.
//!
//! After every step the speeds are scaled onto the surface of the speed box
//! (max_i |s_i| / s_max,i = 1): ω is homogeneous of degree 1 in s, so this keeps the axis
//! and gives the largest |ω| along that speed direction.

use glam::DVec3;

use crate::model::Layout;
use crate::model::equilibrium::{self, EquilibriumModel, SolverSettings};

use super::cpu::solve::speed_vector;
use super::schedule::{SetupResult, SweepSchedule};

/// Map pixels whose centre lies within this angle of the requested axis give starts.
pub const START_RADIUS_DEG: f64 = 4.0;
/// Without such pixels, the starts are the winners of this many nearest reached pixels.
pub const NEAREST_STARTS: usize = 8;
/// Most starts refined.
pub const MAX_STARTS: usize = 24;
/// The axis error the Gauss–Newton stage stops at (degrees).
pub const AXIS_TOLERANCE_DEG: f64 = 1e-3;
/// An axis counts as reached when the command lands within this angle of it (degrees).
pub const REACHED_DEG: f64 = 0.1;
/// Most Gauss–Newton iterations per start.
const MAX_NEWTON: u32 = 40;
/// Most accepted ascent steps per start.
const MAX_ASCENT: u32 = 24;

/// The command found for an axis.
#[derive(Clone, Debug, PartialEq)]
pub struct BeltCommand {
    /// Belt speeds (mm/s), per ring, on the surface of the speed box.
    pub speeds_mm_s: Vec<f64>,
    /// The equilibrium at those speeds (rad/s, hand frame).
    pub omega_rad_s: DVec3,
    /// Angle between the requested axis and ω (degrees).
    pub angle_error_deg: f64,
    /// Starts refined.
    pub starts: usize,
}

impl BeltCommand {
    /// Whether the command turns the object about the requested axis (within
    /// [`REACHED_DEG`]).
    pub fn reaches(&self) -> bool {
        self.angle_error_deg <= REACHED_DEG
    }
}

/// The starting speeds the coverage map of `result` offers for `axis`: the winners of the
/// reached pixels within [`START_RADIUS_DEG`] (fastest first), or of the
/// [`NEAREST_STARTS`] nearest reached pixels when none is that near.
pub fn starts_from_map(plan: &SweepSchedule, result: &SetupResult, axis: DVec3) -> Vec<Vec<f64>> {
    let nside = plan.coverage.nside;
    let mut reached: Vec<(f64, f32, u32)> = result
        .map_winner
        .iter()
        .zip(&result.map_speed_rad_s)
        .enumerate()
        .filter(|(_, (winner, speed))| **winner > 0 && **speed > 0.0)
        .map(|(pixel, (&winner, &speed))| {
            let centre = crate::healpix::pixel_to_vec_nest(nside, pixel as u32);
            (centre.angle_between(axis).to_degrees(), speed, winner)
        })
        .collect();
    let near: Vec<(f64, f32, u32)> = reached
        .iter()
        .copied()
        .filter(|(angle, _, _)| *angle <= START_RADIUS_DEG)
        .collect();
    let chosen = if near.is_empty() {
        reached.sort_by(|a, b| a.0.total_cmp(&b.0));
        reached.truncate(NEAREST_STARTS);
        reached
    } else {
        let mut near = near;
        near.sort_by(|a, b| b.1.total_cmp(&a.1));
        near.truncate(MAX_STARTS);
        near
    };
    let (setup, _, max_speeds) = super::kernel_types::gpu_setup_data(
        &result.setup.layout,
        result.setup.index as u32,
        plan.coverage.stall_rel,
    );
    let params = plan.params(1);
    let rings = setup.ring_count as usize;
    chosen
        .into_iter()
        .map(|(_, _, winner)| {
            let sample = (winner - 1) / 2;
            let sign = if (winner - 1) % 2 == 1 { -1.0 } else { 1.0 };
            speed_vector(&params, &setup, &max_speeds, sample)[..rings]
                .iter()
                .map(|s| f64::from(*s) * sign)
                .collect()
        })
        .collect()
}

/// The fastest command found for `axis` (unit, hand frame) from `starts`, each refined on
/// the f64 `model` of `layout`, never below the stall floor `stall_rad_s` (the sweeps'
/// "no rotation"); `None` when no start turns the object at all.
pub fn command_for_axis(
    layout: &Layout,
    model: EquilibriumModel,
    axis: DVec3,
    stall_rad_s: f64,
    starts: &[Vec<f64>],
) -> Option<BeltCommand> {
    let problem = Problem::new(layout, model, axis, stall_rad_s);
    let mut best: Option<BeltCommand> = None;
    for start in starts {
        let Some(found) = problem.refine(start) else {
            continue;
        };
        let better = match &best {
            None => true,
            // Reaching the axis first, then speed; among misses the smaller error.
            Some(b) => match (found.reaches(), b.reaches()) {
                (true, false) => true,
                (false, true) => false,
                (true, true) => found.omega_rad_s.length() > b.omega_rad_s.length(),
                (false, false) => found.angle_error_deg < b.angle_error_deg,
            },
        };
        if better {
            best = Some(found);
        }
    }
    best.map(|b| BeltCommand {
        starts: starts.len(),
        ..b
    })
}

/// One axis to reach with one layout.
struct Problem<'a> {
    layout: &'a Layout,
    model: EquilibriumModel,
    axis: DVec3,
    /// Two unit vectors perpendicular to the axis and each other.
    basis: [DVec3; 2],
    max_speeds_mm_s: Vec<f64>,
    /// The largest top speed (mm/s): the scale of finite differences and ascent steps.
    largest_speed_mm_s: f64,
    /// |ω| below this is no rotation (rad/s).
    stall_rad_s: f64,
    settings: SolverSettings,
}

impl<'a> Problem<'a> {
    fn new(layout: &'a Layout, model: EquilibriumModel, axis: DVec3, stall_rad_s: f64) -> Self {
        let axis = axis.normalize();
        let (e1, e2) = axis.any_orthonormal_pair();
        let max_speeds_mm_s: Vec<f64> = layout.rings.iter().map(|r| r.max_speed_mm_s).collect();
        let largest_speed_mm_s = max_speeds_mm_s.iter().fold(0.0, |m: f64, s| m.max(*s));
        Self {
            layout,
            model,
            axis,
            basis: [e1, e2],
            max_speeds_mm_s,
            largest_speed_mm_s,
            stall_rad_s,
            settings: SolverSettings::default(),
        }
    }

    fn omega(&self, speeds: &[f64]) -> DVec3 {
        equilibrium::solve(self.model, &self.layout.samples(speeds), &self.settings).omega_rad_s
    }

    /// `speeds` scaled onto the surface of the speed box (`None` for all zero).
    fn on_box(&self, speeds: &[f64]) -> Option<Vec<f64>> {
        let largest = speeds
            .iter()
            .zip(&self.max_speeds_mm_s)
            .map(|(s, m)| s.abs() / m)
            .fold(0.0, f64::max);
        (largest > 0.0).then(|| speeds.iter().map(|s| s / largest).collect())
    }

    /// The residual (â·e₁, â·e₂) of ω, with ω pointing along +axis (`None`: no turn, a
    /// stall, or turning the other way round).
    fn residual(&self, omega: DVec3) -> Option<[f64; 2]> {
        let speed = omega.length();
        if speed == 0.0 || speed < self.stall_rad_s || omega.dot(self.axis) <= 0.0 {
            return None;
        }
        let a = omega / speed;
        Some([a.dot(self.basis[0]), a.dot(self.basis[1])])
    }

    fn angle_deg(&self, omega: DVec3) -> f64 {
        if omega.length() == 0.0 {
            return 180.0;
        }
        omega.angle_between(self.axis).to_degrees()
    }

    /// ∂r/∂s (2 × rings) by forward differences, with r at `speeds`.
    fn jacobian(&self, speeds: &[f64], r: [f64; 2]) -> Option<Vec<[f64; 2]>> {
        let h = 1e-5 * self.largest_speed_mm_s;
        (0..speeds.len())
            .map(|i| {
                let mut shifted = speeds.to_vec();
                shifted[i] += h;
                let ri = self.residual(self.omega(&shifted))?;
                Some([(ri[0] - r[0]) / h, (ri[1] - r[1]) / h])
            })
            .collect()
    }

    /// The damped minimum-norm step −Jᵀ(JJᵀ + λI)⁻¹ v for a 2-vector `v`.
    fn min_norm_step(j: &[[f64; 2]], v: [f64; 2], lambda: f64) -> Vec<f64> {
        let (mut a, mut b, mut d) = (lambda, 0.0, lambda);
        for col in j {
            a += col[0] * col[0];
            b += col[0] * col[1];
            d += col[1] * col[1];
        }
        let det = a * d - b * b;
        if det.abs() < 1e-300 {
            return vec![0.0; j.len()];
        }
        let y = [(d * v[0] - b * v[1]) / det, (a * v[1] - b * v[0]) / det];
        j.iter()
            .map(|col| -(col[0] * y[0] + col[1] * y[1]))
            .collect()
    }

    /// Gauss–Newton from `speeds` until the axis error is below AXIS_TOLERANCE_DEG or no
    /// step helps: the speeds (on the box) and ω there.
    fn land(&self, speeds: Vec<f64>) -> Option<(Vec<f64>, DVec3)> {
        let mut speeds = self.on_box(&speeds)?;
        let mut omega = self.omega(&speeds);
        // A start turning the other way round turns this way with the speeds reversed.
        if omega.dot(self.axis) < 0.0 {
            speeds.iter_mut().for_each(|s| *s = -*s);
            omega = -omega;
        }
        if omega.length() < self.stall_rad_s {
            return None;
        }
        let mut lambda = 1e-6;
        for _ in 0..MAX_NEWTON {
            if self.angle_deg(omega) <= AXIS_TOLERANCE_DEG {
                break;
            }
            let Some(r) = self.residual(omega) else {
                break;
            };
            let Some(j) = self.jacobian(&speeds, r) else {
                break;
            };
            let mut improved = false;
            for _ in 0..12 {
                let step = Self::min_norm_step(&j, r, lambda);
                let trial: Vec<f64> = speeds.iter().zip(&step).map(|(s, d)| s + d).collect();
                if let Some(trial) = self.on_box(&trial) {
                    let trial_omega = self.omega(&trial);
                    if self.residual(trial_omega).is_some()
                        && self.angle_deg(trial_omega) < self.angle_deg(omega)
                    {
                        speeds = trial;
                        omega = trial_omega;
                        lambda = (lambda * 0.1).max(1e-12);
                        improved = true;
                        break;
                    }
                }
                lambda *= 10.0;
            }
            if !improved {
                break;
            }
        }
        Some((speeds, omega))
    }

    /// Lands `start` on the axis, then climbs in speed along the directions that keep it.
    /// Jacobians need |ω| above the stall floor at shifted speeds too: the Gauss–Newton
    /// stage stops where a step would stall.
    fn refine(&self, start: &[f64]) -> Option<BeltCommand> {
        let (mut speeds, mut omega) = self.land(start.to_vec())?;
        if self.angle_deg(omega) <= REACHED_DEG && speeds.len() > 3 {
            let mut step_size = 0.05;
            let mut accepted = 0;
            while accepted < MAX_ASCENT && step_size > 1e-4 {
                let Some(trial) = self.ascent_step(&speeds, omega, step_size) else {
                    step_size *= 0.5;
                    continue;
                };
                let Some((landed, landed_omega)) = self.land(trial) else {
                    step_size *= 0.5;
                    continue;
                };
                if self.angle_deg(landed_omega) <= REACHED_DEG
                    && landed_omega.length() > omega.length() * (1.0 + 1e-6)
                {
                    speeds = landed;
                    omega = landed_omega;
                    accepted += 1;
                } else {
                    step_size *= 0.5;
                }
            }
        }
        Some(BeltCommand {
            angle_error_deg: self.angle_deg(omega),
            speeds_mm_s: speeds,
            omega_rad_s: omega,
            starts: 1,
        })
    }

    /// A step of relative size `step_size` along the gradient of |ω| projected onto the
    /// null space of the axis residual's Jacobian (`None`: no such direction).
    fn ascent_step(&self, speeds: &[f64], omega: DVec3, step_size: f64) -> Option<Vec<f64>> {
        let r = self.residual(omega)?;
        let j = self.jacobian(speeds, r)?;
        let h = 1e-5 * self.largest_speed_mm_s;
        let speed = omega.dot(self.axis);
        let gradient: Vec<f64> = (0..speeds.len())
            .map(|i| {
                let mut shifted = speeds.to_vec();
                shifted[i] += h;
                // The speed once scaled back onto the box, so that growing every speed
                // at once is no gain.
                let shifted = self.on_box(&shifted)?;
                Some((self.omega(&shifted).dot(self.axis) - speed) / h)
            })
            .collect::<Option<_>>()?;
        // g − Jᵀ(JJᵀ)⁻¹J g: the part of the gradient that leaves the axis alone.
        let jg = [
            j.iter().zip(&gradient).map(|(c, g)| c[0] * g).sum::<f64>(),
            j.iter().zip(&gradient).map(|(c, g)| c[1] * g).sum::<f64>(),
        ];
        let correction = Self::min_norm_step(&j, jg, 1e-12);
        let direction: Vec<f64> = gradient
            .iter()
            .zip(&correction)
            .map(|(g, c)| g + c)
            .collect();
        let norm = direction.iter().map(|d| d * d).sum::<f64>().sqrt();
        if norm.is_nan() || norm <= 0.0 {
            return None;
        }
        let scale = step_size * self.largest_speed_mm_s / norm;
        Some(
            speeds
                .iter()
                .zip(&direction)
                .map(|(s, d)| s + scale * d)
                .collect(),
        )
    }
}
