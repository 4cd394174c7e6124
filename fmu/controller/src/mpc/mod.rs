//! The two-layer controller of the paper (docs/design.md §5-6): the attitude MPC plans `[T, phi*, theta*]`
//! over its horizon and applies `T*(k)`; the CTC-MPC torque layer tracks the planned angles and
//! applies `tau = M(eta) tau'(k) + V(eta, eta_dot)` (eq. 11) with the measured `eta, eta_dot`.
//! `mpc_dob` adds a disturbance observer whose estimate enters the attitude model and re-targets
//! its input reference (docs/design.md §9).
//!
//! Off the reference (a perturbed start, or far off in flight) it tracks a joining reference
//! from where the vehicle is (docs/design.md §4.6, `reference::join`): closed form, designed in
//! a bounded number of operations inside the step.
//!
//! Everything a step needs is allocated at construction; `step` does not touch the heap apart
//! from what Clarabel's `solve` does internally (see `tests/no_alloc.rs` and the README), also
//! at the steps that design a join.

pub mod attitude;
pub mod observer;
mod qp;
pub mod record;
pub mod torque;

use crate::controller::{
    Controller, ControllerError, ControllerKind, Diagnostics, LayerStats, SolveStatus,
    model_held_by,
};
use crate::ctc::ctc_torque;
use crate::reference::join::{self, Join, JoinLimits, JoinReport, Tracked, YawJoin};
use crate::reference::{RefSample, Reference};
use crate::tuning::Tuning;
use attitude::AttitudeMpc;
use observer::{DisturbanceObserver, OBSERVER_STATE_LEN, ObserverConfig};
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
    /// The model the layers use: `nominal` with the mass the held thrust implies
    /// (`set_previous_thrust`, docs/design.md §5.6).
    model: QuadParams,
    /// The model the controller was built with.
    nominal: QuadParams,
    obs_cfg: ObserverConfig,
    /// The base reference, joined from the vehicle's state when that was off it.
    track: Tracked,
    tuning: Tuning,
    join_limits: JoinLimits,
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
    /// The disturbance acceleration a vehicle held at rest by `T_prev0` shows against the model
    /// (`set_previous_thrust`): the observer's prior and the model of `mpc`'s joins.
    d_prior: [f64; 3],
    /// In-flight re-plan: armed (hysteresis, docs/design.md §4.6) and the first step at which it
    /// may act (cooldown).
    armed: bool,
    next_replan: u64,
    stats: JoinStats,
}

/// What the joins of a run did (docs/design.md §4.6), for studies and the cost report; not part
/// of the saved state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JoinStats {
    /// Joins designed (at the start and in flight), and of them in flight.
    pub joins: u32,
    pub replans: u32,
    /// The last design.
    pub last: Option<JoinReport>,
    /// Yaw join: lengths tried (0: none).
    pub yaw_tries: usize,
    /// Wall time of the last design (s), position and yaw together.
    pub last_design_time: f64,
    /// The longest design (s).
    pub max_design_time: f64,
}

/// Deviations of position (m), velocity (m/s), acceleration (m/s^2) and jerk (m/s^3) from the
/// base reference at the first step above which the controller joins (docs/design.md §4.6); a
/// start at rest on the reference is below all of them and runs exactly as without joins.
const JOIN_THRESHOLD: [f64; 4] = [1e-3; 4];
/// Re-designing a start join (docs/design.md §4.6): the interval (s), the most re-designs,
/// and the excess of the start join (in half-widths of the limits) above which the first one
/// is made. A start at the tilt bound with a 10 deg/s tilt rate has no join that passes its
/// check (the vehicle keeps tilting ~3 deg while it brakes); one second later the rate is
/// braked and a join from there no longer carries the start's jerk over a long length. 0.75
/// leaves the rate start (10, -10, 10) deg/s of tests/roa.rs (excess 0.53) to its first join:
/// re-designed, it no longer settles under the `tracking` tuning.
const REDESIGN_EVERY: f64 = 1.0;
const REDESIGN_COUNT: u64 = 4;
const REDESIGN_EXCESS: f64 = 0.75;
/// Yaw offset (rad) and rate (rad/s) above which the first step designs a yaw join.
const YAW_THRESHOLD: [f64; 2] = [1e-3; 2];

