//! Helpers shared by the integration tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use ringsweep::engine::{Backend, BackendChoice};

/// The GPU backend, or `None` with a loud line when no adapter opens and
/// RINGSWEEP_ALLOW_NO_GPU=1 is set; without that variable a missing adapter fails the
/// test (CI installs lavapipe, so GPU tests must really run there).
pub fn gpu_backend() -> Option<Backend> {
    match Backend::open(BackendChoice::Gpu) {
        Ok((backend, _)) => {
            eprintln!("GPU tests run on: {}", backend.adapter());
            Some(backend)
        }
        Err(error) => {
            if std::env::var("RINGSWEEP_ALLOW_NO_GPU").as_deref() == Ok("1") {
                eprintln!(
                    "!!!! SKIPPING GPU TEST: no adapter ({error}) and RINGSWEEP_ALLOW_NO_GPU=1 !!!!"
                );
                None
            } else {
                panic!(
                    "no GPU adapter: {error} (install mesa-vulkan-drivers, or set RINGSWEEP_ALLOW_NO_GPU=1 to skip loudly)"
                );
            }
        }
    }
}

/// The CPU twin backend.
pub fn cpu_backend() -> Backend {
    Backend::open(BackendChoice::Cpu).unwrap().0
}
