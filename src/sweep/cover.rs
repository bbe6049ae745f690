//! The metric stage of a sweep (MODEL.md §4): the distance from every target direction to
//! the reached axes, at a cost that grows with the reached axes times the size of a 10°
//! cap, not with axes × targets. The CPU twins of its kernels (`shaders/cover_*.wgsl`,
//! `shaders/gap.wgsl`) are `sweep::cpu::cover` and `sweep::cpu::gap`.
//!
//! - **Near targets, exactly.** Each reached axis a visits only the targets in the
//!   neighbourhood list of its HEALPix pixel at [`LOOKUP_NSIDE`]: the targets whose
//!   centres lie within [`NEAR_DEG`] + r of that pixel's centre, r the largest distance
//!   from a pixel centre to a point of its pixel. Every target within NEAR_DEG of a is in
//!   that list. The target grid is symmetric under x → −x (its directions are stored
//!   exactly antipodal), so the targets near −a are the antipodes of those near a, at the
//!   same distances: one visit of the list serves a and −a, and each list entry carries
//!   the target's direction with its index and its antipode's (one load per visit).
//!   Each target within NEAR_DEG of an axis keeps one 32-bit key: its smallest
//!   distance to an axis, as
//!   q = round((1 − cos) · `KEY_SCALE`) (0.001° steps at 2°, finer beyond), and the
//!   pixel at [`SEED_NSIDE`] of the axis that attains it. One atomicMax of
//!   ((65535 − q) << 16 | seed pixel) per visit keeps both. The coverage counts at 2°, 5°
//!   and 10° compare q with the thresholds quantised the same way: exact for the axes
//!   reached, up to that rounding.
//! - **On the GPU, gathered.** Folding each axis into ~30 targets costs the GPU an atomic
//!   per target, which llvmpipe runs lane by lane; the kernels compute the same keys the
//!   other way round. `select` (in the pass that picks the map's winners) puts each axis a
//!   (and −a, each with its seed pixel) into the bucket of its lookup pixel, `cover_scan` turns the bucket counts into
//!   offsets, `cover_fill` writes the axes bucket by bucket, and `cover_gather` walks,
//!   per pair of antipodal targets (one walk keys both: the antipode's nearest axis is
//!   the negation of the target's), the inverse of the neighbourhood lists ([`CoverTables::tiles`],
//!   [`CoverTables::gather`]): its tiles at [`TILE_NSIDE`] and in each the lookup pixels
//!   whose list holds it, each with the least distance code an axis there can have,
//!   skipping tiles that hold no axis and stopping once that bound exceeds the key's. No
//!   axis it skips could raise the key, so the keys are the fold's
//!   (`CoverTables::gather_fold` mirrors the kernels on the CPU and a test checks it
//!   equals `fold`; the GPU's differ from the CPU's only by f32 rounding, a test checks
//!   that too). Axes crowd (three rings reach bands of a few thousand seed pixels),
//!   so a target beside a band still reads a few hundred of them; on the bundled tilt
//!   sweep the stage takes about a third of the solves' time (README, Performance).
//!   The walks are split ([`GatherSplit`]: lanes per pair, windows of records, a step
//!   limit with a second gather) so that none runs into llvmpipe's loop limit, which
//!   would end it early without a word.
//! - **Far targets, by jump flooding.** `max_gap_deg` needs the nearest axis of targets
//!   farther than NEAR_DEG from everything. Each such far target starts from nothing
//!   and takes, over [`JUMP_STEPS`] rounds, the nearest (by its centre) of its own seed
//!   and the seeds its eight neighbours at distance k·spacing hold (k = 16, 8, 4, 2, 1,
//!   1, 1: jump flooding with extra unit rounds; Rong & Tan 2006); a target with a key
//!   holds its key's seed pixel throughout, and its distance is its key's (exact: a seed
//!   centre, within 0.7° of its axis, could otherwise look nearer than the nearest axis).
//!   The flooding's own errors are rare and a fraction of the target spacing (checked
//!   against brute force in tests).

use glam::{DVec3, Vec3};

use crate::healpix::{pixel_centres, pixel_count, vec_to_pixel_nest};

