//! The axis-coverage views: a shaded 3D sphere and an equal-area (Mollweide) map of a
//! value per axis direction (one per nested HEALPix pixel), with a colour bar in units.

use egui::epaint::{Mesh, Vertex, WHITE_UV};
use egui::{
    Align2, Color32, ColorImage, Painter, Pos2, Rect, Sense, Shape as EguiShape, Stroke,
    TextureHandle, TextureOptions, Ui, Vec2,
};
use glam::DVec3;

use super::camera::{Orbit, Projection};
use super::draw::{self, INK, LABEL_PT, NO_VALUE, TITLE_PT};
use crate::chart::{ColourMap, mollweide_direction, mollweide_fraction};
use crate::healpix::vec_to_pixel_nest;

/// Values over the sphere of directions and how to colour them.
#[derive(Clone, Copy)]
pub struct SphereData<'a> {
    /// One value per nested HEALPix pixel; 0 or NaN: no value (grey).
    pub values: &'a [f32],
    /// HEALPix nside of `values`.
    pub nside: u32,
    /// Colour range.
    pub lo: f64,
    /// Colour range.
    pub hi: f64,
    /// Colour bar label, with the unit.
    pub label: &'a str,
    /// Colour map (and with it which values mean "no value").
    pub colour_map: ColourMap,
    /// A direction to mark (the live ω), with its label.
    pub marker: Option<(DVec3, &'a str)>,
    /// The same map over unambiguous solves only (coverage maps): pixels that only
    /// ambiguous solves reach are drawn pale, and a legend line says so.
    pub unambiguous: Option<&'a [f32]>,
}

/// The legend line of maps with pixels that only ambiguous solves reach.
pub const AMBIGUOUS_LEGEND: &str =
    "Pale: reached only by equilibria that are not unique (equally good axes > 1° apart)";

/// Below this many reached pixels a map also rings each one, so that a few directions
/// (a tube that only slides along its axis) stay visible.
pub const SPARSE_PIXELS: usize = 64;

impl SphereData<'_> {
    fn colour(&self, d: DVec3) -> Color32 {
        let pixel = vec_to_pixel_nest(self.nside, d.as_vec3()) as usize;
        let v = self.values.get(pixel).copied().unwrap_or(f32::NAN);
        match self.colour_map.colour(f64::from(v), self.lo, self.hi) {
            Some(colour) if self.ambiguous_only(pixel) => draw::rgb(crate::chart::pale(colour)),
            Some(colour) => draw::rgb(colour),
            None => NO_VALUE,
        }
    }

    /// Reached, but only through ambiguous solves.
    fn ambiguous_only(&self, pixel: usize) -> bool {
        let reached = self
            .values
            .get(pixel)
            .is_some_and(|v| v.is_finite() && *v > 0.0);
        reached
            && self
                .unambiguous
                .is_some_and(|u| u.get(pixel).is_none_or(|v| v.is_nan() || *v <= 0.0))
    }

    /// Whether any pixel is drawn pale (and the legend line is needed).
    pub fn has_ambiguous_only(&self) -> bool {
        (0..self.values.len()).any(|p| self.ambiguous_only(p))
    }
}

impl SphereData<'_> {
    /// What the map says about axis `d`: the axis, its pixel's value with the label's
    /// unit, or that it is not reached.
    pub fn readout(&self, d: DVec3) -> String {
        let d = d.normalize();
        let pixel = vec_to_pixel_nest(self.nside, d.as_vec3()) as usize;
        let v = self.values.get(pixel).copied().unwrap_or(f32::NAN);
        let value = match self.colour_map.colour(f64::from(v), self.lo, self.hi) {
            Some(_) => format!("{}: {v:.4}", self.label),
            None => "not reached".to_owned(),
        };
        let pale = if self.ambiguous_only(pixel) {
            " (only by equilibria that are not unique)"
        } else {
            ""
        };
        format!(
            "axis [{:+.3}, {:+.3}, {:+.3}]\n{value}{pale}",
            d.x, d.y, d.z
        )
    }
}

/// Largest finite value of a map (0 when empty).
pub fn map_max(values: &[f32]) -> f64 {
    values
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, &v| m.max(f64::from(v)))
}

const SPHERE_LON: usize = 120;
const SPHERE_LAT: usize = 60;

