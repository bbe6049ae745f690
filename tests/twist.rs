//! Twist mode (MODEL.md §6): translation along free directions with the same minimum
//! frictional power.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::{DQuat, DVec3};
use ringsweep::model::equilibrium::{SolverSettings, solve_dissipation};
use ringsweep::model::twist::{TwistEquilibrium, solve_twist};
use ringsweep::model::{ContactModel, ContactSample, Layout, RingSpec, Shape};
use ringsweep::preset::Preset;
use ringsweep::rng::SplitMix64;

use common::ring;

fn tube() -> Shape {
    Shape::Cylinder {
        radius_mm: 15.0,
        half_length_mm: 80.0,
    }
}

fn around_the_tube(tilt_deg: f64, contact: ContactModel) -> Layout {
    let rings = (0..3)
        .map(|i| {
            let a = f64::from(i) * 2.0 * std::f64::consts::PI / 3.0 + 0.2;
            ring(
                DVec3::new(a.cos(), a.sin(), 0.1 * f64::from(i) - 0.1),
                DVec3::Z,
                tilt_deg,
            )
        })
        .collect();
    Layout::new(tube(), rings, contact).unwrap()
}

fn frictional_power(samples: &[ContactSample], omega: DVec3, velocity: DVec3) -> f64 {
    samples
        .iter()
        .map(|s| {
            let relative = s.belt_velocity_mm_s - velocity - omega.cross(s.point_mm);
            s.weight_n * (relative - s.normal * relative.dot(s.normal)).length()
        })
        .sum()
}

fn solve(layout: &Layout, speeds: &[f64], free: &[DVec3]) -> TwistEquilibrium {
    solve_twist(&layout.samples(speeds), free, &SolverSettings::default())
}

#[test]
fn equal_belts_along_a_tube_translate_it_at_their_speed_without_rotation() {
    for contact in [ContactModel::Point, ContactModel::Patch { samples: 5 }] {
        let layout = around_the_tube(90.0, contact);
        let answer = solve(&layout, &[7.0, 7.0, 7.0], &[DVec3::Z]);
        assert!(
            (answer.velocity_mm_s - DVec3::new(0.0, 0.0, 7.0)).length() < 1e-6,
            "{:?}",
            answer.velocity_mm_s
        );
        assert!(answer.omega_rad_s.length() < 1e-9);
        assert!(answer.slip_mm_s.iter().all(|s| s.length() < 1e-4));
    }
    // The bundled preset says the same through its TOML.
    let preset = Preset::bundled("tube-translate").unwrap();
    let ringsweep::model::Motion::Twist(free) = &preset.motion else {
        panic!("tube-translate is a twist preset");
    };
    let answer = solve(&preset.layout, &[10.0, 10.0, 10.0], free);
    assert!((answer.velocity_mm_s - DVec3::new(0.0, 0.0, 10.0)).length() < 1e-6);
}

#[test]
fn speeds_that_admit_a_zero_slip_screw_are_solved_to_zero_slip() {
    // Belts at 45°: each asks for the screw ω = −s cos45°/r ẑ, v = s sin45° ẑ (finger axis z:
    // e_c = n × z runs against the circumference).
    let layout = around_the_tube(45.0, ContactModel::Point);
    let s = 6.0;
    let answer = solve(&layout, &[s, s, s], &[DVec3::Z]);
    let half = std::f64::consts::FRAC_1_SQRT_2;
    let omega = DVec3::new(0.0, 0.0, -s * half / 15.0);
    let velocity = DVec3::new(0.0, 0.0, s * half);
    assert!(
        (answer.omega_rad_s - omega).length() < 1e-6 * omega.length(),
        "{:?}",
        answer.omega_rad_s
    );
    assert!(
        (answer.velocity_mm_s - velocity).length() < 1e-6 * velocity.length(),
        "{:?}",
        answer.velocity_mm_s
    );
    assert!(answer.slip_mm_s.iter().all(|x| x.length() < 1e-3 * s));
}

fn random_twist_layout(rng: &mut SplitMix64) -> (Layout, Vec<DVec3>) {
    let contact = if rng.below(2) == 0 {
        ContactModel::Point
    } else {
        ContactModel::Patch { samples: 4 }
    };
    let shape = Shape::Sphere { radius_mm: 30.0 };
    let layout = common::random_layout(rng, shape, contact, common::LayoutDraw::default());
    let free: Vec<DVec3> = (0..1 + rng.below(2)).map(|_| rng.unit_vector()).collect();
    (layout, free)
}

