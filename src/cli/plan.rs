//! `ringsweep plan`: the best plan found to turn the object about a hand-frame axis, checked
//! by integrating the f64 model forward through its segments.

use anyhow::{Context, bail};
use clap::Args;
use glam::{DQuat, DVec3};
use serde::Serialize;

use ringsweep::engine::{Backend, BackendChoice, own_setup};
use ringsweep::model::equilibrium::{SolverSettings, solve_dissipation};
use ringsweep::preset::{Preset, fmt_vec};
use ringsweep::sweep::detour::{PlanSegment, extract_plan};
use ringsweep::sweep::refine::{RefineSettings, refine_plan, replay, rotation_angle_deg};

/// Arguments of `ringsweep plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Preset file, or the name of a bundled preset (its own tilts and directions are used).
    preset: String,
    /// Target rotation X,Y,Z,ANGLE_DEG: ANGLE_DEG about the hand-frame axis (X, Y, Z).
    #[arg(long, allow_hyphen_values = true)]
    target: String,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Backend for the sweep and the value iteration.
    #[arg(long, default_value = "auto", value_parser = ["auto", "gpu", "cpu"])]
    backend: String,
    /// The refinement stops once the replayed plan ends within this angle of the target
    /// (degrees, > 0).
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    tolerance_deg: f64,
    /// Exit non-zero when the plan does not land within --tolerance-deg.
    #[arg(long)]
    strict: bool,
}

#[derive(Debug, Serialize)]
struct PlanReport {
    preset: String,
    target_axis: [f64; 3],
    target_angle_deg: f64,
    /// The same rotation with its angle in (−180°, 180°] (what the plan turns).
    turn_angle_deg: f64,
    segments: Vec<PlanSegment>,
    total_time_s: f64,
    direct_time_s: f64,
    detour_factor: f64,
    final_error_deg: f64,
    /// Whether `final_error_deg` is within the tolerance.
    within_tolerance: bool,
    tolerance_deg: f64,
    /// The grid plan's error before the refinement (degrees).
    grid_final_error_deg: f64,
    /// The grid plan's total time before the refinement (s).
    grid_total_time_s: f64,
    /// Gauss–Newton steps of the refinement, and its wall time.
    refinement_steps: u32,
    refinement_ms: f64,
    grid_deg: f64,
    value_iteration_sweeps: u32,
    backend: String,
    /// Segments (1-based) whose belt speeds have no unique equilibrium (equally good axes
    /// more than 0.5° apart): the plan relies on the middle of that set.
    ambiguous_segments: Vec<usize>,
    /// The widest spread of equally good axes over the segments (degrees).
    segment_ambiguity_max_deg: f64,
}

fn parse_target(text: &str) -> anyhow::Result<(DVec3, f64)> {
    let values = text
        .split(',')
        .map(|item| match item.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => bail!("--target: `{}` is not a finite number", item.trim()),
        })
        .collect::<anyhow::Result<Vec<f64>>>()?;
    let [x, y, z, angle] = values[..] else {
        bail!(
            "--target takes X,Y,Z,ANGLE_DEG (4 numbers), got {}",
            values.len()
        );
    };
    let axis = DVec3::new(x, y, z);
    // Scale before normalising so that any finite, non-zero axis has a unit direction.
    let largest = x.abs().max(y.abs()).max(z.abs());
    if largest == 0.0 {
        bail!("--target: the axis ({x}, {y}, {z}) is the zero vector");
    }
    Ok(((axis / largest).normalize(), angle))
}

/// `angle_deg` reduced to (−180°, 180°]: the same rotation (a full turn is no turn).
pub fn reduced_angle_deg(angle_deg: f64) -> f64 {
    let reduced = angle_deg.rem_euclid(360.0);
    if reduced > 180.0 {
        reduced - 360.0
    } else {
        reduced
    }
}

