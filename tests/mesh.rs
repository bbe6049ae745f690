//! Mesh objects (`[object] shape = "mesh"`): an OBJ or STL cube behaves as the box it
//! describes, the bundled octahedron's contacts and edges match a hand derivation, and bad
//! meshes are refused with an error naming the file.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use ringsweep::model::equilibrium::{SolverSettings, solve_dissipation};
use ringsweep::model::{GraspLimits, Shape};
use ringsweep::preset::Preset;
use ringsweep::rng::SplitMix64;

mod common;

/// A 50 mm cube as 8 vertices and 12 triangles (two per face, wound outward), in the
/// OBJ's 1-based indices.
const CUBE_FACES: [[u32; 3]; 12] = [
    [1, 3, 2],
    [1, 4, 3], // z = -25
    [5, 6, 7],
    [5, 7, 8], // z = +25
    [1, 2, 6],
    [1, 6, 5], // y = -25
    [4, 8, 7],
    [4, 7, 3], // y = +25
    [1, 5, 8],
    [1, 8, 4], // x = -25
    [2, 3, 7],
    [2, 7, 6], // x = +25
];

fn cube_vertices(offset: DVec3) -> Vec<DVec3> {
    [
        [-1.0, -1.0, -1.0],
        [1.0, -1.0, -1.0],
        [1.0, 1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, 1.0],
        [1.0, -1.0, 1.0],
        [1.0, 1.0, 1.0],
        [-1.0, 1.0, 1.0],
    ]
    .iter()
    .map(|v| DVec3::from_array(*v) * 25.0 + offset)
    .collect()
}

