//! Known answers of the detour value iteration (MODEL.md §5).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::{DQuat, DVec3, Vec3};
use ringsweep::sweep::detour::*;
use ringsweep::sweep::healpix::pixel_centres;

fn axes(directions: &[DVec3], speed: f64) -> Vec<ReachableAxis> {
    directions
        .iter()
        .map(|d| ReachableAxis {
            axis: d.normalize(),
            speed_rad_s: speed,
            speeds_mm_s: vec![1.0],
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
    let field = field_for(&all, 15.0);
    let stats = detour_stats(&field, 256, 1);
    eprintln!("{stats:?}");
    assert_eq!(stats.unreachable_fraction, 0.0);
    let mean = stats.detour_mean.unwrap();
    assert!((mean - 1.0).abs() < 0.15, "mean detour {mean}");
}

#[test]
fn only_x_and_y_need_a_detour_for_z() {
    let xy = axes(&[DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y], 1.0);
    let field = field_for(&xy, 15.0);
    let r = rho(&field, rotation(DVec3::Z, 90.0)).unwrap();
    eprintln!("rho(Z 90) = {r}");
    assert!(r > 1.0 && r <= 3.0 + 0.1, "rho {r}");
    let direct = rho(&field, rotation(DVec3::X, 90.0)).unwrap();
    assert!((direct - 1.0).abs() < 0.1, "rho(X 90) = {direct}");
}

#[test]
fn one_axis_leaves_everything_off_it_unreachable() {
    let x = axes(&[DVec3::X, -DVec3::X], 1.0);
    let field = field_for(&x, 15.0);
    assert!(rho(&field, rotation(DVec3::Z, 90.0)).is_none());
    assert!(rho(&field, rotation(DVec3::new(1.0, 1.0, 0.0), 120.0)).is_none());
    let on_axis = rho(&field, rotation(DVec3::X, 120.0)).unwrap();
    assert!((on_axis - 1.0).abs() < 0.1, "{on_axis}");
    let _ = Vec3::ZERO;
}
