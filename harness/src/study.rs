//! The docs/design.md §7 study through the two FMUs: the system `[controller, plant]` coupled by equal
//! names (plant outputs `x .. r` -> controller inputs, controller outputs `T, tau_*` -> plant
//! inputs), Gauss-Seidel with the controller first at `h = 0.01 s` over 10 s, the metrics of
//! `study-metrics` computed from the recorded rows `k = 0..N-1` exactly as the in-process study
//! (`quad-controller::study`) computes them from its samples.
//!
//! What the FMUs are told per run: the controller's `controller` (1 mpc, 2 mpc_dob, 3 pid,
//! 4 lqr) and `tuning` (1 default, 2 paper), the plant's `wind_model` (scenario 1: 1 none,
//! scenario 2: 3 gust with the plant's default docs/design.md §3 gust). The plant starts at rest at the
//! controller's reference at the start time (binding `controller.x_ref -> plant.x0`, ...).
//!
//! Read back after initialization: the enforced bounds (`att_angle_max` .. `dtaup_max`), the
//! controller's `T_prev0` (the thrust before the start, the hover) and its waypoints (`wp1_x` ..).
//!
//! Divergence is handled as in the in-process study: a row whose measured state is non-finite
//! or whose position error exceeds [`DIVERGED_ERR`], or whose command is non-finite, ends the
//! samples before it; a plant failure mid-run ends them after the row it failed on; the IAE of
//! a diverged run adds the last error held to the end.

use std::path::{Path, PathBuf};

use quad_model::{Bounds, Fields, paper};
use serde::Serialize;
use study_metrics::{Metrics, Sample, Violations};

use crate::figures::{self, PlotBounds, Trace};
use fmi2_import::fmu::Value;
use fmi2_import::master::{End, Master, Progress, RunOptions, RunStats, value_f64};
use fmi2_import::system::{Literal, System, VarRef};
use fmi2_import::table::Table;

/// The controller FMU's `controller` items, in order (a test checks them).
pub const CONTROLLERS: [&str; 5] = ["mpc", "mpc_dob", "pid", "lqr", "se3"];
pub const TUNINGS: [&str; 2] = ["default", "paper"];
pub const SCENARIOS: [u32; 2] = [1, 2];
/// Scenario length (s) and communication step = controller sample period (s), docs/design.md §7.
pub const DURATION: f64 = paper::study::DURATION;
pub const STEP: f64 = paper::study::STEP;
/// Position error (m) beyond which a run counts as diverged (as `quad-sim`).
pub const DIVERGED_ERR: f64 = paper::study::DIVERGED_ERROR;
/// The paper's Table 3: IAE per scenario and compute time per control step (s).
pub const PAPER_IAE: [f64; 2] = paper::table3::IAE;
pub const PAPER_STEP_TIME: f64 = paper::table3::STEP_TIME;

/// The printed Table 1 in SI units and radians.
pub fn paper_bounds() -> Bounds {
    Bounds::printed()
}

/// The controller parameters holding the enforced bounds, in `Bounds` field order.
fn bound_params() -> impl Iterator<Item = &'static str> {
    Bounds::FIELDS.iter().map(|f| f.name)
}
const MAX_WAYPOINTS: usize = 10;

/// The two FMU files of the study.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StudyFmus {
    pub controller: PathBuf,
    pub plant: PathBuf,
}

impl StudyFmus {
    /// `QuadController.fmu` and `Quadcopter.fmu` in `dir`.
    pub fn in_dir(dir: &Path) -> Self {
        Self {
            controller: dir.join("QuadController.fmu"),
            plant: dir.join("Quadcopter.fmu"),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("study: {0}")]
    Spec(String),
    #[error(transparent)]
    Master(#[from] fmi2_import::master::MasterError),
}

/// One run of the study: scenario, controller and tuning by name.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct RunSpec {
    pub scenario: u32,
    pub controller: String,
    pub tuning: String,
}

impl RunSpec {
    pub fn new(scenario: u32, controller: &str, tuning: &str) -> Result<Self, StudyError> {
        if !SCENARIOS.contains(&scenario) {
            return Err(StudyError::Spec(format!(
                "scenario {scenario}: expected 1 or 2"
            )));
        }
        if !CONTROLLERS.contains(&controller) {
            return Err(StudyError::Spec(format!(
                "controller {controller}: expected one of {}",
                CONTROLLERS.join(", ")
            )));
        }
        if !TUNINGS.contains(&tuning) {
            return Err(StudyError::Spec(format!(
                "tuning {tuning}: expected default or paper"
            )));
        }
        Ok(Self {
            scenario,
            controller: controller.into(),
            tuning: tuning.into(),
        })
    }

