//! `ringsweep render` and `ringsweep` without a display: PNGs of the requested size that
//! show the views (not blank), bad arguments as one-line errors, and the headless default
//! run that writes its figures and results into ./ringsweep-out/.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ringsweep(args: &[&str], dir: &Path) -> Output {
    let xdg = std::env::temp_dir().join("ringsweep-xdg-test");
    std::fs::create_dir_all(&xdg).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&xdg, std::fs::Permissions::from_mode(0o700)).unwrap();
    }
    Command::new(env!("CARGO_BIN_EXE_ringsweep"))
        .args(args)
        .current_dir(dir)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_RUNTIME_DIR", xdg)
        .output()
        .expect("run ringsweep")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ringsweep-render-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// How many pixels have a viridis-like colour (saturated, not grey): the data of a map.
fn coloured_pixels(image: &image::RgbImage) -> usize {
    image
        .pixels()
        .filter(|p| {
            let [r, g, b] = p.0.map(i32::from);
            r.max(g).max(b) - r.min(g).min(b) > 60
        })
        .count()
}

fn distinct_colours(image: &image::RgbImage) -> usize {
    let mut colours: Vec<[u8; 3]> = image.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    colours.len()
}

#[test]
fn render_writes_a_png_of_the_requested_size_for_every_view() {
    let dir = temp_dir("views");
    for (view, preset, figure) in [
        ("scene", "three-rings-sphere", true),
        ("coverage", "three-rings-sphere", true),
        ("map", "three-rings-sphere", false),
        ("dashboard", "three-rings-tilt-sweep", false),
        ("plots", "three-rings-tilt-sweep", true),
        ("translation", "tube-translate", true),
        ("detours", "two-rings-sphere", true),
    ] {
        let out = dir.join(format!("{view}.png"));
        let mut args = vec![
            "render",
            preset,
            "--view",
            view,
            "--size",
            "900x560",
            "--out",
            out.to_str().unwrap(),
        ];
        if figure {
            args.push("--figure");
        }
        let output = ringsweep(&args, &dir);
        assert!(output.status.success(), "{view}: {}", stderr(&output));
        let image = image::open(&out).unwrap().to_rgb8();
        assert_eq!(image.dimensions(), (900, 560), "{view}");
        assert!(
            distinct_colours(&image) > 200,
            "{view}: the image is (nearly) blank"
        );
        if view != "scene" {
            assert!(
                coloured_pixels(&image) > 500,
                "{view}: no coloured data drawn"
            );
        }
    }
}

#[test]
fn render_compare_shows_each_preset() {
    let dir = temp_dir("compare");
    let out = dir.join("compare.png");
    let output = ringsweep(
        &[
            "render",
            "two-rings-sphere",
            "--view",
            "compare",
            "--compare",
            "three-rings-sphere",
            "--figure",
            "--size",
            "1000x600",
            "--out",
            out.to_str().unwrap(),
        ],
        &dir,
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let image = image::open(&out).unwrap().to_rgb8();
    assert_eq!(image.dimensions(), (1000, 600));
    // Each half holds a sphere with data.
    let half = |x0: u32| image::imageops::crop_imm(&image, x0, 0, 500, 600).to_image();
    assert!(coloured_pixels(&half(0)) > 200 && coloured_pixels(&half(500)) > 200);
}

#[test]
fn render_rejects_bad_arguments_in_one_line() {
    let dir = temp_dir("bad");
    for (args, expect) in [
        (
            vec![
                "render",
                "three-rings-sphere",
                "--out",
                "x.png",
                "--size",
                "10x10",
            ],
            "outside 64..=8192",
        ),
        (
            vec![
                "render",
                "three-rings-sphere",
                "--out",
                "x.png",
                "--size",
                "wide",
            ],
            "WIDTHxHEIGHT",
        ),
        (
            vec!["render", "three-rings-sphere", "--out", "x.jpg"],
            "must end in .png",
        ),
        (
            vec!["render", "no-such-preset", "--out", "x.png"],
            "no-such-preset",
        ),
        (
            vec![
                "render",
                "three-rings-sphere",
                "--out",
                "x.png",
                "--speeds",
                "1,2",
            ],
            "3",
        ),
    ] {
        let output = ringsweep(&args, &dir);
        assert!(!output.status.success(), "{args:?} succeeded");
        let text = stderr(&output);
        assert!(text.contains(expect), "{args:?}: {text}");
        assert_eq!(
            text.trim()
                .lines()
                .filter(|l| l.starts_with("error"))
                .count(),
            1,
            "{text}"
        );
        assert!(!dir.join("x.png").exists() && !dir.join("x.jpg").exists());
    }
}

#[test]
fn without_a_display_the_default_run_writes_figures_and_results() {
    let dir = temp_dir("default");
    let output = ringsweep(&[], &dir);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(
        stderr(&output).contains("no display"),
        "{}",
        stderr(&output)
    );
    for view in ["dashboard", "scene", "coverage", "map", "plots"] {
        let name = format!("ringsweep-out/three-rings-tilt-sweep-{view}.png");
        assert!(text.contains(&name), "{name} not announced in:\n{text}");
        let image = image::open(dir.join(&name)).unwrap().to_rgb8();
        assert_eq!(image.dimensions(), (1600, 1000));
    }
    let summary = std::fs::read_to_string(
        dir.join("ringsweep-out/three-rings-tilt-sweep-results/summary.csv"),
    )
    .unwrap();
    assert_eq!(
        summary.lines().count(),
        1 + 19,
        "header and one row per tilt 0, 5, …, 90"
    );
}
