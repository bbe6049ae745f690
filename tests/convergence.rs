//! Coverage that converges (MODEL.md §4): the refined speed grid's coverage_5deg and
//! coverage_10deg at default settings against a deeper reference (the same layout refined
//! to 4° with a 1000× budget, down to the deepest level), on the skew layout, every
//! bundled preset's own setup and random layouts, on the CPU twin and the GPU (which
//! agree within 0.01). The default is within 0.01 of the reference everywhere. Where the
//! belts nearly stall in some direction the axes around it sweep a wide fan at small |ω|
//! that only deep levels reach; a level that leaves neighbours more than FAN_FACTOR × 8°
//! apart is therefore never calm (before that rule the default stopped 0.011–0.018 short
//! on the skew layout, cube-precision and tube-power). The reference there still reports
//! `converged = false`: it is deeper, not the continuum. The refinement is also nearer the
//! reference than a uniform grid with as many solves. Every comparison is printed.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use ringsweep::engine::{Backend, sweep_own_setup};
use ringsweep::preset::Preset;
use ringsweep::rng::SplitMix64;
use ringsweep::sweep::schedule::SetupResult;

/// The reference: refined to 4° (half the default), budget 1000 × level 0.
fn reference(preset: &Preset) -> Preset {
    let mut p = preset.clone();
    p.coverage.refine_deg = 4.0;
    p.coverage.refine_budget = 1000;
    p.coverage.tolerance = 0.001;
    p
}

/// The preset's own setup swept on `backend`.
fn own(preset: &Preset, backend: &Backend) -> SetupResult {
    sweep_own_setup(preset, backend).unwrap().1
}

#[track_caller]
fn close(what: &str, ours: &SetupResult, truth: &SetupResult, bound: f64) {
    let (a, b) = (&ours.metrics, &truth.metrics);
    eprintln!(
        "{what}: {:.4}/{:.4} with {} samples (converged {}), reference {:.4}/{:.4} with {} (converged {})",
        a.coverage_5deg,
        a.coverage_10deg,
        a.refinement.speed_samples_used,
        a.refinement.converged,
        b.coverage_5deg,
        b.coverage_10deg,
        b.refinement.speed_samples_used,
        b.refinement.converged
    );
    for (name, x, y) in [
        ("coverage_5deg", a.coverage_5deg, b.coverage_5deg),
        ("coverage_10deg", a.coverage_10deg, b.coverage_10deg),
    ] {
        assert!(
            (x - y).abs() <= bound,
            "{what}: {name} {x:.4} with {} samples, reference {y:.4} with {}",
            a.refinement.speed_samples_used,
            b.refinement.speed_samples_used
        );
    }
}

/// The skew layout of the issue: three rings on a 25 mm sphere at tilts 10°, 55°, −20°,
/// point contacts.
fn skew() -> Preset {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/presets/three-rings-sphere.toml"
    ))
    .unwrap();
    let mut tilts = ["10.0", "55.0", "-20.0"].into_iter();
    let mut out = String::new();
    for line in text.lines() {
        if line.starts_with("tilt_deg = 30.0") {
            out.push_str(&format!("tilt_deg = {}\n", tilts.next().unwrap()));
        } else {
            out.push_str(&line.replace("radius_mm = 30.0", "radius_mm = 25.0"));
            out.push('\n');
        }
    }
    let out = out.replace("contact = \"patch\"", "contact = \"point\"");
    Preset::from_toml_str(&out, "skew.toml", "skew").unwrap()
}

