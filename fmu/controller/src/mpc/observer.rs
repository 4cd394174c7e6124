//! Disturbance observer of `mpc_dob` (offset-free MPC): an additive acceleration disturbance
//! `d` (3) in `xi_ddot = (T/m) R(eta) e3 - g e3 + F_drag(xi_dot)/m + d`, modelled as constant,
//! estimated per axis by a discrete Luenberger observer on `[xi_dot; d]` from the measured
//! velocity, the thrust applied over the last sample and the measured attitude.
//!
//! Prediction over `[t_{k-1}, t_k]`: `v^- = v_hat + dt (a_nom + d_hat)` with `a_nom` the nominal
//! acceleration averaged over both ends of the interval (trapezoid on the measured attitudes and
//! velocities, the held thrust), so a nominal plant with no wind gives `d_hat` near zero.
//! Correction with the innovation `e = v_k - v^-`: `v_hat = v^- + l1 e`, `d_hat += l2 e`.
//! The error dynamics `[[1-l1, (1-l1) dt], [-l2, 1 - l2 dt]]` have characteristic polynomial
//! `z^2 - (2 - l1 - l2 dt) z + (1 - l1)`, so poles `z1, z2` give `l1 = 1 - z1 z2`,
//! `l2 = (1 - z1)(1 - z2)/dt`. Both poles are placed at `exp(-omega dt)`.

//!
//! Anti-windup (docs/design.md §5.6): while the applied `T`, `phi*` or `theta*` sits at a bound, an
//! update of `d_hat` that would push the re-targeted input (the flat map of `a_ref - d_hat`)
//! further past that bound is not taken (conditional integration); the velocity estimate still
//! is. Prior (docs/design.md §11): a vehicle held at rest by `T_prev0` shows the disturbance
//! `g - T_prev0/m` against the model, so the estimate starts there.

use crate::reference::flat_thrust_angles;
use quad_model::QuadParams;
use quad_model::kinematics::r_e3;

/// Observer bandwidth (rad/s): both poles at `exp(-omega dt)`. Measured on scenario 2's 8 s 1-cos
/// gust with the default tuning (mpc_dob IAE; scenario 1 stays at 0.0020 for every value):
/// 2 rad/s 0.192, 4: 0.088, 8: 0.047, 12: 0.036, 24: 0.027. Past 12 rad/s the gain is small
/// while the estimate follows ever faster transients: under Dryden turbulence (W20 = 10 m/s)
/// `mpc_dob` at 12 rad/s is already no better than `mpc`, and on a real vehicle measurement
/// noise adds to that. 12 rad/s is about three times the outer loop's bandwidth.
pub const OBSERVER_BANDWIDTH: f64 = 12.0;

#[derive(Clone, Debug)]
pub struct DisturbanceObserver {
    model: QuadParams,
    dt: f64,
    l1: f64,
    l2: f64,
    v_hat: [f64; 3],
    d_hat: [f64; 3],
    /// Last sample's measured velocity, attitude and applied thrust; `has_prev = false` before
    /// the first sample.
    has_prev: bool,
    prev_v: [f64; 3],
    prev_eta: [f64; 3],
    prev_thrust: f64,
    /// Where the applied `[T, phi*, theta*]` sat at the last sample: `-1` at its lower bound,
    /// `1` at its upper bound, `0` inside (conditional integration, `update`).
    prev_sat: [f64; 3],
}

/// Number of f64 in the saved state.
pub const OBSERVER_STATE_LEN: usize = 3 + 3 + 1 + 3 + 3 + 1 + 3;

impl DisturbanceObserver {
    pub fn new(model: &QuadParams, dt: f64, bandwidth: f64) -> Self {
        let z = (-bandwidth * dt).exp();
        Self {
            model: *model,
            dt,
            l1: 1.0 - z * z,
            l2: (1.0 - z) * (1.0 - z) / dt,
            v_hat: [0.0; 3],
            d_hat: [0.0; 3],
            has_prev: false,
            prev_v: [0.0; 3],
            prev_eta: [0.0; 3],
            prev_thrust: 0.0,
            prev_sat: [0.0; 3],
        }
    }

    fn nominal_acc(&self, v: [f64; 3], eta: [f64; 3], thrust: f64) -> [f64; 3] {
        let m = self.model.m;
        let r = r_e3(eta);
        let drag = self.model.drag_force(v);
        std::array::from_fn(|i| {
            thrust / m * r[i] + drag[i] / m - if i == 2 { self.model.g } else { 0.0 }
        })
    }

