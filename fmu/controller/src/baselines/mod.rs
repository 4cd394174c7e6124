//! Baselines of `docs/design.md §8`: a cascaded PID, an LQR and the geometric SE(3) tracking
//! controller of Lee, Leok and McClamroch ([`se3`]), on the same plant, reference and actuator
//! limits as the two-layer MPC, behind the same [`Controller`](crate::Controller) interface.
//!
//! All three have the MPC's two-stage structure (for SE(3), the inner stage's `tau'` is the
//! `eta_ddot` its geometric torque implies, see [`se3`]):
//!
//! 1. **Outer (position) stage** → `(T, phi_d, theta_d)`, saturated to the *attitude layer's*
//!    bounds of the tuning: `T in [t_min, t_max]`, `|T(k) - T(k-1)| <= dt_max`,
//!    `|phi_d|, |theta_d| <= angle_max`, per-step change `<= dangle_max`.
//!    The rate bounds are taken against the previous *applied* (saturated) value, starting from
//!    hover `(m g, 0, 0)` (docs/design.md §7).
//! 2. **Inner (attitude) stage** → `tau'` with `eta_d = [phi_d, theta_d, psi_ref]` and the flat
//!    `eta_dot_ref`, `eta_ddot_ref` (docs/design.md §6: flat `eta_dot_ref`), saturated to the *torque
//!    layer's* hard input bounds `|tau'| <= taup_max`, per-step change `<= dtaup_max` (from
//!    `tau' = 0`), then `tau = M(eta) tau' + V(eta, eta_dot)` (CTC, eq. 11).
//!
//! The per-step clamp is `clamp(clamp(v, prev - d, prev + d), lo, hi)`: since `prev` is always
//! inside `[lo, hi]` (it was produced by the same clamp, or is hover), the result satisfies both
//! the magnitude and the rate bound exactly, so the baselines never break an enforced *input*
//! bound. The measured-angle bounds of the torque layer (soft in the MPC) are not enforced by
//! either baseline; they are only counted.
//!
//! # PID gains ([`pid::PidGains::DEFAULT`])
//!
//! Pole placement on the linear loops the CTC and the flat map produce (`eta_ddot = tau'`,
//! `xi_ddot = a_d` once the drag is cancelled), with bandwidth separation between the loops:
//!
//! | loop | law | gains | poles of the loop alone |
//! |---|---|---|---|
//! | attitude (phi, theta, psi) | PD through the CTC, flat `eta_ddot_ref` fed forward | `Kp = 25 s^-2`, `Kd = 10 s^-1` | double pole at `-5 rad/s` (`omega_a = 5`, `zeta = 1`) |
//! | position (x, y, z) | PID, flat `acc_ref` fed forward | `Kp = 1.7 s^-2`, `Kd = 1.9 s^-1`, `Ki = 0.5 s^-3`, `|Ki I| <= 1 m/s^2` | `omega = 1 rad/s`, `zeta = 0.7`, integrator pole `-0.5 rad/s` |
//!
//! Why these numbers. The bounds, not the plant, set them: the torque layer's
//! `|tau'| <= 17 deg/s^2` is the attitude loop's whole authority, and the flat `eta_ddot_ref`
//! already uses most of it (docs/design.md §9b).
//! - **Attitude `omega_a = 5 rad/s`.** `Kp = 25` reaches the `tau'` bound at an angle error of
//!   0.68 degree. A stiffer loop saturates at smaller errors and then acts like a late-switching
//!   bang-bang controller: the angle overshoots its command by several degrees, and the position
//!   loop around it falls into a growing oscillation (`omega_a = 8`: divergence from a 1 m
//!   offset). A softer one leaves too little separation (`omega_a = 3`: the cascade is nearly
//!   undamped). Critically damped because the saturated loop overshoots more with less damping.
//! - **Position `omega = omega_a / 5 = 1 rad/s`, `zeta = 0.7`, integrator pole at
//!   `omega/2`.** The integrator removes the slowly varying part of the gust's drag in
//!   scenario 2 (about 0.34 m/s^2 per horizontal axis at its peak), which the feed-forward does
//!   not know. Its clamp is three times that drag.
//! - **The cascade.** Separation is not independence: the horizontal cascade (position PID
//!   around the attitude PD, 5th order per axis) has its least-damped pair at `zeta = 0.32`
//!   (`-0.60 ± 1.77j` in the continuous approximation; checked in the sampled loop by a unit
//!   test). With `|Kp_a| <= 25` no choice of the position gains that rejects the gust well does
//!   much better (the best found was about 0.5, at the price of a 0.41 m error in scenario 2).
//!
//! Measured with the in-process study (`study::run_with`, default tuning and its bound-aware
//! reference; the last column from rest at an offset `(d, -d, -d/2)` m from the reference start,
//! scenario 1). The test `pid_gain_choice` in `tests/baselines.rs` prints this table:
//!
//! | `omega`, `zeta`, `omega_a`, `zeta_a` | cascade damping | scen. 1 IAE | scen. 2 IAE | scen. 2 max err | max err after 7 s from `d = 0.1 / 0.3 / 1` m |
//! |---|---|---|---|---|---|
//! | **1, 0.7, 5, 1 (default)** | **0.32** | **0.0077** | **1.109** | **0.263 m** | **0.008 / 0.026 / 0.046 m** |
//! | 1, 0.7, 3, 1 | 0.02 | 0.0114 | 1.347 | 0.327 m | 0.079 / 0.236 / 0.602 m |
//! | 1, 0.7, 8, 1 | 0.74 | 0.0073 | 1.026 | 0.245 m | 0.007 / 0.023 / 3.703 m |
//! | 1, 1, 4, 1 | 0.15 | 0.0063 | 0.849 | 0.221 m | 0.013 / 0.038 / 0.121 m |
//! | 0.8, 0.7, 5, 1 | 0.50 | 0.0097 | 1.605 | 0.406 m | 0.014 / 0.043 / 0.088 m |
//! | 1.5, 0.7, 7.5, 1 | 0.32 | 0.0040 | 0.443 | 0.099 m | 3.359 / 1.690 / 2.478 m |
//! | 2, 0.9, 8, 0.8 | 0.20 | 0.0020 | 0.198 | 0.043 m | 5.090 / 2.283 / 4.271 m |
//!
//! The faster pairs track the two scenarios better only because both start exactly on a
//! reference designed to fit the bounds, so nothing saturates; from a 10 cm offset they
//! diverge. The default keeps the separation, the damping of each loop, and recovery from a
//! 1 m offset, at the price of tracking the gust less tightly.
//!
//! Anti-windup: conditional integration (an axis's integrator is frozen while the command it
//! drives is clipped, by magnitude or rate: the tilt for x and y, the thrust for z) plus the
//! clamp. While the tilt is clipped, the thrust gives priority to the vertical acceleration
//! (see [`pid`]); without that, a 1 m horizontal offset made the quadcopter climb by metres.
//!
//! # LQR gains
//!
//! Computed in [`lqr::Lqr::new`] from the DARE ([`crate::riccati`]) on the MPC layers' own
//! linear models and weights; see [`lqr`] for the models and the resulting gains.
//!
//! # SE(3) gains ([`se3::Se3Gains::DEFAULT`])
//!
//! The PID's procedure (`docs/design.md §8`: same bounds; the gains by pole placement with
//! bandwidth separation, then chosen on the same closed-loop measurements). Near the reference
//! Lee's law linearises to a PD position loop around a PD attitude loop (`e_R` is the small-angle
//! attitude error, `e_w` its rate), so the gains, per unit mass and inertia as in RotorPy, come
//! from the poles of each loop alone:
//!
//! | loop | law | gains | poles of the loop alone |
//! |---|---|---|---|
//! | attitude (body roll, pitch, yaw) | `w_dot = -k_R e_R - k_w e_w` + feed-forward | `k_R = 36 s^-2`, `k_w = 15.6 s^-1` | `omega_a = 6 rad/s`, `zeta_a = 1.3` |
//! | position (x, y, z) | `F_des/m = -k_x e_x - k_v e_v + acc_ref + g e3 - F_drag/m` | `k_x = 1.96 s^-2`, `k_v = 2.52 s^-1` | `omega = 1.4 rad/s`, `zeta = 0.9` |
//!
//! The candidates keep `omega_a >= 4 omega` (checked at compile time) and are measured as the
//! PID's were: both scenarios from rest on the reference, and from rest at offsets `(d, -d,
//! -d/2)` m in scenario 1 (max error after 7 s). The default is the fastest position loop that
//! recovers from 0.3 m and 1 m with the PID's margins (below 5 cm and 10 cm after 7 s), with a
//! margin in every direction of the grid (`omega` 1.3 to 1.5, `omega_a` 5.5 to 6.5, `zeta_a` 1.2
//! to 1.4 all pass; `examples/se3_gains.rs` runs any pole set). The test `se3_gain_choice` in
//! `tests/baselines.rs` prints this table:
//!
//! | `omega, zeta, omega_a, zeta_a` | cascade damping | scen. 1 IAE | scen. 2 IAE | scen. 2 max err | from 5 cm: IAE, enforced violations | max err after 7 s from d = 0.05 / 0.1 / 0.3 / 1 m |
//! |---|---|---|---|---|---|---|
//! | **1.4, 0.9, 6, 1.3 (default)** | **0.26** | **0.00456** | **0.790** | **0.250 m** | **0.105, 0** | **0.0007 / 0.0010 / 0.0032 / 0.040 m** |
//! | 1.4, 0.9, 6, 1 | 0.35 | 0.00453 | 0.790 | 0.241 m | 0.102, 0 | 0.0006 / 0.0006 / 1.458 / 3.131 m |
//! | 1, 0.9, 5, 1 | 0.44 | 0.00687 | 1.492 | 0.430 m | 0.139, 0 | 0.0011 / 0.0011 / 0.0022 / 0.0055 m |
//! | 1.5, 0.9, 6, 1.2 | 0.26 | 0.00415 | 0.692 | 0.218 m | 0.099, 0 | 0.0006 / 0.0008 / 0.0030 / 0.087 m |
//! | 2, 0.9, 8, 1 | 0.31 | 0.00268 | 0.393 | 0.124 m | 0.076, 0 | 0.0003 / 1.664 / 1.753 / 1.159 m |
//! | RotorPy's gains (2.55, 0.78, 23.3, 1.0) | 0.82 | 0.00192 | 0.243 | 0.079 m | 21.3, 676 | 4.13 / 7.84 / 4.71 / 8.37 m |
//! | 7.07, 0.7, 30, 0.9 | 0.41 | 0.00028 | 0.0317 | 0.011 m | 45.0, 779 | 9.18 / 7.69 / 6.89 / 6.04 m |
//!
//! What the table says:
//! - **The bounds set the bandwidth, as for the PID.** A fast pair tracks the two scenarios far
//!   better only because both start exactly on a reference designed to fit the bounds: at
//!   7.07 rad/s (the outside measurement of this controller: IAE 0.00016 / 0.0314) nothing
//!   saturates there. From 5 cm the position loop asks for 14 degrees of tilt at once; the tilt
//!   is clipped to 5 degrees and 0.1 degree per step, `tau'` to 17 deg/s^2 (of which the flat
//!   `eta_ddot_ref` already uses up to 14.6), the attitude lags its command by a second, and the
//!   loop falls into a saturated oscillation of metres. The outputs stay inside every enforced
//!   *output* bound (the clamp); the violations counted are the measured angles leaving the
//!   torque layer's 10 degree bound. Without the clamp the same controller broke the `tau'` bounds
//!   (113 samples in the outside measurement).
//! - **Attitude damping above 1.** With `zeta_a = 1` the 0.3 m and 1 m offsets are lost at the
//!   same bandwidths: the saturated attitude loop overshoots its clipped command, as the PID docs
//!   describe; 1.2 to 1.4 keep it from doing so.
//! - **No integral action** (Lee's law has none), so the gust of scenario 2 leaves an error of
//!   about `d / k_x`: at the gust's peak its drag is 0.34 m/s^2 per horizontal axis, 0.17 m per
//!   axis at `k_x = 1.96 s^-2`, 0.24 m in the plane (measured 0.25 m), close to the PID's 0.26 m
//!   (which integrates, but at 1 rad/s).
//!
//! # Under the `paper` tuning
//!
//! Both baselines run, keep every output bound, and lose the trajectory in both scenarios
//! (measured: PID IAE 114 / 121, max error 62 / 68 m; LQR IAE 335 / 316, max error 95 m). The
//! printed `tau'` rate bound, 0.1 deg/s^2 per step, lets the angular acceleration change only
//! 10 deg/s^2 per second, a quarter of what the flat reference itself needs (docs/design.md §9b), so no
//! linear loop through it keeps the attitude on its command; the measured angles leave the
//! torque layer's 10 degree bound at most samples.
//!
//! # Safety
//!
//! `step` allocates nothing (fixed-size arrays, the reference is sampled allocation-free).
//! A non-finite intermediate value never reaches the output: the outer stage falls back to
//! hover thrust and held angles, the inner stage to `tau' = 0` (each still rate limited), and a
//! non-finite CTC torque to zero torque. Integrators are only updated with finite values.

