//! The 3D scene: the object, each ring on its finger at its contact, the belt velocities,
//! and the resulting ω (and v in twist mode) as arrows. Drag to orbit; drag a contact dot
//! to move that ring over the object's surface.

use egui::{Align2, Color32, Painter, Pos2, Rect, Sense, Stroke, Ui};
use glam::DVec3;

use super::ExplorerError;
use super::camera::Projection;
use super::draw::{
    self, AXIS_COLOURS, INK, LABEL_PT, OMEGA, VELOCITY, arrow, halo_text, ring_colour,
};
use super::solid::Solids;
use super::state::ViewState;
use crate::model::{Layout, Shape};

/// Radius of the drawn finger around its axis (mm, for the picture only).
const FINGER_RADIUS_MM: f64 = 8.0;
/// Half length of the drawn finger segment (mm).
const FINGER_HALF_LENGTH_MM: f64 = 22.0;
/// Pixels within which a press picks a contact dot.
const PICK_RADIUS_PX: f32 = 14.0;

/// Which contact a drag is moving (kept in egui's memory between frames).
#[derive(Clone, Copy)]
struct DraggedContact(Option<usize>);

/// How far from the centre the scene must show (mm): the object and its fingers.
fn scene_extent_mm(state: &ViewState) -> f64 {
    1.15 * state.object_radius_mm() + 2.2 * FINGER_RADIUS_MM
}

/// The projection the scene uses in `rect` for the current camera.
pub fn scene_projection(state: &ViewState, rect: Rect) -> Projection {
    Projection::fit(state.scene_orbit, rect.shrink(24.0), scene_extent_mm(state))
}

/// Draws the scene into `rect` and handles orbit and contact drags. Returns true when a
/// ring was moved (the caller re-sweeps nothing; the live solve is already updated).
pub fn scene_ui(ui: &mut Ui, rect: Rect, state: &mut ViewState) -> Result<bool, ExplorerError> {
    let id = egui::Id::unique("ringsweep-scene");
    let response = ui.interact(rect, id, Sense::click_and_drag());
    let extent = scene_extent_mm(state);
    let mut moved = Ok(false);

    let projection = scene_projection(state, rect);
    let mut dragged = ui
        .ctx()
        .data(|d| d.get_temp::<DraggedContact>(id))
        .unwrap_or(DraggedContact(None));
    // A drag is recognised only after the pointer has moved a little: pick the contact
    // under the press, not under the pointer now.
    let pressed_at = ui
        .input(|i| i.pointer.press_origin())
        .or(response.interact_pointer_pos());
    if response.drag_started()
        && let Some(pointer) = pressed_at
    {
        dragged = DraggedContact(pick_contact(&projection, state, pointer));
    }
    if response.dragged() {
        match (dragged.0, response.interact_pointer_pos()) {
            (Some(ring), Some(pointer)) => {
                if let Some(hit) = surface_under(
                    &projection,
                    &state.preset.layout.shape,
                    state.orientation(),
                    pointer,
                    extent,
                ) {
                    let mut rings = state.preset.layout.rings.clone();
                    rings[ring].direction = hit.normalize();
                    moved = state
                        .rebuild_layout(state.preset.layout.shape.clone(), rings)
                        .map(|()| true);
                }
            }
            _ => state.scene_orbit.drag(response.drag_delta()),
        }
    }
    if response.drag_stopped() {
        dragged = DraggedContact(None);
    }
    ui.ctx().data_mut(|d| d.insert_temp(id, dragged));

    let projection = scene_projection(state, rect);
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, Color32::from_rgb(246, 246, 244));
    draw_scene(&painter, &projection, state, dragged.0);
    let turned = if state.is_turned() {
        format!(
            " (object turned {:.0}° about {}; the maps are of this orientation)",
            state.orientation_deg,
            crate::model::fmt_vec(state.orientation_axis)
        )
    } else {
        String::new()
    };
    draw::view_title(
        &painter,
        rect,
        &format!("{} — rings and resulting motion{turned}", state.preset.name),
        draw::TITLE_PT,
    );
    draw::fitted_text(
        &painter,
        rect.left_bottom() + egui::vec2(10.0, -8.0),
        Align2::LEFT_BOTTOM,
        "drag: orbit · drag a contact dot: move its ring",
        LABEL_PT,
        rect.width() - 90.0,
        Color32::from_gray(90),
    );
    axis_triad(
        &painter,
        &projection,
        rect.right_bottom() + egui::vec2(-60.0, -60.0),
    );
    if let Some(plan) = state.plan.as_ref().filter(|p| p.total_time_s > 0.0) {
        // Play the plan picked on the detour maps, in a loop with a pause at the end.
        let now = ui.input(|i| i.time);
        let t = (now - plan.started_s)
            .rem_euclid(plan.total_time_s + PLAN_PAUSE_S)
            .min(plan.total_time_s);
        object_frame(
            &painter,
            &projection,
            plan.orientation_at(t),
            1.4 * state.object_radius_mm(),
        );
        draw::fitted_text(
            &painter,
            rect.left_top() + egui::vec2(10.0, draw::TITLE_PT + 14.0),
            Align2::LEFT_TOP,
            &format!(
                "playing the plan for {:.0}°: {t:.1} of {:.1} s (x' y' z': the object's own axes)",
                plan.angle_deg, plan.total_time_s
            ),
            LABEL_PT,
            rect.width() - 20.0,
            INK,
        );
        ui.ctx().request_repaint();
    }
    moved
}

