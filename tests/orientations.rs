//! Per-orientation reachability (MODEL.md §5, `sweep::orientations`): the per-cell value
//! iteration reduces to the uniform one when every cell has the same actions, unusable
//! cells are walls, a sphere has the same map everywhere, and the GPU and the CPU twin
//! agree cell by cell on a turned cube.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::atomic::AtomicBool;

use glam::{DQuat, DVec3};
use ringsweep::engine::orientation_reach;
use ringsweep::healpix::pixel_centres;
use ringsweep::preset::Preset;
use ringsweep::sweep::cpu::detour::solve_detours_cpu;
use ringsweep::sweep::detour::{
    CostWeights, DetourCost, DetourProblem, DetourSetup, ReachableAxis, So3Grid,
};
use ringsweep::sweep::orientations::{GraspRule, OrientationProblem, OrientationReach, value_open};

mod common;

/// A synthetic reach: every active cell usable with the same speeds per action pixel.
fn uniform_reach(grid: So3Grid, axis_nside: u32, speed: impl Fn(DVec3) -> f32) -> OrientationReach {
    let centres = pixel_centres(axis_nside);
    let cells = grid.cell_count();
    let sources = OrientationReach::sources(grid);
    let speeds: Vec<f32> = centres.iter().map(|c| speed(*c)).collect();
    OrientationReach {
        grid,
        axis_nside,
        active: sources.iter().map(Option::is_some).collect(),
        usable: sources.iter().map(Option::is_some).collect(),
        source: (0..cells as u32).collect(),
        speed_rad_s: (0..cells).flat_map(|_| speeds.iter().copied()).collect(),
        winner: vec![1; cells * centres.len()],
        blocked: vec![false; cells * centres.len()],
        solves: 0,
        solve_s: 0.0,
        contacts_s: 0.0,
    }
}

/// With the same actions at every orientation the per-cell value iteration is the
/// uniform one of `sweep::detour` (its CPU twin): the values agree wherever a rotation
/// (|r| ≤ π) reads them.
#[test]
fn per_cell_value_iteration_with_equal_cells_is_the_uniform_one() {
    let grid = So3Grid::new(20.0);
    let nside = 2;
    // Axes within 50° of ±x or ±y, faster nearer x.
    let speed = |c: DVec3| {
        let near = c.x.abs().max(c.y.abs());
        if near > 50f64.to_radians().cos() {
            (0.2 + 0.1 * c.x.abs()) as f32
        } else {
            0.0
        }
    };
    let reach = uniform_reach(grid, nside, speed);
    let problem = OrientationProblem::new(&reach, DetourCost::Time.into()).unwrap();
    let field = problem.solve(400);
    assert!(field.converged);
    let axes: Vec<ReachableAxis> = pixel_centres(nside)
        .into_iter()
        .filter(|c| speed(*c) > 0.0)
        .map(|axis| ReachableAxis {
            axis,
            speed_rad_s: f64::from(speed(axis)),
            speeds_mm_s: vec![],
            ambiguous: false,
            power_mw: 0.0,
            energy_per_rad_mj: 0.0,
        })
        .collect();
    let DetourSetup::Relax(uniform) =
        DetourProblem::setup(grid, &axes, CostWeights::from(DetourCost::Time))
    else {
        panic!("the axes span SO(3)");
    };
    let reference = solve_detours_cpu(&uniform, 400);
    assert_eq!(problem.best_cost_per_rad, uniform.best_cost_per_rad);
    let mut rng = ringsweep::rng::SplitMix64::new(3);
    for _ in 0..200 {
        let q = DQuat::from_axis_angle(rng.unit_vector(), rng.range(0.0, 3.1));
        let a = value_open(&field, q).unwrap();
        let b = reference
            .value(glam::Vec4::new(
                q.x as f32, q.y as f32, q.z as f32, q.w as f32,
            ))
            .unwrap();
        assert!(
            (a - b).abs() <= 1e-4 * b.max(1.0),
            "{q}: per cell {a}, uniform {b}"
        );
    }
}

