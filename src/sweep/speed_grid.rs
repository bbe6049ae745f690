//! The speed directions a sweep solves (MODEL.md §4): a regular grid of cells on the
//! surface of the box |s_i| ≤ max_i, and its refinement where neighbouring cells' axes are
//! far apart. Twin of the grid functions in `shaders/common.wgsl`; the refinement
//! kernel's twin is `sweep::cpu::refine`.
//!
//! With R rings the box surface has 2R faces (ring r at +max or −max); each face is the
//! cube [−1, 1]^D of the other D = R − 1 rings' normalised speeds. Level 0 cuts every face
//! into m^D cells, m = ⌊(speed_samples / 2R)^(1/D)⌋, and solves each cell's centre. A cell
//! of level L (resolution M = m·2^L per dimension) refines into its 2^D children of level
//! L + 1. Every cell of every level has one sample index: the levels one after another,
//! in each level face by face, in each face the cell coordinates k_0 + M k_1 + M² k_2 + …
//! — so a refined sample is just a sample index, regenerated anywhere from (m, R).
//!
//! When m would be 1 (many rings for the sample count) the grid cannot resolve anything:
//! the sweep then draws its samples at random on the box surface as before and does not
//! refine.

/// Deepest refinement level.
pub const MAX_LEVEL: u32 = 10;
/// Coordinates a cell can have (MAX_RINGS).
const MAX_DIMS: usize = 16;
const _: () = assert!(MAX_DIMS == super::kernel_types::MAX_RINGS);

/// The grid of one ring count and sample count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SpeedGrid {
    /// Rings R.
    pub rings: u32,
    /// Level-0 cells per free dimension (0: random sampling, no grid).
    pub m: u32,
    /// The deepest level whose sample indices fit (≤ MAX_LEVEL).
    pub max_level: u32,
}

/// A cell: level, face (ring = face / 2, + for even faces) and coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cell {
    /// Refinement level.
    pub level: u32,
    /// Face 0..2R.
    pub face: u32,
    /// Coordinates 0..M of the D free dimensions (the first D entries).
    pub k: [u32; MAX_DIMS],
}

impl SpeedGrid {
    /// The grid for `rings` rings and about `speed_samples` level-0 samples.
    pub fn new(rings: u32, speed_samples: u32) -> Self {
        let rings = rings.max(1);
        let d = rings - 1;
        let per_face = f64::from(speed_samples) / f64::from(2 * rings);
        let mut m = if d == 0 {
            1
        } else {
            (per_face.powf(1.0 / f64::from(d)) + 1e-9).floor() as u32
        };
        // Guard the floating-point root: the largest m with 2R m^D ≤ speed_samples.
        while m > 1 && count(rings, m, 0) > u64::from(speed_samples) {
            m -= 1;
        }
        if d > 0 && m < 2 {
            return Self {
                rings,
                m: 0,
                max_level: 0,
            };
        }
        let mut max_level = 0;
        while max_level < MAX_LEVEL && offset(rings, m, max_level + 2) < u64::from(i32::MAX as u32)
        {
            max_level += 1;
        }
        Self {
            rings,
            m,
            max_level: if d == 0 { 0 } else { max_level },
        }
    }

    /// Whether samples are grid cells (false: random on the box surface).
    pub fn is_grid(&self) -> bool {
        self.m > 0
    }

    /// Free dimensions D = R − 1.
    pub fn dims(&self) -> u32 {
        self.rings - 1
    }

    /// Level-0 samples (the sweep's samples per setup in grid mode).
    pub fn level0_count(&self) -> u32 {
        count(self.rings, self.m, 0) as u32
    }

    /// Children per refined cell, 2^D.
    pub fn children_per_cell(&self) -> u32 {
        1 << self.dims()
    }

    /// The cell of `sample`.
    pub fn cell(&self, sample: u32) -> Cell {
        let s = u64::from(sample);
        // The level whose samples [first, first + count) hold s (the deepest holds the rest).
        let mut level = 0;
        let mut first = 0u64;
        loop {
            let next = first.saturating_add(count(self.rings, self.m, level));
            if level >= self.max_level || s < next {
                break;
            }
            first = next;
            level += 1;
        }
        let resolution = u64::from(self.m) << level;
        let face_cells = resolution.pow(self.dims());
        let local = s - first;
        let mut rest = local % face_cells;
        let mut k = [0u32; MAX_DIMS];
        for slot in k.iter_mut().take(self.dims() as usize) {
            *slot = (rest % resolution) as u32;
            rest /= resolution;
        }
        Cell {
            level,
            face: (local / face_cells) as u32,
            k,
        }
    }

    /// The sample index of `cell`.
    pub fn sample(&self, cell: &Cell) -> u32 {
        let resolution = u64::from(self.m) << cell.level;
        let mut local = 0u64;
        for j in (0..self.dims() as usize).rev() {
            local = local * resolution + u64::from(cell.k[j]);
        }
        let face_cells = resolution.pow(self.dims());
        (offset(self.rings, self.m, cell.level) + u64::from(cell.face) * face_cells + local) as u32
    }

