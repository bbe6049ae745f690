//! Coverage maps and metrics (MODEL.md §4): the batch a backend computes and the per-setup
//! metrics both backends report. The CPU twins of the kernels are in [`super::cpu`].

use super::kernel_types::*;

/// Evaluations per chunk: the unit of GPU dispatch and of the pair search (orthogonality
/// is searched over pairs within a chunk; a setup of at most this many samples is one
/// chunk, so its search is exhaustive).
pub const EVALS_PER_CHUNK: u32 = 1 << 20;
/// Level-0 evaluations of a batch, in chunks (at most: a batch also fits the map and
/// target budgets).
pub const BATCH_CHUNKS: u32 = 2;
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
    /// Per setup: its counters.
    pub stats: Vec<SetupCounters>,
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
    /// Refinement levels run after level 0 (`refine_levels` in the summary).
    #[serde(rename = "refine_levels")]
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

/// Neighbours whose axes are more than FAN_FACTOR × `[coverage] refine_deg` apart are a
/// fan the level has not resolved: ω passes near zero between them and the axes around
/// that near-stall sweep a wide arc at small |ω|, which the levels only reach once their
/// cells are small enough. Such a level is never calm, however little it changed the
/// metrics (measured: stopping at two calm levels with fans left under-reported
/// coverage_5deg by 0.011 to 0.018 on the skew layout, cube-precision and tube-power).
pub const FAN_FACTOR: f64 = 4.0;

/// What decides a setup's refinement, from the batch parameters and the preset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineRule {
    /// `[coverage] tolerance`.
    pub tolerance: f64,
    /// `[coverage] gap_tolerance_deg`.
    pub gap_tolerance_deg: f64,
    /// Most samples per setup, every level included.
    pub budget: u32,
    /// Most bytes of one pass of a level's list on the GPU ([`LIST_ENTRY_BYTES`] per
    /// sample, and the warm store; the setups that do not fit wait for the next pass):
    /// [`LIST_BUDGET_BYTES`].
    pub list_budget_bytes: u64,
}

impl RefineRule {
    /// No refinement.
    pub const NONE: Self = Self {
        tolerance: 1.0,
        gap_tolerance_deg: 180.0,
        budget: 0,
        list_budget_bytes: LIST_BUDGET_BYTES,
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

/// The largest batch (in setups) that fits the chunk and memory budgets. (A refinement
/// level's list is kept within [`LIST_BUDGET_BYTES`] by deferring setups to a later
/// pass of the level, so it does not limit the batch.)
pub fn batch_setups(samples_per_setup: u32, pixel_count: u32, target_count: u32) -> u32 {
    // The GPU pads each setup to whole workgroups (GpuParams::setup_stride). Two chunks'
    // worth of level-0 evaluations: each refinement pass has a fixed cost (its lists, a
    // synchronisation, the gap flooding's dispatches), so fewer, fuller passes are faster
    // (the bundled tilt sweep's 19 setups in one batch: 7 passes, not 2 × 7).
    let stride = samples_per_setup.max(1).div_ceil(WORKGROUP_SIZE) * WORKGROUP_SIZE;
    let by_chunk = (BATCH_CHUNKS * EVALS_PER_CHUNK / stride).max(1);
    let by_map = (MAP_BUDGET_BYTES / (u64::from(pixel_count) * MAP_BYTES_PER_PIXEL)).max(1) as u32;
    let by_targets = (TARGET_BUDGET_BYTES / (u64::from(target_count) * TARGET_BYTES)).max(1) as u32;
    // The GPU's cover buckets: BUCKET_ROW words per setup of a chunk.
    let by_buckets =
        (TARGET_BUDGET_BYTES / (u64::from(super::cover::BUCKET_ROW) * 4)).max(1) as u32;
    by_chunk
        .min(by_map)
        .min(by_targets)
        .min(by_buckets)
        .clamp(1, 65_535)
}

/// Bytes a refinement level's list may take on the GPU ([`LIST_ENTRY_BYTES`] per sample):
/// the setups whose lists do not fit wait for the next pass of the level.
pub const LIST_BUDGET_BYTES: u64 = 64 << 20;

/// Bytes a refinement level's list takes per sample on the GPU: (setup, sample, parent)
/// for the solve (12) and (setup, sample) as texels for the kernels after it (8). With the
/// warm start the pass's warm store adds 16 per sample and per parent (the last levels'
/// ω of the pass's setups).
pub const LIST_ENTRY_BYTES: u64 = 20;

/// The metrics of one setup (MODEL.md §4), as written to summary.json / summary.csv (in
/// this order; the refinement's fields flattened in, the translation results at the end
/// of the row, after the detour columns: `output::SummaryRow`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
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
    /// How the speed grid was refined for these metrics.
    #[serde(flatten)]
    pub refinement: Refinement,
    /// Mean over reached pixels of the least frictional energy per radian that turns the
    /// object about the pixel's axis (mJ/rad, MODEL.md §8); `None` when nothing is reached.
    pub energy_per_rad_mean_mj: Option<f64>,
    /// The median of the same.
    pub energy_per_rad_median_mj: Option<f64>,
    /// Twist mode: translation results (`None` in rotation mode; written by
    /// `output::SummaryRow` after the detour columns).
    #[serde(skip)]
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
    pub fn from_reduction(
        m: &GpuMetrics,
        stats: &SetupCounters,
        samples: u32,
        targets: u32,
    ) -> Self {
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
            orthogonality: f64::from(f32::from_bits(stats.orthogonality_bits)),
            axis_speed_max_rad_s: f64::from(m.speed_max_rad_s),
            axis_speed_mean_rad_s: if reached {
                f64::from(m.speed_sum_rad_s) / f64::from(m.reached_pixels)
            } else {
                0.0
            },
            stall_fraction: f64::from(stats.stalled) / n,
            unconverged_fraction: f64::from(stats.unconverged) / n,
            max_iterations: stats.max_iterations,
            reached_pixels: m.reached_pixels,
            ambiguous_fraction: f64::from(stats.ambiguous) / n,
            ambiguous_only_pixels: 0,
            energy_per_rad_mean_mj: None,
            energy_per_rad_median_mj: None,
            translation: None,
            refinement: Refinement::default(),
        }
    }
}
