//! `ringsweep plan --tour FACES`: the best order in which to bring each of the object's
//! faces up, as in the paper's experiment (a lettered sphere turned through all six faces
//! by three rings, 23.48 s on average, Sec. V).
//!
//! A face is up when the object-frame direction of its letter points along `--up` (hand
//! frame); the yaw about `--up` is free, tried in steps of the detour grid (15° by
//! default). The time of a leg from orientation A to B is the detour field's D(B A⁻¹):
//! for a sphere the contacts stay put, so the time of a rotation does not depend on where
//! it starts. Dynamic programming over (faces visited, last face, its yaw) finds the
//! fastest order; every leg of it is then planned and refined against the f64 model like
//! `plan`, and the modelled time is the sum of the refined legs.

use std::sync::atomic::AtomicBool;

use anyhow::{Context, bail};
use glam::{DQuat, DVec3, Vec4};
use serde::Serialize;

use ringsweep::engine::{Backend, DetourActions, detour_field_until, sweep_own_setup};
use ringsweep::model::equilibrium::{SolverSettings, solve_dissipation};
use ringsweep::preset::{Preset, fmt_vec};
use ringsweep::sweep::detour::{CostWeights, DetourCost, PlanSegment, extract_plan};
use ringsweep::sweep::refine::{RefineSettings, refine_plan, rotation_angle_deg};

/// One leg of the tour.
#[derive(Debug, Serialize)]
struct LegReport {
    /// The face brought up (`+x`, `-y`, …; object frame).
    face: String,
    /// Its yaw about the up direction (degrees).
    yaw_deg: f64,
    /// The leg's rotation (hand frame): axis and angle (degrees).
    rotation_axis: [f64; 3],
    rotation_angle_deg: f64,
    /// The refined leg's time (s) and where it ends from its target (degrees).
    time_s: f64,
    final_error_deg: f64,
    /// The value iteration's estimate of the leg's time (s).
    grid_time_s: f64,
    segments: Vec<PlanSegment>,
}

/// The tour report.
#[derive(Debug, Serialize)]
struct TourReport {
    preset: String,
    up: [f64; 3],
    faces_in_order: Vec<String>,
    /// Σ of the refined legs' times (s): the modelled time of the tour.
    total_time_s: f64,
    /// Σ of the value iteration's estimates (s), what the order was chosen on.
    grid_total_time_s: f64,
    /// Yaw steps tried per face.
    yaw_steps: usize,
    grid_deg: f64,
    legs: Vec<LegReport>,
}

/// A face token (`+x`, `x`, `-y`, …): its name (`+x`, `-y`) and object-frame direction.
fn face(token: &str) -> anyhow::Result<(String, DVec3)> {
    let t = token.trim();
    let (negative, axis) = match t.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, t.strip_prefix('+').unwrap_or(t)),
    };
    let v = match axis {
        "x" => DVec3::X,
        "y" => DVec3::Y,
        "z" => DVec3::Z,
        _ => bail!("--tour: face `{t}` is not one of +x, -x, +y, -y, +z, -z"),
    };
    Ok(if negative {
        (format!("-{axis}"), -v)
    } else {
        (format!("+{axis}"), v)
    })
}

/// Parses `--tour`: `all` (the six faces) or a comma-separated list of faces.
pub fn parse_faces(text: &str) -> anyhow::Result<Vec<(String, DVec3)>> {
    let tokens: Vec<&str> = if text.trim() == "all" {
        vec!["+z", "-z", "+x", "-x", "+y", "-y"]
    } else {
        text.split(',').collect()
    };
    let mut faces: Vec<(String, DVec3)> = Vec::new();
    for token in tokens {
        let (name, d) = face(token)?;
        if faces.iter().any(|(_, f)| *f == d) {
            bail!("--tour: face `{name}` is listed twice");
        }
        faces.push((name, d));
    }
    if faces.len() > 6 {
        bail!("--tour takes at most the 6 faces, got {}", faces.len());
    }
    Ok(faces)
}

fn as_vec4(q: DQuat) -> Vec4 {
    Vec4::new(q.x as f32, q.y as f32, q.z as f32, q.w as f32)
}