pub mod lqr;
pub mod pid;
pub mod se3;

pub use lqr::Lqr;
pub use pid::{Pid, PidGains};
pub use se3::{Se3, Se3Gains};

use crate::controller::{ControllerError, Diagnostics, LayerStats};
use crate::ctc::ctc_torque;
use crate::tuning::Tuning;
use quad_model::{QuadParams, Wrench};

/// The enforced output bounds (the tuning's attitude-layer input bounds and torque-layer hard
/// input bounds), in SI units and radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct OutputLimits {
    pub t_min: f64,
    pub t_max: f64,
    pub dt_max: f64,
    pub angle_max: f64,
    pub dangle_max: f64,
    pub taup_max: f64,
    pub dtaup_max: f64,
}

impl OutputLimits {
    pub(crate) fn from_tuning(t: &Tuning) -> Self {
        Self {
            t_min: t.attitude.t_min,
            t_max: t.attitude.t_max,
            dt_max: t.attitude.dt_max,
            angle_max: t.attitude.angle_max,
            dangle_max: t.attitude.dangle_max,
            taup_max: t.torque.taup_max,
            dtaup_max: t.torque.dtaup_max,
        }
    }
}

/// Checks the configuration both baselines need, naming the thing at fault.
pub(crate) fn validate(
    tuning: &Tuning,
    model: &QuadParams,
) -> Result<OutputLimits, ControllerError> {
    tuning.validate().map_err(ControllerError::Config)?;
    model.validate()?;
    let lim = OutputLimits::from_tuning(tuning);
    let hover = model.hover_thrust();
    if !(lim.t_min <= hover && hover <= lim.t_max) {
        return Err(ControllerError::Config(format!(
            "hover thrust m g = {hover} N is outside the thrust bounds [{}, {}] N: the baselines start from hover",
            lim.t_min, lim.t_max
        )));
    }
    Ok(lim)
}

