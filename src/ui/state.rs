//! What the views draw: the preset being explored, the belt speeds and their live solve,
//! the cameras, and the sweep results that have arrived. Cloneable, so that an export or
//! the headless renderer draws exactly the state the window shows.

use std::sync::Arc;

use glam::DVec3;

use super::camera::Orbit;
use crate::engine::DetourOutcome;
use crate::model::equilibrium::{self, SolverSettings};
use crate::model::twist::solve_twist;
use crate::model::{Layout, Motion, Shape};
use crate::preset::Preset;
use crate::sweep::schedule::SetupResult;

/// The equilibrium for the current belt speeds (MODEL.md §2, or §6 in twist mode).
#[derive(Clone, Debug, PartialEq)]
pub struct LiveSolution {
    /// Angular velocity ω (rad/s, hand frame).
    pub omega_rad_s: DVec3,
    /// Twist mode: translation velocity v (mm/s); `None` in rotation mode.
    pub velocity_mm_s: Option<DVec3>,
    /// Relative residual torque at the answer.
    pub residual_torque_rel: f64,
    /// Iterations the solver took.
    pub iterations: u32,
    /// Whether it met its stopping criterion.
    pub converged: bool,
    /// Below this |ω| (rad/s) the object counts as not turning (the sweeps' stall floor).
    pub stall_rad_s: f64,
    /// How far equally good motions reach (MODEL.md §2); ω is the middle of the set.
    pub ambiguity: crate::model::Ambiguity,
}

impl LiveSolution {
    /// Solves `preset`'s model for `speeds_mm_s` (one per ring).
    pub fn solve(preset: &Preset, speeds_mm_s: &[f64]) -> Self {
        Self::solve_on(preset, &preset.layout, speeds_mm_s)
    }

    /// Solves `preset`'s model on `layout` (the preset's, or it with the object turned).
    pub fn solve_on(preset: &Preset, layout: &Layout, speeds_mm_s: &[f64]) -> Self {
        let settings = SolverSettings::default();
        let samples = layout.samples(speeds_mm_s);
        let max_speed = speeds_mm_s.iter().fold(0.0_f64, |m, s| m.max(s.abs()));
        let max_radius = samples
            .iter()
            .map(|s| s.point_mm.length())
            .fold(0.0, f64::max);
        let stall_rad_s = preset.coverage.stall_rel * max_speed / max_radius.max(1e-300);
        match &preset.motion {
            Motion::Rotation => {
                let e = equilibrium::solve(preset.equilibrium, &samples, &settings);
                Self {
                    omega_rad_s: e.omega_rad_s,
                    velocity_mm_s: None,
                    residual_torque_rel: e.residual_torque_rel,
                    iterations: e.iterations,
                    converged: e.converged,
                    stall_rad_s,
                    ambiguity: e.ambiguity,
                }
            }
            Motion::Twist(free) => {
                let t = solve_twist(&samples, free, &settings);
                Self {
                    omega_rad_s: t.omega_rad_s,
                    velocity_mm_s: Some(t.velocity_mm_s),
                    residual_torque_rel: t.residual_torque_rel,
                    iterations: t.iterations,
                    converged: t.converged,
                    stall_rad_s,
                    ambiguity: t.ambiguity,
                }
            }
        }
    }

    /// Whether the object turns (|ω| above the stall floor).
    pub fn turns(&self) -> bool {
        self.omega_rad_s.length() > self.stall_rad_s
    }
}

/// How the latest sweep stands.
#[derive(Clone, Debug, PartialEq)]
pub enum SweepState {
    /// No sweep was run for this preset.
    NotRun,
    /// Running: solves done of the total.
    Running {
        /// Solves done.
        done: u64,
        /// Solves in all.
        total: u64,
    },
    /// Every setup is in.
    Completed {
        /// Wall time (s).
        seconds: f64,
        /// `gpu` or `cpu`.
        backend_name: &'static str,
        /// The adapter.
        backend: String,
    },
    /// Cancel was asked for; the worker finishes its current chunk.
    Cancelling,
    /// Cancelled; the setups shown are the ones that finished.
    Cancelled,
    /// It failed.
    Failed(String),
}

