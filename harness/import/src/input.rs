//! Input signals of [`crate::simulate`], read and applied as `fmpy simulate --input-file` does
//! (fmpy 0.3: `util.read_csv` and `simulation.Input`; docs/fmi.md §15.1).
//!
//! The file: a header of column names (quotes optional), `time` first, then one row of numbers
//! per line; times in order, a time repeated on two rows marks a step of the signal there.
//!
//! Which variables a column may drive: inputs and tunable variables (fmpy's rule), of type Real,
//! Integer, Enumeration or Boolean. What is set before each `fmi2DoStep(t, h)` (and once in
//! initialization mode, at the start time):
//! - a continuous Real (variability not `discrete`/`tunable`): linear interpolation between the
//!   rows around `t` (`w0 v0 + w1 v1`, `w0 = (t1 - t) / (t1 - t0)`, `w1 = 1 - w0`, fmpy's
//!   arithmetic); at a repeated time, the value after the step (before it at initialization);
//! - every other column (Integer, Enumeration, Boolean, discrete or tunable Real): the value of
//!   the last row at or before `t` (within `math.isclose`), piecewise constant;
//! - before the first row the first row's values are held, after the last row the last's.
//!
//! Events: a repeated time, and a row where a discrete or tunable column changes. An FMU that
//! can handle a variable communication step gets a step ending at each event, so the value
//! changes exactly there (and a row is recorded there, as fmpy records one after every step).
//!
//! Stricter than fmpy (which ignores such columns, truncates, or fails later): a column that
//! names no variable, or one that is no input, is refused; so are values that are not finite, an
//! Integer or Enumeration value that is not a whole number (or not an item), a Boolean other than
//! 0 or 1, rows of the wrong length and times out of order.

use std::path::Path;

use model_description::{Causality, ModelDescription, VarType, Variability};

use crate::fmu::{FmuError, Value};
use crate::isolate::Driver;
use crate::master::typed_value;
use crate::system::Literal;

/// A read but not yet checked input file: `time` and one column per signal.
#[derive(Clone, Debug, PartialEq)]
pub struct InputTable {
    /// Where the table came from (the file name), for messages.
    pub source: String,
    /// The signal names, without `time`.
    pub names: Vec<String>,
    pub time: Vec<f64>,
    /// `columns[j][i]` is signal `names[j]` at `time[i]`.
    pub columns: Vec<Vec<f64>>,
    /// The file line (1-based) of each row, for messages.
    pub lines: Vec<usize>,
}

/// A problem with the input file, naming the file and, where it applies, the line and column.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error("{path}: cannot read the input file: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// The header or the shape of the file.
    #[error("{path}: {why}")]
    Format { path: String, why: String },
    /// One cell.
    #[error("{path} line {line}, column \"{column}\": {why}")]
    Value {
        path: String,
        line: usize,
        column: String,
        why: String,
    },
    /// A column that does not fit the FMU.
    #[error("{path}, column \"{column}\": {why}")]
    Column {
        path: String,
        column: String,
        why: String,
    },
}

