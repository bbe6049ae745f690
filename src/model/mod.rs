//! The motion model (MODEL.md §1–3) in f64: geometry and the equilibrium solvers. This is
//! the CPU reference; nothing here knows about sweeps, GPUs or user interfaces.

pub mod equilibrium;
pub mod grasp;
pub mod layout;
pub mod linalg;
pub mod mesh;
pub mod min_power;
pub mod minimiser_set;
pub mod ring;
pub mod shape;
pub mod twist;

use glam::DVec3;

pub use equilibrium::{Equilibrium, EquilibriumModel, SolverSettings};
pub use grasp::{GraspLimits, GraspProblem, RingGrasp};
pub use layout::{ContactSample, Layout, LayoutError};
pub use mesh::{Mesh, MeshError, MeshSource};
pub use minimiser_set::{Ambiguity, SetEnd};
pub use ring::{ContactModel, RingGeometry, RingGeometryError, RingSpec};
pub use shape::{Shape, SurfaceHit};
pub use twist::{Motion, TwistEquilibrium};

/// Formats a vector as `[x, y, z]` with short numbers.
pub fn fmt_vec(v: DVec3) -> String {
    format!("[{}, {}, {}]", short(v.x), short(v.y), short(v.z))
}

fn short(x: f64) -> String {
    let s = format!("{x:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_owned()
    } else {
        s.to_owned()
    }
}
