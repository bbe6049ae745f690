//! Coverage maps and metrics (MODEL.md §4): the batch a backend computes, the CPU twins of
//! `select.wgsl`, `pairs.wgsl` and `metrics.wgsl` (the metric stage's distances are in
//! [`super::cover`]), and the per-setup metrics both backends report.

use glam::Vec3;
use rayon::prelude::*;

use super::healpix::vec_to_pixel_nest;
use super::kernel_types::*;
use super::solve::evaluate;

/// Evaluations per chunk: the unit of GPU dispatch and of the pair search (orthogonality
/// is searched over pairs within a chunk; a setup of at most this many samples is one
/// chunk, so its search is exhaustive).
pub const EVALS_PER_CHUNK: u32 = 1 << 20;
/// Bytes a batch's coverage maps may take (speed bits, winners, unambiguous speed bits).
pub const MAP_BUDGET_BYTES: u64 = 32 << 20;
/// Bytes a batch's per-target nearest axes may take (best cos, axis, flooded axis).
pub const TARGET_BUDGET_BYTES: u64 = 32 << 20;
/// Bytes of per-target state per setup: the key (4) and two flooding buffers (4 + 4).
pub const TARGET_BYTES: u64 = 12;

/// cos of the coverage tolerances 2°, 5°, 10° in f32, shared with the shader.
pub fn coverage_cos() -> [f32; 3] {
    [2.0f32, 5.0, 10.0].map(|deg: f32| deg.to_radians().cos())
}

/// WGSL constants of the coverage tolerances.
pub fn wgsl_coverage_constants() -> String {
    let [c2, c5, c10] = coverage_cos();
    format!(
        "const COS_2DEG: f32 = {c2:e};\nconst COS_5DEG: f32 = {c5:e};\nconst COS_10DEG: f32 = {c10:e};\n"
    )
}

/// Everything a backend needs to compute one batch of setups.
#[derive(Clone, Debug)]
pub struct BatchInput {
    /// Parameters; the chunk fields (`eval_start`, `eval_count`) are set per chunk by the
    /// backend.
    pub params: GpuParams,
    /// The batch's setups (their `sample_start` / `ring_start` index the arrays below).
    pub setups: Vec<GpuSetup>,
    /// All samples of all setups.
    pub samples: Vec<GpuSample>,
    /// Max belt speed of every ring of every setup (mm/s).
    pub max_speeds_mm_s: Vec<f32>,
    /// The target grid and the metric stage's tables.
    pub cover: std::sync::Arc<super::cover::CoverTables>,
}

/// What a backend returns for a batch (the GPU reads back exactly this).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BatchOutput {
    /// Per setup × pixel: bits of the largest |ω| reached (0: not reached).
    pub map_speed_bits: Vec<u32>,
    /// Per setup × pixel: 1 + 2·sample + (1 if the axis is −ω of that sample), 0: none.
    pub map_winner: Vec<u32>,
    /// Per setup: [stalls, unconverged, max iterations, orthogonality bits, pure
    /// translations, fastest pure translation bits, ambiguous solves].
    pub stats: Vec<u32>,
    /// Twist mode, per setup × pixel: bits of the largest |v| (mm/s) with v̂ in the pixel;
    /// empty in rotation mode.
    pub translation_bits: Vec<u32>,
    /// Per setup reduction of targets and pixels.
    pub metrics: Vec<GpuMetrics>,
    /// Per setup × pixel: bits of the largest |ω| reached by an unambiguous solve (axes of
    /// equally good motions within AMBIGUOUS_SOLVE_DEG); 0: reached only through ambiguous
    /// solves, or not at all.
    pub unambiguous_speed_bits: Vec<u32>,
}

/// The largest batch (in setups) that fits the chunk and memory budgets.
pub fn batch_setups(samples_per_setup: u32, pixel_count: u32, target_count: u32) -> u32 {
    // The GPU pads each setup to whole workgroups (GpuParams::setup_stride).
    let stride = samples_per_setup.max(1).div_ceil(WORKGROUP_SIZE) * WORKGROUP_SIZE;
    let by_chunk = (EVALS_PER_CHUNK / stride).max(1);
    let by_map = (MAP_BUDGET_BYTES / (u64::from(pixel_count) * 12)).max(1) as u32;
    let by_targets = (TARGET_BUDGET_BYTES / (u64::from(target_count) * TARGET_BYTES)).max(1) as u32;
    by_chunk.min(by_map).min(by_targets).clamp(1, 65_535)
}

