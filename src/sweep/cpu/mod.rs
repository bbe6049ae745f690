//! The CPU twins of the WGSL kernels, one file per shader (`shaders/<name>.wgsl` ↔
//! `cpu/<name>.rs`), step for step in f32 as the shaders compute: what the GPU is checked
//! against, and the CPU backend ([`batch`]) when no adapter opens. The f64 reference they
//! are themselves checked against is `crate::model`.

pub mod batch;
pub mod cover;
pub mod detour;
pub mod gap;
pub mod metrics;
pub mod pairs;
pub mod refine;
pub mod select;
pub mod solve;
