//! Studies through the two FMUs (docs/design.md §7, docs/scenarios.md): the system
//! `[controller, plant]` coupled by equal names (plant outputs `x .. r` -> controller inputs,
//! controller outputs `T, tau_*` -> plant inputs), the controller first at the scenario's step
//! and master algorithm, the metrics of `study-metrics` computed from the recorded rows
//! `k = 0..N-1` exactly as the in-process study (`quad-sim`) computes them from its samples.
//!
//! What the FMUs are told per run: [`Scenario::overrides`] (the controller and tuning by item
//! name, the reference, the start, the vehicle, the wind, the file's raw values) and the user's
//! `--set` values last. The plant starts at the controller's reference at the start time plus
//! the scenario's offset (the bindings `controller.x_ref -> plant.x0 + dx`, ...).
//!
//! Read back after initialization: the enforced bounds (`att_angle_max` .. `dtaup_max`), the
//! controller's `T_prev0` (the thrust before the start, the hover) and its waypoints (`wp1_x` ..).
//!
//! Under a Jacobi master the row of `t_k` holds the controller's outputs of the step at
//! `t_{k-1}` (it is recorded before anything moves): a sample then pairs the plant's row `k`
//! with the controller's row `k + 1`, the command computed from that measurement, and the run
//! takes one step more so the last sample has its command (docs/metrics.md, "Samples").
//!
//! Divergence is handled as in the in-process study: a row whose measured state is non-finite
//! or whose position error exceeds [`DIVERGED_ERR`], or whose command is non-finite, ends the
//! samples before it; a plant that cannot complete its step (fmi2Discard) ends them after the
//! row it failed on; the IAE of a diverged run adds the last error held to the end. Any other
//! FMU error is an error of the run: its rows are kept, its status says what failed.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use study_metrics::{Metrics, Sample, Status, Violations};

use crate::figures::{self, PlotBounds, Trace};
use crate::scenario::{self, Scenario};
use fmi2_import::fmu::Value;
use fmi2_import::master::{End, Master, Progress, Recording, RunOptions, RunStats, value_f64};
use fmi2_import::system::{Algorithm, Literal, System, VarRef};
use fmi2_import::table::Table;
use quad_model::{Bounds, Fields, paper};

/// The controller FMU's `controller` items, in order (a test checks them).
pub const CONTROLLERS: [&str; 5] = ["mpc", "mpc_dob", "pid", "lqr", "se3"];
pub const TUNINGS: [&str; 3] = ["default", "paper", "tracking"];
/// The paper's scenarios, by number (`harness/scenarios/paper_N.toml`).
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
use scenario::MAX_WAYPOINTS;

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
    Scenario(#[from] scenario::ScenarioError),
    #[error(transparent)]
    Master(#[from] fmi2_import::master::MasterError),
}

/// One run of a study: a scenario, a controller, a tuning, a Dryden seed where the scenario
/// has several, and the user's extra values (`--set`).
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    pub scenario: Arc<Scenario>,
    pub controller: String,
    pub tuning: String,
    pub seed: Option<u32>,
    pub extra: Vec<(VarRef, Literal)>,
}

impl RunSpec {
    /// The paper's scenario `n` (`harness/scenarios/paper_N.toml`) with `controller` and
    /// `tuning`.
    pub fn new(scenario: u32, controller: &str, tuning: &str) -> Result<Self, StudyError> {
        if !SCENARIOS.contains(&scenario) {
            return Err(StudyError::Spec(format!(
                "scenario {scenario}: expected 1 or 2"
            )));
        }
        let file = scenario::catalogue_dir().join(format!("paper_{scenario}.toml"));
        let s = Arc::new(Scenario::from_file(&file)?);
        Self::of(s, controller, Some(tuning), None)
    }

    /// A run of `scenario` with `controller`; the tuning is the scenario's unless given.
    pub fn of(
        scenario: Arc<Scenario>,
        controller: &str,
        tuning: Option<&str>,
        seed: Option<u32>,
    ) -> Result<Self, StudyError> {
        if !CONTROLLERS.contains(&controller) {
            return Err(StudyError::Spec(format!(
                "controller {controller}: expected one of {}",
                CONTROLLERS.join(", ")
            )));
        }
        let tuning = tuning.unwrap_or(&scenario.tuning).to_string();
        if !TUNINGS.contains(&tuning.as_str()) {
            return Err(StudyError::Spec(format!(
                "tuning {tuning}: expected one of {}",
                TUNINGS.join(", ")
            )));
        }
        Ok(Self {
            scenario,
            controller: controller.into(),
            tuning,
            seed,
            extra: Vec::new(),
        })
    }