impl InputTable {
    /// Reads a CSV file in fmpy's input format.
    pub fn read_csv(path: &Path) -> Result<InputTable, InputError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| InputError::Read {
            path: source.clone(),
            source: e,
        })?;
        Self::parse_csv(&source, &text)
    }

    /// Parses CSV text in fmpy's input format; `source` names it in messages.
    pub fn parse_csv(source: &str, text: &str) -> Result<InputTable, InputError> {
        let format = |why: String| InputError::Format {
            path: source.to_string(),
            why,
        };
        let mut lines = text.lines().enumerate();
        let header = lines
            .next()
            .map(|(_, l)| l.trim())
            .filter(|l| !l.is_empty())
            .ok_or_else(|| format("empty file: expected a header \"time\",NAME,...".into()))?;
        let names: Vec<String> = header
            .split(',')
            .map(|n| {
                let n = n.trim();
                n.strip_prefix('"')
                    .and_then(|m| m.strip_suffix('"'))
                    .unwrap_or(n)
                    .to_string()
            })
            .collect();
        if names[0] != "time" {
            return Err(format(format!(
                "the first column is \"{}\", expected \"time\" (fmpy's input format)",
                names[0]
            )));
        }
        for (j, n) in names.iter().enumerate() {
            if n.is_empty() {
                return Err(format(format!(
                    "column {} of the header has no name",
                    j + 1
                )));
            }
            if names[..j].contains(n) {
                return Err(format(format!(
                    "column \"{n}\" appears twice in the header"
                )));
            }
        }
        let mut table = InputTable {
            source: source.to_string(),
            names: names[1..].to_vec(),
            time: Vec::new(),
            columns: vec![Vec::new(); names.len() - 1],
            lines: Vec::new(),
        };
        for (i, line) in lines {
            if line.trim().is_empty() {
                continue;
            }
            let line_no = i + 1;
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != names.len() {
                return Err(format(format!(
                    "line {line_no} has {} values, the header {} columns",
                    cells.len(),
                    names.len()
                )));
            }
            for (j, cell) in cells.iter().enumerate() {
                let bad = |why: String| InputError::Value {
                    path: source.to_string(),
                    line: line_no,
                    column: names[j].clone(),
                    why,
                };
                let x: f64 = cell
                    .trim()
                    .parse()
                    .map_err(|_| bad(format!("\"{}\" is not a number", cell.trim())))?;
                if !x.is_finite() {
                    return Err(bad(format!("{} is not a finite number", cell.trim())));
                }
                if j == 0 {
                    if let Some(prev) = table.time.last().filter(|p| x < **p) {
                        return Err(bad(format!(
                            "time {x} is before the previous row's {prev}: rows must be in time order"
                        )));
                    }
                    table.time.push(x);
                } else {
                    table.columns[j - 1].push(x);
                }
            }
            table.lines.push(line_no);
        }
        if table.time.is_empty() {
            return Err(format("no rows after the header".into()));
        }
        Ok(table)
    }
}

