//! The GPU kernels agree with their CPU twins, and both with the f64 reference, within the
//! tolerances stated in each test. These run on whatever adapter opens (lavapipe in CI);
//! with no adapter they print a loud SKIPPED line, or fail with RINGSWEEP_REQUIRE_GPU=1.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::DVec3;
use ringsweep::gpu::GpuContext;
use ringsweep::gpu::sweep::SweepKernels;
use ringsweep::model::equilibrium::{self, EquilibriumModel, SolverSettings};
use ringsweep::model::{ContactModel, Layout};
use ringsweep::rng::SplitMix64;
use ringsweep::sweep::coverage::BatchInput;
use ringsweep::sweep::cpu::solve::{evaluate, speed_vector};
use ringsweep::sweep::kernel_types::{
    GpuParams, GpuSample, GpuSetup, MODEL_DISSIPATION, MODEL_PAPER, gpu_setup_data,
};

mod common;

fn gpu() -> Option<(GpuContext, SweepKernels)> {
    match common::gpu_backend()? {
        ringsweep::engine::Backend::Gpu { ctx, kernels, .. } => Some((ctx, kernels)),
        ringsweep::engine::Backend::Cpu { .. } => unreachable!("asked for the GPU"),
    }
}

fn random_layout(rng: &mut SplitMix64) -> Layout {
    let shape = common::random_shape(rng);
    let contact = if rng.below(2) == 0 {
        ContactModel::Point
    } else {
        ContactModel::Patch { samples: 5 }
    };
    let draw = common::LayoutDraw {
        max_speed_mm_s: Some((5.0, 15.0)),
        ..Default::default()
    };
    common::random_layout(rng, shape, contact, draw)
}

fn input_for(layouts: &[Layout], model: u32, samples_per_setup: u32) -> BatchInput {
    let mut input = BatchInput {
        params: GpuParams {
            seed_lo: 11,
            seed_hi: 0,
            samples_per_setup,
            model,
            batch_setups: layouts.len() as u32,
            nside: 8,
            pixel_count: 768,
            target_count: 12,
            ..Default::default()
        },
        setups: Vec::new(),
        samples: Vec::new(),
        max_speeds_mm_s: Vec::new(),
        cover: std::sync::Arc::new(ringsweep::sweep::cover::CoverTables::new(1)),
        refine: ringsweep::sweep::coverage::RefineRule::NONE,
    };
    for (i, layout) in layouts.iter().enumerate() {
        let (mut setup, samples, speeds) = gpu_setup_data(layout, i as u32, 1e-3);
        setup.sample_start = input.samples.len() as u32;
        setup.ring_start = input.max_speeds_mm_s.len() as u32;
        input.setups.push(setup);
        input.samples.extend(samples);
        input.max_speeds_mm_s.extend(speeds);
    }
    input
}

/// A whole batch on the GPU, uncancelled.
fn gpu_batch(
    ctx: &GpuContext,
    kernels: &SweepKernels,
    input: &BatchInput,
) -> ringsweep::sweep::coverage::BatchOutput {
    let never = std::sync::atomic::AtomicBool::new(false);
    match kernels.run_batch(ctx, input, &never, &mut |_| {}).unwrap() {
        ringsweep::gpu::sweep::BatchRun::Done(output) => *output,
        ringsweep::gpu::sweep::BatchRun::Cancelled => unreachable!("not cancelled"),
    }
}

/// A setup's contact samples and ring speed limits in the batch input.
fn setup_data<'a>(input: &'a BatchInput, setup: &GpuSetup) -> (&'a [GpuSample], &'a [f32]) {
    let samples = &input.samples
        [setup.sample_start as usize..(setup.sample_start + setup.sample_count) as usize];
    let max_speeds = &input.max_speeds_mm_s
        [setup.ring_start as usize..(setup.ring_start + setup.ring_count) as usize];
    (samples, max_speeds)
}

/// The belt speeds of speed sample `sample`, as the f64 solver takes them.
fn speeds_f64(
    input: &BatchInput,
    setup: &GpuSetup,
    max_speeds: &[f32],
    layout: &Layout,
    sample: u32,
) -> Vec<f64> {
    let speeds = speed_vector(&input.params, setup, max_speeds, sample);
    speeds[..layout.rings.len()]
        .iter()
        .map(|&s| f64::from(s))
        .collect()
}

/// The f64 reference's ω for speed sample `sample` where its answer is unique (equally
/// good axes within 0.1°); None where it is not.
fn unique_f64_omega(
    input: &BatchInput,
    setup: &GpuSetup,
    max_speeds: &[f32],
    layout: &Layout,
    sample: u32,
) -> Option<DVec3> {
    let speeds = speeds_f64(input, setup, max_speeds, layout, sample);
    let reference =
        equilibrium::solve_dissipation(&layout.samples(&speeds), &SolverSettings::default());
    let unique = !reference.ambiguity.unbounded && reference.ambiguity.ambiguity_deg <= 0.1;
    unique.then_some(reference.omega_rad_s)
}

