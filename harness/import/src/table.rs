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

/// [`format_real`] appended to `out`. ryu finds the shortest round-trip digits and lays them
/// out positionally for decimal exponents -5 to 15 (`0.00001234`), else as `1.234e-7`; Python's
/// `repr` is positional for -4 to 15 only and writes its exponents signed, at least two digits
/// (`1.234e-07`). So ryu's text is taken as it is in the common case (no `e`, not `0.0000`), and
/// only the rest is laid out again from its digits (formatting was a third of a plant
/// `harness simulate`, docs/fmi.md §16.6).
fn push_real(out: &mut String, buf: &mut ryu::Buffer, v: f64) {
    if v.is_nan() {
        out.push_str("nan");
        return;
    }
    if v.is_infinite() {
        out.push_str(if v > 0.0 { "inf" } else { "-inf" });
        return;
    }
    let s = buf.format_finite(v);
    // Between 1e-3 and 1e15 both layouts are positional whatever the rounding of the last
    // digit, so the text needs no look; outside, it is looked at.
    let a = v.abs();
    if (1e-3..=1e15).contains(&a) {
        out.push_str(s);
        return;
    }
    let b = s.as_bytes();
    let unsigned = b.strip_prefix(b"-").unwrap_or(b);
    if !b.contains(&b'e') && !unsigned.starts_with(b"0.0000") {
        out.push_str(s);
        return;
    }
    push_real_relaid(out, s);
}

