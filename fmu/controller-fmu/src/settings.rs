//! What the user sets on the controller FMU: its parameters and inputs as plain data
//! (`Settings`), their defaults, and the tuning, reference and controller they select.

use fmi2_export::ModelError;
use quad_controller::delay::MAX_INPUT_DELAY;
use quad_controller::reference::{MAX_CTRL, MAX_DEGREE};
use quad_controller::{ControllerKind, ReferenceConfig, Tuning, TuningKind};
use quad_model::{Fields, QuadParams, State};
use serde::{Deserialize, Serialize};

/// Room for waypoints in the parameter table (`wp1_*` .. `wp10_*`).
pub(crate) const MAX_WAYPOINTS: usize = 10;
/// The columns of a waypoint parameter: `wpN_x`, `wpN_y`, `wpN_z` (m) and `wpN_t` (s).
pub(crate) const WAYPOINT_COLUMNS: [(&str, &str, &str); 4] = [
    ("x", "m", "north"),
    ("y", "m", "east"),
    ("z", "m", "up"),
    ("t", "s", "time"),
];

// ---- Limits (docs/fmu-interface.md, "Limits") ----------------------------------------------
// Every integer that sizes an allocation is declared with a `min`/`max` in the
// modelDescription, refused outside it by the setter and by `fmi2SetFMUstate`, and checked
// again at `fmi2ExitInitializationMode` before anything is allocated from it.

/// Largest MPC horizon (`att_Np`, `tq_Np`): the condensed problems grow with its square.
pub(crate) const MAX_HORIZON: i32 = 100;
/// Declared range of `spline_degree` (rest up to snap at both ends needs degree >= 5).
pub(crate) const SPLINE_DEGREE_RANGE: (i32, i32) = (5, MAX_DEGREE as i32);
/// Declared range of `n_waypoints`.
pub(crate) const N_WAYPOINTS_RANGE: (i32, i32) = (2, MAX_WAYPOINTS as i32);
/// Declared range of `input_delay`.
pub(crate) const INPUT_DELAY_RANGE: (i32, i32) = (0, MAX_INPUT_DELAY as i32);
/// Declared range of `sample_period` (s).
pub(crate) const SAMPLE_PERIOD_RANGE: (f64, f64) = (1e-3, 1.0);
/// Most controller ticks one `fmi2DoStep` may run (`h / sample_period`); a longer step answers
/// fmi2Discard with a log line.
pub(crate) const MAX_TICKS_PER_STEP: f64 = 1000.0;
/// Largest |wpN_t| (s): the reference design's work grows with the span of the times.
pub(crate) const MAX_WAYPOINT_TIME: f64 = 1e4;
/// Largest |wpN_x|, |wpN_y|, |wpN_z| (m).
pub(crate) const MAX_WAYPOINT_COORD: f64 = 1e6;

/// The integer parameters of the tuning: name, description, where they live in `Tuning`, the
/// declared range.
pub(crate) type TuningCount = (
    &'static str,
    &'static str,
    fn(&Tuning) -> usize,
    fn(&mut Tuning, usize),
    (i32, i32),
);
pub(crate) const TUNING_COUNTS: [TuningCount; 3] = [
    (
        "att_Np",
        "Attitude layer horizon (Table 2)",
        |t| t.attitude.np,
        |t, n| t.attitude.np = n,
        (1, MAX_HORIZON),
    ),
    (
        "tq_Np",
        "Torque layer horizon (Table 2)",
        |t| t.torque.np,
        |t, n| t.torque.np = n,
        (1, MAX_HORIZON),
    ),
    (
        "n_ctrl",
        "B-spline control points per axis of the reference",
        |t| t.n_ctrl,
        |t, n| t.n_ctrl = n,
        (1, MAX_CTRL as i32),
    ),
];

/// Declared range of `T_prev0` (N): a thrust, > 0.
pub(crate) const T_PREV0_RANGE: (f64, f64) = (1e-6, MAX_THRUST);
/// Largest thrust bound (N): far above any quadcopter, far below overflow.
const MAX_THRUST: f64 = 1e4;
/// Largest weight of the MPC costs.
const MAX_WEIGHT: f64 = 1e12;

