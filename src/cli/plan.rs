//! `ringsweep plan`: the best plan found to turn the object about a hand-frame axis, checked
//! by integrating the f64 model forward through its segments.

use anyhow::{Context, bail};
use clap::Args;
use glam::{DQuat, DVec3};
use serde::Serialize;

use std::sync::atomic::AtomicBool;

use ringsweep::engine::{
    Backend, BackendChoice, DetourActions, detour_field_until, orientation_reach,
    orientation_speeds, sweep_own_setup,
};
use ringsweep::model::equilibrium::{SolverSettings, solve_dissipation};
use ringsweep::preset::{Preset, fmt_vec};
use ringsweep::sweep::detour::{
    AxisChoice, CostWeights, DetourCost, DetourField, PlanSegment, extract_plan,
};
use ringsweep::sweep::orientations::{
    self, OrientationProblem, OrientationReach, OrientationStats,
};
use ringsweep::sweep::refine::{
    PlanModel, RefineSettings, TurningLayout, refine_plan_on, replay_energy_on, replay_on,
    rotation_angle_deg, visit_path,
};
use ringsweep::sweep::schedule::{SetupResult, SweepSchedule};

/// Arguments of `ringsweep plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Preset file, or the name of a bundled preset (its own tilts and directions are used).
    preset: String,
    /// Target rotation X,Y,Z,ANGLE_DEG: ANGLE_DEG about the hand-frame axis (X, Y, Z).
    #[arg(long, allow_hyphen_values = true, required_unless_present = "tour")]
    target: Option<String>,
    /// Instead of one target: bring each of these faces up in the fastest order (object
    /// frame: `all`, or a list such as +z,-z,+x,-x,+y,-y), as the paper's lettered-sphere
    /// experiment (spheres only).
    #[arg(long, conflicts_with_all = ["target", "pareto"])]
    tour: Option<String>,
    /// The direction a tour's face is brought to (hand frame, X,Y,Z).
    #[arg(
        long,
        allow_hyphen_values = true,
        default_value = "0,0,1",
        requires = "tour"
    )]
    up: String,
    /// What the plan minimises: its time (s) or the frictional energy the belts lose (mJ).
    #[arg(long, default_value = "time", value_parser = ["time", "energy"])]
    cost: String,
    /// Print the non-dominated (time, energy) plans instead of one: value iteration on
    /// time and energy weighted over a range of weights, each plan refined and replayed,
    /// sorted by time.
    #[arg(long, conflicts_with = "cost")]
    pareto: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Backend for the sweep and the value iteration.
    #[arg(long, default_value = "auto", value_parser = ["auto", "gpu", "cpu"])]
    backend: String,
    /// The refinement stops once the replayed plan ends within this angle of the target
    /// (degrees, > 0).
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    tolerance_deg: f64,
    /// Exit non-zero when the plan does not land within --tolerance-deg.
    #[arg(long)]
    strict: bool,
}

/// One segment of a reported plan, with its frictional power and energy (f64 model).
#[derive(Debug, Serialize)]
struct SegmentReport {
    #[serde(flatten)]
    segment: PlanSegment,
    /// Frictional power at the segment's belt speeds (mW = N·mm/s).
    power_mw: f64,
    /// power_mw × duration_s (mJ).
    energy_mj: f64,
}

