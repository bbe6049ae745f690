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
                    Err(error) => self.set_error(crate::error_chain(&error)),
                }
            }
            ui.separator();
            if ui.button("Export PNG").clicked() {
                self.export_png();
            }
            if ui.button("Export CSV/JSON").clicked() {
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
}