/// Targets within this distance of a reached axis get their exact nearest distance.
pub const NEAR_DEG: f64 = 10.0;
/// The jump distances of the flooding rounds, in target spacings.
pub const JUMP_STEPS: [u32; 7] = [16, 8, 4, 2, 1, 1, 1];
/// HEALPix nside of the seed pixels a target's key names (49 152 pixels: 16 bits).
pub const SEED_NSIDE: u32 = 64;
/// HEALPix nside of the neighbourhood lists (a seed pixel's parent: pixel >> 2).
pub const LOOKUP_NSIDE: u32 = SEED_NSIDE / 2;
/// Words per setup of the GPU's bucket offsets: one per lookup pixel (the GPU's buckets)
/// and the total.
pub const BUCKET_ROW: u32 = 12 * LOOKUP_NSIDE * LOOKUP_NSIDE + 1;
/// HEALPix nside of the sub-pixels that bound how near an axis in a lookup pixel can be
/// to a target (a lookup pixel's 64 descendants): the least distance to their centres
/// less their radius, [`fine_radius_deg`].
pub const FINE_NSIDE: u32 = LOOKUP_NSIDE * 8;
/// HEALPix nside of the tiles the gather skips whole (a lookup pixel's ancestor:
/// pixel >> 4, 16 lookup pixels).
pub const TILE_NSIDE: u32 = LOOKUP_NSIDE / 4;
/// Distances are quantised on [0°, KEY_RANGE_DEG]; every list lies inside it.
pub const KEY_RANGE_DEG: f64 = 16.0;
/// q = round((1 − cos) · KEY_SCALE), KEY_SCALE = 65534 / (1 − cos KEY_RANGE_DEG).
pub fn key_scale() -> f32 {
    (65534.0 / (1.0 - KEY_RANGE_DEG.to_radians().cos())) as f32
}

/// The distance code of `cos`: 0 for 0°, 65534 for KEY_RANGE_DEG (as the shader computes
/// it in f32).
pub fn quantise(cos: f32) -> u32 {
    ((1.0 - cos) * key_scale()).clamp(0.0, 65534.0).round() as u32
}

/// A target's key: larger is nearer; 0: no axis within its lists.
pub fn key(cos: f32, seed_pixel: u32) -> u32 {
    ((65535 - quantise(cos)) << 16) | seed_pixel
}

/// The distance code q of a key (65535 for no key; the shaders' `code_of`).
pub fn key_code(key: u32) -> u32 {
    65535 - (key >> 16)
}

/// The cos a key stands for (0 for no key).
pub fn key_cos(key: u32) -> f32 {
    if key == 0 {
        0.0
    } else {
        1.0 - key_code(key) as f32 / key_scale()
    }
}

/// The least cos an axis needs to raise `key` (or its antipode's, which has the same
/// code) — the gather's skip rule: below it an axis is farther than NEAR_DEG or
/// 1 − cos > (q + 1) / KEY_SCALE, whose code rounds to q + 1 or more. As the shader
/// computes it in f32 (cover_gather.wgsl, `floor_of`).
pub fn floor_cos(key: u32) -> f32 {
    let cos_near = super::coverage::coverage_cos()[2];
    cos_near.max(1.0 - (key_code(key) as f32 + 1.0) / key_scale())
}

/// Whether a key is within `cos_threshold`: its code is at most the threshold's.
pub fn key_within(key: u32, threshold_code: u32) -> bool {
    key != 0 && key_code(key) <= threshold_code
}

/// WGSL constants of the metric stage.
pub fn wgsl_cover_constants() -> String {
    let [c2, c5, c10] = super::coverage::coverage_cos();
    format!(
        "const KEY_SCALE: f32 = {:e};\nconst SEED_NSIDE: u32 = {SEED_NSIDE}u;\nconst LOOKUP_PIXELS: u32 = {}u;\nconst BUCKET_ROW: u32 = {BUCKET_ROW}u;\nconst TILE_PIXELS: u32 = {}u;\nconst CODE_2DEG: u32 = {}u;\nconst CODE_5DEG: u32 = {}u;\nconst CODE_10DEG: u32 = {}u;\n",
        key_scale(),
        pixel_count(LOOKUP_NSIDE),
        (LOOKUP_NSIDE / TILE_NSIDE).pow(2),
        quantise(c2),
        quantise(c5),
        quantise(c10)
    )
}

