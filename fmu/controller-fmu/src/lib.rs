#![allow(non_snake_case)] // the library is named after the FMU's modelIdentifier
//! FMU "QuadController": the controllers of `quad-controller` (two-layer MPC, offset-free MPC,
//! PID, LQR) behind the generic FMI 2.0 co-simulation layer of `fmi2-export`. This file maps
//! the interface (docs/fmu-interface.md) onto the library; every variable is declared once,
//! from the field tables next to the structs it reads (`State`, `QuadParams`, `Wrench`,
//! `Tuning`, `RefSample`, `Diagnostics`).
//!
//! Sampling: the inputs (the measured state) set at `t_k` are sampled by `fmi2DoStep(t_k, h)`,
//! which runs `h / sample_period` controller ticks on them (h must be an integer multiple of the
//! sample period) and leaves the command `u_k` in the outputs, to be applied by the plant over
//! `[t_k, t_k + h]` in a Gauss-Seidel master (controller first). No hidden one-step delay.

use fmi2_export::{
    Declaration, DeclarationBuilder, InstanceContext, Logger, Model, ModelError, StepError,
    Variability,
};
use quad_controller::build::{build_controller_with_delay, reference_for};
use quad_controller::{
    Controller, ControllerKind, Diagnostics, RefSample, Reference, Tuning, TuningKind,
};
use quad_fmi::{
    Naming, Role, declare, declare_outputs, no_range, params_range, self_contained, sentence,
};
use quad_model::mixer::rotor_speeds;
use quad_model::{Fields, QuadParams, State, Wrench};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

const STATE_VERSION: u32 = 2;
/// An Integer output: name, description, reader.
type IntOutput = (&'static str, &'static str, fn(&Diagnostics) -> i32);
/// Relative tolerance on `h / sample_period` being an integer.
const TICK_RTOL: f64 = 1e-9;

mod settings;

use settings::{
    INPUT_DELAY_RANGE, MAX_TICKS_PER_STEP, MAX_WAYPOINT_COORD, MAX_WAYPOINT_TIME,
    N_WAYPOINTS_RANGE, SPLINE_DEGREE_RANGE, Settings, TUNING_COUNTS, WAYPOINT_COLUMNS,
    default_settings, tunable_range,
};

/// The outputs of the last tick.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Outputs {
    cmd: Wrench,
    w_cmd: [f64; 4],
    reference: RefSample,
    diag: Diagnostics,
}

pub struct QuadControllerFmu {
    s: Settings,
    /// Built at `fmi2ExitInitializationMode`.
    built: Option<Built>,
    out: Outputs,
}

struct Built {
    settings: Settings,
    tuning: Tuning,
    reference: Arc<Reference>,
    ctrl: Box<dyn Controller>,
}

#[derive(Serialize, Deserialize)]
struct Snapshot {
    version: u32,
    settings: Settings,
    /// The settings the controller was built from and its dynamic state, if initialized.
    built: Option<(Settings, Vec<f64>)>,
    out: Outputs,
}

impl Built {
    /// One line for the log: the controller, the tuning and the key settings it runs with.
    fn describe(&self) -> String {
        let s = &self.settings;
        let t = &self.tuning;
        let overridden: Vec<String> = Tuning::FIELDS
            .iter()
            .flat_map(|f| f.elements())
            .zip(&s.overrides)
            .filter_map(|(e, v)| v.map(|v| format!("{} = {v}", e.name)))
            .chain(
                TUNING_COUNTS
                    .iter()
                    .zip(s.counts)
                    .filter_map(|((name, ..), n)| n.map(|n| format!("{name} = {n}"))),
            )
            .collect();
        let n = s.n_waypoints.max(0) as usize;
        let times = &s.waypoints[..n.min(s.waypoints.len())];
        format!(
            "runs controller = {} with tuning = {} (att_Np = {}, tq_Np = {}, sample_period = {} s, \
             T in [{}, {}] N; overridden: {}); reference: {n} waypoints from t = {} to {} s, \
             spline degree {}; model_m = {} kg, T_prev0 = {} N, input_delay = {}",
            self.ctrl.kind().name(),
            t.kind.name(),
            t.attitude.np,
            t.torque.np,
            t.dt,
            t.attitude.t_min,
            t.attitude.t_max,
            if overridden.is_empty() {
                "none".to_string()
            } else {
                overridden.join(", ")
            },
            times.first().map_or(f64::NAN, |w| w[3]),
            times.last().map_or(f64::NAN, |w| w[3]),
            s.spline_degree,
            s.model.m,
            s.t_prev0_in_force(),
            s.input_delay,
        )
    }
}