    /// Normalised speeds of `sample` (the face's ring at ±1, the others at the cell
    /// centre in (−1, 1)); multiply by each ring's max speed.
    pub fn unit_speeds(&self, sample: u32) -> [f32; super::kernel_types::MAX_RINGS] {
        let cell = self.cell(sample);
        let resolution = (self.m << cell.level) as f32;
        let full = cell.face / 2;
        let mut out = [0.0f32; super::kernel_types::MAX_RINGS];
        let mut j = 0;
        for (ring, slot) in out.iter_mut().enumerate().take(self.rings as usize) {
            *slot = if ring as u32 == full {
                if cell.face.is_multiple_of(2) {
                    1.0
                } else {
                    -1.0
                }
            } else {
                let u = -1.0 + (2.0 * cell.k[j] as f32 + 1.0) / resolution;
                j += 1;
                u
            };
        }
        out
    }

    /// The 2^D children of `sample` (bit j of the child's rank picks coordinate j's
    /// half), or `None` at the deepest level.
    pub fn children(&self, sample: u32) -> Option<Vec<u32>> {
        let cell = self.cell(sample);
        if !self.is_grid() || cell.level >= self.max_level || self.dims() == 0 {
            return None;
        }
        // The first child (rank 0: every coordinate's lower half), then coordinate j's
        // upper half one stride of the child level's resolution^j further.
        let mut k = [0u32; MAX_DIMS];
        for (j, slot) in k.iter_mut().enumerate().take(self.dims() as usize) {
            *slot = 2 * cell.k[j];
        }
        let first = self.sample(&Cell {
            level: cell.level + 1,
            face: cell.face,
            k,
        });
        let resolution = u64::from(self.m) << (cell.level + 1);
        let strides: Vec<u64> = (0..self.dims()).map(|j| resolution.pow(j)).collect();
        Some(
            (0..self.children_per_cell())
                .map(|b| {
                    let up: u64 = strides
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| (b >> j) & 1 == 1)
                        .map(|(_, stride)| stride)
                        .sum();
                    (u64::from(first) + up) as u32
                })
                .collect(),
        )
    }

    /// The level-0 cells next to level-0 `sample` on its face (±1 in one coordinate).
    pub fn level0_neighbours(&self, sample: u32) -> Vec<u32> {
        let cell = self.cell(sample);
        let mut out = Vec::new();
        for j in 0..self.dims() as usize {
            for step in [-1i64, 1] {
                let k = i64::from(cell.k[j]) + step;
                if (0..i64::from(self.m)).contains(&k) {
                    let mut n = cell;
                    n.k[j] = k as u32;
                    out.push(self.sample(&n));
                }
            }
        }
        out
    }
}

/// Cells of level `level`: 2R (m 2^level)^D.
fn count(rings: u32, m: u32, level: u32) -> u64 {
    let resolution = u64::from(m) << level;
    2 * u64::from(rings) * resolution.saturating_pow(rings - 1)
}

/// First sample index of level `level`.
fn offset(rings: u32, m: u32, level: u32) -> u64 {
    (0..level)
        .map(|l| count(rings, m, l))
        .fold(0u64, u64::saturating_add)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_and_cells_are_one_to_one_and_children_nest() {
        for (rings, n) in [(2, 4096), (3, 4096), (4, 4096), (5, 4096), (3, 100)] {
            let grid = SpeedGrid::new(rings, n);
            assert!(grid.is_grid(), "{rings} rings");
            assert!(grid.level0_count() <= n && grid.level0_count() * 3 > n);
            for s in (0..grid.level0_count()).step_by(37) {
                assert_eq!(grid.sample(&grid.cell(s)), s);
                let speeds = grid.unit_speeds(s);
                let full = speeds[..rings as usize]
                    .iter()
                    .filter(|v| v.abs() == 1.0)
                    .count();
                assert_eq!(full, 1, "one ring at full speed");
                let children = grid.children(s).unwrap();
                assert_eq!(children.len(), 1 << (rings - 1));
                for &c in &children {
                    assert_eq!(grid.sample(&grid.cell(c)), c);
                    assert_eq!(grid.cell(c).level, 1);
                    // A child's centre lies inside its parent, a quarter cell off.
                    let cs = grid.unit_speeds(c);
                    let half = 1.0 / grid.m as f32;
                    for r in 0..rings as usize {
                        assert!((cs[r] - speeds[r]).abs() <= half * 0.5 + 1e-6);
                    }
                }
            }
        }
        let many = SpeedGrid::new(12, 4096);
        assert!(!many.is_grid(), "12 rings: 4096 samples cannot make a grid");
    }

    #[test]
    fn the_deepest_level_fits_a_winner_code() {
        for rings in 2..=8 {
            let grid = SpeedGrid::new(rings, 4096);
            if grid.is_grid() {
                assert!(offset(rings, grid.m, grid.max_level + 1) < u64::from(i32::MAX as u32));
            }
        }
    }
}
