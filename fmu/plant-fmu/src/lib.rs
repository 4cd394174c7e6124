#![allow(non_snake_case)] // the library is named after the FMU's modelIdentifier
//! FMU "Quadcopter": the `quad-plant` truth model (docs/design.md §2-3) behind the generic FMI
//! 2.0 co-simulation layer of `fmi2-export`. This file maps the interface
//! (docs/fmu-interface.md) onto the model; every variable is declared once, from the field
//! tables next to the structs it reads (`State`, `QuadParams`, `Wrench`, `WindSettings`).
//!
//! Inputs `T, tau_phi, tau_theta, tau_psi` are held over each communication step; their start
//! values hold hover, so the FMU hovers standalone. `wind_x/y/z` are added to the internal wind
//! profile. The outputs after `fmi2DoStep(t, h)` are the state at `t + h`, the rotor speeds and
//! the wrench applied over the step (after the rotor clamp) and the wind used at its start.

use fmi2_export::{
    Declaration, DeclarationBuilder, InstanceContext, Logger, Model, ModelError, StepError,
    Variability,
};
use quad_fmi::{
    Naming, Role, declare, declare_outputs, no_range, params_range, self_contained, state_range,
};
use quad_model::mixer::{mix, rotor_speeds};
use quad_model::{Field, Fields, QuadParams, State, Wrench, field};
use quad_plant::{Applied, Plant, Wind, WindKind, WindModel};
use serde::{Deserialize, Serialize};

/// Version of the model's own part of the FMU state.
const STATE_VERSION: u32 = 2;

/// Declared range of `internal_step` (s), docs/fmu-interface.md "Limits".
const INTERNAL_STEP_RANGE: (f64, f64) = (1e-6, quad_plant::plant::DEFAULT_MAX_STEP);
/// Most RK4 substeps one `fmi2DoStep` may take (`ceil(h / internal_step)`); a longer step
/// answers fmi2Discard with a log line.
const MAX_SUBSTEPS_PER_STEP: f64 = 1e6;

/// The real parameters of the wind profiles (the kind and the seed are apart).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct WindSettings {
    dir: [f64; 3],
    vmax: f64,
    t0: f64,
    d: f64,
    intensity: f64,
}

impl Fields for WindSettings {
    const FIELDS: &'static [Field<WindSettings>] = &[
        field!("wind_dir", named ["x", "y", "z"], "", "", "direction the air moves toward (normalised)", dir),
        field!(
            "wind_vmax",
            "m/s",
            "km/h",
            "gust peak / constant wind speed (default 25 km/h)",
            vmax
        ),
        field!("wind_t0", "s", "", "gust start time", t0),
        field!("wind_d", "s", "", "gust duration", d),
        field!(
            "wind_intensity",
            "m/s",
            "",
            "Dryden sigma, horizontal (vertical: half)",
            intensity
        ),
    ];
}

/// The declared ranges of the wind parameters (the direction has none: the constant wind
/// normalises it, any finite vector but zero works).
fn wind_range(name: &str) -> Option<(f64, f64)> {
    use quad_model::state::limits::VELOCITY;
    Some(match name {
        "wind_vmax" | "wind_intensity" => (0.0, VELOCITY),
        "wind_t0" => (-1e6, 1e6),
        "wind_d" => (1e-6, 1e6),
        _ => return None,
    })
}

/// The parameters and inputs: everything the user sets. Kept apart from the running plant so
/// that a snapshot is plain data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Settings {
    params: QuadParams,
    initial: State,
    wind_model: WindKind,
    wind: WindSettings,
    wind_seed: i32,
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

impl Settings {
    /// One line for the log: the wind model with its settings and the key parameters.
    fn describe(&self) -> String {
        let w = &self.wind;
        let wind = match self.wind_model {
            WindKind::None => String::new(),
            WindKind::Constant => format!(" ({} m/s toward {:?})", w.vmax, w.dir),
            WindKind::Gust => format!(
                " (peak {} m/s toward {:?}, from t = {} s for {} s)",
                w.vmax, w.dir, w.t0, w.d
            ),
            WindKind::Dryden => format!(" (sigma {} m/s, seed {})", w.intensity, self.wind_seed),
        };
        let p = &self.params;
        format!(
            "runs wind_model = {}{wind}, plus the wind_x/y/z inputs; m = {} kg, g = {} m/s2, \
             Ixx = {}, Iyy = {}, Izz = {} kg.m2, C_D = {}, w_max = {} rad/s, internal_step = {} s; \
             initial position {:?} m, velocity {:?} m/s",
            self.wind_model.name(),
            p.m,
            p.g,
            p.ixx,
            p.iyy,
            p.izz,
            p.cd,
            p.w_max,
            self.internal_step,
            self.initial.pos,
            self.initial.vel,
        )
    }

