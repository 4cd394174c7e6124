//! Errors of the FMU loader and of calls into an FMU. Each names the FMU (its file while loading,
//! its model name once loaded) and the thing at fault.

use std::path::PathBuf;

use model_description::VarType;

use fmi2_sys::Status;

#[derive(Debug, thiserror::Error)]
pub enum FmuError {
    #[error("{fmu}: {what}: {source}")]
    Io {
        fmu: String,
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{fmu}: not a valid FMU (zip) archive: {source}")]
    Zip {
        fmu: String,
        #[source]
        source: zip::result::ZipError,
    },
    /// A zip entry that would escape the extraction folder (zip-slip) or is not portable.
    #[error("{fmu}: refusing zip entry '{entry}': {why}")]
    UnsafeEntry {
        fmu: String,
        entry: String,
        why: &'static str,
    },
    /// The FMU path names something other than a regular file (refused without reading it).
    #[error("{fmu}: not an FMU file: it is {what}")]
    NotAFile { fmu: String, what: &'static str },
    /// The archive is beyond an extraction limit (`fmu::Limits`), or claims bytes it has not.
    #[error("{fmu}: refusing the archive: {what}")]
    TooLarge { fmu: String, what: String },
    /// Two entries share bytes of the archive (a zip bomb inflating one entry many times).
    #[error(
        "{fmu}: refusing the archive: zip entries '{first}' and '{second}' overlap in the file (a zip bomb)"
    )]
    OverlappingEntries {
        fmu: String,
        first: String,
        second: String,
    },
    /// The description breaks FMI 2.0 in a way that makes it ambiguous or unusable.
    #[error(
        "{fmu}: modelDescription.xml breaks FMI 2.0: {}{}",
        problems.iter().take(5).cloned().collect::<Vec<_>>().join("; "),
        if problems.len() > 5 { format!("; and {} more", problems.len() - 5) } else { String::new() }
    )]
    InvalidModelDescription { fmu: String, problems: Vec<String> },
    /// An importer setting (an environment variable) that cannot be used.
    #[error("importer setting: {what}")]
    Config { what: String },
    #[error("{fmu}: no {file} in the archive")]
    MissingFile { fmu: String, file: String },
    #[error("{fmu}: modelDescription.xml: {source}")]
    ModelDescription {
        fmu: String,
        #[source]
        source: model_description::Error,
    },
    /// The description is readable but unusable for this importer.
    #[error("{fmu}: modelDescription.xml: {why}")]
    Unsupported { fmu: String, why: String },
    #[error("{fmu}: no binary for this platform (linux64): {}", expected.display())]
    NoBinary { fmu: String, expected: PathBuf },
    #[error("{fmu}: cannot load {}: {source}", binary.display())]
    Load {
        fmu: String,
        binary: PathBuf,
        #[source]
        source: libloading::Error,
    },
    #[error("{fmu}: missing symbol {symbol}")]
    MissingSymbol { fmu: String, symbol: &'static str },
    /// `fmi2GetVersion` or `fmi2GetTypesPlatform` returned something else than expected.
    #[error("{fmu}: {call} returned {found:?}, expected {expected:?}")]
    Platform {
        fmu: String,
        call: &'static str,
        found: String,
        expected: &'static str,
    },
    /// `fmi2Instantiate` returned NULL; `reason` is what the FMU logged during the call.
    #[error(
        "{fmu}: fmi2Instantiate returned NULL for instance '{instance}': {}",
        reason.as_deref().unwrap_or("(the FMU logged no reason)")
    )]
    Instantiate {
        fmu: String,
        instance: String,
        reason: Option<String>,
    },
    /// An fmi2 call returned fmi2Error or fmi2Fatal (or fmi2Discard/fmi2Pending where those are
    /// not legal outcomes). `last_log` is the last message the FMU logged during the call.
    #[error(
        "{fmu}: {call} failed{} with {status}: {}",
        time.map(|t| format!(" at t = {t} s")).unwrap_or_default(),
        last_log.as_deref().unwrap_or("(the FMU logged no message)")
    )]
    Call {
        fmu: String,
        instance: String,
        call: &'static str,
        time: Option<f64>,
        status: Status,
        last_log: Option<String>,
    },
    #[error("{fmu}: {call} returned {code}, which is not an fmi2Status (instance '{instance}')")]
    InvalidStatus {
        fmu: String,
        instance: String,
        call: &'static str,
        code: i32,
    },
    /// A call refused without reaching the FMU (after fmi2Fatal no function may be called).
    #[error("{fmu}: {call} not called on instance '{instance}': {why}")]
    Refused {
        fmu: String,
        instance: String,
        call: &'static str,
        why: String,
    },
    #[error("{fmu}: no variable named '{name}'")]
    UnknownVariable { fmu: String, name: String },
    #[error("{fmu}: variable '{name}' is {actual:?}, not {expected:?}")]
    WrongType {
        fmu: String,
        name: String,
        expected: VarType,
        actual: VarType,
    },
    /// Mismatched slice lengths or a string with an interior NUL, found before calling the FMU.
    #[error("{fmu}: {call}: {why}")]
    Argument {
        fmu: String,
        call: &'static str,
        why: String,
    },
    /// An FMU in its own process (`--isolate`) that died, did not answer in time or could not
    /// be started; `call` is the call in flight, `why` says what became of the process (the
    /// signal it died of).
    #[error("{fmu}: {call}: {why}")]
    Isolated {
        fmu: String,
        call: String,
        why: String,
    },
    /// An error of an isolated FMU's process without a typed form here, as it reads there.
    #[error("{message}")]
    Remote { message: String },
}

impl FmuError {
    /// The status of a failed call, if this is one.
    pub fn status(&self) -> Option<Status> {
        match self {
            FmuError::Call { status, .. } => Some(*status),
            _ => None,
        }
    }
}
