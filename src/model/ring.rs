//! Ring geometry (MODEL.md §1): contact point, tangent basis, belt direction and the
//! contact samples of a point or patch contact.

use glam::DVec3;

use super::shape::Shape;

/// Below this sin(angle) between finger axis and contact normal the tangent basis is
/// undefined (the finger axis has no component in the tangent plane).
pub const PARALLEL_SIN_LIMIT: f64 = 1e-6;

/// How a ring touches the object (MODEL.md §1, "Contact patch").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactModel {
    /// The contact point p alone.
    Point,
    /// `samples` points spread across the belt width.
    Patch {
        /// Number of samples M across the belt (≥ 1).
        samples: u32,
    },
}

impl ContactModel {
    /// Number of samples per ring.
    pub fn samples_per_ring(&self) -> u32 {
        match *self {
            ContactModel::Point => 1,
            ContactModel::Patch { samples } => samples,
        }
    }
}

/// One ring as the physics sees it: where it touches and how its belt runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RingSpec {
    /// Direction d from the origin toward the contact (any length > 0).
    pub direction: DVec3,
    /// Axis f of the finger the ring is worn on (any length > 0).
    pub finger_axis: DVec3,
    /// Belt tilt α (degrees): 0 runs around the finger, 90 along it.
    pub tilt_deg: f64,
    /// Normal force N (N).
    pub normal_force_n: f64,
    /// Friction coefficient μ.
    pub friction: f64,
    /// Belt width w (mm), used by patch contacts.
    pub belt_width_mm: f64,
    /// Largest belt speed magnitude (mm/s).
    pub max_speed_mm_s: f64,
}

/// The geometry of one ring at its contact, independent of belt speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RingGeometry {
    /// Contact point p (mm).
    pub contact_mm: DVec3,
    /// Outward unit normal n at p.
    pub normal: DVec3,
    /// Unit finger axis in the tangent plane, e_f.
    pub finger_tangent: DVec3,
    /// Unit direction around the finger, e_c = n × e_f.
    pub around_finger: DVec3,
    /// Unit belt direction û = cos α e_c + sin α e_f.
    pub belt_dir: DVec3,
    /// Unit direction across the belt, l̂ = n × û.
    pub across_belt: DVec3,
}

/// The finger axis is (nearly) parallel to the contact normal, so the belt direction is
/// undefined.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("finger_axis {finger_axis} is parallel to the contact normal {normal}")]
pub struct ParallelFingerAxis {
    /// The finger axis given.
    pub finger_axis: DVec3,
    /// The contact normal it is parallel to.
    pub normal: DVec3,
}

/// Why a ring's geometry cannot be built.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum RingGeometryError {
    /// The belt direction is undefined.
    #[error(transparent)]
    Parallel(#[from] ParallelFingerAxis),
    /// The ring's ray does not meet the object (only a mesh can be missed).
    #[error("its ray along {direction} misses the object")]
    RayMisses {
        /// The ray direction (hand frame).
        direction: DVec3,
    },
}

impl RingGeometry {
    /// Computes the geometry of `ring` on `shape`.
    pub fn new(shape: &Shape, ring: &RingSpec) -> Result<Self, RingGeometryError> {
        Self::on_hit(shape.ray_cast(ring.direction), ring)
    }

    /// The geometry of `ring` on `shape` turned by `orientation` (hand frame): the ring
    /// and its finger stay where they are in the hand; the contact, normal and belt
    /// directions are re-found on the turned surface.
    pub fn turned(
        shape: &Shape,
        ring: &RingSpec,
        orientation: glam::DQuat,
    ) -> Result<Self, RingGeometryError> {
        Self::on_hit(shape.ray_cast_turned(ring.direction, orientation), ring)
    }

