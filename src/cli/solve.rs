//! `ringsweep solve`: one equilibrium, as text or JSON.

use anyhow::{Context, bail};
use clap::Args;
use glam::DVec3;
use serde::Serialize;

use ringsweep::model::Motion;
use ringsweep::model::equilibrium::{self, Equilibrium, EquilibriumModel, SolverSettings};
use ringsweep::model::twist::solve_twist;
use ringsweep::preset::{Preset, fmt_vec};

/// Arguments of `ringsweep solve`.
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// Preset file, or the name of a bundled preset (see `ringsweep presets`).
    preset: String,
    /// Belt speeds in mm/s, one per ring, comma separated (e.g. 10,-6,3).
    #[arg(long, allow_hyphen_values = true)]
    speeds: String,
    /// Equilibrium model; defaults to the preset's `[model] equilibrium`.
    #[arg(long, value_parser = ["dissipation", "paper"])]
    model: Option<String>,
    /// The object turned from its preset pose by this rotation (hand frame): axis x,y,z
    /// and angle in degrees, e.g. 0,0,1,45. The contacts, normals and belt directions are
    /// re-found on the turned object (a sphere's stay the same).
    #[arg(long, allow_hyphen_values = true)]
    orientation: Option<String>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// The object's orientation as solved: the rotation from the preset pose.
#[derive(Debug, Serialize)]
struct OrientationReport {
    /// Unit axis (hand frame).
    axis: [f64; 3],
    /// Angle (degrees).
    angle_deg: f64,
    /// The same rotation as a unit quaternion [x, y, z, w].
    quaternion_xyzw: [f64; 4],
}

/// Parses `AX,AY,AZ,DEG` into a rotation (the axis need not be unit, must not be zero).
pub fn parse_orientation(text: &str) -> anyhow::Result<(DVec3, f64)> {
    let values: Vec<f64> = text
        .split(',')
        .map(|item| {
            let item = item.trim();
            match item.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => bail!("--orientation: `{item}` is not a finite number"),
            }
        })
        .collect::<anyhow::Result<_>>()?;
    let [x, y, z, angle_deg] = values[..] else {
        bail!(
            "--orientation takes AX,AY,AZ,DEG (an axis and an angle in degrees), got {} value(s)",
            values.len()
        );
    };
    let axis = DVec3::new(x, y, z);
    if axis.length() == 0.0 {
        bail!("--orientation: the axis {x},{y},{z} is the zero vector");
    }
    Ok((axis.normalize(), angle_deg))
}

/// Per-ring part of the JSON report.
#[derive(Debug, Serialize)]
struct RingReport {
    label: String,
    speed_mm_s: f64,
    contact_mm: [f64; 3],
    normal: [f64; 3],
    belt_dir: [f64; 3],
    /// Slip of the belt relative to the object at the contact point (mm/s).
    slip_mm_s: [f64; 3],
    /// |slip_mm_s|.
    slip_speed_mm_s: f64,
    sticking: bool,
    /// This ring's share of the frictional power, Σ μN/M |σ| over its samples (mW).
    power_mw: f64,
    /// Whether the ring can hold the object here (`[grasp]` limits).
    usable: bool,
    /// Distance from the contact to the nearest edge or vertex (mm), `null` on a smooth
    /// shape.
    edge_distance_mm: Option<f64>,
    /// Angle between the contact normal and the ring's ray (degrees).
    normal_angle_deg: f64,
    /// Why the grasp is unusable, `null` when it is usable.
    grasp_problem: Option<String>,
}

/// The JSON report (keys are a user contract; see the README).
#[derive(Debug, Serialize)]
struct SolveReport {
    preset: String,
    model: EquilibriumModel,
    contact: String,
    speeds_mm_s: Vec<f64>,
    omega_rad_s: [f64; 3],
    /// `rotation` or `twist`.
    motion: &'static str,
    /// Translation velocity (mm/s, hand frame); zero in rotation mode.
    velocity_mm_s: [f64; 3],
    /// |net friction force along the free directions| / Σ μN (twist mode; 0 otherwise).
    residual_force_rel: f64,
    /// Unit rotation axis, `null` when the object does not turn (|ω| below the stall
    /// floor `[coverage] stall_rel` · max belt speed / max contact radius, as in sweeps).
    axis: Option<[f64; 3]>,
    speed_rad_s: f64,
    iterations: u32,
    converged: bool,
    residual_torque_rel: f64,
    underdetermined: bool,
    /// Largest angle between the axes of two equally good (least-power) motions, degrees:
    /// 0 when the answer is unique, 180 when a free spin makes the set unbounded.
    ambiguity_deg: f64,
    /// The ends of the set of least-power motions (ω, rad/s), present when it is a
    /// segment; omega_rad_s is then its midpoint.
    #[serde(skip_serializing_if = "Option::is_none")]
    omega_set_rad_s: Option<Vec<[f64; 3]>>,
    /// Twist mode: the translations (mm/s) at those ends.
    #[serde(skip_serializing_if = "Option::is_none")]
    velocity_set_mm_s: Option<Vec<[f64; 3]>>,
    /// The set of least-power motions is unbounded (a spin or slide costs nothing).
    free_motion: bool,
    /// Frictional power the belts lose at this motion, P = Σ μN/M |σ| over the contact
    /// samples (N·mm/s = mW; MODEL.md §8): the least any motion achieves for the
    /// dissipation model; for the paper model, the power of its motion.
    power_mw: f64,
    rings: Vec<RingReport>,
    omega_paper_rad_s: [f64; 3],
    /// Angle between this answer and the paper model's (degrees), `null` if either is zero.
    angle_to_paper_deg: Option<f64>,
    /// The object's orientation from its preset pose (identity without --orientation).
    orientation: OrientationReport,
    /// Whether every ring can hold the object at this orientation.
    usable: bool,
}

