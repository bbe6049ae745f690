//! Presets compiled into the binary, so `ringsweep solve NAME` works from any directory.
//! Keep in sync with `presets/` (a test checks that every file there is listed).

/// (name, TOML text) of every bundled preset, sorted by name.
pub const BUNDLED: &[(&str, &str)] = &[
    (
        "cube-precision",
        include_str!("../../presets/cube-precision.toml"),
    ),
    (
        "pinch-sphere",
        include_str!("../../presets/pinch-sphere.toml"),
    ),
    (
        "three-rings-sphere",
        include_str!("../../presets/three-rings-sphere.toml"),
    ),
    ("tube-power", include_str!("../../presets/tube-power.toml")),
    (
        "two-rings-sphere",
        include_str!("../../presets/two-rings-sphere.toml"),
    ),
];

/// The text of the bundled preset `name`.
pub fn bundled_text(name: &str) -> Option<&'static str> {
    BUNDLED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}