/// The first element of `v` that is not finite: its name (with `suffix`) and value.
fn first_non_finite<T: Fields>(v: &T, suffix: &str) -> Option<(String, f64)> {
    T::FIELDS.iter().find_map(|f| {
        f.elements().find_map(|e| {
            let x = (f.get)(v, e.index);
            (!x.is_finite()).then(|| (format!("{}{suffix}", e.name), x))
        })
    })
}

impl Outputs {
    /// `Err` naming the first output that is not finite: no step answers fmi2OK with one.
    fn check_finite(&self) -> Result<(), String> {
        let w = self
            .w_cmd
            .iter()
            .enumerate()
            .find(|(_, w)| !w.is_finite())
            .map(|(i, w)| (format!("w{}_cmd", i + 1), *w));
        let bad = first_non_finite(&self.cmd, "")
            .or(w)
            .or_else(|| first_non_finite(&self.reference, "_ref"))
            .or_else(|| first_non_finite(&self.diag, ""));
        match bad {
            None => Ok(()),
            Some((name, v)) => Err(format!("output {name} = {v} is not finite")),
        }
    }
}

impl QuadControllerFmu {
    fn build(settings: &Settings) -> Result<Built, ModelError> {
        // Nothing is sized from a value before it is known to be in its declared range.
        settings.check_ranges()?;
        let tuning = settings.effective_tuning();
        tuning
            .validate()
            .map_err(|e| ModelError::Inconsistent(format!("inconsistent tuning: {e}")))?;
        settings
            .model
            .validate()
            .map_err(|e| ModelError::Inconsistent(format!("controller model (model_*): {e}")))?;
        let cfg = settings.reference_config()?;
        let reference = Arc::new(
            reference_for(&tuning, &settings.model, cfg)
                .map_err(|e| ModelError::Inconsistent(e.to_string()))?,
        );
        let mut ctrl = build_controller_with_delay(
            settings.controller,
            &tuning,
            &settings.model,
            reference.clone(),
            usize::try_from(settings.input_delay).unwrap_or(usize::MAX),
        )
        .map_err(|e| ModelError::Inconsistent(e.to_string()))?;
        let t_prev0 = settings.t_prev0_in_force();
        if !(t_prev0.is_finite() && t_prev0 > 0.0) {
            return Err(ModelError::invalid(
                "T_prev0",
                t_prev0,
                "must be finite and > 0 N",
            ));
        }
        // docs/design.md §7: at rest, previous inputs at hover; the hover that really holds the
        // vehicle, which a controller with a mass error in its model does not know (§11).
        ctrl.set_previous_thrust(t_prev0);
        Ok(Built {
            settings: settings.clone(),
            tuning,
            reference,
            ctrl,
        })
    }

    /// The outputs at a sample where no tick ran yet: the previous (hover) command clipped into
    /// the tuning's `[T_min, T_max]` as every controller clips it (a Jacobi master applies this
    /// command over the first step), the reference at `t`.
    fn resting_outputs(b: &Built, t: f64) -> Outputs {
        let (settings, reference) = (&b.settings, &b.reference);
        let a = &b.tuning.attitude;
        // Ordered: the tuning is validated in `build` (0 <= t_min < t_max).
        let cmd = Wrench {
            thrust: settings.t_prev0_in_force().clamp(a.t_min, a.t_max),
            tau: [0.0; 3],
        };
        Outputs {
            cmd,
            w_cmd: rotor_speeds(&settings.model, &cmd),
            reference: reference.sample(t),
            diag: Diagnostics::default(),
        }
    }
}

impl Model for QuadControllerFmu {
    fn declaration() -> Result<Declaration<Self>, String> {
        declaration().map_err(|e| format!("QuadController declaration: {e}"))
    }

