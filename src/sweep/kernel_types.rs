//! Structs and constants shared by the WGSL kernels and their CPU twins.
//! Keep in sync with `shaders/common.wgsl` (same names, same field order, same values;
//! the shader's constants are generated from [`wgsl_constants`], so they cannot drift).

use bytemuck::{Pod, Zeroable};
use glam::DVec3;

use crate::model::Layout;
use crate::model::linalg::{skew, tangent_projector};

/// Invocations per workgroup of every 1-D kernel.
pub const WORKGROUP_SIZE: u32 = 64;
/// Most rings per setup.
pub const MAX_RINGS: usize = 16;
/// Most contact samples per setup (rings × patch samples).
pub const MAX_SAMPLES_PER_SETUP: usize = 128;
/// Newton iteration cap of the f32 dissipation solve.
pub const DISSIPATION_MAX_ITERATIONS: u32 = 48;
/// Most speed samples per setup for which a refinement level's solves start warm, from
/// their parents' ω ([`GpuParams::warm_start`]): the level-0 warm store holds 16 bytes per
/// evaluation of a batch, at most max(EVALS_PER_CHUNK, this) evaluations (64 MiB).
pub const WARM_START_MAX_SAMPLES: u32 = 1 << 22;
/// Iteration cap of the f32 paper fixed-point solve (it converges linearly).
pub const PAPER_MAX_ITERATIONS: u32 = 1000;
/// Cap on the estimated contraction rate of the paper iteration in its error estimate.
pub const PAPER_MAX_RATE: f32 = 0.999;
/// Stop when |Δω| ≤ STEP_TOLERANCE · max(|ω|, ω_floor).
pub const STEP_TOLERANCE: f32 = 1e-5;
/// ω_floor as a fraction of max|u| / max|q|.
pub const OMEGA_FLOOR_REL: f32 = 1e-3;
/// Stop when |net torque| ≤ RESIDUAL_TOLERANCE · Σ c |q|.
pub const RESIDUAL_TOLERANCE: f32 = 1e-6;
/// ε as a fraction of the largest belt speed of the evaluation.
pub const SMOOTHING_REL: f32 = 1e-4;
/// λ of H + λ tr(A) I (larger than the f64 reference's: f32 has 7 digits).
pub const REGULARISATION: f32 = 1e-6;
/// The Newton step solves the most stuck sample's direction apart
/// (`sweep::cpu::solve::split_newton_solve`) once that sample's term outweighs all the
/// others' this many times (by the trace of the IRLS matrix); below it, f32 keeps the
/// others' curvature and the plain 3 × 3 solve is taken.
pub const STUCK_SPLIT_RATIO: f32 = 100.0;
/// ... and only with point contacts, after this many iterations of the last smoothing
/// stage: most solves end within them, and the split step's two extra passes over the
/// samples are then spent on the solves that crawl.
pub const SPLIT_AFTER_ITERATIONS: u32 = 3;
/// The last smoothing stage stops, converged, once for STALL_ITERATIONS iterations in a
/// row neither the residual torque has fallen below half its value at the stage's last
/// progress nor the power below its value then beyond f32 rounding (POWER_ROUNDING_REL):
/// the f32 floor. There, with a point contact sticking, the steps jitter at the answer
/// within rounding that the step and residual tests cannot see through, and such solves
/// ran to the iteration cap: 1.8 % of the point-contact tilt sweep's solves (65 536
/// level-0 samples), nearly all in the refinement levels, whose groups of lanes waited
/// for them (`tests/gpu_vs_cpu.rs`, `solves_at_the_f32_floor_stop_before_the_cap_at_the_answer`).
pub const STALL_ITERATIONS: u32 = 4;
/// Most step halvings per line search.
pub const LINE_SEARCH_HALVINGS: u32 = 16;
/// First smoothing stage: ε = CONTINUATION_START_REL · max|u| (as the f64 reference).
pub const CONTINUATION_START_REL: f32 = 1e-1;
/// Ratio of successive smoothing stages.
pub const CONTINUATION_FACTOR: f32 = 0.1;
/// Step tolerance of the intermediate stages.
pub const CONTINUATION_STAGE_TOLERANCE: f32 = 3e-2;
/// Armijo constant.
pub const LINE_SEARCH_ARMIJO: f32 = 1e-4;
/// Relative rounding of an f32 power sum, below which net torques are compared instead.
pub const POWER_ROUNDING_REL: f32 = 1e-6;
/// Twist mode: a solve is a pure translation when |ω| · max|q| ≤ PURE_TRANSLATION_REL · |v|
/// (the rotation moves the surface at most 5 % as fast as the translation).
pub const PURE_TRANSLATION_REL: f32 = 0.05;
/// Uniqueness check (`least_power_set`): a sample slips when |σ| exceeds this fraction of
/// the largest belt speed.
pub const AMBIGUITY_SLIP_REL: f32 = 1e-3;
/// The slipping samples leave a null direction when the smallest eigenvalue of their
/// condition matrix is at most this fraction of its trace.
pub const AMBIGUITY_EIGENVALUE_REL: f32 = 1e-6;
/// The null direction is well defined (a one-dimensional null space) when the largest
/// cross product of two rows of the condition matrix exceeds this fraction of trace².
pub const AMBIGUITY_NULL_REL: f32 = 1e-5;
/// Power stays flat along a null direction when its slope there is at most this fraction
/// of Σ c |J d| (the sticking samples' share would otherwise raise it).
pub const AMBIGUITY_SLOPE_REL: f32 = 1e-3;
/// A solve counts as ambiguous when the axes of equally good motions span more than this
/// (degrees): `ambiguous_fraction` and the unambiguous coverage layer.
pub const AMBIGUOUS_SOLVE_DEG: f32 = 1.0;
/// Stands for "no end" in `least_power_set` (a finite value: WGSL has no infinity).
pub const AMBIGUITY_NO_END: f32 = 3.0e38;
/// Equilibrium model codes in [`GpuParams::model`].
pub const MODEL_DISSIPATION: u32 = 0;
/// See [`MODEL_DISSIPATION`].
pub const MODEL_PAPER: u32 = 1;
/// One setup's counters in the stats buffer, as the kernels accumulate them (each field
/// one u32 word the shaders update atomically; their offsets `STAT_*` are generated from
/// this layout, see [`wgsl_constants`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct SetupCounters {
    /// Solves whose |ω| is below the stall floor.
    pub stalled: u32,
    /// Solves that hit the iteration cap.
    pub unconverged: u32,
    /// Most iterations of any solve.
    pub max_iterations: u32,
    /// Orthogonality (f32 bits, pairs.wgsl).
    pub orthogonality_bits: u32,
    /// Twist mode: solves that translate without turning.
    pub pure_translations: u32,
    /// Twist mode: the fastest pure translation (f32 bits, mm/s).
    pub pure_translation_speed_max_bits: u32,
    /// Solves whose equilibrium is not unique.
    pub ambiguous: u32,
    /// Solves whose loops the driver cut short (llvmpipe's loop limit: `loops_were_cut`
    /// in common.wgsl). The GPU backend refuses a batch with any.
    pub loops_cut: u32,
}

