//! Input-delay compensation for co-simulation masters that delay the command by whole samples
//! (`input_delay`, `docs/design.md §7` sampling).
//!
//! Under a Gauss-Seidel master that steps the controller first, the command computed from the
//! measurement at `t_k` is applied over `[t_k, t_k + dt]` (`input_delay = 0`, what every
//! controller here is designed for). A Jacobi master steps both FMUs in parallel from the values
//! exchanged at `t_k`, so the plant applies over `[t_k, t_{k+1}]` the command computed at
//! `t_{k-1}`, and the one computed at `t_k` only over `[t_{k+1}, t_{k+2}]`: one sample of input
//! delay (`input_delay = 1`). Measured in the study's delayed loop (`study::RunOptions`), that
//! costs scenario 1 a factor 2 to 3 in IAE (`mpc` 0.0042 instead of 0.0020, `pid` 0.0232 instead
//! of 0.0077, `se3` 0.0138 instead of 0.0046): plans, rate bounds and the CTC's `tau'` all act a
//! sample late. (Computed from a Jacobi master's record, the same run reads 0.0574: the record
//! pairs the position at `t_k` with the controller's `x_ref` output of `t_{k-1}`, which adds
//! about the path length times `dt`, 0.052; `examples/delay_study.rs` shows both.)
//!
//! [`DelayCompensated`] wraps any [`Controller`] and removes the delay the classical way
//! (a Smith-predictor-like state prediction): at `t_k`, with `d = input_delay`,
//! 1. predict the measured state `d` samples ahead through the controller's own nominal model
//!    ([`crate::predict`]: rigid body, nominal drag, no wind) with the `d` commands already sent
//!    but not yet applied, oldest first (over `[t_k, t_{k+1}]` the plant applies the one sent at
//!    `t_{k-d}`);
//! 2. step the wrapped controller at `t_k + d dt` on the predicted state: its command is computed
//!    for the interval it will be applied over, against its own previous command, which is the
//!    one applied just before (so its rate bounds hold in the order the plant sees the commands);
//! 3. remember the command as sent.
//!
//! Before the first step the plant holds the vehicle with the hover command `(T_prev0, 0)`
//! (`Controller::set_previous_thrust`), which is what the master applies until the first
//! commands arrive, so it is also what the prediction starts from.
//!
//! The nominal model knows no wind (`docs/design.md §5`), so under a gust each predicted step
//! misses the gust's drag: the predicted velocity is off by `d dt`, and every controller reads
//! that as a velocity error and leans into the gust's direction. Measured in scenario 2 (IAE,
//! compensated / not delayed): `mpc` 1.068, `mpc_dob` 1.055, `pid` 1.017, `lqr` 1.107, `se3`
//! 1.025, about `K_v dt g` of each loop's velocity gain. The prediction therefore adds a constant
//! acceleration disturbance `d_hat`, learnt from its own one-step residuals: at `t_k` the
//! velocity measured minus the one predicted at `t_{k-1}` (with the command applied over
//! `[t_{k-1}, t_k]` and the `d_hat` of then), divided by `dt`, moves `d_hat` by the fraction
//! `alpha = 1 - exp(-w dt)` of it, `w = `[`DISTURBANCE_BANDWIDTH`]. With it the same ratios are
//! 1.000 / 1.007 / 1.000 / 1.000 / 1.000 (`alpha` 0.1: up to 1.019; 1, a deadbeat estimate: up
//! to 1.002, but it passes each step's residual, and any measurement noise, on unfiltered).
//! Scenario 1 (no wind) is 1.000 for every controller either way. This is the estimate of the
//! prediction alone: the wrapped controller sees only the predicted state.
//!
//! `input_delay = 0` is a pass-through: the wrapped controller's outputs, bitwise.

use crate::controller::{Controller, ControllerError, ControllerKind, Diagnostics, model_held_by};
use crate::predict::predict;
use quad_model::{QuadParams, State, Wrench};
use std::time::Instant;

/// Largest `input_delay` accepted (samples). A Jacobi master needs 1; more covers masters that
/// add transport delays, while the prediction (open loop over `d dt`, no wind) stays short.
pub const MAX_INPUT_DELAY: usize = 4;

