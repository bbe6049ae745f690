//! The `[sweep]` and `[coverage]` tables: what a sweep varies and how axes are binned.

use glam::DVec3;

use super::reader::TableReader;
use super::{PresetError, fmt_vec};

/// Defaults of the sweep and coverage keys (documented in the README).
pub mod defaults {
    /// `[sweep] seed`.
    pub const SEED: u64 = 1;
    /// `[sweep] speed_samples`: speed directions per setup.
    pub const SPEED_SAMPLES: u32 = 4096;
    /// `[coverage] nside` of the coverage map.
    pub const NSIDE: u32 = 32;
    /// `[coverage] target_nside` of the grid the coverage metrics are measured on.
    pub const TARGET_NSIDE: u32 = 16;
    /// `[coverage] stall_rel`: |ω| below this fraction of max speed / max radius is a stall.
    pub const STALL_REL: f64 = 1e-3;
    /// `[coverage] tolerance`: refinement stops when coverage_5deg and coverage_10deg
    /// change by less than this between levels.
    pub const TOLERANCE: f64 = 0.005;
    /// `[coverage] gap_tolerance_deg`: … and max_gap_deg by less than this (degrees).
    pub const GAP_TOLERANCE_DEG: f64 = 1.0;
    /// `[coverage] refine_levels`: deepest refinement of the speed grid (0: level 0 only).
    pub const REFINE_LEVELS: u32 = 10;
    /// `[coverage] refine_budget`: most samples per setup, as a multiple of level 0's.
    pub const REFINE_BUDGET: u32 = 64;
    /// `[coverage] refine_deg`: a cell refines when a neighbour's ω is further than this
    /// (degrees). 8°: any direction between two samples 8° apart is within 4° of one of
    /// them, inside the 5° and 10° circles the tolerance is about.
    pub const REFINE_DEG: f64 = 8.0;
}

/// Defaults of the `[detour]` keys.
pub mod detour_defaults {
    /// `[detour] grid_deg`: SO(3) grid step.
    pub const GRID_DEG: f64 = 15.0;
    /// `[detour] axis_nside`: HEALPix nside the reachable axes are coarsened to.
    pub const AXIS_NSIDE: u32 = 4;
    /// `[detour] targets`: random target rotations for the statistics.
    pub const TARGETS: u32 = 256;
    /// `[detour] max_sweeps`.
    pub const MAX_SWEEPS: u32 = 400;
    /// `[detour] map_nside`: HEALPix nside of the detour maps.
    pub const MAP_NSIDE: u32 = 8;
}

/// What a plan's time counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DetourCost {
    /// Seconds, every axis at its speed from the coverage map.
    Time,
    /// Radians turned, every axis at unit speed.
    Angle,
    /// Millijoules of frictional energy (MODEL.md §8), every axis at the speeds of the
    /// map's fastest or least-energy solve for it.
    Energy,
}

impl DetourCost {
    /// The name used in presets and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            DetourCost::Time => "time",
            DetourCost::Angle => "angle",
            DetourCost::Energy => "energy",
        }
    }
}

/// The `[detour]` table (MODEL.md §5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetourConfig {
    /// Whether `ringsweep sweep` computes detours.
    pub enabled: bool,
    /// SO(3) grid step (degrees).
    pub grid_deg: f64,
    /// Reachable axes are coarsened to this HEALPix nside (≤ the coverage nside).
    pub axis_nside: u32,
    /// Random target rotations for the statistics.
    pub targets: u32,
    /// Time or angle.
    pub cost: DetourCost,
    /// Most value-iteration sweeps.
    pub max_sweeps: u32,
    /// HEALPix nside of the 90° and 180° detour maps.
    pub map_nside: u32,
}

impl Default for DetourConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            grid_deg: detour_defaults::GRID_DEG,
            axis_nside: detour_defaults::AXIS_NSIDE,
            targets: detour_defaults::TARGETS,
            cost: DetourCost::Time,
            max_sweeps: detour_defaults::MAX_SWEEPS,
            map_nside: detour_defaults::MAP_NSIDE,
        }
    }
}

