//! Drawing helpers shared by the views: colours, arrows, colour bars and axis ticks.

use egui::epaint::{Mesh, Vertex, WHITE_UV};
use egui::{Align2, Color32, FontId, Painter, Pos2, Rect, Shape, Stroke, Vec2};

use crate::chart::{self, ColourMap};
pub use crate::chart::{nice_ticks, tick_label};

/// Ink for text and frames.
pub const INK: Color32 = Color32::from_rgb(25, 25, 25);
/// Colour of axes with no value (not reached).
pub const NO_VALUE: Color32 =
    Color32::from_rgb(chart::NO_VALUE[0], chart::NO_VALUE[1], chart::NO_VALUE[2]);
/// Ring colours, in ring order (cycled).
pub const RING_COLOURS: [Color32; 6] = [
    Color32::from_rgb(31, 119, 180),
    Color32::from_rgb(255, 127, 14),
    Color32::from_rgb(44, 160, 44),
    Color32::from_rgb(148, 103, 189),
    Color32::from_rgb(140, 86, 75),
    Color32::from_rgb(227, 119, 194),
];
/// The angular velocity arrow.
pub const OMEGA: Color32 = Color32::from_rgb(214, 39, 40);
/// The translation velocity arrow.
pub const VELOCITY: Color32 = Color32::from_rgb(23, 190, 207);
/// Axis colours x, y, z.
pub const AXIS_COLOURS: [Color32; 3] = [
    Color32::from_rgb(200, 40, 40),
    Color32::from_rgb(30, 150, 30),
    Color32::from_rgb(40, 70, 210),
];

/// Text size of labels inside views (points); at 1 pixel per point and 1600 px wide this
/// is 14 px, above the 10 px a printed figure needs.
pub const LABEL_PT: f32 = 14.0;
/// Text size of view titles (points).
pub const TITLE_PT: f32 = 17.0;

/// The colour of ring `index`.
pub fn ring_colour(index: usize) -> Color32 {
    RING_COLOURS[index % RING_COLOURS.len()]
}

/// Viridis at t ∈ [0, 1], the colour map of every figure.
pub fn viridis(t: f64) -> Color32 {
    rgb(chart::viridis(t))
}

/// An egui colour from a [`chart::Rgb`].
pub fn rgb([r, g, b]: chart::Rgb) -> Color32 {
    Color32::from_rgb(r, g, b)
}

/// `colour` darkened by `shade` ∈ [0, 1].
pub fn shaded(colour: Color32, shade: f32) -> Color32 {
    let s = |c: u8| (f32::from(c) * shade).round().clamp(0.0, 255.0) as u8;
    Color32::from_rgba_unmultiplied(s(colour.r()), s(colour.g()), s(colour.b()), colour.a())
}

/// A font of `size` points.
pub fn font(size: f32) -> FontId {
    FontId::proportional(size)
}

/// Pushes the triangle (a, b, c) with one colour onto `mesh`.
pub fn triangle(mesh: &mut Mesh, [a, b, c]: [Pos2; 3], colour: Color32) {
    let base = mesh.vertices.len() as u32;
    for pos in [a, b, c] {
        mesh.vertices.push(Vertex {
            pos,
            uv: WHITE_UV,
            color: colour,
        });
    }
    mesh.indices.extend([base, base + 1, base + 2]);
}

/// An arrow from `from` to `to` with a filled head.
pub fn arrow(painter: &Painter, from: Pos2, to: Pos2, width: f32, colour: Color32) {
    let along = to - from;
    let length = along.length();
    if length < 1.0 {
        painter.circle_filled(from, width * 1.5, colour);
        return;
    }
    let dir = along / length;
    let head = (4.0 * width + 6.0).min(0.5 * length);
    let base = to - dir * head;
    painter.line_segment([from, base], Stroke::new(width, colour));
    let side = Vec2::new(-dir.y, dir.x) * head * 0.45;
    painter.add(Shape::convex_polygon(
        vec![to, base + side, base - side],
        colour,
        Stroke::NONE,
    ));
}

/// Labels placed so that none overlaps another or a marked arrow: each new label tries
/// several spots around its anchor point, nearest first, and takes the first free one.
#[derive(Default)]
pub struct Labels {
    placed: Vec<Rect>,
}

