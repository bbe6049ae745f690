//! The preset format: every bundled preset loads and solves, every invalid input gives a
//! message that names the file and the key, and random or mutated text never panics.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ringsweep::model::equilibrium::{SolverSettings, solve_dissipation, solve_paper};
use ringsweep::preset::{BUNDLED, Preset, PresetError};
use ringsweep::rng::SplitMix64;

const VALID: &str = r#"
name = "t"
description = "test"
[object]
shape = "sphere"
radius_mm = 30.0
[model]
equilibrium = "dissipation"
contact = "point"
patch_samples = 5
friction = 0.8
[[rings]]
label = "thumb"
direction = [1.0, 0.0, 0.2]
finger_axis = [0.0, 0.0, 1.0]
tilt_deg = 30.0
normal_force_n = 1.0
max_speed_mm_s = 10.0
belt_width_mm = 18.0
[[rings]]
label = "index"
direction = [-1.0, 0.0, 0.2]
finger_axis = [0.0, 0.0, 1.0]
"#;

fn load(text: &str) -> Result<Preset, PresetError> {
    Preset::from_toml_str(text, "case.toml", "case")
}

fn error_of(text: &str) -> String {
    match load(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_reference_preset_loads_with_defaults() {
    let preset = load(VALID).unwrap();
    assert_eq!(preset.name, "t");
    assert_eq!(preset.labels, vec!["thumb", "index"]);
    let index = &preset.layout.rings[1];
    assert_eq!(index.tilt_deg, 30.0);
    assert_eq!(index.normal_force_n, 1.0);
    assert_eq!(index.max_speed_mm_s, 10.0);
    assert_eq!(index.belt_width_mm, 18.0);
    assert_eq!(index.friction, 0.8);
}

#[test]
fn every_bundled_preset_loads_and_solves() {
    assert!(BUNDLED.len() >= 5);
    for (name, _) in BUNDLED {
        let preset = Preset::bundled(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(&preset.name, name, "preset name must match its file stem");
        assert!(!preset.description.is_empty(), "{name} has no description");
        let speeds: Vec<f64> = preset
            .layout
            .rings
            .iter()
            .enumerate()
            .map(|(i, r)| r.max_speed_mm_s * [1.0, -0.6, 0.3, -0.8][i % 4])
            .collect();
        let samples = preset.layout.samples(&speeds);
        let answer = solve_dissipation(&samples, &SolverSettings::default());
        assert!(answer.converged, "{name}");
        assert!(
            answer.residual_torque_rel < 1e-6,
            "{name}: {}",
            answer.residual_torque_rel
        );
        assert!(answer.omega_rad_s.length() > 0.0, "{name}");
        let paper = solve_paper(&samples, &SolverSettings::default());
        // With a free spin the paper's fixed points form a continuum; it may drift along it.
        assert!(paper.converged || answer.underdetermined, "{name}");
    }
}

#[test]
fn every_file_in_presets_is_bundled() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/presets");
    let mut stems: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    stems.sort();
    let bundled: Vec<String> = BUNDLED.iter().map(|(n, _)| n.to_string()).collect();
    assert!(!stems.is_empty());
    assert_eq!(
        stems, bundled,
        "src/preset/bundled.rs must list every file in presets/"
    );
    for stem in &stems {
        let from_file = Preset::load(std::path::Path::new(&format!("{dir}/{stem}.toml"))).unwrap();
        assert_eq!(from_file.layout, Preset::bundled(stem).unwrap().layout);
    }
}

/// (what to replace in VALID, replacement, strings the message must contain).
const INVALID: &[(&str, &str, &[&str])] = &[
    (
        "radius_mm = 30.0",
        "radius_mm = -1.0",
        &["object.radius_mm", "> 0", "-1"],
    ),
    (
        "radius_mm = 30.0",
        "radius_mm = 0",
        &["object.radius_mm", "> 0"],
    ),
    (
        "radius_mm = 30.0",
        "radius_mm = nan",
        &["object.radius_mm", "finite", "NaN"],
    ),
    (
        "radius_mm = 30.0",
        "radius_mm = inf",
        &["object.radius_mm", "finite"],
    ),
    (
        "radius_mm = 30.0",
        "radius_mm = \"big\"",
        &["object.radius_mm", "expected a number", "string"],
    ),
    ("radius_mm = 30.0", "", &["object.radius_mm", "missing"]),
    (
        "radius_mm = 30.0",
        "radius_mm = 30.0\nhalf_extents_mm = [1.0, 1.0, 1.0]",
        &["object.half_extents_mm", "sphere"],
    ),
    (
        "shape = \"sphere\"",
        "shape = \"torus\"",
        &["object.shape", "torus", "sphere, box, cylinder, ellipsoid"],
    ),
    (
        "shape = \"sphere\"\nradius_mm = 30.0",
        "shape = \"box\"\nhalf_extents_mm = [1.0, 0.0, 1.0]",
        &["object.half_extents_mm", "> 0"],
    ),
    (
        "shape = \"sphere\"\nradius_mm = 30.0",
        "shape = \"box\"\nhalf_extents_mm = [1.0, 1.0]",
        &["object.half_extents_mm", "[x, y, z]"],
    ),
    (
        "shape = \"sphere\"\nradius_mm = 30.0",
        "shape = \"cylinder\"\nradius_mm = 10.0",
        &["object.half_length_mm", "missing"],
    ),
    (
        "equilibrium = \"dissipation\"",
        "equilibrium = \"magic\"",
        &["model.equilibrium", "magic", "dissipation or paper"],
    ),
    (
        "contact = \"point\"",
        "contact = \"line\"",
        &["model.contact", "line"],
    ),
    (
        "patch_samples = 5",
        "patch_samples = 0",
        &["model.patch_samples", "1..="],
    ),
    (
        "patch_samples = 5",
        "patch_samples = 2.5",
        &["model.patch_samples", "integer"],
    ),
    (
        "friction = 0.8",
        "friction = -0.2",
        &["model.friction", "> 0"],
    ),
    (
        "friction = 0.8",
        "friction = 0.8\nstiffness = 3",
        &["model.stiffness", "unknown key"],
    ),
    (
        "name = \"t\"",
        "name = \"t\"\ncolour = \"red\"",
        &["colour", "unknown key"],
    ),
    (
        "normal_force_n = 1.0",
        "normal_force_n = 0.0",
        &["rings[0] (\"thumb\").normal_force_n", "> 0"],
    ),
    (
        "max_speed_mm_s = 10.0",
        "max_speed_mm_s = -10.0",
        &["rings[0] (\"thumb\").max_speed_mm_s", "> 0"],
    ),
    (
        "belt_width_mm = 18.0",
        "belt_width_mm = 0",
        &["rings[0] (\"thumb\").belt_width_mm", "> 0"],
    ),
    (
        "tilt_deg = 30.0",
        "tilt_deg = nan",
        &["rings[0] (\"thumb\").tilt_deg", "finite"],
    ),
    (
        "tilt_deg = 30.0",
        "tilt = 30.0",
        &["rings[0] (\"thumb\").tilt", "unknown key", "tilt_deg"],
    ),
    (
        "direction = [1.0, 0.0, 0.2]",
        "direction = [0.0, 0.0, 0.0]",
        &["rings[0] (\"thumb\").direction", "zero vector"],
    ),
    (
        "direction = [1.0, 0.0, 0.2]",
        "direction = [1.0, \"a\", 0.2]",
        &["rings[0] (\"thumb\").direction", "expected a number"],
    ),
    (
        "direction = [1.0, 0.0, 0.2]",
        "",
        &["rings[0] (\"thumb\").direction", "missing"],
    ),
    (
        "finger_axis = [0.0, 0.0, 1.0]\ntilt_deg",
        "finger_axis = [0.0, 0.0, 0.0]\ntilt_deg",
        &["rings[0] (\"thumb\").finger_axis", "zero vector"],
    ),
    (
        "direction = [1.0, 0.0, 0.2]",
        "direction = [0.0, 0.0, 2.0]",
        &[
            "rings[0] (\"thumb\").finger_axis",
            "parallel to the contact normal",
        ],
    ),
    (
        "direction = [-1.0, 0.0, 0.2]",
        "direction = [0.0, 0.0, -1.0]",
        &["rings[1] (\"index\").finger_axis", "parallel"],
    ),
    ("[object]", "[objekt]", &["objekt", "unknown key"]),
    (
        "[[rings]]\nlabel = \"index\"",
        "[[ringz]]\nlabel = \"index\"",
        &["ringz", "unknown key"],
    ),
    (
        "radius_mm = 30.0",
        "radius_mm = 30.0 30",
        &["case.toml:6:", "TOML syntax error"],
    ),
    (
        "label = \"index\"",
        "label = \"thumb\"",
        &["rings[1] (\"thumb\").label", "duplicate"],
    ),
];

/// Invalid `[sweep]` / `[coverage]` tables appended to VALID, and what the message names.
const INVALID_SWEEP: &[(&str, &[&str])] = &[
    (
        "[sweep]\nspeed_samples = 0",
        &["sweep.speed_samples", "1..="],
    ),
    ("[sweep]\nseed = -1", &["sweep.seed"]),
    ("[sweep]\nsamples = 5", &["sweep.samples", "unknown key"]),
    (
        "[sweep]\ntilt_deg = { from = 0.0, to = 90.0 }",
        &["sweep.tilt_deg.steps", "missing"],
    ),
    (
        "[sweep]\ntilt_deg = { from = 0.0, to = 90.0, steps = 0 }",
        &["sweep.tilt_deg.steps"],
    ),
    (
        "[sweep]\ntilt_deg = 30.0",
        &["sweep.tilt_deg", "expected a table"],
    ),
    (
        "[sweep]\ntilt_deg = { from = 0, to = 9, steps = 2 }\n[sweep.ring_tilt_deg]\nthumb = { from = 0, to = 9, steps = 2 }",
        &["ring_tilt_deg", "not both"],
    ),
    (
        "[sweep.ring_tilt_deg]\npinky = { from = 0, to = 9, steps = 2 }",
        &[
            "sweep.ring_tilt_deg.pinky",
            "no ring labelled",
            "thumb, index",
        ],
    ),
    (
        "[sweep.directions]\nthumb = { cone_deg = 10.0 }",
        &["sweep.directions.thumb.variants", "missing"],
    ),
    (
        "[sweep.directions]\nthumb = { cone_deg = 100.0, variants = 3 }",
        &["sweep.directions.thumb.cone_deg", "90"],
    ),
    (
        "[sweep.directions]\nthumb = { cone_deg = 5.0, variants = 3, alternatives = [[1, 0, 0]] }",
        &["sweep.directions.thumb", "either"],
    ),
    (
        "[sweep.directions]\nthumb = { alternatives = [] }",
        &["sweep.directions.thumb.alternatives", "non-empty"],
    ),
    (
        "[sweep.directions]\nthumb = { alternatives = [[0, 0, 0]] }",
        &["alternatives[0]", "zero vector"],
    ),
    (
        "[coverage]\nnside = 12",
        &["coverage.nside", "power of two"],
    ),
    ("[coverage]\nnside = 1024", &["coverage.nside", "1..=256"]),
    ("[coverage]\ntarget_nside = 0", &["coverage.target_nside"]),
    (
        "[coverage]\nstall_rel = 2.0",
        &["coverage.stall_rel", "below 1"],
    ),
    (
        "[coverage]\nresolution = 3",
        &["coverage.resolution", "unknown key"],
    ),
];

#[test]
fn every_invalid_sweep_table_names_the_key() {
    for (table, expected) in INVALID_SWEEP {
        let message = error_of(&format!("{VALID}\n{table}\n"));
        assert!(message.starts_with("case.toml"), "{message}");
        assert!(
            !message.contains('\n'),
            "message is not one line: `{message}`"
        );
        for part in *expected {
            assert!(message.contains(part), "`{message}` lacks `{part}`");
        }
    }
}

#[test]
fn sweep_tables_enumerate_setups() {
    let text = format!(
        "{VALID}\n[sweep]\nseed = 4\nspeed_samples = 100\n[sweep.ring_tilt_deg]\nthumb = {{ from = 0, to = 90, steps = 4 }}\n[sweep.directions]\nindex = {{ cone_deg = 10.0, variants = 3 }}\n"
    );
    let preset = load(&text).unwrap();
    let space = ringsweep::sweep::setup::SetupSpace::new(&preset.sweep_spec()).unwrap();
    assert_eq!(space.count(), 12);
    let nominal = preset.layout.rings[1].direction;
    for index in 0..12 {
        let setup = space.setup(index).unwrap();
        assert_eq!(
            setup.tilt_deg[0],
            [0.0, 30.0, 60.0, 90.0][(index / 3) as usize]
        );
        assert_eq!(setup.tilt_deg[1], 30.0, "the index ring keeps its own tilt");
        let angle = setup.directions[1].angle_between(nominal).to_degrees();
        assert!(
            angle <= 10.0 + 1e-9,
            "variant {index} is {angle} deg from nominal"
        );
        assert_eq!(
            setup.directions[1] == nominal,
            index % 3 == 0,
            "variant 0 is the nominal direction"
        );
    }
    // Same seed, same setups.
    let again =
        ringsweep::sweep::setup::SetupSpace::new(&load(&text).unwrap().sweep_spec()).unwrap();
    assert_eq!(again.setup(5).unwrap(), space.setup(5).unwrap());
}

#[test]
fn every_invalid_input_names_the_file_and_the_key() {
    for (from, to, expected) in INVALID {
        assert!(
            VALID.contains(from),
            "test case replaces missing text `{from}`"
        );
        let text = VALID.replacen(from, to, 1);
        let message = error_of(&text);
        assert!(
            message.starts_with("case.toml"),
            "no file name in `{message}`"
        );
        assert!(
            !message.contains('\n'),
            "message is not one line: `{message}`"
        );
        for part in *expected {
            assert!(message.contains(part), "`{message}` lacks `{part}`");
        }
    }
}

#[test]
fn no_rings_and_no_object_are_errors() {
    let no_rings = VALID.split("[[rings]]").next().unwrap();
    let message = error_of(no_rings);
    assert!(
        message.contains("rings") && message.contains("no rings"),
        "{message}"
    );
    let no_object = VALID.replace("[object]\nshape = \"sphere\"\nradius_mm = 30.0\n", "");
    let message = error_of(&no_object);
    assert!(
        message.contains("object") && message.contains("missing"),
        "{message}"
    );
}

#[test]
fn a_missing_file_names_its_path_and_an_unknown_name_lists_the_bundled_ones() {
    let message = Preset::resolve("no/such/preset.toml")
        .unwrap_err()
        .to_string();
    assert!(message.contains("no/such/preset.toml"), "{message}");
    let message = Preset::resolve("no-such-preset").unwrap_err().to_string();
    assert!(
        message.contains("no-such-preset") && message.contains("three-rings-sphere"),
        "{message}"
    );
}

/// Number of random and mutated texts the fuzz test feeds the loader.
const FUZZ_CASES: usize = 20_000;

#[test]
fn random_and_mutated_toml_never_panics() {
    let mut rng = SplitMix64::new(99);
    let pieces = [
        "[",
        "]",
        "[[rings]]",
        "=",
        "\"",
        "1e400",
        "-0",
        "nan",
        "inf",
        "[1,2]",
        "[1,2,3]",
        "shape",
        "radius_mm",
        "\n",
        "direction",
        "{}",
        "true",
        "0x1F",
        "\"box\"",
        "#",
        ".",
        "half_extents_mm = [0, 0, 0]",
        "finger_axis = [1, 0, 0]",
        "tilt_deg = 1e308",
        "patch_samples = 99999999999",
        "contact = \"patch\"",
        "\u{1F600}",
        "\\u0000",
    ];
    let mut loaded = 0;
    for case in 0..FUZZ_CASES {
        let mut text: Vec<char> = VALID.chars().collect();
        let edits = 1 + rng.below(6);
        for _ in 0..edits {
            let at = rng.below(text.len() + 1);
            match rng.below(4) {
                0 if !text.is_empty() => {
                    let end = (at + rng.below(12)).min(text.len());
                    text.drain(at.min(end)..end);
                }
                1 => {
                    let piece = pieces[rng.below(pieces.len())];
                    for (i, c) in piece.chars().enumerate() {
                        text.insert((at + i).min(text.len()), c);
                    }
                }
                2 if !text.is_empty() => {
                    let i = at.min(text.len() - 1);
                    text[i] = char::from(32 + rng.below(95) as u8);
                }
                _ => {
                    // Entirely random bytes now and then.
                    if case % 10 == 0 {
                        text = (0..rng.below(200))
                            .map(|_| char::from(rng.below(128) as u8))
                            .collect();
                    }
                }
            }
        }
        let text: String = text.into_iter().collect();
        match load(&text) {
            Ok(preset) => {
                loaded += 1;
                // Whatever loads must solve without panicking.
                let speeds = vec![5.0; preset.layout.rings.len()];
                let answer =
                    solve_dissipation(&preset.layout.samples(&speeds), &SolverSettings::default());
                assert!(
                    answer.omega_rad_s.is_finite(),
                    "non-finite answer for:\n{text}"
                );
            }
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
    // The mutations must leave some texts valid, or the solve branch is never exercised.
    assert!(
        loaded > 100,
        "only {loaded} of {FUZZ_CASES} mutated presets loaded"
    );
}

#[test]
fn a_ring_can_say_the_belt_speed_the_explorer_starts_at_within_its_limit() {
    let with_speed = VALID.replace(
        "belt_width_mm = 18.0\n",
        "belt_width_mm = 18.0\nspeed_mm_s = -7.5\n",
    );
    let preset = load(&with_speed).unwrap();
    assert_eq!(preset.start_speeds_mm_s, vec![Some(-7.5), None]);
    let too_fast = VALID.replace(
        "belt_width_mm = 18.0\n",
        "belt_width_mm = 18.0\nspeed_mm_s = 12.0\n",
    );
    let error = error_of(&too_fast);
    assert!(
        error.contains("case.toml") && error.contains("speed_mm_s") && error.contains("thumb"),
        "{error}"
    );
}

#[test]
fn grasp_limits_default_and_are_checked() {
    let preset = load(VALID).unwrap();
    assert_eq!(preset.grasp, ringsweep::model::GraspLimits::default());
    let set = format!("{VALID}\n[grasp]\nedge_margin_mm = 4.5\nmax_normal_angle_deg = 40\n");
    let preset = load(&set).unwrap();
    assert_eq!(preset.grasp.edge_margin_mm, 4.5);
    assert_eq!(preset.grasp.max_normal_angle_deg, 40.0);
    for (bad, key) in [
        ("edge_margin_mm = -1.0", "edge_margin_mm"),
        ("max_normal_angle_deg = 95.0", "max_normal_angle_deg"),
        ("max_normal_angle_deg = 0.0", "max_normal_angle_deg"),
        ("margin = 1.0", "margin"),
    ] {
        let error = error_of(&format!("{VALID}\n[grasp]\n{bad}\n"));
        assert!(
            error.contains("case.toml") && error.contains(key),
            "{bad}: {error}"
        );
    }
}
