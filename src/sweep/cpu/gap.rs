//! CPU twin of `shaders/gap.wgsl`: jump flooding for the targets far from every reached
//! axis, and each target's nearest cos (`sweep::cover` describes the stage).

use crate::sweep::cover::*;

impl CoverTables {
    /// Twin of `gap.wgsl`: jump flooding from the targets' keys; returns per target its
    /// nearest seed pixel + 1 (0: no axis anywhere). Only targets without a key (no
    /// axis within NEAR_DEG) take their neighbours' seeds; one with a key holds its own.
    pub fn flood(&self, keys: &[u32]) -> Vec<u32> {
        let mut current: Vec<u32> = keys
            .iter()
            .map(|&k| if k == 0 { 0 } else { (k & 0xffff) + 1 })
            .collect();
        let mut next = current.clone();
        for round in 0..JUMP_STEPS.len() {
            for (t, out) in next.iter_mut().enumerate() {
                *out = if keys[t] == 0 {
                    self.flood_one(round, t, &current)
                } else {
                    current[t]
                };
            }
            std::mem::swap(&mut current, &mut next);
        }
        current
    }

    fn flood_one(&self, round: usize, t: usize, current: &[u32]) -> u32 {
        let target = self.target(t as u32);
        let score = |seed: u32| self.seed(seed).map_or(-1.0, |c| c.dot(target).abs());
        let mut best = current[t];
        let mut best_score = score(best);
        let n = self.target_count();
        for q in 0..8 {
            let j = self.jumps[(round * n + t) * 8 + q] as usize;
            let s = score(current[j]);
            if s > best_score {
                best_score = s;
                best = current[j];
            }
        }
        best
    }

    /// Per target, the cos of the angle to the nearest reached axis: from its key where
    /// it has one, else from the flooded seed (0 where none).
    pub fn nearest_cos(&self, keys: &[u32], flooded: &[u32]) -> Vec<f32> {
        keys.iter()
            .zip(flooded)
            .enumerate()
            .map(|(t, (&k, &seed))| {
                let far = self
                    .seed(seed)
                    .map_or(0.0, |c| c.dot(self.target(t as u32)).abs());
                if k == 0 { far } else { key_cos(k) }
            })
            .collect()
    }
}
