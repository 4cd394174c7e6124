//! One FMU instance: the model, the FMI 2.0 co-simulation calling-sequence state machine, and
//! the safe halves of the fmi2 functions (the pointer checks live in `abi`).

use std::ffi::{CStr, CString, c_int};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use model_description::{Causality, Initial, VarType, Variability};

use crate::declaration::{Declaration, Value, Variable};
use crate::ffi::{FMI2_FALSE, FMI2_TRUE, Status};
use crate::fmu_state::{LayerState, Snapshot};
use crate::logger::Logger;
use crate::{InstanceContext, Model, StepError};

/// The states of the FMI 2.0 co-simulation state machine (section 4.2.4). `stepInProgress` and
/// `stepCanceled` are never entered: `fmi2DoStep` is synchronous.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MachineState {
    Instantiated,
    InitializationMode,
    StepComplete,
    /// After `fmi2DoStep` returned `fmi2Discard`.
    StepFailed,
    Terminated,
    /// After any call that returned `fmi2Error` because the model failed.
    Error,
    /// After a panic: only `fmi2FreeInstance` is accepted.
    Fatal,
}

impl MachineState {
    const ALL: [MachineState; 7] = [
        MachineState::Instantiated,
        MachineState::InitializationMode,
        MachineState::StepComplete,
        MachineState::StepFailed,
        MachineState::Terminated,
        MachineState::Error,
        MachineState::Fatal,
    ];

    const fn bit(self) -> u8 {
        1 << self as u8
    }

    pub fn name(self) -> &'static str {
        match self {
            MachineState::Instantiated => "Instantiated",
            MachineState::InitializationMode => "InitializationMode",
            MachineState::StepComplete => "StepComplete",
            MachineState::StepFailed => "StepFailed",
            MachineState::Terminated => "Terminated",
            MachineState::Error => "Error",
            MachineState::Fatal => "Fatal",
        }
    }

    pub(crate) fn to_byte(self) -> u8 {
        self as u8
    }

    pub(crate) fn from_byte(b: u8) -> Option<Self> {
        Self::ALL.get(usize::from(b)).copied()
    }
}

/// Which states accept a call (the FMI 2.0 co-simulation state table).
pub(crate) mod mask {
    use super::MachineState as S;
    const fn m(states: &[S]) -> u8 {
        let mut bits = 0;
        let mut i = 0;
        while i < states.len() {
            bits |= states[i].bit();
            i += 1;
        }
        bits
    }
    pub const ALL_BUT_FATAL: u8 = m(&[
        S::Instantiated,
        S::InitializationMode,
        S::StepComplete,
        S::StepFailed,
        S::Terminated,
        S::Error,
    ]);
    pub const SET_DEBUG_LOGGING: u8 = ALL_BUT_FATAL;
    pub const RESET: u8 = ALL_BUT_FATAL;
    pub const FMU_STATE: u8 = ALL_BUT_FATAL;
    pub const SETUP_EXPERIMENT: u8 = m(&[S::Instantiated]);
    pub const ENTER_INITIALIZATION: u8 = m(&[S::Instantiated]);
    pub const EXIT_INITIALIZATION: u8 = m(&[S::InitializationMode]);
    pub const TERMINATE: u8 = m(&[S::StepComplete, S::StepFailed]);
    pub const GET: u8 = m(&[
        S::InitializationMode,
        S::StepComplete,
        S::StepFailed,
        S::Terminated,
        S::Error,
    ]);
    pub const SET: u8 = m(&[S::Instantiated, S::InitializationMode, S::StepComplete]);
    pub const DIRECTIONAL_DERIVATIVE: u8 = GET;
    pub const SET_INPUT_DERIVATIVES: u8 = SET;
    pub const GET_OUTPUT_DERIVATIVES: u8 =
        m(&[S::StepComplete, S::StepFailed, S::Terminated, S::Error]);
    pub const DO_STEP: u8 = m(&[S::StepComplete]);
    pub const GET_STATUS: u8 = m(&[S::StepComplete, S::StepFailed, S::Terminated]);
    /// `fmi2CancelStep` is legal only in `stepInProgress`, which this FMU never enters.
    pub const CANCEL_STEP: u8 = 0;

