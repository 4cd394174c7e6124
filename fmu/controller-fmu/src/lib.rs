#![allow(non_snake_case)] // the library is named after the FMU's modelIdentifier
//! FMU "QuadController": the controllers of `quad-controller` (two-layer MPC, offset-free MPC,
//! PID, LQR) behind the generic FMI 2.0 co-simulation layer of `fmi2-export`. This file only
//! declares the interface (docs/fmu-interface.md) and maps it onto the library.
//!
//! Sampling: the inputs (the measured state) set at `t_k` are sampled by `fmi2DoStep(t_k, h)`,
//! which runs `h / sample_period` controller ticks on them (h must be an integer multiple of the
//! sample period) and leaves the command `u_k` in the outputs, to be applied by the plant over
//! `[t_k, t_k + h]` in a Gauss-Seidel master (controller first). No hidden one-step delay.

use fmi2_export::{Declaration, DeclarationBuilder, InstanceContext, Logger, Model, StepError};
use quad_controller::build::{build_controller, reference_for};
use quad_controller::{
    Controller, ControllerKind, Diagnostics, RefSample, Reference, ReferenceConfig, Tuning,
    TuningKind,
};
use quad_plant::rotors::rotor_speeds;
use quad_plant::{QuadParams, State, Wrench};
use serde::{Deserialize, Serialize};
use std::sync::{Arc, OnceLock};

const STATE_VERSION: u32 = 1;
/// Room for waypoints in the parameter table (`wp1_*` .. `wp10_*`).
const MAX_WAYPOINTS: usize = 10;
/// Relative tolerance on `h / sample_period` being an integer.
const TICK_RTOL: f64 = 1e-9;

/// One Real entry of the tuning exposed as a parameter: its FMU name, unit, display unit and
/// description, and where it lives in `Tuning`.
struct TunableSpec {
    name: &'static str,
    unit: &'static str,
    display: &'static str,
    desc: &'static str,
    get: fn(&Tuning) -> f64,
    set: fn(&mut Tuning, f64),
}

macro_rules! tunable {
    ($name:literal, $unit:literal, $display:literal, $desc:literal, [$($f:tt)+]) => {
        TunableSpec {
            name: $name,
            unit: $unit,
            display: $display,
            desc: $desc,
            get: |t| t.$($f)+,
            set: |t, v| t.$($f)+ = v,
        }
    };
}