/// The declared range of a Real tunable of `Tuning::FIELDS`, by name: every bound and weight
/// has one (docs/fmu-interface.md, "Limits"). FMI's bounds are inclusive: a bound that must be
/// positive gets a small positive minimum; `Tuning::validate` checks the rules between them
/// (`T_min < T_max`, `replan_rearm < replan_err`).
pub(crate) fn tunable_range(name: &str) -> Option<(f64, f64)> {
    use std::f64::consts::{FRAC_PI_2, PI};
    Some(match name {
        "sample_period" => SAMPLE_PERIOD_RANGE,
        // Tilt bounds below 90 degrees; per-step changes up to half a turn.
        "att_angle_max" | "tq_angle_max" => (1e-6, FRAC_PI_2),
        "att_dangle_max" | "tq_dangle_max" | "tq_dpsi_max" => (1e-9, PI),
        "T_min" => (0.0, MAX_THRUST),
        "T_max" => (1e-6, MAX_THRUST),
        "dT_max" => (1e-9, MAX_THRUST),
        "taup_max" | "dtaup_max" => (1e-9, 1e6),
        "slack_weight" => (1e-9, MAX_WEIGHT),
        // The joining reference's switches and lengths (docs/design.md §4.6); Tuning::validate
        // checks the finer rules (join_start exactly 0 or 1, join_share above 0).
        "join_start" | "join_share" => (0.0, 1.0),
        "replan_err" | "replan_rearm" => (0.0, 1e3),
        "replan_cooldown" => (0.0, 1e4),
        // The weights of Table 2: att_Qx_1 .. tq_Qtx_6.
        w if w.starts_with("att_Q") || w.starts_with("tq_Q") => (0.0, MAX_WEIGHT),
        _ => return None,
    })
}

/// Whether `v` is a tuning parameter's declared start value `start` (the default tuning's
/// value), bitwise but for the sign of zero: what a tool that read the start from the
/// modelDescription writes back (its text round-trips). Such a write is not an override
/// (docs/fmu-interface.md, "Tuning and overrides"); any other value is, even one a rounding
/// away, so that an explicit value is always used exactly.
pub(crate) fn is_start(v: f64, start: f64) -> bool {
    v == start
}

/// `Err` naming the parameter and the range unless `lo <= v <= hi` (NaN fails).
fn in_range<T: PartialOrd + std::fmt::Display + Copy>(
    name: &str,
    v: T,
    (lo, hi): (T, T),
) -> Result<(), ModelError> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(ModelError::invalid(
            name,
            v,
            format!("must be in [{lo}, {hi}] (the declared min and max)"),
        ))
    }
}

/// Everything the user sets: parameters and inputs. Plain data, so a snapshot is simple and a
/// restore can tell whether the built controller still matches.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Settings {
    pub(crate) controller: ControllerKind,
    pub(crate) tuning: TuningKind,
    /// Explicitly set Real tunables, one slot per element of `Tuning::FIELDS`, in order.
    pub(crate) overrides: Vec<Option<f64>>,
    /// Explicitly set integer tunables, in `TUNING_COUNTS` order.
    pub(crate) counts: [Option<i32>; 3],
    pub(crate) model: QuadParams,
    pub(crate) n_waypoints: i32,
    /// `[x, y, z, t]` per waypoint.
    pub(crate) waypoints: [[f64; 4]; MAX_WAYPOINTS],
    pub(crate) spline_degree: i32,
    pub(crate) psi_ref: f64,
    /// Samples between computing a command and the plant applying it (0: Gauss-Seidel master
    /// with the controller first; 1: Jacobi master), compensated by prediction.
    pub(crate) input_delay: i32,
    /// Thrust applied before the start (N): the hover that holds the vehicle at rest.
    pub(crate) t_prev0: f64,
    pub(crate) input: State,
}

impl Settings {
    /// `T_prev0` in force: its declared start value (the default plant's hover) stands for the
    /// controller model's hover `model_m g`, so a `model_m` set alone is also the thrust the
    /// vehicle is held by, and a tool writing every start value cannot change that; any other
    /// value is used as given (docs/fmu-interface.md, "Tuning and overrides").
    pub(crate) fn t_prev0_in_force(&self) -> f64 {
        if self.t_prev0.to_bits() == QuadParams::default().hover_thrust().to_bits() {
            self.model.hover_thrust()
        } else {
            self.t_prev0
        }
    }
}

