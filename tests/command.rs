//! `ringsweep command`: the fastest belt speeds for a hand-frame axis, checked against a
//! dense search over speed directions (f64 model) and replayed through `solve`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::DVec3;
use ringsweep::model::equilibrium::{self, SolverSettings};
use ringsweep::preset::Preset;
use ringsweep::rng::SplitMix64;

mod common;

use common::ringsweep_json as ringsweep;

fn vec3(value: &serde_json::Value) -> DVec3 {
    let a: Vec<f64> = value
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    DVec3::new(a[0], a[1], a[2])
}

/// ω at `n` random speed directions on the surface of the speed box, with the speeds.
fn dense_search(preset: &Preset, n: usize, seed: u64) -> Vec<(Vec<f64>, DVec3)> {
    let mut rng = SplitMix64::new(seed);
    let max: Vec<f64> = preset
        .layout
        .rings
        .iter()
        .map(|r| r.max_speed_mm_s)
        .collect();
    let settings = SolverSettings::default();
    (0..n)
        .map(|_| {
            let raw: Vec<f64> = max.iter().map(|_| rng.range(-1.0, 1.0)).collect();
            let largest = raw.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let speeds: Vec<f64> = raw.iter().zip(&max).map(|(x, m)| x / largest * m).collect();
            let omega = equilibrium::solve(
                preset.equilibrium,
                &preset.layout.samples(&speeds),
                &settings,
            )
            .omega_rad_s;
            (speeds, omega)
        })
        .collect()
}

/// Dense samples count as turning about an axis within this angle (degrees): tight, since
/// near some axes |ω| changes by a fifth within a degree of axis.
const DENSE_AXIS_DEG: f64 = 0.1;

/// The largest |ω| among the dense samples whose axis is within DENSE_AXIS_DEG of `axis`.
fn dense_best(samples: &[(Vec<f64>, DVec3)], axis: DVec3) -> f64 {
    samples
        .iter()
        .flat_map(|(_, w)| [*w, -*w])
        .filter(|w| w.length() > 0.0 && w.angle_between(axis).to_degrees() <= DENSE_AXIS_DEG)
        .map(|w| w.length())
        .fold(0.0, f64::max)
}

/// On reachable axes of bundled presets (the axes of random dense samples that turn at a
/// fifth of the fastest rate or more): `command` lands within 1° — checked by `solve` at
/// its speeds — and at least 0.95 of the fastest rate of the dense samples (20 000 speed
/// directions) that turn about that axis, within DENSE_AXIS_DEG (the sample it came from
/// among them).
#[test]
fn commands_reach_their_axes_at_the_fastest_speed_a_dense_search_finds() {
    for (k, name) in [
        "three-rings-sphere",
        "two-rings-sphere",
        "cube-precision",
        "pinch-sphere",
        "wedge-pie",
        "study-4-rings",
    ]
    .into_iter()
    .enumerate()
    {
        let preset = Preset::bundled(name).unwrap();
        let samples = dense_search(&preset, 20_000, 7 + k as u64);
        let fastest = samples.iter().map(|(_, w)| w.length()).fold(0.0, f64::max);
        let mut rng = SplitMix64::new(100 + k as u64);
        let mut checked = 0;
        while checked < 4 {
            let (_, omega) = &samples[rng.below(samples.len())];
            if omega.length() < 0.2 * fastest {
                continue;
            }
            let axis = omega.normalize();
            let text = format!("{},{},{}", axis.x, axis.y, axis.z);
            let (ok, report, stderr) = ringsweep(&["command", name, "--axis", &text, "--json"]);
            assert!(ok, "{name} {text}: {stderr}");
            let speeds: Vec<String> = report["speeds_mm_s"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| s.as_f64().unwrap().to_string())
                .collect();
            let (ok, solved, stderr) =
                ringsweep(&["solve", name, "--speeds", &speeds.join(","), "--json"]);
            assert!(ok, "{stderr}");
            let omega_solved = vec3(&solved["omega_rad_s"]);
            let angle = omega_solved.angle_between(axis).to_degrees();
            let best = dense_best(&samples, axis);
            eprintln!(
                "{name} axis {text}: command {:.5} rad/s at {angle:.4} deg (reported {:.4}), dense search best {best:.5} rad/s within {DENSE_AXIS_DEG} deg",
                omega_solved.length(),
                report["angle_error_deg"].as_f64().unwrap()
            );
            assert!(angle <= 1.0, "{name} {text}: {angle} deg off");
            assert!(
                (report["angle_error_deg"].as_f64().unwrap() - angle).abs() < 1e-6,
                "the reported error is the true one"
            );
            assert_eq!(report["reachable"], true);
            assert!(
                omega_solved.length() >= 0.95 * best,
                "{name} {text}: {} rad/s, dense search {best}",
                omega_solved.length()
            );
            checked += 1;
        }
    }
}

/// Where the axis cannot be reached (two rings reach a curve of axes), `command` says so,
/// and its nearest command is no farther off than the nearest axis a dense search finds
/// (plus half a degree).
#[test]
fn an_unreachable_axis_is_reported_with_how_far_off_the_nearest_command_is() {
    let name = "two-rings-sphere";
    let preset = Preset::bundled(name).unwrap();
    let samples = dense_search(&preset, 20_000, 3);
    let stall = 1e-3 * 10.0 / 25.0;
    for text in ["1,0.3,0.2", "0.2,1,0.5"] {
        let axis = {
            let v: Vec<f64> = text.split(',').map(|x| x.parse().unwrap()).collect();
            DVec3::new(v[0], v[1], v[2]).normalize()
        };
        let nearest = samples
            .iter()
            .flat_map(|(_, w)| [*w, -*w])
            .filter(|w| w.length() > stall)
            .map(|w| w.angle_between(axis).to_degrees())
            .fold(180.0, f64::min);
        let (ok, report, stderr) = ringsweep(&["command", name, "--axis", text, "--json"]);
        assert!(ok, "{stderr}");
        let error = report["angle_error_deg"].as_f64().unwrap();
        eprintln!(
            "{name} {text}: command {error:.3} deg off, dense search nearest {nearest:.3} deg"
        );
        assert_eq!(report["reachable"], false);
        assert!(stderr.contains("not reachable"), "{stderr}");
        assert!(
            error > 1.0 && error <= nearest + 0.5,
            "{error} vs {nearest}"
        );
    }
    let (ok, _, stderr) = ringsweep(&["command", name, "--axis", "0,0,0"]);
    assert!(
        !ok && stderr.contains("--axis") && stderr.contains("zero"),
        "{stderr}"
    );
    let (ok, _, stderr) = ringsweep(&["command", "tube-translate", "--axis", "0,0,1"]);
    assert!(!ok && stderr.contains("twist"), "{stderr}");
}
