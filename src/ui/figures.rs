//! The figures the CLI writes — the design study, compare, the model comparison, a sweep's
//! detour and translation maps — drawn with egui like the explorer's views (the app's
//! fonts, units on every axis, 1-2-5 ticks, legends) and painted by the same headless
//! renderer (egui-wgpu, or the CPU painter without an adapter).

use std::path::Path;

use egui::epaint::TextShape;
use egui::{Align2, Color32, Painter, Pos2, Rect, Shape, Stroke, Ui, Vec2};

use super::coverage::{SphereData, map_ui};
use super::draw::{self, INK, LABEL_PT, NO_VALUE, TITLE_PT};
use super::headless::RenderError;
use super::headless::{HeadlessRenderer, PngText, render_frames, write_png_with_text};
use crate::chart::{ColourMap, nice_ticks, tick_label};
use crate::output::{FigureWriter, SetupFigure};

/// Colours of the series of a plot, in order (colour-blind safe: blue, orange, green,
/// purple).
pub const SERIES_COLOURS: [Color32; 4] = [
    Color32::from_rgb(31, 119, 180),
    Color32::from_rgb(255, 127, 14),
    Color32::from_rgb(44, 160, 44),
    Color32::from_rgb(148, 103, 189),
];

/// One set of points of a plot.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend label (empty: not in the legend).
    pub label: String,
    /// Line and marker colour.
    pub colour: Color32,
    /// (x, y) points; a NaN y breaks the line.
    pub points: Vec<(f64, f64)>,
    /// Whether consecutive points are joined by a line (markers only otherwise).
    pub joined: bool,
}

/// A line plot: titles and axis labels (with units) and its series.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Title above the plot.
    pub title: String,
    /// x-axis label, with the unit.
    pub x_label: String,
    /// y-axis label, with the unit (written upwards beside the axis; empty: none, the
    /// title carries the unit).
    pub y_label: String,
    /// The x range; `None`: the data's.
    pub x_range: Option<(f64, f64)>,
    /// The series.
    pub series: Vec<Series>,
}

fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    (lo <= hi).then_some((lo, hi))
}

/// Text written upwards (rotated a quarter turn), centred on `centre`.
fn upward_text(painter: &Painter, centre: Pos2, text: &str, size: f32, colour: Color32) {
    let galley = painter.layout_no_wrap(text.to_owned(), draw::font(size), colour);
    let size = galley.size();
    // Rotating by −90° about the galley's top-left corner puts its text running upwards
    // from there; place that corner so the text's centre lands on `centre`.
    let corner = centre + Vec2::new(-size.y / 2.0, size.x / 2.0);
    painter.add(Shape::Text(
        TextShape::new(corner, galley, colour).with_angle(-std::f32::consts::FRAC_PI_2),
    ));
}

/// Draws `panel` into `rect`: frame, 1-2-5 ticks with labels, a light grid, axis labels and
/// the series (lines and markers).
/// Where a drawn plot put its data: the plot area and the data ranges it spans.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlotFrame {
    /// The plot area (inside the axes).
    pub plot: Rect,
    /// The x range drawn.
    pub x: (f64, f64),
    /// The y range drawn.
    pub y: (f64, f64),
}

impl PlotFrame {
    /// The screen point of data (x, y).
    pub fn screen(&self, x: f64, y: f64) -> Pos2 {
        Pos2::new(
            self.plot.left() + ((x - self.x.0) / (self.x.1 - self.x.0)) as f32 * self.plot.width(),
            self.plot.bottom()
                - ((y - self.y.0) / (self.y.1 - self.y.0)) as f32 * self.plot.height(),
        )
    }
}

