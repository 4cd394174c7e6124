//! Geometric tracking controller on SE(3) (Lee, Leok and McClamroch 2010, "Geometric tracking
//! control of a quadrotor UAV on SE(3)"), the fourth baseline; see the [module docs](super)
//! for the shared saturation and the gain table.
//!
//! With the errors `e_x = xi - xi_ref`, `e_v = xi_dot - xi_dot_ref` (Lee's sign: actual minus
//! desired) and North-East-Up axes (`docs/design.md §1`, gravity `-g e3`):
//!
//! - **Force** (Lee eq. 15 with the nominal drag fed forward): the translation model
//!   `m xi_ddot = -m g e3 + T R e3 + F_drag` (`docs/design.md §2`, no wind) asks for
//!   `F_des = m (-k_x e_x - k_v e_v + acc_ref + g e3) - F_drag(xi_dot_ref)`. The drag is the
//!   model's nominal law at the *reference* velocity, the same term the flat reference uses
//!   (`docs/design.md §4-5`), so on the reference `F_des = T_ref b3_ref` exactly.
//! - **Thrust** (Lee eq. 16): `T = F_des . R e3` with the measured `R`. While the tilt is
//!   clipped (below), the thrust gives priority to the vertical acceleration as in the PID:
//!   `T = F_des,z / (R e3)_z`, so the horizontal demand the tilt bound refuses does not become a
//!   climb.
//! - **Desired attitude** (Lee eq. 17-18): `b3_d = F_des / |F_des|` and the reference yaw. The
//!   heading is the ZYX yaw of `docs/design.md §1`, not Lee's projected `b1`: `(phi_d, theta_d)`
//!   are the flat map's angles of `b3_d` at `psi_ref` (`docs/design.md §4`), saturated to the
//!   attitude layer's angle and per-step bounds like the other baselines, and
//!   `R_d = R(phi_d, theta_d, psi_ref)`. Unclipped, `R_d e3 = b3_d` exactly; the ZYX heading is
//!   the one whose rates the flat reference gives (`eta_dot_ref`), so the feed-forward below is
//!   the rate of the same parametrisation.
//! - **Attitude errors on SO(3)** (Lee eq. 10-11): `e_R = 1/2 vee(R_d^T R - R^T R_d)`,
//!   `e_w = w - R^T R_d w_d`.
//! - **Torque** (Lee eq. 19, gains scaled by the inertia as in RotorPy's `se3_control`):
//!   `tau = I (-k_R e_R - k_w e_w) + w x I w - I (hat(w) R^T R_d w_d - R^T R_d w_d_dot)`, i.e.
//!   the body angular acceleration `w_dot_cmd = -k_R e_R - k_w e_w - w x (R^T R_d w_d) +
//!   R^T R_d w_d_dot` through the rigid body's inverse dynamics.
//! - **Feed-forward** `w_d`, `w_d_dot`: the body rates of the flat reference attitude
//!   `eta_ref` (which use jerk and snap of the spline, `docs/design.md §4`), through eq. 1:
//!   `w_d = W(eta_ref) eta_dot_ref`, `w_d_dot = W(eta_ref) eta_ddot_ref + W_dot(eta_ref,
//!   eta_dot_ref) eta_dot_ref`.
//!
//! **Saturation of the torque.** The `tau'` the study counts is the CTC's virtual input
//! `eta_ddot` (`docs/design.md §6`, eq. 11-13), and its bounds (`|tau'| <= 17 deg/s^2`, per-step
//! change `<= dtaup_max`) are the binding ones: the flat `eta_ddot_ref` alone uses 86 % of the
//! magnitude bound. So the geometric torque is first mapped to the `eta_ddot` it implies,
//! `tau'_raw = W(eta)^-1 (w_dot_cmd - W_dot(eta, eta_dot) eta_dot)` (the inverse of eq. 11:
//! `tau = I w_dot_cmd + w x I w = M tau' + V` exactly when `tau' = tau'_raw`), that is saturated
//! per axis to both `tau'` bounds against the previously applied `tau'`, and the applied torque is
//! `tau = M(eta) tau' + V(eta, eta_dot)` of the saturated `tau'`. Unsaturated, this is Lee's
//! torque to rounding; the reported `tau'` is always the one applied.

