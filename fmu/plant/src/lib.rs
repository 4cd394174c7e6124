//! Quadcopter truth model (SPEC §2-3): 6-DOF rigid body, plus-configuration rotors with a
//! speed clamp, per-axis quadratic drag on the air-relative velocity, and wind models.
//! This crate knows nothing of FMI; `quad-plant-fmu` wraps it.
//!
//! Frames: North-East-Up inertial frame, `R = Rz(psi) Ry(theta) Rx(phi)` (SPEC §1).

pub mod kinematics;
pub mod params;
pub mod plant;
pub mod rotors;
pub mod wind;

pub use params::{ParamError, QuadParams};
pub use plant::{Applied, Plant, PlantError, State};
pub use rotors::Wrench;
pub use wind::{Wind, WindModel};
