//! LQR baseline (docs/design.md §8): infinite-horizon discrete LQR on the same linear models as the two
//! MPC layers, with the same `Qx`, `Qu`, outputs saturated like the PID's (see the
//! [module docs](super)).
//!
//! **Outer** (attitude layer's model, docs/design.md §5): `x = [xi; xi_dot]`, `u = [T, phi, theta]`,
//! `m xi_ddot = -m g e3 + T R(phi, theta, psi) e3 + F_drag(xi_dot)`, linearised at hover
//! (`T = m g`, `phi = theta = 0`, `xi_dot = 0`, `psi = psi_ref` at the reference start):
//!
//! `d xi_ddot / dT = e3 / m`, `d xi_ddot / d phi = g [s psi, -c psi, 0]`,
//! `d xi_ddot / d theta = g [c psi, s psi, 0]`, `d xi_ddot / d xi_dot = drag'(0)/m = 0`:
//! the quadratic drag `-1/2 rho C_D A |v| v` has zero slope at zero velocity, so the hover
//! model is a pure double integrator (the drag still enters through the flat `u_ref`).
//! Discretised exactly (zero-order hold) at `dt`. Law: `u = u_ref - K (x - x_ref)` with
//! `u_ref = (T_ref, phi_ref, theta_ref)` and `x_ref = [xi_ref; xi_dot_ref]` of the flat
//! reference.
//!
//! **Inner** (torque layer's model, docs/design.md §6 eq. 14), per axis: `[eta; eta_dot](k+1) =
//! [[1, dt], [0, 1]] [eta; eta_dot](k) + [0; dt] tau'(k)`, `Q = diag(Qx_i, Qx_{3+i})`,
//! `R = Qu_i`. Law: `tau'_i = eta_ddot_ref,i - K_i ([eta_i; eta_dot_i] - [eta_d,i;
//! eta_dot_ref,i])` with `eta_d = [phi_cmd, theta_cmd, psi_ref]`, the outer stage's saturated
//! angle commands.
//!
//! With the `default` tuning (`dt = 0.01 s`) the DARE gives (continuous-equivalent poles
//! `ln(z)/dt` in brackets):
//! - outer, `Qx = diag(150,150,150,1,1,1)`, `Qu = diag(1,5,5)`, `psi = 0`:
//!   `theta = theta_ref - 5.18 (x - x_ref) - 1.11 (x_dot - x_dot_ref)` (rad per m, per m/s),
//!   likewise `phi` on `-y`; `T = T_ref - 11.8 (z - z_ref) - 3.57 (z_dot - z_dot_ref)` (N per m,
//!   per m/s); horizontal poles `-5.63 ± 4.70j` (7.3 rad/s), vertical `-3.64 ± 3.35j` (4.9 rad/s);
//! - inner, `Qx = (1000, 1)`, `Qu = 0.015` (`0.01` for psi): `K = (228.8, 23.76)`
//!   (`(276.2, 26.49)` for psi), poles `-12.1 ± 10.6j` (16 rad/s).
//!
//! The outer loop is fast because `Qx = 150` against `Qu = 5` prices one centimetre of error
//! like three degrees of tilt. That is the MPC's own weighting; the LQR keeps it (docs/design.md §8: same
//! weights) and lets the bounds clip it.
//!
//! **What that costs (measured, `tests/baselines.rs`).** Started on the bound-aware reference,
//! the LQR tracks best of the baselines (default tuning: IAE 0.0006 in scenario 1, 0.0325 and
//! 11 mm max error in scenario 2). The gust builds its error slowly, so the angle commands move
//! smoothly and the attitude tracks them closely. But the inner gain reaches the `tau'` bound
//! (17 deg/s^2) at an angle *tracking* error of 0.074 degree, which the outer gain asks for at
//! a position error of 0.25 mm, and the cascade of the two separately optimal layers is itself
//! barely damped: x axis, sampled, unclipped, its least-damped pair has `zeta = 0.03` near
//! 10 rad/s (a unit test checks it). So a position error that appears at once, rather than
//! growing smoothly, saturates the inner loop and excites that mode. From rest at an offset of
//! 0.5 mm (per horizontal axis, half of it vertically) the clipped loop falls into a growing
//! oscillation of metres; from 0.2 mm it recovers. The clipped LQR never sees the bounds coming;
//! an MPC plans against them.