#[derive(Debug, Serialize)]
struct PlanReport {
    preset: String,
    target_axis: [f64; 3],
    target_angle_deg: f64,
    /// The same rotation with its angle in (−180°, 180°] (what the plan turns).
    turn_angle_deg: f64,
    /// What the plan minimises (time, energy, or weighted for Pareto plans).
    cost: String,
    /// What the value iteration that found it minimised: `plan --cost` refines and
    /// replays the time and the energy plans and keeps the better one in its cost.
    value_iteration_cost: String,
    /// Pareto plans: the weight of energy in the cost (0: time only, 1: energy only).
    #[serde(skip_serializing_if = "Option::is_none")]
    energy_weight: Option<f64>,
    segments: Vec<SegmentReport>,
    total_time_s: f64,
    /// Frictional energy the belts lose over the plan, integrated segment by segment in
    /// the replay (mJ; MODEL.md §8).
    energy_mj: f64,
    direct_time_s: f64,
    detour_factor: f64,
    /// The replayed plan's distance from the target (degrees): the plan integrated through
    /// the model, with the contacts re-found as the object turns when it is not a sphere.
    final_error_deg: f64,
    /// Whether the contacts move as the object turns (every shape but the sphere): the
    /// replay and the refinement then re-find them along the way.
    contacts_move: bool,
    /// Whether `final_error_deg` is within the tolerance.
    within_tolerance: bool,
    tolerance_deg: f64,
    /// The grid plan's error before the refinement (degrees).
    grid_final_error_deg: f64,
    /// The grid plan's total time before the refinement (s).
    grid_total_time_s: f64,
    /// Gauss–Newton steps of the refinement, and its wall time.
    refinement_steps: u32,
    refinement_ms: f64,
    grid_deg: f64,
    value_iteration_sweeps: u32,
    /// When the contacts move (time cost): the per-orientation reachability the value
    /// iteration used.
    #[serde(skip_serializing_if = "Option::is_none")]
    per_orientation: Option<PerOrientationReport>,
    backend: String,
    /// Segments (1-based) whose belt speeds have no unique equilibrium (equally good axes
    /// more than 0.5° apart): the plan relies on the middle of that set.
    ambiguous_segments: Vec<usize>,
    /// The widest spread of equally good axes over the segments (degrees).
    segment_ambiguity_max_deg: f64,
    /// Whether every ring can hold the object at every orientation the replayed plan
    /// passes through (`[grasp]` limits; always true for a sphere).
    grasp_usable_throughout: bool,
    /// Where it cannot: per segment (1-based) and ring, the first problem met.
    grasp_unusable: Vec<UnusableGrasp>,
}

/// The per-orientation reachability behind a plan (MODEL.md §5).
#[derive(Debug, Clone, Serialize)]
pub struct PerOrientationReport {
    #[serde(flatten)]
    stats: OrientationStats,
    /// SO(3) cells computed (those an interpolation can read).
    cells: usize,
    /// HEALPix nside of the action pixels.
    axis_nside: u32,
    /// Equilibrium solves (usable cells × speed samples) and their time on the backend.
    solves: u64,
    solve_s: f64,
    solves_per_s: f64,
    /// Time to re-find the contacts and check the grasp at every cell (CPU).
    contacts_s: f64,
}

impl PerOrientationReport {
    /// The report of `reach`.
    pub fn of(reach: &OrientationReach) -> Self {
        Self {
            stats: reach.stats(),
            cells: reach.active.iter().filter(|a| **a).count(),
            axis_nside: reach.axis_nside,
            solves: reach.solves,
            solve_s: reach.solve_s,
            solves_per_s: reach.solves as f64 / reach.solve_s.max(1e-9),
            contacts_s: reach.contacts_s,
        }
    }
}

/// A ring that cannot hold the object somewhere along a plan segment.
#[derive(Debug, Serialize)]
struct UnusableGrasp {
    /// The segment (1-based).
    segment: usize,
    /// The ring's label.
    ring: String,
    /// What is wrong there (an edge too near, a normal too steep).
    problem: String,
}

/// `plan --pareto`: the non-dominated plans, fastest first.
#[derive(Debug, Serialize)]
struct ParetoReport {
    preset: String,
    target_axis: [f64; 3],
    target_angle_deg: f64,
    /// Energy weights tried (value iterations run).
    energy_weights: Vec<f64>,
    /// Plans that landed within the tolerance and that no other such plan beats in both
    /// time and energy, sorted by total_time_s (so energy_mj falls).
    plans: Vec<PlanReport>,
}