/// `v` moved at most `d` from `prev`, then into `[lo, hi]`. Returns the value and whether it
/// was clipped.
#[inline]
pub(crate) fn rate_clamp(v: f64, prev: f64, d: f64, lo: f64, hi: f64) -> (f64, bool) {
    let out = v.clamp(prev - d, prev + d).clamp(lo, hi);
    (out, out != v)
}

/// Wraps an angle difference into `[-pi, pi]`.
#[inline]
pub(crate) fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    a - two_pi * (a / two_pi).round()
}

/// The previous saturated outputs: what the rate bounds are taken against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Held {
    pub thrust: f64,
    /// `[phi_d, theta_d]` (rad).
    pub angles: [f64; 2],
    /// `tau'` (rad/s^2).
    pub taup: [f64; 3],
}

/// Number of `f64` of [`Held`] in a saved state.
pub(crate) const HELD_LEN: usize = 6;

impl Held {
    /// Rest/hover (docs/design.md §7): `T = m g`, angles and `tau'` zero.
    pub(crate) fn hover(model: &QuadParams) -> Self {
        Self {
            thrust: model.hover_thrust(),
            angles: [0.0; 2],
            taup: [0.0; 3],
        }
    }

    pub(crate) fn write(&self, out: &mut Vec<f64>) {
        out.push(self.thrust);
        out.extend_from_slice(&self.angles);
        out.extend_from_slice(&self.taup);
    }

