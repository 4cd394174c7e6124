//! Plus-configuration rotor mixer (docs/design.md §2). Rotor 1 on body +x, 2 on +y, 3 on -x, 4 on -y;
//! 1 and 3 spin opposite to 2 and 4. `f_j = KT w_j^2`, `T = sum f_j`,
//! `tau_phi = L (f2 - f4)`, `tau_theta = L (f3 - f1)`, `tau_psi = b (w1^2 - w2^2 + w3^2 - w4^2)`.

use crate::QuadParams;
use serde::{Deserialize, Serialize};

/// Collective thrust (N) and body torques (N m): the plant's input and the controllers' output.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    pub thrust: f64,
    pub tau: [f64; 3],
}

impl crate::fields::Fields for Wrench {
    /// The command as the FMUs name it (the controller's outputs, the plant's inputs).
    const FIELDS: &'static [crate::fields::Field<Wrench>] = &[
        crate::field!("T", "N", "", "thrust", thrust),
        crate::field!("tau_phi", "N.m", "", "roll torque", tau[0]),
        crate::field!("tau_theta", "N.m", "", "pitch torque", tau[1]),
        crate::field!("tau_psi", "N.m", "", "yaw torque", tau[2]),
    ];
}

/// Forward mixer: rotor speeds (rad/s) to the wrench they produce.
pub fn mix(p: &QuadParams, w: [f64; 4]) -> Wrench {
    let w2 = w.map(|wj| wj * wj);
    let f = w2.map(|x| p.kt * x);
    Wrench {
        thrust: f.iter().sum(),
        tau: [
            p.l * (f[1] - f[3]),
            p.l * (f[2] - f[0]),
            p.b * (w2[0] - w2[1] + w2[2] - w2[3]),
        ],
    }
}

/// Inverse mixer: the squared rotor speeds (rad^2/s^2) that produce `cmd` exactly; may be negative
/// for a wrench no rotor set can produce.
pub fn inverse_mix_squared(p: &QuadParams, cmd: &Wrench) -> [f64; 4] {
    let t = cmd.thrust / p.kt;
    let a = cmd.tau[0] / (p.l * p.kt);
    let c = cmd.tau[1] / (p.l * p.kt);
    let y = cmd.tau[2] / p.b;
    // Solve w1^2+w2^2+w3^2+w4^2 = t, w2^2-w4^2 = a, w3^2-w1^2 = c, w1^2-w2^2+w3^2-w4^2 = y.
    let s13 = 0.5 * (t + y);
    let s24 = 0.5 * (t - y);
    [
        0.5 * (s13 - c),
        0.5 * (s24 + a),
        0.5 * (s13 + c),
        0.5 * (s24 - a),
    ]
}

/// Rotor speeds for `cmd`, each clamped to `[0, w_max]` (the hard rotor-speed limit).
pub fn rotor_speeds(p: &QuadParams, cmd: &Wrench) -> [f64; 4] {
    inverse_mix_squared(p, cmd).map(|w2| {
        if w2.is_nan() {
            0.0
        } else {
            w2.max(0.0).sqrt().min(p.w_max)
        }
    })
}