/// The fixed tables of the metric stage for one target grid.
#[derive(Clone, Debug, PartialEq)]
pub struct CoverTables {
    /// HEALPix nside of the target grid.
    pub target_nside: u32,
    /// Target directions (xyz, w = 0), nested order; the antipode's is exactly the
    /// negation.
    pub targets: Vec<[f32; 4]>,
    /// CSR offsets into `near`: the list of pixel p at LOOKUP_NSIDE is
    /// `near[offsets[p]..offsets[p + 1]]`.
    pub near_offsets: Vec<u32>,
    /// The targets within NEAR_DEG + r of each lookup pixel's centre, as [`NearTarget`]s.
    pub near: Vec<NearTarget>,
    /// Jump flooding neighbours: per round, per target, 8 target indices.
    pub jumps: Vec<u32>,
    /// Centres of the seed pixels at SEED_NSIDE (xyz, w = 0).
    pub seed_centres: Vec<[f32; 4]>,
    /// The neighbourhood radius NEAR_DEG + r (degrees).
    pub near_radius_deg: f64,
    /// The targets the GPU's gather walks, each with its antipode ([target, antipode],
    /// target < antipode): the antipode's key has the same distance code (its nearest
    /// axis is the negation of the target's), so one walk keys both.
    pub gather_targets: Vec<[u32; 2]>,
    /// CSR offsets into `tiles`: target t's are `tiles[tile_offsets[t]..tile_offsets[t + 1]]`.
    pub tile_offsets: Vec<u32>,
    /// The inverse of the neighbourhood lists, for the GPU's gather, by tile: per target,
    /// each pixel at [`TILE_NSIDE`] holding a lookup pixel whose list holds the target, as
    /// [tile, least code of its pixels, first and end of its pixels in `gather`], in
    /// increasing least code.
    pub tiles: Vec<[u32; 4]>,
    /// Per (target, tile), its lookup pixels whose list holds the target, as [lookup
    /// pixel, lower bound of the distance code of any axis in that pixel], in increasing
    /// bound.
    pub gather: Vec<[u32; 2]>,
    /// The most loop trips a walk takes outside the records of its pixels: over the
    /// targets, the most tiles plus twice the most lookup pixels (a lane's share of a
    /// pixel's records rounds up by one trip).
    pub walk_steps: u64,
}

/// llvmpipe — lavapipe, the Vulkan driver that runs the kernels on machines without a
/// GPU and in CI — ends every loop of a SIMD vector of invocations once the vector has
/// run 65 535 loop iterations in all, every loop and nesting counted, silently (Mesa's
/// LP_MAX_TGSI_LOOP_ITERATIONS; `tests/shaders.rs` checks that this many run in full and
/// that 120 000 are cut). A gather keeps each vector's walks within this many.
pub const LOOP_BUDGET: u64 = 60_000;
/// Invocations of one SIMD vector of llvmpipe (256 bits of 32-bit lanes), which share
/// its loop budget.
pub const VECTOR_LANES: u64 = 8;
/// Records per setup from which a level-0 chunk is gathered eight lanes a pair: at 65 536
/// samples (131 072 records) eight lanes gather level 0 in 0.135 s against one lane's
/// 0.175 s; at 4 096 samples they took a 10^7-solve sweep from 21 s to 33 s.
pub const CROWDED_RECORDS: u64 = 1 << 16;

/// How cover_gather splits a chunk's walks: each pair of targets walked by
/// 2^`lane_bits` lanes, each reading every lanes-th record of a pixel, and each setup's
/// records read in `windows` windows of `window_records` (a walk each).
///
/// A walk's lanes keep in step (they share their key after each pixel). In a vector of p
/// = max(1, VECTOR_LANES / lanes) pairs whose walks take at most s loop trips each, the
/// vector runs at most 3 + 3 · p · s loop passes: a loop runs one pass more than its
/// longest lane's trips, and one even when every lane skipped it, so each of the walk's
/// three nested loops passes at most once per pass of the loop around it beyond the
/// trips. A window of R records bounds s by walk_steps + R / lanes; a split is `safe`
/// when that keeps the vector within [`LOOP_BUDGET`]. Otherwise `step_limit` is the most
/// trips a walk may take within the budget: a walk that takes more sets the gather's
/// overflow flag, and the chunk is gathered again with a safe split (keys are maxima, so
/// a second gather over the same records leaves them exact).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GatherSplit {
    /// log2 of the lanes per pair of targets.
    pub lane_bits: u32,
    /// Records of a setup per window (from its first).
    pub window_records: u32,
    /// Windows per setup.
    pub windows: u32,
    /// 0 for a safe split; else the most loop trips a walk may take.
    pub step_limit: u32,
}

impl GatherSplit {
    /// The most loop trips a walk may take with 2^lane_bits lanes per pair.
    fn trips_within_budget(lane_bits: u32) -> u64 {
        let pairs_per_vector = (VECTOR_LANES >> lane_bits).max(1);
        (LOOP_BUDGET - 3) / (3 * pairs_per_vector)
    }

    /// The most records a window of 2^lane_bits lanes per pair may hold for a safe split.
    fn window_for(lane_bits: u32, walk_steps: u64) -> u64 {
        debug_assert!(walk_steps < Self::trips_within_budget(lane_bits));
        (Self::trips_within_budget(lane_bits).saturating_sub(walk_steps) << lane_bits).max(1)
    }

