//! Detour cost (MODEL.md §5): the least time D(R) of a plan from the identity to R with the
//! reachable axes of a coverage map, by value iteration on a grid over SO(3); detour
//! factors, their statistics, maps over target axes, and plans. The CPU twin of
//! `shaders/detour.wgsl` (same grid, same f32 steps, same constants) is `sweep::cpu::detour`.
//!
//! Grid: rotation vectors r = θ â on a cubic lattice r_ijk = (i − c, j − c, k − c)·h,
//! c = (n − 1)/2, covering |r_x|, |r_y|, |r_z| ≤ π + h so that every rotation (|r| ≤ π)
//! has a whole interpolation cell. Cells with |r| > π are other representatives of
//! rotations inside the ball; they are relaxed like the rest and serve interpolation.
//!
//! Reachability is decided exactly, not on the grid: the axes come in ± pairs, so by the
//! Lie-algebra rank condition (Chow–Rashevskii) two non-parallel reachable axes reach all
//! of SO(3), one axis reaches exactly the rotations about it, and none reaches nothing.
//! Only the first case needs value iteration.
//!
//! Scheme (semi-Lagrangian Bellman relaxation, Jacobi): the last δ = h of a plan turns
//! about some reachable axis â at speed w, so
//!     D(R) = min( D(R), min_a D(exp(−δ â) R) + δ · τ_a ),  τ_a = 1/w_a (time) or 1 (angle),
//! with D at exp(−δ â) R interpolated trilinearly at its canonical rotation vector
//! (|r| ≤ π). The iteration starts from D = 0 outside the terminal set and rises
//! monotonically to the fixed point (like Bellman–Ford from below), so no "unreached"
//! values ever enter an interpolation. Terminal set: cells with
//! |r| ≤ TERMINAL_RADIUS_CELLS · h, valued θ · τ_best (the direct rotation at the best
//! speed), so a plan reaches R to within the grid resolution.

use glam::{DVec3, Vec3, Vec4};

use crate::rng::SplitMix64;
use crate::sweep::cpu::detour::interpolate;

/// Larger than any plan time: the start of a minimum.
pub const UNREACHABLE: f32 = 1e30;
/// Terminal ball radius in grid steps (√3 and a margin: the identity's whole stencil).
pub const TERMINAL_RADIUS_CELLS: f32 = 1.75;
/// Invocations per workgroup of detour.wgsl.
pub const DETOUR_WORKGROUP_SIZE: u32 = 64;
/// ρ below this counts as a direct rotation.
pub const DIRECT_DETOUR: f64 = 1.05;

pub use super::config::DetourCost;

/// One reachable axis with the speed the coverage map gives it and the command for it.
#[derive(Clone, Debug, PartialEq)]
pub struct ReachableAxis {
    /// Unit axis (hand frame).
    pub axis: DVec3,
    /// Angular speed about it (rad/s).
    pub speed_rad_s: f64,
    /// Belt speeds that produce it (mm/s), per ring.
    pub speeds_mm_s: Vec<f64>,
    /// The equilibrium at those speeds is not unique (equally good axes span more than
    /// AMBIGUOUS_SOLVE_DEG): the model does not promise this axis.
    pub ambiguous: bool,
    /// Frictional power at those speeds (mW = N·mm/s, MODEL.md §8).
    pub power_mw: f64,
    /// Energy per radian turned, P/|ω| (mJ/rad).
    pub energy_per_rad_mj: f64,
}

/// Which winners of a coverage map become plan actions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AxisChoice {
    /// Per axis pixel the fastest speeds.
    Fastest,
    /// Per axis pixel the fastest speeds and those with the least energy per radian.
    FastestAndLeastEnergy,
    /// Per axis pixel the speeds with the least energy per radian.
    LeastEnergy,
}

