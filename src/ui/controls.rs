//! The side panels: object and ring controls with belt-speed sliders (every change
//! re-solves at once), and the results panel with the selected setup's metrics.

use egui::{Align2, Color32, DragValue, Painter, Pos2, Rect, Slider, Ui};
use glam::DVec3;

use super::ExplorerError;
use super::draw::{self, INK, LABEL_PT};
use super::state::{SweepState, ViewState, default_speeds};
use crate::model::Shape;
use crate::preset::Preset;
use crate::sweep::schedule::SetupResult;

/// Text fields that outlive a frame.
pub struct ControlsState {
    /// Preset file to open or save.
    pub path: String,
    /// Folder for exported figures and results.
    pub export_dir: String,
}

impl ControlsState {
    /// Fields for a freshly loaded preset: its own file, or `<name>.toml`.
    pub fn for_preset(preset: &Preset) -> Self {
        let path = if preset.origin.starts_with("bundled:") {
            format!("{}.toml", preset.output_name())
        } else {
            preset.origin.clone()
        };
        Self {
            path,
            export_dir: "ringsweep-out".to_owned(),
        }
    }
}

fn vec3_editor_ui(ui: &mut Ui, id: &str, v: &mut DVec3, speed: f64) -> bool {
    let mut changed = false;
    ui.push_id(id, |ui| {
        ui.horizontal(|ui| {
            for (name, c) in [("x", &mut v.x), ("y", &mut v.y), ("z", &mut v.z)] {
                let label = ui.label(name);
                changed |= ui
                    .add(DragValue::new(c).speed(speed).max_decimals(3))
                    .labelled_by(label.id)
                    .changed();
            }
        });
    });
    changed
}

/// Object, rings and speeds. Returns Ok(true) when the layout changed.
pub fn controls_ui(
    ui: &mut Ui,
    _fields: &mut ControlsState,
    state: &mut ViewState,
) -> Result<bool, ExplorerError> {
    let mut shape = state.preset.layout.shape;
    let mut rings = state.preset.layout.rings.clone();
    let mut layout_changed = false;

    ui.heading("Object");
    let radius = super::state::bounding_radius_mm(&shape) / 3f64.sqrt().max(1.0);
    let mut kind = shape.kind_name();
    egui::ComboBox::from_label("shape")
        .selected_text(kind)
        .show_ui(ui, |ui| {
            for name in ["sphere", "box", "cylinder", "ellipsoid"] {
                ui.selectable_value(&mut kind, name, name);
            }
        });
    if kind != shape.kind_name() {
        let r = radius.max(1.0);
        shape = match kind {
            "sphere" => Shape::Sphere { radius_mm: r },
            "box" => Shape::Box {
                half_extents_mm: DVec3::splat(r),
            },
            "cylinder" => Shape::Cylinder {
                radius_mm: r,
                half_length_mm: 2.0 * r,
            },
            _ => Shape::Ellipsoid {
                half_extents_mm: DVec3::new(1.4 * r, r, 0.8 * r),
            },
        };
        layout_changed = true;
    }
    fn size_drag(v: &mut f64) -> DragValue<'_> {
        DragValue::new(v)
            .speed(0.5)
            .range(1.0..=500.0)
            .suffix(" mm")
    }
    match &mut shape {
        Shape::Sphere { radius_mm } => {
            ui.horizontal(|ui| {
                let label = ui.label("radius");
                layout_changed |= ui.add(size_drag(radius_mm)).labelled_by(label.id).changed();
            });
        }
        Shape::Box { half_extents_mm } | Shape::Ellipsoid { half_extents_mm } => {
            ui.label("half extents (mm)");
            let mut h = *half_extents_mm;
            if vec3_editor_ui(ui, "half-extents", &mut h, 0.5) {
                *half_extents_mm = h.max(DVec3::splat(1.0));
                layout_changed = true;
            }
        }
        Shape::Cylinder {
            radius_mm,
            half_length_mm,
        } => {
            ui.horizontal(|ui| {
                let label = ui.label("radius");
                layout_changed |= ui.add(size_drag(radius_mm)).labelled_by(label.id).changed();
            });
            ui.horizontal(|ui| {
                let label = ui.label("half length (z)");
                layout_changed |= ui
                    .add(size_drag(half_length_mm))
                    .labelled_by(label.id)
                    .changed();
            });
        }
    }

    ui.separator();
    ui.heading("Belt speeds");
    let mut speeds_changed = false;
    for (k, ring) in rings.iter().enumerate() {
        let max = ring.max_speed_mm_s;
        let speed = &mut state.speeds_mm_s[k];
        let label = egui::RichText::new(&state.preset.labels[k]).color(draw::ring_colour(k));
        speeds_changed |= ui
            .add(
                Slider::new(speed, -max..=max)
                    .suffix(" mm/s")
                    .max_decimals(2)
                    .text(label),
            )
            .changed();
    }
    if ui.button("Reset speeds").clicked() {
        state.speeds_mm_s = default_speeds(&state.preset);
        speeds_changed = true;
    }
    if speeds_changed {
        state.resolve();
    }
    live_solution_ui(ui, state);

    ui.separator();
    ui.heading("Rings");
    for (k, ring) in rings.iter_mut().enumerate() {
        let label = state.preset.labels[k].clone();
        egui::CollapsingHeader::new(egui::RichText::new(&label).color(draw::ring_colour(k)))
            .id_salt(("ring", k))
            .default_open(k == 0)
            .show(ui, |ui| {
                ui.label("contact direction");
                layout_changed |= vec3_editor_ui(ui, "direction", &mut ring.direction, 0.01);
                ui.label("finger axis");
                layout_changed |= vec3_editor_ui(ui, "finger", &mut ring.finger_axis, 0.01);
                layout_changed |= ui
                    .add(
                        Slider::new(&mut ring.tilt_deg, -90.0..=90.0)
                            .text("tilt α")
                            .suffix("°"),
                    )
                    .changed();
                layout_changed |= ui
                    .add(
                        Slider::new(&mut ring.normal_force_n, 0.05..=20.0)
                            .text("normal force")
                            .suffix(" N"),
                    )
                    .changed();
                layout_changed |= ui
                    .add(Slider::new(&mut ring.friction, 0.05..=2.0).text("friction μ"))
                    .changed();
                layout_changed |= ui
                    .add(
                        Slider::new(&mut ring.max_speed_mm_s, 0.5..=100.0)
                            .text("max speed")
                            .suffix(" mm/s"),
                    )
                    .changed();
            });
    }
    if layout_changed {
        for ring in &mut rings {
            if ring.direction.length() < 1e-6 {
                return Err(ExplorerError::ZeroDirection);
            }
            if ring.finger_axis.length() < 1e-6 {
                return Err(ExplorerError::ZeroFingerAxis);
            }
        }
        for (speed, ring) in state.speeds_mm_s.iter_mut().zip(&rings) {
            *speed = speed.clamp(-ring.max_speed_mm_s, ring.max_speed_mm_s);
        }
        state.rebuild_layout(shape, rings)?;
        return Ok(true);
    }
    Ok(false)
}

