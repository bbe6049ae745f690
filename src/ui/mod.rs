//! The explorer: egui views of a preset (3D scene, coverage sphere, equal-area map, metric
//! plots, presets side by side) and the controls around them. The same code draws the
//! desktop window (`ringsweep gui`), the headless PNGs (`ringsweep render`) and the
//! snapshot tests.

pub mod camera;
pub mod controls;
pub mod coverage;
pub mod cpu_render;
pub mod draw;
pub mod figures;
pub mod headless;
pub mod jobs;
pub mod plots;
pub mod scene;
pub mod state;
pub mod window;

use std::sync::Arc;

use egui::{Align2, Color32, Rect, Ui, Vec2};

use crate::chart::ColourMap;
use crate::engine::own_setup_preset;
use crate::preset::Preset;
use crate::sweep::plan::SetupResult;
use coverage::{SphereData, map_max, map_ui, sphere_ui};
use jobs::{JobEvent, SharedBackend, SweepJob};
use state::{ComparePane, SweepState, ViewState};

/// The main views.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// The object, rings and resulting motion in 3D.
    Scene,
    /// The axis-coverage sphere.
    Coverage,
    /// The equal-area map of the same data.
    Map,
    /// Scene, sphere, map and plots together.
    Dashboard,
    /// Metrics against tilt.
    Plots,
    /// Twist mode: the map of translation directions.
    Translation,
    /// Detour costs of turns the layout cannot make directly.
    Detours,
    /// The least frictional energy per radian about each axis.
    Energy,
    /// Presets side by side.
    Compare,
}

impl View {
    /// Every view, in tab order.
    pub const ALL: [View; 9] = [
        View::Dashboard,
        View::Scene,
        View::Coverage,
        View::Map,
        View::Plots,
        View::Detours,
        View::Energy,
        View::Translation,
        View::Compare,
    ];

    /// The name used on the command line (`--view`) and in file names.
    pub fn name(self) -> &'static str {
        match self {
            View::Scene => "scene",
            View::Coverage => "coverage",
            View::Map => "map",
            View::Dashboard => "dashboard",
            View::Plots => "plots",
            View::Translation => "translation",
            View::Detours => "detours",
            View::Energy => "energy",
            View::Compare => "compare",
        }
    }

    /// The view an explorer opens on when none is asked for: Compare for two or more
    /// presets, else the Dashboard.
    pub fn first_for(presets: usize) -> Self {
        if presets > 1 {
            View::Compare
        } else {
            View::Dashboard
        }
    }

    /// Parses a `--view` name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.name() == name)
    }

    fn tab_label(self) -> &'static str {
        match self {
            View::Scene => "Scene",
            View::Coverage => "Coverage sphere",
            View::Map => "Map",
            View::Dashboard => "Dashboard",
            View::Plots => "Tilt plots",
            View::Translation => "Translation",
            View::Detours => "Detours",
            View::Energy => "Energy",
            View::Compare => "Compare",
        }
    }
}

/// Sweeps keep the coverage maps of at most this many setups (about 50 kB each at nside 32);
/// later setups keep their metrics only.
pub const MAX_SETUP_MAPS: usize = 2048;

/// What an explorer starts with: its presets (the first is explored; two or more, or the
/// compare view, fill the comparison), the view, belt speeds, and whether to sweep.
#[derive(Clone, Debug)]
pub struct Startup {
    /// Presets, at least one.
    pub presets: Vec<Preset>,
    /// The view shown first.
    pub view: View,
    /// Start the first preset's sweep at once.
    pub sweep: bool,
    /// Belt speeds (mm/s) for the first preset, already checked against it.
    pub speeds_mm_s: Option<Vec<f64>>,
}

/// A message in the status line.
#[derive(Clone, Debug)]
struct Status {
    text: String,
    error: bool,
}

/// The explorer's whole state: what the views draw plus the jobs and text fields around
/// them.
pub struct Explorer {
    /// The view in the central panel.
    pub view: View,
    /// What the views draw.
    pub state: ViewState,
    /// Whether the side panels are shown (off: the view fills the window).
    pub show_controls: bool,
    backend: SharedBackend,
    job: Option<SweepJob>,
    compare_jobs: Vec<Option<SweepJob>>,
    export_job: Option<std::sync::mpsc::Receiver<Result<String, String>>>,
    detour_job:
        Option<std::sync::mpsc::Receiver<Result<(usize, crate::engine::DetourOutcome), String>>>,
    status: Option<Status>,
    controls: controls::ControlsState,
}

