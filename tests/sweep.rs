//! Sweeps end to end: GPU and CPU twin agree on maps and metrics, the metrics show the
//! behaviour MODEL.md §4 predicts, and the output files are complete or absent.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::atomic::AtomicBool;

mod common;
use common::{cpu_backend, gpu_backend};

use glam::Vec3;
use ringsweep::engine::{Backend, SweepStatus, run_sweep};
use ringsweep::healpix::vec_to_pixel_nest;
use ringsweep::model::EquilibriumModel;
use ringsweep::preset::Preset;
use ringsweep::sweep::cpu::solve::evaluate;
use ringsweep::sweep::kernel_types::gpu_setup_data;
use ringsweep::sweep::schedule::SetupResult;

fn sweep(preset: &Preset, model: EquilibriumModel, backend: &Backend) -> Vec<SetupResult> {
    let plan = preset.sweep_schedule(model).unwrap();
    let mut results = Vec::new();
    let status = run_sweep(
        &plan,
        backend,
        &AtomicBool::new(false),
        &mut |_, _| {},
        &mut |r| {
            results.push(r);
            Ok(())
        },
    )
    .unwrap();
    assert!(matches!(status, SweepStatus::Completed { .. }));
    assert_eq!(results.len() as u64, plan.setup_count());
    results
}

const THREE_RINGS: &str = r#"
name = "agreement"
[object]
shape = "sphere"
radius_mm = 30.0
[model]
contact = "CONTACT"
[[rings]]
label = "thumb"
direction = [1.0, 0.0, 0.2]
finger_axis = [0.0, 0.0, 1.0]
[[rings]]
label = "index"
direction = [-0.5, 0.866, 0.2]
finger_axis = [0.0, 0.0, 1.0]
[[rings]]
label = "middle"
direction = [-0.5, -0.866, 0.2]
finger_axis = [0.0, 0.0, 1.0]
[sweep]
seed = 3
speed_samples = 1000
tilt_deg = { from = 10.0, to = 80.0, steps = 3 }
[sweep.directions]
index = { cone_deg = 10.0, variants = 2 }
[coverage]
nside = 16
target_nside = 16
# Level 0 only: the maps are compared pixel by pixel, and a refinement flag that one
# backend's rounding flips would add whole cells (tests/convergence.rs compares the
# refined metrics).
refine_levels = 0
"#;

/// Whether `axis` lies within `delta` radians of a pixel edge: some nearby direction bins
/// elsewhere.
fn near_bin_edge(nside: u32, axis: Vec3, delta: f32) -> bool {
    let pixel = vec_to_pixel_nest(nside, axis);
    let (e1, e2) = axis.any_orthonormal_pair();
    (0..16).any(|k| {
        let angle = k as f32 * std::f32::consts::TAU / 16.0;
        let moved = axis + (e1 * angle.cos() + e2 * angle.sin()) * delta;
        vec_to_pixel_nest(nside, moved) != pixel
    })
}