/// What a plan minimises per radian about an axis: `per_s / ω + per_mj · P/ω + per_rad`
/// (seconds, millijoules and radians weighted; MODEL.md §5 and §8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CostWeights {
    /// Weight of a second.
    pub per_s: f64,
    /// Weight of a millijoule of frictional energy.
    pub per_mj: f64,
    /// Weight of a radian turned.
    pub per_rad: f64,
}

impl From<DetourCost> for CostWeights {
    fn from(cost: DetourCost) -> Self {
        let (per_s, per_mj, per_rad) = match cost {
            DetourCost::Time => (1.0, 0.0, 0.0),
            DetourCost::Energy => (0.0, 1.0, 0.0),
            DetourCost::Angle => (0.0, 0.0, 1.0),
        };
        Self {
            per_s,
            per_mj,
            per_rad,
        }
    }
}

impl CostWeights {
    /// Cost of turning one radian about `axis` at its speeds.
    pub fn per_rad_of(&self, axis: &ReachableAxis) -> f64 {
        self.per_s / axis.speed_rad_s + self.per_mj * axis.energy_per_rad_mj + self.per_rad
    }

    /// The actions these weights need: the least-energy speeds matter only when energy
    /// does. Then the fastest stay too: their axes lie elsewhere in the axis pixel, and
    /// the richer set of axes gives plans with less energy as well.
    pub fn axis_choice(&self) -> AxisChoice {
        if self.per_mj > 0.0 {
            AxisChoice::FastestAndLeastEnergy
        } else {
            AxisChoice::Fastest
        }
    }
}

/// The SO(3) grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct So3Grid {
    /// Points per dimension (odd).
    pub n: u32,
    /// Grid step h (rad), also the relaxation step δ.
    pub spacing_rad: f32,
}

impl So3Grid {
    /// The grid of step `spacing_deg`.
    pub fn new(spacing_deg: f64) -> Self {
        let h = spacing_deg.to_radians();
        let half = ((std::f64::consts::PI + h) / h).ceil() as u32;
        Self {
            n: 2 * half + 1,
            spacing_rad: h as f32,
        }
    }

    /// Number of cells, n³.
    pub fn cell_count(&self) -> usize {
        (self.n as usize).pow(3)
    }

    /// Rotation vector of cell `index`.
    pub fn rotation_vector(&self, index: usize) -> Vec3 {
        let n = self.n as usize;
        let c = ((self.n - 1) / 2) as f32;
        let (i, j, k) = (index % n, (index / n) % n, index / (n * n));
        Vec3::new(i as f32 - c, j as f32 - c, k as f32 - c) * self.spacing_rad
    }
}

/// Unit quaternion (x, y, z, w) of rotation vector `r`.
pub fn quat_from_rotation_vector(r: Vec3) -> Vec4 {
    let theta = r.length();
    if theta < 1e-12 {
        return Vec4::new(0.0, 0.0, 0.0, 1.0);
    }
    let s = (0.5 * theta).sin() / theta;
    Vec4::new(r.x * s, r.y * s, r.z * s, (0.5 * theta).cos())
}

/// Hamilton product a ⊗ b (first b, then a).
pub fn quat_mul(a: Vec4, b: Vec4) -> Vec4 {
    let av = a.truncate();
    let bv = b.truncate();
    let v = bv * a.w + av * b.w + av.cross(bv);
    Vec4::new(v.x, v.y, v.z, a.w * b.w - av.dot(bv))
}

/// Canonical rotation vector (|r| ≤ π) of unit quaternion `q`.
pub fn rotation_vector_from_quat(q: Vec4) -> Vec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let v = q.truncate();
    let s = v.length();
    if s < 1e-12 {
        return v * 2.0;
    }
    v * (2.0 * s.atan2(q.w) / s)
}

/// The kernel's per-axis record: quaternion of exp(−δ â) and the step cost δ·τ_a.
/// Keep in sync with `struct DetourAxis` in shaders/detour.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuDetourAxis {
    /// Quaternion (x, y, z, w) of the backward step exp(−δ â).
    pub step_back: [f32; 4],
    /// δ · τ_a (s or rad).
    pub step_cost: f32,
    /// Padding.
    pub _pad: [f32; 3],
}
const _: () = assert!(std::mem::size_of::<GpuDetourAxis>() == 32);

