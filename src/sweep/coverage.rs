//! Coverage maps and metrics (MODEL.md §4): the batch a backend computes, the CPU twins of
//! `select.wgsl`, `pairs.wgsl` and `metrics.wgsl` (the metric stage's distances are in
//! [`super::cover`]), and the per-setup metrics both backends report.

use glam::Vec3;
use rayon::prelude::*;

use super::kernel_types::*;
use super::solve::evaluate;
use crate::healpix::vec_to_pixel_nest;

/// Evaluations per chunk: the unit of GPU dispatch and of the pair search (orthogonality
/// is searched over pairs within a chunk; a setup of at most this many samples is one
/// chunk, so its search is exhaustive).
pub const EVALS_PER_CHUNK: u32 = 1 << 20;
/// Bytes a batch's coverage maps may take.
pub const MAP_BUDGET_BYTES: u64 = 32 << 20;
/// Map bytes per pixel of a setup: speed bits and winner, unambiguous speed bits, energy
/// key and winner.
pub const MAP_BYTES_PER_PIXEL: u64 = 20;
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
    /// When refinement of the speed grid stops.
    pub refine: RefineRule,
}

impl BatchInput {
    /// The batch's speed grid (`None`: random samples, no refinement). Every setup of a
    /// batch has the same ring count.
    pub fn grid(&self) -> Option<super::speed_grid::SpeedGrid> {
        let rings = self.setups.first()?.ring_count;
        (self.params.grid_m > 0).then_some(super::speed_grid::SpeedGrid {
            rings,
            m: self.params.grid_m,
            max_level: self.params.grid_max_level,
        })
    }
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
    /// Per setup × pixel: the least energy per radian over the solves reaching the pixel,
    /// as [`energy_key`] words (0: not reached).
    pub energy_keys: Vec<u32>,
    /// Per setup × pixel: the winner of the energy map, coded as `map_winner`.
    pub energy_winner: Vec<u32>,
    /// Per setup: how the speed grid was refined.
    pub refinement: Vec<Refinement>,
}

/// How far one setup's speed grid was refined, and why it stopped.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Refinement {
    /// Speed samples solved, every level included.
    pub speed_samples_used: u32,
    /// Refinement levels run after level 0.
    pub levels: u32,
    /// The last CALM_LEVELS levels each changed coverage_5deg and coverage_10deg by less
    /// than `[coverage] tolerance` and max_gap_deg by less than `gap_tolerance_deg`, or no
    /// cell was left to refine. False: stopped at the deepest level or the sample budget.
    pub converged: bool,
    /// The last level's largest change of coverage_5deg or coverage_10deg (0 without
    /// refinement).
    pub coverage_change: f64,
    /// The last level's change of max_gap_deg (degrees).
    pub max_gap_change_deg: f64,
}

/// Refinement stops after this many consecutive levels that each changed the metrics by
/// less than the tolerance: one calm level can come before a level that finds new ground
/// (a small set of speed directions that sweeps a wide set of axes).
pub const CALM_LEVELS: u32 = 2;

/// What decides a setup's refinement, from the batch parameters and the preset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineRule {
    /// `[coverage] tolerance`.
    pub tolerance: f64,
    /// `[coverage] gap_tolerance_deg`.
    pub gap_tolerance_deg: f64,
    /// Most samples per setup, every level included.
    pub budget: u32,
}

impl RefineRule {
    /// No refinement.
    pub const NONE: Self = Self {
        tolerance: 1.0,
        gap_tolerance_deg: 180.0,
        budget: 0,
    };

    /// Whether going from `before` to `after` (coverage_5deg, coverage_10deg, max_gap_deg)
    /// has converged; returns (converged, coverage change, gap change).
    pub fn converged(&self, before: [f64; 3], after: [f64; 3]) -> (bool, f64, f64) {
        let coverage = (after[0] - before[0])
            .abs()
            .max((after[1] - before[1]).abs());
        let gap = (after[2] - before[2]).abs();
        (
            coverage < self.tolerance && gap < self.gap_tolerance_deg,
            coverage,
            gap,
        )
    }
}