/// Maps equal except pixels that an axis within 1e-3 rad of a bin edge explains (values
/// per pixel within 1e-4 relative otherwise); coverage fractions within one target
/// (1/3072) per edge pixel, mean speed by what the edge pixels can move, max gap within 0.05°, orthogonality within 1e-4,
/// speeds within 1e-4 relative, stall fractions within 2 samples.
#[test]
fn gpu_and_cpu_twin_sweeps_agree() {
    let Some(gpu) = gpu_backend() else { return };
    let cpu = cpu_backend();
    for contact in ["point", "patch"] {
        for model in [EquilibriumModel::Dissipation, EquilibriumModel::Paper] {
            let preset = Preset::from_toml_str(
                &THREE_RINGS.replace("CONTACT", contact),
                "agreement.toml",
                "agreement",
            )
            .unwrap();
            let on_gpu = sweep(&preset, model, &gpu);
            let on_cpu = sweep(&preset, model, &cpu);
            let nside = preset.coverage.nside;
            let plan = preset.sweep_schedule(model).unwrap();
            for (g, c) in on_gpu.iter().zip(&on_cpu) {
                assert_eq!(g.setup, c.setup);
                // Every axis the CPU twin reached, for the edge explanation.
                let (setup, samples, speeds) = gpu_setup_data(
                    &c.setup.layout,
                    c.setup.index as u32,
                    preset.coverage.stall_rel,
                );
                let params = plan.params(1);
                let axes: Vec<Vec3> = (0..plan.samples_per_setup)
                    .map(|i| evaluate(&params, &setup, &samples, &speeds, i).0)
                    .filter(|e| e.speed_rad_s > 0.0)
                    .flat_map(|e| [Vec3::from_array(e.axis), -Vec3::from_array(e.axis)])
                    .collect();
                let mut edge_pixels = 0;
                for (pixel, (gv, cv)) in
                    g.map_speed_rad_s.iter().zip(&c.map_speed_rad_s).enumerate()
                {
                    let same = (gv - cv).abs() <= 1e-4 * gv.abs().max(cv.abs());
                    if same {
                        continue;
                    }
                    let explained = axes.iter().any(|a| {
                        let p = vec_to_pixel_nest(nside, *a) as usize;
                        near_bin_edge(nside, *a, 1e-3)
                            && (p == pixel || axes_near(*a, nside, pixel))
                    });
                    assert!(
                        explained,
                        "{contact} {}: pixel {pixel} differs ({gv} vs {cv}) with no axis near its edge",
                        model.name()
                    );
                    edge_pixels += 1;
                }
                let (gm, cm) = (&g.metrics, &c.metrics);
                // Map pixels on a bin edge, and up to three targets whose distance lies
                // within an f32 rounding of a threshold's key code (the GPU's dot may
                // round differently, and a key step is 0.001° at 2°).
                let allowed = (edge_pixels as f64 + 3.0) / 3072.0;
                assert!(
                    (gm.coverage_2deg - cm.coverage_2deg).abs() <= allowed,
                    "{gm:?} vs {cm:?}"
                );
                assert!((gm.coverage_5deg - cm.coverage_5deg).abs() <= allowed);
                assert!((gm.coverage_10deg - cm.coverage_10deg).abs() <= allowed);
                assert!((gm.max_gap_deg.unwrap() - cm.max_gap_deg.unwrap()).abs() < 0.05);
                assert!((gm.orthogonality - cm.orthogonality).abs() < 1e-4);
                assert!(
                    (gm.axis_speed_max_rad_s - cm.axis_speed_max_rad_s).abs()
                        < 1e-4 * cm.axis_speed_max_rad_s
                );
                // Each edge pixel can move the mean by at most max speed / reached pixels.
                let mean_allowed = 1e-4 * cm.axis_speed_mean_rad_s
                    + edge_pixels as f64 * cm.axis_speed_max_rad_s
                        / f64::from(cm.reached_pixels.max(1));
                assert!(
                    (gm.axis_speed_mean_rad_s - cm.axis_speed_mean_rad_s).abs() <= mean_allowed
                );
                assert!((gm.stall_fraction - cm.stall_fraction).abs() <= 2.0 / 1000.0);
                assert!(
                    edge_pixels * 100 <= gm.reached_pixels.max(1) as usize,
                    "{edge_pixels} edge pixels"
                );
            }
        }
    }
}

/// Whether `axis` moved by up to 1e-3 rad can land in `pixel`.
fn axes_near(axis: Vec3, nside: u32, pixel: usize) -> bool {
    let (e1, e2) = axis.any_orthonormal_pair();
    (0..16).any(|k| {
        let angle = k as f32 * std::f32::consts::TAU / 16.0;
        vec_to_pixel_nest(nside, axis + (e1 * angle.cos() + e2 * angle.sin()) * 1e-3) as usize
            == pixel
    })
}

const TWO_RINGS: &str = r#"
name = "two"
[object]
shape = "sphere"
radius_mm = 30.0
[[rings]]
direction = [1.0, 0.0, 0.2]
finger_axis = [0.0, 0.0, 1.0]
tilt_deg = 30.0
[[rings]]
direction = [-0.3, 0.9, 0.1]
finger_axis = [0.2, 0.0, 1.0]
tilt_deg = 60.0
[sweep]
speed_samples = 8192
[coverage]
target_nside = 32
"#;

#[test]
fn two_rings_reach_a_curve_of_axes() {
    let preset = Preset::from_toml_str(TWO_RINGS, "two.toml", "two").unwrap();
    let result = &sweep(&preset, EquilibriumModel::Dissipation, &cpu_backend())[0];
    let m = &result.metrics;
    eprintln!(
        "two rings: coverage 2/5/10 deg = {:.4} {:.4} {:.4}",
        m.coverage_2deg, m.coverage_5deg, m.coverage_10deg
    );
    // A curve's neighbourhood of half-width θ covers ~ L sin θ / 2π of the sphere: small
    // and about linear in θ (ratios 2.5 and 2 between 2°, 5° and 10°).
    assert!(m.coverage_5deg < 0.2, "{m:?}");
    let r1 = m.coverage_5deg / m.coverage_2deg;
    let r2 = m.coverage_10deg / m.coverage_5deg;
    assert!((1.9..=3.1).contains(&r1), "coverage 5/2 ratio {r1}");
    assert!((1.6..=2.4).contains(&r2), "coverage 10/5 ratio {r2}");
}

