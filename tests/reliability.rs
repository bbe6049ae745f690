//! Reliability (issue "interrupts, large turns, output paths, CSV, full streams, extreme
//! inputs"): each test drives the real binary the way a hostile but realistic user would,
//! one test per defect found on the first version.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn binary() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_ringsweep"));
    command.env("XDG_RUNTIME_DIR", xdg_runtime_dir());
    command
}

fn xdg_runtime_dir() -> PathBuf {
    let dir = std::env::temp_dir().join("ringsweep-test-xdg");
    let _ = std::fs::create_dir_all(&dir);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
    }
    dir
}

fn run_in(dir: &Path, args: &[&str]) -> Output {
    binary().current_dir(dir).args(args).output().unwrap()
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ringsweep-rel-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// Starts `sweep PRESET --out DIR` with `extra` arguments, waits `after`, sends SIGTERM and
/// returns (exit status, seconds from the signal to the exit).
fn interrupt_sweep(preset: &str, out: &Path, extra: &[&str], after: Duration) -> (i32, f64) {
    let mut child = binary()
        .args(["sweep", preset, "--out", out.to_str().unwrap()])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(after);
    assert!(
        child.try_wait().unwrap().is_none(),
        "{preset} finished before the interrupt: the test checks nothing"
    );
    let sent = Instant::now();
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let status = child.wait().unwrap();
    (status.code().unwrap_or(-1), sent.elapsed().as_secs_f64())
}

/// Defect 1: An interrupt during the detour value iteration (study-3-rings: 19 setups, about a
/// second of detours each) and during one large setup on the CPU backend (stress-1e7)
/// stops within two seconds, exits non-zero and leaves nothing in the output folder.
#[test]
fn interrupts_stop_long_phases_within_seconds_and_leave_nothing() {
    for (preset, extra, after) in [
        ("study-3-rings", &[][..], Duration::from_millis(3500)),
        (
            "study-3-rings",
            &["--backend", "cpu"][..],
            Duration::from_millis(3500),
        ),
        (
            "stress-1e7",
            &["--backend", "cpu"][..],
            Duration::from_millis(2500),
        ),
    ] {
        let out = temp_dir("interrupt");
        let (code, seconds) = interrupt_sweep(preset, &out, extra, after);
        assert_ne!(code, 0, "{preset} {extra:?}: an interrupted sweep exited 0");
        assert!(
            seconds < 2.0,
            "{preset} {extra:?}: {seconds:.2} s from the interrupt to the exit"
        );
        assert_eq!(files_in(&out), Vec::<String>::new(), "{preset} {extra:?}");
        std::fs::remove_dir_all(&out).unwrap();
    }
}

fn plan_json(target: &str) -> serde_json::Value {
    let dir = temp_dir("plan");
    let output = run_in(
        &dir,
        &["plan", "three-rings-sphere", "--target", target, "--json"],
    );
    assert!(
        output.status.success(),
        "{target}: {}",
        text(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}

/// Defect 2: `plan` takes any finite angle: turns of 180° and more are reduced to (−180°, 180°],
/// a full turn is an empty plan of zero time, and the detour factor is never below 1.
#[test]
fn plan_takes_any_finite_angle() {
    for (angle, turn) in [
        ("180", 180.0),
        ("-180", 180.0),
        ("270", -90.0),
        ("361", 1.0),
        ("540", 180.0),
        ("1e9", -80.0),
    ] {
        let plan = plan_json(&format!("0,0,1,{angle}"));
        assert_eq!(plan["turn_angle_deg"].as_f64().unwrap(), turn, "{angle}");
        let factor = plan["detour_factor"].as_f64().unwrap();
        assert!(factor >= 1.0, "{angle}: detour factor {factor}");
        assert!(!plan["segments"].as_array().unwrap().is_empty(), "{angle}");
        let error = plan["final_error_deg"].as_f64().unwrap();
        assert!(error < 1.0, "{angle}: lands {error} deg off");
    }
    for angle in ["360", "720", "-360"] {
        let plan = plan_json(&format!("0,0,1,{angle}"));
        assert!(plan["segments"].as_array().unwrap().is_empty(), "{angle}");
        assert_eq!(plan["total_time_s"].as_f64().unwrap(), 0.0);
        assert_eq!(plan["detour_factor"].as_f64().unwrap(), 1.0);
    }
    let dir = temp_dir("plan-bad");
    for target in [
        "0,0,0,90",
        "nan,0,1,90",
        "0,0,1,inf",
        "1e400,0,0,90",
        "0,0,1",
    ] {
        let output = run_in(&dir, &["plan", "three-rings-sphere", "--target", target]);
        assert!(!output.status.success(), "{target} was accepted");
        let stderr = text(&output.stderr);
        assert!(
            stderr.contains("--target") && stderr.lines().count() == 1,
            "{target}: {stderr}"
        );
    }
    // Any finite, non-zero axis: huge and tiny components alike.
    let plan = plan_json("1e300,0,1e300,90");
    assert!(plan["final_error_deg"].as_f64().unwrap() < 1.0);
}

fn write_preset(dir: &Path, file: &str, name: &str, extra_ring: &str) -> PathBuf {
    let path = dir.join(file);
    let text = format!(
        "name = {name:?}\n\n[object]\nshape = \"sphere\"\nradius_mm = 30.0\n\n\
         [[rings]]\nlabel = \"a\"\ndirection = [1.0, 0.0, 0.2]\nfinger_axis = [0.0, 0.0, 1.0]\n\n\
         [[rings]]\n{extra_ring}direction = [-0.5, 0.866, 0.2]\nfinger_axis = [0.0, 0.0, 1.0]\n\n\
         [[rings]]\nlabel = \"c\"\ndirection = [-0.5, -0.866, 0.2]\nfinger_axis = [0.0, 0.0, 1.0]\n\n\
         [sweep]\nspeed_samples = 256\n\n[detour]\ngrid_deg = 30.0\ntargets = 16\n"
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// Defect 3: A preset's name never takes the default output path out of `ringsweep-out/`:
/// separators, `..`, absolute paths and empty names become one safe path component.
#[test]
fn default_output_paths_stay_under_ringsweep_out() {
    for (name, folder) in [
        ("../escape", "_escape"),
        ("/tmp/absolute", "_tmp_absolute"),
        ("", "preset"),
        (".", "preset"),
        ("a b/c", "a_b_c"),
    ] {
        let dir = temp_dir("names");
        let preset = write_preset(&dir, "p.toml", name, "label = \"b\"\n");
        let output = run_in(&dir, &["sweep", preset.to_str().unwrap()]);
        assert!(
            output.status.success(),
            "{name:?}: {}",
            text(&output.stderr)
        );
        assert_eq!(files_in(&dir), ["p.toml", "ringsweep-out"], "{name:?}");
        assert_eq!(files_in(&dir.join("ringsweep-out")), [folder], "{name:?}");
        assert!(
            dir.join("ringsweep-out")
                .join(folder)
                .join("manifest.json")
                .is_file()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// Defect 4: Re-sweeping into a folder leaves exactly the new run's files: the old run's detour
/// maps and figures go when the new run computes none; other files stay.
#[test]
fn a_sweep_leaves_exactly_its_own_files() {
    let dir = temp_dir("stale");
    let with = write_preset(&dir, "with.toml", "p", "label = \"b\"\n");
    let out = dir.join("out");
    let output = run_in(&dir, &["sweep", with.to_str().unwrap(), "--out", "out"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert!(files_in(&out).contains(&"detour_setup_0.png".to_owned()));
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let without = dir.join("without.toml");
    let text_without = std::fs::read_to_string(&with)
        .unwrap()
        .replace("[detour]\n", "[detour]\nenabled = false\n");
    std::fs::write(&without, text_without).unwrap();
    let output = run_in(&dir, &["sweep", without.to_str().unwrap(), "--out", "out"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert_eq!(
        files_in(&out),
        [
            "coverage.npy",
            "coverage_unambiguous.npy",
            "energy.npy",
            "manifest.json",
            "notes.txt",
            "summary.csv",
            "summary.json"
        ]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Defect 5: Labels with a comma, a quote or a line break are quoted in summary.csv: every row
/// has as many fields as the header, and the label reads back unchanged.
#[test]
fn summary_csv_quotes_labels() {
    let dir = temp_dir("csv");
    // TOML escapes: a comma, quotes and a line break in the label.
    let label_toml = r#"b, \"the index\"\nfinger"#;
    let preset = write_preset(
        &dir,
        "p.toml",
        "csv",
        &format!("label = \"{label_toml}\"\n"),
    );
    let output = run_in(&dir, &["sweep", preset.to_str().unwrap(), "--out", "out"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    let csv = std::fs::read(dir.join("out/summary.csv")).unwrap();
    let mut reader = csv::Reader::from_reader(csv.as_slice());
    let header = reader.headers().unwrap().clone();
    assert!(
        header
            .iter()
            .any(|h| h == "tilt_deg_b, \"the index\"\nfinger"),
        "{header:?}"
    );
    let mut rows = 0;
    for record in reader.records() {
        assert_eq!(record.unwrap().len(), header.len());
        rows += 1;
    }
    assert_eq!(rows, 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Defect 6: A full standard output or standard error is an error with a clear message and a
/// non-zero exit, never a panic; a closed pipe stays a quiet exit.
#[test]
fn full_streams_are_errors_not_panics() {
    let dev_full = || {
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap()
    };
    let dir = temp_dir("full");
    for args in [
        &["presets"][..],
        &["solve", "three-rings-sphere", "--speeds", "1,2,3"][..],
        &["sweep", "two-rings-sphere", "--out", "out"][..],
    ] {
        let output = binary()
            .current_dir(&dir)
            .args(args)
            .stdout(dev_full())
            .output()
            .unwrap();
        let stderr = text(&output.stderr);
        assert_eq!(output.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("cannot write to standard output") && !stderr.contains("panicked"),
            "{args:?}: {stderr}"
        );
        let output = binary()
            .current_dir(&dir)
            .args(args)
            .stderr(dev_full())
            .output()
            .unwrap();
        assert!(output.status.success(), "{args:?} with a full stderr");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Solves a three-ring preset whose first ring is `first_ring` (its TOML lines).
fn solve_preset(dir: &Path, first_ring: &str) -> Output {
    let path = dir.join("extreme.toml");
    std::fs::write(
        &path,
        format!(
            "[object]\nshape = \"sphere\"\nradius_mm = 30.0\n\n\
             [[rings]]\n{first_ring}\n\
             [[rings]]\ndirection = [-0.5, 0.866, 0.2]\nfinger_axis = [0.0, 0.0, 1.0]\n\n\
             [[rings]]\ndirection = [-0.5, -0.866, 0.2]\nfinger_axis = [0.0, 0.0, 1.0]\n"
        ),
    )
    .unwrap();
    run_in(
        dir,
        &[
            "solve",
            path.to_str().unwrap(),
            "--speeds",
            "5,-3,2",
            "--json",
        ],
    )
}

/// Defect 7: Magnitudes the arithmetic cannot carry are rejected naming the key and the accepted
/// range; directions of any finite size are only directions; no answer is NaN.
#[test]
fn extreme_inputs_are_rejected_or_solved_never_nan() {
    let dir = temp_dir("extreme");
    let plain = "direction = [1.0, 0.0, 0.2]\nfinger_axis = [0.0, 0.0, 1.0]\n";
    for (change, key) in [
        ("normal_force_n = 1e300\n", "normal_force_n"),
        ("friction = 1e300\n", "friction"),
        ("max_speed_mm_s = 1e-12\n", "max_speed_mm_s"),
        ("belt_width_mm = 1e9\n", "belt_width_mm"),
    ] {
        let output = solve_preset(&dir, &format!("{plain}{change}"));
        assert!(!output.status.success(), "{change} was accepted");
        let stderr = text(&output.stderr);
        assert!(
            stderr.contains(key) && stderr.contains("must be between"),
            "{change}: {stderr}"
        );
    }
    let reference = solve_preset(&dir, plain);
    assert!(reference.status.success());
    let reference: serde_json::Value = serde_json::from_slice(&reference.stdout).unwrap();
    for ring in [
        "direction = [1e300, 0.0, 2e299]\nfinger_axis = [0.0, 0.0, 1.0]\n",
        "direction = [1e-300, 0.0, 2e-301]\nfinger_axis = [0.0, 0.0, 1e-290]\n",
    ] {
        let output = solve_preset(&dir, ring);
        assert!(output.status.success(), "{ring}: {}", text(&output.stderr));
        let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
        assert_eq!(json["converged"], true, "{ring}");
        for (got, want) in json["omega_rad_s"]
            .as_array()
            .unwrap()
            .iter()
            .zip(reference["omega_rad_s"].as_array().unwrap())
        {
            let (got, want) = (got.as_f64().unwrap(), want.as_f64().unwrap());
            assert!(
                got.is_finite() && (got - want).abs() < 1e-9,
                "{ring}: {json}"
            );
        }
    }
    let path = dir.join("huge.toml");
    std::fs::write(
        &path,
        "[object]\nshape = \"sphere\"\nradius_mm = 1e9\n\n[[rings]]\ndirection = [1.0, 0.0, 0.0]\nfinger_axis = [0.0, 0.0, 1.0]\n",
    )
    .unwrap();
    let output = run_in(&dir, &["sweep", path.to_str().unwrap(), "--out", "out"]);
    assert!(!output.status.success());
    assert!(text(&output.stderr).contains("radius_mm"));
    assert!(!dir.join("out").exists(), "a rejected preset wrote output");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Defect 9: `render` to a path it cannot write fails with the OS reason printed once and leaves
/// no temporary file; a preset of 40 000 rings loads in about linear time and its errors
/// stay one short line; `--speeds` is named once.
#[test]
fn render_cleans_up_errors_print_once_and_large_presets_load_fast() {
    let dir = temp_dir("render");
    std::fs::create_dir_all(dir.join("taken.png")).unwrap();
    let output = run_in(
        &dir,
        &[
            "render",
            "three-rings-sphere",
            "--view",
            "scene",
            "--out",
            "taken.png",
            "--no-sweep",
        ],
    );
    assert!(!output.status.success());
    let stderr = text(&output.stderr);
    assert_eq!(stderr.matches("Is a directory").count(), 1, "{stderr}");
    assert_eq!(
        files_in(&dir),
        ["taken.png"],
        "a temporary file was left behind"
    );
    assert!(files_in(&dir.join("taken.png")).is_empty());

    let output = run_in(&dir, &["solve", "three-rings-sphere", "--speeds", "1,x,3"]);
    assert_eq!(text(&output.stderr).matches("--speeds").count(), 1);
    let output = run_in(
        &dir,
        &[
            "render",
            "three-rings-sphere",
            "--view",
            "scene",
            "--out",
            "s.png",
            "--speeds",
            "1,x,3",
        ],
    );
    assert_eq!(
        text(&output.stderr).matches("--speeds").count(),
        1,
        "{}",
        text(&output.stderr)
    );

    let mut preset = String::from("[object]\nshape = \"sphere\"\nradius_mm = 30.0\n");
    let rings = 40_000;
    for i in 0..rings {
        let angle = f64::from(i) * 0.001;
        preset.push_str(&format!(
            "\n[[rings]]\nlabel = \"finger-number-{i}\"\ndirection = [{}, {}, 0.2]\nfinger_axis = [0.0, 0.0, 1.0]\n",
            angle.cos(),
            angle.sin()
        ));
    }
    let path = dir.join("many.toml");
    std::fs::write(&path, preset).unwrap();
    let started = Instant::now();
    let output = run_in(&dir, &["solve", path.to_str().unwrap(), "--speeds", "1,2"]);
    let seconds = started.elapsed().as_secs_f64();
    assert!(!output.status.success());
    let stderr = text(&output.stderr);
    assert!(
        stderr.contains("40000 ring(s)") && stderr.len() < 400,
        "{} bytes",
        stderr.len()
    );
    assert!(seconds < 2.0, "loading {rings} rings took {seconds:.2} s");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Sweeps `preset` on `backend` into `dir/backend` and returns its summary rows.
fn summary(dir: &Path, preset: &str, backend: &str) -> Vec<serde_json::Value> {
    let out = dir.join(backend);
    let output = run_in(
        dir,
        &[
            "sweep",
            preset,
            "--backend",
            backend,
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(
        output.status.success(),
        "{preset} on {backend}: {}",
        text(&output.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    json["setups"].as_array().unwrap().clone()
}

/// Defect 8: GPU and CPU sweeps agree to what the README states: coverage_2/5/10deg and
/// ambiguous_fraction within 0.01, max_gap_deg within 1°, the mean axis speed within 2 %
/// where at least 100 pixels are reached, and the detour statistics within 5 % (15 % where
/// the backends refined the speed grid differently). Checked on
/// two rings with belt patches at tilts from 60° to 85°, where the belts degenerate and
/// the two backends' roundings matter most, and exactly on three-rings-sphere.
#[test]
fn gpu_and_cpu_sweeps_agree_to_the_stated_tolerances() {
    if common::gpu_backend().is_none() {
        return;
    }
    let dir = temp_dir("backends");
    let preset = dir.join("tilts.toml");
    let text_preset = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("presets/two-rings-tilt-sweep.toml"),
    )
    .unwrap()
    .replace(
        "tilt_deg = { from = 0.0, to = 90.0, steps = 19 }",
        "tilt_deg = { from = 60.0, to = 85.0, steps = 6 }",
    );
    assert!(
        text_preset.contains("from = 60.0"),
        "the tilt table changed"
    );
    std::fs::write(&preset, text_preset).unwrap();
    let preset = preset.to_str().unwrap();
    let (gpu, cpu) = (summary(&dir, preset, "gpu"), summary(&dir, preset, "cpu"));
    assert_eq!(gpu.len(), 6);
    for (a, b) in gpu.iter().zip(&cpu) {
        let tilt = &a["tilt_deg"];
        let value = |row: &serde_json::Value, key: &str| row[key].as_f64().unwrap();
        for key in [
            "coverage_2deg",
            "coverage_5deg",
            "coverage_10deg",
            "ambiguous_fraction",
        ] {
            let (x, y) = (value(a, key), value(b, key));
            assert!((x - y).abs() <= 0.01, "{tilt}: {key} gpu {x} cpu {y}");
        }
        let (x, y) = (value(a, "max_gap_deg"), value(b, "max_gap_deg"));
        assert!((x - y).abs() <= 1.0, "{tilt}: max_gap_deg gpu {x} cpu {y}");
        if value(a, "reached_pixels") >= 100.0 {
            let (x, y) = (
                value(a, "axis_speed_mean_rad_s"),
                value(b, "axis_speed_mean_rad_s"),
            );
            assert!(
                (x - y).abs() <= 0.02 * x,
                "{tilt}: axis_speed_mean gpu {x} cpu {y}"
            );
        }
        // Where the belts degenerate (80° and 85° here) the two backends' f32 solves can
        // land on different points of a nearly flat least-power set, so a few cells refine
        // on one backend and not the other; the detours, which follow the fastest axis per
        // coarse pixel, then differ by up to 15 % (5 % where both refined the same cells).
        let same_cells = value(a, "speed_samples_used") == value(b, "speed_samples_used");
        let detour_tolerance = if same_cells { 0.05 } else { 0.15 };
        for key in ["detour_mean", "detour_median", "detour_p95"] {
            let (x, y) = (value(a, key), value(b, key));
            assert!(
                (x - y).abs() <= detour_tolerance * x,
                "{tilt}: {key} gpu {x} cpu {y} (refined to {} and {} samples)",
                value(a, "speed_samples_used"),
                value(b, "speed_samples_used")
            );
        }
    }
    let (gpu, cpu) = (
        summary(&dir, "three-rings-sphere", "gpu"),
        summary(&dir, "three-rings-sphere", "cpu"),
    );
    for key in [
        "coverage_2deg",
        "coverage_5deg",
        "coverage_10deg",
        "max_gap_deg",
        "orthogonality",
    ] {
        assert_eq!(gpu[0][key], cpu[0][key], "three-rings-sphere {key}");
    }
    let (x, y) = (
        gpu[0]["detour_mean"].as_f64().unwrap(),
        cpu[0]["detour_mean"].as_f64().unwrap(),
    );
    assert!(
        (x - y).abs() <= 1e-4 * x,
        "three-rings-sphere detour_mean gpu {x} cpu {y}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Random numeric arguments never panic the binary: `plan --target`, `solve --speeds`,
/// `render --size` and `--speeds` get numbers of every size and malformed text; each run
/// either succeeds or exits 1 (a bad value) or 2 (a bad argument) with a message, and no
/// plan reports a detour factor below 1.
#[test]
fn fuzzed_numeric_arguments_never_panic() {
    let dir = temp_dir("fuzz");
    let preset = write_preset(&dir, "small.toml", "small", "label = \"b\"\n");
    let preset = preset.to_str().unwrap().to_owned();
    let mut rng = ringsweep::rng::SplitMix64::new(2026);
    let numbers = [
        "0",
        "-0",
        "1",
        "-1",
        "90",
        "180",
        "-180",
        "359.999",
        "1e9",
        "-1e300",
        "1e-300",
        "1e400",
        "nan",
        "inf",
        "-inf",
        "0x10",
        "1,",
        "",
        " ",
        "1e",
        "--",
        "٣",
        "10.000000000000001",
    ];
    // Every other list draws only plausible values, so that valid runs are among them.
    let plausible = [
        "0", "-0", "1", "-1", "2.5", "10", "90", "180", "-180", "359.999", "1e9",
    ];
    let mut pick = |count: usize| -> String {
        let pool: &[&str] = if rng.below(2) == 0 {
            &plausible
        } else {
            &numbers
        };
        (0..count)
            .map(|_| pool[rng.below(pool.len())])
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut runs = Vec::new();
    for _ in 0..12 {
        runs.push(vec![
            "plan".to_owned(),
            preset.clone(),
            "--target".to_owned(),
            pick(4),
        ]);
    }
    for count in [3, 4, 2, 3, 3, 1] {
        runs.push(vec![
            "solve".to_owned(),
            preset.clone(),
            "--speeds".to_owned(),
            pick(count),
        ]);
    }
    for _ in 0..4 {
        let size = format!("{}x{}", pick(1), pick(1));
        runs.push(
            [
                "render",
                &preset,
                "--view",
                "scene",
                "--no-sweep",
                "--out",
                "f.png",
                "--size",
                &size,
            ]
            .map(str::to_owned)
            .to_vec(),
        );
        runs.push(
            [
                "render",
                &preset,
                "--view",
                "scene",
                "--no-sweep",
                "--out",
                "f.png",
                "--speeds",
                &pick(3),
            ]
            .map(str::to_owned)
            .to_vec(),
        );
    }
    let mut succeeded = 0;
    for args in &runs {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let output = run_in(&dir, &args);
        let stderr = text(&output.stderr);
        let code = output.status.code();
        succeeded += usize::from(code == Some(0));
        eprintln!("{args:?}: exit {code:?}");
        assert!(
            matches!(code, Some(0..=2)) && !stderr.contains("panicked"),
            "{args:?}: exit {code:?}, {stderr}"
        );
        if code != Some(0) {
            assert!(
                !stderr.trim().is_empty(),
                "{args:?}: failed without a message"
            );
        }
        if args[0] == "plan" && code == Some(0) {
            let report = text(&output.stdout);
            let factor: f64 = report
                .lines()
                .find_map(|l| l.strip_prefix("detour_factor"))
                .unwrap()
                .trim()
                .parse()
                .unwrap();
            assert!(factor >= 1.0, "{args:?}: detour factor {factor}");
        }
    }
    eprintln!("{succeeded} of {} runs succeeded", runs.len());
    assert!(
        succeeded >= 2 && succeeded < runs.len(),
        "the runs must include valid and invalid values"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
