//! 1000 instantiate / initialize / step / FMU-state / free cycles of each packaged FMU in one
//! process: resident memory must not grow (docs/fmi.md §13: "no leak over thousands of
//! instantiate/free cycles") and no thread may be left running after `fmi2FreeInstance`.
//!
//! Its own test file, so its own process: no other test allocates while the resident set is
//! read. The two tests share one lock so that they do not disturb each other either.
//!
//! Requires the packaged FMUs: `cargo run --release -p harness -- package` (scripts/test does).

use std::path::PathBuf;
use std::sync::Mutex;

use fmi2_import::fmu::{Fmu, Value};

const WARM_UP: usize = 50;
const CYCLES: usize = 1000;
/// Allowed growth of VmRSS over the 1000 cycles.
const MAX_GROWTH_KB: u64 = 1024;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn fmu_file(model: &str) -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target"));
    let path = target.join("fmu").join(format!("{model}.fmu"));
    assert!(
        path.is_file(),
        "{} not found: run `cargo run --release -p harness -- package` first (scripts/test does)",
        path.display()
    );
    path
}

/// A field of /proc/self/status, in its unit (kB for VmRSS).
fn proc_status(field: &str) -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").expect("read /proc/self/status");
    let line = status
        .lines()
        .find_map(|l| l.strip_prefix(field)?.strip_prefix(':'))
        .unwrap_or_else(|| panic!("no {field} in /proc/self/status"));
    line.split_whitespace()
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("cannot parse {field}: {line:?}"))
}

/// One full life of an instance: instantiate, setupExperiment, initialization with `params`,
/// two steps, an FMU state got, serialized, deserialized and freed, terminate, free.
fn cycle(fmu: &Fmu, params: &[(&str, Value)]) {
    let run = || -> Result<(), fmi2_import::FmuError> {
        let mut i = fmu.instantiate("cycle", false)?;
        i.setup_experiment(0.0, Some(10.0), None)?;
        i.enter_initialization_mode()?;
        for (name, value) in params {
            i.set_by_name(name, value)?;
        }
        i.exit_initialization_mode()?;
        i.do_step(0.0, 0.01)?;
        let state = i.get_fmu_state()?;
        let bytes = i.serialize_fmu_state(&state)?;
        let copy = i.deserialize_fmu_state(&bytes)?;
        i.set_fmu_state(&copy)?;
        i.free_fmu_state(copy)?;
        i.free_fmu_state(state)?;
        i.do_step(0.01, 0.01)?;
        i.terminate()?;
        Ok(()) // dropping `i` calls fmi2FreeInstance
    };
    run().unwrap_or_else(|e| panic!("{e}"));
}

