//! In-process closed-loop study (docs/design.md §7): the truth plant of `quad-plant` and a controller of
//! `quad-controller`, with no FMI in between. The harness runs the same scenarios through the FMUs.
//!
//! Protocol: 10 s at `dt = 0.01 s`, start at rest at the first waypoint (zero velocity, angles
//! and rates), the controller's previous inputs at hover. At `t_k = k dt`, `k = 0..1000`: read
//! the plant state, `controller.step(t_k, state)`, record the sample, then advance the plant over
//! `[t_k, t_k + dt]` with the command held and no external wind input. The controller's nominal
//! model has the same parameters as the plant (docs/design.md §5: it knows the drag law, not the wind).
//! [`run_with_options`] also starts off the reference (`RunOptions::offset`) or delays the
//! plant's input by whole samples as a Jacobi master does (`RunOptions::plant_delay`,
//! `docs/design.md §7` otherwise unchanged).
//!
//! A run that diverges (plant error, non-finite state or command, position error above
//! `DIVERGED_ERR`) stops there and is marked `diverged`; its samples end at the last step the
//! controller acted on a finite state. Its IAE is the recorded integral plus the last recorded
//! error held to the end of the scenario, so a diverged run cannot look better than it was by
//! stopping early; RMSE and max error are over the recorded samples.

pub mod roa;

use quad_controller::build::{build_controller, reference_for};
use quad_controller::controller::{
    Controller, ControllerError, ControllerKind, Diagnostics, SolveStatus,
};
use quad_controller::reference::{Reference, ReferenceConfig, enforced_bounds};
use quad_controller::tuning::Tuning;
use quad_model::{QuadParams, State, Wrench};
use quad_plant::{Plant, WindModel};
use std::sync::Arc;
use std::time::Instant;
use study_metrics::{Bounds, Metrics, Sample};

/// Scenario length (s) and sample count.
pub const DURATION: f64 = quad_model::paper::study::DURATION;
/// Position error (m) beyond which a run counts as diverged.
pub const DIVERGED_ERR: f64 = quad_model::paper::study::DIVERGED_ERROR;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scenario {
    /// Drag, no wind.
    One,
    /// Drag and the north-east 1-cos gust (docs/design.md §3).
    Two,
}

impl Scenario {
    pub const ALL: [Scenario; 2] = [Scenario::One, Scenario::Two];

    pub fn number(self) -> u32 {
        match self {
            Self::One => 1,
            Self::Two => 2,
        }
    }

    pub fn from_number(n: u32) -> Option<Self> {
        match n {
            1 => Some(Self::One),
            2 => Some(Self::Two),
            _ => None,
        }
    }

    pub fn wind(self) -> WindModel {
        match self {
            Self::One => WindModel::None,
            Self::Two => WindModel::paper_gust(),
        }
    }
}

/// Dryden turbulence of the plant FMU's `wind_model = 4` scales with `sigma_u = sigma_v = sigma`
/// and `sigma_w = sigma / 2` (docs/design.md §5.6, "Under Dryden turbulence").
pub fn dryden_wind(seed: u64, sigma: f64) -> WindModel {
    let mut w = WindModel::dryden_light(seed);
    if let WindModel::Dryden { intensity, .. } = &mut w {
        *intensity = [sigma, sigma, 0.5 * sigma];
    }
    w
}

