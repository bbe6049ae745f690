//! `ringsweep models`: how far the paper's averaging model is from the least-power
//! equilibrium, over the sphere of belt-speed directions of a three-ring preset.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;

use ringsweep::chart::ColourMap;
use ringsweep::healpix::pixel_centres;
use ringsweep::model::equilibrium::{SolverSettings, solve_dissipation, solve_paper};
use ringsweep::preset::Preset;
use ringsweep::ui::coverage::SphereData;
use ringsweep::ui::figures::{FigureOutput, check_scale, map_row, write_figure};
use ringsweep::ui::headless::{HeadlessRenderer, PngText};

/// Arguments of `ringsweep models`.
#[derive(Debug, Args)]
pub struct ModelsArgs {
    /// A preset with exactly three rings (its speed directions form a sphere).
    preset: String,
    /// Output folder (default: ringsweep-out/<preset>-models).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Pixels per point of models.png (2 or 3 for print).
    #[arg(long, default_value_t = 1.0)]
    scale: f32,
}

/// HEALPix nside of the speed-direction grid.
const NSIDE: u32 = 16;

/// Runs `ringsweep models`.
pub fn run(args: &ModelsArgs) -> anyhow::Result<()> {
    let preset = Preset::resolve(&args.preset)?;
    if preset.layout.rings.len() != 3 {
        bail!(
            "preset {} has {} rings; `models` maps speed directions on a sphere and needs exactly 3",
            preset.name,
            preset.layout.rings.len()
        );
    }
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("ringsweep-out").join(format!("{}-models", preset.output_name()))
    });
    std::fs::create_dir_all(&out)
        .with_context(|| format!("cannot create folder {}", out.display()))?;
    let settings = SolverSettings::default();
    let limits: Vec<f64> = preset
        .layout
        .rings
        .iter()
        .map(|r| r.max_speed_mm_s)
        .collect();
    // Each grid direction d scaled onto the box |s_i| ≤ max_i (ω depends on the direction only).
    let angles: Vec<f32> = pixel_centres(NSIDE)
        .iter()
        .map(|d| {
            let scaled = [d.x * limits[0], d.y * limits[1], d.z * limits[2]];
            let largest = (0..3)
                .map(|i| scaled[i].abs() / limits[i])
                .fold(0.0, f64::max);
            let speeds: Vec<f64> = scaled.iter().map(|s| s / largest).collect();
            let samples = preset.layout.samples(&speeds);
            let a = solve_dissipation(&samples, &settings).omega_rad_s;
            let b = solve_paper(&samples, &settings).omega_rad_s;
            if a.length() > 0.0 && b.length() > 0.0 {
                a.angle_between(b).to_degrees() as f32
            } else {
                f32::NAN
            }
        })
        .collect();
    let mut sorted: Vec<f32> = angles.iter().copied().filter(|a| a.is_finite()).collect();
    sorted.sort_by(f32::total_cmp);
    let quantile = |p: f64| {
        sorted
            .get(((sorted.len().max(1) - 1) as f64 * p) as usize)
            .copied()
            .unwrap_or(f32::NAN)
    };
    let mean = sorted.iter().sum::<f32>() / sorted.len().max(1) as f32;
    let (median, p95, max) = (
        quantile(0.5),
        quantile(0.95),
        sorted.last().copied().unwrap_or(f32::NAN),
    );
    let title = format!(
        "{}: least-power equilibrium against the paper's averaging model",
        preset.name
    );
    let subtitle = format!(
        "Angle between the two answers' ω over the sphere of belt-speed directions (+x: {} speed, +y: {}, +z: {}). Mean {mean:.1}°, median {median:.1}°, 95th percentile {p95:.1}°, max {max:.1}°",
        preset.labels[0], preset.labels[1], preset.labels[2]
    );
    let scale = check_scale(args.scale)?;
    let output = FigureOutput::new(
        [1600.0, 720.0],
        scale,
        PngText::new(&title).with_preset(&preset.text),
    );
    let png = out.join("models.png");
    let mut renderer = HeadlessRenderer::new()?;
    write_figure(&mut renderer, &png, &output, |ui| {
        map_row(
            ui,
            &title,
            Some(&subtitle),
            &[(
                "Angle between the answers per belt-speed direction",
                SphereData {
                    values: &angles,
                    nside: NSIDE,
                    lo: 0.0,
                    hi: f64::from(max.max(1.0)),
                    label: "angle between ω (dissipation) and ω (paper) (°)",
                    colour_map: ColourMap::Sequential,
                    marker: None,
                    unambiguous: None,
                },
            )],
            "no rotation in one of the models (stall)",
        )
    })?;
    outln!(
        "angle between dissipation and paper answers over {} speed directions: mean {mean:.2} deg, median {median:.2}, p95 {p95:.2}, max {max:.2}",
        sorted.len()
    );
    outln!("wrote {}", png.display());
    Ok(())
}
