//! One instance of an FMU, driven through the fmi2 functions with every status checked.

use std::ffi::{CStr, CString, c_void};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Weak};

use model_description::{ModelDescription, VarType};

use super::FmuInner;
use super::error::FmuError;
use super::ffi::{self, Fmi2Boolean, Fmi2Component, Fmi2FmuState, Fmi2Status, Fmi2String};
use super::log::{LogCounts, LogEnv, LogOptions, LogRecord};
use fmi2_sys::Status;

/// What `fmi2DoStep` achieved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepOutcome {
    /// fmi2OK or fmi2Warning (a warning is in the log): the FMU is at `t + h`.
    Ok,
    /// fmi2Discard: the FMU stopped early at `last_successful_time`
    /// (`fmi2GetRealStatus(fmi2LastSuccessfulTime)`); `terminated` is
    /// `fmi2GetBooleanStatus(fmi2Terminated)`: the FMU wants to end the simulation.
    Discard {
        terminated: bool,
        last_successful_time: f64,
    },
}

/// `fmi2StatusKind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StatusKind {
    DoStepStatus = 0,
    PendingStatus = 1,
    LastSuccessfulTime = 2,
    Terminated = 3,
}

/// A value of any of the four FMI types, for the by-name helpers.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl Value {
    pub fn var_type(&self) -> VarType {
        match self {
            Value::Real(_) => VarType::Real,
            Value::Integer(_) => VarType::Integer,
            Value::Boolean(_) => VarType::Boolean,
            Value::String(_) => VarType::String,
        }
    }
}

/// A saved FMU state (`fmi2FMUstate`) of one instance. Usable only with the instance that made
/// it; freed by [`Instance::free_fmu_state`], or with the instance at the latest.
pub struct FmuState {
    ptr: Fmi2FmuState,
    /// The owner's log environment: identifies the instance (the allocation cannot be reused while
    /// this `Weak` exists, so a state can never be mistaken for another instance's).
    owner: Weak<LogEnv>,
}

// SAFETY: the pointer is only dereferenced by the FMU, through `&mut Instance` of its owner.
unsafe impl Send for FmuState {}

impl std::fmt::Debug for FmuState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FmuState").field("ptr", &self.ptr).finish()
    }
}

/// An FMU instance (`fmi2Component`). Calls take `&mut self`: an instance is never called
/// concurrently, and the strings `fmi2GetString` returns are copied before the next call.
/// Dropping it frees the instance (`fmi2FreeInstance`) and any FMU states not yet freed.
pub struct Instance {
    component: Fmi2Component,
    fmu: Arc<FmuInner>,
    name: String,
    /// `componentEnvironment` points here; alive until after `fmi2FreeInstance`.
    env: Arc<LogEnv>,
    /// Kept alive for FMUs that (against FMI 2.0) keep these pointers instead of copying.
    _callbacks: Box<ffi::Fmi2CallbackFunctions>,
    _c_name: CString,
    /// The FMU's time as far as the harness knows (for error messages).
    time: Option<f64>,
    warnings: u64,
    live_states: Vec<Fmi2FmuState>,
    /// Reused conversion buffers: no allocation per call in the simulation loop.
    bool_buf: Vec<Fmi2Boolean>,
    str_buf: Vec<Fmi2String>,
}

// SAFETY: FMI lets an instance be called from any thread as long as calls do not overlap, which
// `&mut self` guarantees; the log environment is behind a Mutex.
unsafe impl Send for Instance {}

impl std::fmt::Debug for Instance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instance")
            .field("fmu", &self.fmu.model_name)
            .field("name", &self.name)
            .field("time", &self.time)
            .finish()
    }
}

fn to_fmi_bool(b: bool) -> Fmi2Boolean {
    if b { ffi::FMI2_TRUE } else { ffi::FMI2_FALSE }
}

impl Instance {
    pub(crate) fn new(
        fmu: Arc<FmuInner>,
        instance_name: &str,
        logging_on: bool,
        echo_log: bool,
    ) -> Result<Instance, FmuError> {
        let log = LogOptions {
            echo: echo_log,
            ..LogOptions::default()
        };
        Instance::new_logged(fmu, instance_name, logging_on, log)
    }