/// Reads `[detour]` (absent: defaults); `coverage_nside` bounds `axis_nside`.
pub fn read_detour(
    detour: Option<TableReader>,
    coverage_nside: u32,
) -> Result<DetourConfig, PresetError> {
    let mut config = DetourConfig::default();
    let Some(detour) = detour else {
        return Ok(config);
    };
    detour.deny_unknown(&[
        "enabled",
        "grid_deg",
        "axis_nside",
        "targets",
        "cost",
        "max_sweeps",
        "map_nside",
    ])?;
    if let Some(enabled) = detour.boolean("enabled")? {
        config.enabled = enabled;
    }
    if let Some(grid) = detour.positive("grid_deg")? {
        if !(2.0..=45.0).contains(&grid) {
            return Err(detour.error(
                "grid_deg",
                format!("must be in 2..=45 degrees, found {grid}"),
            ));
        }
        config.grid_deg = grid;
    }
    for (key, slot, max) in [
        (
            "axis_nside",
            &mut config.axis_nside,
            i64::from(coverage_nside),
        ),
        ("map_nside", &mut config.map_nside, 64),
    ] {
        if let Some(n) = detour.integer_in(key, 1..=max)? {
            if !(n as u32).is_power_of_two() {
                return Err(detour.error(key, format!("must be a power of two, found {n}")));
            }
            *slot = n as u32;
        }
    }
    if let Some(targets) = detour.integer_in("targets", 1..=1_000_000)? {
        config.targets = targets as u32;
    }
    if let Some(sweeps) = detour.integer_in("max_sweeps", 1..=100_000)? {
        config.max_sweeps = sweeps as u32;
    }
    config.cost = match detour.string("cost")?.as_deref() {
        None | Some("time") => DetourCost::Time,
        Some("angle") => DetourCost::Angle,
        Some("energy") => DetourCost::Energy,
        Some(other) => {
            return Err(detour.error(
                "cost",
                format!("unknown cost `{other}`; expected time, angle or energy"),
            ));
        }
    };
    Ok(config)
}

/// Most setups one sweep may enumerate.
pub const MAX_SETUPS: u64 = 1 << 24;
/// Most speed samples per setup.
pub const MAX_SPEED_SAMPLES: i64 = 1 << 28;
/// Largest coverage / target nside accepted.
pub const MAX_COVERAGE_NSIDE: i64 = 256;
/// Largest `[coverage] target_nside`.
pub const MAX_TARGET_NSIDE: u32 = 32;

/// Evenly spaced tilts `from..=to` in `steps` values (one value, `from`, when steps = 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TiltRange {
    /// First tilt (degrees).
    pub from_deg: f64,
    /// Last tilt (degrees).
    pub to_deg: f64,
    /// Number of values (≥ 1).
    pub steps: u32,
}

impl TiltRange {
    /// The `i`-th value.
    pub fn value_deg(&self, i: u32) -> f64 {
        if self.steps <= 1 {
            self.from_deg
        } else {
            self.from_deg + (self.to_deg - self.from_deg) * f64::from(i) / f64::from(self.steps - 1)
        }
    }
}

/// How ring tilts vary across setups.
#[derive(Clone, Debug, PartialEq)]
pub enum TiltSweep {
    /// Every ring keeps its own `tilt_deg`.
    Fixed,
    /// One tilt for all rings, over a range.
    AllRings(TiltRange),
    /// A range per ring (`None`: keeps its `tilt_deg`); setups are the Cartesian product.
    PerRing(Vec<Option<TiltRange>>),
}

/// How one ring's contact direction varies across setups.
#[derive(Clone, Debug, PartialEq)]
pub enum DirectionVariation {
    /// The preset's direction only.
    Nominal,
    /// Variant 0 is the preset's direction, variants 1.. are seeded random directions
    /// uniform inside a cone of `half_angle_deg` around it.
    Cone {
        /// Cone half-angle (degrees).
        half_angle_deg: f64,
        /// Number of variants, the nominal one included.
        variants: u32,
    },
    /// Exactly these directions.
    Alternatives(Vec<DVec3>),
}

/// The `[sweep]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepConfig {
    /// Seed of every random choice (speed samples, direction perturbations).
    pub seed: u64,
    /// Speed directions sampled per setup on the surface of the box |s_i| ≤ max_speed_i.
    pub speed_samples: u32,
    /// Tilt variation.
    pub tilt: TiltSweep,
    /// Direction variation per ring, in ring order.
    pub directions: Vec<DirectionVariation>,
}

