//! Known answers and invariants of the equilibrium solvers (MODEL.md §2–3).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::{DQuat, DVec3};
use ringsweep::model::equilibrium::{
    self, EquilibriumModel, SolverSettings, frictional_power, solve_dissipation, solve_paper,
};
use ringsweep::model::{ContactModel, Layout, RingSpec, Shape};
use ringsweep::rng::SplitMix64;

mod common;
use common::{random_shape, ring};

const MODELS: [EquilibriumModel; 2] = [EquilibriumModel::Dissipation, EquilibriumModel::Paper];

fn sphere() -> Shape {
    Shape::Sphere { radius_mm: 30.0 }
}

fn assert_vec_close(actual: DVec3, expected: DVec3, rel: f64, what: &str) {
    let scale = expected.length().max(actual.length()).max(1e-12);
    assert!(
        (actual - expected).length() <= rel * scale,
        "{what}: {actual} != {expected} (relative tolerance {rel})"
    );
}

/// A random layout: 1–4 rings on `shape`, random tilts, forces, frictions and belt widths.
fn random_layout(rng: &mut SplitMix64, shape: Shape, contact: ContactModel) -> Layout {
    let draw = common::LayoutDraw {
        rings: (1, 4),
        belt_width_mm: Some((5.0, 20.0)),
        max_speed_mm_s: None,
    };
    common::random_layout(rng, shape, contact, draw)
}

fn random_speeds(rng: &mut SplitMix64, count: usize) -> Vec<f64> {
    (0..count).map(|_| rng.range(-10.0, 10.0)).collect()
}

fn random_contact(rng: &mut SplitMix64) -> ContactModel {
    if rng.below(2) == 0 {
        ContactModel::Point
    } else {
        ContactModel::Patch {
            samples: 2 + rng.below(6) as u32,
        }
    }
}

/// Number of random layouts each property test checks.
const CASES: usize = 300;

#[test]
fn one_point_contact_on_a_sphere_gives_p_cross_u_over_r_squared() {
    let mut rng = SplitMix64::new(1);
    for _ in 0..50 {
        let radius_mm = rng.range(5.0, 60.0);
        let shape = Shape::Sphere { radius_mm };
        let layout = Layout::new(
            shape,
            vec![ring(
                rng.unit_vector(),
                rng.unit_vector(),
                rng.range(0.0, 90.0),
            )],
            ContactModel::Point,
        )
        .unwrap();
        let speed = rng.range(-10.0, 10.0);
        let samples = layout.samples(&[speed]);
        let p = samples[0].point_mm;
        let u = samples[0].belt_velocity_mm_s;
        let expected = p.cross(u) / (radius_mm * radius_mm);
        for model in MODELS {
            let answer = equilibrium::solve(model, &samples, &SolverSettings::default());
            assert_vec_close(answer.omega_rad_s, expected, 1e-6, model.name());
            // The free spin about p is left out: the minimum-norm answer.
            assert!(answer.omega_rad_s.dot(p).abs() < 1e-6 * expected.length() * p.length());
            assert!(
                answer.underdetermined,
                "a single point contact leaves spin free"
            );
            assert!(answer.slip_mm_s[0].length() < 1e-3 * speed.abs());
        }
    }
}

#[test]
fn speeds_that_admit_a_zero_slip_motion_are_solved_to_zero_slip() {
    // Rings on the equator, belts running around z (finger axis z, tilt 0): each ring alone
    // turns the sphere about z at −s/r, so equal speeds admit a rigid rotation without slip.
    let layout = Layout::new(
        sphere(),
        (0..3)
            .map(|i| {
                let angle = f64::from(i) * 2.1 + 0.3;
                ring(DVec3::new(angle.cos(), angle.sin(), 0.0), DVec3::Z, 0.0)
            })
            .collect(),
        ContactModel::Patch { samples: 5 },
    )
    .unwrap();
    // The paper model has no patch (its ω_i = q × u / |q|² is off for samples beside p),
    // so it is checked with point contacts; the dissipation model with both.
    let point = Layout {
        contact: ContactModel::Point,
        ..layout.clone()
    };
    for (model, layout) in [
        (EquilibriumModel::Dissipation, &layout),
        (EquilibriumModel::Dissipation, &point),
        (EquilibriumModel::Paper, &point),
    ] {
        let samples = layout.samples(&[6.0, 6.0, 6.0]);
        let answer = equilibrium::solve(model, &samples, &SolverSettings::default());
        assert_vec_close(
            answer.omega_rad_s,
            DVec3::new(0.0, 0.0, -6.0 / 30.0),
            1e-6,
            model.name(),
        );
        for slip in &answer.slip_mm_s {
            assert!(slip.length() < 1e-3 * 6.0, "slip {slip}");
        }
    }
}

