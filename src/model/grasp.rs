//! Whether a ring can hold the object where its ray meets it (MODEL.md §5: the compliant
//! finger follows the surface as the object turns, but not over an edge or onto a face
//! that turns away from it). A ring's grasp is unusable when its contact lies within
//! `edge_margin_mm` of an edge or vertex, or when the surface normal there is more than
//! `max_normal_angle_deg` from the ring's ray (the finger would slide off). Spheres and
//! ellipsoids have no edges; only the normal's angle can rule out a grasp on them.

use glam::{DQuat, DVec3};

use super::shape::Shape;

/// The limits of a usable grasp (`[grasp]` in a preset).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraspLimits {
    /// A contact nearer than this to an edge or vertex is unusable (mm, ≥ 0).
    pub edge_margin_mm: f64,
    /// A contact whose normal is farther than this from the ring's ray is unusable
    /// (degrees, in (0, 90]).
    pub max_normal_angle_deg: f64,
}

impl Default for GraspLimits {
    fn default() -> Self {
        Self {
            edge_margin_mm: 1.0,
            max_normal_angle_deg: 60.0,
        }
    }
}

/// Why a ring cannot hold the object.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum GraspProblem {
    /// The ring's ray does not meet the object (a mesh only).
    #[error("the ray misses the object")]
    Misses,
    /// The contact is too near an edge or vertex.
    #[error("contact {distance_mm:.2} mm from an edge (margin {margin_mm} mm)")]
    NearEdge {
        /// Distance from the contact to the nearest edge (mm).
        distance_mm: f64,
        /// The margin (mm).
        margin_mm: f64,
    },
    /// The surface turns away from the ring.
    #[error("normal {angle_deg:.1} deg from the ray (limit {limit_deg} deg)")]
    Steep {
        /// Angle between the normal and the ray (degrees).
        angle_deg: f64,
        /// The limit (degrees).
        limit_deg: f64,
    },
}

/// One ring's grasp at one orientation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RingGrasp {
    /// Distance from the contact to the nearest edge or vertex (mm); `None` on a smooth
    /// shape.
    pub edge_distance_mm: Option<f64>,
    /// Angle between the contact normal and the ring's ray (degrees).
    pub normal_angle_deg: f64,
    /// Why the grasp is unusable, if it is.
    pub problem: Option<GraspProblem>,
    /// The piece of the surface the contact is on ([`super::SurfaceHit::face`]; `None`
    /// when the ray misses).
    pub face: Option<u32>,
}

impl RingGrasp {
    /// Whether the ring can hold the object here.
    pub fn usable(&self) -> bool {
        self.problem.is_none()
    }
}

impl Shape {
    /// Distance (mm) from a point on the surface (object frame) to the nearest edge or
    /// vertex: a box's face edges, a cylinder's rims; `None` for the sphere and the
    /// ellipsoid, which have none.
    pub fn edge_distance_mm(&self, point_mm: DVec3) -> Option<f64> {
        match self {
            Shape::Sphere { .. } | Shape::Ellipsoid { .. } => None,
            Shape::Mesh(mesh) => mesh.edge_distance_mm(point_mm),
            &Shape::Box { half_extents_mm } => {
                // The face the point is on is the axis it is farthest out along, relative
                // to the half extent; its edges are where either other coordinate meets
                // its half extent.
                let relative = point_mm.abs() / half_extents_mm;
                let face = if relative.x >= relative.y && relative.x >= relative.z {
                    0
                } else if relative.y >= relative.z {
                    1
                } else {
                    2
                };
                (0..3)
                    .filter(|&axis| axis != face)
                    .map(|axis| half_extents_mm[axis] - point_mm[axis].abs())
                    .reduce(f64::min)
                    .map(|d| d.max(0.0))
            }
            &Shape::Cylinder {
                radius_mm,
                half_length_mm,
            } => {
                let radial = point_mm.truncate().length();
                // On the side (where it is relatively nearer the side than a cap): the
                // distance along it to the nearer rim; on a cap: to the rim across it.
                let on_side = (radius_mm - radial) / radius_mm
                    <= (half_length_mm - point_mm.z.abs()) / half_length_mm;
                let distance = if on_side {
                    half_length_mm - point_mm.z.abs()
                } else {
                    radius_mm - radial
                };
                Some(distance.max(0.0))
            }
        }
    }

