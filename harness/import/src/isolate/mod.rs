//! FMUs in their own process (`--isolate`, docs/fmi.md, "Isolated FMUs"): a binary that
//! segfaults at load, in `fmi2Instantiate` or in `fmi2DoStep`, or hangs, cannot take the host
//! down. Each [`IsolatedFmu`] is a child process (the host's own binary re-executed with a hidden
//! subcommand that calls [`serve`]) that opens the FMU and runs its instances; the host talks to
//! it over a Unix socket with a small binary request/response protocol ([`proto`]), one request
//! per fmi2 call, and gets the FMU's log records back as messages. A child that dies or does not
//! answer within [`IsolateOptions::timeout`] gives [`FmuError::Isolated`] naming the FMU, the
//! call and the signal; the master and `simulate` keep the rows so far.
//!
//! [`Driver`] is what the master and `simulate` call on an instance, in-process ([`Instance`])
//! or isolated ([`IsolatedInstance`]); [`AnyFmu`] / [`AnyInstance`] hold either.

mod client;
pub mod proto;
mod server;

use model_description::{ModelDescription, VarType};

use crate::fmu::{Fmu, FmuError, Instance, LogCounts, LogOptions, LogRecord, StepOutcome, Value};

pub use client::{IsolateOptions, IsolatedFmu, IsolatedInstance, TIMEOUT};
pub use server::serve;

/// The values [`Driver::do_step_read`] reads after the step, by type: value references and
/// where their values go (same lengths).
pub struct ReadBack<'a> {
    pub real_vrs: &'a [u32],
    pub real: &'a mut [f64],
    pub int_vrs: &'a [u32],
    pub int: &'a mut [i32],
    pub bool_vrs: &'a [u32],
    pub boolean: &'a mut [bool],
}

/// The calls the master and `simulate` make on an FMU instance (see [`Instance`] for each).
pub trait Driver {
    /// The instance name.
    fn name(&self) -> &str;
    fn model_name(&self) -> &str;
    fn vr_of(&self, name: &str) -> Result<(VarType, u32), FmuError>;
    fn setup_experiment(
        &mut self,
        start: f64,
        stop: Option<f64>,
        tolerance: Option<f64>,
    ) -> Result<(), FmuError>;
    fn enter_initialization_mode(&mut self) -> Result<(), FmuError>;
    fn exit_initialization_mode(&mut self) -> Result<(), FmuError>;
    fn terminate(&mut self) -> Result<(), FmuError>;
    fn do_step(&mut self, t: f64, h: f64) -> Result<StepOutcome, FmuError>;
    fn get_real_into(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError>;
    fn get_integer_into(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), FmuError>;
    fn get_boolean_into(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), FmuError>;
    fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>, FmuError>;
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmuError>;
    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), FmuError>;
    fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<(), FmuError>;
    fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<(), FmuError>;
    /// The log records in memory (the cap of [`LogOptions`] applies).
    fn log(&self) -> Vec<LogRecord>;
    fn log_counts(&self) -> LogCounts;

    /// Whether [`Driver::do_step_read`] saves round trips (an isolated instance), so callers
    /// use it instead of `do_step` and the gets.
    fn batches(&self) -> bool {
        false
    }

    /// `fmi2DoStep(t, h)` and, on fmi2OK / fmi2Warning, the values of `out` (the master's and
    /// `simulate`'s step then read): one request for an isolated instance.
    fn do_step_read(&mut self, t: f64, h: f64, out: ReadBack<'_>) -> Result<StepOutcome, FmuError> {
        let outcome = self.do_step(t, h)?;
        if outcome == StepOutcome::Ok {
            if !out.real_vrs.is_empty() {
                self.get_real_into(out.real_vrs, out.real)?;
            }
            if !out.int_vrs.is_empty() {
                self.get_integer_into(out.int_vrs, out.int)?;
            }
            if !out.bool_vrs.is_empty() {
                self.get_boolean_into(out.bool_vrs, out.boolean)?;
            }
        }
        Ok(outcome)
    }