    /// `s1_mpc_default`: file names of the run's outputs.
    pub fn label(&self) -> String {
        format!("s{}_{}_{}", self.scenario, self.controller, self.tuning)
    }

    /// The parameter values that select this run.
    pub fn overrides(&self) -> Vec<(VarRef, Literal)> {
        // Enumerations by item name: the FMU's modelDescription maps them to values.
        let wind = if self.scenario == 2 { "gust" } else { "none" };
        vec![
            (
                VarRef::new("controller", "controller"),
                Literal::Text(self.controller.clone()),
            ),
            (
                VarRef::new("controller", "tuning"),
                Literal::Text(self.tuning.clone()),
            ),
            (
                VarRef::new("plant", "wind_model"),
                Literal::Text(wind.into()),
            ),
        ]
    }
}

/// The study system: `[controller, plant]`, connected by name, 0..stop s at [`STEP`].
pub fn system(fmus: &StudyFmus, stop: f64) -> System {
    let mut s = System::new(0.0, stop, STEP);
    s.add_fmu("controller", &fmus.controller)
        .add_fmu("plant", &fmus.plant);
    s.connect_by_name = true;
    for (from, to) in [("x_ref", "x0"), ("y_ref", "y0"), ("z_ref", "z0")] {
        s.bindings.push(fmi2_import::system::Connection::new(
            VarRef::new("controller", from),
            VarRef::new("plant", to),
        ));
    }
    s
}

fn probes() -> Vec<VarRef> {
    let mut p: Vec<VarRef> = bound_params()
        .map(|n| VarRef::new("controller", n))
        .collect();
    for n in ["T_prev0", "n_waypoints"] {
        p.push(VarRef::new("controller", n));
    }
    for i in 1..=MAX_WAYPOINTS {
        for a in ["x", "y", "z"] {
            p.push(VarRef::new("controller", format!("wp{i}_{a}")));
        }
    }
    p
}

/// Where (s) and why a run's samples ended early.
pub type EarlyEnd = Option<(f64, String)>;

/// One finished run.
#[derive(Clone, Debug)]
pub struct StudyRun {
    pub spec: RunSpec,
    pub table: Table,
    pub metrics: Metrics,
    pub enforced: Bounds,
    /// Per-bound detail of the violations against the enforced and the printed bounds.
    pub violations: Violations,
    pub violations_paper: Violations,
    pub hover_thrust: f64,
    pub waypoints: Vec<[f64; 3]>,
    /// `Some((t, why))` when the run ended early (see the module docs).
    pub diverged: EarlyEnd,
    pub stats: RunStats,
}

/// A run that could not be evaluated; `table` holds the rows recorded before the failure.
#[derive(Debug)]
pub struct StudyFailure {
    pub spec: RunSpec,
    pub error: String,
    pub table: Table,
}

impl std::fmt::Display for StudyFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "scenario {} {} ({}): {}",
            self.spec.scenario, self.spec.controller, self.spec.tuning, self.error
        )
    }
}

impl std::error::Error for StudyFailure {}

struct Columns {
    state: [usize; 12],
    pos_ref: [usize; 3],
    cmd: [usize; 4],
    star: [usize; 2],
    tau_prime: [usize; 3],
    step_time: usize,
    status: [usize; 2],
}

impl Columns {
    fn of(t: &Table) -> Result<Self, String> {
        let c = |n: &str| {
            t.index(n)
                .ok_or_else(|| format!("the recording has no column '{n}'"))
        };
        let many = |names: &[&str]| names.iter().map(|n| c(n)).collect::<Result<Vec<_>, _>>();
        let state = many(&[
            "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
        ])?;
        Ok(Self {
            state: state.try_into().expect("12 names"),
            pos_ref: many(&["x_ref", "y_ref", "z_ref"])?.try_into().expect("3"),
            cmd: many(&["T", "tau_phi", "tau_theta", "tau_psi"])?
                .try_into()
                .expect("4"),
            star: many(&["phi_star", "theta_star"])?.try_into().expect("2"),
            tau_prime: many(&["tau_prime_phi", "tau_prime_theta", "tau_prime_psi"])?
                .try_into()
                .expect("3"),
            step_time: c("step_time")?,
            status: many(&["att_status", "tq_status"])?.try_into().expect("2"),
        })
    }
}