/// The shaded sphere with axis labels, orbiting with `orbit` on drag, and its colour bar.
pub fn sphere_ui(ui: &mut Ui, rect: Rect, orbit: &mut Orbit, title: &str, data: &SphereData) {
    let response = ui.interact(rect, egui::Id::unique(("sphere", title)), Sense::drag());
    if response.dragged() {
        orbit.drag(response.drag_delta());
    }
    let painter = ui.painter_at(rect);
    draw::view_frame(&painter, rect, title);
    let mut top = TITLE_PT + 16.0;
    if data.has_ambiguous_only() {
        draw::fitted_text(
            &painter,
            rect.left_top() + Vec2::new(10.0, TITLE_PT + 12.0),
            Align2::LEFT_TOP,
            AMBIGUOUS_LEGEND,
            LABEL_PT,
            rect.width() - 20.0,
            INK,
        );
        top += LABEL_PT + 6.0;
    }
    let bar_height = draw::COLOUR_BAR_SPACE;
    let sphere_rect = Rect::from_min_max(
        rect.min + Vec2::new(0.0, top),
        rect.max - Vec2::new(0.0, bar_height),
    );
    let projection = Projection::fit(*orbit, sphere_rect.shrink(28.0), 1.25);
    draw_sphere(&painter, &projection, data);
    if let Some(pointer) = response.hover_pos()
        && let Some(d) = sphere_direction_under(&projection, pointer)
    {
        draw::readout_box(&painter, pointer, &data.readout(d));
    }
    draw::colour_bar_at_bottom(
        &painter,
        rect,
        0.6,
        data.lo,
        data.hi,
        data.label,
        data.colour_map,
    );
}

/// The point of the unit sphere's near side under `pointer`, if it is over the sphere.
fn sphere_direction_under(projection: &Projection, pointer: Pos2) -> Option<DVec3> {
    let (start, dir) = projection.ray(pointer, 0.0);
    // `start` lies in the plane through the origin facing the viewer.
    let off = start.length_squared();
    (off <= 1.0).then(|| start - dir * (1.0 - off).sqrt())
}

fn sphere_direction(i: usize, j: usize) -> DVec3 {
    let lon = i as f64 / SPHERE_LON as f64 * std::f64::consts::TAU;
    let lat = (j as f64 / SPHERE_LAT as f64 - 0.5) * std::f64::consts::PI;
    DVec3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin())
}

fn draw_sphere(painter: &Painter, projection: &Projection, data: &SphereData) {
    let mut mesh = Mesh::default();
    for j in 0..SPHERE_LAT {
        for i in 0..SPHERE_LON {
            let corners = [
                sphere_direction(i, j),
                sphere_direction(i + 1, j),
                sphere_direction(i + 1, j + 1),
                sphere_direction(i, j + 1),
            ];
            let centre = (corners[0] + corners[1] + corners[2] + corners[3]).normalize_or_zero();
            if !projection.faces_viewer(centre) {
                continue;
            }
            let colour = draw::shaded(data.colour(centre), 0.55 + 0.45 * projection.shade(centre));
            let base = mesh.vertices.len() as u32;
            for c in corners {
                mesh.vertices.push(Vertex {
                    pos: projection.screen(c),
                    uv: WHITE_UV,
                    color: colour,
                });
            }
            mesh.indices
                .extend([base, base + 1, base + 2, base, base + 2, base + 3]);
        }
    }
    painter.add(EguiShape::mesh(mesh));
    painter.circle_stroke(
        projection.centre,
        projection.px_per_unit as f32,
        Stroke::new(1.0, Color32::from_gray(120)),
    );
    // Hand-frame axes through the sphere, labelled at both ends (a far end whose label
    // would sit on the disc is hidden behind the sphere and left out).
    let mut labels = draw::Labels::default();
    for (k, axis) in [DVec3::X, DVec3::Y, DVec3::Z].into_iter().enumerate() {
        for (sign, name) in [(1.0, "+"), (-1.0, "−")] {
            let d = axis * sign;
            let front =
                projection.faces_viewer(d) || d.dot(projection.toward_viewer()).abs() < 1e-6;
            let colour = if front {
                draw::AXIS_COLOURS[k]
            } else {
                Color32::from_gray(150)
            };
            let label_at = projection.screen(d * 1.2);
            let hidden = !front
                && label_at.distance(projection.centre)
                    < projection.px_per_unit as f32 + LABEL_PT * 0.5;
            if hidden {
                continue;
            }
            let from = projection.screen(d * 1.0);
            let to = projection.screen(d * 1.12);
            painter.line_segment([from, to], Stroke::new(2.0, colour));
            labels.fixed(
                painter,
                label_at,
                Align2::CENTER_CENTER,
                &format!("{name}{}", ["x", "y", "z"][k]),
                LABEL_PT,
                colour,
            );
        }
    }
    if let Some((d, label)) = data.marker
        && d.length() > 0.0
    {
        let d = d.normalize();
        let at = projection.screen(d);
        let front = projection.faces_viewer(d);
        let stroke = if front {
            Stroke::new(2.5, draw::OMEGA)
        } else {
            Stroke::new(1.5, Color32::from_rgba_unmultiplied(214, 39, 40, 120))
        };
        painter.circle_stroke(at, 7.0, stroke);
        labels.near(painter, at, 9.0, label, LABEL_PT, draw::OMEGA);
    }
}