    /// The value of the variable `name`, whatever its type.
    fn get_by_name(&mut self, name: &str) -> Result<Value, FmuError> {
        let (ty, vr) = self.vr_of(name)?;
        Ok(match ty {
            VarType::Real => {
                let mut v = [0.0];
                self.get_real_into(&[vr], &mut v)?;
                Value::Real(v[0])
            }
            VarType::Integer => {
                let mut v = [0];
                self.get_integer_into(&[vr], &mut v)?;
                Value::Integer(v[0])
            }
            VarType::Boolean => {
                let mut v = [false];
                self.get_boolean_into(&[vr], &mut v)?;
                Value::Boolean(v[0])
            }
            VarType::String => Value::String(self.get_string(&[vr])?.swap_remove(0)),
        })
    }
}

impl Driver for Instance {
    fn name(&self) -> &str {
        Instance::name(self)
    }
    fn model_name(&self) -> &str {
        Instance::model_name(self)
    }
    fn vr_of(&self, name: &str) -> Result<(VarType, u32), FmuError> {
        Instance::vr_of(self, name)
    }
    fn setup_experiment(
        &mut self,
        start: f64,
        stop: Option<f64>,
        tolerance: Option<f64>,
    ) -> Result<(), FmuError> {
        Instance::setup_experiment(self, start, stop, tolerance)
    }
    fn enter_initialization_mode(&mut self) -> Result<(), FmuError> {
        Instance::enter_initialization_mode(self)
    }
    fn exit_initialization_mode(&mut self) -> Result<(), FmuError> {
        Instance::exit_initialization_mode(self)
    }
    fn terminate(&mut self) -> Result<(), FmuError> {
        Instance::terminate(self)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<StepOutcome, FmuError> {
        Instance::do_step(self, t, h)
    }
    fn get_real_into(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        Instance::get_real_into(self, vrs, out)
    }
    fn get_integer_into(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), FmuError> {
        Instance::get_integer_into(self, vrs, out)
    }
    fn get_boolean_into(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), FmuError> {
        Instance::get_boolean_into(self, vrs, out)
    }
    fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>, FmuError> {
        Instance::get_string(self, vrs)
    }
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmuError> {
        Instance::set_real(self, vrs, values)
    }
    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), FmuError> {
        Instance::set_integer(self, vrs, values)
    }
    fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<(), FmuError> {
        Instance::set_boolean(self, vrs, values)
    }
    fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<(), FmuError> {
        Instance::set_string(self, vrs, values)
    }
    fn log(&self) -> Vec<LogRecord> {
        Instance::log(self)
    }
    fn log_counts(&self) -> LogCounts {
        Instance::log_counts(self)
    }
    fn get_by_name(&mut self, name: &str) -> Result<Value, FmuError> {
        Instance::get_by_name(self, name)
    }
}

/// An FMU opened in-process or in its own process.
#[derive(Clone, Debug)]
pub enum AnyFmu {
    Local(Fmu),
    Isolated(IsolatedFmu),
}

impl AnyFmu {
    /// [`Fmu::open`], or [`IsolatedFmu::open`] with `isolate`.
    pub fn open(
        path: &std::path::Path,
        isolate: Option<&IsolateOptions>,
    ) -> Result<AnyFmu, FmuError> {
        Ok(match isolate {
            None => AnyFmu::Local(Fmu::open(path)?),
            Some(o) => AnyFmu::Isolated(IsolatedFmu::open(path, o)?),
        })
    }

    pub fn model_description(&self) -> &ModelDescription {
        match self {
            AnyFmu::Local(f) => f.model_description(),
            AnyFmu::Isolated(f) => f.model_description(),
        }
    }

    pub fn model_name(&self) -> &str {
        match self {
            AnyFmu::Local(f) => f.model_name(),
            AnyFmu::Isolated(f) => f.model_name(),
        }
    }

    /// The `.fmu` file.
    pub fn path(&self) -> &std::path::Path {
        match self {
            AnyFmu::Local(f) => f.path(),
            AnyFmu::Isolated(f) => f.path(),
        }
    }

    /// What the loader worked around ([`Fmu::warnings`]).
    pub fn warnings(&self) -> &[String] {
        match self {
            AnyFmu::Local(f) => f.warnings(),
            AnyFmu::Isolated(f) => f.warnings(),
        }
    }

