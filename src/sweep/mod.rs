//! What a sweep is: setups (ring tilts × contact points), speed sampling, the coverage
//! grid, results and metrics, and the CPU twins of the GPU kernels. No wgpu here.

pub mod config;
pub mod cover;
pub mod coverage;
pub mod detour;
pub mod inverse;
pub mod kernel_types;
pub mod plan;
pub mod refine;
pub mod setup;
pub mod solve;
pub mod speed_grid;
