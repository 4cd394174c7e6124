//! The fixed-step co-simulation master: couples the FMUs of a [`System`] through the FMI 2.0 C
//! API (docs/fmi.md §16), Gauss-Seidel (default) or Jacobi.
//!
//! # Algorithm
//! The grid is `t_k = start + k h` (by multiplication, so no drift), `k = 0..N-1`, `N` steps.
//! Before the loop every FMU is instantiated, set up (`fmi2SetupExperiment(start, stop)`), given its
//! parameter/start values the way fmpy applies them (those settable in the instantiated state
//! before `fmi2EnterInitializationMode`, the rest inside initialization mode) and initialized;
//! then its outputs are read. A start-value binding `a.v -> b.p` ([`System::bindings`]) gives
//! `b` the value of `a.v` read after `a`'s initialization, applied after `b`'s own values.
//! No values are exchanged during initialization: the first sweep
//! sets every connected input before the first step.
//!
//! - Gauss-Seidel, in system order: for each FMU, set its connected inputs from the latest
//!   values of their sources (an earlier FMU has already stepped in this sweep, a later one has
//!   not), `fmi2DoStep(t_k, h)`, read its outputs.
//! - Jacobi: set all inputs from the values at `t_k`, then step all FMUs, then read all outputs.
//!
//! # Recording rule
//! Row `t_k` holds the values exchanged in the sweep at `t_k`: every FMU's outputs as read
//! *before* its step at `t_k` (its values at `t_k`), except, in Gauss-Seidel, an FMU that feeds a
//! later FMU in the order: its outputs are read *after* its step, because those are what the later
//! FMU received (the sampled controller: its `u_k` is computed at `t_k`). For the study system
//! `[controller, plant]` a row is the measurement at `t_k` and the command `u_k` computed from
//! it: exactly the rows `k = 0..N-1` of `docs/fmu-interface.md`. There is no row at `t_N`: no
//! exchange happens there. A sweep that fails is not recorded; the rows before it are kept.
//!
//! Recorded columns: `time`, then per FMU in system order its Real, Integer (and Enumeration),
//! then Boolean outputs in `ModelVariables` order (fmpy's grouping). A column is named by the
//! variable alone when that name is unique among the recorded columns, else `fmu.variable`.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use model_description::{
    Causality, Initial, ModelDescription, ScalarVariable, SimpleTypeKind, VarType, Variability,
    VariableKind,
};

use crate::fmu::{Fmu, FmuError, LogCounts, LogOptions, StepOutcome, Value};
use crate::isolate::{AnyFmu, AnyInstance, Driver, IsolateOptions, ReadBack};
use crate::system::{Algorithm, Connection, Literal, System, SystemError, VarRef};
use crate::table::{ColumnKind, RowSink, Table};

/// The most rows reserved ahead of a run.
const RESERVE_ROWS: usize = 4096;

#[derive(Debug, thiserror::Error)]
pub enum MasterError {
    #[error(transparent)]
    System(#[from] SystemError),
    /// A load or call error of one FMU of the system; `unit` is its name in the system.
    #[error("{}", unit_message(unit, source))]
    Fmu {
        unit: String,
        #[source]
        source: Box<FmuError>,
    },
    /// An unknown or ill-typed connection; the message names both ends.
    #[error("connection {connection}: {why}")]
    Connection { connection: String, why: String },
    /// A parameter / start value that does not fit its variable.
    #[error("{var}: {why}")]
    Value { var: String, why: String },
}

fn unit_message(unit: &str, source: &FmuError) -> String {
    let s = source.to_string();
    // The loader names the FMU by model name (or file); add the system's name when it differs.
    if s.starts_with(&format!("{unit}:")) {
        s
    } else {
        format!("{unit}: {s}")
    }
}

impl MasterError {
    fn fmu(unit: &str) -> impl FnOnce(FmuError) -> MasterError + '_ {
        move |source| MasterError::Fmu {
            unit: unit.to_string(),
            source: Box::new(source),
        }
    }
}

/// A run that stopped on an error: the error and the rows recorded before it.
#[derive(Debug)]
pub struct RunFailure {
    pub error: Box<MasterError>,
    pub table: Table,
    /// The values of [`RunOptions::probes`] if the run got past initialization, else empty.
    pub probes: Vec<Value>,
    /// Per FMU instantiated (system name): what became of its log records.
    pub logs: Box<[(String, LogCounts)]>,
}

impl std::fmt::Display for RunFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.error.fmt(f)
    }
}

impl std::error::Error for RunFailure {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&*self.error)
    }
}

/// How a run ended without error.
#[derive(Clone, Debug, PartialEq)]
pub enum End {
    /// All `N` sweeps done.
    Completed,
    /// An FMU returned fmi2Discard from `fmi2DoStep(at, h)`; it reached `last_successful_time`.
    /// The master stopped cleanly after the rows of the sweeps before.
    Discarded {
        unit: String,
        at: f64,
        last_successful_time: f64,
        terminated: bool,
    },
}

/// Wall-clock figures of one run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunStats {
    /// Sweeps completed.
    pub steps: usize,
    /// Instantiate + set-up + parameters + initialization of all FMUs.
    pub init: Duration,
    /// The whole sweep loop (exchange, steps, recording, progress).
    pub sweeps: Duration,
    /// Time inside `fmi2DoStep`, per FMU in system order.
    pub do_step: Vec<Duration>,
}