/// One preset of a side-by-side comparison and its own setup's results.
#[derive(Clone, Debug)]
pub struct ComparePane {
    /// The preset.
    pub preset: Preset,
    /// Its own setup, once swept.
    pub result: Option<Arc<SetupResult>>,
    /// Progress or failure.
    pub state: SweepState,
}

/// Everything a view draws.
#[derive(Clone, Debug)]
pub struct ViewState {
    /// The preset being explored, with the user's edits.
    pub preset: Preset,
    /// Belt speed of each ring (mm/s).
    pub speeds_mm_s: Vec<f64>,
    /// The equilibrium for those speeds.
    pub solution: LiveSolution,
    /// Camera of the 3D scene.
    pub scene_orbit: Orbit,
    /// Camera of the coverage spheres.
    pub sphere_orbit: Orbit,
    /// Results of the latest sweep, in setup order.
    pub results: Arc<Vec<Arc<SetupResult>>>,
    /// How that sweep stands.
    pub sweep_state: SweepState,
    /// Which result the coverage views show (index into `results`).
    pub selected_setup: usize,
    /// The layout was edited after the sweep: the results describe the old layout.
    pub results_stale: bool,
    /// Presets shown side by side.
    pub compare: Vec<ComparePane>,
    /// Detour costs of one setup (its index in `results`), once computed.
    pub detours: Option<(usize, Arc<DetourOutcome>)>,
    /// The maps of the preset's own setup with the object turned as the orientation
    /// control says (shapes whose contacts move), once computed.
    pub turned_maps: Option<TurnedMaps>,
    /// Why the turned maps could not be computed (cleared when the orientation changes).
    pub turned_error: Option<String>,
    /// Why detours are missing, when they failed.
    pub detour_error: Option<String>,
    /// The plan picked on the detour maps, which the scene animates.
    pub plan: Option<PlanView>,
    /// Why the last picked plan could not be made.
    pub detour_error_note: Option<String>,
    /// Where the coverage map view drew its map last (screen points), for clicks.
    pub map_rect: Option<egui::Rect>,
    /// Where the tilt plots drew each setup's dot last (for clicks and readouts).
    pub plot_dots: Vec<super::plots::PlottedDot>,
    /// The object's orientation from its preset pose: axis (hand frame) and angle (degrees).
    /// The scene and the live ω follow it (contacts re-found on the turned object); the
    /// coverage and detour maps stay those of the preset pose.
    pub orientation_axis: DVec3,
    /// See `orientation_axis`.
    pub orientation_deg: f64,
    /// The last command picked on the coverage map: the axis and what it gave.
    pub command: Option<(DVec3, crate::sweep::inverse::BeltCommand)>,
}

/// One plan of the selected setup (MODEL.md §5): the grid plan for a turn, refined
/// against the f64 model until it lands (`sweep::refine`).
#[derive(Clone, Debug, PartialEq)]
pub struct PlanView {
    /// Target axis (unit, hand frame).
    pub axis: DVec3,
    /// Target angle (degrees).
    pub angle_deg: f64,
    /// The segments (belt speeds, axis, angle, duration).
    pub segments: Vec<crate::sweep::detour::PlanSegment>,
    /// ω of each segment (rad/s), for the animation.
    pub omegas_rad_s: Vec<DVec3>,
    /// Total time (s).
    pub total_time_s: f64,
    /// Where the replayed plan ends, from the target (degrees).
    pub final_error_deg: f64,
    /// The window's clock (s) when the plan was made: the animation starts there.
    pub started_s: f64,
}

impl PlanView {
    /// The object's orientation `t` seconds into the plan (segments composed in the hand
    /// frame, Ṙ = \[ω\]× R; after the end, the final orientation).
    pub fn orientation_at(&self, t: f64) -> glam::DQuat {
        let mut rotation = glam::DQuat::IDENTITY;
        let mut left = t.max(0.0);
        for (segment, omega) in self.segments.iter().zip(&self.omegas_rad_s) {
            let dt = left.min(segment.duration_s);
            rotation = (glam::DQuat::from_scaled_axis(*omega * dt) * rotation).normalize();
            left -= dt;
            if left <= 0.0 {
                break;
            }
        }
        rotation
    }
}

