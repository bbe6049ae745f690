//! Reachability that depends on the object's orientation (MODEL.md §5): for a shape whose
//! contacts move, the axes the rings can produce at orientation R are those of the layout
//! with the contacts re-found on the object turned by R. Every cell of the SO(3) grid of
//! `sweep::detour` gets its own coverage map (its turned layout solved at every speed
//! sample, on the GPU or the CPU twin: `engine::orientation_reach`), coarsened to the
//! action pixels of HEALPix `[detour] axis_nside`; a cell where a ring cannot hold the
//! object (`model::grasp`) is unusable and no plan passes through it.
//!
//! Value iteration then runs with per-cell action sets (CPU):
//!     D(R_c) = min_a D(exp(−δ â_a) R_c) + δ τ_a(c),
//! the action axes â_a are the action pixels' centres (within half a pixel of the axes
//! reached there) and τ_a(c) the cost per radian of the fastest solve reaching pixel a at
//! cell c (1/ω under the time cost, 1 under the angle cost); unusable cells stay
//! unreachable. Plans descend the field with the actions of the cell they are in and are
//! then refined against the model with the contacts re-found along the way
//! (`sweep::refine::refine_plan_on`).

use glam::{DQuat, DVec3, Vec3, Vec4};
use rayon::prelude::*;

use crate::sweep::detour::{
    CONVERGENCE_STEP_FRACTION, CostWeights, DetourField, MIN_SEGMENT_DEG, PARALLEL_SIN,
    PlanSegment, So3Grid, TERMINAL_RADIUS_CELLS, TERMINAL_STEPS, UNREACHABLE,
    quat_from_rotation_vector, quat_mul, rotation_vector_from_quat,
};

/// Values at or above this are unreachable (a wall of unusable cells mixes into its
/// neighbours' interpolation as huge values, never as plan times).
pub const REACHABLE_LIMIT: f32 = 1e20;

/// Cells whose rotation vector is longer than π plus this many grid steps are never read
/// by an interpolation at a canonical rotation vector (|r| ≤ π) and are not computed.
pub const ACTIVE_MARGIN_CELLS: f32 = 1.75;

/// The per-orientation reachability of one layout on the SO(3) grid.
#[derive(Clone, Debug)]
pub struct OrientationReach {
    /// The SO(3) grid.
    pub grid: So3Grid,
    /// HEALPix nside of the action pixels.
    pub axis_nside: u32,
    /// Per cell: whether it is computed (near enough the ball |r| ≤ π to be read).
    pub active: Vec<bool>,
    /// Per cell: every ring holds the object there (active cells only).
    pub usable: Vec<bool>,
    /// Per cell: the cell whose turned layout was solved for it: itself inside the ball
    /// |r| ≤ π; outside it (the margin interpolation reads), the inside cell nearest the
    /// same rotation's canonical vector r − 2π r̂.
    pub source: Vec<u32>,
    /// Per cell × action pixel: the fastest |ω| (rad/s) with its axis in the pixel, 0 where
    /// none.
    pub speed_rad_s: Vec<f32>,
    /// Per cell × action pixel: the winning sample, coded as `SetupResult::map_winner`.
    pub winner: Vec<u32>,
    /// Per cell × action pixel: the last grid step into the cell about the pixel's axis,
    /// from exp(−δ â) R_c to R_c, starts where a ring cannot hold the object or moves a
    /// contact onto another piece of the surface (across an edge; only when `[grasp]
    /// edge_margin_mm` > 0). Such steps are not plan actions.
    pub blocked: Vec<bool>,
    /// Equilibrium solves run.
    pub solves: u64,
    /// Seconds the solves took (batches on the backend, coverage binning included).
    pub solve_s: f64,
    /// Seconds the contacts and grasps of every cell took (ray casts, CPU).
    pub contacts_s: f64,
}

/// Summary statistics over the usable orientations (MODEL.md §5).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct OrientationStats {
    /// Grid cells inside the ball of rotations (|r| ≤ π).
    pub orientations: usize,
    /// Share of them where every ring holds the object.
    pub usable_fraction: f64,
    /// Share where the reachable axes span two directions (every rotation is reachable
    /// from there by detours).
    pub spanning_fraction: f64,
    /// Share where they span three (full rank: every direction of turning is a
    /// combination of reachable axes).
    pub full_rank_fraction: f64,
    /// Mean over usable orientations of the number of action pixels reached.
    pub mean_actions: f64,
}