    /// Every run of `scenario`: its controllers (or `only`), one per Dryden seed.
    pub fn all_of(
        scenario: &Arc<Scenario>,
        only: Option<&[String]>,
        tuning: Option<&str>,
    ) -> Result<Vec<Self>, StudyError> {
        let all: Vec<String> = CONTROLLERS.iter().map(|c| c.to_string()).collect();
        let controllers = only.or(scenario.controllers.as_deref()).unwrap_or(&all);
        let mut out = Vec::new();
        for c in controllers {
            for seed in scenario.seeds() {
                out.push(Self::of(scenario.clone(), c, tuning, seed)?);
            }
        }
        Ok(out)
    }

    /// `paper_1_mpc_default`, `dryden_light_lqr_default_seed2`: file names of the run's outputs.
    pub fn label(&self) -> String {
        let seed = self.seed.map(|s| format!("_seed{s}")).unwrap_or_default();
        format!(
            "{}_{}_{}{seed}",
            self.scenario.name, self.controller, self.tuning
        )
    }

    /// The scenario's name, with the seed where it has several.
    pub fn scenario_label(&self) -> String {
        match self.seed {
            Some(s) if self.scenario.seeds().len() > 1 => format!("{}#{s}", self.scenario.name),
            _ => self.scenario.name.clone(),
        }
    }

    /// The parameter values that select this run: the scenario's, the tuning, then `extra`.
    pub fn overrides(&self) -> Vec<(VarRef, Literal)> {
        let mut o = self.scenario.overrides(&self.controller, self.seed);
        o[1].1 = Literal::Text(self.tuning.clone());
        o.extend(self.extra.iter().cloned());
        o
    }
}

/// The system of the paper's scenarios: `[controller, plant]`, connected by name, 0..stop s at
/// [`STEP`], Gauss-Seidel, the plant starting at the reference.
pub fn system(fmus: &StudyFmus, stop: f64) -> System {
    let mut s = System::new(0.0, stop, STEP);
    s.add_fmu("controller", &fmus.controller)
        .add_fmu("plant", &fmus.plant);
    s.connect_by_name = true;
    s.bindings = scenario::start_bindings([0.0; 3]);
    s
}

/// The system of `scenario`: its duration, step, algorithm and start bindings. A Jacobi run
/// takes one step more (see the module docs).
pub fn system_for(fmus: &StudyFmus, scenario: &Scenario) -> System {
    let extra = match scenario.algorithm {
        Algorithm::Jacobi => scenario.step,
        Algorithm::GaussSeidel => 0.0,
    };
    let mut s = System::new(0.0, scenario.duration + extra, scenario.step);
    s.algorithm = scenario.algorithm;
    s.add_fmu("controller", &fmus.controller)
        .add_fmu("plant", &fmus.plant);
    s.connect_by_name = true;
    s.bindings = scenario.bindings();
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
    /// The samples the metrics came from (docs/metrics.md, "Samples").
    pub samples: Vec<Sample>,
    /// The largest position error over the last `SETTLE_WINDOW` of the run (m).
    pub tail_err: f64,
}

impl StudyRun {
    pub fn status(&self) -> Status {
        match &self.diverged {
            None => Status::Completed,
            Some((t, _)) => Status::Diverged { t: *t },
        }
    }