fn live_solution_ui(ui: &mut Ui, state: &ViewState) {
    let s = &state.solution;
    let w = s.omega_rad_s;
    egui::Grid::new("live-solution")
        .num_columns(2)
        .show(ui, |ui| {
            ui.label("ω (rad/s)");
            ui.monospace(format!("[{:+.4}, {:+.4}, {:+.4}]", w.x, w.y, w.z));
            ui.end_row();
            ui.label("|ω|");
            ui.monospace(format!("{:.4} rad/s", w.length()));
            ui.end_row();
            if s.turns() {
                let a = w.normalize();
                ui.label("axis");
                ui.monospace(format!("[{:+.3}, {:+.3}, {:+.3}]", a.x, a.y, a.z));
                ui.end_row();
            }
            if let Some(v) = s.velocity_mm_s {
                ui.label("v (mm/s)");
                ui.monospace(format!("[{:+.3}, {:+.3}, {:+.3}]", v.x, v.y, v.z));
                ui.end_row();
            }
            ui.label("residual torque");
            ui.monospace(format!("{:.1e} (relative)", s.residual_torque_rel));
            ui.end_row();
            ui.label("solver");
            // One row for the solver and whether its answer is unique (MODEL.md §2).
            let uniqueness = if s.ambiguity.unbounded {
                ", a spin is free".to_owned()
            } else if s.ambiguity.is_ambiguous() {
                format!(", not unique ({:.0}°)", s.ambiguity.ambiguity_deg)
            } else {
                String::new()
            };
            ui.monospace(format!(
                "{} iterations{}{uniqueness}",
                s.iterations,
                if s.converged { "" } else { ", NOT converged" }
            ));
            ui.end_row();
        });
    ui.label(format!("model: {}", state.preset.equilibrium.name()));
}

fn metric_rows(result: &SetupResult) -> Vec<(&'static str, String)> {
    let m = &result.metrics;
    let mut rows = vec![
        (
            "coverage within 2°",
            format!("{:.1} %", 100.0 * m.coverage_2deg),
        ),
        (
            "coverage within 5°",
            format!("{:.1} %", 100.0 * m.coverage_5deg),
        ),
        (
            "coverage within 10°",
            format!("{:.1} %", 100.0 * m.coverage_10deg),
        ),
        (
            "largest gap",
            m.max_gap_deg
                .map(|g| format!("{g:.1}°"))
                .unwrap_or_else(|| "—".to_owned()),
        ),
        ("orthogonality", format!("{:.3}", m.orthogonality)),
        (
            "fastest rotation",
            format!("{:.3} rad/s", m.axis_speed_max_rad_s),
        ),
        (
            "mean fastest rotation",
            format!("{:.3} rad/s", m.axis_speed_mean_rad_s),
        ),
        (
            "stalled speed samples",
            format!("{:.2} %", 100.0 * m.stall_fraction),
        ),
        (
            "unconverged solves",
            format!("{:.3} %", 100.0 * m.unconverged_fraction),
        ),
        (
            "not unique (> 1°)",
            format!("{:.1} % of solves", 100.0 * m.ambiguous_fraction),
        ),
    ];
    if let Some(t) = &m.translation {
        rows.extend([
            (
                "pure translation",
                format!("{:.1} % of samples", 100.0 * t.pure_translation_fraction),
            ),
            (
                "fastest pure translation",
                format!("{:.2} mm/s", t.pure_translation_speed_max_mm_s),
            ),
            (
                "fastest translation",
                format!("{:.2} mm/s", t.translation_speed_max_mm_s),
            ),
        ]);
    }
    rows
}

