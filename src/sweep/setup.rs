//! Setups: one (tilts, contact directions) choice each (MODEL.md §7). A sweep's setups are
//! the Cartesian product of its factors, enumerated by index so that huge sweeps need no
//! list in memory.

use glam::DVec3;

use super::config::{DirectionVariation, MAX_SETUPS, SweepSpec, TiltSweep};
use crate::model::fmt_vec;
use crate::model::{Layout, LayoutError, RingSpec};
use crate::rng::SplitMix64;

/// A setup could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// Too many setups.
    #[error("the sweep has {count} setups; at most {max} are supported (reduce steps or variants)")]
    TooMany {
        /// Setups requested.
        count: u128,
        /// The limit.
        max: u64,
    },
    /// A ring's geometry is invalid in this setup.
    #[error("setup {setup}: ring `{label}` at direction {direction}: {source}")]
    Geometry {
        /// Setup index.
        setup: u64,
        /// Ring label.
        label: String,
        /// Direction in this setup.
        direction: String,
        /// The geometry error (boxed: it is rare and large).
        source: Box<LayoutError>,
    },
}

/// One setup: tilts and directions of every ring, and the resulting layout.
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    /// Index in its sweep.
    pub index: u64,
    /// Tilt of each ring (degrees).
    pub tilt_deg: Vec<f64>,
    /// Contact direction of each ring (as given, not normalised).
    pub directions: Vec<DVec3>,
    /// Layout with computed geometry.
    pub layout: Layout,
}

/// One factor of the product: a list of alternatives for some rings.
#[derive(Clone, Debug)]
enum Factor {
    /// The same tilt on every ring.
    TiltAll(Vec<f64>),
    /// Tilt of one ring.
    TiltRing(usize, Vec<f64>),
    /// Direction of one ring.
    Direction(usize, Vec<DVec3>),
}

impl Factor {
    fn len(&self) -> usize {
        match self {
            Factor::TiltAll(v) | Factor::TiltRing(_, v) => v.len(),
            Factor::Direction(_, v) => v.len(),
        }
    }
}

/// All setups of a preset's sweep.
#[derive(Clone, Debug)]
pub struct SetupSpace {
    base: Layout,
    labels: Vec<String>,
    /// Slowest-varying first: tilts, then directions, in ring order.
    factors: Vec<Factor>,
    count: u64,
}

/// A seeded uniform direction inside the cone of `half_angle_deg` around `axis`.
fn direction_in_cone(rng: &mut SplitMix64, axis: DVec3, half_angle_deg: f64) -> DVec3 {
    let axis = axis.normalize();
    let cos_max = half_angle_deg.to_radians().cos();
    let cos_theta = 1.0 - rng.uniform() * (1.0 - cos_max);
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = rng.range(0.0, std::f64::consts::TAU);
    let (e1, e2) = axis.any_orthonormal_pair();
    axis * cos_theta + (e1 * phi.cos() + e2 * phi.sin()) * sin_theta
}

impl SetupSpace {
    /// The setups of `spec`'s `[sweep]`.
    pub fn new(spec: &SweepSpec) -> Result<Self, SetupError> {
        let sweep = spec.sweep;
        let mut factors = Vec::new();
        match &sweep.tilt {
            TiltSweep::Fixed => {}
            TiltSweep::AllRings(range) => factors.push(Factor::TiltAll(
                (0..range.steps).map(|i| range.value_deg(i)).collect(),
            )),
            TiltSweep::PerRing(ranges) => {
                for (ring, range) in ranges.iter().enumerate() {
                    if let Some(range) = range {
                        factors.push(Factor::TiltRing(
                            ring,
                            (0..range.steps).map(|i| range.value_deg(i)).collect(),
                        ));
                    }
                }
            }
        }
        for (ring, variation) in sweep.directions.iter().enumerate() {
            let nominal = spec.layout.rings[ring].direction;
            match variation {
                DirectionVariation::Nominal => {}
                DirectionVariation::Cone {
                    half_angle_deg,
                    variants,
                } => {
                    // One stream per ring, so adding a ring does not move the others.
                    let mut rng = SplitMix64::new(
                        sweep.seed
                            ^ (0xD1B5_4A32_D192_ED03 ^ ring as u64)
                                .wrapping_mul(0x9E37_79B9_7F4A_7C15),
                    );
                    let mut list = vec![nominal];
                    for _ in 1..*variants {
                        list.push(direction_in_cone(&mut rng, nominal, *half_angle_deg));
                    }
                    factors.push(Factor::Direction(ring, list));
                }
                DirectionVariation::Alternatives(list) => {
                    factors.push(Factor::Direction(ring, list.clone()));
                }
            }
        }
        let count: u128 = factors.iter().map(|f| f.len() as u128).product();
        if count > u128::from(MAX_SETUPS) {
            return Err(SetupError::TooMany {
                count,
                max: MAX_SETUPS,
            });
        }
        Ok(Self {
            base: spec.layout.clone(),
            labels: spec.labels.to_vec(),
            factors,
            count: count as u64,
        })
    }

    /// Number of setups.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Number of rings in every setup.
    pub fn ring_count(&self) -> usize {
        self.base.rings.len()
    }

    /// The base layout (the preset's own).
    pub fn base(&self) -> &Layout {
        &self.base
    }

    /// Setup `index` (< count).
    pub fn setup(&self, index: u64) -> Result<Setup, SetupError> {
        let mut rings: Vec<RingSpec> = self.base.rings.clone();
        let mut rest = index;
        // Mixed radix, last factor fastest.
        let mut digits = vec![0usize; self.factors.len()];
        for (slot, factor) in digits.iter_mut().zip(&self.factors).rev() {
            let n = factor.len() as u64;
            *slot = (rest % n) as usize;
            rest /= n;
        }
        for (digit, factor) in digits.iter().zip(&self.factors) {
            match factor {
                Factor::TiltAll(values) => {
                    for ring in &mut rings {
                        ring.tilt_deg = values[*digit];
                    }
                }
                Factor::TiltRing(ring, values) => rings[*ring].tilt_deg = values[*digit],
                Factor::Direction(ring, values) => rings[*ring].direction = values[*digit],
            }
        }
        let tilt_deg = rings.iter().map(|r| r.tilt_deg).collect();
        let directions: Vec<DVec3> = rings.iter().map(|r| r.direction).collect();
        let layout =
            Layout::new(self.base.shape.clone(), rings, self.base.contact).map_err(|source| {
                SetupError::Geometry {
                    setup: index,
                    label: self.labels[source.ring].clone(),
                    direction: fmt_vec(directions[source.ring]),
                    source: Box::new(source),
                }
            })?;
        Ok(Setup {
            index,
            tilt_deg,
            directions,
            layout,
        })
    }
}
