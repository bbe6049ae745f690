//! `ringsweep render`: an explorer view drawn offscreen through egui-wgpu with the app's own
//! drawing code (no window, no display), written as PNG.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;

use ringsweep::preset::Preset;
use ringsweep::ui::figures::check_scale;
use ringsweep::ui::headless::{
    HeadlessRenderer, PngText, figure_pixels_per_point, render_explorer, render_view,
    write_png_with_text,
};
use ringsweep::ui::jobs::SharedBackend;
use ringsweep::ui::state::SweepState;
use ringsweep::ui::{Explorer, Startup, View};

/// Arguments of `ringsweep render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Preset file, or the name of a bundled preset.
    preset: String,
    /// Which view.
    #[arg(long, default_value = "dashboard", value_parser = View::ALL.map(View::name))]
    view: String,
    /// Output PNG file.
    #[arg(long)]
    out: PathBuf,
    /// Layout size WIDTHxHEIGHT in points (pixels at --scale 1).
    #[arg(long, default_value = "1600x1000")]
    size: String,
    /// Pixels per point: the PNG is --size × scale pixels with the same layout (2 or 3 for
    /// print).
    #[arg(long, default_value_t = 1.0)]
    scale: f32,
    /// Only the view, filling the image (a figure); default: the whole explorer window.
    #[arg(long)]
    figure: bool,
    /// More presets for the compare view, comma separated (the first preset comes first).
    #[arg(long, value_delimiter = ',')]
    compare: Vec<String>,
    /// Belt speeds (mm/s), one per ring, comma separated; default: the explorer's own.
    #[arg(long)]
    speeds: Option<String>,
    /// Do not sweep (views that need results say so).
    #[arg(long)]
    no_sweep: bool,
}

/// Parses WIDTHxHEIGHT.
pub fn parse_size(text: &str) -> anyhow::Result<[u32; 2]> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .with_context(|| format!("`{text}` is not WIDTHxHEIGHT, e.g. 1600x1000"))?;
    let parse = |s: &str, what: &str| -> anyhow::Result<u32> {
        let v: u32 = s
            .trim()
            .parse()
            .with_context(|| format!("{what} `{s}` in `{text}` is not a whole number of pixels"))?;
        if !(64..=8192).contains(&v) {
            bail!("{what} {v} in `{text}` is outside 64..=8192 pixels");
        }
        Ok(v)
    };
    Ok([parse(w, "width")?, parse(h, "height")?])
}

/// `--speeds` for the first preset, checked against its rings.
pub fn parse_startup_speeds(
    text: Option<&str>,
    preset: &Preset,
) -> anyhow::Result<Option<Vec<f64>>> {
    text.map(|t| super::solve::parse_speeds(t, preset))
        .transpose()
}

/// Runs `ringsweep render`.
pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    let view = View::from_name(&args.view).context("--view")?;
    let layout = parse_size(&args.size).context("--size")?;
    let scale = check_scale(args.scale)?;
    let size = layout.map(|v| (v as f32 * scale).round() as u32);
    if size.iter().any(|&v| v > 8192) {
        bail!(
            "--size {} at --scale {scale} is {}x{} pixels, more than 8192 per side",
            args.size,
            size[0],
            size[1]
        );
    }
    if args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        != Some("png".to_owned())
    {
        bail!(
            "--out {}: the file name must end in .png",
            args.out.display()
        );
    }
    let mut presets = vec![Preset::resolve(&args.preset)?];
    for name in &args.compare {
        presets.push(Preset::resolve(name)?);
    }
    let speeds_mm_s = parse_startup_speeds(args.speeds.as_deref(), &presets[0])?;
    let mut explorer = Explorer::new(presets[0].clone(), SharedBackend::default());
    explorer.start_and_wait(&Startup {
        presets,
        view,
        sweep: !args.no_sweep,
        speeds_mm_s,
    });
    if let SweepState::Failed(error) = &explorer.state.sweep_state {
        bail!(
            "the sweep of {} failed: {error}",
            explorer.state.preset.name
        );
    }
    let mut renderer = HeadlessRenderer::new()?;
    let image = if args.figure {
        render_view(
            &mut renderer,
            &mut explorer.state,
            view,
            size,
            figure_pixels_per_point(layout[0]) * scale,
        )
    } else {
        render_explorer(&mut renderer, &mut explorer, size, scale)
    }?;
    let mut text = PngText::new(&format!(
        "ringsweep {} {}, {}",
        view.name(),
        if args.figure { "figure" } else { "window" },
        explorer.state.preset.name
    ))
    .with_preset(&explorer.state.preset.text);
    if let Some(speeds) = &args.speeds {
        text = text.with("ringsweep speeds_mm_s", speeds);
    }
    write_png_with_text(&image, &args.out, &text)?;
    outln!(
        "wrote {} ({} x {} px, view {}, {})",
        args.out.display(),
        size[0],
        size[1],
        view.name(),
        renderer.describe()
    );
    Ok(())
}