    /// The checks the setters make (the declared ranges), for values that did not come through
    /// a setter (a restored FMU state) and again at fmi2ExitInitializationMode.
    fn check_ranges(&self) -> Result<(), ModelError> {
        let (lo, hi) = INTERNAL_STEP_RANGE;
        let h = self.internal_step;
        if !(h >= lo && h <= hi) {
            return Err(ModelError::invalid(
                "internal_step",
                h,
                format!("must be in [{lo}, {hi}] s (the declared min and max)"),
            ));
        }
        self.initial
            .check_plausible("initial state")
            .map_err(|e| ModelError::invalid(format!("{}0", e.name), e.value, e.to_string()))
    }
}

impl Quadcopter {
    fn state(&self) -> State {
        self.plant.as_ref().map_or(self.s.initial, |p| *p.state())
    }

    fn wind_model(&self) -> Result<WindModel, ModelError> {
        let w = &self.s.wind;
        Ok(match self.s.wind_model {
            WindKind::None => WindModel::None,
            WindKind::Constant => {
                let n = quad_model::kinematics::norm(w.dir);
                if n.is_nan() || n <= 0.0 {
                    return Err(ModelError::invalid(
                        "wind_dir",
                        format!("{:?}", w.dir),
                        "must be a nonzero vector for the constant wind",
                    ));
                }
                WindModel::Constant {
                    velocity: w.dir.map(|d| d / n * w.vmax),
                }
            }
            WindKind::Gust => WindModel::Gust {
                direction: w.dir,
                vmax: w.vmax,
                t0: w.t0,
                d: w.d,
            },
            WindKind::Dryden => {
                let mut m = WindModel::dryden_light(self.s.wind_seed as u32 as u64);
                if let WindModel::Dryden { intensity, .. } = &mut m {
                    *intensity = [w.intensity, w.intensity, 0.5 * w.intensity];
                }
                m
            }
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

/// A plant that cannot be built from the parameters: the parameter at fault is named in the
/// message.
fn plant_error(e: quad_plant::PlantError) -> ModelError {
    ModelError::Inconsistent(e.to_string())
}

fn default_settings() -> Settings {
    let params = QuadParams::default();
    let gust = WindModel::paper_gust();
    let WindModel::Gust { vmax, t0, d, .. } = gust else {
        unreachable!("the paper's gust is a gust")
    };
    Settings {
        params,
        initial: State {
            pos: quad_model::paper::study::WAYPOINTS[0],
            ..State::default()
        },
        wind_model: WindKind::None,
        wind: WindSettings {
            dir: [
                -std::f64::consts::FRAC_1_SQRT_2,
                -std::f64::consts::FRAC_1_SQRT_2,
                0.0,
            ],
            vmax,
            t0,
            d,
            intensity: 1.0,
        },
        wind_seed: 1,
        internal_step: quad_plant::plant::DEFAULT_MAX_STEP,
        input: Wrench {
            thrust: params.hover_thrust(),
            tau: [0.0; 3],
        },
        wind_input: [0.0; 3],
    }
}

impl Model for Quadcopter {
    fn declaration() -> Result<Declaration<Self>, String> {
        declaration().map_err(|e| format!("Quadcopter declaration: {e}"))
    }

    fn usage_html() -> &'static str {
        include_str!("usage.html")
    }

    fn new(_ctx: &InstanceContext<'_>) -> Result<Self, ModelError> {
        let s = default_settings();
        let mut m = Quadcopter {
            s,
            plant: None,
            applied: Applied::default(),
        };
        m.applied = m.preview_applied([0.0; 3]);
        Ok(m)
    }

    fn exit_initialization(&mut self, log: &Logger) -> Result<(), ModelError> {
        self.s.check_ranges()?;
        let wind = self.wind_model()?;
        let plant = Plant::new(self.s.params, self.s.initial, wind, self.s.internal_step)
            .map_err(plant_error)?;
        let mut probe = Wind::new(plant.wind().model().clone()).map_err(plant_error)?;
        let w0 = probe.velocity_at(plant.time());
        let wind0: [f64; 3] = std::array::from_fn(|i| w0[i] + self.s.wind_input[i]);
        self.plant = Some(plant);
        self.applied = self.preview_applied(wind0);
        // Some tools cannot set enumerations (docs/fmu-interface.md): say what runs.
        log.info(&self.s.describe());
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64, _log: &Logger) -> Result<(), StepError> {
        let plant = self
            .plant
            .as_mut()
            .ok_or_else(|| StepError::Error("the plant is not initialized".into()))?;
        let substeps = (h / self.s.internal_step - 1e-9).ceil();
        if substeps > MAX_SUBSTEPS_PER_STEP {
            return Err(StepError::Discard(format!(
                "communication step h = {h} s would need {substeps:e} RK4 substeps of internal_step = {} s, \
                 more than the {MAX_SUBSTEPS_PER_STEP:e} one fmi2DoStep may take",
                self.s.internal_step
            )));
        }
        // To go back to if the step is not taken (a mark: a clone would allocate per step).
        let before = plant.mark();
        // A state that left the numbers is the flight diverging, not the FMU failing: the step
        // cannot be completed, the instance is sound (fmi2Discard, docs/fmi.md §8).
        let applied = plant
            .step(&self.s.input, self.s.wind_input, h)
            .map_err(|e| match e {
                quad_plant::PlantError::Diverged { .. } => StepError::Discard(e.to_string()),
                e => StepError::Error(e.to_string()),
            })?;
        // Beyond the plausibility limits the flight has diverged as surely as at infinity
        // (and the controller would refuse the measurement): the step is not taken.
        let bad_output = non_finite_output(&applied);
        let implausible = plant.state().check_plausible("plant state").err();
        if let Some(why) = implausible.map(|e| e.to_string()).or(bad_output) {
            plant.rewind(&before);
            return Err(StepError::Discard(format!("the plant diverged: {why}")));
        }
        self.applied = applied;
        Ok(())
    }

    fn save_state(&self) -> Result<Vec<u8>, ModelError> {
        let snap = Snapshot {
            version: STATE_VERSION,
            settings: self.s.clone(),
            plant: self.plant.as_ref().map(Plant::save_state),
            applied: self.applied,
        };
        bincode::serialize(&snap)
            .map_err(|e| ModelError::Failed(format!("cannot serialize the plant state: {e}")))
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), ModelError> {
        let snap: Snapshot = bincode::deserialize(bytes)
            .map_err(|e| ModelError::State(format!("corrupt plant state: {e}")))?;
        if snap.version != STATE_VERSION {
            return Err(ModelError::State(format!(
                "plant state version {} is not the supported {STATE_VERSION}",
                snap.version
            )));
        }
        // What the setters and fmi2ExitInitializationMode refuse is refused here too.
        snap.settings
            .check_ranges()
            .map_err(|e| ModelError::State(format!("corrupt plant state: {e}")))?;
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
            .map_err(plant_error)?;
            plant
                .load_state(&saved)
                .map_err(|e| ModelError::State(e.to_string()))?;
            plant
                .state()
                .check_plausible("restored plant state")
                .map_err(|e| ModelError::State(format!("corrupt plant state: {e}")))?;
            restored.plant = Some(plant);
        }
        *self = restored;
        Ok(())
    }
}

/// The first output of `applied` that is not finite, as a message. Checked by index, the
/// element's name (a formatted String) made only for the message, so a step allocates nothing
/// here (formatting every name was a fifth of a step's time).
fn non_finite_output(applied: &Applied) -> Option<String> {
    Applied::FIELDS.iter().find_map(|f| {
        (0..f.len()).find_map(|i| {
            let x = (f.get)(applied, i);
            (!x.is_finite()).then(|| {
                let name = f
                    .elements()
                    .nth(i)
                    .map_or_else(|| f.name.to_string(), |e| e.name);
                format!("output {name} = {x} is not finite")
            })
        })
    })
}

fn declaration() -> Result<Declaration<Quadcopter>, String> {
    type M = Quadcopter;
    let mut b = DeclarationBuilder::<M>::new("Quadcopter", "Quadcopter");
    b.description("Quadcopter truth model: 6-DOF rigid body, plus-configuration rotors with a speed clamp, quadratic drag, wind")
        .generation_tool(concat!("quad-plant-fmu ", env!("CARGO_PKG_VERSION")))
        .version(env!("CARGO_PKG_VERSION"))
        .default_experiment(0.0, 10.0, 0.01);
    fmi2_export::si::declare_units(&mut b);
    // The FMU ships none of the project's documents: descriptions without their citations.
    let kinds = WindKind::ALL.map(|k| (k.name(), self_contained(k.description())));
    let kinds = kinds.each_ref().map(|(n, d)| (*n, d.as_str()));
    b.enumeration("WindModelKind", Some("Wind profile of the plant"), &kinds);
    let defaults = default_settings();

    // Inputs: the command (start: hover) and the extra wind.
    let command = Naming {
        describe: |d| format!("{} command", quad_fmi::sentence(d)),
        ..Naming::PLAIN
    };
    declare(
        &mut b,
        Wrench::FIELDS,
        Role::Input,
        command,
        |m| &m.s.input,
        |m| &mut m.s.input,
        &defaults.input,
        no_range,
    );
    for (i, axis) in ["x", "y", "z"].into_iter().enumerate() {
        let what = ["north", "east", "up"][i];
        b.real_field(
            &format!("wind_{axis}"),
            |m: &M| &m.s.wind_input,
            |m| &mut m.s.wind_input,
            move |w| w[i],
            move |w, v| w[i] = v,
        )
        .input()
        .start(0.0)
        .unit("m/s")
        .description(format!("Wind added to the internal profile, {what}"));
    }

    // Outputs: the 12 states (named as the controller's inputs), then what was applied.
    declare_outputs(
        &mut b,
        State::FIELDS,
        Naming::PLAIN,
        Variability::Continuous,
        |m| m.state(),
    );
    declare_outputs(
        &mut b,
        Applied::FIELDS,
        Naming::PLAIN,
        Variability::Continuous,
        |m| m.applied,
    );

    // Parameters: the vehicle (docs/design.md §2), the initial state, the wind.
    declare(
        &mut b,
        QuadParams::FIELDS,
        Role::Parameter,
        Naming::PLAIN,
        |m| &m.s.params,
        |m| &mut m.s.params,
        &defaults.params,
        params_range,
    );
    let initial = Naming {
        suffix: "0",
        describe: |d| format!("Initial {d}"),
        ..Naming::PLAIN
    };
    declare(
        &mut b,
        State::FIELDS,
        Role::Parameter,
        initial,
        |m| &m.s.initial,
        |m| &mut m.s.initial,
        &defaults.initial,
        state_range,
    );
    b.enumeration_field(
        "wind_model",
        "WindModelKind",
        &WindKind::ALL,
        defaults.wind_model,
        |m: &M| m.s.wind_model,
        |m, k| m.s.wind_model = k,
    )
    .parameter()
    .description("Internal wind profile (the paper's scenario 1: none, scenario 2: gust)");
    declare(
        &mut b,
        WindSettings::FIELDS,
        Role::Parameter,
        Naming::PLAIN,
        |m| &m.s.wind,
        |m| &mut m.s.wind,
        &defaults.wind,
        wind_range,
    );
    b.integer("wind_seed", |m: &M| m.s.wind_seed)
        .parameter()
        .start(defaults.wind_seed)
        .description("Seed of the Dryden turbulence")
        .setter(|m: &mut M, v| {
            m.s.wind_seed = v;
            Ok(())
        });
    b.real_field(
        "internal_step",
        |m: &M| &m.s,
        |m| &mut m.s,
        |s| s.internal_step,
        |s, v| s.internal_step = v,
    )
    .parameter()
    .start(defaults.internal_step)
    .min(INTERNAL_STEP_RANGE.0)
    .max(INTERNAL_STEP_RANGE.1)
    .unit("s")
    .description("Largest RK4 step inside a communication step (1 us .. 1 ms)");
    b.build()
}

fmi2_export::export_fmu!(Quadcopter);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_non_finite_output_is_named() {
        let ok = Applied {
            thrust: 4.9,
            tau: [0.0; 3],
            rotor_speeds: [641.0; 4],
            wind: [1.0, 2.0, 0.0],
        };
        assert_eq!(non_finite_output(&ok), None);
        let wind = Applied {
            wind: [1.0, f64::NAN, 0.0],
            ..ok
        };
        assert_eq!(
            non_finite_output(&wind).as_deref(),
            Some("output wind_used_y = NaN is not finite")
        );
        let thrust = Applied {
            thrust: f64::INFINITY,
            rotor_speeds: [f64::NAN; 4],
            ..ok
        };
        // The first in the declaration's order: the rotor speeds come before the thrust.
        assert_eq!(
            non_finite_output(&thrust).as_deref(),
            Some("output w1 = NaN is not finite")
        );
        let tau = Applied {
            tau: [0.0, 0.0, f64::NEG_INFINITY],
            ..ok
        };
        assert_eq!(
            non_finite_output(&tau).as_deref(),
            Some("output tau_psi_applied = -inf is not finite")
        );
    }
}