impl Explorer {
    /// The explorer on `preset`, nothing swept yet.
    pub fn new(preset: Preset, backend: SharedBackend) -> Self {
        let controls = controls::ControlsState::for_preset(&preset);
        Self {
            view: View::Dashboard,
            state: ViewState::new(preset),
            show_controls: true,
            backend,
            job: None,
            compare_jobs: Vec::new(),
            export_job: None,
            detour_job: None,
            status: None,
            controls,
        }
    }

    /// Switches to another preset (results and comparison panes are kept apart: the panes
    /// stay, the sweep results go).
    pub fn load_preset(&mut self, preset: Preset) {
        self.abandon_sweep();
        let compare = std::mem::take(&mut self.state.compare);
        let orbits = (self.state.scene_orbit, self.state.sphere_orbit);
        self.controls = controls::ControlsState::for_preset(&preset);
        self.state = ViewState::new(preset);
        self.state.compare = compare;
        (self.state.scene_orbit, self.state.sphere_orbit) = orbits;
    }

    /// Puts the explorer into the state `startup` asks for and starts its jobs in the
    /// background (`ctx` is woken when they report).
    pub fn start(&mut self, startup: &Startup, ctx: &egui::Context) {
        self.view = startup.view;
        if let Some(speeds) = &startup.speeds_mm_s {
            self.state.speeds_mm_s = speeds.clone();
            self.state.resolve();
        }
        if startup.presets.len() > 1 || startup.view == View::Compare {
            for preset in &startup.presets {
                self.add_compare(preset.clone(), ctx);
            }
        }
        if startup.sweep && startup.view != View::Compare {
            self.start_sweep(ctx);
        }
    }

    /// [`Self::start`] without a window, then waits for every job (headless renders).
    pub fn start_and_wait(&mut self, startup: &Startup) {
        self.start(startup, &egui::Context::default());
        self.wait_for_jobs();
    }

    /// Whether a sweep, comparison or export is still running.
    pub fn is_busy(&self) -> bool {
        self.job.is_some()
            || self.compare_jobs.iter().any(Option::is_some)
            || self.export_job.is_some()
            || self.detour_job.is_some()
    }

    /// Starts a sweep of the current preset (as edited) in the background.
    pub fn start_sweep(&mut self, ctx: &egui::Context) {
        self.abandon_sweep();
        match self.state.preset.sweep_plan(self.state.preset.equilibrium) {
            Ok(plan) => {
                self.state.sweep_state = SweepState::Running {
                    done: 0,
                    total: plan.total_solves(),
                };
                self.state.results = Arc::new(Vec::new());
                self.state.selected_setup = 0;
                self.state.detours = None;
                self.state.plan = None;
                self.state.detour_error = None;
                self.state.results_stale = false;
                let ctx = ctx.clone();
                self.job = Some(SweepJob::start(plan, self.backend.clone(), move || {
                    ctx.request_repaint()
                }));
            }
            Err(error) => {
                self.set_error(format!("cannot sweep {}: {error}", self.state.preset.name))
            }
        }
    }

    /// Stops the running sweep (the setups already in are kept).
    ///
    /// The worker finishes its current chunk first; until it has, the state is
    /// `Cancelling` and the job is still polled.
    pub fn cancel_sweep(&mut self) {
        if let Some(job) = &self.job {
            job.cancel();
            self.state.sweep_state = SweepState::Cancelling;
        }
    }

    /// Cancels the running sweep and forgets it at once (a new sweep or preset replaces
    /// it; the worker stops after its current chunk on its own).
    fn abandon_sweep(&mut self) {
        if let Some(job) = self.job.take() {
            job.cancel();
            self.state.sweep_state = SweepState::Cancelled;
        }
    }

