//! One co-simulation FMU alone, the way `fmpy simulate` runs it (fmpy 0.3, `simulate_fmu` and
//! `simulateCS`), and the `info` text of an FMU.
//!
//! - Start time: the option, else `DefaultExperiment/startTime`, else 0. Stop time: the option,
//!   else `stopTime`, else start + 1. Tolerance: `DefaultExperiment/tolerance` if given.
//! - Communication step (fmpy's `output_interval`; fmpy's own `--step-size` only concerns
//!   Model Exchange solvers, so here `--step-size` sets this interval): the option, else
//!   `DefaultExperiment/stepSize` doubled while it gives more than 1000 steps, else fmpy's
//!   `auto_interval(stop - start)`.
//! - `fmi2Instantiate` (instance name = model identifier), `fmi2SetupExperiment(tolerance,
//!   start, stop)`, the start values settable in the instantiated state (inputs, non-constant
//!   variables with initial exact or approx), `fmi2EnterInitializationMode`, the remaining ones
//!   (tunable non-parameters, initial exact), `fmi2ExitInitializationMode`. Values are applied in
//!   `ModelVariables` order; a value that cannot be set at all is an error (fmpy with
//!   `validate=True`).
//! - Rows: one at the start time after initialization, then one after each step at
//!   `start + (n+1) interval`; the last step ends at the stop time (within fmpy's `isclose`); an
//!   FMU that cannot handle a variable step gets no shorter last step. On fmi2Discard with
//!   fmi2Terminated, a final row at the last successful time, then stop (as fmpy).
//! - Recorded: the outputs (else the first 5 states, else the first 5 variables), Real then
//!   Integer/Enumeration then Boolean, `ModelVariables` order within each; Strings are not
//!   recorded. CSV: `"time","name",...`, values as numpy prints them.

use std::fmt::Write as _;

use model_description::{Causality, ModelDescription, ScalarVariable, VarType, VariableKind};

use crate::fmu::{Fmu, FmuError, Instance, StepOutcome, Value};
use crate::master::{MasterError, Phase, Progress, set_values, settable_phase, typed_value};
use crate::system::Literal;
use crate::table::{ColumnKind, Table};

#[derive(Clone, Debug, Default)]
pub struct SimulateOptions {
    pub start: Option<f64>,
    pub stop: Option<f64>,
    /// The communication step / output interval (s).
    pub interval: Option<f64>,
    pub start_values: Vec<(String, Literal)>,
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
    pub interval: f64,
    pub end: SimEnd,
}

/// A simulation that failed; `table` holds the rows recorded before the error.
#[derive(Debug)]
pub struct SimFailure {
    pub error: Box<MasterError>,
    pub table: Table,
}

impl std::fmt::Display for SimFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.error.fmt(f)
    }
}

impl std::error::Error for SimFailure {}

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

/// Python's `math.isclose` with its defaults (relative 1e-9, absolute 0).
fn isclose(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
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
}