/// Pause between two plays of a plan (s).
const PLAN_PAUSE_S: f64 = 1.0;

/// The object's own axes, turned by `orientation`, from its centre out to `length_mm`
/// (past its surface).
fn object_frame(
    painter: &Painter,
    projection: &Projection,
    orientation: glam::DQuat,
    length_mm: f64,
) {
    for (k, name) in ["x'", "y'", "z'"].into_iter().enumerate() {
        let axis = orientation * [DVec3::X, DVec3::Y, DVec3::Z][k];
        let from = projection.screen(DVec3::ZERO);
        let tip = projection.screen(axis * length_mm);
        arrow(painter, from, tip, 3.0, AXIS_COLOURS[k]);
        halo_text(
            painter,
            tip,
            Align2::CENTER_CENTER,
            name,
            LABEL_PT,
            AXIS_COLOURS[k],
        );
    }
}

/// Colour of the object's surface before shading.
const OBJECT_COLOUR: Color32 = Color32::from_rgb(205, 200, 190);
/// Colour of the fingers before shading.
const FINGER_COLOUR: Color32 = Color32::from_rgb(228, 196, 168);
/// Radius of a ring's tube as drawn (mm).
const RING_TUBE_MM: f64 = 1.6;
/// How strongly a contact hidden behind the object is still drawn (its dot and belt
/// arrow, so that every ring's speed stays readable).
const HIDDEN_ALPHA: f32 = 0.3;

/// The picture without interaction (also what `render --view scene` draws): the solids
/// (object, fingers, rings) with hidden surfaces removed, then each contact's belt
/// velocity and dot, the motion arrows and the labels.
fn draw_scene(
    painter: &Painter,
    projection: &Projection,
    state: &ViewState,
    dragged: Option<usize>,
) {
    // The object turned as the orientation says, with its contacts re-found.
    let live = state.live_layout();
    let layout = &live;
    let mut solids = Solids::default();
    solids.add_shape_turned(&layout.shape, OBJECT_COLOUR, state.orientation());
    for ring in 0..layout.rings.len() {
        add_finger_and_ring(&mut solids, layout, ring);
    }
    solids.paint(painter, projection);
    // Every arrow first, so that no label covers one.
    let mut labels = draw::Labels::default();
    let mut pending: Vec<(Pos2, String, Color32)> =
        motion_arrows(painter, projection, state, &mut labels);
    for ring in 0..layout.rings.len() {
        pending.push(contact_marks(
            painter,
            projection,
            state,
            layout,
            ring,
            dragged == Some(ring),
            &mut labels,
        ));
    }
    for (at, text, colour) in pending {
        labels.near(painter, at, 4.0, &text, LABEL_PT, colour);
    }
}