/// Words per setup in the stats buffer.
pub const STATS_PER_SETUP: u32 = (std::mem::size_of::<SetupCounters>() / 4) as u32;

/// The word offset of each counter within a setup's [`SetupCounters`], by WGSL name.
fn counter_offsets() -> [(&'static str, usize); 8] {
    use std::mem::offset_of;
    [
        ("STAT_STALLED", offset_of!(SetupCounters, stalled)),
        ("STAT_UNCONVERGED", offset_of!(SetupCounters, unconverged)),
        (
            "STAT_MAX_ITERATIONS",
            offset_of!(SetupCounters, max_iterations),
        ),
        (
            "STAT_ORTHOGONALITY",
            offset_of!(SetupCounters, orthogonality_bits),
        ),
        (
            "STAT_PURE_TRANSLATIONS",
            offset_of!(SetupCounters, pure_translations),
        ),
        (
            "STAT_PURE_TRANSLATION_SPEED_MAX",
            offset_of!(SetupCounters, pure_translation_speed_max_bits),
        ),
        ("STAT_AMBIGUOUS", offset_of!(SetupCounters, ambiguous)),
        ("STAT_LOOPS_CUT", offset_of!(SetupCounters, loops_cut)),
    ]
    .map(|(name, bytes)| (name, bytes / 4))
}
/// Words per setup in the metrics buffer (see [`GpuMetrics`]).
pub const METRIC_WORDS: u32 = 8;
/// Texels per row of the textures the metric stage reads its large tables and records
/// through (`texel` in common.wgsl): llvmpipe fetches a texel (four words) about ten
/// times faster than it loads one storage-buffer word, which it does lane by lane.
pub const TEXTURE_WIDTH: u32 = 4096;
/// Orthogonality partners: each reached axis is paired with the reached axes of the
/// setup's first PAIR_PARTNERS speed samples (exact when speed_samples ≤ PAIR_PARTNERS;
/// otherwise a lower bound that a random subset this large makes tight).
pub const PAIR_PARTNERS: u32 = 512;
/// Invocations per workgroup of the metrics reduction (one workgroup per setup).
pub const METRICS_WORKGROUP_SIZE: u32 = 256;
/// Axes per invocation of pairs.wgsl: 8, the two vec4 lanes of its smallest |cos|.
pub const AXES_PER_INVOCATION: u32 = 8;
const _: () = assert!(AXES_PER_INVOCATION == 8);

/// WGSL `const` declarations of the constants above, prepended to every kernel.
pub fn wgsl_constants() -> String {
    let counters: String = counter_offsets()
        .iter()
        .map(|(name, offset)| format!("const {name}: u32 = {offset}u;\n"))
        .collect();
    counters
        + &format!(
            "const WORKGROUP_SIZE: u32 = {WORKGROUP_SIZE}u;\n\
         const MAX_RINGS: u32 = {MAX_RINGS}u;\n\
         const MAX_SAMPLES_PER_SETUP: u32 = {MAX_SAMPLES_PER_SETUP}u;\n\
         const DISSIPATION_MAX_ITERATIONS: u32 = {DISSIPATION_MAX_ITERATIONS}u;\n\
         const PAPER_MAX_ITERATIONS: u32 = {PAPER_MAX_ITERATIONS}u;\n\
         const PAPER_MAX_RATE: f32 = {PAPER_MAX_RATE:e};\n\
         const STEP_TOLERANCE: f32 = {STEP_TOLERANCE:e};\n\
         const OMEGA_FLOOR_REL: f32 = {OMEGA_FLOOR_REL:e};\n\
         const RESIDUAL_TOLERANCE: f32 = {RESIDUAL_TOLERANCE:e};\n\
         const SMOOTHING_REL: f32 = {SMOOTHING_REL:e};\n\
         const REGULARISATION: f32 = {REGULARISATION:e};\n\
         const STUCK_SPLIT_RATIO: f32 = {STUCK_SPLIT_RATIO:e};\n\
         const SPLIT_AFTER_ITERATIONS: u32 = {SPLIT_AFTER_ITERATIONS}u;\n\
         const LINE_SEARCH_HALVINGS: u32 = {LINE_SEARCH_HALVINGS}u;\n\
         const STALL_ITERATIONS: u32 = {STALL_ITERATIONS}u;\n\
         const CONTINUATION_START_REL: f32 = {CONTINUATION_START_REL:e};\n\
         const CONTINUATION_FACTOR: f32 = {CONTINUATION_FACTOR:e};\n\
         const CONTINUATION_STAGE_TOLERANCE: f32 = {CONTINUATION_STAGE_TOLERANCE:e};\n\
         const LINE_SEARCH_ARMIJO: f32 = {LINE_SEARCH_ARMIJO:e};\n\
         const POWER_ROUNDING_REL: f32 = {POWER_ROUNDING_REL:e};\n\
         const MODEL_DISSIPATION: u32 = {MODEL_DISSIPATION}u;\n\
         const AMBIGUITY_SLIP_REL: f32 = {AMBIGUITY_SLIP_REL:e};\n\
         const AMBIGUITY_EIGENVALUE_REL: f32 = {AMBIGUITY_EIGENVALUE_REL:e};\n\
         const AMBIGUITY_SLOPE_REL: f32 = {AMBIGUITY_SLOPE_REL:e};\n\
         const AMBIGUITY_NULL_REL: f32 = {AMBIGUITY_NULL_REL:e};\n\
         const AMBIGUOUS_SOLVE_DEG: f32 = {AMBIGUOUS_SOLVE_DEG:e};\n\
         const AMBIGUITY_NO_END: f32 = {AMBIGUITY_NO_END:e};\n\
         const PURE_TRANSLATION_REL: f32 = {PURE_TRANSLATION_REL:e};\n\
         const MODEL_PAPER: u32 = {MODEL_PAPER}u;\n\
         const STATS_PER_SETUP: u32 = {STATS_PER_SETUP}u;\n\
         const METRIC_WORDS: u32 = {METRIC_WORDS}u;\n\
         const TEXTURE_WIDTH: u32 = {TEXTURE_WIDTH}u;\n\
         const METRICS_WORKGROUP_SIZE: u32 = {METRICS_WORKGROUP_SIZE}u;\n\
         const PAIR_PARTNERS: u32 = {PAIR_PARTNERS}u;\n\
         const AXES_PER_INVOCATION: u32 = {AXES_PER_INVOCATION}u;\n"
        )
}

/// One contact sample of a setup as the kernels read it (96 bytes).
/// Keep in sync with `struct Sample` in shaders/common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuSample {
    /// Sample point q (mm).
    pub point_mm: [f32; 3],
    /// Friction weight c = μN/M (N).
    pub weight_n: f32,
    /// Outward unit normal n.
    pub normal: [f32; 3],
    /// Ring index within the setup.
    pub ring: u32,
    /// Unit belt direction û.
    pub belt_dir: [f32; 3],
    /// |q| (mm), the paper's r.
    pub radius_mm: f32,
    /// Diagonal (xx, yy, zz) of G = BᵀB = |q|² I − q qᵀ − m mᵀ, m = n × q.
    pub gram_diag: [f32; 3],
    /// Padding.
    pub _pad0: f32,
    /// Off-diagonal (xy, xz, yz) of G.
    pub gram_off: [f32; 3],
    /// Padding.
    pub _pad1: f32,
    /// (q × û) / |q|²: the paper's ω_i per unit belt speed (rad/s per mm/s).
    pub alone_per_speed: [f32; 3],
    /// Padding.
    pub _pad2: f32,
}
const _: () = assert!(std::mem::size_of::<GpuSample>() == 96);