/// Sweep status, setup selector and the selected setup's metrics.
pub fn results_ui(ui: &mut Ui, state: &mut ViewState) {
    ui.heading("Sweep results");
    match &state.sweep_state {
        SweepState::NotRun => {
            ui.label("not run yet");
        }
        SweepState::Running { done, total } => {
            ui.label(format!("running: {done} of {total} solves"));
        }
        SweepState::Completed {
            seconds, backend, ..
        } => {
            ui.label(format!(
                "{} setup(s) in {seconds:.1} s",
                state.results.len()
            ));
            ui.small(backend.as_str());
        }
        SweepState::Cancelling => {
            ui.label("cancelling …");
        }
        SweepState::Cancelled => {
            ui.label(format!("cancelled; {} setup(s) kept", state.results.len()));
        }
        SweepState::Failed(error) => {
            ui.colored_label(Color32::from_rgb(180, 20, 20), format!("failed: {error}"));
        }
    }
    if state.results_stale {
        ui.colored_label(
            Color32::from_rgb(170, 90, 0),
            "the layout changed since this sweep: run it again",
        );
    }
    if state.results.len() > 1 {
        let last = state.results.len() - 1;
        ui.add(Slider::new(&mut state.selected_setup, 0..=last).text("setup"));
    }
    let Some(result) = state.selected() else {
        return;
    };
    ui.separator();
    ui.label(format!(
        "setup {}: tilt {}",
        result.setup.index,
        tilt_list(&result.setup.tilt_deg)
    ));
    egui::Grid::new("metrics")
        .num_columns(2)
        .striped(true)
        .show(ui, |ui| {
            for (name, value) in metric_rows(result) {
                ui.label(name);
                ui.monospace(value);
                ui.end_row();
            }
        });
}

/// A pane's metrics under its sphere, with the difference from the first pane.
pub fn compare_metrics(
    painter: &Painter,
    rect: Rect,
    result: &SetupResult,
    first: Option<&SetupResult>,
) {
    painter.rect_filled(rect, 0.0, Color32::WHITE);
    let mut y = rect.top() + 6.0;
    for (k, (name, value)) in metric_rows(result).into_iter().take(7).enumerate() {
        let delta = match (first, k) {
            (Some(f), 1) if !std::ptr::eq(f, result) => {
                format!(
                    "  ({:+.1} pts)",
                    100.0 * (result.metrics.coverage_5deg - f.metrics.coverage_5deg)
                )
            }
            (Some(f), 3) if !std::ptr::eq(f, result) => {
                match (result.metrics.max_gap_deg, f.metrics.max_gap_deg) {
                    (Some(a), Some(b)) => format!("  ({:+.1}°)", a - b),
                    _ => String::new(),
                }
            }
            _ => String::new(),
        };
        let inner = rect.width() - 20.0;
        draw::fitted_text(
            painter,
            Pos2::new(rect.left() + 10.0, y),
            Align2::LEFT_TOP,
            name,
            LABEL_PT,
            inner * 0.5 - 4.0,
            INK,
        );
        draw::fitted_text(
            painter,
            Pos2::new(rect.right() - 10.0, y),
            Align2::RIGHT_TOP,
            &format!("{value}{delta}"),
            LABEL_PT,
            inner * 0.5 - 4.0,
            INK,
        );
        y += LABEL_PT + 6.0;
    }
}

/// "30°" when every ring has the same tilt, else "10°, 20°, 30°".
pub fn tilt_list(tilts: &[f64]) -> String {
    match tilts.first() {
        Some(first) if tilts.iter().all(|t| (t - first).abs() < 1e-9) => format!("{first:.1}°"),
        _ => tilts
            .iter()
            .map(|t| format!("{t:.1}°"))
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// Belt speeds as "−10.0, 9.6, 3.2" (mm/s, one decimal, true minus signs).
pub fn speed_list(speeds_mm_s: &[f64]) -> String {
    speeds_mm_s
        .iter()
        .map(|s| format!("{s:.1}").replace('-', "−"))
        .collect::<Vec<_>>()
        .join(", ")
}