fn with_alpha(colour: Color32, alpha: f32) -> Color32 {
    Color32::from_rgba_unmultiplied(
        colour.r(),
        colour.g(),
        colour.b(),
        (f32::from(colour.a()) * alpha).round() as u8,
    )
}

/// Where ring `ring`'s finger sits: the ends of its axis segment (mm).
fn finger_ends(layout: &Layout, ring: usize) -> [DVec3; 2] {
    let geometry = &layout.geometry[ring];
    let finger_axis = layout.rings[ring].finger_axis.normalize();
    let centre = geometry.contact_mm + geometry.normal * (FINGER_RADIUS_MM + 2.0);
    [
        centre - finger_axis * FINGER_HALF_LENGTH_MM,
        centre + finger_axis * FINGER_HALF_LENGTH_MM,
    ]
}

/// A ring's finger (a capsule along the finger axis) and the ring around it, touching the
/// object at the contact.
fn add_finger_and_ring(solids: &mut Solids, layout: &Layout, ring: usize) {
    let geometry = &layout.geometry[ring];
    let finger_axis = layout.rings[ring].finger_axis.normalize();
    let ends = finger_ends(layout, ring);
    solids.add_capsule(ends[0], ends[1], FINGER_RADIUS_MM, FINGER_COLOUR);
    let centre = geometry.contact_mm + geometry.normal * (FINGER_RADIUS_MM + 2.0);
    solids.add_torus(
        centre,
        finger_axis,
        FINGER_RADIUS_MM + 2.0,
        RING_TUBE_MM,
        ring_colour(ring),
    );
}

/// A contact's belt velocity and dot, faint where the object hides the contact. Returns
/// where the ring's label goes, the label and its colour.
fn contact_marks(
    painter: &Painter,
    projection: &Projection,
    state: &ViewState,
    layout: &Layout,
    ring: usize,
    dragged: bool,
    labels: &mut draw::Labels,
) -> (Pos2, String, Color32) {
    let geometry = &layout.geometry[ring];
    let max_speed_mm_s = layout
        .max_speeds_mm_s()
        .into_iter()
        .fold(0.0, f64::max)
        .max(1e-9);
    let alpha = if projection.faces_viewer(geometry.normal) {
        1.0
    } else {
        HIDDEN_ALPHA
    };
    let colour = with_alpha(ring_colour(ring), alpha);
    // Belt velocity at the contact, scaled so that the largest belt speed is 3.6 finger
    // radii long.
    let speed = state.speeds_mm_s.get(ring).copied().unwrap_or(0.0);
    let length_mm = speed / max_speed_mm_s * 2.4 * FINGER_RADIUS_MM * 1.5;
    let p = geometry.contact_mm;
    let tip = p + geometry.belt_dir * length_mm;
    arrow(
        painter,
        projection.screen(p),
        projection.screen(tip),
        3.0,
        colour,
    );
    labels.block_segment(projection.screen(p), projection.screen(tip), 3.0);
    let dot = projection.screen(p);
    labels.block_segment(dot, dot, 12.0);
    painter.circle(
        dot,
        if dragged { 8.0 } else { 6.0 },
        colour,
        Stroke::new(1.5, with_alpha(Color32::WHITE, alpha)),
    );
    (
        projection.screen(finger_ends(layout, ring)[1]),
        format!("{}  {:+.1} mm/s", state.preset.labels[ring], speed),
        INK,
    )
}