/// The cases of [`push_real`] where ryu's layout is not Python's: `s` (ryu's text of a finite
/// value) laid out again from its significant digits and decimal exponent.
fn push_real_relaid(out: &mut String, s: &str) {
    let (neg, s) = match s.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, s),
    };
    if neg {
        out.push('-');
    }
    let (mant, exp) = match s.split_once('e') {
        Some((m, e)) => (m, e.parse::<i32>().unwrap_or(0)),
        None => (s, 0),
    };
    let point = mant.find('.').unwrap_or(mant.len());
    // The significant digits (on the stack: at most 17 for an f64), and the decimal exponent
    // `p` of the first one.
    let mut buf = [0u8; 40];
    let mut len = 0;
    let mut p = exp + point as i32 - 1;
    for &c in mant.as_bytes().iter().filter(|c| c.is_ascii_digit()) {
        if len == 0 && c == b'0' {
            p -= 1;
            continue;
        }
        if len < buf.len() {
            buf[len] = c;
            len += 1;
        }
    }
    // ASCII digits only, so always valid UTF-8.
    let digits = std::str::from_utf8(&buf[..len])
        .unwrap_or("")
        .trim_end_matches('0');
    if digits.is_empty() {
        out.push_str("0.0");
        return;
    }
    let n = digits.len();
    if (-4..16).contains(&p) {
        if p < 0 {
            out.push_str("0.");
            for _ in 0..(-p - 1) {
                out.push('0');
            }
            out.push_str(digits);
        } else {
            let int = p as usize + 1;
            if n <= int {
                out.push_str(digits);
                for _ in n..int {
                    out.push('0');
                }
                out.push_str(".0");
            } else {
                out.push_str(&digits[..int]);
                out.push('.');
                out.push_str(&digits[int..]);
            }
        }
    } else {
        out.push_str(&digits[..1]);
        if n > 1 {
            out.push('.');
            out.push_str(&digits[1..]);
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
/// Rows older than this are flushed by the writer thread (a hung FMU leaves them on disk).
pub const FLUSH_PERIOD: std::time::Duration = std::time::Duration::from_millis(100);
/// Rows handed to the writer thread at a time.
const BATCH_ROWS: usize = 256;
/// Batches waiting for the writer at most: beyond, [`RowSink::row`] waits (bounded memory).
const MAX_QUEUED: usize = 4;

enum Target {
    File(PathBuf),
    Stdout,
}

/// The text side: the file, the formatting buffer and the counts. Written by whoever holds
/// its lock: the writer thread, or [`CsvStream::flush`] / [`CsvStream::finish`].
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
    fn open(&mut self) -> bool {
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
        true
    }

    /// One row, a whole line into the buffered file (so the file only ever holds whole
    /// lines); a flush every [`FLUSH_ROWS`] rows.
    fn write_row(&mut self, row: &[f64]) {
        if !self.open() {
            return;
        }
        let mut line = std::mem::take(&mut self.line);
        line.clear();
        push_row(&mut line, row, &self.kinds);
        let res = match self.out.as_mut() {
            Some(w) => w.write_all(line.as_bytes()),
            None => Ok(()),
        };
        self.line = line;
        match res {
            Ok(()) => {
                self.rows += 1;
                self.unflushed += 1;
                if self.unflushed >= FLUSH_ROWS {
                    self.flush();
                }
            }
            Err(e) => self.fail(e),
        }
    }

    /// The rows of a batch, `width` values each (the last one possibly shorter).
    fn write_batch(&mut self, values: &[f64], width: usize) {
        for row in values.chunks(width.max(1)) {
            self.write_row(row);
        }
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

impl Drop for Stream {
    fn drop(&mut self) {
        self.unflushed = 1;
        self.flush();
    }
}

/// The rows between the recording thread and the writer: a batch being filled, full batches
/// in order, and emptied buffers to reuse (so no row allocates).
struct Queue {
    /// Values per row: the columns [`RowSink::begin`] named.
    width: usize,
    filling: Vec<f64>,
    full: std::collections::VecDeque<Vec<f64>>,
    free: Vec<Vec<f64>>,
    /// The writer thread was started (or could not be: then `row` writes itself).
    started: bool,
    writer: bool,
    closing: bool,
}

impl Queue {
    /// The oldest rows not yet written: a full batch, else (with `partial`) the one filling.
    fn take(&mut self, partial: bool) -> Option<Vec<f64>> {
        if let Some(b) = self.full.pop_front() {
            return Some(b);
        }
        if partial && !self.filling.is_empty() {
            let next = self.free.pop().unwrap_or_default();
            return Some(std::mem::replace(&mut self.filling, next));
        }
        None
    }

    fn recycle(&mut self, mut b: Vec<f64>) {
        b.clear();
        if self.free.len() <= MAX_QUEUED {
            self.free.push(b);
        }
    }
}

struct Shared {
    /// Locked before `queue` wherever both are held, so rows are written in order.
    stream: Mutex<Stream>,
    queue: Mutex<Queue>,
    /// A batch is full, or the stream closes (the writer waits on it).
    ready: std::sync::Condvar,
    /// The queue has room again (a recording thread ahead of the writer waits on it).
    space: std::sync::Condvar,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // Rows are whole lines and batches whole rows: a panic elsewhere cannot leave either
    // half-done.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Shared {
    /// Writes the queued rows (with `partial`, the batch being filled too) into `s`.
    fn drain(&self, s: &mut Stream, partial: bool) {
        loop {
            let (batch, width) = {
                let mut q = lock(&self.queue);
                match q.take(partial) {
                    Some(b) => (b, q.width),
                    None => return,
                }
            };
            self.space.notify_all();
            s.write_batch(&batch, width);
            lock(&self.queue).recycle(batch);
        }
    }

    /// Every row recorded so far written and flushed.
    fn flush_all(&self, s: &mut Stream) {
        self.drain(s, true);
        s.unflushed = s.unflushed.max(1);
        s.flush();
    }

    /// The writer thread: formats and writes the rows while the recording thread steps the
    /// FMUs, flushing every [`FLUSH_ROWS`] rows and [`FLUSH_PERIOD`] after the last flush.
    fn write_loop(&self) {
        let mut last_flush = std::time::Instant::now();
        loop {
            let mut q = lock(&self.queue);
            let deadline = last_flush + FLUSH_PERIOD;
            while q.full.is_empty() && !q.closing {
                let now = std::time::Instant::now();
                if now >= deadline {
                    break;
                }
                q = self
                    .ready
                    .wait_timeout(q, deadline - now)
                    .unwrap_or_else(|e| e.into_inner())
                    .0;
            }
            let closing = q.closing;
            drop(q);
            let due = std::time::Instant::now() >= deadline;
            let mut s = lock(&self.stream);
            if due || closing {
                self.flush_all(&mut s);
                last_flush = std::time::Instant::now();
            } else {
                self.drain(&mut s, false);
            }
            drop(s);
            if closing {
                return;
            }
        }
    }
}

/// A CSV written as the rows come ([`RowSink`]): the file is created with its header at the
/// first row (a run that records nothing leaves no file, unless [`CsvStream::finish`] asks for
/// the header), rows are flushed every [`FLUSH_ROWS`] rows, [`FLUSH_PERIOD`] after the last
/// flush, and by [`CsvStream::flush`], [`CsvStream::finish`] and on drop: a crash, a hang or
/// Ctrl-C of the host leaves the rows so far on disk. The text is exactly
/// [`Table::write_csv`]'s.
///
/// The rows are formatted and written by a thread of the stream's own, handed over in reused
/// batches of [`BATCH_ROWS`] rows (at most [`MAX_QUEUED`] waiting), so the formatting overlaps
/// the stepping and no row allocates (docs/fmi.md §16.6). Cheap to clone (one shared stream),
/// e.g. for a Ctrl-C handler.
#[derive(Clone)]
pub struct CsvStream {
    inner: Arc<Inner>,
}

struct Inner {
    shared: Arc<Shared>,
    writer: Mutex<Option<std::thread::JoinHandle<()>>>,
}

impl CsvStream {
    /// To `path` (its folder created if needed), or to stdout if `None`.
    pub fn new(path: Option<&Path>) -> CsvStream {
        let target = path.map_or(Target::Stdout, |p| Target::File(p.to_path_buf()));
        let shared = Shared {
            stream: Mutex::new(Stream {
                target,
                out: None,
                names: Vec::new(),
                kinds: Vec::new(),
                rows: 0,
                unflushed: 0,
                line: String::new(),
                error: None,
            }),
            queue: Mutex::new(Queue {
                width: 0,
                filling: Vec::new(),
                full: std::collections::VecDeque::with_capacity(MAX_QUEUED + 1),
                free: Vec::new(),
                started: false,
                writer: false,
                closing: false,
            }),
            ready: std::sync::Condvar::new(),
            space: std::sync::Condvar::new(),
        };
        CsvStream {
            inner: Arc::new(Inner {
                shared: Arc::new(shared),
                writer: Mutex::new(None),
            }),
        }
    }

    /// Rows written so far (those still queued for the writer not counted).
    pub fn rows(&self) -> u64 {
        lock(&self.inner.shared.stream).rows
    }

    /// Writes out every row so far; the rows written.
    pub fn flush(&self) -> u64 {
        let sh = &self.inner.shared;
        let mut s = lock(&sh.stream);
        sh.flush_all(&mut s);
        s.rows
    }

    /// Flushes; with `header`, a stream that got no row still writes its header (once
    /// [`RowSink::begin`] named the columns). The rows written, or the first write error.
    pub fn finish(&self, header: bool) -> Result<u64, String> {
        let sh = &self.inner.shared;
        let mut s = lock(&sh.stream);
        sh.drain(&mut s, true);
        if header && s.out.is_none() && !s.names.is_empty() {
            s.open();
        }
        sh.flush_all(&mut s);
        match &s.error {
            Some(e) => Err(e.clone()),
            None => Ok(s.rows),
        }
    }

    /// Starts the writer thread (at the first row); false if it cannot be started, and the
    /// rows are then written by the recording thread itself.
    fn start_writer(&self) -> bool {
        let shared = Arc::clone(&self.inner.shared);
        match std::thread::Builder::new()
            .name("csv-writer".into())
            .spawn(move || {
                let done = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    shared.write_loop();
                }));
                if done.is_err() {
                    // The recording thread then writes the rows itself, none waits for ever.
                    lock(&shared.queue).writer = false;
                    shared.space.notify_all();
                }
            }) {
            Ok(h) => {
                *lock(&self.inner.writer) = Some(h);
                true
            }
            Err(_) => false,
        }
    }
}