/// Twin of `select.wgsl` (with the binning half of `solve.wgsl`): the largest |ω| per
/// pixel for ±axis, and its winner — the largest encoded sample among equal maxima.
pub fn select(
    nside: u32,
    evals: &[GpuEval],
    sample_offset: u32,
    bits: &mut [u32],
    winner: &mut [u32],
) {
    for (i, eval) in evals.iter().enumerate() {
        if eval.speed_rad_s <= 0.0 {
            continue;
        }
        let axis = Vec3::from_array(eval.axis);
        let value = eval.speed_rad_s.to_bits();
        let sample = sample_offset + i as u32;
        for (sign, direction) in [(0u32, axis), (1u32, -axis)] {
            let pixel = vec_to_pixel_nest(nside, direction) as usize;
            let code = 1 + 2 * sample + sign;
            if value > bits[pixel] || (value == bits[pixel] && code > winner[pixel]) {
                bits[pixel] = value;
                winner[pixel] = code;
            }
        }
    }
}

/// Twin of `pairs.wgsl`: the largest sin(angle) between a reached axis of the chunk and a
/// reached axis among the chunk's evaluations of samples below PAIR_PARTNERS.
/// `sample_offset` is the sample index of `evals[0]`.
pub fn pairs(evals: &[GpuEval], sample_offset: u32) -> f32 {
    let partners =
        &evals[..(PAIR_PARTNERS.saturating_sub(sample_offset) as usize).min(evals.len())];
    evals
        .par_iter()
        .filter(|e| e.speed_rad_s > 0.0)
        .map(|a| {
            let a_axis = Vec3::from_array(a.axis);
            let mut smallest_cos = 1.0f32;
            for b in partners {
                if b.speed_rad_s > 0.0 {
                    smallest_cos = smallest_cos.min(a_axis.dot(Vec3::from_array(b.axis)).abs());
                }
            }
            (1.0 - smallest_cos * smallest_cos).max(0.0).sqrt()
        })
        .reduce(|| 0.0, f32::max)
}