impl TwoLayerMpc {
    /// `with_observer` selects `mpc_dob`. The tuning must be valid (`Tuning::validate`).
    pub fn new(
        tuning: &Tuning,
        model: &QuadParams,
        reference: Arc<Reference>,
        with_observer: bool,
    ) -> Result<Self, ControllerError> {
        Self::with_observer_config(
            tuning,
            model,
            reference,
            with_observer,
            &ObserverConfig::default(),
        )
    }

    /// As `new`, with one observer bandwidth (rad/s) on every axis (tuning studies).
    pub fn with_bandwidth(
        tuning: &Tuning,
        model: &QuadParams,
        reference: Arc<Reference>,
        with_observer: bool,
        bandwidth: f64,
    ) -> Result<Self, ControllerError> {
        let cfg = ObserverConfig::uniform(bandwidth);
        Self::with_observer_config(tuning, model, reference, with_observer, &cfg)
    }

    /// As `new`, with the observer's set-up given (tuning studies).
    pub fn with_observer_config(
        tuning: &Tuning,
        model: &QuadParams,
        reference: Arc<Reference>,
        with_observer: bool,
        cfg: &ObserverConfig,
    ) -> Result<Self, ControllerError> {
        tuning.validate().map_err(ControllerError::Config)?;
        model.validate()?;
        cfg.validate().map_err(ControllerError::Config)?;
        let dt = tuning.dt;
        let na = tuning.attitude.np;
        let nt = tuning.torque.np;
        let t0 = reference.t_start();
        let refs: Vec<RefSample> = (0..=na)
            .map(|s| reference.sample(t0 + s as f64 * dt))
            .collect();
        let att = AttitudeMpc::new(&tuning.attitude, dt, model, &refs, tuning.qp_solver)?;
        let tq = TorqueMpc::new(&tuning.torque, dt, tuning.slack_weight, tuning.qp_solver)?;
        let join_limits = JoinLimits::new(tuning, model, reference.config().psi)?;
        Ok(Self {
            kind: if with_observer {
                ControllerKind::MpcDob
            } else {
                ControllerKind::Mpc
            },
            dt,
            model: *model,
            nominal: *model,
            obs_cfg: *cfg,
            track: {
                let mut track = Tracked::new(reference);
                track.reserve_horizon(na + 1);
                track
            },
            tuning: *tuning,
            join_limits,
            att,
            tq,
            obs: with_observer.then(|| DisturbanceObserver::with_config(model, dt, cfg)),
            refs,
            eta_ref: vec![0.0; nt],
            rate_ref: vec![0.0; nt],
            taup_ref: vec![0.0; nt],
            step_count: 0,
            d_prior: [0.0; 3],
            armed: true,
            next_replan: 0,
            stats: JoinStats::default(),
        })
    }

    fn state_len(&self) -> usize {
        4 + self.att.state_len() + self.tq.state_len() + OBSERVER_STATE_LEN + JOIN_STATE_LEN
    }

    /// The reference tracked now (the base reference, joined if the vehicle was off it).
    pub fn tracked(&self) -> &Tracked {
        &self.track
    }

    /// The attitude layer's plan of the last step, `[T, phi*, theta*]` at `s = 0..Np-1`
    /// (studies: docs/design.md §5.6, nominal accuracy).
    pub fn attitude_plan(&self) -> &[[f64; 3]] {
        self.att.plan()
    }

    /// What the joins did so far.
    pub fn join_stats(&self) -> JoinStats {
        self.stats
    }

    /// Rebuilds the layers, the joins' limits and the observer for `model` (the nominal one with
    /// the mass of `model_held_by`, whose hover is strictly inside the thrust box), keeping the
    /// base reference. The nominal model built, so does that one; were it not to, the
    /// controller stays as it was.
    fn rebuild_for(&mut self, model: &QuadParams) {
        if model == &self.model {
            return;
        }
        if let Ok(mut fresh) = Self::with_observer_config(
            &self.tuning,
            model,
            self.track.base().clone(),
            self.obs.is_some(),
            &self.obs_cfg,
        ) {
            fresh.nominal = self.nominal;
            *self = fresh;
        }
    }