/// Per-dispatch parameters of detour.wgsl (16 bytes). Keep in sync with `DetourParams`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuDetourParams {
    /// Grid points per dimension.
    pub n: u32,
    /// Number of axes.
    pub axis_count: u32,
    /// Grid step (rad).
    pub spacing_rad: f32,
    /// Terminal ball radius (rad).
    pub terminal_radius_rad: f32,
}
const _: () = assert!(std::mem::size_of::<GpuDetourParams>() == 16);

/// A value-iteration problem: grid, axes, cost.
#[derive(Clone, Debug)]
pub struct DetourProblem {
    /// The grid.
    pub grid: So3Grid,
    /// Kernel records of the axes.
    pub axes: Vec<GpuDetourAxis>,
    /// Cost per radian of the best axis: 1/ω_max (time) or 1 (angle).
    pub best_cost_per_rad: f32,
}

/// Axes whose sin(angle) is below this count as one axis for reachability.
pub const PARALLEL_SIN: f64 = 1e-3;

/// What a set of reachable axes can do, and the work it needs.
#[derive(Clone, Debug)]
pub enum DetourSetup {
    /// No axis: nothing but the identity is reachable.
    Nothing,
    /// All axes parallel: exactly the rotations about that axis (no grid needed).
    SingleAxis(DetourField),
    /// Two non-parallel axes: all of SO(3); value iteration decides the cost.
    Relax(DetourProblem),
}

impl DetourProblem {
    /// Sets up value iteration for `axes` under `cost`, or decides reachability exactly
    /// when the axes cannot reach all of SO(3).
    pub fn setup(
        grid: So3Grid,
        axes: &[ReachableAxis],
        cost: impl Into<CostWeights>,
    ) -> DetourSetup {
        let Some(first) = axes.first() else {
            return DetourSetup::Nothing;
        };
        let spans = axes
            .iter()
            .any(|a| a.axis.cross(first.axis).length() > PARALLEL_SIN);
        match Self::new(grid, axes, cost.into()) {
            None => DetourSetup::Nothing,
            Some(problem) if spans => DetourSetup::Relax(problem),
            Some(problem) => DetourSetup::SingleAxis(DetourField {
                grid,
                values: Vec::new(),
                best_cost_per_rad: problem.best_cost_per_rad,
                sweeps: 0,
                final_change: 0.0,
                converged: true,
                single_axis: Some(first.axis.as_vec3()),
            }),
        }
    }

    /// Sets up value iteration for `axes` under `cost`; `None` if no axis turns.
    fn new(grid: So3Grid, axes: &[ReachableAxis], cost: CostWeights) -> Option<Self> {
        let fastest = axes.iter().map(|a| a.speed_rad_s).fold(0.0, f64::max);
        if fastest <= 0.0 {
            return None;
        }
        let best = axes
            .iter()
            .filter(|a| a.speed_rad_s > 0.0)
            .map(|a| cost.per_rad_of(a))
            .fold(f64::INFINITY, f64::min);
        let kernel_axes = axes
            .iter()
            .map(|a| {
                let step_back = quat_from_rotation_vector(-a.axis.as_vec3() * grid.spacing_rad);
                GpuDetourAxis {
                    step_back: step_back.to_array(),
                    step_cost: grid.spacing_rad * cost.per_rad_of(a) as f32,
                    _pad: [0.0; 3],
                }
            })
            .collect();
        Some(Self {
            grid,
            axes: kernel_axes,
            best_cost_per_rad: best as f32,
        })
    }

    /// Kernel parameters.
    pub fn params(&self) -> GpuDetourParams {
        GpuDetourParams {
            n: self.grid.n,
            axis_count: self.axes.len() as u32,
            spacing_rad: self.grid.spacing_rad,
            terminal_radius_rad: TERMINAL_RADIUS_CELLS * self.grid.spacing_rad,
        }
    }

