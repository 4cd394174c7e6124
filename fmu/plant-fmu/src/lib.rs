#![allow(non_snake_case)] // the library is named after the FMU's modelIdentifier
//! FMU "Quadcopter": the `quad-plant` truth model (SPEC §2-3) behind the generic FMI 2.0
//! co-simulation layer of `fmi2-export`. This file only declares the interface
//! (docs/fmu-interface.md) and maps it onto the model.
//!
//! Inputs `T, tau_phi, tau_theta, tau_psi` are held over each communication step; their start
//! values hold hover, so the FMU hovers standalone. `wind_x/y/z` are added to the internal wind
//! profile. The outputs after `fmi2DoStep(t, h)` are the state at `t + h`, the rotor speeds and
//! the wrench applied over the step (after the rotor clamp) and the wind used at its start.

use fmi2_export::{Declaration, DeclarationBuilder, InstanceContext, Logger, Model, StepError};
use quad_plant::rotors::{mix, rotor_speeds};
use quad_plant::{Applied, Plant, QuadParams, State, Wind, WindModel, Wrench};
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// Version of the model's own part of the FMU state.
const STATE_VERSION: u32 = 1;

/// `wind_model` enumeration items, in order (values 1, 2, ...).
const WIND_MODELS: [(&str, &str); 4] = [
    ("none", "no wind"),
    ("constant", "constant wind wind_vmax along wind_dir"),
    (
        "gust",
        "1-cos gust: Vmax/2 (1 - cos(2 pi (t - t0)/d)) on [t0, t0 + d] along wind_dir (SPEC §3)",
    ),
    (
        "dryden",
        "Dryden turbulence (MIL-F-8785C), seeded, sigma = wind_intensity (vertical: half)",
    ),
];

/// The parameters and inputs: everything the user sets. Kept apart from the running plant so
/// that a snapshot is plain data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Settings {
    params: QuadParams,
    initial: State,
    wind_model: i32,
    wind_dir: [f64; 3],
    wind_vmax: f64,
    wind_t0: f64,
    wind_d: f64,
    wind_seed: i32,
    wind_intensity: f64,
    internal_step: f64,
    input: Wrench,
    wind_input: [f64; 3],
}

pub struct Quadcopter {
    s: Settings,
    /// Built at `fmi2ExitInitializationMode` from the parameters.
    plant: Option<Plant>,
    applied: Applied,
}

#[derive(Serialize, Deserialize)]
struct Snapshot {
    version: u32,
    settings: Settings,
    plant: Option<Vec<f64>>,
    applied: Applied,
}

impl Quadcopter {
    fn state(&self) -> State {
        self.plant.as_ref().map_or(self.s.initial, |p| *p.state())
    }

    fn wind_model(&self) -> Result<WindModel, String> {
        let s = &self.s;
        let dir = s.wind_dir;
        Ok(match s.wind_model {
            1 => WindModel::None,
            2 => {
                let n = quad_plant::kinematics::norm(dir);
                if n.is_nan() || n <= 0.0 {
                    return Err("wind_dir must be a nonzero vector for the constant wind".into());
                }
                WindModel::Constant {
                    velocity: dir.map(|d| d / n * s.wind_vmax),
                }
            }
            3 => WindModel::Gust {
                direction: dir,
                vmax: s.wind_vmax,
                t0: s.wind_t0,
                d: s.wind_d,
            },
            4 => {
                let mut m = WindModel::dryden_light(s.wind_seed as u32 as u64);
                if let WindModel::Dryden { intensity, .. } = &mut m {
                    *intensity = [s.wind_intensity, s.wind_intensity, 0.5 * s.wind_intensity];
                }
                m
            }
            other => return Err(format!("wind_model = {other} is not one of 1..=4")),
        })
    }

