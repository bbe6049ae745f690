//! The explorer's views: each draws a `ViewState` into a rectangle.

use super::*;

/// 0.0123 → "1.2 %".
pub(super) fn percent(fraction: f64) -> String {
    format!("{:.1} %", 100.0 * fraction)
}

/// 1234567 → "1.23M".
pub(super) fn compact(n: u64) -> String {
    let n = n as f64;
    if n >= 1e9 {
        format!("{:.2}G", n / 1e9)
    } else if n >= 1e6 {
        format!("{:.2}M", n / 1e6)
    } else if n >= 1e3 {
        format!("{:.1}k", n / 1e3)
    } else {
        format!("{n}")
    }
}

/// The colour range and label of the coverage views.
pub(super) const COVERAGE_LABEL: &str = "largest |ω| reached about the axis (rad/s)";
pub(super) const TRANSLATION_LABEL: &str = "largest |v| reached along the direction (mm/s)";
pub(super) const ENERGY_LABEL: &str = "least energy per radian about the axis, P/|ω| (mJ/rad)";

/// Draws `view` into `rect`. Returns Ok(true) when the user moved a ring.
pub fn view_ui(
    ui: &mut Ui,
    rect: Rect,
    state: &mut ViewState,
    view: View,
) -> Result<bool, ExplorerError> {
    match view {
        View::Scene => return scene::scene_ui(ui, rect, state),
        View::Coverage => coverage_sphere_ui(ui, rect, state),
        View::Map => coverage_map_ui(ui, rect, state),
        View::Plots => plots_ui(ui, rect, state, plots::MetricSet::All),
        View::Translation => translation_map_ui(ui, rect, state),
        View::Compare => compare_ui(ui, rect, state),
        View::Detours => detour_ui(ui, rect, state),
        View::Energy => energy_map_ui(ui, rect, state),
        View::Dashboard => return dashboard_ui(ui, rect, state),
    }
    Ok(false)
}

/// Scene on the left; coverage sphere and either the tilt plots or the map on the right.
pub(super) fn dashboard_ui(
    ui: &mut Ui,
    rect: Rect,
    state: &mut ViewState,
) -> Result<bool, ExplorerError> {
    let half = rect.width() / 2.0;
    let mid_y = rect.top() + rect.height() / 2.0;
    let left = Rect::from_min_max(rect.min, egui::pos2(rect.left() + half, rect.bottom()));
    let top_right = Rect::from_min_max(
        egui::pos2(rect.left() + half, rect.top()),
        egui::pos2(rect.right(), mid_y),
    );
    let bottom_right = Rect::from_min_max(egui::pos2(rect.left() + half, mid_y), rect.max);
    let moved = scene::scene_ui(ui, left, state);
    coverage_sphere_ui(ui, top_right.shrink(1.0), state);
    if plots::has_tilt_axis(&state.results) {
        plots_ui(ui, bottom_right.shrink(1.0), state, plots::MetricSet::Main);
    } else {
        coverage_map_ui(ui, bottom_right.shrink(1.0), state);
    }
    let painter = ui.painter();
    let line = egui::Stroke::new(1.0, Color32::from_gray(200));
    painter.line_segment([top_right.left_top(), bottom_right.left_bottom()], line);
    painter.line_segment([top_right.left_bottom(), top_right.right_bottom()], line);
    moved
}

pub(super) fn placeholder_ui(ui: &mut Ui, rect: Rect, title: &str, text: &str) {
    let painter = ui.painter_at(rect);
    draw::view_frame(&painter, rect, title);
    painter.text(
        rect.center(),
        Align2::CENTER_CENTER,
        text,
        draw::font(draw::LABEL_PT),
        Color32::from_gray(90),
    );
}

pub(super) fn waiting_text(state: &ViewState) -> String {
    if state.is_turned() {
        return match &state.turned_error {
            Some(error) => format!("no maps at this orientation: {error}"),
            None => format!(
                "sweeping the object turned {:.0}° about {} (contacts re-found there) …",
                state.orientation_deg,
                crate::model::fmt_vec(state.orientation_axis)
            ),
        };
    }
    match &state.sweep_state {
        SweepState::Running { done, total } => format!(
            "sweeping … {:.0} % ({} of {} solves)",
            100.0 * *done as f64 / (*total).max(1) as f64,
            compact(*done),
            compact(*total)
        ),
        SweepState::Failed(error) => format!("the sweep failed: {error}"),
        _ => "no sweep results yet: press “Run sweep”".to_owned(),
    }
}