    fn usage_html() -> &'static str {
        include_str!("usage.html")
    }

    fn new(_ctx: &InstanceContext<'_>) -> Result<Self, ModelError> {
        Ok(QuadControllerFmu {
            s: default_settings(),
            built: None,
            out: Outputs::default(),
        })
    }

    fn exit_initialization(&mut self, log: &Logger) -> Result<(), ModelError> {
        let built = Self::build(&self.s)?;
        self.out = Self::resting_outputs(&built, built.reference.t_start());
        let (t_prev0, a) = (self.s.t_prev0_in_force(), &built.tuning.attitude);
        // `model_held_by`: a hover on or past a thrust bound leaves no margin to fly in.
        if !(a.t_min < t_prev0 && t_prev0 < a.t_max) {
            log.warning(&format!(
                "T_prev0 = {t_prev0} N is not inside (T_min, T_max) = ({}, {}) N: the controller \
                 starts from the nearest bound, {} N, and the MPC keeps the mass of model_m \
                 ({} kg) instead of taking T_prev0 / g",
                a.t_min,
                a.t_max,
                t_prev0.clamp(a.t_min, a.t_max),
                self.s.model.m
            ));
        }
        // Some tools cannot set enumerations (docs/fmu-interface.md): say what runs.
        log.info(&built.describe());
        self.built = Some(built);
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, _log: &Logger) -> Result<(), StepError> {
        let b = self
            .built
            .as_mut()
            .ok_or_else(|| StepError::Error("the controller is not initialized".into()))?;
        let ts = b.tuning.dt;
        let ticks = (h / ts).round();
        if ticks > MAX_TICKS_PER_STEP {
            return Err(StepError::Discard(format!(
                "communication step h = {h} s would need {ticks:e} ticks of sample_period = {ts} s, \
                 more than the {MAX_TICKS_PER_STEP} one fmi2DoStep may run"
            )));
        }
        if ticks < 1.0 || (ticks * ts - h).abs() > TICK_RTOL * h {
            return Err(StepError::Error(format!(
                "communication step h = {h} s is not an integer multiple of sample_period = {ts} s"
            )));
        }
        let y = self.s.input;
        // Beyond the plausibility limits the models' products overflow (docs/fmu-interface.md,
        // Limits): refused, never a non-finite command with fmi2OK.
        y.check_plausible("the measured state (input)")
            .map_err(|e| StepError::Error(e.to_string()))?;
        let mut out = self.out;
        for i in 0..ticks as usize {
            let tk = t + i as f64 * ts;
            let (cmd, diag) = b.ctrl.step(tk, &y);
            out = Outputs {
                cmd,
                w_cmd: rotor_speeds(&b.settings.model, &cmd),
                reference: b.reference.sample(tk),
                diag,
            };
        }
        out.check_finite().map_err(StepError::Error)?;
        self.out = out;
        Ok(())
    }

    fn save_state(&self) -> Result<Vec<u8>, ModelError> {
        let snap = Snapshot {
            version: STATE_VERSION,
            settings: self.s.clone(),
            built: self
                .built
                .as_ref()
                .map(|b| (b.settings.clone(), b.ctrl.save_state())),
            out: self.out,
        };
        bincode::serialize(&snap)
            .map_err(|e| ModelError::Failed(format!("cannot serialize the controller state: {e}")))
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), ModelError> {
        let snap: Snapshot = bincode::deserialize(bytes)
            .map_err(|e| ModelError::State(format!("corrupt controller state: {e}")))?;
        if snap.version != STATE_VERSION {
            return Err(ModelError::State(format!(
                "controller state version {} is not the supported {STATE_VERSION}",
                snap.version
            )));
        }
        // The values the setters would have refused are refused here too; the built
        // settings go through the checks of fmi2ExitInitializationMode (`build`).
        snap.settings
            .check_ranges()
            .map_err(|e| ModelError::State(format!("corrupt controller state: {e}")))?;
        snap.out
            .check_finite()
            .map_err(|e| ModelError::State(format!("corrupt controller state: {e}")))?;
        let built = match snap.built {
            None => None,
            Some((settings, dynamic)) => {
                // The reference solve is the costly part: keep the built controller when it was
                // built from the same settings, else rebuild it deterministically.
                let mut b = match self.built.take() {
                    Some(b) if b.settings == settings => b,
                    _ => Self::build(&settings)?,
                };
                b.ctrl
                    .load_state(&dynamic)
                    .map_err(|e| ModelError::State(e.to_string()))?;
                Some(b)
            }
        };
        self.s = snap.settings;
        self.built = built;
        self.out = snap.out;
        Ok(())
    }
}