fn obj_text(vertices: &[DVec3], faces: &[[u32; 3]]) -> String {
    let mut text = String::from("# test cube\n");
    for v in vertices {
        text += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    for f in faces {
        text += &format!("f {} {} {}\n", f[0], f[1], f[2]);
    }
    text
}

fn stl_text(vertices: &[DVec3], faces: &[[u32; 3]]) -> String {
    let mut text = String::from("solid cube\n");
    for f in faces {
        let [a, b, c] = f.map(|i| vertices[i as usize - 1]);
        let n = (b - a).cross(c - a).normalize();
        text += &format!("facet normal {} {} {}\n outer loop\n", n.x, n.y, n.z);
        for p in [a, b, c] {
            text += &format!("  vertex {} {} {}\n", p.x, p.y, p.z);
        }
        text += " endloop\nendfacet\n";
    }
    text + "endsolid cube\n"
}

fn temp_dir() -> PathBuf {
    let dir = std::env::temp_dir()
        .join("ringsweep-mesh-tests")
        .join(common::test_name());
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The bundled cube-precision preset's rings with `object` as its `[object]` table,
/// written to `dir/case.toml` and loaded.
fn preset_with_object(dir: &Path, object: &str) -> Result<Preset, String> {
    let base = Preset::bundled("cube-precision").unwrap().text;
    let start = base.find("[object]").unwrap();
    let end = base.find("[model]").unwrap();
    let text = format!("{}{object}\n\n{}", &base[..start], &base[end..]);
    let path = dir.join("case.toml");
    std::fs::write(&path, text).unwrap();
    Preset::load(&path).map_err(|e| e.to_string())
}

/// The known answer: an OBJ (and an STL) cube gives the box's ω to 1e-6 at
/// several orientations, with the contacts re-found on the turned mesh.
#[test]
fn an_obj_or_stl_cube_gives_the_box_omega_at_several_orientations() {
    let dir = temp_dir();
    let vertices = cube_vertices(DVec3::ZERO);
    std::fs::write(dir.join("cube.obj"), obj_text(&vertices, &CUBE_FACES)).unwrap();
    std::fs::write(dir.join("cube.stl"), stl_text(&vertices, &CUBE_FACES)).unwrap();
    let boxed = Preset::bundled("cube-precision").unwrap();
    let settings = SolverSettings::default();
    let speeds = [6.0, -3.0, 1.5];
    for file in ["cube.obj", "cube.stl"] {
        let meshed = preset_with_object(
            &dir,
            &format!("[object]\nshape = \"mesh\"\nmesh = \"{file}\""),
        )
        .unwrap();
        let Shape::Mesh(mesh) = &meshed.layout.shape else {
            panic!("{file}: not a mesh");
        };
        assert_eq!(mesh.triangles.len(), 12, "{file}");
        assert_eq!(mesh.sharp_edges_mm.len(), 12, "{file}: a cube has 12 edges");
        let mut rng = SplitMix64::new(5);
        let mut orientations = vec![
            DQuat::IDENTITY,
            DQuat::from_axis_angle(DVec3::Z, 90f64.to_radians()),
            DQuat::from_axis_angle(DVec3::new(1.0, 1.0, 0.0).normalize(), 20f64.to_radians()),
        ];
        orientations
            .extend((0..5).map(|_| DQuat::from_axis_angle(rng.unit_vector(), rng.range(0.1, 3.0))));
        for q in orientations {
            let expected = boxed.layout.turned(q).unwrap();
            let actual = meshed.layout.turned(q).unwrap();
            for (a, b) in actual.geometry.iter().zip(&expected.geometry) {
                assert!((a.contact_mm - b.contact_mm).length() < 1e-9, "{file} {q}");
                assert!((a.normal - b.normal).length() < 1e-12, "{file} {q}");
            }
            let omega_box = solve_dissipation(&expected.samples(&speeds), &settings).omega_rad_s;
            let omega_mesh = solve_dissipation(&actual.samples(&speeds), &settings).omega_rad_s;
            assert!(
                (omega_mesh - omega_box).length() <= 1e-6 * omega_box.length(),
                "{file} at {q}: mesh {omega_mesh} vs box {omega_box}"
            );
            // The grasp check sees the same edges.
            for ring in &boxed.layout.rings {
                let on_box = boxed
                    .layout
                    .shape
                    .grasp(ring.direction, q, &GraspLimits::default());
                let on_mesh = meshed
                    .layout
                    .shape
                    .grasp(ring.direction, q, &GraspLimits::default());
                let (Some(a), Some(b)) = (on_box.edge_distance_mm, on_mesh.edge_distance_mm) else {
                    panic!("{file}: no edge distance");
                };
                assert!((a - b).abs() < 1e-9, "{file} at {q}: edge {b} vs box {a}");
                assert_eq!(on_box.usable(), on_mesh.usable());
            }
        }
    }
}

/// The bundled octahedron (vertices 30 mm out on the axes): a ray to a face centre meets
/// it at (10, 10, 10) with normal (1, 1, 1)/√3, 42.43/(2√3) = 12.25 mm from each edge
/// (the face is equilateral with side 30√2); a ray through a vertex meets that vertex.
#[test]
fn the_bundled_octahedron_matches_a_hand_derivation() {
    let preset = Preset::bundled("octahedron-three-rings").unwrap();
    let Shape::Mesh(mesh) = &preset.layout.shape else {
        panic!("not a mesh");
    };
    assert_eq!((mesh.vertices_mm.len(), mesh.triangles.len()), (6, 8));
    assert_eq!(mesh.sharp_edges_mm.len(), 12);
    let hit = preset.layout.shape.ray_cast(DVec3::ONE).unwrap();
    assert!(
        (hit.point_mm - DVec3::splat(10.0)).length() < 1e-9,
        "{hit:?}"
    );
    assert!((hit.normal - DVec3::ONE.normalize()).length() < 1e-12);
    let to_edge = mesh.edge_distance_mm(hit.point_mm).unwrap();
    let side = 30.0 * 2f64.sqrt();
    assert!(
        (to_edge - side / (2.0 * 3f64.sqrt())).abs() < 1e-9,
        "{to_edge}"
    );
    let vertex = preset.layout.shape.ray_cast(DVec3::X).unwrap();
    assert!((vertex.point_mm - DVec3::new(30.0, 0.0, 0.0)).length() < 1e-9);
    // Along an edge's midpoint direction: the point (15, 15, 0) on the edge.
    let edge = preset
        .layout
        .shape
        .ray_cast(DVec3::new(1.0, 1.0, 0.0))
        .unwrap();
    assert!((edge.point_mm - DVec3::new(15.0, 15.0, 0.0)).length() < 1e-9);
    // The preset's rings all hold it.
    for grasp in preset.layout.grasps(DQuat::IDENTITY, &preset.grasp) {
        assert!(grasp.usable(), "{grasp:?}");
    }
}

/// A scale multiplies the file's coordinates: a cube written in cm at scale 10 is the
/// 50 mm cube.
#[test]
fn scale_turns_file_units_into_mm() {
    let dir = temp_dir();
    let vertices: Vec<DVec3> = cube_vertices(DVec3::ZERO)
        .iter()
        .map(|v| *v / 10.0)
        .collect();
    std::fs::write(dir.join("cube-cm.obj"), obj_text(&vertices, &CUBE_FACES)).unwrap();
    let preset = preset_with_object(
        &dir,
        "[object]\nshape = \"mesh\"\nmesh = \"cube-cm.obj\"\nscale = 10.0",
    )
    .unwrap();
    let hit = preset.layout.shape.ray_cast(DVec3::X).unwrap();
    assert!((hit.point_mm - DVec3::new(25.0, 0.0, 0.0)).length() < 1e-9);
}

/// Every bad mesh is refused in one line that names the preset key and the mesh file.
#[test]
fn bad_meshes_are_refused_naming_the_file() {
    let dir = temp_dir();
    let cube = cube_vertices(DVec3::ZERO);
    let mut inward = CUBE_FACES;
    for f in &mut inward {
        f.swap(1, 2);
    }
    let mut one_flipped = CUBE_FACES;
    one_flipped[3].swap(1, 2);
    let mut nan = cube.clone();
    nan[2].y = f64::NAN;
    let cases: Vec<(&str, String, &str)> = vec![
        ("empty.obj", "# nothing here\n".into(), "has no triangles"),
        ("open.obj", obj_text(&cube, &CUBE_FACES[..11]), "not closed"),
        (
            "flipped.obj",
            obj_text(&cube, &one_flipped),
            "wound the same way",
        ),
        (
            "nan.obj",
            obj_text(&nan, &CUBE_FACES).replace("NaN", "nan"),
            "not finite",
        ),
        (
            "outside.obj",
            obj_text(&cube_vertices(DVec3::new(60.0, 0.0, 0.0)), &CUBE_FACES),
            "outside the mesh",
        ),
        (
            "cube.ply",
            obj_text(&cube, &CUBE_FACES),
            "expected a .obj or .stl",
        ),
        (
            "garbage.stl",
            "this is not an stl file".into(),
            "cannot read it",
        ),
    ];
    for (file, text, expected) in &cases {
        std::fs::write(dir.join(file), text).unwrap();
        let error = preset_with_object(
            &dir,
            &format!("[object]\nshape = \"mesh\"\nmesh = \"{file}\""),
        )
        .unwrap_err();
        assert!(error.contains(expected), "{file}: {error}");
        assert!(
            error.contains(file) && error.contains("object.mesh"),
            "{file}: {error}"
        );
        assert!(!error.contains('\n'), "{file}: one line: {error}");
    }
    let missing =
        preset_with_object(&dir, "[object]\nshape = \"mesh\"\nmesh = \"nowhere.obj\"").unwrap_err();
    assert!(
        missing.contains("nowhere.obj") && missing.contains("cannot read"),
        "{missing}"
    );
    // An inward-wound file is the same object, turned outward.
    std::fs::write(dir.join("inward.obj"), obj_text(&cube, &inward)).unwrap();
    let turned_out =
        preset_with_object(&dir, "[object]\nshape = \"mesh\"\nmesh = \"inward.obj\"").unwrap();
    let hit = turned_out.layout.shape.ray_cast(DVec3::Z).unwrap();
    assert!((hit.normal - DVec3::Z).length() < 1e-12, "{hit:?}");
    // Unknown keys and a bad scale are named too.
    std::fs::write(dir.join("cube.obj"), obj_text(&cube, &CUBE_FACES)).unwrap();
    let scale = preset_with_object(
        &dir,
        "[object]\nshape = \"mesh\"\nmesh = \"cube.obj\"\nscale = -2",
    )
    .unwrap_err();
    assert!(scale.contains("object.scale"), "{scale}");
    let key = preset_with_object(
        &dir,
        "[object]\nshape = \"mesh\"\nmesh = \"cube.obj\"\nradius_mm = 3",
    )
    .unwrap_err();
    assert!(key.contains("radius_mm"), "{key}");
}

/// A mesh preset saved elsewhere keeps finding its mesh (the writer writes the resolved
/// path), and a bundled mesh stays bundled.
#[test]
fn a_saved_mesh_preset_reloads_with_the_same_object() {
    let dir = temp_dir();
    std::fs::write(
        dir.join("cube.obj"),
        obj_text(&cube_vertices(DVec3::ZERO), &CUBE_FACES),
    )
    .unwrap();
    let preset =
        preset_with_object(&dir, "[object]\nshape = \"mesh\"\nmesh = \"cube.obj\"").unwrap();
    let elsewhere = dir.join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    for original in [preset, Preset::bundled("octahedron-three-rings").unwrap()] {
        let path = elsewhere.join(format!("{}.toml", original.name));
        let text = ringsweep::preset::writer::checked_toml(&original, &path).unwrap();
        std::fs::write(&path, text).unwrap();
        let reloaded = Preset::load(&path).unwrap();
        assert_eq!(reloaded.layout, original.layout, "{}", path.display());
    }
}
