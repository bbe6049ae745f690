//! The explorer's state and its jobs: sweeps, comparison panes, detours and exports run
//! in the background; results arrive in setup order.

use super::views::*;
use super::*;

/// A message in the status line.
#[derive(Clone, Debug)]
pub(super) struct Status {
    pub(super) text: String,
    pub(super) error: bool,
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
    pub(super) backend: SharedBackend,
    pub(super) job: Option<SweepJob>,
    pub(super) compare_jobs: Vec<Option<SweepJob>>,
    pub(super) export_job: Option<OneShot<String>>,
    pub(super) detour_job: Option<OneShot<(usize, crate::engine::DetourOutcome)>>,
    /// The maps of the turned object being computed.
    pub(super) turned_job: Option<OneShot<super::state::TurnedMaps>>,
    pub(super) status: Option<Status>,
    /// The path fields of the top bar.
    pub controls: controls::ControlsState,
    /// Undo and redo of layout edits.
    pub(super) history: super::files::History,
    /// The name, layout and speeds last opened or saved (the modified marker compares).
    pub(super) saved: Option<(String, super::files::EditState)>,
    /// The file browser, while open.
    pub browser: Option<super::files::Browser>,
    /// A save that waits for "overwrite?" to be answered.
    pub confirm_overwrite: Option<std::path::PathBuf>,
    /// The window title last sent.
    pub(super) title: String,
}

impl Explorer {
    /// The explorer on `preset`, nothing swept yet.
    pub fn new(preset: Preset, backend: SharedBackend) -> Self {
        let controls = controls::ControlsState::for_preset(&preset);
        let mut explorer = Self {
            view: View::Dashboard,
            state: ViewState::new(preset),
            show_controls: true,
            backend,
            job: None,
            compare_jobs: Vec::new(),
            export_job: None,
            detour_job: None,
            turned_job: None,
            status: None,
            controls,
            history: Default::default(),
            saved: None,
            browser: None,
            confirm_overwrite: None,
            title: String::new(),
        };
        explorer.mark_saved();
        explorer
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
        self.history.clear();
        self.mark_saved();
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
            || self.turned_job.is_some()
    }