#[test]
fn paper_model_with_two_point_contacts_reaches_one_great_circle() {
    let preset = Preset::from_toml_str(TWO_RINGS, "two.toml", "two").unwrap();
    let plan = preset.sweep_schedule(EquilibriumModel::Paper).unwrap();
    let setup = plan.space.setup(0).unwrap();
    let (gpu_setup, samples, speeds) = gpu_setup_data(&setup.layout, 0, preset.coverage.stall_rel);
    // ω* is a weighted mean of ω_a and ω_b with signed speeds: in their plane.
    let normal = (Vec3::from_array(samples[0].alone_per_speed))
        .cross(Vec3::from_array(samples[1].alone_per_speed))
        .normalize();
    let params = plan.params(1);
    let mut checked = 0;
    for i in 0..preset.sweep.speed_samples {
        let (eval, _) = evaluate(&params, &gpu_setup, &samples, &speeds, i);
        if eval.speed_rad_s > 0.0 {
            assert!(Vec3::from_array(eval.axis).dot(normal).abs() < 1e-4);
            checked += 1;
        }
    }
    assert!(checked > 8000);
    let result = &sweep(&preset, EquilibriumModel::Paper, &cpu_backend())[0];
    let gap = result.metrics.max_gap_deg.unwrap();
    // The poles of the circle are 90° from it; the target grid (0.9° apart) comes close.
    assert!((88.5..=90.0).contains(&gap), "max gap {gap}");
}

#[test]
fn a_tilt_sweep_gives_smooth_metric_curves() {
    let preset = Preset::bundled("three-rings-tilt-sweep").unwrap();
    let results = sweep(&preset, EquilibriumModel::Dissipation, &cpu_backend());
    assert_eq!(results.len(), 19);
    // 0° and 90° are degenerate (every belt around, or along, its finger): leave them out,
    // and 85° too, where with belt patches the mean speed already falls steeply (0.18 rad/s
    // at 80°, 0.12 at 85°) on its way to the degenerate end.
    let interior = &results[1..results.len() - 2];
    // axis_speed_mean_rad_s is left out: it averages over the reached pixels, and the
    // refinement reaches the slow fans around nearly stalling speed directions at some
    // tilts and not at others.
    let curves: [(&str, Vec<f64>); 4] = [
        (
            "coverage_2deg",
            interior.iter().map(|r| r.metrics.coverage_2deg).collect(),
        ),
        (
            "coverage_5deg",
            interior.iter().map(|r| r.metrics.coverage_5deg).collect(),
        ),
        (
            "coverage_10deg",
            interior.iter().map(|r| r.metrics.coverage_10deg).collect(),
        ),
        (
            "max_gap_deg",
            interior
                .iter()
                .map(|r| r.metrics.max_gap_deg.unwrap())
                .collect(),
        ),
    ];
    for (name, values) in &curves {
        let range = values.iter().cloned().fold(f64::MIN, f64::max)
            - values.iter().cloned().fold(f64::MAX, f64::min);
        let steps: Vec<f64> = values.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        let largest = steps.iter().cloned().fold(0.0, f64::max);
        let variation: f64 = steps.iter().sum();
        eprintln!("{name}: {values:.3?}");
        // Smooth: no step jumps by much of the range, and no noisy back and forth.
        assert!(
            largest <= 0.4 * range + 1e-3,
            "{name}: step {largest} of range {range}"
        );
        assert!(
            variation <= 3.0 * range + 1e-3,
            "{name}: variation {variation} of range {range}"
        );
    }
}

