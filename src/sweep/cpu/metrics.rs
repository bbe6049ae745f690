//! CPU twin of `shaders/metrics.wgsl`: one setup's coverage counts, worst target and map
//! extremes.

use crate::sweep::coverage::coverage_cos;
use crate::sweep::kernel_types::*;

/// Twin of `metrics.wgsl`: coverage counts from the targets' keys (exact up to NEAR_DEG,
/// [`crate::sweep::cover`]), the worst target from their nearest cos, and extremes over the
/// pixels of one setup.
pub fn metrics(keys: &[u32], nearest_cos: &[f32], map_bits: &[u32]) -> GpuMetrics {
    use crate::sweep::cover::{key_within, quantise};
    let [c2, c5, c10] = coverage_cos().map(quantise);
    let mut m = GpuMetrics {
        worst_target_cos: 1.0,
        ..Default::default()
    };
    for (&key, &nearest) in keys.iter().zip(nearest_cos) {
        m.targets_within_2deg += u32::from(key_within(key, c2));
        m.targets_within_5deg += u32::from(key_within(key, c5));
        m.targets_within_10deg += u32::from(key_within(key, c10));
        m.worst_target_cos = m.worst_target_cos.min(nearest);
    }
    for &bits in map_bits {
        if bits > 0 {
            let speed = f32::from_bits(bits);
            m.reached_pixels += 1;
            m.speed_max_rad_s = m.speed_max_rad_s.max(speed);
            m.speed_sum_rad_s += speed;
        }
    }
    m
}
