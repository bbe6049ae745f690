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
        self.set_info(format!("exporting {} …", path.display()));
        self.export_job = Some(OneShot::start(
            0,
            || {},
            move |_| {
                headless::render_view_png(&mut state, view, [1600, 1000], &path)?;
                Ok(format!("wrote {} (1600 × 1000 px)", path.display()))
            },
        ));
    }
}

/// Writes the results of the latest sweep as a sweep output folder (summary.csv,
/// summary.json, coverage.npy, manifest.json) under `dir`.
pub fn export_results(state: &ViewState, dir: &std::path::Path) -> Result<String, ExplorerError> {
    if state.results.is_empty() {
        return Err(ExplorerError::NothingToExport);
    }
    let out = dir.join(format!("{}-results", state.preset.output_name()));
    let pixels = crate::healpix::pixel_count(state.nside()) as usize;
    let twist = matches!(state.preset.motion, crate::model::Motion::Twist(_));
    let preset = &state.preset;
    let plan = preset
        .sweep_schedule(preset.equilibrium)
        .map_err(|source| ExplorerError::Schedule {
            name: preset.name.clone(),
            source: Box::new(source),
        })?;
    let setups = state.results.len() as u64;
    let mut writer = crate::output::SweepWriter::create(
        &out,
        setups,
        &preset.labels,
        pixels,
        None,
        twist,
        false,
    )?
    .with_figures(figures::setup_figure_writer(1.0, &preset.text));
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
            return Err(error.into());
        }
    }
    let (complete, backend, adapter, wall_time_s) = match &state.sweep_state {
        SweepState::Completed {
            seconds,
            backend_name,
            backend,
        } => (true, backend_name.to_string(), backend.clone(), *seconds),
        _ => (false, String::new(), String::new(), 0.0),
    };
    // The layout as edited: its hash is that of the TOML that Save would write.
    let preset_hash = match crate::preset::writer::to_toml(preset) {
        Ok(text) => crate::hash::fnv1a64_hex(text.as_bytes()),
        Err(_) => crate::hash::fnv1a64_hex(preset.text.as_bytes()),
    };
    let solves_run = state
        .results
        .iter()
        .map(|r| u64::from(r.metrics.refinement.speed_samples_used))
        .sum();
    let mut manifest = crate::output::Manifest::new(
        preset,
        preset_hash,
        &plan,
        crate::output::SweepRun {
            backend,
            adapter,
            setups_total: plan.setup_count(),
            shard: None,
            wall_time_s,
            solves_run,
        },
    );
    // This folder holds the setups the explorer has (all of them once the sweep is done).
    manifest.setups = setups;
    for npy in [
        &mut manifest.coverage_npy,
        &mut manifest.coverage_unambiguous_npy,
        &mut manifest.energy_npy,
    ] {
        npy.shape[0] = setups;
    }
    manifest.export = Some(crate::output::ExportInfo {
        complete,
        exported_by: "ringsweep gui",
        maps_dropped,
        maps_dropped_meaning: format!(
            "the explorer keeps the maps of the first {MAX_SETUP_MAPS} setups only: the .npy rows of the {maps_dropped} later setup(s) are NaN (not kept, not 'not reached'); run `ringsweep sweep` for every map"
        ),
    });
    writer.finish(&manifest.to_json())?;
    Ok(format!(
        "wrote {} setup(s) to {}",
        state.results.len(),
        out.display()
    ))
}