pub(super) fn setup_title(state: &ViewState, what: &str) -> String {
    let title = setup_title_plain(state, what);
    if state.results_stale {
        format!("{title} — from before the layout was edited: run the sweep again")
    } else {
        title
    }
}

pub(super) fn setup_title_plain(state: &ViewState, what: &str) -> String {
    if state.is_turned() {
        return format!(
            "{what} — {}, turned {:.0}° about {}",
            state.preset.name,
            state.orientation_deg,
            crate::model::fmt_vec(state.orientation_axis)
        );
    }
    match state.selected() {
        Some(result) if state.results.len() > 1 => format!(
            "{what} — {}, setup {} (tilt {})",
            state.preset.name,
            result.setup.index,
            controls::tilt_list(&result.setup.tilt_deg)
        ),
        _ => format!("{what} — {}", state.preset.name),
    }
}

pub(super) fn omega_marker(state: &ViewState) -> Option<(glam::DVec3, &'static str)> {
    state
        .solution
        .turns()
        .then_some((state.solution.omega_rad_s, "ω now"))
}

pub(super) fn coverage_sphere_ui(ui: &mut Ui, rect: Rect, state: &mut ViewState) {
    let title = setup_title(state, "Axis coverage");
    let Some(result) = state.selected().filter(|r| !r.map_speed_rad_s.is_empty()) else {
        placeholder_ui(ui, rect, &title, &waiting_text(state));
        return;
    };
    let unambiguous = result.unambiguous_speed_rad_s.clone();
    let result = result.map_speed_rad_s.clone();
    let data = SphereData {
        values: &result,
        nside: state.nside(),
        lo: 0.0,
        hi: map_max(&result).max(1e-9),
        label: COVERAGE_LABEL,
        colour_map: ColourMap::Magnitude,
        marker: omega_marker(state),
        unambiguous: Some(&unambiguous),
    };
    let mut orbit = state.sphere_orbit;
    sphere_ui(ui, rect, &mut orbit, &title, &data);
    state.sphere_orbit = orbit;
}

pub(super) fn coverage_map_ui(ui: &mut Ui, rect: Rect, state: &mut ViewState) {
    let title = setup_title(state, "Axis coverage, equal-area map");
    let Some(result) = state
        .selected()
        .filter(|r| !r.map_speed_rad_s.is_empty())
        .cloned()
    else {
        placeholder_ui(ui, rect, &title, &waiting_text(state));
        return;
    };
    let subtitle = match &state.command {
        Some((axis, c)) => format!(
            "Command for {}: belts {} mm/s turn at {:.3} rad/s, {:.3}° off{}",
            crate::preset::fmt_vec(*axis),
            controls::speed_list(&c.speeds_mm_s),
            c.omega_rad_s.length(),
            c.angle_error_deg,
            if c.reaches() {
                ""
            } else {
                " (not reachable: the nearest command found)"
            }
        ),
        None => "Click an axis: its fastest belt speeds go to the sliders".to_owned(),
    };
    let data = SphereData {
        values: &result.map_speed_rad_s,
        nside: state.nside(),
        lo: 0.0,
        hi: map_max(&result.map_speed_rad_s).max(1e-9),
        label: COVERAGE_LABEL,
        colour_map: ColourMap::Magnitude,
        marker: omega_marker(state),
        unambiguous: Some(&result.unambiguous_speed_rad_s),
    };
    let map_rect = map_ui(ui, rect, &title, Some(&subtitle), &data);
    state.map_rect = Some(map_rect);
    let response = ui.interact(
        map_rect,
        egui::Id::unique("coverage-map-click"),
        egui::Sense::click(),
    );
    if response.clicked()
        && let Some(pos) = response.interact_pointer_pos()
        && let Some(axis) = coverage::map_direction(map_rect, pos)
        && let Err(error) = state.command_axis(axis)
    {
        state.command = None;
        state.detour_error_note = Some(crate::error_chain(&error));
    }
}

/// The colour range of an energy map on its logarithmic scale: its least positive value
/// to its largest (`None`: nothing reached).
pub fn energy_range(energy_mj_per_rad: &[f32]) -> Option<(f64, f64)> {
    let reached = energy_mj_per_rad
        .iter()
        .filter(|e| e.is_finite() && **e > 0.0)
        .map(|&e| f64::from(e));
    let (lo, hi) = reached.fold((f64::INFINITY, 0.0f64), |(lo, hi), e| {
        (lo.min(e), hi.max(e))
    });
    (hi > 0.0).then(|| (lo, hi.max(lo * 1.01)))
}

