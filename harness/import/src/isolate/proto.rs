//! The protocol between the host and an FMU process: frames of a little-endian `u32` length
//! and a bincode payload ([`Request`] one way, [`Response`] the other). Each request gets any
//! number of [`Response::Log`] frames (the records the FMU logged during the call) and then
//! exactly one other response.

use std::io::{Read, Write};
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::fmu::{FMI2_SYMBOLS, FmuError, LogRecord, Status};

/// The largest frame either side accepts (a frame is one call's values or one log record).
pub const MAX_FRAME: usize = 1 << 30;

/// Instance ids are chosen by the host.
pub type Id = u64;

#[derive(Debug, Serialize, Deserialize)]
pub enum Request {
    /// The first request: extract `path` into a folder inside `parent` and load it.
    Open {
        path: PathBuf,
        parent: PathBuf,
    },
    Instantiate {
        id: Id,
        name: String,
        logging: bool,
    },
    Free {
        id: Id,
    },
    SetupExperiment {
        id: Id,
        start: f64,
        stop: Option<f64>,
        tolerance: Option<f64>,
    },
    EnterInitializationMode {
        id: Id,
    },
    ExitInitializationMode {
        id: Id,
    },
    Terminate {
        id: Id,
    },
    DoStep {
        id: Id,
        t: f64,
        h: f64,
    },
    GetReal {
        id: Id,
        vrs: Vec<u32>,
    },
    GetInteger {
        id: Id,
        vrs: Vec<u32>,
    },
    GetBoolean {
        id: Id,
        vrs: Vec<u32>,
    },
    GetString {
        id: Id,
        vrs: Vec<u32>,
    },
    SetReal {
        id: Id,
        vrs: Vec<u32>,
        values: Vec<f64>,
    },
    SetInteger {
        id: Id,
        vrs: Vec<u32>,
        values: Vec<i32>,
    },
    SetBoolean {
        id: Id,
        vrs: Vec<u32>,
        values: Vec<bool>,
    },
    SetString {
        id: Id,
        vrs: Vec<u32>,
        values: Vec<String>,
    },
    /// `fmi2DoStep`, then on success the gets of the three lists.
    DoStepRead {
        id: Id,
        t: f64,
        h: f64,
        reals: Vec<u32>,
        ints: Vec<u32>,
        bools: Vec<u32>,
    },
    /// A call whose answer the host reads later (the setters): the host sends the next request
    /// without waiting. After a deferred call fails, the process skips every request up to and
    /// including the next one that is not deferred, as the host would not have made them.
    Deferred(Box<Request>),
}

#[derive(Debug, Serialize, Deserialize)]
pub enum Response {
    /// The FMU is loaded: its modelDescription.xml as extracted, and what the loader worked
    /// around ([`crate::fmu::Fmu::warnings`]).
    Opened {
        xml: String,
        warnings: Vec<String>,
    },
    /// A record the FMU logged during the call in flight.
    Log {
        id: Id,
        record: WireRecord,
    },
    Done,
    /// `fmi2DoStep`: `None` for fmi2OK / fmi2Warning, else fmi2Discard's (terminated, last
    /// successful time).
    Step(Option<(bool, f64)>),
    Reals(Vec<f64>),
    Integers(Vec<i32>),
    Booleans(Vec<bool>),
    Strings(Vec<String>),
    /// `DoStepRead`: the step's outcome as [`Response::Step`], and the values read if it
    /// succeeded.
    StepRead {
        outcome: Option<(bool, f64)>,
        reals: Vec<f64>,
        ints: Vec<i32>,
        bools: Vec<bool>,
    },
    /// Not called: a deferred call before it failed.
    Skipped,
    Error(WireError),
}

#[derive(Debug, Serialize, Deserialize)]
pub struct WireRecord {
    pub instance: String,
    pub status: Option<i32>,
    pub category: String,
    pub message: String,
}

impl From<LogRecord> for WireRecord {
    fn from(r: LogRecord) -> Self {
        WireRecord {
            instance: r.instance,
            status: r.status.map(|s| s as i32),
            category: r.category,
            message: r.message,
        }
    }
}

impl From<WireRecord> for LogRecord {
    fn from(r: WireRecord) -> Self {
        LogRecord {
            instance: r.instance,
            status: r.status.and_then(Status::from_raw),
            category: r.category,
            message: r.message,
        }
    }
}

/// An [`FmuError`] of the FMU process: the call errors with their fields (so a status still
/// reads as one), anything else as its text.
#[derive(Debug, Serialize, Deserialize)]
pub enum WireError {
    Call {
        fmu: String,
        instance: String,
        call: String,
        time: Option<f64>,
        status: i32,
        last_log: Option<String>,
    },
    Instantiate {
        fmu: String,
        instance: String,
        reason: Option<String>,
    },
    Refused {
        fmu: String,
        instance: String,
        call: String,
        why: String,
    },
    InvalidStatus {
        fmu: String,
        instance: String,
        call: String,
        code: i32,
    },
    Argument {
        fmu: String,
        call: String,
        why: String,
    },
    Other {
        message: String,
    },
}

/// The `&'static` name of an fmi2 function (the error types name calls by them).
fn static_call(name: &str) -> Option<&'static str> {
    FMI2_SYMBOLS.iter().copied().find(|s| *s == name)
}