fn parse_target(text: &str) -> anyhow::Result<(DVec3, f64)> {
    let values = super::parse_finite_list("--target", text)?;
    let [x, y, z, angle] = values[..] else {
        bail!(
            "--target takes X,Y,Z,ANGLE_DEG (4 numbers), got {}",
            values.len()
        );
    };
    let axis = DVec3::new(x, y, z);
    // Scale before normalising so that any finite, non-zero axis has a unit direction.
    let largest = x.abs().max(y.abs()).max(z.abs());
    if largest == 0.0 {
        bail!("--target: the axis ({x}, {y}, {z}) is the zero vector");
    }
    Ok(((axis / largest).normalize(), angle))
}

/// `angle_deg` reduced to (−180°, 180°]: the same rotation (a full turn is no turn).
pub fn reduced_angle_deg(angle_deg: f64) -> f64 {
    let reduced = angle_deg.rem_euclid(360.0);
    if reduced > 180.0 {
        reduced - 360.0
    } else {
        reduced
    }
}

/// Energy weights λ of `plan --pareto`: per radian the cost is
/// (1 − λ)·(ω_max/ω) + λ·(E/E_min), time and energy each relative to the best action.
pub const PARETO_ENERGY_WEIGHTS: [f64; 9] = [0.0, 0.05, 0.2, 0.4, 0.6, 0.8, 0.95, 0.99, 1.0];

/// Everything a plan needs: the preset, its swept setup, the target and the settings.
struct Planner<'a> {
    preset: &'a Preset,
    backend: &'a Backend,
    plan: SweepSchedule,
    result: SetupResult,
    axis: DVec3,
    angle_deg: f64,
    tolerance_deg: f64,
    /// The per-orientation reachability and value function (computed once, for the
    /// time cost, when the contacts move).
    orientation: std::cell::OnceCell<(OrientationReach, OrientationProblem, DetourField)>,
}

