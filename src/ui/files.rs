//! Files and edits in the explorer: undo and redo of layout edits, the modified marker,
//! saving (the belt speeds go into the preset; overwriting another file asks first), the
//! file browser for opening and saving presets and opening sweep result folders, and the
//! keyboard shortcuts (Ctrl+O, Ctrl+S, Ctrl+Shift+S, Ctrl+Z, Ctrl+Shift+Z or Ctrl+Y).
//!
//! The browser is drawn by egui itself rather than the desktop's native dialog: it works
//! the same in the window, under Xvfb and in the kittest tests, and needs no GTK or
//! desktop portal (a native dialog would add either to every build and CI machine).

use std::path::{Path, PathBuf};

use egui::{Key, KeyboardShortcut, Modifiers};

use super::app::Explorer;
use crate::model::Layout;
use crate::preset::Preset;

/// One state of the edited layout and belt speeds (what undo returns to).
#[derive(Clone, Debug, PartialEq)]
pub struct EditState {
    /// The layout.
    pub layout: Layout,
    /// The belt speeds (mm/s).
    pub speeds_mm_s: Vec<f64>,
}

/// Undo and redo stacks of layout edits. A drag that edits the layout continuously
/// (a slider, a contact dot) is one step.
#[derive(Clone, Debug, Default)]
pub struct History {
    undo: Vec<EditState>,
    redo: Vec<EditState>,
    /// The pointer has been held down since the last recorded step.
    in_press: bool,
}

/// Steps kept for undo.
const HISTORY_STEPS: usize = 200;

impl History {
    /// Records that the layout changed from `before`; `pointer_down`: the change came
    /// from a press still held (later changes of the same press join this step).
    pub fn record(&mut self, before: EditState, pointer_down: bool) {
        if !(pointer_down && self.in_press) {
            self.undo.push(before);
            if self.undo.len() > HISTORY_STEPS {
                self.undo.remove(0);
            }
            self.redo.clear();
        }
        self.in_press = pointer_down;
    }

    /// The pointer is up: the next change is a new step.
    pub fn release(&mut self) {
        self.in_press = false;
    }

    /// The state to go back to from `now`, if any (`now` goes onto the redo stack).
    pub fn undo(&mut self, now: EditState) -> Option<EditState> {
        let back = self.undo.pop()?;
        self.redo.push(now);
        Some(back)
    }

    /// The state to go forward to from `now`, if any.
    pub fn redo(&mut self, now: EditState) -> Option<EditState> {
        let forward = self.redo.pop()?;
        self.undo.push(now);
        Some(forward)
    }

    /// Whether there is something to undo.
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    /// Whether there is something to redo.
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// Forgets every step (another preset was opened).
    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

/// What the file browser is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BrowsePurpose {
    /// Open a preset file (.toml).
    OpenPreset,
    /// Save the preset to a file (.toml).
    SavePreset,
    /// Open a sweep result folder (summary.json, manifest.json, coverage.npy).
    OpenResults,
    /// Choose the folder that Export PNG and Export CSV/JSON write into.
    ExportFolder,
}

impl BrowsePurpose {
    fn title(self) -> &'static str {
        match self {
            Self::OpenPreset => "Open a preset",
            Self::SavePreset => "Save the preset as",
            Self::OpenResults => "Open a sweep result folder",
            Self::ExportFolder => "Export into this folder",
        }
    }

    fn action(self) -> &'static str {
        match self {
            Self::OpenPreset => "Open file",
            Self::OpenResults => "Open folder",
            Self::SavePreset => "Save file",
            Self::ExportFolder => "Export here",
        }
    }
}

/// The file browser's state while it is open.
#[derive(Clone, Debug)]
pub struct Browser {
    /// What it is for.
    pub purpose: BrowsePurpose,
    /// The folder shown.
    pub dir: PathBuf,
    /// The file name typed or picked (presets), empty for result folders.
    pub name: String,
    /// Why the folder cannot be listed, if it cannot.
    pub error: Option<String>,
}

/// What the browser ended with this frame.
enum Browsed {
    Open,
    Cancelled,
    Chosen(PathBuf),
}

impl Browser {
    /// A browser for `purpose` starting at `start` (a file: its folder, with its name).
    pub fn new(purpose: BrowsePurpose, start: &Path) -> Self {
        let (dir, name) = if start.is_dir() {
            (start.to_path_buf(), String::new())
        } else {
            let dir = start
                .parent()
                .filter(|p| !p.as_os_str().is_empty() && p.is_dir())
                .map(Path::to_path_buf)
                .or_else(|| std::env::current_dir().ok())
                .unwrap_or_else(|| PathBuf::from("."));
            let name = start
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            (dir, name)
        };
        let name = if matches!(
            purpose,
            BrowsePurpose::OpenResults | BrowsePurpose::ExportFolder
        ) {
            String::new()
        } else {
            name
        };
        Self {
            purpose,
            dir,
            name,
            error: None,
        }
    }