impl OrientationReach {
    /// Action pixels per cell.
    pub fn actions(&self) -> usize {
        crate::healpix::pixel_count(self.axis_nside) as usize
    }

    /// The orientation of cell `index` (the rotation by its rotation vector).
    pub fn rotation(&self, index: usize) -> DQuat {
        DQuat::from_scaled_axis(self.grid.rotation_vector(index).as_dvec3())
    }

    /// For every cell of `grid` near enough the ball to be read (|r| ≤ π +
    /// [`ACTIVE_MARGIN_CELLS`] h), the cell that holds its data: itself when |r| ≤ π,
    /// otherwise the inside cell nearest r − 2π r̂ (the same rotation); `None` for cells
    /// no interpolation reads.
    pub fn sources(grid: So3Grid) -> Vec<Option<u32>> {
        let pi = std::f32::consts::PI;
        let limit = pi + ACTIVE_MARGIN_CELLS * grid.spacing_rad;
        let n = grid.n as i64;
        let c = ((grid.n - 1) / 2) as f32;
        (0..grid.cell_count())
            .map(|i| {
                let r = grid.rotation_vector(i);
                let length = r.length();
                if length <= pi {
                    return Some(i as u32);
                }
                if length > limit {
                    return None;
                }
                let same = r - r / length * std::f32::consts::TAU;
                let g = (same / grid.spacing_rad + Vec3::splat(c)).round();
                let mut best: Option<(f32, u32)> = None;
                for dz in -1..=1i64 {
                    for dy in -1..=1i64 {
                        for dx in -1..=1i64 {
                            let (x, y, z) = (g.x as i64 + dx, g.y as i64 + dy, g.z as i64 + dz);
                            if [x, y, z].iter().any(|v| !(0..n).contains(v)) {
                                continue;
                            }
                            let j = (x + n * (y + n * z)) as usize;
                            let rj = grid.rotation_vector(j);
                            let d = (rj - same).length();
                            if rj.length() <= pi && best.is_none_or(|(b, _)| d < b) {
                                best = Some((d, j as u32));
                            }
                        }
                    }
                }
                best.map(|(_, j)| j)
            })
            .collect()
    }

    /// The cell nearest the canonical rotation vector of `q`.
    pub fn nearest_cell(&self, q: DQuat) -> usize {
        let r = rotation_vector_from_quat(as_vec4(q));
        let n = self.grid.n as i64;
        let c = ((self.grid.n - 1) / 2) as f32;
        let g = (r / self.grid.spacing_rad + Vec3::splat(c)).round();
        let at = |x: f32| (x as i64).clamp(0, n - 1);
        (at(g.x) + n * (at(g.y) + n * at(g.z))) as usize
    }

    /// The usable cell nearest the canonical rotation vector of `q` among the 27 around
    /// the nearest one (the nearest cell itself when none is usable).
    pub fn nearest_usable_cell(&self, q: DQuat) -> usize {
        let r = rotation_vector_from_quat(as_vec4(q));
        let nearest = self.nearest_cell(q);
        let n = self.grid.n as i64;
        let (i, j, k) = (
            nearest as i64 % n,
            (nearest as i64 / n) % n,
            nearest as i64 / (n * n),
        );
        let mut best: Option<(f32, usize)> = None;
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (x, y, z) = (i + dx, j + dy, k + dz);
                    if [x, y, z].iter().any(|v| !(0..n).contains(v)) {
                        continue;
                    }
                    let cell = (x + n * (y + n * z)) as usize;
                    let d = (self.grid.rotation_vector(cell) - r).length();
                    if self.usable[cell] && best.is_none_or(|(b, _)| d < b) {
                        best = Some((d, cell));
                    }
                }
            }
        }
        best.map_or(nearest, |(_, cell)| cell)
    }

    /// The statistics over the cells inside the ball |r| ≤ π.
    pub fn stats(&self) -> OrientationStats {
        let centres = crate::healpix::pixel_centres(self.axis_nside);
        let actions = self.actions();
        let inside: Vec<usize> = (0..self.grid.cell_count())
            .filter(|&i| {
                self.active[i] && self.grid.rotation_vector(i).length() <= std::f32::consts::PI
            })
            .collect();
        let (mut usable, mut spanning, mut full, mut reached) = (0usize, 0usize, 0usize, 0usize);
        for &i in &inside {
            if !self.usable[i] {
                continue;
            }
            usable += 1;
            let axes: Vec<DVec3> = (0..actions)
                .filter(|&a| self.speed_rad_s[i * actions + a] > 0.0)
                .map(|a| centres[a])
                .collect();
            reached += axes.len();
            match rank(&axes) {
                3 => {
                    spanning += 1;
                    full += 1;
                }
                2 => spanning += 1,
                _ => {}
            }
        }
        let share = |k: usize| k as f64 / inside.len().max(1) as f64;
        OrientationStats {
            orientations: inside.len(),
            usable_fraction: share(usable),
            spanning_fraction: share(spanning),
            full_rank_fraction: share(full),
            mean_actions: reached as f64 / usable.max(1) as f64,
        }
    }
}