/// Mirror through the plane x = 0. A mirrored ring has mirrored direction and finger axis
/// and the opposite tilt and speed, so its belt velocity is the mirror image.
fn mirror(v: DVec3) -> DVec3 {
    DVec3::new(-v.x, v.y, v.z)
}

#[test]
fn two_mirror_symmetric_rings_turn_the_object_about_the_mirror_normal() {
    let mut rng = SplitMix64::new(2);
    for _ in 0..50 {
        let direction = rng.unit_vector() + DVec3::X * 1.5;
        let finger_axis = rng.unit_vector();
        let tilt = rng.range(5.0, 85.0);
        let speed = rng.range(1.0, 10.0);
        let Ok(layout) = Layout::new(
            sphere(),
            vec![
                ring(direction, finger_axis, tilt),
                ring(mirror(direction), mirror(finger_axis), -tilt),
            ],
            ContactModel::Point,
        ) else {
            continue;
        };
        let samples = layout.samples(&[speed, -speed]);
        let u = [samples[0].belt_velocity_mm_s, samples[1].belt_velocity_mm_s];
        assert_vec_close(u[1], mirror(u[0]), 1e-12, "mirrored belt velocity");
        // ω is a pseudovector: a mirror maps it to −Mω, so a symmetric answer lies along x.
        let dissipation = solve_dissipation(&samples, &SolverSettings::default());
        let paper = solve_paper(&samples, &SolverSettings::default());
        for answer in [&dissipation, &paper] {
            let w = answer.omega_rad_s;
            assert!(w.y.abs() + w.z.abs() < 1e-6 * w.length().max(1e-9), "{w}");
            assert!(
                (answer.slip_mm_s[0].length() - answer.slip_mm_s[1].length()).abs() < 1e-6 * speed
            );
        }
        // Equal slips give the paper equal weights: ω* is the mean of the rings' ω_i.
        let alone = |i: usize| samples[i].point_mm.cross(u[i]) / 900.0;
        assert_vec_close(
            paper.omega_rad_s,
            (alone(0) + alone(1)) / 2.0,
            1e-6,
            "paper mean",
        );
    }
}

#[test]
fn antipodal_point_pinch_spins_freely_and_patch_pinch_does_not() {
    let rings = vec![
        ring(DVec3::X, DVec3::Z, 30.0),
        ring(-DVec3::X, DVec3::Z, 30.0),
    ];
    let point = Layout::new(sphere(), rings.clone(), ContactModel::Point).unwrap();
    let answer = solve_dissipation(&point.samples(&[10.0, -6.0]), &SolverSettings::default());
    assert!(answer.underdetermined);
    assert!(answer.ambiguity.unbounded && answer.ambiguity.ambiguity_deg == 180.0);
    assert!(answer.smallest_eigenvalue_rel < 1e-12);
    assert!(
        answer.omega_rad_s.x.abs() < 1e-9,
        "minimum norm: no spin about the pinch line"
    );
    assert!(answer.residual_torque_rel < 1e-9);

    let patch = Layout::new(sphere(), rings, ContactModel::Patch { samples: 5 }).unwrap();
    let answer = solve_dissipation(&patch.samples(&[10.0, -6.0]), &SolverSettings::default());
    // A belt of finite width resists spin (the patch pinch may still have a segment of
    // equally good motions that leave the off-centre slips unchanged; MODEL.md §2).
    assert!(
        !answer.ambiguity.unbounded,
        "a belt of finite width resists spin"
    );
    assert!(answer.smallest_eigenvalue_rel > 1e-3);
}

#[test]
fn a_patch_contact_resists_spin_about_its_normal() {
    let layout = Layout::new(
        sphere(),
        vec![ring(DVec3::new(0.3, -0.2, 1.0), DVec3::X, 30.0)],
        ContactModel::Patch { samples: 5 },
    )
    .unwrap();
    let samples = layout.samples(&[8.0]);
    let answer = solve_dissipation(&samples, &SolverSettings::default());
    assert!(!answer.underdetermined);
    let normal = samples[0].normal;
    // Rolling without slip is the unique answer; any spin about the normal costs power.
    let base = frictional_power(&samples, answer.omega_rad_s);
    assert!(base < 1e-3 * 8.0 * 0.8);
    let spun = frictional_power(&samples, answer.omega_rad_s + normal * 0.05);
    assert!(
        spun > base + 0.01,
        "spin should cost power: {spun} vs {base}"
    );
    assert!(answer.omega_rad_s.dot(normal).abs() < 1e-6);
}

