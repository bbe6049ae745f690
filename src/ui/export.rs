//! Exports from the explorer: the current view as a PNG figure, the results as a sweep
//! output folder.

use super::*;

impl Explorer {
    pub(super) fn export_png(&mut self) {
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