/// A setup's per-orientation statistics as sweep summary columns (`[detour]
/// per_orientation = true`, shapes whose contacts move).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct OrientationSummary {
    /// [`OrientationStats::usable_fraction`].
    pub orientation_usable_fraction: f64,
    /// [`OrientationStats::spanning_fraction`].
    pub orientation_spanning_fraction: f64,
    /// [`OrientationStats::full_rank_fraction`].
    pub orientation_full_rank_fraction: f64,
    /// Mean detour factor over the random targets reachable through usable orientations.
    pub orientation_detour_mean: Option<f64>,
    /// Share of the random targets no plan through usable orientations reaches.
    pub orientation_unreachable_fraction: f64,
    /// Equilibrium solves the per-orientation reachability took.
    pub orientation_solves: u64,
}

/// The per-orientation summary of `reach` for `layout` under `limits`: statistics, and
/// detours (time cost) over `targets` random rotations from `seed`.
pub fn summary(
    reach: &OrientationReach,
    layout: &crate::model::Layout,
    limits: crate::model::GraspLimits,
    max_sweeps: u32,
    targets: u32,
    seed: u64,
) -> OrientationSummary {
    let stats = reach.stats();
    let rule = GraspRule::new(layout, limits);
    let holds = |q: DQuat| rule.holds(layout, q);
    let detours = OrientationProblem::new(reach, crate::sweep::detour::DetourCost::Time.into())
        .map(|problem| detour_stats(&problem.solve(max_sweeps), targets, seed, &holds));
    OrientationSummary {
        orientation_usable_fraction: stats.usable_fraction,
        orientation_spanning_fraction: stats.spanning_fraction,
        orientation_full_rank_fraction: stats.full_rank_fraction,
        orientation_detour_mean: detours.and_then(|d| d.detour_mean),
        orientation_unreachable_fraction: detours.map_or(1.0, |d| d.unreachable_fraction),
        orientation_solves: reach.solves,
    }
}

/// How many independent directions `axes` span (0 to 3), axes closer than
/// [`PARALLEL_SIN`] counting as one.
fn rank(axes: &[DVec3]) -> usize {
    let Some(&first) = axes.first() else {
        return 0;
    };
    let Some(second) = axes
        .iter()
        .copied()
        .max_by(|a, b| a.cross(first).length().total_cmp(&b.cross(first).length()))
        .filter(|a| a.cross(first).length() > PARALLEL_SIN)
    else {
        return 1;
    };
    let normal = first.cross(second).normalize();
    if axes.iter().any(|a| a.dot(normal).abs() > PARALLEL_SIN) {
        3
    } else {
        2
    }
}

/// Which orientations a plan may pass through: every ring holds the object
/// (`model::grasp`), and, with an edge margin, every ring touches the piece of the surface
/// it touches at the preset pose (its contact cannot have crossed an edge on the way).
#[derive(Clone, Debug)]
pub struct GraspRule {
    /// The preset's limits.
    pub limits: crate::model::GraspLimits,
    /// Each ring's piece of the surface at the preset pose.
    pub pose_faces: Vec<Option<u32>>,
}

impl GraspRule {
    /// The rule for `layout` under `limits`.
    pub fn new(layout: &crate::model::Layout, limits: crate::model::GraspLimits) -> Self {
        Self {
            limits,
            pose_faces: layout
                .grasps(DQuat::IDENTITY, &limits)
                .iter()
                .map(|g| g.face)
                .collect(),
        }
    }

    /// Whether contacts may not cross edges (an edge margin is set).
    pub fn edges_block(&self) -> bool {
        self.limits.edge_margin_mm > 0.0
    }

    /// Whether a plan may pass through `layout`'s object turned by `q`.
    pub fn holds(&self, layout: &crate::model::Layout, q: DQuat) -> bool {
        layout
            .grasps(q, &self.limits)
            .iter()
            .zip(&self.pose_faces)
            .all(|(g, pose)| g.usable() && (!self.edges_block() || g.face == *pose))
    }
}