    /// The folder's entries: sub-folders, then the files that fit the purpose (names).
    fn entries(&mut self) -> (Vec<String>, Vec<String>) {
        let read = match std::fs::read_dir(&self.dir) {
            Ok(read) => read,
            Err(error) => {
                self.error = Some(format!("{}: {error}", self.dir.display()));
                return (Vec::new(), Vec::new());
            }
        };
        let mut dirs = Vec::new();
        let mut files = Vec::new();
        for entry in read.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            let path = entry.path();
            if path.is_dir() {
                dirs.push(name);
            } else if matches!(
                self.purpose,
                BrowsePurpose::OpenPreset | BrowsePurpose::SavePreset
            ) && name.ends_with(".toml")
            {
                files.push(name);
            }
        }
        dirs.sort();
        files.sort();
        (dirs, files)
    }

    /// Whether the folder shown is a sweep result folder.
    fn is_result_folder(&self) -> bool {
        self.dir.join("summary.json").is_file() && self.dir.join("manifest.json").is_file()
    }

    fn ui(&mut self, ctx: &egui::Context) -> Browsed {
        let mut outcome = Browsed::Open;
        let (dirs, files) = self.entries();
        let modal = egui::Modal::new(egui::Id::unique("ringsweep-file-browser")).show(ctx, |ui| {
            ui.set_width(560.0);
            ui.heading(self.purpose.title());
            ui.horizontal(|ui| {
                if ui
                    .button("Up")
                    .on_hover_text("The folder above this one")
                    .clicked()
                    && let Some(parent) = self.dir.parent()
                {
                    self.dir = parent.to_path_buf();
                    self.error = None;
                }
                ui.label(self.dir.display().to_string());
            });
            if let Some(error) = &self.error {
                ui.colored_label(egui::Color32::from_rgb(180, 20, 20), error);
            }
            egui::ScrollArea::vertical()
                .max_height(320.0)
                .show(ui, |ui| {
                    for dir in &dirs {
                        if ui.selectable_label(false, format!("{dir}/")).clicked() {
                            self.dir = self.dir.join(dir);
                            self.error = None;
                        }
                    }
                    for file in &files {
                        if ui.selectable_label(self.name == *file, file).clicked() {
                            self.name = file.clone();
                        }
                    }
                    if dirs.is_empty() && files.is_empty() {
                        ui.weak("(nothing here)");
                    }
                });
            ui.separator();
            let chosen = match self.purpose {
                BrowsePurpose::OpenResults => {
                    if self.is_result_folder() {
                        ui.label("This folder holds sweep results.");
                        Some(self.dir.clone())
                    } else {
                        ui.weak(
                            "Go into a folder that `ringsweep sweep --out` or Export CSV/JSON \
                             wrote (summary.json, manifest.json, coverage.npy).",
                        );
                        None
                    }
                }
                BrowsePurpose::ExportFolder => {
                    ui.label("Figures and result folders are written into the folder shown.");
                    Some(self.dir.clone())
                }
                BrowsePurpose::OpenPreset | BrowsePurpose::SavePreset => {
                    ui.horizontal(|ui| {
                        let label = ui.label("file name:");
                        ui.add(egui::TextEdit::singleline(&mut self.name).desired_width(360.0))
                            .labelled_by(label.id);
                    });
                    let name = self.name.trim();
                    (!name.is_empty()).then(|| {
                        let name = if name.ends_with(".toml") {
                            name.to_owned()
                        } else {
                            format!("{name}.toml")
                        };
                        self.dir.join(name)
                    })
                }
            };
            ui.horizontal(|ui| {
                if ui
                    .add_enabled(chosen.is_some(), egui::Button::new(self.purpose.action()))
                    .clicked()
                    && let Some(path) = chosen
                {
                    outcome = Browsed::Chosen(path);
                }
                if ui.button("Cancel").clicked() {
                    outcome = Browsed::Cancelled;
                }
            });
        });
        if modal.should_close() && matches!(outcome, Browsed::Open) {
            outcome = Browsed::Cancelled;
        }
        outcome
    }
}

impl Explorer {
    /// The layout and speeds now (what an edit is recorded from).
    pub(super) fn edit_state(&self) -> EditState {
        EditState {
            layout: self.state.preset.layout.clone(),
            speeds_mm_s: self.state.speeds_mm_s.clone(),
        }
    }