/// Runs `plan --tour`.
pub fn run_tour(
    preset: &Preset,
    backend: &Backend,
    faces_text: &str,
    up: DVec3,
    tolerance_deg: f64,
    json: bool,
) -> anyhow::Result<()> {
    let faces = parse_faces(faces_text)?;
    if preset.layout.contacts_move() {
        bail!(
            "--tour needs a sphere: preset {} holds a {}, whose contacts move as it turns, and the tour's leg times come from one detour field of the starting pose (per-orientation detours are not done yet)",
            preset.name,
            preset.layout.shape.kind_name()
        );
    }
    let (plan, result) =
        sweep_own_setup(preset, backend).with_context(|| format!("preset {}", preset.origin))?;
    let config = preset.detour;
    let cost: CostWeights = DetourCost::Time.into();
    let Some(DetourActions { axes, field }) = detour_field_until(
        &plan,
        backend,
        &result,
        &config,
        cost,
        &AtomicBool::new(false),
    )?
    else {
        bail!("the value iteration was cancelled");
    };
    let Some(field) = field else {
        bail!("no rotation is reachable with preset {}", preset.name);
    };
    // Every face up at every yaw step.
    let yaw_steps = (360.0 / config.grid_deg).round().max(1.0) as usize;
    let orientation = |face: usize, yaw: usize| {
        let yaw_rad = (yaw as f64 / yaw_steps as f64) * std::f64::consts::TAU;
        DQuat::from_axis_angle(up, yaw_rad) * DQuat::from_rotation_arc(faces[face].1, up)
    };
    let states: Vec<DQuat> = (0..faces.len())
        .flat_map(|f| (0..yaw_steps).map(move |y| (f, y)))
        .map(|(f, y)| orientation(f, y))
        .collect();
    let time = |from: DQuat, to: DQuat| {
        field
            .value(as_vec4(to * from.inverse()))
            .map_or(f64::INFINITY, f64::from)
    };
    let n = faces.len();
    let s = states.len();
    // best[mask][state]: the least time to have visited `mask` ending at `state`.
    let mut best = vec![vec![f64::INFINITY; s]; 1 << n];
    let mut previous = vec![vec![usize::MAX; s]; 1 << n];
    for (k, q) in states.iter().enumerate() {
        best[1 << (k / yaw_steps)][k] = time(DQuat::IDENTITY, *q);
    }
    let pair: Vec<f64> = (0..s * s)
        .map(|i| time(states[i / s], states[i % s]))
        .collect();
    for mask in 1..(1usize << n) {
        for k in 0..s {
            let here = best[mask][k];
            if !here.is_finite() || mask & (1 << (k / yaw_steps)) == 0 {
                continue;
            }
            for next in 0..s {
                let face = next / yaw_steps;
                if mask & (1 << face) != 0 {
                    continue;
                }
                let t = here + pair[k * s + next];
                let m = mask | (1 << face);
                if t < best[m][next] {
                    best[m][next] = t;
                    previous[m][next] = k;
                }
            }
        }
    }
    let full = (1 << n) - 1;
    let (mut last, grid_total_time_s) = best[full]
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(k, t)| (k, *t))
        .unwrap_or((0, f64::INFINITY));
    if !grid_total_time_s.is_finite() {
        bail!(
            "no order of the faces {} is reachable with preset {}",
            faces_text,
            preset.name
        );
    }
    let mut order = vec![last];
    let mut mask = full;
    while previous[mask][last] != usize::MAX {
        let before = previous[mask][last];
        mask &= !(1 << (last / yaw_steps));
        last = before;
        order.push(last);
    }
    order.reverse();
    // Plan and refine every leg against the f64 model.
    let settings = SolverSettings::default();
    let omega_of =
        |speeds: &[f64]| solve_dissipation(&preset.layout.samples(speeds), &settings).omega_rad_s;
    let max_speeds = preset.layout.max_speeds_mm_s();
    let mut from = DQuat::IDENTITY;
    let mut legs = Vec::new();
    for &k in &order {
        let to = states[k];
        let rotation = to * from.inverse();
        let rotation = if rotation.w < 0.0 {
            -rotation
        } else {
            rotation
        };
        let grid_time_s = time(from, to);
        let (axis, angle) = rotation.to_axis_angle();
        let grid = if rotation_angle_deg(rotation) < 1e-9 {
            Some(Vec::new())
        } else {
            extract_plan(&field, &axes, cost, rotation).or_else(|| {
                extract_plan(
                    &field,
                    &axes,
                    cost,
                    DQuat::from_axis_angle(-axis, std::f64::consts::TAU - angle),
                )
            })
        };
        let Some(grid) = grid else {
            bail!(
                "the leg to face {} ({:.1} deg about {}) has no grid plan",
                faces[k / yaw_steps].0,
                angle.to_degrees(),
                fmt_vec(axis)
            );
        };
        let refined = refine_plan(
            &grid,
            rotation,
            &omega_of,
            &max_speeds,
            &RefineSettings {
                tolerance_deg,
                ..RefineSettings::default()
            },
        );
        legs.push(LegReport {
            face: faces[k / yaw_steps].0.clone(),
            yaw_deg: (k % yaw_steps) as f64 * 360.0 / yaw_steps as f64,
            rotation_axis: axis.to_array(),
            rotation_angle_deg: angle.to_degrees(),
            // (+ 0.0: an empty leg's sum is −0.)
            time_s: refined.segments.iter().map(|s| s.duration_s).sum::<f64>() + 0.0,
            final_error_deg: refined.final_error_deg,
            grid_time_s,
            segments: refined.segments,
        });
        from = to;
    }
    let report = TourReport {
        preset: preset.name.clone(),
        up: up.to_array(),
        faces_in_order: legs.iter().map(|l| l.face.clone()).collect(),
        total_time_s: legs.iter().map(|l| l.time_s).sum::<f64>() + 0.0,
        grid_total_time_s,
        yaw_steps,
        grid_deg: config.grid_deg,
        legs,
    };
    for leg in report
        .legs
        .iter()
        .filter(|l| l.final_error_deg > tolerance_deg)
    {
        note!(
            "warning: the leg to face {} ends {:.3} deg from its target (more than --tolerance-deg {tolerance_deg})",
            leg.face,
            leg.final_error_deg
        );
    }
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    outln!(
        "tour of faces {} with preset {} (up {}): {:.2} s modelled ({:.2} s on the grid)",
        report.faces_in_order.join(" "),
        report.preset,
        fmt_vec(up),
        report.total_time_s,
        report.grid_total_time_s
    );
    outln!(
        "{:>3}  {:<5} {:>8} {:>10}  {:<26} {:>9} {:>10}",
        "leg",
        "face",
        "yaw_deg",
        "angle_deg",
        "axis",
        "time_s",
        "error_deg"
    );
    for (i, leg) in report.legs.iter().enumerate() {
        outln!(
            "{:>3}  {:<5} {:>8.1} {:>10.1}  {:<26} {:>9.3} {:>10.3}",
            i + 1,
            leg.face,
            leg.yaw_deg,
            leg.rotation_angle_deg,
            fmt_vec(DVec3::from_array(leg.rotation_axis)),
            leg.time_s,
            leg.final_error_deg
        );
    }
    Ok(())
}
