//! Importing FMI 2.0 co-simulation FMUs through their C ABI, the way fmpy does (docs/fmi.md,
//! "Importer side"): unzip what a run needs into a private folder (through a cache of extracted
//! FMUs by content hash), parse and check `modelDescription.xml`, load
//! `binaries/linux64/<modelIdentifier>.so`, resolve every fmi2 function, and drive instances
//! through a safe API where every call returns a `Result` naming the FMU, the call and the time.

mod cache;
mod error;
mod extract;
mod instance;
mod log;

use std::collections::HashMap;
use std::ffi::{CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use libloading::Library;
use model_description::{ModelDescription, VarType};
use tempfile::TempDir;

pub use cache::default_dir as default_cache_dir;
pub use error::FmuError;
pub use extract::{
    DEFAULT_MAX_ENTRIES, DEFAULT_MAX_ENTRY_BYTES, DEFAULT_MAX_TOTAL_BYTES, FileEntry, Limits,
    Manifest, file_uri, is_needed, unsafe_entry_reason,
};
pub use ffi::FMI2_SYMBOLS;
pub use fmi2_sys as ffi;
pub use fmi2_sys::Status;
pub use instance::{FmuState, Instance, StatusKind, StepOutcome, Value};
pub(crate) use log::LogStore;
pub use log::{KEEP_BYTES, KEEP_RECORDS, LogCounts, LogFile, LogOptions, LogRecord};

/// The strings that the no-argument C functions `symbols` of the shared library at `path`
/// return (NUL-terminated, static), e.g. the modelDescription an exporting library can hand out
/// before it is packaged. The library is unloaded again before this returns.
///
/// Loading runs the library's initialisers: use it on libraries you built yourself.
pub fn library_strings<const N: usize>(
    path: &Path,
    symbols: [&str; N],
) -> Result<[String; N], String> {
    // SAFETY: the caller vouches for the library (see above); loading it has no other effect.
    let lib = unsafe { Library::new(path) }.map_err(|e| e.to_string())?;
    let mut out: [String; N] = std::array::from_fn(|_| String::new());
    for (slot, symbol) in out.iter_mut().zip(symbols) {
        // SAFETY: the symbol is `extern "C" fn() -> *const c_char` returning a static
        // NUL-terminated string, by the caller's contract.
        let text = unsafe {
            let f: libloading::Symbol<unsafe extern "C" fn() -> *const std::ffi::c_char> = lib
                .get(symbol.as_bytes())
                .map_err(|e| format!("missing symbol {symbol}: {e}"))?;
            let p = f();
            if p.is_null() {
                return Err(format!("{symbol} returned NULL"));
            }
            CStr::from_ptr(p).to_string_lossy().into_owned()
        };
        *slot = text;
    }
    Ok(out)
}

/// The FMI platform folder this build loads binaries from.
pub const PLATFORM: &str = "linux64";

/// A loaded FMU: its extracted files, its shared library and its parsed description.
///
/// Cheap to clone (shared); instances keep it alive, so the library stays loaded and the
/// folder stays on disk until the last instance is dropped. `Send + Sync`: several instances of
/// one `Fmu` may be created and driven on different threads. For FMUs with global state inside
/// the binary, open the file once per thread instead: each `Fmu` loads its own copy of the
/// library from its own folder.
#[derive(Clone)]
pub struct Fmu {
    inner: Arc<FmuInner>,
}

/// Field order is drop order: the library is unloaded before the folder is removed.
pub(crate) struct FmuInner {
    pub(crate) functions: ffi::Functions,
    _library: Library,
    pub(crate) description: ModelDescription,
    pub(crate) variables: HashMap<String, (VarType, u32)>,
    pub(crate) model_name: String,
    pub(crate) guid: CString,
    pub(crate) resource_uri: CString,
    /// Set after any instance returned fmi2Fatal: then no function of this FMU may be called
    /// again, for any instance (FMI 2.0, section 2.1.3).
    pub(crate) fatal: AtomicBool,
    path: PathBuf,
    root: PathBuf,
    warnings: Vec<String>,
    _dir: TempDir,
}

/// How [`Fmu::open_with`] extracts an FMU.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct OpenOptions {
    pub limits: Limits,
    /// The cache of extracted FMUs ([`default_cache_dir`]); `None`: extract every time.
    pub cache: Option<PathBuf>,
    /// Where the private folder is created; `None`: the system temporary directory.
    pub parent: Option<PathBuf>,
}