impl RunStats {
    /// The loop time outside `fmi2DoStep`: set/get calls, exchange and recording.
    pub fn overhead(&self) -> Duration {
        self.sweeps
            .saturating_sub(self.do_step.iter().copied().sum::<Duration>())
    }
}

/// The outcome of a run that did not fail.
#[derive(Debug)]
pub struct RunOutput {
    pub table: Table,
    /// The values of [`RunOptions::probes`], read after initialization.
    pub probes: Vec<Value>,
    pub end: End,
    pub stats: RunStats,
    /// Per FMU (system name): what became of its log records.
    pub logs: Vec<(String, LogCounts)>,
}

/// Where a run's rows and log records go.
#[derive(Clone, Default)]
pub struct Recording<'a> {
    /// Every row as it is recorded (e.g. a [`crate::table::CsvStream`]).
    pub sink: Option<&'a dyn RowSink>,
    /// Do not keep the rows in the returned table (they went to `sink`).
    pub drop_rows: bool,
    /// The log cap and log file of every instance.
    pub log: LogOptions,
}

impl Recording<'_> {
    /// A row to the sink and, unless dropped, into `table`.
    pub(crate) fn row(&self, table: &mut Table, row: Vec<f64>) {
        if let Some(s) = self.sink {
            s.row(&row);
        }
        if !self.drop_rows {
            table.rows.push(row);
        }
    }

    /// [`Recording::row`] of a borrowed row: copied only when the table keeps it, so a caller
    /// reusing one buffer allocates nothing per row when the rows are dropped.
    pub(crate) fn row_slice(&self, table: &mut Table, row: &[f64]) {
        if let Some(s) = self.sink {
            s.row(row);
        }
        if !self.drop_rows {
            table.rows.push(row.to_vec());
        }
    }
}

/// Called after every sweep with (sweeps done, sweeps in total).
pub type Progress<'a> = &'a (dyn Fn(usize, usize) + Sync);

#[derive(Clone, Copy, Default)]
pub struct RunOptions<'a> {
    /// Values applied after the system's own parameters (sweeps, command line).
    pub overrides: &'a [(VarRef, Literal)],
    /// Variables read once after initialization (e.g. the controller's bounds).
    pub probes: &'a [VarRef],
    pub progress: Option<Progress<'a>>,
    /// `loggingOn` of `fmi2Instantiate`.
    pub logging: bool,
}

/// The outputs of one FMU, by type, in `ModelVariables` order; the latest values read.
#[derive(Clone, Debug, Default)]
struct Store {
    real_vrs: Vec<u32>,
    real: Vec<f64>,
    int_vrs: Vec<u32>,
    int: Vec<i32>,
    bool_vrs: Vec<u32>,
    boolean: Vec<bool>,
    str_vrs: Vec<u32>,
    string: Vec<String>,
}

impl Store {
    fn read<D: Driver + ?Sized>(&mut self, inst: &mut D) -> Result<(), FmuError> {
        if !self.real_vrs.is_empty() {
            inst.get_real_into(&self.real_vrs, &mut self.real)?;
        }
        if !self.int_vrs.is_empty() {
            inst.get_integer_into(&self.int_vrs, &mut self.int)?;
        }
        if !self.bool_vrs.is_empty() {
            inst.get_boolean_into(&self.bool_vrs, &mut self.boolean)?;
        }
        if !self.str_vrs.is_empty() {
            self.string = inst.get_string(&self.str_vrs)?;
        }
        Ok(())
    }

    /// `fmi2DoStep` and the reads of [`Store::read`] in one request (an isolated FMU).
    fn step_read<D: Driver + ?Sized>(
        &mut self,
        inst: &mut D,
        t: f64,
        h: f64,
    ) -> Result<StepOutcome, FmuError> {
        let out = ReadBack {
            real_vrs: &self.real_vrs,
            real: &mut self.real,
            int_vrs: &self.int_vrs,
            int: &mut self.int,
            bool_vrs: &self.bool_vrs,
            boolean: &mut self.boolean,
        };
        let outcome = inst.do_step_read(t, h, out)?;
        if outcome == StepOutcome::Ok && !self.str_vrs.is_empty() {
            self.string = inst.get_string(&self.str_vrs)?;
        }
        Ok(outcome)
    }

    /// Writes the recorded columns (Real, Integer, Boolean) into `row`.
    fn record(&self, row: &mut [f64]) {
        let mut i = 0;
        for v in &self.real {
            row[i] = *v;
            i += 1;
        }
        for v in &self.int {
            row[i] = f64::from(*v);
            i += 1;
        }
        for v in &self.boolean {
            row[i] = if *v { 1.0 } else { 0.0 };
            i += 1;
        }
    }

    fn recorded(&self) -> usize {
        self.real.len() + self.int.len() + self.boolean.len()
    }
}

/// The connected inputs of one FMU, by type: destination value references and, for each, the
/// source FMU and the index of the source in that FMU's [`Store`].
#[derive(Clone, Debug, Default)]
struct Inputs {
    real_vrs: Vec<u32>,
    real_src: Vec<(usize, usize)>,
    real: Vec<f64>,
    int_vrs: Vec<u32>,
    int_src: Vec<(usize, usize)>,
    int: Vec<i32>,
    bool_vrs: Vec<u32>,
    bool_src: Vec<(usize, usize)>,
    boolean: Vec<bool>,
    str_vrs: Vec<u32>,
    str_src: Vec<(usize, usize)>,
}

