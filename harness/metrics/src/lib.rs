//! Metrics of one closed-loop run (docs/design.md §7), computed from recorded signals only. The
//! in-process study, the harness (through the FMUs) and the Python scripts all use these
//! definitions, so their figures agree to rounding.
//!
//! Definitions, on the sample grid `t_k = k dt`, `k = 0..N-1` (the samples at which the
//! controller acted; `N = 1000` for the 10 s scenarios):
//! - `e_k = |xi_ref(t_k) - xi(t_k)|` (Euclidean); IAE `= dt sum e_k`; RMSE `= sqrt(mean e_k^2)`;
//!   `max_err = max e_k`.
//! - effort `= dt sum ((T_k - m g)^2 + |tau_k|^2)`, the applied command's deviation from hover.
//! - violations: the number of samples `k` at which any bound below is exceeded by more than
//!   `1e-9` relative. Per-step changes are `v_k - v_{k-1}`, with `v_{-1}` the rest/hover value
//!   (`T = m g`, angles and `tau'` zero, `phi* = theta* = 0`).
//!   1. applied `T` in `[T_min, T_max]`, `|dT| <= dT_max` (attitude bounds);
//!   2. planned `phi*, theta*` within `angle_att`, their change within `dangle_att`;
//!   3. measured `phi, theta` within `angle_tq`, their change within `dangle_tq`, the change of
//!      `psi` within `dpsi`;
//!   4. applied `tau'` within `taup`, its change within `dtaup` (only when the controller has one).
//! - worst_violation: the largest relative excess `|v|/bound - 1` over all checks (0 if none).

use serde::{Deserialize, Serialize};

/// Relative tolerance of a violation (issue 2: 1e-9 relative).
pub const VIOLATION_RTOL: f64 = 1e-9;

pub use quad_model::Bounds;

/// One recorded sample `k`: the measurement at `t_k` and the command computed from it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub t: f64,
    pub pos: [f64; 3],
    pub pos_ref: [f64; 3],
    /// Measured `[phi, theta, psi]` (rad).
    pub eta: [f64; 3],
    /// Applied thrust (N) and torques (N m).
    pub thrust: f64,
    pub tau: [f64; 3],
    pub phi_star: f64,
    pub theta_star: f64,
    /// Applied `tau'` (rad/s^2); `None` for controllers without one.
    pub tau_prime: Option<[f64; 3]>,
    /// Wall time of the controller step (s).
    pub step_time: f64,
    /// Whether any layer's solve failed at this step.
    pub solver_failed: bool,
}

/// Violation count and worst excess of one bound.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BoundCheck {
    pub count: usize,
    pub worst: f64,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Violations {
    /// Samples breaking any bound.
    pub samples: usize,
    pub worst: f64,
    /// Per bound, by name (`"T"`, `"dT"`, `"phi*"`, ...), for the per-constraint report of docs/design.md §7.
    pub per_bound: Vec<(String, BoundCheck)>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub iae: f64,
    pub rmse: f64,
    pub max_err: f64,
    pub violations: usize,
    pub violations_paper: usize,
    pub worst_violation: f64,
    pub effort: f64,
    pub step_us_p50: f64,
    pub step_us_p99: f64,
    pub step_us_max: f64,
    pub solver_failures: usize,
}

struct Checker<'a> {
    per_bound: Vec<(String, BoundCheck)>,
    broken: bool,
    worst: f64,
    names: &'a [&'static str],
    idx: usize,
}

impl Checker<'_> {
    fn check(&mut self, value: f64, lo: f64, hi: f64) {
        let name = self.names[self.idx];
        self.idx += 1;
        let scale = lo.abs().max(hi.abs());
        let excess = if value > hi {
            (value - hi) / scale
        } else if value < lo {
            (lo - value) / scale
        } else if value.is_nan() {
            f64::INFINITY
        } else {
            0.0
        };
        if excess > VIOLATION_RTOL {
            let slot = match self.per_bound.iter_mut().find(|(n, _)| n == name) {
                Some(s) => s,
                None => {
                    self.per_bound
                        .push((name.to_string(), BoundCheck::default()));
                    self.per_bound.last_mut().expect("just pushed")
                }
            };
            slot.1.count += 1;
            slot.1.worst = slot.1.worst.max(excess);
            self.broken = true;
            self.worst = self.worst.max(excess);
        }
    }
}

