//! Known answers of the detour value iteration (MODEL.md §5).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::{DQuat, DVec3};
use ringsweep::healpix::pixel_centres;
use ringsweep::sweep::cpu::detour::solve_detours_cpu;
use ringsweep::sweep::detour::*;

fn axes(directions: &[DVec3], speed: f64) -> Vec<ReachableAxis> {
    directions
        .iter()
        .map(|d| ReachableAxis {
            axis: d.normalize(),
            speed_rad_s: speed,
            speeds_mm_s: vec![1.0],
            ambiguous: false,
            power_mw: 0.0,
            energy_per_rad_mj: 0.0,
        })
        .collect()
}

fn field_for(axes: &[ReachableAxis], grid_deg: f64) -> DetourField {
    let problem = match DetourProblem::setup(So3Grid::new(grid_deg), axes, DetourCost::Time) {
        DetourSetup::Relax(problem) => problem,
        DetourSetup::SingleAxis(field) => return field,
        DetourSetup::Nothing => panic!("no axes"),
    };
    let started = std::time::Instant::now();
    let field = solve_detours_cpu(&problem, 400);
    eprintln!(
        "{} cells x {} axes: {} sweeps, last change {:e}, converged {}, {:.2} s",
        problem.grid.cell_count(),
        axes.len(),
        field.sweeps,
        field.final_change,
        field.converged,
        started.elapsed().as_secs_f64()
    );
    assert!(field.converged);
    field
}

/// How far a detour factor on an SO(3) grid of `grid_deg` cells may sit from the continuum
/// answer for a turn of `angle_deg`: half a cell of the turn (start and goal snap to cell
/// centres).
fn grid_tolerance(grid_deg: f64, angle_deg: f64) -> f64 {
    grid_deg / (2.0 * angle_deg)
}

fn rotation(axis: DVec3, angle_deg: f64) -> DQuat {
    DQuat::from_axis_angle(axis.normalize(), angle_deg.to_radians())
}

fn rho(field: &DetourField, q: DQuat) -> Option<f64> {
    detour_factor(
        field,
        glam::Vec4::new(q.x as f32, q.y as f32, q.z as f32, q.w as f32),
    )
}

#[test]
fn every_axis_reachable_at_one_speed_gives_detour_factor_one() {
    let all = axes(&pixel_centres(2), 0.5);
    let grid_deg = 15.0;
    let field = field_for(&all, grid_deg);
    let stats = detour_stats(&field, 256, 1);
    eprintln!("{stats:?}");
    assert_eq!(stats.unreachable_fraction, 0.0);
    // The statistics sample turns of 90° and 180°.
    let mean = stats.detour_mean.unwrap();
    assert!(
        (mean - 1.0).abs() <= grid_tolerance(grid_deg, 90.0),
        "mean detour {mean}"
    );
}

#[test]
fn only_x_and_y_need_a_detour_for_z() {
    // Z 90° = X(−90°) Y(90°) X(90°): 270° of turning, ρ = 3 (Euler angles XYX; no
    // shorter bang-bang path about ±X and ±Y exists for a quarter turn). The grid's answer
    // approaches it as the cells shrink.
    let xy = axes(&[DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y], 1.0);
    let mut errors = Vec::new();
    for grid_deg in [15.0, 7.5] {
        let field = field_for(&xy, grid_deg);
        let r = rho(&field, rotation(DVec3::Z, 90.0)).unwrap();
        eprintln!("grid {grid_deg}°: rho(Z 90) = {r}");
        assert!(
            (r - 3.0).abs() <= grid_tolerance(grid_deg, 90.0),
            "grid {grid_deg}°: rho {r}"
        );
        let direct = rho(&field, rotation(DVec3::X, 90.0)).unwrap();
        assert!(
            (direct - 1.0).abs() <= grid_tolerance(grid_deg, 90.0),
            "rho(X 90) = {direct}"
        );
        errors.push((r - 3.0).abs());
    }
    assert!(
        errors[1] < errors[0],
        "a finer grid is no nearer: {errors:?}"
    );
}

#[test]
fn one_axis_leaves_everything_off_it_unreachable() {
    let x = axes(&[DVec3::X, -DVec3::X], 1.0);
    let grid_deg = 15.0;
    let field = field_for(&x, grid_deg);
    assert!(rho(&field, rotation(DVec3::Z, 90.0)).is_none());
    assert!(rho(&field, rotation(DVec3::new(1.0, 1.0, 0.0), 120.0)).is_none());
    let on_axis = rho(&field, rotation(DVec3::X, 120.0)).unwrap();
    assert!(
        (on_axis - 1.0).abs() <= grid_tolerance(grid_deg, 120.0),
        "{on_axis}"
    );
}

mod from_presets {
    use ringsweep::engine::{Backend, DetourOutcome, own_setup};
    use ringsweep::preset::Preset;

    pub fn outcome(name: &str, backend: &Backend) -> (Preset, DetourOutcome) {
        let preset = Preset::bundled(name).unwrap();
        let (_, _, outcome) = own_setup(&preset, backend).unwrap();
        (preset, outcome)
    }