#[test]
fn refinement_converges_where_five_times_the_uniform_solves_do_not() {
    let cpu = common::cpu_backend();
    let preset = skew();
    let truth = own(&reference(&preset), &cpu);
    let adaptive = own(&preset, &cpu);
    close("skew layout, default", &adaptive, &truth, 0.01);
    let used = adaptive.metrics.refinement.speed_samples_used;
    let mut uniform = preset.clone();
    uniform.coverage.refine_levels = 0;
    uniform.sweep.speed_samples = 5 * used;
    let flat = own(&uniform, &cpu);
    let error = |r: &SetupResult| error(r, &truth);
    eprintln!(
        "skew layout: reference {:.4}/{:.4} ({} samples); refined {:.4}/{:.4} with {used} samples (error {:.4}); uniform {:.4}/{:.4} with {} samples (error {:.4})",
        truth.metrics.coverage_5deg,
        truth.metrics.coverage_10deg,
        truth.metrics.refinement.speed_samples_used,
        adaptive.metrics.coverage_5deg,
        adaptive.metrics.coverage_10deg,
        error(&adaptive),
        flat.metrics.coverage_5deg,
        flat.metrics.coverage_10deg,
        flat.metrics.refinement.speed_samples_used,
        error(&flat)
    );
    assert!(
        flat.metrics.refinement.speed_samples_used >= 4 * used,
        "the uniform grid's samples"
    );
    assert!(
        error(&flat) > 3.0 * error(&adaptive) && error(&flat) > 0.02,
        "uniform sampling with 5x the solves is off by {:.4}, the refinement by {:.4}",
        error(&flat),
        error(&adaptive)
    );
}

/// |error| of coverage_5deg and coverage_10deg against `truth`, the larger.
fn error(r: &SetupResult, truth: &SetupResult) -> f64 {
    (r.metrics.coverage_5deg - truth.metrics.coverage_5deg)
        .abs()
        .max((r.metrics.coverage_10deg - truth.metrics.coverage_10deg).abs())
}

/// The refinement is at least as near `truth` as a uniform grid with the same number of
/// solves (within 0.002 for rounding).
fn beats_uniform(what: &str, preset: &Preset, refined: &SetupResult, truth: &SetupResult) {
    let mut uniform = preset.clone();
    uniform.coverage.refine_levels = 0;
    uniform.sweep.speed_samples = refined.metrics.refinement.speed_samples_used;
    let flat = own(&uniform, &common::cpu_backend());
    eprintln!(
        "{what}: error {:.4} refined ({} samples), {:.4} uniform ({} samples)",
        error(refined, truth),
        refined.metrics.refinement.speed_samples_used,
        error(&flat, truth),
        flat.metrics.refinement.speed_samples_used
    );
    assert!(
        error(refined, truth) <= error(&flat, truth) + 0.002,
        "{what}: refined off by {:.4}, uniform with as many solves by {:.4}",
        error(refined, truth),
        error(&flat, truth)
    );
}

#[test]
fn every_bundled_preset_converges_on_cpu_and_gpu() {
    let cpu = common::cpu_backend();
    let gpu = common::gpu_backend_for_half();
    for (name, _) in ringsweep::preset::BUNDLED {
        let preset = Preset::bundled(name).unwrap();
        let truth = own(&reference(&preset), &cpu);
        let on_cpu = own(&preset, &cpu);
        close(name, &on_cpu, &truth, 0.01);
        beats_uniform(name, &preset, &on_cpu, &truth);
        if let Some(gpu) = &gpu {
            let on_gpu = own(&preset, gpu);
            close(&format!("{name} (gpu against cpu)"), &on_gpu, &on_cpu, 0.01);
        }
    }
}

#[test]
fn random_layouts_converge() {
    let cpu = common::cpu_backend();
    let gpu = common::gpu_backend_for_half();
    let mut rng = SplitMix64::new(41);
    let base = skew();
    for case in 0..6 {
        let mut preset = base.clone();
        for ring in &mut preset.layout.rings {
            ring.tilt_deg = rng.range(-60.0, 60.0);
            ring.direction = (ring.direction + 0.3 * rng.unit_vector()).normalize();
        }
        let truth = own(&reference(&preset), &cpu);
        let on_cpu = own(&preset, &cpu);
        close(&format!("random layout {case}"), &on_cpu, &truth, 0.01);
        beats_uniform(&format!("random layout {case}"), &preset, &on_cpu, &truth);
        if let Some(gpu) = &gpu {
            let on_gpu = own(&preset, gpu);
            close(
                &format!("random layout {case} (gpu against cpu)"),
                &on_gpu,
                &on_cpu,
                0.01,
            );
        }
    }
}