const CHECK_NAMES: [&str; 17] = [
    "T",
    "dT",
    "phi*",
    "theta*",
    "dphi*",
    "dtheta*",
    "phi",
    "theta",
    "dphi",
    "dtheta",
    "dpsi",
    "tau'_phi",
    "tau'_theta",
    "tau'_psi",
    "dtau'_phi",
    "dtau'_theta",
    "dtau'_psi",
];

/// Counts the samples that break any of `b` (see the crate docs for the four groups).
pub fn violations(samples: &[Sample], b: &Bounds, hover_thrust: f64) -> Violations {
    violations_from(samples, b, hover_thrust, [0.0, 0.0])
}

/// As [`violations`], with the planned angles before the first sample `star_before` (rad)
/// instead of level: a start with the vehicle tilted, where the controller's previous planned
/// angles are the measured tilt (docs/design.md §4.6).
pub fn violations_from(
    samples: &[Sample],
    b: &Bounds,
    hover_thrust: f64,
    star_before: [f64; 2],
) -> Violations {
    let mut out = Violations::default();
    let mut per_bound: Vec<(String, BoundCheck)> = Vec::new();
    let mut prev_t = hover_thrust;
    let mut prev_star = star_before;
    let mut prev_eta = samples.first().map_or([0.0; 3], |s| s.eta);
    let mut prev_taup = [0.0; 3];
    for s in samples {
        let mut c = Checker {
            per_bound: std::mem::take(&mut per_bound),
            broken: false,
            worst: 0.0,
            names: &CHECK_NAMES,
            idx: 0,
        };
        c.check(s.thrust, b.t_min, b.t_max);
        c.check(s.thrust - prev_t, -b.dt_max, b.dt_max);
        let star = [s.phi_star, s.theta_star];
        for v in star {
            c.check(v, -b.angle_att, b.angle_att);
        }
        for (v, p) in star.iter().zip(&prev_star) {
            c.check(v - p, -b.dangle_att, b.dangle_att);
        }
        for v in &s.eta[..2] {
            c.check(*v, -b.angle_tq, b.angle_tq);
        }
        for (v, p) in s.eta[..2].iter().zip(&prev_eta[..2]) {
            c.check(v - p, -b.dangle_tq, b.dangle_tq);
        }
        c.check(wrap_angle(s.eta[2] - prev_eta[2]), -b.dpsi, b.dpsi);
        if let Some(tp) = s.tau_prime {
            for v in tp {
                c.check(v, -b.taup, b.taup);
            }
            for (v, p) in tp.iter().zip(&prev_taup) {
                c.check(v - p, -b.dtaup, b.dtaup);
            }
            prev_taup = tp;
        }
        if c.broken {
            out.samples += 1;
        }
        out.worst = out.worst.max(c.worst);
        per_bound = c.per_bound;
        prev_t = s.thrust;
        prev_star = star;
        prev_eta = s.eta;
    }
    out.per_bound = per_bound;
    out
}

fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    a - two_pi * (a / two_pi).round()
}

/// Percentile by the nearest-rank method on a sorted copy.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// All metrics of a run. `dt` is the sample period, `enforced` the run's tuning bounds and
/// `paper` the printed Table 1.
pub fn compute(
    samples: &[Sample],
    dt: f64,
    hover_thrust: f64,
    enforced: &Bounds,
    paper: &Bounds,
) -> Metrics {
    compute_from(samples, dt, hover_thrust, enforced, paper, [0.0, 0.0])
}

/// As [`compute`], with the planned angles before the first sample `star_before` (rad, see
/// [`violations_from`]): for a start with the vehicle tilted.
pub fn compute_from(
    samples: &[Sample],
    dt: f64,
    hover_thrust: f64,
    enforced: &Bounds,
    paper: &Bounds,
    star_before: [f64; 2],
) -> Metrics {
    let errs: Vec<f64> = samples
        .iter()
        .map(|s| {
            let d: [f64; 3] = std::array::from_fn(|i| s.pos_ref[i] - s.pos[i]);
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        })
        .collect();
    let n = errs.len().max(1) as f64;
    let iae = dt * errs.iter().sum::<f64>();
    let rmse = (errs.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
    let max_err = errs.iter().copied().fold(0.0, f64::max);
    let effort = dt
        * samples
            .iter()
            .map(|s| {
                let dt_ = s.thrust - hover_thrust;
                dt_ * dt_ + s.tau.iter().map(|t| t * t).sum::<f64>()
            })
            .sum::<f64>();
    let v = violations_from(samples, enforced, hover_thrust, star_before);
    let vp = violations_from(samples, paper, hover_thrust, star_before);
    let mut times: Vec<f64> = samples.iter().map(|s| s.step_time * 1e6).collect();
    times.sort_by(f64::total_cmp);
    Metrics {
        iae,
        rmse,
        max_err,
        violations: v.samples,
        violations_paper: vp.samples,
        worst_violation: v.worst,
        effort,
        step_us_p50: percentile(&times, 50.0),
        step_us_p99: percentile(&times, 99.0),
        step_us_max: times.last().copied().unwrap_or(0.0),
        solver_failures: samples.iter().filter(|s| s.solver_failed).count(),
    }
}

/// How a run ended, for the `status` field of a JSON line (docs/metrics.md, "Status").
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    Completed,
    /// Stopped early at `t` (s): a non-finite state or command, a position error above the
    /// divergence bound, or a plant that could not complete its step.
    Diverged {
        t: f64,
    },
    /// A tool error (an FMU call failed, a parameter was refused): the run is incomplete.
    Error(String),
}