    /// Puts back an earlier (or later) layout and speeds; the sweep results are stale
    /// unless they describe that layout.
    fn restore(&mut self, edit: EditState) {
        self.state.preset.layout = edit.layout;
        self.state.speeds_mm_s = edit.speeds_mm_s;
        self.state.detours = None;
        self.state.plan = None;
        self.state.command = None;
        self.state.resolve();
        self.state.results_stale = self
            .state
            .selected()
            .is_some_and(|r| r.setup.layout != self.state.preset.layout);
    }

    /// Undoes the last layout edit; false when there is none.
    pub fn undo(&mut self) -> bool {
        let now = self.edit_state();
        let back = self.history.undo(now);
        self.step_to(back, "undone")
    }

    /// Redoes the last undone edit; false when there is none.
    pub fn redo(&mut self) -> bool {
        let now = self.edit_state();
        let forward = self.history.redo(now);
        self.step_to(forward, "redone")
    }

    /// Restores `edit` (from undo or redo) and says so; false when there is none.
    fn step_to(&mut self, edit: Option<EditState>, done: &str) -> bool {
        let Some(edit) = edit else { return false };
        self.restore(edit);
        self.set_info(done.to_owned());
        true
    }

    /// Whether the layout, speeds or name differ from what was last opened or saved.
    pub fn modified(&self) -> bool {
        self.saved.as_ref() != Some(&self.saved_state())
    }

    fn saved_state(&self) -> (String, EditState) {
        (self.state.preset.name.clone(), self.edit_state())
    }

    /// Marks the current state as the one on disk (after opening or saving).
    pub(super) fn mark_saved(&mut self) {
        self.saved = Some(self.saved_state());
    }

    /// The file the preset was opened from or last saved to (none for bundled presets).
    pub fn current_file(&self) -> Option<PathBuf> {
        let origin = &self.state.preset.origin;
        (!origin.starts_with("bundled:")).then(|| PathBuf::from(origin))
    }

    /// Saves to `path`: asks first when that is another existing file than the preset's
    /// own; otherwise writes it (see [`Explorer::save_now`]).
    pub fn save(&mut self, path: PathBuf) {
        let own = self.current_file().is_some_and(|f| same_file(&f, &path));
        if path.exists() && !own {
            self.confirm_overwrite = Some(path);
        } else {
            self.save_now(&path);
        }
    }

    /// Writes the preset, as edited and with the current belt speeds, to `path`. An
    /// edited preset takes the file's name, and its description says what it was edited
    /// from.
    pub fn save_now(&mut self, path: &Path) {
        let mut preset = self.state.preset.clone();
        preset.start_speeds_mm_s = self.state.speeds_mm_s.iter().map(|&s| Some(s)).collect();
        let edited = self.modified();
        if edited && let Some(stem) = path.file_stem() {
            let stem = stem.to_string_lossy().into_owned();
            if stem != preset.name {
                let note = format!(" (edited in ringsweep from {})", preset.name);
                if !preset.description.contains(&note) {
                    preset.description.push_str(&note);
                }
                preset.name = stem;
            }
        }
        match crate::output::save_preset(&preset, path) {
            Ok(()) => {
                preset.origin = path.display().to_string();
                preset.text = crate::preset::writer::to_toml(&preset).unwrap_or(preset.text);
                self.state.preset = preset;
                self.controls.path = path.display().to_string();
                self.mark_saved();
                self.set_info(format!("saved {}", path.display()));
            }
            Err(error) => self.set_error(crate::error_chain(&error)),
        }
    }

    /// Opens the preset file at `path`, or says why not (the current preset stays).
    pub fn open_preset_file(&mut self, path: &Path) {
        match Preset::load(path) {
            Ok(preset) => {
                let origin = preset.origin.clone();
                self.load_preset(preset);
                self.set_info(format!("opened {origin}"));
            }
            Err(error) => self.set_error(error.to_string()),
        }
    }

    /// Opens the sweep result folder `dir` to browse it: its preset, every setup's metrics
    /// and maps, as the sweep left them (nothing is re-run).
    pub fn open_results(&mut self, dir: &Path) {
        match crate::result_folder::read_result_folder(dir) {
            Ok(folder) => {
                let setups = folder.results.len();
                self.load_preset(folder.preset);
                // The setup with the preset's own tilts and directions first, as after a
                // sweep (the layout of the one shown goes to the rings panel).
                let own = folder
                    .results
                    .iter()
                    .position(|r| super::app::is_own_setup(&self.state.preset.layout, &r.setup))
                    .unwrap_or(0);
                self.state.results = std::sync::Arc::new(
                    folder
                        .results
                        .into_iter()
                        .map(std::sync::Arc::new)
                        .collect(),
                );
                self.state.sweep_state = super::state::SweepState::Completed {
                    seconds: folder.wall_time_s,
                    backend_name: "file",
                    backend: format!("read from {}", dir.display()),
                };
                self.state.select_setup(own);
                self.mark_saved();
                self.set_info(format!(
                    "opened {setups} setup(s) from {} (browsing: Run sweep to command axes or plan detours)",
                    dir.display()
                ));
            }
            Err(error) => self.set_error(crate::error_chain(&error)),
        }
    }