impl RowSink for CsvStream {
    fn begin(&self, names: &[String], kinds: &[ColumnKind]) {
        let sh = &self.inner.shared;
        let mut s = lock(&sh.stream);
        s.names = names.to_vec();
        s.kinds = kinds.to_vec();
        lock(&sh.queue).width = names.len();
    }

    fn row(&self, row: &[f64]) {
        let sh = &self.inner.shared;
        let mut q = lock(&sh.queue);
        if !q.started {
            q.started = true;
            if q.width == 0 {
                q.width = row.len();
            }
            drop(q);
            let writer = self.start_writer();
            q = lock(&sh.queue);
            q.writer = writer;
        }
        if row.len() != q.width || !q.writer {
            // A row of another width than the columns (not from this crate's callers), or
            // no writer thread: written here, after the rows before it.
            drop(q);
            let mut s = lock(&sh.stream);
            sh.drain(&mut s, true);
            s.write_row(row);
            return;
        }
        while q.full.len() >= MAX_QUEUED && q.writer {
            q = sh.space.wait(q).unwrap_or_else(|e| e.into_inner());
        }
        if q.filling.capacity() == 0 {
            let cap = BATCH_ROWS * q.width;
            q.filling.reserve_exact(cap);
        }
        q.filling.extend_from_slice(row);
        if q.filling.len() >= BATCH_ROWS * q.width {
            let next = q.free.pop().unwrap_or_default();
            let full = std::mem::replace(&mut q.filling, next);
            q.full.push_back(full);
            drop(q);
            sh.ready.notify_one();
        }
    }
}