pub fn parse_speeds(text: &str, preset: &Preset) -> anyhow::Result<Vec<f64>> {
    let speeds = text
        .split(',')
        .map(|item| {
            let item = item.trim();
            match item.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => bail!("--speeds: `{item}` is not a finite number (mm/s)"),
            }
        })
        .collect::<anyhow::Result<Vec<f64>>>()?;
    let rings = &preset.layout.rings;
    if speeds.len() != rings.len() {
        bail!(
            "--speeds has {} value(s) but preset `{}` has {} ring(s): {}",
            speeds.len(),
            preset.name,
            rings.len(),
            ringsweep::preset::short_list(&preset.labels, 8)
        );
    }
    for ((speed, ring), label) in speeds.iter().zip(rings).zip(&preset.labels) {
        if speed.abs() > ring.max_speed_mm_s {
            bail!(
                "--speeds: {speed} mm/s for ring `{label}` exceeds its max_speed_mm_s = {}",
                ring.max_speed_mm_s
            );
        }
    }
    Ok(speeds)
}

fn arr(v: DVec3) -> [f64; 3] {
    v.to_array()
}

/// The angle between two angular velocities, `None` when either is negligible (below
/// `negligible` rad/s: no rotation to compare).
fn angle_between_deg(a: DVec3, b: DVec3, negligible: f64) -> Option<f64> {
    if a.length() <= negligible || b.length() <= negligible {
        return None;
    }
    Some(a.angle_between(b).to_degrees())
}

