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
//! `l2 = (1 - z1)(1 - z2)/dt`. Both poles of an axis are placed at `exp(-omega dt)`, with
//! `omega` 18 rad/s horizontally and 0.3 rad/s vertically (docs/design.md §5.6).
//!
//! Anti-windup (docs/design.md §5.6): while the applied `T`, `phi*` or `theta*` sits at a bound, an
//! update of `d_hat` that would push the re-targeted input (the flat map of `a_ref - d_hat`)
//! further past that bound is not taken (conditional integration); the velocity estimate still
//! is. Prior (docs/design.md §5.6, §11): a vehicle held at rest by `T_prev0` has the thrust gain
//! `m g / T_prev0` against the model (another mass): the observer's model applies that gain to
//! every thrust, and the estimate handed out adds what the gain does at the applied thrust.

use crate::reference::flat_thrust_angles;
use quad_model::QuadParams;
use quad_model::kinematics::r_e3;

/// Horizontal observer bandwidth (rad/s): both poles at `exp(-omega dt)`. Scenario 2's 8 s 1-cos
/// gust (mpc_dob IAE, vertical 0.3 rad/s; scenario 1 stays at 0.0020): 12 rad/s 0.0362, 16:
/// 0.0313, 18: 0.0297, 20: 0.0285, 24: 0.0267. At 24 rad/s Dryden sigma_u = 3 m/s breaks an
/// enforced bound on 9 samples; at 18 none does (docs/design.md §5.6).
pub const OBSERVER_BANDWIDTH: f64 = 18.0;

/// Vertical observer bandwidth (rad/s), docs/design.md §5.6. The thrust may change by only
/// 0.3 N/s (Table 1), so a vertical estimate that follows turbulence at 12 rad/s asks for thrust
/// ramps the actuator cannot make, and the vertical loop falls into a rate-saturated cycle
/// (Dryden sigma_u = 1.5 m/s: 7 of 20 seeds). A mass other than the model's is taken by the
/// thrust gain of the prior (`set_held_thrust`), not by this estimate, so it may be slow.
/// Mean Dryden IAE over 20 seeds at sigma_u = 1.5 m/s (horizontal 12 rad/s): vertical 12 rad/s
/// 1.79, 2: 0.29, 1: 0.21, 0.5: 0.179, 0.3: 0.173 (`mpc`: 0.180).
pub const OBSERVER_BANDWIDTH_Z: f64 = 0.3;

/// How the observer is set up: per-axis bandwidth (rad/s, `[x, y, z]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverConfig {
    pub bandwidth: [f64; 3],
}

impl ObserverConfig {
    /// The same bandwidth on every axis.
    pub fn uniform(bandwidth: f64) -> Self {
        Self {
            bandwidth: [bandwidth; 3],
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        for (b, axis) in self.bandwidth.iter().zip(["x", "y", "z"]) {
            if !(b.is_finite() && *b > 0.0) {
                return Err(format!(
                    "observer bandwidth {b} rad/s ({axis}) must be finite and > 0"
                ));
            }
        }
        Ok(())
    }
}

impl Default for ObserverConfig {
    fn default() -> Self {
        Self {
            bandwidth: [OBSERVER_BANDWIDTH, OBSERVER_BANDWIDTH, OBSERVER_BANDWIDTH_Z],
        }
    }
}

#[derive(Clone, Debug)]
pub struct DisturbanceObserver {
    model: QuadParams,
    dt: f64,
    l1: [f64; 3],
    l2: [f64; 3],
    v_hat: [f64; 3],
    d_hat: [f64; 3],
    /// Thrust gain `m g / T_prev0` of the vehicle held at rest by `T_prev0` (`set_held_thrust`):
    /// the observer's model takes the thrust as `gain T`, so a plant of another mass is modelled
    /// at every thrust, not only at hover; 1 when `T_prev0` is the model's hover.
    gain: f64,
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
pub const OBSERVER_STATE_LEN: usize = 3 + 3 + 1 + 3 + 3 + 1 + 3 + 1;

impl DisturbanceObserver {
    pub fn new(model: &QuadParams, dt: f64, bandwidth: f64) -> Self {
        Self::with_config(model, dt, &ObserverConfig::uniform(bandwidth))
    }