/// Runs `ringsweep plan`.
pub fn run(args: &PlanArgs) -> anyhow::Result<()> {
    let (axis, angle_deg) = parse_target(&args.target)?;
    if !(args.tolerance_deg.is_finite() && args.tolerance_deg > 0.0) {
        bail!(
            "--tolerance-deg: {} is not a positive number of degrees",
            args.tolerance_deg
        );
    }
    let preset = Preset::resolve(&args.preset)?;
    let choice = BackendChoice::from_name(&args.backend).context("--backend")?;
    let (backend, warning) = Backend::open(choice).context("--backend gpu")?;
    super::note_backend_warning(warning);
    // The preset's own setup: no tilt or contact variation.
    let (_, _, outcome) =
        own_setup(&preset, &backend).with_context(|| format!("preset {}", preset.origin))?;
    let config = preset.detour;
    let turn_deg = reduced_angle_deg(angle_deg);
    let target = DQuat::from_axis_angle(axis, turn_deg.to_radians());
    let Some(field) = &outcome.field else {
        bail!(
            "no rotation is reachable with preset {}: every speed sample stalls",
            preset.name
        );
    };
    // Near a half turn the rotation sits on the edge of the grid of rotation vectors,
    // which may hold only one of its two equal forms (about the axis or its opposite) or
    // neither: then the grid plans a slightly smaller turn (in quarter grid steps) and the
    // refinement below lands the exact one.
    let planned = if turn_deg == 0.0 {
        Some(Vec::new())
    } else {
        let near_half_turn = 180.0 - turn_deg.abs() < config.grid_deg;
        let shortfalls = if near_half_turn { 0..=4 } else { 0..=0 };
        shortfalls
            .flat_map(|k| {
                let angle = turn_deg.abs() - f64::from(k) * config.grid_deg / 4.0;
                let sign = turn_deg.signum();
                [axis * sign, -axis * sign].map(|a| DQuat::from_axis_angle(a, angle.to_radians()))
            })
            .find_map(|grid_target| extract_plan(field, &outcome.axes, config.cost, grid_target))
    };
    let Some(grid_segments) = planned else {
        bail!(
            "turning {angle_deg} deg about {} is unreachable with preset {} ({} reachable axis directions)",
            fmt_vec(axis),
            preset.name,
            outcome.axes.len()
        );
    };
    // Refine against the f64 model until the replayed plan lands (docs/model.md).
    let settings = SolverSettings::default();
    let omega_of =
        |speeds: &[f64]| solve_dissipation(&preset.layout.samples(speeds), &settings).omega_rad_s;
    let max_speeds: Vec<f64> = preset
        .layout
        .rings
        .iter()
        .map(|r| r.max_speed_mm_s)
        .collect();
    let started = std::time::Instant::now();
    let refined = refine_plan(
        &grid_segments,
        target,
        &omega_of,
        &max_speeds,
        &RefineSettings {
            tolerance_deg: args.tolerance_deg,
            ..RefineSettings::default()
        },
    );
    let refinement_ms = started.elapsed().as_secs_f64() * 1e3;
    let grid_total_time_s: f64 = grid_segments.iter().map(|s| s.duration_s).sum();
    let segments = refined.segments;
    let fastest = outcome
        .axes
        .iter()
        .map(|a| a.speed_rad_s)
        .fold(0.0, f64::max);
    let total_time_s: f64 = segments.iter().map(|s| s.duration_s).sum();
    let direct_time_s = turn_deg.to_radians().abs() / fastest;
    let reached = replay(&segments, &omega_of);
    let ambiguities: Vec<_> = segments
        .iter()
        .map(|s| solve_dissipation(&preset.layout.samples(&s.speeds_mm_s), &settings).ambiguity)
        .collect();
    let ambiguous_segments: Vec<usize> = ambiguities
        .iter()
        .enumerate()
        .filter(|(_, a)| a.is_ambiguous())
        .map(|(i, _)| i + 1)
        .collect();
    let segment_ambiguity_max_deg = ambiguities
        .iter()
        .map(|a| a.ambiguity_deg)
        .fold(0.0, f64::max);
    let error = reached * target.inverse();
    let report = PlanReport {
        preset: preset.name.clone(),
        target_axis: axis.to_array(),
        target_angle_deg: angle_deg,
        turn_angle_deg: turn_deg,
        total_time_s,
        direct_time_s,
        // No plan turns faster than the direct rotation at the fastest speed: a factor
        // below 1 could only be rounding in the grid.
        detour_factor: if direct_time_s > 0.0 {
            (total_time_s / direct_time_s).max(1.0)
        } else {
            1.0
        },
        final_error_deg: rotation_angle_deg(error),
        within_tolerance: rotation_angle_deg(error) <= args.tolerance_deg,
        tolerance_deg: args.tolerance_deg,
        grid_final_error_deg: refined.start_error_deg,
        grid_total_time_s,
        refinement_steps: refined.steps,
        refinement_ms,
        grid_deg: config.grid_deg,
        value_iteration_sweeps: field.sweeps,
        backend: backend.name().to_owned(),
        segments,
        ambiguous_segments,
        segment_ambiguity_max_deg,
    };
    if !report.ambiguous_segments.is_empty() {
        let list: Vec<String> = report
            .ambiguous_segments
            .iter()
            .map(|i| i.to_string())
            .collect();
        note!(
            "warning: segment(s) {} of this plan have no unique equilibrium (equally good axes span up to {:.1} deg); the plan assumes the middle of that set, which a hand with equal forces turns about, but a slightly uneven grip turns elsewhere",
            list.join(", "),
            report.segment_ambiguity_max_deg
        );
    }
    let missed = (!report.within_tolerance).then(|| {
        format!(
            "the plan ends {:.3} deg from the target, more than --tolerance-deg {} (the refinement made no further progress)",
            report.final_error_deg, report.tolerance_deg
        )
    });
    if let Some(missed) = &missed {
        note!("warning: {missed}");
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_text(&report, angle_deg, axis, turn_deg)?;
    }
    match missed {
        Some(missed) if args.strict => bail!("--strict: {missed}"),
        _ => Ok(()),
    }
}

