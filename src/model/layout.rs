//! A ring layout on an object: the geometry of every ring, and the contact samples that the
//! equilibrium solvers take for a given vector of belt speeds.

use glam::DVec3;

use super::ring::{ContactModel, RingGeometry, RingGeometryError, RingSpec};
use super::shape::Shape;

/// One friction sample of a contact (MODEL.md §1, q_ij with weight c_ij).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSample {
    /// Sample point q (mm, hand frame).
    pub point_mm: DVec3,
    /// Outward unit normal n of the ring's contact.
    pub normal: DVec3,
    /// Belt velocity u = s û (mm/s), in the tangent plane.
    pub belt_velocity_mm_s: DVec3,
    /// Friction weight c = μ N / M (N).
    pub weight_n: f64,
    /// Index of the ring this sample belongs to.
    pub ring: usize,
}

/// A ring whose geometry could not be built.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("ring {ring}: {source}")]
pub struct LayoutError {
    /// Index of the ring (0-based).
    pub ring: usize,
    /// What is wrong with it.
    pub source: RingGeometryError,
}

/// Rings on an object with a contact model: everything but the belt speeds.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// The object.
    pub shape: Shape,
    /// The rings as specified.
    pub rings: Vec<RingSpec>,
    /// Point or patch contact.
    pub contact: ContactModel,
    /// The geometry of each ring, same order as `rings`.
    pub geometry: Vec<RingGeometry>,
}

impl Layout {
    /// Builds the layout, computing each ring's contact geometry.
    pub fn new(
        shape: Shape,
        rings: Vec<RingSpec>,
        contact: ContactModel,
    ) -> Result<Self, LayoutError> {
        let geometry = rings
            .iter()
            .enumerate()
            .map(|(ring, spec)| {
                RingGeometry::new(&shape, spec).map_err(|source| LayoutError { ring, source })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            shape,
            rings,
            contact,
            geometry,
        })
    }

    /// The layout with the object turned by `orientation` (hand frame) from the pose of
    /// `shape`: every ring's contact, normal and belt directions re-found on the turned
    /// surface (the rings and fingers stay put). `shape` keeps describing the unturned
    /// pose; only `geometry` changes. A sphere's geometry is the same at every
    /// orientation.
    pub fn turned(&self, orientation: glam::DQuat) -> Result<Self, LayoutError> {
        let geometry = self
            .rings
            .iter()
            .enumerate()
            .map(|(ring, spec)| {
                RingGeometry::turned(&self.shape, spec, orientation)
                    .map_err(|source| LayoutError { ring, source })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            geometry,
            ..self.clone()
        })
    }

    /// Every ring's grasp with the object turned by `orientation` (see `model::grasp`).
    pub fn grasps(
        &self,
        orientation: glam::DQuat,
        limits: &super::grasp::GraspLimits,
    ) -> Vec<super::grasp::RingGrasp> {
        self.rings
            .iter()
            .map(|ring| self.shape.grasp(ring.direction, orientation, limits))
            .collect()
    }

    /// Every ring's largest belt speed (mm/s), in ring order.
    pub fn max_speeds_mm_s(&self) -> Vec<f64> {
        self.rings.iter().map(|r| r.max_speed_mm_s).collect()
    }

    /// Whether the contacts move as the object turns (every shape but the sphere).
    pub fn contacts_move(&self) -> bool {
        !matches!(self.shape, Shape::Sphere { .. })
    }

    /// The contact samples for belt speeds `speeds_mm_s` (one per ring, signed).
    ///
    /// Panics are impossible here; a length mismatch uses the shorter of the two lists, so
    /// callers validate the speed count first (the CLI and sweeps do).
    pub fn samples(&self, speeds_mm_s: &[f64]) -> Vec<ContactSample> {
        let mut samples = Vec::new();
        for (ring, ((spec, geometry), &speed)) in self
            .rings
            .iter()
            .zip(&self.geometry)
            .zip(speeds_mm_s)
            .enumerate()
        {
            let offsets = RingGeometry::sample_offsets_mm(self.contact, spec.belt_width_mm);
            let weight_n = spec.friction * spec.normal_force_n / offsets.len() as f64;
            for offset_mm in offsets {
                samples.push(ContactSample {
                    point_mm: geometry.contact_mm + offset_mm * geometry.across_belt,
                    normal: geometry.normal,
                    belt_velocity_mm_s: speed * geometry.belt_dir,
                    weight_n,
                    ring,
                });
            }
        }
        samples
    }
}