/// Bandwidth of the prediction's disturbance estimate (rad/s): four times the fastest outer
/// loop here (the LQR's 7.3 rad/s), so it follows the 8 s gust, and well below the deadbeat
/// estimate (`alpha = 1`) that would pass every residual on unfiltered (module docs).
pub const DISTURBANCE_BANDWIDTH: f64 = 30.0;

/// Tag at the head of a saved state, to refuse a state of an unwrapped controller.
const STATE_TAG: f64 = 3.0e6 + 29.0;

/// Validates an `input_delay` parameter, naming it.
pub fn validate_input_delay(input_delay: i64) -> Result<usize, ControllerError> {
    usize::try_from(input_delay)
        .ok()
        .filter(|&d| d <= MAX_INPUT_DELAY)
        .ok_or_else(|| {
            ControllerError::Config(format!(
                "input_delay = {input_delay} must be in 0..={MAX_INPUT_DELAY} samples (0: \
                 Gauss-Seidel master, controller first; 1: Jacobi master)"
            ))
        })
}

/// A controller whose commands are computed for the time the master will apply them.
pub struct DelayCompensated {
    inner: Box<dyn Controller>,
    /// The prediction's model: `nominal` with the mass the held thrust implies
    /// (`set_previous_thrust`).
    model: QuadParams,
    nominal: QuadParams,
    /// `[T_min, T_max]` (N): the held thrust is clipped into it, as by every controller.
    thrust_box: (f64, f64),
    dt: f64,
    delay: usize,
    /// Commands sent and not yet applied, oldest first; `pending[..delay]` is used.
    pending: [Wrench; MAX_INPUT_DELAY],
    /// The prediction's disturbance-acceleration estimate (m/s^2).
    d_hat: [f64; 3],
    /// The last step's one-step prediction (of the state measured now), valid when
    /// `has_one_step` (not before the first step, nor after a non-finite measurement).
    one_step: State,
    has_one_step: bool,
    /// Gain of the estimate, `1 - exp(-DISTURBANCE_BANDWIDTH dt)`.
    alpha: f64,
}

impl DelayCompensated {
    /// Wraps `inner`, built with the nominal `model` and sample period `dt` (s), for a master
    /// with `input_delay` samples of input delay.
    pub fn new(
        inner: Box<dyn Controller>,
        model: &QuadParams,
        dt: f64,
        input_delay: usize,
    ) -> Result<Self, ControllerError> {
        model.validate()?;
        let delay = validate_input_delay(i64::try_from(input_delay).unwrap_or(i64::MAX))?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ControllerError::Config(format!(
                "sample period {dt} s must be finite and > 0"
            )));
        }
        Ok(Self {
            inner,
            model: *model,
            nominal: *model,
            thrust_box: (0.0, f64::INFINITY),
            dt,
            delay,
            pending: [hover(model.hover_thrust()); MAX_INPUT_DELAY],
            d_hat: [0.0; 3],
            one_step: State::default(),
            has_one_step: false,
            alpha: 1.0 - (-DISTURBANCE_BANDWIDTH * dt).exp(),
        })
    }

    /// The tuning's thrust bounds `[t_min, t_max]` (N, ordered, `Tuning::validate`): the held
    /// thrust of `set_previous_thrust` is clipped into them, as the wrapped controller clips
    /// its own (docs/design.md §11).
    pub fn with_thrust_box(mut self, t_min: f64, t_max: f64) -> Self {
        if t_min.is_finite() && t_max.is_finite() && 0.0 <= t_min && t_min < t_max {
            self.thrust_box = (t_min, t_max);
        }
        self
    }

    pub fn input_delay(&self) -> usize {
        self.delay
    }

    pub fn inner(&self) -> &dyn Controller {
        self.inner.as_ref()
    }

    /// The state the plant will be in at `t_k + delay dt`, from the measurement at `t_k`.
    pub fn predicted(&self, y: &State) -> State {
        let mut x = *y;
        for u in &self.pending[..self.delay] {
            x = predict(&self.model, &x, u, self.d_hat, self.dt);
        }
        x
    }

    /// Saved values of the wrapper itself (the wrapped controller's follow).
    fn state_len(&self) -> usize {
        2 + 3 + 1 + 12 + 4 * self.delay
    }
}