    /// What the rotors will apply for the current input, before any step (for the outputs at
    /// the start time).
    fn preview_applied(&self, wind: [f64; 3]) -> Applied {
        let w = rotor_speeds(&self.s.params, &self.s.input);
        let u = mix(&self.s.params, w);
        Applied {
            thrust: u.thrust,
            tau: u.tau,
            rotor_speeds: w,
            wind,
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

/// Declares a Real parameter bound to a field path of `Settings`.
macro_rules! real_param {
    ($b:expr, $name:literal, [$($f:tt)+], $unit:expr, $desc:literal) => {
        $b.real($name, |m: &Quadcopter| m.s.$($f)+)
            .parameter()
            .start(default_settings().$($f)+)
            .description($desc)
            .with_unit($unit)
            .setter(|m: &mut Quadcopter, v| {
                m.s.$($f)+ = finite($name, v)?;
                Ok(())
            })
    };
}

/// Declares a Real input bound to a field path of `Settings`.
macro_rules! real_input {
    ($b:expr, $name:literal, [$($f:tt)+], $unit:expr, $desc:literal) => {
        $b.real($name, |m: &Quadcopter| m.s.$($f)+)
            .input()
            .start(default_settings().$($f)+)
            .description($desc)
            .with_unit($unit)
            .setter(|m: &mut Quadcopter, v| {
                m.s.$($f)+ = finite($name, v)?;
                Ok(())
            })
    };
}

fn default_settings() -> Settings {
    let params = QuadParams::default();
    let initial = State {
        pos: [0.0, 0.0, 5.0],
        ..State::default()
    };
    Settings {
        params,
        initial,
        wind_model: 1,
        wind_dir: [
            -std::f64::consts::FRAC_1_SQRT_2,
            -std::f64::consts::FRAC_1_SQRT_2,
            0.0,
        ],
        wind_vmax: 25.0 / 3.6,
        wind_t0: 1.0,
        wind_d: 8.0,
        wind_seed: 1,
        wind_intensity: 1.0,
        internal_step: quad_plant::plant::DEFAULT_MAX_STEP,
        input: Wrench {
            thrust: params.hover_thrust(),
            tau: [0.0; 3],
        },
        wind_input: [0.0; 3],
    }
}

const USAGE: &str = r#"
<p>The quadcopter truth model of SPEC §2-3: a 6-DOF rigid body (roll-pitch-yaw, North-East-Up),
plus-configuration rotors clamped to <code>[0, w_max]</code>, per-axis quadratic drag on the
air-relative velocity, and wind (none, constant, the 1-cos gust of the paper's scenario 2, or
seeded Dryden turbulence). Fixed-step RK4 at <code>internal_step</code> (at most 1 ms) inside each
communication step.</p>
<h2>Sampling</h2>
<p>Set <code>T, tau_phi, tau_theta, tau_psi</code> (and optionally <code>wind_x/y/z</code>) at
<code>t_k</code>, call <code>fmi2DoStep(t_k, h)</code>: the command is held over
<code>[t_k, t_k + h]</code> and the outputs are then the state at <code>t_k + h</code>. The input
start values hold hover, so the FMU hovers standalone. The state outputs carry the names of the
QuadController FMU's inputs, so the two connect by name.</p>
<h2>Example (fmpy)</h2>
<pre>from fmpy import simulate_fmu
r = simulate_fmu('Quadcopter.fmu', stop_time=10, start_values={'wind_model': 3})</pre>
"#;

impl Model for Quadcopter {
    fn declaration() -> &'static Declaration<Self> {
        static D: OnceLock<Declaration<Quadcopter>> = OnceLock::new();
        D.get_or_init(|| declare().unwrap_or_else(|e| panic!("Quadcopter declaration: {e}")))
    }

    fn usage_html() -> &'static str {
        USAGE
    }

    fn new(_ctx: &InstanceContext<'_>) -> Result<Self, String> {
        let s = default_settings();
        let mut m = Quadcopter {
            s,
            plant: None,
            applied: Applied::default(),
        };
        m.applied = m.preview_applied([0.0; 3]);
        Ok(m)
    }

    fn exit_initialization(&mut self, log: &Logger) -> Result<(), String> {
        let wind = self.wind_model()?;
        let plant = Plant::new(self.s.params, self.s.initial, wind, self.s.internal_step)
            .map_err(|e| e.to_string())?;
        let mut probe = Wind::new(plant.wind().model().clone()).map_err(|e| e.to_string())?;
        let w0 = probe.velocity_at(plant.time());
        let wind0: [f64; 3] = std::array::from_fn(|i| w0[i] + self.s.wind_input[i]);
        self.plant = Some(plant);
        self.applied = self.preview_applied(wind0);
        log.debug("logFmiCalls", "plant built from the parameters");
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64, _log: &Logger) -> Result<(), StepError> {
        let plant = self
            .plant
            .as_mut()
            .ok_or_else(|| StepError::Error("the plant is not initialized".into()))?;
        self.applied = plant
            .step(&self.s.input, self.s.wind_input, h)
            .map_err(|e| StepError::Error(e.to_string()))?;
        Ok(())
    }

    fn save_state(&self) -> Result<Vec<u8>, String> {
        let snap = Snapshot {
            version: STATE_VERSION,
            settings: self.s.clone(),
            plant: self.plant.as_ref().map(Plant::save_state),
            applied: self.applied,
        };
        bincode::serialize(&snap).map_err(|e| format!("cannot serialize the plant state: {e}"))
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let snap: Snapshot =
            bincode::deserialize(bytes).map_err(|e| format!("corrupt plant state: {e}"))?;
        if snap.version != STATE_VERSION {
            return Err(format!(
                "plant state version {} is not the supported {STATE_VERSION}",
                snap.version
            ));
        }
        let mut restored = Quadcopter {
            s: snap.settings,
            plant: None,
            applied: snap.applied,
        };
        if let Some(saved) = snap.plant {
            let wind = restored.wind_model()?;
            let mut plant = Plant::new(
                restored.s.params,
                restored.s.initial,
                wind,
                restored.s.internal_step,
            )
            .map_err(|e| e.to_string())?;
            plant.load_state(&saved).map_err(|e| e.to_string())?;
            restored.plant = Some(plant);
        }
        *self = restored;
        Ok(())
    }
}

fn declare() -> Result<Declaration<Quadcopter>, String> {
    let mut b = DeclarationBuilder::new("Quadcopter", "Quadcopter");
    b.description("Quadcopter truth model: 6-DOF rigid body, plus-configuration rotors with a speed clamp, quadratic drag, wind (SPEC §2-3)")
        .generation_tool(concat!("quad-plant-fmu ", env!("CARGO_PKG_VERSION")))
        .version(env!("CARGO_PKG_VERSION"))
        .default_experiment(0.0, 10.0, 0.01);
    fmi2_export::si::declare_units(&mut b);
    b.enumeration(
        "WindModelKind",
        Some("Wind profile of the plant"),
        &WIND_MODELS,
    );

    // Inputs: the command (start: hover) and the extra wind.
    real_input!(b, "T", [input.thrust], "N", "Collective thrust command");
    real_input!(b, "tau_phi", [input.tau[0]], "N.m", "Roll torque command");
    real_input!(
        b,
        "tau_theta",
        [input.tau[1]],
        "N.m",
        "Pitch torque command"
    );
    real_input!(b, "tau_psi", [input.tau[2]], "N.m", "Yaw torque command");
    real_input!(
        b,
        "wind_x",
        [wind_input[0]],
        "m/s",
        "Wind added to the internal profile, north"
    );
    real_input!(
        b,
        "wind_y",
        [wind_input[1]],
        "m/s",
        "Wind added to the internal profile, east"
    );
    real_input!(
        b,
        "wind_z",
        [wind_input[2]],
        "m/s",
        "Wind added to the internal profile, up"
    );

    // Outputs: the 12 states (names of the controller's inputs).
    macro_rules! state_out {
        ($name:literal, $field:ident, $i:literal, $unit:literal, $disp:expr, $desc:literal) => {{
            let h = b
                .real($name, |m: &Quadcopter| m.state().$field[$i])
                .output()
                .unit($unit)
                .description($desc);
            if let Some(d) = $disp {
                h.display_unit(d);
            }
        }};
    }
    state_out!("x", pos, 0, "m", None::<&str>, "Position north");
    state_out!("y", pos, 1, "m", None::<&str>, "Position east");
    state_out!("z", pos, 2, "m", None::<&str>, "Position up (altitude)");
    state_out!("vx", vel, 0, "m/s", None::<&str>, "Velocity north");
    state_out!("vy", vel, 1, "m/s", None::<&str>, "Velocity east");
    state_out!("vz", vel, 2, "m/s", None::<&str>, "Velocity up");
    state_out!("phi", eta, 0, "rad", Some("deg"), "Roll angle");
    state_out!("theta", eta, 1, "rad", Some("deg"), "Pitch angle");
    state_out!("psi", eta, 2, "rad", Some("deg"), "Yaw angle");
    state_out!("p", omega, 0, "rad/s", Some("deg/s"), "Body roll rate");
    state_out!("q", omega, 1, "rad/s", Some("deg/s"), "Body pitch rate");
    state_out!("r", omega, 2, "rad/s", Some("deg/s"), "Body yaw rate");
    macro_rules! applied_out {
        ($name:literal, $get:expr, $unit:literal, $desc:literal) => {
            b.real($name, $get).output().unit($unit).description($desc);
        };
    }
    applied_out!(
        "w1",
        |m: &Quadcopter| m.applied.rotor_speeds[0],
        "rad/s",
        "Rotor 1 speed (body +x), after the clamp"
    );
    applied_out!(
        "w2",
        |m: &Quadcopter| m.applied.rotor_speeds[1],
        "rad/s",
        "Rotor 2 speed (body +y), after the clamp"
    );
    applied_out!(
        "w3",
        |m: &Quadcopter| m.applied.rotor_speeds[2],
        "rad/s",
        "Rotor 3 speed (body -x), after the clamp"
    );
    applied_out!(
        "w4",
        |m: &Quadcopter| m.applied.rotor_speeds[3],
        "rad/s",
        "Rotor 4 speed (body -y), after the clamp"
    );
    applied_out!(
        "wind_used_x",
        |m: &Quadcopter| m.applied.wind[0],
        "m/s",
        "Wind used at the step start, north"
    );
    applied_out!(
        "wind_used_y",
        |m: &Quadcopter| m.applied.wind[1],
        "m/s",
        "Wind used at the step start, east"
    );
    applied_out!(
        "wind_used_z",
        |m: &Quadcopter| m.applied.wind[2],
        "m/s",
        "Wind used at the step start, up"
    );
    applied_out!(
        "T_applied",
        |m: &Quadcopter| m.applied.thrust,
        "N",
        "Thrust applied after the rotor clamp"
    );
    applied_out!(
        "tau_phi_applied",
        |m: &Quadcopter| m.applied.tau[0],
        "N.m",
        "Roll torque applied after the rotor clamp"
    );
    applied_out!(
        "tau_theta_applied",
        |m: &Quadcopter| m.applied.tau[1],
        "N.m",
        "Pitch torque applied after the rotor clamp"
    );
    applied_out!(
        "tau_psi_applied",
        |m: &Quadcopter| m.applied.tau[2],
        "N.m",
        "Yaw torque applied after the rotor clamp"
    );

    // Physical parameters (SPEC §2).
    real_param!(b, "m", [params.m], "kg", "Mass");
    real_param!(b, "g", [params.g], "m/s2", "Gravity");
    real_param!(
        b,
        "KT",
        [params.kt],
        "N.s2",
        "Rotor thrust coefficient, f = KT w^2"
    );
    real_param!(
        b,
        "b",
        [params.b],
        "N.m.s2",
        "Rotor drag-torque coefficient"
    );
    real_param!(b, "L", [params.l], "m", "Arm length");
    real_param!(b, "Ixx", [params.ixx], "kg.m2", "Roll inertia");
    real_param!(b, "Iyy", [params.iyy], "kg.m2", "Pitch inertia");
    real_param!(b, "Izz", [params.izz], "kg.m2", "Yaw inertia");
    real_param!(b, "C_D", [params.cd], "", "Drag coefficient");
    real_param!(b, "rho", [params.rho], "kg/m3", "Air density");
    real_param!(
        b,
        "Ax",
        [params.area[0]],
        "m2",
        "Drag reference area, north"
    );
    real_param!(b, "Ay", [params.area[1]], "m2", "Drag reference area, east");
    real_param!(b, "Az", [params.area[2]], "m2", "Drag reference area, up");
    real_param!(
        b,
        "w_max",
        [params.w_max],
        "rad/s",
        "Hard rotor-speed limit"
    );
    // Initial state.
    real_param!(b, "x0", [initial.pos[0]], "m", "Initial position north");
    real_param!(b, "y0", [initial.pos[1]], "m", "Initial position east");
    real_param!(b, "z0", [initial.pos[2]], "m", "Initial position up");
    real_param!(b, "vx0", [initial.vel[0]], "m/s", "Initial velocity north");
    real_param!(b, "vy0", [initial.vel[1]], "m/s", "Initial velocity east");
    real_param!(b, "vz0", [initial.vel[2]], "m/s", "Initial velocity up");
    real_param!(b, "phi0", [initial.eta[0]], "rad", "Initial roll").display_unit("deg");
    real_param!(b, "theta0", [initial.eta[1]], "rad", "Initial pitch").display_unit("deg");
    real_param!(b, "psi0", [initial.eta[2]], "rad", "Initial yaw").display_unit("deg");
    real_param!(
        b,
        "p0",
        [initial.omega[0]],
        "rad/s",
        "Initial body roll rate"
    );
    real_param!(
        b,
        "q0",
        [initial.omega[1]],
        "rad/s",
        "Initial body pitch rate"
    );
    real_param!(
        b,
        "r0",
        [initial.omega[2]],
        "rad/s",
        "Initial body yaw rate"
    );
    // Wind.
    b.enumeration_var("wind_model", "WindModelKind", |m: &Quadcopter| {
        m.s.wind_model
    })
    .parameter()
    .start(default_settings().wind_model)
    .description("Internal wind profile (scenario 1: none, scenario 2: gust)")
    .setter(|m: &mut Quadcopter, v| {
        m.s.wind_model = v;
        Ok(())
    });
    real_param!(
        b,
        "wind_dir_x",
        [wind_dir[0]],
        "",
        "Direction the air moves toward, north component (normalised)"
    );
    real_param!(
        b,
        "wind_dir_y",
        [wind_dir[1]],
        "",
        "Direction the air moves toward, east component"
    );
    real_param!(
        b,
        "wind_dir_z",
        [wind_dir[2]],
        "",
        "Direction the air moves toward, up component"
    );
    real_param!(
        b,
        "wind_vmax",
        [wind_vmax],
        "m/s",
        "Gust peak / constant wind speed (default 25 km/h)"
    )
    .display_unit("km/h");
    real_param!(b, "wind_t0", [wind_t0], "s", "Gust start time");
    real_param!(b, "wind_d", [wind_d], "s", "Gust duration");
    b.integer("wind_seed", |m: &Quadcopter| m.s.wind_seed)
        .parameter()
        .start(default_settings().wind_seed)
        .description("Seed of the Dryden turbulence")
        .setter(|m: &mut Quadcopter, v| {
            m.s.wind_seed = v;
            Ok(())
        });
    real_param!(
        b,
        "wind_intensity",
        [wind_intensity],
        "m/s",
        "Dryden sigma, horizontal (vertical: half)"
    );
    real_param!(
        b,
        "internal_step",
        [internal_step],
        "s",
        "RK4 step inside a communication step (<= 1 ms)"
    );
    b.build()
}

fmi2_export::export_fmu!(Quadcopter);