    /// The split for a chunk whose setups hold at most `most_records` records each
    /// (twice their evaluations in it). One lane per pair where one window of them is
    /// safe. Otherwise, for `crowded` records of at least [`CROWDED_RECORDS`] (level 0 at
    /// 32 768 samples or more: hundreds to a pixel beside a band), eight lanes in safe
    /// windows; for the rest (refinement levels and level 0 at fewer samples, a few records
    /// to a pixel, where more lanes would only repeat the walk's steps), one lane in one
    /// window, with its step limit.
    pub fn for_records(most_records: u64, walk_steps: u64, crowded: bool) -> Self {
        if most_records <= Self::window_for(0, walk_steps) {
            Self::safe(0, most_records, walk_steps)
        } else if crowded && most_records >= CROWDED_RECORDS {
            Self::safe(3, most_records, walk_steps)
        } else {
            Self {
                lane_bits: 0,
                window_records: most_records.clamp(1, 1 << 30) as u32,
                windows: 1,
                step_limit: Self::trips_within_budget(0) as u32,
            }
        }
    }

    /// The safe split with 2^lane_bits lanes per pair: the largest safe window, and as
    /// many as `most_records` records take.
    pub fn safe(lane_bits: u32, most_records: u64, walk_steps: u64) -> Self {
        let window = Self::window_for(lane_bits, walk_steps)
            .min(most_records.max(1))
            .min(1 << 30);
        Self {
            lane_bits,
            window_records: window as u32,
            windows: most_records.div_ceil(window).clamp(1, u64::from(u32::MAX)) as u32,
            step_limit: 0,
        }
    }
}

/// One entry of a neighbourhood list: a target's direction and, in `indices`, its index
/// (low 16 bits) and its antipode's (high 16 bits).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct NearTarget {
    /// The target's direction (as in `targets`).
    pub direction: [f32; 3],
    /// index | antipode index << 16.
    pub indices: u32,
}

impl NearTarget {
    /// The target's index.
    pub fn index(self) -> u32 {
        self.indices & 0xffff
    }

    /// The index of the target's antipode.
    pub fn antipode(self) -> u32 {
        self.indices >> 16
    }
}

/// The largest angle (degrees) from a HEALPix pixel centre to a point of its pixel at
/// `nside`, measured on a dense grid of directions and widened by 5 % for the points
/// between them.
pub fn pixel_radius_deg(nside: u32) -> f64 {
    let centres = pixel_centres(nside);
    let probe = pixel_centres((nside * 16).min(crate::healpix::MAX_NSIDE));
    let mut worst = 0.0f64;
    for d in &probe {
        let c = centres[vec_to_pixel_nest(nside, d.as_vec3()) as usize];
        worst = worst.max(d.angle_between(c));
    }
    (worst * 1.05).to_degrees()
}

/// The radius (degrees) of the pixels at [`FINE_NSIDE`]: [`pixel_radius_deg`] of the
/// lookup pixels scaled by their size and widened by 5 % more (measured directly, the
/// radius times nside rises by under 1 % from nside 16 to 64; probing a pixel at 256
/// as densely would take seconds).
pub fn fine_radius_deg() -> f64 {
    lookup_radius_deg() * f64::from(LOOKUP_NSIDE) / f64::from(FINE_NSIDE) * 1.05
}

/// [`pixel_radius_deg`] at [`LOOKUP_NSIDE`]: a property of the HEALPix grid alone, stated
/// here because measuring it (3 million probes) took every process 0.3 s before its first
/// sweep; `the_lookup_radius_is_the_measured_one` measures it again.
pub const LOOKUP_RADIUS_DEG: f64 = 1.872459421359247;

/// [`LOOKUP_RADIUS_DEG`].
pub fn lookup_radius_deg() -> f64 {
    LOOKUP_RADIUS_DEG
}

/// The least angle (radians) from `direction` to a point of lookup pixel `pixel`: to the
/// nearest centre of its sub-pixels at [`FINE_NSIDE`] (`fine`, all of them in nested
/// order) less their radius.
fn least_angle(fine: &[DVec3], fine_radius: f64, pixel: usize, direction: DVec3) -> f64 {
    let per_pixel = ((FINE_NSIDE / LOOKUP_NSIDE) as usize).pow(2);
    let nearest = fine[pixel * per_pixel..(pixel + 1) * per_pixel]
        .iter()
        .map(|c| c.dot(direction))
        .fold(-1.0f64, f64::max);
    (nearest.clamp(-1.0, 1.0).acos() - fine_radius).max(0.0)
}

