//! `harness package`: builds the two FMU cdylibs in release (linux64, and win64 with
//! `x86_64-pc-windows-gnu` + mingw-w64 where that toolchain is installed) and writes
//! `target/fmu/<Model>.fmu`. The modelDescription.xml and the documentation page are read out of
//! the built library through two extra C symbols (`fmi2rsModelDescription`,
//! `fmi2rsDocumentation`), so the XML always comes from the same declaration the binary
//! dispatches on, and the packager knows the FMUs through the C ABI only.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::SystemTime;

use model_description::ModelDescription;

/// One FMU this workspace packages: its cargo package and its model identifier (the library name).
#[derive(Clone, Copy, Debug)]
pub struct FmuCrate {
    pub package: &'static str,
    pub model_identifier: &'static str,
}

pub const FMU_CRATES: [FmuCrate; 2] = [
    FmuCrate {
        package: "quad-controller-fmu",
        model_identifier: "QuadController",
    },
    FmuCrate {
        package: "quad-plant-fmu",
        model_identifier: "Quadcopter",
    },
];

pub const WIN64_TARGET: &str = "x86_64-pc-windows-gnu";

#[derive(Debug, thiserror::Error)]
pub enum PackageError {
    #[error("package: {0}")]
    Io(String),
    #[error("package: `{command}` failed: {why}")]
    Build { command: String, why: String },
    #[error("package: {library}: {why}")]
    Library { library: String, why: String },
    #[error("package: the generated modelDescription.xml of {model} is invalid: {why}")]
    Invalid { model: String, why: String },
}

#[derive(Clone, Debug)]
pub struct PackageOptions {
    /// Workspace root (holds Cargo.toml and target/).
    pub root: PathBuf,
    /// Fail when the win64 cross toolchain is missing, instead of packaging linux64 only.
    pub require_win64: bool,
    /// Print cargo's output.
    pub verbose: bool,
}

impl PackageOptions {
    pub fn new(root: PathBuf) -> Self {
        Self {
            root,
            require_win64: false,
            verbose: false,
        }
    }
}

/// The workspace root this harness was built from.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

pub fn fmu_dir(root: &Path) -> PathBuf {
    target_dir(root).join("fmu")
}

fn target_dir(root: &Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"))
}

pub fn fmu_path(root: &Path, c: &FmuCrate) -> PathBuf {
    fmu_dir(root).join(format!("{}.fmu", c.model_identifier))
}

/// Newest modification time under the source folders an FMU is built from.
fn newest_source(root: &Path) -> Result<SystemTime, PackageError> {
    let mut newest = SystemTime::UNIX_EPOCH;
    let mut stack: Vec<PathBuf> = ["fmu", "modelDescription", "study-metrics"]
        .iter()
        .map(|d| root.join(d))
        .collect();
    for f in ["Cargo.toml", "Cargo.lock"] {
        stack.push(root.join(f));
    }
    while let Some(p) = stack.pop() {
        let meta = match fs::metadata(&p) {
            Ok(m) => m,
            Err(_) => continue,
        };
        if meta.is_dir() {
            let rd =
                fs::read_dir(&p).map_err(|e| PackageError::Io(format!("{}: {e}", p.display())))?;
            for entry in rd.flatten() {
                stack.push(entry.path());
            }
        } else if let Ok(m) = meta.modified() {
            newest = newest.max(m);
        }
    }
    Ok(newest)
}

/// Whether any FMU is missing or older than the newest of its sources.
pub fn is_stale(root: &Path) -> Result<bool, PackageError> {
    let src = newest_source(root)?;
    for c in &FMU_CRATES {
        match fs::metadata(fmu_path(root, c)).and_then(|m| m.modified()) {
            Ok(t) if t >= src => {}
            _ => return Ok(true),
        }
    }
    Ok(false)
}

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string())
}