/// Angle (degrees) and relative speed difference between two angular velocities.
fn difference(a: DVec3, b: DVec3) -> (f64, f64) {
    let scale = a.length().max(b.length());
    if scale == 0.0 {
        return (0.0, 0.0);
    }
    let angle = if a.length() > 0.0 && b.length() > 0.0 {
        a.angle_between(b).to_degrees()
    } else {
        180.0
    };
    (angle, (a.length() - b.length()).abs() / scale)
}

/// Three point contacts at 45° tilt (the bundled tilt sweep's layout there) with speeds
/// where one contact sticks while the other two slip: the solves the sweep's refinement
/// asks for. The f32 twin's Newton step once crawled along the turns about the stuck
/// point (its term's f32 rounding hid the other contacts' curvature there) and stopped at
/// the iteration cap up to 44° from the f64 answer, at 10, 4.90, 2.40 mm/s among others;
/// `split_newton_solve` solves that direction apart. Every unique solve of the grid now
/// lands within 0.2° and 0.5 % of the f64 reference.
#[test]
fn cpu_twin_follows_a_sticking_contact_to_the_f64_answer() {
    use ringsweep::sweep::cpu::solve::solve_dissipation;
    use ringsweep::sweep::kernel_types::MAX_RINGS;
    let specs = [
        DVec3::new(1.0, 0.0, 0.2),
        DVec3::new(-0.5, 0.866, 0.2),
        DVec3::new(-0.5, -0.866, 0.2),
    ]
    .into_iter()
    .map(|direction| common::ring(direction, DVec3::Z, 45.0))
    .collect();
    let layout = Layout::new(
        ringsweep::model::Shape::Sphere { radius_mm: 30.0 },
        specs,
        ContactModel::Point,
    )
    .unwrap();
    let input = input_for(std::slice::from_ref(&layout), MODEL_DISSIPATION, 1);
    let setup = &input.setups[0];
    let (samples, _) = setup_data(&input, setup);
    let (mut solves, mut worst) = (0, (0.0f64, 0.0f64, [0.0f32; 3]));
    for i in 0..=8 {
        for j in 0..=8 {
            for sign in [1.0f32, -1.0] {
                let speeds = [
                    10.0 * sign,
                    (4.5 + 0.1 * i as f32) * sign,
                    (2.0 + 0.1 * j as f32) * sign,
                ];
                let speeds64: Vec<f64> = speeds.iter().map(|&s| f64::from(s)).collect();
                let reference = equilibrium::solve_dissipation(
                    &layout.samples(&speeds64),
                    &SolverSettings::default(),
                );
                if reference.ambiguity.unbounded || reference.ambiguity.ambiguity_deg > 0.1 {
                    continue;
                }
                let mut all = [0.0f32; MAX_RINGS];
                all[..3].copy_from_slice(&speeds);
                let outcome = solve_dissipation(samples, setup, &all);
                let (angle, speed) =
                    difference(outcome.omega_rad_s.as_dvec3(), reference.omega_rad_s);
                solves += 1;
                if angle > worst.0 {
                    worst = (angle, speed, speeds);
                }
                assert!(
                    angle < 0.2 && speed < 0.005,
                    "at {speeds:?} mm/s the f32 twin is {angle:.3}° and {:.3} % from the f64 \
                     answer ({} iterations)",
                    100.0 * speed,
                    outcome.iterations
                );
            }
        }
    }
    eprintln!("{solves} unique solves, worst {worst:?}");
    assert!(solves > 100, "only {solves} unique solves");
}

