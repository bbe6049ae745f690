//! `ringsweep compare`: presets side by side — a metrics table and a figure of their
//! coverage maps and the difference of the first two. Results are cached by preset content.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;
use image::Rgb;
use serde::{Deserialize, Serialize};

use ringsweep::engine::{Backend, BackendChoice, own_setup};
use ringsweep::figure::{
    Canvas, TEXT_SCALE, draw_colour_bar, draw_mollweide, draw_mollweide_marked,
};
use ringsweep::preset::Preset;
use ringsweep::sweep::output::{METRIC_COLUMNS, csv_table, write_atomically};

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
    METRIC_COLUMNS[0],
    METRIC_COLUMNS[1],
    METRIC_COLUMNS[2],
    METRIC_COLUMNS[3],
    METRIC_COLUMNS[4],
    METRIC_COLUMNS[5],
    METRIC_COLUMNS[6],
    METRIC_COLUMNS[7],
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

/// Blue–white–red for t in [−1, 1].
fn diverging(t: f64) -> Rgb<u8> {
    let t = t.clamp(-1.0, 1.0);
    let (r, g, b) = if t < 0.0 {
        (1.0 + t, 1.0 + t, 1.0)
    } else {
        (1.0, 1.0 - t, 1.0 - t)
    };
    Rgb([(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8])
}

fn figure(results: &[(String, Cached)]) -> Canvas {
    let shown = &results[..results.len().min(4)];
    let rows = shown.len().div_ceil(2) as i64 + 1;
    let mut canvas = Canvas::new(1600, (rows * 470 + 140) as u32);
    canvas.text_centred(
        "LARGEST ANGULAR SPEED PER ROTATION AXIS (RAD/S), PRESETS SIDE BY SIDE",
        800,
        16,
        TEXT_SCALE,
    );
    let hi = shown
        .iter()
        .flat_map(|(_, c)| c.coverage_rad_s.iter().copied())
        .fold(0.0f32, f32::max)
        .max(1e-6);
    let mut any_pale = false;
    for (i, (label, c)) in shown.iter().enumerate() {
        let (x, y) = (40 + (i as i64 % 2) * 780, 70 + (i as i64 / 2) * 470);
        canvas.text_centred(&label.to_uppercase(), x + 370, y, TEXT_SCALE);
        let values: Vec<f32> = c
            .coverage_rad_s
            .iter()
            .map(|v| if *v > 0.0 { *v } else { f32::NAN })
            .collect();
        let pale: Vec<bool> = c
            .coverage_rad_s
            .iter()
            .zip(&c.unambiguous_rad_s)
            .map(|(all, unambiguous)| *all > 0.0 && *unambiguous <= 0.0)
            .collect();
        any_pale |= pale.contains(&true);
        draw_mollweide_marked(
            &mut canvas,
            &values,
            Some(&pale),
            c.nside,
            0.0,
            f64::from(hi),
            x,
            y + 40,
            740,
            370,
        );
    }
    let y = 70 + (rows - 1) * 470;
    if shown.len() >= 2 && shown[0].1.nside == shown[1].1.nside {
        let (a, b) = (&shown[0].1, &shown[1].1);
        let diff: Vec<f32> = a
            .coverage_rad_s
            .iter()
            .zip(&b.coverage_rad_s)
            .map(|(x, y)| y - x)
            .collect();
        let range = diff.iter().fold(0.0f32, |m, d| m.max(d.abs())).max(1e-6);
        let title = format!(
            "DIFFERENCE {} - {}",
            shown[1].0.to_uppercase(),
            shown[0].0.to_uppercase()
        );
        canvas.text_centred(&title, 420, y + 8, 2);
        // Draw with viridis first (for the grid), then recolour with the diverging map.
        let unit: Vec<f32> = diff.iter().map(|d| 0.5 + 0.5 * d / range).collect();
        draw_mollweide(&mut canvas, &unit, a.nside, 0.0, 1.0, 50, y + 40, 740, 370);
        for py in 0..370 {
            for px in 0..740 {
                let mx = (f64::from(px) + 0.5) / 740.0 * 4.0 * std::f64::consts::SQRT_2
                    - 2.0 * std::f64::consts::SQRT_2;
                let my = std::f64::consts::SQRT_2
                    - (f64::from(py) + 0.5) / 370.0 * 2.0 * std::f64::consts::SQRT_2;
                if let Some(d) = ringsweep::figure::inverse_mollweide(mx, my) {
                    let p =
                        ringsweep::sweep::healpix::vec_to_pixel_nest(a.nside, d.as_vec3()) as usize;
                    canvas.put(
                        50 + i64::from(px),
                        y + 40 + i64::from(py),
                        diverging(f64::from(diff[p] / range)),
                    );
                }
            }
        }
        canvas.text(
            &format!("BLUE: FASTER IN {}", shown[0].0.to_uppercase()),
            860,
            y + 120,
            TEXT_SCALE,
        );
        canvas.text(
            &format!("RED: FASTER IN {}", shown[1].0.to_uppercase()),
            860,
            y + 160,
            TEXT_SCALE,
        );
        canvas.text(
            &format!("FULL SCALE +-{range:.3} RAD/S"),
            860,
            y + 200,
            TEXT_SCALE,
        );
        canvas.text("WHITE: EQUAL, OR REACHED BY NEITHER", 860, y + 240, 2);
        if any_pale {
            canvas.text(
                "PALE (TOP MAPS): REACHED ONLY BY EQUILIBRIA THAT ARE NOT UNIQUE",
                860,
                y + 262,
                2,
            );
        }
    }
    draw_colour_bar(
        &mut canvas,
        0.0,
        f64::from(hi),
        "LARGEST ANGULAR SPEED (RAD/S)",
        860,
        y + 290,
        680,
    );
    canvas.fill(860, y + 390, 28, 28, ringsweep::figure::NO_VALUE);
    canvas.text("AXIS NOT REACHED", 900, y + 394, TEXT_SCALE);
    canvas
}

/// Runs `ringsweep compare`.
pub fn run(args: &CompareArgs) -> anyhow::Result<()> {
    if args.presets.len() < 2 {
        bail!("compare needs at least two presets");
    }
    let cache = args.out.join("cache");
    std::fs::create_dir_all(&cache)
        .with_context(|| format!("cannot create folder {}", cache.display()))?;
    let choice = BackendChoice::from_name(&args.backend).context("--backend")?;
    let (backend, warning) = Backend::open(choice).context("--backend gpu")?;
    if let Some(warning) = warning {
        note!("{warning}");
    }
    let mut results = Vec::new();
    for name in &args.presets {
        let preset = Preset::resolve(name)?;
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
    write_atomically(
        &args.out.join("compare.png"),
        &figure(&results).png_bytes()?,
    )?;
    print!("{md}");
    for file in ["compare.csv", "compare.md", "compare.png"] {
        outln!("wrote {}", args.out.join(file).display());
    }
    Ok(())
}