fn run_cargo_build(opts: &PackageOptions, target: Option<&str>) -> Result<(), PackageError> {
    let mut cmd = Command::new(cargo());
    cmd.current_dir(&opts.root).arg("build").arg("--release");
    for c in &FMU_CRATES {
        cmd.arg("-p").arg(c.package);
    }
    if let Some(t) = target {
        cmd.arg("--target").arg(t);
    }
    if !opts.verbose {
        cmd.arg("--quiet");
    }
    let shown = format!("{cmd:?}");
    let out = cmd.output().map_err(|e| PackageError::Build {
        command: shown.clone(),
        why: e.to_string(),
    })?;
    if !out.status.success() {
        return Err(PackageError::Build {
            command: shown,
            why: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    Ok(())
}

/// Whether the win64 cross build can work here: the rustup target and the mingw-w64 linker.
pub fn win64_available() -> bool {
    let target = Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output()
        .map(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .any(|l| l.trim() == WIN64_TARGET)
        })
        .unwrap_or(false);
    let linker = Command::new("x86_64-w64-mingw32-gcc")
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    target && linker
}

/// What [`package`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PackageReport {
    pub written: Vec<PathBuf>,
    /// Whether the FMUs hold win64 binaries too (the cross toolchain was installed).
    pub win64: bool,
}

/// Builds and writes every FMU.
pub fn package(opts: &PackageOptions) -> Result<PackageReport, PackageError> {
    run_cargo_build(opts, None)?;
    let win64 = if win64_available() {
        run_cargo_build(opts, Some(WIN64_TARGET))?;
        true
    } else if opts.require_win64 {
        return Err(PackageError::Build {
            command: format!("cargo build --target {WIN64_TARGET}"),
            why: "the win64 cross toolchain is missing: `rustup target add x86_64-pc-windows-gnu` and `apt-get install gcc-mingw-w64-x86-64`".into(),
        });
    } else {
        false
    };
    let target = target_dir(&opts.root);
    let out_dir = fmu_dir(&opts.root);
    fs::create_dir_all(&out_dir)
        .map_err(|e| PackageError::Io(format!("{}: {e}", out_dir.display())))?;
    let mut written = Vec::new();
    for c in &FMU_CRATES {
        let so = target
            .join("release")
            .join(format!("lib{}.so", c.model_identifier));
        // The XML and the documentation page come out of the built library itself, so they
        // always describe the declaration the binary dispatches on.
        let [xml, doc] = fmi2_import::fmu::library_strings(
            &so,
            ["fmi2rsModelDescription", "fmi2rsDocumentation"],
        )
        .map_err(|why| PackageError::Library {
            library: so.display().to_string(),
            why,
        })?;
        let md = ModelDescription::from_xml(&xml).map_err(|e| PackageError::Invalid {
            model: c.model_identifier.into(),
            why: e.to_string(),
        })?;
        let problems = md.check();
        if !problems.is_empty() {
            let why = problems
                .iter()
                .map(|p| p.to_string())
                .collect::<Vec<_>>()
                .join("; ");
            return Err(PackageError::Invalid {
                model: c.model_identifier.into(),
                why,
            });
        }
        let mut entries: Vec<(String, Vec<u8>)> = vec![
            ("modelDescription.xml".into(), xml.into_bytes()),
            ("documentation/index.html".into(), doc.into_bytes()),
        ];
        let read =
            |p: &Path| fs::read(p).map_err(|e| PackageError::Io(format!("{}: {e}", p.display())));
        entries.push((
            format!("binaries/linux64/{}.so", c.model_identifier),
            read(&so)?,
        ));
        if win64 {
            let dll = target
                .join(WIN64_TARGET)
                .join("release")
                .join(format!("{}.dll", c.model_identifier));
            entries.push((
                format!("binaries/win64/{}.dll", c.model_identifier),
                read(&dll)?,
            ));
        }
        let path = fmu_path(&opts.root, c);
        write_zip(&path, &entries)?;
        written.push(path);
    }
    Ok(PackageReport { written, win64 })
}

/// Writes the archive next to its final name first, so a failed run never leaves a torn FMU.
fn write_zip(path: &Path, entries: &[(String, Vec<u8>)]) -> Result<(), PackageError> {
    let io = |e: std::io::Error| PackageError::Io(format!("{}: {e}", path.display()));
    // Unique per process: two packagers running at once must not rename each other's file.
    let tmp = path.with_extension(format!("fmu.{}.partial", std::process::id()));
    {
        let file = fs::File::create(&tmp).map_err(io)?;
        let mut zip = zip::ZipWriter::new(file);
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .unix_permissions(0o644);
        for dir in ["binaries/", "documentation/", "resources/"] {
            zip.add_directory(dir, options)
                .map_err(|e| PackageError::Io(format!("{}: {e}", path.display())))?;
        }
        for (name, data) in entries {
            zip.start_file(name.as_str(), options)
                .map_err(|e| PackageError::Io(format!("{}: {name}: {e}", path.display())))?;
            zip.write_all(data).map_err(io)?;
        }
        zip.finish()
            .map_err(|e| PackageError::Io(format!("{}: {e}", path.display())))?;
    }
    fs::rename(&tmp, path).map_err(io)
}
