//! Quadcopter truth model (docs/design.md §2-3): 6-DOF rigid body, plus-configuration rotors with a
//! speed clamp, per-axis quadratic drag on the air-relative velocity, and wind models.
//! The vocabulary (state, parameters, mixer, equations of motion) is `quad-model`'s. This crate
//! knows nothing of FMI (`quad-plant-fmu` wraps it) and nothing of the controllers.
//!
//! Frames: North-East-Up inertial frame, `R = Rz(psi) Ry(theta) Rx(phi)` (docs/design.md §1).

pub mod plant;
pub mod wind;

pub use plant::{Applied, Plant, PlantError, PlantMark};
pub use wind::{Wind, WindKind, WindMark, WindModel};
