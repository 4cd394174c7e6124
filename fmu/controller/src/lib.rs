//! Two-layer optimisation-based quadcopter controller (Nguyen, Prodan, Lefèvre), restated in
//! `docs/design.md`: an offline flat B-spline reference (§4), an attitude MPC on the linearised
//! translation dynamics (§5), a CTC-MPC torque layer (§6), an offset-free variant with a
//! disturbance observer, and PID / LQR / geometric SE(3) baselines (§8), and
//! input-delay compensation for masters that apply each command a sample late (`delay`, e.g.
//! Jacobi). This crate knows nothing of FMI.

pub mod baselines;
pub mod build;
pub mod controller;
pub mod ctc;
pub mod delay;
pub mod mpc;
pub mod predict;
pub mod reference;
pub mod riccati;
pub mod tuning;

pub use baselines::{Lqr, Pid, PidGains, Se3, Se3Gains};
pub use controller::{
    Controller, ControllerError, ControllerKind, Diagnostics, LayerStats, SolveStatus,
};
pub use delay::{DelayCompensated, MAX_INPUT_DELAY};
pub use reference::{RefSample, Reference, ReferenceConfig, ReferenceError};
pub use tuning::{AttitudeTuning, TorqueTuning, Tuning, TuningKind};
