//! One co-simulation FMU alone, the way `fmpy simulate` runs it (fmpy 0.3, `simulate_fmu` and
//! `simulateCS`), and the `info` text of an FMU (docs/fmi.md §15).
//!
//! - Start time: the option, else `DefaultExperiment/startTime`, else 0. Stop time: the option,
//!   else `stopTime`, else start + 1. Tolerance: `DefaultExperiment/tolerance` if given.
//! - Output interval (fmpy's `output_interval`, the time between recorded rows, which for a
//!   co-simulation FMU fmpy also uses as the communication step): the option, else the step size
//!   if one is given, else `DefaultExperiment/stepSize` doubled while it gives more than 1000
//!   rows, else fmpy's `auto_interval(stop - start)`.
//! - Step size (the communication step; fmpy has no such option for co-simulation, its
//!   `--step-size` concerns Model Exchange solvers): the option, else the output interval. The
//!   output interval must be a whole multiple of it; the FMU then makes that many steps per row.
//!   With the output interval alone (or the step size alone) the run is exactly fmpy's.
//! - `fmi2Instantiate` (instance name = model identifier), `fmi2SetupExperiment(tolerance,
//!   start, stop)`, the start values settable in the instantiated state (inputs, non-constant
//!   variables with initial exact or approx), `fmi2EnterInitializationMode`, the remaining ones
//!   (tunable non-parameters, initial exact), the input signals at the start time,
//!   `fmi2ExitInitializationMode`. Values are applied in `ModelVariables` order; a value that
//!   cannot be set at all is an error (fmpy with `validate=True`).
//! - Input signals (fmpy's `input`, `--input-file`; [`crate::input`]): set before every step at
//!   its start time; an FMU that can handle a variable communication step also gets a step that
//!   ends at each input event (a repeated time, a change of a discrete signal), and a row there.
//! - Rows: one at the start time after initialization, then one at each output point
//!   `start + (n+1) interval` (and at input events); the last step ends at the stop time
//!   (within fmpy's `isclose`); an FMU that cannot handle a variable step gets no shorter last
//!   step. On fmi2Discard, a final row at the last successful time, then stop (as fmpy).
//! - Recorded: the output variables asked for, else the outputs (else the first 5 states, else
//!   the first 5 variables); Real then Integer/Enumeration then Boolean, `ModelVariables` order
//!   within each, whatever the order asked. Strings are not recorded. CSV: `"time","name",...`,
//!   values as numpy prints them.
//! - Errors in the options (an unknown variable, a value that does not fit, an interval that does
//!   not fit, an input table that does not fit the FMU) are found before the FMU is instantiated
//!   ([`SimulateError::Config`], [`SimulateError::Input`]): nothing runs and there are no rows.

use std::fmt::Write as _;

use model_description::{Causality, ModelDescription, ScalarVariable, VarType, VariableKind};

use crate::fmu::{Fmu, FmuError, LogCounts, StepOutcome, Value};
use crate::input::{BoundInput, InputError, InputTable, isclose};
use crate::isolate::{AnyFmu, AnyInstance, Driver, ReadBack};
use crate::master::{
    MasterError, Phase, Progress, Recording, set_values, settable_phase, typed_value,
};
use crate::system::{Literal, MAX_STEPS};
use crate::table::{ColumnKind, Table};

#[derive(Clone, Debug, Default)]
pub struct SimulateOptions {
    pub start: Option<f64>,
    pub stop: Option<f64>,
    /// The communication step (s); default: the output interval.
    pub step: Option<f64>,
    /// The time between recorded rows (s), fmpy's `output_interval`; default: `step` if given,
    /// else fmpy's default (see the module docs).
    pub output_interval: Option<f64>,
    pub start_values: Vec<(String, Literal)>,
    /// The variables to record (fmpy's `output`); empty: fmpy's default choice.
    pub output_variables: Vec<String>,
    /// The input signals (fmpy's `input`), e.g. [`InputTable::read_csv`].
    pub input: Option<InputTable>,
}