impl ViewState {
    /// The state for `preset` with its default belt speeds: ring k at (−1)^k × 60 % of its
    /// largest speed, then 30 %, 15 %, … so that the first view shows a turning object.
    pub fn new(preset: Preset) -> Self {
        let speeds_mm_s = default_speeds(&preset);
        let solution = LiveSolution::solve(&preset, &speeds_mm_s);
        Self {
            preset,
            speeds_mm_s,
            solution,
            scene_orbit: Orbit::default(),
            sphere_orbit: Orbit::default(),
            results: Arc::new(Vec::new()),
            sweep_state: SweepState::NotRun,
            selected_setup: 0,
            results_stale: false,
            compare: Vec::new(),
            detours: None,
            turned_maps: None,
            turned_error: None,
            detour_error: None,
            plan: None,
            detour_error_note: None,
            map_rect: None,
            plot_dots: Vec::new(),
            orientation_axis: DVec3::Z,
            orientation_deg: 0.0,
            command: None,
        }
    }

    /// Plans a turn of `angle_deg` about `axis` for the selected setup from its detours
    /// (the grid plan, refined against the f64 model until it lands).
    pub fn plan_turn(
        &self,
        axis: DVec3,
        angle_deg: f64,
        now_s: f64,
    ) -> Result<PlanView, ExplorerError> {
        if self.is_turned() {
            return Err(ExplorerError::Turned);
        }
        let outcome = self.selected_detours().ok_or(ExplorerError::NoDetours)?;
        let field = outcome
            .field
            .as_ref()
            .ok_or(ExplorerError::NothingReachable)?;
        let layout = &self.selected().ok_or(ExplorerError::NoResult)?.setup.layout;
        let axis = axis.normalize();
        let target = glam::DQuat::from_axis_angle(axis, angle_deg.to_radians());
        let flipped = glam::DQuat::from_axis_angle(-axis, angle_deg.to_radians());
        let grid = crate::sweep::detour::extract_plan(
            field,
            &outcome.axes,
            self.preset.detour.cost,
            target,
        )
        .or_else(|| {
            crate::sweep::detour::extract_plan(
                field,
                &outcome.axes,
                self.preset.detour.cost,
                flipped,
            )
        })
        .ok_or(ExplorerError::Unreachable { angle_deg })?;
        // The contacts re-found as the object turns, when they move (not on a sphere).
        let turning = crate::sweep::refine::TurningLayout {
            layout,
            settings: SolverSettings::default(),
        };
        let omega_at = |speeds: &[f64], r: glam::DQuat| turning.omega_at(speeds, r);
        let model = crate::sweep::refine::PlanModel {
            omega_at: &omega_at,
            contacts_move: layout.contacts_move(),
        };
        let max_speeds = layout.max_speeds_mm_s();
        let refined = crate::sweep::refine::refine_plan_on(
            &model,
            &grid,
            target,
            &max_speeds,
            &crate::sweep::refine::RefineSettings::default(),
        );
        // The animation turns each segment about its ω where the segment starts.
        let path = crate::sweep::refine::replay_on(&model, &refined.segments);
        Ok(PlanView {
            axis,
            angle_deg,
            omegas_rad_s: refined
                .segments
                .iter()
                .zip(&path)
                .map(|(s, &from)| omega_at(&s.speeds_mm_s, from))
                .collect(),
            total_time_s: refined.segments.iter().map(|s| s.duration_s).sum(),
            final_error_deg: refined.final_error_deg,
            segments: refined.segments,
            started_s: now_s,
        })
    }

