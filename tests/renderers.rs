//! One picture, two painters: every explorer view drawn by egui-wgpu and by the CPU
//! renderer agrees within a stated pixel tolerance; without a Vulkan driver (the loader
//! pointed at a missing file, as on a fresh machine) `render`, the figure commands and the
//! default run still write real pictures, with one warning line; PNGs carry the preset's
//! hash and the version; `--scale` gives print resolution with the same layout.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use ringsweep::preset::Preset;
use ringsweep::ui::View;
use ringsweep::ui::cpu_render::CpuRenderer;
use ringsweep::ui::headless::{HeadlessRenderer, WgpuRenderer, read_png_text, render_view};

/// Share of pixels allowed to differ by more than [`LARGE_DIFFERENCE`] in some channel:
/// rasterisation rules agree, but a few edge pixels of thin lines round the other way.
const LARGE_SHARE: f64 = 0.002;
/// A difference (in 8-bit levels) that a reader could see.
const LARGE_DIFFERENCE: u8 = 24;
/// Largest mean absolute difference per channel (8-bit levels).
const MEAN_DIFFERENCE: f64 = 0.5;

/// (share of pixels off by more than LARGE_DIFFERENCE, mean absolute difference).
fn difference(a: &image::RgbaImage, b: &image::RgbaImage) -> (f64, f64) {
    assert_eq!(a.dimensions(), b.dimensions());
    let mut large = 0usize;
    let mut sum = 0u64;
    for (p, q) in a.pixels().zip(b.pixels()) {
        let d: Vec<u8> = (0..3).map(|k| p.0[k].abs_diff(q.0[k])).collect();
        large += usize::from(d.iter().any(|&x| x > LARGE_DIFFERENCE));
        sum += d.iter().map(|&x| u64::from(x)).sum::<u64>();
    }
    let n = f64::from(a.width() * a.height());
    (large as f64 / n, sum as f64 / (3.0 * n))
}

#[test]
fn the_cpu_renderer_draws_every_view_as_egui_wgpu_does() {
    let Some(_gpu) = common::gpu_backend() else {
        return;
    };
    let mut wgpu = HeadlessRenderer::Wgpu(Box::new(WgpuRenderer::new().unwrap()));
    let mut cpu = HeadlessRenderer::Cpu(CpuRenderer::new());
    let mut worst = Vec::new();
    for (preset, compare, views) in [
        (
            "three-rings-sphere",
            &[][..],
            &[
                View::Dashboard,
                View::Scene,
                View::Coverage,
                View::Map,
                View::Energy,
                View::Detours,
            ][..],
        ),
        ("three-rings-tilt-sweep", &[][..], &[View::Plots][..]),
        ("tube-translate", &[][..], &[View::Translation][..]),
        (
            "three-rings-sphere",
            &["three-rings-sphere", "two-rings-sphere"][..],
            &[View::Compare][..],
        ),
    ] {
        // Opened on the last view, which starts what it needs (the detours).
        let mut explorer = common::swept_explorer(preset, views[views.len() - 1], compare);
        for &view in views {
            let size = [1200, 800];
            let a = render_view(&mut wgpu, &mut explorer.state, view, size, 1.0).unwrap();
            let b = render_view(&mut cpu, &mut explorer.state, view, size, 1.0).unwrap();
            let (large, mean) = difference(&a, &b);
            eprintln!(
                "{}: {:.4} % of pixels off by more than {LARGE_DIFFERENCE}, mean difference {mean:.3} levels",
                view.name(),
                100.0 * large
            );
            if large > LARGE_SHARE || mean > MEAN_DIFFERENCE {
                let dir = std::env::temp_dir();
                a.save(dir.join(format!("ringsweep-wgpu-{}.png", view.name())))
                    .unwrap();
                b.save(dir.join(format!("ringsweep-cpu-{}.png", view.name())))
                    .unwrap();
                worst.push(format!("{}: {large:.5} / {mean:.3}", view.name()));
            }
        }
    }
    assert!(
        worst.is_empty(),
        "views beyond {LARGE_SHARE} of pixels off by > {LARGE_DIFFERENCE} or a mean above {MEAN_DIFFERENCE} (both images in {}): {worst:?}",
        std::env::temp_dir().display()
    );
}

fn xdg() -> PathBuf {
    let xdg = std::env::temp_dir().join("ringsweep-xdg-test");
    std::fs::create_dir_all(&xdg).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&xdg, std::fs::Permissions::from_mode(0o700)).unwrap();
    }
    xdg
}