/// The warm start (`GpuParams::warm_start`): a refinement level's child, solved from its
/// parent's ω in the last smoothing stage, lands where the f64 reference does as often as
/// the cold start does, in far fewer iterations. The children are those the bundled tilt
/// sweep's first refinement level asks for (point contacts, 4 096 level-0 samples, every
/// fifth tilt); equilibria that are not unique are left out (their midpoint is compared
/// elsewhere). At 0° tilt, where one ring slips fast beside two slow ones, the smoothed
/// power is flat in f32 far from the answer and a warm solve once stopped there after
/// one step, 180° off; it now starts again cold when its line search fails.
#[test]
fn warm_started_children_land_on_the_f64_answer_in_fewer_iterations() {
    use ringsweep::sweep::cpu::batch::refinement_list;
    use ringsweep::sweep::cpu::refine::level0_flags;
    use ringsweep::sweep::cpu::solve::evaluate_from;
    let mut preset = ringsweep::preset::Preset::bundled("three-rings-tilt-sweep").unwrap();
    preset.layout.contact = ContactModel::Point;
    preset.sweep.speed_samples = 4096;
    let plan = preset.sweep_schedule(preset.equilibrium).unwrap();
    let (setups, input) = plan.batch(0, plan.setup_count() as u32).unwrap();
    assert_eq!(input.params.warm_start, 1, "the tilt sweep refines warm");
    let grid = input.grid().unwrap();
    let n = input.params.samples_per_setup;
    let (mut children, mut iterations) = (0u64, [0u64; 2]);
    // Cold, warm: the worst angle to the f64 answer and the count beyond 0.05°.
    let (mut worst, mut loose) = ([0.0f64; 2], [0u64; 2]);
    for (setup, gpu_setup) in setups.iter().zip(&input.setups).step_by(5) {
        let (samples, max_speeds) = setup_data(&input, gpu_setup);
        let solve = |sample: u32, start: glam::Vec3| {
            evaluate_from(&input.params, gpu_setup, samples, max_speeds, sample, start)
        };
        let level0: Vec<_> = (0..n).map(|s| solve(s, glam::Vec3::ZERO)).collect();
        let evals: Vec<_> = level0.iter().map(|(eval, _)| *eval).collect();
        let flags = level0_flags(&grid, &evals, input.params.refine_cos, input.params.fan_cos);
        let list = refinement_list(&grid, &(0..n).collect::<Vec<_>>(), &flags.refine);
        for (&child, &parent) in list.samples.iter().zip(&list.parents) {
            let Some(reference) =
                unique_f64_omega(&input, gpu_setup, max_speeds, &setup.layout, child)
            else {
                continue;
            };
            let parent_omega = level0[parent as usize].1.omega_rad_s;
            for (k, start) in [glam::Vec3::ZERO, parent_omega].into_iter().enumerate() {
                let (_, outcome) = solve(child, start);
                let (angle, _) = difference(outcome.omega_rad_s.as_dvec3(), reference);
                worst[k] = worst[k].max(angle);
                loose[k] += u64::from(angle > 0.05);
                iterations[k] += u64::from(outcome.iterations);
            }
            children += 1;
        }
    }
    let mean = |k: usize| iterations[k] as f64 / children as f64;
    eprintln!(
        "{children} unique children: iterations cold {:.1}, warm {:.1}; beyond 0.05 deg of \
         the f64 answer cold {}, warm {}; worst cold {:.3} deg, warm {:.3} deg",
        mean(0),
        mean(1),
        loose[0],
        loose[1],
        worst[0],
        worst[1]
    );
    assert!(children > 1000, "only {children} children");
    assert!(mean(1) < 0.8 * mean(0), "the warm start saves too little");
    assert!(
        loose[1] <= loose[0] + children / 1000,
        "warm solves miss the f64 answer more often than cold ones"
    );
    assert!(worst[1] < 1.0, "a warm solve is {:.2} deg off", worst[1]);
}

/// The f32 floor (`STALL_ITERATIONS`): at 65° tilt (the tilt sweep's setup 13, point
/// contacts, 65 536 level-0 samples) ten level-0 solves, with one contact sticking, used to
/// jitter at the answer within rounding until the iteration cap. Now none reaches the cap,
/// and the solves that take more than 20 iterations (the hard ones) and have a unique
/// answer land as near the f64 reference as before (measured: 385 of them, the worst
/// 0.049° off; with the cap, 395 and 0.065°): 99 % within 0.05°, all within 0.1°.
#[test]
fn solves_at_the_f32_floor_stop_before_the_cap_at_the_answer() {
    let mut preset = ringsweep::preset::Preset::bundled("three-rings-tilt-sweep").unwrap();
    preset.layout.contact = ContactModel::Point;
    preset.sweep.speed_samples = 65536;
    let plan = preset.sweep_schedule(preset.equilibrium).unwrap();
    let (setups, input) = plan.batch(13, 1).unwrap();
    assert_eq!(
        setups[0].tilt_deg,
        vec![65.0; 3],
        "setup 13 is the 65° tilt"
    );
    let gpu_setup = &input.setups[0];
    let (samples, max_speeds) = setup_data(&input, gpu_setup);
    let (mut capped, mut hard, mut loose, mut worst) = (0u32, 0u32, 0u32, 0.0f64);
    for sample in 0..input.params.samples_per_setup {
        let (_, outcome) = evaluate(&input.params, gpu_setup, samples, max_speeds, sample);
        capped += u32::from(!outcome.converged);
        if outcome.iterations <= 20 {
            continue;
        }
        let Some(reference) =
            unique_f64_omega(&input, gpu_setup, max_speeds, &setups[0].layout, sample)
        else {
            continue;
        };
        let (angle, _) = difference(outcome.omega_rad_s.as_dvec3(), reference);
        worst = worst.max(angle);
        loose += u32::from(angle > 0.05);
        hard += 1;
    }
    eprintln!(
        "{capped} solves at the cap; {hard} hard unique solves, {loose} beyond 0.05 deg, the \
         worst {worst:.4} deg off"
    );
    assert_eq!(capped, 0, "solves ran to the iteration cap");
    assert!(
        hard >= 10,
        "only {hard} hard solves: the test no longer tests the floor"
    );
    assert!(
        loose * 100 <= hard,
        "{loose} of {hard} hard solves beyond 0.05 deg"
    );
    assert!(
        worst < 0.1,
        "a hard solve is {worst:.3} deg from the f64 answer"
    );
}