/// Draws `panel` in `rect`; returns where its data went (`None`: no values to plot).
pub fn line_plot(painter: &Painter, rect: Rect, panel: &Panel) -> Option<PlotFrame> {
    draw::fitted_text(
        painter,
        rect.left_top(),
        Align2::LEFT_TOP,
        &panel.title,
        LABEL_PT,
        rect.width(),
        INK,
    );
    // Room on the left for tick labels, and for the upward y label when there is one.
    let left = if panel.y_label.is_empty() { 3.6 } else { 5.2 } * LABEL_PT;
    let plot = Rect::from_min_max(
        rect.min + Vec2::new(left, LABEL_PT + 14.0),
        rect.max - Vec2::new(12.0, 2.0 * LABEL_PT + 16.0),
    );
    painter.text(
        Pos2::new(plot.center().x, rect.bottom()),
        Align2::CENTER_BOTTOM,
        &panel.x_label,
        draw::font(LABEL_PT),
        INK,
    );
    if !panel.y_label.is_empty() {
        upward_text(
            painter,
            Pos2::new(rect.left() + LABEL_PT * 0.6, plot.center().y),
            &panel.y_label,
            LABEL_PT,
            INK,
        );
    }
    let xs = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1));
    let (Some(data_x), Some((mut y_lo, mut y_hi))) = (finite_range(xs), finite_range(ys)) else {
        painter.rect_stroke(plot, 0.0, Stroke::new(1.0, INK), egui::StrokeKind::Middle);
        painter.text(
            plot.center(),
            Align2::CENTER_CENTER,
            "no values",
            draw::font(LABEL_PT),
            INK,
        );
        return None;
    };
    let (x_lo, x_hi) = match panel.x_range.unwrap_or(data_x) {
        (lo, hi) if hi - lo < 1e-9 => (lo - 1.0, hi + 1.0),
        range => range,
    };
    if y_hi - y_lo < 1e-9 {
        y_lo -= 0.5_f64.max(y_lo.abs() * 0.1);
        y_hi += 0.5_f64.max(y_hi.abs() * 0.1);
    }
    let pad = 0.06 * (y_hi - y_lo);
    // Magnitudes start at 0, so that bars of equal height read as equal values.
    let (y_lo, y_hi) = (if y_lo >= 0.0 { 0.0 } else { y_lo - pad }, y_hi + pad);
    let frame = PlotFrame {
        plot,
        x: (x_lo, x_hi),
        y: (y_lo, y_hi),
    };
    let to_screen = |x: f64, y: f64| frame.screen(x, y);
    let grid = Stroke::new(1.0, Color32::from_gray(225));
    let tick = Stroke::new(1.0, INK);
    let x_ticks = nice_ticks(x_lo, x_hi, ((plot.width() / 70.0) as usize).clamp(2, 10));
    let x_step = x_ticks.get(1).map_or(1.0, |t| t - x_ticks[0]);
    for &x in &x_ticks {
        let p = to_screen(x, y_lo);
        painter.line_segment(
            [Pos2::new(p.x, plot.top()), Pos2::new(p.x, plot.bottom())],
            grid,
        );
        painter.line_segment(
            [
                Pos2::new(p.x, plot.bottom()),
                Pos2::new(p.x, plot.bottom() + 5.0),
            ],
            tick,
        );
        painter.text(
            Pos2::new(p.x, plot.bottom() + 6.0),
            Align2::CENTER_TOP,
            tick_label(x, x_step),
            draw::font(LABEL_PT),
            INK,
        );
    }
    let y_ticks = nice_ticks(y_lo, y_hi, ((plot.height() / 40.0) as usize).clamp(2, 8));
    let y_step = y_ticks.get(1).map_or(1.0, |t| t - y_ticks[0]);
    for &y in &y_ticks {
        let p = to_screen(x_lo, y);
        painter.line_segment(
            [Pos2::new(plot.left(), p.y), Pos2::new(plot.right(), p.y)],
            grid,
        );
        painter.line_segment(
            [
                Pos2::new(plot.left() - 5.0, p.y),
                Pos2::new(plot.left(), p.y),
            ],
            tick,
        );
        painter.text(
            Pos2::new(plot.left() - 7.0, p.y),
            Align2::RIGHT_CENTER,
            tick_label(y, y_step),
            draw::font(LABEL_PT),
            INK,
        );
    }
    painter.rect_stroke(plot, 0.0, Stroke::new(1.0, INK), egui::StrokeKind::Middle);
    let clipped = painter.with_clip_rect(plot.expand(4.0));
    for series in &panel.series {
        if series.joined {
            let mut run: Vec<Pos2> = Vec::new();
            for &(x, y) in series.points.iter().chain([(f64::NAN, f64::NAN)].iter()) {
                if x.is_finite() && y.is_finite() {
                    run.push(to_screen(x, y));
                } else if !run.is_empty() {
                    clipped.add(Shape::line(
                        std::mem::take(&mut run),
                        Stroke::new(2.0, series.colour),
                    ));
                }
            }
        }
        for &(x, y) in &series.points {
            if x.is_finite() && y.is_finite() {
                clipped.circle_filled(to_screen(x, y), 3.0, series.colour);
            }
        }
    }
    Some(frame)
}

/// A colour swatch (a filled square) with `text` to its right, its left edge at `left`;
/// returns its width.
pub fn swatch(painter: &Painter, left: Pos2, colour: Color32, text: &str) -> f32 {
    let square = Rect::from_min_size(left - Vec2::new(0.0, 8.0), Vec2::splat(16.0));
    painter.rect_filled(square, 0.0, colour);
    painter.rect_stroke(square, 0.0, Stroke::new(1.0, INK), egui::StrokeKind::Inside);
    let text_rect = painter.text(
        left + Vec2::new(22.0, 0.0),
        Align2::LEFT_CENTER,
        text,
        draw::font(LABEL_PT),
        INK,
    );
    text_rect.right() - left.x
}

