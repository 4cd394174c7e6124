//! The quadcopter vocabulary (docs/design.md §1-2) that the truth plant and the controllers
//! share: the state, the physical parameters, the wrench and the rotor mixer, the attitude
//! kinematics, the equations of motion, the Table 1 bounds and the paper's printed figures.
//! Knows nothing of FMI, of the truth plant's wind and integrator, or of any controller.
//!
//! Frames: North-East-Up inertial frame, `R = Rz(psi) Ry(theta) Rx(phi)` (docs/design.md §1).

pub mod bounds;
pub mod dynamics;
pub mod fields;
pub mod kinematics;
pub mod mixer;
pub mod params;
pub mod state;

/// The paper's printed figures and the study protocol, generated from `data/paper.toml`.
#[allow(clippy::excessive_precision, clippy::unreadable_literal)]
pub mod paper {
    include!(concat!(env!("OUT_DIR"), "/paper.rs"));
}

pub use bounds::Bounds;
pub use fields::{Field, Fields};
pub use mixer::Wrench;
pub use params::{ParamError, QuadParams};
pub use state::{Implausible, NonFinite, State};