    pub fn names(mask: u8) -> String {
        let v: Vec<&str> = S::ALL
            .iter()
            .filter(|s| mask & s.bit() != 0)
            .map(|s| s.name())
            .collect();
        if v.is_empty() {
            "no state of this FMU".to_string()
        } else {
            v.join(", ")
        }
    }
}

const INSTANCE_MAGIC: u64 = 0x464d_4932_5253_494e;

/// The mark of an instance of model `M`: one per model type, so that a component of another
/// FMU built with this crate (loaded in the same process) is refused rather than read as an
/// instance of the wrong layout. Never 0 (the mark of a freed instance).
fn instance_mark<M: Model>() -> u64 {
    (INSTANCE_MAGIC ^ crate::hash::fnv1a_64(std::any::type_name::<M>().as_bytes())) | 1
}

/// Relative tolerance on communication points: masters accumulate `t += h` in floating point
/// (295 steps of 0.01 give 2.9500000000000013), so equality would refuse correct masters.
pub(crate) fn time_tolerance(t: f64) -> f64 {
    1e-9 * t.abs().max(1.0) + 1e-12
}

/// An FMU instance; `fmi2Component` points to one, boxed.
#[repr(C)]
pub struct Instance<M: Model> {
    /// First field (repr(C)), so a pointer can be checked before it is trusted.
    magic: u64,
    /// The instance's own declaration (built at `fmi2Instantiate`, freed with the instance,
    /// so nothing outlives the last instance when the library is unloaded).
    decl: Arc<Declaration<M>>,
    pub(crate) logger: Logger,
    instance_name: String,
    resource_location: Option<String>,
    resource_dir: Option<PathBuf>,
    visible: bool,
    model: M,
    state: MachineState,
    start_time: f64,
    time: f64,
    stop_time: Option<f64>,
    tolerance: Option<f64>,
    last_successful_time: f64,
    /// `fmi2Terminated`: the FMU asks the master to end the simulation.
    terminated: bool,
    /// What the last `fmi2GetString` returned; valid until the next `fmi2GetString`.
    strings: Vec<CString>,
}

impl<M: Model> Instance<M> {
    /// Creates the model through [`Model::new`] and applies the declared start values.
    pub(crate) fn create(
        decl: Declaration<M>,
        logger: Logger,
        instance_name: String,
        resource_location: Option<String>,
        resource_dir: Option<PathBuf>,
        visible: bool,
    ) -> Result<Self, String> {
        let model = new_model::<M>(
            &decl,
            &logger,
            &instance_name,
            resource_location.as_deref(),
            resource_dir.as_deref(),
            visible,
        )?;
        Ok(Instance {
            magic: instance_mark::<M>(),
            decl: Arc::new(decl),
            logger,
            instance_name,
            resource_location,
            resource_dir,
            visible,
            model,
            state: MachineState::Instantiated,
            start_time: 0.0,
            time: 0.0,
            stop_time: None,
            tolerance: None,
            last_successful_time: 0.0,
            terminated: false,
            strings: Vec::new(),
        })
    }

    /// The instance behind a component pointer, or `None` for NULL, a misaligned pointer or
    /// one that does not carry this crate's mark.
    ///
    /// # Safety
    /// A non-NULL `c` must be readable for at least 8 bytes; to be used it must be a pointer
    /// returned by `fmi2Instantiate` of this model and not yet freed.
    pub(crate) unsafe fn from_component<'a>(c: *mut std::ffi::c_void) -> Option<&'a mut Self> {
        let p = c.cast::<Self>();
        if p.is_null() || !p.is_aligned() {
            return None;
        }
        // SAFETY: non-NULL and aligned; the caller guarantees the first 8 bytes are readable.
        let magic = unsafe { std::ptr::addr_of!((*p).magic).read() };
        if magic != instance_mark::<M>() {
            return None;
        }
        // SAFETY: the mark says this is a live instance created by `fmi2Instantiate`.
        Some(unsafe { &mut *p })
    }