/// D at rotation vector `r` (|r| ≤ π) interpolated trilinearly over the corners that are
/// reachable, their weights renormalised: an unusable cell is missing data, not an
/// infinite cost (whether a step may start at r is decided exactly, by the grasp there);
/// UNREACHABLE when no corner is reachable.
pub fn interpolate_open(grid: &So3Grid, values: &[f32], r: Vec3) -> f32 {
    let n = grid.n as i64;
    let ([i0, j0, k0], f) = crate::sweep::cpu::detour::interpolation_cell(grid, r);
    let (mut sum, mut weight) = (0.0f32, 0.0f32);
    for (di, wx) in [(0, 1.0 - f.x), (1, f.x)] {
        for (dj, wy) in [(0, 1.0 - f.y), (1, f.y)] {
            for (dk, wz) in [(0, 1.0 - f.z), (1, f.z)] {
                let v = values[((i0 + di) + n * ((j0 + dj) + n * (k0 + dk))) as usize];
                let w = wx * wy * wz;
                if v < REACHABLE_LIMIT && w > 0.0 {
                    sum += w * v;
                    weight += w;
                }
            }
        }
    }
    if weight > 1e-6 {
        sum / weight
    } else {
        UNREACHABLE
    }
}

/// D of `field` at `q` with [`interpolate_open`]; `None` where unreachable.
pub fn value_open(field: &DetourField, q: DQuat) -> Option<f32> {
    let v = interpolate_open(
        &field.grid,
        &field.values,
        rotation_vector_from_quat(as_vec4(q)),
    );
    (v < REACHABLE_LIMIT).then_some(v)
}

fn as_vec4(q: DQuat) -> Vec4 {
    Vec4::new(q.x as f32, q.y as f32, q.z as f32, q.w as f32)
}

/// Value iteration with per-cell action sets.
#[derive(Clone, Debug)]
pub struct OrientationProblem {
    /// The grid.
    pub grid: So3Grid,
    /// exp(−δ â_a) of every action pixel's centre â_a.
    pub step_back: Vec<Vec4>,
    /// The action pixels' centres.
    pub axes: Vec<DVec3>,
    /// Per cell × action: δ τ_a(c), UNREACHABLE where the action is not available.
    pub step_costs: Vec<f32>,
    /// Per cell: relaxed (active and usable).
    pub open: Vec<bool>,
    /// Cost per radian of the best action at the preset pose (the terminal set's rate).
    pub best_cost_per_rad: f32,
}

impl OrientationProblem {
    /// The problem for `reach` under `cost` (time or angle; the energy weight is not
    /// used); `None` when no action is available at the preset pose.
    pub fn new(reach: &OrientationReach, cost: CostWeights) -> Option<Self> {
        let actions = reach.actions();
        let delta = reach.grid.spacing_rad;
        let axes = crate::healpix::pixel_centres(reach.axis_nside);
        let per_rad = |speed: f32| -> f32 {
            if speed > 0.0 {
                (cost.per_s / f64::from(speed) + cost.per_rad) as f32
            } else {
                UNREACHABLE
            }
        };
        let step_costs: Vec<f32> = reach
            .speed_rad_s
            .iter()
            .zip(&reach.blocked)
            .map(|(&speed, &blocked)| {
                let c = per_rad(speed);
                if blocked || c >= UNREACHABLE {
                    UNREACHABLE
                } else {
                    c * delta
                }
            })
            .collect();
        let open: Vec<bool> = (0..reach.grid.cell_count())
            .map(|i| reach.active[i] && reach.usable[i])
            .collect();
        let identity = reach.nearest_cell(DQuat::IDENTITY);
        if !open[identity] {
            return None;
        }
        let best = (0..actions)
            .map(|a| per_rad(reach.speed_rad_s[identity * actions + a]))
            .fold(UNREACHABLE, f32::min);
        if best >= UNREACHABLE {
            return None;
        }
        Some(Self {
            grid: reach.grid,
            step_back: axes
                .iter()
                .map(|a| quat_from_rotation_vector(-a.as_vec3() * delta))
                .collect(),
            axes,
            step_costs,
            open,
            best_cost_per_rad: best,
        })
    }