#[test]
fn homogeneous_of_degree_one_and_odd_in_the_speeds() {
    let mut rng = SplitMix64::new(3);
    let settings = SolverSettings::default();
    for _ in 0..CASES {
        let shape = random_shape(&mut rng);
        let contact = random_contact(&mut rng);
        let layout = random_layout(&mut rng, shape, contact);
        let speeds = random_speeds(&mut rng, layout.rings.len());
        let scale = rng.range(0.1, 5.0);
        let scaled: Vec<f64> = speeds.iter().map(|s| s * scale).collect();
        let negated: Vec<f64> = speeds.iter().map(|s| -s).collect();
        for model in MODELS {
            let base = equilibrium::solve(model, &layout.samples(&speeds), &settings);
            if base.underdetermined {
                continue; // the minimum-norm answer is still homogeneous, but poorly conditioned
            }
            let up = equilibrium::solve(model, &layout.samples(&scaled), &settings);
            let neg = equilibrium::solve(model, &layout.samples(&negated), &settings);
            assert_vec_close(
                up.omega_rad_s,
                base.omega_rad_s * scale,
                1e-6,
                "homogeneity",
            );
            assert_vec_close(neg.omega_rad_s, -base.omega_rad_s, 1e-6, "oddness");
        }
    }
}

#[test]
fn rotating_every_ring_rotates_the_answer() {
    let mut rng = SplitMix64::new(4);
    let settings = SolverSettings::default();
    for _ in 0..CASES {
        let contact = random_contact(&mut rng);
        let layout = random_layout(&mut rng, sphere(), contact);
        let q = DQuat::from_axis_angle(rng.unit_vector(), rng.range(0.0, std::f64::consts::PI));
        let rotated_rings = layout
            .rings
            .iter()
            .map(|r| RingSpec {
                direction: q * r.direction,
                finger_axis: q * r.finger_axis,
                ..*r
            })
            .collect();
        let rotated = Layout::new(sphere(), rotated_rings, contact).unwrap();
        let speeds = random_speeds(&mut rng, layout.rings.len());
        for model in MODELS {
            let base = equilibrium::solve(model, &layout.samples(&speeds), &settings);
            let turned = equilibrium::solve(model, &rotated.samples(&speeds), &settings);
            assert_vec_close(
                turned.omega_rad_s,
                q * base.omega_rad_s,
                1e-6,
                "equivariance",
            );
        }
    }
}

#[test]
fn the_dissipation_answer_balances_torque_and_minimises_power() {
    let mut rng = SplitMix64::new(5);
    let settings = SolverSettings::default();
    let mut worst_residual: f64 = 0.0;
    let mut most_iterations = 0;
    for _ in 0..CASES {
        let shape = random_shape(&mut rng);
        let contact = random_contact(&mut rng);
        let layout = random_layout(&mut rng, shape, contact);
        let speeds = random_speeds(&mut rng, layout.rings.len());
        let samples = layout.samples(&speeds);
        let answer = solve_dissipation(&samples, &settings);
        assert!(
            answer.converged,
            "not converged in {} iterations",
            answer.iterations
        );
        worst_residual = worst_residual.max(answer.residual_torque_rel);
        most_iterations = most_iterations.max(answer.iterations);
        // The solver minimises the ε-smoothed power; hard power may differ by Σ c ε.
        let slack: f64 = samples
            .iter()
            .map(|s| s.weight_n * answer.smoothing_mm_s)
            .sum();
        let power = frictional_power(&samples, answer.omega_rad_s);
        let scale = answer.omega_rad_s.length().max(0.05);
        for _ in 0..20 {
            let perturbed = answer.omega_rad_s + rng.unit_vector() * scale * rng.range(1e-3, 0.5);
            assert!(
                power <= frictional_power(&samples, perturbed) + slack,
                "a perturbation lowered the power"
            );
        }
    }
    eprintln!("worst residual {worst_residual:e}, most iterations {most_iterations}");
    assert!(
        worst_residual < 1e-10,
        "worst relative residual torque {worst_residual:e}"
    );
    assert!(most_iterations < 40, "most iterations {most_iterations}");
}

#[test]
fn the_paper_model_keeps_its_fixed_point() {
    // ω* = Σ r k ω_i / Σ r k with k evaluated at ω* itself.
    let mut rng = SplitMix64::new(6);
    let mut unconverged = 0;
    for _ in 0..CASES {
        let shape = random_shape(&mut rng);
        let layout = random_layout(&mut rng, shape, ContactModel::Point);
        let speeds = random_speeds(&mut rng, layout.rings.len());
        let samples = layout.samples(&speeds);
        let answer = solve_paper(&samples, &SolverSettings::default());
        if !answer.converged {
            unconverged += 1;
            continue;
        }
        let w = answer.omega_rad_s;
        let eps = answer.smoothing_mm_s;
        let (mut sum, mut total) = (DVec3::ZERO, 0.0);
        for s in &samples {
            let r = s.point_mm.length();
            let k = s.weight_n
                / ((s.belt_velocity_mm_s - w.cross(s.point_mm)).length_squared() + eps * eps)
                    .sqrt();
            sum += r * k * s.point_mm.cross(s.belt_velocity_mm_s) / (r * r);
            total += r * k;
        }
        assert_vec_close(w, sum / total, 1e-6, "paper fixed point");
    }
    // The fixed-point iteration converges linearly, sometimes slowly; within the cap it
    // must converge on every case here.
    assert_eq!(unconverged, 0, "{unconverged} of {CASES} did not converge");
}