impl Planner<'_> {
    /// The per-orientation reachability of the preset, its value-iteration problem under
    /// `cost` and the converged field (computed on the first call).
    fn per_orientation(
        &self,
        cost: CostWeights,
    ) -> anyhow::Result<&(OrientationReach, OrientationProblem, DetourField)> {
        if let Some(done) = self.orientation.get() {
            return Ok(done);
        }
        let never = AtomicBool::new(false);
        let reach = orientation_reach(self.preset, self.backend, &never, &mut |_, _| {})?
            .context("the per-orientation reachability was cancelled")?;
        let Some(problem) = OrientationProblem::new(&reach, cost) else {
            bail!(
                "preset {}: no rotation is reachable from the preset pose (a ring cannot hold the object there, or every speed sample stalls)",
                self.preset.name
            );
        };
        let field = problem.solve(self.preset.detour.max_sweeps);
        Ok(self.orientation.get_or_init(|| (reach, problem, field)))
    }

    /// The scales of the Pareto costs: the fastest speed (rad/s) and the least positive
    /// energy per radian (mJ/rad) among the map's actions.
    fn pareto_scales(&self) -> ParetoScales {
        let axes = self.plan.reachable_axes(
            &self.result,
            self.preset.detour.axis_nside,
            AxisChoice::FastestAndLeastEnergy,
        );
        ParetoScales {
            fastest_rad_s: axes.iter().map(|a| a.speed_rad_s).fold(0.0, f64::max),
            least_energy_mj: axes
                .iter()
                .map(|a| a.energy_per_rad_mj)
                .filter(|e| *e > 0.0)
                .fold(f64::INFINITY, f64::min),
        }
    }

    /// The best plan under `cost`: value iteration, the grid plan, its refinement against
    /// the f64 model, and the replay of orientation and energy.
    fn plan(&self, cost_name: &str, cost: CostWeights) -> anyhow::Result<PlanReport> {
        let config = self.preset.detour;
        let preset = self.preset;
        let (axis, angle_deg) = (self.axis, self.angle_deg);
        let turn_deg = reduced_angle_deg(angle_deg);
        let target = DQuat::from_axis_angle(axis, turn_deg.to_radians());
        // Grid targets: near a half turn the rotation sits on the edge of the grid of
        // rotation vectors, which may hold only one of its two equal forms (about the
        // axis or its opposite) or neither: then the grid plans a slightly smaller turn
        // (in quarter grid steps) and the refinement below lands the exact one.
        let near_half_turn = 180.0 - turn_deg.abs() < config.grid_deg;
        let shortfalls = if near_half_turn { 0..=4 } else { 0..=0 };
        let grid_targets: Vec<DQuat> = shortfalls
            .flat_map(|k| {
                let angle = turn_deg.abs() - f64::from(k) * config.grid_deg / 4.0;
                let sign = turn_deg.signum();
                [axis * sign, -axis * sign].map(|a| DQuat::from_axis_angle(a, angle.to_radians()))
            })
            .collect();
        // When the contacts move and the cost is time, the value iteration uses the axes
        // reachable at each orientation (sweep::orientations); otherwise the preset
        // pose's coverage map at every orientation.
        let per_orientation = preset.layout.contacts_move() && cost.per_mj == 0.0;
        let (planned, fastest, value_iteration_sweeps, action_count) = if per_orientation {
            let (reach, problem, field) = self.per_orientation(cost)?;
            let rule = orientations::GraspRule::new(&preset.layout, preset.grasp);
            let planned = if turn_deg == 0.0 {
                Some(Vec::new())
            } else {
                grid_targets.iter().find_map(|&grid_target| {
                    let holds = |q: DQuat| rule.holds(&preset.layout, q);
                    orientations::descend(problem, reach, field, grid_target, &holds).map(|steps| {
                        orientations::segments_of(&steps, reach, &|cell, winner| {
                            orientation_speeds(preset, reach, cell, winner)
                        })
                    })
                })
            };
            let fastest = f64::from(1.0 / problem.best_cost_per_rad);
            (planned, fastest, field.sweeps, problem.axes.len())
        } else {
            let never = AtomicBool::new(false);
            let Some(DetourActions { axes, field }) = detour_field_until(
                &self.plan,
                self.backend,
                &self.result,
                &config,
                cost,
                &never,
            )?
            else {
                bail!("the value iteration was cancelled");
            };
            let Some(field) = &field else {
                bail!(
                    "no rotation is reachable with preset {}: every speed sample stalls",
                    preset.name
                );
            };
            let planned = if turn_deg == 0.0 {
                Some(Vec::new())
            } else {
                grid_targets
                    .iter()
                    .find_map(|&grid_target| extract_plan(field, &axes, cost, grid_target))
            };
            let fastest = axes.iter().map(|a| a.speed_rad_s).fold(0.0, f64::max);
            (planned, fastest, field.sweeps, axes.len())
        };
        let Some(grid_segments) = planned else {
            bail!(
                "turning {angle_deg} deg about {} is unreachable with preset {} ({} reachable axis directions){}",
                fmt_vec(axis),
                preset.name,
                action_count,
                if per_orientation {
                    why_no_usable_path(preset, target)
                } else {
                    String::new()
                }
            );
        };
        // Refine against the f64 model until the replayed plan lands (docs/model.md).
        let settings = SolverSettings::default();
        let solve_at =
            |speeds: &[f64]| solve_dissipation(&preset.layout.samples(speeds), &settings);
        // With the object turned by R the contacts are re-found on it.
        let contacts_move = preset.layout.contacts_move();
        let turning = TurningLayout {
            layout: &preset.layout,
            settings,
        };
        let omega_at = |speeds: &[f64], r: DQuat| turning.omega_at(speeds, r);
        let power_at = |speeds: &[f64], r: DQuat| turning.power_at(speeds, r);
        let model = PlanModel {
            omega_at: &omega_at,
            contacts_move,
        };
        let max_speeds = preset.layout.max_speeds_mm_s();
        let started = std::time::Instant::now();
        let refined = refine_plan_on(
            &model,
            &grid_segments,
            target,
            &max_speeds,
            &RefineSettings {
                tolerance_deg: self.tolerance_deg,
                ..RefineSettings::default()
            },
        );
        let refinement_ms = started.elapsed().as_secs_f64() * 1e3;
        let grid_total_time_s: f64 = grid_segments.iter().map(|s| s.duration_s).sum();
        let segments = refined.segments;
        let total_time_s: f64 = segments.iter().map(|s| s.duration_s).sum();
        let direct_time_s = turn_deg.to_radians().abs() / fastest;
        let reached = replay_on(&model, &segments)
            .last()
            .copied()
            .unwrap_or(DQuat::IDENTITY);
        let segment_energies_mj = replay_energy_on(&model, &segments, &power_at);
        let energy_mj: f64 = segment_energies_mj.iter().sum();
        let ambiguities: Vec<_> = segments
            .iter()
            .map(|s| solve_at(&s.speeds_mm_s).ambiguity)
            .collect();
        let ambiguous_segments: Vec<usize> = ambiguities
            .iter()
            .enumerate()
            .filter(|(_, a)| a.is_ambiguous())
            .map(|(i, _)| i + 1)
            .collect();
        let segment_ambiguity_max_deg = ambiguities
            .iter()
            .map(|a| a.ambiguity_deg)
            .fold(0.0, f64::max);
        let error = reached * target.inverse();
        // The grasp at every orientation the replay passes through.
        let mut grasp_unusable: Vec<UnusableGrasp> = Vec::new();
        visit_path(&model, &segments, &mut |k, r| {
            for (ring, grasp) in preset.layout.grasps(r, &preset.grasp).iter().enumerate() {
                if let Some(problem) = grasp.problem
                    && !grasp_unusable
                        .iter()
                        .any(|u| u.segment == k + 1 && u.ring == preset.labels[ring])
                {
                    grasp_unusable.push(UnusableGrasp {
                        segment: k + 1,
                        ring: preset.labels[ring].clone(),
                        problem: problem.to_string(),
                    });
                }
            }
        });
        Ok(PlanReport {
            preset: preset.name.clone(),
            target_axis: axis.to_array(),
            target_angle_deg: angle_deg,
            turn_angle_deg: turn_deg,
            cost: cost_name.to_owned(),
            value_iteration_cost: cost_name.to_owned(),
            energy_weight: None,
            total_time_s,
            energy_mj,
            direct_time_s,
            // No plan turns faster than the direct rotation at the fastest speed: a factor
            // below 1 could only be rounding in the grid.
            detour_factor: if direct_time_s > 0.0 {
                (total_time_s / direct_time_s).max(1.0)
            } else {
                1.0
            },
            final_error_deg: rotation_angle_deg(error),
            contacts_move,
            within_tolerance: rotation_angle_deg(error) <= self.tolerance_deg,
            tolerance_deg: self.tolerance_deg,
            grid_final_error_deg: refined.start_error_deg,
            grid_total_time_s,
            refinement_steps: refined.steps,
            refinement_ms,
            grid_deg: config.grid_deg,
            value_iteration_sweeps,
            per_orientation: self
                .orientation
                .get()
                .filter(|_| per_orientation)
                .map(|(reach, _, _)| PerOrientationReport::of(reach)),
            backend: self.backend.name().to_owned(),
            segments: segments
                .into_iter()
                .zip(segment_energies_mj)
                .map(|(segment, energy_mj)| {
                    // The segment's mean power over its replay (its power where the
                    // contacts stay put).
                    let power_mw = if contacts_move && segment.duration_s > 0.0 {
                        energy_mj / segment.duration_s
                    } else {
                        power_at(&segment.speeds_mm_s, DQuat::IDENTITY)
                    };
                    SegmentReport {
                        energy_mj: power_mw * segment.duration_s,
                        power_mw,
                        segment,
                    }
                })
                .collect(),
            ambiguous_segments,
            segment_ambiguity_max_deg,
            grasp_usable_throughout: grasp_unusable.is_empty(),
            grasp_unusable,
        })
    }
}

