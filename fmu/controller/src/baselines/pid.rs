//! Cascaded PID baseline (docs/design.md §8), see the [module docs](super) for the structure and gains.
//!
//! Position loop, per inertial axis `i`, with `e = xi_ref - xi`, `e_dot = xi_dot_ref - xi_dot`:
//!
//! `a_d,i = acc_ref,i + Kp e_i + Kd e_dot,i + Ki I_i`,  `I_i = sum e_i dt` (anti-windup below),
//!
//! mapped to `(T, phi_d, theta_d)` by the flat map `flat_thrust_angles(model, a_d, xi_dot,
//! psi_ref, 0)` (docs/design.md §4): `a = a_d + g e3 - F_drag(xi_dot)/m`, so the nominal drag at the
//! *measured* velocity is cancelled and the position error obeys `e_ddot = -(Kp e + Kd e_dot +
//! Ki I) + (unmodelled force)/m` while the attitude follows. With `e_ddot + Kd e_dot + Kp e +
//! Ki ∫e = 0` the characteristic polynomial `s^3 + Kd s^2 + Kp s + Ki` is placed at
//! `(s + lambda)(s^2 + 2 zeta omega s + omega^2)`: `Kd = lambda + 2 zeta omega`,
//! `Kp = omega^2 + 2 zeta omega lambda`, `Ki = lambda omega^2`.
//!
//! The angles are saturated first. While a tilt is clipped, the flat thrust `m|a|` would turn
//! the horizontal demand the tilt bound refuses into vertical acceleration; the thrust is then
//! the one whose vertical component at the clipped angles gives the desired vertical
//! acceleration, `T = m a_z / (R e3)_z` (vertical priority; equal to `m|a|` when nothing is
//! clipped). Then `T` is saturated.
//!
//! Attitude loop through the CTC (`eta_ddot = tau'`), per axis:
//! `tau'_i = eta_ddot_ref,i + Kp_a (eta_d,i - eta_i) + Kd_a (eta_dot_ref,i - eta_dot_i)`, with
//! `eta_d = [phi_d, theta_d, psi_ref]`: the error is `e_ddot + Kd_a e_dot + Kp_a e = 0`,
//! `Kp_a = omega_a^2`, `Kd_a = 2 zeta_a omega_a`.

use super::{
    Clipped, HELD_LEN, Held, OutputLimits, output, saturate_angles, saturate_inner_and_ctc,
    saturate_thrust, validate, wrap_angle,
};
use crate::controller::{Controller, ControllerError, ControllerKind, Diagnostics};
use crate::reference::{Reference, flat_thrust_angles};
use crate::tuning::Tuning;
use quad_model::kinematics::{eta_dot_from_omega, r_e3};
use quad_model::{QuadParams, State, Wrench};
use std::sync::Arc;
use std::time::Instant;

/// Gains of the cascaded PID (SI units: `s^-2`, `s^-1`, `s^-3`; index = axis x, y, z or
/// phi, theta, psi).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidGains {
    pub pos_kp: [f64; 3],
    pub pos_kd: [f64; 3],
    pub pos_ki: [f64; 3],
    /// Bound of the integral action `|Ki I|` (m/s^2).
    pub pos_i_max: [f64; 3],
    pub att_kp: [f64; 3],
    pub att_kd: [f64; 3],
}

/// Position poles: `omega = 1 rad/s`, `zeta = 0.7`, integrator pole `lambda = 0.5 rad/s`.
const POS_OMEGA: f64 = 1.0;
const POS_ZETA: f64 = 0.7;
const POS_LAMBDA: f64 = 0.5;
/// Attitude poles: double pole at `-5 rad/s` (`omega_a = 5 rad/s`, 5x the position loop,
/// `zeta_a = 1`).
const ATT_OMEGA: f64 = 5.0;
const ATT_ZETA: f64 = 1.0;

// Bandwidth separation of the module docs, checked at compile time.
const _: () = assert!(ATT_OMEGA >= 4.0 * POS_OMEGA);

const POS_KP: f64 = POS_OMEGA * POS_OMEGA + 2.0 * POS_ZETA * POS_OMEGA * POS_LAMBDA;
const POS_KD: f64 = POS_LAMBDA + 2.0 * POS_ZETA * POS_OMEGA;
const POS_KI: f64 = POS_LAMBDA * POS_OMEGA * POS_OMEGA;

impl PidGains {
    /// The documented default (see the [module docs](super)).
    pub const DEFAULT: PidGains = PidGains {
        pos_kp: [POS_KP; 3],
        pos_kd: [POS_KD; 3],
        pos_ki: [POS_KI; 3],
        pos_i_max: [1.0; 3],
        att_kp: [ATT_OMEGA * ATT_OMEGA; 3],
        att_kd: [2.0 * ATT_ZETA * ATT_OMEGA; 3],
    };