fn report(
    preset: &Preset,
    speeds: &[f64],
    model: EquilibriumModel,
    (axis, angle_deg): (DVec3, f64),
) -> SolveReport {
    let settings = SolverSettings::default();
    let q = glam::DQuat::from_axis_angle(axis, angle_deg.to_radians());
    let orientation = OrientationReport {
        axis: axis.to_array(),
        angle_deg,
        quaternion_xyzw: [q.x, q.y, q.z, q.w],
    };
    let samples = preset.layout.samples(speeds);
    let mut answer: Equilibrium = equilibrium::solve(model, &samples, &settings);
    let mut velocity = DVec3::ZERO;
    let mut residual_force_rel = 0.0;
    if let Motion::Twist(free) = &preset.motion {
        // The twist replaces the rotation-only answer (run_solve refuses paper + twist).
        let twist = solve_twist(&samples, free, &settings);
        answer.omega_rad_s = twist.omega_rad_s;
        answer.iterations = twist.iterations;
        answer.converged = twist.converged;
        answer.residual_torque_rel = twist.residual_torque_rel;
        answer.slip_mm_s = twist.slip_mm_s;
        answer.underdetermined = twist.ambiguity.is_ambiguous();
        answer.ambiguity = twist.ambiguity;
        velocity = twist.velocity_mm_s;
        residual_force_rel = twist.residual_force_rel;
    }
    let paper = equilibrium::solve_paper(&samples, &settings);
    let max_speed = speeds.iter().fold(0.0_f64, |m, s| m.max(s.abs()));
    let max_radius = samples
        .iter()
        .map(|s| s.point_mm.length())
        .fold(0.0, f64::max);
    // Below the sweeps' stall floor the object does not turn: no axis to report.
    let negligible = preset.coverage.stall_rel * max_speed / max_radius.max(1e-300);
    let sticking_limit = settings.sticking_slip_rel * max_speed;
    let grasps = preset.layout.grasps(q, &preset.grasp);
    let rings: Vec<RingReport> = preset
        .layout
        .geometry
        .iter()
        .enumerate()
        .map(|(index, geometry)| {
            let ring_slips = samples
                .iter()
                .zip(&answer.slip_mm_s)
                .filter(|(s, _)| s.ring == index);
            let sticking = ring_slips
                .clone()
                .all(|(_, slip)| slip.length() <= sticking_limit);
            let power_mw = ring_slips
                .clone()
                .map(|(s, slip)| s.weight_n * slip.length())
                .sum();
            let centre = ring_slips.map(|(_, slip)| *slip).sum::<DVec3>()
                / preset.layout.contact.samples_per_ring() as f64;
            RingReport {
                label: preset.labels[index].clone(),
                speed_mm_s: speeds[index],
                contact_mm: arr(geometry.contact_mm),
                normal: arr(geometry.normal),
                belt_dir: arr(geometry.belt_dir),
                slip_mm_s: arr(centre),
                slip_speed_mm_s: centre.length(),
                sticking,
                power_mw,
                usable: grasps[index].usable(),
                edge_distance_mm: grasps[index].edge_distance_mm,
                normal_angle_deg: grasps[index].normal_angle_deg,
                grasp_problem: grasps[index].problem.map(|p| p.to_string()),
            }
        })
        .collect();
    let usable = rings.iter().all(|r| r.usable);
    let speed = answer.omega_rad_s.length();
    let is_twist = matches!(preset.motion, Motion::Twist(_));
    let power_mw = rings.iter().map(|r| r.power_mw).sum();
    SolveReport {
        preset: preset.name.clone(),
        model,
        contact: match preset.layout.contact {
            ringsweep::model::ContactModel::Point => "point".to_owned(),
            ringsweep::model::ContactModel::Patch { samples } => {
                format!("patch ({samples} samples)")
            }
        },
        speeds_mm_s: speeds.to_vec(),
        omega_rad_s: arr(answer.omega_rad_s),
        motion: match preset.motion {
            Motion::Rotation => "rotation",
            Motion::Twist(_) => "twist",
        },
        velocity_mm_s: arr(velocity),
        residual_force_rel,
        axis: (speed > negligible).then(|| arr(answer.omega_rad_s / speed)),
        speed_rad_s: speed,
        iterations: answer.iterations,
        converged: answer.converged,
        residual_torque_rel: answer.residual_torque_rel,
        underdetermined: answer.underdetermined,
        ambiguity_deg: answer.ambiguity.ambiguity_deg,
        omega_set_rad_s: (!answer.ambiguity.ends.is_empty()).then(|| {
            answer
                .ambiguity
                .ends
                .iter()
                .map(|e| arr(e.omega_rad_s))
                .collect()
        }),
        velocity_set_mm_s: (is_twist && !answer.ambiguity.ends.is_empty()).then(|| {
            answer
                .ambiguity
                .ends
                .iter()
                .map(|e| arr(e.velocity_mm_s))
                .collect()
        }),
        free_motion: answer.ambiguity.unbounded,
        power_mw,
        rings,
        omega_paper_rad_s: arr(paper.omega_rad_s),
        angle_to_paper_deg: angle_between_deg(answer.omega_rad_s, paper.omega_rad_s, negligible),
        orientation,
        usable,
    }
}

