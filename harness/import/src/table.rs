//! A recorded time series: named columns of f64, one row per communication point, written as
//! CSV in fmpy's layout (a header of quoted names, `"time"` first).

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// How a column is written: fmpy's CSV writes `str()` of a numpy scalar, so Integer (and
/// Enumeration) values appear without a fraction and Boolean values as `True` / `False`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ColumnKind {
    #[default]
    Real,
    Integer,
    Boolean,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    pub names: Vec<String>,
    /// One per column.
    pub kinds: Vec<ColumnKind>,
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    pub fn new(names: Vec<String>) -> Self {
        let kinds = vec![ColumnKind::Real; names.len()];
        Self {
            names,
            kinds,
            rows: Vec::new(),
        }
    }

    /// A table with the given column kinds.
    pub fn with_kinds(names: Vec<String>, kinds: Vec<ColumnKind>) -> Self {
        debug_assert_eq!(names.len(), kinds.len());
        Self {
            names,
            kinds,
            rows: Vec::new(),
        }
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// A column by name, or an error naming the missing column.
    pub fn col(&self, name: &str) -> Result<Vec<f64>, String> {
        let i = self
            .index(name)
            .ok_or_else(|| format!("the recording has no column '{name}'"))?;
        Ok(self.rows.iter().map(|r| r[i]).collect())
    }

    pub fn push(&mut self, row: Vec<f64>) {
        debug_assert_eq!(row.len(), self.names.len());
        self.rows.push(row);
    }

    /// fmpy's CSV: `"time","x",...` then one line per row. Reals are written like Python's
    /// `repr` (shortest round-trip), so a reader gets the exact f64 back.
    pub fn write_csv(&self, path: &Path) -> Result<(), String> {
        let err = |e: std::io::Error| format!("{}: {e}", path.display());
        let file = create_file(path).map_err(err)?;
        self.write_csv_to(std::io::BufWriter::new(file))
            .map_err(err)
    }

    /// The CSV to any writer (stdout for `harness simulate` without `--output`).
    pub fn write_csv_to<W: Write>(&self, mut w: W) -> std::io::Result<()> {
        writeln!(w, "{}", header_line(&self.names))?;
        let mut line = String::new();
        for row in &self.rows {
            line.clear();
            push_row(&mut line, row, &self.kinds);
            w.write_all(line.as_bytes())?;
        }
        w.flush()
    }
}

fn create_file(path: &Path) -> std::io::Result<std::fs::File> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::File::create(path)
}

fn header_line(names: &[String]) -> String {
    let header: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    header.join(",")
}

/// One CSV line (with its newline) of `row`, appended to `line`.
fn push_row(line: &mut String, row: &[f64], kinds: &[ColumnKind]) {
    let mut buf = ryu::Buffer::new();
    for (i, v) in row.iter().enumerate() {
        if i > 0 {
            line.push(',');
        }
        match kinds.get(i).copied().unwrap_or_default() {
            ColumnKind::Integer if v.is_finite() => {
                let _ = write!(line, "{}", *v as i64);
            }
            ColumnKind::Boolean => line.push_str(if *v != 0.0 { "True" } else { "False" }),
            _ => push_real(line, &mut buf, *v),
        }
    }
    line.push('\n');
}

/// Python's `repr` of a float: shortest round-trip digits, `1.0` for integral values,
/// `1e-05` / `1e+20` in exponent form.
pub fn format_real(v: f64) -> String {
    let mut s = String::new();
    push_real(&mut s, &mut ryu::Buffer::new(), v);
    s
}

/// [`format_real`] appended to `out`. ryu finds the shortest round-trip digits; they are laid
/// out as Python's `repr` does: positional for decimal exponents -4 to 15, else `d.ddde+XX`.
fn push_real(out: &mut String, buf: &mut ryu::Buffer, v: f64) {
    if v.is_nan() {
        out.push_str("nan");
        return;
    }
    if v.is_infinite() {
        out.push_str(if v > 0.0 { "inf" } else { "-inf" });
        return;
    }
    if v.is_sign_negative() {
        out.push('-');
    }
    let s = buf.format_finite(v.abs()).as_bytes();
    // The significant digits and the decimal exponent of the first one.
    let (mant, exp) = match s.iter().position(|&c| c == b'e') {
        Some(i) => {
            let e: i32 = std::str::from_utf8(&s[i + 1..])
                .ok()
                .and_then(|t| t.parse().ok())
                .unwrap_or(0);
            (&s[..i], e)
        }
        None => (s, 0),
    };
    let point = mant.iter().position(|&c| c == b'.').unwrap_or(mant.len());
    let mut digits = [0u8; 40];
    let mut n = 0;
    let mut p = exp + point as i32 - 1;
    for &c in mant.iter().filter(|c| c.is_ascii_digit()) {
        if n == 0 && c == b'0' {
            p -= 1;
            continue;
        }
        if n < digits.len() {
            digits[n] = c;
            n += 1;
        }
    }
    while n > 0 && digits[n - 1] == b'0' {
        n -= 1;
    }
    if n == 0 {
        out.push_str("0.0");
        return;
    }
    let digits = &digits[..n];
    fn text(d: &[u8]) -> &str {
        std::str::from_utf8(d).unwrap_or("")
    }
    if (-4..16).contains(&p) {
        if p < 0 {
            out.push_str("0.");
            for _ in 0..(-p - 1) {
                out.push('0');
            }
            out.push_str(text(digits));
        } else {
            let int = p as usize + 1;
            if n <= int {
                out.push_str(text(digits));
                for _ in n..int {
                    out.push('0');
                }
                out.push_str(".0");
            } else {
                out.push_str(text(&digits[..int]));
                out.push('.');
                out.push_str(text(&digits[int..]));
            }
        }
    } else {
        out.push_str(text(&digits[..1]));
        if n > 1 {
            out.push('.');
            out.push_str(text(&digits[1..]));
        }
        let _ = write!(out, "e{}{:02}", if p < 0 { '-' } else { '+' }, p.abs());
    }
}

