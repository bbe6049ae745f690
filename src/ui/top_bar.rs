//! The explorer's top bar (files, exports, views, sweep progress), status line and
//! comparison bar.

use super::views::*;
use super::*;

impl Explorer {
    pub(super) fn top_bar_ui(&mut self, ui: &mut Ui) {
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
                .labelled_by(label.id)
                .on_hover_text(
                    "Open one of the bundled presets (the layout edits are left behind)",
                );
            if let Some(name) = chosen {
                match Preset::bundled(name) {
                    Ok(preset) => self.load_preset(preset),
                    Err(error) => self.set_error(error.to_string()),
                }
            }
            let label = ui.label("file:");
            ui.add(egui::TextEdit::singleline(&mut self.controls.path).desired_width(200.0))
                .labelled_by(label.id)
                .on_hover_text("The preset file that Open reads and Save writes");
            if self.modified() {
                ui.label("(modified)").on_hover_text(
                    "The layout, belt speeds or name differ from the file opened or last saved",
                );
            }
            if ui
                .button("Open")
                .on_hover_text("Open the preset file named in the field")
                .clicked()
            {
                let path = std::path::PathBuf::from(self.controls.path.trim());
                self.open_preset_file(&path);
            }
            if ui
                .button("Browse…")
                .on_hover_text("Pick a preset file to open (Ctrl+O)")
                .clicked()
            {
                self.browse(super::files::BrowsePurpose::OpenPreset);
            }
            if ui
                .button("Save")
                .on_hover_text(
                    "Save the preset as edited, with the belt speeds, to the file in the \
                     field (Ctrl+S); asks before replacing another file",
                )
                .clicked()
            {
                let path = std::path::PathBuf::from(self.controls.path.trim());
                self.save(path);
            }
            if ui
                .button("Save as…")
                .on_hover_text("Pick where to save the preset (Ctrl+Shift+S)")
                .clicked()
            {
                self.browse(super::files::BrowsePurpose::SavePreset);
            }
            if ui
                .add_enabled(self.history.can_undo(), egui::Button::new("Undo"))
                .on_hover_text("Undo the last layout edit (Ctrl+Z)")
                .clicked()
            {
                self.undo();
            }
            if ui
                .add_enabled(self.history.can_redo(), egui::Button::new("Redo"))
                .on_hover_text("Redo (Ctrl+Shift+Z or Ctrl+Y)")
                .clicked()
            {
                self.redo();
            }
            if ui
                .button("Open results…")
                .on_hover_text(
                    "Browse a sweep result folder (summary.json, manifest.json, coverage.npy) \
                     without running the sweep again",
                )
                .clicked()
            {
                self.browse(super::files::BrowsePurpose::OpenResults);
            }
            ui.separator();
            let export_tip = format!(
                "Exports go into {} (Export PNG: the current view as a figure; Export \
                 CSV/JSON: the sweep's result folder)",
                self.controls.export_dir
            );
            if ui
                .button("Export folder…")
                .on_hover_text(&export_tip)
                .clicked()
            {
                self.browse(super::files::BrowsePurpose::ExportFolder);
            }
            if ui
                .button("Export PNG")
                .on_hover_text("Write the current view as a PNG figure")
                .clicked()
            {
                self.export_png();
            }
            if ui
                .button("Export CSV/JSON")
                .on_hover_text(
                    "Write the sweep's summary (CSV and JSON), maps (.npy) and manifest of the \
                     edited layout",
                )
                .clicked()
            {
                match export_results(&self.state, std::path::Path::new(&self.controls.export_dir)) {
                    Ok(text) => self.set_info(text),
                    Err(error) => self.set_error(crate::error_chain(&error)),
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
                ui.selectable_value(&mut self.view, view, view.tab_label())
                    .on_hover_text(view.explanation());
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
                    if ui
                        .button("Cancel")
                        .on_hover_text("Stop the sweep; the setups already in are kept")
                        .clicked()
                    {
                        self.cancel_sweep();
                    }
                }
                SweepState::Cancelling => {
                    ui.spinner();
                    ui.label("cancelling after the current chunk …");
                }
                _ => {
                    if ui
                        .button("Run sweep")
                        .on_hover_text(
                            "Sweep the preset as edited: every setup of [sweep] over its speed \
                             samples, on the GPU where one opens",
                        )
                        .clicked()
                    {
                        self.start_sweep(ui.ctx());
                    }
                }
            }
        });
        ui.add_space(2.0);
    }

    pub(super) fn status_line_ui(&mut self, ui: &mut Ui) {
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

    pub(super) fn compare_bar_ui(&mut self, ui: &mut Ui) {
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
                .labelled_by(label.id)
                .on_hover_text("Add a bundled preset to the comparison (its own setup is swept)");
            if let Some(name) = chosen {
                match Preset::bundled(name) {
                    Ok(preset) => self.add_compare(preset, ui.ctx()),
                    Err(error) => self.set_error(error.to_string()),
                }
            }
            if ui
                .button("Add the current preset")
                .on_hover_text("Compare the preset as edited with the others (its own setup)")
                .clicked()
            {
                let preset = self.state.preset.clone();
                self.add_compare(preset, ui.ctx());
            }
            if !self.state.compare.is_empty()
                && ui
                    .button("Clear")
                    .on_hover_text("Remove every preset from the comparison")
                    .clicked()
            {
                self.state.compare.clear();
                for job in self.compare_jobs.drain(..).flatten() {
                    job.cancel();
                }
            }
        });
    }
}
