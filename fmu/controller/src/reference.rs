//! Offline flat reference (SPEC §4): a clamped B-spline per axis through the waypoints,
//! fully at rest at both ends, and the flatness map to `(T, eta)` with exact derivatives.
//!
//! API contract (implemented by the reference work; see issue 2 item 2).

use quad_plant::QuadParams;
use serde::{Deserialize, Serialize};

/// Bounds the spline problem may be asked to respect (linear in the control points: they act
/// on the spline's derivatives on a dense grid). `None` fields are not constrained.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DerivativeLimits {
    /// Per-axis bound on the horizontal acceleration (m/s^2).
    pub acc_xy: Option<f64>,
    /// Per-axis bound on the horizontal jerk (m/s^3).
    pub jerk_xy: Option<f64>,
    /// Per-axis bound on the horizontal snap (m/s^4).
    pub snap_xy: Option<f64>,
    /// Per-axis bound on the horizontal crackle (m/s^5).
    pub crackle_xy: Option<f64>,
    /// Bound on the vertical acceleration (m/s^2).
    pub acc_z: Option<f64>,
    /// Bound on the vertical jerk (m/s^3).
    pub jerk_z: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceConfig {
    /// Waypoints `[x, y, z]` (m), North-East-Up.
    pub waypoints: Vec<[f64; 3]>,
    /// Their times (s), strictly increasing; the first is the start of the trajectory.
    pub times: Vec<f64>,
    /// Spline degree (SPEC: 5).
    pub degree: usize,
    /// Control points per axis.
    pub n_ctrl: usize,
    /// Constant yaw reference (rad).
    pub psi: f64,
    pub limits: DerivativeLimits,
}

impl Default for ReferenceConfig {
    /// SPEC §4 waypoints and times, degree 5, 20 control points, `psi_ref = 0`.
    fn default() -> Self {
        Self {
            waypoints: vec![
                [0.0, 0.0, 5.0],
                [0.4, 0.9, 6.0],
                [1.4, 1.2, 6.5],
                [2.0, 0.8, 5.7],
                [1.5, -0.5, 5.0],
            ],
            times: vec![0.0, 3.0, 5.5, 7.0, 10.0],
            degree: 5,
            n_ctrl: 20,
            psi: 0.0,
            limits: DerivativeLimits::default(),
        }
    }
}

/// The reference at one time: flat outputs with derivatives and the flat states and input.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RefSample {
    pub pos: [f64; 3],
    pub vel: [f64; 3],
    pub acc: [f64; 3],
    pub jerk: [f64; 3],
    pub snap: [f64; 3],
    /// `[phi, theta, psi]` (rad) and its first two derivatives.
    pub eta: [f64; 3],
    pub eta_dot: [f64; 3],
    pub eta_ddot: [f64; 3],
    /// Flat thrust `m |a|` (N), `a = acc + g e3 - F_drag(vel)/m`.
    pub thrust: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    #[error("reference: {0}")]
    Invalid(String),
    #[error("reference: the spline problem has no solution: {0}")]
    Infeasible(String),
}

// The items below are the contract of this module, filled in by the reference work:
//
// pub struct Reference { .. }          // Clone + Send + Sync
// impl Reference {
//     pub fn new(cfg: &ReferenceConfig, model: &QuadParams) -> Result<Self, ReferenceError>;
//     pub fn t_start(&self) -> f64;
//     pub fn t_end(&self) -> f64;
//     /// Clamped to [t_start, t_end]: before the start and after the end it holds the end
//     /// point at rest.
//     pub fn sample(&self, t: f64) -> RefSample;
//     /// Peak values and per-step changes against every Table 1 bound at sample period dt.
//     pub fn bound_report(&self, dt: f64) -> BoundReport;
// }
// /// Flatness map (SPEC §4): a = acc + g e3 - F_drag(vel)/m - d_hat; T = m|a|; angles from zb, psi.
// pub fn flat_thrust_angles(model: &QuadParams, acc: [f64; 3], vel: [f64; 3], psi: f64, d_hat: [f64; 3]) -> (f64, f64, f64);
#[allow(dead_code)]
fn _contract(_: &QuadParams) {}
