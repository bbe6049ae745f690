//! Object shapes centred at the origin of the hand frame, and the ray cast that finds a
//! ring's contact point (MODEL.md §1: the contact is where the ray t·d leaves the surface).

use std::sync::Arc;

use glam::DVec3;

use super::mesh::Mesh;

/// An object shape, centred at the origin (the object's rotation centre). Sizes in mm.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A sphere of the given radius.
    Sphere {
        /// Radius (mm).
        radius_mm: f64,
    },
    /// An axis-aligned box.
    Box {
        /// Half extents along x, y, z (mm).
        half_extents_mm: DVec3,
    },
    /// A capped cylinder whose axis is z.
    Cylinder {
        /// Radius (mm).
        radius_mm: f64,
        /// Half length along z (mm).
        half_length_mm: f64,
    },
    /// An axis-aligned ellipsoid.
    Ellipsoid {
        /// Semi-axes along x, y, z (mm).
        half_extents_mm: DVec3,
    },
    /// A closed triangle mesh read from an OBJ or STL file (`model::mesh`).
    Mesh(Arc<Mesh>),
}

/// Where a ray from the origin leaves the surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    /// Contact point p (mm, hand frame).
    pub point_mm: DVec3,
    /// Outward unit surface normal n at p.
    pub normal: DVec3,
    /// The smooth piece of the surface p lies on: a box face (2·axis, + 1 on the positive
    /// side), the cylinder's side (0) or its caps (1 at +z, 2 at −z), a mesh's region
    /// between its edges (`Mesh::face_of_triangle`); 0 on a sphere or an ellipsoid. A
    /// contact that moves to another piece has crossed an edge.
    pub face: u32,
}

impl Shape {
    /// The preset name of the shape kind.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Shape::Sphere { .. } => "sphere",
            Shape::Box { .. } => "box",
            Shape::Cylinder { .. } => "cylinder",
            Shape::Ellipsoid { .. } => "ellipsoid",
            Shape::Mesh(_) => "mesh",
        }
    }

    /// Casts the ray t·`direction` (t > 0) from the origin and returns where it leaves the
    /// surface. `direction` must be non-zero; it need not be normalised.
    ///
    /// On a box edge or a cylinder rim the normal of the face hit first (lowest axis
    /// index for exact ties) is returned. Only a mesh can be missed (see
    /// [`Mesh::ray_cast`]); the other shapes always give `Some`.
    pub fn ray_cast(&self, direction: DVec3) -> Option<SurfaceHit> {
        let d = direction.normalize();
        Some(match self {
            Shape::Mesh(mesh) => return mesh.ray_cast(d),
            &Shape::Sphere { radius_mm } => SurfaceHit {
                point_mm: d * radius_mm,
                normal: d,
                face: 0,
            },
            &Shape::Box { half_extents_mm } => {
                let mut best_t = f64::MAX;
                let mut best_axis = 0;
                for axis in 0..3 {
                    if d[axis] != 0.0 {
                        let t = half_extents_mm[axis] / d[axis].abs();
                        if t < best_t {
                            best_t = t;
                            best_axis = axis;
                        }
                    }
                }
                let mut normal = DVec3::ZERO;
                normal[best_axis] = d[best_axis].signum();
                SurfaceHit {
                    point_mm: d * best_t,
                    normal,
                    face: 2 * best_axis as u32 + u32::from(d[best_axis] > 0.0),
                }
            }
            &Shape::Cylinder {
                radius_mm,
                half_length_mm,
            } => {
                let radial = (d.x * d.x + d.y * d.y).sqrt();
                let t_side = if radial > 0.0 {
                    radius_mm / radial
                } else {
                    f64::MAX
                };
                let t_cap = if d.z != 0.0 {
                    half_length_mm / d.z.abs()
                } else {
                    f64::MAX
                };
                if t_side <= t_cap {
                    SurfaceHit {
                        point_mm: d * t_side,
                        normal: DVec3::new(d.x / radial, d.y / radial, 0.0),
                        face: 0,
                    }
                } else {
                    SurfaceHit {
                        point_mm: d * t_cap,
                        normal: DVec3::new(0.0, 0.0, d.z.signum()),
                        face: if d.z > 0.0 { 1 } else { 2 },
                    }
                }
            }
            &Shape::Ellipsoid { half_extents_mm } => {
                let scaled = d / half_extents_mm;
                let t = 1.0 / scaled.length();
                let point_mm = d * t;
                SurfaceHit {
                    point_mm,
                    normal: (point_mm / (half_extents_mm * half_extents_mm)).normalize(),
                    face: 0,
                }
            }
        })
    }
}

