//! Helpers shared by the integration tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use glam::DVec3;
use ringsweep::engine::{Backend, BackendChoice};
use ringsweep::model::{ContactModel, Layout, RingSpec, Shape};
use ringsweep::rng::SplitMix64;

/// A ring with the paper's belt and unit force.
pub fn ring(direction: DVec3, finger_axis: DVec3, tilt_deg: f64) -> RingSpec {
    RingSpec {
        direction,
        finger_axis,
        tilt_deg,
        normal_force_n: 1.0,
        friction: 0.8,
        belt_width_mm: 18.0,
        max_speed_mm_s: 10.0,
    }
}

/// A random shape of every kind, 10–80 mm.
pub fn random_shape(rng: &mut SplitMix64) -> Shape {
    let extents = |rng: &mut SplitMix64| {
        DVec3::new(
            rng.range(10.0, 40.0),
            rng.range(10.0, 40.0),
            rng.range(10.0, 40.0),
        )
    };
    match rng.below(4) {
        0 => Shape::Sphere {
            radius_mm: rng.range(10.0, 50.0),
        },
        1 => Shape::Box {
            half_extents_mm: extents(rng),
        },
        2 => Shape::Cylinder {
            radius_mm: rng.range(10.0, 30.0),
            half_length_mm: rng.range(20.0, 80.0),
        },
        _ => Shape::Ellipsoid {
            half_extents_mm: extents(rng),
        },
    }
}

/// What [`random_layout`] draws beyond directions, tilts (0–90°), forces (0.5–2 N) and
/// frictions (0.3–1.2): ring counts and the ranges of the belt width and speed limit
/// (`None`: the paper's 18 mm and 10 mm/s).
#[derive(Clone, Copy, Debug)]
pub struct LayoutDraw {
    /// Fewest and most rings.
    pub rings: (usize, usize),
    /// Range of the belt width (mm).
    pub belt_width_mm: Option<(f64, f64)>,
    /// Range of the belt speed limit (mm/s).
    pub max_speed_mm_s: Option<(f64, f64)>,
}

impl Default for LayoutDraw {
    fn default() -> Self {
        Self {
            rings: (2, 4),
            belt_width_mm: None,
            max_speed_mm_s: None,
        }
    }
}

/// The one random-layout builder of the tests: random rings on `shape` with `contact`,
/// drawn again until the layout is valid (every ray meets the object).
pub fn random_layout(
    rng: &mut SplitMix64,
    shape: Shape,
    contact: ContactModel,
    draw: LayoutDraw,
) -> Layout {
    let (fewest, most) = draw.rings;
    loop {
        let count = fewest + rng.below(most - fewest + 1);
        let rings = (0..count)
            .map(|_| RingSpec {
                direction: rng.unit_vector(),
                finger_axis: rng.unit_vector(),
                tilt_deg: rng.range(0.0, 90.0),
                normal_force_n: rng.range(0.5, 2.0),
                friction: rng.range(0.3, 1.2),
                belt_width_mm: draw
                    .belt_width_mm
                    .map_or(18.0, |(lo, hi)| rng.range(lo, hi)),
                max_speed_mm_s: draw
                    .max_speed_mm_s
                    .map_or(10.0, |(lo, hi)| rng.range(lo, hi)),
            })
            .collect();
        if let Ok(layout) = Layout::new(shape.clone(), rings, contact) {
            return layout;
        }
    }
}

/// Set to 1, a test that needs a GPU adapter (or a display) fails without one instead of
/// skipping. `.ci/run` sets both, so CI runs every test for real.
pub const REQUIRE_GPU: &str = "RINGSWEEP_REQUIRE_GPU";
/// See [`REQUIRE_GPU`]: the same for Xvfb and xwd (the window test).
pub const REQUIRE_DISPLAY: &str = "RINGSWEEP_REQUIRE_DISPLAY";

/// The running test's name (the harness names each test's thread after it).
pub fn test_name() -> String {
    std::thread::current()
        .name()
        .unwrap_or("this test")
        .to_owned()
}

/// Skips the running test with a loud SKIPPED line naming `what` is missing and how to
/// enable it, or fails it when `require` (an environment variable) is 1.
pub fn skip_or_fail(require: &str, what: &str, enable: &str) {
    skip_part_or_fail(&test_name(), require, what, enable);
}

/// [`skip_or_fail`] for `part`: the whole test, or a named part of it.
pub fn skip_part_or_fail(part: &str, require: &str, what: &str, enable: &str) {
    let test = part;
    if std::env::var(require).as_deref() == Ok("1") {
        panic!("{test}: {what}, and {require}=1 requires it ({enable})");
    }
    // Straight to the process's stderr: the test harness captures eprintln! of passing
    // tests, and a skip must be seen.
    use std::io::Write as _;
    let _ = writeln!(
        std::io::stderr(),
        "\n!!!! SKIPPED {test}: {what}. To run it: {enable}. Set {require}=1 to fail instead of skipping. !!!!\n"
    );
}

/// The GPU backend, or `None` after a loud SKIPPED line when no adapter opens (a failure
/// with RINGSWEEP_REQUIRE_GPU=1, as in CI, which installs lavapipe).
pub fn gpu_backend() -> Option<Backend> {
    match Backend::open(BackendChoice::Gpu) {
        Ok((backend, _)) => {
            eprintln!("GPU tests run on: {}", backend.adapter());
            Some(backend)
        }
        Err(error) => {
            skip_or_fail(
                REQUIRE_GPU,
                &format!("no GPU adapter opens ({error})"),
                "install a Vulkan driver, e.g. Debian's mesa-vulkan-drivers (lavapipe)",
            );
            None
        }
    }
}

