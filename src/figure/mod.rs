//! Figures drawn straight to PNG (no window, no GPU): equal-area Mollweide maps of values
//! over the sphere of axes, with colour bars and labels. Used for the detour maps; the
//! projection and colour map are shared with the interactive views.

pub mod font;

use std::path::Path;

use glam::DVec3;
use image::{Rgb, RgbImage};

use crate::sweep::healpix::vec_to_pixel_nest;

/// Background, text and frame colours.
const WHITE: Rgb<u8> = Rgb([255, 255, 255]);
const INK: Rgb<u8> = Rgb([20, 20, 20]);
const GRATICULE: Rgb<u8> = Rgb([255, 255, 255]);
/// Colour of pixels with no value (unreachable).
pub const NO_VALUE: Rgb<u8> = Rgb([190, 190, 190]);

/// Viridis, sampled at 0, ¼, ½, ¾, 1 and interpolated linearly.
pub fn viridis(t: f64) -> Rgb<u8> {
    const STOPS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    let c = |k: usize| (STOPS[i][k] + (STOPS[i + 1][k] - STOPS[i][k]) * f).round() as u8;
    Rgb([c(0), c(1), c(2)])
}

/// Mollweide projection of (longitude, latitude) in radians to x ∈ [−2√2, 2√2],
/// y ∈ [−√2, √2].
pub fn mollweide(lon: f64, lat: f64) -> (f64, f64) {
    let target = std::f64::consts::PI * lat.sin();
    let mut theta = lat;
    for _ in 0..30 {
        let f = 2.0 * theta + (2.0 * theta).sin() - target;
        let d = 2.0 + 2.0 * (2.0 * theta).cos();
        if d.abs() < 1e-12 {
            break;
        }
        theta -= f / d;
    }
    let sqrt2 = std::f64::consts::SQRT_2;
    (
        2.0 * sqrt2 / std::f64::consts::PI * lon * theta.cos(),
        sqrt2 * theta.sin(),
    )
}

/// Inverse Mollweide: the direction at projected (x, y), or `None` outside the ellipse.
pub fn inverse_mollweide(x: f64, y: f64) -> Option<DVec3> {
    let sqrt2 = std::f64::consts::SQRT_2;
    if (x / (2.0 * sqrt2)).powi(2) + (y / sqrt2).powi(2) > 1.0 {
        return None;
    }
    let theta = (y / sqrt2).clamp(-1.0, 1.0).asin();
    let lat = ((2.0 * theta + (2.0 * theta).sin()) / std::f64::consts::PI)
        .clamp(-1.0, 1.0)
        .asin();
    let lon = std::f64::consts::PI * x / (2.0 * sqrt2 * theta.cos().max(1e-12));
    if lon.abs() > std::f64::consts::PI {
        return None;
    }
    Some(DVec3::new(
        lat.cos() * lon.cos(),
        lat.cos() * lon.sin(),
        lat.sin(),
    ))
}

/// Pixel position of direction `d` on a Mollweide map drawn into the box (x, y, w, h).
pub fn project_to_box(d: DVec3, x: i64, y: i64, w: i64, h: i64) -> (i64, i64) {
    let sqrt2 = std::f64::consts::SQRT_2;
    let d = d.normalize();
    let (mx, my) = mollweide(d.y.atan2(d.x), d.z.clamp(-1.0, 1.0).asin());
    (
        x + ((mx + 2.0 * sqrt2) / (4.0 * sqrt2) * w as f64) as i64,
        y + ((sqrt2 - my) / (2.0 * sqrt2) * h as f64) as i64,
    )
}

/// A white canvas with text.
pub struct Canvas {
    /// The pixels.
    pub image: RgbImage,
}

impl Canvas {
    /// A white canvas of `width` × `height`.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            image: RgbImage::from_pixel(width, height, WHITE),
        }
    }

    /// Sets a pixel if it is on the canvas.
    pub fn put(&mut self, x: i64, y: i64, colour: Rgb<u8>) {
        if x >= 0 && y >= 0 && (x as u32) < self.image.width() && (y as u32) < self.image.height() {
            self.image.put_pixel(x as u32, y as u32, colour);
        }
    }

    /// Fills a rectangle.
    pub fn fill(&mut self, x: i64, y: i64, w: i64, h: i64, colour: Rgb<u8>) {
        for yy in y..y + h {
            for xx in x..x + w {
                self.put(xx, yy, colour);
            }
        }
    }

    /// Draws `text` with its top-left corner at (x, y).
    pub fn text(&mut self, text: &str, x: i64, y: i64, scale: u32) {
        let mut lit = Vec::new();
        font::for_each_pixel(text, x, y, scale, |px, py| lit.push((px, py)));
        for (px, py) in lit {
            self.put(px, py, INK);
        }
    }

    /// Draws `text` centred on x.
    pub fn text_centred(&mut self, text: &str, x: i64, y: i64, scale: u32) {
        let w = i64::from(font::text_width(text, scale));
        self.text(text, x - w / 2, y, scale);
    }

    /// Writes the canvas as PNG.
    pub fn save(&self, path: &Path) -> Result<(), image::ImageError> {
        self.image.save_with_format(path, image::ImageFormat::Png)
    }
}

