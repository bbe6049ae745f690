//! `ringsweep command`: the belt speeds that turn the object about a hand-frame axis as
//! fast as the rings allow — the coverage map's controller, refined on the f64 model beyond
//! the map's pixel (`sweep::inverse`).

use anyhow::{Context, bail};
use clap::Args;
use glam::DVec3;
use serde::Serialize;

use ringsweep::engine::{Backend, BackendChoice, sweep_own_setup};
use ringsweep::model::Motion;
use ringsweep::model::equilibrium::{self, SolverSettings};
use ringsweep::preset::{Preset, fmt_vec};
use ringsweep::sweep::inverse::{REACHED_DEG, command_for_axis, starts_from_map};

/// Arguments of `ringsweep command`.
#[derive(Debug, Args)]
pub struct CommandArgs {
    /// Preset file, or the name of a bundled preset (its own tilts and directions are used).
    preset: String,
    /// The hand-frame rotation axis X,Y,Z to turn the object about (any length but zero).
    #[arg(long, allow_hyphen_values = true)]
    axis: String,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Backend for the coverage sweep that gives the starting speeds.
    #[arg(long, default_value = "auto", value_parser = ["auto", "gpu", "cpu"])]
    backend: String,
}

/// The JSON report.
#[derive(Debug, Serialize)]
struct CommandReport {
    preset: String,
    /// The requested axis, normalised.
    axis: [f64; 3],
    /// Whether the command turns the object about the axis (within `reached_deg`).
    reachable: bool,
    reached_deg: f64,
    /// Belt speeds (mm/s), per ring, with `labels`.
    speeds_mm_s: Vec<f64>,
    labels: Vec<String>,
    /// The equilibrium at those speeds (rad/s, hand frame), from the preset's model.
    omega_rad_s: [f64; 3],
    speed_rad_s: f64,
    /// The true angle between the requested axis and ω at those speeds (degrees): how far
    /// off the nearest command found is where the axis cannot be reached.
    angle_error_deg: f64,
    /// Largest angle between equally good motions at those speeds (degrees; 0: unique).
    ambiguity_deg: f64,
    /// Frictional power at those speeds (mW).
    power_mw: f64,
    /// Starting speeds taken from the coverage map and refined.
    starts: usize,
    /// |ω| below this counts as no rotation (rad/s; `[coverage] stall_rel`).
    stall_rad_s: f64,
    model: String,
}

/// Parses X,Y,Z into a unit vector.
fn parse_axis(text: &str) -> anyhow::Result<DVec3> {
    let values = super::parse_finite_list("--axis", text)?;
    let [x, y, z] = values[..] else {
        bail!("--axis takes X,Y,Z (3 numbers), got {}", values.len());
    };
    let largest = x.abs().max(y.abs()).max(z.abs());
    if largest == 0.0 {
        bail!("--axis: ({x}, {y}, {z}) is the zero vector");
    }
    Ok((DVec3::new(x, y, z) / largest).normalize())
}

/// Runs `ringsweep command`.
pub fn run(args: &CommandArgs) -> anyhow::Result<()> {
    let axis = parse_axis(&args.axis)?;
    let preset = Preset::resolve(&args.preset)?;
    if matches!(preset.motion, Motion::Twist(_)) {
        bail!(
            "preset {} is in twist mode (it may slide as well as turn); `command` finds rotation commands only: set [model] motion = \"rotation\"",
            preset.name
        );
    }
    let choice = BackendChoice::from_name(&args.backend).context("--backend")?;
    let (backend, warning) = Backend::open(choice).context("--backend gpu")?;
    super::note_backend_warning(warning);
    let (plan, result) =
        sweep_own_setup(&preset, &backend).with_context(|| format!("preset {}", preset.origin))?;
    let starts = starts_from_map(&plan, &result, axis);
    let stall_rad_s = f64::from(
        ringsweep::sweep::kernel_types::gpu_setup_data(
            &preset.layout,
            0,
            preset.coverage.stall_rel,
        )
        .0
        .stall_rad_s,
    );
    let Some(found) = command_for_axis(
        &preset.layout,
        preset.equilibrium,
        axis,
        stall_rad_s,
        &starts,
    ) else {
        bail!(
            "no speeds turn the object with preset {}: every speed sample stalls",
            preset.name
        );
    };
    let solved = equilibrium::solve(
        preset.equilibrium,
        &preset.layout.samples(&found.speeds_mm_s),
        &SolverSettings::default(),
    );
    let report = CommandReport {
        preset: preset.name.clone(),
        axis: axis.to_array(),
        reachable: found.reaches(),
        reached_deg: REACHED_DEG,
        speeds_mm_s: found.speeds_mm_s.clone(),
        labels: preset.labels.clone(),
        omega_rad_s: solved.omega_rad_s.to_array(),
        speed_rad_s: solved.omega_rad_s.length(),
        angle_error_deg: if solved.omega_rad_s.length() > 0.0 {
            solved.omega_rad_s.angle_between(axis).to_degrees()
        } else {
            180.0
        },
        ambiguity_deg: solved.ambiguity.ambiguity_deg,
        power_mw: equilibrium::frictional_power(
            &preset.layout.samples(&found.speeds_mm_s),
            solved.omega_rad_s,
        ),
        starts: found.starts,
        stall_rad_s,
        model: preset.equilibrium.name().to_owned(),
    };
    if !report.reachable {
        note!(
            "warning: {} is not reachable with preset {}: the nearest command found turns the object {:.2} deg away from it",
            fmt_vec(axis),
            preset.name,
            report.angle_error_deg
        );
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    outln!(
        "command to turn about {} with preset {} ({} model)",
        fmt_vec(axis),
        report.preset,
        report.model
    );
    for (label, speed) in report.labels.iter().zip(&report.speeds_mm_s) {
        outln!("  {label:<12} {speed:>10.4} mm/s");
    }
    outln!("omega_rad_s      {}", fmt_vec(solved.omega_rad_s));
    outln!("speed_rad_s      {:.6}", report.speed_rad_s);
    outln!(
        "angle_error_deg  {:.4} ({})",
        report.angle_error_deg,
        if report.reachable {
            "reached: the equilibrium at these speeds turns about the axis"
        } else {
            "NOT reachable: the nearest command found"
        }
    );
    outln!("power_mw         {:.4}", report.power_mw);
    if report.ambiguity_deg > 0.5 {
        outln!(
            "ambiguity_deg    {:.2} (equally good axes at these speeds: the answer is the middle of that set)",
            report.ambiguity_deg
        );
    }
    Ok(())
}
