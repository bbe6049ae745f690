//! CPU twin of `shaders/cover.wgsl`: the exact distances of the targets near each reached
//! axis (`sweep::cover` describes the stage and its tables).

use crate::healpix::vec_to_pixel_nest;
use crate::sweep::cover::*;
use crate::sweep::kernel_types::GpuEval;
use glam::Vec3;

impl CoverTables {
    /// Twin of `cover.wgsl`: folds the reached axes of `evals` (each a and −a) into the
    /// targets' keys.
    pub fn fold(&self, evals: &[GpuEval], keys: &mut [u32]) {
        let cos_near = crate::sweep::coverage::coverage_cos()[2];
        for eval in evals.iter().filter(|e| e.speed_rad_s > 0.0) {
            let a = Vec3::from_array(eval.axis);
            let seed = vec_to_pixel_nest(SEED_NSIDE, a);
            let seed_opposite = vec_to_pixel_nest(SEED_NSIDE, -a);
            let p = (seed >> 2) as usize;
            let list = &self.near[self.near_offsets[p] as usize..self.near_offsets[p + 1] as usize];
            for entry in list {
                // The same cos for −a and the antipode (its direction is the negation).
                let c = a.dot(Vec3::from_array(entry.direction));
                if c >= cos_near {
                    for (j, seed) in [(entry.index(), seed), (entry.antipode(), seed_opposite)] {
                        let k = key(c, seed);
                        if k > keys[j as usize] {
                            keys[j as usize] = k;
                        }
                    }
                }
            }
        }
    }
}