use super::{
    HELD_LEN, Held, OutputLimits, output, saturate_angles, saturate_inner_and_ctc, saturate_thrust,
    validate,
};
use crate::controller::{Controller, ControllerError, ControllerKind, Diagnostics};
use crate::reference::Reference;
use crate::tuning::Tuning;
use quad_model::kinematics::{
    Mat3, cross, eta_dot_from_omega, mat_vec, norm, r_e3, rotation, w_dot, w_matrix,
};
use quad_model::{QuadParams, State, Wrench};
use std::sync::Arc;
use std::time::Instant;

/// Gains of the geometric controller, per unit mass and per unit inertia (index = axis:
/// x, y, z for the position, body roll, pitch, yaw for the attitude).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3Gains {
    /// Position gain `k_x` (s^-2): `F_des` feeds back `-m k_x e_x`.
    pub kx: [f64; 3],
    /// Velocity gain `k_v` (s^-1).
    pub kv: [f64; 3],
    /// Attitude gain `k_R` (s^-2): `tau` feeds back `-I k_R e_R`.
    pub kr: [f64; 3],
    /// Angular-rate gain `k_w` (s^-1).
    pub kw: [f64; 3],
}

/// Position loop: `omega = 1.4 rad/s`, `zeta = 0.9` (module docs: the gain table).
const POS_OMEGA: f64 = 1.4;
const POS_ZETA: f64 = 0.9;
/// Attitude loop: `omega_a = 6 rad/s` (4.3x the position loop), `zeta_a = 1.3`.
const ATT_OMEGA: f64 = 6.0;
const ATT_ZETA: f64 = 1.3;

// Bandwidth separation of the module docs, checked at compile time.
const _: () = assert!(ATT_OMEGA >= 4.0 * POS_OMEGA);

impl Se3Gains {
    /// Pole placement on the loops the controller linearises to near the reference:
    /// `e_x'' + k_v e_x' + k_x e_x = 0` with `k_x = omega^2`, `k_v = 2 zeta omega`, and per body
    /// axis `e_R'' + k_w e_R' + k_R e_R = 0` with `k_R = omega_a^2`, `k_w = 2 zeta_a omega_a`.
    pub const fn from_poles(omega: f64, zeta: f64, omega_a: f64, zeta_a: f64) -> Self {
        Self {
            kx: [omega * omega; 3],
            kv: [2.0 * zeta * omega; 3],
            kr: [omega_a * omega_a; 3],
            kw: [2.0 * zeta_a * omega_a; 3],
        }
    }

    /// The documented default (see the [module docs](super)).
    pub const DEFAULT: Se3Gains = Se3Gains::from_poles(POS_OMEGA, POS_ZETA, ATT_OMEGA, ATT_ZETA);

    fn validate(&self) -> Result<(), ControllerError> {
        let all = self
            .kx
            .iter()
            .chain(&self.kv)
            .chain(&self.kr)
            .chain(&self.kw);
        if all.into_iter().any(|g| !(g.is_finite() && *g >= 0.0)) {
            return Err(ControllerError::Config(
                "every SE(3) gain must be finite and >= 0".into(),
            ));
        }
        Ok(())
    }
}

impl Default for Se3Gains {
    fn default() -> Self {
        Self::DEFAULT
    }
}

fn transpose(m: &Mat3) -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| m[j][i]))
}

fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j])
    })
}

/// `1/2 vee(R_d^T R - R^T R_d)` (Lee eq. 10). With `E = R_d^T R`, `R^T R_d = E^T`, so the
/// skew part is `S = (E - E^T)/2` and `vee(S) = [S_32, S_13, S_21]`.
fn attitude_error(rd: &Mat3, r: &Mat3) -> [f64; 3] {
    let e = mat_mul(&transpose(rd), r);
    [
        0.5 * (e[2][1] - e[1][2]),
        0.5 * (e[0][2] - e[2][0]),
        0.5 * (e[1][0] - e[0][1]),
    ]
}

/// Geometric SE(3) tracking controller (Lee, Leok, McClamroch 2010) with the baselines'
/// saturation.
#[derive(Clone, Debug)]
pub struct Se3 {
    model: QuadParams,
    reference: Arc<Reference>,
    lim: OutputLimits,
    gains: Se3Gains,
    held: Held,
}

impl Se3 {
    /// The controller with [`Se3Gains::DEFAULT`].
    pub fn new(
        tuning: &Tuning,
        model: &QuadParams,
        reference: Arc<Reference>,
    ) -> Result<Se3, ControllerError> {
        Self::with_gains(tuning, model, reference, Se3Gains::DEFAULT)
    }

