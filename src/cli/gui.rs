//! `ringsweep gui`: the explorer in a desktop window (eframe, wgpu renderer), and what
//! `ringsweep` with no arguments does: the window when a display exists, otherwise the
//! default preset's sweep with its figures written to ./ringsweep-out/.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;

use ringsweep::preset::Preset;
use ringsweep::ui::jobs::SharedBackend;
use ringsweep::ui::{Explorer, View};

use super::render::{parse_size, prepare_explorer};

/// The preset the explorer opens with when none is given.
pub const DEFAULT_PRESET: &str = "three-rings-tilt-sweep";

/// Arguments of `ringsweep gui`.
#[derive(Debug, Args)]
pub struct GuiArgs {
    /// Presets (files or bundled names). The first is explored; with two or more, the
    /// Compare view shows them side by side.
    presets: Vec<String>,
    /// The view shown first.
    #[arg(long, default_value = "dashboard", value_parser = View::ALL.map(View::name))]
    view: String,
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

/// Frames the window draws with nothing pending before it reports ready.
const READY_FRAMES: u32 = 5;

struct App {
    explorer: Explorer,
    ready_file: Option<PathBuf>,
    idle_frames: u32,
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.explorer.ui(ui);
        if let Some(path) = &self.ready_file {
            if self.explorer.is_busy() {
                self.idle_frames = 0;
            } else {
                self.idle_frames += 1;
            }
            if self.idle_frames >= READY_FRAMES {
                if let Err(error) = std::fs::write(path, b"ready\n") {
                    eprintln!("error: cannot write {}: {error}", path.display());
                }
                self.ready_file = None;
            } else {
                ui.ctx().request_repaint();
            }
        }
    }
}

/// Runs `ringsweep gui`.
pub fn run(args: &GuiArgs) -> anyhow::Result<()> {
    let names: Vec<String> = if args.presets.is_empty() {
        vec![DEFAULT_PRESET.to_owned()]
    } else {
        args.presets.clone()
    };
    let view = View::from_name(&args.view).context("--view")?;
    let size = parse_size(&args.size).context("--size")?;
    let presets = names
        .iter()
        .map(|n| Preset::resolve(n))
        .collect::<Result<Vec<_>, _>>()?;
    open_window(
        presets,
        view,
        size,
        !args.no_sweep,
        args.speeds.as_deref(),
        ready_file(),
    )
}

fn open_window(
    presets: Vec<Preset>,
    view: View,
    size: [u32; 2],
    sweep: bool,
    speeds: Option<&str>,
    ready_file: Option<PathBuf>,
) -> anyhow::Result<()> {
    let title = format!("ringsweep — {}", presets[0].name);
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title(title)
            .with_inner_size([size[0] as f32, size[1] as f32])
            .with_position([0.0, 0.0]),
        // Same pixels as `ringsweep render`: no dithering noise.
        dithering: false,
        ..Default::default()
    };
    let speeds = speeds.map(str::to_owned);
    eframe::run_native(
        "ringsweep",
        options,
        Box::new(move |cc| {
            let mut explorer = Explorer::new(presets[0].clone(), SharedBackend::default());
            prepare_explorer(
                &mut explorer,
                &cc.egui_ctx,
                &presets,
                view,
                sweep,
                speeds.as_deref(),
            )
            .map_err(|e| -> Box<dyn std::error::Error + Send + Sync> { e.into() })?;
            Ok(Box::new(App {
                explorer,
                ready_file,
                idle_frames: 0,
            }))
        }),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the explorer window: {e}"))
}

/// Whether a window can be opened (an X11 display is named; ringsweep's window is X11).
pub fn display_available() -> bool {
    std::env::var_os("DISPLAY").is_some_and(|d| !d.is_empty())
}

/// `ringsweep` with no arguments.
pub fn run_default() -> anyhow::Result<()> {
    if display_available() {
        let preset = Preset::bundled(DEFAULT_PRESET)?;
        match open_window(
            vec![preset],
            View::Dashboard,
            [1600, 1000],
            true,
            None,
            ready_file(),
        ) {
            Ok(()) => return Ok(()),
            Err(error) => eprintln!("{error:#}\nno window: writing figures instead"),
        }
    } else {
        eprintln!("no display (DISPLAY is not set): writing the explorer's figures instead");
    }
    headless_default()
}

/// The default preset's sweep and figures into ./ringsweep-out/.
fn headless_default() -> anyhow::Result<()> {
    let preset = Preset::bundled(DEFAULT_PRESET)?;
    let out = PathBuf::from("ringsweep-out");
    eprintln!(
        "sweeping {} (its [sweep] table; about half a minute on a CPU adapter) …",
        preset.name
    );
    let ctx = egui::Context::default();
    let mut explorer = Explorer::new(preset.clone(), SharedBackend::default());
    prepare_explorer(
        &mut explorer,
        &ctx,
        std::slice::from_ref(&preset),
        View::Dashboard,
        true,
        None,
    )?;
    explorer.wait_for_jobs();
    if let ringsweep::ui::state::SweepState::Failed(error) = &explorer.state.sweep_state {
        bail!("the sweep of {} failed: {error}", preset.name);
    }
    let results =
        ringsweep::ui::export_results(&explorer.state, &out).map_err(anyhow::Error::msg)?;
    let mut renderer =
        ringsweep::ui::headless::HeadlessRenderer::new().map_err(anyhow::Error::msg)?;
    let mut written = Vec::new();
    for view in [
        View::Dashboard,
        View::Scene,
        View::Coverage,
        View::Map,
        View::Plots,
    ] {
        let path = out.join(format!("{}-{}.png", preset.name, view.name()));
        let image = ringsweep::ui::headless::render_view(
            &mut renderer,
            &mut explorer.state,
            view,
            [1600, 1000],
            1.0,
        )
        .map_err(anyhow::Error::msg)?;
        ringsweep::ui::headless::write_png(&image, &path).map_err(anyhow::Error::msg)?;
        written.push(path);
    }
    println!("{results}");
    println!("figures (1600 x 1000 px):");
    for path in written {
        println!("  {}", path.display());
    }
    println!(
        "open the explorer on a desktop with `ringsweep gui` (or run `ringsweep` where a display exists)"
    );
    Ok(())
}