/// f32 twin vs the f64 reference: within 0.05° in axis and 0.1 % in speed for 99 % of
/// evaluations, and within 1° / 2 % for all (f32 Newton near sticking contacts).
#[test]
fn cpu_twin_matches_the_f64_reference() {
    let mut rng = SplitMix64::new(21);
    let layouts: Vec<Layout> = (0..40).map(|_| random_layout(&mut rng)).collect();
    for (model_code, model) in [
        (MODEL_DISSIPATION, EquilibriumModel::Dissipation),
        (MODEL_PAPER, EquilibriumModel::Paper),
    ] {
        let input = input_for(&layouts, model_code, 64);
        let mut worst = (0.0f64, 0.0f64);
        let mut loose = 0;
        let mut total = 0;
        let (mut energy_loose, mut energy_total) = (0, 0);
        for (setup, layout) in input.setups.iter().zip(&layouts) {
            let (samples, max_speeds) = setup_data(&input, setup);
            for sample in 0..64 {
                let speeds64 = speeds_f64(&input, setup, max_speeds, layout, sample);
                let reference = equilibrium::solve(
                    model,
                    &layout.samples(&speeds64),
                    &SolverSettings::default(),
                );
                if reference.underdetermined || !reference.converged {
                    continue;
                }
                let (eval, outcome) = evaluate(&input.params, setup, samples, max_speeds, sample);
                let (angle, speed) =
                    difference(outcome.omega_rad_s.as_dvec3(), reference.omega_rad_s);
                worst = (worst.0.max(angle), worst.1.max(speed));
                // Energy per radian, against the f64 power at the f64 equilibrium.
                if eval.speed_rad_s > 0.0 {
                    let contact = layout.samples(&speeds64);
                    let energy = equilibrium::frictional_power(&contact, reference.omega_rad_s)
                        / reference.omega_rad_s.length();
                    let scale: f64 = contact.iter().map(|c| c.weight_n).sum::<f64>()
                        * speeds64.iter().fold(0.0f64, |m, s| m.max(s.abs()))
                        / reference.omega_rad_s.length();
                    let error = (f64::from(eval.energy_mj_per_rad) - energy).abs();
                    energy_total += 1;
                    if error > 5e-3 * energy + 1e-4 * scale {
                        energy_loose += 1;
                    }
                }
                if angle > 1.0 && std::env::var("DEBUG_TWIN").is_ok() {
                    eprintln!(
                        "twin {} it {} conv {} | ref {} it {} | rings {} contact {:?}",
                        outcome.omega_rad_s,
                        outcome.iterations,
                        outcome.converged,
                        reference.omega_rad_s,
                        reference.iterations,
                        layout.rings.len(),
                        layout.contact
                    );
                }
                total += 1;
                if angle > 0.05 || speed > 1e-3 {
                    loose += 1;
                }
            }
        }
        eprintln!(
            "{}: worst twin-vs-f64 {:.4} deg, {:.2e} rel speed; {loose}/{total} beyond 0.05 deg / 0.1 %",
            model.name(),
            worst.0,
            worst.1
        );
        eprintln!(
            "{}: energy per radian {energy_loose}/{energy_total} beyond 0.5 % of the f64 power / |omega|",
            model.name()
        );
        assert!(total > 2000);
        assert!(
            loose * 100 <= total,
            "{loose} of {total} beyond 0.05 deg / 0.1 %"
        );
        assert!(
            energy_loose * 100 <= energy_total,
            "energy: {energy_loose} of {energy_total} beyond 0.5 %"
        );
        assert!(worst.0 < 1.0 && worst.1 < 0.02, "worst {worst:?}");
    }
}

/// GPU vs CPU twin, same f32 algorithm: within 0.01° and 0.01 % for 99 % of
/// evaluations, 0.5° / 1 % for all (different rounding, FMA contraction, sqrt).
#[test]
fn gpu_matches_the_cpu_twin_per_evaluation() {
    let Some((ctx, kernels)) = gpu() else { return };
    let mut rng = SplitMix64::new(22);
    let layouts: Vec<Layout> = (0..40).map(|_| random_layout(&mut rng)).collect();
    for model in [MODEL_DISSIPATION, MODEL_PAPER] {
        let mut worst = (0.0f64, 0.0f64);
        let mut loose = 0;
        let mut stall_mismatch = 0;
        // One batch per layout: a batch's setups share their number of contact samples.
        for layout in &layouts {
            let input = input_for(std::slice::from_ref(layout), model, 256);
            let gpu_evals = kernels.solve_and_read(&ctx, &input).unwrap();
            assert_eq!(gpu_evals.len(), 256);
            let setup = &input.setups[0];
            for sample in 0..256u32 {
                let (cpu, _) = evaluate(
                    &input.params,
                    setup,
                    &input.samples,
                    &input.max_speeds_mm_s,
                    sample,
                );
                let gpu = gpu_evals[sample as usize];
                if (cpu.speed_rad_s == 0.0) != (gpu.speed_rad_s == 0.0) {
                    stall_mismatch += 1;
                    continue;
                }
                let a = glam::Vec3::from_array(cpu.axis).as_dvec3() * f64::from(cpu.speed_rad_s);
                let b = glam::Vec3::from_array(gpu.axis).as_dvec3() * f64::from(gpu.speed_rad_s);
                let (angle, speed) = difference(a, b);
                worst = (worst.0.max(angle), worst.1.max(speed));
                let energy = (cpu.energy_mj_per_rad - gpu.energy_mj_per_rad).abs()
                    / cpu.energy_mj_per_rad.max(gpu.energy_mj_per_rad).max(1e-12);
                if angle > 0.01 || speed > 1e-4 || energy > 1e-3 {
                    loose += 1;
                }
            }
        }
        eprintln!(
            "model {model}: worst GPU-vs-twin {:.5} deg, {:.2e} rel speed; {loose} beyond 0.01 deg / 0.01 %; {stall_mismatch} stall mismatches",
            worst.0, worst.1
        );
        assert!(stall_mismatch <= 2, "{stall_mismatch} stall mismatches");
        assert!(loose * 100 <= 40 * 256, "{loose} beyond 0.01 deg");
        assert!(worst.0 < 0.5 && worst.1 < 0.01, "worst {worst:?}");
    }
}

