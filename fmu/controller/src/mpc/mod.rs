//! The two-layer controller of the paper (docs/design.md §5-6): the attitude MPC plans `[T, phi*, theta*]`
//! over its horizon and applies `T*(k)`; the CTC-MPC torque layer tracks the planned angles and
//! applies `tau = M(eta) tau'(k) + V(eta, eta_dot)` (eq. 11) with the measured `eta, eta_dot`.
//! `mpc_dob` adds a disturbance observer whose estimate enters the attitude model and re-targets
//! its input reference (docs/design.md §9).
//!
//! Everything a step needs is allocated at construction; `step` does not touch the heap apart
//! from what Clarabel's `solve` does internally (see `tests/no_alloc.rs` and the README).

pub mod attitude;
pub mod observer;
mod qp;
pub mod torque;

use crate::controller::{
    Controller, ControllerError, ControllerKind, Diagnostics, LayerStats, SolveStatus,
};
use crate::ctc::ctc_torque;
use crate::reference::{RefSample, Reference};
use crate::tuning::Tuning;
use attitude::AttitudeMpc;
use observer::{DisturbanceObserver, OBSERVER_BANDWIDTH, OBSERVER_STATE_LEN};
use quad_model::kinematics::eta_dot_from_omega;
use quad_model::{QuadParams, State, Wrench};
use std::sync::Arc;
use std::time::Instant;
use torque::{AxisInput, TorqueMpc};

/// Tag at the head of a saved state, to refuse a state of another controller.
const STATE_TAG: f64 = 2.0e6 + 17.0;

pub struct TwoLayerMpc {
    kind: ControllerKind,
    dt: f64,
    model: QuadParams,
    reference: Arc<Reference>,
    att: AttitudeMpc,
    tq: TorqueMpc,
    obs: Option<DisturbanceObserver>,
    /// Reference at `t_k + s dt`, `s = 0..=Np_att`.
    refs: Vec<RefSample>,
    /// Torque-layer references, `s = 1..=Np_tq` (angle, rate) and `s = 0..Np_tq-1` (tau').
    eta_ref: Vec<f64>,
    rate_ref: Vec<f64>,
    taup_ref: Vec<f64>,
    step_count: u64,
}

impl TwoLayerMpc {
    /// `with_observer` selects `mpc_dob`. The tuning must be valid (`Tuning::validate`).
    pub fn new(
        tuning: &Tuning,
        model: &QuadParams,
        reference: Arc<Reference>,
        with_observer: bool,
    ) -> Result<Self, ControllerError> {
        Self::with_bandwidth(tuning, model, reference, with_observer, OBSERVER_BANDWIDTH)
    }

    /// As `new`, with the observer bandwidth (rad/s) given (tuning studies).
    pub fn with_bandwidth(
        tuning: &Tuning,
        model: &QuadParams,
        reference: Arc<Reference>,
        with_observer: bool,
        bandwidth: f64,
    ) -> Result<Self, ControllerError> {
        tuning.validate().map_err(ControllerError::Config)?;
        model.validate()?;
        if !(bandwidth.is_finite() && bandwidth > 0.0) {
            return Err(ControllerError::Config(format!(
                "observer bandwidth {bandwidth} rad/s must be finite and > 0"
            )));
        }
        let dt = tuning.dt;
        let na = tuning.attitude.np;
        let nt = tuning.torque.np;
        let t0 = reference.t_start();
        let refs: Vec<RefSample> = (0..=na)
            .map(|s| reference.sample(t0 + s as f64 * dt))
            .collect();
        let att = AttitudeMpc::new(&tuning.attitude, dt, model, &refs, tuning.qp_solver)?;
        let tq = TorqueMpc::new(&tuning.torque, dt, tuning.slack_weight, tuning.qp_solver)?;
        Ok(Self {
            kind: if with_observer {
                ControllerKind::MpcDob
            } else {
                ControllerKind::Mpc
            },
            dt,
            model: *model,
            reference,
            att,
            tq,
            obs: with_observer.then(|| DisturbanceObserver::new(model, dt, bandwidth)),
            refs,
            eta_ref: vec![0.0; nt],
            rate_ref: vec![0.0; nt],
            taup_ref: vec![0.0; nt],
            step_count: 0,
        })
    }

    fn state_len(&self) -> usize {
        4 + self.att.state_len() + self.tq.state_len() + OBSERVER_STATE_LEN
    }
}

/// The torque layer's figures of one step: the three axis QPs' wall times and iterations
/// summed, and the worst status (any failed axis makes the layer `Failed`).
fn merge(stats: [LayerStats; 3]) -> LayerStats {
    let status = if stats.iter().any(|s| s.status == SolveStatus::Failed) {
        SolveStatus::Failed
    } else if stats.iter().any(|s| s.status == SolveStatus::AlmostSolved) {
        SolveStatus::AlmostSolved
    } else {
        SolveStatus::Solved
    };
    LayerStats {
        solve_time: stats.iter().map(|s| s.solve_time).sum(),
        iterations: stats.iter().map(|s| s.iterations).sum(),
        status,
        fallbacks: stats.iter().map(|s| s.fallbacks).sum(),
    }
}