/// Twin of `metrics.wgsl`: coverage counts from the targets' keys (exact up to NEAR_DEG,
/// [`super::cover`]), the worst target from their nearest cos, and extremes over the
/// pixels of one setup.
pub fn metrics(keys: &[u32], nearest_cos: &[f32], map_bits: &[u32]) -> GpuMetrics {
    use super::cover::{key_within, quantise};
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

/// One setup's share of a [`BatchOutput`]: map bits, winners, stats, metrics.
type SetupOutput = (Vec<u32>, Vec<u32>, [u32; 7], GpuMetrics, Vec<u32>, Vec<u32>);

/// Twin of `record_translation` in solve.wgsl: bins ±v̂ by |v| into the translation map
/// and counts pure translations (|ω| max|q| ≤ PURE_TRANSLATION_REL |v|, |v| at least the
/// floor stall_rel · max belt speed).
pub fn record_translation(
    setup: &GpuSetup,
    omega_rad_s: Vec3,
    velocity_mm_s: Vec3,
    nside: u32,
    map: &mut [u32],
    stats: &mut [u32; 7],
) {
    let speed = velocity_mm_s.length();
    let floor = setup.stall_rad_s * setup.max_radius_mm;
    if speed < floor || speed == 0.0 {
        return;
    }
    let bits = speed.to_bits();
    let direction = velocity_mm_s / speed;
    for d in [direction, -direction] {
        let pixel = vec_to_pixel_nest(nside, d) as usize;
        map[pixel] = map[pixel].max(bits);
    }
    if omega_rad_s.length() * setup.max_radius_mm <= PURE_TRANSLATION_REL * speed {
        stats[4] += 1;
        stats[5] = stats[5].max(bits);
    }
}

/// Evaluations between two polls of the cancel flag in the CPU twin (tens of
/// milliseconds of work).
pub const CPU_POLL_EVALS: u32 = 1 << 14;

/// The CPU twin of a whole batch: solve, select, targets, pairs and metrics per setup,
/// chunked exactly like the GPU (rayon over setups and samples).
pub fn run_batch_cpu(input: &BatchInput) -> BatchOutput {
    let never = std::sync::atomic::AtomicBool::new(false);
    run_batch_cpu_until(input, &never).unwrap_or_default()
}

/// [`run_batch_cpu`], polling `cancel` every [`CPU_POLL_EVALS`] evaluations of a setup:
/// `None` when it was set.
pub fn run_batch_cpu_until(
    input: &BatchInput,
    cancel: &std::sync::atomic::AtomicBool,
) -> Option<BatchOutput> {
    let cancelled = || cancel.load(std::sync::atomic::Ordering::Relaxed);
    let pixels = input.params.pixel_count as usize;
    let n = input.params.samples_per_setup;
    let per_setup: Vec<SetupOutput> = input
        .setups
        .par_iter()
        .map(|setup| {
            let samples = &input.samples
                [setup.sample_start as usize..(setup.sample_start + setup.sample_count) as usize];
            let max_speeds = &input.max_speeds_mm_s
                [setup.ring_start as usize..(setup.ring_start + setup.ring_count) as usize];
            let mut bits = vec![0u32; pixels];
            let mut winner = vec![0u32; pixels];
            let targets = input.cover.target_count();
            let mut keys = vec![0u32; targets];
            let mut stats = [0u32; 7];
            let mut unambiguous = vec![0u32; pixels];
            let twist = input.params.free_count > 0;
            let mut translation = if twist {
                vec![0u32; pixels]
            } else {
                Vec::new()
            };
            let mut orthogonality = 0.0f32;
            let mut offset = 0;
            while offset < n {
                let count = EVALS_PER_CHUNK.min(n - offset);
                let mut results: Vec<(GpuEval, super::solve::SolveOutcome)> =
                    Vec::with_capacity(count as usize);
                let mut piece = offset;
                while piece < offset + count {
                    if cancelled() {
                        return None;
                    }
                    let end = (piece + CPU_POLL_EVALS).min(offset + count);
                    results.par_extend(
                        (piece..end).into_par_iter().map(|sample| {
                            evaluate(&input.params, setup, samples, max_speeds, sample)
                        }),
                    );
                    piece = end;
                }
                let evals: Vec<GpuEval> = results.iter().map(|(e, _)| *e).collect();
                for (eval, outcome) in &results {
                    stats[0] += u32::from(eval.speed_rad_s == 0.0);
                    stats[1] += u32::from(!outcome.converged);
                    stats[2] = stats[2].max(outcome.iterations);
                    let ambiguous = outcome.ambiguity_deg > AMBIGUOUS_SOLVE_DEG;
                    stats[6] += u32::from(ambiguous);
                    if !ambiguous && eval.speed_rad_s > 0.0 {
                        let axis = Vec3::from_array(eval.axis);
                        let bits = eval.speed_rad_s.to_bits();
                        for direction in [axis, -axis] {
                            let pixel = vec_to_pixel_nest(input.params.nside, direction) as usize;
                            unambiguous[pixel] = unambiguous[pixel].max(bits);
                        }
                    }
                    if twist {
                        let nside = input.params.nside;
                        record_translation(
                            setup,
                            outcome.omega_rad_s,
                            outcome.velocity_mm_s,
                            nside,
                            &mut translation,
                            &mut stats,
                        );
                    }
                }
                select(input.params.nside, &evals, offset, &mut bits, &mut winner);
                input.cover.fold(&evals, &mut keys);
                orthogonality = orthogonality.max(pairs(&evals, offset));
                offset += count;
            }
            stats[3] = orthogonality.to_bits();
            let flooded = input.cover.flood(&keys);
            let nearest = input.cover.nearest_cos(&keys, &flooded);
            let m = metrics(&keys, &nearest, &bits);
            Some((bits, winner, stats, m, translation, unambiguous))
        })
        .collect::<Option<Vec<_>>>()?;
    let mut out = BatchOutput::default();
    for (bits, winner, stats, m, translation, unambiguous) in per_setup {
        out.unambiguous_speed_bits.extend(unambiguous);
        out.map_speed_bits.extend(bits);
        out.map_winner.extend(winner);
        out.stats.extend(stats);
        out.metrics.push(m);
        out.translation_bits.extend(translation);
    }
    Some(out)
}

/// The metrics of one setup (MODEL.md §4), as written to summary.json / summary.csv.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SetupMetrics {
    /// Fraction of the sphere's area within 2° of a reachable axis.
    pub coverage_2deg: f64,
    /// Within 5°.
    pub coverage_5deg: f64,
    /// Within 10°.
    pub coverage_10deg: f64,
    /// Largest angle from any axis to the nearest reachable one (degrees); `None` when
    /// nothing is reachable.
    pub max_gap_deg: Option<f64>,
    /// Max over reachable pairs of sin(angle between them); 1: two orthogonal axes exist
    /// (pairs with one member among the first PAIR_PARTNERS samples).
    pub orthogonality: f64,
    /// Largest angular speed over the map (rad/s).
    pub axis_speed_max_rad_s: f64,
    /// Mean over reached pixels of their largest angular speed (rad/s).
    pub axis_speed_mean_rad_s: f64,
    /// Fraction of speed samples that produced no rotation (|ω| below the stall floor).
    pub stall_fraction: f64,
    /// Fraction of solves that hit the iteration cap.
    pub unconverged_fraction: f64,
    /// Most iterations any solve took.
    pub max_iterations: u32,
    /// Coverage-map pixels reached.
    pub reached_pixels: u32,
    /// Share of solves whose equilibrium is not unique: the axes of equally good motions
    /// span more than 1° (MODEL.md §2, "Uniqueness"; the reported axis is the middle).
    pub ambiguous_fraction: f64,
    /// Reached pixels that only ambiguous solves reach.
    pub ambiguous_only_pixels: u32,
    /// Twist mode: translation results (`None` in rotation mode).
    pub translation: Option<TranslationMetrics>,
}

