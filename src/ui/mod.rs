//! The explorer: egui views of a preset (3D scene, coverage sphere, equal-area map, metric
//! plots, presets side by side) and the controls around them. The same code draws the
//! desktop window (`ringsweep gui`), the headless PNGs (`ringsweep render`) and the
//! snapshot tests.

pub mod camera;
pub mod controls;
pub mod coverage;
pub mod cpu_render;
pub mod draw;
pub mod figures;
pub mod files;
pub mod headless;
pub mod jobs;
pub mod plots;
pub mod scene;
pub mod solid;
pub mod state;
pub mod window;

mod app;
mod export;
mod top_bar;
mod views;

pub use app::Explorer;
pub use export::export_results;
pub use views::{energy_range, view_ui};

use std::sync::Arc;

use egui::{Align2, Color32, Rect, Ui};

use crate::chart::ColourMap;
use crate::engine::own_setup_preset;
use crate::preset::Preset;
use crate::sweep::schedule::SetupResult;
use coverage::{SphereData, map_max, map_ui, sphere_ui};
use jobs::{JobEvent, OneShot, SharedBackend, SweepJob, start_sweep};
pub use state::ExplorerError;
use state::{ComparePane, SweepState, ViewState};

/// The main views.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// The object, rings and resulting motion in 3D.
    Scene,
    /// The axis-coverage sphere.
    Coverage,
    /// The equal-area map of the same data.
    Map,
    /// Scene, sphere, map and plots together.
    Dashboard,
    /// Metrics against tilt.
    Plots,
    /// Twist mode: the map of translation directions.
    Translation,
    /// Detour costs of turns the layout cannot make directly.
    Detours,
    /// The least frictional energy per radian about each axis.
    Energy,
    /// Presets side by side.
    Compare,
}

impl View {
    /// Every view, in tab order.
    pub const ALL: [View; 9] = [
        View::Dashboard,
        View::Scene,
        View::Coverage,
        View::Map,
        View::Plots,
        View::Detours,
        View::Energy,
        View::Translation,
        View::Compare,
    ];

    /// The name used on the command line (`--view`) and in file names.
    pub fn name(self) -> &'static str {
        match self {
            View::Scene => "scene",
            View::Coverage => "coverage",
            View::Map => "map",
            View::Dashboard => "dashboard",
            View::Plots => "plots",
            View::Translation => "translation",
            View::Detours => "detours",
            View::Energy => "energy",
            View::Compare => "compare",
        }
    }

    /// The view an explorer opens on when none is asked for: Compare for two or more
    /// presets, else the Dashboard.
    pub fn first_for(presets: usize) -> Self {
        if presets > 1 {
            View::Compare
        } else {
            View::Dashboard
        }
    }

    /// Parses a `--view` name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.name() == name)
    }

    fn tab_label(self) -> &'static str {
        match self {
            View::Scene => "Scene",
            View::Coverage => "Coverage sphere",
            View::Map => "Map",
            View::Dashboard => "Dashboard",
            View::Plots => "Tilt plots",
            View::Translation => "Translation",
            View::Detours => "Detours",
            View::Energy => "Energy",
            View::Compare => "Compare",
        }
    }

    /// What the view shows (its tab's tooltip).
    fn explanation(self) -> &'static str {
        match self {
            View::Scene => {
                "The object, each ring on its finger, the belt velocities and the resulting ω; drag to orbit, drag a contact dot to move its ring"
            }
            View::Coverage => {
                "The sphere of rotation axes: the largest |ω| the layout reaches about each axis (grey: not reached)"
            }
            View::Map => {
                "The same on an equal-area map; click an axis to command its fastest belt speeds"
            }
            View::Dashboard => {
                "Scene, coverage sphere and the map (or the tilt plots of a tilt sweep) together"
            }
            View::Plots => {
                "Every metric against ring tilt, one dot per setup; click a dot to select its setup"
            }
            View::Translation => {
                "Twist mode: the translation directions the layout reaches and how fast"
            }
            View::Detours => {
                "What turns the layout cannot make directly cost as detours; click an axis to plan a turn"
            }
            View::Energy => "The least frictional energy per radian about each axis (MODEL.md §8)",
            View::Compare => {
                "Presets side by side: their coverage spheres and one table of metrics with differences"
            }
        }
    }
}

/// Sweeps keep the coverage maps of at most this many setups (about 50 kB each at nside 32);
/// later setups keep their metrics only.
pub const MAX_SETUP_MAPS: usize = 2048;

/// What an explorer starts with: its presets (the first is explored; two or more, or the
/// compare view, fill the comparison), the view, belt speeds, and whether to sweep.
#[derive(Clone, Debug)]
pub struct Startup {
    /// Presets, at least one.
    pub presets: Vec<Preset>,
    /// The view shown first.
    pub view: View,
    /// Start the first preset's sweep at once.
    pub sweep: bool,
    /// Belt speeds (mm/s) for the first preset, already checked against it.
    pub speeds_mm_s: Option<Vec<f64>>,
}
/// Text sizes for legible figures: nothing below 12 points.
pub fn apply_style(ctx: &egui::Context) {
    use egui::{FontFamily, FontId, TextStyle};
    ctx.global_style_mut(|style| {
        style.visuals = egui::Visuals::light();
        style.text_styles = [
            (
                TextStyle::Small,
                FontId::new(12.0, FontFamily::Proportional),
            ),
            (TextStyle::Body, FontId::new(14.0, FontFamily::Proportional)),
            (
                TextStyle::Button,
                FontId::new(14.0, FontFamily::Proportional),
            ),
            (
                TextStyle::Heading,
                FontId::new(18.0, FontFamily::Proportional),
            ),
            (
                TextStyle::Monospace,
                FontId::new(13.0, FontFamily::Monospace),
            ),
        ]
        .into();
        style.animation_time = 0.0;
    });
}

#[cfg(test)]
mod tests {
    use super::View;

    #[test]
    fn two_or_more_presets_open_on_compare() {
        assert_eq!(View::first_for(1), View::Dashboard);
        assert_eq!(View::first_for(2), View::Compare);
        assert_eq!(View::first_for(3), View::Compare);
    }
}