/// The gather lists (`CoverTables::tiles` with its CSR offsets, and `gather`): the
/// neighbourhood lists inverted, per target the lookup pixels whose list holds it, with
/// the least distance code an axis in that pixel can have from it — from
/// [`least_angle`], floored and lowered by 2 codes for the f32 rounding of the code the
/// kernels compute — grouped by tile and sorted by that bound, so that a gather skips
/// tiles that hold no axis and stops at the first tile or pixel that cannot beat the
/// target's key.
fn gather_lists(
    near_offsets: &[u32],
    near: &[NearTarget],
    targets: &[[f32; 4]],
) -> (Vec<u32>, Vec<[u32; 4]>, Vec<[u32; 2]>) {
    use rayon::prelude::*;
    let scale = f64::from(key_scale());
    let fine = pixel_centres(FINE_NSIDE);
    let fine_radius = fine_radius_deg().to_radians();
    let shift = 2 * (LOOKUP_NSIDE / TILE_NSIDE).trailing_zeros();
    // Per lookup pixel, its list's targets with their bounds.
    let bounds: Vec<Vec<(u32, u32)>> = (0..near_offsets.len() - 1)
        .into_par_iter()
        .map(|p| {
            near[near_offsets[p] as usize..near_offsets[p + 1] as usize]
                .iter()
                .map(|entry| {
                    let t = targets[entry.index() as usize];
                    let direction = DVec3::new(f64::from(t[0]), f64::from(t[1]), f64::from(t[2]));
                    let least = least_angle(&fine, fine_radius, p, direction);
                    let code = ((1.0 - least.cos()) * scale).floor().max(0.0) as u32;
                    (entry.index(), code.saturating_sub(2))
                })
                .collect()
        })
        .collect();
    let mut per_target: Vec<Vec<[u32; 2]>> = vec![Vec::new(); targets.len()];
    for (p, list) in bounds.into_iter().enumerate() {
        for (t, code) in list {
            per_target[t as usize].push([p as u32, code]);
        }
    }
    let (mut tile_offsets, mut tiles, mut gather) = (vec![0u32], Vec::new(), Vec::new());
    for mut list in per_target {
        // By tile, by bound within it; then the tiles by their least bound.
        list.sort_unstable_by_key(|&[s, code]| (s >> shift, code, s));
        let mut groups: Vec<&[[u32; 2]]> = list
            .chunk_by(|a, b| a[0] >> shift == b[0] >> shift)
            .collect();
        groups.sort_by_key(|group| (group[0][1], group[0][0] >> shift));
        for group in groups {
            let first = gather.len() as u32;
            gather.extend_from_slice(group);
            tiles.push([
                group[0][0] >> shift,
                group[0][1],
                first,
                gather.len() as u32,
            ]);
        }
        tile_offsets.push(tiles.len() as u32);
    }
    (tile_offsets, tiles, gather)
}

/// A unit vector perpendicular to `d` (east on the sphere, or x at the poles).
fn east(d: DVec3) -> DVec3 {
    let e = DVec3::Z.cross(d);
    if e.length() > 1e-9 {
        e.normalize()
    } else {
        DVec3::X
    }
}