    /// Starts a sweep of the current preset (as edited) in the background.
    pub fn start_sweep(&mut self, ctx: &egui::Context) {
        self.abandon_sweep();
        match self
            .state
            .preset
            .sweep_schedule(self.state.preset.equilibrium)
        {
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
                self.job = Some(start_sweep(plan, self.backend.clone(), move || {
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
    pub(super) fn abandon_sweep(&mut self) {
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
        let job = match own.sweep_schedule(own.equilibrium) {
            Ok(plan) => {
                let ctx = ctx.clone();
                if let Some(pane) = self.state.compare.last_mut() {
                    pane.state = SweepState::Running {
                        done: 0,
                        total: plan.total_solves(),
                    };
                }
                Some(start_sweep(plan, self.backend.clone(), move || {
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
        let ctx = ctx.clone();
        self.detour_job = Some(OneShot::start(
            0,
            move || ctx.request_repaint(),
            move |_| {
                let backend = backend.get()?;
                let plan = preset.sweep_schedule(preset.equilibrium)?;
                let detours = crate::engine::detours_for(&plan, &backend, &result, &preset.detour)?;
                Ok((index, detours))
            },
        ));
    }

    /// Starts the maps of the turned object when a coverage or detour view needs them
    /// (the object turned from its preset pose, contacts that move): the preset's own
    /// setup with the contacts re-found at that orientation, swept like any setup.
    pub fn ensure_turned_maps(&mut self, ctx: &egui::Context) {
        let wanted = matches!(
            self.view,
            View::Coverage | View::Map | View::Detours | View::Dashboard | View::Energy
        );
        if !wanted
            || !self.state.is_turned()
            || self.turned_job.is_some()
            || self.state.current_turned_maps().is_some()
            || self.state.turned_error.is_some()
        {
            return;
        }
        let preset = self.state.preset.clone();
        let orientation = self.state.orientation();
        let backend = self.backend.clone();
        let ctx = ctx.clone();
        self.turned_job = Some(OneShot::start(
            0,
            move || ctx.request_repaint(),
            move |_| {
                let backend = backend.get()?;
                let (result, detours) =
                    crate::engine::sweep_turned(&preset, orientation, &backend)?;
                Ok(super::state::TurnedMaps {
                    orientation,
                    result: Arc::new(result),
                    detours: Arc::new(detours),
                })
            },
        ));
    }

    /// Blocks until every background job has ended, applying their results (used by the
    /// headless renderer and tests; the window polls instead).
    pub fn wait_for_jobs(&mut self) {
        let ctx = egui::Context::default();
        loop {
            self.poll_jobs();
            self.ensure_detours(&ctx);
            self.ensure_turned_maps(&ctx);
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
                    JobEvent::Event(result) => push_result(&mut self.state, *result),
                    JobEvent::Finished(outcome) => {
                        self.state.sweep_state = match outcome {
                            Ok(crate::engine::SweepStatus::Completed { seconds }) => {
                                SweepState::Completed {
                                    seconds,
                                    backend_name: self
                                        .backend
                                        .get()
                                        .map(|b| b.name())
                                        .unwrap_or_default(),
                                    backend: self
                                        .backend
                                        .get()
                                        .map(|b| b.adapter())
                                        .unwrap_or_default(),
                                }
                            }
                            Ok(crate::engine::SweepStatus::Cancelled) => SweepState::Cancelled,
                            Err(error) => SweepState::Failed(crate::error_chain(&*error)),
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
                    JobEvent::Event(result) => pane.result = Some(Arc::new(*result)),
                    JobEvent::Finished(Ok(_)) => {
                        pane.state = SweepState::Completed {
                            seconds: 0.0,
                            backend_name: "",
                            backend: String::new(),
                        }
                    }
                    JobEvent::Finished(Err(error)) => {
                        pane.state = SweepState::Failed(crate::error_chain(&*error))
                    }
                }
            }
            if job.is_finished() {
                *slot = None;
            }
        }
        match OneShot::take_outcome(&mut self.detour_job) {
            Some(Ok((index, outcome))) => self.state.detours = Some((index, Arc::new(outcome))),
            Some(Err(error)) => self.state.detour_error = Some(crate::error_chain(&*error)),
            None => {}
        }
        match OneShot::take_outcome(&mut self.turned_job) {
            Some(Ok(maps)) => {
                self.state.turned_maps = Some(maps);
                self.state.turned_error = None;
            }
            Some(Err(error)) => self.state.turned_error = Some(crate::error_chain(&*error)),
            None => {}
        }
        match OneShot::take_outcome(&mut self.export_job) {
            Some(Ok(text)) => self.set_info(text),
            Some(Err(error)) => self.set_error(crate::error_chain(&*error)),
            None => {}
        }
    }

    pub(super) fn set_error(&mut self, text: String) {
        self.status = Some(Status { text, error: true });
    }

    pub(super) fn set_info(&mut self, text: String) {
        self.status = Some(Status { text, error: false });
    }

    /// Draws the whole explorer into `ui` (the window's root, or a headless frame).
    pub fn ui(&mut self, ui: &mut Ui) {
        self.poll_jobs();
        self.ensure_detours(ui.ctx());
        self.ensure_turned_maps(ui.ctx());
        apply_style(ui.ctx());
        self.shortcuts(ui.ctx());
        let before = self.edit_state();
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
        // Layout edits of this frame (controls, contact drags) are one undo step per press.
        let pointer_down = ui.input(|i| i.pointer.any_down());
        if before.layout != self.state.preset.layout {
            self.history.record(before, pointer_down);
        } else if !pointer_down {
            self.history.release();
        }
        self.file_windows(ui.ctx());
        let title = format!(
            "ringsweep — {}{}",
            self.state.preset.name,
            if self.modified() { " (modified)" } else { "" }
        );
        if title != self.title {
            ui.ctx()
                .send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
        if self.is_busy() {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(50));
        }
    }

    pub(super) fn after_edit(&mut self, outcome: Result<bool, ExplorerError>) {
        match outcome {
            Ok(true) => {
                if !self.state.results.is_empty() {
                    self.state.results_stale = true;
                }
            }
            Ok(false) => {}
            Err(error) => self.set_error(crate::error_chain(&error)),
        }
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
    let own = is_own_setup(&state.preset.layout, &result.setup);
    if own {
        state.selected_setup = results.len();
    }
    results.push(Arc::new(result));
}

/// Whether `setup` has `layout`'s own ring tilts and contact directions.
pub(super) fn is_own_setup(
    layout: &crate::model::Layout,
    setup: &crate::sweep::setup::Setup,
) -> bool {
    setup
        .tilt_deg
        .iter()
        .copied()
        .eq(layout.rings.iter().map(|r| r.tilt_deg))
        && setup
            .directions
            .iter()
            .copied()
            .eq(layout.rings.iter().map(|r| r.direction))
}
