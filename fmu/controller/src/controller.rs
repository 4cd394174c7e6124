//! The one interface every controller implements (issue 2 item 6): measurement and time in,
//! `(T, tau)` plus diagnostics out.

use quad_model::{QuadParams, State, Wrench};
use serde::{Deserialize, Serialize};

/// Which controller: the FMU's `controller` enumeration, in this order (1-based there).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ControllerKind {
    Mpc,
    MpcDob,
    Pid,
    Lqr,
    /// Geometric tracking on SE(3) (Lee, Leok, McClamroch 2010), `baselines::se3`.
    Se3,
}

impl ControllerKind {
    pub const ALL: [ControllerKind; 5] = [Self::Mpc, Self::MpcDob, Self::Pid, Self::Lqr, Self::Se3];

    pub fn name(self) -> &'static str {
        match self {
            Self::Mpc => "mpc",
            Self::MpcDob => "mpc_dob",
            Self::Pid => "pid",
            Self::Lqr => "lqr",
            Self::Se3 => "se3",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }

    /// One line on what the controller is (the FMU's enumeration item description).
    pub fn description(self) -> &'static str {
        match self {
            Self::Mpc => "two-layer MPC of the paper",
            Self::MpcDob => "two-layer MPC with a disturbance observer and re-targeted inputs",
            Self::Pid => "cascaded PID with reference feed-forward through the CTC",
            Self::Lqr => "discrete LQR on the two layers' linear models",
            Self::Se3 => "geometric SE(3) tracking controller (Lee, Leok, McClamroch 2010)",
        }
    }
}

/// Outcome of one QP solve, as reported through the diagnostics and the FMU status outputs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SolveStatus {
    /// The layer has no QP (baselines).
    #[default]
    NotApplicable,
    /// Solved to tolerance.
    Solved,
    /// Solved to the reduced tolerance; the solution was used.
    AlmostSolved,
    /// Failed or hit the iteration limit: the shifted previous plan was used.
    Failed,
}

impl SolveStatus {
    /// Integer code of the FMU status outputs: -1 n/a, 0 solved, 1 almost solved, 2 failed.
    pub fn code(self) -> i32 {
        match self {
            Self::NotApplicable => -1,
            Self::Solved => 0,
            Self::AlmostSolved => 1,
            Self::Failed => 2,
        }
    }
}

/// Per-layer figures of one control step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LayerStats {
    /// Wall time of the layer's solve (s).
    pub solve_time: f64,
    pub iterations: u32,
    pub status: SolveStatus,
    /// QPs of the layer that the fast path could not certify and Clarabel solved
    /// (docs/design.md §12.1); 0 with `QpSolver::Clarabel` too.
    #[serde(default)]
    pub fallbacks: u32,
}

/// What a control step reports besides its command.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Diagnostics {
    /// First planned angles of the attitude layer (rad); the angle targets for the baselines.
    pub phi_star: f64,
    pub theta_star: f64,
    /// Applied virtual input `tau' = eta_ddot` of the CTC (rad/s^2); the baselines report theirs too.
    pub tau_prime: [f64; 3],
    pub attitude: LayerStats,
    pub torque: LayerStats,
    /// Disturbance-acceleration estimate (m/s^2), zero for controllers without an observer.
    pub d_hat: [f64; 3],
    /// Wall time of the whole control step (s).
    pub step_time: f64,
}

