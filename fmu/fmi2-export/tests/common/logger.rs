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