    /// Initial values: the terminal cost inside the terminal ball, 0 elsewhere (a lower
    /// bound the iteration rises from).
    pub fn initial_values(&self) -> Vec<f32> {
        let radius = TERMINAL_RADIUS_CELLS * self.grid.spacing_rad;
        (0..self.grid.cell_count())
            .map(|i| {
                let theta = self.grid.rotation_vector(i).length();
                if theta <= radius {
                    theta * self.best_cost_per_rad
                } else {
                    0.0
                }
            })
            .collect()
    }
}

/// Converged value function.
#[derive(Clone, Debug)]
pub struct DetourField {
    /// The grid.
    pub grid: So3Grid,
    /// D per cell (UNREACHABLE where no plan).
    pub values: Vec<f32>,
    /// Cost per radian of the best axis.
    pub best_cost_per_rad: f32,
    /// Jacobi sweeps run.
    pub sweeps: u32,
    /// Largest decrease in the last sweep.
    pub final_change: f32,
    /// Whether the change fell below the tolerance before the sweep cap.
    pub converged: bool,
    /// Set when every reachable axis is this one (±): D is exact, `values` is empty.
    pub single_axis: Option<Vec3>,
}

/// Relaxation stops when no value changes by more than this fraction of one grid step at
/// the best speed.
pub const CONVERGENCE_STEP_FRACTION: f32 = 1e-4;

impl DetourField {
    /// D at rotation `q` (unit quaternion), or `None` when unreachable.
    pub fn value(&self, q: Vec4) -> Option<f32> {
        let r = rotation_vector_from_quat(q);
        if let Some(axis) = self.single_axis {
            // Only rotations about the axis, to within half a grid step.
            return (r.cross(axis).length() <= 0.5 * self.grid.spacing_rad)
                .then(|| r.length() * self.best_cost_per_rad);
        }
        let v = interpolate(&self.grid, &self.values, r);
        (v < UNREACHABLE).then_some(v)
    }
}

/// Detour factor ρ = D / (θ · cost per rad of the best axis), or `None` if unreachable.
pub fn detour_factor(field: &DetourField, q: Vec4) -> Option<f64> {
    let theta = 2.0 * q.w.abs().clamp(0.0, 1.0).acos();
    let d = field.value(q)?;
    if theta < 1e-6 {
        return Some(1.0);
    }
    Some(f64::from(d) / (f64::from(theta) * f64::from(field.best_cost_per_rad)))
}

/// A uniformly distributed random rotation (Shoemake 1992).
pub fn random_rotation(rng: &mut SplitMix64) -> Vec4 {
    let (u1, u2, u3) = (rng.uniform(), rng.uniform(), rng.uniform());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let (t2, t3) = (std::f64::consts::TAU * u2, std::f64::consts::TAU * u3);
    Vec4::new(
        (a * t2.sin()) as f32,
        (a * t2.cos()) as f32,
        (b * t3.sin()) as f32,
        (b * t3.cos()) as f32,
    )
}

/// Detour statistics over random targets (MODEL.md §5), written to the sweep summary.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DetourStats {
    /// Mean ρ over reachable targets (`None` if none is).
    pub detour_mean: Option<f64>,
    /// Median ρ over reachable targets.
    pub detour_median: Option<f64>,
    /// 95th percentile of ρ over reachable targets.
    pub detour_p95: Option<f64>,
    /// Largest ρ over reachable targets.
    pub detour_max: Option<f64>,
    /// Share of all targets with ρ < 1.05.
    pub direct_fraction: f64,
    /// Share of all targets with no plan.
    pub unreachable_fraction: f64,
    /// Sweeps the value iteration ran.
    pub detour_sweeps: u32,
    /// Largest change in its last sweep (s or rad).
    pub detour_final_change: f64,
    /// Share of the axes the value iteration used whose equilibrium is ambiguous (equally
    /// good axes more than 1° apart): detours through them are one pick of the model's.
    pub ambiguous_axis_fraction: f64,
}