impl quad_model::Fields for Diagnostics {
    /// The real diagnostics as the controller FMU names its outputs.
    const FIELDS: &'static [quad_model::Field<Diagnostics>] = &[
        quad_model::field!(
            "phi_star",
            "rad",
            "deg",
            "first planned roll of the attitude layer (angle command of the baselines)",
            phi_star
        ),
        quad_model::field!(
            "theta_star",
            "rad",
            "deg",
            "first planned pitch of the attitude layer",
            theta_star
        ),
        quad_model::field!("tau_prime", named ["phi", "theta", "psi"], "rad/s2", "deg/s2", "applied virtual input tau'", tau_prime),
        quad_model::field!(
            "att_solve_time",
            "s",
            "",
            "wall time of the attitude QP solve",
            attitude.solve_time
        ),
        quad_model::field!(
            "tq_solve_time",
            "s",
            "",
            "wall time of the torque-layer QP solves",
            torque.solve_time
        ),
        quad_model::field!(
            "step_time",
            "s",
            "",
            "wall time of the whole controller tick",
            step_time
        ),
        quad_model::field!("d_hat", named ["x", "y", "z"], "m/s2", "", "disturbance-acceleration estimate (mpc_dob)", d_hat),
    ];
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    #[error("invalid configuration: {0}")]
    Config(String),
    #[error("reference: {0}")]
    Reference(#[from] crate::reference::ReferenceError),
    #[error("parameters: {0}")]
    Params(#[from] quad_model::ParamError),
    #[error("solver setup failed in the {layer} layer: {msg}")]
    Solver { layer: &'static str, msg: String },
    #[error("saved controller state is unusable: {0}")]
    State(String),
}

/// A sampled-data controller: called once per sample period with the measurement taken at `t`,
/// returns the command applied over `[t, t + dt]` (no hidden delay).
pub trait Controller: Send {
    fn kind(&self) -> ControllerKind;

    /// One control step. Never fails: a failed solve falls back to the shifted previous plan and
    /// says so in the diagnostics. Non-finite measurements are the caller's to refuse.
    fn step(&mut self, t: f64, y: &State) -> (Wrench, Diagnostics);

    /// Back to the state right after construction (previous inputs at hover, plans cleared).
    fn reset(&mut self);

    /// Sets the thrust (N) applied before the first step, the `u_{-1}` of the thrust rate
    /// bound. At construction (and after `reset`) it is the model's hover `m g`; docs/design.md §7 starts
    /// at rest with the previous inputs at hover, and a vehicle resting in hover was held by the
    /// *plant's* `m g`, which is also the `T_{-1}` the violation count uses (study-metrics).
    /// With a mass error in the model the two differ, and under the printed thrust rate bound
    /// (0.3 N/s) the loop cannot recover from a 5 % error in `u_{-1}` (README, mass mismatch).
    /// Every controller here rate-limits its thrust, so each must take it (no default).
    fn set_previous_thrust(&mut self, thrust: f64);

    /// The dynamic state (previous inputs, shifted plans, observer), enough to continue bitwise
    /// identically after `load_state` on a controller built from the same configuration.
    fn save_state(&self) -> Vec<f64>;
    fn load_state(&mut self, s: &[f64]) -> Result<(), ControllerError>;
}

/// The model of a vehicle held at rest by `thrust` (docs/design.md §5.6): `nominal` with the mass
/// `thrust / g`, which the MPC layers and the prediction of `input_delay` take. A thrust
/// strictly inside `(t_min, t_max)` only: a vehicle whose hover is at or past a thrust bound has
/// no margin to fly in, no reference or join fits it, and the nominal model is kept (the FMU
/// says so when it initializes). The model's own hover, or a non-finite thrust, keeps it too.
pub fn model_held_by(nominal: &QuadParams, thrust: f64, t_min: f64, t_max: f64) -> QuadParams {
    let mut model = *nominal;
    if t_min < thrust && thrust < t_max && thrust != nominal.hover_thrust() {
        model.m = thrust / nominal.g;
    }
    model
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The held-thrust mass rule: another hover inside the box gives `T / g`; the model's hover,
    /// a thrust on or past a bound, and a non-finite one keep the nominal model, bit for bit.
    #[test]
    fn model_held_by_takes_the_mass_only_inside_the_thrust_box() {
        let m = QuadParams::default();
        let held = model_held_by(&m, 5.1, 4.5, 5.5);
        assert_eq!(held.m, 5.1 / m.g);
        assert_eq!(QuadParams { m: m.m, ..held }, m);
        for t in [
            m.hover_thrust(),
            4.5,
            5.5,
            4.0,
            6.0,
            f64::NAN,
            f64::INFINITY,
        ] {
            assert_eq!(model_held_by(&m, t, 4.5, 5.5), m, "thrust {t}");
        }
    }
}