impl OpenOptions {
    /// What [`Fmu::open`] uses: the cache of [`default_cache_dir`] and the limits of
    /// `FMI2_IMPORT_MAX_BYTES` and `FMI2_IMPORT_MAX_ENTRY_BYTES` (whole bytes), else the defaults.
    pub fn from_env() -> Result<OpenOptions, FmuError> {
        let bytes = |name: &'static str, default: u64| -> Result<u64, FmuError> {
            match std::env::var(name) {
                Err(std::env::VarError::NotPresent) => Ok(default),
                Ok(v) => v.trim().parse::<u64>().map_err(|_| FmuError::Config {
                    what: format!("{name}={v:?} is not a whole number of bytes"),
                }),
                Err(std::env::VarError::NotUnicode(v)) => Err(FmuError::Config {
                    what: format!("{name}={v:?} is not a whole number of bytes"),
                }),
            }
        };
        Ok(OpenOptions {
            limits: Limits {
                max_total_bytes: bytes("FMI2_IMPORT_MAX_BYTES", DEFAULT_MAX_TOTAL_BYTES)?,
                max_entry_bytes: bytes("FMI2_IMPORT_MAX_ENTRY_BYTES", DEFAULT_MAX_ENTRY_BYTES)?,
                max_entries: DEFAULT_MAX_ENTRIES,
            },
            cache: cache::default_dir(),
            parent: None,
        })
    }
}

impl Fmu {
    /// Opens an FMU, extracting it into a private folder under the system temporary directory
    /// (through the cache; options from the environment: [`OpenOptions::from_env`]).
    pub fn open(path: &Path) -> Result<Fmu, FmuError> {
        Fmu::open_with(path, &OpenOptions::from_env()?)
    }

    /// Like [`Fmu::open`], with the private folder created inside `parent`.
    pub fn open_in(path: &Path, parent: &Path) -> Result<Fmu, FmuError> {
        let opts = OpenOptions {
            parent: Some(parent.to_path_buf()),
            ..OpenOptions::from_env()?
        };
        Fmu::open_with(path, &opts)
    }

    /// Opens an FMU with explicit options. Extracts only what a run needs
    /// ([`is_needed`]); refuses a path that is not a regular file at once (a FIFO is not
    /// waited on), an archive beyond the limits or with overlapping entries, and a description
    /// that breaks FMI 2.0 ([`FmuError::InvalidModelDescription`]); what FMI 2.0 breaks in a
    /// way the importer can work around is in [`Fmu::warnings`].
    pub fn open_with(path: &Path, opts: &OpenOptions) -> Result<Fmu, FmuError> {
        let fmu = path.display().to_string();
        let mut file = open_regular_file(&fmu, path)?;
        let dir = match &opts.parent {
            None => tempfile::Builder::new().prefix("fmu-").tempdir(),
            Some(parent) => tempfile::Builder::new().prefix("fmu-").tempdir_in(parent),
        }
        .map_err(|source| FmuError::Io {
            fmu: fmu.clone(),
            what: match &opts.parent {
                None => "cannot create a temporary folder".into(),
                Some(p) => format!("cannot create a temporary folder in {}", p.display()),
            },
            source,
        })?;
        // The real path (no symlinks): it goes into the resource URI.
        let root = dir.path().canonicalize().map_err(|source| FmuError::Io {
            fmu: fmu.clone(),
            what: format!("cannot resolve {}", dir.path().display()),
            source,
        })?;
        let mut warnings = Vec::new();
        match &opts.cache {
            Some(cache) => {
                extract_cached(&fmu, &mut file, cache, &root, &opts.limits, &mut warnings)?
            }
            None => extract_file(&fmu, &mut file, &root, &opts.limits)?,
        };
        Fmu::load(path, dir, root, warnings)
    }