/// Layouts whose equilibria are often not unique: two point contacts with equal μN on a
/// sphere (random directions, fingers and tilts), with a few three-ring and patch layouts
/// among them, which are unique.
fn ambiguity_layouts(rng: &mut SplitMix64) -> Vec<Layout> {
    let mut layouts = Vec::new();
    while layouts.len() < 24 {
        let (rings, contact) = match layouts.len() % 6 {
            4 => (3, ContactModel::Point),
            5 => (2, ContactModel::Patch { samples: 5 }),
            _ => (2, ContactModel::Point),
        };
        let specs = (0..rings)
            .map(|_| common::ring(rng.unit_vector(), rng.unit_vector(), rng.range(0.0, 90.0)))
            .collect();
        let shape = ringsweep::model::Shape::Sphere {
            radius_mm: rng.range(15.0, 40.0),
        };
        if let Ok(layout) = Layout::new(shape, specs, contact) {
            layouts.push(layout);
        }
    }
    layouts
}

/// The f32 twin's cheap uniqueness check against the f64 measure (null directions and a
/// line search on the hard power): on the layouts above, at most 3 % of solves disagree on
/// "ambiguous by more than 1°"; where both say so, the spans agree within 1° and the
/// reported midpoints within 0.5° for 95 % of solves.
#[test]
fn cpu_twin_flags_ambiguity_like_the_f64_measure() {
    use ringsweep::sweep::kernel_types::AMBIGUOUS_SOLVE_DEG;
    let mut rng = SplitMix64::new(23);
    let layouts = ambiguity_layouts(&mut rng);
    let input = input_for(&layouts, MODEL_DISSIPATION, 64);
    let (mut total, mut flag_mismatch, mut both, mut loose) = (0, 0, 0, 0);
    for (setup, layout) in input.setups.iter().zip(&layouts) {
        let (samples, max_speeds) = setup_data(&input, setup);
        for sample in 0..64 {
            let speeds64 = speeds_f64(&input, setup, max_speeds, layout, sample);
            let reference = equilibrium::solve_dissipation(
                &layout.samples(&speeds64),
                &SolverSettings::default(),
            );
            if reference.ambiguity.unbounded {
                continue;
            }
            let (_, outcome) = evaluate(&input.params, setup, samples, max_speeds, sample);
            total += 1;
            let f64_flag = reference.ambiguity.ambiguity_deg > f64::from(AMBIGUOUS_SOLVE_DEG);
            let f32_flag = outcome.ambiguity_deg > AMBIGUOUS_SOLVE_DEG;
            if f64_flag != f32_flag {
                flag_mismatch += 1;
                if std::env::var("DEBUG_TWIN").is_ok() {
                    let w = outcome.omega_rad_s.as_dvec3();
                    for s in layout.samples(&speeds64) {
                        let slip = equilibrium::slip_mm_s(&s, w);
                        let slip_ref = equilibrium::slip_mm_s(&s, reference.omega_rad_s);
                        eprintln!(
                            "   slip f32 {slip:.5} |{:.5}|  f64 {slip_ref:.5}",
                            slip.length()
                        );
                    }
                    eprintln!(
                        "   f32 omega {w:.5} it {} conv {}; f64 {:.5} ends {:?}",
                        outcome.iterations,
                        outcome.converged,
                        reference.omega_rad_s,
                        reference.ambiguity.ends
                    );
                }
                eprintln!(
                    "flag mismatch: f64 {:.3} deg, f32 {:.3} deg ({} rings, {:?})",
                    reference.ambiguity.ambiguity_deg,
                    outcome.ambiguity_deg,
                    layout.rings.len(),
                    layout.contact
                );
            } else if f64_flag {
                both += 1;
                let span =
                    (reference.ambiguity.ambiguity_deg - f64::from(outcome.ambiguity_deg)).abs();
                let (angle, _) = difference(outcome.omega_rad_s.as_dvec3(), reference.omega_rad_s);
                if span > 1.0 || angle > 0.5 {
                    loose += 1;
                }
            }
        }
    }
    eprintln!(
        "{total} solves, {both} ambiguous in both, {flag_mismatch} flag mismatches, {loose} loose"
    );
    assert!(
        both > 200,
        "the layouts must exercise the ambiguous case ({both})"
    );
    assert!(
        flag_mismatch * 100 <= 3 * total,
        "{flag_mismatch} of {total}"
    );
    assert!(loose * 100 <= 5 * both, "{loose} of {both}");
}