/// Key of a cached map image: which values at which size.
fn map_key(data: &SphereData, width: usize, height: usize) -> u64 {
    let mut bytes = Vec::with_capacity(data.values.len() * 4 + 32);
    for v in data
        .values
        .iter()
        .chain(data.unambiguous.unwrap_or_default())
    {
        bytes.extend(v.to_bits().to_le_bytes());
    }
    for x in [
        data.lo.to_bits(),
        data.hi.to_bits(),
        width as u64,
        height as u64,
    ] {
        bytes.extend(x.to_le_bytes());
    }
    crate::hash::fnv1a64(&bytes)
}

/// The Mollweide image of `data` at `width` × `height` pixels (outside the ellipse:
/// transparent).
pub fn mollweide_image(data: &SphereData, width: usize, height: usize) -> ColorImage {
    let mut image = ColorImage::filled([width, height], Color32::TRANSPARENT);
    for py in 0..height {
        for px in 0..width {
            let (u, v) = (
                (px as f64 + 0.5) / width as f64,
                (py as f64 + 0.5) / height as f64,
            );
            if let Some(d) = mollweide_direction(u, v) {
                image.pixels[py * width + px] = data.colour(d);
            }
        }
    }
    image
}

/// The equal-area map with graticule, axis marks and colour bar, and an optional line of
/// text under the title. Returns the rectangle of the map's ellipse (for
/// [`map_direction`]).
pub fn map_ui(
    ui: &mut Ui,
    rect: Rect,
    title: &str,
    subtitle: Option<&str>,
    data: &SphereData,
) -> Rect {
    let painter = ui.painter_at(rect);
    draw::view_frame(&painter, rect, title);
    let mut top = TITLE_PT + 24.0;
    let with_legend;
    let subtitle = match (subtitle, data.has_ambiguous_only()) {
        (Some(text), true) => {
            with_legend = format!("{text}. {AMBIGUOUS_LEGEND}");
            Some(with_legend.as_str())
        }
        (None, true) => Some(AMBIGUOUS_LEGEND),
        (subtitle, false) => subtitle,
    };
    if let Some(subtitle) = subtitle {
        draw::fitted_text(
            &painter,
            rect.left_top() + Vec2::new(10.0, TITLE_PT + 12.0),
            Align2::LEFT_TOP,
            subtitle,
            LABEL_PT,
            rect.width() - 20.0,
            INK,
        );
        top += LABEL_PT + 6.0;
    }
    let bar_height = draw::COLOUR_BAR_SPACE;
    let area = Rect::from_min_max(
        rect.min + Vec2::new(16.0, top),
        rect.max - Vec2::new(16.0, bar_height + 16.0),
    );
    // A little room around the ellipse for the marks at its poles and edges.
    let width = (area.width().min(area.height() * 2.0) - 16.0).max(8.0);
    let centred = Rect::from_center_size(area.center(), Vec2::new(width, width / 2.0));
    let ppp = ui.ctx().pixels_per_point();
    let (w_px, h_px) = (
        (centred.width() * ppp).round().max(2.0) as usize,
        (centred.height() * ppp).round().max(1.0) as usize,
    );
    // On whole pixels, so that every texel lands on exactly one screen pixel (any
    // renderer then draws the same picture).
    let min_px = (centred.min.to_vec2() * ppp).round();
    let map_rect = Rect::from_min_size(
        (min_px / ppp).to_pos2(),
        Vec2::new(w_px as f32, h_px as f32) / ppp,
    );
    let key = map_key(data, w_px, h_px);
    let id = egui::Id::unique(("map-texture", title));
    let cached: Option<(u64, TextureHandle)> = ui.ctx().data(|d| d.get_temp(id));
    let texture = match cached {
        Some((k, texture)) if k == key => texture,
        _ => {
            let texture = ui.ctx().load_texture(
                format!("mollweide-{title}"),
                mollweide_image(data, w_px, h_px),
                TextureOptions::NEAREST,
            );
            ui.ctx()
                .data_mut(|d| d.insert_temp(id, (key, texture.clone())));
            texture
        }
    };
    painter.image(
        texture.id(),
        map_rect,
        Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
        Color32::WHITE,
    );
    let reached: Vec<usize> = (0..data.values.len())
        .filter(|&p| data.values[p].is_finite() && data.values[p] > 0.0)
        .collect();
    if reached.len() <= SPARSE_PIXELS {
        for pixel in reached {
            let d = crate::healpix::pixel_to_vec_nest(data.nside, pixel as u32);
            let colour = data.colour(d);
            let at = map_point(map_rect, d);
            painter.circle(at, 6.0, colour, Stroke::new(1.5, INK));
        }
    }
    graticule(&painter, map_rect, data.marker);
    if let Some(pointer) = ui.ctx().pointer_hover_pos()
        && map_rect.contains(pointer)
        && let Some(d) = map_direction(map_rect, pointer)
    {
        draw::readout_box(&painter, pointer, &data.readout(d));
    }
    draw::colour_bar_at_bottom(
        &painter,
        rect,
        0.5,
        data.lo,
        data.hi,
        data.label,
        data.colour_map,
    );
    map_rect
}

