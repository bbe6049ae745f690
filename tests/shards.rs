//! Sweeps past one machine: `sweep --shard K/N` and `merge` give exactly what one `sweep`
//! writes, refuse incomplete or mixed sets, and a finished shard is not run twice.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ringsweep-shards-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn ringsweep(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ringsweep"))
        .current_dir(dir)
        .env("XDG_RUNTIME_DIR", dir)
        .args(args)
        .output()
        .unwrap()
}

fn ok(output: &Output) -> String {
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "{stderr}");
    stderr
}

fn failure(output: &Output) -> String {
    assert!(!output.status.success(), "succeeded");
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// A ten-setup tilt sweep with detours, small enough to run four times.
fn preset(dir: &Path, seed: u32) -> PathBuf {
    preset_with(dir, seed, true)
}

/// [`preset`], with or without detours.
fn preset_with(dir: &Path, seed: u32, detours: bool) -> PathBuf {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("presets/three-rings-tilt-sweep.toml"),
    )
    .unwrap()
    .replace("seed = 1", &format!("seed = {seed}"))
    .replace("speed_samples = 4096", "speed_samples = 512")
    .replace(
        "tilt_deg = { from = 0.0, to = 90.0, steps = 19 }",
        "tilt_deg = { from = 10.0, to = 80.0, steps = 10 }",
    );
    assert!(text.contains("steps = 10") && text.contains("speed_samples = 512"));
    let path = dir.join(format!("tilts-{seed}-{detours}.toml"));
    let detour = if detours {
        "\n[detour]\ngrid_deg = 30.0\ntargets = 16\n"
    } else {
        "\n[detour]\nenabled = false\n"
    };
    std::fs::write(&path, text + detour).unwrap();
    path
}

/// Three shards, run out of order and merged in another order, give byte-identical .npy
/// files, summary.csv and figures and equal summary.json values to one full sweep, with
/// detours and without.
#[test]
fn merged_shards_equal_one_sweep() {
    for detours in [true, false] {
        merged_shards_equal_one_sweep_of(detours);
    }
}

fn merged_shards_equal_one_sweep_of(detours: bool) {
    let dir = temp_dir(&format!("equal-{detours}"));
    let preset = preset_with(&dir, 1, detours);
    let preset = preset.to_str().unwrap();
    ok(&ringsweep(&dir, &["sweep", preset, "--out", "full"]));
    for k in [2, 3, 1] {
        let out = format!("s{k}");
        ok(&ringsweep(
            &dir,
            &["sweep", preset, "--shard", &format!("{k}/3"), "--out", &out],
        ));
        let manifest: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(&out).join("manifest.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(manifest["shard"]["index"], k);
        assert_eq!(manifest["setups_total"], 10);
    }
    ok(&ringsweep(
        &dir,
        &["merge", "s3", "s1", "s2", "--out", "merged"],
    ));
    let (full, merged) = (dir.join("full"), dir.join("merged"));
    assert_eq!(files(&full), files(&merged));
    for name in files(&full) {
        if name == "manifest.json" {
            continue;
        }
        let (a, b) = (
            std::fs::read(full.join(&name)).unwrap(),
            std::fs::read(merged.join(&name)).unwrap(),
        );
        if name == "summary.json" {
            let (a, b): (serde_json::Value, serde_json::Value) = (
                serde_json::from_slice(&a).unwrap(),
                serde_json::from_slice(&b).unwrap(),
            );
            assert_eq!(a, b, "summary.json values differ");
        } else {
            assert!(
                a == b,
                "{name} differs between the full sweep and the merged shards"
            );
        }
    }
    assert_eq!(
        files(&full).contains(&"detour_setup_7.png".to_owned()),
        detours,
        "{:?}",
        files(&full)
    );
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(merged.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(manifest["setups"], 10);
    assert!(manifest.get("shard").is_none());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Merge names the missing, doubled or foreign shard and writes nothing; a folder without
/// a manifest (an unfinished shard) is no shard; a complete shard is not swept again; bad
/// `--shard` values are one-line errors.
#[test]
fn merge_refuses_incomplete_or_mixed_sets_and_shards_resume() {
    let dir = temp_dir("refuse");
    let (one, other) = (preset(&dir, 1), preset(&dir, 2));
    let (one, other) = (one.to_str().unwrap(), other.to_str().unwrap());
    for k in 1..=3 {
        ok(&ringsweep(
            &dir,
            &[
                "sweep",
                one,
                "--shard",
                &format!("{k}/3"),
                "--out",
                &format!("s{k}"),
            ],
        ));
    }
    ok(&ringsweep(
        &dir,
        &["sweep", other, "--shard", "2/3", "--out", "foreign"],
    ));
    let stderr = failure(&ringsweep(&dir, &["merge", "s1", "s3", "--out", "m"]));
    assert!(stderr.contains("2/3 missing"), "{stderr}");
    let stderr = failure(&ringsweep(
        &dir,
        &["merge", "s1", "s2", "s2", "s3", "--out", "m"],
    ));
    assert!(stderr.contains("given twice"), "{stderr}");
    let stderr = failure(&ringsweep(
        &dir,
        &["merge", "s1", "foreign", "s3", "--out", "m"],
    ));
    assert!(
        stderr.contains("foreign") && stderr.contains("another sweep"),
        "{stderr}"
    );
    std::fs::create_dir_all(dir.join("unfinished")).unwrap();
    let stderr = failure(&ringsweep(
        &dir,
        &["merge", "s1", "s2", "unfinished", "--out", "m"],
    ));
    assert!(stderr.contains("no manifest.json"), "{stderr}");
    assert!(
        !dir.join("m").join("summary.csv").exists(),
        "a refused merge wrote output"
    );

    let before = std::fs::read(dir.join("s2/coverage.npy")).unwrap();
    let stderr = ok(&ringsweep(
        &dir,
        &["sweep", one, "--shard", "2/3", "--out", "s2"],
    ));
    assert!(stderr.contains("already complete"), "{stderr}");
    assert_eq!(before, std::fs::read(dir.join("s2/coverage.npy")).unwrap());

    for bad in ["0/3", "4/3", "x/3", "3", "11/11"] {
        let stderr = failure(&ringsweep(
            &dir,
            &["sweep", one, "--shard", bad, "--out", "bad"],
        ));
        assert!(
            stderr.contains("--shard") && stderr.lines().count() == 1,
            "{bad}: {stderr}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