/// Runs the warm-up, reads VmRSS, runs the cycles, reads it again; returns (before, after).
fn measure(model: &str, params: impl Fn(usize) -> Vec<(&'static str, Value)>) -> (u64, u64) {
    let _lock = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let fmu = Fmu::open(&fmu_file(model)).unwrap_or_else(|e| panic!("{e}"));
    let threads = proc_status("Threads");
    for k in 0..WARM_UP {
        cycle(&fmu, &params(k));
    }
    let before = proc_status("VmRSS");
    for k in 0..CYCLES {
        cycle(&fmu, &params(k));
    }
    let after = proc_status("VmRSS");
    assert_eq!(
        proc_status("Threads"),
        threads,
        "{model}: threads left running after fmi2FreeInstance"
    );
    eprintln!(
        "{model}: VmRSS {before} kB after {WARM_UP} warm-up cycles, {after} kB after {CYCLES} more: \
         growth {} kB",
        after as i64 - before as i64
    );
    (before, after)
}

#[test]
fn controller_1000_cycles_do_not_grow_resident_memory() {
    // Every controller kind in turn (1 mpc, 2 mpc_dob, 3 pid, 4 lqr), each built at
    // fmi2ExitInitializationMode.
    let (before, after) = measure("QuadController", |k| {
        vec![
            ("controller", Value::Integer((k % 4) as i32 + 1)),
            ("model_m", Value::Real(0.5 + 0.001 * (k % 7) as f64)),
        ]
    });
    assert!(
        after.saturating_sub(before) < MAX_GROWTH_KB,
        "QuadController: VmRSS grew by {} kB over {CYCLES} cycles ({before} -> {after} kB)",
        after - before
    );
}

#[test]
fn plant_1000_cycles_do_not_grow_resident_memory() {
    // Every wind model in turn (1 none, 2 constant, 3 gust, 4 dryden).
    let (before, after) = measure("Quadcopter", |k| {
        vec![
            ("wind_model", Value::Integer((k % 4) as i32 + 1)),
            ("wind_seed", Value::Integer(k as i32)),
            ("m", Value::Real(0.5 + 0.001 * (k % 7) as f64)),
        ]
    });
    assert!(
        after.saturating_sub(before) < MAX_GROWTH_KB,
        "Quadcopter: VmRSS grew by {} kB over {CYCLES} cycles ({before} -> {after} kB)",
        after - before
    );
}

// ---- load and unload ------------------------------------------------------------------------

/// Loads of the library in [`load_unload_does_not_grow_resident_memory`].
const LOADS: usize = 200;
/// Allowed growth of VmRSS over the loads. Before each instance built its own declaration, the
/// static one was lost at every unload: about 200 kB per load of the controller (40 MB here).
const MAX_LOAD_GROWTH_KB: u64 = 4096;

unsafe extern "C" fn quiet(
    _env: *mut std::ffi::c_void,
    _instance: *const std::ffi::c_char,
    _status: std::ffi::c_int,
    _category: *const std::ffi::c_char,
    _format: *const std::ffi::c_char,
    _text: *const std::ffi::c_char,
) {
}

/// One load of the binary at `so`: dlopen, instantiate, initialize, one step, free, dlclose.
fn load_once(so: &std::path::Path, guid: &std::ffi::CStr, uri: &std::ffi::CStr) {
    use fmi2_sys::{FMI2_CO_SIMULATION, FMI2_FALSE, FMI2_TRUE, Fmi2CallbackFunctions, Functions};
    // SAFETY: the FMU's own binary, an FMI 2.0 library.
    let lib = unsafe { libloading::Library::new(so) }.expect("load the binary");
    let f = unsafe { Functions::load(&lib) }.unwrap_or_else(|s| panic!("missing {s}"));
    let head = fmi2_sys::LogEnvHead { sink: quiet };
    let cb = Fmi2CallbackFunctions {
        logger: Some(fmi2_sys::fmi2sys_logger),
        allocate_memory: Some(fmi2_sys::calloc),
        free_memory: Some(fmi2_sys::free),
        step_finished: None,
        component_environment: std::ptr::from_ref(&head).cast_mut().cast(),
    };
    // SAFETY: every pointer is valid for the calls; `head` outlives the instance.
    unsafe {
        let c = (f.instantiate)(
            c"load".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            uri.as_ptr(),
            &cb,
            FMI2_FALSE,
            FMI2_FALSE,
        );
        assert!(!c.is_null(), "fmi2Instantiate returned NULL");
        assert_eq!(
            (f.setup_experiment)(c, FMI2_FALSE, 0.0, 0.0, FMI2_TRUE, 1.0),
            0
        );
        assert_eq!((f.enter_initialization_mode)(c), 0);
        assert_eq!((f.exit_initialization_mode)(c), 0);
        assert_eq!((f.do_step)(c, 0.0, 0.01, FMI2_TRUE), 0);
        (f.free_instance)(c);
    }
    // dlclose: `f`'s pointers are not used past this point.
    drop(lib);
}

/// Whether a file is mapped into this process.
fn mapped(path: &std::path::Path) -> bool {
    let maps = std::fs::read_to_string("/proc/self/maps").expect("read /proc/self/maps");
    maps.contains(path.to_str().expect("a UTF-8 path"))
}

/// docs/fmi.md §13: loading and unloading a library leaves nothing allocated (each instance
/// owns its declaration; nothing is kept in a static). Each FMU's binary is copied out of its
/// extraction folder, so that this test's loads are the only ones and each dlclose unloads it
/// (checked in /proc/self/maps).
#[test]
fn load_unload_does_not_grow_resident_memory() {
    let _lock = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    for model in ["QuadController", "Quadcopter"] {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let (so, guid) = {
            let fmu = Fmu::open(&fmu_file(model)).unwrap_or_else(|e| panic!("{e}"));
            let so = dir.path().join(format!("{model}.so"));
            let from = fmu
                .extracted_dir()
                .join(format!("binaries/linux64/{model}.so"));
            std::fs::copy(&from, &so).expect("copy the binary");
            let guid = std::ffi::CString::new(fmu.model_description().guid.as_str()).unwrap();
            (so, guid)
        }; // the importer's own load of the FMU is closed here
        std::fs::create_dir_all(dir.path().join("resources")).unwrap();
        let uri =
            std::ffi::CString::new(format!("file://{}/resources", dir.path().display())).unwrap();
        for _ in 0..WARM_UP {
            load_once(&so, &guid, &uri);
        }
        assert!(
            !mapped(&so),
            "{model}: the library stayed mapped after dlclose"
        );
        let before = proc_status("VmRSS");
        for _ in 0..LOADS {
            load_once(&so, &guid, &uri);
        }
        let after = proc_status("VmRSS");
        assert!(
            !mapped(&so),
            "{model}: the library stayed mapped after dlclose"
        );
        eprintln!(
            "{model}: VmRSS {before} kB after {WARM_UP} warm-up loads, {after} kB after {LOADS} more: \
             growth {} kB",
            after as i64 - before as i64
        );
        assert!(
            after.saturating_sub(before) < MAX_LOAD_GROWTH_KB,
            "{model}: VmRSS grew by {} kB over {LOADS} loads ({before} -> {after} kB)",
            after - before
        );
    }
}