/// One setup as the kernels read it (32 bytes).
/// Keep in sync with `struct Setup` in shaders/common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuSetup {
    /// First sample in the samples buffer.
    pub sample_start: u32,
    /// Number of samples.
    pub sample_count: u32,
    /// First ring in the ring-speed buffer.
    pub ring_start: u32,
    /// Number of rings.
    pub ring_count: u32,
    /// Largest |q| (mm).
    pub max_radius_mm: f32,
    /// Stall floor (rad/s): |ω| below it counts as no rotation.
    pub stall_rad_s: f32,
    /// Σ c |q| (N·mm), the residual's denominator.
    pub lever_n_mm: f32,
    /// Global setup index (the speed hash input).
    pub setup_index: u32,
}
const _: () = assert!(std::mem::size_of::<GpuSetup>() == 32);

/// Trips of the canary loop (`loops_were_cut` in common.wgsl): llvmpipe ends every loop
/// of a SIMD vector of invocations once the vector has run 65 535 loop passes in all, so
/// that after it a loop of two trips runs one. Read from a uniform, so that no compiler
/// can unroll it.
pub const LOOP_CANARY_TRIPS: u32 = 2;

/// Per-dispatch parameters (uniform, 160 bytes).
/// Keep in sync with `struct Params` in shaders/common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuParams {
    /// Low 32 bits of the seed.
    pub seed_lo: u32,
    /// High 32 bits of the seed.
    pub seed_hi: u32,
    /// Speed samples per setup.
    pub samples_per_setup: u32,
    /// [`MODEL_DISSIPATION`] or [`MODEL_PAPER`].
    pub model: u32,
    /// First evaluation of this chunk, counted from the batch's first setup (sample 0).
    pub eval_start: u32,
    /// Evaluations in this chunk.
    pub eval_count: u32,
    /// Setups in this batch.
    pub batch_setups: u32,
    /// Coverage map nside.
    pub nside: u32,
    /// Coverage map pixels, 12 nside².
    pub pixel_count: u32,
    /// Target grid points.
    pub target_count: u32,
    /// Evaluation slots per setup: samples_per_setup rounded up to a multiple of
    /// WORKGROUP_SIZE, so that every workgroup works on one setup (a uniform setup lets
    /// the device load its samples once per workgroup). Slots past the last sample idle.
    pub setup_stride: u32,
    /// Twist mode: number of free translation directions (0: rotation only).
    pub free_count: u32,
    /// Orthonormal free translation directions (xyz, w unused), the first `free_count`.
    pub free_dirs: [[f32; 4]; 3],
    /// Level-0 grid cells per free dimension of the speed grid (`sweep::speed_grid`);
    /// 0: random samples on the box surface.
    pub grid_m: u32,
    /// Deepest level of the speed grid.
    pub grid_max_level: u32,
    /// 1: the chunk's evaluations are the (setup, sample) pairs of a refinement list,
    /// padded per setup to whole workgroups; 0: setup-major, `setup_stride` slots each.
    pub list_mode: u32,
    /// A cell refines when a neighbour's ω is more than the map resolution away:
    /// cos of that angle.
    pub refine_cos: f32,
    /// The part of the chunk this dispatch of solve covers: its first evaluation, counted
    /// from the chunk's (a multiple of WORKGROUP_SIZE). A chunk is solved in parts so that
    /// progress moves and a cancel is seen between them; the kernels after the solve
    /// (select, the cover stage, pairs, refine) run once on the whole of it.
    pub part_start: u32,
    /// Evaluations in this part.
    pub part_count: u32,
    /// cos of FAN_FACTOR × the refinement angle: neighbours further apart than this are a
    /// fan the level has not resolved (`sweep::coverage::FAN_FACTOR`).
    pub fan_cos: f32,
    /// 1: a refinement level's dissipation solve starts from its parent's ω, in the last
    /// smoothing stage (the warm start, [`WARM_START_MAX_SAMPLES`]); every solve writes
    /// its ω to the warm store. 0: every solve starts cold.
    pub warm_start: u32,
    /// Where the solve writes its ω in the warm store: entry `warm_write_start +
    /// eval_start + local` (a refinement pass's store holds its parents' ω first, read
    /// at entry `parent`).
    pub warm_write_start: u32,
    /// The spread of cover_gather's workgroups over its (block of targets, setup) pairs
    /// ([`group_stride`] of their count).
    pub gather_stride: u32,
    /// cover_gather walks each pair of targets with 2^gather_lane_bits invocations
    /// (`sweep::cover::GatherSplit`).
    pub gather_lane_bits: u32,
    /// cover_gather's row y of workgroups reads records [y · gather_window, (y + 1) ·
    /// gather_window) of each setup's.
    pub gather_window: u32,
    /// 0, or the most loop trips a cover_gather walk may take before it sets the
    /// overflow flag.
    pub gather_step_limit: u32,
    /// [`LOOP_CANARY_TRIPS`]: the trips of the last loop a kernel runs, which tells
    /// whether the driver cut its loops short (`loops_were_cut` in common.wgsl).
    pub loop_canary: u32,
    /// Padding.
    pub pad: [u32; 2],
}
const _: () = assert!(std::mem::size_of::<GpuParams>() == 160);