/// Unusable cells are walls: with every orientation turned more than 50° unusable, a
/// 40° turn is reachable and a 120° one is not, whatever the actions.
#[test]
fn unusable_orientations_are_walls() {
    let grid = So3Grid::new(15.0);
    let mut reach = uniform_reach(grid, 2, |_| 0.5);
    for i in 0..grid.cell_count() {
        if grid.rotation_vector(i).length() > 50f32.to_radians() {
            reach.usable[i] = false;
        }
    }
    let problem = OrientationProblem::new(&reach, DetourCost::Time.into()).unwrap();
    let field = problem.solve(400);
    let holds = |q: DQuat| {
        q.to_axis_angle()
            .1
            .min(std::f64::consts::TAU - q.to_axis_angle().1)
            <= 50f64.to_radians()
    };
    let near = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 40f64.to_radians());
    let far = DQuat::from_axis_angle(DVec3::Z, 120f64.to_radians());
    assert!(value_open(&field, near).is_some());
    let steps = ringsweep::sweep::orientations::descend(&problem, &reach, &field, near, &holds);
    assert!(steps.is_some_and(|s| !s.is_empty()));
    assert!(value_open(&field, far).is_none());
    assert!(
        ringsweep::sweep::orientations::descend(&problem, &reach, &field, far, &holds).is_none()
    );
}

/// A sphere's contacts stay put: every orientation is usable and has the preset pose's
/// map, solved once.
#[test]
fn a_sphere_has_one_map_at_every_orientation() {
    let preset = Preset::bundled("three-rings-sphere").unwrap();
    let reach = orientation_reach(
        &preset,
        &common::cpu_backend(),
        &AtomicBool::new(false),
        &mut |_, _| {},
    )
    .unwrap()
    .unwrap();
    let stats = reach.stats();
    assert_eq!(stats.usable_fraction, 1.0);
    assert_eq!(stats.full_rank_fraction, 1.0);
    let actions = reach.actions();
    let identity = reach.nearest_cell(DQuat::IDENTITY);
    assert!(
        reach.solves < 4096,
        "one orientation solved, not {}",
        reach.solves
    );
    for cell in (0..reach.grid.cell_count()).filter(|&c| reach.active[c]) {
        assert_eq!(
            reach.speed_rad_s[cell * actions..(cell + 1) * actions],
            reach.speed_rad_s[identity * actions..(identity + 1) * actions]
        );
    }
}

/// The GPU backend and the CPU twin give the same per-orientation maps for a cube whose
/// fingers may roll over its edges (every orientation usable), on a coarse grid; the
/// grasp rule marks the same cells.
#[test]
fn gpu_and_cpu_twin_agree_on_every_orientation_of_a_cube() {
    let Some(gpu) = common::gpu_backend() else {
        return;
    };
    let mut preset = Preset::bundled("cube-three-rings").unwrap();
    preset.grasp.edge_margin_mm = 0.0;
    preset.detour.grid_deg = 40.0;
    preset.detour.orientation_samples = 256;
    let never = AtomicBool::new(false);
    let on_gpu = orientation_reach(&preset, &gpu, &never, &mut |_, _| {})
        .unwrap()
        .unwrap();
    let on_cpu = orientation_reach(&preset, &common::cpu_backend(), &never, &mut |_, _| {})
        .unwrap()
        .unwrap();
    assert_eq!(on_gpu.usable, on_cpu.usable);
    assert_eq!(on_gpu.blocked, on_cpu.blocked);
    let (mut both, mut one) = (0usize, 0usize);
    for (a, b) in on_gpu.speed_rad_s.iter().zip(&on_cpu.speed_rad_s) {
        match (*a > 0.0, *b > 0.0) {
            (true, true) => {
                both += 1;
                assert!((a - b).abs() <= 1e-3 * a.max(*b), "gpu {a} vs cpu {b}");
            }
            (false, false) => {}
            _ => one += 1,
        }
    }
    assert!(both > 1000, "{both} cell-pixels reached");
    // An axis on a pixel border may fall either side in f32.
    assert!(
        one * 100 <= both,
        "{one} of {both} cell-pixels reached by one backend only"
    );
    // The rule: with no edge margin every orientation of the cube is usable.
    let rule = GraspRule::new(&preset.layout, preset.grasp);
    assert!(!rule.edges_block());
    assert!(on_cpu.stats().usable_fraction == 1.0);
}

/// `ringsweep reach` reports its statistics and timing as JSON.
#[test]
fn reach_reports_usable_full_rank_detours_and_solves_per_second() {
    let (ok, report, stderr) =
        common::ringsweep_json(&["reach", "octahedron-three-rings", "--json"]);
    assert!(ok, "{stderr}");
    let usable = report["usable_fraction"].as_f64().unwrap();
    assert!(usable > 0.0 && usable < 1.0, "{report}");
    assert!(report["full_rank_fraction"].as_f64().unwrap() <= usable);
    assert!(report["solves"].as_u64().unwrap() > 0);
    assert!(report["solves_per_s"].as_f64().unwrap() > 0.0);
    assert!(report["detour"]["detour_mean"].as_f64().unwrap() >= 1.0);
}