impl From<&FmuError> for WireError {
    fn from(e: &FmuError) -> Self {
        match e {
            FmuError::Call {
                fmu,
                instance,
                call,
                time,
                status,
                last_log,
            } => WireError::Call {
                fmu: fmu.clone(),
                instance: instance.clone(),
                call: call.to_string(),
                time: *time,
                status: *status as i32,
                last_log: last_log.clone(),
            },
            FmuError::Instantiate {
                fmu,
                instance,
                reason,
            } => WireError::Instantiate {
                fmu: fmu.clone(),
                instance: instance.clone(),
                reason: reason.clone(),
            },
            FmuError::Refused {
                fmu,
                instance,
                call,
                why,
            } => WireError::Refused {
                fmu: fmu.clone(),
                instance: instance.clone(),
                call: call.to_string(),
                why: why.clone(),
            },
            FmuError::InvalidStatus {
                fmu,
                instance,
                call,
                code,
            } => WireError::InvalidStatus {
                fmu: fmu.clone(),
                instance: instance.clone(),
                call: call.to_string(),
                code: *code,
            },
            FmuError::Argument { fmu, call, why } => WireError::Argument {
                fmu: fmu.clone(),
                call: call.to_string(),
                why: why.clone(),
            },
            other => WireError::Other {
                message: other.to_string(),
            },
        }
    }
}

impl From<WireError> for FmuError {
    fn from(e: WireError) -> Self {
        let text = |e: &WireError| format!("{e:?}");
        match e {
            WireError::Call {
                ref fmu,
                ref instance,
                ref call,
                time,
                status,
                ref last_log,
            } => match (static_call(call), Status::from_raw(status)) {
                (Some(call), Some(status)) => FmuError::Call {
                    fmu: fmu.clone(),
                    instance: instance.clone(),
                    call,
                    time,
                    status,
                    last_log: last_log.clone(),
                },
                _ => FmuError::Remote { message: text(&e) },
            },
            WireError::Instantiate {
                fmu,
                instance,
                reason,
            } => FmuError::Instantiate {
                fmu,
                instance,
                reason,
            },
            WireError::Refused {
                ref fmu,
                ref instance,
                ref call,
                ref why,
            } => match static_call(call) {
                Some(call) => FmuError::Refused {
                    fmu: fmu.clone(),
                    instance: instance.clone(),
                    call,
                    why: why.clone(),
                },
                None => FmuError::Remote { message: text(&e) },
            },
            WireError::InvalidStatus {
                ref fmu,
                ref instance,
                ref call,
                code,
            } => match static_call(call) {
                Some(call) => FmuError::InvalidStatus {
                    fmu: fmu.clone(),
                    instance: instance.clone(),
                    call,
                    code,
                },
                None => FmuError::Remote { message: text(&e) },
            },
            WireError::Argument {
                ref fmu,
                ref call,
                ref why,
            } => match static_call(call) {
                Some(call) => FmuError::Argument {
                    fmu: fmu.clone(),
                    call,
                    why: why.clone(),
                },
                None => FmuError::Remote {
                    message: format!("{fmu}: {call}: {why}"),
                },
            },
            WireError::Other { message } => FmuError::Remote { message },
        }
    }
}

/// Why a frame could not be read or written.
#[derive(Debug)]
pub enum FrameError {
    /// The other side closed the connection (at a frame boundary or within one).
    Closed,
    /// No frame within the socket's timeout.
    Timeout,
    Io(std::io::Error),
    /// Not a frame of this protocol.
    Invalid(String),
}

impl std::fmt::Display for FrameError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrameError::Closed => write!(f, "the connection closed"),
            FrameError::Timeout => write!(f, "no answer in time"),
            FrameError::Io(e) => write!(f, "{e}"),
            FrameError::Invalid(w) => write!(f, "invalid frame: {w}"),
        }
    }
}

fn io_error(e: std::io::Error) -> FrameError {
    use std::io::ErrorKind::*;
    match e.kind() {
        UnexpectedEof | ConnectionReset | BrokenPipe | ConnectionAborted => FrameError::Closed,
        WouldBlock | TimedOut => FrameError::Timeout,
        _ => FrameError::Io(e),
    }
}

/// Writes one frame (`buf` is reused scratch space).
pub fn write_frame<W: Write, T: Serialize>(
    w: &mut W,
    buf: &mut Vec<u8>,
    value: &T,
) -> Result<(), FrameError> {
    buf.clear();
    buf.extend_from_slice(&[0; 4]);
    bincode::serialize_into(&mut *buf, value).map_err(|e| FrameError::Invalid(e.to_string()))?;
    let len = buf.len() - 4;
    if len > MAX_FRAME {
        return Err(FrameError::Invalid(format!("a frame of {len} bytes")));
    }
    buf[..4].copy_from_slice(&(len as u32).to_le_bytes());
    w.write_all(buf).map_err(io_error)?;
    w.flush().map_err(io_error)
}

/// Reads one frame (`buf` is reused scratch space).
pub fn read_frame<R: Read, T: for<'de> Deserialize<'de>>(
    r: &mut R,
    buf: &mut Vec<u8>,
) -> Result<T, FrameError> {
    let mut len = [0u8; 4];
    r.read_exact(&mut len).map_err(io_error)?;
    let len = u32::from_le_bytes(len) as usize;
    if len > MAX_FRAME {
        return Err(FrameError::Invalid(format!("a frame of {len} bytes")));
    }
    buf.clear();
    buf.resize(len, 0);
    r.read_exact(buf).map_err(io_error)?;
    bincode::deserialize(buf).map_err(|e| FrameError::Invalid(e.to_string()))
}