impl DetourStats {
    /// The statistics when no axis is reachable: every target unreachable.
    pub fn nothing_reachable() -> Self {
        Self {
            detour_mean: None,
            detour_median: None,
            detour_p95: None,
            detour_max: None,
            direct_fraction: 0.0,
            unreachable_fraction: 1.0,
            detour_sweeps: 0,
            detour_final_change: 0.0,
            ambiguous_axis_fraction: 0.0,
        }
    }
}

/// The `targets` random rotations the detour statistics are taken over, drawn from
/// `seed`.
pub fn statistics_targets(targets: u32, seed: u64) -> Vec<Vec4> {
    let mut rng = SplitMix64::new(seed ^ 0x5DEE_CE66_D1CE_4E5B);
    (0..targets).map(|_| random_rotation(&mut rng)).collect()
}

/// Statistics of `field` over `targets` random rotations drawn from `seed`.
pub fn detour_stats(field: &DetourField, targets: u32, seed: u64) -> DetourStats {
    let factors: Vec<Option<f64>> = statistics_targets(targets, seed)
        .into_iter()
        .map(|q| detour_factor(field, q))
        .collect();
    stats_of_factors(&factors, field)
}

/// The statistics of detour factors ρ per target (`None`: unreachable) found on `field`.
pub fn stats_of_factors(per_target: &[Option<f64>], field: &DetourField) -> DetourStats {
    let targets = per_target.len() as u32;
    let mut factors: Vec<f64> = per_target.iter().flatten().copied().collect();
    let unreachable = targets - factors.len() as u32;
    factors.sort_by(f64::total_cmp);
    let quantile = |p: f64| -> Option<f64> {
        if factors.is_empty() {
            return None;
        }
        let index = ((factors.len() - 1) as f64 * p).round() as usize;
        Some(factors[index])
    };
    let total = f64::from(targets.max(1));
    DetourStats {
        detour_mean: (!factors.is_empty())
            .then(|| factors.iter().sum::<f64>() / factors.len() as f64),
        detour_median: quantile(0.5),
        detour_p95: quantile(0.95),
        detour_max: factors.last().copied(),
        direct_fraction: factors.iter().filter(|&&r| r < DIRECT_DETOUR).count() as f64 / total,
        unreachable_fraction: f64::from(unreachable) / total,
        detour_sweeps: field.sweeps,
        detour_final_change: f64::from(field.final_change),
        ambiguous_axis_fraction: 0.0,
    }
}

/// The mean least cost D over the reachable ones of `targets` random rotations drawn from
/// `seed` (the targets of [`detour_stats`]): seconds under the time cost, millijoules
/// under the energy cost; `None` when none is reachable.
pub fn mean_cost(field: &DetourField, targets: u32, seed: u64) -> Option<f64> {
    let costs: Vec<f64> = statistics_targets(targets, seed)
        .into_iter()
        .filter_map(|q| field.value(q))
        .map(f64::from)
        .collect();
    (!costs.is_empty()).then(|| costs.iter().sum::<f64>() / costs.len() as f64)
}

/// ρ at rotations by `angle_deg` about every centre of a HEALPix grid (NaN: unreachable).
pub fn detour_map(field: &DetourField, nside: u32, angle_deg: f64) -> Vec<f32> {
    crate::healpix::pixel_centres(nside)
        .iter()
        .map(|axis| {
            let q = quat_from_rotation_vector(axis.as_vec3() * angle_deg.to_radians() as f32);
            detour_factor(field, q).map_or(f32::NAN, |r| r as f32)
        })
        .collect()
}

