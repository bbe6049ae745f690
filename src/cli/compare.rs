//! `ringsweep compare`: presets side by side — a metrics table and a figure of their
//! coverage maps and the difference of the first two. Results are cached by preset content.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;
use serde::{Deserialize, Serialize};

use ringsweep::chart::{ColourMap, diverging, pale, viridis};
use ringsweep::engine::{Backend, BackendChoice, own_setup};
use ringsweep::output::{csv_table, write_atomically};
use ringsweep::preset::Preset;
use ringsweep::ui::coverage::{SphereData, map_ui};
use ringsweep::ui::draw::{NO_VALUE, rgb};
use ringsweep::ui::figures::{FigureOutput, check_scale, header, swatch, write_figure};
use ringsweep::ui::headless::{HeadlessRenderer, PngText};

/// Arguments of `ringsweep compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Two or more preset files or bundled names.
    #[arg(required = true, num_args = 2..)]
    presets: Vec<String>,
    /// Output folder (tables, figure, and the result cache in DIR/cache).
    #[arg(long)]
    out: PathBuf,
    /// Backend: gpu, cpu, or auto.
    #[arg(long, default_value = "auto", value_parser = ["auto", "gpu", "cpu"])]
    backend: String,
    /// Pixels per point of compare.png (2 or 3 for print).
    #[arg(long, default_value_t = 1.0)]
    scale: f32,
}

/// What is cached per preset content.
#[derive(Debug, Serialize, Deserialize)]
struct Cached {
    name: String,
    rings: usize,
    metrics: serde_json::Value,
    detour: serde_json::Value,
    nside: u32,
    coverage_rad_s: Vec<f32>,
    /// Largest |ω| per pixel over unambiguous solves (0: only ambiguous ones reach it).
    unambiguous_rad_s: Vec<f32>,
}

/// The coverage metrics of the table: the sweep summary's first eight columns and the
/// share of solves whose equilibrium is not unique.
const METRIC_KEYS: [&str; 9] = [
    "coverage_2deg",
    "coverage_5deg",
    "coverage_10deg",
    "max_gap_deg",
    "orthogonality",
    "axis_speed_max_rad_s",
    "axis_speed_mean_rad_s",
    "stall_fraction",
    "ambiguous_fraction",
];
const DETOUR_KEYS: [&str; 5] = [
    "detour_mean",
    "detour_median",
    "detour_p95",
    "unreachable_fraction",
    "ambiguous_axis_fraction",
];

fn stem(name: &str) -> String {
    Path::new(name)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| name.to_owned())
}

fn evaluate(preset: &Preset, backend: &Backend) -> anyhow::Result<Cached> {
    // The preset's own setup: compare layouts, not their sweeps.
    let (plan, result, detours) = own_setup(preset, backend)?;
    Ok(Cached {
        name: preset.name.clone(),
        rings: preset.layout.rings.len(),
        metrics: serde_json::to_value(result.metrics)?,
        detour: serde_json::to_value(detours.stats)?,
        nside: plan.coverage.nside,
        coverage_rad_s: result.map_speed_rad_s,
        unambiguous_rad_s: result.unambiguous_speed_rad_s,
    })
}

fn cell(value: &serde_json::Value) -> String {
    match value.as_f64() {
        Some(x) => format!("{x:.4}"),
        None => "-".to_owned(),
    }
}

/// Presets shown as maps in the figure (the table lists them all).
const FIGURE_PRESETS: usize = 4;

const FIGURE_TITLE: &str = "Largest angular speed per rotation axis, presets side by side";

/// The figure's size in points: two maps per row, and the difference row.
fn figure_size_pt(results: &[(String, Cached)]) -> [f32; 2] {
    let shown = results.len().min(FIGURE_PRESETS);
    let rows = shown.div_ceil(2) + usize::from(difference(results).is_some());
    [1600.0, 90.0 + 480.0 * rows as f32]
}

/// The second map minus the first per pixel (rad/s), when both have the same grid.
fn difference(results: &[(String, Cached)]) -> Option<Vec<f32>> {
    match results {
        [(_, a), (_, b), ..] if a.nside == b.nside => Some(
            a.coverage_rad_s
                .iter()
                .zip(&b.coverage_rad_s)
                .map(|(x, y)| y - x)
                .collect(),
        ),
        _ => None,
    }
}

