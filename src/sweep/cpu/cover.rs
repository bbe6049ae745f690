//! CPU twin of the GPU's cover kernels (`shaders/cover_*.wgsl`): the exact distances of
//! the targets near each reached axis (`sweep::cover` describes the stage and its tables).

use crate::healpix::vec_to_pixel_nest;
use crate::sweep::cover::*;
use crate::sweep::kernel_types::GpuEval;
use glam::Vec3;

impl CoverTables {
    /// The twin of the cover kernels: folds the reached axes of `evals` (each a and −a)
    /// into the keys of the targets in the neighbourhood list of its lookup pixel.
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

    /// The same keys as [`fold`](Self::fold), computed the way the GPU does
    /// (`shaders/cover_*.wgsl`): axes (a and −a, each with its own seed pixel and its
    /// negation's) into buckets by lookup pixel, then per pair of antipodal targets the
    /// lower one's tiles and their pixels walked, skipping tiles without an axis, until a
    /// tile's or a pixel's least code exceeds the key's; each axis x found keys the target
    /// with x's seed pixel and the antipode (−x, at the same distance from it) with −x's;
    /// an axis below the key's [`floor_cos`] is skipped (it can raise neither). A test
    /// checks that it equals `fold`.
    pub fn gather_fold(&self, evals: &[GpuEval], keys: &mut [u32]) {
        // Per bucket: (axis, its seed pixel, its negation's).
        let mut buckets: Vec<Vec<(Vec3, u32, u32)>> = vec![Vec::new(); (BUCKET_ROW - 1) as usize];
        for eval in evals.iter().filter(|e| e.speed_rad_s > 0.0) {
            let a = Vec3::from_array(eval.axis);
            let (seed, seed_opposite) = (
                vec_to_pixel_nest(SEED_NSIDE, a),
                vec_to_pixel_nest(SEED_NSIDE, -a),
            );
            buckets[(seed >> 2) as usize].push((a, seed, seed_opposite));
            buckets[(seed_opposite >> 2) as usize].push((-a, seed_opposite, seed));
        }
        let per_tile = (LOOKUP_NSIDE / TILE_NSIDE).pow(2);
        let empty = |tile: u32| {
            (tile * per_tile..(tile + 1) * per_tile).all(|p| buckets[p as usize].is_empty())
        };
        // The walk's bound (the shader's bound_of): the key's code, and without a key
        // 10°'s.
        let code_10deg = quantise(crate::sweep::coverage::coverage_cos()[2]);
        let bound = |key: u32| key_code(key).min(code_10deg);
        for &[t, antipode] in &self.gather_targets {
            let (t, antipode) = (t as usize, antipode as usize);
            let direction = self.target(t as u32);
            let (mut best, mut best_antipode) = (keys[t], keys[antipode]);
            let mut floor = floor_cos(best);
            for &[tile, least_code, first, end] in
                &self.tiles[self.tile_offsets[t] as usize..self.tile_offsets[t + 1] as usize]
            {
                if least_code > bound(best) {
                    break;
                }
                if empty(tile) {
                    continue;
                }
                for &[pixel, least_code] in &self.gather[first as usize..end as usize] {
                    if least_code > bound(best) {
                        break;
                    }
                    for &(x, seed, seed_opposite) in &buckets[pixel as usize] {
                        let c = x.dot(direction);
                        if c >= floor {
                            best = best.max(key(c, seed));
                            best_antipode = best_antipode.max(key(c, seed_opposite));
                            floor = floor_cos(best);
                        }
                    }
                }
            }
            keys[t] = best;
            keys[antipode] = best_antipode;
        }
    }
}
