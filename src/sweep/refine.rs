//! Plans that land: a continuous refinement of a grid plan against the f64 model.
//!
//! The value-iteration grid (`detour.rs`) finds the shape of a plan: which axes, in which
//! order, for roughly how long. Its last step needs a turn about whatever rotation is left
//! inside the final grid cell, which a layout whose reachable axes form a curve (two
//! rings) almost never has. This module closes that gap: it integrates the plan through
//! the model (each segment turns the object about the hand-frame ω that the equilibrium
//! solve gives for its belt speeds: R = exp(\[ω_m\] t_m) ⋯ exp(\[ω_1\] t_1)) and adjusts every
//! segment's duration and belt speeds by damped Gauss–Newton (Levenberg–Marquardt) steps
//! on the final orientation error, the minimum-norm step that removes the error, until it
//! is below the tolerance or no step makes progress.
//!
//! For a sphere the contacts stay put as it turns, so a segment turns about one fixed ω.
//! For any other shape they move (MODEL.md §5): [`PlanModel`] then gives ω at every
//! orientation (contacts re-found on the turned object) and a segment is integrated in
//! steps of at most [`STEP_DEG`] (explicit midpoint rule, Ṙ = \[ω(R, s)\]× R), so the
//! refinement lands the plan the object really follows and `final_error_deg` is that
//! replayed error.

use glam::{DQuat, DVec3};

use super::detour::PlanSegment;

/// Largest turn of one integration step along a segment whose contacts move (degrees).
pub const STEP_DEG: f64 = 1.0;
/// Most integration steps per segment.
const MAX_STEPS_PER_SEGMENT: usize = 2000;

/// How belt speeds turn the object.
#[derive(Clone, Copy)]
pub struct PlanModel<'a> {
    /// ω (rad/s, hand frame) for belt speeds with the object turned by an orientation from
    /// its preset pose.
    pub omega_at: &'a dyn Fn(&[f64], DQuat) -> DVec3,
    /// Whether ω depends on the orientation (the contacts move); false: every segment
    /// turns about the one ω of its speeds.
    pub contacts_move: bool,
}

impl PlanModel<'_> {
    /// ω of `speeds` in the preset pose.
    fn omega(&self, speeds: &[f64]) -> DVec3 {
        (self.omega_at)(speeds, DQuat::IDENTITY)
    }

    /// The orientation after turning from `from` for `duration_s` at `speeds`.
    pub fn turn(&self, speeds: &[f64], duration_s: f64, from: DQuat) -> DQuat {
        if !self.contacts_move {
            return (DQuat::from_scaled_axis(self.omega(speeds) * duration_s) * from).normalize();
        }
        self.integrate(speeds, duration_s, from, &mut |_, _| {})
    }

    /// Integrates one segment whose contacts move: explicit midpoint steps of at most
    /// STEP_DEG; `at_midpoint(orientation, dt)` hears of every step's midpoint.
    fn integrate(
        &self,
        speeds: &[f64],
        duration_s: f64,
        from: DQuat,
        at_midpoint: &mut dyn FnMut(DQuat, f64),
    ) -> DQuat {
        let start = (self.omega_at)(speeds, from);
        let steps = ((start.length() * duration_s.abs()).to_degrees() / STEP_DEG)
            .ceil()
            .clamp(1.0, MAX_STEPS_PER_SEGMENT as f64) as usize;
        let dt = duration_s / steps as f64;
        let mut rotation = from;
        for step in 0..steps {
            let k1 = if step == 0 {
                start
            } else {
                (self.omega_at)(speeds, rotation)
            };
            let half = (DQuat::from_scaled_axis(k1 * (0.5 * dt)) * rotation).normalize();
            at_midpoint(half, dt);
            let k2 = (self.omega_at)(speeds, half);
            rotation = (DQuat::from_scaled_axis(k2 * dt) * rotation).normalize();
        }
        rotation
    }

    /// The orientation after `speeds[k]` for `durations[k]`, one after another, from the
    /// preset pose; `omegas` are the fixed models' ω of each segment (unused when the
    /// contacts move).
    fn reached(&self, speeds: &[Vec<f64>], omegas: &[DVec3], durations: &[f64]) -> DQuat {
        if self.contacts_move {
            speeds
                .iter()
                .zip(durations)
                .fold(DQuat::IDENTITY, |rotation, (s, t)| {
                    self.turn(s, *t, rotation)
                })
        } else {
            replay_omegas(omegas, durations)
        }
    }
}

