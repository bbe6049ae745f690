//! Picks the backend (GPU or its CPU twin), runs a sweep batch by batch, reports progress
//! and hands each setup's results to the caller as soon as its batch is done.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use crate::gpu::detour::DetourKernel;
use crate::gpu::sweep::{BatchRun, SweepKernels};
use crate::gpu::{GpuContext, GpuError};
use crate::preset::{DetourConfig, DirectionVariation, Preset, TiltSweep};
use crate::sweep::coverage::{BatchInput, BatchOutput};
use crate::sweep::cpu::batch::run_batch_cpu_until;
use crate::sweep::cpu::detour::{solve_detours_cpu, solve_detours_cpu_until};
use crate::sweep::detour::{
    CostWeights, DetourField, DetourProblem, DetourSetup, DetourStats, ReachableAxis, So3Grid,
    detour_map, detour_stats,
};
use crate::sweep::kernel_types::gpu_setup_data;
use crate::sweep::orientations::OrientationReach;
use crate::sweep::schedule::{PlanError, SetupResult, SweepSchedule};

/// Which backend the user asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendChoice {
    /// GPU if an adapter opens, else the CPU twin with a warning.
    Auto,
    /// GPU or fail.
    Gpu,
    /// The CPU twin.
    Cpu,
}

impl BackendChoice {
    /// Parses `auto`, `gpu` or `cpu`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "auto" => Some(Self::Auto),
            "gpu" => Some(Self::Gpu),
            "cpu" => Some(Self::Cpu),
            _ => None,
        }
    }
}

/// An opened backend.
#[allow(clippy::large_enum_variant)] // one per run; boxing buys nothing
pub enum Backend {
    /// A wgpu device with the sweep kernels.
    Gpu {
        /// The adapter, device and queue.
        ctx: GpuContext,
        /// Compiled sweep kernels.
        kernels: SweepKernels,
        /// Compiled detour kernel.
        detour: DetourKernel,
    },
    /// The CPU twin on `threads` rayon threads.
    Cpu {
        /// Worker threads.
        threads: usize,
    },
}

/// A sweep failed.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The GPU backend failed.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// The preset cannot be swept.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The consumer of results failed (e.g. writing output).
    #[error(transparent)]
    Sink(SinkError),
    /// A sweep of one setup yielded none.
    #[error("the sweep returned no setup")]
    NoSetup,
    /// The CPU twin's worker thread panicked.
    #[error("the CPU backend's worker stopped unexpectedly")]
    CpuWorker,
}

/// How often a CPU batch reports its progress.
const CPU_PROGRESS_INTERVAL: std::time::Duration = std::time::Duration::from_millis(50);

/// Why the consumer of a sweep's results failed: its own error.
pub type SinkError = Box<dyn std::error::Error + Send + Sync>;

impl Backend {
    /// Opens the backend; with `Auto` and no adapter, returns the CPU twin and a warning.
    pub fn open(choice: BackendChoice) -> Result<(Self, Option<String>), GpuError> {
        let cpu = Backend::Cpu {
            threads: rayon::current_num_threads(),
        };
        match choice {
            BackendChoice::Cpu => Ok((cpu, None)),
            BackendChoice::Gpu => Ok((Self::open_gpu()?, None)),
            BackendChoice::Auto => match Self::open_gpu() {
                Ok(gpu) => Ok((gpu, None)),
                Err(error) => Ok((
                    cpu,
                    Some(format!(
                        "warning: GPU backend unavailable, using the CPU twin: {error}"
                    )),
                )),
            },
        }
    }

    fn open_gpu() -> Result<Self, GpuError> {
        let ctx = GpuContext::new()?;
        let kernels = SweepKernels::new(&ctx)?;
        let detour = DetourKernel::new(&ctx)?;
        Ok(Backend::Gpu {
            ctx,
            kernels,
            detour,
        })
    }