/// Why no plan through usable orientations reaches `target`: a ring that cannot hold the
/// object there, or one that would have to cross an edge to get there.
fn why_no_usable_path(preset: &Preset, target: DQuat) -> String {
    let pose = preset.layout.grasps(DQuat::IDENTITY, &preset.grasp);
    let at_target = preset.layout.grasps(target, &preset.grasp);
    let margin = preset.grasp.edge_margin_mm;
    let reasons: Vec<String> = preset
        .labels
        .iter()
        .zip(pose.iter().zip(&at_target))
        .filter_map(|(label, (start, end))| match end.problem {
            Some(problem) => Some(format!("ring `{label}` cannot hold the object there ({problem})")),
            None if margin > 0.0 && start.face != end.face => Some(format!(
                "ring `{label}` touches another face there than at the preset pose, so its contact would cross an edge on the way, which [grasp] edge_margin_mm = {margin} forbids (0 lets the fingers roll over edges)"
            )),
            None => None,
        })
        .collect();
    if reasons.is_empty() {
        "; no chain of orientations where every ring holds the object leads there".to_owned()
    } else {
        format!(": {}", reasons.join("; "))
    }
}

/// What the Pareto costs are relative to (see [`Planner::pareto_scales`]).
struct ParetoScales {
    fastest_rad_s: f64,
    least_energy_mj: f64,
}