    /// Adds a preset to the side-by-side comparison and sweeps its own setup.
    pub fn add_compare(&mut self, preset: Preset, ctx: &egui::Context) {
        let own = own_setup_preset(&preset);
        let pane = ComparePane {
            preset,
            result: None,
            state: SweepState::NotRun,
        };
        self.state.compare.push(pane);
        let job = match own.sweep_plan(own.equilibrium) {
            Ok(plan) => {
                let ctx = ctx.clone();
                if let Some(pane) = self.state.compare.last_mut() {
                    pane.state = SweepState::Running {
                        done: 0,
                        total: plan.total_solves(),
                    };
                }
                Some(SweepJob::start(plan, self.backend.clone(), move || {
                    ctx.request_repaint()
                }))
            }
            Err(error) => {
                if let Some(p) = self.state.compare.last_mut() {
                    p.state = SweepState::Failed(error.to_string());
                }
                None
            }
        };
        self.compare_jobs.push(job);
    }

    /// Starts the detour computation of the selected setup when the detour view needs it
    /// (MODEL.md §5: value iteration over rotations, on the same backend as the sweeps).
    pub fn ensure_detours(&mut self, ctx: &egui::Context) {
        let wanted = matches!(self.view, View::Detours);
        if !wanted
            || self.detour_job.is_some()
            || self.job.is_some()
            || !self.state.preset.detour.enabled
        {
            return;
        }
        let Some(result) = self.state.selected().cloned() else {
            return;
        };
        let index = self.state.selected_setup.min(self.state.results.len() - 1);
        if self.state.selected_detours().is_some()
            || self.state.detour_error.is_some()
            || self.state.results_stale
        {
            return;
        }
        let preset = self.state.preset.clone();
        let backend = self.backend.clone();
        let (sender, receiver) = std::sync::mpsc::channel();
        let ctx = ctx.clone();
        self.detour_job = Some(receiver);
        std::thread::spawn(move || {
            let outcome = (|| {
                let backend = backend.get()?;
                let plan = preset
                    .sweep_plan(preset.equilibrium)
                    .map_err(|e| e.to_string())?;
                crate::engine::detours_for(&plan, &backend, &result, &preset.detour)
                    .map(|d| (index, d))
                    .map_err(|e| e.to_string())
            })();
            let _ = sender.send(outcome);
            ctx.request_repaint();
        });
    }

