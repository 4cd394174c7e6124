//! The test model exported through `export_fmu!`, and a minimal master that drives it only
//! through the exported `extern "C"` functions, with a logger that records every message.

#![allow(dead_code)] // Each test binary uses a different part of the helpers.

pub mod logger;
pub mod model;

use std::ffi::{CStr, CString, c_char, c_int};
use std::sync::OnceLock;

use fmi2_export::ffi::*;
use fmi2_export::model_description::{ModelDescription, VarType};

pub use logger::{Env, callbacks};
pub use model::Dahlquist;

fmi2_export::export_fmu!(crate::common::Dahlquist);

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