fn print_text(r: &SolveReport) -> anyhow::Result<()> {
    let v = |a: [f64; 3]| fmt_vec(DVec3::from_array(a));
    outln!(
        "preset        {} (model {}, contact {})",
        r.preset,
        r.model.name(),
        r.contact
    );
    outln!("speeds_mm_s   {:?}", r.speeds_mm_s);
    outln!(
        "orientation   {:.3} deg about {}   (the object turned from its preset pose, hand frame)",
        r.orientation.angle_deg,
        v(r.orientation.axis)
    );
    outln!("omega_rad_s   {}   (hand frame)", v(r.omega_rad_s));
    if r.motion == "twist" {
        outln!(
            "velocity_mm_s {}   (hand frame, along the free directions)",
            v(r.velocity_mm_s)
        );
        outln!(
            "residual      {:.3e} (relative net force along the free directions)",
            r.residual_force_rel
        );
    }
    match r.axis {
        Some(axis) => outln!("axis          {}", v(axis)),
        None => outln!("axis          none (the object does not turn)"),
    }
    outln!("speed_rad_s   {:.6}", r.speed_rad_s);
    outln!(
        "iterations    {}{}",
        r.iterations,
        if r.converged {
            ""
        } else {
            " (iteration cap reached, not converged)"
        }
    );
    outln!(
        "residual      {:.3e} (relative net torque)",
        r.residual_torque_rel
    );
    outln!("underdetermined {}", uniqueness_text(r));
    outln!(
        "power_mw      {:.4} (frictional power the belts lose, N·mm/s)",
        r.power_mw
    );
    if let Some(ends) = &r.omega_set_rad_s {
        for (k, end) in ends.iter().enumerate() {
            let velocity = r
                .velocity_set_mm_s
                .as_ref()
                .and_then(|v| v.get(k))
                .map(|v| format!("   velocity_mm_s {}", fmt_vec(DVec3::from_array(*v))))
                .unwrap_or_default();
            outln!("set end {}     {}{velocity}", k + 1, v(*end));
        }
    }
    let angle = r
        .angle_to_paper_deg
        .map(|a| format!("{a:.2} deg from this answer"))
        .unwrap_or_else(|| "angle undefined".to_owned());
    outln!("paper model   {}   ({angle})", v(r.omega_paper_rad_s));
    outln!();
    outln!(
        "{:<10} {:>9}  {:<24} {:<24} {:<24} {:<24} {:>10} {:>9} sticking",
        "ring",
        "speed",
        "contact_mm",
        "normal",
        "belt_dir",
        "slip_mm_s",
        "|slip|",
        "power_mw"
    );
    for ring in &r.rings {
        outln!(
            "{:<10} {:>9.3}  {:<24} {:<24} {:<24} {:<24} {:>10.4} {:>9.4} {}",
            ring.label,
            ring.speed_mm_s,
            v(ring.contact_mm),
            v(ring.normal),
            v(ring.belt_dir),
            v(ring.slip_mm_s),
            ring.slip_speed_mm_s,
            ring.power_mw,
            if ring.sticking { "yes" } else { "no" }
        );
    }
    outln!();
    for ring in &r.rings {
        let edge = ring
            .edge_distance_mm
            .map(|d| format!("{d:.2} mm from the nearest edge, "))
            .unwrap_or_default();
        match &ring.grasp_problem {
            Some(problem) => outln!("grasp {:<10} UNUSABLE: {problem}", ring.label),
            None => outln!(
                "grasp {:<10} holds ({edge}normal {:.1} deg from the ray)",
                ring.label,
                ring.normal_angle_deg
            ),
        }
    }
    Ok(())
}

/// The `underdetermined` line in words.
fn uniqueness_text(r: &SolveReport) -> String {
    if r.free_motion {
        "yes: not unique, a spin (or slide) costs no friction; omega is the minimum-norm answer"
            .to_owned()
    } else if r.underdetermined {
        format!(
            "yes: not unique, equally good axes span {:.1} deg; omega is the middle of the set",
            r.ambiguity_deg
        )
    } else if r.omega_set_rad_s.is_some() {
        format!(
            "no (equally good axes span {:.2} deg, below {} deg)",
            r.ambiguity_deg,
            ringsweep::model::minimiser_set::AMBIGUOUS_DEG
        )
    } else {
        "no (unique)".to_owned()
    }
}

/// Runs `ringsweep solve`.
pub fn run(args: &SolveArgs) -> anyhow::Result<()> {
    let preset = Preset::resolve(&args.preset)?;
    let speeds = parse_speeds(&args.speeds, &preset)?;
    let model = match &args.model {
        Some(name) => EquilibriumModel::from_name(name)
            .with_context(|| format!("--model: unknown model `{name}`"))?,
        None => preset.equilibrium,
    };
    if model == EquilibriumModel::Paper && matches!(preset.motion, Motion::Twist(_)) {
        bail!(
            "--model paper: the paper's averaging model has no twist mode; preset {} sets [model] motion = \"twist\"",
            preset.name
        );
    }
    let orientation = match &args.orientation {
        Some(text) => parse_orientation(text)?,
        None => (DVec3::Z, 0.0),
    };
    let mut preset = preset;
    if args.orientation.is_some() {
        let turn = glam::DQuat::from_axis_angle(orientation.0, orientation.1.to_radians());
        preset.layout = preset.layout.turned(turn).with_context(|| {
            format!(
                "--orientation: at {} deg about {} a ring cannot be placed on preset {}",
                orientation.1,
                fmt_vec(orientation.0),
                preset.name
            )
        })?;
    }
    let report = report(&preset, &speeds, model, orientation);
    if !report
        .omega_rad_s
        .iter()
        .chain(&report.velocity_mm_s)
        .all(|v| v.is_finite())
    {
        bail!(
            "preset {}: the solve at speeds {:?} mm/s gave a non-finite answer; the preset's magnitudes are outside what the solver carries",
            preset.name,
            speeds
        );
    }
    for ring in report.rings.iter().filter(|r| !r.usable) {
        note!(
            "warning: ring `{}` cannot hold the object at this orientation: {}",
            ring.label,
            ring.grasp_problem.as_deref().unwrap_or_default()
        );
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_text(&report)?;
    }
    Ok(())
}