impl Inputs {
    fn apply<D: Driver + ?Sized>(
        &mut self,
        stores: &[Store],
        inst: &mut D,
    ) -> Result<(), FmuError> {
        if !self.real_vrs.is_empty() {
            for (v, (u, i)) in self.real.iter_mut().zip(&self.real_src) {
                *v = stores[*u].real[*i];
            }
            inst.set_real(&self.real_vrs, &self.real)?;
        }
        if !self.int_vrs.is_empty() {
            for (v, (u, i)) in self.int.iter_mut().zip(&self.int_src) {
                *v = stores[*u].int[*i];
            }
            inst.set_integer(&self.int_vrs, &self.int)?;
        }
        if !self.bool_vrs.is_empty() {
            for (v, (u, i)) in self.boolean.iter_mut().zip(&self.bool_src) {
                *v = stores[*u].boolean[*i];
            }
            inst.set_boolean(&self.bool_vrs, &self.boolean)?;
        }
        if !self.str_vrs.is_empty() {
            let values: Vec<&str> = self
                .str_src
                .iter()
                .map(|(u, i)| stores[*u].string[*i].as_str())
                .collect();
            inst.set_string(&self.str_vrs, &values)?;
        }
        Ok(())
    }
}

/// A resolved connection (for [`Master::connections`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    pub connection: Connection,
    pub var_type: VarType,
}

#[derive(Clone, Debug)]
struct Binding {
    src: usize,
    src_var: String,
    dst_vr: u32,
    phase: Phase,
    /// Added to the (Real) value.
    offset: f64,
}

struct Unit {
    name: String,
    fmu: AnyFmu,
    store: Store,
    inputs: Inputs,
    /// Gauss-Seidel: this FMU feeds a later one, so its row values are read after its step.
    feeds_later: bool,
    /// Index of its first recorded column in a row.
    col: usize,
}

/// A system with its FMUs opened and its connections checked. Runs any number of times
/// (each run instantiates fresh instances); not shared between threads while running.
pub struct Master {
    system: System,
    units: Vec<Unit>,
    links: Vec<Link>,
    /// Per destination FMU: (source FMU, source variable, destination vr, phase).
    bindings: Vec<Vec<Binding>>,
    names: Vec<String>,
    kinds: Vec<ColumnKind>,
}

impl std::fmt::Debug for Master {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Master")
            .field(
                "fmus",
                &self.units.iter().map(|u| &u.name).collect::<Vec<_>>(),
            )
            .field("links", &self.links.len())
            .finish()
    }
}

fn describe(v: &ScalarVariable) -> String {
    let kind = match &v.kind {
        VariableKind::Enumeration(e) => format!("Enumeration {}", e.declared_type),
        k => k.type_name().to_string(),
    };
    format!("{kind} ({})", v.causality)
}

/// Whether a connection may join these two declarations: the same base type (and, for
/// enumerations, the same declared type).
fn same_type(a: &VariableKind, b: &VariableKind) -> bool {
    match (a, b) {
        (VariableKind::Enumeration(x), VariableKind::Enumeration(y)) => {
            x.declared_type == y.declared_type
        }
        _ => a.type_name() == b.type_name(),
    }
}

impl Master {
    /// Opens every FMU of `system` and checks its connections.
    pub fn new(system: &System) -> Result<Master, MasterError> {
        Master::open(system, None)
    }

    /// Like [`Master::new`]; with `isolate`, each FMU in its own process
    /// ([`crate::isolate`]).
    pub fn open(system: &System, isolate: Option<&IsolateOptions>) -> Result<Master, MasterError> {
        system.validate()?;
        let mut fmus = Vec::with_capacity(system.components.len());
        for c in &system.components {
            fmus.push(AnyFmu::open(&c.path, isolate).map_err(MasterError::fmu(&c.name))?);
        }
        Master::with_any(system, fmus)
    }

    /// Like [`Master::new`] with FMUs already opened (one per component, in order).
    pub fn with_fmus(system: &System, fmus: Vec<Fmu>) -> Result<Master, MasterError> {
        Master::with_any(system, fmus.into_iter().map(AnyFmu::Local).collect())
    }