impl Labels {
    /// Keeps the line from `from` to `to` (an arrow's shaft and head, `width` wide) free
    /// of later labels.
    pub fn block_segment(&mut self, from: Pos2, to: Pos2, width: f32) {
        let half = 0.5 * width + 2.0;
        let length = (to - from).length();
        let steps = (length / half).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let p = from + (to - from) * (k as f32 / steps as f32);
            self.placed
                .push(Rect::from_center_size(p, Vec2::splat(2.0 * half)));
        }
    }

    /// Draws `text` at a fixed spot (like [`halo_text`]) and keeps its box free.
    pub fn fixed(
        &mut self,
        painter: &Painter,
        pos: Pos2,
        anchor: Align2,
        text: &str,
        size: f32,
        colour: Color32,
    ) {
        self.placed
            .push(halo_text(painter, pos, anchor, text, size, colour));
    }

    /// Draws `text` next to `at` (`gap` points away) in the first of eight directions
    /// where it overlaps no earlier label and stays inside the painter's clip rectangle;
    /// the first direction if none is free.
    pub fn near(
        &mut self,
        painter: &Painter,
        at: Pos2,
        gap: f32,
        text: &str,
        size: f32,
        colour: Color32,
    ) {
        let size_pt = painter
            .layout_no_wrap(text.to_owned(), font(size), colour)
            .size();
        // Eight directions at the gap, then farther out.
        let candidates: Vec<(Align2, Vec2)> = [gap, 3.0 * gap + 8.0, 6.0 * gap + 18.0]
            .into_iter()
            .flat_map(|d| {
                [
                    (Align2::LEFT_BOTTOM, Vec2::new(d, -d)),
                    (Align2::RIGHT_BOTTOM, Vec2::new(-d, -d)),
                    (Align2::LEFT_TOP, Vec2::new(d, d)),
                    (Align2::RIGHT_TOP, Vec2::new(-d, d)),
                    (Align2::CENTER_BOTTOM, Vec2::new(0.0, -1.5 * d)),
                    (Align2::CENTER_TOP, Vec2::new(0.0, 1.5 * d)),
                    (Align2::LEFT_CENTER, Vec2::new(1.5 * d, 0.0)),
                    (Align2::RIGHT_CENTER, Vec2::new(-1.5 * d, 0.0)),
                ]
            })
            .collect();
        let inside = painter.clip_rect().shrink(2.0);
        let free = |rect: &Rect| {
            inside.contains_rect(*rect) && !self.placed.iter().any(|p| p.intersects(*rect))
        };
        let (anchor, offset) = candidates
            .iter()
            .copied()
            .find(|(anchor, offset)| free(&anchor.anchor_size(at + *offset, size_pt)))
            .unwrap_or(candidates[0]);
        self.placed
            .push(halo_text(painter, at + offset, anchor, text, size, colour));
    }
}

/// A hover readout: `text` (lines) in a framed box beside `pointer`, kept inside the
/// painter's clip rectangle.
pub fn readout_box(painter: &Painter, pointer: Pos2, text: &str) {
    let galley = painter.layout(text.to_owned(), font(LABEL_PT), INK, f32::INFINITY);
    let size = galley.size() + Vec2::splat(12.0);
    let clip = painter.clip_rect();
    let mut min = pointer + Vec2::new(14.0, 14.0);
    if min.x + size.x > clip.right() {
        min.x = pointer.x - 14.0 - size.x;
    }
    if min.y + size.y > clip.bottom() {
        min.y = pointer.y - 14.0 - size.y;
    }
    let rect = Rect::from_min_size(min, size);
    painter.rect_filled(
        rect,
        3.0,
        Color32::from_rgba_unmultiplied(255, 255, 250, 235),
    );
    painter.rect_stroke(rect, 3.0, Stroke::new(1.0, INK), egui::StrokeKind::Inside);
    painter.galley(rect.min + Vec2::splat(6.0), galley, INK);
}

/// Text with a white halo so that it stays legible over coloured maps; returns its box.
pub fn halo_text(
    painter: &Painter,
    pos: Pos2,
    anchor: Align2,
    text: &str,
    size: f32,
    colour: Color32,
) -> Rect {
    let halo = Color32::from_rgba_unmultiplied(255, 255, 255, 200);
    for offset in [
        Vec2::new(1.0, 0.0),
        Vec2::new(-1.0, 0.0),
        Vec2::new(0.0, 1.0),
        Vec2::new(0.0, -1.0),
    ] {
        painter.text(pos + offset, anchor, text, font(size), halo);
    }
    painter.text(pos, anchor, text, font(size), colour)
}

/// Smallest text size (points) that [`fitted_text`] shrinks to: 11 px at 1 pixel per
/// point, above the 10 px a printed figure needs.
pub const MIN_TEXT_PT: f32 = 11.0;