    /// Clears the mark before the instance is dropped (a second free is then detected while
    /// the memory is still mapped; best effort).
    pub(crate) fn unmark(&mut self) {
        self.magic = 0;
    }

    pub(crate) fn declaration(&self) -> &Declaration<M> {
        &self.decl
    }

    pub(crate) fn state(&self) -> MachineState {
        self.state
    }

    pub(crate) fn set_fatal(&mut self) {
        self.state = MachineState::Fatal;
    }

    /// `Err(fmi2Error)` with "illegal call sequence" logged if the call is not allowed now.
    pub(crate) fn allowed(&self, function: &str, mask: u8) -> Result<(), Status> {
        if mask & self.state.bit() != 0 {
            Ok(())
        } else {
            self.logger.error(&format!(
                "{function}: illegal call sequence: not allowed in state {} (allowed in: {})",
                self.state.name(),
                mask::names(mask)
            ));
            Err(Status::Error)
        }
    }

    fn trace(&self, message: impl FnOnce() -> String) {
        if self.logger.enabled("logFmiCalls") {
            self.logger.debug("logFmiCalls", &message());
        }
    }

    /// Logs `message` as an error and returns `fmi2Error`, leaving the state as it is (used
    /// for refused arguments: the model was not touched).
    fn refuse(&self, message: &str) -> Status {
        self.logger.error(message);
        Status::Error
    }

    /// Logs `message` as an error, enters the Error state and returns `fmi2Error` (used when
    /// the model itself failed).
    fn fail(&mut self, message: &str) -> Status {
        self.logger.error(message);
        self.state = MachineState::Error;
        Status::Error
    }

