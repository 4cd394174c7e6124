//! The test model built as a real `cdylib` (`examples/dahlquist_fmu.rs`), loaded with `dlopen`
//! like fmpy does: every fmi2 symbol must resolve, and the library must run through the C ABI
//! alone, with the XML taken from `fmi2rsModelDescription`.

use std::ffi::{CStr, c_char, c_int, c_void};
use std::path::PathBuf;
use std::sync::Mutex;

use fmi2_export::ffi::*;
use fmi2_export::model_description::ModelDescription;
use libloading::{Library, Symbol};

/// Every function of FMI 2.0 for co-simulation (common and CS-specific), plus this crate's
/// `fmi2rsModelDescription` and `fmi2rsDocumentation`.
const SYMBOLS: [&str; 36] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
    "fmi2rsModelDescription",
    "fmi2rsDocumentation",
];

/// `cargo test` builds the examples next to the test binaries' `deps` folder.
fn library_path() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().unwrap().parent().unwrap();
    let name = format!(
        "{}dahlquist_fmu{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    let p = profile_dir.join("examples").join(name);
    assert!(
        p.exists(),
        "{} is missing: it is built by `cargo test -p fmi2-export` (which builds the examples)",
        p.display()
    );
    p
}

static MESSAGES: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// Fixed-arity stand-in for the variadic logger; see `tests/common/mod.rs` on why the FMU's
/// call `(…, "%s", message)` reaches it intact on the Linux and Windows x86-64 ABIs.
extern "C" fn logger(
    _env: *mut c_void,
    _name: *const c_char,
    status: c_int,
    _category: *const c_char,
    format: *const c_char,
    arg: *const c_char,
) {
    let format = unsafe { CStr::from_ptr(format) }.to_string_lossy();
    assert_eq!(format, "%s");
    let msg = unsafe { CStr::from_ptr(arg) }
        .to_string_lossy()
        .into_owned();
    MESSAGES.lock().unwrap().push(format!("{status}: {msg}"));
}

#[test]
fn the_cdylib_exports_every_symbol_and_runs() {
    let lib = unsafe { Library::new(library_path()) }.expect("dlopen");
    for s in SYMBOLS {
        let r: Result<Symbol<unsafe extern "C" fn()>, _> = unsafe { lib.get(s.as_bytes()) };
        assert!(r.is_ok(), "symbol {s} is not exported");
    }
    unsafe {
        let xml_fn: Symbol<unsafe extern "C" fn() -> *const c_char> =
            lib.get(b"fmi2rsModelDescription").unwrap();
        let xml = CStr::from_ptr(xml_fn()).to_str().unwrap().to_string();
        let md = ModelDescription::from_xml(&xml).unwrap();
        assert!(md.check().is_empty(), "{:?}", md.check());
        assert_eq!(
            md.co_simulation.as_ref().unwrap().model_identifier,
            "Dahlquist"
        );
        let guid = std::ffi::CString::new(md.guid.clone()).unwrap();
        let vr = |n: &str| md.variable(n).unwrap().value_reference;

        type Instantiate = unsafe extern "C" fn(
            Fmi2String,
            Fmi2Type,
            Fmi2String,
            Fmi2String,
            *const Fmi2CallbackFunctions,
            Fmi2Boolean,
            Fmi2Boolean,
        ) -> Fmi2Component;
        let instantiate: Symbol<Instantiate> = lib.get(b"fmi2Instantiate").unwrap();
        let setup: Symbol<
            unsafe extern "C" fn(Fmi2Component, Fmi2Boolean, f64, f64, Fmi2Boolean, f64) -> Status,
        > = lib.get(b"fmi2SetupExperiment").unwrap();
        let enter: Symbol<unsafe extern "C" fn(Fmi2Component) -> Status> =
            lib.get(b"fmi2EnterInitializationMode").unwrap();
        let exit: Symbol<unsafe extern "C" fn(Fmi2Component) -> Status> =
            lib.get(b"fmi2ExitInitializationMode").unwrap();
        let set_real: Symbol<
            unsafe extern "C" fn(Fmi2Component, *const u32, usize, *const f64) -> Status,
        > = lib.get(b"fmi2SetReal").unwrap();
        let get_real: Symbol<
            unsafe extern "C" fn(Fmi2Component, *const u32, usize, *mut f64) -> Status,
        > = lib.get(b"fmi2GetReal").unwrap();
        let do_step: Symbol<unsafe extern "C" fn(Fmi2Component, f64, f64, Fmi2Boolean) -> Status> =
            lib.get(b"fmi2DoStep").unwrap();
        let terminate: Symbol<unsafe extern "C" fn(Fmi2Component) -> Status> =
            lib.get(b"fmi2Terminate").unwrap();
        let free: Symbol<unsafe extern "C" fn(Fmi2Component)> =
            lib.get(b"fmi2FreeInstance").unwrap();

        type Fixed = extern "C" fn(
            *mut c_void,
            *const c_char,
            c_int,
            *const c_char,
            *const c_char,
            *const c_char,
        );
        let cb = Fmi2CallbackFunctions {
            logger: Some(std::mem::transmute::<Fixed, Fmi2CallbackLogger>(logger)),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        };
        let c = instantiate(
            c"lib".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            c"file:///tmp/resources".as_ptr(),
            &cb,
            0,
            0,
        );
        assert!(!c.is_null(), "{:?}", MESSAGES.lock().unwrap());
        assert_eq!(setup(c, 0, 0.0, 0.0, 1, 1.0), Status::Ok);
        let k = 2.0;
        assert_eq!(set_real(c, &vr("k"), 1, &k), Status::Ok);
        assert_eq!(enter(c), Status::Ok);
        assert_eq!(exit(c), Status::Ok);
        let mut t = 0.0;
        let mut expected = 1.0f64;
        for _ in 0..100 {
            assert_eq!(do_step(c, t, 0.01, 1), Status::Ok);
            t += 0.01;
            expected *= (-2.0f64 * 0.01).exp();
        }
        let mut x = 0.0;
        assert_eq!(get_real(c, &vr("x"), 1, &mut x), Status::Ok);
        assert_eq!(x.to_bits(), expected.to_bits());
        assert_eq!(
            do_step(c, t, 0.01, 1),
            Status::Discard,
            "past the stop time"
        );
        assert_eq!(terminate(c), Status::Ok);
        free(c);
        let msgs = MESSAGES.lock().unwrap();
        assert!(
            msgs.iter()
                .any(|m| m.contains("would pass the stop time 1")),
            "{msgs:?}"
        );
    }
}