/// A layout's dissipation-model answers with the object turned (MODEL.md §5): the contacts
/// re-found on the turned object when they move, the preset pose's otherwise. Where a
/// ring cannot be placed on the turned object (its finger along the turned normal), the
/// object is taken not to turn.
pub struct TurningLayout<'a> {
    /// The layout in its preset pose.
    pub layout: &'a crate::model::Layout,
    /// The solver's settings.
    pub settings: crate::model::equilibrium::SolverSettings,
}

impl TurningLayout<'_> {
    fn samples_at(&self, speeds: &[f64], r: DQuat) -> Option<Vec<crate::model::ContactSample>> {
        if self.layout.contacts_move() {
            self.layout.turned(r).ok().map(|l| l.samples(speeds))
        } else {
            Some(self.layout.samples(speeds))
        }
    }

    /// ω (rad/s, hand frame) at `speeds` with the object turned by `r`.
    pub fn omega_at(&self, speeds: &[f64], r: DQuat) -> DVec3 {
        self.samples_at(speeds, r)
            .map(|s| crate::model::equilibrium::solve_dissipation(&s, &self.settings).omega_rad_s)
            .unwrap_or(DVec3::ZERO)
    }

    /// The frictional power (mW) at `speeds` with the object turned by `r`.
    pub fn power_at(&self, speeds: &[f64], r: DQuat) -> f64 {
        self.samples_at(speeds, r)
            .map(|s| {
                let omega =
                    crate::model::equilibrium::solve_dissipation(&s, &self.settings).omega_rad_s;
                crate::model::equilibrium::frictional_power(&s, omega)
            })
            .unwrap_or(0.0)
    }
}

/// Visits the orientations a plan passes through, from the preset pose: each segment's
/// start and end and, where the contacts move, the midpoint of every integration step
/// ([`PlanModel::turn`]'s); `visit(segment index, orientation)`.
pub fn visit_path(
    model: &PlanModel,
    segments: &[PlanSegment],
    visit: &mut dyn FnMut(usize, DQuat),
) {
    let mut from = DQuat::IDENTITY;
    for (k, segment) in segments.iter().enumerate() {
        visit(k, from);
        from = if model.contacts_move {
            model.integrate(
                &segment.speeds_mm_s,
                segment.duration_s,
                from,
                &mut |half, _| visit(k, half),
            )
        } else {
            model.turn(&segment.speeds_mm_s, segment.duration_s, from)
        };
        visit(k, from);
    }
}

/// Integrates a plan from the preset pose through `model`; returns the orientation at the
/// start of every segment and at the end (one more than the segments).
pub fn replay_on(model: &PlanModel, segments: &[PlanSegment]) -> Vec<DQuat> {
    let mut path = vec![DQuat::IDENTITY];
    for segment in segments {
        let from = path[path.len() - 1];
        path.push(model.turn(&segment.speeds_mm_s, segment.duration_s, from));
    }
    path
}

/// The frictional energy (mJ) of each segment of a plan through `model`:
/// `power_at(speeds, orientation)` (mW) integrated along the segment (constant when the
/// contacts do not move, as [`replay_energy_mj`]; otherwise in the same steps as
/// [`PlanModel::turn`], at their midpoints).
pub fn replay_energy_on(
    model: &PlanModel,
    segments: &[PlanSegment],
    power_at: &dyn Fn(&[f64], DQuat) -> f64,
) -> Vec<f64> {
    if !model.contacts_move {
        return segments
            .iter()
            .map(|segment| power_at(&segment.speeds_mm_s, DQuat::IDENTITY) * segment.duration_s)
            .collect();
    }
    let path = replay_on(model, segments);
    segments
        .iter()
        .zip(&path)
        .map(|(segment, &from)| {
            let mut energy = 0.0;
            model.integrate(
                &segment.speeds_mm_s,
                segment.duration_s,
                from,
                &mut |half, dt| energy += power_at(&segment.speeds_mm_s, half) * dt,
            );
            energy
        })
        .collect()
}

/// Settings of the refinement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineSettings {
    /// Stop when the final orientation error is at most this (degrees).
    pub tolerance_deg: f64,
    /// Most Gauss–Newton steps.
    pub max_steps: u32,
}

impl Default for RefineSettings {
    fn default() -> Self {
        Self {
            tolerance_deg: 0.5,
            max_steps: 200,
        }
    }
}

/// The refinement's result.
#[derive(Clone, Debug, PartialEq)]
pub struct Refined {
    /// The refined segments (axis and angle recomputed from the model).
    pub segments: Vec<PlanSegment>,
    /// Final orientation error of the refined plan, replayed (degrees).
    pub final_error_deg: f64,
    /// Final orientation error of the plan it started from (degrees).
    pub start_error_deg: f64,
    /// Gauss–Newton steps taken.
    pub steps: u32,
    /// Whether the error is within the tolerance.
    pub within_tolerance: bool,
}