    /// Like [`Master::with_fmus`], with in-process or isolated FMUs.
    pub fn with_any(system: &System, fmus: Vec<AnyFmu>) -> Result<Master, MasterError> {
        system.validate()?;
        if fmus.len() != system.components.len() {
            return Err(SystemError::Invalid(format!(
                "{} FMUs given for {} components",
                fmus.len(),
                system.components.len()
            ))
            .into());
        }
        let index: HashMap<&str, usize> = system
            .components
            .iter()
            .enumerate()
            .map(|(i, c)| (c.name.as_str(), i))
            .collect();

        // Every output of every FMU goes into its store (recorded or a source).
        let mut units: Vec<Unit> = Vec::new();
        let mut positions: Vec<HashMap<String, (VarType, usize)>> = Vec::new();
        for (c, fmu) in system.components.iter().zip(fmus) {
            let md = fmu.model_description();
            let mut store = Store::default();
            let mut pos = HashMap::new();
            for v in md.outputs() {
                let vrs = match v.var_type() {
                    VarType::Real => &mut store.real_vrs,
                    VarType::Integer => &mut store.int_vrs,
                    VarType::Boolean => &mut store.bool_vrs,
                    VarType::String => &mut store.str_vrs,
                };
                pos.insert(v.name.clone(), (v.var_type(), vrs.len()));
                vrs.push(v.value_reference);
            }
            store.real = vec![0.0; store.real_vrs.len()];
            store.int = vec![0; store.int_vrs.len()];
            store.boolean = vec![false; store.bool_vrs.len()];
            store.string = vec![String::new(); store.str_vrs.len()];
            units.push(Unit {
                name: c.name.clone(),
                fmu,
                store,
                inputs: Inputs::default(),
                feeds_later: false,
                col: 0,
            });
            positions.push(pos);
        }

        // Explicit connections, then (optionally) every equally named output -> input pair.
        let mut conns: Vec<Connection> = system.connections.clone();
        if system.connect_by_name {
            for (j, dst) in units.iter().enumerate() {
                for input in dst
                    .fmu
                    .model_description()
                    .model_variables
                    .iter()
                    .filter(|v| v.causality == Causality::Input)
                {
                    if conns
                        .iter()
                        .any(|c| c.to.fmu == dst.name && c.to.var == input.name)
                    {
                        continue;
                    }
                    let sources: Vec<&Unit> = units
                        .iter()
                        .enumerate()
                        .filter(|(i, _)| *i != j && positions[*i].contains_key(&input.name))
                        .map(|(_, u)| u)
                        .collect();
                    match sources.as_slice() {
                        [] => {}
                        [src] => conns.push(Connection::new(
                            VarRef::new(&src.name, &input.name),
                            VarRef::new(&dst.name, &input.name),
                        )),
                        many => {
                            let names: Vec<String> = many
                                .iter()
                                .map(|u| format!("{}.{}", u.name, input.name))
                                .collect();
                            return Err(MasterError::Connection {
                                connection: format!("* -> {}.{}", dst.name, input.name),
                                why: format!(
                                    "connect_by_name finds several sources: {}",
                                    names.join(", ")
                                ),
                            });
                        }
                    }
                }
            }
        }

        let mut links = Vec::with_capacity(conns.len());
        let mut driven: HashMap<(usize, String), String> = HashMap::new();
        for conn in conns {
            let err = |why: String| MasterError::Connection {
                connection: conn.to_string(),
                why,
            };
            let lookup = |end: &VarRef| -> Result<(usize, &ScalarVariable), MasterError> {
                let i = *index
                    .get(end.fmu.as_str())
                    .ok_or_else(|| err(format!("no FMU named \"{}\" in the system", end.fmu)))?;
                let md = units[i].fmu.model_description();
                let v = md.variable(&end.var).ok_or_else(|| {
                    err(format!(
                        "{} (model {}) has no variable named \"{}\"",
                        end.fmu, md.model_name, end.var
                    ))
                })?;
                Ok((i, v))
            };
            let (si, sv) = lookup(&conn.from)?;
            let (di, dv) = lookup(&conn.to)?;
            if sv.causality != Causality::Output {
                return Err(err(format!(
                    "the source {} is not an output but {}",
                    conn.from,
                    describe(sv)
                )));
            }
            if dv.causality != Causality::Input {
                return Err(err(format!(
                    "the destination {} is not an input but {}",
                    conn.to,
                    describe(dv)
                )));
            }
            if !same_type(&sv.kind, &dv.kind) {
                return Err(err(format!(
                    "type mismatch: {} is {} but {} is {}",
                    conn.from,
                    describe(sv),
                    conn.to,
                    describe(dv)
                )));
            }
            if si == di {
                return Err(err(
                    "an FMU cannot feed itself through the master (algebraic loop)".into(),
                ));
            }
            if let Some(prev) = driven.insert((di, dv.name.clone()), conn.from.to_string()) {
                return Err(err(format!("{} is already driven by {prev}", conn.to)));
            }
            let (ty, src_idx) = positions[si][&sv.name];
            let dst_vr = dv.value_reference;
            let inputs = &mut units[di].inputs;
            match ty {
                VarType::Real => {
                    inputs.real_vrs.push(dst_vr);
                    inputs.real_src.push((si, src_idx));
                    inputs.real.push(0.0);
                }
                VarType::Integer => {
                    inputs.int_vrs.push(dst_vr);
                    inputs.int_src.push((si, src_idx));
                    inputs.int.push(0);
                }
                VarType::Boolean => {
                    inputs.bool_vrs.push(dst_vr);
                    inputs.bool_src.push((si, src_idx));
                    inputs.boolean.push(false);
                }
                VarType::String => {
                    inputs.str_vrs.push(dst_vr);
                    inputs.str_src.push((si, src_idx));
                }
            }
            if si < di {
                units[si].feeds_later = true;
            }
            links.push(Link {
                connection: conn.clone(),
                var_type: ty,
            });
        }

        let mut bindings = vec![Vec::new(); units.len()];
        for b in &system.bindings {
            let err = |why: String| MasterError::Connection {
                connection: format!("(binding) {b}"),
                why,
            };
            let find = |end: &VarRef| -> Result<(usize, &ScalarVariable), MasterError> {
                let i = index[end.fmu.as_str()];
                let md = units[i].fmu.model_description();
                md.variable(&end.var).map(|v| (i, v)).ok_or_else(|| {
                    err(format!(
                        "{} (model {}) has no variable named \"{}\"",
                        end.fmu, md.model_name, end.var
                    ))
                })
            };
            let (si, sv) = find(&b.from)?;
            let (di, dv) = find(&b.to)?;
            if si >= di {
                return Err(err(format!(
                    "{} must come before {} in the system: it is read after its initialization",
                    b.from.fmu, b.to.fmu
                )));
            }
            if sv.var_type() != dv.var_type() {
                return Err(err(format!(
                    "type mismatch: {} is {} but {} is {}",
                    b.from,
                    describe(sv),
                    b.to,
                    describe(dv)
                )));
            }
            let phase = settable_phase(dv)
                .ok_or_else(|| err(format!("{} is {} and cannot be set", b.to, describe(dv))))?;
            if b.offset != 0.0 && sv.var_type() != VarType::Real {
                return Err(err(format!(
                    "an offset needs Real variables, and {} is {}",
                    b.from,
                    describe(sv)
                )));
            }
            bindings[di].push(Binding {
                src: si,
                src_var: sv.name.clone(),
                dst_vr: dv.value_reference,
                phase,
                offset: b.offset,
            });
        }

        // Columns: per FMU, Real, Integer, Boolean outputs (Strings are not recorded, as in fmpy).
        let mut qualified: Vec<(String, String, ColumnKind)> = Vec::new();
        for u in &units {
            let md = u.fmu.model_description();
            for (want, kind) in [
                (VarType::Real, ColumnKind::Real),
                (VarType::Integer, ColumnKind::Integer),
                (VarType::Boolean, ColumnKind::Boolean),
            ] {
                for v in md.outputs().filter(|v| v.var_type() == want) {
                    qualified.push((u.name.clone(), v.name.clone(), kind));
                }
            }
        }
        let mut count: HashMap<&str, usize> = HashMap::new();
        for (_, v, _) in &qualified {
            *count.entry(v.as_str()).or_default() += 1;
        }
        let mut names = vec!["time".to_string()];
        let mut kinds = vec![ColumnKind::Real];
        for (u, v, k) in &qualified {
            if count[v.as_str()] == 1 && v != "time" {
                names.push(v.clone());
            } else {
                names.push(format!("{u}.{v}"));
            }
            kinds.push(*k);
        }
        let mut col = 1;
        for u in &mut units {
            u.col = col;
            col += u.store.recorded();
        }
        if system.algorithm == Algorithm::Jacobi {
            for u in &mut units {
                u.feeds_later = false;
            }
        }
        Ok(Master {
            system: system.clone(),
            units,
            links,
            bindings,
            names,
            kinds,
        })
    }