    fn on_hit(
        hit: Option<super::shape::SurfaceHit>,
        ring: &RingSpec,
    ) -> Result<Self, RingGeometryError> {
        let hit = hit.ok_or(RingGeometryError::RayMisses {
            direction: ring.direction,
        })?;
        let n = hit.normal;
        let f = ring.finger_axis.normalize();
        let in_plane = f - f.dot(n) * n;
        if in_plane.length() < PARALLEL_SIN_LIMIT {
            return Err(ParallelFingerAxis {
                finger_axis: ring.finger_axis,
                normal: n,
            }
            .into());
        }
        let finger_tangent = in_plane.normalize();
        let around_finger = n.cross(finger_tangent);
        let tilt_rad = ring.tilt_deg.to_radians();
        let belt_dir = tilt_rad.cos() * around_finger + tilt_rad.sin() * finger_tangent;
        Ok(Self {
            contact_mm: hit.point_mm,
            normal: n,
            finger_tangent,
            around_finger,
            belt_dir,
            across_belt: n.cross(belt_dir),
        })
    }

    /// Offsets t_j (mm) of the contact samples along l̂: the midpoints of M equal parts of
    /// [−w/2, w/2], or the single offset 0 for a point contact.
    pub fn sample_offsets_mm(contact: ContactModel, belt_width_mm: f64) -> Vec<f64> {
        match contact {
            ContactModel::Point => vec![0.0],
            ContactModel::Patch { samples } => {
                let m = f64::from(samples);
                (0..samples)
                    .map(|j| belt_width_mm * ((f64::from(j) + 0.5) / m - 0.5))
                    .collect()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(direction: DVec3, finger_axis: DVec3, tilt_deg: f64) -> RingSpec {
        RingSpec {
            direction,
            finger_axis,
            tilt_deg,
            normal_force_n: 1.0,
            friction: 0.8,
            belt_width_mm: 18.0,
            max_speed_mm_s: 10.0,
        }
    }

    #[test]
    fn tilt_zero_runs_around_the_finger_and_ninety_along_it() {
        let sphere = Shape::Sphere { radius_mm: 30.0 };
        let around = RingGeometry::new(&sphere, &ring(DVec3::X, DVec3::Z, 0.0)).unwrap();
        // n = x, e_f = z, e_c = x × z = −y.
        assert!((around.belt_dir - -DVec3::Y).length() < 1e-12);
        let along = RingGeometry::new(&sphere, &ring(DVec3::X, DVec3::Z, 90.0)).unwrap();
        assert!((along.belt_dir - DVec3::Z).length() < 1e-12);
        assert!((along.across_belt - DVec3::X.cross(DVec3::Z)).length() < 1e-12);
    }

    #[test]
    fn basis_is_orthonormal_and_tangent() {
        let sphere = Shape::Sphere { radius_mm: 30.0 };
        let g = RingGeometry::new(
            &sphere,
            &ring(DVec3::new(1.0, 0.3, 0.2), DVec3::new(0.1, 0.2, 1.0), 30.0),
        )
        .unwrap();
        for v in [g.finger_tangent, g.around_finger, g.belt_dir, g.across_belt] {
            assert!((v.length() - 1.0).abs() < 1e-12);
            assert!(v.dot(g.normal).abs() < 1e-12);
        }
        assert!(g.belt_dir.dot(g.across_belt).abs() < 1e-12);
    }

    #[test]
    fn parallel_finger_axis_is_an_error() {
        let sphere = Shape::Sphere { radius_mm: 30.0 };
        assert!(RingGeometry::new(&sphere, &ring(DVec3::Z, DVec3::Z * 2.0, 30.0)).is_err());
    }

    #[test]
    fn patch_offsets_are_midpoints() {
        let offsets = RingGeometry::sample_offsets_mm(ContactModel::Patch { samples: 3 }, 18.0);
        for (got, want) in offsets.iter().zip([-6.0, 0.0, 6.0]) {
            assert!((got - want).abs() < 1e-12, "{offsets:?}");
        }
        assert_eq!(offsets.len(), 3);
    }
}