fn declaration() -> Result<Declaration<QuadControllerFmu>, String> {
    type M = QuadControllerFmu;
    let mut b = DeclarationBuilder::<M>::new("QuadController", "QuadController");
    b.description("Two-layer MPC quadcopter controller (attitude MPC + CTC-MPC torque layer), with offset-free MPC, PID and LQR baselines")
        .generation_tool(concat!("quad-controller-fmu ", env!("CARGO_PKG_VERSION")))
        .version(env!("CARGO_PKG_VERSION"))
        .default_experiment(0.0, 10.0, 0.01);
    fmi2_export::si::declare_units(&mut b);
    // The FMU ships none of the project's documents: descriptions without their citations.
    let kinds = ControllerKind::ALL.map(|k| (k.name(), self_contained(k.description())));
    let kinds = kinds.each_ref().map(|(n, d)| (*n, d.as_str()));
    b.enumeration("ControllerKind", Some("Which controller runs"), &kinds);
    let tunings = TuningKind::ALL.map(|k| (k.name(), self_contained(k.description())));
    let tunings = tunings.each_ref().map(|(n, d)| (*n, d.as_str()));
    b.enumeration(
        "TuningKind",
        Some("Defaults of the bounds and weights"),
        &tunings,
    );
    let defaults = default_settings();

    // Inputs: the measured state, named as the plant's outputs. Outputs: the command (named as
    // the plant's inputs), the rotor speeds, the reference, the diagnostics.
    let measured = Naming {
        describe: |d| format!("Measured {d}"),
        ..Naming::PLAIN
    };
    declare(
        &mut b,
        State::FIELDS,
        Role::Input,
        measured,
        |m| &m.s.input,
        |m| &mut m.s.input,
        &defaults.input,
        // Measurements beyond the plausibility limits are refused at fmi2DoStep, with the step.
        no_range,
    );
    let command = Naming {
        describe: |d| format!("{} command (plant input)", sentence(d)),
        ..Naming::PLAIN
    };
    // Every output changes only at the controller's samples: discrete (docs/fmu-interface.md).
    declare_outputs(
        &mut b,
        Wrench::FIELDS,
        command,
        Variability::Discrete,
        |m| m.out.cmd,
    );
    for i in 0..4 {
        b.real(&format!("w{}_cmd", i + 1), move |m: &M| m.out.w_cmd[i])
            .output()
            .discrete()
            .unit("rad/s")
            .description(format!(
                "Rotor {} speed of the command through the mixer, clamped",
                i + 1
            ));
    }
    let reference = Naming {
        suffix: "_ref",
        ..Naming::PLAIN
    };
    declare_outputs(
        &mut b,
        RefSample::FIELDS,
        reference,
        Variability::Discrete,
        |m| m.out.reference,
    );
    declare_outputs(
        &mut b,
        Diagnostics::FIELDS,
        Naming::PLAIN,
        Variability::Discrete,
        |m| m.out.diag,
    );
    let layer_outputs: [IntOutput; 4] = [
        ("att_iterations", "Iterations of the attitude solve", |d| {
            d.attitude.iterations as i32
        }),
        (
            "tq_iterations",
            "Iterations of the torque-layer solves (sum over axes)",
            |d| d.torque.iterations as i32,
        ),
        (
            "att_status",
            "Attitude solve: -1 n/a, 0 solved, 1 almost solved, 2 failed (shifted plan used)",
            |d| d.attitude.status.code(),
        ),
        (
            "tq_status",
            "Torque-layer solve: -1 n/a, 0 solved, 1 almost solved, 2 failed (shifted plan used)",
            |d| d.torque.status.code(),
        ),
    ];
    for (name, desc, get) in layer_outputs {
        b.integer(name, move |m: &M| get(&m.out.diag))
            .output()
            .description(desc);
    }

    // Parameters: controller and tuning, then every tunable of the tuning.
    b.enumeration_field(
        "controller",
        "ControllerKind",
        &ControllerKind::ALL,
        defaults.controller,
        |m: &M| m.s.controller,
        |m, k| m.s.controller = k,
    )
    .parameter()
    .description("Which controller runs");
    b.enumeration_field(
        "tuning",
        "TuningKind",
        &TuningKind::ALL,
        defaults.tuning,
        |m: &M| m.s.tuning,
        |m, k| m.s.tuning = k,
    )
    .parameter()
    .description("Defaults of every bound and weight below");
    // A tuning-dependent parameter set to its declared start value (the default tuning's) is
    // not an override: it keeps the selected tuning's value. So a tool that writes every start
    // value before initialization (fmpy, many importers) cannot silently undo `tuning = paper`
    // (docs/fmu-interface.md, "Tuning and overrides").
    let default_tuning = Tuning::default_tuning();
    for (k, (name, desc, get, _, (lo, hi))) in TUNING_COUNTS.into_iter().enumerate() {
        let start = get(&default_tuning) as i32;
        b.integer(name, move |m: &M| {
            m.s.counts[k].unwrap_or_else(|| get(&m.s.effective_tuning()) as i32)
        })
        .parameter()
        .start(start)
        .min(lo)
        .max(hi)
        .description(desc)
        .setter(move |m: &mut M, v| {
            m.s.counts[k] = (v != start).then_some(v);
            Ok(())
        });
    }
    let mut slot = 0;
    for f in Tuning::FIELDS {
        for e in f.elements() {
            let (i, k) = (e.index, slot);
            slot += 1;
            let start = (f.get)(&default_tuning, i);
            let v = b
                .real_field(
                    &e.name,
                    |m: &M| &m.s,
                    |m| &mut m.s,
                    move |s| (f.get)(&s.effective_tuning(), i),
                    move |s, v| s.overrides[k] = (!settings::is_start(v, start)).then_some(v),
                )
                .parameter()
                .start(start)
                .with_unit(f.unit)
                .with_display_unit(f.display_unit)
                .description(self_contained(&sentence(&e.description)));
            if let Some((lo, hi)) = tunable_range(&e.name) {
                v.min(lo).max(hi);
            }
        }
    }

    // The controller's model, apart from the plant's for mismatch studies.
    let model = Naming {
        prefix: "model_",
        describe: |d| format!("Controller model: {d}"),
        ..Naming::PLAIN
    };
    declare(
        &mut b,
        QuadParams::FIELDS,
        Role::Parameter,
        model,
        |m| &m.s.model,
        |m| &mut m.s.model,
        &defaults.model,
        params_range,
    );

    // The reference.
    b.integer("n_waypoints", |m: &M| m.s.n_waypoints)
        .parameter()
        .start(defaults.n_waypoints)
        .min(N_WAYPOINTS_RANGE.0)
        .max(N_WAYPOINTS_RANGE.1)
        .description("Number of waypoints used (wp1 .. wpN)")
        .setter(|m: &mut M, v| {
            m.s.n_waypoints = v;
            Ok(())
        });
    for i in 0..settings::MAX_WAYPOINTS {
        for (j, (column, unit, what)) in WAYPOINT_COLUMNS.into_iter().enumerate() {
            let limit = if j == 3 {
                MAX_WAYPOINT_TIME
            } else {
                MAX_WAYPOINT_COORD
            };
            b.real_field(
                &format!("wp{}_{column}", i + 1),
                |m: &M| &m.s.waypoints,
                |m| &mut m.s.waypoints,
                move |w| w[i][j],
                move |w, v| w[i][j] = v,
            )
            .parameter()
            .start(defaults.waypoints[i][j])
            .min(-limit)
            .max(limit)
            .unit(unit)
            .description(format!("Waypoint {}, {what}", i + 1));
        }
    }
    b.integer("input_delay", |m: &M| m.s.input_delay)
        .parameter()
        .start(defaults.input_delay)
        .min(INPUT_DELAY_RANGE.0)
        .max(INPUT_DELAY_RANGE.1)
        .description("Samples between computing a command and the plant applying it, compensated by predicting the state through the controller's model: 0 for a Gauss-Seidel master that steps the controller first, 1 for a Jacobi master")
        .setter(|m: &mut M, v| {
            m.s.input_delay = v;
            Ok(())
        });
    b.integer("spline_degree", |m: &M| m.s.spline_degree)
        .parameter()
        .start(defaults.spline_degree)
        .min(SPLINE_DEGREE_RANGE.0)
        .max(SPLINE_DEGREE_RANGE.1)
        .description("Degree of the reference B-spline (>= 5: the reference is at rest up to snap)")
        .setter(|m: &mut M, v| {
            m.s.spline_degree = v;
            Ok(())
        });
    b.real_field(
        "psi_ref_const",
        |m: &M| &m.s,
        |m| &mut m.s,
        |s| s.psi_ref,
        |s, v| s.psi_ref = v,
    )
    .parameter()
    .start(defaults.psi_ref)
    .min(-quad_model::state::limits::ANGLE)
    .max(quad_model::state::limits::ANGLE)
    .unit("rad")
    .display_unit("deg")
    .description("Constant yaw reference");
    b.real_field("T_prev0", |m: &M| &m.s, |m| &mut m.s, |s| s.t_prev0_in_force(), |s, v| s.t_prev0 = v)
        .parameter()
        .start(defaults.t_prev0)
        .min(settings::T_PREV0_RANGE.0)
        .max(settings::T_PREV0_RANGE.1)
        .unit("N")
        .description("Thrust applied before the start: the hover that holds the vehicle at rest. Its start value stands for the model's hover model_m g; set it to the plant's m g when the plant's mass differs from model_m. The MPC controllers take their mass from it (T_prev0 / g)");
    b.build()
}

fmi2_export::export_fmu!(QuadControllerFmu);