    /// Blocks until every background job has ended, applying their results (used by the
    /// headless renderer and tests; the window polls instead).
    pub fn wait_for_jobs(&mut self) {
        let ctx = egui::Context::default();
        loop {
            self.poll_jobs();
            self.ensure_detours(&ctx);
            if !self.is_busy() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    }

    /// Takes in whatever the background jobs sent.
    pub fn poll_jobs(&mut self) {
        if let Some(job) = &mut self.job {
            for event in job.poll() {
                match event {
                    JobEvent::Setup(result) => push_result(&mut self.state, *result),
                    JobEvent::Finished(outcome) => {
                        self.state.sweep_state = match outcome {
                            Ok(crate::engine::SweepStatus::Completed { seconds }) => {
                                SweepState::Completed {
                                    seconds,
                                    backend: self
                                        .backend
                                        .get()
                                        .map(|b| b.adapter())
                                        .unwrap_or_default(),
                                }
                            }
                            Ok(crate::engine::SweepStatus::Cancelled) => SweepState::Cancelled,
                            Err(error) => SweepState::Failed(error),
                        };
                    }
                }
            }
            if job.is_finished() {
                self.job = None;
            } else if self.state.sweep_state != SweepState::Cancelling {
                let (done, total) = job.progress();
                self.state.sweep_state = SweepState::Running { done, total };
            }
        }
        for (pane, slot) in self.state.compare.iter_mut().zip(&mut self.compare_jobs) {
            let Some(job) = slot else { continue };
            for event in job.poll() {
                match event {
                    JobEvent::Setup(result) => pane.result = Some(Arc::new(*result)),
                    JobEvent::Finished(Ok(_)) => {
                        pane.state = SweepState::Completed {
                            seconds: 0.0,
                            backend: String::new(),
                        }
                    }
                    JobEvent::Finished(Err(error)) => pane.state = SweepState::Failed(error),
                }
            }
            if job.is_finished() {
                *slot = None;
            }
        }
        if let Some(detours) = &self.detour_job
            && let Ok(outcome) = detours.try_recv()
        {
            self.detour_job = None;
            match outcome {
                Ok((index, outcome)) => self.state.detours = Some((index, Arc::new(outcome))),
                Err(error) => self.state.detour_error = Some(error),
            }
        }
        if let Some(export) = &self.export_job
            && let Ok(outcome) = export.try_recv()
        {
            self.export_job = None;
            match outcome {
                Ok(text) => self.set_info(text),
                Err(text) => self.set_error(text),
            }
        }
    }

    fn set_error(&mut self, text: String) {
        self.status = Some(Status { text, error: true });
    }

    fn set_info(&mut self, text: String) {
        self.status = Some(Status { text, error: false });
    }

    /// Draws the whole explorer into `ui` (the window's root, or a headless frame).
    pub fn ui(&mut self, ui: &mut Ui) {
        self.poll_jobs();
        self.ensure_detours(ui.ctx());
        apply_style(ui.ctx());
        if self.show_controls {
            egui::Panel::top("ringsweep-top").show(ui, |ui| self.top_bar_ui(ui));
            egui::Panel::bottom("ringsweep-status").show(ui, |ui| self.status_line_ui(ui));
            egui::Panel::left("ringsweep-controls")
                .exact_size(330.0)
                .resizable(false)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| {
                        let outcome =
                            controls::controls_ui(ui, &mut self.controls, &mut self.state);
                        self.after_edit(outcome);
                    });
                });
            egui::Panel::right("ringsweep-results")
                .exact_size(290.0)
                .resizable(false)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical()
                        .show(ui, |ui| controls::results_ui(ui, &mut self.state));
                });
        }
        egui::CentralPanel::no_frame().show(ui, |ui| {
            let rect = ui.max_rect();
            if self.view == View::Compare && self.show_controls {
                self.compare_bar_ui(ui);
            }
            // Below the compare bar, if any.
            let rect = Rect::from_min_max(egui::pos2(rect.left(), ui.cursor().top()), rect.max);
            let moved = view_ui(ui, rect, &mut self.state, self.view);
            self.after_edit(moved);
        });
        if self.is_busy() {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(50));
        }
    }

    fn after_edit(&mut self, outcome: Result<bool, String>) {
        match outcome {
            Ok(true) => {
                if !self.state.results.is_empty() {
                    self.state.results_stale = true;
                }
            }
            Ok(false) => {}
            Err(error) => self.set_error(error),
        }
    }

    fn top_bar_ui(&mut self, ui: &mut Ui) {
        ui.add_space(4.0);
        ui.horizontal_wrapped(|ui| {
            ui.strong("ringsweep");
            ui.separator();
            let mut chosen = None;
            let label = ui.label("preset:");
            egui::ComboBox::from_id_salt("bundled-preset")
                .selected_text(self.state.preset.name.clone())
                .width(200.0)
                .show_ui(ui, |ui| {
                    for (name, _) in crate::preset::BUNDLED {
                        if ui
                            .selectable_label(self.state.preset.name == *name, *name)
                            .clicked()
                        {
                            chosen = Some(*name);
                        }
                    }
                })
                .response
                .labelled_by(label.id);
            if let Some(name) = chosen {
                match Preset::bundled(name) {
                    Ok(preset) => self.load_preset(preset),
                    Err(error) => self.set_error(error.to_string()),
                }
            }
            let label = ui.label("file:");
            ui.add(egui::TextEdit::singleline(&mut self.controls.path).desired_width(200.0))
                .labelled_by(label.id);
            if ui.button("Open").clicked() {
                match Preset::load(std::path::Path::new(self.controls.path.trim())) {
                    Ok(preset) => {
                        let origin = preset.origin.clone();
                        self.load_preset(preset);
                        self.set_info(format!("opened {origin}"));
                    }
                    Err(error) => self.set_error(error.to_string()),
                }
            }
            if ui.button("Save").clicked() {
                let path = std::path::PathBuf::from(self.controls.path.trim());
                match crate::output::save_preset(&self.state.preset, &path) {
                    Ok(()) => self.set_info(format!("saved {}", path.display())),
                    Err(error) => self.set_error(error),
                }
            }
            ui.separator();
            if ui.button("Export PNG").clicked() {
                self.export_png();
            }
            if ui.button("Export CSV/JSON").clicked() {
                match export_results(&self.state, std::path::Path::new(&self.controls.export_dir)) {
                    Ok(text) => self.set_info(text),
                    Err(text) => self.set_error(text),
                }
            }
        });
        ui.horizontal_wrapped(|ui| {
            for view in View::ALL {
                if view == View::Translation
                    && !matches!(self.state.preset.motion, crate::model::Motion::Twist(_))
                {
                    continue;
                }
                ui.selectable_value(&mut self.view, view, view.tab_label());
            }
            ui.separator();
            match &self.state.sweep_state {
                SweepState::Running { done, total } => {
                    let fraction = *done as f32 / (*total).max(1) as f32;
                    ui.add(
                        egui::ProgressBar::new(fraction)
                            .desired_width(220.0)
                            .text(format!(
                                "sweeping: {} of {} solves",
                                compact(*done),
                                compact(*total)
                            )),
                    );
                    if ui.button("Cancel").clicked() {
                        self.cancel_sweep();
                    }
                }
                SweepState::Cancelling => {
                    ui.spinner();
                    ui.label("cancelling after the current chunk …");
                }
                _ => {
                    if ui.button("Run sweep").clicked() {
                        self.start_sweep(ui.ctx());
                    }
                }
            }
        });
        ui.add_space(2.0);
    }

    fn status_line_ui(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| match &self.status {
            Some(status) if status.error => {
                ui.colored_label(Color32::from_rgb(180, 20, 20), &status.text);
            }
            Some(status) => {
                ui.label(&status.text);
            }
            None => {
                ui.label(format!(
                    "{} — {}",
                    self.state.preset.origin, self.state.preset.description
                ));
            }
        });
    }

    fn compare_bar_ui(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            ui.add_space(8.0);
            let label = ui.label("Compare with:");
            let mut chosen = None;
            egui::ComboBox::from_id_salt("compare-add")
                .selected_text("add a bundled preset")
                .width(200.0)
                .show_ui(ui, |ui| {
                    for (name, _) in crate::preset::BUNDLED {
                        if ui.selectable_label(false, *name).clicked() {
                            chosen = Some(*name);
                        }
                    }
                })
                .response
                .labelled_by(label.id);
            if let Some(name) = chosen {
                match Preset::bundled(name) {
                    Ok(preset) => self.add_compare(preset, ui.ctx()),
                    Err(error) => self.set_error(error.to_string()),
                }
            }
            if ui.button("Add the current preset").clicked() {
                let preset = self.state.preset.clone();
                self.add_compare(preset, ui.ctx());
            }
            if !self.state.compare.is_empty() && ui.button("Clear").clicked() {
                self.state.compare.clear();
                for job in self.compare_jobs.drain(..).flatten() {
                    job.cancel();
                }
            }
        });
    }

    fn export_png(&mut self) {
        let mut state = self.state.clone();
        let view = self.view;
        let dir = std::path::PathBuf::from(&self.controls.export_dir);
        let path = dir.join(format!(
            "{}-{}.png",
            state.preset.output_name(),
            view.name()
        ));
        let (sender, receiver) = std::sync::mpsc::channel();
        self.export_job = Some(receiver);
        self.set_info(format!("exporting {} …", path.display()));
        std::thread::spawn(move || {
            let outcome = headless::render_view_png(&mut state, view, [1600, 1000], &path)
                .map(|()| format!("wrote {} (1600 × 1000 px)", path.display()));
            let _ = sender.send(outcome);
        });
    }
}

