//! The command line as a user meets it: outputs, JSON keys and one-line errors.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::{Command, Output};

mod common;

fn ringsweep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ringsweep"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run ringsweep")
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn solve_json(preset: &str, speeds: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["solve", preset, "--speeds", speeds, "--json"];
    args.extend_from_slice(extra);
    let output = ringsweep(&args);
    assert!(output.status.success(), "{}", stderr(&output));
    serde_json::from_str(&stdout(&output)).expect("solve --json prints one JSON object")
}

fn vec3(value: &serde_json::Value) -> [f64; 3] {
    let a = value.as_array().expect("an array");
    assert_eq!(a.len(), 3);
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

#[test]
fn solve_json_has_the_documented_keys_and_balances_torque_on_every_bundled_preset() {
    let list = stdout(&ringsweep(&["presets"]));
    let names: Vec<&str> = list
        .lines()
        .map(|l| l.split_whitespace().next().unwrap())
        .collect();
    assert!(names.len() >= 5, "{list}");
    for name in names {
        let preset = ringsweep::preset::Preset::bundled(name).unwrap();
        let speeds: Vec<String> = (0..preset.layout.rings.len())
            // Not alternating in sign: four rings at ±x, ±y with +,−,+,− cancel exactly.
            .map(|i| ["10", "-6", "3", "8"][i % 4].to_owned())
            .collect();
        let report = solve_json(name, &speeds.join(","), &[]);
        for key in [
            "omega_rad_s",
            "axis",
            "speed_rad_s",
            "iterations",
            "residual_torque_rel",
            "underdetermined",
            "rings",
            "omega_paper_rad_s",
        ] {
            assert!(report.get(key).is_some(), "{name}: no key {key}");
        }
        assert!(
            report["residual_torque_rel"].as_f64().unwrap() < 1e-6,
            "{name}"
        );
        let rings = report["rings"].as_array().unwrap();
        assert_eq!(rings.len(), preset.layout.rings.len());
        for ring in rings {
            for key in [
                "label",
                "contact_mm",
                "normal",
                "belt_dir",
                "slip_mm_s",
                "sticking",
            ] {
                assert!(ring.get(key).is_some(), "{name}: ring has no key {key}");
            }
        }
        let omega = vec3(&report["omega_rad_s"]);
        let paper = vec3(&report["omega_paper_rad_s"]);
        let difference: f64 = omega.iter().zip(&paper).map(|(a, b)| (a - b).powi(2)).sum();
        assert!(
            difference.sqrt() > 1e-3,
            "{name}: models agree for unequal speeds"
        );
    }
}

#[test]
fn model_flag_switches_the_primary_answer() {
    let dissipation = solve_json("three-rings-sphere", "10,-6,3", &[]);
    let paper = solve_json("three-rings-sphere", "10,-6,3", &["--model", "paper"]);
    assert_eq!(paper["model"], "paper");
    assert_eq!(
        vec3(&paper["omega_rad_s"]),
        vec3(&dissipation["omega_paper_rad_s"])
    );
}

#[test]
fn text_output_shows_omega_and_every_ring() {
    let output = ringsweep(&[
        "solve",
        "presets/three-rings-sphere.toml",
        "--speeds",
        "10,-6,3",
    ]);
    assert!(output.status.success());
    let text = stdout(&output);
    for part in [
        "omega_rad_s",
        "axis",
        "residual",
        "paper model",
        "thumb",
        "index",
        "middle",
    ] {
        assert!(text.contains(part), "no `{part}` in\n{text}");
    }
}

#[test]
fn bad_inputs_exit_non_zero_with_one_line_naming_the_problem() {
    let dir = std::env::temp_dir().join(format!("ringsweep-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad_preset = dir.join("bad.toml");
    std::fs::write(
        &bad_preset,
        "[object]\nshape = \"sphere\"\nradius_mm = 30\n[[rings]]\ndirection = [1, 0, 0]\nfinger_axis = [0, 0, 1]\nnormal_force_n = -2\n",
    )
    .unwrap();
    let bad_preset = bad_preset.to_string_lossy().into_owned();
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["solve", "three-rings-sphere", "--speeds", "10,-6"],
            &["--speeds", "2 value", "3 ring"],
        ),
        (
            &["solve", "three-rings-sphere", "--speeds", "10,-6,abc"],
            &["--speeds", "`abc`", "not a finite number"],
        ),
        (
            &["solve", "three-rings-sphere", "--speeds", "10,-6,nan"],
            &["`nan`"],
        ),
        (
            &["solve", "three-rings-sphere", "--speeds", "12,-6,3"],
            &["12", "thumb", "max_speed_mm_s"],
        ),
        (
            &["solve", "three-rings-sphere", "--speeds", "-6,-12,3"],
            &["-12", "index", "max_speed_mm_s"],
        ),
        (
            &["solve", "missing/preset.toml", "--speeds", "1"],
            &["missing/preset.toml"],
        ),
        (
            &["solve", "no-such-preset", "--speeds", "1"],
            &["no-such-preset", "bundled"],
        ),
        (
            &["solve", &bad_preset, "--speeds", "1"],
            &[&bad_preset, "normal_force_n", "> 0"],
        ),
    ];
    for (args, expected) in cases {
        let output = ringsweep(args);
        assert!(!output.status.success(), "{args:?} succeeded");
        let message = stderr(&output);
        assert_eq!(
            message.trim_end().lines().count(),
            1,
            "{args:?}: not one line:\n{message}"
        );
        assert!(message.starts_with("error: "), "{message}");
        assert!(!message.contains("panicked"), "{message}");
        for part in *expected {
            assert!(
                message.contains(part),
                "{args:?}: `{message}` lacks `{part}`"
            );
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn presets_lists_every_bundled_preset_with_its_description() {
    let output = ringsweep(&["presets"]);
    assert!(output.status.success());
    let text = stdout(&output);
    for (name, _) in ringsweep::preset::BUNDLED {
        let line = text.lines().find(|l| l.starts_with(name)).unwrap();
        assert!(line.len() > name.len() + 10, "no description: {line}");
    }
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ringsweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

const SMALL_SWEEP: &str = r#"
name = "small-sweep"
description = "two rings, three tilts"
[object]
shape = "sphere"
radius_mm = 30.0
[[rings]]
label = "thumb"
direction = [1.0, 0.0, 0.2]
finger_axis = [0.0, 0.0, 1.0]
[[rings]]
label = "index"
direction = [-1.0, 0.0, 0.2]
finger_axis = [0.0, 0.0, 1.0]
[sweep]
speed_samples = 2048
tilt_deg = { from = 15.0, to = 75.0, steps = 3 }
[detour]
grid_deg = 30.0
targets = 64
"#;

#[test]
fn sweep_writes_summary_coverage_detours_and_manifest() {
    let out = temp_dir("sweep");
    std::fs::create_dir_all(&out).unwrap();
    let preset = out.join("small-sweep.toml");
    std::fs::write(&preset, SMALL_SWEEP).unwrap();
    let results = out.join("results");
    for backend in ["cpu", "auto"] {
        let output = ringsweep(&[
            "sweep",
            preset.to_str().unwrap(),
            "--out",
            results.to_str().unwrap(),
            "--backend",
            backend,
        ]);
        assert!(output.status.success(), "{}", stderr(&output));
        let log = stderr(&output);
        assert!(
            log.contains("progress") && log.contains("solves/s"),
            "{log}"
        );
        let table = stdout(&output);
        assert!(
            table.contains("detour") && table.contains("unreachable"),
            "{table}"
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(results.join("summary.json")).unwrap())
                .unwrap();
        let setups = summary["setups"].as_array().unwrap();
        assert_eq!(setups.len(), 3);
        for key in [
            "tilt_deg",
            "directions",
            "coverage_2deg",
            "coverage_5deg",
            "coverage_10deg",
            "max_gap_deg",
            "orthogonality",
            "axis_speed_max_rad_s",
            "axis_speed_mean_rad_s",
            "stall_fraction",
            "detour_mean",
            "detour_median",
            "detour_p95",
            "detour_max",
            "direct_fraction",
            "unreachable_fraction",
            "energy_per_rad_mean_mj",
            "energy_per_rad_median_mj",
        ] {
            assert!(setups[0].get(key).is_some(), "summary.json has no {key}");
        }
        // The least energy per radian over reached axes: positive, and energy.npy holds
        // the same pixels with the same mean.
        let (mean, median) = (
            setups[0]["energy_per_rad_mean_mj"].as_f64().unwrap(),
            setups[0]["energy_per_rad_median_mj"].as_f64().unwrap(),
        );
        assert!(median > 0.0 && mean > 0.0, "mean {mean} median {median}");
        let (shape, energy) = common::read_npy(&results.join("energy.npy"));
        assert_eq!(shape, (3, 12 * 32 * 32));
        let row0: Vec<f32> = energy[..12 * 32 * 32].to_vec();
        let reached: Vec<f64> = row0
            .iter()
            .filter(|e| !e.is_nan())
            .map(|&e| f64::from(e))
            .collect();
        assert_eq!(
            reached.len() as u64,
            setups[0]["reached_pixels"].as_u64().unwrap()
        );
        let npy_mean = reached.iter().sum::<f64>() / reached.len() as f64;
        assert!(
            (npy_mean - mean).abs() <= 1e-6 * mean,
            "energy.npy mean {npy_mean} summary {mean}"
        );
        assert_eq!(setups[1]["tilt_deg"], serde_json::json!([45.0, 45.0]));
        assert_eq!(
            setups[1]["unreachable_fraction"], 0.0,
            "two non-parallel axes reach everything"
        );
        let csv = std::fs::read_to_string(results.join("summary.csv")).unwrap();
        assert_eq!(csv.lines().count(), 4);
        assert!(csv.lines().next().unwrap().contains("coverage_5deg,"));
        assert!(csv.lines().next().unwrap().contains("detour_mean"));
        let (rows, columns) = common::read_npy(&results.join("coverage.npy")).0;
        assert_eq!((rows, columns), (3, 12 * 32 * 32));
        assert_eq!(
            common::read_npy(&results.join("coverage_unambiguous.npy")).0,
            (3, 12 * 32 * 32)
        );
        let header = csv.lines().next().unwrap();
        assert!(
            header.contains("ambiguous_fraction") && header.contains("ambiguous_axis_fraction")
        );
        // Every ring parameter and the object, one column each.
        for column in [
            "finger_axis_thumb_z",
            "normal_force_n_index",
            "friction_thumb",
            "belt_width_mm_index",
            "max_speed_mm_s_thumb",
            "object_shape",
            "object_radius_mm",
        ] {
            assert!(header.split(',').any(|c| c == column), "{column}: {header}");
        }
        for map in ["detour_90.npy", "detour_180.npy"] {
            assert_eq!(common::read_npy(&results.join(map)).0, (3, 12 * 8 * 8));
        }
        let manifest: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(results.join("manifest.json")).unwrap())
                .unwrap();
        assert_eq!(manifest["solves"], 3 * 2048);
        assert!(manifest["adapter"].as_str().unwrap().len() > 3);
        // The layout swept: the object and every ring parameter.
        let layout = &manifest["layout"];
        assert_eq!(layout["object"]["shape"], "sphere");
        assert_eq!(layout["object"]["radius_mm"], 30.0);
        let rings = layout["rings"].as_array().unwrap();
        assert_eq!(rings.len(), 2);
        assert_eq!(rings[0]["label"], "thumb");
        assert_eq!(rings[1]["direction"], serde_json::json!([-1.0, 0.0, 0.2]));
        assert_eq!(rings[1]["finger_axis"], serde_json::json!([0.0, 0.0, 1.0]));
        for key in [
            "tilt_deg",
            "normal_force_n",
            "friction",
            "belt_width_mm",
            "max_speed_mm_s",
        ] {
            assert!(rings[0][key].as_f64().unwrap().is_finite(), "{key}");
        }
        let mut files: Vec<String> = std::fs::read_dir(&results)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        files.sort();
        assert_eq!(
            files,
            [
                "coverage.npy",
                "coverage_unambiguous.npy",
                "detour_180.npy",
                "detour_90.npy",
                "detour_setup_0.png",
                "detour_setup_1.png",
                "detour_setup_2.png",
                "energy.npy",
                "manifest.json",
                "summary.csv",
                "summary.json"
            ]
        );
        let figure = image::open(results.join("detour_setup_1.png"))
            .unwrap()
            .to_rgb8();
        assert_eq!(figure.dimensions(), (1600, 640));
        common::assert_drawn(&figure, "detour_setup_1.png");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn interrupting_a_large_sweep_leaves_nothing_that_looks_complete() {
    let out = temp_dir("cancel");
    let mut child = Command::new(env!("CARGO_BIN_EXE_ringsweep"))
        .args(["sweep", "stress-1e8", "--out", out.to_str().unwrap()])
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait for the sweep to start (its first progress line), then interrupt it.
    let mut stderr_pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut stderr_pipe, &mut text).unwrap();
        text
    });
    let started = std::time::Instant::now();
    while !out.exists() && started.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    let log = reader.join().unwrap();
    assert!(!status.success(), "an interrupted sweep must fail: {log}");
    assert!(log.contains("1e8") || log.contains("1.00e8"), "{log}");
    assert!(log.contains("cancelled"), "{log}");
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "files left after cancel: {left:?}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn without_an_adapter_auto_warns_once_and_gpu_fails_with_the_reason() {
    let out = temp_dir("noadapter");
    let run = |backend: &str| {
        Command::new(env!("CARGO_BIN_EXE_ringsweep"))
            .args([
                "sweep",
                "two-rings-sphere",
                "--out",
                out.to_str().unwrap(),
                "--backend",
                backend,
            ])
            // An ICD list naming nothing: the Vulkan loader finds no device.
            .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
            .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
            .output()
            .unwrap()
    };
    let gpu = run("gpu");
    assert!(!gpu.status.success());
    let message = stderr(&gpu);
    assert_eq!(message.trim_end().lines().count(), 1, "{message}");
    assert!(
        message.contains("--backend gpu") && message.contains("no GPU adapter"),
        "{message}"
    );
    let auto = run("auto");
    assert!(auto.status.success(), "{}", stderr(&auto));
    let log = stderr(&auto);
    let warnings: Vec<&str> = log.lines().filter(|l| l.starts_with("warning:")).collect();
    assert_eq!(warnings.len(), 1, "{log}");
    assert!(warnings[0].contains("CPU twin"), "{log}");
    assert!(out.join("manifest.json").exists());
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_plan_replayed_through_solve_lands_on_its_target() {
    let target = [0.3, -0.5, 0.8];
    let angle_deg: f64 = 120.0;
    let output = ringsweep(&[
        "plan",
        "three-rings-sphere",
        "--target",
        "0.3,-0.5,0.8,120",
        "--json",
        "--backend",
        "cpu",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let plan: serde_json::Value = serde_json::from_str(&stdout(&output)).unwrap();
    for key in [
        "segments",
        "total_time_s",
        "detour_factor",
        "final_error_deg",
    ] {
        assert!(plan.get(key).is_some(), "plan has no {key}");
    }
    let grid_deg = plan["grid_deg"].as_f64().unwrap();
    assert!(plan["final_error_deg"].as_f64().unwrap() < grid_deg);
    assert!(plan["detour_factor"].as_f64().unwrap() >= 0.9);
    // Replay: solve each segment's speeds, turn by ω · duration, compose.
    let mut rotation = glam::DQuat::IDENTITY;
    let segments = plan["segments"].as_array().unwrap();
    assert!(!segments.is_empty());
    for segment in segments {
        let speeds: Vec<String> = segment["speeds_mm_s"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_f64().unwrap().to_string())
            .collect();
        let duration = segment["duration_s"].as_f64().unwrap();
        let solved = solve_json("three-rings-sphere", &speeds.join(","), &[]);
        let omega = glam::DVec3::from_array(vec3(&solved["omega_rad_s"]));
        rotation = glam::DQuat::from_scaled_axis(omega * duration) * rotation;
    }
    let wanted = glam::DQuat::from_axis_angle(
        glam::DVec3::from_array(target).normalize(),
        angle_deg.to_radians(),
    );
    let error = (rotation * wanted.inverse()).normalize();
    let error_deg = (2.0 * error.w.abs().min(1.0).acos()).to_degrees();
    assert!(
        error_deg < grid_deg,
        "replay misses by {error_deg} deg (grid {grid_deg})"
    );
}

#[test]
fn an_unreachable_plan_or_a_bad_target_is_a_clear_error() {
    for (target, expected) in [
        ("1,2,3", "4 numbers"),
        ("0,0,0,90", "zero vector"),
        ("1,0,x,90", "`x`"),
    ] {
        let output = ringsweep(&[
            "plan",
            "three-rings-sphere",
            "--target",
            target,
            "--backend",
            "cpu",
        ]);
        assert!(!output.status.success());
        let message = stderr(&output);
        assert!(
            message.contains(expected) && message.trim_end().lines().count() == 1,
            "{message}"
        );
    }
}

#[test]
fn compare_writes_both_tables_and_the_figure_and_reuses_its_cache() {
    let out = temp_dir("compare");
    let args = [
        "compare",
        "presets/two-rings-sphere.toml",
        "presets/three-rings-sphere.toml",
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ];
    let first = ringsweep(&args);
    assert!(first.status.success(), "{}", stderr(&first));
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3);
    assert!(lines[0].starts_with("preset,rings,coverage_2deg") && lines[0].contains("detour_mean"));
    assert!(
        lines[1].starts_with("two-rings-sphere,2,")
            && lines[2].starts_with("three-rings-sphere,3,")
    );
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(md.contains("| two-rings-sphere | 2 |") && md.contains("| three-rings-sphere | 3 |"));
    let figure = image::open(out.join("compare.png")).unwrap().to_rgb8();
    assert_eq!(figure.width(), 1600);
    common::assert_drawn(&figure, "compare.png");
    let second = ringsweep(&args);
    assert!(second.status.success());
    assert!(
        stderr(&second).contains("from cache"),
        "{}",
        stderr(&second)
    );
    assert_eq!(
        std::fs::read_to_string(out.join("compare.csv")).unwrap(),
        csv
    );
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn models_maps_the_gap_between_the_two_equilibria() {
    let out = temp_dir("models");
    let output = ringsweep(&[
        "models",
        "three-rings-sphere",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = stdout(&output);
    assert!(
        text.contains("mean") && text.contains("3072 speed directions"),
        "{text}"
    );
    let figure = image::open(out.join("models.png")).unwrap().to_rgb8();
    assert_eq!(figure.dimensions(), (1600, 720));
    common::assert_drawn(&figure, "models.png");
    let two = ringsweep(&["models", "two-rings-sphere", "--out", out.to_str().unwrap()]);
    assert!(!two.status.success() && stderr(&two).contains("needs exactly 3"));
    std::fs::remove_dir_all(&out).unwrap();
}

/// `solve --orientation`: the object turned from its preset pose; the report shows the
/// orientation and the re-found contacts; a cube turned 90° about a face axis and a sphere
/// at any orientation give the same ω; a bad orientation is refused in one line.
#[test]
fn solve_with_an_orientation_re_finds_the_contacts_on_the_turned_object() {
    let speeds = "6,-3,1.5";
    let cube = solve_json("cube-precision", speeds, &[]);
    let cube_turned = solve_json("cube-precision", speeds, &["--orientation", "0,0,1,90"]);
    let cube_oblique = solve_json("cube-precision", speeds, &["--orientation", "0,0,1,30"]);
    assert_eq!(cube_turned["orientation"]["angle_deg"], 90.0);
    assert_eq!(vec3(&cube_turned["orientation"]["axis"]), [0.0, 0.0, 1.0]);
    let (a, b, c) = (
        vec3(&cube["omega_rad_s"]),
        vec3(&cube_turned["omega_rad_s"]),
        vec3(&cube_oblique["omega_rad_s"]),
    );
    for k in 0..3 {
        assert!((a[k] - b[k]).abs() < 1e-9, "{a:?} vs {b:?}");
    }
    assert!(
        (0..3).any(|k| (a[k] - c[k]).abs() > 1e-3),
        "30 degrees moves the contacts: {a:?} vs {c:?}"
    );
    let contact = vec3(&cube_oblique["rings"][0]["contact_mm"]);
    let unturned = vec3(&cube["rings"][0]["contact_mm"]);
    assert!((0..3).any(|k| (contact[k] - unturned[k]).abs() > 0.1));
    let sphere = solve_json("three-rings-sphere", speeds, &[]);
    let sphere_turned = solve_json("three-rings-sphere", speeds, &["--orientation", "1,2,3,77"]);
    let (s, t) = (
        vec3(&sphere["omega_rad_s"]),
        vec3(&sphere_turned["omega_rad_s"]),
    );
    for k in 0..3 {
        assert!((s[k] - t[k]).abs() < 1e-9);
    }
    let text = stdout(&ringsweep(&[
        "solve",
        "cube-precision",
        "--speeds",
        speeds,
        "--orientation",
        "0,0,1,30",
    ]));
    assert!(
        text.contains("orientation   30.000 deg about [0, 0, 1]"),
        "{text}"
    );
    // Turned 44° about z, the thumb's ray (+x) meets the cube 0.9 mm from an edge: the
    // grasp is unusable there, said in the JSON and on stderr.
    let near_edge = ringsweep(&[
        "solve",
        "cube-precision",
        "--speeds",
        speeds,
        "--orientation",
        "0,0,1,44",
        "--json",
    ]);
    assert!(near_edge.status.success());
    let report: serde_json::Value = serde_json::from_str(&stdout(&near_edge)).unwrap();
    assert_eq!(report["usable"], false);
    let thumb = &report["rings"][0];
    assert_eq!(thumb["usable"], false);
    assert!(thumb["edge_distance_mm"].as_f64().unwrap() < 1.0);
    assert!(
        stderr(&near_edge).contains("cannot hold the object"),
        "{}",
        stderr(&near_edge)
    );
    assert_eq!(cube["usable"], true);
    assert!((cube["rings"][0]["normal_angle_deg"].as_f64().unwrap()).abs() < 1e-6);
    for (bad, says) in [
        ("0,0,1", "AX,AY,AZ,DEG"),
        ("0,0,0,30", "zero vector"),
        ("0,0,1,x", "`x` is not a finite number"),
    ] {
        let output = ringsweep(&[
            "solve",
            "cube-precision",
            "--speeds",
            speeds,
            "--orientation",
            bad,
        ]);
        assert!(!output.status.success());
        let message = stderr(&output);
        assert!(
            message.contains("--orientation") && message.contains(says),
            "{bad}: {message}"
        );
    }
}

#[test]
fn bench_times_the_whole_sweep_beside_the_kernel_in_rounds() {
    let output = ringsweep(&[
        "bench",
        "--json",
        "--gpu-solves",
        "16384",
        "--cpu-solves",
        "2048",
        "--sweep-samples",
        "4096",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_str(&stdout(&output)).expect("bench --json");
    let sweeps = json["sweep"].as_array().expect("sweep entries");
    let gpu_opens = ringsweep::engine::Backend::open(ringsweep::engine::BackendChoice::Gpu).is_ok();
    let expected: &[&str] = if gpu_opens { &["gpu", "cpu"] } else { &["cpu"] };
    if !gpu_opens {
        common::skip_part_or_fail(
            "the GPU half of bench_times_the_whole_sweep_beside_the_kernel_in_rounds",
            common::REQUIRE_GPU,
            "no GPU adapter opens",
            "install a Vulkan driver, e.g. Debian's mesa-vulkan-drivers (lavapipe)",
        );
    }
    let backends: Vec<&str> = sweeps
        .iter()
        .map(|w| w["backend"].as_str().unwrap())
        .collect();
    assert_eq!(backends, expected);
    for w in sweeps {
        let backend = w["backend"].as_str().unwrap();
        let rounds: Vec<f64> = w["round_ratios"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_f64().unwrap())
            .collect();
        assert_eq!(rounds.len(), 5, "{backend}: {w}");
        // The ratio reported is the median round's, and its figures are that round's.
        let mut sorted = rounds.clone();
        sorted.sort_by(f64::total_cmp);
        let ratio = w["ratio"].as_f64().unwrap();
        assert_eq!(ratio, sorted[2], "{backend}: {w}");
        let solves = w["solves"].as_f64().unwrap();
        let seconds = w["seconds"].as_f64().unwrap();
        let kernel = w["kernel_solves_per_s"].as_f64().unwrap();
        assert!(solves >= 19.0 * w["speed_samples"].as_f64().unwrap(), "{w}");
        assert!(seconds > 0.0 && kernel > 0.0, "{w}");
        assert!((solves / seconds / kernel - ratio).abs() < 1e-9, "{w}");
        assert!(rounds.iter().all(|r| r.is_finite() && *r > 0.0), "{w}");
        if backend == "gpu" {
            assert_eq!(w["kernel_timing"], "interleaved", "{w}");
            assert!(w["kernel_timings"].as_u64().unwrap() >= 1, "{w}");
            assert_eq!(w["kernel_solves_each"], 16384, "{w}");
        } else {
            assert_eq!(w["kernel_timing"], "before and after", "{w}");
            assert_eq!(w["kernel_solves_each"], 2048, "{w}");
        }
    }
}
