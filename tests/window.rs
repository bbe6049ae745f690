//! The real desktop window: `ringsweep gui` under Xvfb on wgpu (lavapipe here), a
//! screenshot with `xwd -root`, and the same state drawn by `ringsweep render`: the two
//! must agree within a tolerance (same drawing code, same renderer).
//!
//! A second test clicks an axis on the window's coverage map with xdotool and checks that
//! the window then shows what the same click gives in the headless explorer (the inverse
//! command: the speeds on the sliders, ω re-solved, the map's command line).
//!
//! Needs Xvfb, xwd and xdotool (Debian: xvfb, x11-apps, xdotool) and a GPU adapter;
//! `.ci/run` installs them.
//! Without them the test prints a loud SKIPPED line and passes, unless
//! RINGSWEEP_REQUIRE_DISPLAY=1 (or RINGSWEEP_REQUIRE_GPU=1) makes it fail, as in CI.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The size `ringsweep` (no arguments) opens its window at.
const WIDTH: u32 = 1600;
const HEIGHT: u32 = 1000;
/// The screen is larger than the window so that X's initial pointer (the screen centre)
/// is outside it and nothing is hovered.
const SCREEN: &str = "3400x2200x24";

struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn have(program: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {program}")])
        .stdout(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

fn out_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("window-test");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn xdg_runtime_dir() -> PathBuf {
    let dir = std::env::temp_dir().join("ringsweep-xdg-test");
    std::fs::create_dir_all(&dir).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).unwrap();
    }
    dir
}