/// How the simulation ended.
#[derive(Clone, Debug, PartialEq)]
pub enum SimEnd {
    Completed,
    /// fmi2Discard from `fmi2DoStep(at, h)`: stopped at `last_successful_time`.
    Discarded {
        at: f64,
        last_successful_time: f64,
        terminated: bool,
    },
}

#[derive(Debug)]
pub struct Simulation {
    pub table: Table,
    pub start: f64,
    pub stop: f64,
    /// The communication step (s).
    pub step: f64,
    /// The output interval (s).
    pub output_interval: f64,
    pub end: SimEnd,
    /// The FMU's inputs the input table had no column for: they kept their start values (fmpy
    /// warns about each).
    pub missing_inputs: Vec<String>,
    /// What became of the instance's log records.
    pub log: LogCounts,
}

/// Why a simulation did not complete.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    /// The options do not fit the FMU (unknown variable, value of the wrong type, interval):
    /// found before the FMU was instantiated, so nothing ran.
    #[error(transparent)]
    Config(Box<MasterError>),
    /// The input table does not fit the FMU: found before the FMU was instantiated.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The FMU failed; `table` holds the rows recorded before (none if it failed before the first
    /// row, in instantiation or initialization).
    #[error("{error}")]
    Run {
        error: Box<MasterError>,
        table: Table,
        /// What became of the instance's log records (zero if it was not instantiated).
        log: LogCounts,
    },
}

impl SimulateError {
    /// The rows recorded before the failure (none for a configuration error).
    pub fn rows(&self) -> Option<&Table> {
        match self {
            SimulateError::Run { table, .. } if !table.rows.is_empty() => Some(table),
            _ => None,
        }
    }
}

/// fmpy's `auto_interval`: a round interval giving 500 to 1000 steps.
pub fn auto_interval(t: f64) -> f64 {
    let mut h = 10f64.powf(t.log10().round() - 3.0);
    let n = t / h;
    if n >= 2500.0 {
        h *= 5.0;
    } else if n >= 2000.0 {
        h *= 4.0;
    } else if n >= 1000.0 {
        h *= 2.0;
    } else if n <= 200.0 {
        h /= 5.0;
    } else if n <= 250.0 {
        h /= 4.0;
    } else if n <= 500.0 {
        h /= 2.0;
    }
    h
}

/// The variables fmpy records by default.
fn recorded(md: &ModelDescription) -> Vec<&ScalarVariable> {
    let outputs: Vec<&ScalarVariable> = md.outputs().collect();
    if !outputs.is_empty() {
        return outputs;
    }
    let states: Vec<&ScalarVariable> = md
        .model_structure
        .derivatives
        .iter()
        .filter_map(|u| md.variable_at(u.index))
        .filter_map(|d| d.real_attrs().and_then(|a| a.derivative))
        .filter_map(|i| md.variable_at(i))
        .take(5)
        .collect();
    if !states.is_empty() {
        return states;
    }
    md.model_variables.iter().take(5).collect()
}

struct Recorder {
    real: Vec<u32>,
    int: Vec<u32>,
    boolean: Vec<u32>,
    buf_r: Vec<f64>,
    buf_i: Vec<i32>,
    buf_b: Vec<bool>,
    /// The row being recorded (reused).
    row: Vec<f64>,
}

impl Recorder {
    /// Records `vars` (any order; they are recorded as fmpy's `Recorder` orders them).
    fn new(vars: &[&ScalarVariable]) -> (Recorder, Table) {
        let vars: Vec<&&ScalarVariable> = vars.iter().filter(|v| v.name != "time").collect();
        let mut names = vec!["time".to_string()];
        let mut kinds = vec![ColumnKind::Real];
        let mut rec = Recorder {
            real: Vec::new(),
            int: Vec::new(),
            boolean: Vec::new(),
            buf_r: Vec::new(),
            buf_i: Vec::new(),
            buf_b: Vec::new(),
            row: Vec::new(),
        };
        for (ty, kind) in [
            (VarType::Real, ColumnKind::Real),
            (VarType::Integer, ColumnKind::Integer),
            (VarType::Boolean, ColumnKind::Boolean),
        ] {
            for v in vars.iter().filter(|v| v.var_type() == ty) {
                names.push(v.name.clone());
                kinds.push(kind);
                match ty {
                    VarType::Real => rec.real.push(v.value_reference),
                    VarType::Integer => rec.int.push(v.value_reference),
                    _ => rec.boolean.push(v.value_reference),
                }
            }
        }
        rec.buf_r = vec![0.0; rec.real.len()];
        rec.buf_i = vec![0; rec.int.len()];
        rec.buf_b = vec![false; rec.boolean.len()];
        rec.row = Vec::with_capacity(names.len());
        (rec, Table::with_kinds(names, kinds))
    }