    /// The private folder the FMU was extracted into, removed when the FMU is dropped (e.g.
    /// for a Ctrl-C handler that exits without dropping it).
    pub fn folder(&self) -> &std::path::Path {
        match self {
            AnyFmu::Local(f) => f.extracted_dir(),
            AnyFmu::Isolated(f) => f.folder(),
        }
    }

    /// The in-process FMU, if it is one.
    pub fn local(&self) -> Option<&Fmu> {
        match self {
            AnyFmu::Local(f) => Some(f),
            AnyFmu::Isolated(_) => None,
        }
    }

    /// `fmi2Instantiate` (co-simulation), the log kept and written as `log` says.
    pub fn instantiate(
        &self,
        instance_name: &str,
        logging_on: bool,
        log: &LogOptions,
    ) -> Result<AnyInstance, FmuError> {
        Ok(match self {
            AnyFmu::Local(f) => {
                AnyInstance::Local(f.instantiate_logged(instance_name, logging_on, log)?)
            }
            AnyFmu::Isolated(f) => {
                AnyInstance::Isolated(f.instantiate(instance_name, logging_on, log)?)
            }
        })
    }
}

impl From<Fmu> for AnyFmu {
    fn from(f: Fmu) -> Self {
        AnyFmu::Local(f)
    }
}

/// An instance of an [`AnyFmu`].
#[derive(Debug)]
pub enum AnyInstance {
    Local(Instance),
    Isolated(IsolatedInstance),
}

macro_rules! each {
    ($self:ident, $i:ident => $e:expr) => {
        match $self {
            AnyInstance::Local($i) => $e,
            AnyInstance::Isolated($i) => $e,
        }
    };
}

impl Driver for AnyInstance {
    fn name(&self) -> &str {
        each!(self, i => Driver::name(i))
    }
    fn model_name(&self) -> &str {
        each!(self, i => Driver::model_name(i))
    }
    fn vr_of(&self, name: &str) -> Result<(VarType, u32), FmuError> {
        each!(self, i => Driver::vr_of(i, name))
    }
    fn setup_experiment(
        &mut self,
        start: f64,
        stop: Option<f64>,
        tolerance: Option<f64>,
    ) -> Result<(), FmuError> {
        each!(self, i => Driver::setup_experiment(i, start, stop, tolerance))
    }
    fn enter_initialization_mode(&mut self) -> Result<(), FmuError> {
        each!(self, i => Driver::enter_initialization_mode(i))
    }
    fn exit_initialization_mode(&mut self) -> Result<(), FmuError> {
        each!(self, i => Driver::exit_initialization_mode(i))
    }
    fn terminate(&mut self) -> Result<(), FmuError> {
        each!(self, i => Driver::terminate(i))
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<StepOutcome, FmuError> {
        each!(self, i => Driver::do_step(i, t, h))
    }
    fn get_real_into(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        each!(self, i => Driver::get_real_into(i, vrs, out))
    }
    fn get_integer_into(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), FmuError> {
        each!(self, i => Driver::get_integer_into(i, vrs, out))
    }
    fn get_boolean_into(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), FmuError> {
        each!(self, i => Driver::get_boolean_into(i, vrs, out))
    }
    fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>, FmuError> {
        each!(self, i => Driver::get_string(i, vrs))
    }
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmuError> {
        each!(self, i => Driver::set_real(i, vrs, values))
    }
    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), FmuError> {
        each!(self, i => Driver::set_integer(i, vrs, values))
    }
    fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<(), FmuError> {
        each!(self, i => Driver::set_boolean(i, vrs, values))
    }
    fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<(), FmuError> {
        each!(self, i => Driver::set_string(i, vrs, values))
    }
    fn log(&self) -> Vec<LogRecord> {
        each!(self, i => Driver::log(i))
    }
    fn log_counts(&self) -> LogCounts {
        each!(self, i => Driver::log_counts(i))
    }
    fn get_by_name(&mut self, name: &str) -> Result<Value, FmuError> {
        each!(self, i => Driver::get_by_name(i, name))
    }
    fn batches(&self) -> bool {
        each!(self, i => Driver::batches(i))
    }
    fn do_step_read(&mut self, t: f64, h: f64, out: ReadBack<'_>) -> Result<StepOutcome, FmuError> {
        each!(self, i => Driver::do_step_read(i, t, h, out))
    }
}