/// Python's `math.isclose` with its defaults (relative 1e-9, absolute 0), as fmpy uses it.
pub(crate) fn isclose(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// numpy's `searchsorted(t, x)` (side left): the first index with `x <= t[i]`.
fn search_left(t: &[f64], x: f64) -> usize {
    t.partition_point(|v| *v < x)
}

/// The row a piecewise-constant signal takes at `time` (fmpy's `Input.interpolate`, discrete).
fn discrete_row(t: &[f64], time: f64, after_event: bool) -> usize {
    let n = t.len();
    if n < 2 {
        return 0;
    }
    let i0 = search_left(t, time);
    if i0 == 0 {
        return 0;
    }
    if i0 == n {
        return n - 1;
    }
    let mut i = i0 - 1;
    if after_event {
        while i + 1 < n && (t[i + 1] < time || isclose(time, t[i + 1])) {
            i += 1;
        }
    }
    i
}

/// Where a continuous signal is read at `time` (fmpy's `Input.interpolate`, continuous).
#[derive(Debug, PartialEq)]
enum Pick {
    Row(usize),
    /// `w0 * v[i] + w1 * v[i + 1]`.
    Lerp {
        i: usize,
        w0: f64,
        w1: f64,
    },
}

fn continuous_pick(t: &[f64], time: f64, after_event: bool) -> Pick {
    let n = t.len();
    if n < 2 {
        return Pick::Row(0);
    }
    let mut i0 = search_left(t, time);
    if i0 == 0 {
        return Pick::Row(0);
    }
    if i0 == n {
        return Pick::Row(n - 1);
    }
    if isclose(time, t[i0]) && i0 < n - 1 && isclose(t[i0], t[i0 + 1]) {
        if after_event {
            while i0 < n - 1 && isclose(t[i0], t[i0 + 1]) {
                i0 += 1;
            }
        }
        return Pick::Row(i0);
    }
    let i = i0 - 1;
    let (t0, t1) = (t[i], t[i + 1]);
    let w0 = (t1 - time) / (t1 - t0);
    Pick::Lerp {
        i,
        w0,
        w1: 1.0 - w0,
    }
}

/// The values of one piecewise-constant column, typed.
enum Held {
    Real(Vec<f64>),
    Integer(Vec<i32>),
    Boolean(Vec<bool>),
}

/// An input table checked against one FMU's variables, ready to set.
pub(crate) struct BoundInput {
    time: Vec<f64>,
    /// Sorted event times (fmpy's `Input.findEvents`, without its `inf`).
    events: Vec<f64>,
    cont_vrs: Vec<u32>,
    cont_cols: Vec<Vec<f64>>,
    cont_buf: Vec<f64>,
    held: Vec<(u32, Held)>,
    /// The inputs of the FMU the table has no column for (fmpy warns about them).
    pub missing: Vec<String>,
}

impl BoundInput {
    /// Checks `table` against `md` (see the module docs) and types its values.
    pub(crate) fn bind(table: &InputTable, md: &ModelDescription) -> Result<Self, InputError> {
        let model = &md.model_name;
        let column_err = |column: &str, why: String| InputError::Column {
            path: table.source.clone(),
            column: column.to_string(),
            why,
        };
        let mut cont_vrs = Vec::new();
        let mut cont_cols = Vec::new();
        let mut held = Vec::new();
        let mut event_cols: Vec<&[f64]> = Vec::new();
        for (name, col) in table.names.iter().zip(&table.columns) {
            let v = md
                .variable(name)
                .ok_or_else(|| column_err(name, format!("{model} has no variable \"{name}\"")))?;
            let variability = v.effective_variability();
            if v.causality != Causality::Input && variability != Variability::Tunable {
                return Err(column_err(
                    name,
                    format!(
                        "{model}.{name} is a {} {variability} variable: only inputs and tunable \
                         variables take values from an input file",
                        v.causality
                    ),
                ));
            }
            let discrete = matches!(variability, Variability::Discrete | Variability::Tunable);
            if discrete {
                event_cols.push(col);
            }
            let bad = |i: usize, why: String| InputError::Value {
                path: table.source.clone(),
                line: table.lines[i],
                column: name.clone(),
                why,
            };
            match v.var_type() {
                VarType::Real if !discrete => {
                    cont_vrs.push(v.value_reference);
                    cont_cols.push(col.clone());
                }
                VarType::Real => held.push((v.value_reference, Held::Real(col.clone()))),
                VarType::Integer => {
                    let mut ints = Vec::with_capacity(col.len());
                    for (i, x) in col.iter().enumerate() {
                        match typed_value(md, v, &Literal::Real(*x)) {
                            Ok(Value::Integer(k)) => ints.push(k),
                            Ok(_) => unreachable!("an Integer variable types to an Integer"),
                            Err(why) => return Err(bad(i, format!("{model}.{name}: {why}"))),
                        }
                    }
                    held.push((v.value_reference, Held::Integer(ints)));
                }
                VarType::Boolean => {
                    let mut bools = Vec::with_capacity(col.len());
                    for (i, x) in col.iter().enumerate() {
                        if *x == 0.0 || *x == 1.0 {
                            bools.push(*x == 1.0);
                        } else {
                            return Err(bad(
                                i,
                                format!("{model}.{name} is Boolean: {x} is neither 0 nor 1"),
                            ));
                        }
                    }
                    held.push((v.value_reference, Held::Boolean(bools)));
                }
                VarType::String => {
                    return Err(column_err(
                        name,
                        format!(
                            "{model}.{name} is a String: an input file takes Real, Integer, \
                             Enumeration and Boolean values"
                        ),
                    ));
                }
            }
        }
        let t = &table.time;
        let mut events = Vec::new();
        for i in 1..t.len() {
            if t[i] - t[i - 1] == 0.0 {
                events.push(t[i]);
            }
            if event_cols.iter().any(|c| c[i] - c[i - 1] != 0.0) {
                events.push(t[i]);
            }
        }
        events.sort_by(f64::total_cmp);
        events.dedup();
        let missing = md
            .model_variables
            .iter()
            .filter(|v| v.causality == Causality::Input && !table.names.contains(&v.name))
            .map(|v| v.name.clone())
            .collect();
        Ok(BoundInput {
            time: t.clone(),
            events,
            cont_buf: vec![0.0; cont_vrs.len()],
            cont_vrs,
            cont_cols,
            held,
            missing,
        })
    }

    /// The first event after `time` (not within `isclose` of it), else infinity.
    pub(crate) fn next_event(&self, time: f64) -> f64 {
        self.events
            .iter()
            .copied()
            .find(|e| *e > time && !isclose(*e, time))
            .unwrap_or(f64::INFINITY)
    }

    /// Sets every signal's value at `time`; `after_event`: at a step of a signal, the value
    /// after it (fmpy passes false in initialization mode, true before each step).
    pub(crate) fn apply<D: Driver + ?Sized>(
        &mut self,
        inst: &mut D,
        time: f64,
        after_event: bool,
    ) -> Result<(), FmuError> {
        if !self.cont_vrs.is_empty() {
            match continuous_pick(&self.time, time, after_event) {
                Pick::Row(i) => {
                    for (b, c) in self.cont_buf.iter_mut().zip(&self.cont_cols) {
                        *b = c[i];
                    }
                }
                Pick::Lerp { i, w0, w1 } => {
                    for (b, c) in self.cont_buf.iter_mut().zip(&self.cont_cols) {
                        *b = w0 * c[i] + w1 * c[i + 1];
                    }
                }
            }
            inst.set_real(&self.cont_vrs, &self.cont_buf)?;
        }
        if !self.held.is_empty() {
            let i = discrete_row(&self.time, time, after_event);
            for (vr, values) in &self.held {
                match values {
                    Held::Real(v) => inst.set_real(&[*vr], &[v[i]])?,
                    Held::Integer(v) => inst.set_integer(&[*vr], &[v[i]])?,
                    Held::Boolean(v) => inst.set_boolean(&[*vr], &[v[i]])?,
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_fmpy_csv() {
        let t = InputTable::parse_csv("in.csv", "\"time\",\"u\", n\n0,1,0\n0.5, 2 ,1\n\n1,3e0,1\n")
            .unwrap();
        assert_eq!(t.names, ["u", "n"]);
        assert_eq!(t.time, [0.0, 0.5, 1.0]);
        assert_eq!(t.columns, [vec![1.0, 2.0, 3.0], vec![0.0, 1.0, 1.0]]);
        assert_eq!(t.lines, [2, 3, 5]);
    }

    #[test]
    fn refuses_bad_files_naming_line_and_column() {
        let err = |text: &str| {
            InputTable::parse_csv("in.csv", text)
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            err("t,u\n0,1\n"),
            "in.csv: the first column is \"t\", expected \"time\" (fmpy's input format)"
        );
        assert_eq!(
            err(""),
            "in.csv: empty file: expected a header \"time\",NAME,..."
        );
        assert_eq!(err("time,u\n"), "in.csv: no rows after the header");
        assert_eq!(
            err("time,u,u\n0,1,2\n"),
            "in.csv: column \"u\" appears twice in the header"
        );
        assert_eq!(
            err("time,u\n0,1\n1\n"),
            "in.csv: line 3 has 1 values, the header 2 columns"
        );
        assert_eq!(
            err("time,u\n0,1\n1,x\n"),
            "in.csv line 3, column \"u\": \"x\" is not a number"
        );
        assert_eq!(
            err("time,u\n0,nan\n"),
            "in.csv line 2, column \"u\": nan is not a finite number"
        );
        assert_eq!(
            err("time,u\n1,1\n0.5,1\n"),
            "in.csv line 3, column \"time\": time 0.5 is before the previous row's 1: rows must be in time order"
        );
    }

    #[test]
    fn picks_like_fmpy_interpolate() {
        let t = [0.0, 1.0, 1.0, 2.0];
        // Before, after, between, at a row, at the repeated time before and after the step.
        assert_eq!(continuous_pick(&t, -1.0, true), Pick::Row(0));
        assert_eq!(continuous_pick(&t, 3.0, true), Pick::Row(3));
        assert_eq!(
            continuous_pick(&t, 0.25, true),
            Pick::Lerp {
                i: 0,
                w0: 0.75,
                w1: 0.25
            }
        );
        assert_eq!(continuous_pick(&t, 1.0, false), Pick::Row(1));
        assert_eq!(continuous_pick(&t, 1.0, true), Pick::Row(2));
        assert_eq!(
            continuous_pick(&t, 2.0, true),
            Pick::Lerp {
                i: 2,
                w0: 0.0,
                w1: 1.0
            }
        );
        // Zero-order hold: the last row at or before the time, after the event when asked.
        assert_eq!(discrete_row(&t, 0.0, true), 0);
        assert_eq!(discrete_row(&t, 0.5, true), 0);
        assert_eq!(discrete_row(&t, 1.0, false), 0);
        assert_eq!(discrete_row(&t, 1.0, true), 2);
        assert_eq!(discrete_row(&t, 1.0 + 1e-12, true), 2);
        assert_eq!(discrete_row(&t, 2.5, true), 3);
        assert_eq!(discrete_row(&[4.0], 9.0, true), 0);
    }
}