/// Label scale: 7 px glyphs × 3 = 21 px text.
pub const TEXT_SCALE: u32 = 3;

/// Draws a Mollweide map of `values` (one per nested HEALPix pixel at `nside`; NaN: no
/// value) into the box (x, y, w, h) with colours from [lo, hi], a graticule every 30° and
/// the directions +x, +y, +z marked.
#[allow(clippy::too_many_arguments)]
pub fn draw_mollweide(
    canvas: &mut Canvas,
    values: &[f32],
    nside: u32,
    lo: f64,
    hi: f64,
    x: i64,
    y: i64,
    w: i64,
    h: i64,
) {
    let sqrt2 = std::f64::consts::SQRT_2;
    let span = (hi - lo).max(1e-12);
    for py in 0..h {
        for px in 0..w {
            let mx = (px as f64 + 0.5) / w as f64 * 4.0 * sqrt2 - 2.0 * sqrt2;
            let my = sqrt2 - (py as f64 + 0.5) / h as f64 * 2.0 * sqrt2;
            if let Some(d) = inverse_mollweide(mx, my) {
                let v = values[vec_to_pixel_nest(nside, d.as_vec3()) as usize];
                let colour = if v.is_finite() {
                    viridis((f64::from(v) - lo) / span)
                } else {
                    NO_VALUE
                };
                canvas.put(x + px, y + py, colour);
            }
        }
    }
    let to_px = |lon: f64, lat: f64| {
        let (mx, my) = mollweide(lon, lat);
        (
            x + ((mx + 2.0 * sqrt2) / (4.0 * sqrt2) * w as f64) as i64,
            y + ((sqrt2 - my) / (2.0 * sqrt2) * h as f64) as i64,
        )
    };
    for lat_deg in [-60.0f64, -30.0, 0.0, 30.0, 60.0] {
        for k in 0..=720 {
            let lon = (f64::from(k) / 720.0 * 360.0 - 180.0).to_radians();
            let (px, py) = to_px(lon, lat_deg.to_radians());
            canvas.put(px, py, GRATICULE);
        }
    }
    for lon_deg in [-120.0f64, -60.0, 0.0, 60.0, 120.0] {
        for k in 0..=360 {
            let lat = (f64::from(k) / 360.0 * 180.0 - 90.0).to_radians();
            let (px, py) = to_px(lon_deg.to_radians(), lat);
            canvas.put(px, py, GRATICULE);
        }
    }
    for (label, lon, lat) in [
        ("+X", 0.0f64, 0.0f64),
        ("+Y", 90.0f64, 0.0),
        ("-Y", -90.0, 0.0),
        ("+Z", 0.0, 90.0),
        ("-Z", 0.0, -90.0),
    ] {
        let (px, py) = to_px(lon.to_radians(), lat.to_radians());
        canvas.fill(px - 3, py - 3, 7, 7, INK);
        let (dx, dy) = if lat > 0.0 {
            (0, 8)
        } else if lat < 0.0 {
            (0, -24)
        } else {
            (22, 8)
        };
        canvas.text_centred(label, px + dx, py + dy, 2);
    }
}

/// Draws a horizontal colour bar for [lo, hi] with end and middle ticks and a label.
pub fn draw_colour_bar(canvas: &mut Canvas, lo: f64, hi: f64, label: &str, x: i64, y: i64, w: i64) {
    let h = 28;
    for px in 0..w {
        let colour = viridis(px as f64 / (w - 1).max(1) as f64);
        canvas.fill(x + px, y, 1, h, colour);
    }
    for (t, value) in [(0.0, lo), (0.5, 0.5 * (lo + hi)), (1.0, hi)] {
        let px = x + (t * (w - 1) as f64) as i64;
        canvas.fill(px - 1, y + h, 3, 8, INK);
        canvas.text_centred(&format!("{value:.2}"), px, y + h + 12, TEXT_SCALE);
    }
    canvas.text_centred(label, x + w / 2, y + h + 44, TEXT_SCALE);
}