/// The stride that spreads a dispatch's `groups` workgroups over its blocks of work:
/// workgroup w does block (w · stride) mod groups (`spread_group` in common.wgsl), the
/// stride coprime with `groups` and near 0.618 of it (Fibonacci hashing), so that every
/// run of consecutive workgroups does blocks from all over the dispatch. llvmpipe gives
/// each of its threads one contiguous run of a dispatch's workgroups (Mesa's
/// lp_cs_tpool); without the spread the thread whose run holds the costlier blocks (the
/// targets beside a band, a setup that reaches more) sets the dispatch's time while the
/// others wait. 0 (no spread) for fewer than three.
pub fn group_stride(groups: u32) -> u32 {
    fn gcd(a: u32, b: u32) -> u32 {
        if b == 0 { a } else { gcd(b, a % b) }
    }
    if groups < 3 {
        return 0;
    }
    let mut stride = ((f64::from(groups) * 0.618_034).round() as u32) | 1;
    while gcd(stride, groups) != 1 {
        stride += 2;
    }
    stride % groups
}

/// The block of work of workgroup `w` of a dispatch of `groups` spread by `stride`
/// ([`group_stride`]): (w · stride) mod groups, or w for stride 0. Twin of
/// `spread_group` in common.wgsl.
pub fn spread_group(w: u32, groups: u32, stride: u32) -> u32 {
    if stride == 0 {
        w
    } else {
        ((u64::from(w) * u64::from(stride)) % u64::from(groups)) as u32
    }
}