/// Number of random layouts each invariant is checked on.
const CASES: usize = 150;

#[test]
fn twist_solves_keep_the_rotation_mode_invariants() {
    let mut rng = SplitMix64::new(31);
    for _ in 0..CASES {
        let (layout, free) = random_twist_layout(&mut rng);
        let speeds: Vec<f64> = (0..layout.rings.len())
            .map(|_| rng.range(-10.0, 10.0))
            .collect();
        let base = solve(&layout, &speeds, &free);
        assert!(
            base.converged,
            "not converged in {} iterations",
            base.iterations
        );
        assert!(
            base.residual_torque_rel < 1e-9 && base.residual_force_rel < 1e-9,
            "{base:?}"
        );
        // Homogeneity and oddness.
        let scale = rng.range(0.2, 4.0);
        let scaled: Vec<f64> = speeds.iter().map(|s| s * scale).collect();
        let negated: Vec<f64> = speeds.iter().map(|s| -s).collect();
        let up = solve(&layout, &scaled, &free);
        let down = solve(&layout, &negated, &free);
        // Where the least-power motions form a (short) segment, answers agree up to its
        // length: each is the midpoint as measured from its own solve.
        let reach = match base.ambiguity.ends.as_slice() {
            [a, b] => {
                (a.omega_rad_s - b.omega_rad_s).length()
                    + (a.velocity_mm_s - b.velocity_mm_s).length() / 30.0
            }
            _ => 0.0,
        };
        let size = base.omega_rad_s.length() + base.velocity_mm_s.length() / 30.0;
        let close = |a: DVec3, b: DVec3, scale: f64| {
            (a - b).length() <= 1e-6 * scale.max(1e-9) + reach * scale / size.max(1e-9)
        };
        assert!(
            close(up.omega_rad_s, base.omega_rad_s * scale, size * scale),
            "{:?} {speeds:?} {free:?}\nbase {base:?}\nup {up:?}",
            layout.rings
        );
        assert!(close(
            up.velocity_mm_s,
            base.velocity_mm_s * scale,
            size * scale * 30.0
        ));
        assert!(close(down.omega_rad_s, -base.omega_rad_s, size));
        assert!(close(down.velocity_mm_s, -base.velocity_mm_s, size * 30.0));
        // Rotating rings and free directions rotates ω and v.
        let q = DQuat::from_axis_angle(rng.unit_vector(), rng.range(0.0, 3.0));
        let rotated_rings = layout
            .rings
            .iter()
            .map(|r| RingSpec {
                direction: q * r.direction,
                finger_axis: q * r.finger_axis,
                ..*r
            })
            .collect();
        let rotated = Layout::new(layout.shape.clone(), rotated_rings, layout.contact).unwrap();
        let rotated_free: Vec<DVec3> = free.iter().map(|d| q * *d).collect();
        let turned = solve(&rotated, &speeds, &rotated_free);
        assert!(close(turned.omega_rad_s, q * base.omega_rad_s, size));
        assert!(close(
            turned.velocity_mm_s,
            q * base.velocity_mm_s,
            size * 30.0
        ));
        // Least power: no perturbation of (ω, v in the free span) does better.
        let samples = layout.samples(&speeds);
        let slack: f64 = samples
            .iter()
            .map(|s| s.weight_n * base.smoothing_mm_s)
            .sum();
        let power = frictional_power(&samples, base.omega_rad_s, base.velocity_mm_s);
        let basis = ringsweep::model::twist::orthonormal_basis(&free);
        for _ in 0..10 {
            let dw = rng.unit_vector() * rng.range(1e-3, 0.3) * size.max(0.05);
            let dv: DVec3 = basis.iter().map(|t| *t * rng.range(-3.0, 3.0)).sum();
            assert!(
                power
                    <= frictional_power(&samples, base.omega_rad_s + dw, base.velocity_mm_s + dv)
                        + slack
            );
        }
        // v stays in the free subspace.
        let outside = base.velocity_mm_s
            - basis
                .iter()
                .map(|t| *t * base.velocity_mm_s.dot(*t))
                .sum::<DVec3>();
        assert!(outside.length() < 1e-9 * base.velocity_mm_s.length().max(1.0));
    }
}