    pub fn with_gains(
        tuning: &Tuning,
        model: &QuadParams,
        reference: Arc<Reference>,
        gains: Se3Gains,
    ) -> Result<Se3, ControllerError> {
        let lim = validate(tuning, model)?;
        gains.validate()?;
        Ok(Se3 {
            model: *model,
            reference,
            lim,
            gains,
            held: Held::hover(model),
        })
    }

    pub fn gains(&self) -> &Se3Gains {
        &self.gains
    }
}

impl Controller for Se3 {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Se3
    }

    fn step(&mut self, t: f64, y: &State) -> (Wrench, Diagnostics) {
        let start = Instant::now();
        let r = self.reference.sample(t);
        let g = &self.gains;
        let m = &self.model;
        let psi_ref = r.eta[2];

        // Force: F_des = m (-k_x e_x - k_v e_v + acc_ref + g e3) - F_drag(xi_dot_ref).
        let drag_ff = m.drag_force(r.vel);
        let f_des: [f64; 3] = std::array::from_fn(|i| {
            let gravity = if i == 2 { m.g } else { 0.0 };
            m.m * (-g.kx[i] * (y.pos[i] - r.pos[i]) - g.kv[i] * (y.vel[i] - r.vel[i])
                + r.acc[i]
                + gravity)
                - drag_ff[i]
        });

        // Desired tilt from b3_d = F_des/|F_des| (the flat map's angles at psi_ref), saturated.
        // A non-finite or vanishing F_des gives NaN angles, which the saturation replaces by the
        // held ones.
        let f_norm = norm(f_des);
        let b3d: [f64; 3] = std::array::from_fn(|i| f_des[i] / f_norm);
        let (sp, cp) = psi_ref.sin_cos();
        let phi_raw = (b3d[0] * sp - b3d[1] * cp).clamp(-1.0, 1.0).asin();
        let theta_raw = (b3d[0] * cp + b3d[1] * sp).atan2(b3d[2]);
        let clipped = saturate_angles([phi_raw, theta_raw], &mut self.held, &self.lim);

        // Thrust: the projection on the measured thrust axis; vertical priority while the tilt
        // is clipped (the module docs).
        let b3 = r_e3(y.eta);
        let t_raw = if (clipped[0] || clipped[1]) && b3[2] > 0.1 {
            f_des[2] / b3[2]
        } else {
            f_des[0] * b3[0] + f_des[1] * b3[1] + f_des[2] * b3[2]
        };
        saturate_thrust(t_raw, &mut self.held, &self.lim, m.hover_thrust());

        // Attitude errors on SO(3) against R_d = R(phi_d, theta_d, psi_ref).
        let rot = rotation(y.eta);
        let rot_d = rotation([self.held.angles[0], self.held.angles[1], psi_ref]);
        let e_r = attitude_error(&rot_d, &rot);
        let rt_rd = mat_mul(&transpose(&rot), &rot_d);
        // Feed-forward: body rates of the flat reference attitude (eq. 1 and its derivative).
        let w_ref = w_matrix(r.eta);
        let omega_d = mat_vec(&w_ref, r.eta_dot);
        let wd_ed = mat_vec(&w_dot(r.eta, r.eta_dot), r.eta_dot);
        let omega_d_dot: [f64; 3] =
            std::array::from_fn(|i| mat_vec(&w_ref, r.eta_ddot)[i] + wd_ed[i]);
        let omega_d_body = mat_vec(&rt_rd, omega_d);
        let omega_d_dot_body = mat_vec(&rt_rd, omega_d_dot);
        let gyro_ff = cross(y.omega, omega_d_body);
        // Lee's torque divided by the inertia, less w x I w: the body angular acceleration.
        let w_dot_cmd: [f64; 3] = std::array::from_fn(|i| {
            -g.kr[i] * e_r[i] - g.kw[i] * (y.omega[i] - omega_d_body[i]) - gyro_ff[i]
                + omega_d_dot_body[i]
        });

        // The eta_ddot that torque implies (inverse of eq. 11), saturated, then the CTC torque.
        let eta_dot = eta_dot_from_omega(y.eta, y.omega);
        let wd_meas = mat_vec(&w_dot(y.eta, eta_dot), eta_dot);
        let raw = eta_dot_from_omega(y.eta, std::array::from_fn(|i| w_dot_cmd[i] - wd_meas[i]));
        let tau = saturate_inner_and_ctc(raw, y.eta, eta_dot, &mut self.held, &self.lim, m);
        output(&self.held, tau, start.elapsed().as_secs_f64())
    }

    fn set_previous_thrust(&mut self, thrust: f64) {
        // The held output is the u_{-1} of the thrust rate clamp; keep it inside the box
        // (t_min < t_max by Tuning::validate).
        if thrust.is_finite() {
            self.held.thrust = thrust.clamp(self.lim.t_min, self.lim.t_max);
        }
    }

    fn reset(&mut self) {
        self.held = Held::hover(&self.model);
    }

    /// `[T, phi_d, theta_d, tau'_phi, tau'_theta, tau'_psi]`.
    fn save_state(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(HELD_LEN);
        self.held.write(&mut v);
        v
    }

    fn load_state(&mut self, s: &[f64]) -> Result<(), ControllerError> {
        self.held = Held::read(s, &self.lim)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::test_support as ts;
    use crate::ctc::ctc_torque;

    fn make(t: &Tuning, m: &QuadParams, r: Arc<Reference>) -> Box<dyn Controller> {
        Box::new(Se3::new(t, m, r).expect("SE(3)"))
    }

    /// `e_R` is zero on the desired attitude, odd in the deviation, and for a small rotation
    /// `R = R_d exp(hat(d))` equals `d` to first order (Lee eq. 10).
    #[test]
    fn attitude_error_is_the_vee_of_the_skew_part() {
        let rd = rotation([0.05, -0.03, 0.4]);
        assert!(attitude_error(&rd, &rd).iter().all(|v| v.abs() < 1e-15));
        let d = [1e-4, -2e-4, 3e-4];
        // exp(hat(d)) to second order.
        let h: Mat3 = [[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]];
        let hh = mat_mul(&h, &h);
        let ex: Mat3 = std::array::from_fn(|i| {
            std::array::from_fn(|j| f64::from(u8::from(i == j)) + h[i][j] + 0.5 * hh[i][j])
        });
        let r = mat_mul(&rd, &ex);
        let e = attitude_error(&rd, &r);
        for i in 0..3 {
            assert!(
                (e[i] - d[i]).abs() < 1e-10,
                "axis {i}: {} vs {}",
                e[i],
                d[i]
            );
        }
        let back = attitude_error(&r, &rd);
        for i in 0..3 {
            assert!((back[i] + e[i]).abs() < 1e-15);
        }
    }

    /// Unsaturated, the applied torque is Lee's eq. 19 (the CTC of the implied `eta_ddot`
    /// reproduces it), and the reported `tau'` is that `eta_ddot`.
    #[test]
    fn unsaturated_torque_is_lees() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let r = ts::reference(&t, &m);
        let gains = Se3Gains::from_poles(1.0, 0.9, 5.0, 1.0);
        let mut c = Se3::with_gains(&t, &m, r.clone(), gains).expect("SE(3)");
        let tk = 2.0;
        let rs = r.sample(tk);
        // A state close to the reference, so no bound is reached; the previous outputs set to
        // what the reference needs, so the rate bounds are not reached either.
        let y = State {
            pos: std::array::from_fn(|i| rs.pos[i] + 1e-4 * (i as f64 + 1.0)),
            vel: std::array::from_fn(|i| rs.vel[i] - 1e-4),
            eta: [rs.eta[0] + 1e-4, rs.eta[1] - 1e-4, 2e-4],
            omega: mat_vec(&w_matrix(rs.eta), rs.eta_dot),
        };
        let mut held = Held::hover(&m);
        held.thrust = rs.thrust;
        held.angles = [rs.eta[0], rs.eta[1]];
        held.taup = rs.eta_ddot;
        c.held = held;
        let (w, d) = c.step(tk, &y);
        // Lee's torque with the applied R_d.
        let rot = rotation(y.eta);
        let rot_d = rotation([d.phi_star, d.theta_star, rs.eta[2]]);
        let e_r = attitude_error(&rot_d, &rot);
        let rt_rd = mat_mul(&transpose(&rot), &rot_d);
        let wd = mat_vec(&rt_rd, mat_vec(&w_matrix(rs.eta), rs.eta_dot));
        let wdd_inertial: [f64; 3] = std::array::from_fn(|i| {
            mat_vec(&w_matrix(rs.eta), rs.eta_ddot)[i]
                + mat_vec(&w_dot(rs.eta, rs.eta_dot), rs.eta_dot)[i]
        });
        let wdd = mat_vec(&rt_rd, wdd_inertial);
        let inertia = [m.ixx, m.iyy, m.izz];
        let iw: [f64; 3] = std::array::from_fn(|i| inertia[i] * y.omega[i]);
        let gyro = cross(y.omega, iw);
        let hat_w_wd = cross(y.omega, wd);
        for i in 0..3 {
            let lee = inertia[i] * (-gains.kr[i] * e_r[i] - gains.kw[i] * (y.omega[i] - wd[i]))
                + gyro[i]
                - inertia[i] * (hat_w_wd[i] - wdd[i]);
            assert!(
                (w.tau[i] - lee).abs() < 1e-12,
                "axis {i}: {} vs Lee {lee}",
                w.tau[i]
            );
        }
        let eta_dot = eta_dot_from_omega(y.eta, y.omega);
        let back = ctc_torque(&m, y.eta, eta_dot, d.tau_prime);
        assert_eq!(back, w.tau);
        // And the thrust is the projection of F_des on the measured axis: close to T_ref here.
        assert!(
            (w.thrust - rs.thrust).abs() < 1e-3,
            "{} vs {}",
            w.thrust,
            rs.thrust
        );
    }

    /// On the reference (state = flat state, previous outputs = flat inputs) the errors vanish
    /// and the controller returns the flat inputs: `F_des = T_ref b3_ref`, `tau' = eta_ddot_ref`.
    #[test]
    fn on_the_reference_it_returns_the_flat_inputs() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let r = ts::reference(&t, &m);
        let mut c = Se3::new(&t, &m, r.clone()).expect("SE(3)");
        for tk in [1.0, 3.3, 6.1, 8.7] {
            let rs = r.sample(tk);
            let prev = r.sample(tk - t.dt);
            let y = State {
                pos: rs.pos,
                vel: rs.vel,
                eta: rs.eta,
                omega: mat_vec(&w_matrix(rs.eta), rs.eta_dot),
            };
            let mut held = Held::hover(&m);
            held.thrust = prev.thrust;
            held.angles = [prev.eta[0], prev.eta[1]];
            held.taup = prev.eta_ddot;
            c.held = held;
            let (w, d) = c.step(tk, &y);
            assert!(
                (w.thrust - rs.thrust).abs() < 1e-12,
                "t {tk}: T {}",
                w.thrust
            );
            assert!((d.phi_star - rs.eta[0]).abs() < 1e-12);
            assert!((d.theta_star - rs.eta[1]).abs() < 1e-12);
            for i in 0..3 {
                assert!(
                    (d.tau_prime[i] - rs.eta_ddot[i]).abs() < 1e-9,
                    "t {tk} axis {i}: tau' {} vs eta_ddot_ref {}",
                    d.tau_prime[i],
                    rs.eta_ddot[i]
                );
            }
        }
    }

    #[test]
    fn rejects_bad_gains_and_hover_outside_the_thrust_bounds() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let r = ts::reference(&t, &m);
        let mut g = Se3Gains::DEFAULT;
        g.kw[2] = -1.0;
        assert!(Se3::with_gains(&t, &m, r.clone(), g).is_err());
        let heavy = QuadParams { m: 1.0, ..m };
        let e = Se3::new(&t, &heavy, r).unwrap_err().to_string();
        assert!(e.contains("hover thrust"), "{e}");
    }

    // The checks every baseline must pass (test_support).
    crate::baselines::common_tests!(make);

    /// The horizontal cascade of the default gains (x axis, linearised about hover, sampled at
    /// `dt`, nothing clipped) is stable with the least damping the module docs give: Lee's law
    /// there is a PD position loop around a PD attitude loop, `theta_d = (-k_x p - k_v v)/g`,
    /// `tau' = -k_R (theta - theta_d) - k_w q`.
    #[test]
    fn horizontal_cascade_is_stable_with_the_documented_damping() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let g = Se3Gains::DEFAULT;
        let (ad, bd) = ts::axis_model(m.g, t.dt);
        let (kx, kv, kr, kw) = (g.kx[0], g.kv[0], g.kr[1], g.kw[1]);
        let f = [-kr * kx / m.g, -kr * kv / m.g, -kr, -kw];
        let mut cl = ad.clone();
        for i in 0..4 {
            for j in 0..4 {
                cl[(i, j)] += bd[(i, 0)] * f[j];
            }
        }
        let (zeta, rho) = ts::damping_of(&cl, t.dt);
        assert!(rho < 1.0, "spectral radius {rho}");
        assert!((zeta - 0.26).abs() < 0.01, "least damping {zeta}");
    }
}
