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

/// Whether two neighbouring samples both turn, both have a unique equilibrium, and their ω
/// are further apart than the fan angle (cos `fan_cos`): a fan the level has not resolved
/// (an ambiguous solve reports the midpoint of a set, which can jump between neighbours
/// without a near-stall). Twin of `fan` in shaders/refine.wgsl;
/// `sweep::coverage::FAN_FACTOR`.
pub fn fan(a: &GpuEval, b: &GpuEval, fan_cos: f32) -> bool {
    a.ambiguous == 0.0 && b.ambiguous == 0.0 && differs(a, b, fan_cos)
}

/// Which cells of a level refine, and whether the level left a fan (any neighbours
/// further apart than the fan angle).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LevelFlags {
    /// Per evaluation: refine it.
    pub refine: Vec<bool>,
    /// Some neighbours are a fan.
    pub fan: bool,
}

/// Level 0: a cell refines when it [`differs`] from a neighbour on its face (±1 in one
/// coordinate); twin of refine.wgsl, level-0 mode. `evals[s]` is sample s's outcome.
pub fn level0_flags(
    grid: &SpeedGrid,
    evals: &[GpuEval],
    refine_cos: f32,
    fan_cos: f32,
) -> LevelFlags {
    let mut fanned = false;
    let refine = (0..evals.len() as u32)
        .map(|s| {
            let neighbours = grid.level0_neighbours(s);
            let (a, others) = (
                &evals[s as usize],
                neighbours.iter().map(|&n| &evals[n as usize]),
            );
            let mut flagged = false;
            for b in others {
                flagged |= differs(a, b, refine_cos);
                fanned |= fan(a, b, fan_cos);
            }
            flagged
        })
        .collect();
    LevelFlags {
        refine,
        fan: fanned,
    }
}

/// A refinement level: `evals` are blocks of 2^D siblings (children of one cell, in
/// rank order); a child refines when it [`differs`] from a sibling next to it (rank
/// differing in one bit). Twin of refine.wgsl, list mode.
pub fn sibling_flags(
    grid: &SpeedGrid,
    evals: &[GpuEval],
    refine_cos: f32,
    fan_cos: f32,
) -> LevelFlags {
    let block = grid.children_per_cell() as usize;
    let mut fanned = false;
    let refine = (0..evals.len())
        .map(|i| {
            let (start, rank) = (i - i % block, i % block);
            let mut flagged = false;
            for j in 0..grid.dims() as usize {
                let sibling = &evals[start + (rank ^ (1 << j))];
                flagged |= differs(&evals[i], sibling, refine_cos);
                fanned |= fan(&evals[i], sibling, fan_cos);
            }
            flagged
        })
        .collect();
    LevelFlags {
        refine,
        fan: fanned,
    }
}