/// The tuning a probe example flies (`examples/roa`, `dryden_probe`, `accuracy`), read from the
/// environment so a change can be measured before it becomes a tuning:
/// `TUNING=name` (default `default`), `PROBE_SET="field=value,..."` over the FMU parameters
/// (`quad_model::Fields`), and the options that are not FMU parameters: `SAMPLED_LEAD=x`
/// (sampled angles with correction lead `x`, docs/design.md §5.8), `SAMPLED_FROM_RATE=1|0` (its
/// first step from the measured rate), `TQ_SLACK=w` (the torque layer's slack weight) and
/// `TQ_MARGIN=m` (its angle-change margin), `ATT_NP=n` (the attitude horizon). A malformed value is an error naming it.
pub fn probe_tuning() -> Result<Tuning, String> {
    use quad_controller::tuning::TuningKind;
    let var = |name: &str| std::env::var(name).ok().filter(|v| !v.is_empty());
    let number = |name: &str| -> Result<Option<f64>, String> {
        var(name)
            .map(|v| v.parse::<f64>().map_err(|e| format!("{name}={v}: {e}")))
            .transpose()
    };
    let kind = match var("TUNING") {
        Some(n) => {
            TuningKind::from_name(&n).ok_or_else(|| format!("TUNING={n}: no such tuning"))?
        }
        None => TuningKind::Default,
    };
    let mut t = Tuning::of_kind(kind);
    if let Some(set) = var("PROBE_SET") {
        for kv in set.split(',').filter(|s| !s.is_empty()) {
            let (k, v) = kv
                .split_once('=')
                .ok_or_else(|| format!("PROBE_SET: {kv:?} is not name=value"))?;
            let (f, i) = <Tuning as quad_model::Fields>::find(k)
                .ok_or_else(|| format!("PROBE_SET: no tuning field {k:?}"))?;
            let v: f64 = v.parse().map_err(|e| format!("PROBE_SET: {k}={v}: {e}"))?;
            (f.setter(i))(&mut t, v);
        }
    }
    if let Some(lead) = number("SAMPLED_LEAD")? {
        t.attitude.sampled_angles = true;
        t.attitude.correction_lead = lead;
    }
    if let Some(v) = var("SAMPLED_FROM_RATE") {
        t.attitude.first_step_from_rate = v == "1";
    }
    if let Some(w) = number("TQ_SLACK")? {
        t.slack_weight = w;
    }
    if let Some(m) = number("TQ_MARGIN")? {
        t.torque.dangle_margin = m;
    }
    let count = |name: &str| -> Result<Option<usize>, String> {
        var(name)
            .map(|v| v.parse::<usize>().map_err(|e| format!("{name}={v}: {e}")))
            .transpose()
    };
    if let Some(n) = count("ATT_NP")? {
        t.attitude.np = n;
    }
    t.validate().map_err(|e| format!("probe tuning: {e}"))?;
    Ok(t)
}

/// What a Dryden run of `tests/dryden.rs` and its probes reports (docs/design.md §5.6): the IAE
/// over the scenario's first [`DURATION`] seconds (the turbulence), the position error over the
/// last `SETTLE_WINDOW` seconds of the whole run (still air), and the enforced-bound
/// violations and failed solves over the whole run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrydenFigures {
    pub iae: f64,
    pub tail: f64,
    pub violations: usize,
    pub failures: usize,
}

/// [`DrydenFigures`] of `samples` (one per `tuning.dt` from 0), the hover thrust `hover`, the
/// tail ending at `last_t`, the time of the run's last sample.
pub fn dryden_figures(
    samples: &[Sample],
    tuning: &Tuning,
    hover: f64,
    last_t: f64,
) -> DrydenFigures {
    let dt = tuning.dt;
    let n10 = ((DURATION / dt).round() as usize).min(samples.len());
    let bounds = bounds_of(tuning);
    let m10 = study_metrics::compute(&samples[..n10], dt, hover, &bounds, &paper_bounds());
    let all = study_metrics::compute(samples, dt, hover, &bounds, &paper_bounds());
    DrydenFigures {
        iae: m10.iae,
        tail: study_metrics::tail_error(samples, last_t, study_metrics::SETTLE_WINDOW),
        violations: all.violations,
        failures: all.solver_failures,
    }
}

/// The metrics' sample of one control step: the measured state `y` at `t`, the reference
/// position, the command and what the controller reports of its step.
pub fn sample_of(
    t: f64,
    y: &State,
    pos_ref: [f64; 3],
    cmd: &Wrench,
    diag: &Diagnostics,
    step_time: f64,
) -> Sample {
    Sample {
        t,
        pos: y.pos,
        pos_ref,
        eta: y.eta,
        thrust: cmd.thrust,
        tau: cmd.tau,
        phi_star: diag.phi_star,
        theta_star: diag.theta_star,
        tau_prime: Some(diag.tau_prime),
        step_time,
        solver_failed: diag.attitude.status == SolveStatus::Failed
            || diag.torque.status == SolveStatus::Failed,
    }
}

