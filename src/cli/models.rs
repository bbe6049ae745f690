//! `ringsweep models`: how far the paper's averaging model is from the least-power
//! equilibrium, over the sphere of belt-speed directions of a three-ring preset.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;

use ringsweep::figure::{Canvas, TEXT_SCALE, draw_colour_bar, draw_mollweide};
use ringsweep::model::equilibrium::{SolverSettings, solve_dissipation, solve_paper};
use ringsweep::preset::Preset;
use ringsweep::sweep::healpix::pixel_centres;
use ringsweep::sweep::output::write_atomically;

/// Arguments of `ringsweep models`.
#[derive(Debug, Args)]
pub struct ModelsArgs {
    /// A preset with exactly three rings (its speed directions form a sphere).
    preset: String,
    /// Output folder (default: ringsweep-out/<preset>-models).
    #[arg(long)]
    out: Option<PathBuf>,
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
    let mut canvas = Canvas::new(1600, 800);
    canvas.text_centred(
        &format!("{}: DISSIPATION VS PAPER MODEL", preset.name.to_uppercase()),
        800,
        16,
        TEXT_SCALE,
    );
    canvas.text_centred(
        "ANGLE BETWEEN THE TWO ANSWERS OVER THE SPHERE OF BELT-SPEED DIRECTIONS",
        800,
        60,
        2,
    );
    draw_mollweide(
        &mut canvas,
        &angles,
        NSIDE,
        0.0,
        f64::from(max.max(1.0)),
        320,
        100,
        960,
        480,
    );
    canvas.text_centred(
        &format!(
            "AXES: SPEED OF {} (X), {} (Y), {} (Z)",
            preset.labels[0], preset.labels[1], preset.labels[2]
        )
        .to_uppercase(),
        800,
        596,
        2,
    );
    draw_colour_bar(
        &mut canvas,
        0.0,
        f64::from(max.max(1.0)),
        "ANGLE (DEG)",
        300,
        630,
        1000,
    );
    canvas.text(
        &format!("MEAN {mean:.1}°  MEDIAN {median:.1}°  P95 {p95:.1}°  MAX {max:.1}°"),
        40,
        760,
        2,
    );
    let png = out.join("models.png");
    write_atomically(&png, &canvas.png_bytes()?)?;
    outln!(
        "angle between dissipation and paper answers over {} speed directions: mean {mean:.2} deg, median {median:.2}, p95 {p95:.2}, max {max:.2}",
        sorted.len()
    );
    outln!("wrote {}", png.display());
    Ok(())
}