    pub fn system(&self) -> &System {
        &self.system
    }

    /// The recorded column names (`time` first).
    pub fn columns(&self) -> &[String] {
        &self.names
    }

    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// The opened FMU of the component `name`, if it runs in-process.
    pub fn fmu(&self, name: &str) -> Option<&Fmu> {
        self.units
            .iter()
            .find(|u| u.name == name)
            .and_then(|u| u.fmu.local())
    }

    /// The opened FMU of the component `name`, in-process or isolated.
    pub fn any_fmu(&self, name: &str) -> Option<&AnyFmu> {
        self.units.iter().find(|u| u.name == name).map(|u| &u.fmu)
    }

    /// Whether the component `name` has its row values read after its step (see the module docs).
    pub fn reads_after_step(&self, name: &str) -> Option<bool> {
        self.units
            .iter()
            .find(|u| u.name == name)
            .map(|u| u.feeds_later)
    }

    fn unit_index(&self, r: &VarRef) -> Result<usize, MasterError> {
        self.units
            .iter()
            .position(|u| u.name == r.fmu)
            .ok_or_else(|| MasterError::Value {
                var: r.to_string(),
                why: format!("no FMU named \"{}\" in the system", r.fmu),
            })
    }

    /// Instantiates and initializes every FMU (see the module docs), in system order.
    fn initialize(
        &self,
        opts: &RunOptions,
        log: &LogOptions,
        instances: &mut Vec<AnyInstance>,
    ) -> Result<(), MasterError> {
        // The values for each FMU: the system's, then the overrides (a later one wins).
        let mut values: Vec<Vec<(&str, &Literal)>> = vec![Vec::new(); self.units.len()];
        for (i, c) in self.system.components.iter().enumerate() {
            for (n, v) in &c.parameters {
                values[i].push((n.as_str(), v));
            }
        }
        for (r, v) in opts.overrides {
            let i = self.unit_index(r)?;
            values[i].retain(|(n, _)| *n != r.var);
            values[i].push((r.var.as_str(), v));
        }
        for (j, (u, vals)) in self.units.iter().zip(&values).enumerate() {
            let md = u.fmu.model_description();
            let mut typed = Vec::with_capacity(vals.len());
            for (name, lit) in vals {
                let var = VarRef::new(&u.name, *name);
                let v = md.variable(name).ok_or_else(|| MasterError::Value {
                    var: var.to_string(),
                    why: format!("{} (model {}) has no such variable", u.name, md.model_name),
                })?;
                let value = typed_value(md, v, lit).map_err(|why| MasterError::Value {
                    var: var.to_string(),
                    why,
                })?;
                let phase = settable_phase(v).ok_or_else(|| MasterError::Value {
                    var: var.to_string(),
                    why: format!(
                        "cannot be set: it is a {} {} variable{}",
                        v.causality,
                        v.effective_variability(),
                        v.effective_initial()
                            .map(|i| format!(" with initial=\"{i}\""))
                            .unwrap_or_default()
                    ),
                })?;
                typed.push((v.value_reference, value, phase));
            }
            for b in &self.bindings[j] {
                let value = match instances[b.src]
                    .get_by_name(&b.src_var)
                    .map_err(MasterError::fmu(&self.units[b.src].name))?
                {
                    // An offset of 0 leaves the value's bits as read.
                    Value::Real(x) if b.offset != 0.0 => Value::Real(x + b.offset),
                    v => v,
                };
                typed.push((b.dst_vr, value, b.phase));
            }
            let init = || -> Result<AnyInstance, FmuError> {
                let mut inst = u.fmu.instantiate(&u.name, opts.logging, log)?;
                inst.setup_experiment(self.system.start, Some(self.system.stop), None)?;
                set_values(&mut inst, &typed, Phase::Instantiated)?;
                inst.enter_initialization_mode()?;
                set_values(&mut inst, &typed, Phase::Initialization)?;
                inst.exit_initialization_mode()?;
                Ok(inst)
            };
            instances.push(init().map_err(MasterError::fmu(&u.name))?);
        }
        Ok(())
    }