#[test]
fn gpu_progress_moves_within_a_chunk_and_a_cancel_stops_it_between_parts() {
    let Some(backend) = gpu_backend() else { return };
    let Backend::Gpu { ctx, kernels, .. } = &backend else {
        unreachable!("asked for the GPU")
    };
    // One setup of 2^18 speed samples: a single chunk of the level-0 solve.
    let mut preset = Preset::bundled("three-rings-sphere").unwrap();
    preset.sweep.speed_samples = 1 << 18;
    preset.coverage.refine_levels = 0;
    let plan = preset.sweep_schedule(preset.equilibrium).unwrap();
    let (_, input) = plan.batch(0, 1).unwrap();
    let never = AtomicBool::new(false);
    let mut reports = Vec::new();
    let run = kernels
        .run_batch(ctx, &input, &never, &mut |n| reports.push(n))
        .unwrap();
    assert!(matches!(run, ringsweep::gpu::sweep::BatchRun::Done(_)));
    eprintln!("{} progress reports: {reports:?}", reports.len());
    assert!(reports.len() > 1, "progress moved once: {reports:?}");
    assert_eq!(reports.iter().sum::<u64>(), 1 << 18);
    // A cancel during the chunk stops it after the current part.
    let cancel = AtomicBool::new(false);
    let mut seen = 0u64;
    let run = kernels
        .run_batch(ctx, &input, &cancel, &mut |n| {
            seen += n;
            cancel.store(true, std::sync::atomic::Ordering::Relaxed);
        })
        .unwrap();
    assert!(matches!(run, ringsweep::gpu::sweep::BatchRun::Cancelled));
    assert!(seen < 1 << 18, "the whole chunk ran: {seen}");
}

/// A refinement level whose list does not fit its budget runs in passes, the setups that
/// do not fit waiting for the next: a batch of six tilts with a budget of one sample per
/// pass (one setup each) gives exactly the batch of one pass per level.
#[test]
fn a_level_split_into_passes_gives_the_same_batch() {
    let Some(gpu) = gpu_backend() else { return };
    let mut preset = Preset::bundled("three-rings-tilt-sweep").unwrap();
    preset.sweep.speed_samples = 1024;
    let plan = preset.sweep_schedule(preset.equilibrium).unwrap();
    let (_, input) = plan.batch(0, 6).unwrap();
    let never = AtomicBool::new(false);
    let whole = gpu.run_batch(&input, &never, &mut |_| {}).unwrap().unwrap();
    let mut tight = input.clone();
    tight.refine.list_budget_bytes = 8;
    let passes = gpu.run_batch(&tight, &never, &mut |_| {}).unwrap().unwrap();
    assert!(whole.refinement.iter().filter(|r| r.levels > 1).count() >= 2);
    assert_eq!(whole, passes);
}

/// Only dissipation sweeps in rotation mode that refine start their refinement levels
/// warm (`GpuParams::warm_start`): the paper's model has no Newton iteration to start,
/// twist mode solves for (ω, v), and a sweep that does not refine has no parents.
#[test]
fn refinement_levels_start_warm_where_they_can() {
    let warm = |name: &str, model: Option<EquilibriumModel>| {
        let preset = Preset::bundled(name).unwrap();
        let model = model.unwrap_or(preset.equilibrium);
        preset.sweep_schedule(model).unwrap().params(1).warm_start
    };
    assert_eq!(warm("three-rings-tilt-sweep", None), 1);
    assert_eq!(
        warm("three-rings-tilt-sweep", Some(EquilibriumModel::Paper)),
        0
    );
    assert_eq!(warm("tube-translate", None), 0);
    assert_eq!(warm("stress-1e7", None), 0);
}

/// The GPU's warm starts follow the CPU twin's: on a refining batch of the tilt sweep
/// (point contacts, 4 096 level-0 samples, tilts 20°–65°) the GPU leaves about as many
/// solves at the iteration cap as the twin does, and clearly fewer than with cold starts
/// (`warm_start` = 0). A child that read its parent's ω from the wrong entry of the warm
/// store would start far from its answer: a cold restart or a crawl, as cold.
#[test]
fn gpu_warm_starts_follow_the_twin() {
    let Some(gpu) = gpu_backend() else { return };
    let mut preset = Preset::bundled("three-rings-tilt-sweep").unwrap();
    preset.layout.contact = ringsweep::model::ContactModel::Point;
    let plan = preset.sweep_schedule(preset.equilibrium).unwrap();
    let (_, input) = plan.batch(4, 10).unwrap();
    assert_eq!(input.params.warm_start, 1);
    let mut cold = input.clone();
    cold.params.warm_start = 0;
    let never = AtomicBool::new(false);
    let unconverged = |input: &ringsweep::sweep::coverage::BatchInput, backend: &Backend| {
        let out = backend
            .run_batch(input, &never, &mut |_| {})
            .unwrap()
            .unwrap();
        out.stats.iter().map(|s| s.unconverged).sum::<u32>()
    };
    let gpu_warm = unconverged(&input, &gpu);
    let gpu_cold = unconverged(&cold, &gpu);
    let twin_warm = unconverged(&input, &cpu_backend());
    eprintln!("solves at the cap: GPU warm {gpu_warm}, twin warm {twin_warm}, GPU cold {gpu_cold}");
    assert!(
        gpu_warm.abs_diff(twin_warm) <= twin_warm / 10 + 5,
        "GPU warm {gpu_warm} against the twin's {twin_warm}"
    );
    assert!(
        f64::from(gpu_cold) > 1.2 * f64::from(gpu_warm),
        "cold {gpu_cold} against warm {gpu_warm}"
    );
}

