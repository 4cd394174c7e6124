//! The full rigid-body state (docs/design.md §1): the plant's state, the controllers'
//! measurement.

use serde::{Deserialize, Serialize};

/// Full state (docs/design.md §1): position `xi` (m, NEU), velocity `xi_dot` (m/s),
/// `eta = [phi, theta, psi]` (rad), body rates `omega` (rad/s).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct State {
    pub pos: [f64; 3],
    pub vel: [f64; 3],
    pub eta: [f64; 3],
    pub omega: [f64; 3],
}

/// A state component that is not finite, named as `what pos[0]`, `what omega[2]`, ...
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what} = {value} is invalid: must be finite")]
pub struct NonFinite {
    pub what: String,
    pub value: f64,
}

/// Plausibility limits of a quadcopter state (docs/fmu-interface.md, "Limits"): beyond them the
/// numbers no longer describe a flight (the plant reports divergence, the controller refuses
/// the measurement), and below them every product of the models stays far from overflow.
pub mod limits {
    /// Largest |x|, |y|, |z| (m).
    pub const POSITION: f64 = 1e6;
    /// Largest |vx|, |vy|, |vz| (m/s).
    pub const VELOCITY: f64 = 1e3;
    /// Largest |phi|, |theta|, |psi| (rad; psi may wind up).
    pub const ANGLE: f64 = 1e6;
    /// Largest |p|, |q|, |r| (rad/s).
    pub const RATE: f64 = 1e3;
    /// The limit of component `i` in `to_array` order.
    pub const BY_COMPONENT: [f64; 4] = [POSITION, VELOCITY, ANGLE, RATE];
}

/// A state component outside the plausibility limits (or not finite).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what} = {} is implausible: |{name}| must be finite and <= {limit}", short(*.value))]
pub struct Implausible {
    pub what: String,
    pub name: &'static str,
    pub value: f64,
    pub limit: f64,
}

/// `v` as `Display` writes it, in exponent notation when that is much shorter (`1e300`).
fn short(v: f64) -> String {
    let plain = v.to_string();
    let exp = format!("{v:e}");
    if plain.len() > exp.len() + 4 {
        exp
    } else {
        plain
    }
}

impl State {
    /// Error naming the first component that is not finite or beyond [`limits`], `what`
    /// saying whose state it is.
    pub fn check_plausible(&self, what: &str) -> Result<(), Implausible> {
        let a = self.to_array();
        for (i, v) in a.iter().enumerate() {
            let limit = limits::BY_COMPONENT[i / 3];
            // NaN fails.
            if v.is_nan() || v.abs() > limit {
                return Err(Implausible {
                    what: format!("{what} {}", Self::NAMES[i]),
                    name: Self::NAMES[i],
                    value: *v,
                    limit,
                });
            }
        }
        Ok(())
    }

    /// The names of the 12 components in `to_array` order, as the FMUs call them.
    pub const NAMES: [&'static str; 12] = [
        "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
    ];

    /// `[pos, vel, eta, omega]`.
    pub fn to_array(&self) -> [f64; 12] {
        let mut a = [0.0; 12];
        a[0..3].copy_from_slice(&self.pos);
        a[3..6].copy_from_slice(&self.vel);
        a[6..9].copy_from_slice(&self.eta);
        a[9..12].copy_from_slice(&self.omega);
        a
    }

    pub fn from_array(a: &[f64; 12]) -> State {
        State {
            pos: [a[0], a[1], a[2]],
            vel: [a[3], a[4], a[5]],
            eta: [a[6], a[7], a[8]],
            omega: [a[9], a[10], a[11]],
        }
    }

    /// Error naming the first non-finite component, `what` saying whose state it is.
    pub fn check_finite(&self, what: &str) -> Result<(), NonFinite> {
        const GROUPS: [&str; 4] = ["pos", "vel", "eta", "omega"];
        let a = self.to_array();
        match a.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(i) => Err(NonFinite {
                what: format!("{what} {}[{}]", GROUPS[i / 3], i % 3),
                value: a[i],
            }),
        }
    }

    /// Component `i` in `to_array` order (`i < 12`).
    pub fn get(&self, i: usize) -> f64 {
        match i {
            0..3 => self.pos[i],
            3..6 => self.vel[i - 3],
            6..9 => self.eta[i - 6],
            _ => self.omega[i - 9],
        }
    }

    /// Sets component `i` in `to_array` order (`i < 12`).
    pub fn set(&mut self, i: usize, v: f64) {
        match i {
            0..3 => self.pos[i] = v,
            3..6 => self.vel[i - 3] = v,
            6..9 => self.eta[i - 6] = v,
            _ => self.omega[i - 9] = v,
        }
    }
}

impl crate::fields::Fields for State {
    /// The measured state as the FMUs name it (the plant's outputs, the controller's inputs).
    const FIELDS: &'static [crate::fields::Field<State>] = &[
        crate::field!("x", "m", "", "position north", pos[0]),
        crate::field!("y", "m", "", "position east", pos[1]),
        crate::field!("z", "m", "", "position up", pos[2]),
        crate::field!("vx", "m/s", "", "velocity north", vel[0]),
        crate::field!("vy", "m/s", "", "velocity east", vel[1]),
        crate::field!("vz", "m/s", "", "velocity up", vel[2]),
        crate::field!("phi", "rad", "deg", "roll angle", eta[0]),
        crate::field!("theta", "rad", "deg", "pitch angle", eta[1]),
        crate::field!("psi", "rad", "deg", "yaw angle", eta[2]),
        crate::field!("p", "rad/s", "deg/s", "body roll rate", omega[0]),
        crate::field!("q", "rad/s", "deg/s", "body pitch rate", omega[1]),
        crate::field!("r", "rad/s", "deg/s", "body yaw rate", omega[2]),
    ];
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_round_trip() {
        let a: [f64; 12] = std::array::from_fn(|i| i as f64 * 1.5 - 3.0);
        let s = State::from_array(&a);
        assert_eq!(s.to_array(), a);
        for (i, v) in a.iter().enumerate() {
            assert_eq!(s.get(i), *v);
            let mut t = State::default();
            t.set(i, *v);
            assert_eq!(t.to_array()[i], *v);
        }
    }

    #[test]
    fn names_are_the_fields() {
        use crate::fields::Fields;
        let names: Vec<&str> = State::FIELDS.iter().map(|f| f.name).collect();
        assert_eq!(names, State::NAMES);
        let s = State::from_array(&std::array::from_fn(|i| i as f64));
        for (i, f) in State::FIELDS.iter().enumerate() {
            assert_eq!((f.get)(&s, 0), i as f64);
        }
    }

    #[test]
    fn names_the_component() {
        let mut s = State::default();
        s.omega[2] = f64::NAN;
        let e = s.check_finite("initial state").unwrap_err();
        assert_eq!(e.what, "initial state omega[2]");
    }
}