    fn load(
        path: &Path,
        dir: TempDir,
        root: PathBuf,
        mut warnings: Vec<String>,
    ) -> Result<Fmu, FmuError> {
        let fmu = path.display().to_string();
        let io = |what: String| {
            let fmu = fmu.clone();
            move |source| FmuError::Io { fmu, what, source }
        };

        let xml_path = root.join("modelDescription.xml");
        if !xml_path.is_file() {
            return Err(FmuError::MissingFile {
                fmu,
                file: "modelDescription.xml".into(),
            });
        }
        let xml = std::fs::read_to_string(&xml_path)
            .map_err(io("cannot read modelDescription.xml".into()))?;
        let (description, md_warnings) = read_model_description(&fmu, &xml)?;
        warnings.extend(md_warnings);
        let id = description
            .co_simulation
            .as_ref()
            .map(|cs| cs.model_identifier.clone())
            .unwrap_or_default();
        let unsupported = |why: String| FmuError::Unsupported {
            fmu: fmu.clone(),
            why,
        };
        let guid = CString::new(description.guid.as_str())
            .map_err(|_| unsupported("guid contains a NUL byte".into()))?;

        let binary = root
            .join("binaries")
            .join(PLATFORM)
            .join(format!("{id}.so"));
        if !binary.is_file() {
            return Err(FmuError::NoBinary {
                fmu,
                expected: binary,
            });
        }
        // SAFETY: loading runs the library's initialisers; an FMU binary is trusted code.
        let library = unsafe { Library::new(&binary) }.map_err(|source| FmuError::Load {
            fmu: fmu.clone(),
            binary: binary.clone(),
            source,
        })?;
        // SAFETY: the symbols are FMI 2.0 functions with the standard signatures.
        let functions = unsafe { ffi::Functions::load(&library) }.map_err(|symbol| {
            FmuError::MissingSymbol {
                fmu: fmu.clone(),
                symbol,
            }
        })?;
        check_platform(&fmu, "fmi2GetVersion", functions.get_version, "2.0")?;
        check_platform(
            &fmu,
            "fmi2GetTypesPlatform",
            functions.get_types_platform,
            "default",
        )?;

        let mut variables = HashMap::with_capacity(description.model_variables.len());
        for v in &description.model_variables {
            variables
                .entry(v.name.clone())
                .or_insert((v.var_type(), v.value_reference));
        }
        let resource_uri = CString::new(file_uri(&root.join("resources")))
            .expect("a percent-encoded URI has no NUL byte");
        let model_name = description.model_name.clone();

        Ok(Fmu {
            inner: Arc::new(FmuInner {
                functions,
                _library: library,
                description,
                variables,
                model_name,
                guid,
                resource_uri,
                fatal: AtomicBool::new(false),
                path: path.to_path_buf(),
                root,
                warnings,
                _dir: dir,
            }),
        })
    }

    /// The parsed `modelDescription.xml`.
    pub fn model_description(&self) -> &ModelDescription {
        &self.inner.description
    }

    /// `modelName`, which names the FMU in call errors.
    pub fn model_name(&self) -> &str {
        &self.inner.model_name
    }

    /// The `.fmu` file this was opened from.
    pub fn path(&self) -> &Path {
        &self.inner.path
    }

    /// The private folder the archive was extracted into (removed when the last user is
    /// dropped; the cache keeps its own copy).
    pub fn extracted_dir(&self) -> &Path {
        &self.inner.root
    }

    /// What the description breaks of FMI 2.0 in a way the importer works around, and notes of
    /// the extraction (a cache that could not be used), one line each; `main` prints them.
    pub fn warnings(&self) -> &[String] {
        &self.inner.warnings
    }

    /// The `fmuResourceLocation` passed to `fmi2Instantiate`.
    pub fn resource_uri(&self) -> &str {
        self.inner
            .resource_uri
            .to_str()
            .expect("built from an ASCII string")
    }

    /// The type and value reference of the variable `name`.
    pub fn vr_of(&self, name: &str) -> Result<(VarType, u32), FmuError> {
        self.inner.vr_of(name)
    }

    /// The value references of `names`, all of type `expected`: resolve once, then get/set by
    /// slices in the simulation loop.
    pub fn vrs_of(&self, names: &[&str], expected: VarType) -> Result<Vec<u32>, FmuError> {
        names
            .iter()
            .map(|name| self.inner.vr_of_type(name, expected))
            .collect()
    }

    /// `fmi2Instantiate` as co-simulation, not visible, no echo of the log to stderr.
    pub fn instantiate(&self, instance_name: &str, logging_on: bool) -> Result<Instance, FmuError> {
        self.instantiate_with(instance_name, logging_on, false)
    }

