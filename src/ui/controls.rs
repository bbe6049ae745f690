//! The side panels: object and ring controls with belt-speed sliders (every change
//! re-solves at once), and the results panel with the selected setup's metrics.

use egui::{Align2, Color32, DragValue, Painter, Pos2, Rect, Slider, Ui, Vec2};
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

fn vec3_editor_ui(ui: &mut Ui, id: &str, v: &mut DVec3, speed: f64, tip: &str) -> bool {
    let mut changed = false;
    ui.push_id(id, |ui| {
        ui.horizontal(|ui| {
            for (name, c) in [("x", &mut v.x), ("y", &mut v.y), ("z", &mut v.z)] {
                let label = ui.label(name);
                changed |= ui
                    .add(DragValue::new(c).speed(speed).max_decimals(3))
                    .labelled_by(label.id)
                    .on_hover_text(tip)
                    .changed();
            }
        });
    });
    changed
}

/// The size a shape change keeps (mm): a sphere's radius, a cylinder's radius, the mean
/// half extent of a box or an ellipsoid.
fn typical_size_mm(shape: &Shape) -> f64 {
    match shape {
        Shape::Mesh(mesh) => mesh.bounding_radius_mm,
        &Shape::Sphere { radius_mm } | &Shape::Cylinder { radius_mm, .. } => radius_mm,
        &Shape::Box { half_extents_mm } | &Shape::Ellipsoid { half_extents_mm } => {
            half_extents_mm.element_sum() / 3.0
        }
    }
}