impl Controller for TwoLayerMpc {
    fn kind(&self) -> ControllerKind {
        self.kind
    }

    fn step(&mut self, t: f64, y: &State) -> (Wrench, Diagnostics) {
        let t_step = Instant::now();
        let d_hat = match &mut self.obs {
            Some(o) => o.update(y.vel, y.eta),
            None => [0.0; 3],
        };
        for (s, r) in self.refs.iter_mut().enumerate() {
            *r = self.reference.sample(t + s as f64 * self.dt);
        }
        let x0 = [y.pos[0], y.pos[1], y.pos[2], y.vel[0], y.vel[1], y.vel[2]];
        let att_stats = self.att.step(x0, y.eta[2], &self.refs, d_hat);
        let u = self.att.plan()[0];

        let eta_dot = eta_dot_from_omega(y.eta, y.omega);
        let nt = self.tq.horizon();
        let mut tq_stats = [LayerStats::default(); 3];
        let mut taup = [0.0; 3];
        let psi_ref0 = self.refs[0].eta[2];
        for ax in 0..3 {
            for s in 1..=nt {
                let r = &self.refs[s];
                // "Same" alignment: eta(k+s) tracks the planned input s of the attitude layer.
                self.eta_ref[s - 1] = if ax < 2 {
                    self.att.plan()[s][1 + ax]
                } else {
                    r.eta[2]
                };
                self.rate_ref[s - 1] = r.eta_dot[ax];
            }
            for s in 0..nt {
                self.taup_ref[s] = self.refs[s].eta_ddot[ax];
            }
            // Yaw relative to the reference so a wrapped measurement cannot make a 2 pi error.
            let eta0 = if ax < 2 {
                y.eta[ax]
            } else {
                psi_ref0 + wrap(y.eta[2] - psi_ref0)
            };
            let inp = AxisInput {
                eta0,
                rate0: eta_dot[ax],
                eta_ref: &self.eta_ref,
                rate_ref: &self.rate_ref,
                taup_ref: &self.taup_ref,
            };
            let (v, st) = self.tq.step_axis(ax, &inp);
            taup[ax] = v;
            tq_stats[ax] = st;
        }
        let tau = ctc_torque(&self.model, y.eta, eta_dot, taup);
        if let Some(o) = &mut self.obs {
            o.record(y.vel, y.eta, u[0]);
        }
        self.step_count += 1;
        let diag = Diagnostics {
            phi_star: u[1],
            theta_star: u[2],
            tau_prime: taup,
            attitude: att_stats,
            torque: merge(tq_stats),
            d_hat,
            step_time: t_step.elapsed().as_secs_f64(),
        };
        (Wrench { thrust: u[0], tau }, diag)
    }

    fn set_previous_thrust(&mut self, thrust: f64) {
        self.att.set_previous_thrust(thrust);
    }

    fn reset(&mut self) {
        self.att.reset();
        self.tq.reset();
        if let Some(o) = &mut self.obs {
            o.reset();
        }
        self.step_count = 0;
    }

    /// Layout: tag, attitude horizon, torque horizon, step counter, attitude state (previous
    /// input and plan), torque state (per axis previous `tau'` and plan), observer state (zeros
    /// for `mpc`).
    fn save_state(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.state_len());
        out.push(STATE_TAG);
        out.push(self.att.horizon() as f64);
        out.push(self.tq.horizon() as f64);
        out.push(self.step_count as f64);
        self.att.save(&mut out);
        self.tq.save(&mut out);
        match &self.obs {
            Some(o) => o.save(&mut out),
            None => out.extend_from_slice(&[0.0; OBSERVER_STATE_LEN]),
        }
        out
    }

    fn load_state(&mut self, s: &[f64]) -> Result<(), ControllerError> {
        if s.len() != self.state_len() {
            return Err(ControllerError::State(format!(
                "{} values given, {} expected for this {} controller",
                s.len(),
                self.state_len(),
                self.kind.name()
            )));
        }
        if s[0] != STATE_TAG
            || s[1] != self.att.horizon() as f64
            || s[2] != self.tq.horizon() as f64
        {
            return Err(ControllerError::State(
                "the saved state is of another controller or other horizons".into(),
            ));
        }
        if let Some(bad) = s.iter().position(|v| !v.is_finite()) {
            return Err(ControllerError::State(format!("value {bad} is not finite")));
        }
        if s[3] < 0.0 || s[3].fract() != 0.0 {
            return Err(ControllerError::State(format!(
                "step counter {} is not a count",
                s[3]
            )));
        }
        self.step_count = s[3] as u64;
        let mut k = 4;
        self.att.load(&s[k..k + self.att.state_len()]);
        k += self.att.state_len();
        self.tq.load(&s[k..k + self.tq.state_len()]);
        k += self.tq.state_len();
        if let Some(o) = &mut self.obs {
            o.load(&s[k..k + OBSERVER_STATE_LEN]);
        }
        Ok(())
    }
}

fn wrap(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    a - two_pi * (a / two_pi).round()
}