impl ParetoScales {
    /// The cost weights of energy weight `lambda` (see [`PARETO_ENERGY_WEIGHTS`]): time
    /// relative to the fastest action, energy relative to the least.
    fn weights(&self, lambda: f64) -> CostWeights {
        CostWeights {
            per_s: (1.0 - lambda) * self.fastest_rad_s,
            per_mj: if self.least_energy_mj.is_finite() {
                lambda / self.least_energy_mj
            } else {
                lambda
            },
            per_rad: 0.0,
        }
    }
}

/// The plans no other plan beats in both time and energy (ties kept once), sorted by
/// time.
fn non_dominated(mut plans: Vec<PlanReport>) -> Vec<PlanReport> {
    plans.sort_by(|a, b| {
        a.total_time_s
            .total_cmp(&b.total_time_s)
            .then(a.energy_mj.total_cmp(&b.energy_mj))
    });
    let mut kept: Vec<PlanReport> = Vec::new();
    for plan in plans {
        // Sorted by time: a plan is dominated exactly when an earlier one (no slower)
        // uses no more energy.
        if kept.iter().all(|k| plan.energy_mj < k.energy_mj) {
            kept.push(plan);
        }
    }
    kept
}

/// Runs `ringsweep plan`.
pub fn run(args: &PlanArgs) -> anyhow::Result<()> {
    if !(args.tolerance_deg.is_finite() && args.tolerance_deg > 0.0) {
        bail!(
            "--tolerance-deg: {} is not a positive number of degrees",
            args.tolerance_deg
        );
    }
    let target = match (&args.target, &args.tour) {
        (Some(target), _) => Some(parse_target(target)?),
        (None, Some(_)) => None,
        (None, None) => bail!("give --target X,Y,Z,ANGLE_DEG or --tour FACES"),
    };
    let up = match &args.tour {
        Some(faces) => {
            let values = super::parse_finite_list("--up", &args.up)?;
            let [x, y, z] = values[..] else {
                bail!("--up takes X,Y,Z (3 numbers), got {}", values.len());
            };
            let up = DVec3::new(x, y, z);
            if up.length() == 0.0 {
                bail!("--up: ({x}, {y}, {z}) is the zero vector");
            }
            super::tour::parse_faces(faces)?;
            Some(up.normalize())
        }
        None => None,
    };
    let preset = Preset::resolve(&args.preset)?;
    let choice = BackendChoice::from_name(&args.backend).context("--backend")?;
    let (backend, warning) = Backend::open(choice).context("--backend gpu")?;
    super::note_backend_warning(warning);
    let (Some((axis, angle_deg)), None) = (target, up) else {
        let faces = args.tour.as_deref().unwrap_or("all");
        return super::tour::run_tour(
            &preset,
            &backend,
            faces,
            up.unwrap_or(DVec3::Z),
            args.tolerance_deg,
            args.json,
        );
    };
    // The preset's own setup: no tilt or contact variation.
    let (plan, result) =
        sweep_own_setup(&preset, &backend).with_context(|| format!("preset {}", preset.origin))?;
    let planner = Planner {
        preset: &preset,
        backend: &backend,
        plan,
        result,
        axis,
        angle_deg,
        tolerance_deg: args.tolerance_deg,
        orientation: std::cell::OnceCell::new(),
    };
    if args.pareto {
        return run_pareto(args, &planner);
    }
    // The grid's values only approximate the refined, replayed plans: of the plans that
    // value iteration on time and on energy find, the one better in the asked cost wins
    // (preferring plans that land), so the time plan is never slower than the energy plan
    // and the energy plan never uses more energy.
    let energy = args.cost == "energy";
    let mut candidates = Vec::new();
    // When the contacts move, time plans come from the per-orientation reachability
    // (they keep every grasp usable); energy plans still use the preset pose's maps.
    let contacts_move = preset.layout.contacts_move();
    let costs: &[DetourCost] = match (contacts_move, energy) {
        (true, false) => &[DetourCost::Time],
        (true, true) => &[DetourCost::Energy],
        (false, _) => &[DetourCost::Time, DetourCost::Energy],
    };
    if contacts_move && energy {
        note!(
            "note: the contacts of preset {} move as it turns; energy plans are planned on its preset pose's maps (time plans on the maps of every orientation), then refined and replayed with the contacts re-found",
            preset.name
        );
    }
    for &cost in costs {
        candidates.push(planner.plan(cost.name(), cost.into())?);
    }
    let key = |r: &PlanReport| {
        let value = if energy { r.energy_mj } else { r.total_time_s };
        (!r.within_tolerance, value)
    };
    candidates.sort_by(|a, b| {
        let (x, y) = (key(a), key(b));
        x.0.cmp(&y.0).then(x.1.total_cmp(&y.1))
    });
    let mut report = candidates.swap_remove(0);
    report.cost = args.cost.clone();
    if !report.ambiguous_segments.is_empty() {
        let list: Vec<String> = report
            .ambiguous_segments
            .iter()
            .map(|i| i.to_string())
            .collect();
        note!(
            "warning: segment(s) {} of this plan have no unique equilibrium (equally good axes span up to {:.1} deg); the plan assumes the middle of that set, which a hand with equal forces turns about, but a slightly uneven grip turns elsewhere",
            list.join(", "),
            report.segment_ambiguity_max_deg
        );
    }
    for u in &report.grasp_unusable {
        note!(
            "warning: in segment {} ring `{}` cannot hold the object ({}); {}",
            u.segment,
            u.ring,
            u.problem,
            if report.per_orientation.is_some() {
                "the grid plan kept every grasp usable, its refinement did not"
            } else {
                "this plan was not planned around such orientations"
            }
        );
    }
    let missed = (!report.within_tolerance).then(|| {
        format!(
            "the plan ends {:.3} deg from the target, more than --tolerance-deg {} (the refinement made no further progress)",
            report.final_error_deg, report.tolerance_deg
        )
    });
    if let Some(missed) = &missed {
        note!("warning: {missed}");
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_text(&report)?;
    }
    match missed {
        Some(missed) if args.strict => bail!("--strict: {missed}"),
        _ => Ok(()),
    }
}

