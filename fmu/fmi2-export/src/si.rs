//! The SI units of rigid-body and flight models, in Modelica notation (`.` multiplies, a trailing
//! digit is an exponent), with the usual display units. Declare them all with
//! [`declare_units`]; `build` leaves the ones no variable uses out of the XML.

use std::f64::consts::PI;

use model_description::{BaseUnit, DisplayUnit, Unit};

use crate::declaration::DeclarationBuilder;

/// Degrees per radian: the `deg` display unit of `rad` (FMI: display = factor * value).
pub const DEG_PER_RAD: f64 = 180.0 / PI;
/// (km/h) per (m/s).
pub const KMH_PER_MS: f64 = 3.6;

/// `(name, [kg, m, s, rad], display units)`.
type Row = (&'static str, [i32; 4], &'static [(&'static str, f64)]);

const UNITS: [Row; 17] = [
    ("m", [0, 1, 0, 0], &[("mm", 1000.0), ("km", 1e-3)]),
    ("s", [0, 0, 1, 0], &[("ms", 1000.0)]),
    ("kg", [1, 0, 0, 0], &[("g", 1000.0)]),
    ("1/s", [0, 0, -1, 0], &[]),
    ("m2", [0, 2, 0, 0], &[]),
    ("m/s", [0, 1, -1, 0], &[("km/h", KMH_PER_MS)]),
    ("m/s2", [0, 1, -2, 0], &[]),
    ("m/s3", [0, 1, -3, 0], &[]),
    ("N", [1, 1, -2, 0], &[]),
    ("N.m", [1, 2, -2, 0], &[]),
    // N s^2 = kg m (thrust coefficient), N m s^2 = kg m^2 (drag-torque coefficient).
    ("N.s2", [1, 1, 0, 0], &[]),
    ("N.m.s2", [1, 2, 0, 0], &[]),
    ("kg.m2", [1, 2, 0, 0], &[]),
    ("kg/m3", [1, -3, 0, 0], &[]),
    ("rad", [0, 0, 0, 1], &[("deg", DEG_PER_RAD)]),
    (
        "rad/s",
        [0, 0, -1, 1],
        &[("deg/s", DEG_PER_RAD), ("rpm", 30.0 / PI)],
    ),
    ("rad/s2", [0, 0, -2, 1], &[("deg/s2", DEG_PER_RAD)]),
];

/// Every unit of the table, as `Unit`s.
pub fn units() -> Vec<Unit> {
    UNITS
        .iter()
        .map(|(name, [kg, m, s, rad], display)| Unit {
            name: name.to_string(),
            base_unit: Some(BaseUnit {
                kg: *kg,
                m: *m,
                s: *s,
                rad: *rad,
                ..Default::default()
            }),
            display_units: display
                .iter()
                .map(|(n, f)| DisplayUnit::new(*n, *f, 0.0))
                .collect(),
        })
        .collect()
}

/// Declares every unit of the table as a default: a unit of the same name declared with
/// [`DeclarationBuilder::unit`] (before or after) takes its place.
pub fn declare_units<M: 'static>(b: &mut DeclarationBuilder<M>) -> &mut DeclarationBuilder<M> {
    for u in units() {
        b.default_unit(u);
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponents_are_consistent() {
        let u = units();
        let get = |n: &str| {
            u.iter()
                .find(|x| x.name == n)
                .unwrap()
                .base_unit
                .clone()
                .unwrap()
        };
        // N.m.s2 and kg.m2 are the same dimension.
        assert_eq!(get("N.m.s2"), get("kg.m2"));
        let n = get("N");
        assert_eq!((n.kg, n.m, n.s), (1, 1, -2));
        let deg = &u.iter().find(|x| x.name == "rad").unwrap().display_units[0];
        assert!((deg.factor * PI - 180.0).abs() < 1e-12);
        let names: std::collections::HashSet<_> = u.iter().map(|x| &x.name).collect();
        assert_eq!(names.len(), u.len());
    }
}