/// The metric stage's uniform (16 bytes): the cover pass (0: best cos, 1: its axis) or the
/// gap flooding round, and the target grid's nside. Keep in sync with `struct
/// CoverParams` in shaders/common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuCoverParams {
    /// Pass or round.
    pub step: u32,
    /// Target grid nside.
    pub target_nside: u32,
    /// The bucket kernels' first setup of the chunk (batch-local).
    pub first_setup: u32,
    /// The bucket kernels' number of setups in the chunk (from `first_setup`).
    pub setup_count: u32,
}
const _: () = assert!(std::mem::size_of::<GpuCoverParams>() == 16);

/// One evaluation's outcome in the chunk buffer (32 bytes): the unit axis, |ω| and the
/// energy per radian, or all zero for a stall. Keep in sync with `struct Eval` in
/// shaders/common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuEval {
    /// Unit rotation axis (zero for a stall).
    pub axis: [f32; 3],
    /// |ω| (rad/s), zero for a stall.
    pub speed_rad_s: f32,
    /// Frictional energy per radian turned, P/|ω| (N·mm/s ÷ rad/s = mJ/rad; MODEL.md §8),
    /// zero for a stall.
    pub energy_mj_per_rad: f32,
    /// 1 when the equilibrium is not unique (its equally good axes span more than
    /// AMBIGUOUS_SOLVE_DEG; the axis is their midpoint), else 0.
    pub ambiguous: f32,
    /// The nested pixels of +axis and −axis at [`eval_pixel_nside`] (0 for a stall): the
    /// solve computes them once, the kernels after it take the map's pixels and the
    /// metric stage's seed pixels as their ancestors (`healpix::ancestor`, exact).
    pub pixels: [u32; 2],
}
const _: () = assert!(std::mem::size_of::<GpuEval>() == 32);

