//! The instance log: what the FMU reports through the logger callback.
//!
//! The C shim of `fmi2-sys` formats the variadic message and calls the sink found at the head
//! of the `componentEnvironment` the importer passed to `fmi2Instantiate`, which is the
//! instance's [`LogEnv`]. No global state: every instance has its own.
//!
//! Memory is capped (an FMU logging 1 MB per step would otherwise grow the host without bound):
//! an instance keeps at most [`LogOptions::keep_records`] records and
//! [`LogOptions::keep_bytes`] bytes of messages, dropping the oldest first and counting them
//! ([`LogCounts`]); the newest record is always kept (call errors quote it). Every record also
//! goes to [`LogOptions::file`] if one is given, so nothing is lost.

use std::collections::VecDeque;
use std::ffi::{CStr, c_char};
use std::io::Write;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use fmi2_sys::{Fmi2Status, LogEnvHead, Status};

/// One message from the FMU's logger callback.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogRecord {
    /// The `instanceName` the FMU passed (empty if NULL).
    pub instance: String,
    /// `None` if the FMU passed a value outside `fmi2Status`.
    pub status: Option<Status>,
    /// Empty if the FMU passed NULL.
    pub category: String,
    /// The formatted message.
    pub message: String,
}

impl std::fmt::Display for LogRecord {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let status = self.status.map_or("fmi2Status(?)", Status::name);
        write!(
            f,
            "[{status}] {} [{}]: {}",
            self.instance, self.category, self.message
        )
    }
}

/// The default [`LogOptions::keep_records`].
pub const KEEP_RECORDS: usize = 10_000;
/// The default [`LogOptions::keep_bytes`] (16 MiB).
pub const KEEP_BYTES: usize = 16 << 20;

/// How much of an instance's log stays in memory, and where every record goes as it arrives.
#[derive(Clone, Debug)]
pub struct LogOptions {
    /// Most records kept in memory per instance (at least the newest one is kept).
    pub keep_records: usize,
    /// Most message bytes kept in memory per instance (at least the newest record is kept).
    pub keep_bytes: usize,
    /// Every record, one line each, as it arrives (shared by the instances that log into it).
    pub file: Option<LogFile>,
    /// Every record also to stderr as it arrives.
    pub echo: bool,
}

impl Default for LogOptions {
    fn default() -> Self {
        LogOptions {
            keep_records: KEEP_RECORDS,
            keep_bytes: KEEP_BYTES,
            file: None,
            echo: false,
        }
    }
}

/// What happened to an instance's log records.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LogCounts {
    /// Records the FMU logged.
    pub total: u64,
    /// Records in memory now.
    pub kept: usize,
    /// Records dropped from memory by the cap (still in the log file, if any).
    pub dropped: u64,
}

struct LogFileState {
    path: PathBuf,
    out: Option<std::io::BufWriter<std::fs::File>>,
    lines: u64,
    error: Option<String>,
}

/// A log file shared by instances: created at its first record (no empty files), one line per
/// record (`[status] instance [category]: message`), flushed after each record so a crash of
/// the host loses none. The first write error sticks and is reported by [`LogFile::finish`].
#[derive(Clone)]
pub struct LogFile(Arc<Mutex<LogFileState>>);

impl std::fmt::Debug for LogFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("LogFile").field(&self.path()).finish()
    }
}

impl LogFile {
    pub fn new(path: &Path) -> LogFile {
        LogFile(Arc::new(Mutex::new(LogFileState {
            path: path.to_path_buf(),
            out: None,
            lines: 0,
            error: None,
        })))
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, LogFileState> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn path(&self) -> PathBuf {
        self.lock().path.clone()
    }

    /// Records written so far.
    pub fn lines(&self) -> u64 {
        self.lock().lines
    }

    pub fn write(&self, record: &LogRecord) {
        let mut s = self.lock();
        if s.error.is_some() {
            return;
        }
        if s.out.is_none() {
            match std::fs::File::create(&s.path) {
                Ok(f) => s.out = Some(std::io::BufWriter::new(f)),
                Err(e) => {
                    s.error = Some(format!("{}: {e}", s.path.display()));
                    return;
                }
            }
        }
        let res = match s.out.as_mut() {
            Some(w) => writeln!(w, "{record}").and_then(|()| w.flush()),
            None => Ok(()),
        };
        match res {
            Ok(()) => s.lines += 1,
            Err(e) => s.error = Some(format!("{}: {e}", s.path.display())),
        }
    }

    /// The lines written, or the first write error.
    pub fn finish(&self) -> Result<u64, String> {
        let mut s = self.lock();
        if let Some(w) = s.out.as_mut()
            && let Err(e) = w.flush()
            && s.error.is_none()
        {
            s.error = Some(format!("{}: {e}", s.path.display()));
        }
        match &s.error {
            Some(e) => Err(e.clone()),
            None => Ok(s.lines),
        }
    }
}

/// The capped in-memory log of one instance (also the isolated instances' log, fed by the
/// records their process sends back).
pub(crate) struct LogStore {
    records: VecDeque<LogRecord>,
    bytes: usize,
    dropped: u64,
    total: u64,
    opts: LogOptions,
}

impl LogStore {
    pub(crate) fn new(opts: LogOptions) -> LogStore {
        LogStore {
            records: VecDeque::new(),
            bytes: 0,
            dropped: 0,
            total: 0,
            opts,
        }
    }