/// The `[coverage]` table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoverageConfig {
    /// HEALPix nside of the coverage map (nested, power of two).
    pub nside: u32,
    /// HEALPix nside of the fixed target grid the coverage metrics are measured on.
    pub target_nside: u32,
    /// Stall floor as a fraction of max belt speed / max contact radius (rad/s).
    pub stall_rel: f64,
    /// Refinement stops when coverage_5deg and coverage_10deg change by less than this.
    pub tolerance: f64,
    /// … and max_gap_deg by less than this (degrees).
    pub gap_tolerance_deg: f64,
    /// Deepest refinement level of the speed grid (0: the uniform level 0 only).
    pub refine_levels: u32,
    /// Most samples per setup, as a multiple of level 0's.
    pub refine_budget: u32,
    /// A cell refines when a neighbour's ω is further than this (degrees).
    pub refine_deg: f64,
}

impl Default for CoverageConfig {
    fn default() -> Self {
        Self {
            nside: defaults::NSIDE,
            target_nside: defaults::TARGET_NSIDE,
            stall_rel: defaults::STALL_REL,
            tolerance: defaults::TOLERANCE,
            gap_tolerance_deg: defaults::GAP_TOLERANCE_DEG,
            refine_levels: defaults::REFINE_LEVELS,
            refine_budget: defaults::REFINE_BUDGET,
            refine_deg: defaults::REFINE_DEG,
        }
    }
}

impl SweepConfig {
    /// One setup (the preset's own tilts and directions), default speed sampling.
    pub fn single(rings: usize) -> Self {
        Self {
            seed: defaults::SEED,
            speed_samples: defaults::SPEED_SAMPLES,
            tilt: TiltSweep::Fixed,
            directions: vec![DirectionVariation::Nominal; rings],
        }
    }
}

fn read_range(table: &TableReader, key: &str) -> Result<TiltRange, PresetError> {
    let range = table
        .sub_table(key)?
        .ok_or_else(|| table.error(key, "expected a table { from = .., to = .., steps = .. }"))?;
    range.deny_unknown(&["from", "to", "steps"])?;
    let from = range.number("from")?;
    let from_deg = range.required("from", from, "the first tilt in degrees")?;
    let to = range.number("to")?;
    let to_deg = range.required("to", to, "the last tilt in degrees")?;
    let steps = range.integer_in("steps", 1..=100_000)?;
    let steps = range.required("steps", steps, "the number of tilts (≥ 1)")? as u32;
    Ok(TiltRange {
        from_deg,
        to_deg,
        steps,
    })
}

fn ring_index(table: &TableReader, key: &str, labels: &[String]) -> Result<usize, PresetError> {
    labels.iter().position(|l| l == key).ok_or_else(|| {
        table.error(
            key,
            format!(
                "no ring labelled `{key}`; rings are: {}",
                super::short_list(labels, 8)
            ),
        )
    })
}

/// Reads `[sweep]` (absent: one setup).
pub fn read_sweep(
    sweep: Option<TableReader>,
    labels: &[String],
) -> Result<SweepConfig, PresetError> {
    let mut config = SweepConfig::single(labels.len());
    let Some(sweep) = sweep else {
        return Ok(config);
    };
    sweep.deny_unknown(&[
        "seed",
        "speed_samples",
        "tilt_deg",
        "ring_tilt_deg",
        "directions",
    ])?;
    if let Some(seed) = sweep.integer_in("seed", 0..=i64::MAX)? {
        config.seed = seed as u64;
    }
    if let Some(samples) = sweep.integer_in("speed_samples", 1..=MAX_SPEED_SAMPLES)? {
        config.speed_samples = samples as u32;
    }
    let all = sweep.table.contains_key("tilt_deg");
    let per_ring = sweep.table.contains_key("ring_tilt_deg");
    if all && per_ring {
        return Err(sweep.error(
            "ring_tilt_deg",
            "give either tilt_deg (one tilt for all rings) or ring_tilt_deg (per ring), not both",
        ));
    }
    if all {
        config.tilt = TiltSweep::AllRings(read_range(&sweep, "tilt_deg")?);
    }
    if let Some(table) = sweep.sub_table("ring_tilt_deg")? {
        let mut ranges = vec![None; labels.len()];
        for key in table.table.keys() {
            ranges[ring_index(&table, key, labels)?] = Some(read_range(&table, key)?);
        }
        config.tilt = TiltSweep::PerRing(ranges);
    }
    if let Some(table) = sweep.sub_table("directions")? {
        for key in table.table.keys() {
            let ring = ring_index(&table, key, labels)?;
            let entry = table
                .sub_table(key)?
                .ok_or_else(|| table.error(key, "expected a table"))?;
            config.directions[ring] = read_direction_variation(&entry)?;
        }
    }
    Ok(config)
}