/// The GPU backend for the GPU half of a test whose CPU half runs anyway: `None` after a
/// loud "SKIPPED the GPU half of …" line when no adapter opens (a failure with
/// RINGSWEEP_REQUIRE_GPU=1).
pub fn gpu_backend_for_half() -> Option<Backend> {
    match Backend::open(BackendChoice::Gpu) {
        Ok((backend, _)) => Some(backend),
        Err(error) => {
            skip_part_or_fail(
                &format!("the GPU half of {}", test_name()),
                REQUIRE_GPU,
                &format!("no GPU adapter opens ({error})"),
                "install a Vulkan driver, e.g. Debian's mesa-vulkan-drivers (lavapipe)",
            );
            None
        }
    }
}

/// An explorer on bundled `preset`, opened on `view`, with its sweep finished on the CPU
/// twin (or, with `compare` presets, their comparison panes) and what the view starts
/// (the detours of the Detours view), so that the maps are the same on every machine.
pub fn swept_explorer(
    preset: &str,
    view: ringsweep::ui::View,
    compare: &[&str],
) -> ringsweep::ui::Explorer {
    use ringsweep::preset::Preset;
    let ctx = egui::Context::default();
    let backend =
        ringsweep::ui::jobs::SharedBackend::from_backend(std::sync::Arc::new(cpu_backend()));
    let mut explorer = ringsweep::ui::Explorer::new(Preset::bundled(preset).unwrap(), backend);
    explorer.view = view;
    if compare.is_empty() {
        explorer.start_sweep(&ctx);
    } else {
        for name in compare {
            explorer.add_compare(Preset::bundled(name).unwrap(), &ctx);
        }
    }
    explorer.wait_for_jobs();
    explorer
}

/// The CPU twin backend.
pub fn cpu_backend() -> Backend {
    Backend::open(BackendChoice::Cpu).unwrap().0
}

/// Runs the `ringsweep` binary with `args` in a scratch folder: whether it succeeded, its
/// stdout as JSON (Null when it is not JSON) and its stderr.
pub fn ringsweep_json(args: &[&str]) -> (bool, serde_json::Value, String) {
    let dir = std::env::temp_dir().join(format!("ringsweep-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let output = ringsweep_in(&dir, args);
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    let json = serde_json::from_slice(&output.stdout).unwrap_or(serde_json::Value::Null);
    (output.status.success(), json, stderr)
}

/// Runs the `ringsweep` binary with `args` in `dir` (also its XDG_RUNTIME_DIR).
pub fn ringsweep_in(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_ringsweep"))
        .current_dir(dir)
        .env("XDG_RUNTIME_DIR", dir)
        .args(args)
        .output()
        .unwrap()
}

/// [`ringsweep_in`], asserting that it succeeds (its stderr in the message otherwise).
pub fn ringsweep_ok(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    let output = ringsweep_in(dir, args);
    assert!(
        output.status.success(),
        "ringsweep {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

/// An .npy file of little-endian f32 in C order, read by the npyz crate (not by
/// ringsweep's writer's assumptions): (rows, columns) and the values, row by row.
pub fn read_npy(path: &std::path::Path) -> ((usize, usize), Vec<f32>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let npy = npyz::NpyFile::new(&bytes[..]).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(npy.order(), npyz::Order::C, "{}", path.display());
    let shape = npy.shape().to_vec();
    assert_eq!(shape.len(), 2, "{}: shape {shape:?}", path.display());
    let values: Vec<f32> = npy
        .into_vec::<f32>()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    ((shape[0] as usize, shape[1] as usize), values)
}

/// Fails unless `image` looks like a drawn figure, not a blank or uniform one: at least
/// 20 colours, at least 2 % of the pixels off the background (the most common colour),
/// and dark pixels of text or lines (at least 0.05 %).
pub fn assert_drawn(image: &image::RgbImage, what: &str) {
    let mut counts = std::collections::HashMap::new();
    for p in image.pixels() {
        *counts.entry(p.0).or_insert(0usize) += 1;
    }
    let total = (image.width() * image.height()) as usize;
    let background = counts.values().copied().max().unwrap_or(0);
    let dark = image
        .pixels()
        .filter(|p| p.0.iter().map(|&c| u32::from(c)).sum::<u32>() < 3 * 80)
        .count();
    assert!(counts.len() >= 20, "{what}: only {} colours", counts.len());
    assert!(
        (total - background) * 50 >= total,
        "{what}: {:.2} % of the pixels differ from the background",
        100.0 * (total - background) as f64 / total as f64
    );
    assert!(
        dark * 2000 >= total,
        "{what}: no text or lines ({dark} dark pixels)"
    );
}

/// The axis of a setup's fastest reached map pixel: an axis the layout surely reaches.
pub fn fastest_axis(result: &ringsweep::sweep::schedule::SetupResult, nside: u32) -> glam::DVec3 {
    let (pixel, _) = result
        .map_speed_rad_s
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .expect("a map with pixels");
    ringsweep::healpix::pixel_to_vec_nest(nside, pixel as u32)
}
