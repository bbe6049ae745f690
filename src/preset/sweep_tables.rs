//! The `[sweep]` and `[coverage]` tables: what a sweep varies and how axes are binned.

use glam::DVec3;

pub use crate::sweep::config::{
    CoverageConfig, DetourConfig, DetourCost, DirectionVariation, MAX_COVERAGE_NSIDE, MAX_SETUPS,
    MAX_SPEED_SAMPLES, MAX_TARGET_NSIDE, SweepConfig, TiltRange, TiltSweep, defaults,
    detour_defaults,
};

use super::reader::TableReader;
use super::{PresetError, fmt_vec};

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
        "orientation_samples",
        "per_orientation",
    ])?;
    if let Some(enabled) = detour.boolean("enabled")? {
        config.enabled = enabled;
    }
    if let Some(per_orientation) = detour.boolean("per_orientation")? {
        config.per_orientation = per_orientation;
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
    if let Some(samples) = detour.integer_in("orientation_samples", 16..=1 << 20)? {
        config.orientation_samples = samples as u32;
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
