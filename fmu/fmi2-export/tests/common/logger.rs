//! A logger callback that records every message in its component environment, shared by the
//! test binaries (no FMU symbols here, so any binary can include it).

#![allow(dead_code)] // Each test binary uses a different part.

use std::ffi::{CStr, c_char, c_int, c_void};
use std::sync::Mutex;

use fmi2_export::ffi::*;

#[derive(Clone, Debug)]
pub struct Record {
    pub instance: String,
    pub status: c_int,
    pub category: String,
    pub message: String,
}

/// The component environment: one per instance, so the records also show that the FMU passes
/// back the right `componentEnvironment`. `repr(C)` with the sink first, where the logger shim
/// of `fmi2-sys` reads it.
#[repr(C)]
pub struct Env {
    head: fmi2_sys::LogEnvHead,
    pub records: Mutex<Vec<Record>>,
    /// Set if the FMU ever called the logger with a format other than "%s".
    pub bad_format: Mutex<Option<String>>,
}

impl Default for Env {
    fn default() -> Self {
        Env {
            head: fmi2_sys::LogEnvHead { sink: record_sink },
            records: Mutex::new(Vec::new()),
            bad_format: Mutex::new(None),
        }
    }
}

/// The sink of the C logger shim (`fmi2_sys::fmi2sys_logger`): the formatted text and the raw
/// format the FMU passed.
unsafe extern "C" fn record_sink(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    format: *const c_char,
    text: *const c_char,
) {
    let s = |p: *const c_char| {
        if p.is_null() {
            "<NULL>".to_string()
        } else {
            // SAFETY: the shim passes NUL-terminated strings valid for the call.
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
        message: s(text),
    });
}

pub fn callbacks(env: &Env) -> Fmi2CallbackFunctions {
    Fmi2CallbackFunctions {
        logger: Some(fmi2_sys::fmi2sys_logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: env as *const Env as *mut c_void,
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
