//! Computed torque control (paper eq. 10-11, docs/design.md §6): with `M(eta) = I W(eta)` and
//! `V = I W_dot eta_dot + (W eta_dot) x (I W eta_dot)`, the law `tau = M tau' + V` turns the
//! rotational dynamics into three double integrators `eta_ddot = tau'`.

use quad_model::QuadParams;
use quad_model::kinematics::{cross, mat_vec, w_dot, w_matrix};

/// `tau = M(eta) tau' + V(eta, eta_dot)` (N m) for the model's inertia.
pub fn ctc_torque(
    model: &QuadParams,
    eta: [f64; 3],
    eta_dot: [f64; 3],
    tau_prime: [f64; 3],
) -> [f64; 3] {
    let inertia = [model.ixx, model.iyy, model.izz];
    let w = w_matrix(eta);
    let omega = mat_vec(&w, eta_dot);
    let w_tp = mat_vec(&w, tau_prime);
    let wd_ed = mat_vec(&w_dot(eta, eta_dot), eta_dot);
    let i_omega: [f64; 3] = std::array::from_fn(|i| inertia[i] * omega[i]);
    let gyro = cross(omega, i_omega);
    std::array::from_fn(|i| inertia[i] * (w_tp[i] + wd_ed[i]) + gyro[i])
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_model::kinematics::eta_dot_from_omega;

    /// Applying the CTC torque to the rigid body yields `eta_ddot = tau'` (checked by finite
    /// differences of `eta_dot` along the body dynamics).
    #[test]
    fn ctc_linearises_the_rotation() {
        let p = QuadParams::default();
        let eta = [0.1, -0.2, 0.3];
        let eta_dot = [0.3, 0.2, -0.4];
        let tp = [1.0, -0.5, 0.25];
        let tau = ctc_torque(&p, eta, eta_dot, tp);
        let inertia = [p.ixx, p.iyy, p.izz];
        let omega = mat_vec(&w_matrix(eta), eta_dot);
        let i_om: [f64; 3] = std::array::from_fn(|i| inertia[i] * omega[i]);
        let gyro = cross(omega, i_om);
        let omega_dot: [f64; 3] = std::array::from_fn(|i| (tau[i] - gyro[i]) / inertia[i]);
        let h = 1e-6;
        let eta2: [f64; 3] = std::array::from_fn(|i| eta[i] + h * eta_dot[i]);
        let omega2: [f64; 3] = std::array::from_fn(|i| omega[i] + h * omega_dot[i]);
        let ed2 = eta_dot_from_omega(eta2, omega2);
        for i in 0..3 {
            let eta_ddot = (ed2[i] - eta_dot[i]) / h;
            assert!(
                (eta_ddot - tp[i]).abs() < 1e-4,
                "axis {i}: {eta_ddot} vs {}",
                tp[i]
            );
        }
    }
}
