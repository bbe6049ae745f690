//! CPU twin of `shaders/select.wgsl` (with the binning half of `shaders/solve.wgsl`):
//! per pixel the largest |ω| and the least energy per radian, and which sample won.

use crate::sweep::kernel_types::*;

/// One map a batch keeps per pixel and its winners: the largest word wins, and among
/// equal words the largest code 1 + 2·sample + sign.
pub struct WinnerMap<'a> {
    /// The map's words (|ω| bits, or energy keys).
    pub words: &'a mut [u32],
    /// Its winners.
    pub winner: &'a mut [u32],
}

impl WinnerMap<'_> {
    fn offer(&mut self, pixel: usize, word: u32, code: u32) {
        let (w, c) = (&mut self.words[pixel], &mut self.winner[pixel]);
        if word > *w || (word == *w && code > *c) {
            *w = word;
            *c = code;
        }
    }
}

/// Twin of `select.wgsl` (with the binning half of `solve.wgsl`): the largest |ω| per
/// pixel for ±axis and its winner, the least energy per radian and its winner — the
/// largest encoded sample among equal values. `samples[i]` is the sample index of
/// `evals[i]`.
pub fn select(
    nside: u32,
    evals: &[GpuEval],
    samples: &[u32],
    speed: &mut WinnerMap,
    energy: &mut WinnerMap,
) {
    for (eval, &sample) in evals.iter().zip(samples) {
        if eval.speed_rad_s <= 0.0 {
            continue;
        }
        let speed_bits = eval.speed_rad_s.to_bits();
        let key = energy_key(eval.energy_mj_per_rad);
        for (sign, pixel) in (0u32..).zip(eval.map_pixels(nside)) {
            let pixel = pixel as usize;
            let code = 1 + 2 * sample + sign;
            speed.offer(pixel, speed_bits, code);
            energy.offer(pixel, key, code);
        }
    }
}