    /// The fastest belt speeds for `axis` (the inverse command, `sweep::inverse`): starts
    /// from the selected setup's coverage map, refined on the live layout; the speeds go
    /// to the sliders and ω is re-solved.
    pub fn command_axis(
        &mut self,
        axis: DVec3,
    ) -> Result<crate::sweep::inverse::BeltCommand, ExplorerError> {
        use crate::sweep::inverse::{command_for_axis, starts_from_map};
        let result = self
            .selected()
            .filter(|r| !r.map_winner.is_empty())
            .ok_or(ExplorerError::NoMap)?;
        let plan = self
            .preset
            .sweep_schedule(self.preset.equilibrium)
            .map_err(|source| ExplorerError::Schedule {
                name: self.preset.name.clone(),
                source: Box::new(source),
            })?;
        let axis = axis.normalize();
        let starts = starts_from_map(&plan, result, axis);
        let stall_rad_s = self.solution.stall_rad_s;
        let found = command_for_axis(
            &self.live_layout(),
            self.preset.equilibrium,
            axis,
            stall_rad_s,
            &starts,
        )
        .ok_or(ExplorerError::AllStall)?;
        self.speeds_mm_s = found.speeds_mm_s.clone();
        self.plan = None;
        self.resolve();
        self.command = Some((axis, found.clone()));
        Ok(found)
    }

    /// Shows setup `index` of the results: its maps and metrics, and (unless the layout
    /// was edited since the sweep) its layout in the rings panel and the scene, with ω
    /// re-solved on it, so that every view describes the same setup.
    pub fn select_setup(&mut self, index: usize) {
        let Some(result) = self.results.get(index).cloned() else {
            return;
        };
        self.selected_setup = index;
        if !self.results_stale
            && result.setup.layout.rings.len() == self.preset.layout.rings.len()
            && result.setup.layout != self.preset.layout
        {
            self.preset.layout = result.setup.layout.clone();
            self.plan = None;
            self.command = None;
            self.resolve();
        }
    }

    /// Re-solves for the current speeds (after any change of layout or speeds).
    pub fn resolve(&mut self) {
        self.solution =
            LiveSolution::solve_on(&self.preset, &self.live_layout(), &self.speeds_mm_s);
    }

    /// The object's orientation from its preset pose.
    pub fn orientation(&self) -> glam::DQuat {
        let axis = self.orientation_axis.normalize_or(DVec3::Z);
        glam::DQuat::from_axis_angle(axis, self.orientation_deg.to_radians())
    }

    /// Whether the object is shown turned from its preset pose (contacts that move, and a
    /// non-zero angle).
    pub fn is_turned(&self) -> bool {
        self.preset.layout.contacts_move() && self.orientation_deg.rem_euclid(360.0) != 0.0
    }

    /// The layout the scene and the live ω use: the preset's, with the object turned by
    /// the orientation (its pose's layout where a ring cannot be placed there).
    pub fn live_layout(&self) -> Layout {
        if self.is_turned() {
            self.preset
                .layout
                .turned(self.orientation())
                .unwrap_or_else(|_| self.preset.layout.clone())
        } else {
            self.preset.layout.clone()
        }
    }

    /// Rebuilds the layout from edited ring specs and shape; on a bad ring the layout is
    /// left as it was and the error says which ring.
    pub fn rebuild_layout(
        &mut self,
        shape: Shape,
        rings: Vec<crate::model::RingSpec>,
    ) -> Result<(), ExplorerError> {
        let layout = Layout::new(shape, rings, self.preset.layout.contact).map_err(|e| {
            ExplorerError::Ring {
                label: self.preset.labels.get(e.ring).cloned().unwrap_or_default(),
                source: e.source,
            }
        })?;
        self.preset.layout = layout;
        self.detours = None;
        self.turned_maps = None;
        self.plan = None;
        self.resolve();
        Ok(())
    }

    /// The turned maps for the current orientation, when the object is turned and they
    /// are computed.
    pub fn current_turned_maps(&self) -> Option<&TurnedMaps> {
        let q = self.orientation();
        self.turned_maps
            .as_ref()
            .filter(|m| self.is_turned() && m.orientation.dot(q).abs() > 1.0 - 1e-12)
    }

    /// Detours of the selected setup, if computed (of the turned maps when the object is
    /// turned).
    pub fn selected_detours(&self) -> Option<&DetourOutcome> {
        if self.is_turned() {
            return self.current_turned_maps().map(|m| m.detours.as_ref());
        }
        let selected = self
            .selected_setup
            .min(self.results.len().saturating_sub(1));
        match &self.detours {
            Some((index, outcome)) if *index == selected => Some(outcome),
            _ => None,
        }
    }