/// coverage_5deg, coverage_10deg and max_gap_deg (90 when nothing turns) of a reduction.
pub fn convergence_metrics(m: &GpuMetrics, targets: u32) -> [f64; 3] {
    let t = f64::from(targets.max(1));
    let gap = if m.reached_pixels > 0 {
        f64::from(m.worst_target_cos)
            .clamp(0.0, 1.0)
            .acos()
            .to_degrees()
    } else {
        90.0
    };
    [
        f64::from(m.targets_within_5deg) / t,
        f64::from(m.targets_within_10deg) / t,
        gap,
    ]
}

/// The largest batch (in setups) that fits the chunk and memory budgets.
pub fn batch_setups(
    samples_per_setup: u32,
    pixel_count: u32,
    target_count: u32,
    refine_budget: u32,
) -> u32 {
    // The GPU pads each setup to whole workgroups (GpuParams::setup_stride).
    let stride = samples_per_setup.max(1).div_ceil(WORKGROUP_SIZE) * WORKGROUP_SIZE;
    let by_chunk = (EVALS_PER_CHUNK / stride).max(1);
    let by_map = (MAP_BUDGET_BYTES / (u64::from(pixel_count) * MAP_BYTES_PER_PIXEL)).max(1) as u32;
    let by_targets = (TARGET_BUDGET_BYTES / (u64::from(target_count) * TARGET_BYTES)).max(1) as u32;
    // A refinement level's list holds at most refine_budget samples per setup, 8 bytes
    // each.
    let by_list = (LIST_BUDGET_BYTES / (u64::from(refine_budget.max(1)) * 8)).max(1) as u32;
    by_chunk
        .min(by_map)
        .min(by_targets)
        .min(by_list)
        .clamp(1, 65_535)
}

/// Bytes a batch's refinement list may take.
pub const LIST_BUDGET_BYTES: u64 = 64 << 20;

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
        let axis = Vec3::from_array(eval.axis);
        let speed_bits = eval.speed_rad_s.to_bits();
        let key = energy_key(eval.energy_mj_per_rad);
        for (sign, direction) in [(0u32, axis), (1u32, -axis)] {
            let pixel = vec_to_pixel_nest(nside, direction) as usize;
            let code = 1 + 2 * sample + sign;
            speed.offer(pixel, speed_bits, code);
            energy.offer(pixel, key, code);
        }
    }
}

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

/// The CPU twin of a whole batch: solve, select, cover, pairs, refinement and metrics per
/// setup, as the GPU does them (rayon over setups and samples).
pub fn run_batch_cpu(input: &BatchInput) -> BatchOutput {
    let never = std::sync::atomic::AtomicBool::new(false);
    run_batch_cpu_until(input, &never).unwrap_or_default()
}

/// One setup's accumulating results in the CPU twin.
struct SetupState {
    bits: Vec<u32>,
    winner: Vec<u32>,
    keys: Vec<u32>,
    stats: [u32; 7],
    unambiguous: Vec<u32>,
    translation: Vec<u32>,
    energy_keys: Vec<u32>,
    energy_winner: Vec<u32>,
}

impl SetupState {
    fn new(input: &BatchInput) -> Self {
        let pixels = input.params.pixel_count as usize;
        Self {
            bits: vec![0; pixels],
            winner: vec![0; pixels],
            keys: vec![0; input.cover.target_count()],
            stats: [0; 7],
            unambiguous: vec![0; pixels],
            energy_keys: vec![0; pixels],
            energy_winner: vec![0; pixels],
            translation: if input.params.free_count > 0 {
                vec![0; pixels]
            } else {
                Vec::new()
            },
        }
    }