    fn initial_values(&self) -> Vec<f32> {
        let radius = TERMINAL_RADIUS_CELLS * self.grid.spacing_rad;
        (0..self.grid.cell_count())
            .map(|i| {
                let theta = self.grid.rotation_vector(i).length();
                if !self.open[i] {
                    UNREACHABLE
                } else if theta <= radius {
                    theta * self.best_cost_per_rad
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// One Jacobi sweep; returns the largest change among reachable values.
    fn relax(&self, values: &[f32], next: &mut [f32]) -> f32 {
        let grid = &self.grid;
        let radius = TERMINAL_RADIUS_CELLS * grid.spacing_rad;
        let actions = self.axes.len();
        next.par_iter_mut()
            .enumerate()
            .map(|(i, out)| {
                let old = values[i];
                let r = grid.rotation_vector(i);
                if !self.open[i] || r.length() <= radius {
                    *out = old;
                    return 0.0;
                }
                let q = quat_from_rotation_vector(r);
                let mut best = UNREACHABLE;
                for a in 0..actions {
                    let cost = self.step_costs[i * actions + a];
                    if cost >= UNREACHABLE {
                        continue;
                    }
                    let previous = quat_mul(self.step_back[a], q);
                    let v = interpolate_open(grid, values, rotation_vector_from_quat(previous));
                    best = best.min(v + cost);
                }
                if best >= REACHABLE_LIMIT {
                    best = UNREACHABLE;
                }
                *out = best;
                if best >= REACHABLE_LIMIT || old >= REACHABLE_LIMIT {
                    // A cell becoming unreachable (or reachable) changes by "infinity";
                    // that settles within a sweep of its neighbours and is not a
                    // convergence measure.
                    0.0
                } else {
                    (best - old).abs()
                }
            })
            .reduce(|| 0.0, f32::max)
    }

    /// Value iteration to convergence (at most `max_sweeps`).
    pub fn solve(&self, max_sweeps: u32) -> DetourField {
        let mut values = self.initial_values();
        let mut next = values.clone();
        let tolerance = CONVERGENCE_STEP_FRACTION * self.grid.spacing_rad * self.best_cost_per_rad;
        let (mut sweeps, mut change, mut converged) = (0, 0.0, false);
        let mut previous_unreachable = usize::MAX;
        while sweeps < max_sweeps {
            change = self.relax(&values, &mut next);
            std::mem::swap(&mut values, &mut next);
            sweeps += 1;
            let unreachable = values.iter().filter(|v| **v >= REACHABLE_LIMIT).count();
            if change <= tolerance && unreachable == previous_unreachable {
                converged = true;
                break;
            }
            previous_unreachable = unreachable;
        }
        DetourField {
            grid: self.grid,
            values,
            best_cost_per_rad: self.best_cost_per_rad,
            sweeps,
            final_change: change,
            converged,
            single_axis: None,
        }
    }
}

/// Detour statistics over `targets` random rotations drawn from `seed` (those of
/// `detour::detour_stats`) on the per-orientation field: ρ = D / (θ · best cost per rad),
/// a target counting as unreachable where `holds` fails or no reachable corner surrounds
/// it.
pub fn detour_stats(
    field: &DetourField,
    targets: u32,
    seed: u64,
    holds: &(dyn Fn(DQuat) -> bool + Sync),
) -> crate::sweep::detour::DetourStats {
    let factors: Vec<Option<f64>> = crate::sweep::detour::statistics_targets(targets, seed)
        .par_iter()
        .map(|q| {
            let q = DQuat::from_xyzw(
                f64::from(q.x),
                f64::from(q.y),
                f64::from(q.z),
                f64::from(q.w),
            )
            .normalize();
            let theta = q.to_axis_angle().1;
            let theta = theta.min(std::f64::consts::TAU - theta);
            if !holds(q) {
                return None;
            }
            let d = value_open(field, q)?;
            Some(if theta < 1e-6 {
                1.0
            } else {
                (f64::from(d) / (theta * f64::from(field.best_cost_per_rad))).max(1.0)
            })
        })
        .collect();
    crate::sweep::detour::stats_of_factors(&factors, field)
}

/// One step of a plan found on the per-cell field: at `cell`, about action pixel `action`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellStep {
    /// The cell whose action it is (where the step ends).
    pub cell: usize,
    /// The action pixel.
    pub action: usize,
    /// The angle turned (rad).
    pub angle_rad: f64,
}

/// The best plan to `target` found by descending `field` with each cell's own actions, as
/// steps in execution order (consecutive steps about the same action pixel merged, the
/// first one's cell kept), every step starting where `holds` (the grasp rule); `None` if
/// the target is unreachable.
pub fn descend(
    problem: &OrientationProblem,
    reach: &OrientationReach,
    field: &DetourField,
    target: DQuat,
    holds: &dyn Fn(DQuat) -> bool,
) -> Option<Vec<CellStep>> {
    let delta = f64::from(field.grid.spacing_rad);
    let radius = f64::from(TERMINAL_RADIUS_CELLS * field.grid.spacing_rad);
    let actions = problem.axes.len();
    let reachable = |q: DQuat| value_open(field, q).filter(|_| holds(q));
    reachable(target)?;
    let mut found: Vec<CellStep> = Vec::new();
    let mut rotation = target;
    while rotation.to_scaled_axis().length() > radius {
        if found.len() >= crate::sweep::detour::MAX_PLAN_STEPS {
            return None;
        }
        let cell = reach.nearest_usable_cell(rotation);
        let mut best: Option<(f64, usize, DQuat)> = None;
        for a in 0..actions {
            let cost = problem.step_costs[cell * actions + a];
            if cost >= UNREACHABLE {
                continue;
            }
            let previous = DQuat::from_scaled_axis(-problem.axes[a] * delta) * rotation;
            if let Some(v) = reachable(previous) {
                let total = f64::from(v) + f64::from(cost);
                if best.is_none_or(|(b, _, _)| total < b) {
                    best = Some((total, a, previous));
                }
            }
        }
        let (_, action, previous) = best?;
        found.push(CellStep {
            cell,
            action,
            angle_rad: delta,
        });
        rotation = previous;
    }
    // Inside the terminal ball: greedy direct turns about the best-aligned action there.
    for _ in 0..TERMINAL_STEPS {
        let r = rotation.to_scaled_axis();
        let theta = r.length();
        if theta < 1e-9 {
            break;
        }
        // Any action reached at the cell (not only those whose whole grid step holds):
        // the turn itself is checked.
        let cell = reach.nearest_usable_cell(rotation);
        let Some((action, angle)) = (0..actions)
            .filter(|&a| reach.speed_rad_s[cell * actions + a] > 0.0)
            .map(|a| (a, r.dot(problem.axes[a])))
            .filter(|(_, t)| *t > 0.0)
            .max_by(|x, y| x.1.total_cmp(&y.1))
        else {
            break;
        };
        let previous = DQuat::from_scaled_axis(-problem.axes[action] * angle) * rotation;
        if previous.to_scaled_axis().length() >= theta || !holds(previous) {
            break;
        }
        found.push(CellStep {
            cell,
            action,
            angle_rad: angle,
        });
        rotation = previous;
    }
    let mut steps: Vec<CellStep> = Vec::new();
    for step in found
        .into_iter()
        .rev()
        .filter(|s| s.angle_rad.to_degrees() >= MIN_SEGMENT_DEG)
    {
        match steps.last_mut() {
            Some(last) if last.action == step.action => last.angle_rad += step.angle_rad,
            _ => steps.push(step),
        }
    }
    Some(steps)
}

/// `steps` as plan segments: each with the belt speeds of its cell's winning sample
/// (`speeds_of(source cell, winner)`, signed), the action pixel's axis and the time at
/// that cell's speed.
pub fn segments_of(
    steps: &[CellStep],
    reach: &OrientationReach,
    speeds_of: &dyn Fn(usize, u32) -> Vec<f64>,
) -> Vec<PlanSegment> {
    let actions = reach.actions();
    let centres = crate::healpix::pixel_centres(reach.axis_nside);
    steps
        .iter()
        .map(|s| {
            let k = s.cell * actions + s.action;
            PlanSegment {
                speeds_mm_s: speeds_of(reach.source[s.cell] as usize, reach.winner[k]),
                axis: centres[s.action].to_array(),
                duration_s: s.angle_rad / f64::from(reach.speed_rad_s[k]),
                angle_deg: s.angle_rad.to_degrees(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rank_counts_independent_axes() {
        assert_eq!(rank(&[]), 0);
        assert_eq!(rank(&[DVec3::X, -DVec3::X]), 1);
        assert_eq!(
            rank(&[DVec3::X, DVec3::Y, (DVec3::X + DVec3::Y).normalize()]),
            2
        );
        assert_eq!(rank(&[DVec3::X, DVec3::Y, DVec3::new(0.0, 0.6, 0.8)]), 3);
    }
}