fn pos_err(s: &Sample) -> f64 {
    (0..3)
        .map(|i| (s.pos[i] - s.pos_ref[i]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The samples of the recorded rows, with the in-process study's divergence rules; the second
/// value is where and why they stopped early.
pub fn samples_of(t: &Table) -> Result<(Vec<Sample>, EarlyEnd), String> {
    let c = Columns::of(t)?;
    let mut out = Vec::with_capacity(t.rows.len());
    for row in &t.rows {
        let time = row[0];
        let g = |i: usize| row[i];
        let pos = c.pos_ref.map(|_| 0.0);
        let mut s = Sample {
            t: time,
            pos,
            pos_ref: c.pos_ref.map(g),
            eta: [g(c.state[6]), g(c.state[7]), g(c.state[8])],
            thrust: g(c.cmd[0]),
            tau: [g(c.cmd[1]), g(c.cmd[2]), g(c.cmd[3])],
            phi_star: g(c.star[0]),
            theta_star: g(c.star[1]),
            tau_prime: Some(c.tau_prime.map(g)),
            step_time: g(c.step_time),
            solver_failed: g(c.status[0]) == 2.0 || g(c.status[1]) == 2.0,
        };
        s.pos = [g(c.state[0]), g(c.state[1]), g(c.state[2])];
        let err = pos_err(&s);
        if !c.state.iter().all(|i| row[*i].is_finite()) || err.is_nan() || err > DIVERGED_ERR {
            return Ok((
                out,
                Some((
                    time,
                    format!("state non-finite or position error {err:.3e} m"),
                )),
            ));
        }
        if !(s.thrust.is_finite() && s.tau.iter().all(|v| v.is_finite())) {
            return Ok((out, Some((time, "non-finite command".into()))));
        }
        out.push(s);
    }
    Ok((out, None))
}

fn f64_probe(v: &Value, name: &str) -> Result<f64, String> {
    value_f64(v).ok_or_else(|| format!("controller parameter {name} is not numeric"))
}

/// Runs `spec` on `master` (built from [`system`]), with `extra` values after the spec's own.
pub fn run(
    master: &Master,
    spec: &RunSpec,
    extra: &[(VarRef, Literal)],
    progress: Option<Progress>,
) -> Result<StudyRun, Box<StudyFailure>> {
    let mut overrides = spec.overrides();
    overrides.extend_from_slice(extra);
    let probes = probes();
    let fail = |error: String, table: Table| {
        Box::new(StudyFailure {
            spec: spec.clone(),
            error,
            table,
        })
    };
    let opts = RunOptions {
        overrides: &overrides,
        probes: &probes,
        progress,
        logging: false,
    };
    // A plant failure mid-run ends the run like a divergence (the in-process study's
    // "plant: ..."); a controller failure is an error.
    let (table, values, stats, plant_stop) = match master.run(&opts) {
        Ok(out) => {
            let stop = match &out.end {
                End::Completed => None,
                End::Discarded {
                    unit,
                    at,
                    last_successful_time,
                    ..
                } => {
                    let why = format!(
                        "{unit}: fmi2DoStep returned fmi2Discard at t = {at} s (last successful time {last_successful_time} s)"
                    );
                    if unit != "plant" {
                        return Err(fail(why, out.table));
                    }
                    Some(why)
                }
            };
            (out.table, out.probes, out.stats, stop)
        }
        Err(f) => {
            let plant_failed = matches!(&*f.error, fmi2_import::master::MasterError::Fmu { unit, .. } if unit == "plant");
            if !plant_failed || f.table.rows.is_empty() {
                return Err(fail(f.error.to_string(), f.table));
            }
            (
                f.table,
                f.probes,
                RunStats::default(),
                Some(f.error.to_string()),
            )
        }
    };
    if values.len() != probes.len() {
        // The run failed before the probes were read.
        return Err(fail(
            plant_stop.unwrap_or_else(|| "no parameters were read".into()),
            table,
        ));
    }
    let num = |i: usize| f64_probe(&values[i], &probes[i].var);
    let res = (|| -> Result<_, String> {
        let b: Vec<f64> = (0..Bounds::FIELDS.len())
            .map(num)
            .collect::<Result<_, _>>()?;
        let enforced = Bounds {
            t_min: b[0],
            t_max: b[1],
            dt_max: b[2],
            angle_att: b[3],
            dangle_att: b[4],
            angle_tq: b[5],
            dangle_tq: b[6],
            dpsi: b[7],
            taup: b[8],
            dtaup: b[9],
        };
        let base = Bounds::FIELDS.len();
        // The thrust before the first sample, T_{-1} of the first rate check: the controller's
        // T_prev0 (the plant's hover).
        let hover = num(base)?;
        let n_wp = (num(base + 1)? as usize).min(MAX_WAYPOINTS);
        let waypoints = (0..n_wp)
            .map(|i| {
                let k = base + 2 + 3 * i;
                Ok([num(k)?, num(k + 1)?, num(k + 2)?])
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok((enforced, hover, waypoints))
    })();
    let (enforced, hover, waypoints) = match res {
        Ok(v) => v,
        Err(e) => return Err(fail(e, table)),
    };
    let (samples, mut diverged) = match samples_of(&table) {
        Ok(v) => v,
        Err(e) => return Err(fail(e, table)),
    };
    if diverged.is_none()
        && let Some(why) = plant_stop
    {
        let t = table.rows.last().map_or(0.0, |r| r[0]);
        diverged = Some((t, why));
    }
    let dt = master.system().step;
    let n_steps = master.system().steps();
    let paper = paper_bounds();
    let mut metrics = study_metrics::compute(&samples, dt, hover, &enforced, &paper);
    if diverged.is_some() {
        let last = samples.last().map_or(0.0, pos_err);
        metrics.iae += n_steps.saturating_sub(samples.len()) as f64 * dt * last;
    }
    Ok(StudyRun {
        spec: spec.clone(),
        violations: study_metrics::violations(&samples, &enforced, hover),
        violations_paper: study_metrics::violations(&samples, &paper, hover),
        table,
        metrics,
        enforced,
        hover_thrust: hover,
        waypoints,
        diverged,
        stats,
    })
}

/// The JSON line of a run: exactly the fields of `closed_loop --json`, in its order.
pub fn json_line(r: &StudyRun) -> String {
    study_metrics::json_line(
        r.spec.scenario,
        &r.spec.controller,
        &r.spec.tuning,
        &r.metrics,
    )
}

fn per_bound(v: &Violations) -> serde_json::Value {
    let mut map = serde_json::Map::new();
    for (name, c) in &v.per_bound {
        map.insert(
            name.clone(),
            serde_json::json!({ "count": c.count, "worst": c.worst }),
        );
    }
    serde_json::Value::Object(map)
}

/// Everything about a run for `summary.json`.
pub fn summary_value(r: &StudyRun) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&json_line(r)).expect("json_line writes valid JSON");
    let obj = v.as_object_mut().expect("an object");
    obj.insert(
        "diverged".into(),
        match &r.diverged {
            Some((t, why)) => serde_json::json!({ "t": t, "why": why }),
            None => serde_json::Value::Null,
        },
    );
    obj.insert("violations_per_bound".into(), per_bound(&r.violations));
    obj.insert(
        "violations_paper_per_bound".into(),
        per_bound(&r.violations_paper),
    );
    obj.insert(
        "enforced_bounds".into(),
        serde_json::to_value(r.enforced).expect("plain numbers"),
    );
    obj.insert("hover_thrust".into(), r.hover_thrust.into());
    obj.insert("samples".into(), r.table.rows.len().into());
    let steps = r.stats.steps.max(1) as f64;
    obj.insert(
        "master".into(),
        serde_json::json!({
            "init_ms": r.stats.init.as_secs_f64() * 1e3,
            "loop_us_per_step": r.stats.sweeps.as_secs_f64() * 1e6 / steps,
            "controller_do_step_us_per_step": r.stats.do_step.first().map_or(0.0, |d| d.as_secs_f64() * 1e6 / steps),
            "plant_do_step_us_per_step": r.stats.do_step.get(1).map_or(0.0, |d| d.as_secs_f64() * 1e6 / steps),
            "overhead_us_per_step": r.stats.overhead().as_secs_f64() * 1e6 / steps,
        }),
    );
    v
}

/// The comparison table, with the paper's Table 3 beside it.
pub fn comparison_table(runs: &[StudyRun]) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "Through the FMUs (harness, Gauss-Seidel, h = {STEP} s). Paper, Table 3: IAE {} (scenario 1), {} (scenario 2); {:.0} ms per step (MATLAB/YALMIP, i7-3770).\n",
        PAPER_IAE[0],
        PAPER_IAE[1],
        PAPER_STEP_TIME * 1e3
    ));
    s.push_str(&format!(
        "{:<3} {:<8} {:<8} {:>9} {:>9} {:>9} {:>9} {:>6} {:>6} {:>9} {:>9} {:>8} {:>8} {:>9} {:>9} {:>5}  {}\n",
        "sc", "ctrl", "tuning", "IAE", "paper", "RMSE", "max err", "viol", "v.pap", "worst",
        "effort", "p50 us", "p99 us", "max us", "paper us", "fail", "note"
    ));
    for r in runs {
        let m = &r.metrics;
        let paper = PAPER_IAE[(r.spec.scenario as usize).saturating_sub(1).min(1)];
        let note = r
            .diverged
            .as_ref()
            .map(|(t, w)| format!("diverged at {t:.2} s: {w}"))
            .unwrap_or_default();
        s.push_str(&format!(
            "{:<3} {:<8} {:<8} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>6} {:>6} {:>9.2e} {:>9.3} {:>8.0} {:>8.0} {:>9.0} {:>9.0} {:>5}  {}\n",
            r.spec.scenario,
            r.spec.controller,
            r.spec.tuning,
            m.iae,
            paper,
            m.rmse,
            m.max_err,
            m.violations,
            m.violations_paper,
            m.worst_violation,
            m.effort,
            m.step_us_p50,
            m.step_us_p99,
            m.step_us_max,
            PAPER_STEP_TIME * 1e6,
            m.solver_failures,
            note
        ));
    }
    s
}

