//! What a sweep is: setups (ring tilts × contact points), speed sampling, the coverage
//! grid, results and metrics, and the CPU twins of the GPU kernels (`cpu`, one file per
//! shader). No wgpu here.

pub mod config;
pub mod cover;
pub mod coverage;
pub mod cpu;
pub mod detour;
pub mod inverse;
pub mod kernel_types;
pub mod orientations;
pub mod refine;
pub mod schedule;
pub mod setup;
pub mod speed_grid;
