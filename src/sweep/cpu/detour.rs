//! CPU twin of `shaders/detour.wgsl`: value iteration of the detour cost on the SO(3) grid
//! (`sweep::detour` describes the scheme).

use glam::{Vec3, Vec4};
use rayon::prelude::*;

use crate::sweep::detour::*;

/// The interpolation cell of rotation vector `r` (|r| ≤ π): the grid indices of its lowest
/// corner and the fractions along each axis.
pub fn interpolation_cell(grid: &So3Grid, r: Vec3) -> ([i64; 3], Vec3) {
    let n = grid.n as i64;
    let c = ((grid.n - 1) / 2) as f32;
    let g = r / grid.spacing_rad + Vec3::splat(c);
    let base = g.floor();
    // |r| ≤ π keeps the cell inside the grid; clamp against rounding at the edge.
    let corner = [base.x, base.y, base.z].map(|b| (b as i64).clamp(0, n - 2));
    (corner, g - base)
}

/// D interpolated trilinearly at rotation vector `r` (|r| ≤ π).
pub fn interpolate(grid: &So3Grid, values: &[f32], r: Vec3) -> f32 {
    let n = grid.n as i64;
    let ([i0, j0, k0], f) = interpolation_cell(grid, r);
    let at = |i: i64, j: i64, k: i64| values[(i + n * (j + n * k)) as usize];
    let x00 = at(i0, j0, k0) * (1.0 - f.x) + at(i0 + 1, j0, k0) * f.x;
    let x10 = at(i0, j0 + 1, k0) * (1.0 - f.x) + at(i0 + 1, j0 + 1, k0) * f.x;
    let x01 = at(i0, j0, k0 + 1) * (1.0 - f.x) + at(i0 + 1, j0, k0 + 1) * f.x;
    let x11 = at(i0, j0 + 1, k0 + 1) * (1.0 - f.x) + at(i0 + 1, j0 + 1, k0 + 1) * f.x;
    let y0 = x00 * (1.0 - f.y) + x10 * f.y;
    let y1 = x01 * (1.0 - f.y) + x11 * f.y;
    y0 * (1.0 - f.z) + y1 * f.z
}

/// Twin of detour.wgsl: one Jacobi sweep of D ← min_a D(exp(−δ â) R) + δ τ_a outside
/// the terminal set. Returns the largest change.
pub fn relax(problem: &DetourProblem, values: &[f32], next: &mut [f32]) -> f32 {
    let grid = &problem.grid;
    let radius = TERMINAL_RADIUS_CELLS * grid.spacing_rad;
    next.par_iter_mut()
        .enumerate()
        .map(|(i, out)| {
            let old = values[i];
            let r = grid.rotation_vector(i);
            if r.length() <= radius {
                *out = old;
                return 0.0;
            }
            let q = quat_from_rotation_vector(r);
            let mut best = UNREACHABLE;
            for axis in &problem.axes {
                let previous = quat_mul(Vec4::from_array(axis.step_back), q);
                let v = interpolate(grid, values, rotation_vector_from_quat(previous));
                best = best.min(v + axis.step_cost);
            }
            *out = best;
            (best - old).abs()
        })
        .reduce(|| 0.0, f32::max)
}

/// Runs value iteration to convergence on the CPU twin.
pub fn solve_detours_cpu(problem: &DetourProblem, max_sweeps: u32) -> DetourField {
    let never = std::sync::atomic::AtomicBool::new(false);
    let field = solve_detours_cpu_until(problem, max_sweeps, &never);
    // Only a set flag stops it early.
    field.unwrap_or_else(|| DetourField {
        grid: problem.grid,
        values: problem.initial_values(),
        best_cost_per_rad: problem.best_cost_per_rad,
        sweeps: 0,
        final_change: f32::INFINITY,
        converged: false,
        single_axis: None,
    })
}

/// [`solve_detours_cpu`], polling `cancel` before every sweep (a sweep of the standard
/// grid takes well under 0.2 s): `None` when it was set.
pub fn solve_detours_cpu_until(
    problem: &DetourProblem,
    max_sweeps: u32,
    cancel: &std::sync::atomic::AtomicBool,
) -> Option<DetourField> {
    let mut values = problem.initial_values();
    let mut next = values.clone();
    let tolerance =
        CONVERGENCE_STEP_FRACTION * problem.grid.spacing_rad * problem.best_cost_per_rad;
    let mut sweeps = 0;
    let mut change = 0.0;
    let mut converged = false;
    while sweeps < max_sweeps {
        if cancel.load(std::sync::atomic::Ordering::Relaxed) {
            return None;
        }
        let largest = relax(problem, &values, &mut next);
        std::mem::swap(&mut values, &mut next);
        sweeps += 1;
        change = largest;
        if largest <= tolerance {
            converged = true;
            break;
        }
    }
    Some(DetourField {
        grid: problem.grid,
        values,
        best_cost_per_rad: problem.best_cost_per_rad,
        sweeps,
        final_change: change,
        converged,
        single_axis: None,
    })
}