/// Every Real bound and weight of Tables 1-2 plus the sample period and the slack weight. The
/// `tuning` enumeration sets their defaults; a value set explicitly overrides it.
const TUNABLES: [TunableSpec; 48] = [
    tunable!(
        "sample_period",
        "s",
        "",
        "Controller sample period; a communication step must be an integer multiple",
        [dt]
    ),
    tunable!(
        "att_angle_max",
        "rad",
        "deg",
        "Attitude layer: |phi|, |theta| bound (Table 1)",
        [attitude.angle_max]
    ),
    tunable!(
        "att_dangle_max",
        "rad",
        "deg",
        "Attitude layer: per-step change of phi, theta (Table 1)",
        [attitude.dangle_max]
    ),
    tunable!(
        "T_min",
        "N",
        "",
        "Attitude layer: thrust lower bound (Table 1)",
        [attitude.t_min]
    ),
    tunable!(
        "T_max",
        "N",
        "",
        "Attitude layer: thrust upper bound (Table 1)",
        [attitude.t_max]
    ),
    tunable!(
        "dT_max",
        "N",
        "",
        "Attitude layer: per-step change of the thrust (Table 1)",
        [attitude.dt_max]
    ),
    tunable!(
        "tq_angle_max",
        "rad",
        "deg",
        "Torque layer: |phi|, |theta| bound, soft (Table 1)",
        [torque.angle_max]
    ),
    tunable!(
        "tq_dangle_max",
        "rad",
        "deg",
        "Torque layer: per-step change of phi, theta, soft (Table 1)",
        [torque.dangle_max]
    ),
    tunable!(
        "tq_dpsi_max",
        "rad",
        "deg",
        "Torque layer: per-step change of psi, soft (Table 1)",
        [torque.dpsi_max]
    ),
    tunable!(
        "taup_max",
        "rad/s2",
        "deg/s2",
        "Torque layer: |tau'| bound (Table 1)",
        [torque.taup_max]
    ),
    tunable!(
        "dtaup_max",
        "rad/s2",
        "deg/s2",
        "Torque layer: per-step change of tau' (Table 1)",
        [torque.dtaup_max]
    ),
    tunable!(
        "slack_weight",
        "",
        "",
        "L1 penalty on the slack of the soft angle constraints",
        [slack_weight]
    ),
    tunable!(
        "att_Qx_1",
        "",
        "",
        "Attitude layer state weight, x (Table 2)",
        [attitude.qx[0]]
    ),
    tunable!(
        "att_Qx_2",
        "",
        "",
        "Attitude layer state weight, y",
        [attitude.qx[1]]
    ),
    tunable!(
        "att_Qx_3",
        "",
        "",
        "Attitude layer state weight, z",
        [attitude.qx[2]]
    ),
    tunable!(
        "att_Qx_4",
        "",
        "",
        "Attitude layer state weight, vx",
        [attitude.qx[3]]
    ),
    tunable!(
        "att_Qx_5",
        "",
        "",
        "Attitude layer state weight, vy",
        [attitude.qx[4]]
    ),
    tunable!(
        "att_Qx_6",
        "",
        "",
        "Attitude layer state weight, vz",
        [attitude.qx[5]]
    ),
    tunable!(
        "att_Qu_1",
        "",
        "",
        "Attitude layer input weight, T",
        [attitude.qu[0]]
    ),
    tunable!(
        "att_Qu_2",
        "",
        "",
        "Attitude layer input weight, phi",
        [attitude.qu[1]]
    ),
    tunable!(
        "att_Qu_3",
        "",
        "",
        "Attitude layer input weight, theta",
        [attitude.qu[2]]
    ),
    tunable!(
        "att_Qdu_1",
        "",
        "",
        "Attitude layer input-rate weight, T",
        [attitude.qdu[0]]
    ),
    tunable!(
        "att_Qdu_2",
        "",
        "",
        "Attitude layer input-rate weight, phi",
        [attitude.qdu[1]]
    ),
    tunable!(
        "att_Qdu_3",
        "",
        "",
        "Attitude layer input-rate weight, theta",
        [attitude.qdu[2]]
    ),
    tunable!(
        "att_Qtx_1",
        "",
        "",
        "Attitude layer terminal weight, x",
        [attitude.qtx[0]]
    ),
    tunable!(
        "att_Qtx_2",
        "",
        "",
        "Attitude layer terminal weight, y",
        [attitude.qtx[1]]
    ),
    tunable!(
        "att_Qtx_3",
        "",
        "",
        "Attitude layer terminal weight, z",
        [attitude.qtx[2]]
    ),
    tunable!(
        "att_Qtx_4",
        "",
        "",
        "Attitude layer terminal weight, vx",
        [attitude.qtx[3]]
    ),
    tunable!(
        "att_Qtx_5",
        "",
        "",
        "Attitude layer terminal weight, vy",
        [attitude.qtx[4]]
    ),
    tunable!(
        "att_Qtx_6",
        "",
        "",
        "Attitude layer terminal weight, vz",
        [attitude.qtx[5]]
    ),
    tunable!(
        "tq_Qx_1",
        "",
        "",
        "Torque layer state weight, phi (Table 2)",
        [torque.qx[0]]
    ),
    tunable!(
        "tq_Qx_2",
        "",
        "",
        "Torque layer state weight, theta",
        [torque.qx[1]]
    ),
    tunable!(
        "tq_Qx_3",
        "",
        "",
        "Torque layer state weight, psi",
        [torque.qx[2]]
    ),
    tunable!(
        "tq_Qx_4",
        "",
        "",
        "Torque layer state weight, phi_dot",
        [torque.qx[3]]
    ),
    tunable!(
        "tq_Qx_5",
        "",
        "",
        "Torque layer state weight, theta_dot",
        [torque.qx[4]]
    ),
    tunable!(
        "tq_Qx_6",
        "",
        "",
        "Torque layer state weight, psi_dot",
        [torque.qx[5]]
    ),
    tunable!(
        "tq_Qu_1",
        "",
        "",
        "Torque layer input weight, tau'_phi",
        [torque.qu[0]]
    ),
    tunable!(
        "tq_Qu_2",
        "",
        "",
        "Torque layer input weight, tau'_theta",
        [torque.qu[1]]
    ),
    tunable!(
        "tq_Qu_3",
        "",
        "",
        "Torque layer input weight, tau'_psi",
        [torque.qu[2]]
    ),
    tunable!(
        "tq_Qdu_1",
        "",
        "",
        "Torque layer input-rate weight, tau'_phi",
        [torque.qdu[0]]
    ),
    tunable!(
        "tq_Qdu_2",
        "",
        "",
        "Torque layer input-rate weight, tau'_theta",
        [torque.qdu[1]]
    ),
    tunable!(
        "tq_Qdu_3",
        "",
        "",
        "Torque layer input-rate weight, tau'_psi",
        [torque.qdu[2]]
    ),
    tunable!(
        "tq_Qtx_1",
        "",
        "",
        "Torque layer terminal weight, phi",
        [torque.qtx[0]]
    ),
    tunable!(
        "tq_Qtx_2",
        "",
        "",
        "Torque layer terminal weight, theta",
        [torque.qtx[1]]
    ),
    tunable!(
        "tq_Qtx_3",
        "",
        "",
        "Torque layer terminal weight, psi",
        [torque.qtx[2]]
    ),
    tunable!(
        "tq_Qtx_4",
        "",
        "",
        "Torque layer terminal weight, phi_dot",
        [torque.qtx[3]]
    ),
    tunable!(
        "tq_Qtx_5",
        "",
        "",
        "Torque layer terminal weight, theta_dot",
        [torque.qtx[4]]
    ),
    tunable!(
        "tq_Qtx_6",
        "",
        "",
        "Torque layer terminal weight, psi_dot",
        [torque.qtx[5]]
    ),
];