    /// `fmi2Instantiate`; with `echo_log` every log record is also printed to stderr as it arrives.
    pub fn instantiate_with(
        &self,
        instance_name: &str,
        logging_on: bool,
        echo_log: bool,
    ) -> Result<Instance, FmuError> {
        Instance::new(Arc::clone(&self.inner), instance_name, logging_on, echo_log)
    }
}

impl std::fmt::Debug for Fmu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fmu")
            .field("model_name", &self.inner.model_name)
            .field("path", &self.inner.path)
            .field("extracted_dir", &self.inner.root)
            .finish()
    }
}

impl FmuInner {
    pub(crate) fn vr_of(&self, name: &str) -> Result<(VarType, u32), FmuError> {
        self.variables
            .get(name)
            .copied()
            .ok_or_else(|| FmuError::UnknownVariable {
                fmu: self.model_name.clone(),
                name: name.to_string(),
            })
    }

    pub(crate) fn vr_of_type(&self, name: &str, expected: VarType) -> Result<u32, FmuError> {
        let (actual, vr) = self.vr_of(name)?;
        if actual != expected {
            return Err(FmuError::WrongType {
                fmu: self.model_name.clone(),
                name: name.to_string(),
                expected,
                actual,
            });
        }
        Ok(vr)
    }
}

/// The importer's reading of a `modelDescription.xml` (of the FMU named `fmu` in errors): parse,
/// refuse what this importer cannot run (another fmiVersion, no `<CoSimulation>`, a
/// modelIdentifier that is no file name) and what breaks FMI 2.0 in a way that makes the
/// description ambiguous or unusable ([`model_description::Severity::Error`]). `Ok` has the
/// description and the warnings, one line each.
pub fn read_model_description(
    fmu: &str,
    xml: &str,
) -> Result<(ModelDescription, Vec<String>), FmuError> {
    let description =
        ModelDescription::from_xml(xml).map_err(|source| FmuError::ModelDescription {
            fmu: fmu.to_string(),
            source,
        })?;
    let unsupported = |why: String| FmuError::Unsupported {
        fmu: fmu.to_string(),
        why,
    };
    if description.fmi_version != "2.0" {
        return Err(unsupported(format!(
            "fmiVersion is \"{}\", this importer reads \"2.0\"",
            description.fmi_version
        )));
    }
    let Some(cs) = &description.co_simulation else {
        return Err(unsupported(
            "no <CoSimulation> element: not a co-simulation FMU".into(),
        ));
    };
    let id = cs.model_identifier.as_str();
    // The identifier becomes a file name: it must not name another folder.
    if id.is_empty() || id.contains(['/', '\\', '\0']) || id == "." || id == ".." {
        return Err(unsupported(format!(
            "CoSimulation modelIdentifier \"{id}\" is not a valid file name"
        )));
    }
    // The FMI rules (docs/fmi.md 14.3).
    let (errors, warned): (Vec<_>, Vec<_>) =
        description.check().into_iter().partition(|p| p.is_error());
    if !errors.is_empty() {
        return Err(FmuError::InvalidModelDescription {
            fmu: fmu.to_string(),
            problems: errors.into_iter().map(|p| p.message).collect(),
        });
    }
    let warnings = warned
        .into_iter()
        .map(|p| format!("modelDescription.xml: {}", p.message))
        .collect();
    Ok((description, warnings))
}

/// Opens `path` for reading without waiting (a FIFO would block an ordinary open until a writer
/// comes) and refuses anything but a regular file.
fn open_regular_file(fmu: &str, path: &Path) -> Result<std::fs::File, FmuError> {
    use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(|source| FmuError::Io {
            fmu: fmu.to_string(),
            what: "cannot open".into(),
            source,
        })?;
    let meta = file.metadata().map_err(|source| FmuError::Io {
        fmu: fmu.to_string(),
        what: "cannot read the file's metadata".into(),
        source,
    })?;
    let t = meta.file_type();
    let what = if t.is_file() {
        return Ok(file);
    } else if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else {
        "not a regular file"
    };
    Err(FmuError::NotAFile {
        fmu: fmu.to_string(),
        what,
    })
}

/// Length and modification time: an archive that changes while it is read must not be cached
/// under the hash of its old content.
fn identity(file: &std::fs::File) -> Option<(u64, std::time::SystemTime)> {
    let m = file.metadata().ok()?;
    Some((m.len(), m.modified().ok()?))
}