/// The legend of `series` (those with a label) in one row centred on `centre`.
pub fn legend(painter: &Painter, centre: Pos2, series: &[Series]) {
    let entries: Vec<&Series> = series.iter().filter(|s| !s.label.is_empty()).collect();
    let widths: Vec<f32> = entries
        .iter()
        .map(|s| {
            40.0 + painter
                .layout_no_wrap(s.label.clone(), draw::font(LABEL_PT), INK)
                .size()
                .x
        })
        .collect();
    let total: f32 = widths.iter().sum::<f32>() + 24.0 * entries.len().saturating_sub(1) as f32;
    let mut x = centre.x - total / 2.0;
    for (s, w) in entries.iter().zip(&widths) {
        painter.line_segment(
            [Pos2::new(x, centre.y), Pos2::new(x + 28.0, centre.y)],
            Stroke::new(2.0, s.colour),
        );
        painter.circle_filled(Pos2::new(x + 14.0, centre.y), 3.0, s.colour);
        painter.text(
            Pos2::new(x + 34.0, centre.y),
            Align2::LEFT_CENTER,
            &s.label,
            draw::font(LABEL_PT),
            INK,
        );
        x += w + 24.0;
    }
}

/// A figure's white background, title and an optional line under it; returns the rest of
/// `rect`.
pub fn header(painter: &Painter, rect: Rect, title: &str, subtitle: Option<&str>) -> Rect {
    painter.rect_filled(rect, 0.0, Color32::WHITE);
    draw::fitted_text(
        painter,
        Pos2::new(rect.center().x, rect.top() + 10.0),
        Align2::CENTER_TOP,
        title,
        TITLE_PT + 3.0,
        rect.width() - 20.0,
        INK,
    );
    let mut top = rect.top() + 10.0 + TITLE_PT + 10.0;
    if let Some(subtitle) = subtitle {
        draw::fitted_text(
            painter,
            Pos2::new(rect.center().x, top),
            Align2::CENTER_TOP,
            subtitle,
            LABEL_PT,
            rect.width() - 20.0,
            INK,
        );
        top += LABEL_PT + 8.0;
    }
    Rect::from_min_max(Pos2::new(rect.left(), top), rect.max)
}

/// Plots in a grid of `columns` columns under a title, and one legend (the first panel's
/// series) at the bottom.
pub fn plot_grid(
    ui: &mut Ui,
    title: &str,
    subtitle: Option<&str>,
    panels: &[Panel],
    columns: usize,
) {
    let rect = ui.max_rect();
    let painter = ui.painter_at(rect);
    let body = header(&painter, rect, title, subtitle);
    let legend_height = 36.0;
    let area = Rect::from_min_max(body.min, body.max - Vec2::new(0.0, legend_height));
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns).max(1);
    let cell = Vec2::new(area.width() / columns as f32, area.height() / rows as f32);
    for (k, panel) in panels.iter().enumerate() {
        let origin =
            area.min + Vec2::new((k % columns) as f32 * cell.x, (k / columns) as f32 * cell.y);
        let _ = line_plot(
            &painter,
            Rect::from_min_size(origin, cell).shrink(16.0),
            panel,
        );
    }
    if let Some(first) = panels.first() {
        legend(
            &painter,
            Pos2::new(rect.center().x, rect.bottom() - legend_height / 2.0),
            &first.series,
        );
    }
}

/// Maps side by side under a title, each with its own title and colour bar, and a legend
/// line at the bottom (the grey of "no value", and `note`).
pub fn map_row(
    ui: &mut Ui,
    title: &str,
    subtitle: Option<&str>,
    maps: &[(&str, SphereData)],
    no_value: &str,
) {
    let rect = ui.max_rect();
    let painter = ui.painter_at(rect);
    let body = header(&painter, rect, title, subtitle);
    let legend_height = 34.0;
    let area = Rect::from_min_max(body.min, body.max - Vec2::new(0.0, legend_height));
    let width = area.width() / maps.len().max(1) as f32;
    for (k, (map_title, data)) in maps.iter().enumerate() {
        let cell = Rect::from_min_size(
            area.min + Vec2::new(k as f32 * width, 0.0),
            Vec2::new(width, area.height()),
        );
        let _ = map_ui(ui, cell.shrink(6.0), map_title, None, data);
    }
    swatch(
        &painter,
        Pos2::new(rect.left() + 24.0, rect.bottom() - legend_height / 2.0),
        NO_VALUE,
        no_value,
    );
}