/// Text that fits `max_width`: shrunk down to [`MIN_TEXT_PT`], then shortened with "…",
/// so that neighbouring labels never overlap.
pub fn fitted_text(
    painter: &Painter,
    pos: Pos2,
    anchor: Align2,
    text: &str,
    size: f32,
    max_width: f32,
    colour: Color32,
) {
    let mut size = size;
    let mut text = text.to_owned();
    loop {
        let galley = painter.layout_no_wrap(text.clone(), font(size), colour);
        let too_wide = galley.size().x > max_width;
        if !too_wide || (size <= MIN_TEXT_PT && text.chars().count() <= 2) {
            let rect = anchor.anchor_size(pos, galley.size());
            painter.galley(rect.min, galley, colour);
            return;
        }
        if size > MIN_TEXT_PT {
            size = (size - 1.0).max(MIN_TEXT_PT);
        } else {
            let mut chars: Vec<char> = text.trim_end_matches('…').chars().collect();
            chars.pop();
            text = chars.into_iter().collect::<String>() + "…";
        }
    }
}

/// A horizontal colour bar of `map` for [lo, hi] in `rect` (the gradient takes the top
/// third; ticks and `label`, which should carry the unit, sit below it).
pub fn colour_bar(painter: &Painter, rect: Rect, lo: f64, hi: f64, label: &str, map: ColourMap) {
    let bar = Rect::from_min_size(rect.min, Vec2::new(rect.width(), 16.0));
    let mut mesh = Mesh::default();
    let steps = 64;
    for i in 0..steps {
        let x0 = bar.left() + bar.width() * i as f32 / steps as f32;
        let x1 = bar.left() + bar.width() * (i + 1) as f32 / steps as f32;
        let colour = rgb(map.at((f64::from(i) + 0.5) / f64::from(steps)));
        mesh.add_colored_rect(
            Rect::from_min_max(Pos2::new(x0, bar.top()), Pos2::new(x1 + 0.5, bar.bottom())),
            colour,
        );
    }
    painter.add(Shape::mesh(mesh));
    painter.rect_stroke(bar, 0.0, Stroke::new(1.0, INK), egui::StrokeKind::Outside);
    let ticks = map.ticks(lo, hi);
    let step = if ticks.len() > 1 {
        ticks[1] - ticks[0]
    } else {
        hi - lo
    };
    for value in ticks {
        let x = bar.left() + (map.position(value, lo, hi) as f32) * bar.width();
        // A logarithmic bar's ticks each need their own decimals (0.2, 1, 10).
        let step = if map == ColourMap::Logarithmic {
            value
        } else {
            step
        };
        painter.line_segment(
            [Pos2::new(x, bar.bottom()), Pos2::new(x, bar.bottom() + 5.0)],
            Stroke::new(1.0, INK),
        );
        painter.text(
            Pos2::new(x, bar.bottom() + 6.0),
            Align2::CENTER_TOP,
            tick_label(value, step),
            font(LABEL_PT),
            INK,
        );
    }
    fitted_text(
        painter,
        Pos2::new(bar.center().x, bar.bottom() + 8.0 + LABEL_PT + 4.0),
        Align2::CENTER_TOP,
        label,
        LABEL_PT,
        bar.width() * 1.6,
        INK,
    );
}

/// A view's white background and its title in the top left corner (shortened to fit).
pub fn view_frame(painter: &Painter, rect: Rect, title: &str) {
    painter.rect_filled(rect, 0.0, Color32::WHITE);
    view_title(painter, rect, title, TITLE_PT);
}

/// A title of `size` points in the top left corner of `rect`, shortened to fit.
pub fn view_title(painter: &Painter, rect: Rect, title: &str, size: f32) {
    fitted_text(
        painter,
        rect.left_top() + Vec2::new(10.0, 8.0),
        Align2::LEFT_TOP,
        title,
        size,
        rect.width() - 20.0,
        INK,
    );
}

/// A [`colour_bar`] centred at the bottom of `rect`, `width_share` of its width wide (at
/// most 420 points).
pub fn colour_bar_at_bottom(
    painter: &Painter,
    rect: Rect,
    width_share: f32,
    lo: f64,
    hi: f64,
    label: &str,
    map: ColourMap,
) {
    let width = (rect.width() * width_share).min(420.0);
    let bar = Rect::from_min_size(
        Pos2::new(
            rect.center().x - width / 2.0,
            rect.bottom() - COLOUR_BAR_SPACE,
        ),
        Vec2::new(width, COLOUR_BAR_HEIGHT),
    );
    colour_bar(painter, bar, lo, hi, label, map);
}

/// Height a view keeps free at its bottom for [`colour_bar_at_bottom`] (points).
pub const COLOUR_BAR_SPACE: f32 = COLOUR_BAR_HEIGHT + 8.0;

/// Height a [`colour_bar`] needs (points).
pub const COLOUR_BAR_HEIGHT: f32 = 16.0 + 8.0 + 2.0 * LABEL_PT + 12.0;