    fn sample<D: Driver + ?Sized>(
        &mut self,
        inst: &mut D,
        t: f64,
        table: &mut Table,
        rec: &Recording,
    ) -> Result<(), FmuError> {
        if !self.real.is_empty() {
            inst.get_real_into(&self.real, &mut self.buf_r)?;
        }
        if !self.int.is_empty() {
            inst.get_integer_into(&self.int, &mut self.buf_i)?;
        }
        if !self.boolean.is_empty() {
            inst.get_boolean_into(&self.boolean, &mut self.buf_b)?;
        }
        self.push(t, table, rec);
        Ok(())
    }

    /// `fmi2DoStep` and the values of a row in one request (an isolated FMU).
    fn step_sample<D: Driver + ?Sized>(
        &mut self,
        inst: &mut D,
        t: f64,
        h: f64,
    ) -> Result<StepOutcome, FmuError> {
        let out = ReadBack {
            real_vrs: &self.real,
            real: &mut self.buf_r,
            int_vrs: &self.int,
            int: &mut self.buf_i,
            bool_vrs: &self.boolean,
            boolean: &mut self.buf_b,
        };
        inst.do_step_read(t, h, out)
    }

    /// The row of the values last read, assembled in the one buffer `row`.
    fn push(&mut self, t: f64, table: &mut Table, rec: &Recording) {
        let row = &mut self.row;
        row.clear();
        row.push(t);
        row.extend(&self.buf_r);
        row.extend(self.buf_i.iter().map(|v| f64::from(*v)));
        row.extend(self.buf_b.iter().map(|b| if *b { 1.0 } else { 0.0 }));
        rec.row_slice(table, row);
    }
}

/// The recorded variables: `names` in `ModelVariables` order (fmpy's `Recorder`), or fmpy's
/// default choice when `names` is empty.
fn recorded_variables<'a>(
    md: &'a ModelDescription,
    names: &[String],
) -> Result<Vec<&'a ScalarVariable>, MasterError> {
    if names.is_empty() {
        return Ok(recorded(md));
    }
    let model = &md.model_name;
    for n in names.iter().filter(|n| *n != "time") {
        let v = md.variable(n).ok_or_else(|| MasterError::Value {
            var: format!("{model}.{n}"),
            why: "no such variable to record".into(),
        })?;
        if v.var_type() == VarType::String {
            return Err(MasterError::Value {
                var: format!("{model}.{n}"),
                why: "a String variable is not recorded (Real, Integer, Enumeration and Boolean \
                      are, as by fmpy)"
                    .into(),
            });
        }
    }
    Ok(md
        .model_variables
        .iter()
        .filter(|v| names.contains(&v.name))
        .collect())
}

/// The start values typed, in `ModelVariables` order (fmpy's `apply_start_values`).
fn typed_start_values(
    md: &ModelDescription,
    start_values: &[(String, Literal)],
) -> Result<Vec<(u32, Value, Phase)>, MasterError> {
    let name = &md.model_name;
    for (n, _) in start_values {
        if md.variable(n).is_none() {
            return Err(MasterError::Value {
                var: format!("{name}.{n}"),
                why: "no such variable".into(),
            });
        }
    }
    let mut typed = Vec::new();
    for v in &md.model_variables {
        let Some((_, lit)) = start_values.iter().rev().find(|(n, _)| *n == v.name) else {
            continue;
        };
        let var = format!("{name}.{}", v.name);
        let value = typed_value(md, v, lit).map_err(|why| MasterError::Value {
            var: var.clone(),
            why,
        })?;
        let phase = settable_phase(v).ok_or_else(|| MasterError::Value {
            var,
            why: format!(
                "the start value cannot be set: {} {} variable",
                v.causality,
                v.effective_variability()
            ),
        })?;
        typed.push((v.value_reference, value, phase));
    }
    Ok(typed)
}