    /// One run of the system. On an FMU error the run stops and the rows recorded so far come
    /// back with the error; on fmi2Discard it stops cleanly ([`End::Discarded`]). The row of
    /// the sweep that failed is kept when every value in it had been read before the failure
    /// (always in Jacobi; in Gauss-Seidel when no FMU from the failing one on reads its row
    /// values after its step): for the study that is the row of the measurement and command
    /// whose plant step failed.
    pub fn run(&self, opts: &RunOptions) -> Result<RunOutput, RunFailure> {
        self.run_with(opts, &Recording::default())
    }

    /// [`Master::run`] with every row also to `rec.sink` as it is recorded, and the log kept
    /// and written as `rec.log` says.
    pub fn run_with(&self, opts: &RunOptions, rec: &Recording) -> Result<RunOutput, RunFailure> {
        let mut instances: Vec<AnyInstance> = Vec::with_capacity(self.units.len());
        let res = self.run_in(opts, rec, &mut instances);
        let logs: Vec<(String, LogCounts)> = self
            .units
            .iter()
            .zip(&instances)
            .map(|(u, i)| (u.name.clone(), i.log_counts()))
            .collect();
        match res {
            Ok(mut out) => {
                out.logs = logs;
                Ok(out)
            }
            Err(mut f) => {
                f.logs = logs.into();
                Err(f)
            }
        }
    }

    fn run_in(
        &self,
        opts: &RunOptions,
        rec: &Recording,
        instances: &mut Vec<AnyInstance>,
    ) -> Result<RunOutput, RunFailure> {
        let n = self.system.steps();
        let mut table = Table::with_kinds(self.names.clone(), self.kinds.clone());
        if let Some(s) = rec.sink {
            s.begin(&self.names, &self.kinds);
        }
        // Never a reservation sized from the user's numbers alone (the system was validated,
        // but a row is wide): the table grows as the rows come.
        if !rec.drop_rows {
            table.rows.reserve(n.min(RESERVE_ROWS));
        }
        let fail = |error: MasterError, table: Table| RunFailure {
            error: Box::new(error),
            table,
            probes: Vec::new(),
            logs: Box::default(),
        };
        let fail_after = |error: MasterError, table: Table, probes: Vec<Value>| RunFailure {
            error: Box::new(error),
            table,
            probes,
            logs: Box::default(),
        };

        let t_init = Instant::now();
        if let Err(e) = self.initialize(opts, &rec.log, instances) {
            return Err(fail(e, table));
        }
        let mut stores: Vec<Store> = self.units.iter().map(|u| u.store.clone()).collect();
        let mut inputs: Vec<Inputs> = self.units.iter().map(|u| u.inputs.clone()).collect();
        for (i, u) in self.units.iter().enumerate() {
            if let Err(e) = stores[i].read(&mut instances[i]) {
                return Err(fail(MasterError::fmu(&u.name)(e), table));
            }
        }
        let mut probes = Vec::with_capacity(opts.probes.len());
        for r in opts.probes {
            let i = match self.unit_index(r) {
                Ok(i) => i,
                Err(e) => return Err(fail(e, table)),
            };
            match instances[i].get_by_name(&r.var) {
                Ok(v) => probes.push(v),
                Err(e) => return Err(fail(MasterError::fmu(&self.units[i].name)(e), table)),
            }
        }
        let mut stats = RunStats {
            init: t_init.elapsed(),
            do_step: vec![Duration::ZERO; self.units.len()],
            ..RunStats::default()
        };

        let mut sweep = Sweep {
            stores: &mut stores,
            inputs: &mut inputs,
            instances,
            do_step: &mut stats.do_step,
        };
        let width = self.names.len();
        let mut end = End::Completed;
        let t_loop = Instant::now();
        for k in 0..n {
            // By multiplication: t_k carries no accumulated rounding.
            let t = self.system.start + k as f64 * self.system.step;
            let mut row = vec![0.0; width];
            row[0] = t;
            let res = match self.system.algorithm {
                Algorithm::GaussSeidel => self.sweep_gauss_seidel(&mut sweep, t, &mut row),
                Algorithm::Jacobi => self.sweep_jacobi(&mut sweep, t, &mut row),
            };
            match res {
                Ok(()) => {
                    rec.row(&mut table, row);
                    stats.steps = k + 1;
                    if let Some(p) = opts.progress {
                        p(k + 1, n);
                    }
                }
                Err((stop, complete)) => {
                    if complete {
                        rec.row(&mut table, row);
                    }
                    match stop {
                        Stop::Error(e) => return Err(fail_after(e, table, probes)),
                        Stop::Discard(d) => {
                            end = d;
                            break;
                        }
                    }
                }
            }
        }
        stats.sweeps = t_loop.elapsed();
        for (i, u) in self.units.iter().enumerate() {
            if let Err(e) = instances[i].terminate() {
                return Err(fail_after(MasterError::fmu(&u.name)(e), table, probes));
            }
        }
        Ok(RunOutput {
            table,
            probes,
            end,
            stats,
            logs: Vec::new(),
        })
    }

