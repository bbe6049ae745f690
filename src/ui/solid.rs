//! Solids of the 3D scene as triangles with hidden surfaces removed: each closed part
//! (the object, every finger and ring) is a triangle mesh with outward normals; faces
//! turned away from the viewer are culled and the rest are painted from the farthest to
//! the nearest (the painter's algorithm, orthographic view), Gouraud-shaded by their
//! normals. The parts are subdivided finely enough that the order by triangle centre is
//! the order of depth where parts overlap (tested below for a finger behind and in front
//! of the object). Both the window's renderer and the CPU renderer paint the result as
//! one egui mesh, in order, so they draw the same picture.

use egui::epaint::{Mesh, Vertex, WHITE_UV};
use egui::{Color32, Painter, Shape as EguiShape};
use glam::DVec3;

use super::camera::Projection;
use super::draw::shaded;
use crate::model::Shape;

/// Cells around a sphere, an ellipsoid or a cylinder (longitude).
const AROUND: usize = 72;
/// Cells from pole to pole of a sphere or an ellipsoid (latitude).
const POLE_TO_POLE: usize = 36;
/// Cells along each edge of a box face, and along a cylinder's side.
const FACE_CELLS: usize = 8;

/// One triangle: corners (mm, hand frame) with their outward normals, and its colour.
#[derive(Clone, Copy, Debug)]
pub struct Facet {
    /// Corners, counter-clockwise seen from outside.
    pub corners: [DVec3; 3],
    /// Outward unit normals at the corners.
    pub normals: [DVec3; 3],
    /// Base colour before shading.
    pub colour: Color32,
}

/// The triangles of the scene's solids.
#[derive(Clone, Debug, Default)]
pub struct Solids {
    /// Every triangle, in no particular order.
    pub facets: Vec<Facet>,
}

impl Solids {
    /// Adds the triangle (a, b, c), counter-clockwise from outside, with corner normals.
    fn push(&mut self, corners: [DVec3; 3], normals: [DVec3; 3], colour: Color32) {
        self.facets.push(Facet {
            corners,
            normals,
            colour,
        });
    }

    /// Adds a grid of points `at(i, j)` (i around, j along) with normals, as quads split
    /// in two; `(i, j)` → `(i + 1, j)` → `(i, j + 1)` must turn counter-clockwise from
    /// outside.
    fn grid(
        &mut self,
        cells: [usize; 2],
        colour: Color32,
        at: impl Fn(usize, usize) -> (DVec3, DVec3),
    ) {
        for j in 0..cells[1] {
            for i in 0..cells[0] {
                let quad = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
                for [a, b, c] in [[0, 1, 2], [0, 2, 3]] {
                    let corners = [quad[a].0, quad[b].0, quad[c].0];
                    // Cells that collapse at a pole add nothing.
                    if (corners[1] - corners[0])
                        .cross(corners[2] - corners[0])
                        .length_squared()
                        < 1e-18
                    {
                        continue;
                    }
                    self.push(corners, [quad[a].1, quad[b].1, quad[c].1], colour);
                }
            }
        }
    }

    /// Adds the object `shape` (centred at the origin, in its preset pose).
    pub fn add_shape(&mut self, shape: &Shape, colour: Color32) {
        match shape {
            Shape::Mesh(mesh) => {
                // Flat faces: each triangle with its own normal at all three corners.
                for (t, &normal) in mesh.triangles.iter().zip(&mesh.normals) {
                    self.push(t.map(|i| mesh.vertices_mm[i as usize]), [normal; 3], colour);
                }
            }
            &Shape::Sphere { radius_mm } => {
                self.add_ellipsoid(DVec3::ZERO, DVec3::splat(radius_mm), colour);
            }
            &Shape::Ellipsoid { half_extents_mm } => {
                self.add_ellipsoid(DVec3::ZERO, half_extents_mm, colour);
            }
            &Shape::Box { half_extents_mm } => self.add_box(half_extents_mm, colour),
            &Shape::Cylinder {
                radius_mm,
                half_length_mm,
            } => self.add_cylinder(
                DVec3::new(0.0, 0.0, -half_length_mm),
                DVec3::new(0.0, 0.0, half_length_mm),
                radius_mm,
                colour,
            ),
        }
    }