use super::{
    HELD_LEN, Held, OutputLimits, output, saturate_inner_and_ctc, saturate_outer, validate,
    wrap_angle,
};
use crate::controller::{Controller, ControllerError, ControllerKind, Diagnostics};
use crate::reference::Reference;
use crate::riccati::{solve_dare, zoh};
use crate::tuning::Tuning;
use nalgebra::{DMatrix, DVector};
use quad_model::kinematics::eta_dot_from_omega;
use quad_model::{QuadParams, State, Wrench};
use std::sync::Arc;
use std::time::Instant;

/// The LQR gains computed in [`Lqr::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqrGains {
    /// Outer gain `K` (rows `T, phi, theta`; columns `x, y, z, x_dot, y_dot, z_dot`).
    pub outer: [[f64; 6]; 3],
    /// Inner gains `[K_eta, K_eta_dot]` per axis `phi, theta, psi`.
    pub inner: [[f64; 2]; 3],
    /// Spectral radii of the discrete closed loops `A - B K` (outer, then the three inner axes).
    pub spectral_radius: [f64; 4],
}

/// Discrete LQR baseline (docs/design.md §8).
#[derive(Clone, Debug)]
pub struct Lqr {
    model: QuadParams,
    reference: Arc<Reference>,
    lim: OutputLimits,
    gains: LqrGains,
    held: Held,
}

fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_column_slice(v))
}

fn solver_err(layer: &'static str) -> impl Fn(crate::riccati::DareError) -> ControllerError {
    move |e| ControllerError::Solver {
        layer,
        msg: e.to_string(),
    }
}

/// The outer model of the module docs, continuous time: `(A_c, B_c)`.
pub fn hover_translation_model(model: &QuadParams, psi: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut a = DMatrix::<f64>::zeros(6, 6);
    let slope = model.drag_jacobian([0.0; 3]);
    for i in 0..3 {
        a[(i, 3 + i)] = 1.0;
        a[(3 + i, 3 + i)] = slope[i] / model.m;
    }
    let (s, c) = psi.sin_cos();
    let g = model.g;
    let mut b = DMatrix::<f64>::zeros(6, 3);
    b[(5, 0)] = 1.0 / model.m;
    b[(3, 1)] = g * s;
    b[(4, 1)] = -g * c;
    b[(3, 2)] = g * c;
    b[(4, 2)] = g * s;
    (a, b)
}

impl Lqr {
    /// Solves both DAREs (an error names the layer whose Riccati equation failed).
    pub fn new(
        tuning: &Tuning,
        model: &QuadParams,
        reference: Arc<Reference>,
    ) -> Result<Lqr, ControllerError> {
        let lim = validate(tuning, model)?;
        let dt = tuning.dt;
        let psi0 = reference.sample(reference.t_start()).eta[2];
        if !psi0.is_finite() {
            return Err(ControllerError::Config(format!(
                "reference yaw {psi0} at the start is not finite"
            )));
        }

        let (ac, bc) = hover_translation_model(model, psi0);
        let (a, b) = zoh(&ac, &bc, dt);
        let at = &tuning.attitude;
        let outer = solve_dare(&a, &b, &diag(&at.qx), &diag(&at.qu))
            .map_err(solver_err("LQR attitude (outer)"))?;
        let mut gains = LqrGains {
            outer: [[0.0; 6]; 3],
            inner: [[0.0; 2]; 3],
            spectral_radius: [outer.spectral_radius, 0.0, 0.0, 0.0],
        };
        for (i, row) in gains.outer.iter_mut().enumerate() {
            for (j, k) in row.iter_mut().enumerate() {
                *k = outer.k[(i, j)];
            }
        }

        // docs/design.md §6 eq. 14: the torque layer's Euler model of the double integrator.
        let ai = DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]);
        let bi = DMatrix::from_row_slice(2, 1, &[0.0, dt]);
        let tq = &tuning.torque;
        for axis in 0..3 {
            let s = solve_dare(
                &ai,
                &bi,
                &diag(&[tq.qx[axis], tq.qx[3 + axis]]),
                &diag(&[tq.qu[axis]]),
            )
            .map_err(solver_err("LQR torque (inner)"))?;
            gains.inner[axis] = [s.k[(0, 0)], s.k[(0, 1)]];
            gains.spectral_radius[1 + axis] = s.spectral_radius;
        }
        Ok(Lqr {
            model: *model,
            reference,
            lim,
            gains,
            held: Held::hover(model),
        })
    }

    pub fn gains(&self) -> &LqrGains {
        &self.gains
    }
}

