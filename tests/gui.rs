//! The explorer's views through egui_kittest: snapshot images of the main views (rendered
//! by the app's own headless renderer: egui-wgpu, lavapipe in CI, or the CPU renderer
//! where no adapter opens), text sizes and label
//! overlaps read from egui's output, and interaction (a slider changes the live ω, a
//! contact drag moves a ring).
//!
//! Snapshots live in tests/snapshots (see kittest.toml for the threshold); regenerate them
//! with `UPDATE_SNAPSHOTS=1 cargo test --release --test gui`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;

use egui::{Rect, TexturesDelta, Vec2};
use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, TestRenderer};
use ringsweep::preset::Preset;
use ringsweep::ui::headless::HeadlessRenderer;
use ringsweep::ui::jobs::SharedBackend;
use ringsweep::ui::state::SweepState;
use ringsweep::ui::{Explorer, View, view_ui};

/// kittest's renderer interface over the app's own headless egui-wgpu renderer.
struct AppRenderer(HeadlessRenderer);

impl TestRenderer for AppRenderer {
    fn handle_delta(&mut self, delta: &mut TexturesDelta) {
        self.0.set_textures(delta);
        self.0.free_textures(delta);
        delta.clear();
    }

    fn render(
        &mut self,
        ctx: &egui::Context,
        output: &egui::FullOutput,
    ) -> Result<image::RgbaImage, String> {
        let size = ctx.content_rect().size() * ctx.pixels_per_point();
        self.0
            .paint(ctx, output, [size.x.round() as u32, size.y.round() as u32])
            .map_err(|e| ringsweep::error_chain(&e))
    }
}

/// The app's headless renderer: egui-wgpu where an adapter opens (lavapipe in CI), the
/// CPU renderer otherwise (its pictures agree within kittest's threshold, see
/// tests/renderers.rs).
fn renderer() -> AppRenderer {
    AppRenderer(HeadlessRenderer::new().expect("RINGSWEEP_RENDERER names cpu or wgpu"))
}

/// The sweeps of these tests run on the CPU twin, so that a snapshot shows the same maps
/// on every machine (the GPU's f32 roundings move a pixel or two of a sparse map).
fn backend() -> SharedBackend {
    SharedBackend::from_backend(std::sync::Arc::new(common::cpu_backend()))
}

/// An explorer on `preset` with its sweep (and comparison panes) finished, and the sweep's
/// wall time fixed so that snapshots do not depend on the machine's speed.
fn explorer(preset: &str, view: View, compare: &[&str]) -> Explorer {
    let mut explorer = common::swept_explorer(preset, view, compare);
    if matches!(explorer.state.sweep_state, SweepState::Completed { .. }) {
        explorer.state.sweep_state = SweepState::Completed {
            seconds: 0.0,
            backend_name: "cpu",
            backend: "snapshot test".to_owned(),
        };
    }
    explorer
}

fn harness(explorer: Explorer, size: Vec2) -> Harness<'static, Explorer> {
    Harness::builder()
        .with_size(size)
        .with_pixels_per_point(1.0)
        .renderer(renderer())
        .build_ui_state(|ui, explorer: &mut Explorer| explorer.ui(ui), explorer)
}

/// The whole window (controls included) for the dashboard snapshot.
const SNAPSHOT_SIZE: Vec2 = Vec2::new(1100.0, 700.0);
/// One view alone for the other snapshots (the side panels hidden).
const VIEW_SNAPSHOT_SIZE: Vec2 = Vec2::new(720.0, 450.0);

fn snapshot(name: &str, preset: &str, view: View, compare: &[&str]) {
    let mut explorer = explorer(preset, view, compare);
    explorer.show_controls = false;
    let mut harness = harness(explorer, VIEW_SNAPSHOT_SIZE);
    harness.run();
    harness.snapshot(name);
}

#[test]
fn snapshot_dashboard_window() {
    let mut harness = harness(
        explorer("three-rings-tilt-sweep", View::Dashboard, &[]),
        SNAPSHOT_SIZE,
    );
    harness.run();
    harness.snapshot("dashboard");
}

#[test]
fn snapshot_scene() {
    snapshot("scene", "three-rings-sphere", View::Scene, &[]);
}

#[test]
fn snapshot_coverage_sphere() {
    snapshot("coverage", "three-rings-sphere", View::Coverage, &[]);
}

#[test]
fn snapshot_map() {
    snapshot("map", "three-rings-sphere", View::Map, &[]);
}

#[test]
fn snapshot_tilt_plots() {
    snapshot("plots", "three-rings-tilt-sweep", View::Plots, &[]);
}

#[test]
fn snapshot_detours() {
    snapshot("detours", "three-rings-sphere", View::Detours, &[]);
}

#[test]
fn snapshot_energy() {
    snapshot("energy", "three-rings-sphere", View::Energy, &[]);
}

#[test]
fn snapshot_translation() {
    snapshot("translation", "tube-translate", View::Translation, &[]);
}

#[test]
fn snapshot_compare() {
    snapshot(
        "compare",
        "two-rings-sphere",
        View::Compare,
        &["two-rings-sphere", "three-rings-sphere"],
    );
}

/// Every text shape of a frame that shows: (text, font size in pixels, the part of its
/// screen box inside its clip rectangle). Text scrolled out of a panel is left out.
fn texts(output: &egui::FullOutput) -> Vec<(String, f32, Rect)> {
    fn walk(shape: &egui::Shape, ppp: f32, clip: Rect, out: &mut Vec<(String, f32, Rect)>) {
        match shape {
            egui::Shape::Text(text) => {
                let size = text
                    .galley
                    .job
                    .sections
                    .iter()
                    .map(|s| s.format.font_id.size)
                    .fold(f32::INFINITY, f32::min);
                let shown = text.visual_bounding_rect().intersect(clip);
                if !text.galley.job.text.trim().is_empty() && shown.is_positive() {
                    out.push((text.galley.job.text.clone(), size * ppp, shown));
                }
            }
            egui::Shape::Vec(shapes) => shapes.iter().for_each(|s| walk(s, ppp, clip, out)),
            _ => {}
        }
    }
    let mut out = Vec::new();
    for clipped in &output.shapes {
        walk(
            &clipped.shape,
            output.pixels_per_point,
            clipped.clip_rect,
            &mut out,
        );
    }
    out
}