    pub(crate) fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        match self.logger.set_debug_logging(on, categories) {
            Ok(()) => Status::Ok,
            Err(e) => self.refuse(&format!("fmi2SetDebugLogging: {e}")),
        }
    }

    pub(crate) fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Status {
        self.trace(|| {
            format!(
                "fmi2SetupExperiment(tolerance = {tolerance:?}, start = {start}, stop = {stop:?})"
            )
        });
        if !start.is_finite() {
            return self.refuse(&format!(
                "fmi2SetupExperiment: startTime {start} is not finite"
            ));
        }
        if let Some(s) = stop
            && !(s.is_finite() && s >= start)
        {
            return self.refuse(&format!(
                "fmi2SetupExperiment: stopTime {s} must be finite and >= startTime {start}"
            ));
        }
        if let Some(t) = tolerance
            && !(t.is_finite() && t > 0.0)
        {
            return self.refuse(&format!(
                "fmi2SetupExperiment: tolerance {t} must be finite and > 0"
            ));
        }
        self.start_time = start;
        self.time = start;
        self.last_successful_time = start;
        self.stop_time = stop;
        self.tolerance = tolerance;
        self.model.setup_experiment(start, stop, tolerance);
        Status::Ok
    }

    pub(crate) fn enter_initialization_mode(&mut self) -> Status {
        self.trace(|| "fmi2EnterInitializationMode".to_string());
        match self.model.enter_initialization(&self.logger) {
            Ok(()) => {
                self.state = MachineState::InitializationMode;
                Status::Ok
            }
            Err(e) => self.fail(&format!("fmi2EnterInitializationMode: {e}")),
        }
    }

    pub(crate) fn exit_initialization_mode(&mut self) -> Status {
        self.trace(|| "fmi2ExitInitializationMode".to_string());
        match self.model.exit_initialization(&self.logger) {
            Ok(()) => {
                self.state = MachineState::StepComplete;
                Status::Ok
            }
            Err(e) => self.fail(&format!("fmi2ExitInitializationMode: {e}")),
        }
    }

    pub(crate) fn terminate(&mut self) -> Status {
        self.trace(|| format!("fmi2Terminate at t = {}", self.time));
        match self.model.terminate(&self.logger) {
            Ok(()) => {
                self.state = MachineState::Terminated;
                Status::Ok
            }
            Err(e) => self.fail(&format!("fmi2Terminate: {e}")),
        }
    }

    /// Back to the just-instantiated state: a new model from [`Model::new`] with the start
    /// values, the experiment forgotten. Logging settings are kept. If the model cannot be
    /// re-created, the old one stays and the instance enters Error.
    pub(crate) fn reset(&mut self) -> Status {
        self.trace(|| "fmi2Reset".to_string());
        match new_model::<M>(
            &self.decl,
            &self.logger,
            &self.instance_name,
            self.resource_location.as_deref(),
            self.resource_dir.as_deref(),
            self.visible,
        ) {
            Ok(model) => {
                self.model = model;
                self.state = MachineState::Instantiated;
                self.start_time = 0.0;
                self.time = 0.0;
                self.stop_time = None;
                self.tolerance = None;
                self.last_successful_time = 0.0;
                self.terminated = false;
                self.strings.clear();
                Status::Ok
            }
            Err(e) => self.fail(&format!("fmi2Reset: {e}")),
        }
    }

    /// `fmi2DoStep`. Inputs set before the call are those at `t`; the outputs after it are
    /// those at `t + h`. A step that would pass the stop time is not taken: it returns
    /// `fmi2Discard` with `fmi2Terminated` true and `fmi2LastSuccessfulTime` = `t`.
    pub(crate) fn do_step(&mut self, t: f64, h: f64) -> Status {
        self.trace(|| {
            format!("fmi2DoStep(currentCommunicationPoint = {t}, communicationStepSize = {h})")
        });
        if !(h.is_finite() && h > 0.0) {
            return self.refuse(&format!(
                "fmi2DoStep: communicationStepSize {h} must be finite and > 0"
            ));
        }
        if !t.is_finite() || (t - self.time).abs() > time_tolerance(self.time) {
            return self.refuse(&format!(
                "fmi2DoStep: currentCommunicationPoint {t} is not the FMU's time {} \
                 (difference {:e}, tolerance {:e})",
                self.time,
                t - self.time,
                time_tolerance(self.time)
            ));
        }
        if let Some(stop) = self.stop_time
            && t + h > stop + time_tolerance(stop)
        {
            self.logger.discard(&format!(
                "fmi2DoStep: the step [{t}, {}] would pass the stop time {stop} given to \
                 fmi2SetupExperiment; the FMU stops at {t}",
                t + h
            ));
            return self.discard_at(t);
        }
        match self.model.do_step(t, h, &self.logger) {
            Ok(()) => {
                self.time = t + h;
                self.last_successful_time = self.time;
                Status::Ok
            }
            Err(StepError::Discard(msg)) => {
                self.logger
                    .discard(&format!("fmi2DoStep: step from t = {t} discarded: {msg}"));
                self.discard_at(t)
            }
            Err(StepError::Error(msg)) => {
                self.fail(&format!("fmi2DoStep: step from t = {t} failed: {msg}"))
            }
        }
    }

    fn discard_at(&mut self, t: f64) -> Status {
        self.time = t;
        self.last_successful_time = t;
        self.terminated = true;
        self.state = MachineState::StepFailed;
        Status::Discard
    }

    pub(crate) fn last_successful_time(&self) -> f64 {
        self.last_successful_time
    }

    pub(crate) fn terminated_flag(&self) -> bool {
        self.terminated
    }

    // ---- get ----------------------------------------------------------------------------

    /// The variable behind `vr` in `decl` (the instance's own, passed in so that the model
    /// can be borrowed mutably while the variable is used).
    fn lookup<'d>(
        &self,
        decl: &'d Declaration<M>,
        function: &str,
        t: VarType,
        vr: u32,
    ) -> Result<&'d Variable<M>, Status> {
        decl.by_vr(t, vr).ok_or_else(|| {
            self.refuse(&format!(
                "{function}: unknown value reference {vr} (no {} variable has it)",
                space_name(t)
            ))
        })
    }

    pub(crate) fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> Status {
        let decl = Arc::clone(&self.decl);
        for (&vr, o) in vrs.iter().zip(out) {
            match self.lookup(&decl, "fmi2GetReal", VarType::Real, vr) {
                Ok(Variable {
                    value: Value::Real(r),
                    ..
                }) => *o = (r.get)(&self.model),
                Ok(_) => unreachable!("the Real table holds Real variables"),
                Err(s) => return s,
            }
        }
        Status::Ok
    }

    pub(crate) fn get_integer(&self, vrs: &[u32], out: &mut [c_int]) -> Status {
        let decl = Arc::clone(&self.decl);
        for (&vr, o) in vrs.iter().zip(out) {
            match self.lookup(&decl, "fmi2GetInteger", VarType::Integer, vr) {
                Ok(v) => match &v.value {
                    Value::Integer(x) => *o = (x.get)(&self.model),
                    Value::Enumeration(x) => *o = (x.get)(&self.model),
                    _ => unreachable!("the Integer table holds Integer and Enumeration variables"),
                },
                Err(s) => return s,
            }
        }
        Status::Ok
    }

    pub(crate) fn get_boolean(&self, vrs: &[u32], out: &mut [c_int]) -> Status {
        let decl = Arc::clone(&self.decl);
        for (&vr, o) in vrs.iter().zip(out) {
            match self.lookup(&decl, "fmi2GetBoolean", VarType::Boolean, vr) {
                Ok(Variable {
                    value: Value::Boolean(b),
                    ..
                }) => {
                    *o = if (b.get)(&self.model) {
                        FMI2_TRUE
                    } else {
                        FMI2_FALSE
                    }
                }
                Ok(_) => unreachable!("the Boolean table holds Boolean variables"),
                Err(s) => return s,
            }
        }
        Status::Ok
    }

    /// Fills `out` with pointers into the instance's string buffer, which stays valid until
    /// the next `fmi2GetString` (or reset, or free) of this instance.
    pub(crate) fn get_string(
        &mut self,
        vrs: &[u32],
        out: &mut [*const std::ffi::c_char],
    ) -> Status {
        let decl = Arc::clone(&self.decl);
        let mut strings = Vec::with_capacity(vrs.len());
        for &vr in vrs {
            let v = match self.lookup(&decl, "fmi2GetString", VarType::String, vr) {
                Ok(v) => v,
                Err(s) => return s,
            };
            let Value::String(x) = &v.value else {
                unreachable!("the String table holds String variables")
            };
            match CString::new((x.get)(&self.model)) {
                Ok(c) => strings.push(c),
                Err(_) => {
                    return self.refuse(&format!(
                        "fmi2GetString: the value of '{}' contains a NUL character",
                        v.name()
                    ));
                }
            }
        }
        // Replaced only now, so the previous strings stay valid if this call fails.
        self.strings = strings;
        for (o, s) in out.iter_mut().zip(&self.strings) {
            *o = s.as_ptr();
        }
        Status::Ok
    }

    // ---- set ----------------------------------------------------------------------------

    /// Whether the master may set `v` now (FMI 2.0 section 4.2.4): in Instantiated, variables
    /// with initial exact or approx and inputs; in InitializationMode, initial exact and
    /// inputs; in StepComplete, inputs and tunable parameters. Never constants or variables
    /// the model calculates.
    fn settable(&self, function: &str, v: &Variable<M>) -> Result<(), Status> {
        if v.variability() == Variability::Constant || !v.has_setter() {
            return Err(self.refuse(&format!(
                "{function}: {} cannot be set: it is {}",
                v.describe(),
                if v.variability() == Variability::Constant {
                    "a constant"
                } else {
                    "calculated by the model"
                }
            )));
        }
        let input = v.causality() == Causality::Input;
        let ok = match self.state {
            MachineState::Instantiated => {
                input || matches!(v.initial(), Some(Initial::Exact | Initial::Approx))
            }
            MachineState::InitializationMode => input || v.initial() == Some(Initial::Exact),
            MachineState::StepComplete => {
                input
                    || (v.causality() == Causality::Parameter
                        && v.variability() == Variability::Tunable)
            }
            _ => false,
        };
        if ok {
            return Ok(());
        }
        let when = match (v.causality(), v.variability()) {
            (Causality::Parameter, Variability::Fixed) => {
                "a fixed parameter can be set only before fmi2ExitInitializationMode"
            }
            (_, _) if v.initial() == Some(Initial::Approx) => {
                "a variable with initial approx can be set only before fmi2EnterInitializationMode"
            }
            _ => "it can be set only before fmi2ExitInitializationMode",
        };
        Err(self.refuse(&format!(
            "{function}: illegal call sequence: {} cannot be set in state {}: {when}",
            v.describe(),
            self.state.name()
        )))
    }

    fn set_one<T: std::fmt::Display>(
        &mut self,
        function: &str,
        v: &Variable<M>,
        value: T,
        apply: impl FnOnce(&mut M, T) -> Result<(), String>,
    ) -> Status {
        let shown = value.to_string();
        match apply(&mut self.model, value) {
            Ok(()) => Status::Ok,
            Err(e) => self.refuse(&format!(
                "{function}: the model refused {} = {shown}: {e}",
                v.describe()
            )),
        }
    }

    pub(crate) fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        let decl = Arc::clone(&self.decl);
        const F: &str = "fmi2SetReal";
        for (&vr, &x) in vrs.iter().zip(values) {
            let v = match self.lookup(&decl, F, VarType::Real, vr) {
                Ok(v) => v,
                Err(s) => return s,
            };
            if let Err(s) = self.settable(F, v) {
                return s;
            }
            let Value::Real(r) = &v.value else {
                unreachable!("the Real table holds Real variables")
            };
            if let Err(e) = check_real(v, x, r.min, r.max) {
                return self.refuse(&format!("{F}: {} = {x} refused: {e}", v.describe()));
            }
            let set = r.set.as_ref().expect("settable() checked the setter");
            let s = self.set_one(F, v, x, set);
            if s != Status::Ok {
                return s;
            }
        }
        Status::Ok
    }

    pub(crate) fn set_integer(&mut self, vrs: &[u32], values: &[c_int]) -> Status {
        let decl = Arc::clone(&self.decl);
        const F: &str = "fmi2SetInteger";
        for (&vr, &x) in vrs.iter().zip(values) {
            let v = match self.lookup(&decl, F, VarType::Integer, vr) {
                Ok(v) => v,
                Err(s) => return s,
            };
            if let Err(s) = self.settable(F, v) {
                return s;
            }
            let (set, checked) = match &v.value {
                Value::Integer(i) => (i.set.as_ref(), check_bounds(x, i.min, i.max)),
                Value::Enumeration(e) => (
                    e.set.as_ref(),
                    check_bounds(x, e.min, e.max).and_then(|()| {
                        if e.values.contains(&x) {
                            Ok(())
                        } else {
                            Err(format!(
                                "not a value of enumeration '{}' (values: {:?})",
                                e.declared_type, e.values
                            ))
                        }
                    }),
                ),
                _ => unreachable!("the Integer table holds Integer and Enumeration variables"),
            };
            if let Err(e) = checked {
                return self.refuse(&format!("{F}: {} = {x} refused: {e}", v.describe()));
            }
            let s = self.set_one(F, v, x, set.expect("settable() checked the setter"));
            if s != Status::Ok {
                return s;
            }
        }
        Status::Ok
    }

    pub(crate) fn set_boolean(&mut self, vrs: &[u32], values: &[c_int]) -> Status {
        let decl = Arc::clone(&self.decl);
        const F: &str = "fmi2SetBoolean";
        for (&vr, &x) in vrs.iter().zip(values) {
            let v = match self.lookup(&decl, F, VarType::Boolean, vr) {
                Ok(v) => v,
                Err(s) => return s,
            };
            if let Err(s) = self.settable(F, v) {
                return s;
            }
            let Value::Boolean(b) = &v.value else {
                unreachable!("the Boolean table holds Boolean variables")
            };
            let set = b.set.as_ref().expect("settable() checked the setter");
            let s = self.set_one(F, v, x != FMI2_FALSE, set);
            if s != Status::Ok {
                return s;
            }
        }
        Status::Ok
    }

    /// `values[i]` is `None` where the master passed a NULL string.
    pub(crate) fn set_string(&mut self, vrs: &[u32], values: &[Option<&CStr>]) -> Status {
        let decl = Arc::clone(&self.decl);
        const F: &str = "fmi2SetString";
        for (&vr, x) in vrs.iter().zip(values) {
            let v = match self.lookup(&decl, F, VarType::String, vr) {
                Ok(v) => v,
                Err(s) => return s,
            };
            if let Err(s) = self.settable(F, v) {
                return s;
            }
            let Value::String(sv) = &v.value else {
                unreachable!("the String table holds String variables")
            };
            let Some(x) = x else {
                return self.refuse(&format!("{F}: the value for {} is NULL", v.describe()));
            };
            let Ok(text) = x.to_str() else {
                return self.refuse(&format!(
                    "{F}: the value for {} is not valid UTF-8",
                    v.describe()
                ));
            };
            let set = sv.set.as_ref().expect("settable() checked the setter");
            let s = self.set_one(F, v, text, set);
            if s != Status::Ok {
                return s;
            }
        }
        Status::Ok
    }

    // ---- FMU state ----------------------------------------------------------------------

    fn layer(&self) -> LayerState {
        LayerState {
            state: self.state,
            start_time: self.start_time,
            time: self.time,
            stop_time: self.stop_time,
            tolerance: self.tolerance,
            last_successful_time: self.last_successful_time,
            terminated: self.terminated,
        }
    }

    /// A snapshot of the model (its `save_state` bytes) and of the layer.
    pub(crate) fn snapshot(&self) -> Result<Snapshot, Status> {
        match self.model.save_state() {
            Ok(bytes) => Ok(Snapshot::new(self.decl.guid(), self.layer(), bytes)),
            Err(e) => Err(self.refuse(&format!(
                "fmi2GetFMUstate: the model could not save its state: {e}"
            ))),
        }
    }

    /// Restores a snapshot: the model loads its bytes, the layer takes back time, stop time,
    /// flags and calling-sequence state. If the model refuses, the instance enters Error.
    pub(crate) fn restore(&mut self, s: &Snapshot) -> Status {
        let guid = self.decl.guid();
        if s.guid != guid {
            return self.refuse(&format!(
                "fmi2SetFMUstate: the FMU state belongs to the FMU with GUID {}, not to this one ({guid})",
                s.guid
            ));
        }
        self.trace(|| format!("fmi2SetFMUstate: back to t = {}", s.layer.time));
        let l = s.layer;
        let times = [l.start_time, l.time, l.last_successful_time];
        if times.iter().any(|t| !t.is_finite())
            || l.stop_time.is_some_and(|t| !t.is_finite())
            || l.tolerance.is_some_and(|t| !(t.is_finite() && t > 0.0))
        {
            return self.refuse(
                "fmi2SetFMUstate: the FMU state is refused: its times are not finite; the instance is unchanged",
            );
        }
        // A forged payload may still decode: the restored values must pass the checks the
        // setters make (declared min/max, enumeration items). On refusal the instance goes back
        // to where it was when it can.
        let backup = self.model.save_state().ok();
        let loaded = match self.model.load_state(&s.model) {
            Ok(()) => check_declared(&self.decl, &self.model)
                .map_err(|e| format!("the FMU state is refused: {e}")),
            Err(e) => Err(format!("the model could not load the state: {e}")),
        };
        if let Err(e) = loaded {
            let msg = format!("fmi2SetFMUstate: {e}");
            return match backup.map(|b| self.model.load_state(&b)) {
                Some(Ok(())) => self.refuse(&format!("{msg}; the instance is unchanged")),
                _ => self.fail(&msg),
            };
        }
        self.state = l.state;
        self.start_time = l.start_time;
        self.time = l.time;
        self.stop_time = l.stop_time;
        self.tolerance = l.tolerance;
        self.last_successful_time = l.last_successful_time;
        self.terminated = l.terminated;
        Status::Ok
    }
}

