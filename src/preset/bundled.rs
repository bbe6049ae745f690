//! Presets compiled into the binary, so `ringsweep solve NAME` works from any directory.
//! Keep in sync with `presets/` (a test checks that every file there is listed).

/// (name, TOML text) of every bundled preset, sorted by name.
pub const BUNDLED: &[(&str, &str)] = &[
    (
        "cube-precision",
        include_str!("../../presets/cube-precision.toml"),
    ),
    (
        "cube-three-rings",
        include_str!("../../presets/cube-three-rings.toml"),
    ),
    (
        "lettered-sphere",
        include_str!("../../presets/lettered-sphere.toml"),
    ),
    (
        "octahedron-three-rings",
        include_str!("../../presets/octahedron-three-rings.toml"),
    ),
    (
        "pinch-sphere",
        include_str!("../../presets/pinch-sphere.toml"),
    ),
    ("stress-1e7", include_str!("../../presets/stress-1e7.toml")),
    ("stress-1e8", include_str!("../../presets/stress-1e8.toml")),
    (
        "study-2-rings",
        include_str!("../../presets/study-2-rings.toml"),
    ),
    (
        "study-3-rings",
        include_str!("../../presets/study-3-rings.toml"),
    ),
    (
        "study-4-rings",
        include_str!("../../presets/study-4-rings.toml"),
    ),
    (
        "three-rings-sphere",
        include_str!("../../presets/three-rings-sphere.toml"),
    ),
    (
        "three-rings-tilt-sweep",
        include_str!("../../presets/three-rings-tilt-sweep.toml"),
    ),
    ("tube-power", include_str!("../../presets/tube-power.toml")),
    (
        "tube-translate",
        include_str!("../../presets/tube-translate.toml"),
    ),
    (
        "two-rings-orthogonal",
        include_str!("../../presets/two-rings-orthogonal.toml"),
    ),
    (
        "two-rings-point",
        include_str!("../../presets/two-rings-point.toml"),
    ),
    (
        "two-rings-sphere",
        include_str!("../../presets/two-rings-sphere.toml"),
    ),
    (
        "two-rings-tilt-sweep",
        include_str!("../../presets/two-rings-tilt-sweep.toml"),
    ),
    ("wedge-pie", include_str!("../../presets/wedge-pie.toml")),
];

/// The text of the bundled preset `name`.
pub fn bundled_text(name: &str) -> Option<&'static str> {
    BUNDLED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}