    /// Reads what [`Held::write`] wrote, refusing values the clamps could not have produced
    /// (the clamp relies on the previous value lying inside the bounds).
    pub(crate) fn read(s: &[f64], lim: &OutputLimits) -> Result<Self, ControllerError> {
        if s.len() != HELD_LEN {
            return Err(ControllerError::State(format!(
                "held outputs need {HELD_LEN} values, got {}",
                s.len()
            )));
        }
        let h = Self {
            thrust: s[0],
            angles: [s[1], s[2]],
            taup: [s[3], s[4], s[5]],
        };
        if !(lim.t_min <= h.thrust && h.thrust <= lim.t_max) {
            return Err(ControllerError::State(format!(
                "previous thrust {} N is outside [{}, {}] N",
                h.thrust, lim.t_min, lim.t_max
            )));
        }
        for (i, a) in h.angles.iter().enumerate() {
            if a.is_nan() || a.abs() > lim.angle_max {
                return Err(ControllerError::State(format!(
                    "previous angle command {} = {a} rad is outside +-{} rad",
                    ["phi_d", "theta_d"][i],
                    lim.angle_max
                )));
            }
        }
        for (i, v) in h.taup.iter().enumerate() {
            if v.is_nan() || v.abs() > lim.taup_max {
                return Err(ControllerError::State(format!(
                    "previous tau'[{i}] = {v} rad/s^2 is outside +-{} rad/s^2",
                    lim.taup_max
                )));
            }
        }
        Ok(h)
    }
}

/// Which outer outputs the saturation changed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Clipped {
    pub thrust: bool,
    pub angles: [bool; 2],
}

/// Saturates raw angle commands `[phi_d, theta_d]` (non-finite → held angle) into `held`;
/// returns which were clipped.
pub(crate) fn saturate_angles(
    raw_angles: [f64; 2],
    held: &mut Held,
    lim: &OutputLimits,
) -> [bool; 2] {
    let mut clipped = [false; 2];
    for (i, &raw) in raw_angles.iter().enumerate() {
        let raw = if raw.is_finite() { raw } else { held.angles[i] };
        let (a, c) = rate_clamp(
            raw,
            held.angles[i],
            lim.dangle_max,
            -lim.angle_max,
            lim.angle_max,
        );
        held.angles[i] = a;
        clipped[i] = c;
    }
    clipped
}

/// Saturates a raw thrust (non-finite → hover) into `held`; returns whether it was clipped.
pub(crate) fn saturate_thrust(raw_t: f64, held: &mut Held, lim: &OutputLimits, hover: f64) -> bool {
    let raw_t = if raw_t.is_finite() { raw_t } else { hover };
    let (t, clipped) = rate_clamp(raw_t, held.thrust, lim.dt_max, lim.t_min, lim.t_max);
    held.thrust = t;
    clipped
}

/// Saturates the outer stage's raw `(T, phi_d, theta_d)` and stores it in `held`. A non-finite
/// raw value is replaced by hover thrust / the held angle first.
pub(crate) fn saturate_outer(
    raw_t: f64,
    raw_angles: [f64; 2],
    held: &mut Held,
    lim: &OutputLimits,
    hover: f64,
) -> Clipped {
    let angles = saturate_angles(raw_angles, held, lim);
    let thrust = saturate_thrust(raw_t, held, lim, hover);
    Clipped { thrust, angles }
}

