//! The instance log: what the FMU reports through the logger callback.
//!
//! The C shim of `fmi2-sys` formats the variadic message and calls the sink found at the head
//! of the `componentEnvironment` the importer passed to `fmi2Instantiate`, which is the
//! instance's [`LogEnv`]. No global state: every instance has its own.

use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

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

/// What `componentEnvironment` points at: the log of one instance. `repr(C)` with the sink
/// first, where the C shim reads it (`fmi2_sys::LogEnvHead`).
#[repr(C)]
pub(crate) struct LogEnv {
    head: LogEnvHead,
    records: Mutex<Vec<LogRecord>>,
    /// Records ever appended (not reduced by [`LogEnv::take`]): tells which records a call added.
    appended: AtomicU64,
    /// Echo every record to stderr as it arrives.
    echo: bool,
}

impl LogEnv {
    pub(crate) fn new(echo: bool) -> LogEnv {
        LogEnv {
            head: LogEnvHead { sink: log_sink },
            records: Mutex::new(Vec::new()),
            appended: AtomicU64::new(0),
            echo,
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<LogRecord>> {
        // A panic while holding the lock cannot leave the Vec inconsistent: keep using it.
        self.records.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub(crate) fn push(&self, record: LogRecord) {
        if self.echo {
            eprintln!("{record}");
        }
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
        self.lock().last().map(|r| r.message.clone())
    }

    pub(crate) fn snapshot(&self) -> Vec<LogRecord> {
        self.lock().clone()
    }

    pub(crate) fn take(&self) -> Vec<LogRecord> {
        std::mem::take(&mut *self.lock())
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
