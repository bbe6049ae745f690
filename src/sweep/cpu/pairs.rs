//! CPU twin of `shaders/pairs.wgsl`: the orthogonality metric, the largest sin(angle)
//! between two reached axes.

use glam::Vec3;
use rayon::prelude::*;

use crate::sweep::kernel_types::*;

/// The orthogonality partners' spacing: every `pair_step`-th sample of a setup, the
/// first PAIR_PARTNERS of them (spread over all faces of the speed grid).
pub fn pair_step(samples_per_setup: u32) -> u32 {
    (samples_per_setup / PAIR_PARTNERS).max(1)
}

/// Twin of `pairs.wgsl`: the largest sin(angle) between a reached axis of the chunk and a
/// reached axis among the chunk's evaluations of the partner samples (p · pair_step for
/// p < PAIR_PARTNERS). `sample_offset` is the sample index of `evals[0]`.
pub fn pairs(evals: &[GpuEval], sample_offset: u32, samples_per_setup: u32) -> f32 {
    let step = pair_step(samples_per_setup);
    let partners: Vec<&GpuEval> = (0..PAIR_PARTNERS)
        .map(|p| p * step)
        .filter(|&s| s < samples_per_setup && s >= sample_offset)
        .filter_map(|s| evals.get((s - sample_offset) as usize))
        .collect();
    evals
        .par_iter()
        .filter(|e| e.speed_rad_s > 0.0)
        .map(|a| {
            let a_axis = Vec3::from_array(a.axis);
            let mut smallest_cos = 1.0f32;
            for b in &partners {
                if b.speed_rad_s > 0.0 {
                    smallest_cos = smallest_cos.min(a_axis.dot(Vec3::from_array(b.axis)).abs());
                }
            }
            (1.0 - smallest_cos * smallest_cos).max(0.0).sqrt()
        })
        .reduce(|| 0.0, f32::max)
}