impl Drop for Inner {
    fn drop(&mut self) {
        lock(&self.shared.queue).closing = true;
        self.shared.ready.notify_all();
        let writer = lock(&self.writer).take();
        if let Some(h) = writer {
            let _ = h.join();
        }
        // Without a writer thread (or after one that panicked) the rows left are written here.
        let mut s = lock(&self.shared.stream);
        self.shared.flush_all(&mut s);
    }
}

#[cfg(test)]
mod tests {
    use super::format_real;
    use super::{ColumnKind, CsvStream, RowSink, Table};

    fn sample_table(rows: usize) -> Table {
        let names: Vec<String> = ["time", "x", "n", "b"].map(String::from).to_vec();
        let kinds = vec![
            ColumnKind::Real,
            ColumnKind::Real,
            ColumnKind::Integer,
            ColumnKind::Boolean,
        ];
        let mut t = Table::with_kinds(names, kinds);
        for k in 0..rows {
            let x = (k as f64 * 0.37).sin() * 10f64.powi(k as i32 % 40 - 20);
            t.push(vec![k as f64 * 0.01, x, (k % 7) as f64, (k % 2) as f64]);
        }
        t
    }

    #[test]
    fn the_stream_writes_the_text_of_write_csv_whatever_the_batching() {
        let dir = tempfile::tempdir().unwrap();
        // Fewer rows than a batch, several batches, more than the queue holds at once.
        for rows in [0, 1, 255, 256, 257, 1025, 5000] {
            let t = sample_table(rows);
            let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
            t.write_csv(&a).unwrap();
            let s = CsvStream::new(Some(&b));
            s.begin(&t.names, &t.kinds);
            for r in &t.rows {
                s.row(r);
            }
            assert_eq!(s.finish(true).unwrap(), rows as u64);
            assert_eq!(
                std::fs::read(&a).unwrap(),
                std::fs::read(&b).unwrap(),
                "{rows} rows"
            );
        }
    }

    #[test]
    fn flush_writes_every_row_so_far_and_drop_the_rest() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.csv");
        let t = sample_table(700);
        let s = CsvStream::new(Some(&p));
        s.begin(&t.names, &t.kinds);
        for r in &t.rows[..300] {
            s.row(r);
        }
        // 300 rows: one batch handed over, 44 still being filled; all on disk after flush.
        assert_eq!(s.flush(), 300);
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(text.lines().count(), 301);
        // A clone is the same stream; the last one dropped writes what is left.
        let c = s.clone();
        for r in &t.rows[300..] {
            c.row(r);
        }
        drop(s);
        drop(c);
        let mut expected = Vec::new();
        t.write_csv_to(&mut expected).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), expected);
    }

    #[test]
    fn rows_left_unflushed_reach_the_disk_within_the_flush_period() {
        // A hung FMU: no further row comes, the writer thread flushes what it has.
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("h.csv");
        let t = sample_table(10);
        let s = CsvStream::new(Some(&p));
        s.begin(&t.names, &t.kinds);
        for r in &t.rows {
            s.row(r);
        }
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
        loop {
            let n = std::fs::read_to_string(&p).map_or(0, |t| t.lines().count());
            if n == 11 {
                break;
            }
            assert!(std::time::Instant::now() < deadline, "{n} lines on disk");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        assert_eq!(s.rows(), 10);
    }

    #[test]
    fn a_row_of_another_width_is_written_in_its_place() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("w.csv");
        let s = CsvStream::new(Some(&p));
        s.begin(
            &["time".to_string(), "x".to_string()],
            &[ColumnKind::Real; 2],
        );
        s.row(&[0.0, 1.0]);
        s.row(&[0.5]);
        s.row(&[1.0, 2.0]);
        assert_eq!(s.finish(false).unwrap(), 3);
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "\"time\",\"x\"\n0.0,1.0\n0.5\n1.0,2.0\n"
        );
    }

    #[test]
    fn a_stream_without_rows_writes_no_file_unless_asked_for_the_header() {
        let dir = tempfile::tempdir().unwrap();
        let (p, q) = (dir.path().join("none.csv"), dir.path().join("head.csv"));
        let names = ["time".to_string(), "x".to_string()];
        let s = CsvStream::new(Some(&p));
        s.begin(&names, &[ColumnKind::Real; 2]);
        assert_eq!(s.finish(false).unwrap(), 0);
        drop(s);
        assert!(!p.exists());
        let s = CsvStream::new(Some(&q));
        s.begin(&names, &[ColumnKind::Real; 2]);
        assert_eq!(s.finish(true).unwrap(), 0);
        assert_eq!(std::fs::read_to_string(&q).unwrap(), "\"time\",\"x\"\n");
    }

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