impl CoverTables {
    /// The tables of the target grid at `target_nside`.
    pub fn new(target_nside: u32) -> Self {
        let centres = pixel_centres(target_nside);
        let n = centres.len();
        assert!(n <= 1 << 16, "target indices are kept in 16 bits");
        // The antipode of every target, and directions stored exactly antipodal: the
        // lower index's direction, negated, is the higher's.
        let antipode: Vec<u32> = centres
            .iter()
            .map(|c| vec_to_pixel_nest(target_nside, (-*c).as_vec3()))
            .collect();
        let targets: Vec<[f32; 4]> = (0..n)
            .map(|j| {
                let lower = (j as u32).min(antipode[j]) as usize;
                let v = centres[lower].as_vec3() * if lower == j { 1.0 } else { -1.0 };
                [v.x, v.y, v.z, 0.0]
            })
            .collect();
        let lookup = pixel_centres(LOOKUP_NSIDE);
        let near_radius_deg = NEAR_DEG + lookup_radius_deg();
        debug_assert!(near_radius_deg < KEY_RANGE_DEG);
        let cos_near = near_radius_deg.to_radians().cos();
        let radius = near_radius_deg.to_radians();
        // Candidates by z: a target within the radius of c has a polar angle within the
        // radius of c's.
        let mut by_z: Vec<u32> = (0..n as u32).collect();
        by_z.sort_by(|&a, &b| centres[a as usize].z.total_cmp(&centres[b as usize].z));
        let zs: Vec<f64> = by_z.iter().map(|&j| centres[j as usize].z).collect();
        let mut near_offsets = Vec::with_capacity(lookup.len() + 1);
        let mut near = Vec::new();
        near_offsets.push(0);
        for c in &lookup {
            let polar = c.z.clamp(-1.0, 1.0).acos();
            let z_lo = (polar + radius).min(std::f64::consts::PI).cos() - 1e-9;
            let z_hi = (polar - radius).max(0.0).cos() + 1e-9;
            let first = zs.partition_point(|&z| z < z_lo);
            let last = zs.partition_point(|&z| z <= z_hi);
            let mut list: Vec<u32> = by_z[first..last]
                .iter()
                .copied()
                .filter(|&j| c.dot(centres[j as usize]) >= cos_near)
                .collect();
            list.sort_unstable();
            near.extend(list.into_iter().map(|j| {
                let t = targets[j as usize];
                NearTarget {
                    direction: [t[0], t[1], t[2]],
                    indices: j | antipode[j as usize] << 16,
                }
            }));
            near_offsets.push(near.len() as u32);
        }
        let (tile_offsets, tiles, gather) = gather_lists(&near_offsets, &near, &targets);
        let walk_steps = {
            let span = |k: usize| &tiles[tile_offsets[k] as usize..tile_offsets[k + 1] as usize];
            let most_tiles = (0..n).map(|k| span(k).len()).max().unwrap_or(0);
            let most_pixels = (0..n)
                .map(|k| {
                    span(k)
                        .iter()
                        .map(|tile| (tile[3] - tile[2]) as usize)
                        .sum::<usize>()
                })
                .max()
                .unwrap_or(0);
            (most_tiles + 2 * most_pixels) as u64
        };
        let gather_targets = (0..n as u32)
            .filter(|&j| j < antipode[j as usize])
            .map(|j| [j, antipode[j as usize]])
            .collect();
        let spacing = crate::healpix::pixel_spacing_deg(target_nside).to_radians();
        let mut jumps = Vec::with_capacity(JUMP_STEPS.len() * n * 8);
        for &k in &JUMP_STEPS {
            let distance = (f64::from(k) * spacing).min(std::f64::consts::PI);
            for c in &centres {
                let e = east(*c);
                let north = c.cross(e);
                for q in 0..8 {
                    let bearing = f64::from(q) * std::f64::consts::FRAC_PI_4;
                    let along = e * bearing.cos() + north * bearing.sin();
                    let d = *c * distance.cos() + along * distance.sin();
                    jumps.push(vec_to_pixel_nest(target_nside, d.as_vec3()));
                }
            }
        }
        Self {
            target_nside,
            targets,
            near_offsets,
            near,
            jumps,
            seed_centres: pixel_centres(SEED_NSIDE)
                .iter()
                .map(|c| {
                    let v = c.as_vec3();
                    [v.x, v.y, v.z, 0.0]
                })
                .collect(),
            near_radius_deg,
            gather_targets,
            tile_offsets,
            tiles,
            gather,
            walk_steps,
        }
    }

    /// Number of targets.
    pub fn target_count(&self) -> usize {
        pixel_count(self.target_nside) as usize
    }

    pub(crate) fn target(&self, j: u32) -> Vec3 {
        let t = self.targets[j as usize];
        Vec3::new(t[0], t[1], t[2])
    }

