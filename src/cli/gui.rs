//! `ringsweep gui`: the explorer in a desktop window (eframe, wgpu renderer), and what
//! `ringsweep` with no arguments does: the window when a display exists, otherwise the
//! default preset's sweep with its figures written to ./ringsweep-out/.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;

use ringsweep::preset::Preset;
use ringsweep::ui::headless::{HeadlessRenderer, PngText, render_view, write_png_with_text};
use ringsweep::ui::jobs::SharedBackend;
use ringsweep::ui::state::SweepState;
use ringsweep::ui::window::{WindowOptions, run_window};
use ringsweep::ui::{Explorer, Startup, View, export_results};

use super::render::{parse_size, parse_startup_speeds};

/// The preset the explorer opens with when none is given.
pub const DEFAULT_PRESET: &str = "three-rings-tilt-sweep";

/// Arguments of `ringsweep gui`.
#[derive(Debug, Args)]
pub struct GuiArgs {
    /// Presets (files or bundled names). The first is explored; with two or more, the
    /// Compare view shows them side by side.
    presets: Vec<String>,
    /// The view shown first (default: dashboard, or compare with two or more presets).
    #[arg(long, value_parser = View::ALL.map(View::name))]
    view: Option<String>,
    /// Window size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "1600x1000")]
    size: String,
    /// Do not start the preset's sweep at once.
    #[arg(long)]
    no_sweep: bool,
    /// Belt speeds (mm/s), one per ring, comma separated; default: the explorer's own.
    #[arg(long)]
    speeds: Option<String>,
}

/// Environment variable naming a file that the window writes once it has shown its
/// finished state (sweep done) for a few frames: tests and screenshot scripts wait for it
/// before they take a picture. Works for `ringsweep gui` and for plain `ringsweep`.
pub const READY_FILE_ENV: &str = "RINGSWEEP_READY_FILE";

fn ready_file() -> Option<PathBuf> {
    std::env::var_os(READY_FILE_ENV)
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
}

/// Runs `ringsweep gui`.
pub fn run(args: &GuiArgs) -> anyhow::Result<()> {
    let names: Vec<String> = if args.presets.is_empty() {
        vec![DEFAULT_PRESET.to_owned()]
    } else {
        args.presets.clone()
    };
    let view = match &args.view {
        Some(name) => View::from_name(name).context("--view")?,
        None => View::first_for(names.len()),
    };
    let size_px = parse_size(&args.size).context("--size")?;
    let presets = names
        .iter()
        .map(|n| Preset::resolve(n))
        .collect::<Result<Vec<_>, _>>()?;
    let speeds_mm_s = parse_startup_speeds(args.speeds.as_deref(), &presets[0])?;
    let startup = Startup {
        presets,
        view,
        sweep: !args.no_sweep,
        speeds_mm_s,
    };
    run_window(
        startup,
        WindowOptions {
            size_px,
            ready_file: ready_file(),
        },
    )?;
    Ok(())
}

/// Whether a window can be opened (an X11 display is named; ringsweep's window is X11).
pub fn display_available() -> bool {
    std::env::var_os("DISPLAY").is_some_and(|d| !d.is_empty())
}

/// `ringsweep` with no arguments.
pub fn run_default() -> anyhow::Result<()> {
    let startup = default_startup()?;
    if display_available() {
        let options = WindowOptions {
            size_px: [1600, 1000],
            ready_file: ready_file(),
        };
        match run_window(startup.clone(), options) {
            Ok(()) => return Ok(()),
            Err(error) => note!("{error}\nno window: writing figures instead"),
        }
    } else {
        note!("no display (DISPLAY is not set): writing the explorer's figures instead");
    }
    headless_default(&startup)
}

fn default_startup() -> anyhow::Result<Startup> {
    Ok(Startup {
        presets: vec![Preset::bundled(DEFAULT_PRESET)?],
        view: View::Dashboard,
        sweep: true,
        speeds_mm_s: None,
    })
}

/// The default preset's sweep and figures into ./ringsweep-out/.
fn headless_default(startup: &Startup) -> anyhow::Result<()> {
    let preset = startup.presets[0].clone();
    let out = PathBuf::from("ringsweep-out");
    note!("sweeping {} (its [sweep] table) …", preset.name);
    let mut explorer = Explorer::new(preset.clone(), SharedBackend::default());
    explorer.start_and_wait(startup);
    if let SweepState::Failed(error) = &explorer.state.sweep_state {
        bail!("the sweep of {} failed: {error}", preset.name);
    }
    let results = export_results(&explorer.state, &out)?;
    let mut renderer = HeadlessRenderer::new()?;
    let mut written = Vec::new();
    for view in [
        View::Dashboard,
        View::Scene,
        View::Coverage,
        View::Map,
        View::Plots,
    ] {
        let path = out.join(format!("{}-{}.png", preset.output_name(), view.name()));
        let image = render_view(&mut renderer, &mut explorer.state, view, [1600, 1000], 1.0)?;
        let text = PngText::new(&format!("ringsweep {} view, {}", view.name(), preset.name))
            .with_preset(&preset.text);
        write_png_with_text(&image, &path, &text)?;
        written.push(path);
    }
    outln!("{results}");
    outln!("figures (1600 x 1000 px):");
    for path in written {
        outln!("  {}", path.display());
    }
    outln!(
        "open the explorer on a desktop with `ringsweep gui` (or run `ringsweep` where a display exists)"
    );
    Ok(())
}
