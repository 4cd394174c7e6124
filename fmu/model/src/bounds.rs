//! The constraint bounds of Table 1 (docs/design.md §5-6): what a tuning enforces, and what the
//! paper printed. Violations are counted against both (docs/metrics.md).

use crate::paper::table1;
use serde::{Deserialize, Serialize};

const DEG: f64 = std::f64::consts::PI / 180.0;

/// Table 1's bounds in SI units and radians. Per-step changes are per sample period.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// Thrust `T in [t_min, t_max]` (N) and its per-step change (N).
    pub t_min: f64,
    pub t_max: f64,
    pub dt_max: f64,
    /// Planned `phi*, theta*` of the attitude layer and their per-step change (rad).
    pub angle_att: f64,
    pub dangle_att: f64,
    /// Measured `phi, theta` (the torque layer's soft bounds) and their per-step change (rad).
    pub angle_tq: f64,
    pub dangle_tq: f64,
    /// Per-step change of `psi` (rad).
    pub dpsi: f64,
    /// `|tau'|` and its per-step change (rad/s^2).
    pub taup: f64,
    pub dtaup: f64,
}

impl Bounds {
    /// Table 1 as printed (data/paper.toml), in SI units and radians.
    pub fn printed() -> Bounds {
        Bounds {
            t_min: table1::T_MIN,
            t_max: table1::T_MAX,
            dt_max: table1::DT_MAX,
            angle_att: table1::ATT_ANGLE_MAX_DEG * DEG,
            dangle_att: table1::ATT_DANGLE_MAX_DEG * DEG,
            angle_tq: table1::TQ_ANGLE_MAX_DEG * DEG,
            dangle_tq: table1::TQ_DANGLE_MAX_DEG * DEG,
            dpsi: table1::TQ_DPSI_MAX_DEG * DEG,
            taup: table1::TAUP_MAX_DEG * DEG,
            dtaup: table1::DTAUP_MAX_DEG * DEG,
        }
    }
}

impl crate::fields::Fields for Bounds {
    /// The bounds as the controller FMU names its parameters (and data/paper.toml its keys).
    const FIELDS: &'static [crate::fields::Field<Bounds>] = &[
        crate::field!(
            "T_min",
            "N",
            "",
            "attitude layer: thrust lower bound",
            t_min
        ),
        crate::field!(
            "T_max",
            "N",
            "",
            "attitude layer: thrust upper bound",
            t_max
        ),
        crate::field!(
            "dT_max",
            "N",
            "",
            "attitude layer: per-step change of the thrust",
            dt_max
        ),
        crate::field!(
            "att_angle_max",
            "rad",
            "deg",
            "attitude layer: |phi|, |theta| bound",
            angle_att
        ),
        crate::field!(
            "att_dangle_max",
            "rad",
            "deg",
            "attitude layer: per-step change of phi, theta",
            dangle_att
        ),
        crate::field!(
            "tq_angle_max",
            "rad",
            "deg",
            "torque layer: |phi|, |theta| bound, soft",
            angle_tq
        ),
        crate::field!(
            "tq_dangle_max",
            "rad",
            "deg",
            "torque layer: per-step change of phi, theta, soft",
            dangle_tq
        ),
        crate::field!(
            "tq_dpsi_max",
            "rad",
            "deg",
            "torque layer: per-step change of psi, soft",
            dpsi
        ),
        crate::field!(
            "taup_max",
            "rad/s2",
            "deg/s2",
            "torque layer: |tau'| bound",
            taup
        ),
        crate::field!(
            "dtaup_max",
            "rad/s2",
            "deg/s2",
            "torque layer: per-step change of tau'",
            dtaup
        ),
    ];
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fields::Fields;

    /// data/paper.toml keys its Table 1 by the parameter names of `Bounds::FIELDS`, in order.
    #[test]
    fn printed_table_is_keyed_by_the_field_names() {
        let text = include_str!("../data/paper.toml");
        let start = text.find("[table1]").expect("a [table1] section");
        let keys: Vec<&str> = text[start..]
            .lines()
            .skip(1)
            .take_while(|l| !l.trim().is_empty())
            .filter_map(|l| l.split('=').next())
            .map(|k| k.trim().trim_end_matches("_deg"))
            .collect();
        let names: Vec<&str> = Bounds::FIELDS.iter().map(|f| f.name).collect();
        assert_eq!(keys, names);
        let b = Bounds::printed();
        assert_eq!(b.dtaup, 0.1 * DEG);
        assert_eq!(b.t_max, 5.5);
    }
}