    pub(crate) fn new_logged(
        fmu: Arc<FmuInner>,
        instance_name: &str,
        logging_on: bool,
        log: LogOptions,
    ) -> Result<Instance, FmuError> {
        if fmu.fatal.load(Ordering::Acquire) {
            return Err(FmuError::Refused {
                fmu: fmu.model_name.clone(),
                instance: instance_name.to_string(),
                call: "fmi2Instantiate",
                why: "an instance of this FMU returned fmi2Fatal".into(),
            });
        }
        let c_name = CString::new(instance_name).map_err(|_| FmuError::Argument {
            fmu: fmu.model_name.clone(),
            call: "fmi2Instantiate",
            why: format!("instance name {instance_name:?} contains a NUL byte"),
        })?;
        let env = Arc::new(LogEnv::new(log));
        let callbacks = Box::new(ffi::Fmi2CallbackFunctions {
            logger: Some(ffi::fmi2sys_logger),
            allocate_memory: Some(ffi::calloc),
            free_memory: Some(ffi::free),
            step_finished: None,
            component_environment: Arc::as_ptr(&env) as *mut c_void,
        });
        let mark = env.appended();
        // SAFETY: every pointer is valid for the call and beyond (owned by the Instance).
        let component = unsafe {
            (fmu.functions.instantiate)(
                c_name.as_ptr(),
                ffi::FMI2_CO_SIMULATION,
                fmu.guid.as_ptr(),
                fmu.resource_uri.as_ptr(),
                &*callbacks,
                ffi::FMI2_FALSE,
                to_fmi_bool(logging_on),
            )
        };
        if component.is_null() {
            return Err(FmuError::Instantiate {
                fmu: fmu.model_name.clone(),
                instance: instance_name.to_string(),
                reason: env.last_since(mark),
            });
        }
        Ok(Instance {
            component,
            fmu,
            name: instance_name.to_string(),
            env,
            _callbacks: callbacks,
            _c_name: c_name,
            time: None,
            warnings: 0,
            live_states: Vec::new(),
            bool_buf: Vec::new(),
            str_buf: Vec::new(),
        })
    }

    /// The instance name given to `fmi2Instantiate`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The FMU's `modelName`.
    pub fn model_name(&self) -> &str {
        &self.fmu.model_name
    }

    pub fn model_description(&self) -> &ModelDescription {
        &self.fmu.description
    }

    /// The FMU's time as the harness tracks it: the start time after `setup_experiment`, then
    /// `t + h` after each successful step (the last successful time after a discard).
    pub fn time(&self) -> Option<f64> {
        self.time
    }

    /// How many calls returned fmi2Warning.
    pub fn warnings(&self) -> u64 {
        self.warnings
    }

    /// A copy of every log record so far.
    pub fn log(&self) -> Vec<LogRecord> {
        self.env.snapshot()
    }

    /// The log records so far, removing them from the instance (long runs with logging on).
    pub fn take_log(&self) -> Vec<LogRecord> {
        self.env.take()
    }

    /// How many records the FMU logged, how many are in memory, how many the cap dropped.
    pub fn log_counts(&self) -> LogCounts {
        self.env.counts()
    }

    pub fn vr_of(&self, name: &str) -> Result<(VarType, u32), FmuError> {
        self.fmu.vr_of(name)
    }

    // ---- call plumbing -------------------------------------------------------------------

    /// Before a call: refuse after fmi2Fatal, and mark the log to find what the call logs.
    fn begin(&self, call: &'static str) -> Result<u64, FmuError> {
        if self.fmu.fatal.load(Ordering::Acquire) {
            return Err(FmuError::Refused {
                fmu: self.fmu.model_name.clone(),
                instance: self.name.clone(),
                call,
                why: "an instance of this FMU returned fmi2Fatal".into(),
            });
        }
        Ok(self.env.appended())
    }

    /// The error for a status that is not an acceptable outcome of `call`.
    fn failure(
        &mut self,
        call: &'static str,
        time: Option<f64>,
        mark: u64,
        raw: Fmi2Status,
    ) -> FmuError {
        match Status::from_raw(raw) {
            Some(status) => {
                if status == Status::Fatal {
                    self.fmu.fatal.store(true, Ordering::Release);
                }
                FmuError::Call {
                    fmu: self.fmu.model_name.clone(),
                    instance: self.name.clone(),
                    call,
                    time,
                    status,
                    last_log: self.env.last_since(mark),
                }
            }
            None => FmuError::InvalidStatus {
                fmu: self.fmu.model_name.clone(),
                instance: self.name.clone(),
                call,
                code: raw,
            },
        }
    }