impl Shape {
    /// [`Shape::ray_cast`] on the object turned by `orientation` (hand frame) from the pose
    /// this shape describes: the ray is cast in the object's own frame and the hit turned
    /// back (MODEL.md §5: contacts move as a non-spherical object turns).
    pub fn ray_cast_turned(
        &self,
        direction: DVec3,
        orientation: glam::DQuat,
    ) -> Option<SurfaceHit> {
        let hit = self.ray_cast(orientation.inverse() * direction)?;
        Some(SurfaceHit {
            point_mm: orientation * hit.point_mm,
            normal: orientation * hit.normal,
            face: hit.face,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_close(a: DVec3, b: DVec3) {
        assert!((a - b).length() < 1e-12, "{a} != {b}");
    }

    #[test]
    fn sphere_hit_is_radius_along_direction() {
        let hit = Shape::Sphere { radius_mm: 30.0 }
            .ray_cast(DVec3::new(0.0, 3.0, 4.0))
            .unwrap();
        assert_close(hit.point_mm, DVec3::new(0.0, 18.0, 24.0));
        assert_close(hit.normal, DVec3::new(0.0, 0.6, 0.8));
    }

    #[test]
    fn box_hit_picks_nearest_face() {
        let shape = Shape::Box {
            half_extents_mm: DVec3::new(10.0, 20.0, 30.0),
        };
        let hit = shape.ray_cast(DVec3::new(1.0, 1.0, 0.0)).unwrap();
        assert_close(hit.point_mm, DVec3::new(10.0, 10.0, 0.0));
        assert_close(hit.normal, DVec3::X);
        let hit = shape.ray_cast(DVec3::new(0.0, 0.0, -1.0)).unwrap();
        assert_close(hit.point_mm, DVec3::new(0.0, 0.0, -30.0));
        assert_close(hit.normal, -DVec3::Z);
    }

    #[test]
    fn cylinder_side_and_cap() {
        let shape = Shape::Cylinder {
            radius_mm: 10.0,
            half_length_mm: 50.0,
        };
        let side = shape.ray_cast(DVec3::new(0.0, 1.0, 1.0)).unwrap();
        assert_close(side.point_mm, DVec3::new(0.0, 10.0, 10.0));
        assert_close(side.normal, DVec3::Y);
        let cap = shape.ray_cast(DVec3::new(0.1, 0.0, 1.0)).unwrap();
        assert_close(cap.point_mm, DVec3::new(5.0, 0.0, 50.0));
        assert_close(cap.normal, DVec3::Z);
    }

    #[test]
    fn ellipsoid_point_on_surface_and_normal_is_gradient() {
        let half = DVec3::new(10.0, 20.0, 40.0);
        let hit = Shape::Ellipsoid {
            half_extents_mm: half,
        }
        .ray_cast(DVec3::new(1.0, 2.0, 3.0))
        .unwrap();
        let scaled = hit.point_mm / half;
        assert!((scaled.length_squared() - 1.0).abs() < 1e-12);
        let gradient = (hit.point_mm / (half * half)).normalize();
        assert_close(hit.normal, gradient);
        assert!(hit.normal.dot(hit.point_mm) > 0.0);
    }
}