    fn validate(&self) -> Result<(), ControllerError> {
        let all = self
            .pos_kp
            .iter()
            .chain(&self.pos_kd)
            .chain(&self.pos_ki)
            .chain(&self.pos_i_max)
            .chain(&self.att_kp)
            .chain(&self.att_kd);
        if all.into_iter().any(|g| !(g.is_finite() && *g >= 0.0)) {
            return Err(ControllerError::Config(
                "every PID gain must be finite and >= 0".into(),
            ));
        }
        Ok(())
    }
}

impl Default for PidGains {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Length of a saved PID state: the held outputs and the three integrators.
const SAVE_LEN: usize = HELD_LEN + 3;

/// Cascaded PID with reference feed-forward (docs/design.md §8).
#[derive(Clone, Debug)]
pub struct Pid {
    model: QuadParams,
    reference: Arc<Reference>,
    dt: f64,
    lim: OutputLimits,
    gains: PidGains,
    held: Held,
    /// Position-error integrals `sum e dt` (m s).
    integ: [f64; 3],
}

impl Pid {
    /// The PID with [`PidGains::DEFAULT`].
    pub fn new(
        tuning: &Tuning,
        model: &QuadParams,
        reference: Arc<Reference>,
    ) -> Result<Pid, ControllerError> {
        Self::with_gains(tuning, model, reference, PidGains::DEFAULT)
    }

    pub fn with_gains(
        tuning: &Tuning,
        model: &QuadParams,
        reference: Arc<Reference>,
        gains: PidGains,
    ) -> Result<Pid, ControllerError> {
        let lim = validate(tuning, model)?;
        gains.validate()?;
        Ok(Pid {
            model: *model,
            reference,
            dt: tuning.dt,
            lim,
            gains,
            held: Held::hover(model),
            integ: [0.0; 3],
        })
    }

    pub fn gains(&self) -> &PidGains {
        &self.gains
    }

    /// Integral term bound on `I` for axis `i` (`|Ki I| <= i_max`).
    fn clamp_integ(&self, i: usize, v: f64) -> f64 {
        let ki = self.gains.pos_ki[i];
        if ki > 0.0 {
            let b = self.gains.pos_i_max[i] / ki;
            v.clamp(-b, b)
        } else {
            0.0
        }
    }

    /// Conditional integration (anti-windup): an axis's integrator is frozen while the command it
    /// drives is clipped (the tilt for x and y, the thrust for z), and `|Ki I|` is clamped to
    /// `pos_i_max`. A non-finite error leaves the integrator unchanged.
    fn integrate(&mut self, e: [f64; 3], clipped: Clipped) {
        let tilt = clipped.angles[0] || clipped.angles[1];
        let frozen = [tilt, tilt, clipped.thrust];
        for i in 0..3 {
            let next = self.integ[i] + e[i] * self.dt;
            if !frozen[i] && next.is_finite() {
                self.integ[i] = self.clamp_integ(i, next);
            }
        }
    }
}

impl Controller for Pid {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Pid
    }