    /// After a call: fmi2OK and fmi2Warning are success, anything else an error.
    fn finish(&mut self, call: &'static str, mark: u64, raw: Fmi2Status) -> Result<(), FmuError> {
        match raw {
            0 => Ok(()),
            1 => {
                self.warnings += 1;
                Ok(())
            }
            _ => Err(self.failure(call, self.time, mark, raw)),
        }
    }

    fn lengths(&self, call: &'static str, nvr: usize, n: usize) -> Result<(), FmuError> {
        if nvr != n {
            return Err(FmuError::Argument {
                fmu: self.fmu.model_name.clone(),
                call,
                why: format!("{nvr} value references but {n} values"),
            });
        }
        Ok(())
    }

    fn simple(
        &mut self,
        call: &'static str,
        f: unsafe extern "C" fn(Fmi2Component) -> Fmi2Status,
    ) -> Result<(), FmuError> {
        let mark = self.begin(call)?;
        // SAFETY: a live component.
        let raw = unsafe { f(self.component) };
        self.finish(call, mark, raw)
    }

    // ---- lifecycle -----------------------------------------------------------------------

    /// `fmi2SetDebugLogging`.
    pub fn set_debug_logging(
        &mut self,
        logging_on: bool,
        categories: &[&str],
    ) -> Result<(), FmuError> {
        const CALL: &str = "fmi2SetDebugLogging";
        let owned = self.c_strings(CALL, categories)?;
        let ptrs: Vec<Fmi2String> = owned.iter().map(|s| s.as_ptr()).collect();
        let mark = self.begin(CALL)?;
        // SAFETY: ptrs holds ptrs.len() valid strings.
        let raw = unsafe {
            (self.fmu.functions.set_debug_logging)(
                self.component,
                to_fmi_bool(logging_on),
                ptrs.len(),
                ptrs.as_ptr(),
            )
        };
        self.finish(CALL, mark, raw)
    }

    /// `fmi2SetupExperiment(start, stop, tolerance)`; `None` means "not defined".
    pub fn setup_experiment(
        &mut self,
        start: f64,
        stop: Option<f64>,
        tolerance: Option<f64>,
    ) -> Result<(), FmuError> {
        const CALL: &str = "fmi2SetupExperiment";
        let mark = self.begin(CALL)?;
        // SAFETY: a live component; scalars only.
        let raw = unsafe {
            (self.fmu.functions.setup_experiment)(
                self.component,
                to_fmi_bool(tolerance.is_some()),
                tolerance.unwrap_or(0.0),
                start,
                to_fmi_bool(stop.is_some()),
                stop.unwrap_or(0.0),
            )
        };
        // The error names the start time the call was about.
        if raw > 1 {
            return Err(self.failure(CALL, Some(start), mark, raw));
        }
        self.finish(CALL, mark, raw)?;
        self.time = Some(start);
        Ok(())
    }

    pub fn enter_initialization_mode(&mut self) -> Result<(), FmuError> {
        self.simple(
            "fmi2EnterInitializationMode",
            self.fmu.functions.enter_initialization_mode,
        )
    }

    pub fn exit_initialization_mode(&mut self) -> Result<(), FmuError> {
        self.simple(
            "fmi2ExitInitializationMode",
            self.fmu.functions.exit_initialization_mode,
        )
    }

    pub fn terminate(&mut self) -> Result<(), FmuError> {
        self.simple("fmi2Terminate", self.fmu.functions.terminate)
    }

    /// `fmi2Reset`: back to the just-instantiated state (call `setup_experiment` again).
    pub fn reset(&mut self) -> Result<(), FmuError> {
        self.simple("fmi2Reset", self.fmu.functions.reset)?;
        self.time = None;
        Ok(())
    }