fn frame_output(
    size_px: [u32; 2],
    ppp: f32,
    mut draw: impl FnMut(&mut egui::Ui),
) -> egui::FullOutput {
    let ctx = egui::Context::default();
    ringsweep::ui::apply_style(&ctx);
    let mut output = None;
    for frame in 0..3 {
        output = Some(ctx.run_ui(
            ringsweep::ui::headless::raw_input(size_px, ppp, frame),
            &mut draw,
        ));
    }
    output.unwrap()
}

#[test]
fn text_is_at_least_ten_pixels_high_at_1600_px_wide_in_every_view() {
    let mut explorer = explorer("three-rings-tilt-sweep", View::Dashboard, &[]);
    for view in [
        View::Dashboard,
        View::Scene,
        View::Coverage,
        View::Map,
        View::Plots,
    ] {
        explorer.view = view;
        let output = frame_output([1600, 1000], 1.0, |ui| explorer.ui(ui));
        let texts = texts(&output);
        assert!(texts.len() > 20, "{view:?}: only {} texts", texts.len());
        let (text, px, _) = texts.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        assert!(*px >= 10.0, "{view:?}: `{text}` is {px} px high");
    }
}

#[test]
fn labels_inside_the_views_do_not_overlap() {
    let mut explorers = [
        ("three-rings-tilt-sweep", View::Dashboard),
        ("three-rings-sphere", View::Coverage),
        ("three-rings-sphere", View::Map),
        ("three-rings-sphere", View::Scene),
        ("tube-translate", View::Translation),
        ("three-rings-tilt-sweep", View::Plots),
        ("two-rings-sphere", View::Detours),
    ]
    .map(|(preset, view)| (explorer(preset, view, &[]), view))
    .into_iter()
    .chain([(
        explorer(
            "two-rings-sphere",
            View::Compare,
            &["two-rings-sphere", "three-rings-sphere", "cube-precision"],
        ),
        View::Compare,
    )])
    .collect::<Vec<_>>();
    for (explorer, view) in &mut explorers {
        // Each view alone (a figure) and inside the whole window (with the side panels).
        for (size, window) in [
            ([1600u32, 1000u32], false),
            ([1100, 700], false),
            ([900, 600], false),
            ([1600, 1000], true),
            ([1100, 700], true),
        ] {
            let output = frame_output(size, 1.0, |ui| {
                if window {
                    explorer.view = *view;
                    explorer.ui(ui);
                } else {
                    let rect = ui.max_rect();
                    let _ = view_ui(ui, rect, &mut explorer.state, *view);
                }
            });
            let texts = texts(&output);
            for (i, (a, _, ra)) in texts.iter().enumerate() {
                for (b, _, rb) in &texts[i + 1..] {
                    // A label's halo repeats the same text one pixel off; that is one label.
                    let halo = a == b
                        && (ra.min - rb.min).length() <= 2.5
                        && (ra.size() - rb.size()).length() < 0.5;
                    if halo {
                        continue;
                    }
                    let overlap = ra.intersect(*rb);
                    let area = overlap.width().max(0.0) * overlap.height().max(0.0);
                    assert!(
                        area < 4.0,
                        "{view:?} at {size:?} (window: {window}): `{a}` {ra:?} overlaps `{b}` {rb:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn a_speed_slider_changes_the_live_omega() {
    let mut harness = harness(
        explorer("three-rings-sphere", View::Scene, &[]),
        SNAPSHOT_SIZE,
    );
    harness.run();
    let before = harness.state().state.solution.omega_rad_s;
    let slider = harness
        .get_all_by_role(egui::accesskit::Role::Slider)
        .next()
        .expect("a speed slider");
    slider.focus();
    harness.run();
    harness.key_press(egui::Key::ArrowRight);
    harness.run();
    let after = harness.state().state.solution.omega_rad_s;
    let speeds = &harness.state().state.speeds_mm_s;
    assert!(
        (after - before).length() > 1e-6,
        "ω did not change: {before} → {after} (speeds {speeds:?})"
    );
    // The live answer is the model's answer for the new speeds.
    let direct = ringsweep::ui::state::LiveSolution::solve(&harness.state().state.preset, speeds);
    assert!((direct.omega_rad_s - after).length() < 1e-12);
}

#[test]
fn dragging_a_contact_dot_moves_its_ring_over_the_surface() {
    let mut explorer = explorer("three-rings-sphere", View::Scene, &[]);
    explorer.show_controls = false;
    let mut harness = harness(explorer, SNAPSHOT_SIZE);
    harness.run();
    // Where the first front-facing contact is on screen (the same projection the view uses).
    let state = &harness.state().state;
    let rect = Rect::from_min_size(egui::Pos2::ZERO, SNAPSHOT_SIZE);
    let radius = state.object_radius_mm();
    let projection = ringsweep::ui::scene::scene_projection(state, rect);
    let (ring, geometry) = state
        .preset
        .layout
        .geometry
        .iter()
        .enumerate()
        .find(|(_, g)| projection.faces_viewer(g.normal))
        .expect("a contact facing the viewer");
    let before = geometry.contact_mm;
    let start = projection.screen(before);
    let end = projection.screen(DVec3Ext::toward(before, projection.toward_viewer()));
    // Press on the dot, then jump well beyond the pick radius at once, as a quick hand
    // does: the contact under the press must still be the one that moves.
    harness.drag_at(start);
    harness.run();
    let jump = start + (end - start).normalized() * 40.0;
    harness.hover_at(jump);
    harness.run();
    let end = jump + (end - start).normalized() * 20.0;
    for k in 1..=10 {
        harness.hover_at(jump + (end - jump) * (k as f32 / 10.0));
        harness.run();
    }
    harness.drop_at(end);
    harness.run();
    let after = harness.state().state.preset.layout.geometry[ring].contact_mm;
    assert!(
        (after - before).length() > 2.0,
        "the contact did not move: {before} → {after}"
    );
    // Still on the sphere, and the live solve was redone for the new layout.
    assert!(
        (after.length() - radius).abs() < 1e-6,
        "{after} is off the surface"
    );
    let s = &harness.state().state;
    let direct = ringsweep::ui::state::LiveSolution::solve(&s.preset, &s.speeds_mm_s);
    assert!((direct.omega_rad_s - s.solution.omega_rad_s).length() < 1e-12);
    // The sweep results describe the old layout now, and the views say so.
    assert!(s.results_stale);
}

/// Helper: a point moved a little toward the viewer's side of the sphere (the front pole).
struct DVec3Ext;

impl DVec3Ext {
    fn toward(p: glam::DVec3, toward_viewer: glam::DVec3) -> glam::DVec3 {
        (p.normalize() + 0.5 * toward_viewer).normalize() * p.length()
    }
}

#[test]
fn presets_save_and_load_back_unchanged_and_with_edits() {
    let dir = std::env::temp_dir().join(format!("ringsweep-save-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, _) in ringsweep::preset::BUNDLED {
        let preset = Preset::bundled(name).unwrap();
        let path = dir.join(format!("{name}.toml"));
        ringsweep::output::save_preset(&preset, &path).unwrap();
        let back = Preset::load(&path).unwrap();
        assert_eq!(back.layout, preset.layout, "{name}");
        assert_eq!(back.labels, preset.labels, "{name}");
        assert_eq!(back.sweep, preset.sweep, "{name}");
        assert_eq!(back.coverage, preset.coverage, "{name}");
        assert_eq!(back.detour, preset.detour, "{name}");
        assert_eq!(back.motion, preset.motion, "{name}");
        assert_eq!(back.equilibrium, preset.equilibrium, "{name}");
    }
    // An edit made in the explorer (shape and a ring's tilt) is what gets saved.
    let mut state =
        ringsweep::ui::state::ViewState::new(Preset::bundled("three-rings-sphere").unwrap());
    let mut rings = state.preset.layout.rings.clone();
    rings[1].tilt_deg = 55.0;
    state
        .rebuild_layout(
            ringsweep::model::Shape::Ellipsoid {
                half_extents_mm: glam::DVec3::new(40.0, 30.0, 25.0),
            },
            rings,
        )
        .unwrap();
    let path = dir.join("edited.toml");
    ringsweep::output::save_preset(&state.preset, &path).unwrap();
    let back = Preset::load(&path).unwrap();
    assert_eq!(back.layout, state.preset.layout);
    assert_eq!(back.layout.rings[1].tilt_deg, 55.0);
    // Nothing is written where there is no file name.
    assert!(ringsweep::output::save_preset(&state.preset, Path::new("")).is_err());
}

#[test]
fn a_ring_edit_that_breaks_the_geometry_is_refused_with_the_ring_named() {
    let mut state =
        ringsweep::ui::state::ViewState::new(Preset::bundled("three-rings-sphere").unwrap());
    let before = state.preset.layout.clone();
    let mut rings = before.rings.clone();
    rings[0].finger_axis = rings[0].direction;
    let error = ringsweep::error_chain(
        &state
            .rebuild_layout(before.shape.clone(), rings)
            .unwrap_err(),
    );
    assert!(
        error.contains("thumb") && error.contains("parallel"),
        "{error}"
    );
    assert_eq!(
        state.preset.layout, before,
        "the layout must stay as it was"
    );
}

#[test]
fn export_writes_the_sweep_results_as_csv_and_json() {
    let explorer = explorer("three-rings-tilt-sweep", View::Dashboard, &[]);
    let dir = std::env::temp_dir().join(format!("ringsweep-export-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let message = ringsweep::ui::export_results(&explorer.state, &dir).unwrap();
    let out = dir.join("three-rings-tilt-sweep-results");
    assert!(message.contains("19 setup(s)"), "{message}");
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), 20);
    assert!(csv.lines().next().unwrap().contains("coverage_5deg"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["setups"].as_array().unwrap().len(), 19);
    // The exported numbers are the ones the panel shows.
    let first = &explorer.state.results[0].metrics;
    assert_eq!(
        json["setups"][0]["coverage_5deg"].as_f64().unwrap(),
        first.coverage_5deg
    );
    // A setup whose maps the explorer did not keep (past MAX_SETUP_MAPS) exports NaN
    // rows, not zeros that would read as "not reached", and the manifest says so.
    let mut state = explorer.state.clone();
    let mut results: Vec<_> = state.results.iter().map(|r| (**r).clone()).collect();
    let last = results.last_mut().unwrap();
    last.map_speed_rad_s = Vec::new();
    last.map_winner = Vec::new();
    last.unambiguous_speed_rad_s = Vec::new();
    last.energy_per_rad_mj = Vec::new();
    last.energy_winner = Vec::new();
    state.results = std::sync::Arc::new(results.into_iter().map(std::sync::Arc::new).collect());
    let dropped_dir = dir.join("dropped");
    ringsweep::ui::export_results(&state, &dropped_dir).unwrap();
    let out = dropped_dir.join("three-rings-tilt-sweep-results");
    let pixels = 12 * 32 * 32;
    let (shape, values) = common::read_npy(&out.join("coverage.npy"));
    assert_eq!(shape, (19, pixels));
    assert_eq!(values.len(), 19 * pixels);
    assert!(values[18 * pixels..].iter().all(|v| v.is_nan()));
    assert!(values[..pixels].iter().all(|v| !v.is_nan()));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["maps_dropped"], 1);
    // With nothing swept there is nothing to export, and nothing is written.
    let empty = Explorer::new(Preset::bundled("three-rings-sphere").unwrap(), backend());
    assert!(ringsweep::ui::export_results(&empty.state, &dir.join("none")).is_err());
    assert!(!dir.join("none").exists());
}

#[test]
fn export_png_of_a_view_is_the_figure_at_paper_size() {
    let mut explorer = explorer("three-rings-sphere", View::Coverage, &[]);
    let path = std::env::temp_dir().join(format!("ringsweep-export-{}.png", std::process::id()));
    ringsweep::ui::headless::render_view_png(
        &mut explorer.state,
        View::Coverage,
        [1600, 1000],
        &path,
    )
    .unwrap();
    let image = image::open(&path).unwrap().to_rgb8();
    assert_eq!((image.width(), image.height()), (1600, 1000));
    common::assert_drawn(&image, "the exported coverage figure");
}

#[test]
fn the_run_sweep_button_sweeps_in_the_background_and_results_appear() {
    let explorer = Explorer::new(
        Preset::bundled("three-rings-tilt-sweep").unwrap(),
        backend(),
    );
    let mut harness = harness(explorer, SNAPSHOT_SIZE);
    harness.run_steps(2);
    harness.get_by_label("Run sweep").click();
    let started = std::time::Instant::now();
    loop {
        harness.step();
        if !harness.state().is_busy() && !harness.state().state.results.is_empty() {
            break;
        }
        assert!(
            started.elapsed().as_secs() < 60,
            "the sweep did not finish in 60 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    harness.run_steps(2);
    let state = &harness.state().state;
    assert!(
        matches!(state.sweep_state, SweepState::Completed { .. }),
        "{:?}",
        state.sweep_state
    );
    assert_eq!(state.results.len(), 19);
    // The panel shows the preset's own setup (tilt 30°) first.
    assert_eq!(state.selected().unwrap().setup.tilt_deg, vec![30.0; 3]);
}

#[test]
fn cancel_stops_a_large_sweep_and_keeps_the_setups_already_in() {
    let ctx = egui::Context::default();
    let mut explorer = Explorer::new(Preset::bundled("stress-1e7").unwrap(), backend());
    explorer.start_sweep(&ctx);
    let started = std::time::Instant::now();
    while !matches!(explorer.state.sweep_state, SweepState::Running { done, .. } if done > 0) {
        explorer.poll_jobs();
        assert!(started.elapsed().as_secs() < 60, "no progress in 60 s");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    explorer.cancel_sweep();
    assert_eq!(explorer.state.sweep_state, SweepState::Cancelling);
    let cancelled = std::time::Instant::now();
    explorer.wait_for_jobs();
    eprintln!("cancel took {:?}", cancelled.elapsed());
    assert!(
        cancelled.elapsed().as_secs_f64() < 1.0,
        "cancel took {:?}",
        cancelled.elapsed()
    );
    assert_eq!(explorer.state.sweep_state, SweepState::Cancelled);
    let setups = explorer
        .state
        .preset
        .sweep_schedule(explorer.state.preset.equilibrium)
        .unwrap()
        .setup_count();
    assert!(
        (explorer.state.results.len() as u64) < setups,
        "nothing was cancelled"
    );
    // What arrived is a prefix of the sweep, in order.
    for (k, result) in explorer.state.results.iter().enumerate() {
        assert_eq!(result.setup.index, k as u64);
    }
}

#[test]
fn progress_moves_while_the_first_batch_is_still_solving() {
    // All 19 setups of the tilt sweep are one batch: progress must not wait for it.
    let ctx = egui::Context::default();
    let mut explorer = Explorer::new(
        Preset::bundled("three-rings-tilt-sweep").unwrap(),
        backend(),
    );
    explorer.start_sweep(&ctx);
    let started = std::time::Instant::now();
    let mut moved_before_results = None;
    while explorer.is_busy() {
        explorer.poll_jobs();
        if let SweepState::Running { done, total } = explorer.state.sweep_state
            && done > 0
            && explorer.state.results.is_empty()
            && moved_before_results.is_none()
        {
            moved_before_results = Some((done, total, started.elapsed()));
        }
        assert!(started.elapsed().as_secs() < 120, "the sweep did not end");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    eprintln!(
        "progress before any result: {moved_before_results:?}; sweep done in {:?}",
        started.elapsed()
    );
    let (done, total, _) = moved_before_results.expect("no progress before the batch ended");
    assert!(done < total, "{done} of {total}");
    assert!(!explorer.state.results.is_empty());
}

/// The text of every text shape the explorer drew in its last frame.
fn frame_texts(harness: &mut Harness<'_, Explorer>) -> String {
    let output = harness.output().clone();
    texts(&output)
        .into_iter()
        .map(|(t, _, _)| t)
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn opening_a_bad_preset_file_names_the_file_and_keeps_the_current_preset() {
    let dir = std::env::temp_dir().join(format!("ringsweep-open-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[object]\nshape = \"sphere\"\nradius_mm = -3.0\n").unwrap();
    let explorer = Explorer::new(Preset::bundled("three-rings-sphere").unwrap(), backend());
    let mut harness = harness(explorer, SNAPSHOT_SIZE);
    harness.run();
    let field = harness.get_by_role_and_label(egui::accesskit::Role::TextInput, "file:");
    field.focus();
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    harness
        .get_by_role_and_label(egui::accesskit::Role::TextInput, "file:")
        .type_text(bad.to_str().unwrap());
    harness.run();
    harness.get_by_label("Open").click();
    harness.run();
    let shown = frame_texts(&mut harness);
    assert!(
        shown.contains("bad.toml") && shown.contains("radius_mm"),
        "no error naming the file and key:\n{shown}"
    );
    assert_eq!(harness.state().state.preset.name, "three-rings-sphere");
}

/// Pixels that only ambiguous solves reach are drawn pale, with a legend line, in the
/// coverage sphere and the map; a layout whose equilibria are unique shows no legend.
#[test]
fn coverage_views_mark_pixels_reached_only_by_ambiguous_equilibria() {
    let legend = ringsweep::ui::coverage::AMBIGUOUS_LEGEND;
    let mut ambiguous = explorer("two-rings-point", View::Map, &[]);
    let fraction = ambiguous.state.results[0].metrics.ambiguous_fraction;
    assert!(
        fraction > 0.5,
        "two-rings-point: ambiguous_fraction {fraction}"
    );
    let mut unique = explorer("three-rings-sphere", View::Map, &[]);
    for view in [View::Map, View::Coverage] {
        ambiguous.view = view;
        unique.view = view;
        let shown = texts(&frame_output([1600, 1000], 1.0, |ui| ambiguous.ui(ui)));
        assert!(
            shown.iter().any(|(t, _, _)| t.contains(legend)),
            "{view:?}: no legend for the pale pixels"
        );
        let shown = texts(&frame_output([1600, 1000], 1.0, |ui| unique.ui(ui)));
        assert!(
            !shown.iter().any(|(t, _, _)| t.contains(legend)),
            "{view:?}: a legend for pale pixels where every equilibrium is unique"
        );
    }
}

#[test]
fn snapshot_map_of_ambiguous_equilibria() {
    snapshot("map-ambiguous", "two-rings-point", View::Map, &[]);
}

/// A turn picked on the detour maps becomes a plan of the selected setup that lands
/// (grid plan refined against the model); the detour view lists its segments and the
/// scene plays it with the object's own axes.
#[test]
fn a_plan_picked_on_the_detour_maps_lands_and_the_scene_plays_it() {
    let mut explorer = explorer("three-rings-sphere", View::Detours, &[]);
    explorer.wait_for_jobs();
    assert!(
        explorer.state.selected_detours().is_some(),
        "no detours computed"
    );
    let axis = glam::DVec3::new(0.3, -0.5, 0.8);
    let plan = explorer.state.plan_turn(axis, 90.0, 0.0).unwrap();
    assert!(
        plan.final_error_deg <= 0.5,
        "lands {} deg off",
        plan.final_error_deg
    );
    // Replayed here: the orientation at the end is the target.
    let target = glam::DQuat::from_axis_angle(axis.normalize(), 90f64.to_radians());
    let end = plan.orientation_at(plan.total_time_s + 1.0) * target.inverse();
    let error_deg = (2.0
        * glam::DVec3::new(end.x, end.y, end.z)
            .length()
            .atan2(end.w.abs()))
    .to_degrees();
    assert!(
        (error_deg - plan.final_error_deg).abs() < 0.01,
        "{error_deg} vs {}",
        plan.final_error_deg
    );
    explorer.state.plan = Some(plan);
    let shown = texts(&frame_output([1600, 1000], 1.0, |ui| explorer.ui(ui)));
    assert!(
        shown.iter().any(|(t, _, _)| t.starts_with("Plan: 90°")),
        "the detour view does not list the plan"
    );
    assert!(shown.iter().any(|(t, _, _)| t.starts_with("1. belts [")));
    explorer.view = View::Scene;
    let shown = texts(&frame_output([1600, 1000], 1.0, |ui| explorer.ui(ui)));
    assert!(
        shown
            .iter()
            .any(|(t, _, _)| t.starts_with("playing the plan for 90°"))
    );
    assert!(shown.iter().any(|(t, _, _)| t == "z'"));
}

/// Clicking an axis on the coverage map commands its fastest belt speeds (the inverse
/// command): they go to the sliders, ω is re-solved about the clicked axis, and the map
/// says what the command gave.
#[test]
fn clicking_the_coverage_map_commands_the_fastest_speeds_for_that_axis() {
    let mut explorer = explorer("three-rings-sphere", View::Map, &[]);
    explorer.show_controls = false;
    let result = explorer.state.selected().unwrap().clone();
    let nside = explorer.state.nside();
    let axis = common::fastest_axis(&result, nside);
    let speeds_before = explorer.state.speeds_mm_s.clone();
    let mut harness = harness(explorer, VIEW_SNAPSHOT_SIZE);
    harness.run();
    let rect = harness.state().state.map_rect.expect("the map was drawn");
    let pos = ringsweep::ui::coverage::map_point(rect, axis);
    harness.hover_at(pos);
    harness.drag_at(pos);
    harness.run();
    harness.drop_at(pos);
    harness.run();
    let state = &harness.state().state;
    let (clicked, command) = state.command.clone().expect("the click made no command");
    assert!(
        clicked.angle_between(axis).to_degrees() < 1.0,
        "clicked {clicked} for {axis}"
    );
    assert!(command.reaches(), "{command:?}");
    assert_ne!(state.speeds_mm_s, speeds_before);
    assert_eq!(state.speeds_mm_s, command.speeds_mm_s);
    let omega = state.solution.omega_rad_s;
    assert!(
        omega.angle_between(clicked).to_degrees() < 0.1,
        "ω {omega} for the clicked axis {clicked}"
    );
    let mut explorer = harness.into_state();
    let shown = texts(&frame_output([720, 450], 1.0, |ui| explorer.ui(ui)));
    assert!(
        shown.iter().any(|(t, _, _)| t.starts_with("Command for")),
        "the map does not say what the command gave"
    );
}

/// Every line segment of a frame at least `min_width` wide (the arrows' shafts).
fn segments(output: &egui::FullOutput, min_width: f32) -> Vec<[egui::Pos2; 2]> {
    fn walk(shape: &egui::Shape, min_width: f32, out: &mut Vec<[egui::Pos2; 2]>) {
        match shape {
            egui::Shape::LineSegment { points, stroke } if stroke.width >= min_width => {
                out.push(*points)
            }
            egui::Shape::Vec(shapes) => shapes.iter().for_each(|s| walk(s, min_width, out)),
            _ => {}
        }
    }
    let mut out = Vec::new();
    for clipped in &output.shapes {
        walk(&clipped.shape, min_width, &mut out);
    }
    out
}

/// Whether the segment `[a, b]` passes through `rect`.
fn crosses(rect: Rect, [a, b]: [egui::Pos2; 2]) -> bool {
    (0..=64).any(|k| rect.contains(a + (b - a) * (k as f32 / 64.0)))
}

/// The scene's labels (ring speeds, ω, v) stay off every arrow (ω, v and the belt
/// velocities) and off each other, for a sphere, a box and a tube, at several sizes.
#[test]
fn scene_labels_keep_off_the_arrows() {
    for preset in [
        "three-rings-sphere",
        "cube-precision",
        "tube-translate",
        "two-rings-sphere",
    ] {
        let mut explorer = explorer(preset, View::Scene, &[]);
        for size in [[1600u32, 1000u32], [1100, 700], [720, 450]] {
            let output = frame_output(size, 1.0, |ui| {
                let rect = ui.max_rect();
                let _ = view_ui(ui, rect, &mut explorer.state, View::Scene);
            });
            let labels: Vec<(String, Rect)> = texts(&output)
                .into_iter()
                .filter(|(t, _, _)| {
                    t.contains("mm/s") || t.starts_with("ω") || t.starts_with("v =")
                })
                .map(|(t, _, r)| (t, r.shrink(1.0)))
                .collect();
            assert!(labels.len() >= 2, "{preset}: labels {labels:?}");
            let arrows = segments(&output, 3.0);
            assert!(!arrows.is_empty(), "{preset}: no arrows drawn");
            for (text, rect) in &labels {
                for arrow in &arrows {
                    assert!(
                        !crosses(*rect, *arrow),
                        "{preset} at {size:?}: label `{text}` {rect:?} lies on an arrow {arrow:?}"
                    );
                }
            }
        }
    }
}

/// No text is cut at the left or right edge of where it is drawn (its clip rectangle), in
/// any view of the whole window at 1280 × 720 and wider. (Text scrolled out of a side
/// panel vertically is fine; text running off sideways is not.)
#[test]
fn no_text_is_cut_off_sideways_at_1280_by_720_or_wider() {
    for (preset, compare) in [
        ("three-rings-tilt-sweep", &[][..]),
        ("tube-translate", &[][..]),
        (
            "two-rings-sphere",
            &["two-rings-sphere", "three-rings-sphere"][..],
        ),
    ] {
        let mut explorer = explorer(preset, View::Dashboard, compare);
        for view in View::ALL {
            for size in [[1280u32, 720u32], [1600, 1000]] {
                explorer.view = view;
                let output = frame_output(size, 1.0, |ui| explorer.ui(ui));
                fn walk(shape: &egui::Shape, clip: Rect, out: &mut Vec<(String, Rect, Rect)>) {
                    match shape {
                        egui::Shape::Text(text) if !text.galley.job.text.trim().is_empty() => out
                            .push((
                                text.galley.job.text.clone(),
                                text.visual_bounding_rect(),
                                clip,
                            )),
                        egui::Shape::Vec(shapes) => shapes.iter().for_each(|s| walk(s, clip, out)),
                        _ => {}
                    }
                }
                let mut shown = Vec::new();
                for clipped in &output.shapes {
                    walk(&clipped.shape, clipped.clip_rect, &mut shown);
                }
                for (text, rect, clip) in shown {
                    if !rect.intersects(clip) {
                        continue;
                    }
                    assert!(
                        rect.left() >= clip.left() - 1.0 && rect.right() <= clip.right() + 1.0,
                        "{preset}, {view:?} at {size:?}: `{text}` {rect:?} is cut by its clip {clip:?}"
                    );
                }
            }
        }
    }
}

/// The setup slider moves every view to that setup: the rings panel's tilt, the scene's
/// layout and the live ω are the selected setup's, not the preset's.
#[test]
fn the_setup_slider_moves_the_rings_the_scene_and_omega_to_that_setup() {
    let mut harness = harness(
        explorer("three-rings-tilt-sweep", View::Dashboard, &[]),
        SNAPSHOT_SIZE,
    );
    harness.run();
    let slider = harness
        .get_all_by_role(egui::accesskit::Role::Slider)
        .find(|node| format!("{node:?}").contains("\"setup\""))
        .expect("the setup slider");
    slider.focus();
    harness.run();
    let before = harness.state().state.selected_setup;
    for _ in 0..3 {
        harness.key_press(egui::Key::ArrowRight);
        harness.run();
    }
    let state = &harness.state().state;
    let selected = state.selected().unwrap();
    assert_eq!(state.selected_setup, before + 3, "the slider did not move");
    let tilt = selected.setup.tilt_deg[0];
    assert!(
        (tilt - 30.0).abs() > 1.0,
        "setup {} has tilt {tilt}",
        state.selected_setup
    );
    assert_eq!(state.preset.layout, selected.setup.layout);
    for ring in &state.preset.layout.rings {
        assert_eq!(ring.tilt_deg, tilt);
    }
    let direct = ringsweep::ui::state::LiveSolution::solve(&state.preset, &state.speeds_mm_s);
    assert_eq!(direct.omega_rad_s, state.solution.omega_rad_s);
    // The rings panel shows that tilt.
    let mut explorer = harness.into_state();
    let shown = frame_texts_of(&mut explorer);
    assert!(
        shown.contains(&format!("\n{tilt:.0}\n°\ntilt α")),
        "the rings panel does not show tilt {tilt}°"
    );
}

fn frame_texts_of(explorer: &mut Explorer) -> String {
    texts(&frame_output([1100, 700], 1.0, |ui| explorer.ui(ui)))
        .into_iter()
        .map(|(t, _, _)| t)
        .collect::<Vec<_>>()
        .join("\n")
}

/// The tilt plots ring the selected setup, read out the dot under the pointer, and a
/// click on a dot selects its setup.
#[test]
fn clicking_a_tilt_plot_dot_selects_its_setup_and_hovering_reads_it_out() {
    let mut explorer = explorer("three-rings-tilt-sweep", View::Plots, &[]);
    explorer.show_controls = false;
    let results = explorer.state.results.clone();
    let mut harness = harness(explorer, Vec2::new(1600.0, 1000.0));
    harness.run();
    // A dot of another setup than the selected one, clear of every other setup's dot.
    let dots = harness.state().state.plot_dots.clone();
    let selected = harness.state().state.selected_setup;
    let target = dots
        .iter()
        .find(|d| {
            d.setup != selected
                && dots.iter().all(|o| {
                    o.setup == d.setup
                        || o.at.distance(d.at) > 2.0 * ringsweep::ui::plots::DOT_PICK_PX
                })
        })
        .expect("an isolated dot")
        .clone();
    harness.hover_at(target.at);
    harness.run();
    let shown = texts(harness.output());
    assert!(
        shown
            .iter()
            .any(|(t, _, _)| t.contains("the selected setup"))
    );
    let readout = format!("setup {}: tilt", results[target.setup].setup.index);
    assert!(
        shown.iter().any(|(t, _, _)| t.starts_with(&readout)),
        "no readout `{readout}` over the dot at {:?}",
        target.at,
    );
    harness.drag_at(target.at);
    harness.run();
    harness.drop_at(target.at);
    harness.run();
    let state = &harness.state().state;
    assert_eq!(state.selected_setup, target.setup);
    assert_eq!(state.preset.layout, results[target.setup].setup.layout);
}

/// Hovering the coverage map and the sphere reads out the axis and its value with the
/// unit.
#[test]
fn hovering_the_map_and_the_sphere_reads_out_axis_and_value() {
    for view in [View::Map, View::Coverage] {
        let mut explorer = explorer("three-rings-sphere", view, &[]);
        explorer.show_controls = false;
        let mut harness = harness(explorer, VIEW_SNAPSHOT_SIZE);
        harness.run();
        let centre = egui::pos2(360.0, 225.0);
        harness.hover_at(centre);
        harness.run();
        let shown = texts(harness.output());
        assert!(
            shown.iter().any(|(t, _, _)| t.starts_with("axis [")
                && (t.contains("rad/s") || t.contains("not reached"))),
            "{view:?}: no readout under the pointer"
        );
    }
}

/// Compare with the current preset and another: the current preset's pane shows the
/// side panel's numbers for the same setup, and the other pane a difference for every
/// metric.
#[test]
fn compare_shows_the_side_panel_numbers_and_a_difference_for_every_metric() {
    let ctx = egui::Context::default();
    let mut explorer = Explorer::new(Preset::bundled("two-rings-sphere").unwrap(), backend());
    explorer.view = View::Compare;
    explorer.start_sweep(&ctx);
    for name in ["two-rings-sphere", "three-rings-sphere"] {
        explorer.add_compare(Preset::bundled(name).unwrap(), &ctx);
    }
    explorer.wait_for_jobs();
    let side = ringsweep::ui::controls::metric_rows(explorer.state.selected().unwrap());
    let first =
        ringsweep::ui::controls::metric_rows(explorer.state.compare[0].result.as_deref().unwrap());
    assert_eq!(side, first, "the compare pane and the side panel disagree");
    let shown = frame_texts_of(&mut explorer);
    for row in &side {
        let other = ringsweep::ui::controls::metric_rows(
            explorer.state.compare[1].result.as_deref().unwrap(),
        );
        let other = other.iter().find(|r| r.name == row.name).unwrap();
        let difference = other.difference(row);
        assert!(!difference.is_empty() || other.value.is_none() || row.value.is_none());
        if !difference.is_empty() {
            assert!(
                shown.contains(&format!("{} ({difference})", other.text()))
                    || shown.contains(&format!("{}\n({difference})", other.text())),
                "no difference shown for {}: `{} ({difference})` in\n{}",
                row.name,
                other.text(),
                shown
            );
        }
    }
}

fn ring_tilt_slider<'a>(harness: &'a Harness<'_, Explorer>) -> egui_kittest::Node<'a> {
    harness
        .get_all_by_role(egui::accesskit::Role::Slider)
        .find(|node| format!("{node:?}").contains("tilt α"))
        .expect("the tilt slider")
}

/// A layout edit shows the modified marker; Ctrl+Z undoes it and Ctrl+Shift+Z redoes it
/// (the buttons do the same).
#[test]
fn undo_and_redo_of_a_layout_edit_with_the_keyboard() {
    let explorer = Explorer::new(Preset::bundled("three-rings-sphere").unwrap(), backend());
    let mut harness = harness(explorer, SNAPSHOT_SIZE);
    harness.run();
    let original = harness.state().state.preset.layout.clone();
    assert!(!harness.state().modified());
    ring_tilt_slider(&harness).focus();
    harness.run();
    harness.key_press(egui::Key::ArrowRight);
    harness.run();
    let edited = harness.state().state.preset.layout.clone();
    assert_ne!(edited, original, "the tilt slider did not edit the layout");
    assert!(harness.state().modified());
    assert!(frame_texts(&mut harness).contains("(modified)"));
    // Focus leaves the slider so that the shortcut reaches the explorer.
    harness.key_press(egui::Key::Escape);
    harness.run();
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    harness.run();
    assert_eq!(harness.state().state.preset.layout, original, "Ctrl+Z");
    assert!(!harness.state().modified());
    let omega = harness.state().state.solution.omega_rad_s;
    let direct = ringsweep::ui::state::LiveSolution::solve(
        &harness.state().state.preset,
        &harness.state().state.speeds_mm_s,
    );
    assert_eq!(
        omega, direct.omega_rad_s,
        "ω is re-solved on the restored layout"
    );
    harness.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::Z,
    );
    harness.run();
    assert_eq!(harness.state().state.preset.layout, edited, "Ctrl+Shift+Z");
    harness.get_by_label("Undo").click();
    harness.run();
    assert_eq!(
        harness.state().state.preset.layout,
        original,
        "the Undo button"
    );
}

/// Save writes the edited preset with its belt speeds under the file's name; saving over
/// another existing file asks first, and Cancel leaves it as it was.
#[test]
fn save_keeps_the_speeds_and_asks_before_overwriting_another_file() {
    let dir = std::env::temp_dir().join(format!("ringsweep-save-ui-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let other = dir.join("other.toml");
    std::fs::write(&other, "# someone else's file\n").unwrap();
    let mut explorer = Explorer::new(Preset::bundled("three-rings-sphere").unwrap(), backend());
    explorer.state.speeds_mm_s = vec![4.5, -2.25, 1.0];
    explorer.state.resolve();
    let mut rings = explorer.state.preset.layout.rings.clone();
    rings[2].tilt_deg = 50.0;
    let shape = explorer.state.preset.layout.shape.clone();
    explorer.state.rebuild_layout(shape, rings).unwrap();
    explorer.controls.path = other.display().to_string();
    let mut harness = harness(explorer, SNAPSHOT_SIZE);
    harness.run();
    harness.get_by_label("Save").click();
    harness.run();
    assert!(
        harness.state().confirm_overwrite.is_some(),
        "no question asked"
    );
    harness.get_by_label("Cancel").click();
    harness.run();
    assert_eq!(
        std::fs::read_to_string(&other).unwrap(),
        "# someone else's file\n"
    );
    harness.get_by_label("Save").click();
    harness.run();
    harness.get_by_label("Overwrite").click();
    harness.run();
    let back = Preset::load(&other).unwrap();
    assert_eq!(back.name, "other");
    assert!(
        back.description
            .contains("edited in ringsweep from three-rings-sphere")
    );
    assert_eq!(back.layout, harness.state().state.preset.layout);
    assert_eq!(back.layout.rings[2].tilt_deg, 50.0);
    assert_eq!(
        back.start_speeds_mm_s,
        vec![Some(4.5), Some(-2.25), Some(1.0)]
    );
    assert!(!harness.state().modified());
    // Opened again, the explorer starts at those speeds.
    let state = ringsweep::ui::state::ViewState::new(back);
    assert_eq!(state.speeds_mm_s, vec![4.5, -2.25, 1.0]);
    // Saving again to its own file does not ask.
    harness.state_mut().state.speeds_mm_s[0] = 3.0;
    // (The modified marker appears and moves the buttons: one frame to lay them out.)
    harness.run();
    harness.get_by_label("Save").click();
    harness.run();
    assert!(harness.state().confirm_overwrite.is_none());
    assert_eq!(
        Preset::load(&other).unwrap().start_speeds_mm_s[0],
        Some(3.0)
    );
    // A folder that does not exist: the error names the file.
    harness
        .state_mut()
        .save_now(&dir.join("missing").join("x.toml"));
    harness.run();
    let shown = frame_texts(&mut harness);
    assert!(
        shown.contains("missing/x.toml") && !shown.contains(".partial"),
        "{shown}"
    );
}

/// The file browser opens a preset picked from its folder's list.
#[test]
fn the_file_browser_opens_a_picked_preset() {
    let dir = std::env::temp_dir().join(format!("ringsweep-browse-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    ringsweep::output::save_preset(
        &Preset::bundled("cube-precision").unwrap(),
        &dir.join("picked.toml"),
    )
    .unwrap();
    let mut explorer = Explorer::new(Preset::bundled("three-rings-sphere").unwrap(), backend());
    explorer.controls.path = dir.join("none.toml").display().to_string();
    let mut harness = harness(explorer, SNAPSHOT_SIZE);
    harness.run();
    harness.get_by_label("Browse…").click();
    harness.run();
    harness.get_by_label("sub/").click();
    harness.run();
    harness.get_by_label("Up").click();
    harness.run();
    harness.get_by_label("picked.toml").click();
    harness.run();
    harness.get_by_label("Open file").click();
    harness.run();
    assert!(harness.state().browser.is_none());
    assert_eq!(harness.state().state.preset.name, "cube-precision");
}

/// A sweep result folder opens for browsing: the same setups, metrics and maps as the
/// sweep wrote, and its layouts in the rings panel.
#[test]
fn a_sweep_result_folder_opens_with_its_setups_metrics_and_maps() {
    let explorer = explorer("three-rings-tilt-sweep", View::Dashboard, &[]);
    let dir = std::env::temp_dir().join(format!("ringsweep-reopen-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    ringsweep::ui::export_results(&explorer.state, &dir).unwrap();
    let folder = dir.join("three-rings-tilt-sweep-results");
    let swept = explorer.state.results.clone();
    let mut reopened = Explorer::new(Preset::bundled("two-rings-sphere").unwrap(), backend());
    reopened.open_results(&folder);
    let state = &reopened.state;
    assert_eq!(state.preset.name, "three-rings-tilt-sweep");
    assert_eq!(state.results.len(), swept.len());
    for (a, b) in state.results.iter().zip(swept.iter()) {
        assert_eq!(a.setup.index, b.setup.index);
        assert_eq!(a.setup.tilt_deg, b.setup.tilt_deg);
        for (ra, rb) in a.setup.layout.rings.iter().zip(&b.setup.layout.rings) {
            assert!((ra.direction - rb.direction).length() < 1e-12);
            assert_eq!(ra.tilt_deg, rb.tilt_deg);
        }
        assert_eq!(
            ringsweep::ui::controls::metric_rows(a),
            ringsweep::ui::controls::metric_rows(b)
        );
        assert_eq!(a.map_speed_rad_s, b.map_speed_rad_s);
    }
    assert_eq!(
        state.preset.layout,
        state.selected().unwrap().setup.layout,
        "the rings panel shows the selected setup"
    );
    // A folder without results says which file is missing.
    let mut other = Explorer::new(Preset::bundled("two-rings-sphere").unwrap(), backend());
    other.open_results(&dir);
    let shown = frame_texts_of(&mut other);
    assert!(shown.contains("manifest.json"), "{shown}");
    assert_eq!(other.state.preset.name, "two-rings-sphere");
}

/// The object's orientation control (non-spheres): the live ω is solved with the contacts
/// re-found on the turned object, the scene says it is turned, and a cube turned 90° about
/// a face axis gives its pose's ω again.
#[test]
fn turning_the_object_re_solves_on_its_turned_contacts() {
    let mut explorer = explorer("cube-precision", View::Scene, &[]);
    let before = explorer.state.solution.omega_rad_s;
    explorer.state.orientation_axis = glam::DVec3::Z;
    explorer.state.orientation_deg = 30.0;
    explorer.state.resolve();
    let turned_layout = explorer
        .state
        .preset
        .layout
        .turned(glam::DQuat::from_axis_angle(
            glam::DVec3::Z,
            30f64.to_radians(),
        ))
        .unwrap();
    let direct = ringsweep::ui::state::LiveSolution::solve_on(
        &explorer.state.preset,
        &turned_layout,
        &explorer.state.speeds_mm_s,
    );
    assert_eq!(explorer.state.solution.omega_rad_s, direct.omega_rad_s);
    assert!((explorer.state.solution.omega_rad_s - before).length() > 1e-3);
    let shown = frame_texts_of(&mut explorer);
    assert!(shown.contains("object turned 30°"), "{shown}");
    let mut renderer = ringsweep::ui::headless::HeadlessRenderer::new().unwrap();
    let image = ringsweep::ui::headless::render_view(
        &mut renderer,
        &mut explorer.state,
        View::Scene,
        [900, 600],
        1.0,
    )
    .unwrap();
    let image = image::DynamicImage::ImageRgba8(image).to_rgb8();
    common::assert_drawn(&image, "turned cube scene");
    image
        .save(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("turned-cube-scene.png"))
        .unwrap();
    explorer.state.orientation_deg = 90.0;
    explorer.state.resolve();
    assert!((explorer.state.solution.omega_rad_s - before).length() < 1e-9);
}

/// The coverage and detour views follow the orientation control: turned 30° about z the
/// cube's maps are those of its own setup swept with the contacts re-found there (and
/// differ from the preset pose's); turned 90° about z the cube touches the rings where it
/// did, and the maps are the preset pose's again. Plans refuse to start off the pose.
#[test]
fn the_coverage_and_detour_views_follow_the_orientation() {
    let mut explorer = common::swept_explorer("cube-precision", View::Map, &[]);
    let pose = explorer.state.selected().unwrap().clone();
    explorer.state.orientation_axis = glam::DVec3::Z;
    explorer.state.orientation_deg = 30.0;
    explorer.state.resolve();
    assert!(
        explorer.state.selected().is_none(),
        "no maps before they are swept"
    );
    explorer.wait_for_jobs();
    let q = glam::DQuat::from_axis_angle(glam::DVec3::Z, 30f64.to_radians());
    let (direct, detours) =
        ringsweep::engine::sweep_turned(&explorer.state.preset, q, &common::cpu_backend()).unwrap();
    let shown = explorer.state.selected().unwrap().clone();
    assert_eq!(shown.map_speed_rad_s, direct.map_speed_rad_s);
    assert_eq!(shown.metrics, direct.metrics);
    assert_ne!(shown.map_speed_rad_s, pose.map_speed_rad_s);
    assert_eq!(
        explorer.state.selected_detours().unwrap().stats,
        detours.stats
    );
    let texts = frame_texts_of(&mut explorer);
    assert!(texts.contains("turned 30° about"), "{texts}");
    assert!(matches!(
        explorer.state.plan_turn(glam::DVec3::X, 90.0, 0.0),
        Err(ringsweep::ui::state::ExplorerError::Turned)
    ));
    explorer.state.orientation_deg = 90.0;
    explorer.state.resolve();
    explorer.wait_for_jobs();
    let quarter = explorer.state.selected().unwrap();
    assert_eq!(quarter.metrics.coverage_5deg, pose.metrics.coverage_5deg);
    for (a, b) in quarter.map_speed_rad_s.iter().zip(&pose.map_speed_rad_s) {
        assert!((a - b).abs() <= 1e-4 * a.abs().max(*b), "{a} vs {b}");
    }
}