/// GPU and CPU twin, whole batches: per setup the share of ambiguous solves agrees within
/// 0.01, and so do the unambiguous coverage layers (pixels reached only through ambiguous
/// solves differ in at most 1 % of the reached pixels).
#[test]
fn gpu_and_cpu_ambiguous_fractions_agree() {
    let Some((ctx, kernels)) = gpu() else { return };
    let mut rng = SplitMix64::new(24);
    let layouts = ambiguity_layouts(&mut rng);
    // A batch's setups share their number of contact samples.
    for contact in [ContactModel::Point, ContactModel::Patch { samples: 5 }] {
        let group: Vec<Layout> = layouts
            .iter()
            .filter(|l| l.contact == contact && l.rings.len() == 2)
            .cloned()
            .collect();
        let mut input = input_for(&group, MODEL_DISSIPATION, 1024);
        input.cover = std::sync::Arc::new(ringsweep::sweep::cover::CoverTables::new(4));
        input.params.target_count = input.cover.target_count() as u32;
        let cpu = ringsweep::sweep::cpu::batch::run_batch_cpu(&input);
        let gpu = gpu_batch(&ctx, &kernels, &input);
        let pixels = input.params.pixel_count as usize;
        for i in 0..group.len() {
            let fraction = |stats: &[ringsweep::sweep::kernel_types::SetupCounters]| {
                f64::from(stats[i].ambiguous) / 1024.0
            };
            let (a, b) = (fraction(&cpu.stats), fraction(&gpu.stats));
            eprintln!("{contact:?} setup {i}: ambiguous_fraction cpu {a:.4} gpu {b:.4}");
            assert!((a - b).abs() <= 0.01, "setup {i}: cpu {a} gpu {b}");
            if matches!(contact, ContactModel::Patch { .. }) {
                assert!(a < 0.01, "belt patches are unique: {a}");
            }
            let range = i * pixels..(i + 1) * pixels;
            let reached = cpu.map_speed_bits[range.clone()]
                .iter()
                .filter(|b| **b > 0)
                .count();
            let differ = cpu.unambiguous_speed_bits[range.clone()]
                .iter()
                .zip(&gpu.unambiguous_speed_bits[range])
                .filter(|(x, y)| (**x > 0) != (**y > 0))
                .count();
            assert!(
                differ * 100 <= reached.max(1),
                "setup {i}: {differ} of {reached} pixels"
            );
        }
    }
}

/// The energy map (least P/|ω| per pixel, MODEL.md §8) and its winners: the GPU agrees
/// with the CPU twin, and both with a brute-force minimum over every evaluation of the
/// setup (solved one by one, binned here).
#[test]
fn energy_maps_agree_with_brute_force() {
    use ringsweep::healpix::vec_to_pixel_nest;
    use ringsweep::sweep::kernel_types::energy_from_key;
    let Some((ctx, kernels)) = gpu() else { return };
    let mut rng = SplitMix64::new(31);
    let layouts: Vec<Layout> = (0..12).map(|_| random_layout(&mut rng)).collect();
    let samples_per_setup = 2048u32;
    let mut compared = 0;
    for layout in &layouts {
        let input = input_for(
            std::slice::from_ref(layout),
            MODEL_DISSIPATION,
            samples_per_setup,
        );
        let cpu = ringsweep::sweep::cpu::batch::run_batch_cpu(&input);
        let gpu = gpu_batch(&ctx, &kernels, &input);
        let setup = &input.setups[0];
        let (samples, max_speeds) = setup_data(&input, setup);
        let pixels = input.params.pixel_count as usize;
        let mut brute = vec![f32::NAN; pixels];
        for sample in 0..samples_per_setup {
            let (eval, _) = evaluate(&input.params, setup, samples, max_speeds, sample);
            if eval.speed_rad_s <= 0.0 {
                continue;
            }
            let axis = glam::Vec3::from_array(eval.axis);
            for direction in [axis, -axis] {
                let pixel = vec_to_pixel_nest(input.params.nside, direction) as usize;
                if brute[pixel].is_nan() || eval.energy_mj_per_rad < brute[pixel] {
                    brute[pixel] = eval.energy_mj_per_rad;
                }
            }
        }
        let cpu_map: Vec<f32> = cpu
            .energy_keys
            .iter()
            .map(|&k| energy_from_key(k))
            .collect();
        let gpu_map: Vec<f32> = gpu
            .energy_keys
            .iter()
            .map(|&k| energy_from_key(k))
            .collect();
        // The CPU twin is the same binning as the brute force: exactly equal.
        for pixel in 0..pixels {
            assert!(
                cpu_map[pixel] == brute[pixel]
                    || (cpu_map[pixel].is_nan() && brute[pixel].is_nan()),
                "pixel {pixel}: twin {} brute force {}",
                cpu_map[pixel],
                brute[pixel]
            );
            // Its winner is a sample with that energy.
            let winner = cpu.energy_winner[pixel];
            assert_eq!(winner == 0, brute[pixel].is_nan(), "pixel {pixel}");
            if winner > 0 {
                let (eval, _) =
                    evaluate(&input.params, setup, samples, max_speeds, (winner - 1) / 2);
                assert_eq!(eval.energy_mj_per_rad, brute[pixel], "pixel {pixel} winner");
            }
        }
        // The GPU rounds differently: reached pixels within 1 %, energies within 0.1 %.
        let reached = brute.iter().filter(|e| !e.is_nan()).count();
        let mismatched = (0..pixels)
            .filter(|&p| cpu_map[p].is_nan() != gpu_map[p].is_nan())
            .count();
        let off = (0..pixels)
            .filter(|&p| !cpu_map[p].is_nan() && !gpu_map[p].is_nan())
            .filter(|&p| (cpu_map[p] - gpu_map[p]).abs() > 1e-3 * cpu_map[p].abs().max(1e-6))
            .count();
        eprintln!(
            "{reached} pixels reached: {mismatched} reached by one backend only, {off} energies beyond 0.1 %"
        );
        assert!(
            mismatched * 100 <= reached.max(1),
            "{mismatched} of {reached}"
        );
        assert!(off * 100 <= reached.max(1), "{off} of {reached}");
        compared += reached;
    }
    assert!(compared > 1000, "only {compared} pixels compared");
}