    fn step(&mut self, t: f64, y: &State) -> (Wrench, Diagnostics) {
        let start = Instant::now();
        let r = self.reference.sample(t);
        let g = &self.gains;
        let psi_ref = r.eta[2];
        let eta_dot = eta_dot_from_omega(y.eta, y.omega);

        // Position loop → desired acceleration → (T, phi_d, theta_d) by the flat map.
        let e: [f64; 3] = std::array::from_fn(|i| r.pos[i] - y.pos[i]);
        let a_d: [f64; 3] = std::array::from_fn(|i| {
            r.acc[i]
                + g.pos_kp[i] * e[i]
                + g.pos_kd[i] * (r.vel[i] - y.vel[i])
                + g.pos_ki[i] * self.integ[i]
        });
        let (t_flat, phi_raw, theta_raw) =
            flat_thrust_angles(&self.model, a_d, y.vel, psi_ref, [0.0; 3]);
        let clipped_angles = saturate_angles([phi_raw, theta_raw], &mut self.held, &self.lim);
        // Vertical priority under a clipped tilt: the flat thrust m|a| would spend the part of the
        // horizontal demand the tilt bound refuses on vertical acceleration instead (a climb of
        // metres from a 1 m horizontal step). Ask for the thrust whose vertical component at the
        // clipped angles gives the desired vertical acceleration: `T (R e3)_z = m a_z`, `a` the
        // flat map's `a_d + g e3 - F_drag(xi_dot)/m`. Unclipped, `R e3 = a/|a|` and this is `m|a|`.
        let t_raw = if clipped_angles[0] || clipped_angles[1] {
            let a_z = a_d[2] + self.model.g - self.model.drag_force(y.vel)[2] / self.model.m;
            let cz = r_e3([self.held.angles[0], self.held.angles[1], psi_ref])[2];
            if cz > 0.1 {
                self.model.m * a_z / cz
            } else {
                t_flat
            }
        } else {
            t_flat
        };
        let clipped_thrust =
            saturate_thrust(t_raw, &mut self.held, &self.lim, self.model.hover_thrust());
        let clipped = Clipped {
            thrust: clipped_thrust,
            angles: clipped_angles,
        };

        self.integrate(e, clipped);

        // Attitude loop through the CTC.
        let eta_d = [self.held.angles[0], self.held.angles[1], psi_ref];
        let g = &self.gains;
        let raw: [f64; 3] = std::array::from_fn(|i| {
            r.eta_ddot[i]
                + g.att_kp[i] * wrap_angle(eta_d[i] - y.eta[i])
                + g.att_kd[i] * (r.eta_dot[i] - eta_dot[i])
        });
        let tau =
            saturate_inner_and_ctc(raw, y.eta, eta_dot, &mut self.held, &self.lim, &self.model);
        output(&self.held, tau, start.elapsed().as_secs_f64())
    }

    fn set_previous_thrust(&mut self, thrust: f64) {
        // The held output is the u_{-1} of the thrust rate clamp; keep it inside the box.
        if thrust.is_finite() {
            self.held.thrust = thrust.clamp(self.lim.t_min, self.lim.t_max);
        }
    }

    fn reset(&mut self) {
        self.held = Held::hover(&self.model);
        self.integ = [0.0; 3];
    }

    /// `[T, phi_d, theta_d, tau'_phi, tau'_theta, tau'_psi, I_x, I_y, I_z]`.
    fn save_state(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(SAVE_LEN);
        self.held.write(&mut v);
        v.extend_from_slice(&self.integ);
        v
    }

    fn load_state(&mut self, s: &[f64]) -> Result<(), ControllerError> {
        if s.len() != SAVE_LEN {
            return Err(ControllerError::State(format!(
                "the PID state has {SAVE_LEN} values, got {}",
                s.len()
            )));
        }
        let held = Held::read(&s[..HELD_LEN], &self.lim)?;
        let mut integ = [0.0; 3];
        for i in 0..3 {
            let v = s[HELD_LEN + i];
            if !(v.is_finite() && self.clamp_integ(i, v) == v) {
                return Err(ControllerError::State(format!(
                    "PID integrator {i} = {v} m s is non-finite or beyond its anti-windup bound"
                )));
            }
            integ[i] = v;
        }
        self.held = held;
        self.integ = integ;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::test_support as ts;

    fn make(t: &Tuning, m: &QuadParams, r: Arc<Reference>) -> Box<dyn Controller> {
        Box::new(Pid::new(t, m, r).expect("PID"))
    }

    /// The gains are the documented pole placement: `s^3 + Kd s^2 + Kp s + Ki` vanishes at
    /// `-lambda` and at `-zeta omega +- j omega sqrt(1 - zeta^2)`; `s^2 + Kd_a s + Kp_a` at its pair.
    #[test]
    fn gains_place_the_documented_poles() {
        let g = PidGains::DEFAULT;
        let cubic = |s: (f64, f64)| {
            // Complex Horner evaluation of s^3 + Kd s^2 + Kp s + Ki.
            let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
            let mut acc = (1.0, 0.0);
            for c in [g.pos_kd[0], g.pos_kp[0], g.pos_ki[0]] {
                acc = mul(acc, s);
                acc.0 += c;
            }
            (acc.0 * acc.0 + acc.1 * acc.1).sqrt()
        };
        let wd = POS_OMEGA * (1.0 - POS_ZETA * POS_ZETA).sqrt();
        assert!(cubic((-POS_LAMBDA, 0.0)) < 1e-12);
        assert!(cubic((-POS_ZETA * POS_OMEGA, wd)) < 1e-12);
        let (kp, kd) = (g.att_kp[0], g.att_kd[0]);
        assert!(
            (kp - ATT_OMEGA * ATT_OMEGA).abs() < 1e-12
                && (kd - 2.0 * ATT_ZETA * ATT_OMEGA).abs() < 1e-12
        );
    }

    #[test]
    fn rejects_bad_gains_and_hover_outside_the_thrust_bounds() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let r = ts::reference(&t, &m);
        let mut g = PidGains::DEFAULT;
        g.att_kd[1] = f64::NAN;
        assert!(Pid::with_gains(&t, &m, r.clone(), g).is_err());
        let heavy = QuadParams { m: 1.0, ..m };
        let e = Pid::new(&t, &heavy, r).unwrap_err().to_string();
        assert!(e.contains("hover thrust"), "{e}");
    }