#[test]
fn the_rotation_solve_and_twist_mode_are_one_minimum_power_core() {
    let settings = SolverSettings::default();
    let mut rng = SplitMix64::new(77);
    let mut compared = 0;
    for _ in 0..60 {
        let (layout, free) = random_twist_layout(&mut rng);
        let speeds: Vec<f64> = (0..layout.rings.len())
            .map(|_| rng.range(-10.0, 10.0))
            .collect();
        let samples = layout.samples(&speeds);
        // No free direction: twist mode is the rotation solve, to the last bit.
        let rotation = solve_dissipation(&samples, &settings);
        let still = solve_twist(&samples, &[], &settings);
        assert_eq!(still.omega_rad_s, rotation.omega_rad_s);
        assert_eq!(still.velocity_mm_s, DVec3::ZERO);
        assert_eq!(still.iterations, rotation.iterations);
        // With free directions: at the twist answer (ω, v), ω is the rotation answer of the
        // belts as seen from the translating object (u − v), whenever that is unique.
        let twist = solve_twist(&samples, &free, &settings);
        let seen: Vec<ContactSample> = samples
            .iter()
            .map(|s| ContactSample {
                belt_velocity_mm_s: s.belt_velocity_mm_s - twist.velocity_mm_s,
                ..*s
            })
            .collect();
        // The same smoothing ε in mm/s as the twist solve (ε scales with the largest belt
        // speed, which differs between u and u − v).
        let largest = |s: &[ContactSample]| {
            s.iter()
                .map(|s| s.belt_velocity_mm_s.length())
                .fold(0.0, f64::max)
        };
        let same_smoothing = SolverSettings {
            smoothing_rel: settings.smoothing_rel * largest(&samples) / largest(&seen),
            ..settings
        };
        let fixed = solve_dissipation(&seen, &same_smoothing);
        if twist.ambiguity.is_ambiguous() || fixed.underdetermined {
            continue;
        }
        compared += 1;
        let size = twist.omega_rad_s.length().max(1e-3);
        assert!(
            (fixed.omega_rad_s - twist.omega_rad_s).length() <= 1e-6 * size,
            "rotation {} against twist {}",
            fixed.omega_rad_s,
            twist.omega_rad_s
        );
    }
    assert!(
        compared >= 40,
        "only {compared} of 60 cases had unique answers"
    );
}

#[test]
fn twist_presets_are_validated() {
    let base = r#"
[object]
shape = "cylinder"
radius_mm = 15.0
half_length_mm = 80.0
[model]
MODEL
[[rings]]
direction = [1.0, 0.0, 0.0]
finger_axis = [0.0, 0.0, 1.0]
"#;
    let cases = [
        ("motion = \"twist\"", "free_translation"),
        (
            "free_translation = [[0.0, 0.0, 1.0]]",
            "only used with motion",
        ),
        (
            "motion = \"twist\"\nfree_translation = [[0.0, 0.0, 1.0], [0.0, 0.0, 2.0]]",
            "linearly dependent",
        ),
        (
            "motion = \"twist\"\nfree_translation = [[1,0,0],[0,1,0],[0,0,1],[1,1,1]]",
            "1 to 3",
        ),
        (
            "motion = \"twist\"\nfree_translation = [[0.0, 0.0, 0.0]]",
            "zero vector",
        ),
        ("motion = \"slide\"", "unknown motion"),
    ];
    for (model, expected) in cases {
        let text = base.replace("MODEL", model);
        let message = Preset::from_toml_str(&text, "twist.toml", "twist")
            .unwrap_err()
            .to_string();
        assert!(
            message.starts_with("twist.toml: model.") && message.contains(expected),
            "{message}"
        );
    }
}

#[test]
fn solve_reports_the_translation_and_paper_sweeps_refuse_twists_clearly() {
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_ringsweep"))
            .args(args)
            .output()
            .unwrap()
    };
    let output = run(&["solve", "tube-translate", "--speeds", "10,10,10", "--json"]);
    assert!(output.status.success());
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["motion"], "twist");
    let v: Vec<f64> = report["velocity_mm_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        (v[2] - 10.0).abs() < 1e-6 && v[0].abs() < 1e-9 && v[1].abs() < 1e-9,
        "{v:?}"
    );
    assert!(
        report["axis"].is_null(),
        "a pure translation has no rotation axis"
    );
    let text = String::from_utf8(run(&["solve", "tube-translate", "--speeds", "10,10,10"]).stdout)
        .unwrap();
    assert!(text.contains("velocity_mm_s"), "{text}");
    let out = std::env::temp_dir().join(format!("ringsweep-twist-paper-{}", std::process::id()));
    let sweep = run(&[
        "sweep",
        "tube-translate",
        "--backend",
        "cpu",
        "--model",
        "paper",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!sweep.status.success());
    assert!(!out.join("manifest.json").exists());
    assert!(String::from_utf8_lossy(&sweep.stderr).contains("twist"));
}