/// Saturates the inner stage's raw `tau'` (non-finite → 0), stores it in `held`, and returns
/// the CTC torque (zero if the CTC itself is non-finite, e.g. on a non-finite measurement).
pub(crate) fn saturate_inner_and_ctc(
    raw: [f64; 3],
    eta: [f64; 3],
    eta_dot: [f64; 3],
    held: &mut Held,
    lim: &OutputLimits,
    model: &QuadParams,
) -> [f64; 3] {
    for (i, r) in raw.iter().enumerate() {
        let r = if r.is_finite() { *r } else { 0.0 };
        held.taup[i] = rate_clamp(r, held.taup[i], lim.dtaup_max, -lim.taup_max, lim.taup_max).0;
    }
    let tau = ctc_torque(model, eta, eta_dot, held.taup);
    if tau.iter().all(|v| v.is_finite()) {
        tau
    } else {
        [0.0; 3]
    }
}

/// The command and diagnostics of a step from the held (saturated) outputs.
pub(crate) fn output(held: &Held, tau: [f64; 3], step_time: f64) -> (Wrench, Diagnostics) {
    let na = LayerStats::default();
    (
        Wrench {
            thrust: held.thrust,
            tau,
        },
        Diagnostics {
            phi_star: held.angles[0],
            theta_star: held.angles[1],
            tau_prime: held.taup,
            attitude: na,
            torque: na,
            d_hat: [0.0; 3],
            step_time,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_clamp_respects_both_bounds() {
        // Rate first, then magnitude; prev inside the bounds keeps both satisfied.
        assert_eq!(rate_clamp(10.0, 0.0, 0.5, -1.0, 1.0), (0.5, true));
        assert_eq!(rate_clamp(10.0, 0.8, 0.5, -1.0, 1.0), (1.0, true));
        assert_eq!(rate_clamp(0.1, 0.0, 0.5, -1.0, 1.0), (0.1, false));
        assert_eq!(rate_clamp(-3.0, -0.9, 0.5, -1.0, 1.0), (-1.0, true));
    }

    #[test]
    fn wrap_angle_is_in_range() {
        assert!(
            (wrap_angle(2.5 * std::f64::consts::PI) - 0.5 * std::f64::consts::PI).abs() < 1e-12
        );
        assert!(
            (wrap_angle(3.0 * std::f64::consts::PI).abs() - std::f64::consts::PI).abs() < 1e-12
        );
        assert!((wrap_angle(-0.1) + 0.1).abs() < 1e-15);
        assert!((wrap_angle(2.0 * std::f64::consts::PI + 0.2) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn non_finite_raw_outputs_fall_back_to_hover_and_zero() {
        let model = QuadParams::default();
        let lim = OutputLimits::from_tuning(&Tuning::default_tuning());
        let mut held = Held::hover(&model);
        held.thrust = 5.0;
        held.angles = [0.01, -0.02];
        held.taup = [0.1, 0.0, -0.1];
        saturate_outer(
            f64::NAN,
            [f64::INFINITY, f64::NAN],
            &mut held,
            &lim,
            model.hover_thrust(),
        );
        assert_eq!(held.thrust, 5.0 - lim.dt_max);
        assert_eq!(held.angles, [0.01, -0.02]);
        let tau = saturate_inner_and_ctc(
            [f64::NAN; 3],
            [f64::NAN; 3],
            [0.0; 3],
            &mut held,
            &lim,
            &model,
        );
        assert_eq!(tau, [0.0; 3]);
        assert_eq!(
            held.taup,
            [
                (0.1 - lim.dtaup_max).max(0.0),
                0.0,
                (-0.1 + lim.dtaup_max).min(0.0)
            ]
        );
    }

    #[test]
    fn held_state_rejects_out_of_bound_values() {
        let model = QuadParams::default();
        let lim = OutputLimits::from_tuning(&Tuning::default_tuning());
        let mut v = Vec::new();
        Held::hover(&model).write(&mut v);
        assert_eq!(Held::read(&v, &lim).unwrap(), Held::hover(&model));
        let mut bad = v.clone();
        bad[0] = 100.0;
        assert!(Held::read(&bad, &lim).is_err());
        let mut bad = v.clone();
        bad[2] = f64::NAN;
        assert!(Held::read(&bad, &lim).is_err());
        assert!(Held::read(&v[..5], &lim).is_err());
    }
}

/// The shared checks of `test_support` as `#[test]` functions, for a baseline's test module
/// with a `make` constructor in scope.
#[cfg(test)]
macro_rules! common_tests {
    ($make:ident) => {
        #[test]
        fn step_input_respects_saturation() {
            ts::step_input_respects_saturation($make);
        }

        #[test]
        fn save_load_is_bitwise() {
            ts::save_load_is_bitwise($make);
        }

        #[test]
        fn reset_restores_construction() {
            ts::reset_restores_construction($make);
        }

        #[test]
        fn previous_thrust_is_the_rate_clamps_start() {
            ts::previous_thrust_is_the_rate_clamps_start($make);
        }

        #[test]
        fn non_finite_measurement_is_contained() {
            ts::non_finite_measurement_is_contained($make);
        }

        #[test]
        fn load_state_rejects_bad_input() {
            ts::load_state_rejects_bad_input($make);
        }
    };
}
#[cfg(test)]
pub(crate) use common_tests;

/// Closed-loop helpers shared by the baselines' unit tests.
#[cfg(test)]
pub(crate) mod test_support {
    use crate::controller::{Controller, Diagnostics};
    use crate::reference::{Reference, ReferenceConfig};
    use crate::tuning::Tuning;
    use quad_model::dynamics::rk4_step;
    use quad_model::mixer::{mix, rotor_speeds};
    use quad_model::{QuadParams, State, Wrench};
    use std::sync::Arc;

    /// The docs/design.md §4 reference without derivative limits (the unit tests do not depend on the
    /// bound-aware spline design).
    pub fn reference(tuning: &Tuning, model: &QuadParams) -> Arc<Reference> {
        let cfg = ReferenceConfig {
            n_ctrl: tuning.n_ctrl,
            ..ReferenceConfig::default()
        };
        Arc::new(Reference::new(&cfg, model).expect("docs/design.md §4 reference"))
    }

    /// What the unit tests fly: the nominal equations of motion of `quad-model` with the rotor
    /// clamp, 1 ms RK4 substeps and a constant wind (m/s). The control library never sees the
    /// truth plant (`quad-plant`); the closed-loop studies against it are in `quad-sim`.
    pub struct TestPlant {
        params: QuadParams,
        state: State,
        wind: [f64; 3],
    }

    impl TestPlant {
        pub fn state(&self) -> &State {
            &self.state
        }

        /// Advances by `h` with the command held (as the truth plant does without wind profile).
        pub fn step(&mut self, cmd: &Wrench, h: f64) {
            let u = mix(&self.params, rotor_speeds(&self.params, cmd));
            let n = ((h / 1e-3 - 1e-9).ceil() as u64).max(1);
            for _ in 0..n {
                self.state = rk4_step(&self.params, &self.state, &u, self.wind, h / n as f64);
            }
            assert!(
                self.state.check_finite("test plant").is_ok(),
                "test plant diverged"
            );
        }

        pub fn save_state(&self) -> [f64; 12] {
            self.state.to_array()
        }

        pub fn load_state(&mut self, s: &[f64; 12]) {
            self.state = State::from_array(s);
        }
    }

    /// A plant at rest at the reference start, displaced by `offset` (m), in the constant
    /// `wind` (m/s).
    pub fn plant(
        model: &QuadParams,
        reference: &Reference,
        offset: [f64; 3],
        wind: [f64; 3],
    ) -> TestPlant {
        let r0 = reference.sample(0.0);
        TestPlant {
            params: *model,
            state: State {
                pos: std::array::from_fn(|i| r0.pos[i] + offset[i]),
                ..State::default()
            },
            wind,
        }
    }

    /// A constant north-east wind (m/s), a disturbance for the state tests.
    pub const WIND: [f64; 3] = [-2.0, -2.0, 0.0];
    /// No wind.
    pub const CALM: [f64; 3] = [0.0; 3];

    /// `n` closed-loop steps from step index `k0`, returning every command and diagnostic.
    pub fn run(
        ctrl: &mut dyn Controller,
        plant: &mut TestPlant,
        k0: usize,
        n: usize,
        dt: f64,
    ) -> Vec<(Wrench, Diagnostics)> {
        (k0..k0 + n)
            .map(|k| {
                let y = *plant.state();
                let out = ctrl.step(k as f64 * dt, &y);
                plant.step(&out.0, dt);
                out
            })
            .collect()
    }

    /// Bit pattern of everything a step returns except its wall time.
    pub fn bits(o: &(Wrench, Diagnostics)) -> Vec<u64> {
        let (w, d) = o;
        [
            w.thrust,
            w.tau[0],
            w.tau[1],
            w.tau[2],
            d.phi_star,
            d.theta_star,
        ]
        .iter()
        .chain(&d.tau_prime)
        .map(|v| v.to_bits())
        .collect()
    }

    /// Checks every enforced output bound of the baselines on a run started from hover and
    /// returns how many steps had a clipped output (so a test can require that the bounds were
    /// actually reached).
    pub fn assert_within_bounds(
        out: &[(Wrench, Diagnostics)],
        tuning: &Tuning,
        model: &QuadParams,
    ) -> usize {
        let a = &tuning.attitude;
        let q = &tuning.torque;
        // Rounding of `prev + d` may exceed `d` by an ulp of the value.
        let tol = 1e-12;
        let mut prev_t = model.hover_thrust();
        let mut prev_ang = [0.0; 2];
        let mut prev_tp = [0.0; 3];
        let mut at_bound = 0;
        for (k, (w, d)) in out.iter().enumerate() {
            assert!(
                w.thrust.is_finite() && w.tau.iter().all(|v| v.is_finite()),
                "step {k}: non-finite"
            );
            assert!(
                a.t_min <= w.thrust && w.thrust <= a.t_max,
                "step {k}: T = {}",
                w.thrust
            );
            assert!(
                (w.thrust - prev_t).abs() <= a.dt_max + tol,
                "step {k}: dT = {}",
                w.thrust - prev_t
            );
            let mut hit = (a.t_min == w.thrust || w.thrust == a.t_max)
                || (w.thrust - prev_t).abs() >= a.dt_max - tol;
            for (i, v) in [d.phi_star, d.theta_star].into_iter().enumerate() {
                assert!(v.abs() <= a.angle_max, "step {k}: angle {i} = {v}");
                assert!(
                    (v - prev_ang[i]).abs() <= a.dangle_max + tol,
                    "step {k}: angle {i} rate"
                );
                hit |= v.abs() == a.angle_max || (v - prev_ang[i]).abs() >= a.dangle_max - tol;
                prev_ang[i] = v;
            }
            for (i, &v) in d.tau_prime.iter().enumerate() {
                assert!(v.abs() <= q.taup_max, "step {k}: tau'[{i}] = {v}");
                assert!(
                    (v - prev_tp[i]).abs() <= q.dtaup_max + tol,
                    "step {k}: tau'[{i}] rate"
                );
                hit |= v.abs() == q.taup_max || (v - prev_tp[i]).abs() >= q.dtaup_max - tol;
                prev_tp[i] = v;
            }
            prev_t = w.thrust;
            at_bound += usize::from(hit);
        }
        at_bound
    }

    pub type Make = fn(&Tuning, &QuadParams, Arc<Reference>) -> Box<dyn Controller>;

    /// A 1 m / -1 m / -0.5 m step in the position: every output saturates for a while, and
    /// every bound still holds at every step.
    pub fn step_input_respects_saturation(make: Make) {
        let tuning = Tuning::default_tuning();
        let model = QuadParams::default();
        let r = reference(&tuning, &model);
        let mut c = make(&tuning, &model, r.clone());
        let mut p = plant(&model, &r, [1.0, -1.0, -0.5], CALM);
        let out = run(c.as_mut(), &mut p, 0, 600, tuning.dt);
        let at_bound = assert_within_bounds(&out, &tuning, &model);
        assert!(
            at_bound >= 100,
            "only {at_bound} steps reached a bound: the step did not saturate"
        );
        // The first steps move every saturated output at exactly its rate bound.
        let (w, d) = &out[0];
        assert_eq!(w.thrust, model.hover_thrust() + tuning.attitude.dt_max);
        assert_eq!(d.theta_star.abs(), tuning.attitude.dangle_max);
        assert_eq!(d.phi_star.abs(), tuning.attitude.dangle_max);
    }

    /// Save at step 150, continue 150 steps; a fresh controller loading the saved state (and
    /// the plant its own) continues bitwise identically.
    pub fn save_load_is_bitwise(make: Make) {
        let tuning = Tuning::default_tuning();
        let model = QuadParams::default();
        let r = reference(&tuning, &model);
        let mut c = make(&tuning, &model, r.clone());
        let mut p = plant(&model, &r, [0.2, -0.1, 0.1], WIND);
        run(c.as_mut(), &mut p, 0, 150, tuning.dt);
        let saved = c.save_state();
        let saved_plant = p.save_state();
        let a = run(c.as_mut(), &mut p, 150, 150, tuning.dt);
        let end_a = c.save_state();

        let mut c2 = make(&tuning, &model, r.clone());
        c2.load_state(&saved).expect("load");
        assert_eq!(
            c2.save_state()
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>(),
            saved.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        let mut p2 = plant(&model, &r, [0.0; 3], WIND);
        p2.load_state(&saved_plant);
        let b = run(c2.as_mut(), &mut p2, 150, 150, tuning.dt);
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            assert_eq!(bits(x), bits(y), "step {}", 150 + k);
        }
        assert_eq!(
            end_a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            c2.save_state()
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        );
    }

    /// The thrust before the first step set with `set_previous_thrust` is the `u_{-1}` of the
    /// thrust rate clamp: from rest the first command stays within one rate step of it.
    pub fn previous_thrust_is_the_rate_clamps_start(make: Make) {
        let tuning = Tuning::default_tuning();
        let model = QuadParams::default();
        let r = reference(&tuning, &model);
        let previous = model.hover_thrust() + 0.2;
        let mut c = make(&tuning, &model, r.clone());
        c.set_previous_thrust(previous);
        let mut p = plant(&model, &r, [0.0; 3], CALM);
        let out = run(c.as_mut(), &mut p, 0, 1, tuning.dt);
        let t0 = out[0].0.thrust;
        assert!(
            (t0 - previous).abs() <= tuning.attitude.dt_max * (1.0 + 1e-12),
            "first thrust {t0} is more than one rate step from the previous {previous}"
        );
        // Without it the start is the model's hover, 0.2 N away: a different first command.
        let mut d = make(&tuning, &model, r.clone());
        let mut p2 = plant(&model, &r, [0.0; 3], CALM);
        let out2 = run(d.as_mut(), &mut p2, 0, 1, tuning.dt);
        assert!(
            (out2[0].0.thrust - model.hover_thrust()).abs()
                <= tuning.attitude.dt_max * (1.0 + 1e-12)
        );
    }

    /// After `reset` the controller behaves exactly like a freshly built one.
    pub fn reset_restores_construction(make: Make) {
        let tuning = Tuning::default_tuning();
        let model = QuadParams::default();
        let r = reference(&tuning, &model);
        let mut c = make(&tuning, &model, r.clone());
        let fresh_state = c.save_state();
        let mut p = plant(&model, &r, [0.3, 0.3, -0.2], CALM);
        run(c.as_mut(), &mut p, 0, 100, tuning.dt);
        assert_ne!(c.save_state(), fresh_state);
        c.reset();
        assert_eq!(c.save_state(), fresh_state);
        let mut fresh = make(&tuning, &model, r.clone());
        let mut p1 = plant(&model, &r, [0.1, 0.0, 0.0], CALM);
        let mut p2 = plant(&model, &r, [0.1, 0.0, 0.0], CALM);
        let a = run(c.as_mut(), &mut p1, 0, 50, tuning.dt);
        let b = run(fresh.as_mut(), &mut p2, 0, 50, tuning.dt);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(bits(x), bits(y));
        }
    }

    /// A non-finite measurement yields finite, in-bound outputs and leaves the internal state
    /// finite, so the next good measurement is handled normally.
    pub fn non_finite_measurement_is_contained(make: Make) {
        let tuning = Tuning::default_tuning();
        let model = QuadParams::default();
        let r = reference(&tuning, &model);
        let mut c = make(&tuning, &model, r.clone());
        let mut p = plant(&model, &r, [0.2, 0.0, 0.0], CALM);
        let mut out = run(c.as_mut(), &mut p, 0, 20, tuning.dt);
        let bad = State {
            pos: [f64::NAN, 0.0, 5.0],
            vel: [0.0, f64::INFINITY, 0.0],
            eta: [0.0, f64::NAN, 0.0],
            omega: [f64::NAN; 3],
        };
        for k in 20..25 {
            out.push(c.step(k as f64 * tuning.dt, &bad));
        }
        assert!(c.save_state().iter().all(|v| v.is_finite()));
        out.extend(run(c.as_mut(), &mut p, 25, 20, tuning.dt));
        assert_within_bounds(&out, &tuning, &model);
        // Thrust heads back to hover, tau' to zero, torques are zero while the attitude is unknown.
        for (w, _) in &out[20..25] {
            assert_eq!(w.tau, [0.0; 3]);
        }
    }

    /// A saved state of the wrong length, with a non-finite value or outside the bounds is refused
    /// and leaves the controller unchanged.
    pub fn load_state_rejects_bad_input(make: Make) {
        let tuning = Tuning::default_tuning();
        let model = QuadParams::default();
        let r = reference(&tuning, &model);
        let mut c = make(&tuning, &model, r);
        let good = c.save_state();
        assert!(c.load_state(&good[..good.len() - 1]).is_err());
        let mut long = good.clone();
        long.push(0.0);
        assert!(c.load_state(&long).is_err());
        for i in 0..good.len() {
            for v in [f64::NAN, f64::INFINITY, 1e6] {
                let mut bad = good.clone();
                bad[i] = v;
                assert!(c.load_state(&bad).is_err(), "value {v} at {i} accepted");
            }
        }
        assert_eq!(c.save_state(), good);
        c.load_state(&good).expect("good state");
    }

    /// Closed-loop poles of one horizontal axis of a cascade, linearised about hover (small
    /// angles, drag slope 0): plant `[p, v, theta, q]` with `p'' = g theta`, `theta'' = tau'`,
    /// sampled with a zero-order hold at `dt`, plus `extra` controller states; `closed` is the
    /// closed-loop transition matrix. Returns the continuous-equivalent poles `ln(z)/dt` as
    /// `(min damping ratio, spectral radius)`.
    pub fn damping_of(closed: &nalgebra::DMatrix<f64>, dt: f64) -> (f64, f64) {
        let eig = closed.complex_eigenvalues();
        let rho = eig.iter().map(|z| z.norm()).fold(0.0, f64::max);
        let zeta = eig
            .iter()
            .map(|z| {
                let s = z.ln() / dt;
                -s.re / s.norm()
            })
            .fold(f64::INFINITY, f64::min);
        (zeta, rho)
    }

    /// ZOH model of `[p, v, theta, q]` with input `tau'`.
    pub fn axis_model(g: f64, dt: f64) -> (nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>) {
        let ac = nalgebra::DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0, 1.0, 0.0, 0.0, 0.0, 0.0, g, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
            ],
        );
        let bc = nalgebra::DMatrix::from_row_slice(4, 1, &[0.0, 0.0, 0.0, 1.0]);
        crate::riccati::zoh(&ac, &bc, dt)
    }
}