fn hover(thrust: f64) -> Wrench {
    Wrench {
        thrust,
        tau: [0.0; 3],
    }
}

impl Controller for DelayCompensated {
    fn kind(&self) -> ControllerKind {
        self.inner.kind()
    }

    fn step(&mut self, t: f64, y: &State) -> (Wrench, Diagnostics) {
        if self.delay == 0 {
            return self.inner.step(t, y);
        }
        let start = Instant::now();
        // A non-finite measurement must not reach the estimate (it would stay non-finite); the
        // wrapped controller contains it as it does undelayed.
        let finite = y.to_array().iter().all(|v| v.is_finite());
        if self.has_one_step && finite {
            for i in 0..3 {
                let residual = (y.vel[i] - self.one_step.vel[i]) / self.dt;
                self.d_hat[i] += self.alpha * residual;
            }
        }
        let one_step = predict(&self.model, y, &self.pending[0], self.d_hat, self.dt);
        self.has_one_step = finite && one_step.to_array().iter().all(|v| v.is_finite());
        // Kept finite either way, so the saved state is.
        self.one_step = if self.has_one_step {
            one_step
        } else {
            State::default()
        };
        let x = self.predicted(y);
        let (u, mut diag) = self.inner.step(t + self.delay as f64 * self.dt, &x);
        self.pending.copy_within(1..self.delay, 0);
        self.pending[self.delay - 1] = u;
        diag.step_time = start.elapsed().as_secs_f64();
        (u, diag)
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.model = self.nominal;
        self.pending = [hover(self.model.hover_thrust()); MAX_INPUT_DELAY];
        self.d_hat = [0.0; 3];
        self.one_step = State::default();
        self.has_one_step = false;
    }

    /// The thrust before the start is also the thrust of the hover command the master applies
    /// until the first commands arrive (the study's delayed loop and a Jacobi master alike).
    ///
    /// The prediction takes the mass the held thrust implies, `T / g` (`model_held_by`,
    /// docs/design.md §5.6), as the two-layer MPC does: a vehicle held at rest by `T` has that mass whatever `model_m`
    /// says, and a prediction with another mass than the plant's drifts by the difference over
    /// every delayed sample.
    fn set_previous_thrust(&mut self, thrust: f64) {
        self.inner.set_previous_thrust(thrust);
        if thrust.is_finite() {
            let (lo, hi) = self.thrust_box;
            self.model = model_held_by(&self.nominal, thrust, lo, hi);
            self.pending = [hover(thrust.clamp(lo, hi)); MAX_INPUT_DELAY];
        }
    }

    /// Layout: tag, `input_delay`, the disturbance estimate (3), the one-step prediction's
    /// validity (0 or 1) and state (12), the pending commands (4 per delay step, oldest first:
    /// `T, tau`), then the wrapped controller's state.
    fn save_state(&self) -> Vec<f64> {
        let inner = self.inner.save_state();
        let mut out = Vec::with_capacity(self.state_len() + inner.len());
        out.push(STATE_TAG);
        out.push(self.delay as f64);
        out.extend_from_slice(&self.d_hat);
        out.push(f64::from(u8::from(self.has_one_step)));
        out.extend_from_slice(&self.one_step.to_array());
        for u in &self.pending[..self.delay] {
            out.push(u.thrust);
            out.extend_from_slice(&u.tau);
        }
        out.extend_from_slice(&inner);
        out
    }