mod common;

fn twist_sweep(
    preset: &Preset,
    backend: &ringsweep::engine::Backend,
) -> ringsweep::sweep::schedule::SetupResult {
    let plan = preset
        .sweep_schedule(ringsweep::model::EquilibriumModel::Dissipation)
        .unwrap();
    let mut result = None;
    ringsweep::engine::run_sweep(
        &plan,
        backend,
        &std::sync::atomic::AtomicBool::new(false),
        &mut |_, _| {},
        &mut |r| {
            result = Some(r);
            Ok(())
        },
    )
    .unwrap();
    result.unwrap()
}

#[test]
fn the_f32_twist_twin_matches_the_f64_reference() {
    // Within 0.1° in axis and 0.5 % in speed and velocity for 99 % of evaluations.
    let preset = Preset::bundled("tube-translate").unwrap();
    let plan = preset
        .sweep_schedule(ringsweep::model::EquilibriumModel::Dissipation)
        .unwrap();
    let params = plan.params(1);
    let (setup, samples, max_speeds) =
        ringsweep::sweep::kernel_types::gpu_setup_data(&preset.layout, 0, 1e-3);
    let ringsweep::model::Motion::Twist(free) = &preset.motion else {
        panic!()
    };
    let mut loose = 0;
    let total = 1000;
    for sample in 0..total {
        let speeds =
            ringsweep::sweep::cpu::solve::speed_vector(&params, &setup, &max_speeds, sample);
        let speeds64: Vec<f64> = speeds[..3].iter().map(|s| f64::from(*s)).collect();
        let reference = solve(&preset.layout, &speeds64, free);
        let (_, twin) =
            ringsweep::sweep::cpu::solve::evaluate(&params, &setup, &samples, &max_speeds, sample);
        let dv = (twin.velocity_mm_s.as_dvec3() - reference.velocity_mm_s).length();
        let dw = (twin.omega_rad_s.as_dvec3() - reference.omega_rad_s).length();
        let scale_w = reference.omega_rad_s.length().max(1e-3);
        let scale_v = reference.velocity_mm_s.length().max(1e-2);
        if dw > 5e-3 * scale_w || dv > 5e-3 * scale_v {
            loose += 1;
        }
    }
    assert!(
        loose * 100 <= total,
        "{loose} of {total} evaluations beyond 0.5 %"
    );
}

#[test]
fn a_tube_sweep_finds_pure_translations_along_its_axis_on_both_backends() {
    let preset = Preset::bundled("tube-translate").unwrap();
    let cpu = twist_sweep(&preset, &common::cpu_backend());
    let t = cpu.metrics.translation.unwrap();
    eprintln!("{t:?}");
    assert!(t.pure_translation_fraction > 0.0);
    assert!(
        (t.pure_translation_speed_max_mm_s - 10.0).abs() < 0.5,
        "{t:?}"
    );
    // Only ±z is free: the translation map has just the polar pixels.
    let map = cpu.translation_speed_mm_s.as_ref().unwrap();
    let centres = ringsweep::healpix::pixel_centres(preset.coverage.nside);
    for (centre, speed) in centres.iter().zip(map) {
        if *speed > 0.0 {
            assert!(centre.z.abs() > 0.99, "translation toward {centre}");
        }
    }
    let Some(gpu_backend) = common::gpu_backend() else {
        return;
    };
    let gpu = twist_sweep(&preset, &gpu_backend);
    let g = gpu.metrics.translation.unwrap();
    // Same f32 steps on both: counts within 2 samples, speeds within 0.1 %.
    assert!(
        (g.pure_translation_fraction - t.pure_translation_fraction).abs() <= 2.0 / 4096.0,
        "{g:?} vs {t:?}"
    );
    assert!(
        (g.translation_speed_max_mm_s - t.translation_speed_max_mm_s).abs()
            <= 1e-3 * t.translation_speed_max_mm_s
    );
    assert_eq!(g.translation_pixels, t.translation_pixels);
    assert!((gpu.metrics.coverage_10deg - cpu.metrics.coverage_10deg).abs() < 0.01);
}