/// Appends a finished setup, dropping its maps beyond [`MAX_SETUP_MAPS`].
fn push_result(state: &mut ViewState, mut result: SetupResult) {
    let results = Arc::make_mut(&mut state.results);
    if results.len() >= MAX_SETUP_MAPS {
        result.map_speed_rad_s = Vec::new();
        result.map_winner = Vec::new();
        result.unambiguous_speed_rad_s = Vec::new();
        result.energy_per_rad_mj = Vec::new();
        result.energy_winner = Vec::new();
        result.translation_speed_mm_s = None;
    }
    // Show the preset's own setup (its tilts and directions) when the sweep contains it.
    let own = result.setup.tilt_deg
        == state
            .preset
            .layout
            .rings
            .iter()
            .map(|r| r.tilt_deg)
            .collect::<Vec<_>>()
        && result.setup.directions
            == state
                .preset
                .layout
                .rings
                .iter()
                .map(|r| r.direction)
                .collect::<Vec<_>>();
    if own {
        state.selected_setup = results.len();
    }
    results.push(Arc::new(result));
}

/// 0.0123 → "1.2 %".
fn percent(fraction: f64) -> String {
    format!("{:.1} %", 100.0 * fraction)
}

/// 1234567 → "1.23M".
fn compact(n: u64) -> String {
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

/// Text sizes for legible figures: nothing below 12 points.
pub fn apply_style(ctx: &egui::Context) {
    use egui::{FontFamily, FontId, TextStyle};
    ctx.global_style_mut(|style| {
        style.visuals = egui::Visuals::light();
        style.text_styles = [
            (
                TextStyle::Small,
                FontId::new(12.0, FontFamily::Proportional),
            ),
            (TextStyle::Body, FontId::new(14.0, FontFamily::Proportional)),
            (
                TextStyle::Button,
                FontId::new(14.0, FontFamily::Proportional),
            ),
            (
                TextStyle::Heading,
                FontId::new(18.0, FontFamily::Proportional),
            ),
            (
                TextStyle::Monospace,
                FontId::new(13.0, FontFamily::Monospace),
            ),
        ]
        .into();
        style.animation_time = 0.0;
    });
}

/// The colour range and label of the coverage views.
const COVERAGE_LABEL: &str = "largest |ω| reached about the axis (rad/s)";
const TRANSLATION_LABEL: &str = "largest |v| reached along the direction (mm/s)";
const ENERGY_LABEL: &str = "least energy per radian about the axis, P/|ω| (mJ/rad)";

/// Draws `view` into `rect`. Returns Ok(true) when the user moved a ring.
pub fn view_ui(ui: &mut Ui, rect: Rect, state: &mut ViewState, view: View) -> Result<bool, String> {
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
fn dashboard_ui(ui: &mut Ui, rect: Rect, state: &mut ViewState) -> Result<bool, String> {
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

fn placeholder_ui(ui: &mut Ui, rect: Rect, title: &str, text: &str) {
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

fn waiting_text(state: &ViewState) -> String {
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

fn setup_title(state: &ViewState, what: &str) -> String {
    let title = setup_title_plain(state, what);
    if state.results_stale {
        format!("{title} — from before the layout was edited: run the sweep again")
    } else {
        title
    }
}

fn setup_title_plain(state: &ViewState, what: &str) -> String {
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

fn omega_marker(state: &ViewState) -> Option<(glam::DVec3, &'static str)> {
    state
        .solution
        .turns()
        .then_some((state.solution.omega_rad_s, "ω now"))
}

fn coverage_sphere_ui(ui: &mut Ui, rect: Rect, state: &mut ViewState) {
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

fn coverage_map_ui(ui: &mut Ui, rect: Rect, state: &mut ViewState) {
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
        state.detour_error_note = Some(error);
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

fn energy_map_ui(ui: &mut Ui, rect: Rect, state: &ViewState) {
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

fn translation_map_ui(ui: &mut Ui, rect: Rect, state: &ViewState) {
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

const DETOUR_LABEL: &str = "detour ratio ρ = best plan's cost / direct turn (1 = direct)";

/// ρ for 90° and 180° turns about every axis, side by side, unreachable axes grey.
fn detour_ui(ui: &mut Ui, rect: Rect, state: &mut ViewState) {
    let title = setup_title(state, "Detours");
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
            Err(error) => state.detour_error_note = Some(error),
        }
    }
    let panel = Rect::from_min_max(egui::pos2(rect.left(), plan_top), rect.max);
    plan_panel(&ui.painter_at(panel), panel, state);
}

/// Share of the detour view's height the two maps take; the plan panel has the rest.
const DETOUR_MAPS_SHARE: f32 = 0.66;
/// Plan segments listed in the detour view (the rest are summed up in one line).
const PLAN_ROWS: usize = 6;

/// The picked plan as text: its target, time, landing error and segments.
fn plan_panel(painter: &egui::Painter, rect: Rect, state: &ViewState) {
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

fn plots_ui(ui: &mut Ui, rect: Rect, state: &ViewState, set: plots::MetricSet) {
    if plots::has_tilt_axis(&state.results) {
        let twist = matches!(state.preset.motion, crate::model::Motion::Twist(_));
        plots::tilt_plots(&ui.painter_at(rect), rect, &state.results, set, twist);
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

fn compare_ui(ui: &mut Ui, rect: Rect, state: &mut ViewState) {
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
    let metrics_height = 7.0 * (draw::LABEL_PT + 6.0) + 12.0;
    let mut orbit = state.sphere_orbit;
    for (k, pane) in state.compare.iter().enumerate() {
        let column = Rect::from_min_size(
            egui::pos2(rect.left() + k as f32 * width, rect.top()),
            Vec2::new(width, rect.height()),
        )
        .shrink(2.0);
        let sphere_rect = Rect::from_min_max(
            column.min,
            egui::pos2(column.right(), column.bottom() - metrics_height),
        );
        let metrics_rect =
            Rect::from_min_max(egui::pos2(column.left(), sphere_rect.bottom()), column.max);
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
                sphere_ui(ui, sphere_rect, &mut orbit, &pane.preset.name, &data);
                controls::compare_metrics(
                    &ui.painter_at(metrics_rect),
                    metrics_rect,
                    result,
                    state.compare.first().and_then(|p| p.result.as_deref()),
                );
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
    state.sphere_orbit = orbit;
}

/// Writes the results of the latest sweep as a sweep output folder (summary.csv,
/// summary.json, coverage.npy, manifest.json) under `dir`.
pub fn export_results(state: &ViewState, dir: &std::path::Path) -> Result<String, String> {
    if state.results.is_empty() {
        return Err("nothing to export: run a sweep first".to_owned());
    }
    let out = dir.join(format!("{}-results", state.preset.output_name()));
    let pixels = crate::healpix::pixel_count(state.nside()) as usize;
    let twist = matches!(state.preset.motion, crate::model::Motion::Twist(_));
    let mut writer =
        crate::output::SweepWriter::create(&out, &state.preset.labels, pixels, None, twist)
            .map_err(|e| crate::error_chain(&e))?
            .with_figures(figures::setup_figure_writer(1.0, &state.preset.text));
    // Setups past MAX_SETUP_MAPS kept their metrics only: their map rows are NaN ("not
    // kept"), never 0, which would read as "not reached".
    let mut maps_dropped = 0usize;
    for result in state.results.iter() {
        let mut full = (**result).clone();
        if full.map_speed_rad_s.len() != pixels {
            full.map_speed_rad_s = vec![f32::NAN; pixels];
            maps_dropped += 1;
        }
        if full.unambiguous_speed_rad_s.len() != pixels {
            full.unambiguous_speed_rad_s = vec![f32::NAN; pixels];
        }
        if full.energy_per_rad_mj.len() != pixels {
            full.energy_per_rad_mj = vec![f32::NAN; pixels];
        }
        if twist
            && full
                .translation_speed_mm_s
                .as_ref()
                .is_none_or(|t| t.len() != pixels)
        {
            full.translation_speed_mm_s = Some(vec![f32::NAN; pixels]);
        }
        if let Err(error) = writer.push(&full, None) {
            writer.abandon();
            return Err(crate::error_chain(&error));
        }
    }
    let manifest = serde_json::json!({
        "preset": state.preset.name,
        "origin": state.preset.origin,
        "setups": state.results.len(),
        "complete": matches!(state.sweep_state, SweepState::Completed { .. }),
        "exported_by": "ringsweep gui",
        "maps_dropped": maps_dropped,
        "maps_dropped_meaning": format!("the explorer keeps the maps of the first {MAX_SETUP_MAPS} setups only: the .npy rows of the {maps_dropped} later setup(s) are NaN (not kept, not 'not reached'); run `ringsweep sweep` for every map"),
    });
    writer
        .finish(&manifest)
        .map_err(|e| crate::error_chain(&e))?;
    Ok(format!(
        "wrote {} setup(s) to {}",
        state.results.len(),
        out.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::View;

    #[test]
    fn two_or_more_presets_open_on_compare() {
        assert_eq!(View::first_for(1), View::Dashboard);
        assert_eq!(View::first_for(2), View::Compare);
        assert_eq!(View::first_for(3), View::Compare);
    }
}
