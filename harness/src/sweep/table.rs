//! The per-run CSV of a sweep (docs/sweeps.md §4): its columns, the formatting of a row, the
//! reading of an existing file for `--resume` (docs/sweeps.md §5), and the summary per
//! controller (docs/sweeps.md §6). `scripts/sweep.py` writes the same columns.

use std::collections::HashMap;
use std::path::Path;

use study_metrics::Metrics;

use super::SweepError;
use super::definition::Definition;
use super::generator::{Conditions, Wind};

/// The first columns: what was run.
pub const LEAD: [&str; 4] = ["run", "controller", "tuning", "stop_time"];
/// The drawn wind (empty where the run's wind model has no such value).
pub const WIND_COLUMNS: [&str; 5] = [
    "wind_model",
    "wind_seed",
    "wind_intensity",
    "wind_vmax",
    "wind_dir_deg",
];
/// The metric columns: the fields of `Metrics` in the order of the JSON lines (docs/metrics.md
/// §9, `fmu/model/data/paper.toml`; a test checks the two lists agree).
pub const METRIC_FIELDS: [&str; 11] = [
    "iae",
    "rmse",
    "max_err",
    "violations",
    "violations_paper",
    "worst_violation",
    "effort",
    "step_us_p50",
    "step_us_p99",
    "step_us_max",
    "solver_failures",
];
/// The last columns: how the run ended and what it cost.
pub const TAIL: [&str; 3] = ["diverged_at", "wall_time", "error"];

/// The columns of `def`'s CSV: [`LEAD`], [`WIND_COLUMNS`], `f_<p>` for each of
/// `mismatch.parameters`, the metrics (docs/metrics.md §9 order), [`TAIL`].
pub fn header(def: &Definition) -> Vec<String> {
    LEAD.iter()
        .chain(WIND_COLUMNS.iter())
        .map(|s| s.to_string())
        .chain(def.mismatch.parameters.iter().map(|p| format!("f_{p}")))
        .chain(
            METRIC_FIELDS
                .iter()
                .chain(TAIL.iter())
                .map(|s| s.to_string()),
        )
        .collect()
}

/// One value of a condition column.
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    Empty,
    Int(i64),
    Real(f64),
    Text(&'static str),
}

impl Cell {
    /// As written into the CSV: floats as the shortest decimal that reads back (Rust's `{:?}`,
    /// Python's `repr`), an empty field for [`Cell::Empty`].
    pub fn csv(&self) -> String {
        match self {
            Cell::Empty => String::new(),
            Cell::Int(i) => i.to_string(),
            Cell::Real(v) => format!("{v:?}"),
            Cell::Text(s) => (*s).to_string(),
        }
    }

    /// As a JSON value (`null` for [`Cell::Empty`]).
    pub fn json(&self) -> String {
        match self {
            Cell::Empty => "null".into(),
            Cell::Int(i) => i.to_string(),
            Cell::Real(v) => serde_json::to_string(v).unwrap_or_else(|_| "null".into()),
            Cell::Text(s) => serde_json::to_string(s).unwrap_or_else(|_| "null".into()),
        }
    }

    /// Whether a field read from a CSV holds this value (numbers compared as numbers, so a
    /// file written by either implementation matches).
    pub fn matches(&self, field: &str) -> bool {
        match self {
            Cell::Empty => field.is_empty(),
            Cell::Int(i) => field.parse::<i64>().is_ok_and(|v| v == *i),
            Cell::Real(v) => field
                .parse::<f64>()
                .is_ok_and(|f| f.to_bits() == v.to_bits()),
            Cell::Text(s) => field == *s,
        }
    }
}

/// The condition columns of a run: [`WIND_COLUMNS`] then the factors.
pub fn condition_cells(c: &Conditions) -> Vec<Cell> {
    let mut cells = vec![Cell::Text(c.wind.kind().name())];
    cells.extend(match c.wind {
        Wind::None => [Cell::Empty, Cell::Empty, Cell::Empty, Cell::Empty],
        Wind::Gust {
            speed,
            direction_deg,
        } => [
            Cell::Empty,
            Cell::Empty,
            Cell::Real(speed),
            Cell::Real(direction_deg),
        ],
        Wind::Dryden { seed, intensity } => [
            Cell::Int(seed.into()),
            Cell::Real(intensity),
            Cell::Empty,
            Cell::Empty,
        ],
    });
    cells.extend(c.factors.iter().map(|f| Cell::Real(*f)));
    cells
}

