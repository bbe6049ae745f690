//! Plans that land: `ringsweep plan` on random complete layouts (2–4 rings, unique
//! equilibria) and random targets, replayed here by composing the rotations that the f64
//! `solve` gives for each segment's belt speeds.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DQuat;
use ringsweep::model::equilibrium::{SolverSettings, solve_dissipation};
use ringsweep::preset::Preset;
use ringsweep::rng::SplitMix64;

mod common;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ringsweep-plans-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A random layout on a sphere whose equilibria are unique: unequal normal forces with
/// point contacts, or the paper's belt patches.
fn random_preset(rng: &mut SplitMix64, rings: usize, patch: bool) -> String {
    let mut text = format!(
        "[object]\nshape = \"sphere\"\nradius_mm = {:.1}\n\n[model]\ncontact = \"{}\"\n\n",
        rng.range(20.0, 40.0),
        if patch { "patch" } else { "point" }
    );
    let start = rng.range(0.0, 360.0);
    for i in 0..rings {
        // Evenly around the sphere with some jitter, so no two contacts are opposed.
        let azimuth =
            (start + 360.0 * i as f64 / rings as f64 + rng.range(-25.0, 25.0)).to_radians();
        let lift = rng.range(-0.4, 0.4);
        text.push_str(&format!(
            "[[rings]]\ndirection = [{:.4}, {:.4}, {lift:.3}]\nfinger_axis = [{:.3}, {:.3}, 1.0]\ntilt_deg = {:.1}\nnormal_force_n = {:.3}\n\n",
            azimuth.cos(),
            azimuth.sin(),
            rng.range(-0.3, 0.3),
            rng.range(-0.3, 0.3),
            rng.range(20.0, 70.0),
            if patch { 1.0 } else { rng.range(0.7, 1.3) },
        ));
    }
    text.push_str("[sweep]\nspeed_samples = 2048\n\n[detour]\ngrid_deg = 20.0\ntargets = 16\n");
    text
}

