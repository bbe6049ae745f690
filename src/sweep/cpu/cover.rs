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
    /// (`shaders/cover_*.wgsl`), split as the GPU splits a chunk of these evaluations
    /// ([`GatherSplit::for_records`]); see [`gather_walk`](Self::gather_walk).
    pub fn gather_fold(&self, evals: &[GpuEval], keys: &mut [u32]) {
        let split = GatherSplit::for_records(2 * evals.len() as u64, self.walk_steps, true);
        self.gather_walk(evals, keys, split);
    }

    /// The gather with a given split: axes (a and −a, each with its own seed pixel and
    /// its negation's) into buckets by lookup pixel, laid out bucket after bucket; then
    /// per window of that layout and per pair of antipodal targets the lower one's tiles
    /// and their pixels walked, skipping tiles without an axis in the window, until a
    /// tile's or a pixel's least code exceeds the key's. A pixel's records are read by
    /// the split's lanes, each every lanes-th from its own first, each skipping an axis
    /// below its own key's [`floor_cos`] (it can raise neither key), and the lanes take
    /// the best of their keys after each pixel. Each axis x found keys the target with
    /// x's seed pixel and the antipode (−x, at the same distance from it) with −x's. The
    /// GPU runs the windows at once, the twin one after another: keys are maxima, so
    /// either gives the fold's keys (a test checks it for several splits).
    pub fn gather_walk(&self, evals: &[GpuEval], keys: &mut [u32], split: GatherSplit) {
        // (axis, its seed pixel, its negation's) bucket after bucket, and each bucket's
        // first (the scan of the counts, as cover_scan computes it).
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
        let mut first = Vec::with_capacity(buckets.len() + 1);
        first.push(0usize);
        for bucket in &buckets {
            first.push(first[first.len() - 1] + bucket.len());
        }
        let records: Vec<(Vec3, u32, u32)> = buckets.concat();
        let per_tile = (LOOKUP_NSIDE / TILE_NSIDE).pow(2) as usize;
        let lanes = 1usize << split.lane_bits;
        let window = split.window_records as usize;
        // The walk's bound (the shader's bound_of): the key's code, and without a key
        // 10°'s.
        let code_10deg = quantise(crate::sweep::coverage::coverage_cos()[2]);
        let bound = |key: u32| key_code(key).min(code_10deg);
        for &[t, antipode] in &self.gather_targets {
            let (t, antipode) = (t as usize, antipode as usize);
            let direction = self.target(t as u32);
            let (mut best, mut best_antipode) = (keys[t], keys[antipode]);
            for w in 0..split.windows as usize {
                // Records [from, to) of a span of buckets, within this window.
                let in_window =
                    |from: usize, to: usize| (from.max(w * window), to.min((w + 1) * window));
                for &[tile, least_code, pixels_first, pixels_end] in
                    &self.tiles[self.tile_offsets[t] as usize..self.tile_offsets[t + 1] as usize]
                {
                    if least_code > bound(best) {
                        break;
                    }
                    let tile = tile as usize;
                    let (from, to) =
                        in_window(first[tile * per_tile], first[(tile + 1) * per_tile]);
                    if to <= from {
                        continue;
                    }
                    for &[pixel, least_code] in
                        &self.gather[pixels_first as usize..pixels_end as usize]
                    {
                        if least_code > bound(best) {
                            break;
                        }
                        let (from, to) =
                            in_window(first[pixel as usize], first[pixel as usize + 1]);
                        let mut shared = best;
                        for lane in 0..lanes {
                            let mut lane_best = best;
                            let mut floor = floor_cos(lane_best);
                            for &(x, seed, seed_opposite) in
                                records[from.min(to)..to].iter().skip(lane).step_by(lanes)
                            {
                                let c = x.dot(direction);
                                if c >= floor {
                                    lane_best = lane_best.max(key(c, seed));
                                    best_antipode = best_antipode.max(key(c, seed_opposite));
                                    floor = floor_cos(lane_best);
                                }
                            }
                            shared = shared.max(lane_best);
                        }
                        best = shared;
                    }
                }
            }
            keys[t] = best;
            keys[antipode] = best_antipode;
        }
    }
}
