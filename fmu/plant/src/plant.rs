//! The truth plant (docs/design.md §2): 12-state rigid body driven by the wrench of clamped rotor
//! speeds, quadratic drag on the air-relative velocity, wind (docs/design.md §3), fixed-step RK4.

use crate::wind::{Wind, WindModel};
use quad_model::dynamics::rk4_step;
use quad_model::mixer::{self as rotors, Wrench};
use quad_model::{NonFinite, ParamError, QuadParams, State};
use serde::{Deserialize, Serialize};

/// Largest internal step allowed and the default (docs/design.md §2: "no larger than 1 ms").
pub const DEFAULT_MAX_STEP: f64 = 1e-3;

/// Format version of [`Plant::save_state`].
const SAVE_VERSION: f64 = 1.0;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    #[error("plant parameters: {0}")]
    Params(#[from] ParamError),
    #[error("{what} = {value} is invalid: {why}")]
    Invalid {
        what: String,
        value: f64,
        why: &'static str,
    },
    #[error(
        "plant state became non-finite during the step from t = {time} s \
         (gimbal lock at theta = +-pi/2, or an unbounded input?)"
    )]
    Diverged { time: f64 },
    #[error("saved plant state is unusable: {0}")]
    BadSavedState(String),
}

impl From<NonFinite> for PlantError {
    fn from(e: NonFinite) -> Self {
        PlantError::Invalid {
            what: e.what,
            value: e.value,
            why: "must be finite",
        }
    }
}

fn invalid(what: impl Into<String>, value: f64, why: &'static str) -> PlantError {
    PlantError::Invalid {
        what: what.into(),
        value,
        why,
    }
}

/// What the plant really applied over a communication step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Applied {
    /// Collective thrust of the clamped rotor speeds (N).
    pub thrust: f64,
    /// Body torques of the clamped rotor speeds (N m).
    pub tau: [f64; 3],
    /// Rotor speeds after the clamp to `[0, w_max]` (rad/s).
    pub rotor_speeds: [f64; 4],
    /// Air velocity at the step start: internal profile + wind input (m/s, NEU).
    pub wind: [f64; 3],
}

impl quad_model::Fields for Applied {
    /// What the plant applied, as the plant FMU names its outputs.
    const FIELDS: &'static [quad_model::Field<Applied>] = &[
        quad_model::field!(
            "w1",
            "rad/s",
            "",
            "rotor 1 speed (body +x), after the clamp",
            rotor_speeds[0]
        ),
        quad_model::field!(
            "w2",
            "rad/s",
            "",
            "rotor 2 speed (body +y), after the clamp",
            rotor_speeds[1]
        ),
        quad_model::field!(
            "w3",
            "rad/s",
            "",
            "rotor 3 speed (body -x), after the clamp",
            rotor_speeds[2]
        ),
        quad_model::field!(
            "w4",
            "rad/s",
            "",
            "rotor 4 speed (body -y), after the clamp",
            rotor_speeds[3]
        ),
        quad_model::field!("wind_used", named ["x", "y", "z"], "m/s", "", "wind used at the step start", wind),
        quad_model::field!(
            "T_applied",
            "N",
            "",
            "thrust applied after the rotor clamp",
            thrust
        ),
        quad_model::field!(
            "tau_phi_applied",
            "N.m",
            "",
            "roll torque applied after the rotor clamp",
            tau[0]
        ),
        quad_model::field!(
            "tau_theta_applied",
            "N.m",
            "",
            "pitch torque applied after the rotor clamp",
            tau[1]
        ),
        quad_model::field!(
            "tau_psi_applied",
            "N.m",
            "",
            "yaw torque applied after the rotor clamp",
            tau[2]
        ),
    ];
}

/// The dynamic part of a [`Plant`] at some time ([`Plant::mark`]).
#[derive(Clone, Debug)]
pub struct PlantMark {
    time: f64,
    state: State,
    wind: crate::wind::WindMark,
}

/// The truth plant: state, time and wind, advanced one communication step at a time.
#[derive(Clone, Debug)]
pub struct Plant {
    params: QuadParams,
    max_step: f64,
    state: State,
    time: f64,
    wind: Wind,
}