    pub fn cpu() -> Backend {
        super::common::cpu_backend()
    }
}

#[test]
fn two_rings_need_longer_detours_than_three_and_reach_everything() {
    let cpu = from_presets::cpu();
    let (_, two) = from_presets::outcome("two-rings-sphere", &cpu);
    let (preset, three) = from_presets::outcome("three-rings-sphere", &cpu);
    eprintln!("two rings {:?}\nthree rings {:?}", two.stats, three.stats);
    assert_eq!(
        two.stats.unreachable_fraction, 0.0,
        "two non-parallel axes reach all of SO(3)"
    );
    assert_eq!(three.stats.unreachable_fraction, 0.0);
    assert!(two.stats.detour_mean.unwrap() > three.stats.detour_mean.unwrap());
    let grid_deg = preset.detour.grid_deg;
    assert!(three.stats.detour_mean.unwrap() >= 1.0 - grid_tolerance(grid_deg, 90.0));
    assert_eq!(two.map_90.len(), 768);
    // No detour beats the direct turn (ρ ≥ 1) by more than the grid allows.
    assert!(
        two.map_90
            .iter()
            .all(|r| r.is_finite() && f64::from(*r) >= 1.0 - grid_tolerance(grid_deg, 90.0))
    );
}

#[test]
fn a_plan_lands_within_the_grid_resolution() {
    let cpu = from_presets::cpu();
    let (preset, outcome) = from_presets::outcome("three-rings-sphere", &cpu);
    let field = outcome.field.as_ref().unwrap();
    let mut rng = ringsweep::rng::SplitMix64::new(8);
    for _ in 0..12 {
        let target = DQuat::from_axis_angle(rng.unit_vector(), rng.range(10.0, 180.0).to_radians());
        let segments = extract_plan(field, &outcome.axes, preset.detour.cost, target).unwrap();
        // Integrate the f64 model through the segments.
        let settings = ringsweep::model::SolverSettings::default();
        let reached = segments.iter().fold(DQuat::IDENTITY, |r, s| {
            let omega = ringsweep::model::equilibrium::solve_dissipation(
                &preset.layout.samples(&s.speeds_mm_s),
                &settings,
            )
            .omega_rad_s;
            DQuat::from_scaled_axis(omega * s.duration_s) * r
        });
        let error_deg = (reached * target.inverse()).to_axis_angle().1.to_degrees();
        let error_deg = error_deg.min(360.0 - error_deg);
        assert!(
            error_deg < preset.detour.grid_deg,
            "final error {error_deg} deg"
        );
    }
}

#[test]
fn gpu_and_cpu_value_iteration_agree() {
    let Some(gpu) = common::gpu_backend() else {
        return;
    };
    let (_, on_cpu) = from_presets::outcome("three-rings-sphere", &from_presets::cpu());
    let (_, on_gpu) = from_presets::outcome("three-rings-sphere", &gpu);
    let (c, g) = (on_cpu.field.unwrap(), on_gpu.field.unwrap());
    assert_eq!(c.values.len(), g.values.len());
    let largest = c.values.iter().cloned().fold(0.0f32, f32::max);
    let worst = c
        .values
        .iter()
        .zip(&g.values)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    eprintln!(
        "CPU {} sweeps, GPU {} sweeps; worst |dD| {worst} of max D {largest}",
        c.sweeps, g.sweeps
    );
    // Same f32 scheme; sin/cos/atan2 differ in the last bits: values agree to 1e-3 of D.
    assert!(worst <= 1e-3 * largest, "worst {worst}");
    assert!(g.converged && c.converged);
    assert!((on_gpu.stats.detour_mean.unwrap() - on_cpu.stats.detour_mean.unwrap()).abs() < 1e-3);
}

mod common;

#[test]
fn the_angle_only_variant_ignores_speeds() {
    // Every axis available, at very different speeds: time-based ρ is large for the slow
    // axes, angle-only ρ stays near 1 everywhere.
    let directions = pixel_centres(2);
    let mixed: Vec<ReachableAxis> = directions
        .iter()
        .enumerate()
        .map(|(i, d)| ReachableAxis {
            axis: *d,
            speed_rad_s: if i % 2 == 0 { 1.0 } else { 0.1 },
            speeds_mm_s: vec![1.0],
            ambiguous: false,
            power_mw: 0.0,
            energy_per_rad_mj: 0.0,
        })
        .collect();
    let grid = So3Grid::new(15.0);
    let solve = |cost: DetourCost| match DetourProblem::setup(grid, &mixed, cost) {
        DetourSetup::Relax(problem) => solve_detours_cpu(&problem, 400),
        _ => panic!("48 axes need value iteration"),
    };
    let angle = detour_stats(&solve(DetourCost::Angle), 128, 3);
    let time = detour_stats(&solve(DetourCost::Time), 128, 3);
    eprintln!("angle {:?}\ntime {:?}", angle.detour_mean, time.detour_mean);
    assert!((angle.detour_mean.unwrap() - 1.0).abs() < 0.2);
    assert!(time.detour_mean.unwrap() > angle.detour_mean.unwrap());
}