/// One segment of a plan: turn about `axis` for `duration_s` with `speeds_mm_s`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PlanSegment {
    /// Belt speeds (mm/s), per ring.
    pub speeds_mm_s: Vec<f64>,
    /// Unit axis (hand frame) the coverage map gives for these speeds.
    pub axis: [f64; 3],
    /// Duration (s).
    pub duration_s: f64,
    /// Angle turned (degrees) at the map's speed.
    pub angle_deg: f64,
}

/// Most backtracking steps of a plan (a plan longer than this is a failure of the field).
pub const MAX_PLAN_STEPS: usize = 4096;
/// Turns smaller than this (degrees) are left out of a plan.
pub const MIN_SEGMENT_DEG: f64 = 0.01;
/// Greedy direct steps inside the terminal ball.
pub const TERMINAL_STEPS: usize = 4;

/// The best plan to `target` (unit quaternion, f64) found by descending `field`, as
/// segments in execution order; `None` if the target is unreachable.
pub fn extract_plan(
    field: &DetourField,
    axes: &[ReachableAxis],
    cost: impl Into<CostWeights>,
    target: glam::DQuat,
) -> Option<Vec<PlanSegment>> {
    let cost = cost.into();
    let delta = f64::from(field.grid.spacing_rad);
    let radius = f64::from(TERMINAL_RADIUS_CELLS * field.grid.spacing_rad);
    let step_cost = |a: &ReachableAxis| delta * cost.per_rad_of(a);
    let as_vec4 = |q: glam::DQuat| Vec4::new(q.x as f32, q.y as f32, q.z as f32, q.w as f32);
    field.value(as_vec4(target))?;
    // Found last-executed first: (axis index, angle).
    let mut found: Vec<(usize, f64)> = Vec::new();
    let mut rotation = target;
    while rotation.to_scaled_axis().length() > radius {
        if found.len() >= MAX_PLAN_STEPS {
            return None;
        }
        let mut best: Option<(f64, usize, glam::DQuat)> = None;
        for (index, a) in axes.iter().enumerate() {
            let previous = glam::DQuat::from_scaled_axis(-a.axis * delta) * rotation;
            if let Some(v) = field.value(as_vec4(previous)) {
                let total = f64::from(v) + step_cost(a);
                if best.is_none_or(|(b, _, _)| total < b) {
                    best = Some((total, index, previous));
                }
            }
        }
        let (_, index, previous) = best?;
        found.push((index, delta));
        rotation = previous;
    }
    // Inside the terminal ball: greedy direct turns about the best-aligned axis.
    for _ in 0..TERMINAL_STEPS {
        let r = rotation.to_scaled_axis();
        let theta = r.length();
        if theta < 1e-9 {
            break;
        }
        let Some((index, angle)) = axes
            .iter()
            .enumerate()
            .map(|(i, a)| (i, r.dot(a.axis)))
            .filter(|(_, t)| *t > 0.0)
            .max_by(|x, y| x.1.total_cmp(&y.1))
        else {
            break;
        };
        let previous = glam::DQuat::from_scaled_axis(-axes[index].axis * angle) * rotation;
        if previous.to_scaled_axis().length() >= theta {
            break;
        }
        found.push((index, angle));
        rotation = previous;
    }
    // Execution order, merging repeated axes and dropping turns too small to matter.
    let mut segments: Vec<PlanSegment> = Vec::new();
    let mut last: Option<usize> = None;
    for (index, angle) in found
        .into_iter()
        .rev()
        .filter(|(_, a)| a.to_degrees() >= MIN_SEGMENT_DEG)
    {
        let a = &axes[index];
        let duration = angle / a.speed_rad_s;
        match (last, segments.last_mut()) {
            (Some(previous), Some(segment)) if previous == index => {
                segment.duration_s += duration;
                segment.angle_deg += angle.to_degrees();
            }
            _ => segments.push(PlanSegment {
                speeds_mm_s: a.speeds_mm_s.clone(),
                axis: a.axis.to_array(),
                duration_s: duration,
                angle_deg: angle.to_degrees(),
            }),
        }
        last = Some(index);
    }
    Some(segments)
}