/// `Err` naming the first settable variable whose value the setter would refuse (outside its
/// declared min/max, or not an item of its enumeration).
fn check_declared<M: Model>(decl: &Declaration<M>, model: &M) -> Result<(), String> {
    for v in decl.variables() {
        let checked = match &v.value {
            Value::Real(r) if r.set.is_some() => check_real(v, (r.get)(model), r.min, r.max)
                .map_err(|e| format!("{} = {}: {e}", v.describe(), (r.get)(model))),
            Value::Integer(i) if i.set.is_some() => check_bounds((i.get)(model), i.min, i.max)
                .map_err(|e| format!("{} = {}: {e}", v.describe(), (i.get)(model))),
            Value::Enumeration(e) if e.set.is_some() => {
                let x = (e.get)(model);
                check_bounds(x, e.min, e.max)
                    .and_then(|()| {
                        if e.values.contains(&x) {
                            Ok(())
                        } else {
                            Err(format!("not a value of enumeration '{}'", e.declared_type))
                        }
                    })
                    .map_err(|err| format!("{} = {x}: {err}", v.describe()))
            }
            _ => Ok(()),
        };
        checked?;
    }
    Ok(())
}

fn new_model<M: Model>(
    decl: &Declaration<M>,
    logger: &Logger,
    instance_name: &str,
    resource_location: Option<&str>,
    resource_dir: Option<&Path>,
    visible: bool,
) -> Result<M, String> {
    let ctx = InstanceContext {
        instance_name,
        resource_location,
        resource_dir,
        visible,
        logger,
    };
    let mut model = M::new(&ctx).map_err(|e| e.to_string())?;
    decl.apply_start_values(&mut model)
        .map_err(|e| format!("declaration error: {e}"))?;
    model.start_values_applied();
    Ok(model)
}