    pub(crate) fn seed(&self, seed_pixel_plus_one: u32) -> Option<Vec3> {
        (seed_pixel_plus_one > 0).then(|| {
            let c = self.seed_centres[(seed_pixel_plus_one - 1) as usize];
            Vec3::new(c[0], c[1], c[2])
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use crate::sweep::kernel_types::GpuEval;

    /// Brute force: per target the largest |cos| to any of `axes` (±).
    fn brute_force(tables: &CoverTables, axes: &[Vec3]) -> Vec<f32> {
        (0..tables.target_count())
            .map(|t| {
                let target = tables.target(t as u32);
                axes.iter()
                    .map(|a| a.dot(target).abs())
                    .fold(0.0f32, f32::max)
            })
            .collect()
    }

    fn evals(axes: &[Vec3]) -> Vec<GpuEval> {
        axes.iter()
            .map(|a| GpuEval {
                axis: a.to_array(),
                speed_rad_s: 1.0,
                ..Default::default()
            })
            .collect()
    }

    /// Axes along a random great-circle arc and in a random cap: a curve and an area, as
    /// two and three rings reach.
    fn random_axes(rng: &mut SplitMix64, count: usize) -> Vec<Vec3> {
        let centre = rng.unit_vector();
        let other = rng.unit_vector().cross(centre).normalize();
        let mut axes = Vec::new();
        for k in 0..count {
            if k % 2 == 0 {
                let angle = rng.range(0.0, 2.0);
                axes.push((centre * angle.cos() + other * angle.sin()).as_vec3());
            } else {
                let d = rng.unit_vector();
                let near = (centre + 0.6 * d).normalize();
                axes.push(near.as_vec3());
            }
        }
        axes
    }

    #[test]
    fn the_lookup_radius_is_the_measured_one() {
        let measured = pixel_radius_deg(LOOKUP_NSIDE);
        assert!(
            (measured - LOOKUP_RADIUS_DEG).abs() < 1e-9,
            "measured {measured}, stated {LOOKUP_RADIUS_DEG}"
        );
    }

    /// The gather the GPU runs (buckets by lookup pixel, lists walked by least code)
    /// gives exactly the keys of folding every axis into its neighbourhood list: on
    /// arcs and caps, on axes crowded into a 0.05° cap (many per bucket), with stalls,
    /// and when a second batch of axes folds into keys that already hold the first's.
    #[test]
    fn the_gather_gives_exactly_the_keys_of_the_fold() {
        let tables = CoverTables::new(16);
        let mut rng = SplitMix64::new(11);
        for case in 0..6 {
            let mut axes = random_axes(&mut rng, [5, 300, 4000, 20_000, 2000, 9000][case]);
            if case >= 4 {
                let centre = rng.unit_vector();
                axes.extend(
                    (0..3000).map(|_| (centre + 0.001 * rng.unit_vector()).normalize().as_vec3()),
                );
            }
            let mut batch = evals(&axes);
            batch[0].speed_rad_s = 0.0;
            let (first, second) = batch.split_at(batch.len() / 3);
            let mut folded = vec![0u32; tables.target_count()];
            let mut gathered = folded.clone();
            // The GPU's split, and lanes with windows far smaller than its (a window
            // of 7 records cuts most crowded pixels).
            let mut split_keys = vec![folded.clone(); 4];
            for part in [first, second] {
                tables.fold(part, &mut folded);
                tables.gather_fold(part, &mut gathered);
                assert_eq!(folded, gathered, "case {case}");
                let records = 2 * part.len() as u32;
                for (keys, (lane_bits, window_records)) in
                    split_keys
                        .iter_mut()
                        .zip([(0, 7), (1, 100), (2, 7), (3, 1000)])
                {
                    let split = GatherSplit {
                        lane_bits,
                        window_records,
                        windows: records.div_ceil(window_records),
                        step_limit: 0,
                    };
                    tables.gather_walk(part, keys, split);
                    assert_eq!(&folded, keys, "case {case}, {split:?}");
                }
            }
            assert!(folded.iter().any(|&k| k != 0));
        }
    }

    /// Safe splits keep a vector of lanes within llvmpipe's loop budget (3 + 3 · pairs
    /// per vector · trips, `GatherSplit`), one window holds level 0's records at up to
    /// 65 536 samples per setup, and a split with a step limit stops within it too.
    #[test]
    fn gather_splits_stay_within_the_loop_budget() {
        let tables = CoverTables::new(16);
        let steps = tables.walk_steps;
        assert!(steps > 100 && steps < 1000, "{steps}");
        eprintln!(
            "walk_steps {steps}; safe windows {:?} records",
            [0, 2, 3].map(|bits| GatherSplit::safe(bits, u64::MAX, steps).window_records)
        );
        let passes = |split: GatherSplit, trips: u64| {
            3 + 3 * (VECTOR_LANES >> split.lane_bits).max(1) * trips
        };
        for records in [
            0u64,
            1,
            500,
            2000,
            7000,
            8192,
            131_072,
            500_000,
            4_000_000,
            1 << 28,
        ] {
            for crowded in [false, true] {
                let split = GatherSplit::for_records(records, steps, crowded);
                if split.step_limit == 0 {
                    let trips =
                        steps + u64::from(split.window_records).div_ceil(1 << split.lane_bits);
                    assert!(passes(split, trips) <= LOOP_BUDGET, "{records}: {split:?}");
                    assert!(
                        u64::from(split.windows) * u64::from(split.window_records) >= records,
                        "{records}: {split:?}"
                    );
                } else {
                    assert!(
                        (!crowded || records < CROWDED_RECORDS) && split.windows == 1,
                        "{records}: {split:?}"
                    );
                    assert!(
                        passes(split, split.step_limit.into()) <= LOOP_BUDGET,
                        "{split:?}"
                    );
                }
                if crowded && records <= 131_072 {
                    assert_eq!(split.windows, 1, "{records}: {split:?}");
                }
            }
        }
        assert_eq!(GatherSplit::for_records(2000, steps, true).lane_bits, 0);
    }

    /// Coverage counts exact and the largest gap within a degree of brute force; and
    /// where every target has an axis within 10° (a band around a great circle, as a
    /// full three-ring layout reaches, and scattered axes), the gap is exact: a target's
    /// distance is its key's, not a seed pixel centre's, which can lie up to 0.7° nearer.
    #[test]
    fn near_counts_are_exact_and_the_gap_is_within_a_degree_of_brute_force() {
        let tables = CoverTables::new(16);
        let mut rng = SplitMix64::new(7);
        for case in 0..8 {
            let axes = if case < 6 {
                random_axes(&mut rng, [3, 20, 200, 1000, 4000, 9000][case])
            } else {
                (0..[3000, 30_000][case - 6])
                    .map(|_| rng.unit_vector().as_vec3())
                    .collect()
            };
            let mut keys = vec![0u32; tables.target_count()];
            tables.fold(&evals(&axes), &mut keys);
            let flooded = tables.flood(&keys);
            let nearest = tables.nearest_cos(&keys, &flooded);
            let exact = brute_force(&tables, &axes);
            for (deg, code) in [2.0f32, 5.0, 10.0].map(|d: f32| (d, quantise(d.to_radians().cos())))
            {
                let ours = keys.iter().filter(|&&k| key_within(k, code)).count();
                let truth = exact
                    .iter()
                    .filter(|&&c| c >= deg.to_radians().cos())
                    .count();
                // Only a target within the key's rounding (0.001°) of the threshold may
                // differ.
                assert!(
                    ours.abs_diff(truth) <= 1,
                    "case {case}, {deg}°: {ours} targets, brute force {truth}"
                );
            }
            let gap = |cos: &[f32]| {
                cos.iter()
                    .fold(1.0f32, |m, &c| m.min(c))
                    .clamp(0.0, 1.0)
                    .acos()
                    .to_degrees()
            };
            let (ours, truth) = (gap(&nearest), gap(&exact));
            let all_near = keys.iter().all(|&k| k != 0);
            assert_eq!(all_near, case >= 6, "case {case}");
            let bound = if all_near { 0.01 } else { 1.0 };
            assert!(
                (ours - truth).abs() <= bound,
                "case {case}: max gap {ours:.3}°, brute force {truth:.3}°"
            );
        }
    }

    /// Every point lies within `fine_radius_deg` of its sub-pixel's centre, so that the
    /// gather's bounds (`least_angle`) hold: probed at the centres of the pixels at nside
    /// 1024 (16 per sub-pixel).
    #[test]
    fn sub_pixels_lie_within_their_radius() {
        let centres = pixel_centres(FINE_NSIDE);
        let worst = pixel_centres(crate::healpix::MAX_NSIDE)
            .iter()
            .map(|d| {
                let c = centres[vec_to_pixel_nest(FINE_NSIDE, d.as_vec3()) as usize];
                d.angle_between(c).to_degrees()
            })
            .fold(0.0f64, f64::max);
        let radius = fine_radius_deg();
        eprintln!(
            "sub-pixels at nside {FINE_NSIDE}: farthest probe {worst:.4} deg, radius {radius:.4} deg"
        );
        assert!(worst < radius / 1.05, "{worst} deg against {radius} deg");
    }

    #[test]
    fn the_target_grid_is_exactly_antipodal() {
        for nside in [1, 4, 16, 32] {
            let tables = CoverTables::new(nside);
            for entry in &tables.near {
                let (j, k) = (entry.index(), entry.antipode());
                assert_ne!(j, k);
                assert_eq!(
                    tables.target(k),
                    -tables.target(j),
                    "nside {nside}, target {j}"
                );
                assert_eq!(Vec3::from_array(entry.direction), tables.target(j));
            }
        }
    }

    #[test]
    fn every_target_near_an_axis_is_in_that_axis_list() {
        let tables = CoverTables::new(16);
        let cos_near = NEAR_DEG.to_radians().cos() as f32;
        let mut rng = SplitMix64::new(3);
        for _ in 0..2000 {
            let a = rng.unit_vector().as_vec3();
            let p = (vec_to_pixel_nest(SEED_NSIDE, a) >> 2) as usize;
            let list: Vec<u32> = tables.near
                [tables.near_offsets[p] as usize..tables.near_offsets[p + 1] as usize]
                .iter()
                .map(|entry| entry.index())
                .collect();
            for t in 0..tables.target_count() as u32 {
                if a.dot(tables.target(t)) >= cos_near {
                    assert!(
                        list.contains(&t),
                        "target {t} within 10° of {a} is not listed"
                    );
                }
            }
        }
    }
}
