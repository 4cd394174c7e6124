//! Physical parameters (docs/design.md §2, paper section 4), SI units.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuadParams {
    /// Mass (kg).
    pub m: f64,
    /// Gravity (m/s^2).
    pub g: f64,
    /// Rotor thrust coefficient `f = KT w^2` (N s^2).
    pub kt: f64,
    /// Rotor drag-torque coefficient `tau_psi = b sum(+-w^2)` (N m s^2).
    pub b: f64,
    /// Arm length (m).
    pub l: f64,
    /// Principal inertias (kg m^2).
    pub ixx: f64,
    pub iyy: f64,
    pub izz: f64,
    /// Drag coefficient (-).
    pub cd: f64,
    /// Air density (kg/m^3).
    pub rho: f64,
    /// Reference areas per inertial axis `[Ax, Ay, Az]` (m^2).
    pub area: [f64; 3],
    /// Hard rotor-speed limit (rad/s).
    pub w_max: f64,
}

impl Default for QuadParams {
    /// The paper's vehicle (section 4, data/paper.toml).
    fn default() -> Self {
        use crate::paper::vehicle as v;
        Self {
            m: v::M,
            g: v::G,
            kt: v::KT,
            b: v::B,
            l: v::L,
            ixx: v::IXX,
            iyy: v::IYY,
            izz: v::IZZ,
            cd: v::C_D,
            rho: v::RHO,
            area: [v::AX, v::AY, v::AZ],
            w_max: v::W_MAX,
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("parameter '{name}' = {value} is invalid: {why}")]
    Invalid {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
}

impl QuadParams {
    /// Hover thrust `m g` (N).
    pub fn hover_thrust(&self) -> f64 {
        self.m * self.g
    }

    /// Nominal drag force (N) on the air-relative velocity `v_air = xi_dot - v_wind` (docs/design.md §2):
    /// `F_i = -1/2 rho C_D A_i |v_i| v_i`.
    pub fn drag_force(&self, v_air: [f64; 3]) -> [f64; 3] {
        let k = 0.5 * self.rho * self.cd;
        std::array::from_fn(|i| -k * self.area[i] * v_air[i].abs() * v_air[i])
    }

    /// Derivative of `drag_force` with respect to `v_air` (diagonal), for linearisation.
    pub fn drag_jacobian(&self, v_air: [f64; 3]) -> [f64; 3] {
        let k = 0.5 * self.rho * self.cd;
        std::array::from_fn(|i| -2.0 * k * self.area[i] * v_air[i].abs())
    }

    /// Rejects NaN, infinite and physically absurd values, naming the parameter.
    pub fn validate(&self) -> Result<(), ParamError> {
        let positive: [(&'static str, f64); 9] = [
            ("m", self.m),
            ("g", self.g),
            ("KT", self.kt),
            ("b", self.b),
            ("L", self.l),
            ("Ixx", self.ixx),
            ("Iyy", self.iyy),
            ("Izz", self.izz),
            ("w_max", self.w_max),
        ];
        for (name, value) in positive {
            if !value.is_finite() || value <= 0.0 {
                return Err(ParamError::Invalid {
                    name,
                    value,
                    why: "must be finite and > 0",
                });
            }
        }
        let non_negative: [(&'static str, f64); 5] = [
            ("C_D", self.cd),
            ("rho", self.rho),
            ("Ax", self.area[0]),
            ("Ay", self.area[1]),
            ("Az", self.area[2]),
        ];
        for (name, value) in non_negative {
            if !value.is_finite() || value < 0.0 {
                return Err(ParamError::Invalid {
                    name,
                    value,
                    why: "must be finite and >= 0",
                });
            }
        }
        Ok(())
    }
}

impl crate::fields::Fields for QuadParams {
    /// The parameters as the FMUs name them (the plant's, and the controller's with `model_`).
    const FIELDS: &'static [crate::fields::Field<QuadParams>] = &[
        crate::field!("m", "kg", "", "mass", m),
        crate::field!("g", "m/s2", "", "gravity", g),
        crate::field!("KT", "N.s2", "", "rotor thrust coefficient, f = KT w^2", kt),
        crate::field!("b", "N.m.s2", "", "rotor drag-torque coefficient", b),
        crate::field!("L", "m", "", "arm length", l),
        crate::field!("Ixx", "kg.m2", "", "roll inertia", ixx),
        crate::field!("Iyy", "kg.m2", "", "pitch inertia", iyy),
        crate::field!("Izz", "kg.m2", "", "yaw inertia", izz),
        crate::field!("C_D", "", "", "drag coefficient (0: no drag)", cd),
        crate::field!("rho", "kg/m3", "", "air density", rho),
        crate::field!("Ax", "m2", "", "drag reference area, north", area[0]),
        crate::field!("Ay", "m2", "", "drag reference area, east", area[1]),
        crate::field!("Az", "m2", "", "drag reference area, up", area[2]),
        crate::field!("w_max", "rad/s", "", "hard rotor-speed limit", w_max),
    ];
}
