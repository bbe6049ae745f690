//! The wgpu side: a headless context, the kernels and the buffer plumbing of a sweep.
//! Only this module (and the renderer) touches wgpu.

pub mod context;
pub mod detour;
pub mod shaders;
pub mod sweep;

pub use context::{GpuContext, GpuError};