    /// Folds solved samples (`samples[i]` solved as `results[i]`) into the maps, keys and
    /// counters: the binning of solve.wgsl, select.wgsl and cover.wgsl.
    fn fold(
        &mut self,
        input: &BatchInput,
        setup: &GpuSetup,
        samples: &[u32],
        results: &[(GpuEval, super::solve::SolveOutcome)],
    ) -> Vec<GpuEval> {
        let nside = input.params.nside;
        for (eval, outcome) in results {
            self.stats[0] += u32::from(eval.speed_rad_s == 0.0);
            self.stats[1] += u32::from(!outcome.converged);
            self.stats[2] = self.stats[2].max(outcome.iterations);
            let ambiguous = outcome.ambiguity_deg > AMBIGUOUS_SOLVE_DEG;
            self.stats[6] += u32::from(ambiguous);
            if !ambiguous && eval.speed_rad_s > 0.0 {
                let axis = Vec3::from_array(eval.axis);
                let bits = eval.speed_rad_s.to_bits();
                for direction in [axis, -axis] {
                    let pixel = vec_to_pixel_nest(nside, direction) as usize;
                    self.unambiguous[pixel] = self.unambiguous[pixel].max(bits);
                }
            }
            if input.params.free_count > 0 {
                record_translation(
                    setup,
                    outcome.omega_rad_s,
                    outcome.velocity_mm_s,
                    nside,
                    &mut self.translation,
                    &mut self.stats,
                );
            }
        }
        let evals: Vec<GpuEval> = results.iter().map(|(e, _)| *e).collect();
        select(
            nside,
            &evals,
            samples,
            &mut WinnerMap {
                words: &mut self.bits,
                winner: &mut self.winner,
            },
            &mut WinnerMap {
                words: &mut self.energy_keys,
                winner: &mut self.energy_winner,
            },
        );
        input.cover.fold(&evals, &mut self.keys);
        evals
    }

    /// The metric reduction now (the gap flooded afresh).
    fn metrics(&self, input: &BatchInput) -> GpuMetrics {
        let flooded = input.cover.flood(&self.keys);
        let nearest = input.cover.nearest_cos(&self.keys, &flooded);
        metrics(&self.keys, &nearest, &self.bits)
    }
}

/// Solves `samples` of `setup` (rayon), polling `cancel` every CPU_POLL_EVALS.
fn solve_samples(
    input: &BatchInput,
    setup: &GpuSetup,
    samples: &[u32],
    cancel: &std::sync::atomic::AtomicBool,
) -> Option<Vec<(GpuEval, super::solve::SolveOutcome)>> {
    let contact = &input.samples
        [setup.sample_start as usize..(setup.sample_start + setup.sample_count) as usize];
    let max_speeds = &input.max_speeds_mm_s
        [setup.ring_start as usize..(setup.ring_start + setup.ring_count) as usize];
    let mut results = Vec::with_capacity(samples.len());
    for piece in samples.chunks(CPU_POLL_EVALS as usize) {
        if cancel.load(std::sync::atomic::Ordering::Relaxed) {
            return None;
        }
        results.par_extend(
            piece
                .par_iter()
                .map(|&sample| evaluate(&input.params, setup, contact, max_speeds, sample)),
        );
    }
    Some(results)
}

/// The children of the flagged samples, in order (the refinement list of one setup).
pub fn refinement_list(
    grid: &super::speed_grid::SpeedGrid,
    samples: &[u32],
    flags: &[bool],
) -> Vec<u32> {
    samples
        .iter()
        .zip(flags)
        .filter(|(_, flagged)| **flagged)
        .filter_map(|(&s, _)| grid.children(s))
        .flatten()
        .collect()
}

