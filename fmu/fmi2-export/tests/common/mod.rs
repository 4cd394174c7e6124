//! The test model exported through `export_fmu!`, and a minimal master that drives it only
//! through the exported `extern "C"` functions, with a logger that records every message.

#![allow(dead_code)] // Each test binary uses a different part of the helpers.

pub mod model;

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::sync::{Mutex, OnceLock};

use fmi2_export::ffi::*;
use fmi2_export::model_description::{ModelDescription, VarType};

pub use model::Dahlquist;

fmi2_export::export_fmu!(crate::common::Dahlquist);

#[derive(Clone, Debug)]
pub struct Record {
    pub instance: String,
    pub status: c_int,
    pub category: String,
    pub message: String,
}

/// The component environment: one per instance, so the records also show that the FMU passes
/// back the right `componentEnvironment`.
#[derive(Default)]
pub struct Env {
    pub records: Mutex<Vec<Record>>,
    /// Set if the FMU ever called the logger with a format other than "%s".
    pub bad_format: Mutex<Option<String>>,
}

/// The logger, written with fixed arity: stable Rust cannot define a C-variadic function. The
/// FMU always calls it with exactly one variadic argument, a `char*`. On the System V x86-64,
/// AArch64 Linux and Win64 calling conventions a variadic caller passes its leading integer and
/// pointer arguments, the variadic ones included, in the same registers as a fixed-arity call
/// (the caller only also sets %al on x86-64, which a fixed-arity callee ignores), so this
/// definition receives them intact. (Not so on Apple AArch64, where variadic arguments go on the
/// stack; the project targets Linux and Windows.)
extern "C" fn record_logger(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    format: *const c_char,
    arg: *const c_char,
) {
    let s = |p: *const c_char| {
        if p.is_null() {
            "<NULL>".to_string()
        } else {
            // SAFETY: the FMU passes NUL-terminated strings.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    // SAFETY: every instance is created with a pointer to a live Env.
    let env = unsafe { &*(env as *const Env) };
    let format = s(format);
    if format != "%s" {
        *env.bad_format.lock().unwrap() = Some(format.clone());
    }
    env.records.lock().unwrap().push(Record {
        instance: s(instance),
        status,
        category: s(category),
        message: if format == "%s" { s(arg) } else { format },
    });
}

pub fn callbacks(env: &Env) -> Fmi2CallbackFunctions {
    type Fixed = extern "C" fn(
        *mut c_void,
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const c_char,
    );
    // SAFETY: see `record_logger` on why the fixed-arity definition is called correctly.
    let logger: Fmi2CallbackLogger =
        unsafe { std::mem::transmute::<Fixed, Fmi2CallbackLogger>(record_logger) };
    Fmi2CallbackFunctions {
        logger: Some(logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: env as *const Env as *mut c_void,
    }
}

/// The XML as a master would get it (through the extra symbol), parsed.
pub fn description() -> &'static ModelDescription {
    static D: OnceLock<ModelDescription> = OnceLock::new();
    D.get_or_init(|| {
        // SAFETY: returns a static NUL-terminated string.
        let p = unsafe { fmi2rsModelDescription() };
        assert!(!p.is_null());
        let xml = unsafe { CStr::from_ptr(p) }.to_str().unwrap();
        ModelDescription::from_xml(xml).expect("generated XML parses")
    })
}

pub fn guid() -> CString {
    CString::new(description().guid.clone()).unwrap()
}

pub fn vr(name: &str) -> u32 {
    description()
        .variable(name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .value_reference
}

pub fn vr_of(name: &str, t: VarType) -> u32 {
    let v = description().variable(name).unwrap();
    assert_eq!(v.var_type(), t, "{name}");
    v.value_reference
}

/// One instance; freed on drop.
pub struct Fmu {
    pub c: Fmi2Component,
    pub env: Box<Env>,
}

// SAFETY: an instance is driven by one thread at a time (the FMI rule); the test moves it.
unsafe impl Send for Fmu {}

impl Fmu {
    pub fn try_new(
        name: Option<&str>,
        fmu_type: c_int,
        guid: Option<&CStr>,
        resources: Option<&str>,
        logging_on: bool,
    ) -> (Fmi2Component, Box<Env>) {
        let env = Box::<Env>::default();
        let cb = callbacks(&env);
        let name = name.map(|n| CString::new(n).unwrap());
        let res = resources.map(|r| CString::new(r).unwrap());
        // SAFETY: valid strings or NULL, a valid callback struct that outlives the call.
        let c = unsafe {
            fmi2Instantiate(
                name.as_ref().map_or(std::ptr::null(), |n| n.as_ptr()),
                fmu_type,
                guid.map_or(std::ptr::null(), |g| g.as_ptr()),
                res.as_ref().map_or(std::ptr::null(), |r| r.as_ptr()),
                &cb,
                FMI2_FALSE,
                c_int::from(logging_on),
            )
        };
        (c, env)
    }

    pub fn new(name: &str) -> Fmu {
        Self::with_resources(name, Some("file:///tmp/res"))
    }

    pub fn with_resources(name: &str, resources: Option<&str>) -> Fmu {
        let (c, env) = Self::try_new(
            Some(name),
            FMI2_CO_SIMULATION,
            Some(&guid()),
            resources,
            false,
        );
        assert!(!c.is_null(), "instantiate failed: {:?}", env.messages());
        Fmu { c, env }
    }

    /// Instantiated, set up (start 0, stop if given), initialized, with `params` set before.
    pub fn initialized(name: &str, stop: Option<f64>, params: &[(&str, f64)]) -> Fmu {
        let f = Fmu::new(name);
        assert_eq!(f.setup(0.0, stop), Status::Ok);
        for (n, v) in params {
            assert_eq!(f.set_real(n, *v), Status::Ok, "{n}: {:?}", f.env.messages());
        }
        assert_eq!(f.enter(), Status::Ok);
        assert_eq!(f.exit(), Status::Ok, "{:?}", f.env.messages());
        f
    }

    pub fn setup(&self, start: f64, stop: Option<f64>) -> Status {
        unsafe {
            fmi2SetupExperiment(
                self.c,
                FMI2_FALSE,
                0.0,
                start,
                c_int::from(stop.is_some()),
                stop.unwrap_or(0.0),
            )
        }
    }
    pub fn enter(&self) -> Status {
        unsafe { fmi2EnterInitializationMode(self.c) }
    }
    pub fn exit(&self) -> Status {
        unsafe { fmi2ExitInitializationMode(self.c) }
    }
    pub fn step(&self, t: f64, h: f64) -> Status {
        unsafe { fmi2DoStep(self.c, t, h, FMI2_TRUE) }
    }
    pub fn terminate(&self) -> Status {
        unsafe { fmi2Terminate(self.c) }
    }
    pub fn reset(&self) -> Status {
        unsafe { fmi2Reset(self.c) }
    }

    pub fn set_real(&self, name: &str, v: f64) -> Status {
        let r = vr_of(name, VarType::Real);
        unsafe { fmi2SetReal(self.c, &r, 1, &v) }
    }
    pub fn get_real(&self, name: &str) -> (Status, f64) {
        let r = vr_of(name, VarType::Real);
        let mut v = f64::NAN;
        let s = unsafe { fmi2GetReal(self.c, &r, 1, &mut v) };
        (s, v)
    }
    pub fn real(&self, name: &str) -> f64 {
        let (s, v) = self.get_real(name);
        assert_eq!(s, Status::Ok, "get {name}: {:?}", self.env.messages());
        v
    }
    pub fn set_integer(&self, name: &str, v: i32) -> Status {
        let r = vr_of(name, VarType::Integer);
        unsafe { fmi2SetInteger(self.c, &r, 1, &v) }
    }
    pub fn integer(&self, name: &str) -> i32 {
        let r = vr_of(name, VarType::Integer);
        let mut v = i32::MIN;
        assert_eq!(unsafe { fmi2GetInteger(self.c, &r, 1, &mut v) }, Status::Ok);
        v
    }
    pub fn set_boolean_raw(&self, name: &str, v: c_int) -> Status {
        let r = vr_of(name, VarType::Boolean);
        unsafe { fmi2SetBoolean(self.c, &r, 1, &v) }
    }
    pub fn boolean(&self, name: &str) -> c_int {
        let r = vr_of(name, VarType::Boolean);
        let mut v = -7;
        assert_eq!(unsafe { fmi2GetBoolean(self.c, &r, 1, &mut v) }, Status::Ok);
        v
    }
    pub fn set_string(&self, name: &str, v: &str) -> Status {
        let r = vr_of(name, VarType::String);
        let c = CString::new(v).unwrap();
        let p = c.as_ptr();
        unsafe { fmi2SetString(self.c, &r, 1, &p) }
    }
    pub fn string(&self, name: &str) -> String {
        let r = vr_of(name, VarType::String);
        let mut p: *const c_char = std::ptr::null();
        assert_eq!(unsafe { fmi2GetString(self.c, &r, 1, &mut p) }, Status::Ok);
        unsafe { CStr::from_ptr(p) }.to_str().unwrap().to_string()
    }

    pub fn terminated(&self) -> (Status, c_int) {
        let mut v = -1;
        let s = unsafe { fmi2GetBooleanStatus(self.c, FMI2_TERMINATED, &mut v) };
        (s, v)
    }
    pub fn last_successful_time(&self) -> (Status, f64) {
        let mut v = f64::NAN;
        let s = unsafe { fmi2GetRealStatus(self.c, FMI2_LAST_SUCCESSFUL_TIME, &mut v) };
        (s, v)
    }

    /// Every output of every type, as bit patterns, in XML order.
    pub fn outputs(&self) -> Vec<u64> {
        let mut out = Vec::new();
        for v in description().outputs() {
            match v.var_type() {
                VarType::Real => out.push(self.real(&v.name).to_bits()),
                VarType::Integer => out.push(self.integer(&v.name) as u64),
                VarType::Boolean => out.push(self.boolean(&v.name) as u64),
                VarType::String => out.extend(self.string(&v.name).bytes().map(u64::from)),
            }
        }
        out
    }

    pub fn set_debug_logging(&self, on: bool, categories: &[&str]) -> Status {
        let c: Vec<CString> = categories
            .iter()
            .map(|s| CString::new(*s).unwrap())
            .collect();
        let p: Vec<*const c_char> = c.iter().map(|s| s.as_ptr()).collect();
        unsafe { fmi2SetDebugLogging(self.c, c_int::from(on), p.len(), p.as_ptr()) }
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) };
        if let Some(f) = self.env.bad_format.lock().unwrap().as_ref() {
            panic!("the FMU called the logger with the format {f:?}, not \"%s\"");
        }
    }
}

impl Env {
    pub fn messages(&self) -> Vec<String> {
        self.records
            .lock()
            .unwrap()
            .iter()
            .map(|r| format!("[{}|{}|{}] {}", r.status, r.category, r.instance, r.message))
            .collect()
    }
    pub fn clear(&self) {
        self.records.lock().unwrap().clear();
    }
    /// The first record whose message contains every needle.
    pub fn find(&self, needles: &[&str]) -> Option<Record> {
        self.records
            .lock()
            .unwrap()
            .iter()
            .find(|r| needles.iter().all(|n| r.message.contains(n)))
            .cloned()
    }
    #[track_caller]
    pub fn expect(&self, needles: &[&str]) -> Record {
        self.find(needles).unwrap_or_else(|| {
            panic!(
                "no log message contains {needles:?}; got:\n{}",
                self.messages().join("\n")
            )
        })
    }
    pub fn count_status(&self, status: Status) -> usize {
        self.records
            .lock()
            .unwrap()
            .iter()
            .filter(|r| r.status == status as c_int)
            .count()
    }
}