    fn load_state(&mut self, s: &[f64]) -> Result<(), ControllerError> {
        let n = self.state_len();
        if s.len() < n {
            return Err(ControllerError::State(format!(
                "{} values given, at least {n} expected for input_delay = {}",
                s.len(),
                self.delay
            )));
        }
        if s[0] != STATE_TAG || s[1] != self.delay as f64 {
            return Err(ControllerError::State(
                "the saved state is not of a delay-compensated controller with this input_delay"
                    .into(),
            ));
        }
        if let Some(bad) = s[2..n].iter().position(|v| !v.is_finite()) {
            return Err(ControllerError::State(format!(
                "value {} is not finite",
                bad + 2
            )));
        }
        if s[5] != 0.0 && s[5] != 1.0 {
            return Err(ControllerError::State(format!(
                "one-step prediction flag {} is not 0 or 1",
                s[5]
            )));
        }
        let mut one_step = [0.0; 12];
        one_step.copy_from_slice(&s[6..18]);
        // The wrapped controller checks (and refuses, unchanged) its own part first, so a
        // refused state leaves this one unchanged too.
        self.inner.load_state(&s[n..])?;
        self.d_hat = [s[2], s[3], s[4]];
        self.has_one_step = s[5] == 1.0;
        self.one_step = State::from_array(&one_step);
        for (j, u) in self.pending[..self.delay].iter_mut().enumerate() {
            let v = &s[18 + 4 * j..22 + 4 * j];
            *u = Wrench {
                thrust: v[0],
                tau: [v[1], v[2], v[3]],
            };
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::test_support as ts;
    use crate::build::build_controller;
    use crate::tuning::Tuning;

    const KINDS: [ControllerKind; 3] = [
        ControllerKind::Pid,
        ControllerKind::Lqr,
        ControllerKind::Se3,
    ];

    fn bare(kind: ControllerKind) -> Box<dyn Controller> {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        build_controller(kind, &t, &m, ts::reference(&t, &m)).expect("controller")
    }

    fn wrapped(kind: ControllerKind, d: usize) -> DelayCompensated {
        let t = Tuning::default_tuning();
        DelayCompensated::new(bare(kind), &QuadParams::default(), t.dt, d).expect("wrapper")
    }

    /// `n` steps of a loop whose plant applies each command `d` samples late (hover before),
    /// from step `k0`; `in_flight` holds the commands sent and not yet applied, oldest first.
    fn delayed_run(
        c: &mut dyn Controller,
        p: &mut ts::TestPlant,
        in_flight: &mut Vec<Wrench>,
        k0: usize,
        n: usize,
    ) -> Vec<(Wrench, Diagnostics)> {
        let dt = Tuning::default_tuning().dt;
        (k0..k0 + n)
            .map(|k| {
                let y = *p.state();
                let out = c.step(k as f64 * dt, &y);
                in_flight.push(out.0);
                let u = in_flight.remove(0);
                p.step(&u, dt);
                out
            })
            .collect()
    }

    fn hover_queue(d: usize) -> Vec<Wrench> {
        vec![hover(QuadParams::default().hover_thrust()); d]
    }

    #[test]
    fn input_delay_is_validated() {
        for d in 0..=MAX_INPUT_DELAY as i64 {
            assert_eq!(validate_input_delay(d).unwrap(), d as usize);
        }
        for d in [-1, MAX_INPUT_DELAY as i64 + 1, i64::MAX] {
            let e = validate_input_delay(d).unwrap_err().to_string();
            assert!(e.contains("input_delay"), "{e}");
        }
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        assert!(DelayCompensated::new(bare(ControllerKind::Pid), &m, t.dt, 5).is_err());
        assert!(DelayCompensated::new(bare(ControllerKind::Pid), &m, f64::NAN, 1).is_err());
        let r = ts::reference(&t, &m);
        assert!(
            crate::build::build_controller_with_delay(ControllerKind::Lqr, &t, &m, r, 5).is_err()
        );
    }

    /// `input_delay = 0` passes every output of the wrapped controller through, bitwise.
    #[test]
    fn zero_delay_is_a_bitwise_pass_through() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let r = ts::reference(&t, &m);
        for kind in KINDS {
            let mut a = bare(kind);
            let mut b = wrapped(kind, 0);
            let mut pa = ts::plant(&m, &r, [0.1, -0.1, 0.05], ts::WIND);
            let mut pb = ts::plant(&m, &r, [0.1, -0.1, 0.05], ts::WIND);
            let oa = ts::run(a.as_mut(), &mut pa, 0, 300, t.dt);
            let ob = ts::run(&mut b, &mut pb, 0, 300, t.dt);
            for (k, (x, y)) in oa.iter().zip(&ob).enumerate() {
                assert_eq!(ts::bits(x), ts::bits(y), "{} step {k}", kind.name());
            }
            assert_eq!(b.kind(), kind);
        }
    }

    /// The bookkeeping: with no wind and the plant's parameters, the state the wrapper predicts
    /// at `t_k` is the plant's state at `t_{k+d}` (the commands in flight applied in order), to
    /// the integration's rounding, for every delay.
    #[test]
    fn the_prediction_is_the_delayed_plants_future() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let r = ts::reference(&t, &m);
        for d in 1..=MAX_INPUT_DELAY {
            let mut c = wrapped(ControllerKind::Se3, d);
            let mut p = ts::plant(&m, &r, [0.05, -0.05, 0.02], ts::CALM);
            let mut in_flight = hover_queue(d);
            let mut predicted = Vec::new();
            for k in 0..200 {
                predicted.push(c.predicted(p.state()));
                delayed_run(&mut c, &mut p, &mut in_flight, k, 1);
                if k + 1 >= d {
                    let x = predicted[k + 1 - d].to_array();
                    let y = p.state().to_array();
                    for i in 0..12 {
                        assert!(
                            (x[i] - y[i]).abs() < 1e-9,
                            "d = {d}, step {k}, state {i}: predicted {} vs {}",
                            x[i],
                            y[i]
                        );
                    }
                }
            }
        }
    }