fn plot_bounds(b: &Bounds) -> PlotBounds {
    PlotBounds {
        angle_att: b.angle_att,
        angle_tq: b.angle_tq,
        taup: b.taup,
    }
}

/// Writes `dir`: one fmpy-format CSV per run (every recorded signal), `summary.json`, and the
/// figures: Fig. 3 and the error plot per scenario (all runs of the scenario), Fig. 4 and Fig. 5
/// per run. Returns the files written.
pub fn write_results(dir: &Path, runs: &[StudyRun]) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut written = Vec::new();
    for r in runs {
        let p = dir.join(format!("{}.csv", r.spec.label()));
        r.table.write_csv(&p)?;
        written.push(p);
    }
    let summary: Vec<serde_json::Value> = runs.iter().map(summary_value).collect();
    let p = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    std::fs::write(&p, text + "\n").map_err(|e| format!("{}: {e}", p.display()))?;
    written.push(p);
    let label = |r: &StudyRun| {
        if r.spec.tuning == "default" {
            r.spec.controller.clone()
        } else {
            format!("{} ({})", r.spec.controller, r.spec.tuning)
        }
    };
    let mut scenarios: Vec<u32> = runs.iter().map(|r| r.spec.scenario).collect();
    scenarios.dedup();
    scenarios.sort_unstable();
    scenarios.dedup();
    for sc in scenarios {
        let of: Vec<&StudyRun> = runs.iter().filter(|r| r.spec.scenario == sc).collect();
        let traces: Vec<Trace> = of
            .iter()
            .map(|r| Trace {
                label: label(r),
                table: &r.table,
            })
            .collect();
        let title = format!("Scenario {sc}");
        let wp = of.first().map(|r| r.waypoints.clone()).unwrap_or_default();
        written.push(figures::path_figure(
            &dir.join(format!("fig3_path_s{sc}.png")),
            &title,
            &traces,
            &wp,
        )?);
        written.push(figures::error_figure(
            &dir.join(format!("error_s{sc}.png")),
            &title,
            &traces,
        )?);
    }
    for r in runs {
        let trace = Trace {
            label: label(r),
            table: &r.table,
        };
        let title = format!("Scenario {} {}", r.spec.scenario, label(r));
        let b = plot_bounds(&r.enforced);
        written.push(figures::attitude_figure(
            &dir.join(format!("fig4_attitude_{}.png", r.spec.label())),
            &title,
            &trace,
            &b,
        )?);
        written.push(figures::tau_prime_figure(
            &dir.join(format!("fig5_tau_prime_{}.png", r.spec.label())),
            &title,
            &trace,
            &b,
        )?);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    const NAMES: [&str; 30] = [
        "time",
        "x",
        "y",
        "z",
        "vx",
        "vy",
        "vz",
        "phi",
        "theta",
        "psi",
        "p",
        "q",
        "r",
        "x_ref",
        "y_ref",
        "z_ref",
        "T",
        "tau_phi",
        "tau_theta",
        "tau_psi",
        "phi_star",
        "theta_star",
        "tau_prime_phi",
        "tau_prime_theta",
        "tau_prime_psi",
        "step_time",
        "att_status",
        "tq_status",
        "unused_a",
        "unused_b",
    ];

    fn table(rows: &[(f64, f64, f64)]) -> Table {
        // (x, T, att_status) per row; everything else at rest.
        let mut t = Table::new(NAMES.iter().map(|s| s.to_string()).collect());
        for (k, (x, thrust, status)) in rows.iter().enumerate() {
            let mut r = vec![0.0; NAMES.len()];
            r[0] = k as f64 * STEP;
            r[1] = *x;
            r[3] = 5.0;
            r[15] = 5.0;
            r[16] = *thrust;
            r[26] = *status;
            r[27] = -1.0;
            t.push(r);
        }
        t
    }

    #[test]
    fn samples_map_the_columns() {
        let (s, end) = samples_of(&table(&[(0.0, 4.9, 0.0), (0.1, 5.0, 2.0)])).unwrap();
        assert!(end.is_none());
        assert_eq!(s.len(), 2);
        assert_eq!(s[1].pos, [0.1, 0.0, 5.0]);
        assert_eq!(s[1].pos_ref, [0.0, 0.0, 5.0]);
        assert_eq!(s[1].thrust, 5.0);
        assert!(!s[0].solver_failed && s[1].solver_failed);
        assert_eq!(s[1].tau_prime, Some([0.0; 3]));
        assert_eq!(s[1].t, STEP);
    }

    #[test]
    fn divergence_ends_the_samples_like_the_in_process_study() {
        // A non-finite state ends them before its row.
        let (s, end) = samples_of(&table(&[(0.0, 4.9, 0.0), (f64::NAN, 4.9, 0.0)])).unwrap();
        assert_eq!(s.len(), 1);
        assert_eq!(end.unwrap().0, STEP);
        // So does a position error above DIVERGED_ERR ...
        let (s, end) = samples_of(&table(&[(0.0, 4.9, 0.0), (2e3, 4.9, 0.0)])).unwrap();
        assert_eq!(s.len(), 1);
        assert!(end.unwrap().1.contains("position error"));
        // ... and a non-finite command.
        let (s, end) = samples_of(&table(&[(0.0, 4.9, 0.0), (0.0, f64::INFINITY, 0.0)])).unwrap();
        assert_eq!(s.len(), 1);
        assert_eq!(end.unwrap().1, "non-finite command");
    }

    #[test]
    fn missing_columns_are_named() {
        let t = Table::new(vec!["time".into(), "x".into()]);
        assert!(samples_of(&t).unwrap_err().contains("no column 'y'"));
    }

    #[test]
    fn specs_select_the_fmu_parameters() {
        let s = RunSpec::new(2, "pid", "paper").unwrap();
        assert_eq!(s.label(), "s2_pid_paper");
        let o = s.overrides();
        let text = |s: &str| Literal::Text(s.into());
        assert_eq!(o[0], (VarRef::new("controller", "controller"), text("pid")));
        assert_eq!(o[1], (VarRef::new("controller", "tuning"), text("paper")));
        assert_eq!(o[2], (VarRef::new("plant", "wind_model"), text("gust")));
        assert!(RunSpec::new(1, "mpc", "fast").is_err());
        assert!(RunSpec::new(1, "nn", "default").is_err());
        assert_eq!(paper_bounds().dtaup, 0.1 * std::f64::consts::PI / 180.0);
    }
}
