//! CPU twin of `shaders/refine.wgsl`: which cells of the speed grid refine.

use glam::Vec3;

use crate::sweep::kernel_types::GpuEval;
use crate::sweep::speed_grid::SpeedGrid;

/// Whether two neighbouring samples' outcomes are far enough apart to refine between
/// them: both turn and their ω differ by more than the angle whose cos is `refine_cos`
/// (twin of `differs` in shaders/refine.wgsl). A stall next to a turning sample does not
/// count: a stall is a point of the speed sphere (ω(s) = 0 only on a line through the
/// origin), where the axes around it already differ, and a sample just above the stall
/// floor on one backend and just below on the other must not split their refinements.
pub fn differs(a: &GpuEval, b: &GpuEval, refine_cos: f32) -> bool {
    a.speed_rad_s > 0.0
        && b.speed_rad_s > 0.0
        && Vec3::from_array(a.axis).dot(Vec3::from_array(b.axis)) < refine_cos
}

/// Level 0: a cell refines when it [`differs`] from a neighbour on its face (±1 in one
/// coordinate); twin of refine.wgsl, level-0 mode. `evals[s]` is sample s's outcome.
pub fn level0_flags(grid: &SpeedGrid, evals: &[GpuEval], refine_cos: f32) -> Vec<bool> {
    (0..evals.len() as u32)
        .map(|s| {
            grid.level0_neighbours(s)
                .iter()
                .any(|&n| differs(&evals[s as usize], &evals[n as usize], refine_cos))
        })
        .collect()
}

/// A refinement level: `evals` are blocks of 2^D siblings (children of one cell, in
/// rank order); a child refines when it [`differs`] from a sibling next to it (rank
/// differing in one bit). Twin of refine.wgsl, list mode.
pub fn sibling_flags(grid: &SpeedGrid, evals: &[GpuEval], refine_cos: f32) -> Vec<bool> {
    let block = grid.children_per_cell() as usize;
    (0..evals.len())
        .map(|i| {
            let (start, rank) = (i - i % block, i % block);
            (0..grid.dims() as usize).any(|j| {
                let sibling = start + (rank ^ (1 << j));
                differs(&evals[i], &evals[sibling], refine_cos)
            })
        })
        .collect()
}