/// The bounds a tuning enforces (violations are counted against these) ...
pub fn bounds_of(tuning: &Tuning) -> Bounds {
    enforced_bounds(tuning)
}

/// ... and the printed Table 1 (counted separately, docs/design.md §6b).
pub fn paper_bounds() -> Bounds {
    enforced_bounds(&Tuning::paper())
}

/// Everything recorded at one sample, for the CSV time series.
#[derive(Clone, Copy, Debug, Default)]
pub struct Row {
    pub t: f64,
    pub pos: [f64; 3],
    pub pos_ref: [f64; 3],
    pub vel: [f64; 3],
    pub eta: [f64; 3],
    pub eta_ref: [f64; 3],
    pub command: Wrench,
    pub diag: Diagnostics,
    /// Air velocity the plant applied over the step (m/s).
    pub wind: [f64; 3],
}

#[derive(Clone, Debug)]
pub struct RunResult {
    pub scenario: Scenario,
    pub kind: ControllerKind,
    pub tuning: Tuning,
    pub samples: Vec<Sample>,
    pub metrics: Metrics,
    pub rows: Vec<Row>,
    /// `Some((t, why))` when the run stopped early.
    pub diverged: Option<(f64, String)>,
}

/// Runs `scenario` with a controller of `kind`, `tuning`, the bound-aware reference of the
/// tuning (`build::reference_for`) and the docs/design.md §2 parameters for both plant and model.
pub fn run(
    scenario: Scenario,
    kind: ControllerKind,
    tuning: &Tuning,
) -> Result<RunResult, ControllerError> {
    let model = QuadParams::default();
    let reference = Arc::new(reference_for(tuning, &model, ReferenceConfig::default())?);
    let mut ctrl = build_controller(kind, tuning, &model, reference.clone())?;
    run_with(scenario, ctrl.as_mut(), tuning, &model, &reference)
}

/// As `run`, with a controller and reference built by the caller (variant studies). `model`
/// is the plant's parameters; the controller may have been built with other ones (its thrust
/// before the first step is set to this plant's hover, `Controller::set_previous_thrust`).
pub fn run_with(
    scenario: Scenario,
    ctrl: &mut dyn Controller,
    tuning: &Tuning,
    model: &QuadParams,
    reference: &Reference,
) -> Result<RunResult, ControllerError> {
    run_with_previous_thrust(
        scenario,
        ctrl,
        tuning,
        model,
        reference,
        model.hover_thrust(),
    )
}

/// As `run_with`, with the controller's thrust before the first step given (the mass-mismatch
/// study runs the old start, the model's own `m g`, with it). The violation count still takes
/// the plant's hover as `T_{-1}`.
pub fn run_with_previous_thrust(
    scenario: Scenario,
    ctrl: &mut dyn Controller,
    tuning: &Tuning,
    model: &QuadParams,
    reference: &Reference,
    previous_thrust: f64,
) -> Result<RunResult, ControllerError> {
    let opts = RunOptions {
        previous_thrust: Some(previous_thrust),
        ..RunOptions::default()
    };
    run_with_options(scenario, ctrl, tuning, model, reference, &opts)
}

/// Largest master input delay [`run_with_options`] simulates (samples).
pub const MAX_PLANT_DELAY: usize = 8;