/// HEALPix nside of the pixels an evaluation carries ([`GpuEval::pixels`]) for a map at
/// `map_nside`: the finer of the map's and the seed pixels' (`cover::SEED_NSIDE`).
pub fn eval_pixel_nside(map_nside: u32) -> u32 {
    map_nside.max(crate::sweep::cover::SEED_NSIDE)
}

impl GpuEval {
    /// A reached axis with its pixels for a map at `map_nside` (the solve's record).
    pub fn reached(
        axis: [f32; 3],
        speed_rad_s: f32,
        energy_mj_per_rad: f32,
        ambiguous: bool,
        map_nside: u32,
    ) -> Self {
        let nside = eval_pixel_nside(map_nside);
        let v = glam::Vec3::from_array(axis);
        Self {
            axis,
            speed_rad_s,
            energy_mj_per_rad,
            ambiguous: if ambiguous { 1.0 } else { 0.0 },
            pixels: [
                crate::healpix::vec_to_pixel_nest(nside, v),
                crate::healpix::vec_to_pixel_nest(nside, -v),
            ],
        }
    }

    /// The pixels of +axis and −axis in a map at `map_nside`: the ancestors of
    /// [`pixels`](Self::pixels), as the kernels after the solve take them.
    pub fn map_pixels(&self, map_nside: u32) -> [u32; 2] {
        let nside = eval_pixel_nside(map_nside);
        self.pixels
            .map(|pixel| crate::healpix::ancestor(pixel, nside, map_nside))
    }
}

/// The energy map's word for an energy per radian: the complement of its f32 bits, so
/// that `atomicMax` on zero-initialised words keeps the least energy (positive f32 bits
/// order as u32) and 0 means "not reached". Twin of `energy_key` in common.wgsl.
pub fn energy_key(energy_mj_per_rad: f32) -> u32 {
    !energy_mj_per_rad.to_bits()
}

/// The energy per radian an energy-map word holds (NaN for 0: not reached).
pub fn energy_from_key(key: u32) -> f32 {
    if key == 0 {
        f32::NAN
    } else {
        f32::from_bits(!key)
    }
}

/// Per-setup reduction written by the metrics kernel (8 words).
/// Keep in sync with `metrics.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMetrics {
    /// Targets within 2° of a reached axis.
    pub targets_within_2deg: u32,
    /// Targets within 5°.
    pub targets_within_5deg: u32,
    /// Targets within 10°.
    pub targets_within_10deg: u32,
    /// Smallest over targets of the best |cos| to a reached axis (0 if none reached).
    pub worst_target_cos: f32,
    /// Pixels reached.
    pub reached_pixels: u32,
    /// Largest per-pixel |ω| (rad/s).
    pub speed_max_rad_s: f32,
    /// Sum over reached pixels of their |ω| (rad/s).
    pub speed_sum_rad_s: f32,
    /// Padding.
    pub _pad: u32,
}
const _: () = assert!(std::mem::size_of::<GpuMetrics>() == 32);