fn draw_figure(ui: &mut egui::Ui, results: &[(String, Cached)]) {
    let rect = ui.max_rect();
    let painter = ui.painter_at(rect);
    let body = header(
        &painter,
        rect,
        FIGURE_TITLE,
        Some(
            "Each preset's own setup; equal-area Mollweide maps of rotation axes in the hand frame, graticule every 30°",
        ),
    );
    let shown = &results[..results.len().min(FIGURE_PRESETS)];
    let diff = difference(results);
    let rows = shown.len().div_ceil(2) + usize::from(diff.is_some());
    let cell = egui::Vec2::new(body.width() / 2.0, body.height() / rows.max(1) as f32);
    let at = |k: usize| {
        egui::Rect::from_min_size(
            body.min + egui::Vec2::new((k % 2) as f32 * cell.x, (k / 2) as f32 * cell.y),
            cell,
        )
        .shrink(6.0)
    };
    let hi = shown
        .iter()
        .flat_map(|(_, c)| c.coverage_rad_s.iter().copied())
        .fold(0.0f32, f32::max)
        .max(1e-6);
    for (k, (label, c)) in shown.iter().enumerate() {
        let data = SphereData {
            values: &c.coverage_rad_s,
            nside: c.nside,
            lo: 0.0,
            hi: f64::from(hi),
            label: "largest |ω| reached about the axis (rad/s)",
            colour_map: ColourMap::Magnitude,
            marker: None,
            unambiguous: Some(&c.unambiguous_rad_s),
        };
        let _ = map_ui(ui, at(k), label, None, &data);
    }
    if let Some(diff) = &diff {
        let range = diff.iter().fold(0.0f32, |m, d| m.max(d.abs())).max(1e-6);
        let k = 2 * (rows - 1);
        let (first, second) = (&shown[0].0, &shown[1].0);
        let title = format!("Difference: {second} − {first}");
        let label = format!("|ω| of {second} − |ω| of {first} (rad/s)");
        let data = SphereData {
            values: diff,
            nside: shown[0].1.nside,
            lo: -f64::from(range),
            hi: f64::from(range),
            label: &label,
            colour_map: ColourMap::Diverging,
            marker: None,
            unambiguous: None,
        };
        let _ = map_ui(ui, at(k), &title, None, &data);
        let legend = at(k + 1);
        let mut y = legend.top() + 40.0;
        let mut line = |colour: egui::Color32, text: &str| {
            swatch(
                &painter,
                egui::Pos2::new(legend.left() + 20.0, y),
                colour,
                text,
            );
            y += 30.0;
        };
        line(rgb(diverging(-1.0)), &format!("blue: faster in {first}"));
        line(rgb(diverging(1.0)), &format!("red: faster in {second}"));
        line(egui::Color32::WHITE, "white: equal, or reached by neither");
        line(NO_VALUE, "grey (top maps): axis not reached");
        if shown.iter().any(|(_, c)| {
            c.coverage_rad_s
                .iter()
                .zip(&c.unambiguous_rad_s)
                .any(|(all, unambiguous)| *all > 0.0 && *unambiguous <= 0.0)
        }) {
            line(
                rgb(pale(viridis(0.6))),
                "pale (top maps): reached only by equilibria that are not unique",
            );
        }
    }
}

/// Runs `ringsweep compare`.
pub fn run(args: &CompareArgs) -> anyhow::Result<()> {
    if args.presets.len() < 2 {
        bail!("compare needs at least two presets");
    }
    let scale = check_scale(args.scale)?;
    let cache = args.out.join("cache");
    std::fs::create_dir_all(&cache)
        .with_context(|| format!("cannot create folder {}", cache.display()))?;
    let choice = BackendChoice::from_name(&args.backend).context("--backend")?;
    let (backend, warning) = Backend::open(choice).context("--backend gpu")?;
    super::note_backend_warning(warning);
    let mut results = Vec::new();
    let mut text = PngText::new(FIGURE_TITLE);
    for name in &args.presets {
        let preset = Preset::resolve(name)?;
        text = text.with_preset_named(&preset.name, &preset.text);
        let key = ringsweep::hash::fnv1a64_hex(
            format!("{}\n{}", env!("CARGO_PKG_VERSION"), preset.text).as_bytes(),
        );
        let path = cache.join(format!("{key}.json"));
        let cached = match std::fs::read(&path)
            .ok()
            .and_then(|b| serde_json::from_slice::<Cached>(&b).ok())
        {
            Some(c) => {
                note!("compare: {} from cache ({})", preset.name, path.display());
                c
            }
            None => {
                note!(
                    "compare: {} (sweep and detours on {})",
                    preset.name,
                    backend.name()
                );
                let c = evaluate(&preset, &backend)?;
                write_atomically(&path, &serde_json::to_vec(&c)?)?;
                c
            }
        };
        results.push((stem(name), cached));
    }
    let mut csv: Vec<Vec<String>> = vec![
        ["preset", "rings"]
            .into_iter()
            .chain(METRIC_KEYS)
            .chain(DETOUR_KEYS)
            .map(str::to_owned)
            .collect(),
    ];
    let mut md = format!(
        "| preset | rings | {} | {} |\n|{}\n",
        METRIC_KEYS.join(" | "),
        DETOUR_KEYS.join(" | "),
        "---|".repeat(2 + METRIC_KEYS.len() + DETOUR_KEYS.len())
    );
    for (label, c) in &results {
        let values: Vec<String> = METRIC_KEYS
            .iter()
            .map(|k| cell(&c.metrics[*k]))
            .chain(DETOUR_KEYS.iter().map(|k| cell(&c.detour[*k])))
            .collect();
        let raw: Vec<String> = METRIC_KEYS
            .iter()
            .map(|k| &c.metrics[*k])
            .chain(DETOUR_KEYS.iter().map(|k| &c.detour[*k]))
            .map(|v| v.as_f64().map(|x| x.to_string()).unwrap_or_default())
            .collect();
        csv.push(
            [label.clone(), c.rings.to_string()]
                .into_iter()
                .chain(raw)
                .collect(),
        );
        let md_label = label.replace('|', "\\|").replace(['\n', '\r'], " ");
        let _ = writeln!(md, "| {md_label} | {} | {} |", c.rings, values.join(" | "));
    }
    write_atomically(&args.out.join("compare.csv"), &csv_table(&csv))?;
    write_atomically(&args.out.join("compare.md"), md.as_bytes())?;
    let mut renderer = HeadlessRenderer::new()?;
    let output = FigureOutput::new(figure_size_pt(&results), scale, text);
    write_figure(
        &mut renderer,
        &args.out.join("compare.png"),
        &output,
        |ui| draw_figure(ui, &results),
    )?;
    // The table ends with a line break; outln! writes it (a closed pipe is a quiet exit).
    outln!("{}", md.strip_suffix('\n').unwrap_or(&md));
    for file in ["compare.csv", "compare.md", "compare.png"] {
        outln!("wrote {}", args.out.join(file).display());
    }
    Ok(())
}