    fn rec(&self, i: usize, stores: &[Store]) -> std::ops::Range<usize> {
        let c = self.units[i].col;
        c..c + stores[i].recorded()
    }

    /// One Gauss-Seidel sweep at `t`; on a stop, whether `row` is complete.
    fn sweep_gauss_seidel(
        &self,
        s: &mut Sweep,
        t: f64,
        row: &mut [f64],
    ) -> Result<(), (Stop, bool)> {
        let h = self.system.step;
        for (i, u) in self.units.iter().enumerate() {
            if !u.feeds_later {
                s.stores[i].record(&mut row[self.rec(i, s.stores)]);
            }
            let inst = &mut s.instances[i];
            // An isolated FMU steps and reads its outputs in one request (the time counted as
            // its fmi2DoStep's).
            let batched = inst.batches();
            let res = s.inputs[i].apply(s.stores, inst).and_then(|()| {
                let t0 = Instant::now();
                let r = if batched {
                    s.stores[i].step_read(inst, t, h)
                } else {
                    inst.do_step(t, h)
                };
                s.do_step[i] += t0.elapsed();
                r
            });
            let res = match res {
                Ok(StepOutcome::Ok) if batched => Ok(()),
                Ok(StepOutcome::Ok) => s.stores[i].read(inst).map_err(|e| self.error(i, e)),
                Ok(StepOutcome::Discard {
                    terminated,
                    last_successful_time,
                }) => Err(Stop::Discard(End::Discarded {
                    unit: u.name.clone(),
                    at: t,
                    last_successful_time,
                    terminated,
                })),
                Err(e) => Err(self.error(i, e)),
            };
            if let Err(stop) = res {
                // The row is complete if nothing from here on is read after its step; the
                // FMUs after this one still hold their values at t.
                let complete = self.units[i..].iter().all(|v| !v.feeds_later);
                if complete {
                    for j in i + 1..self.units.len() {
                        s.stores[j].record(&mut row[self.rec(j, s.stores)]);
                    }
                }
                return Err((stop, complete));
            }
            if u.feeds_later {
                s.stores[i].record(&mut row[self.rec(i, s.stores)]);
            }
        }
        Ok(())
    }

    /// One Jacobi sweep at `t`: the row is the values at `t`, recorded before anything moves.
    fn sweep_jacobi(&self, s: &mut Sweep, t: f64, row: &mut [f64]) -> Result<(), (Stop, bool)> {
        let h = self.system.step;
        for i in 0..self.units.len() {
            s.stores[i].record(&mut row[self.rec(i, s.stores)]);
        }
        for i in 0..self.units.len() {
            s.inputs[i]
                .apply(s.stores, &mut s.instances[i])
                .map_err(|e| (self.error(i, e), true))?;
        }
        for (i, u) in self.units.iter().enumerate() {
            let t0 = Instant::now();
            let r = s.instances[i].do_step(t, h);
            s.do_step[i] += t0.elapsed();
            match r {
                Ok(StepOutcome::Ok) => {}
                Ok(StepOutcome::Discard {
                    terminated,
                    last_successful_time,
                }) => {
                    let end = End::Discarded {
                        unit: u.name.clone(),
                        at: t,
                        last_successful_time,
                        terminated,
                    };
                    return Err((Stop::Discard(end), true));
                }
                Err(e) => return Err((self.error(i, e), true)),
            }
        }
        for i in 0..self.units.len() {
            s.stores[i]
                .read(&mut s.instances[i])
                .map_err(|e| (self.error(i, e), true))?;
        }
        Ok(())
    }

    fn error(&self, i: usize, e: FmuError) -> Stop {
        Stop::Error(MasterError::fmu(&self.units[i].name)(e))
    }
}

/// The mutable state of the sweep loop.
struct Sweep<'a> {
    stores: &'a mut [Store],
    inputs: &'a mut [Inputs],
    instances: &'a mut [AnyInstance],
    do_step: &'a mut [Duration],
}

enum Stop {
    Error(MasterError),
    Discard(End),
}

/// When a value can be set, following fmpy's `settable_in_instantiated` /
/// `settable_in_initialization_mode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Before `fmi2EnterInitializationMode`: inputs, and non-constant variables with initial
    /// exact or approx (parameters).
    Instantiated,
    /// In initialization mode: tunable non-parameters and the remaining initial-exact ones.
    Initialization,
}

/// The phase in which a value of `v` is set, or `None` if it cannot be set at all.
pub fn settable_phase(v: &ScalarVariable) -> Option<Phase> {
    let variability = v.effective_variability();
    let initial = v.effective_initial();
    if v.causality == Causality::Input
        || (variability != Variability::Constant
            && matches!(initial, Some(Initial::Exact | Initial::Approx)))
    {
        Some(Phase::Instantiated)
    } else if (v.causality != Causality::Parameter && variability == Variability::Tunable)
        || (variability != Variability::Constant && initial == Some(Initial::Exact))
    {
        Some(Phase::Initialization)
    } else {
        None
    }
}