/// Twist-mode results of a setup (MODEL.md §6).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TranslationMetrics {
    /// Share of speed samples that translate without turning (|ω| max|q| ≤ 5 % of |v|,
    /// |v| at least stall_rel · max belt speed).
    pub pure_translation_fraction: f64,
    /// Fastest pure translation (mm/s), 0 if none.
    pub pure_translation_speed_max_mm_s: f64,
    /// Fastest translation of any sample (mm/s).
    pub translation_speed_max_mm_s: f64,
    /// Translation-direction pixels reached (of the coverage grid).
    pub translation_pixels: u32,
}

impl SetupMetrics {
    /// Final metrics from a backend's per-setup reduction.
    pub fn from_reduction(m: &GpuMetrics, stats: &[u32], samples: u32, targets: u32) -> Self {
        let t = f64::from(targets.max(1));
        let n = f64::from(samples.max(1));
        let reached = m.reached_pixels > 0;
        Self {
            coverage_2deg: f64::from(m.targets_within_2deg) / t,
            coverage_5deg: f64::from(m.targets_within_5deg) / t,
            coverage_10deg: f64::from(m.targets_within_10deg) / t,
            max_gap_deg: reached.then(|| {
                f64::from(m.worst_target_cos)
                    .clamp(0.0, 1.0)
                    .acos()
                    .to_degrees()
            }),
            orthogonality: f64::from(f32::from_bits(stats[3])),
            axis_speed_max_rad_s: f64::from(m.speed_max_rad_s),
            axis_speed_mean_rad_s: if reached {
                f64::from(m.speed_sum_rad_s) / f64::from(m.reached_pixels)
            } else {
                0.0
            },
            stall_fraction: f64::from(stats[0]) / n,
            unconverged_fraction: f64::from(stats[1]) / n,
            max_iterations: stats[2],
            reached_pixels: m.reached_pixels,
            ambiguous_fraction: f64::from(stats[6]) / n,
            ambiguous_only_pixels: 0,
            translation: None,
        }
    }
}
