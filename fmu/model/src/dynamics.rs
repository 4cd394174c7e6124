//! The equations of motion (docs/design.md §2, paper eq. 2-3): the truth plant integrates them
//! with its own parameters, wind and rotor clamp; a controller may predict with them using its
//! nominal model.

use crate::kinematics::{cross, eta_dot_from_omega, r_e3};
use crate::{QuadParams, State, Wrench};

/// Time derivative of the state (as a `State`) under the applied wrench `u` (not clamped here)
/// and the air velocity `wind` (docs/design.md §2):
/// `m xi_ddot = -m g e3 + T R e3 + F_drag(xi_dot - wind)`,
/// `I omega_dot = tau - omega x I omega`, `eta_dot = W(eta)^-1 omega`.
pub fn derivative(p: &QuadParams, s: &State, u: &Wrench, wind: [f64; 3]) -> State {
    let re3 = r_e3(s.eta);
    let v_air = std::array::from_fn(|i| s.vel[i] - wind[i]);
    let drag = p.drag_force(v_air);
    let mut acc: [f64; 3] = std::array::from_fn(|i| (u.thrust * re3[i] + drag[i]) / p.m);
    acc[2] -= p.g;
    let inertia = [p.ixx, p.iyy, p.izz];
    let i_omega = std::array::from_fn(|i| inertia[i] * s.omega[i]);
    let gyro = cross(s.omega, i_omega);
    State {
        pos: s.vel,
        vel: acc,
        eta: eta_dot_from_omega(s.eta, s.omega),
        omega: std::array::from_fn(|i| (u.tau[i] - gyro[i]) / inertia[i]),
    }
}

/// One classical RK4 step of length `dt` with the wrench and wind held constant.
pub fn rk4_step(p: &QuadParams, s: &State, u: &Wrench, wind: [f64; 3], dt: f64) -> State {
    let x0 = s.to_array();
    let f = |x: &[f64; 12]| derivative(p, &State::from_array(x), u, wind).to_array();
    let axpy = |a: f64, k: &[f64; 12]| -> [f64; 12] { std::array::from_fn(|i| x0[i] + a * k[i]) };
    let k1 = f(&x0);
    let k2 = f(&axpy(0.5 * dt, &k1));
    let k3 = f(&axpy(0.5 * dt, &k2));
    let k4 = f(&axpy(dt, &k3));
    State::from_array(&std::array::from_fn(|i| {
        x0[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    }))
}