/// The plan as a table.
fn print_text(
    report: &PlanReport,
    angle_deg: f64,
    axis: DVec3,
    turn_deg: f64,
) -> anyhow::Result<()> {
    outln!(
        "plan for {} deg about {} with preset {} ({} segments){}",
        angle_deg,
        fmt_vec(axis),
        report.preset,
        report.segments.len(),
        if turn_deg == 0.0 {
            ": a whole number of full turns is no turn".to_owned()
        } else if turn_deg != angle_deg {
            format!(" (the same rotation as {turn_deg} deg)")
        } else {
            String::new()
        }
    );
    outln!(
        "{:>3}  {:<32} {:<24} {:>10} {:>10}",
        "#",
        "speeds_mm_s",
        "axis",
        "angle_deg",
        "duration_s"
    );
    for (i, s) in report.segments.iter().enumerate() {
        let speeds: Vec<String> = s.speeds_mm_s.iter().map(|v| format!("{v:.3}")).collect();
        outln!(
            "{:>3}  {:<32} {:<24} {:>10.2} {:>10.3}",
            i + 1,
            speeds.join(","),
            fmt_vec(DVec3::from_array(s.axis)),
            s.angle_deg,
            s.duration_s
        );
    }
    outln!("total_time_s     {:.3}", report.total_time_s);
    outln!(
        "direct_time_s    {:.3} (the angle at the fastest reachable speed)",
        report.direct_time_s
    );
    outln!("detour_factor    {:.3}", report.detour_factor);
    outln!(
        "final_error_deg  {:.3} (integrating the model through the segments; grid {} deg)",
        report.final_error_deg,
        report.grid_deg
    );
    outln!(
        "refinement       {} step(s) in {:.0} ms: the grid plan ended {:.3} deg off in {:.3} s",
        report.refinement_steps,
        report.refinement_ms,
        report.grid_final_error_deg,
        report.grid_total_time_s
    );
    Ok(())
}
