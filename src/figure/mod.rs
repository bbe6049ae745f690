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

    /// The canvas encoded as PNG.
    pub fn png_bytes(&self) -> Result<Vec<u8>, image::ImageError> {
        let mut bytes = std::io::Cursor::new(Vec::new());
        self.image.write_to(&mut bytes, image::ImageFormat::Png)?;
        Ok(bytes.into_inner())
    }
}

/// Label scale: 7 px glyphs × 3 = 21 px text.
pub const TEXT_SCALE: u32 = 3;

/// How much of its colour a pale (ambiguous-only) pixel keeps.
pub const PALE_COLOUR_SHARE: f64 = 0.45;

/// `colour` washed out toward white: a pixel reached only by equilibria that are not
/// unique (lighter than the grey of "not reached").
pub fn pale(colour: Rgb<u8>) -> Rgb<u8> {
    let mix = |c: u8| (f64::from(c) * PALE_COLOUR_SHARE + 255.0 * (1.0 - PALE_COLOUR_SHARE)) as u8;
    Rgb([mix(colour.0[0]), mix(colour.0[1]), mix(colour.0[2])])
}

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
    draw_mollweide_marked(canvas, values, None, nside, lo, hi, x, y, w, h);
}

/// [`draw_mollweide`], with the pixels where `pale` is true drawn pale.
#[allow(clippy::too_many_arguments)]
pub fn draw_mollweide_marked(
    canvas: &mut Canvas,
    values: &[f32],
    pale_pixels: Option<&[bool]>,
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
                let pixel = vec_to_pixel_nest(nside, d.as_vec3()) as usize;
                let v = values[pixel];
                let colour = if !v.is_finite() {
                    NO_VALUE
                } else if pale_pixels.is_some_and(|p| p.get(pixel) == Some(&true)) {
                    pale(viridis((f64::from(v) - lo) / span))
                } else {
                    viridis((f64::from(v) - lo) / span)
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

/// One line of a plot: legend label, colour, (x, y) points (NaN y: gap).
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Line colour.
    pub colour: Rgb<u8>,
    /// Points in x order.
    pub points: Vec<(f64, f64)>,
}

/// Distinct line colours (colour-blind friendly: Okabe–Ito).
pub const SERIES_COLOURS: [Rgb<u8>; 4] = [
    Rgb([0, 114, 178]),
    Rgb([213, 94, 0]),
    Rgb([0, 158, 115]),
    Rgb([204, 121, 167]),
];

fn line(
    canvas: &mut Canvas,
    (x0, y0): (i64, i64),
    (x1, y1): (i64, i64),
    colour: Rgb<u8>,
    width: i64,
) {
    let steps = (x1 - x0).abs().max((y1 - y0).abs()).max(1);
    for k in 0..=steps {
        let x = x0 + (x1 - x0) * k / steps;
        let y = y0 + (y1 - y0) * k / steps;
        canvas.fill(x - width / 2, y - width / 2, width, width, colour);
    }
}

/// A line plot in the box (x, y, w, h): frame, ticks with values, axis labels, legend.
#[allow(clippy::too_many_arguments)]
pub fn line_plot(
    canvas: &mut Canvas,
    x: i64,
    y: i64,
    w: i64,
    h: i64,
    title: &str,
    x_label: &str,
    y_label: &str,
    x_range: (f64, f64),
    series: &[Series],
) {
    let finite = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .filter(|v| v.is_finite());
    let (mut lo, mut hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        hi = lo + 1.0;
    }
    let pad = 0.05 * (hi - lo);
    let (lo, hi) = (lo - pad, hi + pad);
    let (left, top, right, bottom) = (x + 120, y + 50, x + w - 20, y + h - 90);
    let to_px = |px: f64, py: f64| {
        (
            left + ((px - x_range.0) / (x_range.1 - x_range.0) * (right - left) as f64) as i64,
            bottom - ((py - lo) / (hi - lo) * (bottom - top) as f64) as i64,
        )
    };
    canvas.text_centred(title, (left + right) / 2, y + 10, TEXT_SCALE);
    // Frame and ticks.
    line(canvas, (left, top), (left, bottom), INK, 2);
    line(canvas, (left, bottom), (right, bottom), INK, 2);
    // x ticks every 15 when the range is a multiple of 15 (tilts), else quarters.
    let span = x_range.1 - x_range.0;
    let x_ticks = if (span / 15.0).fract() == 0.0 && span >= 30.0 {
        (span / 15.0) as i32
    } else {
        4
    };
    for k in 0..=x_ticks {
        let xv = x_range.0 + f64::from(k) / f64::from(x_ticks) * span;
        let (px, _) = to_px(xv, lo);
        line(canvas, (px, bottom), (px, bottom + 8), INK, 2);
        canvas.text_centred(&format!("{xv:.0}"), px, bottom + 14, 2);
    }
    for k in 0..=4 {
        let t = f64::from(k) / 4.0;
        let yv = lo + t * (hi - lo);
        let (_, py) = to_px(x_range.0, yv);
        line(canvas, (left - 8, py), (left, py), INK, 2);
        let label = if (hi - lo) < 0.5 {
            format!("{yv:.3}")
        } else {
            format!("{yv:.2}")
        };
        let lw = i64::from(font::text_width(&label, 2));
        canvas.text(&label, left - 14 - lw, py - 7, 2);
    }
    canvas.text_centred(x_label, (left + right) / 2, bottom + 44, TEXT_SCALE);
    canvas.text(y_label, x + 10, y + 10, 2);
    for s in series {
        let mut previous: Option<(i64, i64)> = None;
        for &(px, py) in &s.points {
            if !py.is_finite() {
                previous = None;
                continue;
            }
            let p = to_px(px, py);
            if let Some(q) = previous {
                line(canvas, q, p, s.colour, 3);
            }
            canvas.fill(p.0 - 4, p.1 - 4, 9, 9, s.colour);
            previous = Some(p);
        }
    }
}

/// Draws a legend row of `series` at (x, y).
pub fn legend(canvas: &mut Canvas, x: i64, y: i64, series: &[Series]) {
    let mut cx = x;
    for s in series {
        canvas.fill(cx, y + 4, 40, 8, s.colour);
        canvas.text(&s.label, cx + 50, y, TEXT_SCALE);
        cx += 60 + i64::from(font::text_width(&s.label, TEXT_SCALE)) + 40;
    }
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