    /// Settled: completed, and the error stayed under `SETTLE_TOLERANCE` over the last
    /// `SETTLE_WINDOW` (docs/metrics.md, "Settled").
    pub fn settled(&self) -> bool {
        self.diverged.is_none() && self.tail_err < study_metrics::SETTLE_TOLERANCE
    }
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
            self.spec.scenario_label(),
            self.spec.controller,
            self.spec.tuning,
            self.error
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
/// value is where and why they stopped early. `lag` is how many rows later the controller's
/// outputs computed from a row's measurement appear: 0 under Gauss-Seidel (controller first),
/// 1 under Jacobi (see the module docs); the last `lag` rows then have no sample.
pub fn samples_of(t: &Table, lag: usize) -> Result<(Vec<Sample>, EarlyEnd), String> {
    let c = Columns::of(t)?;
    let n = t.rows.len().saturating_sub(lag);
    let mut out = Vec::with_capacity(n);
    for (k, row) in t.rows[..n].iter().enumerate() {
        let time = row[0];
        let later = &t.rows[k + lag];
        // The plant's state from this row, the controller's outputs from `later`.
        let g = |i: usize| later[i];
        let pos = c.pos_ref.map(|_| 0.0);
        let mut s = Sample {
            t: time,
            pos,
            pos_ref: c.pos_ref.map(g),
            eta: [0.0; 3],
            thrust: g(c.cmd[0]),
            tau: [g(c.cmd[1]), g(c.cmd[2]), g(c.cmd[3])],
            phi_star: g(c.star[0]),
            theta_star: g(c.star[1]),
            tau_prime: Some(c.tau_prime.map(g)),
            step_time: g(c.step_time),
            solver_failed: g(c.status[0]) == 2.0 || g(c.status[1]) == 2.0,
        };
        s.eta = [row[c.state[6]], row[c.state[7]], row[c.state[8]]];
        s.pos = [row[c.state[0]], row[c.state[1]], row[c.state[2]]];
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
    run_with(master, spec, extra, progress, &Recording::default())
}

/// [`run`] with the rows also to `rec.sink` as they come (the CSV streamed to disk); the
/// metrics need the rows, so `rec.drop_rows` must stay false.
pub fn run_with(
    master: &Master,
    spec: &RunSpec,
    extra: &[(VarRef, Literal)],
    progress: Option<Progress>,
    rec: &Recording,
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
    // A plant that cannot complete its step (fmi2Discard: its state left the numbers) ends the
    // run like a divergence, as in the in-process study; any other FMU error, or a discard of
    // the controller, is an error of the run.
    let (table, values, stats, plant_stop) = match master.run_with(&opts, rec) {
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
        Err(f) => return Err(fail(f.error.to_string(), f.table)),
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
    let lag = match master.system().algorithm {
        Algorithm::GaussSeidel => 0,
        Algorithm::Jacobi => 1,
    };
    let (samples, mut diverged) = match samples_of(&table, lag) {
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
    let n_steps = (spec.scenario.duration / dt).round() as usize;
    let paper = paper_bounds();
    // The MPC plans its first angles from the measured tilt clipped into the angle box
    // (docs/design.md §4.6), so a tilted start's first rate check counts from there (each bound
    // set clips with its own box); the baselines' angle targets start level.
    let from_tilt = matches!(spec.controller.as_str(), "mpc" | "mpc_dob");
    let star = |b: &Bounds| {
        let a = b.angle_att.abs();
        let tilt = if from_tilt {
            spec.scenario.attitude
        } else {
            [0.0; 3]
        };
        [tilt[0].clamp(-a, a), tilt[1].clamp(-a, a)]
    };
    let mut metrics =
        study_metrics::compute_from(&samples, dt, hover, &enforced, &paper, star(&enforced));
    let printed = study_metrics::violations_from(&samples, &paper, hover, star(&paper));
    metrics.violations_paper = printed.samples;
    if diverged.is_some() {
        let last = samples.last().map_or(0.0, pos_err);
        metrics.iae += n_steps.saturating_sub(samples.len()) as f64 * dt * last;
    }
    Ok(StudyRun {
        spec: spec.clone(),
        violations: study_metrics::violations_from(&samples, &enforced, hover, star(&enforced)),
        violations_paper: printed,
        table,
        metrics,
        enforced,
        hover_thrust: hover,
        waypoints,
        diverged,
        stats,
        tail_err: study_metrics::tail_error(
            &samples,
            spec.scenario.duration,
            study_metrics::SETTLE_WINDOW,
        ),
        samples,
    })
}

/// The JSON line of a run: the fields of `closed_loop --json`, in its order.
pub fn json_line(r: &StudyRun) -> String {
    study_metrics::json_line(
        &r.spec.scenario_label(),
        &r.spec.controller,
        &r.spec.tuning,
        Some(&r.metrics),
        Some(r.tail_err),
        &r.status(),
    )
}

/// The JSON line of a run that ended in an error: every metric `null`, the status naming the
/// FMU, the call and the time.
pub fn error_line(f: &StudyFailure) -> String {
    study_metrics::json_line(
        &f.spec.scenario_label(),
        &f.spec.controller,
        &f.spec.tuning,
        None,
        None,
        &Status::Error(f.error.clone()),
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

/// The comparison table, with the paper's Table 3 beside the paper's scenarios.
pub fn comparison_table(runs: &[StudyRun]) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "Through the FMUs (harness). Paper, Table 3: IAE {} (scenario 1), {} (scenario 2); {:.0} ms per step (MATLAB/YALMIP, i7-3770).\n",
        PAPER_IAE[0],
        PAPER_IAE[1],
        PAPER_STEP_TIME * 1e3
    ));
    let width = runs
        .iter()
        .map(|r| r.spec.scenario_label().len())
        .max()
        .unwrap_or(8)
        .max(8);
    s.push_str(&format!(
        "{:<width$} {:<8} {:<8} {:>9} {:>7} {:>9} {:>9} {:>9} {:>5} {:>5} {:>6} {:>9} {:>9} {:>8} {:>8} {:>9} {:>4}  {}\n",
        "scenario", "ctrl", "tuning", "IAE", "paper", "RMSE", "max err", "tail err", "settl", "viol",
        "v.pap", "worst", "effort", "p50 us", "p99 us", "max us", "fail", "status"
    ));
    for r in runs {
        let m = &r.metrics;
        let paper = r.spec.scenario.paper.map_or("-".to_string(), |n| {
            format!("{:.4}", PAPER_IAE[(n as usize - 1).min(1)])
        });
        let status = match &r.diverged {
            Some((t, w)) => format!("diverged at {t:.2} s: {w}"),
            None => "completed".into(),
        };
        s.push_str(&format!(
            "{:<width$} {:<8} {:<8} {:>9} {:>7} {:>9} {:>9} {:>9} {:>5} {:>5} {:>6} {:>9.2e} {:>9.3} {:>8.0} {:>8.0} {:>9.0} {:>4}  {}\n",
            r.spec.scenario_label(),
            r.spec.controller,
            r.spec.tuning,
            crate::scorecard::figure(m.iae, 4),
            paper,
            crate::scorecard::figure(m.rmse, 4),
            crate::scorecard::figure(m.max_err, 4),
            crate::scorecard::figure(r.tail_err, 4),
            if r.settled() { "yes" } else { "no" },
            m.violations,
            m.violations_paper,
            m.worst_violation,
            m.effort,
            m.step_us_p50,
            m.step_us_p99,
            m.step_us_max,
            m.solver_failures,
            status
        ));
    }
    s
}

fn plot_bounds(b: &Bounds) -> PlotBounds {
    PlotBounds {
        angle_att: b.angle_att,
        angle_tq: b.angle_tq,
        taup: b.taup,
        dtaup: b.dtaup,
    }
}

/// A run drawn in a scenario's main figures; the others (diverged, or off by more than this)
/// get figures of their own, so they do not set the frame of the rest.
const FRAMED_MAX_ERR: f64 = 1.0;

fn framed(r: &StudyRun) -> bool {
    r.diverged.is_none() && r.metrics.max_err <= FRAMED_MAX_ERR
}

/// The label of a run in a figure: the controller, with the tuning and seed when not default.
fn trace_label(r: &StudyRun) -> String {
    let mut l = r.spec.controller.clone();
    if r.spec.tuning != "default" {
        l.push_str(&format!(" ({})", r.spec.tuning));
    }
    if let Some(seed) = r.spec.seed.filter(|_| r.spec.scenario.seeds().len() > 1) {
        l.push_str(&format!(" #{seed}"));
    }
    l
}

fn trace(r: &StudyRun) -> Trace<'_> {
    Trace {
        label: trace_label(r),
        controller: r.spec.controller.clone(),
        table: &r.table,
    }
}

/// What [`write_results`] could not do.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    #[error("{path}: {why}")]
    Io { path: String, why: String },
    #[error(transparent)]
    Figure(#[from] figures::FigureError),
}

fn io_error(path: &Path) -> impl Fn(std::io::Error) -> ResultsError + '_ {
    move |e| ResultsError::Io {
        path: path.display().to_string(),
        why: e.to_string(),
    }
}

/// Which figures [`write_results`] draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Figures {
    /// Per scenario (Fig. 3, the error plot) and per run (Fig. 4, Fig. 5).
    #[default]
    All,
    /// Per scenario only.
    Scenarios,
    None,
}