    /// Adds `shape` turned by `orientation` (hand frame) from its pose.
    pub fn add_shape_turned(&mut self, shape: &Shape, colour: Color32, orientation: glam::DQuat) {
        let mut part = Solids::default();
        part.add_shape(shape, colour);
        self.facets.extend(part.facets.into_iter().map(|f| Facet {
            corners: f.corners.map(|c| orientation * c),
            normals: f.normals.map(|n| orientation * n),
            colour: f.colour,
        }));
    }

    /// Adds an axis-aligned ellipsoid with semi-axes `half_extents_mm` about `centre`.
    pub fn add_ellipsoid(&mut self, centre: DVec3, half_extents_mm: DVec3, colour: Color32) {
        let h = half_extents_mm;
        self.grid([AROUND, POLE_TO_POLE], colour, |i, j| {
            let lon = i as f64 / AROUND as f64 * std::f64::consts::TAU;
            let lat = (j as f64 / POLE_TO_POLE as f64 - 0.5) * std::f64::consts::PI;
            let d = DVec3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin());
            let p = d * h;
            (centre + p, (p / (h * h)).normalize())
        });
    }

    /// Adds an axis-aligned box with `half_extents_mm` about the origin: six flat faces.
    pub fn add_box(&mut self, half_extents_mm: DVec3, colour: Color32) {
        let h = half_extents_mm;
        for axis in 0..3 {
            for sign in [-1.0, 1.0] {
                let mut normal = DVec3::ZERO;
                normal[axis] = sign;
                // u × v = normal: counter-clockwise seen from outside.
                let mut u = DVec3::ZERO;
                u[(axis + 1) % 3] = 1.0;
                let v = normal.cross(u);
                let (hu, hv) = (h[(axis + 1) % 3], h[(axis + 2) % 3]);
                let n = FACE_CELLS as f64;
                self.grid([FACE_CELLS, FACE_CELLS], colour, |i, j| {
                    let a = (2.0 * i as f64 / n - 1.0) * hu;
                    let b = (2.0 * j as f64 / n - 1.0) * hv;
                    (normal * h[axis] + u * a + v * b, normal)
                });
            }
        }
    }

    /// Adds the side (no ends) of a tube of `radius_mm` from `from` to `to`; returns the
    /// unit directions around its axis, `i` of AROUND.
    fn add_tube_side(
        &mut self,
        from: DVec3,
        to: DVec3,
        radius_mm: f64,
        colour: Color32,
    ) -> impl Fn(usize) -> DVec3 + use<> {
        let (e1, e2) = (to - from).normalize().any_orthonormal_pair();
        let radial = move |i: usize| {
            let t = i as f64 / AROUND as f64 * std::f64::consts::TAU;
            e1 * t.cos() + e2 * t.sin()
        };
        self.grid([AROUND, FACE_CELLS], colour, |i, j| {
            let along = from + (to - from) * (j as f64 / FACE_CELLS as f64);
            (along + radial(i) * radius_mm, radial(i))
        });
        radial
    }

    /// Adds a capped cylinder of `radius_mm` from `from` to `to`.
    pub fn add_cylinder(&mut self, from: DVec3, to: DVec3, radius_mm: f64, colour: Color32) {
        let axis = (to - from).normalize();
        let radial = self.add_tube_side(from, to, radius_mm, colour);
        // The caps, in rings toward their centres.
        let rings = FACE_CELLS / 2;
        for (centre, normal) in [(to, axis), (from, -axis)] {
            self.grid([AROUND, rings], colour, |i, j| {
                let r = radius_mm * (1.0 - j as f64 / rings as f64);
                // Around the cap the other way at the bottom, so that it faces out.
                let i = if normal == axis { i } else { AROUND - i };
                (centre + radial(i) * r, normal)
            });
        }
    }

    /// Adds a capsule of `radius_mm` around the segment from `from` to `to`: a side
    /// without caps and a hemisphere at each end.
    pub fn add_capsule(&mut self, from: DVec3, to: DVec3, radius_mm: f64, colour: Color32) {
        let axis = (to - from).normalize();
        let radial = self.add_tube_side(from, to, radius_mm, colour);
        let half = POLE_TO_POLE / 2;
        // Latitude from the rim (0) to the pole (π/2) along `outward`.
        for (centre, outward) in [(to, axis), (from, -axis)] {
            self.grid([AROUND, half], colour, |i, j| {
                let i = if outward == axis { i } else { AROUND - i };
                let lat = j as f64 / half as f64 * std::f64::consts::FRAC_PI_2;
                let normal = radial(i) * lat.cos() + outward * lat.sin();
                (centre + normal * radius_mm, normal)
            });
        }
    }

    /// Adds a torus about `axis` through `centre`: tube radius `tube_mm` around a circle
    /// of radius `radius_mm`.
    pub fn add_torus(
        &mut self,
        centre: DVec3,
        axis: DVec3,
        radius_mm: f64,
        tube_mm: f64,
        colour: Color32,
    ) {
        let axis = axis.normalize();
        let (e1, e2) = axis.any_orthonormal_pair();
        const TUBE: usize = 8;
        self.grid([AROUND, TUBE], colour, |i, j| {
            let t = i as f64 / AROUND as f64 * std::f64::consts::TAU;
            let s = j as f64 / TUBE as f64 * std::f64::consts::TAU;
            let out = e1 * t.cos() + e2 * t.sin();
            let normal = out * s.cos() + axis * s.sin();
            (centre + out * radius_mm + normal * tube_mm, normal)
        });
    }

    /// The triangles facing the viewer, farthest first, shaded, as one egui mesh.
    pub fn mesh(&self, projection: &Projection) -> Mesh {
        let toward = projection.toward_viewer();
        let mut visible: Vec<(f64, &Facet)> = self
            .facets
            .iter()
            .filter(|f| {
                let [a, b, c] = f.corners;
                (b - a).cross(c - a).dot(toward) > 0.0
            })
            .map(|f| {
                let centre = (f.corners[0] + f.corners[1] + f.corners[2]) / 3.0;
                (projection.depth(centre), f)
            })
            .collect();
        visible.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut mesh = Mesh::default();
        mesh.reserve_triangles(visible.len());
        mesh.reserve_vertices(3 * visible.len());
        for (_, facet) in visible {
            let base = mesh.vertices.len() as u32;
            for (corner, normal) in facet.corners.iter().zip(facet.normals) {
                mesh.vertices.push(Vertex {
                    pos: projection.screen(*corner),
                    uv: WHITE_UV,
                    color: shaded(facet.colour, projection.shade(normal)),
                });
            }
            mesh.indices.extend([base, base + 1, base + 2]);
        }
        mesh
    }

    /// Paints [`Solids::mesh`].
    pub fn paint(&self, painter: &Painter, projection: &Projection) {
        painter.add(EguiShape::mesh(self.mesh(projection)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ui::camera::Orbit;
    use crate::ui::cpu_render::CpuRenderer;
    use egui::epaint::{ClippedPrimitive, Primitive};
    use egui::{Pos2, Rect};

    const SIZE: [u32; 2] = [200, 200];

    fn projection() -> Projection {
        let rect = Rect::from_min_size(Pos2::ZERO, egui::vec2(200.0, 200.0));
        Projection::fit(Orbit::default(), rect, 60.0)
    }

    fn pixel_at(solids: &Solids, projection: &Projection, p: DVec3) -> [u8; 3] {
        let primitives = vec![ClippedPrimitive {
            clip_rect: Rect::from_min_size(Pos2::ZERO, egui::vec2(200.0, 200.0)),
            primitive: Primitive::Mesh(solids.mesh(projection)),
        }];
        let image = CpuRenderer::new().paint(&primitives, 1.0, SIZE);
        let s = projection.screen(p);
        let px = image.get_pixel(s.x as u32, s.y as u32);
        [px[0], px[1], px[2]]
    }

    fn every_shape() -> [Shape; 4] {
        [
            Shape::Sphere { radius_mm: 30.0 },
            Shape::Box {
                half_extents_mm: DVec3::new(25.0, 20.0, 30.0),
            },
            Shape::Cylinder {
                radius_mm: 20.0,
                half_length_mm: 30.0,
            },
            Shape::Ellipsoid {
                half_extents_mm: DVec3::new(30.0, 20.0, 25.0),
            },
        ]
    }

    fn is_red(c: [u8; 3]) -> bool {
        c[0] > 80 && c[1] < 40 && c[2] < 40
    }

    fn is_grey(c: [u8; 3]) -> bool {
        c[0] > 40 && c[0].abs_diff(c[1]) < 12 && c[1].abs_diff(c[2]) < 12
    }

    /// A red finger behind the object is hidden where the object covers it, and the same
    /// finger in front covers the object.
    #[test]
    fn a_finger_behind_the_object_is_hidden_and_one_in_front_covers_it() {
        let projection = projection();
        let toward = projection.toward_viewer();
        for shape in every_shape() {
            for (side, visible) in [(-1.0, false), (1.0, true)] {
                let centre = toward * side * 42.0;
                let across = toward.any_orthogonal_vector();
                let mut solids = Solids::default();
                solids.add_shape(&shape, Color32::from_rgb(200, 200, 200));
                solids.add_cylinder(
                    centre - across * 22.0,
                    centre + across * 22.0,
                    8.0,
                    Color32::from_rgb(220, 0, 0),
                );
                let seen = pixel_at(&solids, &projection, centre);
                if visible {
                    assert!(is_red(seen), "{shape:?}: finger in front, pixel {seen:?}");
                } else {
                    assert!(is_grey(seen), "{shape:?}: finger behind, pixel {seen:?}");
                }
            }
        }
    }

    #[test]
    fn every_closed_part_has_outward_faces() {
        // For a closed surface with outward normals, Σ area-vectors = 0 and the volume
        // from the divergence theorem is positive.
        let mut parts = Vec::new();
        for shape in every_shape() {
            let mut s = Solids::default();
            s.add_shape(&shape, Color32::WHITE);
            parts.push((format!("{shape:?}"), s));
        }
        let mut capsule = Solids::default();
        capsule.add_capsule(
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(-10.0, 5.0, 20.0),
            8.0,
            Color32::WHITE,
        );
        parts.push(("capsule".into(), capsule));
        let mut torus = Solids::default();
        torus.add_torus(
            DVec3::ZERO,
            DVec3::new(1.0, 2.0, 0.5),
            10.0,
            2.0,
            Color32::WHITE,
        );
        parts.push(("torus".into(), torus));
        for (name, part) in parts {
            let mut area = DVec3::ZERO;
            let mut volume = 0.0;
            for f in &part.facets {
                let [a, b, c] = f.corners;
                let n = (b - a).cross(c - a);
                area += n;
                volume += a.dot(b.cross(c)) / 6.0;
                let normal = f.normals[0] + f.normals[1] + f.normals[2];
                assert!(n.dot(normal) > 0.0, "{name}: a face turned inward");
            }
            assert!(
                area.length() < 1e-6 * volume.abs().max(1.0),
                "{name}: not closed"
            );
            assert!(volume > 0.0, "{name}: volume {volume}");
        }
    }
}
