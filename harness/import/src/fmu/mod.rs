//! Importing FMI 2.0 co-simulation FMUs through their C ABI, the way fmpy does (docs/fmi.md,
//! "Importer side"): unzip into a private folder, parse `modelDescription.xml`, load
//! `binaries/linux64/<modelIdentifier>.so`, resolve every fmi2 function, and drive instances
//! through a safe API where every call returns a `Result` naming the FMU, the call and the time.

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

pub use error::FmuError;
pub use extract::{file_uri, unsafe_entry_reason};
pub use ffi::FMI2_SYMBOLS;
pub use fmi2_sys as ffi;
pub use fmi2_sys::Status;
pub use instance::{FmuState, Instance, StatusKind, StepOutcome, Value};
pub use log::LogRecord;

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
    _dir: TempDir,
}

impl Fmu {
    /// Opens an FMU, extracting it into a private folder under the system temporary directory.
    pub fn open(path: &Path) -> Result<Fmu, FmuError> {
        let fmu = path.display().to_string();
        let dir = tempfile::Builder::new()
            .prefix("fmu-")
            .tempdir()
            .map_err(|source| FmuError::Io {
                fmu,
                what: "cannot create a temporary folder".into(),
                source,
            })?;
        Fmu::open_into(path, dir)
    }

    /// Like [`Fmu::open`], with the private folder created inside `parent`.
    pub fn open_in(path: &Path, parent: &Path) -> Result<Fmu, FmuError> {
        let fmu = path.display().to_string();
        let dir = tempfile::Builder::new()
            .prefix("fmu-")
            .tempdir_in(parent)
            .map_err(|source| FmuError::Io {
                fmu,
                what: format!("cannot create a temporary folder in {}", parent.display()),
                source,
            })?;
        Fmu::open_into(path, dir)
    }

    fn open_into(path: &Path, dir: TempDir) -> Result<Fmu, FmuError> {
        let fmu = path.display().to_string();
        let io = |what: String| {
            let fmu = fmu.clone();
            move |source| FmuError::Io { fmu, what, source }
        };

        let file = std::fs::File::open(path).map_err(io("cannot open".into()))?;
        let mut archive =
            zip::ZipArchive::new(std::io::BufReader::new(file)).map_err(|source| {
                FmuError::Zip {
                    fmu: fmu.clone(),
                    source,
                }
            })?;
        // The real path (no symlinks): it goes into the resource URI.
        let root = dir
            .path()
            .canonicalize()
            .map_err(io(format!("cannot resolve {}", dir.path().display())))?;
        extract::extract(&fmu, &mut archive, &root)?;

        let xml_path = root.join("modelDescription.xml");
        if !xml_path.is_file() {
            return Err(FmuError::MissingFile {
                fmu,
                file: "modelDescription.xml".into(),
            });
        }
        let xml = std::fs::read_to_string(&xml_path)
            .map_err(io("cannot read modelDescription.xml".into()))?;
        let description =
            ModelDescription::from_xml(&xml).map_err(|source| FmuError::ModelDescription {
                fmu: fmu.clone(),
                source,
            })?;
        let unsupported = |why: String| FmuError::Unsupported {
            fmu: fmu.clone(),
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

    /// The folder the archive was extracted into (removed when the last user is dropped).
    pub fn extracted_dir(&self) -> &Path {
        &self.inner.root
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