/// The communication step, the output interval and the steps per output interval.
fn intervals(
    opts: &SimulateOptions,
    md: &ModelDescription,
    start: f64,
    stop: f64,
) -> Result<(f64, f64, usize), MasterError> {
    let bad = |why: String| MasterError::Value {
        var: "experiment".into(),
        why,
    };
    let positive = |what: &str, h: f64| {
        if h.is_finite() && h > 0.0 {
            Ok(h)
        } else {
            Err(bad(format!("{what} {h} s must be > 0")))
        }
    };
    let step = opts.step.map(|h| positive("step size", h)).transpose()?;
    let output = opts
        .output_interval
        .map(|h| positive("output interval", h))
        .transpose()?;
    let exp = md.default_experiment.clone().unwrap_or_default();
    let output = match (output, step, exp.step_size) {
        (Some(h), _, _) | (None, Some(h), _) => h,
        (None, None, Some(mut h)) => {
            while h > 0.0 && (stop - start) / h > 1000.0 {
                h *= 2.0;
            }
            positive("DefaultExperiment stepSize", h)?
        }
        (None, None, None) => positive("output interval", auto_interval(stop - start))?,
    };
    let step = step.unwrap_or(output);
    let n = (stop - start) / step;
    if n.is_nan() || n > MAX_STEPS as f64 {
        return Err(bad(format!(
            "{n:e} communication steps from {start} s to {stop} s by {step} s: more than the limit of {MAX_STEPS} (docs/fmi.md, \"Importer limits\")"
        )));
    }
    let k = (output / step).round();
    if !(k >= 1.0 && isclose(k * step, output)) {
        return Err(bad(format!(
            "output interval {output} s is not a whole multiple of the step size {step} s"
        )));
    }
    Ok((step, output, k as usize))
}

/// Simulates `fmu` alone (see the module docs).
pub fn simulate(
    fmu: &Fmu,
    opts: &SimulateOptions,
    progress: Option<Progress>,
) -> Result<Simulation, SimulateError> {
    simulate_with(
        &AnyFmu::Local(fmu.clone()),
        opts,
        progress,
        &Recording::default(),
    )
}