    /// `gpu` or `cpu`.
    pub fn name(&self) -> &'static str {
        match self {
            Backend::Gpu { .. } => "gpu",
            Backend::Cpu { .. } => "cpu",
        }
    }

    /// Value iteration of `problem` to convergence (at most `max_sweeps`).
    pub fn solve_detours(
        &self,
        problem: &DetourProblem,
        max_sweeps: u32,
    ) -> Result<DetourField, GpuError> {
        let never = AtomicBool::new(false);
        match self {
            Backend::Gpu { ctx, detour, .. } => detour
                .solve(ctx, problem, max_sweeps, &never)
                .map(|field| field.unwrap_or_else(|| solve_detours_cpu(problem, 0))),
            Backend::Cpu { .. } => Ok(solve_detours_cpu(problem, max_sweeps)),
        }
    }

    /// [`Backend::solve_detours`], polling `cancel` every few sweeps: `None` when it was
    /// set.
    pub fn solve_detours_until(
        &self,
        problem: &DetourProblem,
        max_sweeps: u32,
        cancel: &AtomicBool,
    ) -> Result<Option<DetourField>, GpuError> {
        match self {
            Backend::Gpu { ctx, detour, .. } => detour.solve(ctx, problem, max_sweeps, cancel),
            Backend::Cpu { .. } => Ok(solve_detours_cpu_until(problem, max_sweeps, cancel)),
        }
    }

    /// Runs one batch of setups: the solve kernel and the metric stage on the GPU, or the
    /// CPU twin on a scoped thread. `progress(n)` gets the solves of this batch done so far;
    /// `None` when `cancel` was set.
    pub fn run_batch(
        &self,
        input: &BatchInput,
        cancel: &AtomicBool,
        progress: &mut dyn FnMut(u64),
    ) -> Result<Option<BatchOutput>, EngineError> {
        match self {
            Backend::Gpu { ctx, kernels, .. } => {
                let mut done = 0u64;
                let mut report = |n: u64| {
                    done += n;
                    progress(done);
                };
                Ok(match kernels.run_batch(ctx, input, cancel, &mut report)? {
                    BatchRun::Done(output) => Some(*output),
                    BatchRun::Cancelled => None,
                })
            }
            Backend::Cpu { .. } => {
                // The batch runs on a scoped thread; this one reports its solves as they
                // come (a batch can take many seconds on the CPU).
                let solved = AtomicU64::new(0);
                std::thread::scope(|scope| {
                    let (sender, finished) = std::sync::mpsc::channel();
                    let solved = &solved;
                    scope.spawn(move || {
                        let _ = sender.send(run_batch_cpu_until(input, cancel, solved));
                    });
                    loop {
                        match finished.recv_timeout(CPU_PROGRESS_INTERVAL) {
                            Ok(output) => break Ok(output),
                            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                                progress(solved.load(Ordering::Relaxed));
                            }
                            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                                break Err(EngineError::CpuWorker);
                            }
                        }
                    }
                })
            }
        }
    }

    /// The adapter, or the CPU description.
    pub fn adapter(&self) -> String {
        match self {
            Backend::Gpu { ctx, .. } => ctx.describe(),
            Backend::Cpu { threads } => format!("CPU twin, {threads} thread(s)"),
        }
    }
}

/// How a sweep ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SweepStatus {
    /// Every setup was computed.
    Completed {
        /// Wall time (s).
        seconds: f64,
    },
    /// Stopped by the cancel flag; the setups delivered so far are a prefix.
    Cancelled,
}