/// Starts Xvfb on a free display and returns it with its number.
fn start_xvfb() -> (Killed, String) {
    for number in (90 + std::process::id() % 300)..(400 + std::process::id() % 300) {
        if Path::new(&format!("/tmp/.X11-unix/X{number}")).exists()
            || Path::new(&format!("/tmp/.X{number}-lock")).exists()
        {
            continue;
        }
        let display = format!(":{number}");
        let child = Command::new("Xvfb")
            .args([&display, "-screen", "0", SCREEN, "-nolisten", "tcp"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("cannot start Xvfb");
        let mut server = Killed(child);
        let started = Instant::now();
        while started.elapsed() < Duration::from_secs(10) {
            if Path::new(&format!("/tmp/.X11-unix/X{number}")).exists() {
                return (server, display);
            }
            if let Ok(Some(_)) = server.0.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    panic!("could not start Xvfb on any display");
}

/// An RGB image from an `xwd -root` dump (ZPixmap, 24/32 bits per pixel, either byte
/// order), cropped to `width` × `height` from the top left.
fn read_xwd(bytes: &[u8], width: u32, height: u32) -> image::RgbImage {
    let word = |i: usize| u32::from_be_bytes(bytes[4 * i..4 * i + 4].try_into().unwrap());
    let (header_size, format, screen_w, screen_h) = (word(0), word(2), word(4), word(5));
    let (byte_order, bits_per_pixel, bytes_per_line, ncolors) =
        (word(7), word(11), word(12), word(19));
    assert_eq!(format, 2, "xwd: expected a ZPixmap dump");
    assert!(
        bits_per_pixel == 32 || bits_per_pixel == 24,
        "xwd: {bits_per_pixel} bits per pixel"
    );
    assert!(width <= screen_w && height <= screen_h);
    let (red_mask, green_mask, blue_mask) = (word(14), word(15), word(16));
    let data = &bytes[(header_size + 12 * ncolors) as usize..];
    let step = (bits_per_pixel / 8) as usize;
    let channel = |pixel: u32, mask: u32| ((pixel & mask) >> mask.trailing_zeros()) as u8;
    image::RgbImage::from_fn(width, height, |x, y| {
        let at = y as usize * bytes_per_line as usize + x as usize * step;
        let raw = &data[at..at + step];
        let mut b = [0u8; 4];
        b[..step].copy_from_slice(raw);
        let pixel = if byte_order == 0 {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b) >> (8 * (4 - step))
        };
        image::Rgb([
            channel(pixel, red_mask),
            channel(pixel, green_mask),
            channel(pixel, blue_mask),
        ])
    })
}

/// Share of pixels whose largest channel difference exceeds `tolerance`.
fn differing_fraction(a: &image::RgbImage, b: &image::RgbImage, tolerance: u8) -> f64 {
    let differing = a
        .pixels()
        .zip(b.pixels())
        .filter(|(p, q)| {
            p.0.iter()
                .zip(q.0.iter())
                .any(|(x, y)| x.abs_diff(*y) > tolerance)
        })
        .count();
    differing as f64 / f64::from(a.width() * a.height())
}

fn distinct_colours(image: &image::RgbImage) -> usize {
    let mut colours: Vec<[u8; 3]> = image.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    colours.len()
}

/// `ringsweep ARGS` (no arguments: the default window) in a window on `display`, once it
/// reports ready.
fn open_window(args: &[&str], display: &str, dir: &Path) -> Killed {
    let ready = dir.join("ready");
    let _ = std::fs::remove_file(&ready);
    let log = dir.join("gui.log");
    let window = Command::new(env!("CARGO_BIN_EXE_ringsweep"))
        .args(args)
        .env("RINGSWEEP_READY_FILE", &ready)
        .env("DISPLAY", display)
        .env("XDG_RUNTIME_DIR", xdg_runtime_dir())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .expect("cannot start ringsweep gui");
    let mut window = Killed(window);
    let started = Instant::now();
    while !ready.exists() {
        if let Ok(Some(status)) = window.0.try_wait() {
            let log = std::fs::read_to_string(&log).unwrap_or_default();
            panic!("ringsweep gui exited ({status}) before it drew its frames:\n{log}");
        }
        assert!(
            started.elapsed() < Duration::from_secs(180),
            "the window did not report ready in 180 s"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    window
}

/// The window's part of the screen (the top left WIDTH × HEIGHT).
fn screenshot(display: &str) -> image::RgbImage {
    let dump = Command::new("xwd")
        .args(["-root", "-silent", "-display", display])
        .output()
        .expect("cannot run xwd");
    assert!(
        dump.status.success(),
        "xwd failed: {}",
        String::from_utf8_lossy(&dump.stderr)
    );
    read_xwd(&dump.stdout, WIDTH, HEIGHT)
}

fn xdotool(display: &str, args: &[&str]) {
    let status = Command::new("xdotool")
        .args(args)
        .env("DISPLAY", display)
        .status()
        .expect("cannot run xdotool");
    assert!(status.success(), "xdotool {args:?} failed");
}

/// Clicking the fastest axis on the window's coverage map commands its belt speeds: the
/// real window then shows what the headless explorer shows after the same click.
#[test]
fn clicking_an_axis_on_the_window_map_commands_its_speeds() {
    if !(have("Xvfb") && have("xwd") && have("xdotool")) {
        common::skip_or_fail(
            common::REQUIRE_DISPLAY,
            "Xvfb, xwd or xdotool is missing",
            "apt-get install xvfb x11-apps xdotool",
        );
        return;
    }
    let Some(gpu) = common::gpu_backend() else {
        return;
    };
    let dir = out_dir().join("click");
    std::fs::create_dir_all(&dir).unwrap();
    // The same explorer headless, on the same backend as the window: where its map is,
    // and what the click gives.
    let backend = ringsweep::ui::jobs::SharedBackend::from_backend(std::sync::Arc::new(gpu));
    let preset = ringsweep::preset::Preset::bundled("three-rings-sphere").unwrap();
    let mut expected = ringsweep::ui::Explorer::new(preset.clone(), backend);
    expected.start_and_wait(&ringsweep::ui::Startup {
        presets: vec![preset],
        view: ringsweep::ui::View::Map,
        sweep: true,
        speeds_mm_s: None,
    });
    let mut renderer = ringsweep::ui::headless::HeadlessRenderer::new().unwrap();
    let size = [WIDTH, HEIGHT];
    let before =
        ringsweep::ui::headless::render_explorer(&mut renderer, &mut expected, size, 1.0).unwrap();
    let map_rect = expected.state.map_rect.expect("the map view draws the map");
    let result = expected.state.selected().unwrap().clone();
    let axis = common::fastest_axis(&result, expected.state.nside());
    let at = ringsweep::ui::coverage::map_point(map_rect, axis).round();
    let clicked = ringsweep::ui::coverage::map_direction(map_rect, at).unwrap();
    let command = expected.state.command_axis(clicked).unwrap();
    assert!(command.reaches(), "{command:?}");
    let after =
        ringsweep::ui::headless::render_explorer(&mut renderer, &mut expected, size, 1.0).unwrap();
    let (before, after) = (
        image::DynamicImage::ImageRgba8(before).to_rgb8(),
        image::DynamicImage::ImageRgba8(after).to_rgb8(),
    );

    let (_xvfb, display) = start_xvfb();
    let window_size = format!("{WIDTH}x{HEIGHT}");
    let _window = open_window(
        &[
            "gui",
            "three-rings-sphere",
            "--view",
            "map",
            "--size",
            &window_size,
        ],
        &display,
        &dir,
    );
    let (x, y) = (format!("{}", at.x as i32), format!("{}", at.y as i32));
    xdotool(&display, &["mousemove", "--sync", &x, &y]);
    std::thread::sleep(Duration::from_millis(300));
    xdotool(&display, &["click", "1"]);
    // Off the window, so that no hover readout is drawn, then time to re-solve and redraw.
    std::thread::sleep(Duration::from_millis(500));
    xdotool(&display, &["mousemove", "--sync", "3000", "2100"]);
    let started = Instant::now();
    let mut shown = screenshot(&display);
    while differing_fraction(&shown, &after, 24) > 0.005
        && started.elapsed() < Duration::from_secs(20)
    {
        std::thread::sleep(Duration::from_millis(500));
        shown = screenshot(&display);
    }
    shown.save(dir.join("window-after-click.png")).unwrap();
    after.save(dir.join("expected-after-click.png")).unwrap();
    let to_after = differing_fraction(&shown, &after, 24);
    let to_before = differing_fraction(&shown, &before, 24);
    eprintln!(
        "after the click the window differs from the commanded explorer in {:.3} % of pixels, \
         from the explorer before the click in {:.3} % ({})",
        100.0 * to_after,
        100.0 * to_before,
        dir.display()
    );
    assert!(
        to_after < 0.005,
        "the window after the click differs from the commanded explorer in {:.2} % of pixels",
        100.0 * to_after
    );
    assert!(
        to_before > 2.0 * to_after + 0.001,
        "the click changed nothing visible ({:.3} % from before, {:.3} % from after)",
        100.0 * to_before,
        100.0 * to_after
    );
}

#[test]
fn ringsweep_without_arguments_opens_the_window_which_matches_render() {
    if !(have("Xvfb") && have("xwd")) {
        common::skip_or_fail(
            common::REQUIRE_DISPLAY,
            "Xvfb or xwd is missing",
            "apt-get install xvfb x11-apps",
        );
        return;
    }
    // The window draws with wgpu: without an adapter it cannot open.
    if common::gpu_backend().is_none() {
        return;
    }
    let dir = out_dir();
    let (_xvfb, display) = start_xvfb();
    let size = format!("{WIDTH}x{HEIGHT}");
    // Exactly the README's run command: no arguments, a display present.
    let window = open_window(&[], &display, &dir);
    let shown = screenshot(&display);
    drop(window);

    shown.save(dir.join("window.png")).unwrap();
    assert!(
        distinct_colours(&shown) > 500,
        "the window screenshot is (nearly) blank"
    );

    let rendered_path = dir.join("render.png");
    let render = Command::new(env!("CARGO_BIN_EXE_ringsweep"))
        .args([
            "render",
            "three-rings-tilt-sweep",
            "--view",
            "dashboard",
            "--size",
            &size,
            "--out",
        ])
        .arg(&rendered_path)
        .env("XDG_RUNTIME_DIR", xdg_runtime_dir())
        .env_remove("DISPLAY")
        .output()
        .unwrap();
    assert!(
        render.status.success(),
        "render failed: {}",
        String::from_utf8_lossy(&render.stderr)
    );
    let rendered = image::open(&rendered_path).unwrap().to_rgb8();
    assert_eq!(rendered.dimensions(), (WIDTH, HEIGHT));
    // The only expected differences: the sweep's wall time in the results panel, and
    // anti-aliasing at the edges of shapes.
    let fraction = differing_fraction(&shown, &rendered, 24);
    eprintln!(
        "window vs render: {:.3} % of pixels differ by more than 24/255 ({} and {})",
        100.0 * fraction,
        dir.join("window.png").display(),
        rendered_path.display()
    );
    assert!(
        fraction < 0.005,
        "window and render differ in {:.2} % of pixels",
        100.0 * fraction
    );
}