/// The `--list-conditions` line of a run: `run`, then the condition columns by name.
pub fn conditions_json(def: &Definition, c: &Conditions) -> String {
    let names = WIND_COLUMNS
        .iter()
        .map(|s| s.to_string())
        .chain(def.mismatch.parameters.iter().map(|p| format!("f_{p}")));
    let mut s = format!("{{\"run\":{}", c.run);
    for (n, cell) in names.zip(condition_cells(c)) {
        s.push_str(&format!(",\"{n}\":{}", cell.json()));
    }
    s.push('}');
    s
}

/// How one run ended.
#[derive(Clone, Debug)]
pub enum Outcome {
    /// The metrics; `diverged_at` is the time (s) at which a run stopped early.
    Metrics {
        metrics: Metrics,
        diverged_at: Option<f64>,
    },
    /// A run that could not be evaluated (the FMU failure, in one line).
    Error(String),
}

/// One row of the CSV, as its text fields.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub fields: Vec<String>,
}

fn real(v: f64) -> String {
    format!("{v:?}")
}

impl Row {
    /// The row of `controller` on `c`.
    pub fn new(
        def: &Definition,
        c: &Conditions,
        controller: &str,
        outcome: &Outcome,
        wall_time: f64,
    ) -> Self {
        let mut f = vec![
            c.run.to_string(),
            controller.to_string(),
            def.tuning.clone(),
            real(def.stop_time),
        ];
        f.extend(condition_cells(c).iter().map(Cell::csv));
        match outcome {
            Outcome::Metrics {
                metrics: m,
                diverged_at,
            } => {
                f.extend([
                    real(m.iae),
                    real(m.rmse),
                    real(m.max_err),
                    m.violations.to_string(),
                    m.violations_paper.to_string(),
                    real(m.worst_violation),
                    real(m.effort),
                    real(m.step_us_p50),
                    real(m.step_us_p99),
                    real(m.step_us_max),
                    m.solver_failures.to_string(),
                    diverged_at.map(real).unwrap_or_default(),
                    real(wall_time),
                    String::new(),
                ]);
            }
            Outcome::Error(e) => {
                f.extend(std::iter::repeat_n(String::new(), METRIC_FIELDS.len() + 1));
                f.push(real(wall_time));
                // One line per record, so a torn last line is the only partial record.
                f.push(e.replace(['\r', '\n'], " "));
            }
        }
        Row { fields: f }
    }

    pub fn run(&self) -> usize {
        self.fields[0].parse().unwrap_or(usize::MAX)
    }

    pub fn controller(&self) -> &str {
        &self.fields[1]
    }

    fn col(&self, header: &[String], name: &str) -> &str {
        header
            .iter()
            .position(|h| h == name)
            .map_or("", |i| self.fields[i].as_str())
    }
}

fn csv_err(path: &Path, e: impl std::fmt::Display) -> SweepError {
    SweepError::Csv {
        path: path.display().to_string(),
        msg: e.to_string(),
    }
}

/// Appends rows to the CSV, each flushed to the file as soon as it is written.
pub struct CsvSink {
    path: std::path::PathBuf,
    w: csv::Writer<std::fs::File>,
}

impl CsvSink {
    /// A new file with the header (truncating an existing one).
    pub fn create(path: &Path, header: &[String]) -> Result<Self, SweepError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| csv_err(dir, e))?;
        }
        let file = std::fs::File::create(path).map_err(|e| csv_err(path, e))?;
        let mut s = Self::over(path, file);
        s.w.write_record(header).map_err(|e| csv_err(path, e))?;
        s.w.flush().map_err(|e| csv_err(path, e))?;
        Ok(s)
    }

    /// Appends to an existing file cut to its first `len` bytes (its whole records).
    pub fn append(path: &Path, len: u64) -> Result<Self, SweepError> {
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| csv_err(path, e))?;
        file.set_len(len).map_err(|e| csv_err(path, e))?;
        Ok(Self::over(path, file))
    }

    fn over(path: &Path, file: std::fs::File) -> Self {
        Self {
            path: path.to_path_buf(),
            w: csv::WriterBuilder::new()
                .terminator(csv::Terminator::Any(b'\n'))
                .from_writer(file),
        }
    }

    pub fn write(&mut self, row: &Row) -> Result<(), SweepError> {
        self.w
            .write_record(&row.fields)
            .map_err(|e| csv_err(&self.path, e))?;
        self.w.flush().map_err(|e| csv_err(&self.path, e))
    }
}

