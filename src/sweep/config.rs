//! What a sweep, its coverage metrics and its detours are configured with: the types the
//! preset reader fills from `[sweep]`, `[coverage]` and `[detour]` (`preset::sweep_tables`)
//! and the engine runs from. Defaults are documented in the README.

use glam::DVec3;

use crate::model::{Layout, Motion};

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
    /// `[detour] orientation_samples`: speed samples per orientation of the
    /// per-orientation reachability (shapes whose contacts move). 2048 speed directions
    /// are about 4.5° apart for three rings, finer than the 15° action pixels.
    pub const ORIENTATION_SAMPLES: u32 = 2048;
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
    /// Speed samples per orientation of the per-orientation reachability.
    pub orientation_samples: u32,
    /// Whether `ringsweep sweep` adds the per-orientation statistics of every setup whose
    /// contacts move (a per-orientation reachability per setup: seconds to a minute each).
    pub per_orientation: bool,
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
            orientation_samples: detour_defaults::ORIENTATION_SAMPLES,
            per_orientation: false,
        }
    }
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

/// Everything a sweep is planned from: the layout, its ring labels, the motion mode and
/// the `[sweep]` and `[coverage]` configuration (a preset gives one with
/// `Preset::sweep_spec`).
#[derive(Clone, Copy, Debug)]
pub struct SweepSpec<'a> {
    /// Name for messages.
    pub name: &'a str,
    /// The rings and the object.
    pub layout: &'a Layout,
    /// Ring labels, in ring order.
    pub labels: &'a [String],
    /// Rotation or twist.
    pub motion: &'a Motion,
    /// What varies across setups, and the speed sampling.
    pub sweep: &'a SweepConfig,
    /// How axes are binned and measured.
    pub coverage: &'a CoverageConfig,
}