/// [`simulate`] of an in-process or isolated FMU, every row also to `rec.sink` as it is
/// recorded, the log kept and written as `rec.log` says.
pub fn simulate_with(
    fmu: &AnyFmu,
    opts: &SimulateOptions,
    progress: Option<Progress>,
    rec: &Recording,
) -> Result<Simulation, SimulateError> {
    let md = fmu.model_description();
    let name = md.model_name.clone();
    let config = |e: MasterError| SimulateError::Config(Box::new(e));
    let exp = md.default_experiment.clone().unwrap_or_default();
    let start = opts.start.or(exp.start_time).unwrap_or(0.0);
    let stop = opts.stop.or(exp.stop_time).unwrap_or(start + 1.0);
    if !(start.is_finite() && stop.is_finite()) || stop < start {
        return Err(config(MasterError::Value {
            var: "experiment".into(),
            why: format!("stop time {stop} s is before start time {start} s"),
        }));
    }
    let (step, output_interval, substeps) = intervals(opts, md, start, stop).map_err(config)?;
    let vars = recorded_variables(md, &opts.output_variables).map_err(config)?;
    let typed = typed_start_values(md, &opts.start_values).map_err(config)?;
    let mut input = opts
        .input
        .as_ref()
        .map(|t| BoundInput::bind(t, md))
        .transpose()?;
    let variable_step = md
        .co_simulation
        .as_ref()
        .is_some_and(|c| c.can_handle_variable_communication_step_size);
    let id = md
        .co_simulation
        .as_ref()
        .map_or(name.clone(), |c| c.model_identifier.clone());

    let (mut recorder, mut table) = Recorder::new(&vars);
    if let Some(s) = rec.sink {
        s.begin(&table.names, &table.kinds);
    }
    let fail = |e: FmuError, table: Table, log: LogCounts| SimulateError::Run {
        error: Box::new(MasterError::Fmu {
            unit: name.clone(),
            source: Box::new(e),
        }),
        table,
        log,
    };
    let init = |input: &mut Option<BoundInput>| -> Result<AnyInstance, FmuError> {
        let mut inst = fmu.instantiate(&id, false, &rec.log)?;
        inst.setup_experiment(start, Some(stop), exp.tolerance)?;
        set_values(&mut inst, &typed, Phase::Instantiated)?;
        inst.enter_initialization_mode()?;
        set_values(&mut inst, &typed, Phase::Initialization)?;
        if let Some(input) = input {
            input.apply(&mut inst, start, false)?;
        }
        inst.exit_initialization_mode()?;
        Ok(inst)
    };
    let mut inst = match init(&mut input) {
        Ok(inst) => inst,
        Err(e) => return Err(fail(e, table, LogCounts::default())),
    };
    if let Err(e) = recorder.sample(&mut inst, start, &mut table, rec) {
        return Err(fail(e, table, inst.log_counts()));
    }
    let total = ((stop - start) / output_interval).round().max(1.0) as usize;
    let mut time = start;
    // Output intervals done, and steps done within the current one.
    let (mut n_out, mut j) = (0usize, 0usize);
    let mut end = SimEnd::Completed;
    loop {
        if time > stop || isclose(time, stop) {
            break;
        }
        // The output points exactly as fmpy computes them; steps between them by the step size.
        let next_regular = if j + 1 == substeps {
            start + (n_out + 1) as f64 * output_interval
        } else {
            start + n_out as f64 * output_interval + (j + 1) as f64 * step
        };
        let mut next = next_regular;
        if let Some(input) = &input {
            let event = input.next_event(time);
            if variable_step && next > event && !isclose(next, event) {
                next = event;
            }
        }
        if next > stop && !isclose(next, stop) {
            if variable_step {
                next = stop;
            } else {
                break;
            }
        }
        if let Some(input) = &mut input
            && let Err(e) = input.apply(&mut inst, time, true)
        {
            return Err(fail(e, table, inst.log_counts()));
        }
        // Whether a row follows this step if it succeeds (as decided below): an isolated FMU
        // then steps and reads in one request.
        let row_follows = {
            let regular = isclose(next, next_regular);
            let j = if regular { (j + 1) % substeps } else { j };
            !regular || j == 0 || next > stop || isclose(next, stop)
        };
        let fetched = row_follows && inst.batches();
        let outcome = if fetched {
            recorder.step_sample(&mut inst, time, next - time)
        } else {
            inst.do_step(time, next - time)
        };
        match outcome {
            Ok(StepOutcome::Ok) => time = next,
            Ok(StepOutcome::Discard {
                terminated,
                last_successful_time,
            }) => {
                end = SimEnd::Discarded {
                    at: time,
                    last_successful_time,
                    terminated,
                };
                if let Err(e) = recorder.sample(&mut inst, last_successful_time, &mut table, rec) {
                    return Err(fail(e, table, inst.log_counts()));
                }
                break;
            }
            Err(e) => return Err(fail(e, table, inst.log_counts())),
        }
        let regular = isclose(time, next_regular);
        if regular {
            j += 1;
            if j == substeps {
                (n_out, j) = (n_out + 1, 0);
            }
        }
        if !regular || j == 0 || time > stop || isclose(time, stop) {
            if fetched {
                recorder.push(time, &mut table, rec);
            } else if let Err(e) = recorder.sample(&mut inst, time, &mut table, rec) {
                return Err(fail(e, table, inst.log_counts()));
            }
        }
        if let Some(p) = progress {
            p(n_out.min(total), total);
        }
    }
    if let Err(e) = inst.terminate() {
        return Err(fail(e, table, inst.log_counts()));
    }
    Ok(Simulation {
        table,
        start,
        stop,
        step,
        output_interval,
        end,
        missing_inputs: input.map(|i| i.missing).unwrap_or_default(),
        log: inst.log_counts(),
    })
}

