//! The motion model (MODEL.md §1–3) in f64: geometry and the equilibrium solvers. This is
//! the CPU reference; nothing here knows about sweeps, GPUs or user interfaces.

pub mod equilibrium;
pub mod layout;
pub mod linalg;
pub mod minimiser_set;
pub mod ring;
pub mod shape;
pub mod twist;

pub use equilibrium::{Equilibrium, EquilibriumModel, SolverSettings};
pub use layout::{ContactSample, Layout, LayoutError};
pub use minimiser_set::{Ambiguity, SetEnd};
pub use ring::{ContactModel, RingGeometry, RingSpec};
pub use shape::{Shape, SurfaceHit};
pub use twist::{Motion, TwistEquilibrium};