    /// `fmi2DoStep(t, h, noSetFMUStatePriorToCurrentPoint = true)`.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<StepOutcome, FmuError> {
        self.do_step_with(t, h, true)
    }

    /// `fmi2DoStep`; on fmi2Discard reads `fmi2Terminated` and `fmi2LastSuccessfulTime`.
    pub fn do_step_with(
        &mut self,
        t: f64,
        h: f64,
        no_set_fmu_state_prior_to_current_point: bool,
    ) -> Result<StepOutcome, FmuError> {
        const CALL: &str = "fmi2DoStep";
        let mark = self.begin(CALL)?;
        // SAFETY: a live component; scalars only.
        let raw = unsafe {
            (self.fmu.functions.do_step)(
                self.component,
                t,
                h,
                to_fmi_bool(no_set_fmu_state_prior_to_current_point),
            )
        };
        match raw {
            0 | 1 => {
                if raw == 1 {
                    self.warnings += 1;
                }
                self.time = Some(t + h);
                Ok(StepOutcome::Ok)
            }
            2 => {
                let terminated = self.get_boolean_status(StatusKind::Terminated)?;
                let last_successful_time = self.get_real_status(StatusKind::LastSuccessfulTime)?;
                self.time = Some(last_successful_time);
                Ok(StepOutcome::Discard {
                    terminated,
                    last_successful_time,
                })
            }
            // fmi2Pending cannot be a legal outcome: the harness gives no stepFinished callback.
            _ => Err(self.failure(CALL, Some(t), mark, raw)),
        }
    }

    /// `fmi2CancelStep`.
    pub fn cancel_step(&mut self) -> Result<(), FmuError> {
        self.simple("fmi2CancelStep", self.fmu.functions.cancel_step)
    }

    // ---- status --------------------------------------------------------------------------

    pub fn get_status(&mut self, kind: StatusKind) -> Result<Option<Status>, FmuError> {
        const CALL: &str = "fmi2GetStatus";
        let mark = self.begin(CALL)?;
        let mut value: Fmi2Status = 0;
        // SAFETY: a live component and a valid out pointer.
        let raw =
            unsafe { (self.fmu.functions.get_status)(self.component, kind as i32, &mut value) };
        self.finish(CALL, mark, raw)?;
        Ok(Status::from_raw(value))
    }

    pub fn get_real_status(&mut self, kind: StatusKind) -> Result<f64, FmuError> {
        const CALL: &str = "fmi2GetRealStatus";
        let mark = self.begin(CALL)?;
        let mut value = 0.0;
        // SAFETY: a live component and a valid out pointer.
        let raw = unsafe {
            (self.fmu.functions.get_real_status)(self.component, kind as i32, &mut value)
        };
        self.finish(CALL, mark, raw)?;
        Ok(value)
    }

    pub fn get_integer_status(&mut self, kind: StatusKind) -> Result<i32, FmuError> {
        const CALL: &str = "fmi2GetIntegerStatus";
        let mark = self.begin(CALL)?;
        let mut value = 0;
        // SAFETY: a live component and a valid out pointer.
        let raw = unsafe {
            (self.fmu.functions.get_integer_status)(self.component, kind as i32, &mut value)
        };
        self.finish(CALL, mark, raw)?;
        Ok(value)
    }

    pub fn get_boolean_status(&mut self, kind: StatusKind) -> Result<bool, FmuError> {
        const CALL: &str = "fmi2GetBooleanStatus";
        let mark = self.begin(CALL)?;
        let mut value: Fmi2Boolean = 0;
        // SAFETY: a live component and a valid out pointer.
        let raw = unsafe {
            (self.fmu.functions.get_boolean_status)(self.component, kind as i32, &mut value)
        };
        self.finish(CALL, mark, raw)?;
        Ok(value != 0)
    }

    pub fn get_string_status(&mut self, kind: StatusKind) -> Result<String, FmuError> {
        const CALL: &str = "fmi2GetStringStatus";
        let mark = self.begin(CALL)?;
        let mut value: Fmi2String = std::ptr::null();
        // SAFETY: a live component and a valid out pointer.
        let raw = unsafe {
            (self.fmu.functions.get_string_status)(self.component, kind as i32, &mut value)
        };
        self.finish(CALL, mark, raw)?;
        // SAFETY: NULL or a string valid until the next call on this instance.
        Ok(unsafe { copy_c_str(value) })
    }

    // ---- get / set -----------------------------------------------------------------------

    /// `fmi2GetReal` into `out` (same length as `vrs`): no allocation.
    pub fn get_real_into(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2GetReal";
        self.lengths(CALL, vrs.len(), out.len())?;
        let mark = self.begin(CALL)?;
        // SAFETY: both slices hold vrs.len() elements.
        let raw = unsafe {
            (self.fmu.functions.get_real)(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr())
        };
        self.finish(CALL, mark, raw)
    }

    pub fn get_real(&mut self, vrs: &[u32]) -> Result<Vec<f64>, FmuError> {
        let mut out = vec![0.0; vrs.len()];
        self.get_real_into(vrs, &mut out)?;
        Ok(out)
    }

    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2SetReal";
        self.lengths(CALL, vrs.len(), values.len())?;
        let mark = self.begin(CALL)?;
        // SAFETY: both slices hold vrs.len() elements.
        let raw = unsafe {
            (self.fmu.functions.set_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr())
        };
        self.finish(CALL, mark, raw)
    }

    /// `fmi2GetInteger` (also Enumeration variables) into `out`.
    pub fn get_integer_into(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2GetInteger";
        self.lengths(CALL, vrs.len(), out.len())?;
        let mark = self.begin(CALL)?;
        // SAFETY: both slices hold vrs.len() elements.
        let raw = unsafe {
            (self.fmu.functions.get_integer)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                out.as_mut_ptr(),
            )
        };
        self.finish(CALL, mark, raw)
    }

    pub fn get_integer(&mut self, vrs: &[u32]) -> Result<Vec<i32>, FmuError> {
        let mut out = vec![0; vrs.len()];
        self.get_integer_into(vrs, &mut out)?;
        Ok(out)
    }

    /// `fmi2SetInteger` (also Enumeration variables).
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2SetInteger";
        self.lengths(CALL, vrs.len(), values.len())?;
        let mark = self.begin(CALL)?;
        // SAFETY: both slices hold vrs.len() elements.
        let raw = unsafe {
            (self.fmu.functions.set_integer)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                values.as_ptr(),
            )
        };
        self.finish(CALL, mark, raw)
    }

    /// `fmi2GetBoolean` into `out` (converted from the 4-byte fmi2Boolean, `!= 0`).
    pub fn get_boolean_into(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2GetBoolean";
        self.lengths(CALL, vrs.len(), out.len())?;
        let mark = self.begin(CALL)?;
        let mut buf = std::mem::take(&mut self.bool_buf);
        buf.clear();
        buf.resize(vrs.len(), 0);
        // SAFETY: vrs and buf hold vrs.len() elements.
        let raw = unsafe {
            (self.fmu.functions.get_boolean)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                buf.as_mut_ptr(),
            )
        };
        for (o, b) in out.iter_mut().zip(&buf) {
            *o = *b != 0;
        }
        self.bool_buf = buf;
        self.finish(CALL, mark, raw)
    }

    pub fn get_boolean(&mut self, vrs: &[u32]) -> Result<Vec<bool>, FmuError> {
        let mut out = vec![false; vrs.len()];
        self.get_boolean_into(vrs, &mut out)?;
        Ok(out)
    }

    /// `fmi2SetBoolean`.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2SetBoolean";
        self.lengths(CALL, vrs.len(), values.len())?;
        let mark = self.begin(CALL)?;
        let mut buf = std::mem::take(&mut self.bool_buf);
        buf.clear();
        buf.extend(values.iter().map(|&b| to_fmi_bool(b)));
        // SAFETY: vrs and buf hold vrs.len() elements.
        let raw = unsafe {
            (self.fmu.functions.set_boolean)(self.component, vrs.as_ptr(), vrs.len(), buf.as_ptr())
        };
        self.bool_buf = buf;
        self.finish(CALL, mark, raw)
    }

    /// `fmi2GetString`; the strings are copied at once (the FMU's pointers live until the next call).
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>, FmuError> {
        const CALL: &str = "fmi2GetString";
        let mark = self.begin(CALL)?;
        let mut buf = std::mem::take(&mut self.str_buf);
        buf.clear();
        buf.resize(vrs.len(), std::ptr::null());
        // SAFETY: vrs and buf hold vrs.len() elements.
        let raw = unsafe {
            (self.fmu.functions.get_string)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                buf.as_mut_ptr(),
            )
        };
        let values = if raw <= 1 {
            // SAFETY: on success each entry is NULL or a valid string until the next call.
            buf.iter().map(|&p| unsafe { copy_c_str(p) }).collect()
        } else {
            Vec::new()
        };
        self.str_buf = buf;
        self.finish(CALL, mark, raw)?;
        Ok(values)
    }

    /// `fmi2SetString`.
    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2SetString";
        self.lengths(CALL, vrs.len(), values.len())?;
        let owned = self.c_strings(CALL, values)?;
        let ptrs: Vec<Fmi2String> = owned.iter().map(|s| s.as_ptr()).collect();
        let mark = self.begin(CALL)?;
        // SAFETY: vrs and ptrs hold vrs.len() elements; the strings outlive the call.
        let raw = unsafe {
            (self.fmu.functions.set_string)(self.component, vrs.as_ptr(), vrs.len(), ptrs.as_ptr())
        };
        self.finish(CALL, mark, raw)
    }

    fn c_strings(&self, call: &'static str, values: &[&str]) -> Result<Vec<CString>, FmuError> {
        values
            .iter()
            .map(|s| {
                CString::new(*s).map_err(|_| FmuError::Argument {
                    fmu: self.fmu.model_name.clone(),
                    call,
                    why: format!("string {s:?} contains a NUL byte"),
                })
            })
            .collect()
    }

    // ---- by name -------------------------------------------------------------------------

    /// The value of the variable `name`, whatever its type.
    pub fn get_by_name(&mut self, name: &str) -> Result<Value, FmuError> {
        let (ty, vr) = self.fmu.vr_of(name)?;
        Ok(match ty {
            VarType::Real => Value::Real(self.get_real(&[vr])?[0]),
            VarType::Integer => Value::Integer(self.get_integer(&[vr])?[0]),
            VarType::Boolean => Value::Boolean(self.get_boolean(&[vr])?[0]),
            VarType::String => Value::String(self.get_string(&[vr])?.swap_remove(0)),
        })
    }

    /// Sets the variable `name`; the value must have the variable's type.
    pub fn set_by_name(&mut self, name: &str, value: &Value) -> Result<(), FmuError> {
        let vr = self.fmu.vr_of_type(name, value.var_type())?;
        match value {
            Value::Real(v) => self.set_real(&[vr], &[*v]),
            Value::Integer(v) => self.set_integer(&[vr], &[*v]),
            Value::Boolean(v) => self.set_boolean(&[vr], &[*v]),
            Value::String(v) => self.set_string(&[vr], &[v.as_str()]),
        }
    }

    pub fn get_real_by_name(&mut self, name: &str) -> Result<f64, FmuError> {
        let vr = self.fmu.vr_of_type(name, VarType::Real)?;
        let mut out = [0.0];
        self.get_real_into(&[vr], &mut out)?;
        Ok(out[0])
    }

    pub fn set_real_by_name(&mut self, name: &str, value: f64) -> Result<(), FmuError> {
        let vr = self.fmu.vr_of_type(name, VarType::Real)?;
        self.set_real(&[vr], &[value])
    }

    // ---- derivatives ---------------------------------------------------------------------

    /// `fmi2GetDirectionalDerivative`: `dv_unknown = J * dv_known`.
    pub fn get_directional_derivative(
        &mut self,
        unknown: &[u32],
        known: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Result<(), FmuError> {
        const CALL: &str = "fmi2GetDirectionalDerivative";
        self.lengths(CALL, known.len(), dv_known.len())?;
        self.lengths(CALL, unknown.len(), dv_unknown.len())?;
        let mark = self.begin(CALL)?;
        // SAFETY: each slice holds as many elements as passed.
        let raw = unsafe {
            (self.fmu.functions.get_directional_derivative)(
                self.component,
                unknown.as_ptr(),
                unknown.len(),
                known.as_ptr(),
                known.len(),
                dv_known.as_ptr(),
                dv_unknown.as_mut_ptr(),
            )
        };
        self.finish(CALL, mark, raw)
    }

    /// `fmi2SetRealInputDerivatives`.
    pub fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> Result<(), FmuError> {
        const CALL: &str = "fmi2SetRealInputDerivatives";
        self.lengths(CALL, vrs.len(), orders.len())?;
        self.lengths(CALL, vrs.len(), values.len())?;
        let mark = self.begin(CALL)?;
        // SAFETY: all slices hold vrs.len() elements.
        let raw = unsafe {
            (self.fmu.functions.set_real_input_derivatives)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                orders.as_ptr(),
                values.as_ptr(),
            )
        };
        self.finish(CALL, mark, raw)
    }

    /// `fmi2GetRealOutputDerivatives` into `out`.
    pub fn get_real_output_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        out: &mut [f64],
    ) -> Result<(), FmuError> {
        const CALL: &str = "fmi2GetRealOutputDerivatives";
        self.lengths(CALL, vrs.len(), orders.len())?;
        self.lengths(CALL, vrs.len(), out.len())?;
        let mark = self.begin(CALL)?;
        // SAFETY: all slices hold vrs.len() elements.
        let raw = unsafe {
            (self.fmu.functions.get_real_output_derivatives)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                orders.as_ptr(),
                out.as_mut_ptr(),
            )
        };
        self.finish(CALL, mark, raw)
    }

    // ---- FMU state -----------------------------------------------------------------------

    fn require_flag(&self, call: &'static str, flag: bool, name: &str) -> Result<(), FmuError> {
        if !flag {
            return Err(FmuError::Refused {
                fmu: self.fmu.model_name.clone(),
                instance: self.name.clone(),
                call,
                why: format!("the FMU declares {name}=\"false\""),
            });
        }
        Ok(())
    }

    fn can_get_set(&self, call: &'static str) -> Result<(), FmuError> {
        let cs = self.fmu.description.co_simulation.as_ref();
        let flag = cs.is_some_and(|c| c.can_get_and_set_fmu_state);
        self.require_flag(call, flag, "canGetAndSetFMUstate")
    }

    fn can_serialize(&self, call: &'static str) -> Result<(), FmuError> {
        let cs = self.fmu.description.co_simulation.as_ref();
        let flag = cs.is_some_and(|c| c.can_serialize_fmu_state);
        self.require_flag(call, flag, "canSerializeFMUstate")
    }

    fn own(&self, call: &'static str, state: &FmuState) -> Result<(), FmuError> {
        if !std::ptr::eq(state.owner.as_ptr(), Arc::as_ptr(&self.env)) {
            return Err(FmuError::Argument {
                fmu: self.fmu.model_name.clone(),
                call,
                why: format!(
                    "the FMU state belongs to another instance than '{}'",
                    self.name
                ),
            });
        }
        Ok(())
    }

    fn new_state(&mut self, call: &'static str, ptr: Fmi2FmuState) -> Result<FmuState, FmuError> {
        if ptr.is_null() {
            return Err(FmuError::Argument {
                fmu: self.fmu.model_name.clone(),
                call,
                why: "the FMU returned fmi2OK with a NULL state".into(),
            });
        }
        self.live_states.push(ptr);
        Ok(FmuState {
            ptr,
            owner: Arc::downgrade(&self.env),
        })
    }

    /// `fmi2GetFMUstate` into a new state.
    pub fn get_fmu_state(&mut self) -> Result<FmuState, FmuError> {
        const CALL: &str = "fmi2GetFMUstate";
        self.can_get_set(CALL)?;
        let mark = self.begin(CALL)?;
        let mut ptr: Fmi2FmuState = std::ptr::null_mut();
        // SAFETY: a live component; a NULL *state asks the FMU for a new one.
        let raw = unsafe { (self.fmu.functions.get_fmu_state)(self.component, &mut ptr) };
        self.finish(CALL, mark, raw)?;
        self.new_state(CALL, ptr)
    }

    /// `fmi2GetFMUstate` overwriting an existing state (no allocation in the FMU).
    pub fn update_fmu_state(&mut self, state: &mut FmuState) -> Result<(), FmuError> {
        const CALL: &str = "fmi2GetFMUstate";
        self.can_get_set(CALL)?;
        self.own(CALL, state)?;
        let mark = self.begin(CALL)?;
        let before = state.ptr;
        // SAFETY: a live component and a state this instance made.
        let raw = unsafe { (self.fmu.functions.get_fmu_state)(self.component, &mut state.ptr) };
        if state.ptr != before {
            // Keep the list of states to free at drop in step with the FMU.
            if let Some(slot) = self.live_states.iter_mut().find(|p| **p == before) {
                *slot = state.ptr;
            }
        }
        self.finish(CALL, mark, raw)
    }

    /// `fmi2SetFMUstate`.
    pub fn set_fmu_state(&mut self, state: &FmuState) -> Result<(), FmuError> {
        const CALL: &str = "fmi2SetFMUstate";
        self.can_get_set(CALL)?;
        self.own(CALL, state)?;
        let mark = self.begin(CALL)?;
        // SAFETY: a live component and a state this instance made.
        let raw = unsafe { (self.fmu.functions.set_fmu_state)(self.component, state.ptr) };
        self.finish(CALL, mark, raw)
    }

    /// `fmi2FreeFMUstate`.
    pub fn free_fmu_state(&mut self, state: FmuState) -> Result<(), FmuError> {
        const CALL: &str = "fmi2FreeFMUstate";
        self.own(CALL, &state)?;
        let mark = self.begin(CALL)?;
        let mut ptr = state.ptr;
        // Whatever the outcome, never free it again at drop.
        self.live_states.retain(|p| *p != ptr);
        // SAFETY: a live component and a state this instance made, freed once.
        let raw = unsafe { (self.fmu.functions.free_fmu_state)(self.component, &mut ptr) };
        self.finish(CALL, mark, raw)
    }

    /// `fmi2SerializedFMUstateSize` + `fmi2SerializeFMUstate`.
    pub fn serialize_fmu_state(&mut self, state: &FmuState) -> Result<Vec<u8>, FmuError> {
        const SIZE: &str = "fmi2SerializedFMUstateSize";
        const CALL: &str = "fmi2SerializeFMUstate";
        self.can_serialize(CALL)?;
        self.own(CALL, state)?;
        let mark = self.begin(SIZE)?;
        let mut size = 0usize;
        // SAFETY: a live component, a state this instance made, a valid out pointer.
        let raw = unsafe {
            (self.fmu.functions.serialized_fmu_state_size)(self.component, state.ptr, &mut size)
        };
        self.finish(SIZE, mark, raw)?;
        let mut bytes = vec![0u8; size];
        let mark = self.begin(CALL)?;
        // SAFETY: bytes holds `size` bytes.
        let raw = unsafe {
            (self.fmu.functions.serialize_fmu_state)(
                self.component,
                state.ptr,
                bytes.as_mut_ptr().cast(),
                size,
            )
        };
        self.finish(CALL, mark, raw)?;
        Ok(bytes)
    }

    /// `fmi2DeSerializeFMUstate` into a new state of this instance.
    pub fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<FmuState, FmuError> {
        const CALL: &str = "fmi2DeSerializeFMUstate";
        self.can_serialize(CALL)?;
        let mark = self.begin(CALL)?;
        let mut ptr: Fmi2FmuState = std::ptr::null_mut();
        // SAFETY: bytes holds bytes.len() bytes; a NULL *state asks for a new one.
        let raw = unsafe {
            (self.fmu.functions.deserialize_fmu_state)(
                self.component,
                bytes.as_ptr().cast(),
                bytes.len(),
                &mut ptr,
            )
        };
        self.finish(CALL, mark, raw)?;
        self.new_state(CALL, ptr)
    }
}

impl super::Fmu {
    /// `fmi2Instantiate` with the log kept and written as `log` says (see [`LogOptions`]).
    pub fn instantiate_logged(
        &self,
        instance_name: &str,
        logging_on: bool,
        log: &LogOptions,
    ) -> Result<Instance, FmuError> {
        Instance::new_logged(
            Arc::clone(&self.inner),
            instance_name,
            logging_on,
            log.clone(),
        )
    }
}

/// # Safety
/// `p` is NULL or a valid NUL-terminated string.
unsafe fn copy_c_str(p: Fmi2String) -> String {
    if p.is_null() {
        String::new()
    } else {
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // After fmi2Fatal no function of the FMU may be called, fmi2FreeInstance included
        // (FMI 2.0, section 2.1.3): leaking the instance is the only legal choice.
        if self.fmu.fatal.load(Ordering::Acquire) {
            return;
        }
        for mut ptr in std::mem::take(&mut self.live_states) {
            // SAFETY: a state this instance made and nobody freed.
            unsafe { (self.fmu.functions.free_fmu_state)(self.component, &mut ptr) };
        }
        // SAFETY: a live component, freed once; the log environment outlives the call.
        unsafe { (self.fmu.functions.free_instance)(self.component) };
    }
}