/// The rotation angle of `q` (degrees, in [0, 180]; atan2, exact for tiny angles too).
pub fn rotation_angle_deg(q: DQuat) -> f64 {
    (2.0 * DVec3::new(q.x, q.y, q.z).length().atan2(q.w.abs())).to_degrees()
}

/// Integrates a plan from the identity: each segment turns the object about
/// `omega_of(its belt speeds)` (hand frame) for its duration.
pub fn replay(segments: &[PlanSegment], omega_of: &dyn Fn(&[f64]) -> DVec3) -> DQuat {
    segments.iter().fold(DQuat::IDENTITY, |rotation, segment| {
        (DQuat::from_scaled_axis(omega_of(&segment.speeds_mm_s) * segment.duration_s) * rotation)
            .normalize()
    })
}

/// Integrates a plan's frictional energy from the start: each segment loses
/// `power_of(its belt speeds)` (mW) for its duration, Σ P_k · duration_k (mJ; MODEL.md §8).
/// On a sphere the contacts stay put as it turns, so each segment's power is constant.
pub fn replay_energy_mj(segments: &[PlanSegment], power_of: &dyn Fn(&[f64]) -> f64) -> f64 {
    segments
        .iter()
        .map(|segment| power_of(&segment.speeds_mm_s) * segment.duration_s)
        .sum()
}

/// The error rotation vector log(R R_target⁻¹) (radians, hand frame).
fn error_vector(reached: DQuat, target: DQuat) -> DVec3 {
    let mut e = reached * target.inverse();
    if e.w < 0.0 {
        e = -e;
    }
    e.to_scaled_axis()
}

/// Integrates segments given as (ω, duration) pairs from the identity.
fn replay_omegas(omegas: &[DVec3], durations_s: &[f64]) -> DQuat {
    omegas
        .iter()
        .zip(durations_s)
        .fold(DQuat::IDENTITY, |rotation, (omega, duration_s)| {
            (DQuat::from_scaled_axis(*omega * *duration_s) * rotation).normalize()
        })
}

/// Extra manoeuvres tried when durations and speeds alone stop making progress.
const MAX_COMMUTATORS: usize = 3;
/// Gauss–Newton stops after this many steps in a row that gain less than 0.1 % each.
const STALLED_STEPS: u32 = 5;
/// Angle each turn of an added commutator starts with (degrees).
const COMMUTATOR_START_DEG: f64 = 3.0;

/// A plan being refined: per segment its belt speeds, ω (in the preset pose) and
/// duration.
struct Plan<'a> {
    speeds: Vec<Vec<f64>>,
    omegas: Vec<DVec3>,
    durations: Vec<f64>,
    model: PlanModel<'a>,
    target: DQuat,
}