/// Where a run's rows go as they are recorded ([`crate::master::Master::run_with`],
/// [`crate::simulate::simulate_with`]). A write error is the sink's to keep and report: the
/// run goes on.
pub trait RowSink {
    /// The columns, once, before the first row.
    fn begin(&self, names: &[String], kinds: &[ColumnKind]);
    fn row(&self, row: &[f64]);
}

/// Rows written between two flushes at most.
pub const FLUSH_ROWS: usize = 256;
/// A background thread flushes rows older than this (a hung FMU leaves them on disk).
pub const FLUSH_PERIOD: std::time::Duration = std::time::Duration::from_millis(100);

enum Target {
    File(PathBuf),
    Stdout,
}

struct Stream {
    target: Target,
    out: Option<Box<dyn Write + Send>>,
    names: Vec<String>,
    kinds: Vec<ColumnKind>,
    rows: u64,
    unflushed: usize,
    line: String,
    error: Option<String>,
}

impl Stream {
    fn what(&self) -> String {
        match &self.target {
            Target::File(p) => p.display().to_string(),
            Target::Stdout => "stdout".into(),
        }
    }

    fn fail(&mut self, e: std::io::Error) {
        if self.error.is_none() {
            self.error = Some(format!("{}: {e}", self.what()));
        }
    }

    /// Creates the file and writes the header; false after an error.
    fn open(&mut self, shared: &Arc<Mutex<Stream>>) -> bool {
        if self.out.is_some() {
            return true;
        }
        if self.error.is_some() {
            return false;
        }
        let out: Box<dyn Write + Send> = match &self.target {
            Target::File(p) => match create_file(p) {
                Ok(f) => Box::new(std::io::BufWriter::with_capacity(1 << 16, f)),
                Err(e) => {
                    self.fail(e);
                    return false;
                }
            },
            Target::Stdout => Box::new(std::io::BufWriter::with_capacity(
                1 << 16,
                std::io::stdout(),
            )),
        };
        let mut out = out;
        if let Err(e) = writeln!(out, "{}", header_line(&self.names)) {
            self.fail(e);
            return false;
        }
        self.out = Some(out);
        self.unflushed = 1;
        spawn_flusher(Arc::downgrade(shared));
        true
    }

    fn flush(&mut self) {
        if self.unflushed == 0 {
            return;
        }
        self.unflushed = 0;
        if let Some(w) = self.out.as_mut()
            && let Err(e) = w.flush()
        {
            self.fail(e);
        }
    }
}

fn spawn_flusher(stream: std::sync::Weak<Mutex<Stream>>) {
    // Detached: it ends at the first tick after the stream is dropped.
    let _ = std::thread::Builder::new()
        .name("csv-flush".into())
        .spawn(move || {
            loop {
                std::thread::sleep(FLUSH_PERIOD);
                let Some(s) = stream.upgrade() else { return };
                s.lock().unwrap_or_else(|e| e.into_inner()).flush();
            }
        });
}

/// A CSV written as the rows come ([`RowSink`]): the file is created with its header at the
/// first row (a run that records nothing leaves no file, unless [`CsvStream::finish`] asks for
/// the header), rows are flushed every [`FLUSH_ROWS`] rows, by a background thread
/// [`FLUSH_PERIOD`] after they were written, and by [`CsvStream::finish`] (and on drop): a
/// crash, a hang or Ctrl-C of the host leaves the rows so far on disk. The text is exactly
/// [`Table::write_csv`]'s. Cheap to clone (one shared stream), e.g. for a Ctrl-C handler.
#[derive(Clone)]
pub struct CsvStream {
    shared: Arc<Mutex<Stream>>,
}