fn start_text(md: &ModelDescription, v: &ScalarVariable) -> String {
    match &v.kind {
        VariableKind::Real(a) => a.start.map(|x| format!("{x}")).unwrap_or_default(),
        VariableKind::Integer(a) => a.start.map(|x| x.to_string()).unwrap_or_default(),
        VariableKind::Enumeration(a) => a
            .start
            .map(|x| {
                let item = md
                    .simple_type(&a.declared_type)
                    .and_then(|t| match &t.kind {
                        model_description::SimpleTypeKind::Enumeration { items, .. } => {
                            items.iter().find(|i| i.value == x).map(|i| i.name.clone())
                        }
                        _ => None,
                    });
                match item {
                    Some(n) => format!("{x} ({n})"),
                    None => x.to_string(),
                }
            })
            .unwrap_or_default(),
        VariableKind::Boolean { start } => start.map(|b| b.to_string()).unwrap_or_default(),
        VariableKind::String { start } => {
            start.as_ref().map(|s| format!("{s:?}")).unwrap_or_default()
        }
    }
}

fn opt<T: std::fmt::Display>(v: &Option<T>) -> String {
    v.as_ref()
        .map_or_else(|| "-".to_string(), |x| x.to_string())
}

/// The `harness info` text: model, capabilities, default experiment and every variable.
/// Longest cell of a padded column of `harness info`'s variable table (characters).
pub const INFO_CELL: usize = 64;
/// Longest description cell of `harness info` (characters).
pub const INFO_TEXT: usize = 1024;

/// `c` cut to at most `max` characters, the cut marked with `...`.
fn truncate_cell(c: &str, max: usize) -> String {
    if c.chars().count() <= max {
        return c.to_string();
    }
    let mut t: String = c.chars().take(max.saturating_sub(3)).collect();
    t.push_str("...");
    t
}