    /// Opens the file browser for `purpose`, starting at the path field's folder.
    pub fn browse(&mut self, purpose: BrowsePurpose) {
        let folder = matches!(
            purpose,
            BrowsePurpose::OpenResults | BrowsePurpose::ExportFolder
        );
        let start = if folder {
            PathBuf::from(&self.controls.export_dir)
        } else {
            PathBuf::from(self.controls.path.trim())
        };
        let start = if folder && !start.is_dir() {
            std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."))
        } else {
            start
        };
        self.browser = Some(Browser::new(purpose, &start));
    }

    /// The keyboard shortcuts (not while a text field has the keyboard).
    pub(super) fn shortcuts(&mut self, ctx: &egui::Context) {
        if ctx.egui_wants_keyboard_input() || self.browser.is_some() {
            return;
        }
        let command = |key| KeyboardShortcut::new(Modifiers::COMMAND, key);
        let command_shift = |key| KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, key);
        let pressed = |shortcut: KeyboardShortcut| ctx.input_mut(|i| i.consume_shortcut(&shortcut));
        // The most specific first: Ctrl+Shift+Z before Ctrl+Z.
        if pressed(command_shift(Key::Z)) || pressed(command(Key::Y)) {
            self.redo();
        } else if pressed(command(Key::Z)) {
            self.undo();
        }
        if pressed(command_shift(Key::S)) {
            self.browse(BrowsePurpose::SavePreset);
        } else if pressed(command(Key::S)) {
            match self.current_file() {
                Some(path) => self.save(path),
                None => self.browse(BrowsePurpose::SavePreset),
            }
        }
        if pressed(command(Key::O)) {
            self.browse(BrowsePurpose::OpenPreset);
        }
    }

    /// The file browser and the overwrite question, when open.
    pub(super) fn file_windows(&mut self, ctx: &egui::Context) {
        if let Some(browser) = &mut self.browser {
            let purpose = browser.purpose;
            match browser.ui(ctx) {
                Browsed::Open => {}
                Browsed::Cancelled => self.browser = None,
                Browsed::Chosen(path) => {
                    self.browser = None;
                    match purpose {
                        BrowsePurpose::OpenPreset => {
                            self.controls.path = path.display().to_string();
                            self.open_preset_file(&path);
                        }
                        BrowsePurpose::SavePreset => self.save(path),
                        BrowsePurpose::OpenResults => self.open_results(&path),
                        BrowsePurpose::ExportFolder => {
                            self.controls.export_dir = path.display().to_string();
                            self.set_info(format!("exports go into {}", path.display()));
                        }
                    }
                }
            }
        }
        if let Some(path) = self.confirm_overwrite.clone() {
            let mut answer = None;
            egui::Modal::new(egui::Id::unique("ringsweep-overwrite")).show(ctx, |ui| {
                ui.heading("Overwrite?");
                ui.label(format!(
                    "{} exists and is not this preset's file. Replace it?",
                    path.display()
                ));
                ui.horizontal(|ui| {
                    if ui.button("Overwrite").clicked() {
                        answer = Some(true);
                    }
                    if ui.button("Cancel").clicked() {
                        answer = Some(false);
                    }
                });
            });
            match answer {
                Some(true) => {
                    self.confirm_overwrite = None;
                    self.save_now(&path);
                }
                Some(false) => {
                    self.confirm_overwrite = None;
                    self.set_info(format!("not saved: {} kept", path.display()));
                }
                None => {}
            }
        }
    }
}

/// Whether two paths name the same file (compared as written when either is missing).
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(tilt: f64) -> EditState {
        let mut layout = Preset::bundled("two-rings-sphere").unwrap().layout;
        layout.rings[0].tilt_deg = tilt;
        EditState {
            layout,
            speeds_mm_s: vec![1.0, 2.0],
        }
    }

    #[test]
    fn a_held_drag_is_one_step_and_redo_is_cleared_by_a_new_edit() {
        let mut history = History::default();
        // A drag through three values, then a separate edit.
        history.record(state(10.0), true);
        history.record(state(11.0), true);
        history.record(state(12.0), true);
        history.release();
        history.record(state(13.0), false);
        assert_eq!(history.undo(state(14.0)), Some(state(13.0)));
        assert_eq!(history.undo(state(13.0)), Some(state(10.0)));
        assert_eq!(history.undo(state(10.0)), None);
        assert_eq!(history.redo(state(10.0)), Some(state(13.0)));
        history.record(state(20.0), false);
        assert!(!history.can_redo());
    }
}