    /// Steps of the in-flight re-plan's cooldown.
    fn cooldown_steps(&self) -> u64 {
        (self.tuning.replan_cooldown / self.dt).round() as u64
    }

    /// docs/design.md §4.6: at the first step, a join from a start off the reference (and a yaw
    /// join from a yaw off it); in flight, a join from the current state once the position error
    /// to the tracked reference passes `replan_err`, at most once per `replan_cooldown`, and
    /// again only after the vehicle came back within `replan_rearm` of the base reference or
    /// the last join ended.
    fn maybe_join(&mut self, t: f64, y: &State, eta_dot: [f64; 3], d_hat: [f64; 3]) {
        let dist = |r: &RefSample| {
            (0..3)
                .map(|i| (y.pos[i] - r.pos[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        if self.step_count == 0 {
            if self.tuning.join_start == 1.0 {
                self.start_join(t, y, eta_dot);
            }
            return;
        }
        if self.redesign_start_join(t, y, eta_dot, d_hat) {
            return;
        }
        if self.tuning.replan_err <= 0.0 {
            return;
        }
        // Re-armed by coming back near the base reference, or by the join having faded out: an
        // error still above `replan_err` then is the two layers' own cycle, which no join of
        // the past is correcting (docs/region-of-attraction.md, "Re-arming").
        let join_over = self.track.join().is_none_or(|j| t >= j.end());
        if !self.armed
            && (join_over || dist(&self.track.base().sample(t)) < self.tuning.replan_rearm)
        {
            self.armed = true;
        }
        if self.armed
            && self.step_count >= self.next_replan
            && dist(&self.track.sample(t)) > self.tuning.replan_err
        {
            let start = Instant::now();
            let init = self.vehicle_derivs_now(y, eta_dot, d_hat);
            self.design_join(t, init);
            self.stats.replans += 1;
            self.armed = false;
            self.next_replan = self.step_count + self.cooldown_steps();
            self.record_design_time(start);
        }
    }

    /// docs/design.md §4.6, "Re-designing a start join": a start join that no length passes
    /// by more than [`REDESIGN_EXCESS`] is designed again from the vehicle's state
    /// [`REDESIGN_EVERY`] later, and so on while the last one still fails its check, at most
    /// [`REDESIGN_COUNT`] times. Decided from the saved state alone (the join, its `t0` and
    /// the step counter), one design at most per step. Returns whether it re-designed.
    fn redesign_start_join(
        &mut self,
        t: f64,
        y: &State,
        eta_dot: [f64; 3],
        d_hat: [f64; 3],
    ) -> bool {
        let every = ((REDESIGN_EVERY / self.dt).round() as u64).max(1);
        let k = self.step_count / every;
        if !self.step_count.is_multiple_of(every) || k == 0 || k > REDESIGN_COUNT {
            return false;
        }
        // Only the start join (designed at step 0) and the ones re-designed from it, each
        // exactly one interval before: an in-flight re-plan is left to its own rules.
        let Some(j) = self.track.join().copied() else {
            return false;
        };
        let previous = t - every as f64 * self.dt;
        if (j.t0 - previous).abs() >= 0.5 * self.dt || t >= j.end() {
            return false;
        }
        let gate = if k == 1 { REDESIGN_EXCESS } else { 0.0 };
        if join::excess(self.track.base(), &j, &self.join_limits) <= gate {
            return false;
        }
        let start = Instant::now();
        let init = self.vehicle_derivs_now(y, eta_dot, d_hat);
        self.design_join(t, init);
        self.record_design_time(start);
        true
    }

    /// The vehicle's position, velocity, acceleration and jerk for a join designed in flight:
    /// the held thrust, the measured attitude and rates, and the disturbance the controller
    /// believes in (the observer's estimate, else the prior of `T_prev0`).
    fn vehicle_derivs_now(&self, y: &State, eta_dot: [f64; 3], d_hat: [f64; 3]) -> [[f64; 3]; 4] {
        let d = if self.obs.is_some() {
            d_hat
        } else {
            self.d_prior
        };
        let thrust = self.att.u_prev()[0];
        join::vehicle_derivs(&self.model, y.pos, y.vel, y.eta, eta_dot, thrust, d)
    }

    fn start_join(&mut self, t: f64, y: &State, eta_dot: [f64; 3]) {
        let start = Instant::now();
        let r = self.track.base().sample(t);
        let d_psi = wrap(y.eta[2] - r.eta[2]);
        let mut designed = false;
        if d_psi.abs() > YAW_THRESHOLD[0] || eta_dot[2].abs() > YAW_THRESHOLD[1] {
            let (yj, tries) = YawJoin::design(t, d_psi, eta_dot[2], &self.join_limits);
            self.track.set_yaw(Some(yj));
            self.stats.yaw_tries = tries;
            designed = true;
        }
        let thrust = self.att.u_prev()[0];
        let init = join::vehicle_derivs(
            &self.model,
            y.pos,
            y.vel,
            y.eta,
            eta_dot,
            thrust,
            self.d_prior,
        );
        let b = self.track.base().derivs(t);
        let off = (0..4).any(|k| (0..3).any(|i| (init[k][i] - b[k][i]).abs() > JOIN_THRESHOLD[k]));
        if off {
            self.design_join(t, init);
            // The first plan starts from what the vehicle does: its tilt, clipped into the box.
            self.att.set_previous_angles([y.eta[0], y.eta[1]]);
            self.armed = false;
            self.next_replan = self.cooldown_steps();
            designed = true;
        }
        if designed {
            self.record_design_time(start);
        }
    }

    fn design_join(&mut self, t: f64, init: [[f64; 3]; 4]) {
        let (j, report) = join::design(self.track.base(), t, init, &self.join_limits);
        self.track.set_join(Some(j));
        self.stats.joins += 1;
        self.stats.last = Some(report);
    }

    fn record_design_time(&mut self, start: Instant) {
        let el = start.elapsed().as_secs_f64();
        self.stats.last_design_time = el;
        self.stats.max_design_time = self.stats.max_design_time.max(el);
    }
}

/// Saved join state: join flag, `t0`, length, deviations (12); yaw join flag, `t0`, length,
/// offset, rate; armed flag, next re-plan step; the prior disturbance (3).
const JOIN_STATE_LEN: usize = 15 + 5 + 2 + 3;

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
        let eta_dot = eta_dot_from_omega(y.eta, y.omega);
        self.maybe_join(t, y, eta_dot, d_hat);
        self.track.sample_horizon(t, self.dt, &mut self.refs);
        let x0 = [y.pos[0], y.pos[1], y.pos[2], y.vel[0], y.vel[1], y.vel[2]];
        let att_stats = self.att.step(x0, y.eta, eta_dot, &self.refs, d_hat);
        let u = self.att.plan()[0];

        let nt = self.tq.horizon();
        let mut tq_stats = [LayerStats::default(); 3];
        let mut taup = [0.0; 3];
        let psi_ref0 = self.refs[0].eta[2];
        let sampled = self.tuning.attitude.sampled_angles;
        let lead = self.tuning.attitude.correction_lead;
        for ax in 0..3 {
            for s in 1..=nt {
                let r = &self.refs[s];
                self.eta_ref[s - 1] = if ax >= 2 {
                    r.eta[2]
                } else if sampled {
                    // docs/design.md §5.8: the planned input s - 1 is the angle at t_{k+s}; its
                    // correction (plan minus flat angle) is taken `correction_lead` steps ahead.
                    let p = self.att.plan();
                    let a = self.att.angle_reference();
                    let now = p[s - 1][1 + ax] - a[s][ax];
                    let next = p[s][1 + ax] - a[s + 1][ax];
                    p[s - 1][1 + ax] + lead * (next - now)
                } else {
                    // "Same" alignment: eta(k+s) tracks the planned input s of the attitude layer.
                    self.att.plan()[s][1 + ax]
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
            // Which applied inputs sit at a box bound, for the observer's conditional
            // integration (docs/design.md §5.6).
            let a = &self.tuning.attitude;
            let lo = [a.t_min, -a.angle_max, -a.angle_max];
            let hi = [a.t_max, a.angle_max, a.angle_max];
            o.record_saturation(std::array::from_fn(|c| {
                let tol = 1e-6 * (hi[c] - lo[c]);
                if u[c] >= hi[c] - tol {
                    1.0
                } else if u[c] <= lo[c] + tol {
                    -1.0
                } else {
                    0.0
                }
            }));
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

    /// Also the observer's prior (`mpc_dob`, docs/design.md §5.6, §11): a vehicle at rest held by
    /// the thrust `T_prev0` feels the vertical disturbance `g - T_prev0/m` against the model, so
    /// the estimate starts there instead of at zero (zero when `T_prev0` is the model's hover).
    /// The thrust is clipped into `[T_min, T_max]` (a non-finite one is ignored).
    ///
    /// The layers take the mass the held thrust implies, `T_prev0 / g` (docs/design.md §5.6):
    /// a vehicle at rest held by `T_prev0` has that mass whatever the model says, and a model
    /// of the right mass tracks as the nominal loop does, where an observer can only learn the
    /// difference after the vehicle has sagged.
    fn set_previous_thrust(&mut self, thrust: f64) {
        let a = &self.tuning.attitude;
        let model = model_held_by(&self.nominal, thrust, a.t_min, a.t_max);
        self.rebuild_for(&model);
        self.att.set_previous_thrust(thrust);
        let held = self.att.u_prev()[0];
        self.d_prior = [0.0, 0.0, self.model.g - held / self.model.m];
        if let Some(o) = &mut self.obs {
            // A vehicle of another mass than the model's needs the same gain at every thrust,
            // not the same offset (docs/design.md §5.6).
            if held > 0.0 {
                o.set_held_thrust(held);
            } else {
                o.set_prior(self.d_prior);
            }
        }
    }

    fn reset(&mut self) {
        let nominal = self.nominal;
        self.rebuild_for(&nominal);
        self.att.reset();
        self.tq.reset();
        if let Some(o) = &mut self.obs {
            o.reset();
        }
        self.step_count = 0;
        self.track.set_join(None);
        self.track.set_yaw(None);
        self.d_prior = [0.0; 3];
        self.armed = true;
        self.next_replan = 0;
        self.stats = JoinStats::default();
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
        match self.track.join() {
            Some(j) => {
                out.extend_from_slice(&[1.0, j.t0, j.len]);
                for d in &j.dev {
                    out.extend_from_slice(d);
                }
            }
            None => out.extend_from_slice(&[0.0; 15]),
        }
        match self.track.yaw() {
            Some(y) => out.extend_from_slice(&[1.0, y.t0, y.len, y.d0, y.r0]),
            None => out.extend_from_slice(&[0.0; 5]),
        }
        out.push(f64::from(u8::from(self.armed)));
        out.push(self.next_replan as f64);
        out.extend_from_slice(&self.d_prior);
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
        let j = s.len() - JOIN_STATE_LEN;
        let js = &s[j..];
        let flag = |v: f64, what: &str| {
            if v == 0.0 || v == 1.0 {
                Ok(v == 1.0)
            } else {
                Err(ControllerError::State(format!(
                    "{what} flag {v} is not 0 or 1"
                )))
            }
        };
        let has_join = flag(js[0], "join")?;
        let has_yaw = flag(js[15], "yaw join")?;
        let armed = flag(js[20], "re-plan armed")?;
        if (has_join && js[2] <= 0.0) || (has_yaw && js[17] <= 0.0) {
            return Err(ControllerError::State(
                "a saved join has a length <= 0".into(),
            ));
        }
        if js[21] < 0.0 || js[21].fract() != 0.0 {
            return Err(ControllerError::State(format!(
                "next re-plan step {} is not a count",
                js[21]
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
        self.track.set_join(has_join.then(|| Join {
            t0: js[1],
            len: js[2],
            dev: std::array::from_fn(|d| [js[3 + 3 * d], js[4 + 3 * d], js[5 + 3 * d]]),
        }));
        self.track.set_yaw(has_yaw.then_some(YawJoin {
            t0: js[16],
            len: js[17],
            d0: js[18],
            r0: js[19],
        }));
        self.armed = armed;
        self.next_replan = js[21] as u64;
        self.d_prior = [js[22], js[23], js[24]];
        Ok(())
    }
}

fn wrap(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    a - two_pi * (a / two_pi).round()
}