    /// The thrust before the start is the hover command's and the hover of the predicted vehicle
    /// (its mass is `T_prev0 / g`): from rest the prediction holds the vehicle at rest whatever
    /// `T_prev0` is, with the thrust in flight `T_prev0`, and a vehicle of the model's mass would
    /// climb under it. `reset` returns to the model's mass.
    #[test]
    fn previous_thrust_is_the_hover_command_in_flight() {
        let m = QuadParams::default();
        let mut c = wrapped(ControllerKind::Pid, 2);
        let rest = State {
            pos: [0.0, 0.0, 5.0],
            ..State::default()
        };
        assert_eq!(c.predicted(&rest), rest);
        let held = m.hover_thrust() + 0.1;
        c.set_previous_thrust(held);
        assert!(c.pending.iter().all(|w| w.thrust == held));
        let x = c.predicted(&rest);
        assert!(
            x.vel[2].abs() < 1e-12 && (x.pos[2] - 5.0).abs() < 1e-12,
            "{x:?}"
        );
        let nominal = predict(&m, &rest, &c.pending[0], [0.0; 3], c.dt);
        assert!(nominal.vel[2] > 0.0, "{nominal:?}");
        c.reset();
        assert_eq!(c.predicted(&rest), rest);
        assert!(c.pending.iter().all(|w| w.thrust == m.hover_thrust()));
    }

