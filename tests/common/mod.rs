//! Helpers shared by the integration tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use glam::DVec3;
use ringsweep::engine::{Backend, BackendChoice};
use ringsweep::model::{RingSpec, Shape};
use ringsweep::rng::SplitMix64;

/// A ring with the paper's belt and unit force.
pub fn ring(direction: DVec3, finger_axis: DVec3, tilt_deg: f64) -> RingSpec {
    RingSpec {
        direction,
        finger_axis,
        tilt_deg,
        normal_force_n: 1.0,
        friction: 0.8,
        belt_width_mm: 18.0,
        max_speed_mm_s: 10.0,
    }
}

/// A random shape of every kind, 10–80 mm.
pub fn random_shape(rng: &mut SplitMix64) -> Shape {
    let extents = |rng: &mut SplitMix64| {
        DVec3::new(
            rng.range(10.0, 40.0),
            rng.range(10.0, 40.0),
            rng.range(10.0, 40.0),
        )
    };
    match rng.below(4) {
        0 => Shape::Sphere {
            radius_mm: rng.range(10.0, 50.0),
        },
        1 => Shape::Box {
            half_extents_mm: extents(rng),
        },
        2 => Shape::Cylinder {
            radius_mm: rng.range(10.0, 30.0),
            half_length_mm: rng.range(20.0, 80.0),
        },
        _ => Shape::Ellipsoid {
            half_extents_mm: extents(rng),
        },
    }
}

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