/// How a study run departs from the `docs/design.md §7` protocol (the default departs in nothing).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunOptions {
    /// Start at rest at the reference start plus this offset (m).
    pub offset: [f64; 3],
    /// The master's input delay `d` (samples, at most [`MAX_PLANT_DELAY`]): over
    /// `[t_k, t_k + dt]` the plant applies the command the controller computed at `t_{k-d}`,
    /// and before the first ones the hover command `(T_{-1}, 0)`. 0 is the Gauss-Seidel master
    /// with the controller stepped first (`docs/fmu-interface.md`); 1 is a Jacobi master, which
    /// steps both FMUs in parallel from the values exchanged at `t_k`, so the plant's input over
    /// `[t_k, t_{k+1}]` is what the controller output at `t_{k-1}`. The recorded samples keep the
    /// controller's outputs in the order it computed them, the order the plant applies them in.
    pub plant_delay: usize,
    /// The controller's thrust before the first step, `T_{-1}` (`Controller::set_previous_thrust`,
    /// also the thrust of the hover command a delayed master applies first); `None`: the plant's
    /// hover. The violation count takes the plant's hover as `T_{-1}` in any case.
    pub previous_thrust: Option<f64>,
    /// The plant's wind instead of the scenario's (`docs/design.md §3`, e.g. Dryden turbulence).
    pub wind: Option<WindModel>,
    /// Initial velocity (m/s), roll/pitch/yaw (rad) and body rates (rad/s) instead of rest: a
    /// perturbed start (region of attraction, docs/region-of-attraction.md).
    pub vel: [f64; 3],
    pub eta: [f64; 3],
    pub omega: [f64; 3],
    /// Run length (s) instead of the scenario's `DURATION`; the reference holds its end point
    /// after its last waypoint.
    pub duration: Option<f64>,
}

