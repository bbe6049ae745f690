//! ringsweep: the motion model of Roller Rings active-surface hands (see `docs/model.md`),
//! presets, sweeps of ring tilts, contact points and belt speed ratios, and their results.

pub mod engine;
pub mod figure;
pub mod gpu;
pub mod hash;
pub mod model;
pub mod preset;
pub mod rng;
pub mod sweep;
pub mod ui;