/// Runs `plan` on `backend`. `progress(solves done, total)` is called after every chunk;
/// `on_setup` receives results in setup order. The total starts as the level-0 solves;
/// the refinement adds solves, so after every batch it is projected from the solves per
/// setup so far (never below what is done).
pub fn run_sweep(
    plan: &SweepSchedule,
    backend: &Backend,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(u64, u64),
    on_setup: &mut dyn FnMut(SetupResult) -> Result<(), SinkError>,
) -> Result<SweepStatus, EngineError> {
    let started = Instant::now();
    let mut total = plan.total_solves();
    let setup_total = plan.setups.end - plan.setups.start;
    let mut done = 0u64;
    let mut first = plan.setups.start;
    progress(0, total);
    while first < plan.setups.end {
        if cancel.load(Ordering::Relaxed) {
            return Ok(SweepStatus::Cancelled);
        }
        let count = (plan.setups.end - first).min(u64::from(plan.batch_setups)) as u32;
        let (setups, input) = plan.batch(first, count)?;
        let before = done;
        let Some(output) = backend.run_batch(&input, cancel, &mut |n| {
            progress(before + n, total.max(before + n));
        })?
        else {
            return Ok(SweepStatus::Cancelled);
        };
        done = before
            + if output.refinement.is_empty() {
                u64::from(count) * u64::from(plan.samples_per_setup)
            } else {
                output
                    .refinement
                    .iter()
                    .map(|r| u64::from(r.speed_samples_used))
                    .sum()
            };
        progress(done, total.max(done));
        for result in plan.results(setups, &output) {
            on_setup(result).map_err(EngineError::Sink)?;
        }
        first += u64::from(count);
        let setups_done = first - plan.setups.start;
        total = total.max((done as f64 / setups_done as f64 * setup_total as f64).round() as u64);
        progress(done, total.max(done));
    }
    // An interrupt during the last batch's results (its detours) still cancels.
    if cancel.load(Ordering::Relaxed) {
        return Ok(SweepStatus::Cancelled);
    }
    Ok(SweepStatus::Completed {
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// A setup's detour results (MODEL.md §5).
#[derive(Clone, Debug)]
pub struct DetourOutcome {
    /// Reachable axes used (from the coverage map).
    pub axes: Vec<ReachableAxis>,
    /// The value function, `None` when nothing is reachable.
    pub field: Option<DetourField>,
    /// Statistics over the random targets.
    pub stats: DetourStats,
    /// ρ at 90° about each map axis (NaN: unreachable).
    pub map_90: Vec<f32>,
    /// ρ at 180° about each map axis (NaN: unreachable).
    pub map_180: Vec<f32>,
}

/// Detour costs of one swept setup on `backend`.
pub fn detours_for(
    plan: &SweepSchedule,
    backend: &Backend,
    result: &SetupResult,
    config: &DetourConfig,
) -> Result<DetourOutcome, GpuError> {
    let never = AtomicBool::new(false);
    detours_for_until(plan, backend, result, config, &never)
        .map(|outcome| outcome.unwrap_or_else(|| nothing_reachable(Vec::new(), config)))
}

/// [`detours_for`], polling `cancel` during the value iteration: `None` when it was set.
pub fn detours_for_until(
    plan: &SweepSchedule,
    backend: &Backend,
    result: &SetupResult,
    config: &DetourConfig,
    cancel: &AtomicBool,
) -> Result<Option<DetourOutcome>, GpuError> {
    let Some(DetourActions { axes, field }) =
        detour_field_until(plan, backend, result, config, config.cost.into(), cancel)?
    else {
        return Ok(None);
    };
    let pixels = crate::healpix::pixel_count(config.map_nside) as usize;
    let (mut stats, map_90, map_180) = match &field {
        Some(field) => (
            detour_stats(field, config.targets, plan.seed),
            detour_map(field, config.map_nside, 90.0),
            detour_map(field, config.map_nside, 180.0),
        ),
        None => (
            DetourStats::nothing_reachable(),
            vec![f32::NAN; pixels],
            vec![f32::NAN; pixels],
        ),
    };
    if !axes.is_empty() {
        stats.ambiguous_axis_fraction =
            axes.iter().filter(|a| a.ambiguous).count() as f64 / axes.len() as f64;
    }
    Ok(Some(DetourOutcome {
        axes,
        field,
        stats,
        map_90,
        map_180,
    }))
}

/// The reachable axes of a swept setup as actions under `cost` and the value function of
/// plans with them (`None`: nothing is reachable), polling `cancel` during the value
/// iteration: the outer `None` when it was set.
pub fn detour_field_until(
    plan: &SweepSchedule,
    backend: &Backend,
    result: &SetupResult,
    config: &DetourConfig,
    cost: CostWeights,
    cancel: &AtomicBool,
) -> Result<Option<DetourActions>, GpuError> {
    let axes = plan.reachable_axes(result, config.axis_nside, cost.axis_choice());
    let field = match DetourProblem::setup(So3Grid::new(config.grid_deg), &axes, cost) {
        DetourSetup::Nothing => None,
        DetourSetup::SingleAxis(field) => Some(field),
        DetourSetup::Relax(problem) => {
            match backend.solve_detours_until(&problem, config.max_sweeps, cancel)? {
                Some(field) => Some(field),
                None => return Ok(None),
            }
        }
    };
    Ok(Some(DetourActions { axes, field }))
}

/// A setup's plan actions and the value function over them.
pub struct DetourActions {
    /// The reachable axes (actions), from the coverage and energy maps.
    pub axes: Vec<ReachableAxis>,
    /// The value function, `None` when nothing is reachable.
    pub field: Option<DetourField>,
}

/// The outcome when nothing is reachable (also what a cancelled run would report, which
/// only a set flag produces).
fn nothing_reachable(axes: Vec<ReachableAxis>, config: &DetourConfig) -> DetourOutcome {
    let pixels = crate::healpix::pixel_count(config.map_nside) as usize;
    DetourOutcome {
        axes,
        field: None,
        stats: DetourStats::nothing_reachable(),
        map_90: vec![f32::NAN; pixels],
        map_180: vec![f32::NAN; pixels],
    }
}

/// The per-orientation reachability of the preset's own layout (MODEL.md §5,
/// `sweep::orientations`): for every active cell of the `[detour]` SO(3) grid, the contacts
/// re-found on the object turned by the cell's rotation and the grasp checked (CPU), then
/// the turned layouts of the usable cells solved at every speed sample on `backend`, in
/// batches, each cell's coverage map binned at the action pixels (`[detour] axis_nside`,
/// no refinement, the metric stage on the coarsest target grid). `None` when `cancel` was
/// set.
pub fn orientation_reach(
    preset: &Preset,
    backend: &Backend,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Option<OrientationReach>, EngineError> {
    use rayon::prelude::*;
    let (own, schedule) = orientation_schedule(preset)?;
    let grid = So3Grid::new(preset.detour.grid_deg);
    let mut sources = OrientationReach::sources(grid);
    if !preset.layout.contacts_move() {
        // A sphere's contacts stay put: every orientation has the preset pose's map.
        let c = (grid.n - 1) / 2;
        let identity = c + grid.n * (c + grid.n * c);
        for s in sources.iter_mut().filter(|s| s.is_some()) {
            *s = Some(identity);
        }
    }
    let started = Instant::now();
    // With an edge margin no contact may cross an edge, so a plan from the preset pose
    // only reaches orientations where every ring touches the piece of the surface it
    // touches there (its face on a polyhedron); the rest are walls. Walls on cells, not
    // only on steps: the value iteration interpolates between cells, and a wall as thin
    // as an edge's band would leak.
    let rule = crate::sweep::orientations::GraspRule::new(&preset.layout, preset.grasp);
    let cells: Vec<(bool, Option<crate::model::Layout>)> = (0..grid.cell_count())
        .into_par_iter()
        .map(|i| {
            if sources[i] != Some(i as u32) {
                return (sources[i].is_some(), None);
            }
            let q = glam::DQuat::from_scaled_axis(grid.rotation_vector(i).as_dvec3());
            let holds = rule.holds(&preset.layout, q);
            (true, holds.then(|| preset.layout.turned(q).ok()).flatten())
        })
        .collect();
    let actions = schedule.pixel_count() as usize;
    // The last step into every usable cell about every action axis: from where it
    // starts, can every ring hold the object, and does each stay on its piece of the
    // surface?
    let centres = crate::healpix::pixel_centres(preset.detour.axis_nside);
    let delta = f64::from(grid.spacing_rad);
    let blocked: Vec<bool> = (0..cells.len())
        .into_par_iter()
        .flat_map_iter(|i| {
            let q = glam::DQuat::from_scaled_axis(grid.rotation_vector(i).as_dvec3());
            let open = cells[i].1.is_some();
            let (centres, rule) = (&centres, &rule);
            (0..actions).map(move |a| {
                !open
                    || !rule.holds(
                        &preset.layout,
                        glam::DQuat::from_scaled_axis(-centres[a] * delta) * q,
                    )
            })
        })
        .collect();
    let contacts_s = started.elapsed().as_secs_f64();
    let mut reach = OrientationReach {
        grid,
        axis_nside: preset.detour.axis_nside,
        active: cells.iter().map(|c| c.0).collect(),
        usable: (0..cells.len())
            .map(|i| sources[i].is_some_and(|j| cells[j as usize].1.is_some()))
            .collect(),
        source: sources
            .iter()
            .enumerate()
            .map(|(i, s)| s.unwrap_or(i as u32))
            .collect(),
        speed_rad_s: vec![0.0; grid.cell_count() * actions],
        winner: vec![0; grid.cell_count() * actions],
        blocked,
        solves: 0,
        solve_s: 0.0,
        contacts_s,
    };
    let usable: Vec<usize> = (0..cells.len()).filter(|&i| cells[i].1.is_some()).collect();
    let total = usable.len() as u64 * u64::from(schedule.samples_per_setup);
    let started = Instant::now();
    progress(0, total);
    for chunk in usable.chunks(schedule.batch_setups.max(1) as usize) {
        let mut input = BatchInput {
            params: schedule.params(chunk.len() as u32),
            setups: Vec::new(),
            samples: Vec::new(),
            max_speeds_mm_s: Vec::new(),
            cover: schedule.cover.clone(),
            refine: crate::sweep::coverage::RefineRule::NONE,
        };
        for &cell in chunk {
            let Some(layout) = &cells[cell].1 else {
                continue;
            };
            let (mut record, samples, speeds) =
                gpu_setup_data(layout, cell as u32, own.coverage.stall_rel);
            record.sample_start = input.samples.len() as u32;
            record.ring_start = input.max_speeds_mm_s.len() as u32;
            input.setups.push(record);
            input.samples.extend(samples);
            input.max_speeds_mm_s.extend(speeds);
        }
        let before = reach.solves;
        let Some(output) = backend.run_batch(&input, cancel, &mut |n| {
            progress((before + n).min(total), total)
        })?
        else {
            return Ok(None);
        };
        for (k, &cell) in chunk.iter().enumerate() {
            let from = k * actions;
            for a in 0..actions {
                reach.speed_rad_s[cell * actions + a] =
                    f32::from_bits(output.map_speed_bits[from + a]);
                reach.winner[cell * actions + a] = output.map_winner[from + a];
            }
        }
        reach.solves += chunk.len() as u64 * u64::from(schedule.samples_per_setup);
        progress(reach.solves, total);
    }
    reach.solve_s = started.elapsed().as_secs_f64();
    // The margin cells take the maps of the inside cells of their rotations.
    for i in 0..cells.len() {
        let j = reach.source[i] as usize;
        if j != i && reach.active[i] {
            for a in 0..actions {
                reach.speed_rad_s[i * actions + a] = reach.speed_rad_s[j * actions + a];
                reach.winner[i * actions + a] = reach.winner[j * actions + a];
                reach.blocked[i * actions + a] = reach.blocked[j * actions + a];
            }
        }
    }
    Ok(Some(reach))
}

/// The preset's own setup as the per-orientation reachability sweeps it: coverage binned
/// at the action pixels, `[detour] orientation_samples` speed samples, no refinement, the
/// coarsest target grid; and its schedule.
fn orientation_schedule(preset: &Preset) -> Result<(Preset, SweepSchedule), PlanError> {
    let mut own = own_setup_preset(preset);
    own.coverage.nside = preset.detour.axis_nside;
    own.coverage.target_nside = 1;
    own.coverage.refine_levels = 0;
    own.sweep.speed_samples = preset.detour.orientation_samples;
    let schedule = own.sweep_schedule(preset.equilibrium)?;
    Ok((own, schedule))
}

/// The belt speeds (mm/s, per ring, signed) of sample `winner` (coded as
/// `SetupResult::map_winner`) for the preset's layout turned to cell `cell` of `reach`.
pub fn orientation_speeds(
    preset: &Preset,
    reach: &OrientationReach,
    cell: usize,
    winner: u32,
) -> Vec<f64> {
    let Ok((own, schedule)) = orientation_schedule(preset) else {
        return vec![0.0; preset.layout.rings.len()];
    };
    let layout = preset
        .layout
        .turned(reach.rotation(cell))
        .unwrap_or_else(|_| preset.layout.clone());
    let (setup, _, max_speeds) = gpu_setup_data(&layout, cell as u32, own.coverage.stall_rel);
    let sample = winner.saturating_sub(1) / 2;
    let sign = if winner > 0 && (winner - 1) % 2 == 1 {
        -1.0
    } else {
        1.0
    };
    let speeds =
        crate::sweep::cpu::solve::speed_vector(&schedule.params(1), &setup, &max_speeds, sample);
    speeds[..layout.rings.len()]
        .iter()
        .map(|s| f64::from(*s) * sign)
        .collect()
}

/// `preset` with its `[sweep]` variation removed: one setup, its own tilts and directions.
pub fn own_setup_preset(preset: &Preset) -> Preset {
    let mut own = preset.clone();
    own.sweep.tilt = TiltSweep::Fixed;
    own.sweep.directions = vec![DirectionVariation::Nominal; own.layout.rings.len()];
    own
}

/// The preset's own setup (its tilts and directions, no `[sweep]` variation) swept on
/// `backend`: its plan and result.
pub fn sweep_own_setup(
    preset: &Preset,
    backend: &Backend,
) -> Result<(SweepSchedule, SetupResult), EngineError> {
    let own = own_setup_preset(preset);
    let plan = own.sweep_schedule(own.equilibrium)?;
    let mut result = None;
    run_sweep(
        &plan,
        backend,
        &AtomicBool::new(false),
        &mut |_, _| {},
        &mut |r| {
            result = Some(r);
            Ok(())
        },
    )?;
    let result = result.ok_or(EngineError::NoSetup)?;
    Ok((plan, result))
}

/// The preset's own setup with the object turned by `orientation` from its preset pose
/// (its contacts re-found there, `Layout::turned`) swept on `backend`, with its detours
/// (the contacts held where they are at that orientation): the maps the explorer shows
/// for a turned object.
pub fn sweep_turned(
    preset: &Preset,
    orientation: glam::DQuat,
    backend: &Backend,
) -> Result<(SetupResult, DetourOutcome), EngineError> {
    let own = own_setup_preset(preset);
    let plan = own.sweep_schedule(own.equilibrium)?;
    let (mut setups, mut input) = plan.batch(0, 1)?;
    let turned = preset.layout.turned(orientation).map_err(|source| {
        PlanError::Setup(crate::sweep::setup::SetupError::Geometry {
            setup: 0,
            label: preset.labels.get(source.ring).cloned().unwrap_or_default(),
            direction: crate::preset::fmt_vec(preset.layout.rings[source.ring].direction),
            source: Box::new(source),
        })
    })?;
    let (record, samples, speeds) = gpu_setup_data(&turned, 0, own.coverage.stall_rel);
    input.setups = vec![record];
    input.samples = samples;
    input.max_speeds_mm_s = speeds;
    let Some(setup) = setups.first_mut() else {
        return Err(EngineError::NoSetup);
    };
    setup.layout = turned;
    let output = backend
        .run_batch(&input, &AtomicBool::new(false), &mut |_| {})?
        .ok_or(EngineError::NoSetup)?;
    let result = plan
        .results(setups, &output)
        .into_iter()
        .next()
        .ok_or(EngineError::NoSetup)?;
    let detours = detours_for(&plan, backend, &result, &own.detour)?;
    Ok((result, detours))
}

/// [`sweep_own_setup`] with its detours: what `plan` and `compare` work from.
pub fn own_setup(
    preset: &Preset,
    backend: &Backend,
) -> Result<(SweepSchedule, SetupResult, DetourOutcome), EngineError> {
    let (plan, result) = sweep_own_setup(preset, backend)?;
    let detours = detours_for(&plan, backend, &result, &own_setup_preset(preset).detour)?;
    Ok((plan, result, detours))
}