/// The GPU measures a level's largest gap only where a decision or the output needs it
/// (its batch floods lazily); the CPU twin measures every level. Both must refine the
/// same levels, stop for the same reasons and report the same last changes: on the tilt
/// sweep, whose low tilts leave targets far from every axis (flooded) and refine until
/// the sample budget or the deepest level stops them.
#[test]
fn gpu_refinement_decisions_and_gaps_follow_the_twin() {
    let Some(gpu) = gpu_backend() else { return };
    let cpu = cpu_backend();
    let mut preset = Preset::bundled("three-rings-tilt-sweep").unwrap();
    preset.layout.contact = ringsweep::model::ContactModel::Point;
    preset.sweep.speed_samples = 1024;
    let plan = preset.sweep_schedule(preset.equilibrium).unwrap();
    let (_, input) = plan.batch(0, 19).unwrap();
    let never = AtomicBool::new(false);
    let on_gpu = gpu.run_batch(&input, &never, &mut |_| {}).unwrap().unwrap();
    let on_cpu = cpu.run_batch(&input, &never, &mut |_| {}).unwrap().unwrap();
    let targets = input.params.target_count;
    let gap = |m: &ringsweep::sweep::kernel_types::GpuMetrics| {
        ringsweep::sweep::coverage::convergence_metrics(m, targets)[2]
    };
    let mut far = 0;
    for (i, (g, c)) in on_gpu.refinement.iter().zip(&on_cpu.refinement).enumerate() {
        let (gm, cm) = (&on_gpu.metrics[i], &on_cpu.metrics[i]);
        far += usize::from(cm.targets_within_10deg < targets && c.levels > 1);
        // The refinement flags can differ by f32 rounding where two neighbours' axes
        // are at the refinement angle: a few cells of thousands.
        assert_eq!(
            (g.levels, g.converged),
            (c.levels, c.converged),
            "setup {i}"
        );
        assert!(
            g.speed_samples_used.abs_diff(c.speed_samples_used) * 200 <= c.speed_samples_used,
            "setup {i}: {g:?} vs {c:?}"
        );
        assert!(
            (gap(gm) - gap(cm)).abs() < 0.05,
            "setup {i}: {gm:?} vs {cm:?}"
        );
        assert!(
            (g.max_gap_change_deg - c.max_gap_change_deg).abs() < 0.05,
            "setup {i}: {g:?} vs {c:?}"
        );
        assert!((g.coverage_change - c.coverage_change).abs() < 2.0 / f64::from(targets));
    }
    // The case the lazy measurement is for: setups with far targets that refined.
    assert!(far >= 5, "{far} setups with far targets refined");
}

/// lavapipe ends every loop of a group of 8 invocations after 65 535 passes in all
/// (`loops_were_cut` in common.wgsl): a twist sweep of 96 contact samples per setup (3
/// rings × 32) runs past that, and on llvmpipe the GPU backend refuses it with an error
/// that says so and what to do, instead of returning solves cut short; the bundled
/// tube-translate (15 samples) runs within it. On another GPU both run.
#[test]
fn a_sweep_whose_loops_lavapipe_would_cut_is_refused_there() {
    let Some(backend) = gpu_backend() else { return };
    let Backend::Gpu { ctx, .. } = &backend else {
        unreachable!("asked for the GPU")
    };
    let llvmpipe = ctx.is_llvmpipe();
    let mut preset = Preset::bundled("tube-translate").unwrap();
    preset.sweep.speed_samples = 256;
    let bundled = preset.clone();
    preset.layout.contact = ringsweep::model::ContactModel::Patch { samples: 32 };
    let plan = preset.sweep_schedule(preset.equilibrium).unwrap();
    let outcome = run_sweep(
        &plan,
        &backend,
        &AtomicBool::new(false),
        &mut |_, _| {},
        &mut |_| Ok(()),
    );
    if llvmpipe {
        let Err(error) = outcome else {
            panic!("a sweep with its loops cut short ran")
        };
        let error = format!("{error:#}");
        assert!(
            error.contains("cut the loops of") && error.contains("--backend cpu"),
            "{error}"
        );
        eprintln!("refused: {error}");
    } else {
        outcome.unwrap();
    }
    let results = sweep(&bundled, bundled.equilibrium, &backend);
    assert!(results.iter().all(|r| r.metrics.coverage_10deg > 0.0));
}