/// The detour figure of one setup: ρ for 90° and 180° turns about every axis, side by
/// side, one colour bar, unreachable axes in grey.
pub fn detour_figure(title: &str, map_90: &[f32], map_180: &[f32], nside: u32) -> Canvas {
    let (width, height) = (1600, 760);
    let mut canvas = Canvas::new(width, height);
    let finite = map_90
        .iter()
        .chain(map_180)
        .copied()
        .filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(f64::from(v)), hi.max(f64::from(v)))
    });
    let (lo, hi) = if lo.is_finite() {
        (lo.min(1.0), hi.max(lo.min(1.0) + 0.01))
    } else {
        (1.0, 2.0)
    };
    canvas.text_centred(title, i64::from(width) / 2, 20, TEXT_SCALE);
    let (map_w, map_h) = (740, 370);
    for (i, (values, label)) in [
        (map_90, "90° TURN ABOUT EACH AXIS"),
        (map_180, "180° TURN ABOUT EACH AXIS"),
    ]
    .into_iter()
    .enumerate()
    {
        let x = 40 + i as i64 * 780;
        canvas.text_centred(label, x + map_w / 2, 70, TEXT_SCALE);
        draw_mollweide(&mut canvas, values, nside, lo, hi, x, 110, map_w, map_h);
    }
    canvas.text_centred(
        "EQUAL-AREA MOLLWEIDE MAP OF ROTATION AXES (HAND FRAME), GRATICULE EVERY 30°",
        i64::from(width) / 2,
        500,
        2,
    );
    draw_colour_bar(
        &mut canvas,
        lo,
        hi,
        "DETOUR FACTOR ρ  (1 = DIRECT ROTATION)",
        300,
        560,
        1000,
    );
    canvas.fill(300, 690, 28, 28, NO_VALUE);
    canvas.text("UNREACHABLE", 340, 694, TEXT_SCALE);
    canvas
}

/// The translation figure of one twist-mode setup: the fastest translation per direction
/// (mm/s), directions never reached in grey.
pub fn translation_figure(title: &str, speeds_mm_s: &[f32], nside: u32) -> Canvas {
    let (width, height) = (1600, 760);
    let mut canvas = Canvas::new(width, height);
    let values: Vec<f32> = speeds_mm_s
        .iter()
        .map(|v| if *v > 0.0 { *v } else { f32::NAN })
        .collect();
    let hi = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f32, f32::max);
    let hi = f64::from(hi.max(1e-6));
    canvas.text_centred(title, i64::from(width) / 2, 20, TEXT_SCALE);
    canvas.text_centred(
        "FASTEST TRANSLATION IN EACH DIRECTION",
        i64::from(width) / 2,
        70,
        TEXT_SCALE,
    );
    draw_mollweide(&mut canvas, &values, nside, 0.0, hi, 320, 110, 960, 480);
    // Few directions may be reachable (one free axis: ±v̂ only): mark each reached pixel.
    let centres = crate::sweep::healpix::pixel_centres(nside);
    for (centre, value) in centres.iter().zip(&values) {
        if value.is_finite() {
            let (px, py) = project_to_box(*centre, 320, 110, 960, 480);
            let colour = viridis(f64::from(*value) / hi);
            for dy in -9i64..=9 {
                for dx in -9i64..=9 {
                    let r2 = dx * dx + dy * dy;
                    if r2 <= 81 {
                        canvas.put(px + dx, py + dy, if r2 >= 64 { INK } else { colour });
                    }
                }
            }
        }
    }
    canvas.text_centred(
        "EQUAL-AREA MOLLWEIDE MAP OF TRANSLATION DIRECTIONS (HAND FRAME), GRATICULE EVERY 30°",
        i64::from(width) / 2,
        600,
        2,
    );
    draw_colour_bar(
        &mut canvas,
        0.0,
        hi,
        "TRANSLATION SPEED (MM/S)",
        300,
        630,
        1000,
    );
    canvas.fill(40, 700, 28, 28, NO_VALUE);
    canvas.text("NOT REACHED", 80, 704, TEXT_SCALE);
    canvas
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mollweide_round_trips() {
        for (lon, lat) in [(0.3f64, 0.2f64), (-2.5, -1.1), (3.0, 1.4), (0.0, 0.0)] {
            let (x, y) = mollweide(lon, lat);
            let d = inverse_mollweide(x, y).unwrap();
            let want = DVec3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin());
            assert!((d - want).length() < 1e-9, "{lon} {lat}");
        }
        assert!(inverse_mollweide(2.9, 0.0).is_none());
    }
}