    /// Save in the middle of a delayed run, continue; a fresh wrapper loading the state (and the
    /// plant and the commands in flight theirs) continues bitwise identically.
    #[test]
    fn save_load_is_bitwise() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let r = ts::reference(&t, &m);
        for kind in KINDS {
            let d = 2;
            let mut c = wrapped(kind, d);
            let mut p = ts::plant(&m, &r, [0.2, -0.1, 0.1], ts::WIND);
            let mut in_flight = hover_queue(d);
            delayed_run(&mut c, &mut p, &mut in_flight, 0, 150);
            let saved = c.save_state();
            let saved_plant = p.save_state();
            let saved_flight = in_flight.clone();
            let a = delayed_run(&mut c, &mut p, &mut in_flight, 150, 150);
            let end_a = c.save_state();

            let mut c2 = wrapped(kind, d);
            c2.load_state(&saved).expect("load");
            let mut p2 = ts::plant(&m, &r, [0.0; 3], ts::WIND);
            p2.load_state(&saved_plant);
            let mut flight2 = saved_flight;
            let b = delayed_run(&mut c2, &mut p2, &mut flight2, 150, 150);
            for (k, (x, y)) in a.iter().zip(&b).enumerate() {
                assert_eq!(ts::bits(x), ts::bits(y), "{} step {}", kind.name(), 150 + k);
            }
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&end_a), bits(&c2.save_state()));
        }
    }

    /// A state of another delay, of the bare controller, with a non-finite value or a bad flag is
    /// refused and leaves the wrapper unchanged; so is one whose wrapped part is refused.
    #[test]
    fn load_state_rejects_bad_input() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let r = ts::reference(&t, &m);
        let mut c = wrapped(ControllerKind::Lqr, 1);
        let mut p = ts::plant(&m, &r, [0.1, 0.0, 0.0], ts::WIND);
        delayed_run(&mut c, &mut p, &mut hover_queue(1), 0, 50);
        let good = c.save_state();
        let mut bad_cases = vec![
            good[..good.len() - 1].to_vec(),
            wrapped(ControllerKind::Lqr, 2).save_state(),
            bare(ControllerKind::Lqr).save_state(),
        ];
        for (i, v) in [(2, f64::NAN), (5, 0.5), (9, f64::INFINITY), (18, f64::NAN)] {
            let mut s = good.clone();
            s[i] = v;
            bad_cases.push(s);
        }
        // The wrapped LQR's previous thrust far outside its bounds.
        let mut s = good.clone();
        let inner_start = s.len() - bare(ControllerKind::Lqr).save_state().len();
        s[inner_start] = 1e6;
        bad_cases.push(s);
        for (i, s) in bad_cases.iter().enumerate() {
            assert!(c.load_state(s).is_err(), "case {i} accepted");
            assert_eq!(c.save_state(), good, "case {i} changed the state");
        }
        c.load_state(&good).expect("good state");
    }

    /// After `reset` the wrapper behaves exactly like a freshly built one.
    #[test]
    fn reset_restores_construction() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let r = ts::reference(&t, &m);
        let mut c = wrapped(ControllerKind::Se3, 1);
        let fresh = c.save_state();
        let mut p = ts::plant(&m, &r, [0.3, 0.3, -0.2], ts::WIND);
        delayed_run(&mut c, &mut p, &mut hover_queue(1), 0, 200);
        assert_ne!(c.save_state(), fresh);
        c.reset();
        assert_eq!(c.save_state(), fresh);
        let mut f = wrapped(ControllerKind::Se3, 1);
        let mut p1 = ts::plant(&m, &r, [0.1, 0.0, 0.0], ts::WIND);
        let mut p2 = ts::plant(&m, &r, [0.1, 0.0, 0.0], ts::WIND);
        let a = delayed_run(&mut c, &mut p1, &mut hover_queue(1), 0, 100);
        let b = delayed_run(&mut f, &mut p2, &mut hover_queue(1), 0, 100);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(ts::bits(x), ts::bits(y));
        }
    }

    /// A non-finite measurement reaches the wrapped controller (which contains it) but not the
    /// disturbance estimate, so the next good measurement is handled normally.
    #[test]
    fn non_finite_measurement_is_contained() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let r = ts::reference(&t, &m);
        let mut c = wrapped(ControllerKind::Pid, 1);
        let mut p = ts::plant(&m, &r, [0.2, 0.0, 0.0], ts::CALM);
        let mut flight = hover_queue(1);
        delayed_run(&mut c, &mut p, &mut flight, 0, 20);
        let bad = State {
            pos: [f64::NAN, 0.0, 5.0],
            vel: [0.0, f64::INFINITY, 0.0],
            eta: [0.0, f64::NAN, 0.0],
            omega: [f64::NAN; 3],
        };
        for k in 20..23 {
            let (w, _) = c.step(k as f64 * t.dt, &bad);
            assert!(w.thrust.is_finite() && w.tau.iter().all(|v| v.is_finite()));
        }
        assert!(c.save_state().iter().all(|v| v.is_finite()));
        let out = delayed_run(&mut c, &mut p, &mut flight, 23, 20);
        assert!(out.iter().all(|(w, _)| w.thrust.is_finite()));
    }
}