pub(super) fn energy_map_ui(ui: &mut Ui, rect: Rect, state: &ViewState) {
    let title = setup_title(state, "Least frictional energy per radian, equal-area map");
    let Some(result) = state.selected().filter(|r| !r.energy_per_rad_mj.is_empty()) else {
        placeholder_ui(ui, rect, &title, &waiting_text(state));
        return;
    };
    let Some((lo, hi)) = energy_range(&result.energy_per_rad_mj) else {
        placeholder_ui(
            ui,
            rect,
            &title,
            "no axis is reached: every speed sample stalls",
        );
        return;
    };
    let m = &result.metrics;
    let summary = match (m.energy_per_rad_mean_mj, m.energy_per_rad_median_mj) {
        (Some(mean), Some(median)) => Some(format!(
            "Over {} reached axis pixels: median {median:.1} mJ/rad, mean {mean:.1} mJ/rad, from {lo:.1} to {hi:.0} mJ/rad (logarithmic colours)",
            m.reached_pixels,
        )),
        _ => None,
    };
    let data = SphereData {
        values: &result.energy_per_rad_mj,
        nside: state.nside(),
        lo,
        hi,
        label: ENERGY_LABEL,
        colour_map: ColourMap::Logarithmic,
        marker: omega_marker(state),
        unambiguous: None,
    };
    let _ = map_ui(ui, rect, &title, summary.as_deref(), &data);
}

pub(super) fn translation_map_ui(ui: &mut Ui, rect: Rect, state: &ViewState) {
    let title = setup_title(state, "Translation directions, equal-area map");
    let values = state
        .selected()
        .and_then(|r| r.translation_speed_mm_s.clone());
    match values {
        Some(values) if !values.is_empty() => {
            let marker = state
                .solution
                .velocity_mm_s
                .filter(|v| v.length() > 1e-9)
                .map(|v| (v, "v now"));
            let data = SphereData {
                values: &values,
                nside: state.nside(),
                lo: 0.0,
                hi: map_max(&values).max(1e-9),
                label: TRANSLATION_LABEL,
                colour_map: ColourMap::Magnitude,
                marker,
                unambiguous: None,
            };
            let summary = state.selected().and_then(|r| r.metrics.translation).map(|t| {
                format!(
                    "{} of the speed directions translate without turning (up to {:.2} mm/s); fastest translation {:.2} mm/s; {} direction pixel(s) reached",
                    percent(t.pure_translation_fraction),
                    t.pure_translation_speed_max_mm_s,
                    t.translation_speed_max_mm_s,
                    t.translation_pixels
                )
            });
            let _ = map_ui(ui, rect, &title, summary.as_deref(), &data);
        }
        _ if !matches!(state.preset.motion, crate::model::Motion::Twist(_)) => placeholder_ui(
            ui,
            rect,
            &title,
            "this preset is in rotation mode: set [model] motion = \"twist\" to see translations",
        ),
        _ => placeholder_ui(ui, rect, &title, &waiting_text(state)),
    }
}

pub(super) const DETOUR_LABEL: &str =
    "detour ratio ρ = best plan's cost / direct turn (1 = direct)";