    /// Whether a ring whose ray runs along `direction` (hand frame) can hold this shape
    /// turned by `orientation` from its pose.
    pub fn grasp(&self, direction: DVec3, orientation: DQuat, limits: &GraspLimits) -> RingGrasp {
        let d = direction.normalize();
        let Some(hit) = self.ray_cast_turned(d, orientation) else {
            return RingGrasp {
                edge_distance_mm: None,
                normal_angle_deg: 90.0,
                problem: Some(GraspProblem::Misses),
                face: None,
            };
        };
        let normal_angle_deg = hit.normal.dot(d).clamp(-1.0, 1.0).acos().to_degrees();
        let edge_distance_mm = self.edge_distance_mm(orientation.inverse() * hit.point_mm);
        let problem = match edge_distance_mm {
            Some(distance_mm) if distance_mm < limits.edge_margin_mm => {
                Some(GraspProblem::NearEdge {
                    distance_mm,
                    margin_mm: limits.edge_margin_mm,
                })
            }
            _ if normal_angle_deg > limits.max_normal_angle_deg => Some(GraspProblem::Steep {
                angle_deg: normal_angle_deg,
                limit_deg: limits.max_normal_angle_deg,
            }),
            _ => None,
        };
        RingGrasp {
            edge_distance_mm,
            normal_angle_deg,
            problem,
            face: Some(hit.face),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edge_distances_and_normal_angles_by_hand() {
        let cube = Shape::Box {
            half_extents_mm: DVec3::splat(25.0),
        };
        let limits = GraspLimits::default();
        // Straight at a face centre: 25 mm from every edge, the normal along the ray.
        let centre = cube.grasp(DVec3::X, DQuat::IDENTITY, &limits);
        assert!((centre.edge_distance_mm.unwrap() - 25.0).abs() < 1e-12);
        assert!(centre.normal_angle_deg.abs() < 1e-9);
        assert!(centre.usable());
        // Turned 44° about z, the ray along +x meets the face that was at +x at
        // y = −25 tan 44°: 25 (1 − tan 44°) mm from the edge, the normal 44° off the ray.
        let turned = cube.grasp(
            DVec3::X,
            DQuat::from_axis_angle(DVec3::Z, 44f64.to_radians()),
            &limits,
        );
        let expected = 25.0 * (1.0 - 44f64.to_radians().tan());
        assert!((turned.edge_distance_mm.unwrap() - expected).abs() < 1e-9);
        assert!((turned.normal_angle_deg - 44.0).abs() < 1e-9);
        assert!(matches!(
            turned.problem,
            Some(GraspProblem::NearEdge { .. })
        ));
        // A cylinder seen along its axis: on the cap, the rim 20 mm away.
        let tube = Shape::Cylinder {
            radius_mm: 20.0,
            half_length_mm: 50.0,
        };
        let cap = tube.grasp(DVec3::Z, DQuat::IDENTITY, &limits);
        assert!((cap.edge_distance_mm.unwrap() - 20.0).abs() < 1e-12);
        // An ellipsoid has no edges; steep enough, its normal rules the grasp out.
        let flat = Shape::Ellipsoid {
            half_extents_mm: DVec3::new(40.0, 40.0, 4.0),
        };
        let oblique = flat.grasp(DVec3::new(1.0, 0.0, 1.0), DQuat::IDENTITY, &limits);
        assert_eq!(oblique.edge_distance_mm, None);
        assert!(oblique.usable(), "{oblique:?}");
        let grazing = flat.grasp(DVec3::new(1.0, 0.0, 0.05), DQuat::IDENTITY, &limits);
        assert!(
            matches!(grazing.problem, Some(GraspProblem::Steep { .. })),
            "{grazing:?}"
        );
    }
}