impl Plant {
    /// `max_internal_step` must be in `(0, 1e-3]` s (docs/design.md §2); use [`DEFAULT_MAX_STEP`].
    pub fn new(
        params: QuadParams,
        initial: State,
        wind: WindModel,
        max_internal_step: f64,
    ) -> Result<Plant, PlantError> {
        params.validate()?;
        if !(max_internal_step > 0.0 && max_internal_step <= DEFAULT_MAX_STEP) {
            return Err(invalid(
                "max_internal_step",
                max_internal_step,
                "must be in (0, 1e-3] s (docs/design.md §2: internal step no larger than 1 ms)",
            ));
        }
        initial.check_finite("initial state")?;
        Ok(Plant {
            params,
            max_step: max_internal_step,
            state: initial,
            time: 0.0,
            wind: Wind::new(wind)?,
        })
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    /// Simulated time (s) since construction or the last reset.
    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn params(&self) -> &QuadParams {
        &self.params
    }

    pub fn max_internal_step(&self) -> f64 {
        self.max_step
    }

    pub fn wind(&self) -> &Wind {
        &self.wind
    }

    /// Overwrites the state, keeping time and wind.
    pub fn set_state(&mut self, s: State) -> Result<(), PlantError> {
        s.check_finite("state")?;
        self.state = s;
        Ok(())
    }

    /// Back to `t = 0` at `initial`, wind restarted (same seed, so the same series).
    pub fn reset(&mut self, initial: State) -> Result<(), PlantError> {
        initial.check_finite("initial state")?;
        self.state = initial;
        self.time = 0.0;
        self.wind.reset();
        Ok(())
    }

    /// Advances by the communication step `h`: RK4 in `n = ceil(h/max_step - 1e-9)` equal
    /// substeps (the tolerance keeps `h = 0.01, max = 1e-3` at 10, not 11). The command maps
    /// to clamped rotor speeds whose wrench is held over the whole step (docs/design.md §2). The air
    /// velocity is the internal profile at each substep start plus `wind_input` (docs/design.md §3),
    /// held over that substep. On error the plant is unchanged.
    pub fn step(
        &mut self,
        cmd: &Wrench,
        wind_input: [f64; 3],
        h: f64,
    ) -> Result<Applied, PlantError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(invalid("communication step h", h, "must be finite and > 0"));
        }
        if !cmd.thrust.is_finite() {
            return Err(invalid("command thrust", cmd.thrust, "must be finite"));
        }
        for (i, t) in cmd.tau.iter().enumerate() {
            if !t.is_finite() {
                return Err(invalid(format!("command tau[{i}]"), *t, "must be finite"));
            }
        }
        for (i, w) in wind_input.iter().enumerate() {
            if !w.is_finite() {
                return Err(invalid(format!("wind input [{i}]"), *w, "must be finite"));
            }
        }
        let speeds = rotors::rotor_speeds(&self.params, cmd);
        let u = rotors::mix(&self.params, speeds);
        let n = ((h / self.max_step - 1e-9).ceil() as u64).max(1);
        let dt = h / n as f64;

        // The state on a copy and the wind marked, so an error leaves the plant (and the wind
        // RNG) untouched; a mark, unlike a clone of the wind, allocates nothing.
        let mark = self.wind.mark();
        let mut s = self.state;
        let mut wind0 = [0.0; 3];
        for i in 0..n {
            let t = self.time + i as f64 * dt;
            let prof = self.wind.velocity_at(t);
            let w = std::array::from_fn(|j| prof[j] + wind_input[j]);
            if i == 0 {
                wind0 = w;
            }
            s = rk4_step(&self.params, &s, &u, w, dt);
        }
        if s.check_finite("state").is_err() {
            self.wind.rewind(&mark);
            return Err(PlantError::Diverged { time: self.time });
        }
        self.state = s;
        self.time += h;
        Ok(Applied {
            thrust: u.thrust,
            tau: u.tau,
            rotor_speeds: speeds,
            wind: wind0,
        })
    }

    /// Time, state and wind now, to go back to with [`Plant::rewind`] (a step that is not
    /// kept); unlike a clone, allocates nothing with any wind model.
    pub fn mark(&self) -> PlantMark {
        PlantMark {
            time: self.time,
            state: self.state,
            wind: self.wind.mark(),
        }
    }

    /// Back to what [`Plant::mark`] of this plant took.
    pub fn rewind(&mut self, mark: &PlantMark) {
        self.time = mark.time;
        self.state = mark.state;
        self.wind.rewind(&mark.wind);
    }

    /// Everything dynamic: `[version, time, state (12), wind state length, wind state...]`
    /// (see [`Wind::save_state`]). Continuing after [`Plant::load_state`] is bitwise identical.
    pub fn save_state(&self) -> Vec<f64> {
        let w = self.wind.save_state();
        let mut s = Vec::with_capacity(15 + w.len());
        s.push(SAVE_VERSION);
        s.push(self.time);
        s.extend_from_slice(&self.state.to_array());
        s.push(w.len() as f64);
        s.extend_from_slice(&w);
        s
    }

    /// Restores a [`Plant::save_state`] of a plant built with the same configuration.
    /// Leaves the plant unchanged on error.
    pub fn load_state(&mut self, s: &[f64]) -> Result<(), PlantError> {
        let bad = |m: String| PlantError::BadSavedState(m);
        if s.len() < 15 {
            return Err(bad(format!("length {} < 15", s.len())));
        }
        if s[0] != SAVE_VERSION {
            return Err(bad(format!("version {} != {SAVE_VERSION}", s[0])));
        }
        let time = s[1];
        if !time.is_finite() {
            return Err(bad(format!("time {time} is not finite")));
        }
        let state = State::from_array(&std::array::from_fn(|i| s[2 + i]));
        state
            .check_finite("saved state")
            .map_err(|e| bad(e.to_string()))?;
        let wlen = s[14];
        if wlen != (s.len() - 15) as f64 {
            return Err(bad(format!(
                "wind state length {wlen} != {} values present",
                s.len() - 15
            )));
        }
        let mut wind = self.wind.clone();
        wind.load_state(&s[15..])?;
        self.time = time;
        self.state = state;
        self.wind = wind;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn substep_count() {
        let mut p = Plant::new(
            QuadParams::default(),
            State::default(),
            WindModel::None,
            DEFAULT_MAX_STEP,
        )
        .unwrap();
        // h = 0.1 + 0.2 gives h / 1e-3 = 300.00000000000006: the tolerance keeps it at 300
        // substeps of h/300, not 301.
        let cmd = Wrench {
            thrust: 6.0,
            tau: [1e-3, -2e-3, 5e-4],
        };
        let h = 0.1 + 0.2;
        p.step(&cmd, [0.0; 3], h).unwrap();
        let u = rotors::mix(p.params(), rotors::rotor_speeds(p.params(), &cmd));
        let mut s = State::default();
        for _ in 0..300 {
            s = rk4_step(p.params(), &s, &u, [0.0; 3], h / 300.0);
        }
        assert_eq!(*p.state(), s);
    }
}