/// ρ for 90° and 180° turns about every axis, side by side, unreachable axes grey.
pub(super) fn detour_ui(ui: &mut Ui, rect: Rect, state: &mut ViewState) {
    let title = setup_title(
        state,
        if state.preset.layout.contacts_move() {
            "Detours (contacts held where they are at this pose)"
        } else {
            "Detours"
        },
    );
    if !state.preset.detour.enabled {
        placeholder_ui(
            ui,
            rect,
            &title,
            "detours are off for this preset ([detour] enabled = false)",
        );
        return;
    }
    let Some(outcome) = state.selected_detours() else {
        let text = match (&state.detour_error, state.selected()) {
            (Some(error), _) => format!("detours failed: {error}"),
            (None, None) => waiting_text(state),
            (None, Some(_)) if state.results_stale => {
                "the layout changed since the sweep: run it again for detours".to_owned()
            }
            (None, Some(_)) => "computing detours (value iteration over rotations) …".to_owned(),
        };
        placeholder_ui(ui, rect, &title, &text);
        return;
    };
    let hi = map_max(&outcome.map_90)
        .max(map_max(&outcome.map_180))
        .max(1.01);
    let stats = &outcome.stats;
    let number = |x: Option<f64>| {
        x.map(|v| format!("{v:.2}"))
            .unwrap_or_else(|| "—".to_owned())
    };
    let summary = format!(
        "{title}: mean ρ {}, median {}, 95th percentile {}; direct {:.0} %, unreachable {:.0} % of random targets",
        number(stats.detour_mean),
        number(stats.detour_median),
        number(stats.detour_p95),
        100.0 * stats.direct_fraction,
        100.0 * stats.unreachable_fraction
    );
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, Color32::WHITE);
    draw::view_title(&painter, rect, &summary, draw::LABEL_PT);
    let top = rect.top() + draw::LABEL_PT + 14.0;
    let half = rect.width() / 2.0;
    // The maps above, the picked plan below them.
    let plan_top = rect.top() + rect.height() * DETOUR_MAPS_SHARE;
    let marker = state.plan.as_ref().map(|p| (p.axis, "target"));
    let maps = [
        (outcome.map_90.clone(), "90° turns", 90.0),
        (outcome.map_180.clone(), "180° turns", 180.0),
    ];
    let mut clicked = None;
    for (k, (values, what, angle_deg)) in maps.iter().enumerate() {
        let pane = Rect::from_min_max(
            egui::pos2(rect.left() + k as f32 * half, top),
            egui::pos2(rect.left() + (k + 1) as f32 * half, plan_top),
        );
        let data = SphereData {
            values,
            nside: state.preset.detour.map_nside,
            lo: 1.0,
            hi,
            label: DETOUR_LABEL,
            colour_map: ColourMap::Magnitude,
            marker: marker.filter(|_| {
                state
                    .plan
                    .as_ref()
                    .is_some_and(|p| p.angle_deg == *angle_deg)
            }),
            unambiguous: None,
        };
        let map_rect = map_ui(
            ui,
            pane,
            &format!("ρ for {what} about each axis"),
            None,
            &data,
        );
        let response = ui.interact(
            map_rect,
            egui::Id::unique(("detour-map", k)),
            egui::Sense::click(),
        );
        if response.clicked()
            && let Some(pos) = response.interact_pointer_pos()
            && let Some(axis) = coverage::map_direction(map_rect, pos)
        {
            clicked = Some((axis, *angle_deg));
        }
    }
    if let Some((axis, angle_deg)) = clicked {
        let now = ui.input(|i| i.time);
        match state.plan_turn(axis, angle_deg, now) {
            Ok(plan) => state.plan = Some(plan),
            Err(error) => state.detour_error_note = Some(crate::error_chain(&error)),
        }
    }
    let panel = Rect::from_min_max(egui::pos2(rect.left(), plan_top), rect.max);
    plan_panel(&ui.painter_at(panel), panel, state);
}

/// Share of the detour view's height the two maps take; the plan panel has the rest.
pub(super) const DETOUR_MAPS_SHARE: f32 = 0.66;
/// Plan segments listed in the detour view (the rest are summed up in one line).
pub(super) const PLAN_ROWS: usize = 6;

/// The picked plan as text: its target, time, landing error and segments.
pub(super) fn plan_panel(painter: &egui::Painter, rect: Rect, state: &ViewState) {
    painter.line_segment(
        [rect.left_top(), rect.right_top()],
        egui::Stroke::new(1.0, Color32::from_gray(200)),
    );
    let mut lines = Vec::new();
    match &state.plan {
        None => {
            lines.push(match &state.detour_error_note {
                Some(error) => format!("no plan: {error}"),
                None => "Click a map to plan that turn: the belt commands appear here and the Scene view plays them".to_owned(),
            });
        }
        Some(plan) => {
            lines.push(format!(
                "Plan: {:.0}° about [{:+.2}, {:+.2}, {:+.2}] — {} segment(s), {:.2} s, lands {:.2}° from the target (the Scene view plays it)",
                plan.angle_deg,
                plan.axis.x,
                plan.axis.y,
                plan.axis.z,
                plan.segments.len(),
                plan.total_time_s,
                plan.final_error_deg
            ));
            for (k, segment) in plan.segments.iter().enumerate().take(PLAN_ROWS) {
                let speeds: Vec<String> = segment
                    .speeds_mm_s
                    .iter()
                    .map(|v| format!("{v:+.1}"))
                    .collect();
                lines.push(format!(
                    "{}. belts [{}] mm/s for {:.2} s: {:.1}° about [{:+.2}, {:+.2}, {:+.2}]",
                    k + 1,
                    speeds.join(", "),
                    segment.duration_s,
                    segment.angle_deg,
                    segment.axis[0],
                    segment.axis[1],
                    segment.axis[2]
                ));
            }
            if plan.segments.len() > PLAN_ROWS {
                lines.push(format!(
                    "… and {} more segment(s)",
                    plan.segments.len() - PLAN_ROWS
                ));
            }
        }
    }
    let line_height = draw::LABEL_PT + 6.0;
    for (k, line) in lines.iter().enumerate() {
        let y = rect.top() + 8.0 + k as f32 * line_height;
        if y + line_height > rect.bottom() {
            break;
        }
        draw::fitted_text(
            painter,
            egui::pos2(rect.left() + 10.0, y),
            egui::Align2::LEFT_TOP,
            line,
            draw::LABEL_PT,
            rect.width() - 20.0,
            draw::INK,
        );
    }
}