/// The GPU's cover stage (bucket the axes by lookup pixel, then gather per target, its
/// walk stopped by least distance codes) gives the keys of the CPU twin's fold (every
/// axis into every target of its neighbourhood list): the same targets keyed, 99 % of
/// keys bit for bit, and the rest one distance code (a fraction of 0.001°) apart — the
/// f32 rounding of (1 − cos)·KEY_SCALE, which the GPU may fuse. Three setups of one
/// chunk: an arc and a cap, 2700 axes crowded into a 0.06° cap beside scattered ones,
/// and a handful of axes among stalls.
#[test]
fn the_gpu_cover_stage_gives_the_keys_of_the_cpu_fold() {
    let Some((ctx, kernels)) = gpu() else { return };
    let mut rng = SplitMix64::new(31);
    // The axes are given, not solved: the layout only shapes the batch.
    let layouts = vec![random_layout(&mut rng); 3];
    let per_setup = 4096u32;
    let mut input = input_for(&layouts, MODEL_DISSIPATION, per_setup);
    let tables = std::sync::Arc::new(ringsweep::sweep::cover::CoverTables::new(16));
    input.params.target_count = tables.target_count() as u32;
    input.cover = tables.clone();
    let unit = |v: DVec3| v.normalize().as_vec3().to_array();
    let nside = input.params.nside;
    let eval = |axis: [f32; 3]| {
        ringsweep::sweep::kernel_types::GpuEval::reached(axis, 1.0, 1.0, false, nside)
    };
    let mut evals = Vec::new();
    for setup in 0..3 {
        let centre = rng.unit_vector();
        let other = rng.unit_vector().cross(centre).normalize();
        for k in 0..per_setup {
            let axis = match (setup, k % 3) {
                (0, 0) => {
                    let angle = rng.range(0.0, 2.0);
                    unit(centre * angle.cos() + other * angle.sin())
                }
                (0, _) => unit(centre + 0.6 * rng.unit_vector()),
                (1, 0) => unit(rng.unit_vector()),
                (1, _) => unit(centre + 0.001 * rng.unit_vector()),
                _ => unit(centre + 0.3 * rng.unit_vector()),
            };
            let stalled = setup == 2 && k % 64 != 0;
            evals.push(if stalled {
                Default::default()
            } else {
                eval(axis)
            });
        }
    }
    let targets = tables.target_count();
    // Gathered as level 0 gathers and as a refinement level does (GatherSplit).
    for crowded in [true, false] {
        let gpu_keys = kernels.cover_keys(&ctx, &input, &evals, crowded).unwrap();
        let what = format!("crowded {crowded}");
        let per_setup = per_setup as usize;
        for (setup, (keyed, rounded)) in
            assert_keys_match_fold(&tables, &evals, per_setup, &gpu_keys, &what)
                .into_iter()
                .enumerate()
        {
            assert!(
                rounded * 100 <= targets,
                "setup {setup}: {rounded} keys rounded apart"
            );
            assert!(keyed > 0, "setup {setup}: no target keyed");
        }
    }
}

/// Per setup of `evals` (setup-major, `per_setup` each): the GPU's `gpu_keys` against
/// the CPU twin's fold of the same axes — the same targets keyed, each key within one
/// distance code (f32 rounding) — and how many targets the fold keyed and how many keys
/// were rounded apart. `what` names the case in a failure.
fn assert_keys_match_fold(
    tables: &ringsweep::sweep::cover::CoverTables,
    evals: &[ringsweep::sweep::kernel_types::GpuEval],
    per_setup: usize,
    gpu_keys: &[u32],
    what: &str,
) -> Vec<(usize, usize)> {
    let targets = tables.target_count();
    let code = |key: u32| 65535 - i64::from(key >> 16);
    assert_eq!(gpu_keys.len(), evals.len() / per_setup * targets, "{what}");
    evals
        .chunks(per_setup)
        .zip(gpu_keys.chunks(targets))
        .enumerate()
        .map(|(setup, (chunk, gpu))| {
            let mut keys = vec![0u32; targets];
            tables.fold(chunk, &mut keys);
            let (mut keyed, mut rounded) = (0, 0);
            for (t, (&g, &c)) in gpu.iter().zip(&keys).enumerate() {
                let at = format!("{what}, setup {setup}, target {t}: {g:#x} vs {c:#x}");
                assert_eq!(g == 0, c == 0, "{at}");
                assert!((code(g) - code(c)).abs() <= 1, "{at}");
                keyed += usize::from(c != 0);
                rounded += usize::from(g != c);
            }
            (keyed, rounded)
        })
        .collect()
}