#[test]
fn models_differ_for_unequal_speeds() {
    let layout = Layout::new(
        sphere(),
        vec![
            ring(DVec3::new(1.0, 0.0, 0.2), DVec3::Z, 30.0),
            ring(DVec3::new(-0.5, 0.866, 0.2), DVec3::Z, 30.0),
            ring(DVec3::new(-0.5, -0.866, 0.2), DVec3::Z, 30.0),
        ],
        ContactModel::Point,
    )
    .unwrap();
    let samples = layout.samples(&[10.0, -6.0, 3.0]);
    let settings = SolverSettings::default();
    let a = solve_dissipation(&samples, &settings).omega_rad_s;
    let b = solve_paper(&samples, &settings).omega_rad_s;
    assert!(a.angle_between(b).to_degrees() > 5.0, "{a} vs {b}");
}

/// Known answers for a turned object (MODEL.md §5): a cube turned 90° about a face axis
/// has the same contacts; a box turned 90° about z, hand-derived; a sphere's ω is the
/// same at every orientation.
#[test]
fn contacts_on_turned_objects_match_hand_derived_answers() {
    let rings = vec![
        ring(DVec3::new(1.0, 0.0, 0.2), DVec3::Z, 30.0),
        ring(DVec3::new(-0.5, 0.866, 0.2), DVec3::Z, 30.0),
        ring(DVec3::new(-0.5, -0.866, 0.2), DVec3::Z, 30.0),
    ];
    let cube = Layout::new(
        Shape::Box {
            half_extents_mm: DVec3::splat(25.0),
        },
        rings.clone(),
        ContactModel::Patch { samples: 5 },
    )
    .unwrap();
    for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
        let turned = cube
            .turned(DQuat::from_axis_angle(axis, 90f64.to_radians()))
            .unwrap();
        for (a, b) in turned.geometry.iter().zip(&cube.geometry) {
            assert!((a.contact_mm - b.contact_mm).length() < 1e-9, "{axis}");
            assert!((a.normal - b.normal).length() < 1e-12, "{axis}");
            assert!((a.belt_dir - b.belt_dir).length() < 1e-12, "{axis}");
        }
    }
    // A 60 × 40 × 20 mm box turned 90° about z: the ray along +x leaves it through the
    // face that was at y = −20 (now x = +20), normal +x; the ray along +y through the
    // face that was at x = +30 (now y = +30).
    let flat = Layout::new(
        Shape::Box {
            half_extents_mm: DVec3::new(30.0, 20.0, 10.0),
        },
        vec![ring(DVec3::X, DVec3::Z, 0.0), ring(DVec3::Y, DVec3::Z, 0.0)],
        ContactModel::Point,
    )
    .unwrap()
    .turned(DQuat::from_axis_angle(DVec3::Z, 90f64.to_radians()))
    .unwrap();
    assert!((flat.geometry[0].contact_mm - DVec3::new(20.0, 0.0, 0.0)).length() < 1e-9);
    assert!((flat.geometry[0].normal - DVec3::X).length() < 1e-12);
    assert!((flat.geometry[1].contact_mm - DVec3::new(0.0, 30.0, 0.0)).length() < 1e-9);
    assert!((flat.geometry[1].normal - DVec3::Y).length() < 1e-12);
    // Belt around the finger (z) at tilt 0: e_c = n × e_f = x × z = −y at the first ring.
    assert!((flat.geometry[0].belt_dir - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-12);
    let sphere = Layout::new(
        Shape::Sphere { radius_mm: 30.0 },
        rings,
        ContactModel::Patch { samples: 5 },
    )
    .unwrap();
    let settings = SolverSettings::default();
    let speeds = [6.0, -3.0, 1.5];
    let omega = solve_dissipation(&sphere.samples(&speeds), &settings).omega_rad_s;
    let mut rng = SplitMix64::new(11);
    for _ in 0..5 {
        let q = DQuat::from_axis_angle(rng.unit_vector(), rng.range(0.0, 6.0));
        let turned = solve_dissipation(&sphere.turned(q).unwrap().samples(&speeds), &settings);
        assert!((turned.omega_rad_s - omega).length() < 1e-9 * omega.length());
    }
}