/// `[detour] per_orientation = true` adds a setup's per-orientation statistics to the
/// sweep summary (JSON and CSV), the same as `reach` reports for that layout.
#[test]
fn a_sweep_adds_per_orientation_columns_when_asked() {
    let dir = std::env::temp_dir().join(format!(
        "ringsweep-orientation-sweep-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = Preset::bundled("octahedron-three-rings")
        .unwrap()
        .text
        .replace("[object]", "[detour]\nper_orientation = true\n\n[object]")
        .replace("meshes/octahedron.obj", "bundled:meshes/octahedron.obj");
    let path = dir.join("octahedron.toml");
    std::fs::write(&path, text).unwrap();
    common::ringsweep_ok(&dir, &["sweep", path.to_str().unwrap(), "--out", "out"]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    let row = &summary["setups"][0];
    let (ok, reach, stderr) =
        common::ringsweep_json(&["reach", "octahedron-three-rings", "--json"]);
    assert!(ok, "{stderr}");
    assert_eq!(row["orientation_usable_fraction"], reach["usable_fraction"]);
    assert_eq!(
        row["orientation_full_rank_fraction"],
        reach["full_rank_fraction"]
    );
    assert_eq!(
        row["orientation_detour_mean"],
        reach["detour"]["detour_mean"]
    );
    let csv = std::fs::read_to_string(dir.join("out/summary.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let values: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(header.len(), values.len());
    let column = header
        .iter()
        .position(|c| *c == "orientation_usable_fraction")
        .unwrap();
    let usable: f64 = values[column].parse().unwrap();
    assert_eq!(Some(usable), reach["usable_fraction"].as_f64());
}

/// A 30 mm icosphere mesh (1280 triangles, no edges) is a sphere whose contacts are
/// re-found by BVH ray casts at every orientation: its per-orientation reachability and
/// detours match the analytic sphere's (which solves one orientation) to within the
/// faceting.
#[test]
fn an_icosphere_mesh_reaches_what_the_sphere_reaches() {
    let (vertices, triangles) = icosphere(3);
    let scaled: Vec<[f64; 3]> = vertices.iter().map(|v| (*v * 30.0).to_array()).collect();
    let mesh = ringsweep::model::Mesh::from_triangles(
        ringsweep::model::MeshSource::Bundled("icosphere".into()),
        1.0,
        &scaled,
        &triangles,
    )
    .unwrap();
    assert!(mesh.sharp_edges_mm.is_empty());
    let mut sphere = Preset::bundled("three-rings-sphere").unwrap();
    sphere.detour.grid_deg = 30.0;
    sphere.detour.orientation_samples = 512;
    let mut meshed = sphere.clone();
    meshed.layout = ringsweep::model::Layout::new(
        ringsweep::model::Shape::Mesh(std::sync::Arc::new(mesh)),
        sphere.layout.rings.clone(),
        sphere.layout.contact,
    )
    .unwrap();
    assert!(meshed.layout.contacts_move());
    let cpu = common::cpu_backend();
    let never = AtomicBool::new(false);
    let stats = |preset: &Preset| {
        let reach = orientation_reach(preset, &cpu, &never, &mut |_, _| {})
            .unwrap()
            .unwrap();
        ringsweep::sweep::orientations::summary(&reach, &preset.layout, preset.grasp, 400, 256, 1)
    };
    let (a, b) = (stats(&sphere), stats(&meshed));
    assert_eq!(b.orientation_usable_fraction, 1.0);
    assert!(
        b.orientation_solves > 100 * a.orientation_solves,
        "the mesh is solved at every orientation"
    );
    let (da, db) = (
        a.orientation_detour_mean.unwrap(),
        b.orientation_detour_mean.unwrap(),
    );
    assert!((da - db).abs() <= 0.03 * da, "sphere {da}, icosphere {db}");
}

/// An icosphere of unit radius subdivided `levels` times (20 · 4^levels triangles).
fn icosphere(levels: u32) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut vertices: Vec<DVec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|v| DVec3::from_array(*v).normalize())
    .collect();
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut middle = std::collections::HashMap::new();
        let mut mid = |a: u32, b: u32, vertices: &mut Vec<DVec3>| -> u32 {
            *middle.entry((a.min(b), a.max(b))).or_insert_with(|| {
                vertices.push(((vertices[a as usize] + vertices[b as usize]) / 2.0).normalize());
                vertices.len() as u32 - 1
            })
        };
        let mut next = Vec::new();
        for [a, b, c] in triangles {
            let (ab, bc, ca) = (
                mid(a, b, &mut vertices),
                mid(b, c, &mut vertices),
                mid(c, a, &mut vertices),
            );
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        triangles = next;
    }
    (vertices, triangles)
}