/// An evaluation reaching an axis within about 0.01° of `at`.
fn axis_near(
    at: DVec3,
    rng: &mut SplitMix64,
    nside: u32,
) -> ringsweep::sweep::kernel_types::GpuEval {
    let axis = (at + 0.0002 * rng.unit_vector())
        .normalize()
        .as_vec3()
        .to_array();
    ringsweep::sweep::kernel_types::GpuEval::reached(axis, 1.0, 1.0, false, nside)
}

/// The GPU cover stage's keys for crowded `evals`, gathered as level 0 does (`crowded`)
/// or as a refinement level does, which on llvmpipe must overflow its step limit and
/// gather again.
fn crowded_cover_keys(
    ctx: &GpuContext,
    kernels: &SweepKernels,
    input: &BatchInput,
    evals: &[ringsweep::sweep::kernel_types::GpuEval],
    crowded: bool,
) -> Vec<u32> {
    let regathers = kernels.regathers();
    let keys = kernels.cover_keys(ctx, input, evals, crowded).unwrap();
    if !crowded && ctx.is_llvmpipe() {
        assert!(
            kernels.regathers() > regathers,
            "no walk overflowed its step limit"
        );
    }
    keys
}

/// The same on axes crowded far past a walk's loop budget on lavapipe (llvmpipe stops a
/// SIMD vector's loops after 65 535 iterations in all, silently): each setup's axes in
/// caps of 0.01° (the second setup's in two caps 6° apart), so that one lookup pixel
/// holds thousands of records and the targets up to 10° away must still find them.
/// Gathered as level 0 gathers, 2^16 axes a setup take one window of eight lanes a pair
/// and 2^18 several; gathered as a refinement level gathers, 2^14 take one lane a pair,
/// and on llvmpipe overflow its step limit and are gathered again.
#[test]
fn the_gpu_cover_stage_gives_the_keys_of_the_cpu_fold_on_crowded_pixels() {
    let Some((ctx, kernels)) = gpu() else { return };
    let mut rng = SplitMix64::new(32);
    let tables = std::sync::Arc::new(ringsweep::sweep::cover::CoverTables::new(16));
    let targets = tables.target_count();
    for (per_setup, crowded) in [(1u32 << 16, true), (1 << 18, true), (1 << 14, false)] {
        let layouts = vec![random_layout(&mut rng); 2];
        let mut input = input_for(&layouts, MODEL_DISSIPATION, per_setup);
        input.params.target_count = targets as u32;
        input.cover = tables.clone();
        let nside = input.params.nside;
        let mut evals = Vec::new();
        for setup in 0..2 {
            let centre = rng.unit_vector();
            let aside = rng.unit_vector().cross(centre).normalize();
            for k in 0..per_setup {
                let at = if setup == 1 && k % 2 == 1 {
                    (centre + 0.105 * aside).normalize()
                } else {
                    centre
                };
                evals.push(axis_near(at, &mut rng, nside));
            }
        }
        let gpu_keys = crowded_cover_keys(&ctx, &kernels, &input, &evals, crowded);
        let what = format!("{per_setup} per setup");
        let keyed: usize =
            assert_keys_match_fold(&tables, &evals, per_setup as usize, &gpu_keys, &what)
                .iter()
                .map(|(keyed, _)| keyed)
                .sum();
        eprintln!("{per_setup} axes per setup: {keyed} targets keyed, as the fold keys them");
        assert!(keyed > 100, "{keyed}");
    }
}

/// The same where eight lanes a pair would not fit a dispatch: 400 setups of 2 560 axes
/// in 0.01° caps, gathered as a refinement level does, overflow one lane's step limit on
/// llvmpipe, and the second gather would take a row of 76 800 workgroups at eight lanes
/// a pair, so it walks four (GatherShape::fitted).
#[test]
fn the_gpu_cover_stage_gives_the_keys_of_the_cpu_fold_with_four_lanes_a_pair() {
    let Some((ctx, kernels)) = gpu() else { return };
    let mut rng = SplitMix64::new(33);
    let tables = std::sync::Arc::new(ringsweep::sweep::cover::CoverTables::new(16));
    let targets = tables.target_count();
    let (setups, per_setup) = (400usize, 2560u32);
    let mut input = input_for(
        &vec![random_layout(&mut rng); setups],
        MODEL_DISSIPATION,
        per_setup,
    );
    input.params.target_count = targets as u32;
    input.cover = tables.clone();
    let nside = input.params.nside;
    let mut evals = Vec::new();
    for _ in 0..setups {
        let centre = rng.unit_vector();
        for _ in 0..per_setup {
            evals.push(axis_near(centre, &mut rng, nside));
        }
    }
    let gpu_keys = crowded_cover_keys(&ctx, &kernels, &input, &evals, false);
    let rounded: usize =
        assert_keys_match_fold(&tables, &evals, per_setup as usize, &gpu_keys, "four lanes")
            .iter()
            .map(|(_, rounded)| rounded)
            .sum();
    assert!(
        rounded * 100 <= setups * targets,
        "{rounded} keys rounded apart"
    );
}