impl Plan<'_> {
    fn error(&self) -> DVec3 {
        error_vector(
            self.model
                .reached(&self.speeds, &self.omegas, &self.durations),
            self.target,
        )
    }

    /// A commutator X·Y·X⁻¹·Y⁻¹ of the two candidate speed vectors whose axes are closest
    /// to orthogonal (the plan's own speeds and each ring alone at full speed): its net
    /// turn is about ω_X × ω_Y, a direction the plan's axes may lack.
    fn add_commutator(&mut self, max_speeds_mm_s: &[f64]) {
        let mut candidates: Vec<Vec<f64>> = self.speeds.clone();
        for (ring, max) in max_speeds_mm_s.iter().enumerate() {
            let mut alone = vec![0.0; max_speeds_mm_s.len()];
            alone[ring] = *max;
            candidates.push(alone);
        }
        let axes: Vec<DVec3> = candidates.iter().map(|s| self.model.omega(s)).collect();
        let mut best: Option<(f64, usize, usize)> = None;
        for i in 0..axes.len() {
            for j in i + 1..axes.len() {
                let (a, b) = (axes[i], axes[j]);
                if a.length() == 0.0 || b.length() == 0.0 {
                    continue;
                }
                let sine = a.normalize().cross(b.normalize()).length();
                if best.is_none_or(|(s, _, _)| sine > s) {
                    best = Some((sine, i, j));
                }
            }
        }
        let Some((_, i, j)) = best else { return };
        for (speeds, sign) in [(i, 1.0), (j, 1.0), (i, -1.0), (j, -1.0)] {
            let turn: Vec<f64> = candidates[speeds].iter().map(|s| s * sign).collect();
            let omega = axes[speeds] * sign;
            self.durations
                .push(COMMUTATOR_START_DEG.to_radians() / omega.length());
            self.speeds.push(turn);
            self.omegas.push(omega);
        }
    }

    /// Damped Gauss–Newton on every duration and belt speed until the error is below
    /// `goal_rad` or no step lowers it; returns the steps taken.
    fn gauss_newton(&mut self, goal_rad: f64, max_steps: u32, max_speeds_mm_s: &[f64]) -> u32 {
        let speed_scale = max_speeds_mm_s
            .iter()
            .cloned()
            .fold(0.0, f64::max)
            .max(1e-9);
        let mut error = self.error();
        let mut steps = 0;
        let mut damping = 1e-6;
        let mut stalled = 0;
        while steps < max_steps && error.length() > goal_rad && stalled < STALLED_STEPS {
            steps += 1;
            let before = error.length();
            // Jacobian columns by central differences, each with its weight in the step
            // (a whole belt speed counts like a second of duration). Durations need no
            // new solve; a segment's speeds change only its own ω.
            let mut columns: Vec<(DVec3, f64)> = Vec::new();
            let model = self.model;
            let target = self.target;
            let replay_error = |speeds: &[Vec<f64>], omegas: &[DVec3], durations: &[f64]| {
                error_vector(model.reached(speeds, omegas, durations), target)
            };
            for k in 0..self.durations.len() {
                let h = 1e-4;
                let (mut plus, mut minus) = (self.durations.clone(), self.durations.clone());
                plus[k] += h;
                minus[k] -= h;
                let d = (replay_error(&self.speeds, &self.omegas, &plus)
                    - replay_error(&self.speeds, &self.omegas, &minus))
                    / (2.0 * h);
                columns.push((d, 1.0));
            }
            for k in 0..self.speeds.len() {
                for ring in 0..self.speeds[k].len() {
                    let h = 1e-4 * speed_scale;
                    let (mut up, mut down) = (self.speeds.clone(), self.speeds.clone());
                    up[k][ring] += h;
                    down[k][ring] -= h;
                    let (mut plus, mut minus) = (self.omegas.clone(), self.omegas.clone());
                    if !model.contacts_move {
                        plus[k] = model.omega(&up[k]);
                        minus[k] = model.omega(&down[k]);
                    }
                    let d = (replay_error(&up, &plus, &self.durations)
                        - replay_error(&down, &minus, &self.durations))
                        / (2.0 * h);
                    columns.push((d, 1.0 / (speed_scale * speed_scale)));
                }
            }
            let mut normal = glam::DMat3::ZERO;
            for (c, w) in &columns {
                normal += glam::DMat3::from_cols(*c * c.x, *c * c.y, *c * c.z) * *w;
            }
            let trace = (normal.x_axis.x + normal.y_axis.y + normal.z_axis.z).max(1e-300);
            let mut improved = false;
            for _ in 0..12 {
                // The minimum-norm damped step Δ = −W Jᵀ (J W Jᵀ + μ tr I)⁻¹ e.
                let regularised =
                    normal + glam::DMat3::from_diagonal(DVec3::splat(damping * trace));
                let y = regularised.inverse() * error;
                let mut durations = self.durations.clone();
                let mut speeds = self.speeds.clone();
                let mut index = 0;
                for t in &mut durations {
                    let (c, w) = columns[index];
                    *t = (*t - w * c.dot(y)).max(0.0);
                    index += 1;
                }
                for segment in &mut speeds {
                    for (s, max) in segment.iter_mut().zip(max_speeds_mm_s) {
                        let (c, w) = columns[index];
                        *s = (*s - w * c.dot(y)).clamp(-max, *max);
                        index += 1;
                    }
                }
                let omegas: Vec<DVec3> = speeds.iter().map(|s| model.omega(s)).collect();
                let trial = replay_error(&speeds, &omegas, &durations);
                if trial.is_finite() && trial.length() < error.length() {
                    (self.durations, self.speeds, self.omegas) = (durations, speeds, omegas);
                    error = trial;
                    damping = (damping * 0.3).max(1e-9);
                    improved = true;
                    break;
                }
                damping *= 10.0;
            }
            if !improved {
                break;
            }
            // Steps that win less than a tenth of a percent each are no progress either.
            if error.length() > (1.0 - 1e-3) * before {
                stalled += 1;
            } else {
                stalled = 0;
            }
        }
        steps
    }
}