impl CsvStream {
    /// To `path` (its folder created if needed), or to stdout if `None`.
    pub fn new(path: Option<&Path>) -> CsvStream {
        let target = path.map_or(Target::Stdout, |p| Target::File(p.to_path_buf()));
        CsvStream {
            shared: Arc::new(Mutex::new(Stream {
                target,
                out: None,
                names: Vec::new(),
                kinds: Vec::new(),
                rows: 0,
                unflushed: 0,
                line: String::new(),
                error: None,
            })),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Stream> {
        // Rows are whole lines: a panic elsewhere cannot leave one half-appended.
        self.shared.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.lock().rows
    }

    /// Writes out every row so far; the rows written.
    pub fn flush(&self) -> u64 {
        let mut s = self.lock();
        s.unflushed = 1;
        s.flush();
        s.rows
    }

    /// Flushes; with `header`, a stream that got no row still writes its header (once
    /// [`RowSink::begin`] named the columns). The rows written, or the first write error.
    pub fn finish(&self, header: bool) -> Result<u64, String> {
        let mut s = self.lock();
        if header && s.out.is_none() && !s.names.is_empty() {
            s.open(&self.shared);
        }
        s.unflushed = 1;
        s.flush();
        match &s.error {
            Some(e) => Err(e.clone()),
            None => Ok(s.rows),
        }
    }
}

impl RowSink for CsvStream {
    fn begin(&self, names: &[String], kinds: &[ColumnKind]) {
        let mut s = self.lock();
        s.names = names.to_vec();
        s.kinds = kinds.to_vec();
    }

    fn row(&self, row: &[f64]) {
        let mut s = self.lock();
        if !s.open(&self.shared) {
            return;
        }
        let mut line = std::mem::take(&mut s.line);
        line.clear();
        push_row(&mut line, row, &s.kinds);
        let res = match s.out.as_mut() {
            Some(w) => w.write_all(line.as_bytes()),
            None => Ok(()),
        };
        s.line = line;
        match res {
            Ok(()) => {
                s.rows += 1;
                s.unflushed += 1;
                if s.unflushed >= FLUSH_ROWS {
                    s.flush();
                }
            }
            Err(e) => s.fail(e),
        }
    }
}

impl Drop for Stream {
    fn drop(&mut self) {
        self.unflushed = 1;
        self.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::format_real;

    #[test]
    fn reals_like_python_repr() {
        assert_eq!(format_real(1.0), "1.0");
        assert_eq!(format_real(0.01), "0.01");
        assert_eq!(format_real(1e-5), "1e-05");
        assert_eq!(format_real(-2.5e20), "-2.5e+20");
        assert_eq!(format_real(123.456), "123.456");
        let x = 0.1 + 0.2;
        assert_eq!(format_real(x).parse::<f64>().unwrap(), x);
    }

    /// The formatting before ryu (Rust's `{:?}`, whose thresholds are Python's), kept as the
    /// reference the ryu text must equal.
    fn by_debug(v: f64) -> String {
        if v.is_nan() {
            return "nan".into();
        }
        if v.is_infinite() {
            return if v > 0.0 { "inf".into() } else { "-inf".into() };
        }
        let s = format!("{v:?}");
        match s.find('e') {
            Some(i) => {
                let (mant, exp) = s.split_at(i);
                let exp = &exp[1..];
                let (sign, digits) = match exp.strip_prefix('-') {
                    Some(d) => ('-', d),
                    None => ('+', exp),
                };
                let mant = mant.strip_suffix(".0").unwrap_or(mant);
                format!("{mant}e{sign}{digits:0>2}")
            }
            None => s,
        }
    }

    #[test]
    fn ryu_text_equals_the_debug_text_but_for_ties() {
        let mut cases = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            1e-4,
            9.999e-5,
            1e-5,
            1e15,
            9.999999999999998e15,
            1e16,
            1e17,
            123456789.0,
            5e-324,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e100,
            1e-100,
            2.5e-7,
            0.30000000000000004,
        ];
        for e in -330..=310 {
            for m in [1.0, 1.5, 9.99, 2.0f64.sqrt()] {
                cases.push(m * 10f64.powi(e));
                cases.push(-m * 10f64.powi(e));
            }
        }
        // Random bit patterns (a fixed xorshift sequence) and random values of a run's scale.
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..300_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            cases.push(f64::from_bits(x));
            cases.push((x >> 11) as f64 / (1u64 << 53) as f64 * 20.0 - 10.0);
        }
        for v in cases {
            let (new, old) = (format_real(v), by_debug(v));
            if new != old {
                // Both shortest and round-trip: a decimal tie, which Rust's `{:?}` breaks
                // upwards and Python (and ryu) to the even digit.
                assert_eq!(new.len(), old.len(), "{v:e}: {new} vs {old}");
                assert_eq!(new.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{new}");
                assert_eq!(old.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{old}");
            }
        }
        // Python 3: repr(2**0.5 * 1e15) == '1414213562373095.2' (the value ends in .25).
        assert_eq!(format_real(2f64.sqrt() * 1e15), "1414213562373095.2");
    }
}