/// `plan --pareto`: a plan per energy weight, the non-dominated ones that land.
fn run_pareto(args: &PlanArgs, planner: &Planner) -> anyhow::Result<()> {
    let scales = planner.pareto_scales();
    let mut landed = Vec::new();
    for lambda in PARETO_ENERGY_WEIGHTS {
        let mut report = planner.plan("weighted", scales.weights(lambda))?;
        report.energy_weight = Some(lambda);
        if report.within_tolerance {
            landed.push(report);
        } else {
            note!(
                "warning: the plan for energy weight {lambda} ends {:.3} deg from the target; left out",
                report.final_error_deg
            );
        }
    }
    if landed.is_empty() {
        bail!(
            "no plan for any energy weight lands within --tolerance-deg {}",
            args.tolerance_deg
        );
    }
    let report = ParetoReport {
        preset: planner.preset.name.clone(),
        target_axis: planner.axis.to_array(),
        target_angle_deg: planner.angle_deg,
        energy_weights: PARETO_ENERGY_WEIGHTS.to_vec(),
        plans: non_dominated(landed),
    };
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    outln!(
        "non-dominated plans for {} deg about {} with preset {} (fastest first)",
        report.target_angle_deg,
        fmt_vec(planner.axis),
        report.preset
    );
    outln!(
        "{:>13} {:>9} {:>13} {:>10} {:>15}",
        "energy_weight",
        "segments",
        "total_time_s",
        "energy_mj",
        "final_error_deg"
    );
    for p in &report.plans {
        outln!(
            "{:>13} {:>9} {:>13.3} {:>10.2} {:>15.3}",
            p.energy_weight.unwrap_or_default(),
            p.segments.len(),
            p.total_time_s,
            p.energy_mj,
            p.final_error_deg
        );
    }
    Ok(())
}

