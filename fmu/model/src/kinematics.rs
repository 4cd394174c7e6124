//! Attitude kinematics (docs/design.md §1, paper eq. 1). `eta = [phi, theta, psi]`,
//! `R = Rz(psi) Ry(theta) Rx(phi)`, body rates `omega = W(eta) eta_dot`.

pub type Mat3 = [[f64; 3]; 3];

/// Rotation matrix body -> inertial, `R = Rz(psi) Ry(theta) Rx(phi)`.
pub fn rotation(eta: [f64; 3]) -> Mat3 {
    let (sf, cf) = eta[0].sin_cos();
    let (st, ct) = eta[1].sin_cos();
    let (sp, cp) = eta[2].sin_cos();
    [
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ]
}

/// Thrust direction `R e3` (docs/design.md §1).
pub fn r_e3(eta: [f64; 3]) -> [f64; 3] {
    let (sf, cf) = eta[0].sin_cos();
    let (st, ct) = eta[1].sin_cos();
    let (sp, cp) = eta[2].sin_cos();
    [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct]
}

/// `W(eta)` of eq. 1: `omega = W eta_dot`.
pub fn w_matrix(eta: [f64; 3]) -> Mat3 {
    let (sf, cf) = eta[0].sin_cos();
    let (st, ct) = eta[1].sin_cos();
    [[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]]
}

/// Time derivative of `W(eta)` along `eta_dot`.
pub fn w_dot(eta: [f64; 3], eta_dot: [f64; 3]) -> Mat3 {
    let (sf, cf) = eta[0].sin_cos();
    let (st, ct) = eta[1].sin_cos();
    let (df, dt) = (eta_dot[0], eta_dot[1]);
    [
        [0.0, 0.0, -ct * dt],
        [0.0, -sf * df, cf * ct * df - sf * st * dt],
        [0.0, -cf * df, -sf * ct * df - cf * st * dt],
    ]
}

/// `eta_dot = W(eta)^-1 omega`, in closed form. Singular at `theta = +-pi/2` (gimbal lock);
/// the controllers keep far from it.
pub fn eta_dot_from_omega(eta: [f64; 3], omega: [f64; 3]) -> [f64; 3] {
    let (sf, cf) = eta[0].sin_cos();
    let (st, ct) = eta[1].sin_cos();
    let tt = st / ct;
    [
        omega[0] + sf * tt * omega[1] + cf * tt * omega[2],
        cf * omega[1] - sf * omega[2],
        (sf * omega[1] + cf * omega[2]) / ct,
    ]
}

pub fn mat_vec(m: &Mat3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}