/// A Real value `v` may take through its setter or a restored FMU state: within the declared
/// min/max and, for a parameter, finite (an unbounded parameter would otherwise carry a NaN
/// into `fmi2ExitInitializationMode` or a restored state). A non-finite input is the model's
/// to judge (at the step).
fn check_real<M>(
    v: &Variable<M>,
    x: f64,
    min: Option<f64>,
    max: Option<f64>,
) -> Result<(), String> {
    if v.causality() == Causality::Parameter && !x.is_finite() {
        return Err(format!(
            "a parameter must be finite{}",
            range_text(min, max)
        ));
    }
    check_bounds(x, min, max)
}

/// ` (declared range [lo, hi])` when both bounds are declared, else empty.
fn range_text<T: std::fmt::Display>(min: Option<T>, max: Option<T>) -> String {
    match (min, max) {
        (Some(lo), Some(hi)) => format!(" (declared range [{lo}, {hi}])"),
        _ => String::new(),
    }
}

// `!(a <= b)` on purpose: NaN must fail every bound.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn check_bounds<T: PartialOrd + std::fmt::Display + Copy>(
    x: T,
    min: Option<T>,
    max: Option<T>,
) -> Result<(), String> {
    // Written so that NaN fails whenever a bound exists.
    let range = || range_text(min, max);
    if let Some(lo) = min
        && !(x >= lo)
    {
        return Err(format!("below min {lo}{}", range()));
    }
    if let Some(hi) = max
        && !(x <= hi)
    {
        return Err(format!("above max {hi}{}", range()));
    }
    Ok(())
}

fn space_name(t: VarType) -> &'static str {
    match t {
        VarType::Real => "Real",
        VarType::Integer => "Integer or Enumeration",
        VarType::Boolean => "Boolean",
        VarType::String => "String",
    }
}