/// Everything the user sets: parameters and inputs. Plain data, so a snapshot is simple and a
/// restore can tell whether the built controller still matches.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Settings {
    controller: i32,
    tuning: i32,
    /// Explicitly set Real tunables, by index into `TUNABLES`.
    overrides: Vec<Option<f64>>,
    att_np: Option<i32>,
    tq_np: Option<i32>,
    n_ctrl: Option<i32>,
    model: QuadParams,
    n_waypoints: i32,
    /// `[x, y, z, t]` per waypoint.
    waypoints: [[f64; 4]; MAX_WAYPOINTS],
    spline_degree: i32,
    psi_ref: f64,
    /// Thrust applied before the start (N): the hover that holds the vehicle at rest.
    t_prev0: f64,
    input: State,
}

impl Settings {
    fn tuning_kind(&self) -> TuningKind {
        if self.tuning == 2 {
            TuningKind::Paper
        } else {
            TuningKind::Default
        }
    }

    /// The tuning's defaults with the explicit overrides applied.
    fn effective_tuning(&self) -> Tuning {
        let mut t = Tuning::of_kind(self.tuning_kind());
        for (spec, v) in TUNABLES.iter().zip(&self.overrides) {
            if let Some(v) = v {
                (spec.set)(&mut t, *v);
            }
        }
        if let Some(n) = self.att_np {
            t.attitude.np = n.max(0) as usize;
        }
        if let Some(n) = self.tq_np {
            t.torque.np = n.max(0) as usize;
        }
        if let Some(n) = self.n_ctrl {
            t.n_ctrl = n.max(0) as usize;
        }
        t
    }

