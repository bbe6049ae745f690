//! Metrics against ring tilt for tilt sweeps: one small plot per metric, every setup a
//! dot, the mean at each tilt joined by a line, axes labelled with units.

use egui::{Painter, Pos2, Rect, Stroke, Vec2};

use super::draw::{self, INK, TITLE_PT};
use super::figures::{self, Panel, Series};
use crate::sweep::schedule::SetupResult;

/// One plotted metric: its title (with unit) and how to read it from a result.
pub struct Metric {
    /// Axis title with unit.
    pub title: &'static str,
    /// The value of a setup (None: not defined, e.g. max gap with nothing reached).
    pub value: fn(&SetupResult) -> Option<f64>,
}

/// Which metrics a plot grid shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MetricSet {
    /// The four the design study uses (the dashboard's quarter).
    Main,
    /// Every per-setup metric of a sweep (the Tilt plots view).
    All,
}

/// The metrics plotted against tilt.
pub fn tilt_metrics(set: MetricSet, twist: bool) -> Vec<Metric> {
    let mut metrics = vec![
        Metric {
            title: "coverage within 5° (%)",
            value: |r| Some(100.0 * r.metrics.coverage_5deg),
        },
        Metric {
            title: "largest gap (°)",
            value: |r| r.metrics.max_gap_deg,
        },
        Metric {
            title: "orthogonality (sin of widest pair, 1 = 90°)",
            value: |r| Some(r.metrics.orthogonality),
        },
        Metric {
            title: "fastest rotation (rad/s)",
            value: |r| Some(r.metrics.axis_speed_max_rad_s),
        },
    ];
    if set == MetricSet::All {
        metrics.extend([
            Metric {
                title: "coverage within 2° (%)",
                value: |r| Some(100.0 * r.metrics.coverage_2deg),
            },
            Metric {
                title: "coverage within 10° (%)",
                value: |r| Some(100.0 * r.metrics.coverage_10deg),
            },
            Metric {
                title: "mean fastest rotation over reached axes (rad/s)",
                value: |r| Some(r.metrics.axis_speed_mean_rad_s),
            },
            Metric {
                title: "stalled speed samples (%)",
                value: |r| Some(100.0 * r.metrics.stall_fraction),
            },
        ]);
    }
    if twist {
        metrics.push(Metric {
            title: "pure translation (% of speed directions)",
            value: |r| {
                r.metrics
                    .translation
                    .map(|t| 100.0 * t.pure_translation_fraction)
            },
        });
    }
    metrics
}

/// The tilt a setup is plotted at: the mean of its ring tilts (degrees; tilt sweeps over
/// all rings give every ring the same tilt).
pub fn setup_tilt_deg(result: &SetupResult) -> f64 {
    let tilts = &result.setup.tilt_deg;
    tilts.iter().sum::<f64>() / tilts.len().max(1) as f64
}

/// Whether the results span more than one tilt (otherwise there is nothing to plot).
pub fn has_tilt_axis(results: &[std::sync::Arc<SetupResult>]) -> bool {
    let mut tilts = results.iter().map(|r| setup_tilt_deg(r));
    match tilts.next() {
        Some(first) => tilts.any(|t| (t - first).abs() > 1e-9),
        None => false,
    }
}

/// A setup's dot in one of the plots: where it is drawn and what it says.
#[derive(Clone, Debug, PartialEq)]
pub struct PlottedDot {
    /// Index of the setup in the results.
    pub setup: usize,
    /// Screen position.
    pub at: Pos2,
    /// The readout: setup, tilt and the metric with its unit.
    pub readout: String,
}

/// Radius (points) within which the pointer is over a dot.
pub const DOT_PICK_PX: f32 = 8.0;

/// Draws the metrics of `set` in a grid inside `rect`, the `selected` setup ringed in
/// every plot; returns every setup's dot (for hover readouts and clicks).
pub fn tilt_plots(
    painter: &Painter,
    rect: Rect,
    results: &[std::sync::Arc<SetupResult>],
    set: MetricSet,
    twist: bool,
    selected: Option<usize>,
) -> Vec<PlottedDot> {
    draw::view_frame(
        painter,
        rect,
        if selected.is_some() {
            "Metrics against ring tilt (ringed: the selected setup; click a dot to select one)"
        } else {
            "Metrics against ring tilt"
        },
    );
    let metrics = tilt_metrics(set, twist);
    // The grid whose cells come closest to a legible 280 × 200 points: the number of
    // columns that maximises the worse of the two ratios.
    let fit = |columns: usize| {
        let rows = metrics.len().div_ceil(columns);
        let (w, h) = (rect.width() / columns as f32, rect.height() / rows as f32);
        (w / 280.0).min(h / 200.0)
    };
    let columns = (1..=4.min(metrics.len()))
        .max_by(|&a, &b| fit(a).total_cmp(&fit(b)))
        .unwrap_or(1);
    let rows = metrics.len().div_ceil(columns);
    let area = Rect::from_min_max(rect.min + Vec2::new(0.0, TITLE_PT + 16.0), rect.max);
    let cell = Vec2::new(area.width() / columns as f32, area.height() / rows as f32);
    let mut dots = Vec::new();
    for (k, metric) in metrics.iter().enumerate() {
        let origin =
            area.min + Vec2::new((k % columns) as f32 * cell.x, (k / columns) as f32 * cell.y);
        let Some(frame) = line_plot(
            painter,
            Rect::from_min_size(origin, cell).shrink(8.0),
            metric,
            results,
        ) else {
            continue;
        };
        for (setup, result) in results.iter().enumerate() {
            let Some(value) = (metric.value)(result).filter(|v| v.is_finite()) else {
                continue;
            };
            let tilt = setup_tilt_deg(result);
            let at = frame.screen(tilt, value);
            if selected == Some(setup) {
                painter.circle_stroke(at, 6.0, Stroke::new(2.0, INK));
            }
            dots.push(PlottedDot {
                setup,
                at,
                readout: format!(
                    "setup {}: tilt {tilt:.1}°\n{}: {value:.3}",
                    result.setup.index, metric.title
                ),
            });
        }
    }
    dots
}

/// One metric against tilt in `rect`: every setup a dot, the mean at each tilt joined.
fn line_plot(
    painter: &Painter,
    rect: Rect,
    metric: &Metric,
    results: &[std::sync::Arc<SetupResult>],
) -> Option<figures::PlotFrame> {
    let points: Vec<(f64, f64)> = results
        .iter()
        .filter_map(|r| (metric.value)(r).map(|v| (setup_tilt_deg(r), v)))
        .filter(|(_, v)| v.is_finite())
        .collect();
    let mut by_tilt: Vec<(f64, f64, usize)> = Vec::new();
    for &(x, y) in &points {
        match by_tilt.iter_mut().find(|(t, _, _)| (t - x).abs() < 1e-9) {
            Some(entry) => {
                entry.1 += y;
                entry.2 += 1;
            }
            None => by_tilt.push((x, y, 1)),
        }
    }
    by_tilt.sort_by(|a, b| a.0.total_cmp(&b.0));
    let colour = draw::ring_colour(0);
    let panel = Panel {
        title: metric.title.to_owned(),
        x_label: "ring tilt α (°)".to_owned(),
        y_label: String::new(),
        x_range: None,
        series: vec![
            Series {
                label: String::new(),
                colour,
                points: by_tilt
                    .iter()
                    .map(|&(x, sum, n)| (x, sum / n as f64))
                    .collect(),
                joined: true,
            },
            Series {
                label: String::new(),
                colour,
                points,
                joined: false,
            },
        ],
    };
    figures::line_plot(painter, rect, &panel)
}