    /// `cfg` must be valid (`ObserverConfig::validate`).
    pub fn with_config(model: &QuadParams, dt: f64, cfg: &ObserverConfig) -> Self {
        let z = cfg.bandwidth.map(|b| (-b * dt).exp());
        Self {
            model: *model,
            dt,
            l1: z.map(|z| 1.0 - z * z),
            l2: z.map(|z| (1.0 - z) * (1.0 - z) / dt),
            v_hat: [0.0; 3],
            d_hat: [0.0; 3],
            gain: 1.0,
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
        let thrust = self.gain * thrust;
        std::array::from_fn(|i| {
            thrust / m * r[i] + drag[i] / m - if i == 2 { self.model.g } else { 0.0 }
        })
    }

    /// What the thrust gain adds to the nominal model's acceleration at `thrust`, `eta`.
    fn gain_part(&self, eta: [f64; 3], thrust: f64) -> [f64; 3] {
        if self.gain == 1.0 {
            return [0.0; 3];
        }
        let r = r_e3(eta);
        let k = (self.gain - 1.0) * thrust / self.model.m;
        r.map(|c| k * c)
    }

    /// Takes the measurement at `t_k`; returns the estimate `d_hat` to use at this step.
    pub fn update(&mut self, v: [f64; 3], eta: [f64; 3]) -> [f64; 3] {
        if !self.has_prev {
            self.v_hat = v;
            return self.handed_out(eta, self.prev_thrust);
        }
        let a0 = self.nominal_acc(self.prev_v, self.prev_eta, self.prev_thrust);
        let a1 = self.nominal_acc(v, eta, self.prev_thrust);
        for i in 0..3 {
            let pred = self.v_hat[i] + self.dt * (0.5 * (a0[i] + a1[i]) + self.d_hat[i]);
            let e = v[i] - pred;
            self.v_hat[i] = pred + self.l1[i] * e;
            let mut d_new = self.d_hat;
            d_new[i] += self.l2[i] * e;
            if !self.winds_up(v, eta[2], d_new) {
                self.d_hat = d_new;
            }
        }
        self.handed_out(eta, self.prev_thrust)
    }

    /// The estimate the MPC takes as its constant disturbance: the additive estimate plus the
    /// thrust-gain part at the last applied thrust and the measured attitude.
    fn handed_out(&self, eta: [f64; 3], thrust: f64) -> [f64; 3] {
        let g = self.gain_part(eta, thrust);
        std::array::from_fn(|i| self.d_hat[i] + g[i])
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
        let gp = self.gain_part(self.prev_eta, self.prev_thrust);
        let full = |d: [f64; 3]| -> [f64; 3] { std::array::from_fn(|i| d[i] + gp[i]) };
        let (old, new) = (f(full(self.d_hat)), f(full(d_new)));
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

    /// Before the first sample (ignored after it): the vehicle is held at rest by `thrust`
    /// (> 0), so its thrust acts as `gain T` with `gain = m g / thrust` (a mass other than the
    /// model's): the additive estimate starts at zero and the thrust-gain part hands out
    /// `g - thrust/m` at rest, the same prior as `set_prior`'s.
    pub fn set_held_thrust(&mut self, thrust: f64) {
        if !self.has_prev && thrust.is_finite() && thrust > 0.0 {
            self.gain = self.model.hover_thrust() / thrust;
            self.prev_thrust = thrust;
            self.d_hat = [0.0; 3];
        }
    }

    /// Records what was measured and applied at `t_k`, for the prediction to `t_{k+1}`.
    pub fn record(&mut self, v: [f64; 3], eta: [f64; 3], thrust: f64) {
        self.has_prev = true;
        self.prev_v = v;
        self.prev_eta = eta;
        self.prev_thrust = thrust;
    }

    /// The additive estimate (without the thrust-gain part).
    pub fn d_hat(&self) -> [f64; 3] {
        self.d_hat
    }

    pub fn reset(&mut self) {
        self.v_hat = [0.0; 3];
        self.d_hat = [0.0; 3];
        self.gain = 1.0;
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
        out.push(self.gain);
    }

    pub fn load(&mut self, s: &[f64]) {
        self.v_hat.copy_from_slice(&s[0..3]);
        self.d_hat.copy_from_slice(&s[3..6]);
        self.has_prev = s[6] != 0.0;
        self.prev_v.copy_from_slice(&s[7..10]);
        self.prev_eta.copy_from_slice(&s[10..13]);
        self.prev_thrust = s[13];
        self.prev_sat.copy_from_slice(&s[14..17]);
        self.gain = s[17];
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

    /// A plant of another mass, held at rest by its own hover thrust before the start: the
    /// estimate handed out is the plant's disturbance against the model at the thrust applied
    /// over the last sample, from the first sample on (the thrust-gain part swings by 0.03 m/s^2
    /// here; the additive estimate takes only the drag's share of the mass).
    #[test]
    fn held_thrust_models_another_mass_at_every_thrust() {
        let p = QuadParams::default();
        let dt = 0.01;
        let f = 1.06;
        let mut obs = DisturbanceObserver::new(&p, dt, OBSERVER_BANDWIDTH);
        obs.set_held_thrust(f * p.hover_thrust());
        let eta = [0.03, -0.02, 0.1];
        let r = r_e3(eta);
        let mut v = [0.0; 3];
        let mut thrust = f * p.hover_thrust();
        for k in 0..300 {
            let est = obs.update(v, eta);
            // The plant's acceleration minus the model's at the thrust of the last sample.
            let drag = p.drag_force(v);
            let d_true: [f64; 3] =
                std::array::from_fn(|i| (thrust * r[i] + drag[i]) * (1.0 / (f * p.m) - 1.0 / p.m));
            for i in 0..3 {
                assert!(
                    (est[i] - d_true[i]).abs() < 2e-3,
                    "step {k} axis {i}: {} vs {}",
                    est[i],
                    d_true[i]
                );
            }
            thrust = p.hover_thrust() * (1.0 + 0.05 * (k as f64 * 0.05).sin());
            obs.record(v, eta, thrust);
            for _ in 0..100 {
                let drag = p.drag_force(v);
                let a: [f64; 3] = std::array::from_fn(|i| {
                    (thrust * r[i] + drag[i]) / (f * p.m) - if i == 2 { p.g } else { 0.0 }
                });
                v = std::array::from_fn(|i| v[i] + dt / 100.0 * a[i]);
            }
        }
    }
}