/// The number of Real tunables: the elements of every field of `Tuning::FIELDS`.
pub(crate) fn tunable_count() -> usize {
    Tuning::FIELDS.iter().map(|f| f.len()).sum()
}

impl Settings {
    /// The tuning's defaults with the explicit overrides applied.
    pub(crate) fn effective_tuning(&self) -> Tuning {
        let mut t = Tuning::of_kind(self.tuning);
        let slots = Tuning::FIELDS
            .iter()
            .flat_map(|f| (0..f.len()).map(move |i| (f, i)));
        for ((f, i), v) in slots.zip(&self.overrides) {
            if let Some(v) = v {
                (f.set)(&mut t, i, *v);
            }
        }
        for ((_, _, _, set, _), n) in TUNING_COUNTS.iter().zip(self.counts) {
            if let Some(n) = n {
                set(&mut t, n.max(0) as usize);
            }
        }
        t
    }

    /// The checks every setter makes (the declared ranges), for values that did not come
    /// through a setter: a restored FMU state, and `fmi2ExitInitializationMode` before anything
    /// is sized from them.
    pub(crate) fn check_ranges(&self) -> Result<(), ModelError> {
        if self.overrides.len() != tunable_count() {
            return Err(ModelError::State("wrong number of tunables".into()));
        }
        for ((name, _, _, _, range), n) in TUNING_COUNTS.iter().zip(self.counts) {
            if let Some(n) = n {
                in_range(name, n, *range)?;
            }
        }
        let slots = Tuning::FIELDS
            .iter()
            .flat_map(|f| f.elements())
            .zip(&self.overrides);
        for (e, v) in slots {
            if let (Some(range), Some(v)) = (tunable_range(&e.name), v) {
                in_range(&e.name, *v, range)?;
            }
        }
        in_range("n_waypoints", self.n_waypoints, N_WAYPOINTS_RANGE)?;
        in_range("spline_degree", self.spline_degree, SPLINE_DEGREE_RANGE)?;
        in_range("input_delay", self.input_delay, INPUT_DELAY_RANGE)?;
        for (i, w) in self.waypoints.iter().enumerate() {
            for (j, (column, _, _)) in WAYPOINT_COLUMNS.iter().enumerate() {
                let limit = if j == 3 {
                    MAX_WAYPOINT_TIME
                } else {
                    MAX_WAYPOINT_COORD
                };
                in_range(&format!("wp{}_{column}", i + 1), w[j], (-limit, limit))?;
            }
        }
        Ok(())
    }

    pub(crate) fn reference_config(&self) -> Result<ReferenceConfig, ModelError> {
        let n = self.n_waypoints;
        if !(2..=MAX_WAYPOINTS as i32).contains(&n) {
            return Err(ModelError::invalid(
                "n_waypoints",
                n,
                format!("must be in 2..={MAX_WAYPOINTS}"),
            ));
        }
        let used = &self.waypoints[..n as usize];
        Ok(ReferenceConfig {
            waypoints: used.iter().map(|w| [w[0], w[1], w[2]]).collect(),
            times: used.iter().map(|w| w[3]).collect(),
            degree: self.spline_degree.max(0) as usize,
            psi: self.psi_ref,
            ..ReferenceConfig::default()
        })
    }
}

pub(crate) fn default_settings() -> Settings {
    let r = ReferenceConfig::default();
    let mut waypoints = [[0.0; 4]; MAX_WAYPOINTS];
    for (i, (w, t)) in r.waypoints.iter().zip(&r.times).enumerate() {
        waypoints[i] = [w[0], w[1], w[2], *t];
    }
    Settings {
        controller: ControllerKind::Mpc,
        tuning: TuningKind::Default,
        overrides: vec![None; tunable_count()],
        counts: [None; 3],
        model: QuadParams::default(),
        n_waypoints: r.waypoints.len() as i32,
        waypoints,
        spline_degree: r.degree as i32,
        psi_ref: r.psi,
        input_delay: 0,
        t_prev0: QuadParams::default().hover_thrust(),
        input: State {
            pos: r.waypoints[0],
            ..State::default()
        },
    }
}