fn f32x3(v: DVec3) -> [f32; 3] {
    v.as_vec3().to_array()
}

/// The kernel form of a layout: its samples at unit belt speed, and its setup record
/// (`sample_start` and `ring_start` relative to this setup; the caller offsets them).
pub fn gpu_setup_data(
    layout: &Layout,
    setup_index: u32,
    stall_rel: f64,
) -> (GpuSetup, Vec<GpuSample>, Vec<f32>) {
    let unit_speeds = vec![1.0; layout.rings.len()];
    let samples: Vec<GpuSample> = layout
        .samples(&unit_speeds)
        .iter()
        .map(|s| {
            let q = s.point_mm;
            let b = tangent_projector(s.normal) * skew(q);
            let gram = b.transpose() * b;
            let radius = q.length();
            GpuSample {
                point_mm: f32x3(q),
                weight_n: s.weight_n as f32,
                normal: f32x3(s.normal),
                ring: s.ring as u32,
                belt_dir: f32x3(s.belt_velocity_mm_s),
                radius_mm: radius as f32,
                gram_diag: [
                    gram.x_axis.x as f32,
                    gram.y_axis.y as f32,
                    gram.z_axis.z as f32,
                ],
                _pad0: 0.0,
                gram_off: [
                    gram.y_axis.x as f32,
                    gram.z_axis.x as f32,
                    gram.z_axis.y as f32,
                ],
                _pad1: 0.0,
                alone_per_speed: f32x3(q.cross(s.belt_velocity_mm_s) / (radius * radius)),
                _pad2: 0.0,
            }
        })
        .collect();
    let max_radius = samples.iter().map(|s| s.radius_mm).fold(0.0, f32::max);
    let max_speed = layout
        .rings
        .iter()
        .map(|r| r.max_speed_mm_s)
        .fold(0.0, f64::max);
    let setup = GpuSetup {
        sample_start: 0,
        sample_count: samples.len() as u32,
        ring_start: 0,
        ring_count: layout.rings.len() as u32,
        max_radius_mm: max_radius,
        stall_rad_s: (stall_rel * max_speed / f64::from(max_radius)) as f32,
        lever_n_mm: samples.iter().map(|s| s.weight_n * s.radius_mm).sum(),
        setup_index,
    };
    let max_speeds = layout
        .rings
        .iter()
        .map(|r| r.max_speed_mm_s as f32)
        .collect();
    (setup, samples, max_speeds)
}

#[cfg(test)]
mod tests {
    use super::{group_stride, spread_group};

    /// The spread is a permutation of the workgroups, and every run of consecutive
    /// workgroups (what llvmpipe gives one thread) draws its blocks from all over the
    /// dispatch: with the blocks' cost rising steadily across the dispatch (as the
    /// gather's do from one setup to the next, or towards a band), each of T equal runs
    /// costs within 7 % of the mean (two runs from 256 workgroups, up to 16 from 1024),
    /// where unspread the first and last of two runs differ threefold.
    #[test]
    fn spread_workgroups_are_a_permutation_that_balances_every_run() {
        for groups in (1..400).chain([1023, 1024, 4096, 16_368, 21_792, 65_535]) {
            let stride = group_stride(groups);
            let block = |w: u32| spread_group(w, groups, stride);
            let mut seen = vec![false; groups as usize];
            for w in 0..groups {
                let b = block(w) as usize;
                assert!(!seen[b], "{groups} workgroups: block {b} twice");
                seen[b] = true;
            }
            // In WGSL the product w · stride must fit 32 bits.
            assert!(u64::from(groups) * u64::from(stride) < 1 << 32);
            let threads: &[u32] = match groups {
                0..256 => &[],
                256..1024 => &[2],
                _ => &[2, 4, 16],
            };
            for &threads in threads {
                let run = groups / threads;
                let costs: Vec<f64> = (0..threads)
                    .map(|t| (t * run..(t + 1) * run).map(|w| f64::from(block(w))).sum())
                    .collect();
                let mean = costs.iter().sum::<f64>() / f64::from(threads);
                for cost in &costs {
                    assert!(
                        (cost / mean - 1.0).abs() < 0.07,
                        "{groups} workgroups on {threads} threads: runs cost {costs:?}"
                    );
                }
            }
        }
    }
}