    // The checks every baseline must pass (test_support).
    crate::baselines::common_tests!(make);

    /// Conditional integration: a clipped tilt freezes x and y, a clipped thrust freezes z; an
    /// unclipped axis integrates `e dt` up to the clamp `|Ki I| <= pos_i_max`; NaN is ignored.
    #[test]
    fn anti_windup_freezes_clipped_axes_and_clamps() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let mut c = Pid::new(&t, &m, ts::reference(&t, &m)).expect("PID");
        let e = [0.1, -0.2, 0.3];
        let dt = t.dt;
        c.integrate(e, Clipped::default());
        assert_eq!(c.integ, [0.1 * dt, -0.2 * dt, 0.3 * dt]);
        let before = c.integ;
        c.integrate(
            e,
            Clipped {
                thrust: false,
                angles: [false, true],
            },
        );
        assert_eq!(c.integ, [before[0], before[1], before[2] + 0.3 * dt]);
        let before = c.integ;
        c.integrate(
            e,
            Clipped {
                thrust: true,
                angles: [false; 2],
            },
        );
        assert_eq!(
            c.integ,
            [before[0] + 0.1 * dt, before[1] - 0.2 * dt, before[2]]
        );
        let before = c.integ;
        c.integrate([f64::NAN, f64::INFINITY, 0.0], Clipped::default());
        assert_eq!(c.integ, before);
        for _ in 0..100_000 {
            c.integrate([10.0, -10.0, 10.0], Clipped::default());
        }
        for i in 0..3 {
            let action = c.gains.pos_ki[i] * c.integ[i];
            assert!(
                (action.abs() - c.gains.pos_i_max[i]).abs() < 1e-12,
                "axis {i}: {action}"
            );
        }
    }

    /// Over a long saturated transient (a 1 m step) the integral action never leaves its clamp.
    #[test]
    fn integral_action_stays_bounded_on_a_step() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let r = ts::reference(&t, &m);
        let mut c = Pid::new(&t, &m, r.clone()).expect("PID");
        let mut p = ts::plant(&m, &r, [1.0, -1.0, -0.5], ts::CALM);
        for k in 0..600 {
            let y = *p.state();
            let (w, _) = c.step(k as f64 * t.dt, &y);
            p.step(&w, t.dt);
            for i in 0..3 {
                let action = (c.gains.pos_ki[i] * c.integ[i]).abs();
                assert!(
                    action <= c.gains.pos_i_max[i],
                    "step {k} axis {i}: |Ki I| = {action}"
                );
            }
        }
    }

    /// The whole horizontal cascade (x axis, PID + PD through the CTC, deviation from the
    /// reference, sampled at `dt`) is stable, and its least-damped pair has the damping the
    /// module docs give (0.32): the two loops designed separately at damping 0.7 and 1 interact.
    #[test]
    fn horizontal_cascade_is_stable_with_the_documented_damping() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let g = PidGains::DEFAULT;
        let (ad, bd) = ts::axis_model(m.g, t.dt);
        // States [p, v, theta, q, I]; e = -p, I(k+1) = I(k) + e(k) dt,
        // theta_d = (Kp e - Kd v + Ki I)/g, tau' = Ka (theta_d - theta) - Kr q.
        let (kp, kd, ki, ka, kr) = (
            g.pos_kp[0],
            g.pos_kd[0],
            g.pos_ki[0],
            g.att_kp[1],
            g.att_kd[1],
        );
        let f = [-ka * kp / m.g, -ka * kd / m.g, -ka, -kr, ka * ki / m.g];
        let mut cl = nalgebra::DMatrix::<f64>::zeros(5, 5);
        for i in 0..4 {
            for j in 0..4 {
                cl[(i, j)] = ad[(i, j)] + bd[(i, 0)] * f[j];
            }
            cl[(i, 4)] = bd[(i, 0)] * f[4];
        }
        cl[(4, 0)] = -t.dt;
        cl[(4, 4)] = 1.0;
        let (zeta, rho) = ts::damping_of(&cl, t.dt);
        assert!(rho < 1.0, "spectral radius {rho}");
        assert!((zeta - 0.32).abs() < 0.01, "least damping {zeta}");
    }
}