/// Writes `rows` after the header into `path` through a temporary file and a rename, so the
/// file is whole at every moment.
pub fn rewrite(path: &Path, header: &[String], rows: &[Row]) -> Result<(), SweepError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    {
        let mut s = CsvSink::create(&tmp, header)?;
        for r in rows {
            s.w.write_record(&r.fields).map_err(|e| csv_err(&tmp, e))?;
        }
        s.w.flush().map_err(|e| csv_err(&tmp, e))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| csv_err(path, e))
}

/// The rows of an existing CSV for `--resume`, and the byte length of its whole records (a
/// last line without its newline, torn by a kill, is dropped). Every row must belong to this
/// sweep: the same columns, one of its runs and controllers, its tuning and stop time, and the
/// conditions this sweep draws for that run (docs/sweeps.md §5). `None` if there is no file
/// or it is empty.
pub fn read_existing(
    path: &Path,
    header: &[String],
    def: &Definition,
    conditions: &[Conditions],
) -> Result<Option<(Vec<Row>, u64)>, SweepError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(csv_err(path, e)),
    };
    let whole = bytes.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
    if whole == 0 {
        return Ok(None);
    }
    let at = |line: u64, msg: String| SweepError::Resume {
        path: path.display().to_string(),
        line,
        msg,
    };
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(&bytes[..whole]);
    let mut records = rd.records();
    let first = match records.next() {
        Some(r) => r.map_err(|e| csv_err(path, e))?,
        None => return Ok(None),
    };
    let found: Vec<&str> = first.iter().collect();
    if found != header.iter().map(String::as_str).collect::<Vec<_>>() {
        let i = found
            .iter()
            .zip(header)
            .position(|(a, b)| a != b)
            .unwrap_or(found.len().min(header.len()));
        let what = match (found.get(i), header.get(i)) {
            (Some(f), Some(h)) => format!("column {} is `{f}`, this sweep's is `{h}`", i + 1),
            (None, Some(h)) => format!("column {} (`{h}`) is missing", i + 1),
            (Some(f), None) => format!("column {} (`{f}`) is not this sweep's", i + 1),
            (None, None) => unreachable!("the headers differ"),
        };
        return Err(at(
            1,
            format!("not this sweep's columns ({what}; mismatch.parameters must be the same)"),
        ));
    }
    let cond_cols = LEAD.len()..LEAD.len() + WIND_COLUMNS.len() + def.mismatch.parameters.len();
    let mut seen: HashMap<(usize, String), u64> = HashMap::new();
    let mut rows = Vec::new();
    for rec in records {
        let rec = rec.map_err(|e| csv_err(path, e))?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.len() != header.len() {
            return Err(at(
                line,
                format!("{} fields, expected {}", rec.len(), header.len()),
            ));
        }
        let row = Row {
            fields: rec.iter().map(String::from).collect(),
        };
        let run = row.fields[0]
            .parse::<usize>()
            .ok()
            .filter(|r| *r < def.runs)
            .ok_or_else(|| {
                at(
                    line,
                    format!(
                        "run `{}` is not one of this sweep's runs 0..{}",
                        row.fields[0],
                        def.runs - 1
                    ),
                )
            })?;
        if !def.controllers.iter().any(|c| c == row.controller()) {
            return Err(at(
                line,
                format!(
                    "controller `{}` is not one of this sweep's ({})",
                    row.controller(),
                    def.controllers.join(", ")
                ),
            ));
        }
        if row.fields[2] != def.tuning {
            return Err(at(
                line,
                format!(
                    "tuning `{}`, this sweep's is `{}`",
                    row.fields[2], def.tuning
                ),
            ));
        }
        if !Cell::Real(def.stop_time).matches(&row.fields[3]) {
            return Err(at(
                line,
                format!(
                    "stop_time {}, this sweep's is {}",
                    row.fields[3],
                    real(def.stop_time)
                ),
            ));
        }
        for (i, cell) in cond_cols.clone().zip(condition_cells(&conditions[run])) {
            if !cell.matches(&row.fields[i]) {
                return Err(at(
                    line,
                    format!(
                        "run {run} has {} = `{}`, this sweep draws `{}` (another seed or definition?)",
                        header[i],
                        row.fields[i],
                        cell.csv()
                    ),
                ));
            }
        }
        let key = (run, row.controller().to_string());
        if let Some(prev) = seen.insert(key, line) {
            return Err(at(
                line,
                format!("run {run}, {} is already on line {prev}", row.controller()),
            ));
        }
        rows.push(row);
    }
    Ok(Some((rows, whole as u64)))
}