    pub(crate) fn push(&mut self, record: LogRecord) {
        if self.opts.echo {
            eprintln!("{record}");
        }
        if let Some(f) = &self.opts.file {
            f.write(&record);
        }
        self.total += 1;
        self.bytes += record.message.len();
        self.records.push_back(record);
        while self.records.len() > 1
            && (self.records.len() > self.opts.keep_records || self.bytes > self.opts.keep_bytes)
        {
            if let Some(old) = self.records.pop_front() {
                self.bytes -= old.message.len();
                self.dropped += 1;
            }
        }
    }

    pub(crate) fn last(&self) -> Option<String> {
        self.records.back().map(|r| r.message.clone())
    }

    pub(crate) fn snapshot(&self) -> Vec<LogRecord> {
        self.records.iter().cloned().collect()
    }

    pub(crate) fn take(&mut self) -> Vec<LogRecord> {
        self.bytes = 0;
        std::mem::take(&mut self.records).into()
    }

    pub(crate) fn counts(&self) -> LogCounts {
        LogCounts {
            total: self.total,
            kept: self.records.len(),
            dropped: self.dropped,
        }
    }
}

/// What `componentEnvironment` points at: the log of one instance. `repr(C)` with the sink
/// first, where the C shim reads it (`fmi2_sys::LogEnvHead`).
#[repr(C)]
pub(crate) struct LogEnv {
    head: LogEnvHead,
    store: Mutex<LogStore>,
    /// Records ever appended (not reduced by [`LogEnv::take`] or the cap): tells which records
    /// a call added.
    appended: AtomicU64,
}

impl LogEnv {
    pub(crate) fn new(opts: LogOptions) -> LogEnv {
        LogEnv {
            head: LogEnvHead { sink: log_sink },
            store: Mutex::new(LogStore::new(opts)),
            appended: AtomicU64::new(0),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, LogStore> {
        // A panic while holding the lock cannot leave the store inconsistent: keep using it.
        self.store.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub(crate) fn push(&self, record: LogRecord) {
        self.lock().push(record);
        self.appended.fetch_add(1, Ordering::AcqRel);
    }

    pub(crate) fn appended(&self) -> u64 {
        self.appended.load(Ordering::Acquire)
    }

    /// The message of the last record, if one was appended after `mark` (a value of [`Self::appended`]).
    pub(crate) fn last_since(&self, mark: u64) -> Option<String> {
        if self.appended() <= mark {
            return None;
        }
        self.lock().last()
    }

    pub(crate) fn snapshot(&self) -> Vec<LogRecord> {
        self.lock().snapshot()
    }

    pub(crate) fn take(&self) -> Vec<LogRecord> {
        self.lock().take()
    }

    pub(crate) fn counts(&self) -> LogCounts {
        self.lock().counts()
    }
}
/// A C string argument of the logger as text: NULL becomes empty, invalid UTF-8 is replaced.
///
/// # Safety
/// `p` is NULL or a NUL-terminated string valid for the duration of the call.
unsafe fn text(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

/// Called by the C shim with the formatted message. `env` is the `componentEnvironment` the
/// importer gave `fmi2Instantiate`: a `*const LogEnv` alive until after `fmi2FreeInstance`
/// (the shim has already dropped messages with a NULL `env`).
unsafe extern "C" fn log_sink(
    env: *mut std::ffi::c_void,
    instance: *const c_char,
    status: Fmi2Status,
    category: *const c_char,
    _format: *const c_char,
    message: *const c_char,
) {
    if env.is_null() {
        return;
    }
    // No panic may unwind into the FMU's C frames.
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: env is the LogEnv pointer handed to fmi2Instantiate (see Instance), and the
        // strings come from the shim, which passes the FMU's arguments and its own buffer.
        let env = unsafe { &*(env as *const LogEnv) };
        let record = unsafe {
            LogRecord {
                instance: text(instance),
                status: Status::from_raw(status),
                category: text(category),
                message: text(message),
            }
        };
        env.push(record);
    }));
}