/// `ringsweep args` in `dir` as on a machine without a Vulkan driver or a display.
fn without_vulkan(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ringsweep"))
        .args(args)
        .current_dir(dir)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("RINGSWEEP_RENDERER")
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .env("XDG_RUNTIME_DIR", xdg())
        .output()
        .expect("run ringsweep")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("ringsweep-renderers-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn ok(output: &Output, what: &str) -> String {
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(
        output.status.success(),
        "{what} failed: {stderr}\n{}",
        String::from_utf8_lossy(&output.stdout)
    );
    stderr
}

/// Distinct colours of a PNG: a blank or flat image has a handful.
fn distinct_colours(path: &Path) -> usize {
    let image = image::open(path).unwrap().to_rgb8();
    let mut colours: Vec<[u8; 3]> = image.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    colours.len()
}

fn text_value(path: &Path, keyword: &str) -> Option<String> {
    read_png_text(path)
        .unwrap()
        .into_iter()
        .find(|(k, _)| k == keyword)
        .map(|(_, v)| v)
}

#[test]
fn without_a_vulkan_driver_every_view_and_figure_is_drawn_on_the_cpu() {
    let dir = temp_dir("no-vulkan");
    for view in View::ALL {
        let name = format!("{}.png", view.name());
        let mut args = vec![
            "render",
            "three-rings-sphere",
            "--view",
            view.name(),
            "--out",
            &name,
            "--figure",
            "--size",
            "800x500",
        ];
        if view == View::Compare {
            args.extend(["--compare", "two-rings-sphere"]);
        }
        let stderr = ok(
            &without_vulkan(&args, &dir),
            &format!("render {}", view.name()),
        );
        assert_eq!(
            stderr.matches("drawing with the CPU renderer").count(),
            1,
            "one warning line: {stderr}"
        );
        let path = dir.join(&name);
        let image = image::open(&path).unwrap();
        assert_eq!((image.width(), image.height()), (800, 500));
        assert!(
            distinct_colours(&path) > 200,
            "{} looks blank: {} colours",
            view.name(),
            distinct_colours(&path)
        );
    }
    ok(
        &without_vulkan(
            &[
                "compare",
                "three-rings-sphere",
                "two-rings-sphere",
                "--out",
                "compare",
            ],
            &dir,
        ),
        "compare",
    );
    ok(
        &without_vulkan(&["models", "three-rings-sphere", "--out", "models"], &dir),
        "models",
    );
    ok(
        &without_vulkan(
            &[
                "sweep",
                "three-rings-sphere",
                "--out",
                "sweep",
                "--scale",
                "2",
            ],
            &dir,
        ),
        "sweep",
    );
    let preset_hash = ringsweep::hash::fnv1a64_hex(
        Preset::bundled("three-rings-sphere")
            .unwrap()
            .text
            .as_bytes(),
    );
    for (file, size, hash_key) in [
        (
            "compare/compare.png",
            [1600, 1050],
            "ringsweep preset_hash_fnv1a64 three-rings-sphere",
        ),
        (
            "models/models.png",
            [1600, 720],
            "ringsweep preset_hash_fnv1a64",
        ),
        (
            "sweep/detour_setup_0.png",
            [3200, 1280],
            "ringsweep preset_hash_fnv1a64",
        ),
    ] {
        let path = dir.join(file);
        let image = image::open(&path).unwrap();
        assert_eq!([image.width(), image.height()], size, "{file}");
        assert!(distinct_colours(&path) > 200, "{file} looks blank");
        assert_eq!(
            text_value(&path, hash_key).as_deref(),
            Some(preset_hash.as_str()),
            "{file}"
        );
        assert_eq!(
            text_value(&path, "Software"),
            Some(format!("ringsweep {}", env!("CARGO_PKG_VERSION"))),
            "{file}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn scale_renders_the_same_layout_at_more_pixels() {
    let dir = temp_dir("scale");
    for (scale, name) in [("1", "one.png"), ("2", "two.png")] {
        ok(
            &without_vulkan(
                &[
                    "render",
                    "three-rings-sphere",
                    "--view",
                    "map",
                    "--figure",
                    "--size",
                    "600x400",
                    "--scale",
                    scale,
                    "--out",
                    name,
                    "--no-sweep",
                ],
                &dir,
            ),
            "render --scale",
        );
    }
    let one = image::open(dir.join("one.png")).unwrap().to_rgba8();
    let two = image::open(dir.join("two.png")).unwrap().to_rgba8();
    assert_eq!(two.dimensions(), (1200, 800));
    // The same layout: the 2× image, averaged over 2 × 2 blocks, is close to the 1× one.
    let down = image::imageops::resize(&two, 600, 400, image::imageops::FilterType::Triangle);
    let (large, mean) = difference(&one, &down);
    assert!(
        mean < 12.0 && large < 0.1,
        "not the same layout: {large} / {mean}"
    );
    let bad = without_vulkan(
        &[
            "render",
            "three-rings-sphere",
            "--scale",
            "0",
            "--out",
            "x.png",
        ],
        &dir,
    );
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--scale 0"));
    assert!(!dir.join("x.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