/// The detour figure of one setup: ρ for 90° and 180° turns about every axis, side by side
/// on one colour range, unreachable axes grey.
pub fn detour_figure(ui: &mut Ui, title: &str, map_90: &[f32], map_180: &[f32], nside: u32) {
    let (lo, hi) = match finite_range(map_90.iter().chain(map_180).map(|v| f64::from(*v))) {
        Some((lo, hi)) => (lo.min(1.0), hi.max(lo.min(1.0) + 0.01)),
        None => (1.0, 2.0),
    };
    let data = |values| SphereData {
        values,
        nside,
        lo,
        hi,
        label: "detour factor ρ (turn time ÷ direct time; 1 = direct rotation)",
        colour_map: ColourMap::Magnitude,
        marker: None,
        unambiguous: None,
    };
    map_row(
        ui,
        title,
        Some("Equal-area Mollweide maps of rotation axes in the hand frame, graticule every 30°"),
        &[
            ("90° turn about each axis", data(map_90)),
            ("180° turn about each axis", data(map_180)),
        ],
        "unreachable: no sequence of commands turns the object that way",
    );
}

/// The translation figure of one twist-mode setup: the fastest translation per direction
/// (mm/s), directions never reached grey.
pub fn translation_figure(ui: &mut Ui, title: &str, speeds_mm_s: &[f32], nside: u32) {
    let hi = speeds_mm_s
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, v| m.max(f64::from(*v)))
        .max(1e-6);
    map_row(
        ui,
        title,
        Some(
            "Equal-area Mollweide map of translation directions in the hand frame, graticule every 30°",
        ),
        &[(
            "Fastest translation in each direction",
            SphereData {
                values: speeds_mm_s,
                nside,
                lo: 0.0,
                hi,
                label: "translation speed |v| (mm/s)",
                colour_map: ColourMap::Magnitude,
                marker: None,
                unambiguous: None,
            },
        )],
        "not reached by any belt-speed sample",
    );
}

/// How a figure is written: its size in points, pixels per point, and the PNG's text.
#[derive(Clone, Debug)]
pub struct FigureOutput {
    /// Size in points (at scale 1, pixels).
    pub size_pt: [f32; 2],
    /// Pixels per point (`--scale`): 2 or 3 for print.
    pub scale: f32,
    /// Text chunks of the PNG (title, preset hash, version…).
    pub text: PngText,
}

impl FigureOutput {
    /// A figure of `size_pt` points at `scale` pixels per point, with `text`.
    pub fn new(size_pt: [f32; 2], scale: f32, text: PngText) -> Self {
        Self {
            size_pt,
            scale,
            text,
        }
    }

    /// The image size in pixels.
    pub fn size_px(&self) -> [u32; 2] {
        [
            (self.size_pt[0] * self.scale).round() as u32,
            (self.size_pt[1] * self.scale).round() as u32,
        ]
    }
}

/// Draws `figure` with `renderer` and writes it to `path` as PNG, atomically.
pub fn write_figure(
    renderer: &mut HeadlessRenderer,
    path: &Path,
    output: &FigureOutput,
    figure: impl FnMut(&mut Ui),
) -> Result<(), RenderError> {
    let image = render_frames(renderer, output.size_px(), output.scale, figure)?;
    write_png_with_text(&image, path, &output.text)
}

/// A `--scale` outside [0.5, 8] pixels per point.
#[derive(Debug, thiserror::Error)]
#[error("--scale {0}: expected pixels per point between 0.5 and 8")]
pub struct ScaleError(pub f32);

/// Checks a `--scale` value: pixels per point in [0.5, 8].
pub fn check_scale(scale: f32) -> Result<f32, ScaleError> {
    if scale.is_finite() && (0.5..=8.0).contains(&scale) {
        Ok(scale)
    } else {
        Err(ScaleError(scale))
    }
}

/// The sweep output's [`FigureWriter`]: the detour and translation figures of
/// [`detour_figure`] and [`translation_figure`] at `scale`, with the preset's hash in each
/// PNG's text. The renderer opens at the first figure.
pub fn setup_figure_writer(scale: f32, preset_text: &str) -> FigureWriter {
    let preset_text = preset_text.to_owned();
    let mut renderer: Option<HeadlessRenderer> = None;
    Box::new(move |figure: &SetupFigure, path: &Path| {
        let renderer = match &mut renderer {
            Some(renderer) => renderer,
            None => renderer.insert(HeadlessRenderer::new()?),
        };
        let title = match figure {
            SetupFigure::Detour { title, .. } | SetupFigure::Translation { title, .. } => title,
        };
        let output = FigureOutput::new(
            [1600.0, 640.0],
            scale,
            PngText::new(title).with_preset(&preset_text),
        );
        Ok(write_figure(renderer, path, &output, |ui| match figure {
            SetupFigure::Detour {
                title,
                map_90,
                map_180,
                nside,
            } => detour_figure(ui, title, map_90, map_180, *nside),
            SetupFigure::Translation {
                title,
                speeds_mm_s,
                nside,
            } => translation_figure(ui, title, speeds_mm_s, *nside),
        })?)
    })
}