    /// Takes the measurement at `t_k`; returns the estimate `d_hat` to use at this step.
    pub fn update(&mut self, v: [f64; 3], eta: [f64; 3]) -> [f64; 3] {
        if !self.has_prev {
            self.v_hat = v;
            return self.d_hat;
        }
        let a0 = self.nominal_acc(self.prev_v, self.prev_eta, self.prev_thrust);
        let a1 = self.nominal_acc(v, eta, self.prev_thrust);
        for i in 0..3 {
            let pred = self.v_hat[i] + self.dt * (0.5 * (a0[i] + a1[i]) + self.d_hat[i]);
            let e = v[i] - pred;
            self.v_hat[i] = pred + self.l1 * e;
            let mut d_new = self.d_hat;
            d_new[i] += self.l2 * e;
            if !self.winds_up(v, eta[2], d_new) {
                self.d_hat = d_new;
            }
        }
        self.d_hat
    }

    /// Whether moving the estimate to `d_new` pushes an input that sits at a bound further out
    /// (the re-targeted input's change, at zero reference acceleration and the measured
    /// velocity and yaw).
    fn winds_up(&self, v: [f64; 3], psi: f64, d_new: [f64; 3]) -> bool {
        if self.prev_sat.iter().all(|s| *s == 0.0) {
            return false;
        }
        let f = |d| {
            let (t, p, q) = flat_thrust_angles(&self.model, [0.0; 3], v, psi, d);
            [t, p, q]
        };
        let (old, new) = (f(self.d_hat), f(d_new));
        (0..3).any(|c| self.prev_sat[c] * (new[c] - old[c]) > 0.0)
    }

    /// Records which of the applied `[T, phi*, theta*]` sit at a bound (`-1`, `0`, `1`).
    pub fn record_saturation(&mut self, sat: [f64; 3]) {
        self.prev_sat = sat;
    }

    /// Sets the estimate before the first sample (`TwoLayerMpc::set_previous_thrust`). Ignored
    /// after the first sample.
    pub fn set_prior(&mut self, d: [f64; 3]) {
        if !self.has_prev {
            self.d_hat = d;
        }
    }

    /// Records what was measured and applied at `t_k`, for the prediction to `t_{k+1}`.
    pub fn record(&mut self, v: [f64; 3], eta: [f64; 3], thrust: f64) {
        self.has_prev = true;
        self.prev_v = v;
        self.prev_eta = eta;
        self.prev_thrust = thrust;
    }

    pub fn d_hat(&self) -> [f64; 3] {
        self.d_hat
    }

    pub fn reset(&mut self) {
        self.v_hat = [0.0; 3];
        self.d_hat = [0.0; 3];
        self.has_prev = false;
        self.prev_v = [0.0; 3];
        self.prev_eta = [0.0; 3];
        self.prev_thrust = 0.0;
        self.prev_sat = [0.0; 3];
    }

    pub fn save(&self, out: &mut Vec<f64>) {
        out.extend_from_slice(&self.v_hat);
        out.extend_from_slice(&self.d_hat);
        out.push(if self.has_prev { 1.0 } else { 0.0 });
        out.extend_from_slice(&self.prev_v);
        out.extend_from_slice(&self.prev_eta);
        out.push(self.prev_thrust);
        out.extend_from_slice(&self.prev_sat);
    }

    pub fn load(&mut self, s: &[f64]) {
        self.v_hat.copy_from_slice(&s[0..3]);
        self.d_hat.copy_from_slice(&s[3..6]);
        self.has_prev = s[6] != 0.0;
        self.prev_v.copy_from_slice(&s[7..10]);
        self.prev_eta.copy_from_slice(&s[10..13]);
        self.prev_thrust = s[13];
        self.prev_sat.copy_from_slice(&s[14..17]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A constant acceleration disturbance on the nominal model is learnt with no offset.
    #[test]
    fn learns_a_constant_disturbance() {
        let p = QuadParams::default();
        let dt = 0.01;
        let mut obs = DisturbanceObserver::new(&p, dt, OBSERVER_BANDWIDTH);
        let d = [0.3, -0.2, 0.1];
        let eta = [0.02, -0.01, 0.0];
        let thrust = p.hover_thrust();
        let mut v = [0.0; 3];
        for _ in 0..1000 {
            let est = obs.update(v, eta);
            let _ = est;
            obs.record(v, eta, thrust);
            // Truth: the same nominal model plus d, fine RK2 over the sample.
            let k = 100;
            let h = dt / k as f64;
            for _ in 0..k {
                let a = obs.nominal_acc(v, eta, thrust);
                let vm: [f64; 3] = std::array::from_fn(|i| v[i] + 0.5 * h * (a[i] + d[i]));
                let am = obs.nominal_acc(vm, eta, thrust);
                v = std::array::from_fn(|i| v[i] + h * (am[i] + d[i]));
            }
        }
        let est = obs.update(v, eta);
        for i in 0..3 {
            assert!(
                (est[i] - d[i]).abs() < 1e-3,
                "axis {i}: {} vs {}",
                est[i],
                d[i]
            );
        }
    }
}