/// The general study run: `scenario` from rest at the reference start plus `opts.offset`, with
/// the master's input delay `opts.plant_delay` (see [`RunOptions`]).
pub fn run_with_options(
    scenario: Scenario,
    ctrl: &mut dyn Controller,
    tuning: &Tuning,
    model: &QuadParams,
    reference: &Reference,
    opts: &RunOptions,
) -> Result<RunResult, ControllerError> {
    if opts.plant_delay > MAX_PLANT_DELAY {
        return Err(ControllerError::Config(format!(
            "plant delay {} samples is more than {MAX_PLANT_DELAY}",
            opts.plant_delay
        )));
    }
    if !opts.offset.iter().all(|v| v.is_finite()) {
        return Err(ControllerError::Config(format!(
            "initial offset {:?} m is not finite",
            opts.offset
        )));
    }
    let start = [opts.vel, opts.eta, opts.omega];
    if !start.iter().flatten().all(|v| v.is_finite()) {
        return Err(ControllerError::Config(format!(
            "initial velocity, attitude or rates {start:?} not finite"
        )));
    }
    let duration = opts.duration.unwrap_or(DURATION);
    if !(duration.is_finite() && duration > 0.0) {
        return Err(ControllerError::Config(format!(
            "run length {duration} s is not finite and > 0"
        )));
    }
    let previous_thrust = opts.previous_thrust.unwrap_or_else(|| model.hover_thrust());
    let dt = tuning.dt;
    let n_steps = (duration / dt).round() as usize;
    let r0 = reference.sample(0.0);
    let initial = State {
        // Without an offset exactly the `docs/design.md §7` start (no `-0.0 + 0.0` sign change).
        pos: if opts.offset == [0.0; 3] {
            r0.pos
        } else {
            std::array::from_fn(|i| r0.pos[i] + opts.offset[i])
        },
        vel: opts.vel,
        eta: opts.eta,
        omega: opts.omega,
    };
    let mut plant = Plant::new(
        *model,
        initial,
        opts.wind.clone().unwrap_or_else(|| scenario.wind()),
        quad_plant::plant::DEFAULT_MAX_STEP,
    )
    .map_err(|e| ControllerError::Config(format!("plant: {e}")))?;
    // docs/design.md §7: at rest, previous inputs at hover. The vehicle was held by the plant's hover
    // thrust (the T_{-1} of the violation count); a controller whose model mass differs would
    // otherwise start from its own m g, 0.235 N off at -4.8 %, which the printed thrust rate
    // bound cannot recover (README, mass mismatch). With model == plant this changes nothing.
    ctrl.set_previous_thrust(previous_thrust);
    // Commands computed but not yet applied by a delayed master, oldest first: at rest the
    // vehicle was held by the hover command.
    let hover_cmd = Wrench {
        thrust: previous_thrust,
        tau: [0.0; 3],
    };
    let mut in_flight = [hover_cmd; MAX_PLANT_DELAY + 1];
    let mut samples = Vec::with_capacity(n_steps);
    let mut rows = Vec::with_capacity(n_steps);
    let mut diverged = None;
    for k in 0..n_steps {
        let t = k as f64 * dt;
        let y = *plant.state();
        let r = reference.sample(t);
        let err = (0..3)
            .map(|i| (y.pos[i] - r.pos[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        if !y.to_array().iter().all(|v| v.is_finite()) || err.is_nan() || err > DIVERGED_ERR {
            diverged = Some((t, format!("state non-finite or position error {err:.3e} m")));
            break;
        }
        let t0 = Instant::now();
        let (cmd, diag) = ctrl.step(t, &y);
        let step_time = t0.elapsed().as_secs_f64();
        if !(cmd.thrust.is_finite() && cmd.tau.iter().all(|v| v.is_finite())) {
            diverged = Some((t, "non-finite command".into()));
            break;
        }
        samples.push(sample_of(t, &y, r.pos, &cmd, &diag, step_time));
        let mut row = Row {
            t,
            pos: y.pos,
            pos_ref: r.pos,
            vel: y.vel,
            eta: y.eta,
            eta_ref: r.eta,
            command: cmd,
            diag,
            wind: [0.0; 3],
        };
        // The command the plant applies now: u_{k-d} (with d = 0, the one just computed).
        let d = opts.plant_delay;
        in_flight[d] = cmd;
        let applied = in_flight[0];
        in_flight.copy_within(1..=d, 0);
        match plant.step(&applied, [0.0; 3], dt) {
            Ok(applied) => {
                row.wind = applied.wind;
                rows.push(row);
            }
            Err(e) => {
                rows.push(row);
                diverged = Some((t, format!("plant: {e}")));
                break;
            }
        }
    }
    let hover = model.hover_thrust();
    let mut metrics =
        study_metrics::compute(&samples, dt, hover, &bounds_of(tuning), &paper_bounds());
    if diverged.is_some() {
        let last_err = samples
            .last()
            .map(|s| {
                (0..3)
                    .map(|i| (s.pos[i] - s.pos_ref[i]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .unwrap_or(0.0);
        metrics.iae += (n_steps - samples.len()) as f64 * dt * last_err;
    }
    Ok(RunResult {
        scenario,
        kind: ctrl.kind(),
        tuning: *tuning,
        samples,
        metrics,
        rows,
        diverged,
    })
}

/// Header and lines of the CSV time series of a run (one line per sample).
pub fn csv_header() -> &'static str {
    "scenario,controller,tuning,t,x,y,z,x_ref,y_ref,z_ref,vx,vy,vz,phi,theta,psi,phi_ref,theta_ref,psi_ref,\
     phi_star,theta_star,T,tau_phi,tau_theta,tau_psi,taup_phi,taup_theta,taup_psi,\
     d_hat_x,d_hat_y,d_hat_z,wind_x,wind_y,wind_z,att_solve_us,att_iter,att_status,tq_solve_us,tq_iter,tq_status,step_us"
}

pub fn csv_lines(r: &RunResult) -> impl Iterator<Item = String> + '_ {
    r.rows.iter().map(move |w| {
        let d = &w.diag;
        let mut f: Vec<String> = vec![
            r.scenario.number().to_string(),
            r.kind.name().to_string(),
            r.tuning.kind.name().to_string(),
        ];
        let nums = [w.t]
            .iter()
            .chain(&w.pos)
            .chain(&w.pos_ref)
            .chain(&w.vel)
            .chain(&w.eta)
            .chain(&w.eta_ref)
            .chain(&[d.phi_star, d.theta_star, w.command.thrust])
            .chain(&w.command.tau)
            .chain(&d.tau_prime)
            .chain(&d.d_hat)
            .chain(&w.wind)
            .copied()
            .collect::<Vec<f64>>();
        f.extend(nums.iter().map(|v| format!("{v:.9e}")));
        f.push(format!("{:.3}", d.attitude.solve_time * 1e6));
        f.push(d.attitude.iterations.to_string());
        f.push(d.attitude.status.code().to_string());
        f.push(format!("{:.3}", d.torque.solve_time * 1e6));
        f.push(d.torque.iterations.to_string());
        f.push(d.torque.status.code().to_string());
        f.push(format!("{:.3}", d.step_time * 1e6));
        f.join(",")
    })
}