impl Status {
    /// `completed`, `diverged at T s` or `error: ...`.
    pub fn text(&self) -> String {
        match self {
            Status::Completed => "completed".into(),
            Status::Diverged { t } => format!("diverged at {t:.2} s"),
            Status::Error(e) => format!("error: {e}"),
        }
    }
}

/// A run settles when its position error stays below [`SETTLE_TOLERANCE`] over the last
/// [`SETTLE_WINDOW`] of the run (docs/metrics.md, "Settled").
pub const SETTLE_WINDOW: f64 = quad_model::paper::study::SETTLE_WINDOW;
pub const SETTLE_TOLERANCE: f64 = quad_model::paper::study::SETTLE_TOLERANCE;

/// The largest position error (m) over the samples of the last `window` seconds before
/// `end` (the run's stop time); 0 if there are none.
pub fn tail_error(samples: &[Sample], end: f64, window: f64) -> f64 {
    samples
        .iter()
        .filter(|s| s.t >= end - window - 1e-9)
        .map(|s| {
            let d: [f64; 3] = std::array::from_fn(|i| s.pos_ref[i] - s.pos[i]);
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        })
        .fold(0.0, f64::max)
}

/// One line of a study's `--json` output: `scenario, controller, tuning`, the [`Metrics`]
/// fields (all `null` for a run that ended in an error), `tail_err` and `settled`, then
/// `status`, in that order. The in-process `closed_loop` example, `harness study` and
/// `scripts/cosim.py` all print this, so their lines compare field by field.
pub fn json_line(
    scenario: &str,
    controller: &str,
    tuning: &str,
    metrics: Option<&Metrics>,
    tail_err: Option<f64>,
    status: &Status,
) -> String {
    /// The metrics of a run that ended in an error: every field, `null`.
    #[derive(Serialize, Default)]
    struct NullMetrics {
        iae: Option<f64>,
        rmse: Option<f64>,
        max_err: Option<f64>,
        violations: Option<usize>,
        violations_paper: Option<usize>,
        worst_violation: Option<f64>,
        effort: Option<f64>,
        step_us_p50: Option<f64>,
        step_us_p99: Option<f64>,
        step_us_max: Option<f64>,
        solver_failures: Option<usize>,
    }
    #[derive(Serialize)]
    #[serde(untagged)]
    enum Fields<'a> {
        Some(&'a Metrics),
        None(NullMetrics),
    }
    #[derive(Serialize)]
    struct Line<'a> {
        scenario: &'a str,
        controller: &'a str,
        tuning: &'a str,
        #[serde(flatten)]
        metrics: Fields<'a>,
        tail_err: Option<f64>,
        settled: Option<bool>,
        status: String,
    }
    serde_json::to_string(&Line {
        scenario,
        controller,
        tuning,
        metrics: metrics.map_or(Fields::None(NullMetrics::default()), Fields::Some),
        tail_err,
        settled: tail_err.map(|e| matches!(status, Status::Completed) && e < SETTLE_TOLERANCE),
        status: status.text(),
    })
    .expect("plain numbers and strings serialize")
}

/// The [`Metrics`] fields in the order of the JSON lines (data/paper.toml of `quad-model`).
pub const METRIC_FIELDS: [&str; 11] = quad_model::paper::study::METRICS;

#[cfg(test)]
mod tests {
    use super::*;