    /// The result the coverage views show, if any: with the object turned, the maps of
    /// that orientation once computed.
    pub fn selected(&self) -> Option<&SetupResult> {
        if self.is_turned() {
            return self.current_turned_maps().map(|m| m.result.as_ref());
        }
        self.results
            .get(
                self.selected_setup
                    .min(self.results.len().saturating_sub(1)),
            )
            .map(|r| r.as_ref())
    }

    /// HEALPix nside of the coverage maps.
    pub fn nside(&self) -> u32 {
        self.preset.coverage.nside
    }

    /// Radius of the smallest origin-centred ball holding the object (mm).
    pub fn object_radius_mm(&self) -> f64 {
        bounding_radius_mm(&self.preset.layout.shape)
    }
}

/// The maps of the preset's own setup at one orientation of the object.
#[derive(Clone, Debug)]
pub struct TurnedMaps {
    /// The orientation (from the preset pose).
    pub orientation: glam::DQuat,
    /// Its coverage, energy and metrics.
    pub result: Arc<SetupResult>,
    /// Its detours, the contacts held where they are at that orientation.
    pub detours: Arc<DetourOutcome>,
}

/// Radius of the smallest origin-centred ball that holds `shape` (mm).
pub fn bounding_radius_mm(shape: &Shape) -> f64 {
    match shape {
        Shape::Mesh(mesh) => mesh.bounding_radius_mm,
        &Shape::Sphere { radius_mm } => radius_mm,
        &Shape::Box { half_extents_mm } => half_extents_mm.length(),
        &Shape::Cylinder {
            radius_mm,
            half_length_mm,
        } => radius_mm.hypot(half_length_mm),
        &Shape::Ellipsoid { half_extents_mm } => half_extents_mm.max_element(),
    }
}

/// The explorer's starting speeds (see [`ViewState::new`]), or the preset's own
/// `speed_mm_s` where a ring has one.
pub fn default_speeds(preset: &Preset) -> Vec<f64> {
    preset
        .layout
        .rings
        .iter()
        .enumerate()
        .map(|(k, ring)| {
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            preset
                .start_speeds_mm_s
                .get(k)
                .copied()
                .flatten()
                .unwrap_or(sign * ring.max_speed_mm_s * 0.6 / f64::from(1u32 << k.min(8)))
        })
        .collect()
}

/// What the explorer cannot do for the user, and why (shown in its status line or beside
/// the view, with the chain of causes).
#[derive(Debug, thiserror::Error)]
pub enum ExplorerError {
    /// An edited ring has a zero contact direction.
    #[error("a contact direction cannot be the zero vector")]
    ZeroDirection,
    /// An edited ring has a zero finger axis.
    #[error("a finger axis cannot be the zero vector")]
    ZeroFingerAxis,
    /// An edited ring cannot be placed.
    #[error("ring `{label}`")]
    Ring {
        /// The ring's label.
        label: String,
        /// The underlying error.
        #[source]
        source: crate::model::RingGeometryError,
    },
    /// The selected setup has no detours yet.
    #[error("no detours for this setup yet")]
    NoDetours,
    /// Plans start at the preset pose.
    #[error(
        "plans start at the preset pose: turn the object back to 0° to plan here (`ringsweep plan` plans a turning object with the axes of every orientation)"
    )]
    Turned,
    /// The selected setup reaches no rotation.
    #[error("no rotation is reachable in this setup")]
    NothingReachable,
    /// Nothing has been swept.
    #[error("no sweep result")]
    NoResult,
    /// The inverse command needs a coverage map.
    #[error("run a sweep first: the command starts from the coverage map")]
    NoMap,
    /// A turn that no plan reaches.
    #[error("a {angle_deg:.0}° turn about this axis is unreachable")]
    Unreachable {
        /// The turn (degrees).
        angle_deg: f64,
    },
    /// Every speed sample stalls.
    #[error("no speeds turn the object: every speed sample stalls")]
    AllStall,
    /// The export has nothing to write.
    #[error("nothing to export: run a sweep first")]
    NothingToExport,
    /// The preset as edited cannot be swept.
    #[error("cannot sweep {name}")]
    Schedule {
        /// The preset.
        name: String,
        /// The underlying error.
        #[source]
        source: Box<crate::sweep::schedule::PlanError>,
    },
    /// Writing files failed.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
}
