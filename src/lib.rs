//! ringsweep: the motion model of Roller Rings active-surface hands (see `docs/model.md`),
//! presets, sweeps of ring tilts, contact points and belt speed ratios, and their results.

pub mod chart;
pub mod engine;
pub mod gpu;
pub mod hash;
pub mod healpix;
pub mod model;
pub mod output;
pub mod preset;
pub mod result_folder;
pub mod rng;
pub mod sweep;
pub mod ui;

/// `error` and its sources on one line, "outer: inner: …" (each error's own text once),
/// for messages shown where no error-chain printer runs (the window, sink errors).
pub fn error_chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(inner) = source {
        text.push_str(": ");
        text.push_str(&inner.to_string());
        source = inner.source();
    }
    text
}