pub fn info_text(fmu: &Fmu) -> String {
    let md = fmu.model_description();
    let mut s = String::new();
    let _ = writeln!(s, "Model Info\n");
    let _ = writeln!(s, "  FMI Version        {}", md.fmi_version);
    let _ = writeln!(
        s,
        "  FMI Type           {}",
        match (&md.co_simulation, &md.model_exchange) {
            (Some(_), Some(_)) => "Co-Simulation, Model Exchange",
            (Some(_), None) => "Co-Simulation",
            (None, Some(_)) => "Model Exchange",
            (None, None) => "-",
        }
    );
    let _ = writeln!(s, "  Model Name         {}", md.model_name);
    let _ = writeln!(s, "  Description        {}", opt(&md.description));
    let _ = writeln!(s, "  GUID               {}", md.guid);
    let mut platforms: Vec<String> = std::fs::read_dir(fmu.extracted_dir().join("binaries"))
        .map(|rd| {
            rd.flatten()
                .filter(|e| e.path().is_dir())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    platforms.sort();
    let _ = writeln!(s, "  Platforms          {}", platforms.join(", "));
    let _ = writeln!(s, "  Version            {}", opt(&md.version));
    let _ = writeln!(s, "  Author             {}", opt(&md.author));
    let _ = writeln!(s, "  Generation Tool    {}", opt(&md.generation_tool));
    let _ = writeln!(
        s,
        "  Generation Date    {}",
        opt(&md.generation_date_and_time)
    );
    let _ = writeln!(s, "  Variables          {}", md.model_variables.len());
    if let Some(cs) = &md.co_simulation {
        let _ = writeln!(s, "\nCo-Simulation\n");
        let _ = writeln!(
            s,
            "  modelIdentifier                         {}",
            cs.model_identifier
        );
        let flags = [
            ("needsExecutionTool", cs.needs_execution_tool),
            (
                "canHandleVariableCommunicationStepSize",
                cs.can_handle_variable_communication_step_size,
            ),
            ("canInterpolateInputs", cs.can_interpolate_inputs),
            ("canRunAsynchronuously", cs.can_run_asynchronuously),
            (
                "canBeInstantiatedOnlyOncePerProcess",
                cs.can_be_instantiated_only_once_per_process,
            ),
            (
                "canNotUseMemoryManagementFunctions",
                cs.can_not_use_memory_management_functions,
            ),
            ("canGetAndSetFMUstate", cs.can_get_and_set_fmu_state),
            ("canSerializeFMUstate", cs.can_serialize_fmu_state),
            (
                "providesDirectionalDerivative",
                cs.provides_directional_derivative,
            ),
        ];
        for (n, v) in flags {
            let _ = writeln!(s, "  {n:<39} {v}");
        }
        let _ = writeln!(
            s,
            "  {:<39} {}",
            "maxOutputDerivativeOrder", cs.max_output_derivative_order
        );
    }
    let _ = writeln!(s, "\nDefault Experiment\n");
    match &md.default_experiment {
        Some(e) => {
            let _ = writeln!(s, "  Start Time         {}", opt(&e.start_time));
            let _ = writeln!(s, "  Stop Time          {}", opt(&e.stop_time));
            let _ = writeln!(s, "  Tolerance          {}", opt(&e.tolerance));
            let _ = writeln!(s, "  Step Size          {}", opt(&e.step_size));
        }
        None => {
            let _ = writeln!(s, "  (none)");
        }
    }
    let _ = writeln!(s, "\nVariables\n");
    let rows: Vec<[String; 7]> = md
        .model_variables
        .iter()
        .map(|v| {
            let ty = match &v.kind {
                VariableKind::Enumeration(e) => format!("Enumeration {}", e.declared_type),
                k => k.type_name().to_string(),
            };
            [
                v.name.clone(),
                v.causality.to_string(),
                v.effective_variability().to_string(),
                ty,
                start_text(md, v),
                md.unit_of(v).unwrap_or("").to_string(),
                v.description.clone().unwrap_or_default(),
            ]
        })
        .map(|mut r: [String; 7]| {
            // A hostile modelDescription may have cells of any length: the padded columns are
            // cut at INFO_CELL characters, the last one at INFO_TEXT (docs/fmi.md, "Importer
            // limits"); width arguments of `format!` stay far below their u16 limit.
            for (i, c) in r.iter_mut().enumerate() {
                let max = if i == 6 { INFO_TEXT } else { INFO_CELL };
                *c = truncate_cell(c, max);
            }
            r
        })
        .collect();
    let head = [
        "Name",
        "Causality",
        "Variability",
        "Type",
        "Start",
        "Unit",
        "Description",
    ];
    let mut w = head.map(str::len);
    for r in &rows {
        for (i, c) in r.iter().enumerate() {
            w[i] = w[i].max(c.chars().count());
        }
    }
    let fmt_row = |cells: &[&str]| {
        let mut line = String::from(" ");
        for (i, c) in cells.iter().enumerate() {
            if i + 1 == cells.len() {
                line.push_str(&format!(" {c}"));
            } else {
                line.push_str(&format!(" {c:<width$}", width = w[i]));
            }
        }
        line.trim_end().to_string()
    };
    let _ = writeln!(s, "{}", fmt_row(&head));
    for r in &rows {
        let cells: Vec<&str> = r.iter().map(String::as_str).collect();
        let _ = writeln!(s, "{}", fmt_row(&cells));
    }
    let inputs = md
        .model_variables
        .iter()
        .filter(|v| v.causality == Causality::Input)
        .count();
    let outputs = md.outputs().count();
    let _ = writeln!(s, "\n  {inputs} inputs, {outputs} outputs");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_interval_like_fmpy() {
        // fmpy.util.auto_interval(1) = 0.002, (10) = 0.02, (2) = 0.002 * 2 ... checked by hand:
        assert!((auto_interval(1.0) - 0.002).abs() < 1e-15);
        assert!((auto_interval(10.0) - 0.02).abs() < 1e-15);
        assert!((auto_interval(3.0) - 0.005).abs() < 1e-15);
    }

    #[test]
    fn isclose_is_relative() {
        assert!(isclose(2.950000000003, 2.95));
        assert!(!isclose(2.951, 2.95));
    }
}