fn plan(dir: &Path, preset: &Path, target: &str) -> Option<serde_json::Value> {
    let output = Command::new(env!("CARGO_BIN_EXE_ringsweep"))
        .current_dir(dir)
        .env("XDG_RUNTIME_DIR", dir)
        .args([
            "plan",
            preset.to_str().unwrap(),
            "--target",
            target,
            "--json",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    if !output.status.success() {
        assert!(stderr.contains("unreachable"), "{target}: {stderr}");
        return None;
    }
    Some(serde_json::from_slice(&output.stdout).unwrap())
}

/// A plan segment's belt speeds (mm/s).
fn segment_speeds(segment: &serde_json::Value) -> Vec<f64> {
    segment["speeds_mm_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

/// The rotation the plan's segments produce, integrated here from the f64 solve.
fn replayed(preset: &Preset, plan: &serde_json::Value) -> DQuat {
    let settings = SolverSettings::default();
    plan["segments"]
        .as_array()
        .unwrap()
        .iter()
        .fold(DQuat::IDENTITY, |rotation, segment| {
            let speeds = segment_speeds(segment);
            let duration = segment["duration_s"].as_f64().unwrap();
            let answer = solve_dissipation(&preset.layout.samples(&speeds), &settings);
            assert!(
                !answer.underdetermined,
                "a segment without a unique equilibrium"
            );
            DQuat::from_scaled_axis(answer.omega_rad_s * duration) * rotation
        })
}

fn angle_deg(q: DQuat) -> f64 {
    (2.0 * q.w.abs().clamp(0.0, 1.0).acos()).to_degrees()
}

/// On random complete layouts with 2, 3 and 4 rings (point contacts with unequal forces,
/// and belt patches) and random targets, turns of 170–180° among them, every plan replayed
/// here ends within 0.5° of its target and its reported `final_error_deg` matches that
/// replay within 0.1°; three-ring plans are at most 10 % slower than the grid plans they
/// refine.
#[test]
fn refined_plans_land_within_half_a_degree() {
    let dir = temp_dir("land");
    let mut rng = SplitMix64::new(20);
    let mut landed = 0;
    let mut by_rings = [0usize; 5];
    for case in 0..12 {
        let rings = 2 + case % 3;
        let patch = case % 2 == 1;
        let path = dir.join(format!("layout-{case}.toml"));
        std::fs::write(&path, random_preset(&mut rng, rings, patch)).unwrap();
        let preset = Preset::resolve(path.to_str().unwrap()).unwrap();
        for turn in 0..2 {
            let axis = rng.unit_vector();
            let angle = if turn == 0 {
                rng.range(170.0, 180.0)
            } else {
                rng.range(-170.0, 170.0)
            };
            let target = format!("{},{},{},{angle}", axis.x, axis.y, axis.z);
            let Some(plan) = plan(&dir, &path, &target) else {
                eprintln!("case {case} ({rings} rings): {target} unreachable");
                continue;
            };
            let goal = DQuat::from_axis_angle(axis.normalize(), angle.to_radians());
            let error = angle_deg(replayed(&preset, &plan) * goal.inverse());
            let reported = plan["final_error_deg"].as_f64().unwrap();
            let grid_error = plan["grid_final_error_deg"].as_f64().unwrap();
            let (time, grid_time) = (
                plan["total_time_s"].as_f64().unwrap(),
                plan["grid_total_time_s"].as_f64().unwrap(),
            );
            eprintln!(
                "case {case} ({rings} rings, {}): {angle:.1} deg: grid {grid_error:.3} deg in {grid_time:.2} s -> {error:.4} deg in {time:.2} s, {} steps, {:.0} ms",
                if patch { "patch" } else { "point" },
                plan["refinement_steps"],
                plan["refinement_ms"].as_f64().unwrap()
            );
            assert!(error <= 0.5, "case {case}: {target} lands {error} deg off");
            assert!(
                (reported - error).abs() <= 0.1,
                "reported {reported}, replayed {error}"
            );
            assert_eq!(plan["within_tolerance"], true);
            if rings == 3 {
                assert!(
                    time <= 1.1 * grid_time,
                    "case {case}: {time} s vs the grid's {grid_time} s"
                );
            }
            landed += 1;
            by_rings[rings] += 1;
        }
    }
    assert!(landed >= 18, "only {landed} of 24 plans were reachable");
    assert!(
        by_rings[2] >= 4 && by_rings[3] >= 4 && by_rings[4] >= 4,
        "{by_rings:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--strict` turns a plan that cannot land within `--tolerance-deg` into a non-zero exit
/// with the reason; without it the same plan warns. A tolerance that is no angle is an
/// error.
#[test]
fn strict_plans_fail_when_they_cannot_land() {
    let dir = temp_dir("strict");
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_ringsweep"))
            .current_dir(&dir)
            .env("XDG_RUNTIME_DIR", &dir)
            .args(["plan", "two-rings-sphere", "--target", "0,0,1,90"])
            .args(extra)
            .output()
            .unwrap()
    };
    // Nothing lands within a nanodegree: a tolerance no plan can meet.
    let warned = run(&["--tolerance-deg", "1e-12"]);
    assert!(warned.status.success());
    assert!(String::from_utf8_lossy(&warned.stderr).contains("warning: the plan ends"));
    let strict = run(&["--tolerance-deg", "1e-12", "--strict"]);
    assert!(!strict.status.success());
    assert!(String::from_utf8_lossy(&strict.stderr).contains("--strict"));
    for bad in ["0", "-1", "nan"] {
        let output = run(&["--tolerance-deg", bad]);
        assert!(
            !output.status.success(),
            "--tolerance-deg {bad} was accepted"
        );
        assert!(String::from_utf8_lossy(&output.stderr).contains("--tolerance-deg"));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The plan's segments replayed here with the contacts re-found as the object turns:
/// classical Runge–Kutta (RK4) on Ṙ = [ω(R, s)]× R in steps of at most `step_deg`, ω the
/// f64 solve on the layout turned by R (an integrator of its own, not the plan's).
fn replayed_turning(preset: &Preset, plan: &serde_json::Value, step_deg: f64) -> DQuat {
    replay_rk4(preset, plan, step_deg, &mut |_| {})
}

/// The RK4 replay of [`replayed_turning`], calling `visit` with every orientation it steps
/// to.
fn replay_rk4(
    preset: &Preset,
    plan: &serde_json::Value,
    step_deg: f64,
    visit: &mut dyn FnMut(DQuat),
) -> DQuat {
    let settings = SolverSettings::default();
    let omega = |speeds: &[f64], r: DQuat| {
        let layout = preset.layout.turned(r).unwrap();
        solve_dissipation(&layout.samples(speeds), &settings).omega_rad_s
    };
    // Ṙ = [ω]× R as a quaternion: q̇ = ½ (0, ω) q.
    let derivative = |speeds: &[f64], q: DQuat| {
        let w = omega(speeds, q.normalize());
        DQuat::from_xyzw(w.x, w.y, w.z, 0.0) * q * 0.5
    };
    let mut q = DQuat::IDENTITY;
    for segment in plan["segments"].as_array().unwrap() {
        let speeds = segment_speeds(segment);
        let duration = segment["duration_s"].as_f64().unwrap();
        let rate = omega(&speeds, q).length();
        let steps = ((rate * duration).to_degrees() / step_deg).ceil().max(1.0) as usize;
        let h = duration / steps as f64;
        for _ in 0..steps {
            let k1 = derivative(&speeds, q);
            let k2 = derivative(&speeds, q + k1 * (0.5 * h));
            let k3 = derivative(&speeds, q + k2 * (0.5 * h));
            let k4 = derivative(&speeds, q + k3 * h);
            q = (q + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)).normalize();
            visit(q);
        }
    }
    q
}

/// The cube (three-rings-sphere's hand on a 50 mm cube, 90° about z). Its contacts
/// must cross the cube's edges to get there (every ring's ray ends on another face), so
/// with the default 1 mm edge margin `plan` refuses it, naming the rings; with fingers
/// allowed to roll over edges (`edge_margin_mm = 0`) the plan of the per-orientation
/// value iteration, refined, lands when replayed here by an independent integration (RK4,
/// contacts re-found at every stage) within the grid resolution, as it reports. A turn the
/// cube can make without crossing an edge is planned with the default margin and every
/// ring holds the cube all along the independent replay.
#[test]
fn a_cube_plan_lands_when_replayed_with_the_contacts_re_found() {
    let dir = temp_dir("cube");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("presets/cube-three-rings.toml");
    let refused = common::ringsweep_in(
        &dir,
        &["plan", path.to_str().unwrap(), "--target", "0,0,1,90"],
    );
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success(), "{stderr}");
    for ring in ["thumb", "index", "middle"] {
        assert!(
            stderr.contains(&format!("ring `{ring}` touches another face")),
            "{stderr}"
        );
    }
    assert!(stderr.contains("edge_margin_mm = 1"), "{stderr}");

    // A 12° turn about z keeps every contact on its face (each is at least 15° from an
    // edge): planned with the default margin, every grasp usable along the replay.
    let preset = Preset::load(&path).unwrap();
    let small = plan(&dir, &path, "0,0,1,12").expect("a 12 deg turn of the cube");
    assert_eq!(small["grasp_usable_throughout"], true, "{small}");
    assert!(
        small["per_orientation"]["usable_fraction"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    let small_target = DQuat::from_axis_angle(glam::DVec3::Z, 12f64.to_radians());
    let (reached, holds) = replayed_turning_holding(&preset, &small, 0.25);
    assert!(
        angle_deg(reached * small_target.inverse()) <= 0.5,
        "{small}"
    );
    assert!(holds, "a ring lets go along the independent replay");

    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("[object]", "[grasp]\nedge_margin_mm = 0.0\n\n[object]");
    let rolling = dir.join("cube-rolling.toml");
    std::fs::write(&rolling, &text).unwrap();
    let preset = Preset::load(&rolling).unwrap();
    assert!(preset.layout.contacts_move());
    let target_axis = glam::DVec3::Z;
    let target = DQuat::from_axis_angle(target_axis, 90f64.to_radians());
    let report = plan(&dir, &rolling, "0,0,1,90").expect("the cube plan");
    assert_eq!(report["contacts_move"], true);
    let per_orientation = &report["per_orientation"];
    assert_eq!(
        per_orientation["usable_fraction"].as_f64(),
        Some(1.0),
        "{report}"
    );
    assert!(per_orientation["solves"].as_u64().unwrap() > 1_000_000);
    assert_eq!(report["grasp_usable_throughout"], true);
    let reached = replayed_turning(&preset, &report, 0.25);
    let error = angle_deg(reached * target.inverse());
    let reported = report["final_error_deg"].as_f64().unwrap();
    eprintln!(
        "cube 90 deg about z: replayed here {error:.3} deg off, plan reports {reported:.3} deg; the grid plan was {:.2} deg off",
        report["grid_final_error_deg"].as_f64().unwrap()
    );
    let grid_deg = report["grid_deg"].as_f64().unwrap();
    assert!(error <= grid_deg.min(8.0), "{error} deg off");
    assert!(
        (error - reported).abs() <= 0.1,
        "reported {reported} deg, replayed {error} deg"
    );
    // With the contacts held where they start, the same segments end elsewhere: the
    // re-finding matters.
    let frozen = angle_deg(replayed(&preset, &report) * target.inverse());
    assert!(
        frozen > 1.0,
        "held contacts land too ({frozen} deg): the test would not tell"
    );
}

/// [`replayed_turning`], and whether every ring holds the object (the preset's grasp
/// limits, on the face it starts on) at every step of the replay.
fn replayed_turning_holding(
    preset: &Preset,
    plan: &serde_json::Value,
    step_deg: f64,
) -> (DQuat, bool) {
    let start: Vec<_> = preset
        .layout
        .grasps(DQuat::IDENTITY, &preset.grasp)
        .iter()
        .map(|g| g.face)
        .collect();
    let mut holds = true;
    let reached = replay_rk4(preset, plan, step_deg, &mut |q| {
        holds &= preset
            .layout
            .grasps(q, &preset.grasp)
            .iter()
            .zip(&start)
            .all(|(g, face)| g.usable() && g.face == *face);
    });
    (reached, holds)
}

/// `plan --tour all` on three rings (the paper's lettered-sphere experiment): every face
/// comes up once, each leg lands, and replayed here leg after leg from where the last one
/// ended, each face ends up within a degree of up; a cube is refused with the reason.
#[test]
fn a_tour_brings_every_face_up_once_and_each_leg_lands() {
    let dir = temp_dir("tour");
    let output = common::ringsweep_ok(
        &dir,
        &["plan", "three-rings-sphere", "--tour", "all", "--json"],
    );
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let faces: Vec<&str> = report["faces_in_order"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    let mut sorted = faces.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, ["+x", "+y", "+z", "-x", "-y", "-z"]);
    let preset = Preset::bundled("three-rings-sphere").unwrap();
    let mut at = DQuat::IDENTITY;
    let mut total = 0.0;
    for (leg, face) in report["legs"].as_array().unwrap().iter().zip(&faces) {
        let reached = replayed(&preset, leg) * at;
        let direction = match *face {
            "+x" => glam::DVec3::X,
            "-x" => -glam::DVec3::X,
            "+y" => glam::DVec3::Y,
            "-y" => -glam::DVec3::Y,
            "+z" => glam::DVec3::Z,
            _ => -glam::DVec3::Z,
        };
        let off = (reached * direction)
            .angle_between(glam::DVec3::Z)
            .to_degrees();
        assert!(off < 1.0, "face {face} ends {off} deg from up");
        assert!(leg["final_error_deg"].as_f64().unwrap() <= 0.5);
        total += leg["time_s"].as_f64().unwrap();
        at = reached;
    }
    assert!((total - report["total_time_s"].as_f64().unwrap()).abs() < 1e-9);
    eprintln!(
        "tour {faces:?}: {:.2} s modelled ({:.2} s on the grid)",
        report["total_time_s"].as_f64().unwrap(),
        report["grid_total_time_s"].as_f64().unwrap()
    );
    let cube = Command::new(env!("CARGO_BIN_EXE_ringsweep"))
        .current_dir(&dir)
        .env("XDG_RUNTIME_DIR", &dir)
        .args(["plan", "cube-precision", "--tour", "all"])
        .output()
        .unwrap();
    assert!(!cube.status.success());
    assert!(String::from_utf8_lossy(&cube.stderr).contains("--tour needs a sphere"));
}