/// Sorts rows by run, then by the order of `def.controllers`.
pub fn sort(rows: &mut [Row], def: &Definition) {
    let order = |c: &str| def.controllers.iter().position(|x| x == c);
    rows.sort_by_key(|r| (r.run(), order(r.controller())));
}

/// Nearest-rank percentile (docs/metrics.md §5) of sorted values.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// The summary per controller (docs/sweeps.md §6), over `rows` in CSV order; `sweep.py`
/// prints the same text for the same rows.
pub fn summary(rows: &[Row], header: &[String], def: &Definition) -> String {
    let head = format!(
        "{:<10} {:>4} {:>6} {:>8} {:>9} {:>9} {:>9} {:>9} {:>8} {:>10} {:>8} {:>8} {:>12}",
        "controller",
        "ok",
        "errors",
        "diverged",
        "IAE mean",
        "IAE p95",
        "IAE worst",
        "viol mean",
        "viol p95",
        "viol worst",
        "T1 mean",
        "T1 worst",
        "solver fails"
    );
    let mut lines = vec![head.clone(), "-".repeat(head.len())];
    let num = |r: &Row, c: &str| r.col(header, c).parse::<f64>().unwrap_or(f64::NAN);
    for c in &def.controllers {
        let all: Vec<&Row> = rows.iter().filter(|r| r.controller() == c).collect();
        let ok: Vec<&Row> = all
            .iter()
            .copied()
            .filter(|r| r.col(header, "error").is_empty())
            .collect();
        let errors = all.len() - ok.len();
        let diverged = ok
            .iter()
            .filter(|r| !r.col(header, "diverged_at").is_empty())
            .count();
        if ok.is_empty() {
            lines.push(format!(
                "{c:<10} {:>4} {errors:>6} {diverged:>8}   (no run with metrics)",
                0
            ));
            continue;
        }
        let mean = |v: &[f64]| {
            let mut s = 0.0;
            for x in v {
                s += x;
            }
            s / v.len() as f64
        };
        let sorted = |name: &str| {
            let mut v: Vec<f64> = ok.iter().map(|r| num(r, name)).collect();
            let m = mean(&v);
            v.sort_by(f64::total_cmp);
            (v, m)
        };
        let (iae, iae_mean) = sorted("iae");
        let (vio, vio_mean) = sorted("violations");
        let (t1, t1_mean) = sorted("violations_paper");
        let fails: f64 = ok.iter().map(|r| num(r, "solver_failures")).sum();
        lines.push(format!(
            "{c:<10} {:>4} {errors:>6} {diverged:>8} {:>9} {:>9} {:>9} {vio_mean:>9.1} {:>8.0} {:>10.0} {t1_mean:>8.1} {:>8.0} {fails:>12.0}",
            ok.len(),
            crate::scorecard::figure(iae_mean, 4),
            crate::scorecard::figure(percentile(&iae, 95.0), 4),
            crate::scorecard::figure(iae[iae.len() - 1], 4),
            percentile(&vio, 95.0),
            vio[vio.len() - 1],
            t1[t1.len() - 1],
        ));
    }
    lines.push(
        "ok: runs with metrics (diverged ones among them, their last error held: docs/metrics.md §7); \
         errors: runs that could not be evaluated (the CSV's error column)."
            .into(),
    );
    lines.push(
        "p95: nearest rank. viol: samples breaking the enforced bounds; T1: the printed Table 1."
            .into(),
    );
    lines.join("\n") + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metric_columns_are_the_metrics_of_paper_toml() {
        assert_eq!(METRIC_FIELDS, quad_model::paper::study::METRICS);
    }

    #[test]
    fn percentile_is_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 95.0), 95.0);
        assert_eq!(percentile(&[1.0, 2.0, 3.0], 95.0), 3.0);
        assert_eq!(percentile(&[1.0, 2.0, 3.0], 50.0), 2.0);
    }

    #[test]
    fn cells_read_back_from_either_writer() {
        assert!(Cell::Real(1e-7).matches("1e-07"));
        assert!(Cell::Real(1e-7).matches("1e-7"));
        assert!(Cell::Real(0.1).matches("0.1"));
        assert!(!Cell::Real(0.1).matches("0.10000000000000002"));
        assert!(Cell::Int(-3).matches("-3"));
        assert!(Cell::Empty.matches(""));
        assert!(!Cell::Empty.matches("0"));
        assert_eq!(Cell::Real(10.0).csv(), "10.0");
        assert_eq!(Cell::Real(2.5).json(), "2.5");
        assert_eq!(Cell::Empty.json(), "null");
    }
}