/// ω from the origin (red; its length is fixed, the label gives the magnitude) and, in
/// twist mode, v (cyan). Blocks the arrows in `labels` and returns their labels (anchor,
/// text, colour), to be placed once every arrow is drawn.
fn motion_arrows(
    painter: &Painter,
    projection: &Projection,
    state: &ViewState,
    labels: &mut draw::Labels,
) -> Vec<(Pos2, String, Color32)> {
    let radius = state.object_radius_mm();
    let origin = projection.screen(DVec3::ZERO);
    let solution = &state.solution;
    let mut pending = Vec::new();
    if solution.turns() {
        let tip = projection.screen(solution.omega_rad_s.normalize() * radius * 1.55);
        arrow(painter, origin, tip, 4.0, OMEGA);
        labels.block_segment(origin, tip, 4.0);
        pending.push((
            tip,
            format!("ω = {:.3} rad/s", solution.omega_rad_s.length()),
            OMEGA,
        ));
    } else {
        painter.circle_filled(origin, 5.0, OMEGA);
        labels.block_segment(origin, origin, 10.0);
        pending.push((origin, "ω ≈ 0 (no rotation)".to_owned(), OMEGA));
    }
    if let Some(v) = solution.velocity_mm_s
        && v.length() > 1e-9
    {
        let tip = projection.screen(v.normalize() * radius * 1.3);
        arrow(painter, origin, tip, 4.0, VELOCITY);
        labels.block_segment(origin, tip, 4.0);
        pending.push((
            tip,
            format!("v = {:.2} mm/s", v.length()),
            Color32::from_rgb(10, 110, 120),
        ));
    }
    pending
}

/// Small x, y, z axes at `at`.
pub fn axis_triad(painter: &Painter, projection: &Projection, at: Pos2) {
    for (k, (axis, name)) in [(DVec3::X, "x"), (DVec3::Y, "y"), (DVec3::Z, "z")]
        .into_iter()
        .enumerate()
    {
        let tip = at
            + (projection.screen(axis) - projection.centre).normalized()
                * 40.0
                * ((1.0 - axis.dot(projection.toward_viewer()).powi(2)).sqrt() as f32).max(0.15);
        arrow(painter, at, tip, 2.0, AXIS_COLOURS[k]);
        halo_text(
            painter,
            tip,
            Align2::CENTER_CENTER,
            name,
            LABEL_PT,
            AXIS_COLOURS[k],
        );
    }
}

/// The front-facing contact nearest to `pointer`, within the pick radius.
fn pick_contact(projection: &Projection, state: &ViewState, pointer: Pos2) -> Option<usize> {
    state
        .live_layout()
        .geometry
        .iter()
        .enumerate()
        .filter(|(_, g)| projection.faces_viewer(g.normal))
        .map(|(i, g)| (i, projection.screen(g.contact_mm).distance(pointer)))
        .filter(|&(_, d)| d <= PICK_RADIUS_PX)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// The first point of the object's surface under `pointer` (mm), if the pointer is over it.
/// A point is inside when it is nearer the centre than the surface along its own direction
/// (the objects are star-shaped about the origin).
pub fn surface_under(
    projection: &Projection,
    shape: &Shape,
    orientation: glam::DQuat,
    pointer: Pos2,
    extent: f64,
) -> Option<DVec3> {
    let (start, dir) = projection.ray(pointer, extent);
    let inside = |p: DVec3| {
        p.length() < 1e-9
            || shape
                .ray_cast_turned(p, orientation)
                .is_some_and(|hit| p.length() < hit.point_mm.length())
    };
    let steps = 256;
    let step = 2.0 * extent / f64::from(steps);
    let mut outside_t = 0.0;
    for k in 1..=steps {
        let t = f64::from(k) * step;
        if inside(start + t * dir) {
            let mut lo = outside_t;
            let mut hi = t;
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                if inside(start + mid * dir) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Some(start + hi * dir);
        }
        outside_t = t;
    }
    None
}