impl Recorder {
    fn new(md: &ModelDescription) -> (Recorder, Table) {
        let vars: Vec<&ScalarVariable> = recorded(md)
            .into_iter()
            .filter(|v| v.name != "time")
            .collect();
        let mut names = vec!["time".to_string()];
        let mut kinds = vec![ColumnKind::Real];
        let mut rec = Recorder {
            real: Vec::new(),
            int: Vec::new(),
            boolean: Vec::new(),
            buf_r: Vec::new(),
            buf_i: Vec::new(),
            buf_b: Vec::new(),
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
        (rec, Table::with_kinds(names, kinds))
    }

    fn sample(&mut self, inst: &mut Instance, t: f64, table: &mut Table) -> Result<(), FmuError> {
        if !self.real.is_empty() {
            inst.get_real_into(&self.real, &mut self.buf_r)?;
        }
        if !self.int.is_empty() {
            inst.get_integer_into(&self.int, &mut self.buf_i)?;
        }
        if !self.boolean.is_empty() {
            inst.get_boolean_into(&self.boolean, &mut self.buf_b)?;
        }
        let mut row = Vec::with_capacity(table.names.len());
        row.push(t);
        row.extend(&self.buf_r);
        row.extend(self.buf_i.iter().map(|v| f64::from(*v)));
        row.extend(self.buf_b.iter().map(|b| if *b { 1.0 } else { 0.0 }));
        table.rows.push(row);
        Ok(())
    }
}

/// Simulates `fmu` alone (see the module docs).
pub fn simulate(
    fmu: &Fmu,
    opts: &SimulateOptions,
    progress: Option<Progress>,
) -> Result<Simulation, SimFailure> {
    let md = fmu.model_description();
    let name = md.model_name.clone();
    let (mut rec, mut table) = Recorder::new(md);
    let fail = |error: MasterError, table: Table| SimFailure {
        error: Box::new(error),
        table,
    };
    let fmu_err = |e: FmuError| MasterError::Fmu {
        unit: name.clone(),
        source: Box::new(e),
    };
    let exp = md.default_experiment.clone().unwrap_or_default();
    let start = opts.start.or(exp.start_time).unwrap_or(0.0);
    let stop = opts.stop.or(exp.stop_time).unwrap_or(start + 1.0);
    let bad = |why: String| MasterError::Value {
        var: "experiment".into(),
        why,
    };
    if !(start.is_finite() && stop.is_finite()) || stop < start {
        return Err(fail(
            bad(format!("stop time {stop} s is before start time {start} s")),
            table,
        ));
    }
    let interval = match (opts.interval, exp.step_size) {
        (Some(h), _) => h,
        (None, Some(mut h)) => {
            while h > 0.0 && (stop - start) / h > 1000.0 {
                h *= 2.0;
            }
            h
        }
        (None, None) => auto_interval(stop - start),
    };
    if !(interval.is_finite() && interval > 0.0) {
        return Err(fail(
            bad(format!("step size {interval} s must be > 0")),
            table,
        ));
    }
    let variable_step = md
        .co_simulation
        .as_ref()
        .is_some_and(|c| c.can_handle_variable_communication_step_size);

    // Start values, typed, in ModelVariables order (fmpy's apply_start_values).
    let mut typed: Vec<(u32, Value, Phase)> = Vec::new();
    for (n, _) in &opts.start_values {
        if md.variable(n).is_none() {
            return Err(fail(
                MasterError::Value {
                    var: format!("{name}.{n}"),
                    why: "no such variable".into(),
                },
                table,
            ));
        }
    }
    for v in &md.model_variables {
        let Some((_, lit)) = opts.start_values.iter().rev().find(|(n, _)| *n == v.name) else {
            continue;
        };
        let var = format!("{name}.{}", v.name);
        let value = typed_value(md, v, lit)
            .map_err(|why| MasterError::Value {
                var: var.clone(),
                why,
            })
            .map_err(|e| SimFailure {
                error: Box::new(e),
                table: table.clone(),
            })?;
        let phase = settable_phase(v).ok_or_else(|| SimFailure {
            error: Box::new(MasterError::Value {
                var,
                why: format!(
                    "the start value cannot be set: {} {} variable",
                    v.causality,
                    v.effective_variability()
                ),
            }),
            table: table.clone(),
        })?;
        typed.push((v.value_reference, value, phase));
    }
    let id = md
        .co_simulation
        .as_ref()
        .map_or(name.clone(), |c| c.model_identifier.clone());
    let init = || -> Result<Instance, FmuError> {
        let mut inst = fmu.instantiate(&id, false)?;
        inst.setup_experiment(start, Some(stop), exp.tolerance)?;
        set_values(&mut inst, &typed, Phase::Instantiated)?;
        inst.enter_initialization_mode()?;
        set_values(&mut inst, &typed, Phase::Initialization)?;
        inst.exit_initialization_mode()?;
        Ok(inst)
    };
    let mut inst = init().map_err(|e| fail(fmu_err(e), Table::clone(&table)))?;
    if let Err(e) = rec.sample(&mut inst, start, &mut table) {
        return Err(fail(fmu_err(e), table));
    }
    let total = ((stop - start) / interval).round().max(1.0) as usize;
    let mut time = start;
    let mut n_steps = 0usize;
    let mut end = SimEnd::Completed;
    loop {
        if time > stop || isclose(time, stop) {
            break;
        }
        let next_regular = start + (n_steps + 1) as f64 * interval;
        let mut next = next_regular;
        if next > stop && !isclose(next, stop) {
            if variable_step {
                next = stop;
            } else {
                break;
            }
        }
        let h = next - time;
        match inst.do_step(time, h) {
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
                if let Err(e) = rec.sample(&mut inst, last_successful_time, &mut table) {
                    return Err(fail(fmu_err(e), table));
                }
                break;
            }
            Err(e) => return Err(fail(fmu_err(e), table)),
        }
        if let Err(e) = rec.sample(&mut inst, time, &mut table) {
            return Err(fail(fmu_err(e), table));
        }
        if isclose(time, next_regular) {
            n_steps += 1;
        }
        if let Some(p) = progress {
            p(n_steps.min(total), total);
        }
    }
    if let Err(e) = inst.terminate() {
        return Err(fail(fmu_err(e), table));
    }
    Ok(Simulation {
        table,
        start,
        stop,
        interval,
        end,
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