/// Writes `dir`: one fmpy-format CSV per run (every recorded signal), `summary.json`, and the
/// figures: Fig. 3 and the error plot per scenario (all runs of the scenario; runs that
/// diverged or went far off in a Fig. 3 of their own), Fig. 4 and Fig. 5 per run. Returns the
/// files written.
pub fn write_results(
    dir: &Path,
    runs: &[StudyRun],
    which: Figures,
) -> Result<Vec<PathBuf>, ResultsError> {
    std::fs::create_dir_all(dir).map_err(io_error(dir))?;
    let mut written = Vec::new();
    for r in runs {
        let p = dir.join(format!("{}.csv", r.spec.label()));
        r.table.write_csv(&p).map_err(|why| ResultsError::Io {
            path: p.display().to_string(),
            why,
        })?;
        written.push(p);
    }
    let summary: Vec<serde_json::Value> = runs.iter().map(summary_value).collect();
    let p = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&summary).expect("plain values serialize");
    std::fs::write(&p, text + "\n").map_err(io_error(&p))?;
    written.push(p);
    if which == Figures::None {
        return Ok(written);
    }
    let mut scenarios: Vec<&str> = Vec::new();
    for r in runs {
        if !scenarios.contains(&r.spec.scenario.name.as_str()) {
            scenarios.push(&r.spec.scenario.name);
        }
    }
    for sc in scenarios {
        let of: Vec<&StudyRun> = runs.iter().filter(|r| r.spec.scenario.name == sc).collect();
        let title = of[0]
            .spec
            .scenario
            .paper
            .map_or_else(|| sc.to_string(), |n| format!("Scenario {n} ({sc})"));
        let wp = of[0].waypoints.clone();
        let (inside, outside): (Vec<&StudyRun>, Vec<&StudyRun>) =
            of.iter().partition(|r| framed(r));
        for (runs, suffix, what) in [
            (&inside, "", ""),
            (&outside, "_far", " (diverged or > 1 m off)"),
        ] {
            if runs.is_empty() {
                continue;
            }
            let traces: Vec<Trace> = runs.iter().map(|r| trace(r)).collect();
            written.push(figures::path_figure(
                &dir.join(format!("fig3_path_{sc}{suffix}.png")),
                &format!("{title}{what}"),
                &traces,
                &wp,
            )?);
        }
        let traces: Vec<Trace> = of.iter().map(|r| trace(r)).collect();
        written.push(figures::error_figure(
            &dir.join(format!("error_{sc}.png")),
            &title,
            &traces,
        )?);
    }
    if which == Figures::Scenarios {
        return Ok(written);
    }
    let printed = plot_bounds(&paper_bounds());
    for r in runs {
        let t = trace(r);
        let title = format!("{} {}", r.spec.scenario_label(), trace_label(r));
        let b = plot_bounds(&r.enforced);
        written.push(figures::attitude_figure(
            &dir.join(format!("fig4_attitude_{}.png", r.spec.label())),
            &title,
            &t,
            &b,
            &printed,
        )?);
        written.push(figures::tau_prime_figure(
            &dir.join(format!("fig5_tau_prime_{}.png", r.spec.label())),
            &title,
            &t,
            &b,
            &printed,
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
        let (s, end) = samples_of(&table(&[(0.0, 4.9, 0.0), (0.1, 5.0, 2.0)]), 0).unwrap();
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
        let (s, end) = samples_of(&table(&[(0.0, 4.9, 0.0), (f64::NAN, 4.9, 0.0)]), 0).unwrap();
        assert_eq!(s.len(), 1);
        assert_eq!(end.unwrap().0, STEP);
        // So does a position error above DIVERGED_ERR ...
        let (s, end) = samples_of(&table(&[(0.0, 4.9, 0.0), (2e3, 4.9, 0.0)]), 0).unwrap();
        assert_eq!(s.len(), 1);
        assert!(end.unwrap().1.contains("position error"));
        // ... and a non-finite command.
        let (s, end) =
            samples_of(&table(&[(0.0, 4.9, 0.0), (0.0, f64::INFINITY, 0.0)]), 0).unwrap();
        assert_eq!(s.len(), 1);
        assert_eq!(end.unwrap().1, "non-finite command");
    }

    #[test]
    fn missing_columns_are_named() {
        let t = Table::new(vec!["time".into(), "x".into()]);
        assert!(samples_of(&t, 0).unwrap_err().contains("no column 'y'"));
    }

    /// Under Jacobi a sample pairs the plant's row with the controller's next row, and the
    /// last row has no sample.
    #[test]
    fn jacobi_samples_take_the_command_of_the_next_row() {
        let t = table(&[(0.0, 4.9, 0.0), (0.1, 5.0, 0.0), (0.2, 5.1, 0.0)]);
        let (s, end) = samples_of(&t, 1).unwrap();
        assert!(end.is_none());
        assert_eq!(s.len(), 2);
        assert_eq!((s[0].pos[0], s[0].thrust), (0.0, 5.0));
        assert_eq!((s[1].pos[0], s[1].thrust), (0.1, 5.1));
    }

    #[test]
    fn specs_select_the_fmu_parameters() {
        let s = RunSpec::new(2, "pid", "paper").unwrap();
        assert_eq!(s.label(), "paper_2_pid_paper");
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