/// Sets the values of one phase.
pub fn set_values<D: Driver + ?Sized>(
    inst: &mut D,
    values: &[(u32, Value, Phase)],
    phase: Phase,
) -> Result<(), FmuError> {
    for (vr, value, p) in values {
        if *p != phase {
            continue;
        }
        match value {
            Value::Real(x) => inst.set_real(&[*vr], &[*x])?,
            Value::Integer(x) => inst.set_integer(&[*vr], &[*x])?,
            Value::Boolean(x) => inst.set_boolean(&[*vr], &[*x])?,
            Value::String(x) => inst.set_string(&[*vr], &[x.as_str()])?,
        }
    }
    Ok(())
}

/// The enumeration items of an Enumeration variable's declared type.
fn enum_items<'a>(
    md: &'a ModelDescription,
    declared: &str,
) -> Option<&'a [model_description::EnumerationItem]> {
    match &md.simple_type(declared)?.kind {
        SimpleTypeKind::Enumeration { items, .. } => Some(items),
        _ => None,
    }
}

fn integral(x: f64) -> Option<i64> {
    (x.is_finite() && x.fract() == 0.0 && x.abs() < 9.0e15).then_some(x as i64)
}

fn to_i32(x: i64, what: &str) -> Result<i32, String> {
    i32::try_from(x).map_err(|_| format!("{x} does not fit the 32-bit {what}"))
}

/// Types a user value by the variable's declaration: numbers for Real, whole numbers for
/// Integer, an item name or number for Enumeration, `true`/`false` (or 1/0) for Boolean.
pub fn typed_value(
    md: &ModelDescription,
    v: &ScalarVariable,
    lit: &Literal,
) -> Result<Value, String> {
    let wrong = |expected: &str| {
        Err(format!(
            "{lit} is not a valid value for a {} variable (expected {expected})",
            v.kind.type_name()
        ))
    };
    match &v.kind {
        VariableKind::Real(_) => match lit {
            Literal::Real(x) => Ok(Value::Real(*x)),
            Literal::Int(i) => Ok(Value::Real(*i as f64)),
            Literal::Text(s) => match s.trim().parse::<f64>() {
                Ok(x) => Ok(Value::Real(x)),
                Err(_) => wrong("a number"),
            },
            Literal::Bool(_) => wrong("a number"),
        },
        VariableKind::Integer(_) => {
            let i = match lit {
                Literal::Int(i) => *i,
                Literal::Real(x) => match integral(*x) {
                    Some(i) => i,
                    None => return wrong("a whole number"),
                },
                Literal::Text(s) => match s.trim().parse::<i64>() {
                    Ok(i) => i,
                    Err(_) => return wrong("a whole number"),
                },
                Literal::Bool(_) => return wrong("a whole number"),
            };
            Ok(Value::Integer(to_i32(i, "Integer")?))
        }
        VariableKind::Enumeration(e) => {
            let items = enum_items(md, &e.declared_type).unwrap_or(&[]);
            let list = || {
                items
                    .iter()
                    .map(|it| format!("{} = {}", it.value, it.name))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let number = match lit {
                Literal::Int(i) => Some(*i),
                Literal::Real(x) => integral(*x),
                Literal::Text(s) => s.trim().parse::<i64>().ok(),
                Literal::Bool(_) => None,
            };
            let value = match (number, lit) {
                (Some(i), _) => to_i32(i, "Enumeration")?,
                (None, Literal::Text(s)) => match items.iter().find(|it| it.name == s.trim()) {
                    Some(it) => it.value,
                    None => {
                        return Err(format!(
                            "\"{s}\" is not an item of the enumeration {} ({})",
                            e.declared_type,
                            list()
                        ));
                    }
                },
                _ => return wrong("an item name or number"),
            };
            if !items.is_empty() && !items.iter().any(|it| it.value == value) {
                return Err(format!(
                    "{value} is not an item of the enumeration {} ({})",
                    e.declared_type,
                    list()
                ));
            }
            Ok(Value::Integer(value))
        }
        VariableKind::Boolean { .. } => match lit {
            Literal::Bool(b) => Ok(Value::Boolean(*b)),
            Literal::Int(0) => Ok(Value::Boolean(false)),
            Literal::Int(1) => Ok(Value::Boolean(true)),
            Literal::Text(s) => match s.trim().to_ascii_lowercase().as_str() {
                "true" | "1" => Ok(Value::Boolean(true)),
                "false" | "0" => Ok(Value::Boolean(false)),
                _ => wrong("true or false"),
            },
            _ => wrong("true or false"),
        },
        VariableKind::String { .. } => match lit {
            Literal::Text(s) => Ok(Value::String(s.clone())),
            _ => wrong("a string"),
        },
    }
}

/// A value as f64 (Integer, Enumeration and Boolean as numbers); `None` for strings.
pub fn value_f64(v: &Value) -> Option<f64> {
    match v {
        Value::Real(x) => Some(*x),
        Value::Integer(i) => Some(f64::from(*i)),
        Value::Boolean(b) => Some(if *b { 1.0 } else { 0.0 }),
        Value::String(_) => None,
    }
}