/// Object, rings and speeds. Returns Ok(true) when the layout changed.
pub fn controls_ui(
    ui: &mut Ui,
    _fields: &mut ControlsState,
    state: &mut ViewState,
) -> Result<bool, ExplorerError> {
    let mut shape = state.preset.layout.shape.clone();
    let mut rings = state.preset.layout.rings.clone();
    let mut layout_changed = false;

    ui.heading("Object");
    // A new shape keeps the old one's typical size, to the half millimetre.
    let radius = (typical_size_mm(&shape) * 2.0).round() / 2.0;
    let mut kind = shape.kind_name();
    egui::ComboBox::from_label("shape")
        .selected_text(kind)
        .show_ui(ui, |ui| {
            for name in ["sphere", "box", "cylinder", "ellipsoid"] {
                ui.selectable_value(&mut kind, name, name);
            }
        })
        .response
        .on_hover_text(
            "The object, centred at the origin of the hand frame (its rotation centre); \
             each ring touches it where the ray along its contact direction leaves the surface",
        );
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
                layout_changed |= ui
                    .add(size_drag(radius_mm))
                    .labelled_by(label.id)
                    .on_hover_text("Radius of the object (mm)")
                    .changed();
            });
        }
        Shape::Box { half_extents_mm } | Shape::Ellipsoid { half_extents_mm } => {
            ui.label("half extents (mm)");
            let mut h = *half_extents_mm;
            if vec3_editor_ui(
                ui,
                "half-extents",
                &mut h,
                0.5,
                "Half the object's size along the hand frame's x, y and z (mm)",
            ) {
                *half_extents_mm = h.max(DVec3::splat(1.0));
                layout_changed = true;
            }
        }
        Shape::Mesh(mesh) => {
            ui.label(format!(
                "{} triangles, {} edges, scale {}",
                mesh.triangles.len(),
                mesh.sharp_edges_mm.len(),
                mesh.scale
            ))
            .on_hover_text(format!(
                "A closed triangle mesh read from {} (its coordinates times the scale, in mm); \
                 edit the file to change it",
                mesh.source
            ));
        }
        Shape::Cylinder {
            radius_mm,
            half_length_mm,
        } => {
            ui.horizontal(|ui| {
                let label = ui.label("radius");
                layout_changed |= ui
                    .add(size_drag(radius_mm))
                    .labelled_by(label.id)
                    .on_hover_text("Radius of the object (mm)")
                    .changed();
            });
            ui.horizontal(|ui| {
                let label = ui.label("half length (z)");
                layout_changed |= ui
                    .add(size_drag(half_length_mm))
                    .labelled_by(label.id)
                    .on_hover_text("Half the cylinder's length along z, its axis (mm)")
                    .changed();
            });
        }
    }

    if state.preset.layout.contacts_move() {
        ui.label("orientation (axis, angle)");
        let mut axis = state.orientation_axis;
        let mut turned = vec3_editor_ui(
            ui,
            "orientation",
            &mut axis,
            0.01,
            "The axis (hand frame) the object is turned about from its preset pose",
        );
        let mut angle = state.orientation_deg;
        turned |= ui
            .add(
                Slider::new(&mut angle, -180.0..=180.0)
                    .text("turned")
                    .suffix("°"),
            )
            .on_hover_text(
                "Turn the object from its preset pose: the contacts are re-found on the \
                 turned object and ω is re-solved there (MODEL.md §5); the coverage, energy \
                 and detour maps are swept again at this orientation (detours with the \
                 contacts held there; `ringsweep plan` and `reach` let them move)",
            )
            .changed();
        if turned && axis.length() > 1e-9 {
            state.orientation_axis = axis;
            state.orientation_deg = angle;
            state.turned_error = None;
            state.plan = None;
            state.resolve();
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
            .on_hover_text(
                "This ring's belt surface speed (mm/s, signed: positive runs the belt along \
                 +belt direction); ω is re-solved at once",
            )
            .changed();
    }
    if ui
        .button("Reset speeds")
        .on_hover_text("Back to the starting speeds: 60 %, −30 %, 15 % … of each ring's largest")
        .clicked()
    {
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
                layout_changed |= vec3_editor_ui(
                    ui,
                    "direction",
                    &mut ring.direction,
                    0.01,
                    "Direction from the object's centre toward this ring's contact (any \
                     length): the contact is where that ray leaves the surface",
                );
                ui.label("finger axis");
                layout_changed |= vec3_editor_ui(
                    ui,
                    "finger",
                    &mut ring.finger_axis,
                    0.01,
                    "The finger's long axis (any length, not along the contact normal): at \
                     tilt 0 the belt runs around the finger, perpendicular to it",
                );
                layout_changed |= ui
                    .add(
                        Slider::new(&mut ring.tilt_deg, -90.0..=90.0)
                            .text("tilt α")
                            .suffix("°"),
                    )
                    .on_hover_text(
                        "Ring tilt α (MODEL.md §1): the belt runs along cos α · (around the \
                         finger) + sin α · (along the finger); 0°: straight around the finger",
                    )
                    .changed();
                layout_changed |= ui
                    .add(
                        Slider::new(&mut ring.normal_force_n, 0.05..=20.0)
                            .text("normal force")
                            .suffix(" N"),
                    )
                    .on_hover_text(
                        "How hard this ring presses on the object (N): its friction force is \
                         μ · N, which weights it in the equilibrium",
                    )
                    .changed();
                layout_changed |= ui
                    .add(Slider::new(&mut ring.friction, 0.05..=2.0).text("friction μ"))
                    .on_hover_text("Coulomb friction coefficient between belt and object")
                    .changed();
                layout_changed |= ui
                    .add(
                        Slider::new(&mut ring.max_speed_mm_s, 0.5..=100.0)
                            .text("max speed")
                            .suffix(" mm/s"),
                    )
                    .on_hover_text(
                        "The belt's largest surface speed (mm/s): the sweep samples speeds \
                         within ± this",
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
            ui.label("ω (rad/s)").on_hover_text(
                "The object's angular velocity at these belt speeds (hand frame), solved live",
            );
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
            ui.label("residual torque").on_hover_text(
                "|net friction torque| at the answer over Σ μN|p| (the largest torque the \
                 contacts could exert): 0 at an exact torque balance, at most 1",
            );
            ui.monospace(format!("{:.1e} (relative)", s.residual_torque_rel));
            ui.end_row();
            ui.label("solver").on_hover_text(
                "Iterations of the equilibrium solve; \"not unique\": equally good axes span \
                 that angle (MODEL.md §2) and ω is the middle of the set",
            );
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

/// One metric of a setup as the explorer shows it: the side panel, the compare panes
/// and their differences all read these rows, so they show the same numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricRow {
    /// What it is, short.
    pub name: &'static str,
    /// The value in the unit shown (percent for fractions); `None`: not defined.
    pub value: Option<f64>,
    /// The unit after the value ("%", "°", "rad/s", …; empty for a pure number).
    pub unit: &'static str,
    /// Decimals shown.
    pub decimals: usize,
    /// What it means (MODEL.md §4), for the tooltip.
    pub explanation: &'static str,
}

impl MetricRow {
    /// The value with its unit, or "—".
    pub fn text(&self) -> String {
        match self.value {
            Some(v) => format!("{v:.*}{}{}", self.decimals, unit_gap(self.unit), self.unit),
            None => "—".to_owned(),
        }
    }

    /// The difference `self − base` with its unit ("pts" for percentages), or "" when
    /// either is undefined.
    pub fn difference(&self, base: &MetricRow) -> String {
        match (self.value, base.value) {
            (Some(a), Some(b)) => {
                let unit = if self.unit == "%" { "pts" } else { self.unit };
                format!("{:+.*}{}{unit}", self.decimals, a - b, unit_gap(unit))
            }
            _ => String::new(),
        }
    }
}

/// No space before a degree sign, one before any other unit.
fn unit_gap(unit: &str) -> &'static str {
    if unit.is_empty() || unit == "°" {
        ""
    } else {
        " "
    }
}

/// The metrics of one setup, in the order the views list them.
pub fn metric_rows(result: &SetupResult) -> Vec<MetricRow> {
    let m = &result.metrics;
    let row = |name, value: Option<f64>, unit, decimals, explanation| MetricRow {
        name,
        value,
        unit,
        decimals,
        explanation,
    };
    let mut rows = vec![
        row(
            "coverage within 2°",
            Some(100.0 * m.coverage_2deg),
            "%",
            1,
            "Share of the sphere of rotation axes (area, on a fixed target grid) within 2° of an axis this setup reaches at some belt speeds.",
        ),
        row(
            "coverage within 5°",
            Some(100.0 * m.coverage_5deg),
            "%",
            1,
            "Share of all rotation axes within 5° of a reached axis: the headline coverage.",
        ),
        row(
            "coverage within 10°",
            Some(100.0 * m.coverage_10deg),
            "%",
            1,
            "Share of all rotation axes within 10° of a reached axis.",
        ),
        row(
            "largest gap",
            m.max_gap_deg,
            "°",
            1,
            "The farthest any axis is from the reached axes: the angular radius of the largest unreachable cap. — when nothing is reached.",
        ),
        row(
            "orthogonality",
            Some(m.orthogonality),
            "",
            3,
            "The largest sin(angle) between two reached axes: 1 when two orthogonal axes are reached, the completeness condition the paper cites (any orientation is then reachable by composing turns).",
        ),
        row(
            "fastest rotation",
            Some(m.axis_speed_max_rad_s),
            "rad/s",
            3,
            "The largest |ω| over all belt speeds within the rings' limits.",
        ),
        row(
            "mean fastest rotation",
            Some(m.axis_speed_mean_rad_s),
            "rad/s",
            3,
            "Over the reached axes (map pixels): the mean of the fastest |ω| about each.",
        ),
        row(
            "stalled speed samples",
            Some(100.0 * m.stall_fraction),
            "%",
            2,
            "Belt speed samples whose |ω| is below the stall floor (stall_rel × speed / object radius): the object does not turn.",
        ),
        row(
            "unconverged solves",
            Some(100.0 * m.unconverged_fraction),
            "%",
            3,
            "Equilibrium solves that did not meet their stopping criterion (residual torque) within the iteration cap.",
        ),
        row(
            "not unique (> 1°)",
            Some(100.0 * m.ambiguous_fraction),
            "%",
            1,
            "Solves whose equally good equilibria span more than 1° (MODEL.md §2): ω is the middle of that set; a hand that presses one finger harder turns about another axis of it.",
        ),
    ];
    if let Some(t) = &m.translation {
        rows.extend([
            row(
                "pure translation",
                Some(100.0 * t.pure_translation_fraction),
                "%",
                1,
                "Twist mode: speed samples that slide the object without turning it.",
            ),
            row(
                "fastest pure translation",
                Some(t.pure_translation_speed_max_mm_s),
                "mm/s",
                2,
                "Twist mode: the largest |v| among the pure translations.",
            ),
            row(
                "fastest translation",
                Some(t.translation_speed_max_mm_s),
                "mm/s",
                2,
                "Twist mode: the largest |v| over all speed samples.",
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
        let mut index = state.selected_setup.min(last);
        let slider = ui
            .add(Slider::new(&mut index, 0..=last).text("setup"))
            .on_hover_text(
                "Which setup of the sweep the maps, metrics, rings panel and scene show \
                 (setups: the tilt values × the ring direction variants of [sweep])",
            );
        if slider.changed() {
            state.select_setup(index);
        }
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
            for row in metric_rows(result) {
                ui.label(row.name).on_hover_text(row.explanation);
                ui.monospace(row.text()).on_hover_text(row.explanation);
                ui.end_row();
            }
        });
}

/// Height of a text line in the compare table (points).
const TABLE_LINE: f32 = LABEL_PT + 6.0;

/// The compare table's layout in `width`: the name column's width, and whether each
/// difference needs its own line below its value.
fn compare_table_layout(
    painter: &Painter,
    width: f32,
    results: &[Option<&SetupResult>],
) -> (f32, bool) {
    let text_width = |t: &str| {
        painter
            .layout_no_wrap(t.to_owned(), draw::font(LABEL_PT), INK)
            .size()
            .x
    };
    let rows: Vec<Vec<MetricRow>> = results.iter().flatten().map(|r| metric_rows(r)).collect();
    let name_width = rows
        .iter()
        .flatten()
        .map(|r| text_width(r.name))
        .fold(0.0, f32::max)
        + 16.0;
    let columns = results.len().max(1) as f32;
    let cell = (width - name_width) / columns;
    let base = rows.first();
    let widest_one_line = rows
        .iter()
        .flat_map(|rows| {
            rows.iter().enumerate().map(|(k, row)| {
                let delta = base
                    .and_then(|b| b.get(k))
                    .map(|b| row.difference(b))
                    .unwrap_or_default();
                text_width(&format!("{} ({delta})", row.text()))
            })
        })
        .fold(0.0, f32::max);
    (name_width, widest_one_line + 12.0 > cell)
}

/// The height the compare table needs in `width` at full line height (points); it
/// draws into less by tightening its lines (never below the smallest legible text).
pub fn compare_table_height(
    painter: &Painter,
    width: f32,
    results: &[Option<&SetupResult>],
) -> f32 {
    let rows = results
        .iter()
        .flatten()
        .map(|r| metric_rows(r).len())
        .max()
        .unwrap_or(0);
    let (_, two_lines) = compare_table_layout(painter, width, results);
    let per_row = if two_lines && results.len() > 1 {
        2.0
    } else {
        1.0
    };
    (rows as f32 * per_row + 1.0) * TABLE_LINE + 12.0
}

/// The compare table: a row per metric (the same rows, names and numbers as the side
/// panel), a column per preset, and in every column after the first each value's
/// difference from the first column.
pub fn compare_table(
    painter: &Painter,
    rect: Rect,
    names: &[&str],
    results: &[Option<&SetupResult>],
) {
    painter.rect_filled(rect, 0.0, Color32::WHITE);
    let (name_width, two_lines) = compare_table_layout(painter, rect.width(), results);
    let natural = compare_table_height(painter, rect.width(), results);
    // Tighter lines where the table has less room than it asks for.
    let line = (TABLE_LINE * (rect.height() - 12.0) / (natural - 12.0).max(1.0))
        .clamp(draw::MIN_TEXT_PT + 3.0, TABLE_LINE);
    let cell = (rect.width() - name_width) / results.len().max(1) as f32;
    let base = results.first().copied().flatten().map(metric_rows);
    let rows_of: Vec<Option<Vec<MetricRow>>> = results.iter().map(|r| r.map(metric_rows)).collect();
    let row_names: Vec<&'static str> = rows_of
        .iter()
        .flatten()
        .max_by_key(|r| r.len())
        .map(|r| r.iter().map(|row| row.name).collect())
        .unwrap_or_default();
    let column_x = |c: usize| rect.left() + name_width + c as f32 * cell;
    let mut y = rect.top() + 6.0;
    for (c, name) in names.iter().enumerate() {
        draw::fitted_text(
            painter,
            Pos2::new(column_x(c + 1) - 6.0, y),
            Align2::RIGHT_TOP,
            name,
            LABEL_PT,
            cell - 12.0,
            INK,
        );
    }
    y += line;
    let grey = Color32::from_gray(90);
    for (k, row_name) in row_names.iter().enumerate() {
        if k % 2 == 1 {
            let lines = if two_lines && results.len() > 1 {
                2.0
            } else {
                1.0
            };
            painter.rect_filled(
                Rect::from_min_size(
                    Pos2::new(rect.left(), y - 3.0),
                    Vec2::new(rect.width(), lines * line),
                ),
                0.0,
                Color32::from_gray(244),
            );
        }
        draw::fitted_text(
            painter,
            Pos2::new(rect.left() + 8.0, y),
            Align2::LEFT_TOP,
            row_name,
            LABEL_PT,
            name_width - 12.0,
            INK,
        );
        for (c, rows) in rows_of.iter().enumerate() {
            let Some(row) = rows
                .as_ref()
                .and_then(|r| r.iter().find(|r| r.name == *row_name))
            else {
                continue;
            };
            let delta = base
                .as_ref()
                .filter(|_| c > 0)
                .and_then(|b| b.iter().find(|b| b.name == *row_name))
                .map(|b| row.difference(b))
                .filter(|d| !d.is_empty());
            let right = Pos2::new(column_x(c + 1) - 6.0, y);
            // The value, and its difference after it or on the line below.
            let lines = match delta {
                Some(delta) if two_lines => vec![(row.text(), INK), (format!("({delta})"), grey)],
                Some(delta) => vec![(format!("{} ({delta})", row.text()), INK)],
                None => vec![(row.text(), INK)],
            };
            for (k, (text, colour)) in lines.into_iter().enumerate() {
                draw::fitted_text(
                    painter,
                    right + Vec2::new(0.0, k as f32 * line),
                    Align2::RIGHT_TOP,
                    &text,
                    LABEL_PT,
                    cell - 12.0,
                    colour,
                );
            }
        }
        y += if two_lines && results.len() > 1 {
            2.0
        } else {
            1.0
        } * line;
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