/// Refines `segments` so that, integrated through `omega_of`, they end at `target`:
/// Gauss–Newton on every duration and belt speed, and when that stalls short of the
/// tolerance, up to `MAX_COMMUTATORS` commutator manoeuvres appended to supply the
/// missing direction. `max_speeds_mm_s` bounds each ring's belt speed.
pub fn refine_plan(
    segments: &[PlanSegment],
    target: DQuat,
    omega_of: &dyn Fn(&[f64]) -> DVec3,
    max_speeds_mm_s: &[f64],
    settings: &RefineSettings,
) -> Refined {
    let omega_at = |speeds: &[f64], _: DQuat| omega_of(speeds);
    let model = PlanModel {
        omega_at: &omega_at,
        contacts_move: false,
    };
    refine_plan_on(&model, segments, target, max_speeds_mm_s, settings)
}

/// [`refine_plan`] through `model`: when the contacts move, every replay integrates the
/// plan with the contacts re-found along the way, so the refined plan lands as the object
/// really turns.
pub fn refine_plan_on(
    model: &PlanModel,
    segments: &[PlanSegment],
    target: DQuat,
    max_speeds_mm_s: &[f64],
    settings: &RefineSettings,
) -> Refined {
    let speeds: Vec<Vec<f64>> = segments.iter().map(|s| s.speeds_mm_s.clone()).collect();
    let mut plan = Plan {
        omegas: speeds.iter().map(|s| model.omega(s)).collect(),
        speeds,
        durations: segments.iter().map(|s| s.duration_s).collect(),
        model: *model,
        target,
    };
    let start_error_deg = rotation_angle_deg(
        model.reached(&plan.speeds, &plan.omegas, &plan.durations) * target.inverse(),
    );
    let tolerance_rad = settings.tolerance_deg.to_radians();
    let mut steps = 0;
    if !segments.is_empty() {
        steps += plan.gauss_newton(0.1 * tolerance_rad, settings.max_steps, max_speeds_mm_s);
        for _ in 0..MAX_COMMUTATORS {
            if plan.error().length() <= tolerance_rad {
                break;
            }
            plan.add_commutator(max_speeds_mm_s);
            steps += plan.gauss_newton(0.1 * tolerance_rad, settings.max_steps, max_speeds_mm_s);
        }
    }
    let error = plan.error();
    let (speeds, omegas, durations) = (plan.speeds, plan.omegas, plan.durations);
    let final_error_deg = error.length().to_degrees();
    let mut refined: Vec<PlanSegment> = speeds
        .into_iter()
        .zip(omegas)
        .zip(durations)
        .filter(|(_, duration_s)| *duration_s > 0.0)
        .map(|((speeds_mm_s, omega), duration_s)| PlanSegment {
            speeds_mm_s,
            axis: omega.normalize_or_zero().to_array(),
            duration_s,
            angle_deg: (omega.length() * duration_s).to_degrees(),
        })
        .collect();
    if model.contacts_move {
        // Each segment's axis where it starts, and the angle it really turns.
        let path = replay_on(model, &refined);
        for (segment, ends) in refined.iter_mut().zip(path.windows(2)) {
            let omega = (model.omega_at)(&segment.speeds_mm_s, ends[0]);
            segment.axis = omega.normalize_or_zero().to_array();
            segment.angle_deg = rotation_angle_deg(ends[1] * ends[0].inverse());
        }
    }
    Refined {
        segments: refined,
        final_error_deg,
        start_error_deg,
        steps,
        within_tolerance: final_error_deg <= settings.tolerance_deg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two fixed axes x and y (ω independent of the speeds' size but linear in them):
    /// a plan X(90°) lands a 90° turn about x exactly; started 20 % short, the
    /// refinement restores the duration.
    #[test]
    fn a_short_segment_is_lengthened_until_the_plan_lands() {
        let omega_of = |s: &[f64]| DVec3::new(s[0], s[1], 0.0) * 0.1;
        let target = DQuat::from_axis_angle(DVec3::X, 90f64.to_radians());
        let exact = 90f64.to_radians() / 1.0;
        let segments = vec![PlanSegment {
            speeds_mm_s: vec![10.0, 0.0],
            axis: [1.0, 0.0, 0.0],
            duration_s: 0.8 * exact,
            angle_deg: 72.0,
        }];
        let refined = refine_plan(
            &segments,
            target,
            &omega_of,
            &[10.0, 10.0],
            &RefineSettings::default(),
        );
        assert!((refined.start_error_deg - 18.0).abs() < 1e-6);
        assert!(
            refined.within_tolerance && refined.final_error_deg < 0.05,
            "{refined:?}"
        );
        let replayed = replay(&refined.segments, &omega_of);
        assert!(rotation_angle_deg(replayed * target.inverse()) < 0.05);
    }
}