/// Extracts the needed entries of the archive in `file` into `root`.
fn extract_file(
    fmu: &str,
    file: &mut std::fs::File,
    root: &Path,
    limits: &Limits,
) -> Result<Manifest, FmuError> {
    use std::io::Seek;
    let io = |what: &str, source| FmuError::Io {
        fmu: fmu.to_string(),
        what: what.to_string(),
        source,
    };
    let len = file
        .seek(std::io::SeekFrom::End(0))
        .map_err(|e| io("cannot read", e))?;
    file.rewind().map_err(|e| io("cannot read", e))?;
    let mut archive =
        zip::ZipArchive::new(std::io::BufReader::new(&mut *file)).map_err(|source| {
            FmuError::Zip {
                fmu: fmu.to_string(),
                source,
            }
        })?;
    extract::extract(fmu, &mut archive, len, root, limits)
}

/// Extracts through the cache: a hit is copied (and verified) into `root`; a miss is extracted
/// into the cache, published, then copied. A cache that cannot be used costs a warning, never
/// the run: the archive is then extracted straight into `root`.
fn extract_cached(
    fmu: &str,
    file: &mut std::fs::File,
    cache_dir: &Path,
    root: &Path,
    limits: &Limits,
    warnings: &mut Vec<String>,
) -> Result<Manifest, FmuError> {
    use std::io::Seek;
    let before = identity(file);
    let hash = cache::content_hash(file).map_err(|source| FmuError::Io {
        fmu: fmu.to_string(),
        what: "cannot read".into(),
        source,
    })?;
    let mut note = |why: String| {
        warnings.push(format!(
            "extraction cache {} not used: {why}",
            cache_dir.display()
        ))
    };
    match cache::copy_out(cache_dir, &hash, root) {
        Ok(m) => return Ok(m),
        Err(cache::Miss::Unusable(why)) => {
            note(why);
            clear_dir(fmu, root)?;
            return extract_file(fmu, file, root, limits);
        }
        Err(cache::Miss::Absent) => clear_dir(fmu, root)?,
    }
    let staged = match cache::staging(cache_dir) {
        Ok(s) => s,
        Err(miss) => {
            note(miss.to_string());
            return extract_file(fmu, file, root, limits);
        }
    };
    file.rewind().map_err(|source| FmuError::Io {
        fmu: fmu.to_string(),
        what: "cannot read".into(),
        source,
    })?;
    // A refused archive fails here; dropping `staged` removes what it wrote.
    let manifest = extract_file(fmu, file, staged.path(), limits)?;
    if identity(file) != before || before.is_none() {
        note("the archive changed while it was read".into());
        drop(staged);
        clear_dir(fmu, root)?;
        return extract_file(fmu, file, root, limits);
    }
    let published = cache::publish(cache_dir, &hash, staged, &manifest);
    match published.and_then(|()| cache::copy_out(cache_dir, &hash, root)) {
        Ok(m) => Ok(m),
        Err(miss) => {
            note(miss.to_string());
            clear_dir(fmu, root)?;
            extract_file(fmu, file, root, limits)
        }
    }
}

/// Empties `dir` (what a failed copy left), keeping the folder.
fn clear_dir(fmu: &str, dir: &Path) -> Result<(), FmuError> {
    let io = |source| FmuError::Io {
        fmu: fmu.to_string(),
        what: format!("cannot empty {}", dir.display()),
        source,
    };
    for e in std::fs::read_dir(dir).map_err(io)? {
        let p = e.map_err(io)?.path();
        if p.is_dir() {
            std::fs::remove_dir_all(&p).map_err(io)?;
        } else {
            std::fs::remove_file(&p).map_err(io)?;
        }
    }
    Ok(())
}

fn check_platform(
    fmu: &str,
    call: &'static str,
    f: unsafe extern "C" fn() -> *const std::ffi::c_char,
    expected: &'static str,
) -> Result<(), FmuError> {
    // SAFETY: a resolved FMI function without arguments returning a static string (or NULL).
    let p = unsafe { f() };
    let found = if p.is_null() {
        "NULL".to_string()
    } else {
        // SAFETY: non-NULL, NUL-terminated per the standard.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    };
    if found != expected {
        return Err(FmuError::Platform {
            fmu: fmu.to_string(),
            call,
            found,
            expected,
        });
    }
    Ok(())
}