/// The plan as a table.
fn print_text(report: &PlanReport) -> anyhow::Result<()> {
    let (angle_deg, turn_deg) = (report.target_angle_deg, report.turn_angle_deg);
    let axis = DVec3::from_array(report.target_axis);
    outln!(
        "plan for {} deg about {} with preset {} ({} segments){}",
        angle_deg,
        fmt_vec(axis),
        report.preset,
        report.segments.len(),
        if turn_deg == 0.0 {
            ": a whole number of full turns is no turn".to_owned()
        } else if turn_deg != angle_deg {
            format!(" (the same rotation as {turn_deg} deg)")
        } else {
            String::new()
        }
    );
    outln!(
        "{:>3}  {:<32} {:<24} {:>10} {:>10} {:>9}",
        "#",
        "speeds_mm_s",
        "axis",
        "angle_deg",
        "duration_s",
        "power_mw"
    );
    for (i, r) in report.segments.iter().enumerate() {
        let s = &r.segment;
        let speeds: Vec<String> = s.speeds_mm_s.iter().map(|v| format!("{v:.3}")).collect();
        outln!(
            "{:>3}  {:<32} {:<24} {:>10.2} {:>10.3} {:>9.3}",
            i + 1,
            speeds.join(","),
            fmt_vec(DVec3::from_array(s.axis)),
            s.angle_deg,
            s.duration_s,
            r.power_mw
        );
    }
    outln!(
        "cost             {} (what the plan minimises; found by value iteration on {})",
        report.cost,
        report.value_iteration_cost
    );
    outln!("total_time_s     {:.3}", report.total_time_s);
    outln!(
        "energy_mj        {:.3} (frictional energy the belts lose, integrated over the replay)",
        report.energy_mj
    );
    outln!(
        "direct_time_s    {:.3} (the angle at the fastest reachable speed)",
        report.direct_time_s
    );
    outln!("detour_factor    {:.3}", report.detour_factor);
    outln!(
        "final_error_deg  {:.3} (integrating the model through the segments{}; grid {} deg)",
        report.final_error_deg,
        if report.contacts_move {
            ", the contacts re-found as the object turns"
        } else {
            ""
        },
        report.grid_deg
    );
    if let Some(p) = &report.per_orientation {
        outln!(
            "orientations     planned on the axes reachable at each of {} orientations ({:.1} % usable: every ring holds the object on the piece of surface it starts on); {} solves in {:.2} s ({:.3e} solves/s)",
            p.stats.orientations,
            100.0 * p.stats.usable_fraction,
            p.solves,
            p.solve_s,
            p.solves_per_s
        );
    }
    if report.grasp_usable_throughout {
        outln!("grasp            every ring holds the object all along the replayed plan");
    } else {
        let places: Vec<String> = report
            .grasp_unusable
            .iter()
            .map(|u| format!("segment {} ring {}: {}", u.segment, u.ring, u.problem))
            .collect();
        outln!(
            "grasp            NOT usable throughout: {}",
            places.join("; ")
        );
    }
    outln!(
        "refinement       {} step(s) in {:.0} ms: the grid plan ended {:.3} deg off in {:.3} s",
        report.refinement_steps,
        report.refinement_ms,
        report.grid_final_error_deg,
        report.grid_total_time_s
    );
    Ok(())
}