/// [`run_batch_cpu`], polling `cancel` every [`CPU_POLL_EVALS`] evaluations of a setup:
/// `None` when it was set.
pub fn run_batch_cpu_until(
    input: &BatchInput,
    cancel: &std::sync::atomic::AtomicBool,
) -> Option<BatchOutput> {
    let n = input.params.samples_per_setup;
    let grid = input.grid();
    let rule = input.refine;
    let targets = input.cover.target_count() as u32;
    let per_setup: Vec<(SetupState, GpuMetrics, Refinement)> = input
        .setups
        .par_iter()
        .map(|setup| {
            let mut state = SetupState::new(input);
            // Level 0, in chunks as the GPU cuts it (orthogonality pairs within a chunk).
            let mut level0 = Vec::with_capacity(n as usize);
            let mut orthogonality = 0.0f32;
            let mut offset = 0;
            while offset < n {
                let count = EVALS_PER_CHUNK.min(n - offset);
                let samples: Vec<u32> = (offset..offset + count).collect();
                let results = solve_samples(input, setup, &samples, cancel)?;
                let evals = state.fold(input, setup, &samples, &results);
                orthogonality = orthogonality.max(pairs(&evals, offset, n));
                level0.extend(evals);
                offset += count;
            }
            state.stats[3] = orthogonality.to_bits();
            let mut m = state.metrics(input);
            let mut refinement = Refinement {
                speed_samples_used: n,
                converged: true,
                ..Default::default()
            };
            if let Some(grid) = grid.filter(|_| rule.budget > n) {
                let refine_cos = input.params.refine_cos;
                let mut samples: Vec<u32> = (0..n).collect();
                let mut flags = super::speed_grid::level0_flags(&grid, &level0, refine_cos);
                let mut calm = 0;
                loop {
                    let list = refinement_list(&grid, &samples, &flags);
                    if list.is_empty() {
                        // Nothing left to refine, unless flagged cells are at the deepest
                        // level.
                        refinement.converged = !flags.contains(&true);
                        break;
                    }
                    if refinement.speed_samples_used as usize + list.len() > rule.budget as usize {
                        refinement.converged = false;
                        break;
                    }
                    let results = solve_samples(input, setup, &list, cancel)?;
                    let evals = state.fold(input, setup, &list, &results);
                    refinement.speed_samples_used += list.len() as u32;
                    refinement.levels += 1;
                    let before = convergence_metrics(&m, targets);
                    m = state.metrics(input);
                    let (done, coverage, gap) =
                        rule.converged(before, convergence_metrics(&m, targets));
                    refinement.coverage_change = coverage;
                    refinement.max_gap_change_deg = gap;
                    calm = if done { calm + 1 } else { 0 };
                    refinement.converged = calm >= CALM_LEVELS;
                    if refinement.converged {
                        break;
                    }
                    flags = super::speed_grid::sibling_flags(&grid, &evals, refine_cos);
                    samples = list;
                }
            }
            Some((state, m, refinement))
        })
        .collect::<Option<Vec<_>>>()?;
    let mut out = BatchOutput::default();
    for (state, m, refinement) in per_setup {
        out.unambiguous_speed_bits.extend(state.unambiguous);
        out.map_speed_bits.extend(state.bits);
        out.map_winner.extend(state.winner);
        out.energy_keys.extend(state.energy_keys);
        out.energy_winner.extend(state.energy_winner);
        out.stats.extend(state.stats);
        out.metrics.push(m);
        out.translation_bits.extend(state.translation);
        out.refinement.push(refinement);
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
    /// Mean over reached pixels of the least frictional energy per radian that turns the
    /// object about the pixel's axis (mJ/rad, MODEL.md §8); `None` when nothing is reached.
    pub energy_per_rad_mean_mj: Option<f64>,
    /// The median of the same.
    pub energy_per_rad_median_mj: Option<f64>,
    /// Twist mode: translation results (`None` in rotation mode).
    pub translation: Option<TranslationMetrics>,
    /// How the speed grid was refined for these metrics.
    pub refinement: Refinement,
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

/// Mean and median of the energies per radian of the reached pixels (NaN: not reached);
/// `None` when no pixel is reached. The median of an even count is the mean of the two
/// middle values.
pub fn energy_statistics(energy_mj_per_rad: &[f32]) -> (Option<f64>, Option<f64>) {
    let mut reached: Vec<f64> = energy_mj_per_rad
        .iter()
        .filter(|e| !e.is_nan())
        .map(|&e| f64::from(e))
        .collect();
    if reached.is_empty() {
        return (None, None);
    }
    let mean = reached.iter().sum::<f64>() / reached.len() as f64;
    let (count, half) = (reached.len(), reached.len() / 2);
    let (below, &mut upper, _) = reached.select_nth_unstable_by(half, f64::total_cmp);
    let median = if count % 2 == 1 {
        upper
    } else {
        let lower = below.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lower + upper)
    };
    (Some(mean), Some(median))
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
            energy_per_rad_mean_mj: None,
            energy_per_rad_median_mj: None,
            translation: None,
            refinement: Refinement::default(),
        }
    }
}