/// The direction under `pos` on a map drawn into `map_rect` (`None` outside the ellipse).
pub fn map_direction(map_rect: Rect, pos: Pos2) -> Option<DVec3> {
    mollweide_direction(
        f64::from((pos.x - map_rect.left()) / map_rect.width()),
        f64::from((pos.y - map_rect.top()) / map_rect.height()),
    )
}

/// Screen position of direction `d` on the map in `rect`.
pub fn map_point(rect: Rect, d: DVec3) -> Pos2 {
    let (u, v) = mollweide_fraction(d);
    Pos2::new(
        rect.left() + u as f32 * rect.width(),
        rect.top() + v as f32 * rect.height(),
    )
}

fn graticule(painter: &Painter, rect: Rect, marker: Option<(DVec3, &str)>) {
    let mut labels = draw::Labels::default();
    let line = Stroke::new(1.0, Color32::from_rgba_unmultiplied(255, 255, 255, 170));
    let at = |lon_deg: f64, lat_deg: f64| {
        let (lon, lat) = (lon_deg.to_radians(), lat_deg.to_radians());
        map_point(
            rect,
            DVec3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin()),
        )
    };
    for lat in [-60.0, -30.0, 0.0, 30.0, 60.0] {
        let points = (0..=180).map(|k| at(-179.999 + f64::from(k) * 359.998 / 180.0, lat));
        painter.add(EguiShape::line(points.collect(), line));
    }
    for lon in [-179.999, -120.0, -60.0, 0.0, 60.0, 120.0, 179.999] {
        let points = (0..=90).map(|k| at(lon, -90.0 + f64::from(k) * 2.0));
        painter.add(EguiShape::line(points.collect(), line));
    }
    for (label, d) in [
        ("+x", DVec3::X),
        ("+y", DVec3::Y),
        ("−y", -DVec3::Y),
        ("+z", DVec3::Z),
        ("−z", -DVec3::Z),
    ] {
        let p = map_point(rect, d);
        painter.circle_filled(p, 3.5, INK);
        let (offset, anchor) = if d.z > 0.5 {
            (Vec2::new(0.0, 6.0), Align2::CENTER_TOP)
        } else if d.z < -0.5 {
            (Vec2::new(0.0, -6.0), Align2::CENTER_BOTTOM)
        } else {
            (Vec2::new(6.0, 4.0), Align2::LEFT_TOP)
        };
        labels.fixed(painter, p + offset, anchor, label, LABEL_PT, INK);
    }
    // −x sits on both side edges.
    for edge in [rect.left_center(), rect.right_center()] {
        painter.circle_filled(edge, 3.5, INK);
    }
    labels.fixed(
        painter,
        rect.left_center() + Vec2::new(6.0, 4.0),
        Align2::LEFT_TOP,
        "−x",
        LABEL_PT,
        INK,
    );
    if let Some((d, label)) = marker
        && d.length() > 0.0
    {
        let p = map_point(rect, d);
        painter.circle_stroke(p, 7.0, Stroke::new(2.5, draw::OMEGA));
        labels.near(painter, p, 9.0, label, LABEL_PT, draw::OMEGA);
    }
}