    /// The JSON line's keys are in the documented order, for a completed and a failed run.
    #[test]
    fn json_lines_have_every_field_in_order() {
        let m = Metrics {
            iae: 1.0,
            rmse: 2.0,
            max_err: 3.0,
            violations: 4,
            violations_paper: 5,
            worst_violation: 6.0,
            effort: 7.0,
            step_us_p50: 8.0,
            step_us_p99: 9.0,
            step_us_max: 10.0,
            solver_failures: 11,
        };
        let keys = |line: &str| -> Vec<String> {
            line.trim_matches(['{', '}'])
                .split(',')
                .filter_map(|kv| kv.split_once(':'))
                .map(|(k, _)| k.trim_matches('"').to_string())
                .collect()
        };
        let mut want: Vec<&str> = vec!["scenario", "controller", "tuning"];
        want.extend(METRIC_FIELDS);
        want.extend(["tail_err", "settled", "status"]);
        let ok = json_line(
            "s",
            "mpc",
            "default",
            Some(&m),
            Some(0.001),
            &Status::Completed,
        );
        assert_eq!(keys(&ok), want);
        assert!(
            ok.ends_with("\"tail_err\":0.001,\"settled\":true,\"status\":\"completed\"}"),
            "{ok}"
        );
        let err = json_line(
            "s",
            "mpc",
            "default",
            None,
            None,
            &Status::Error("plant: boom".into()),
        );
        assert_eq!(keys(&err), want);
        assert!(
            err.contains("\"iae\":null") && err.contains("\"status\":\"error: plant: boom\""),
            "{err}"
        );
        let div = json_line(
            "s",
            "mpc",
            "default",
            Some(&m),
            Some(0.001),
            &Status::Diverged { t: 3.5 },
        );
        assert!(
            div.contains("\"settled\":false") && div.contains("diverged at 3.50 s"),
            "{div}"
        );
    }

    fn bounds() -> Bounds {
        Bounds {
            t_min: 4.5,
            t_max: 5.5,
            dt_max: 0.003,
            angle_att: 0.1,
            dangle_att: 0.01,
            angle_tq: 0.2,
            dangle_tq: 0.02,
            dpsi: 0.01,
            taup: 0.3,
            dtaup: 0.01,
        }
    }

    fn hover(k: usize) -> Sample {
        Sample {
            t: k as f64 * 0.01,
            thrust: 4.905,
            tau_prime: Some([0.0; 3]),
            ..Default::default()
        }
    }

    #[test]
    fn json_line_numbers_are_the_metrics() {
        let s: Vec<Sample> = (0..10).map(hover).collect();
        let m = compute(&s, 0.01, 4.905, &bounds(), &bounds());
        let line = json_line(
            "paper_2",
            "mpc",
            "default",
            Some(&m),
            Some(0.0),
            &Status::Completed,
        );
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(v["scenario"], "paper_2");
        assert_eq!(v["iae"].as_f64(), Some(m.iae));
        assert_eq!(v["solver_failures"].as_u64(), Some(0));
    }

    #[test]
    fn iae_of_constant_error() {
        let s: Vec<Sample> = (0..100)
            .map(|k| Sample {
                pos_ref: [0.3, 0.4, 0.0],
                ..hover(k)
            })
            .collect();
        let m = compute(&s, 0.01, 4.905, &bounds(), &bounds());
        assert!((m.iae - 0.5).abs() < 1e-12);
        assert!((m.rmse - 0.5).abs() < 1e-12);
        assert!((m.max_err - 0.5).abs() < 1e-12);
        assert_eq!(m.violations, 0);
    }

    #[test]
    fn counts_samples_not_checks_and_uses_hover_as_previous() {
        let mut s: Vec<Sample> = (0..10).map(hover).collect();
        // First sample jumps from hover by more than dT_max and also breaks T_max: one sample.
        s[0].thrust = 5.6;
        // A rate break of tau' at sample 5, and its way back at sample 6.
        s[5].tau_prime = Some([0.02, 0.0, 0.0]);
        let v = violations(&s, &bounds(), 4.905);
        assert_eq!(v.samples, 4); // k=0 (T, dT), k=1 (dT back), k=5, k=6
        assert!(v.worst > 0.0);
        let names: Vec<&str> = v.per_bound.iter().map(|(n, _)| n.as_str()).collect();
        assert!(names.contains(&"T") && names.contains(&"dT") && names.contains(&"dtau'_phi"));
    }

    #[test]
    fn tolerance_is_relative() {
        let mut s: Vec<Sample> = (0..3).map(hover).collect();
        s[1].thrust = 5.5 * (1.0 + 0.5e-9);
        s[1].tau_prime = None;
        let mut b = bounds();
        b.dt_max = 1.0;
        assert_eq!(violations(&s, &b, 4.905).samples, 0);
        s[1].thrust = 5.5 * (1.0 + 2e-9);
        assert_eq!(violations(&s, &b, 4.905).samples, 1);
    }
}
