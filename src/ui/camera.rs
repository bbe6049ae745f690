//! The orbit camera shared by the 3D views: an orthographic view of the hand frame from a
//! direction given by yaw (about +z) and pitch (above the xy-plane), z up on screen.

use egui::{Pos2, Rect, Vec2};
use glam::DVec3;

/// Where the viewer sits, as angles; the projection is orthographic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    /// Angle of the viewer about +z from +x (radians).
    pub yaw_rad: f64,
    /// Angle of the viewer above the xy-plane (radians), within ±89°.
    pub pitch_rad: f64,
}

impl Default for Orbit {
    /// A three-quarter view from (+x, +y, +z) that shows all three axes.
    fn default() -> Self {
        Self {
            yaw_rad: 35f64.to_radians(),
            pitch_rad: 25f64.to_radians(),
        }
    }
}

/// Radians of orbit per pixel of drag.
const ORBIT_RAD_PER_PX: f64 = 0.01;
const PITCH_LIMIT_RAD: f64 = 89.0 * std::f64::consts::PI / 180.0;

impl Orbit {
    /// Unit vector from the scene toward the viewer.
    pub fn toward_viewer(&self) -> DVec3 {
        let (sy, cy) = self.yaw_rad.sin_cos();
        let (sp, cp) = self.pitch_rad.sin_cos();
        DVec3::new(cp * cy, cp * sy, sp)
    }

    /// Unit screen-right vector in the hand frame.
    pub fn right(&self) -> DVec3 {
        let (sy, cy) = self.yaw_rad.sin_cos();
        DVec3::new(-sy, cy, 0.0)
    }

    /// Unit screen-up vector in the hand frame.
    pub fn up(&self) -> DVec3 {
        self.toward_viewer().cross(self.right())
    }

    /// Turns the view by a pointer drag (pixels): right drags turn the scene right.
    pub fn drag(&mut self, delta: Vec2) {
        self.yaw_rad -= f64::from(delta.x) * ORBIT_RAD_PER_PX;
        self.pitch_rad = (self.pitch_rad + f64::from(delta.y) * ORBIT_RAD_PER_PX)
            .clamp(-PITCH_LIMIT_RAD, PITCH_LIMIT_RAD);
    }
}

/// An orbit view fitted into a screen rectangle: `extent` world units (mm, or 1 for the unit
/// sphere) from the centre to the nearest edge of `rect`.
#[derive(Clone, Copy, Debug)]
pub struct Projection {
    /// The camera.
    pub orbit: Orbit,
    /// Screen centre of the world origin.
    pub centre: Pos2,
    /// Pixels per world unit.
    pub px_per_unit: f64,
    right: DVec3,
    up: DVec3,
    toward: DVec3,
}

impl Projection {
    /// Fits the origin-centred ball of radius `extent` into `rect`.
    pub fn fit(orbit: Orbit, rect: Rect, extent: f64) -> Self {
        let half = f64::from(rect.width().min(rect.height())) * 0.5;
        Self {
            orbit,
            centre: rect.center(),
            px_per_unit: half / extent.max(1e-9),
            right: orbit.right(),
            up: orbit.up(),
            toward: orbit.toward_viewer(),
        }
    }

    /// Screen position of world point `p`.
    pub fn screen(&self, p: DVec3) -> Pos2 {
        Pos2::new(
            self.centre.x + (p.dot(self.right) * self.px_per_unit) as f32,
            self.centre.y - (p.dot(self.up) * self.px_per_unit) as f32,
        )
    }

    /// How far `p` is toward the viewer (larger: nearer).
    pub fn depth(&self, p: DVec3) -> f64 {
        p.dot(self.toward)
    }

    /// Whether a surface with outward normal `n` faces the viewer.
    pub fn faces_viewer(&self, n: DVec3) -> bool {
        n.dot(self.toward) > 0.0
    }

    /// Unit vector toward the viewer.
    pub fn toward_viewer(&self) -> DVec3 {
        self.toward
    }

    /// The viewing ray through screen point `pos`: a start point `distance` in front of
    /// the origin's plane, and the unit direction into the scene.
    pub fn ray(&self, pos: Pos2, distance: f64) -> (DVec3, DVec3) {
        let a = f64::from(pos.x - self.centre.x) / self.px_per_unit;
        let b = -f64::from(pos.y - self.centre.y) / self.px_per_unit;
        (
            a * self.right + b * self.up + distance * self.toward,
            -self.toward,
        )
    }

    /// Lambert shade factor in [0.35, 1] for a normal, lit from above-left of the viewer.
    pub fn shade(&self, n: DVec3) -> f32 {
        let light = (self.toward + 0.6 * self.up - 0.4 * self.right).normalize();
        (0.35 + 0.65 * n.dot(light).max(0.0)) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_right_handed_and_orthonormal() {
        let orbit = Orbit {
            yaw_rad: 0.7,
            pitch_rad: -0.3,
        };
        let (r, u, t) = (orbit.right(), orbit.up(), orbit.toward_viewer());
        for v in [r, u, t] {
            assert!((v.length() - 1.0).abs() < 1e-12);
        }
        assert!(r.dot(u).abs() < 1e-12 && r.dot(t).abs() < 1e-12);
        assert!((r.cross(u) - t).length() < 1e-12);
    }

    #[test]
    fn ray_through_a_projected_point_passes_through_it() {
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(400.0, 300.0));
        let projection = Projection::fit(Orbit::default(), rect, 50.0);
        let p = DVec3::new(10.0, -20.0, 15.0);
        let (start, dir) = projection.ray(projection.screen(p), 100.0);
        let along = (p - start).dot(dir);
        assert!((start + along * dir - p).length() < 1e-3);
    }
}
