//! The instance's handle on the master's logger callback.

use std::ffi::CString;
use std::sync::Arc;

use model_description::LogCategory;

use crate::ffi::{Fmi2CallbackFunctions, Status};

/// Logs through the master's `fmi2CallbackLogger`, with the instance name and the
/// `componentEnvironment` of this instance.
///
/// Messages with status Warning, Discard, Error or Fatal are always passed on (category
/// `logStatusWarning` ... `logStatusFatal`). Messages with status OK are debug messages: they are
/// passed on only when their category (or `logAll`) is enabled by `loggingOn` at instantiation
/// or by `fmi2SetDebugLogging`.
///
/// Not `Send`: it holds the master's environment pointer, which belongs to the instance.
#[derive(Clone)]
pub struct Logger {
    instance_name: CString,
    callbacks: Fmi2CallbackFunctions,
    categories: Arc<[LogCategory]>,
    enabled: Vec<bool>,
}

impl Logger {
    pub(crate) fn new(
        instance_name: &str,
        callbacks: Fmi2CallbackFunctions,
        categories: &[LogCategory],
        logging_on: bool,
    ) -> Self {
        Logger {
            instance_name: c_string_lossy(instance_name),
            callbacks,
            categories: categories.into(),
            enabled: vec![logging_on; categories.len()],
        }
    }

    /// The instance name given to `fmi2Instantiate`.
    pub fn instance_name(&self) -> String {
        self.instance_name.to_string_lossy().into_owned()
    }

    /// Whether a debug message of this category would be passed on (use it to skip
    /// formatting expensive messages).
    pub fn enabled(&self, category: &str) -> bool {
        let on = |name: &str| {
            self.categories
                .iter()
                .position(|c| c.name == name)
                .is_some_and(|i| self.enabled[i])
        };
        on(category) || on("logAll")
    }

    /// Logs `message` with `status`; an OK message only if its category is enabled.
    pub fn log(&self, status: Status, category: &str, message: &str) {
        if status >= Status::Warning || self.enabled(category) {
            self.emit(status, category, message);
        }
    }

    /// A debug message (status OK) in a declared category.
    pub fn debug(&self, category: &str, message: &str) {
        self.log(Status::Ok, category, message);
    }

    /// An information message (status OK) in category `logInfo`: what the model runs, once at
    /// `fmi2ExitInitializationMode`. Passed on when `logInfo` (or `logAll`) is enabled, as
    /// every status-OK message.
    pub fn info(&self, message: &str) {
        self.log(Status::Ok, "logInfo", message);
    }

    /// Always logged, category `logStatusWarning`.
    pub fn warning(&self, message: &str) {
        self.emit(Status::Warning, "logStatusWarning", message);
    }

    /// Always logged, category `logStatusError`.
    pub fn error(&self, message: &str) {
        self.emit(Status::Error, "logStatusError", message);
    }

    /// Always logged, category `logStatusDiscard`.
    pub(crate) fn discard(&self, message: &str) {
        self.emit(Status::Discard, "logStatusDiscard", message);
    }

    /// Always logged, category `logStatusFatal`.
    pub(crate) fn fatal(&self, message: &str) {
        self.emit(Status::Fatal, "logStatusFatal", message);
    }

    /// `fmi2SetDebugLogging`: with no categories, all of them follow `on`; otherwise only the
    /// listed ones. An undeclared category is refused and nothing is changed.
    pub(crate) fn set_debug_logging(&mut self, on: bool, names: &[&str]) -> Result<(), String> {
        let mut idx = Vec::with_capacity(names.len());
        for n in names {
            match self.categories.iter().position(|c| c.name == *n) {
                Some(i) => idx.push(i),
                None => {
                    let known: Vec<&str> =
                        self.categories.iter().map(|c| c.name.as_str()).collect();
                    return Err(format!(
                        "unknown log category '{n}'; the declared ones are: {}",
                        known.join(", ")
                    ));
                }
            }
        }
        if names.is_empty() {
            self.enabled.iter_mut().for_each(|e| *e = on);
        } else {
            idx.into_iter().for_each(|i| self.enabled[i] = on);
        }
        Ok(())
    }

    fn emit(&self, status: Status, category: &str, message: &str) {
        let Some(logger) = self.callbacks.logger else {
            return;
        };
        let category = c_string_lossy(category);
        let message = c_string_lossy(message);
        // SAFETY: the callback and environment were copied from the master's callback struct;
        // every string is NUL-terminated and outlives the call. The format is "%s" with the
        // message as its one argument, so a '%' in the message is never interpreted.
        unsafe {
            logger(
                self.callbacks.component_environment,
                self.instance_name.as_ptr(),
                status as crate::ffi::Fmi2Status,
                category.as_ptr(),
                c"%s".as_ptr(),
                message.as_ptr(),
            );
        }
    }
}

/// A C string of `s`, with any NUL replaced (a message must never be cut or refused).
pub(crate) fn c_string_lossy(s: &str) -> CString {
    CString::new(s.replace('\0', "\u{FFFD}")).expect("NUL bytes were replaced")
}