    fn reference_config(&self) -> Result<ReferenceConfig, String> {
        let n = self.n_waypoints;
        if !(2..=MAX_WAYPOINTS as i32).contains(&n) {
            return Err(format!("n_waypoints = {n} must be in 2..={MAX_WAYPOINTS}"));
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

    fn kind(&self) -> Result<ControllerKind, String> {
        usize::try_from(self.controller - 1)
            .ok()
            .and_then(|i| ControllerKind::ALL.get(i).copied())
            .ok_or_else(|| format!("controller = {} is not one of 1..=4", self.controller))
    }
}

fn default_settings() -> Settings {
    let r = ReferenceConfig::default();
    let mut waypoints = [[0.0; 4]; MAX_WAYPOINTS];
    for (i, (w, t)) in r.waypoints.iter().zip(&r.times).enumerate() {
        waypoints[i] = [w[0], w[1], w[2], *t];
    }
    Settings {
        controller: 1,
        tuning: 1,
        overrides: vec![None; TUNABLES.len()],
        att_np: None,
        tq_np: None,
        n_ctrl: None,
        model: QuadParams::default(),
        n_waypoints: r.waypoints.len() as i32,
        waypoints,
        spline_degree: r.degree as i32,
        psi_ref: r.psi,
        t_prev0: QuadParams::default().hover_thrust(),
        input: State {
            pos: r.waypoints[0],
            ..State::default()
        },
    }
}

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

impl QuadControllerFmu {
    fn tuning_value(&self, i: usize) -> f64 {
        (TUNABLES[i].get)(&self.s.effective_tuning())
    }

    fn set_tuning_value(&mut self, i: usize, v: f64) -> Result<(), String> {
        self.s.overrides[i] = Some(finite(TUNABLES[i].name, v)?);
        Ok(())
    }

    fn build(settings: &Settings) -> Result<Built, String> {
        let kind = settings.kind()?;
        let tuning = settings.effective_tuning();
        tuning
            .validate()
            .map_err(|e| format!("inconsistent tuning: {e}"))?;
        settings
            .model
            .validate()
            .map_err(|e| format!("controller model (model_*): {e}"))?;
        let cfg = settings.reference_config()?;
        let reference =
            Arc::new(reference_for(&tuning, &settings.model, cfg).map_err(|e| e.to_string())?);
        let mut ctrl = build_controller(kind, &tuning, &settings.model, reference.clone())
            .map_err(|e| e.to_string())?;
        if !(settings.t_prev0.is_finite() && settings.t_prev0 > 0.0) {
            return Err(format!(
                "T_prev0 = {} N must be finite and > 0",
                settings.t_prev0
            ));
        }
        // SPEC §7: at rest, previous inputs at hover; the hover that really holds the vehicle,
        // which a controller with a mass error in its model does not know (README, mismatch).
        ctrl.set_previous_thrust(settings.t_prev0);
        Ok(Built {
            settings: settings.clone(),
            tuning,
            reference,
            ctrl,
        })
    }

    /// The outputs at a sample where no tick ran yet: the previous (hover) command, the
    /// reference at `t`.
    fn resting_outputs(settings: &Settings, reference: &Reference, t: f64) -> Outputs {
        let cmd = Wrench {
            thrust: settings.t_prev0,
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

fn finite(name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{name} = {v} is not a finite number"))
    }
}

const USAGE: &str = r#"
<p>The two-layer optimisation-based quadcopter controller of Nguyen, Prodan and Lef&egrave;vre:
an attitude MPC on the linearised translation dynamics plans thrust and angles, and a CTC-MPC
torque layer tracks the planned angles (SPEC §5-6). <code>controller</code> switches between
<code>mpc</code>, <code>mpc_dob</code> (the same with a disturbance observer and re-targeting),
<code>pid</code> and <code>lqr</code>; <code>tuning</code> between the project's
<code>default</code> and the paper's printed Tables 1-2 (<code>paper</code>). Every bound and weight
can be overridden; the controller's model parameters (<code>model_*</code>) are separate from the
plant's, for mismatch studies.</p>
<h2>Sampling</h2>
<p>At each communication point <code>t_k</code>: set the measured state (<code>x .. r</code>,
the names of the Quadcopter FMU's outputs), call <code>fmi2DoStep(t_k, h)</code>, read the
command <code>T, tau_phi, tau_theta, tau_psi</code> (the names of the plant's inputs) and apply it
over <code>[t_k, t_k + h]</code>. The command read after the step was computed from the inputs at
<code>t_k</code>: there is no hidden delay. <code>h</code> must be an integer multiple of
<code>sample_period</code>; the controller then runs <code>h / sample_period</code> ticks on the
held inputs. Inconsistent parameters (attitude horizon shorter than torque horizon + 1, negative
mass, unsorted waypoint times) are refused at <code>fmi2ExitInitializationMode</code> with a log
message.</p>
<h2>Example (fmpy)</h2>
<pre>from fmpy import simulate_fmu
r = simulate_fmu('QuadController.fmu', stop_time=1, start_values={'controller': 2})</pre>
"#;

impl Model for QuadControllerFmu {
    fn declaration() -> &'static Declaration<Self> {
        static D: OnceLock<Declaration<QuadControllerFmu>> = OnceLock::new();
        D.get_or_init(|| declare().unwrap_or_else(|e| panic!("QuadController declaration: {e}")))
    }

    fn usage_html() -> &'static str {
        USAGE
    }

    fn new(_ctx: &InstanceContext<'_>) -> Result<Self, String> {
        Ok(QuadControllerFmu {
            s: default_settings(),
            built: None,
            out: Outputs::default(),
        })
    }

    fn start_values_applied(&mut self) {
        // The start values are the default tuning's; only the master's own sets override.
        self.s.overrides.iter_mut().for_each(|o| *o = None);
        self.s.att_np = None;
        self.s.tq_np = None;
        self.s.n_ctrl = None;
    }

    fn exit_initialization(&mut self, log: &Logger) -> Result<(), String> {
        let built = Self::build(&self.s)?;
        self.out = Self::resting_outputs(&self.s, &built.reference, built.reference.t_start());
        log.debug(
            "logFmiCalls",
            &format!(
                "built {} with the {} tuning",
                built.ctrl.kind().name(),
                built.tuning.kind.name()
            ),
        );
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
        if ticks < 1.0 || (ticks * ts - h).abs() > TICK_RTOL * h {
            return Err(StepError::Error(format!(
                "communication step h = {h} s is not an integer multiple of sample_period = {ts} s"
            )));
        }
        let y = self.s.input;
        for i in 0..ticks as usize {
            let tk = t + i as f64 * ts;
            let (cmd, diag) = b.ctrl.step(tk, &y);
            self.out = Outputs {
                cmd,
                w_cmd: rotor_speeds(&b.settings.model, &cmd),
                reference: b.reference.sample(tk),
                diag,
            };
        }
        Ok(())
    }

    fn save_state(&self) -> Result<Vec<u8>, String> {
        let snap = Snapshot {
            version: STATE_VERSION,
            settings: self.s.clone(),
            built: self
                .built
                .as_ref()
                .map(|b| (b.settings.clone(), b.ctrl.save_state())),
            out: self.out,
        };
        bincode::serialize(&snap).map_err(|e| format!("cannot serialize the controller state: {e}"))
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let snap: Snapshot =
            bincode::deserialize(bytes).map_err(|e| format!("corrupt controller state: {e}"))?;
        if snap.version != STATE_VERSION {
            return Err(format!(
                "controller state version {} is not the supported {STATE_VERSION}",
                snap.version
            ));
        }
        let built = match snap.built {
            None => None,
            Some((settings, dynamic)) => {
                // The reference solve is the costly part: keep the built controller when it was
                // built from the same settings, else rebuild it deterministically.
                let mut b = match self.built.take() {
                    Some(b) if b.settings == settings => b,
                    _ => Self::build(&settings)?,
                };
                b.ctrl.load_state(&dynamic).map_err(|e| e.to_string())?;
                Some(b)
            }
        };
        self.s = snap.settings;
        self.built = built;
        self.out = snap.out;
        Ok(())
    }
}

fn declare() -> Result<Declaration<QuadControllerFmu>, String> {
    type M = QuadControllerFmu;
    let mut b = DeclarationBuilder::new("QuadController", "QuadController");
    b.description("Two-layer MPC quadcopter controller (attitude MPC + CTC-MPC torque layer), with offset-free MPC, PID and LQR baselines")
        .generation_tool(concat!("quad-controller-fmu ", env!("CARGO_PKG_VERSION")))
        .version(env!("CARGO_PKG_VERSION"))
        .default_experiment(0.0, 10.0, 0.01);
    fmi2_export::si::declare_units(&mut b);
    b.enumeration(
        "ControllerKind",
        Some("Which controller runs"),
        &[
            ("mpc", "two-layer MPC of the paper"),
            (
                "mpc_dob",
                "two-layer MPC with a disturbance observer and re-targeted inputs",
            ),
            (
                "pid",
                "cascaded PID with reference feed-forward through the CTC",
            ),
            ("lqr", "discrete LQR on the two layers' linear models"),
        ],
    );
    b.enumeration(
        "TuningKind",
        Some("Defaults of the bounds and weights"),
        &[
            (
                "default",
                "the project's tuning (README: each change from the paper, measured)",
            ),
            ("paper", "Tables 1-2 exactly as printed"),
        ],
    );

    // Inputs: the measured state, named as the plant's outputs.
    macro_rules! meas_in {
        ($name:literal, $field:ident, $i:literal, $unit:literal, $disp:literal, $desc:literal) => {{
            let h = b
                .real($name, |m: &M| m.s.input.$field[$i])
                .input()
                .start(default_settings().input.$field[$i])
                .unit($unit)
                .description($desc)
                .setter(|m: &mut M, v| {
                    m.s.input.$field[$i] = finite($name, v)?;
                    Ok(())
                });
            if !$disp.is_empty() {
                h.display_unit($disp);
            }
        }};
    }
    meas_in!("x", pos, 0, "m", "", "Measured position north");
    meas_in!("y", pos, 1, "m", "", "Measured position east");
    meas_in!("z", pos, 2, "m", "", "Measured position up");
    meas_in!("vx", vel, 0, "m/s", "", "Measured velocity north");
    meas_in!("vy", vel, 1, "m/s", "", "Measured velocity east");
    meas_in!("vz", vel, 2, "m/s", "", "Measured velocity up");
    meas_in!("phi", eta, 0, "rad", "deg", "Measured roll");
    meas_in!("theta", eta, 1, "rad", "deg", "Measured pitch");
    meas_in!("psi", eta, 2, "rad", "deg", "Measured yaw");
    meas_in!("p", omega, 0, "rad/s", "deg/s", "Measured body roll rate");
    meas_in!("q", omega, 1, "rad/s", "deg/s", "Measured body pitch rate");
    meas_in!("r", omega, 2, "rad/s", "deg/s", "Measured body yaw rate");

    // Outputs.
    macro_rules! out {
        ($name:literal, $get:expr, $unit:literal, $disp:literal, $desc:literal) => {{
            let h = b
                .real($name, $get)
                .output()
                .with_unit($unit)
                .description($desc);
            if !$disp.is_empty() {
                h.display_unit($disp);
            }
        }};
    }
    out!(
        "T",
        |m: &M| m.out.cmd.thrust,
        "N",
        "",
        "Thrust command (plant input)"
    );
    out!(
        "tau_phi",
        |m: &M| m.out.cmd.tau[0],
        "N.m",
        "",
        "Roll torque command (plant input)"
    );
    out!(
        "tau_theta",
        |m: &M| m.out.cmd.tau[1],
        "N.m",
        "",
        "Pitch torque command (plant input)"
    );
    out!(
        "tau_psi",
        |m: &M| m.out.cmd.tau[2],
        "N.m",
        "",
        "Yaw torque command (plant input)"
    );
    out!(
        "w1_cmd",
        |m: &M| m.out.w_cmd[0],
        "rad/s",
        "",
        "Rotor 1 speed of the command through the mixer, clamped"
    );
    out!(
        "w2_cmd",
        |m: &M| m.out.w_cmd[1],
        "rad/s",
        "",
        "Rotor 2 speed of the command through the mixer, clamped"
    );
    out!(
        "w3_cmd",
        |m: &M| m.out.w_cmd[2],
        "rad/s",
        "",
        "Rotor 3 speed of the command through the mixer, clamped"
    );
    out!(
        "w4_cmd",
        |m: &M| m.out.w_cmd[3],
        "rad/s",
        "",
        "Rotor 4 speed of the command through the mixer, clamped"
    );
    out!(
        "x_ref",
        |m: &M| m.out.reference.pos[0],
        "m",
        "",
        "Reference position north at the sample"
    );
    out!(
        "y_ref",
        |m: &M| m.out.reference.pos[1],
        "m",
        "",
        "Reference position east"
    );
    out!(
        "z_ref",
        |m: &M| m.out.reference.pos[2],
        "m",
        "",
        "Reference position up"
    );
    out!(
        "vx_ref",
        |m: &M| m.out.reference.vel[0],
        "m/s",
        "",
        "Reference velocity north"
    );
    out!(
        "vy_ref",
        |m: &M| m.out.reference.vel[1],
        "m/s",
        "",
        "Reference velocity east"
    );
    out!(
        "vz_ref",
        |m: &M| m.out.reference.vel[2],
        "m/s",
        "",
        "Reference velocity up"
    );
    out!(
        "phi_ref",
        |m: &M| m.out.reference.eta[0],
        "rad",
        "deg",
        "Flat roll reference (SPEC §4)"
    );
    out!(
        "theta_ref",
        |m: &M| m.out.reference.eta[1],
        "rad",
        "deg",
        "Flat pitch reference"
    );
    out!(
        "psi_ref",
        |m: &M| m.out.reference.eta[2],
        "rad",
        "deg",
        "Yaw reference"
    );
    out!(
        "phi_star",
        |m: &M| m.out.diag.phi_star,
        "rad",
        "deg",
        "First planned roll of the attitude layer (angle command of the baselines)"
    );
    out!(
        "theta_star",
        |m: &M| m.out.diag.theta_star,
        "rad",
        "deg",
        "First planned pitch of the attitude layer"
    );
    out!(
        "tau_prime_phi",
        |m: &M| m.out.diag.tau_prime[0],
        "rad/s2",
        "deg/s2",
        "Applied virtual input tau' (roll)"
    );
    out!(
        "tau_prime_theta",
        |m: &M| m.out.diag.tau_prime[1],
        "rad/s2",
        "deg/s2",
        "Applied virtual input tau' (pitch)"
    );
    out!(
        "tau_prime_psi",
        |m: &M| m.out.diag.tau_prime[2],
        "rad/s2",
        "deg/s2",
        "Applied virtual input tau' (yaw)"
    );
    out!(
        "att_solve_time",
        |m: &M| m.out.diag.attitude.solve_time,
        "s",
        "",
        "Wall time of the attitude QP solve"
    );
    out!(
        "tq_solve_time",
        |m: &M| m.out.diag.torque.solve_time,
        "s",
        "",
        "Wall time of the torque-layer QP solves"
    );
    out!(
        "step_time",
        |m: &M| m.out.diag.step_time,
        "s",
        "",
        "Wall time of the whole controller tick"
    );
    out!(
        "d_hat_x",
        |m: &M| m.out.diag.d_hat[0],
        "m/s2",
        "",
        "Disturbance-acceleration estimate north (mpc_dob)"
    );
    out!(
        "d_hat_y",
        |m: &M| m.out.diag.d_hat[1],
        "m/s2",
        "",
        "Disturbance-acceleration estimate east (mpc_dob)"
    );
    out!(
        "d_hat_z",
        |m: &M| m.out.diag.d_hat[2],
        "m/s2",
        "",
        "Disturbance-acceleration estimate up (mpc_dob)"
    );
    b.integer("att_iterations", |m: &M| {
        m.out.diag.attitude.iterations as i32
    })
    .output()
    .description("Interior-point iterations of the attitude solve");
    b.integer("tq_iterations", |m: &M| m.out.diag.torque.iterations as i32)
        .output()
        .description("Interior-point iterations of the torque-layer solves (sum over axes)");
    b.integer("att_status", |m: &M| m.out.diag.attitude.status.code())
        .output()
        .description(
            "Attitude solve: -1 n/a, 0 solved, 1 almost solved, 2 failed (shifted plan used)",
        );
    b.integer("tq_status", |m: &M| m.out.diag.torque.status.code())
        .output()
        .description(
            "Torque-layer solve: -1 n/a, 0 solved, 1 almost solved, 2 failed (shifted plan used)",
        );

    // Parameters: controller and tuning.
    b.enumeration_var("controller", "ControllerKind", |m: &M| m.s.controller)
        .parameter()
        .start(1)
        .description("Which controller runs")
        .setter(|m: &mut M, v| {
            m.s.controller = v;
            Ok(())
        });
    b.enumeration_var("tuning", "TuningKind", |m: &M| m.s.tuning)
        .parameter()
        .start(1)
        .description("Defaults of every bound and weight below")
        .setter(|m: &mut M, v| {
            m.s.tuning = v;
            Ok(())
        });
    macro_rules! int_param {
        ($name:literal, $field:ident, $default:expr, $desc:literal) => {
            b.integer($name, |m: &M| {
                m.s.$field
                    .unwrap_or_else(|| $default(&m.s.effective_tuning()) as i32)
            })
            .parameter()
            .start($default(&Tuning::default_tuning()) as i32)
            .min(1)
            .description($desc)
            .setter(|m: &mut M, v| {
                m.s.$field = Some(v);
                Ok(())
            });
        };
    }
    int_param!(
        "att_Np",
        att_np,
        |t: &Tuning| t.attitude.np,
        "Attitude layer horizon (Table 2)"
    );
    int_param!(
        "tq_Np",
        tq_np,
        |t: &Tuning| t.torque.np,
        "Torque layer horizon (Table 2)"
    );
    int_param!(
        "n_ctrl",
        n_ctrl,
        |t: &Tuning| t.n_ctrl,
        "B-spline control points per axis of the reference"
    );

    macro_rules! tunables {
        ($($i:literal)+) => {$(
            let spec = &TUNABLES[$i];
            let h = b
                .real(spec.name, |m: &M| m.tuning_value($i))
                .parameter()
                .start((spec.get)(&Tuning::default_tuning()))
                .description(spec.desc)
                .with_unit(spec.unit)
                .setter(|m: &mut M, v| m.set_tuning_value($i, v));
            if !spec.display.is_empty() {
                h.display_unit(spec.display);
            }
        )+};
    }
    tunables!(0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31
              32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47);

    // The controller's model.
    macro_rules! model_param {
        ($name:literal, [$($f:tt)+], $unit:literal, $desc:literal) => {
            b.real($name, |m: &M| m.s.model.$($f)+)
                .parameter()
                .start(QuadParams::default().$($f)+)
                .with_unit($unit)
                .description($desc)
                .setter(|m: &mut M, v| {
                    m.s.model.$($f)+ = finite($name, v)?;
                    Ok(())
                });
        };
    }
    model_param!("model_m", [m], "kg", "Controller model: mass");
    model_param!("model_g", [g], "m/s2", "Controller model: gravity");
    model_param!(
        "model_KT",
        [kt],
        "N.s2",
        "Controller model: rotor thrust coefficient"
    );
    model_param!(
        "model_b",
        [b],
        "N.m.s2",
        "Controller model: rotor drag-torque coefficient"
    );
    model_param!("model_L", [l], "m", "Controller model: arm length");
    model_param!(
        "model_Ixx",
        [ixx],
        "kg.m2",
        "Controller model: roll inertia"
    );
    model_param!(
        "model_Iyy",
        [iyy],
        "kg.m2",
        "Controller model: pitch inertia"
    );
    model_param!("model_Izz", [izz], "kg.m2", "Controller model: yaw inertia");
    model_param!(
        "model_C_D",
        [cd],
        "",
        "Controller model: drag coefficient (0: no drag in the model)"
    );
    model_param!("model_rho", [rho], "kg/m3", "Controller model: air density");
    model_param!(
        "model_Ax",
        [area[0]],
        "m2",
        "Controller model: drag area north"
    );
    model_param!(
        "model_Ay",
        [area[1]],
        "m2",
        "Controller model: drag area east"
    );
    model_param!(
        "model_Az",
        [area[2]],
        "m2",
        "Controller model: drag area up"
    );
    model_param!(
        "model_w_max",
        [w_max],
        "rad/s",
        "Controller model: rotor-speed limit (for the w*_cmd outputs)"
    );

    // The reference.
    b.integer("n_waypoints", |m: &M| m.s.n_waypoints)
        .parameter()
        .start(default_settings().n_waypoints)
        .min(2)
        .max(MAX_WAYPOINTS as i32)
        .description("Number of waypoints used (wp1 .. wpN)")
        .setter(|m: &mut M, v| {
            m.s.n_waypoints = v;
            Ok(())
        });
    macro_rules! waypoint {
        ($($n:literal $i:literal),+) => {$(
            model_waypoint!($n, $i, 0, "_x", "m", "north");
            model_waypoint!($n, $i, 1, "_y", "m", "east");
            model_waypoint!($n, $i, 2, "_z", "m", "up");
            model_waypoint!($n, $i, 3, "_t", "s", "time");
        )+};
    }
    macro_rules! model_waypoint {
        ($n:literal, $i:literal, $j:literal, $suffix:literal, $unit:literal, $what:literal) => {
            b.real(concat!("wp", $n, $suffix), |m: &M| m.s.waypoints[$i][$j])
                .parameter()
                .start(default_settings().waypoints[$i][$j])
                .unit($unit)
                .description(concat!("Waypoint ", $n, ", ", $what))
                .setter(|m: &mut M, v| {
                    m.s.waypoints[$i][$j] = finite(concat!("wp", $n, $suffix), v)?;
                    Ok(())
                });
        };
    }
    waypoint!(1 0, 2 1, 3 2, 4 3, 5 4, 6 5, 7 6, 8 7, 9 8, 10 9);
    b.integer("spline_degree", |m: &M| m.s.spline_degree)
        .parameter()
        .start(default_settings().spline_degree)
        .min(5)
        .description("Degree of the reference B-spline (>= 5: the reference is at rest up to snap)")
        .setter(|m: &mut M, v| {
            m.s.spline_degree = v;
            Ok(())
        });
    b.real("psi_ref_const", |m: &M| m.s.psi_ref)
        .parameter()
        .start(0.0)
        .unit("rad")
        .display_unit("deg")
        .description("Constant yaw reference")
        .setter(|m: &mut M, v| {
            m.s.psi_ref = finite("psi_ref_const", v)?;
            Ok(())
        });
    b.real("T_prev0", |m: &M| m.s.t_prev0)
        .parameter()
        .start(default_settings().t_prev0)
        .unit("N")
        .description("Thrust applied before the start: the hover that holds the vehicle at rest (default: m g of the default plant). Set it to the plant's m g when the plant's mass differs; the controller's model_m need not know it")
        .setter(|m: &mut M, v| {
            m.s.t_prev0 = finite("T_prev0", v)?;
            Ok(())
        });
    b.build()
}

fmi2_export::export_fmu!(QuadControllerFmu);