/// The tilt plots, with a readout over the dot under the pointer; a click on a dot
/// selects its setup.
pub(super) fn plots_ui(ui: &mut Ui, rect: Rect, state: &mut ViewState, set: plots::MetricSet) {
    if plots::has_tilt_axis(&state.results) {
        let twist = matches!(state.preset.motion, crate::model::Motion::Twist(_));
        let selected = state
            .selected_setup
            .min(state.results.len().saturating_sub(1));
        let dots = plots::tilt_plots(
            &ui.painter_at(rect),
            rect,
            &state.results,
            set,
            twist,
            Some(selected),
        );
        let response = ui.interact(
            rect,
            egui::Id::unique(("ringsweep-tilt-plots", set == plots::MetricSet::All)),
            egui::Sense::click(),
        );
        let nearest = |pointer: egui::Pos2| {
            dots.iter()
                .map(|d| (d, d.at.distance(pointer)))
                .filter(|(_, distance)| *distance <= plots::DOT_PICK_PX)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(d, _)| d)
        };
        if let Some(pointer) = response.hover_pos()
            && let Some(dot) = nearest(pointer)
        {
            draw::readout_box(&ui.painter_at(rect), pointer, &dot.readout);
        }
        let clicked = response
            .clicked()
            .then(|| response.interact_pointer_pos().and_then(nearest))
            .flatten()
            .map(|dot| dot.setup);
        state.plot_dots = dots;
        if let Some(setup) = clicked {
            state.select_setup(setup);
        }
    } else if state.results.is_empty() {
        placeholder_ui(ui, rect, "Metrics against ring tilt", &waiting_text(state));
    } else {
        placeholder_ui(
            ui,
            rect,
            "Metrics against ring tilt",
            "this sweep does not vary the tilt (see [sweep] tilt_deg in the preset)",
        );
    }
}

pub(super) fn compare_ui(ui: &mut Ui, rect: Rect, state: &mut ViewState) {
    if state.compare.is_empty() {
        placeholder_ui(
            ui,
            rect,
            "Presets side by side",
            "add presets above (or start with `ringsweep gui A B …`)",
        );
        return;
    }
    let hi = state
        .compare
        .iter()
        .filter_map(|p| p.result.as_ref().map(|r| map_max(&r.map_speed_rad_s)))
        .fold(1e-9, f64::max);
    let count = state.compare.len();
    let width = rect.width() / count as f32;
    let results: Vec<Option<&SetupResult>> =
        state.compare.iter().map(|p| p.result.as_deref()).collect();
    // The table below the spheres; at least 38 % of the height stays for the spheres.
    let table_height = controls::compare_table_height(&ui.painter_at(rect), rect.width(), &results)
        .min(0.62 * rect.height());
    let table_rect = Rect::from_min_max(
        egui::pos2(rect.left(), rect.bottom() - table_height),
        rect.max,
    );
    let mut orbit = state.sphere_orbit;
    for (k, pane) in state.compare.iter().enumerate() {
        let column = Rect::from_min_max(
            egui::pos2(rect.left() + k as f32 * width, rect.top()),
            egui::pos2(rect.left() + (k + 1) as f32 * width, table_rect.top()),
        )
        .shrink(2.0);
        match &pane.result {
            Some(result) => {
                let data = SphereData {
                    values: &result.map_speed_rad_s,
                    nside: pane.preset.coverage.nside,
                    lo: 0.0,
                    hi,
                    label: COVERAGE_LABEL,
                    colour_map: ColourMap::Magnitude,
                    marker: None,
                    unambiguous: Some(&result.unambiguous_speed_rad_s),
                };
                sphere_ui(ui, column, &mut orbit, &pane.preset.name, &data);
            }
            None => {
                let text = match &pane.state {
                    SweepState::Failed(error) => format!("failed: {error}"),
                    _ => "sweeping its own setup …".to_owned(),
                };
                placeholder_ui(ui, column, &pane.preset.name, &text);
            }
        }
    }
    let names: Vec<&str> = state
        .compare
        .iter()
        .map(|p| p.preset.name.as_str())
        .collect();
    controls::compare_table(&ui.painter_at(table_rect), table_rect, &names, &results);
    state.sphere_orbit = orbit;
}