impl Controller for Lqr {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Lqr
    }

    fn step(&mut self, t: f64, y: &State) -> (Wrench, Diagnostics) {
        let start = Instant::now();
        let r = self.reference.sample(t);
        let k = &self.gains;
        let eta_dot = eta_dot_from_omega(y.eta, y.omega);

        // Outer: u = u_ref - K (x - x_ref).
        let dx: [f64; 6] = std::array::from_fn(|j| {
            if j < 3 {
                y.pos[j] - r.pos[j]
            } else {
                y.vel[j - 3] - r.vel[j - 3]
            }
        });
        let u_ref = [r.thrust, r.eta[0], r.eta[1]];
        let u: [f64; 3] =
            std::array::from_fn(|i| u_ref[i] - (0..6).map(|j| k.outer[i][j] * dx[j]).sum::<f64>());
        saturate_outer(
            u[0],
            [u[1], u[2]],
            &mut self.held,
            &self.lim,
            self.model.hover_thrust(),
        );

        // Inner: tau' = eta_ddot_ref - K_i ([eta; eta_dot] - [eta_d; eta_dot_ref]).
        let eta_d = [self.held.angles[0], self.held.angles[1], r.eta[2]];
        let raw: [f64; 3] = std::array::from_fn(|i| {
            r.eta_ddot[i]
                - k.inner[i][0] * wrap_angle(y.eta[i] - eta_d[i])
                - k.inner[i][1] * (eta_dot[i] - r.eta_dot[i])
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
    }

    /// `[T, phi_cmd, theta_cmd, tau'_phi, tau'_theta, tau'_psi]`.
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

    fn make(t: &Tuning, m: &QuadParams, r: Arc<Reference>) -> Box<dyn Controller> {
        Box::new(Lqr::new(t, m, r).expect("LQR"))
    }

    /// The gains of the module docs (default tuning, psi = 0), the decoupling of the hover
    /// model and stable closed loops.
    #[test]
    fn gains_match_the_documented_values() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let c = Lqr::new(&t, &m, ts::reference(&t, &m)).expect("LQR");
        let k = c.gains();
        let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol;
        assert!(
            close(k.outer[0][2], 11.81, 0.01) && close(k.outer[0][5], 3.569, 0.001),
            "{:?}",
            k.outer[0]
        );
        assert!(
            close(k.outer[2][0], 5.178, 0.001) && close(k.outer[2][3], 1.111, 0.001),
            "{:?}",
            k.outer[2]
        );
        assert!(
            close(k.outer[1][1], -5.178, 0.001) && close(k.outer[1][4], -1.111, 0.001),
            "{:?}",
            k.outer[1]
        );
        // At psi = 0, T acts only on z, theta only on x, phi only on -y.
        for (i, j) in [
            (0, 0),
            (0, 1),
            (0, 3),
            (0, 4),
            (1, 0),
            (1, 2),
            (1, 3),
            (1, 5),
            (2, 1),
            (2, 2),
            (2, 4),
            (2, 5),
        ] {
            assert!(
                k.outer[i][j].abs() < 1e-9,
                "K[{i}][{j}] = {}",
                k.outer[i][j]
            );
        }
        assert!(
            close(k.inner[0][0], 228.8, 0.1) && close(k.inner[0][1], 23.76, 0.01),
            "{:?}",
            k.inner[0]
        );
        assert_eq!(k.inner[0], k.inner[1]);
        assert!(
            close(k.inner[2][0], 276.2, 0.1) && close(k.inner[2][1], 26.49, 0.01),
            "{:?}",
            k.inner[2]
        );
        assert!(
            k.spectral_radius.iter().all(|&r| r < 1.0),
            "{:?}",
            k.spectral_radius
        );
    }

    /// The hover model's B matrix is the derivative of the translation dynamics (checked by
    /// central differences at hover, yaw 0.7 rad), and the drag slope at rest is zero.
    #[test]
    fn hover_model_is_the_linearisation() {
        let m = QuadParams::default();
        let psi = 0.7;
        let (a, b) = hover_translation_model(&m, psi);
        let acc = |u: [f64; 3]| -> [f64; 3] {
            let re3 = quad_model::kinematics::r_e3([u[1], u[2], psi]);
            let mut a: [f64; 3] = std::array::from_fn(|i| u[0] * re3[i] / m.m);
            a[2] -= m.g;
            a
        };
        let u0 = [m.hover_thrust(), 0.0, 0.0];
        let h = 1e-6;
        for j in 0..3 {
            let mut up = u0;
            let mut dn = u0;
            up[j] += h;
            dn[j] -= h;
            let (ap, an) = (acc(up), acc(dn));
            for i in 0..3 {
                let fd = (ap[i] - an[i]) / (2.0 * h);
                assert!(
                    (fd - b[(3 + i, j)]).abs() < 1e-6,
                    "dacc[{i}]/du[{j}]: {fd} vs {}",
                    b[(3 + i, j)]
                );
            }
        }
        for i in 0..3 {
            assert_eq!(a[(3 + i, 3 + i)], 0.0);
            assert_eq!(a[(i, 3 + i)], 1.0);
        }
    }

    #[test]
    fn paper_tuning_also_has_stabilising_gains() {
        let t = Tuning::paper();
        let m = QuadParams::default();
        let c = Lqr::new(&t, &m, ts::reference(&t, &m)).expect("LQR, paper tuning");
        assert!(c.gains().spectral_radius.iter().all(|&r| r < 1.0));
    }

    #[test]
    fn zero_input_weight_is_a_named_error() {
        let mut t = Tuning::default_tuning();
        t.torque.qu[1] = 0.0;
        let m = QuadParams::default();
        let e = Lqr::new(&t, &m, ts::reference(&t, &m))
            .unwrap_err()
            .to_string();
        assert!(e.contains("torque") && e.contains("R is not"), "{e}");
    }

    // The checks every baseline must pass (test_support).
    crate::baselines::common_tests!(make);

    /// The cascade of the two LQRs (x axis at psi = 0, sampled at `dt`, outputs unclipped) is
    /// stable but has a nearly undamped pair, the figure the module docs give: each layer is
    /// optimal for its own model, and together they are not.
    #[test]
    fn cascade_has_the_documented_light_damping() {
        let t = Tuning::default_tuning();
        let m = QuadParams::default();
        let c = Lqr::new(&t, &m, ts::reference(&t, &m)).expect("LQR");
        let k = c.gains();
        let (ad, bd) = ts::axis_model(m.g, t.dt);
        // theta_cmd = -(K_tx p + K_tv v), tau' = -K_eta (theta - theta_cmd) - K_rate q.
        let (k1, k2) = (k.outer[2][0], k.outer[2][3]);
        let (ka, kr) = (k.inner[1][0], k.inner[1][1]);
        let f = [-ka * k1, -ka * k2, -ka, -kr];
        let mut cl = ad.clone();
        for i in 0..4 {
            for j in 0..4 {
                cl[(i, j)] += bd[(i, 0)] * f[j];
            }
        }
        let (zeta, rho) = ts::damping_of(&cl, t.dt);
        assert!(rho < 1.0, "spectral radius {rho}");
        assert!(zeta < 0.05, "least damping {zeta}");
    }
}