fn read_direction_variation(entry: &TableReader) -> Result<DirectionVariation, PresetError> {
    entry.deny_unknown(&["cone_deg", "variants", "alternatives"])?;
    let has_cone = entry.table.contains_key("cone_deg") || entry.table.contains_key("variants");
    let has_list = entry.table.contains_key("alternatives");
    if has_cone == has_list {
        return Err(entry.table_error(
            "give either cone_deg and variants (seeded perturbations) or alternatives (a list of directions)",
        ));
    }
    if has_cone {
        let cone = entry.positive("cone_deg")?;
        let half_angle_deg = entry.required("cone_deg", cone, "the cone half-angle in degrees")?;
        if half_angle_deg > 90.0 {
            return Err(entry.error(
                "cone_deg",
                format!("must be at most 90, found {half_angle_deg}"),
            ));
        }
        let variants = entry.integer_in("variants", 1..=100_000)?;
        let variants = entry.required("variants", variants, "the number of directions (≥ 1)")?;
        return Ok(DirectionVariation::Cone {
            half_angle_deg,
            variants: variants as u32,
        });
    }
    let list = match entry.table.get("alternatives") {
        Some(toml::Value::Array(items)) if !items.is_empty() => items,
        _ => {
            return Err(entry.error(
                "alternatives",
                "expected a non-empty array of [x, y, z] directions",
            ));
        }
    };
    let mut directions = Vec::new();
    for (i, item) in list.iter().enumerate() {
        let mut probe = toml::Table::new();
        probe.insert(format!("alternatives[{i}]"), item.clone());
        let reader = TableReader {
            origin: entry.origin,
            prefix: entry.prefix.clone(),
            table: &probe,
        };
        let key = format!("alternatives[{i}]");
        let v = reader.vec3(&key)?.unwrap_or(DVec3::ZERO);
        if v.length() < 1e-9 {
            return Err(reader.error(
                &key,
                format!("must not be the zero vector, found {}", fmt_vec(v)),
            ));
        }
        directions.push(v);
    }
    Ok(DirectionVariation::Alternatives(directions))
}

/// Reads `[coverage]` (absent: defaults).
pub fn read_coverage(coverage: Option<TableReader>) -> Result<CoverageConfig, PresetError> {
    let mut config = CoverageConfig::default();
    let Some(coverage) = coverage else {
        return Ok(config);
    };
    coverage.deny_unknown(&[
        "nside",
        "target_nside",
        "stall_rel",
        "tolerance",
        "gap_tolerance_deg",
        "refine_levels",
        "refine_budget",
        "refine_deg",
    ])?;
    for (key, slot) in [
        ("nside", &mut config.nside),
        ("target_nside", &mut config.target_nside),
    ] {
        if let Some(n) = coverage.integer_in(key, 1..=MAX_COVERAGE_NSIDE)? {
            if !(n as u32).is_power_of_two() {
                return Err(coverage.error(key, format!("must be a power of two, found {n}")));
            }
            *slot = n as u32;
        }
    }
    if config.target_nside > MAX_TARGET_NSIDE {
        return Err(coverage.error(
            "target_nside",
            format!(
                "at most {MAX_TARGET_NSIDE}, found {}: every reached axis visits each target within 10° of it, about 30 × (target_nside / 16)² of them",
                config.target_nside
            ),
        ));
    }
    if let Some(stall) = coverage.positive("stall_rel")? {
        if stall >= 1.0 {
            return Err(coverage.error("stall_rel", format!("must be below 1, found {stall}")));
        }
        config.stall_rel = stall;
    }
    if let Some(tolerance) = coverage.positive("tolerance")? {
        if tolerance >= 1.0 {
            return Err(coverage.error(
                "tolerance",
                format!("a share of the sphere below 1, found {tolerance}"),
            ));
        }
        config.tolerance = tolerance;
    }
    if let Some(gap) = coverage.positive("gap_tolerance_deg")? {
        config.gap_tolerance_deg = gap;
    }
    if let Some(levels) = coverage.integer_in(
        "refine_levels",
        0..=i64::from(crate::sweep::speed_grid::MAX_LEVEL),
    )? {
        config.refine_levels = levels as u32;
    }
    if let Some(budget) = coverage.integer_in("refine_budget", 1..=1024)? {
        config.refine_budget = budget as u32;
    }
    if let Some(deg) = coverage.positive("refine_deg")? {
        if deg >= 90.0 {
            return Err(coverage.error(
                "refine_deg",
                format!("an angle below 90 degrees, found {deg}"),
            ));
        }
        config.refine_deg = deg;
    }
    Ok(config)
}
