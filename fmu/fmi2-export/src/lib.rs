//! Generic FMI 2.0 co-simulation C ABI for models written in Rust. Knows nothing of any
//! particular model.
//!
//! A model crate (a `cdylib`) implements [`Model`], declares its variables once with a
//! [`DeclarationBuilder`], and invokes [`export_fmu!`]. From that one declaration come the
//! modelDescription.xml ([`Declaration::xml`]), its GUID, the value references, the start values
//! and the get/set dispatch, so the XML and the binary cannot disagree.
//!
//! ```
//! use fmi2_export::{
//!     Declaration, DeclarationBuilder, InstanceContext, Logger, Model, ModelError, StepError,
//! };
//!
//! struct Decay {
//!     k: f64,
//!     x: f64,
//! }
//!
//! impl Model for Decay {
//!     fn declaration() -> Result<Declaration<Self>, String> {
//!         let mut b = DeclarationBuilder::<Decay>::new("Decay", "Decay");
//!         b.default_experiment(0.0, 1.0, 0.01);
//!         b.real("k", |m| m.k)
//!             .parameter()
//!             .start(1.0)
//!             .description("decay rate (1/s)")
//!             .setter(|m, v| {
//!                 m.k = v;
//!                 Ok(())
//!             });
//!         b.real("x", |m| m.x).output();
//!         b.build()
//!     }
//!     fn new(_ctx: &InstanceContext<'_>) -> Result<Self, ModelError> {
//!         Ok(Decay { k: 0.0, x: 1.0 })
//!     }
//!     fn exit_initialization(&mut self, _log: &Logger) -> Result<(), ModelError> {
//!         if self.k < 0.0 {
//!             return Err(ModelError::invalid("k", self.k, "must be >= 0"));
//!         }
//!         Ok(())
//!     }
//!     fn do_step(&mut self, _t: f64, h: f64, _log: &Logger) -> Result<(), StepError> {
//!         self.x *= (-self.k * h).exp();
//!         Ok(())
//!     }
//!     fn save_state(&self) -> Result<Vec<u8>, ModelError> {
//!         let mut b = vec![1u8]; // the model's own format version
//!         b.extend_from_slice(&self.k.to_le_bytes());
//!         b.extend_from_slice(&self.x.to_le_bytes());
//!         Ok(b)
//!     }
//!     fn load_state(&mut self, b: &[u8]) -> Result<(), ModelError> {
//!         if b.len() != 17 || b[0] != 1 {
//!             return Err(ModelError::State("Decay state: wrong size or version".into()));
//!         }
//!         self.k = f64::from_le_bytes(b[1..9].try_into().unwrap());
//!         self.x = f64::from_le_bytes(b[9..17].try_into().unwrap());
//!         Ok(())
//!     }
//! }
//!
//! fmi2_export::export_fmu!(Decay);
//!
//! // The packager's view: the XML through the C ABI, the documentation page.
//! let xml = unsafe { std::ffi::CStr::from_ptr(fmi2rsModelDescription()) };
//! let decl = Decay::declaration().unwrap();
//! assert!(xml.to_str().unwrap().contains(decl.guid()));
//! let html = decl.documentation_html("<p>Set k, read x.</p>");
//! assert!(html.contains("decay rate (1/s)"));
//! ```
//!
//! # Sampling semantics (what a model may rely on)
//!
//! At each communication point `t_k` the master sets the inputs (and tunable parameters),
//! then calls `fmi2DoStep(t_k, h)`; [`Model::do_step`] receives `t = t_k` and computes from the
//! inputs as they were set at `t_k`, held constant over `[t_k, t_k + h]` (no input
//! interpolation: `canInterpolateInputs` is false). The outputs read after the step are the
//! values at `t_{k+1} = t_k + h`. The outputs read after `fmi2ExitInitializationMode` and
//! before the first step are the values at the start time, computed in
//! [`Model::exit_initialization`]. A discrete-time model that samples its inputs at `t_k` and
//! holds its command over the next interval thus shows, right after `fmi2DoStep(t_k, h)`, the
//! command it computed from the inputs at `t_k`.
//!
//! # Calling sequence (FMI 2.0 co-simulation state machine)
//!
//! Instantiated → (`fmi2SetupExperiment`) → `fmi2EnterInitializationMode` → InitializationMode
//! → `fmi2ExitInitializationMode` → StepComplete ⇄ `fmi2DoStep` → `fmi2Terminate` → Terminated;
//! `fmi2Reset` from any state but Fatal goes back to Instantiated with the start values. A call
//! in a state that does not allow it logs "illegal call sequence" and returns `fmi2Error`.
//!
//! - Refused arguments (NULL pointers, unknown value references, values outside min/max or not
//!   an enumeration value, a variable that may not be set now, a setter's refusal, a bad step
//!   size or communication point) return `fmi2Error` with a message naming the variable or
//!   argument, and leave the state unchanged: the model was not changed.
//! - A model failure ([`Model::exit_initialization`], [`StepError::Error`], a failed
//!   `load_state` or re-creation at reset) returns `fmi2Error` and enters the Error state, from
//!   which only get, reset, FMU-state restore and free are accepted.
//! - [`StepError::Discard`] returns `fmi2Discard`, enters StepFailed, sets `fmi2Terminated`
//!   and leaves `fmi2LastSuccessfulTime` at `t_k`.
//! - Stop time: a step with `t_k + h` past the stop time given to `fmi2SetupExperiment` (beyond
//!   the time tolerance) is not taken: `fmi2Discard`, StepFailed, `fmi2Terminated` true and
//!   `fmi2LastSuccessfulTime = t_k`. (FMI 2.0: a slave that cannot complete a step returns
//!   fmi2Discard and reports how far it got; a partial step is not attempted.)
//! - Communication points: `currentCommunicationPoint` must equal the FMU's time within
//!   `1e-9 * max(1, |time|) + 1e-12`; the FMU's time then becomes `t_k + h` with the master's
//!   `t_k`, so the master's accumulated time is followed.
//! - A panic in any entry point logs "internal error: <message>", enters Fatal and returns
//!   `fmi2Fatal`; afterwards only `fmi2FreeInstance` is accepted.
//!
//! # Logging
//!
//! The logger is called with the format `"%s"` and the message as its argument, with the
//! instance's `componentEnvironment`. Warnings, discards, errors and fatal errors are always
//! logged; debug messages only for the enabled categories (see [`Logger`]).

#[doc(hidden)]
pub mod abi;
mod declaration;
mod fmu_state;
mod hash;
mod html;
mod instance;
mod logger;
mod markdown;
pub mod si;
mod uri;

use std::path::Path;

pub use declaration::{
    BooleanHandle, Capabilities, Declaration, DeclarationBuilder, EnumHandle, Getter,
    IntegerHandle, RealHandle, STANDARD_LOG_CATEGORIES, Setter, StrSetter, StringHandle, Variable,
};
pub use ffi::Status;
/// The FMI 2.0 C types, shared with importers (crate `fmi2-sys`).
pub use fmi2_sys as ffi;
pub use fmu_state::FORMAT_VERSION as FMU_STATE_FORMAT_VERSION;
pub use instance::MachineState;
pub use logger::Logger;
pub use markdown::sync_generated_section;
pub use model_description;
pub use model_description::{BaseUnit, Causality, DisplayUnit, Initial, Unit, Variability};
pub use uri::resource_path_from_uri;

/// What a model sees of its instance when it is created.
pub struct InstanceContext<'a> {
    /// The `instanceName` given to `fmi2Instantiate`.
    pub instance_name: &'a str,
    /// The `fmuResourceLocation` URI as given (None if NULL).
    pub resource_location: Option<&'a str>,
    /// The resource folder decoded from the URI; None if the URI was NULL or not a local file
    /// URI (a warning was logged). A model that needs resources fails in [`Model::new`].
    pub resource_dir: Option<&'a Path>,
    /// The `visible` argument.
    pub visible: bool,
    pub logger: &'a Logger,
}

/// Why a model refused or failed a call. The message names the variable, value or state at
/// fault; the layer logs it with the fmi2 function and returns `fmi2Error`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ModelError {
    /// One parameter or input is invalid on its own.
    #[error("parameter '{name}' = {value} is invalid: {why}")]
    Invalid {
        name: String,
        value: String,
        why: String,
    },
    /// Parameters that are each valid but do not fit together.
    #[error("{0}")]
    Inconsistent(String),
    /// A saved FMU state that cannot be restored (corrupt, of another version or model).
    #[error("{0}")]
    State(String),
    /// The model cannot do what was asked for another reason.
    #[error("{0}")]
    Failed(String),
}

impl ModelError {
    /// An [`ModelError::Invalid`] for `name` = `value`.
    pub fn invalid(name: impl Into<String>, value: impl ToString, why: impl Into<String>) -> Self {
        ModelError::Invalid {
            name: name.into(),
            value: value.to_string(),
            why: why.into(),
        }
    }
}

/// Why a step did not complete.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StepError {
    /// The step cannot be completed but the instance is sound: `fmi2Discard`, the master may
    /// restore a state or terminate.
    Discard(String),
    /// The model failed: `fmi2Error`, the instance enters the Error state.
    Error(String),
}

/// A co-simulation model behind the C ABI.
///
/// The layer calls these in the FMI order: [`Model::new`] at `fmi2Instantiate` and at
/// `fmi2Reset`, immediately followed by the declared start values through the setters;
/// [`Model::setup_experiment`]; the setters (parameters, inputs); [`Model::enter_initialization`];
/// [`Model::exit_initialization`]; then per communication point the setters of inputs and
/// tunable parameters, [`Model::do_step`] and the getters.
pub trait Model: Send + Sized + 'static {
    /// Builds the model's interface ([`DeclarationBuilder::build`]). Called at every
    /// `fmi2Instantiate`: the instance owns its declaration and frees it with itself, so that
    /// loading and unloading the library leaves nothing allocated (a declaration kept in a
    /// `static` is never dropped and is lost when the library is unloaded). It must build the
    /// same declaration every time. An error makes `fmi2Instantiate` log it and return NULL.
    fn declaration() -> Result<Declaration<Self>, String>;

    /// A new model. The declared start values are applied right after, through the setters,
    /// so the values set here for declared variables are overwritten.
    fn new(ctx: &InstanceContext<'_>) -> Result<Self, ModelError>;

    /// `fmi2SetupExperiment`: start time, stop time if defined, tolerance if defined.
    fn setup_experiment(&mut self, _start: f64, _stop: Option<f64>, _tolerance: Option<f64>) {}

    /// Called once the declared start values have been applied through the setters (at
    /// `fmi2Instantiate` and `fmi2Reset`), before any call of the master. A model whose setters
    /// record "set explicitly" (e.g. overrides of defaults that another parameter selects)
    /// clears that record here, so the start values do not count as the user's choice.
    fn start_values_applied(&mut self) {}

    /// `fmi2EnterInitializationMode`.
    fn enter_initialization(&mut self, _log: &Logger) -> Result<(), ModelError> {
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: check the parameters (refuse inconsistent ones with a
    /// message naming them) and compute the outputs at the start time.
    fn exit_initialization(&mut self, log: &Logger) -> Result<(), ModelError>;

    /// `fmi2DoStep(t, h)`: advance from `t` to `t + h` with the inputs as set at `t`.
    fn do_step(&mut self, t: f64, h: f64, log: &Logger) -> Result<(), StepError>;

    /// Everything that determines the future outputs (state, parameters, inputs), in the
    /// model's own versioned format; the layer adds a header with magic, format version, GUID,
    /// length and checksum. Continuing from a restored state must give bitwise the same
    /// outputs.
    fn save_state(&self) -> Result<Vec<u8>, ModelError>;

    /// Restores what [`Model::save_state`] wrote.
    fn load_state(&mut self, bytes: &[u8]) -> Result<(), ModelError>;

    /// `fmi2Terminate`.
    fn terminate(&mut self, _log: &Logger) -> Result<(), ModelError> {
        Ok(())
    }

    /// An HTML fragment on how to use the model (inserted as given), placed in the generated
    /// documentation page ([`Declaration::documentation_html`], returned by the
    /// `fmi2rsDocumentation` symbol and written by the packager as `documentation/index.html`).
    fn usage_html() -> &'static str {
        ""
    }
}

/// Emits every FMI 2.0 common and co-simulation function as an unmangled `extern "C"` symbol
/// for the model type, plus two non-standard symbols for packagers, so that the FMU's files
/// come from the same declaration as the binary, through the C ABI alone:
/// `fmi2rsModelDescription() -> const char*` (the modelDescription.xml) and
/// `fmi2rsDocumentation() -> const char*` (documentation/index.html, with
/// [`Model::usage_html`]), both NUL-terminated and valid for the life of the library.
///
/// Invoke it once, at the root of the model's `cdylib` crate: `fmi2_export::export_fmu!(MyModel);`
#[macro_export]
macro_rules! export_fmu {
    ($model:ty) => {
        /// # Safety
        /// None required; returns a static string.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetTypesPlatform() -> *const ::std::ffi::c_char {
            $crate::abi::fmi2_get_types_platform()
        }

        /// # Safety
        /// None required; returns a static string.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetVersion() -> *const ::std::ffi::c_char {
            $crate::abi::fmi2_get_version()
        }

        /// # Safety
        /// None required; returns the generated XML (static) or NULL.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2rsModelDescription() -> *const ::std::ffi::c_char {
            // Built on the first call only (packagers call it; importers read the XML file).
            static XML: ::std::sync::OnceLock<::std::ffi::CString> = ::std::sync::OnceLock::new();
            $crate::abi::fmi2rs_model_description::<$model>(&XML)
        }

        /// # Safety
        /// None required; returns the generated documentation page (static) or NULL.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2rsDocumentation() -> *const ::std::ffi::c_char {
            // One page per model type: the static lives in this expansion, not in a generic fn.
            static DOC: ::std::sync::OnceLock<::std::ffi::CString> = ::std::sync::OnceLock::new();
            $crate::abi::fmi2rs_documentation::<$model>(&DOC)
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SetDebugLogging(
            c: $crate::ffi::Fmi2Component,
            logging_on: $crate::ffi::Fmi2Boolean,
            n_categories: usize,
            categories: *const $crate::ffi::Fmi2String,
        ) -> $crate::ffi::Status {
            unsafe {
                $crate::abi::fmi2_set_debug_logging::<$model>(
                    c,
                    logging_on,
                    n_categories,
                    categories,
                )
            }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2Instantiate(
            instance_name: $crate::ffi::Fmi2String,
            fmu_type: $crate::ffi::Fmi2Type,
            guid: $crate::ffi::Fmi2String,
            resource_location: $crate::ffi::Fmi2String,
            functions: *const $crate::ffi::Fmi2CallbackFunctions,
            visible: $crate::ffi::Fmi2Boolean,
            logging_on: $crate::ffi::Fmi2Boolean,
        ) -> $crate::ffi::Fmi2Component {
            unsafe {
                $crate::abi::fmi2_instantiate::<$model>(
                    instance_name,
                    fmu_type,
                    guid,
                    resource_location,
                    functions,
                    visible,
                    logging_on,
                )
            }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2FreeInstance(c: $crate::ffi::Fmi2Component) {
            unsafe { $crate::abi::fmi2_free_instance::<$model>(c) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SetupExperiment(
            c: $crate::ffi::Fmi2Component,
            tolerance_defined: $crate::ffi::Fmi2Boolean,
            tolerance: $crate::ffi::Fmi2Real,
            start_time: $crate::ffi::Fmi2Real,
            stop_time_defined: $crate::ffi::Fmi2Boolean,
            stop_time: $crate::ffi::Fmi2Real,
        ) -> $crate::ffi::Status {
            unsafe {
                $crate::abi::fmi2_setup_experiment::<$model>(
                    c,
                    tolerance_defined,
                    tolerance,
                    start_time,
                    stop_time_defined,
                    stop_time,
                )
            }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2EnterInitializationMode(
            c: $crate::ffi::Fmi2Component,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_enter_initialization_mode::<$model>(c) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2ExitInitializationMode(
            c: $crate::ffi::Fmi2Component,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_exit_initialization_mode::<$model>(c) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2Terminate(
            c: $crate::ffi::Fmi2Component,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_terminate::<$model>(c) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2Reset(c: $crate::ffi::Fmi2Component) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_reset::<$model>(c) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetReal(
            c: $crate::ffi::Fmi2Component,
            vr: *const $crate::ffi::Fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::ffi::Fmi2Real,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_get_real::<$model>(c, vr, nvr, value) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetInteger(
            c: $crate::ffi::Fmi2Component,
            vr: *const $crate::ffi::Fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::ffi::Fmi2Integer,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_get_integer::<$model>(c, vr, nvr, value) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetBoolean(
            c: $crate::ffi::Fmi2Component,
            vr: *const $crate::ffi::Fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::ffi::Fmi2Boolean,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_get_boolean::<$model>(c, vr, nvr, value) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetString(
            c: $crate::ffi::Fmi2Component,
            vr: *const $crate::ffi::Fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::ffi::Fmi2String,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_get_string::<$model>(c, vr, nvr, value) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SetReal(
            c: $crate::ffi::Fmi2Component,
            vr: *const $crate::ffi::Fmi2ValueReference,
            nvr: usize,
            value: *const $crate::ffi::Fmi2Real,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_set_real::<$model>(c, vr, nvr, value) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SetInteger(
            c: $crate::ffi::Fmi2Component,
            vr: *const $crate::ffi::Fmi2ValueReference,
            nvr: usize,
            value: *const $crate::ffi::Fmi2Integer,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_set_integer::<$model>(c, vr, nvr, value) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SetBoolean(
            c: $crate::ffi::Fmi2Component,
            vr: *const $crate::ffi::Fmi2ValueReference,
            nvr: usize,
            value: *const $crate::ffi::Fmi2Boolean,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_set_boolean::<$model>(c, vr, nvr, value) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SetString(
            c: $crate::ffi::Fmi2Component,
            vr: *const $crate::ffi::Fmi2ValueReference,
            nvr: usize,
            value: *const $crate::ffi::Fmi2String,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_set_string::<$model>(c, vr, nvr, value) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetFMUstate(
            c: $crate::ffi::Fmi2Component,
            state: *mut $crate::ffi::Fmi2FmuState,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_get_fmu_state::<$model>(c, state) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SetFMUstate(
            c: $crate::ffi::Fmi2Component,
            state: $crate::ffi::Fmi2FmuState,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_set_fmu_state::<$model>(c, state) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2FreeFMUstate(
            c: $crate::ffi::Fmi2Component,
            state: *mut $crate::ffi::Fmi2FmuState,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_free_fmu_state::<$model>(c, state) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
            c: $crate::ffi::Fmi2Component,
            state: $crate::ffi::Fmi2FmuState,
            size: *mut usize,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_serialized_fmu_state_size::<$model>(c, state, size) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SerializeFMUstate(
            c: $crate::ffi::Fmi2Component,
            state: $crate::ffi::Fmi2FmuState,
            bytes: *mut $crate::ffi::Fmi2Byte,
            size: usize,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_serialize_fmu_state::<$model>(c, state, bytes, size) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
            c: $crate::ffi::Fmi2Component,
            bytes: *const $crate::ffi::Fmi2Byte,
            size: usize,
            state: *mut $crate::ffi::Fmi2FmuState,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_de_serialize_fmu_state::<$model>(c, bytes, size, state) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
            c: $crate::ffi::Fmi2Component,
            v_unknown_ref: *const $crate::ffi::Fmi2ValueReference,
            n_unknown: usize,
            v_known_ref: *const $crate::ffi::Fmi2ValueReference,
            n_known: usize,
            dv_known: *const $crate::ffi::Fmi2Real,
            dv_unknown: *mut $crate::ffi::Fmi2Real,
        ) -> $crate::ffi::Status {
            unsafe {
                $crate::abi::fmi2_get_directional_derivative::<$model>(
                    c,
                    v_unknown_ref,
                    n_unknown,
                    v_known_ref,
                    n_known,
                    dv_known,
                    dv_unknown,
                )
            }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
            c: $crate::ffi::Fmi2Component,
            vr: *const $crate::ffi::Fmi2ValueReference,
            nvr: usize,
            order: *const $crate::ffi::Fmi2Integer,
            value: *const $crate::ffi::Fmi2Real,
        ) -> $crate::ffi::Status {
            unsafe {
                $crate::abi::fmi2_set_real_input_derivatives::<$model>(c, vr, nvr, order, value)
            }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
            c: $crate::ffi::Fmi2Component,
            vr: *const $crate::ffi::Fmi2ValueReference,
            nvr: usize,
            order: *const $crate::ffi::Fmi2Integer,
            value: *mut $crate::ffi::Fmi2Real,
        ) -> $crate::ffi::Status {
            unsafe {
                $crate::abi::fmi2_get_real_output_derivatives::<$model>(c, vr, nvr, order, value)
            }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2DoStep(
            c: $crate::ffi::Fmi2Component,
            current_communication_point: $crate::ffi::Fmi2Real,
            communication_step_size: $crate::ffi::Fmi2Real,
            no_set_fmu_state_prior_current_point: $crate::ffi::Fmi2Boolean,
        ) -> $crate::ffi::Status {
            unsafe {
                $crate::abi::fmi2_do_step::<$model>(
                    c,
                    current_communication_point,
                    communication_step_size,
                    no_set_fmu_state_prior_current_point,
                )
            }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2CancelStep(
            c: $crate::ffi::Fmi2Component,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_cancel_step::<$model>(c) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetStatus(
            c: $crate::ffi::Fmi2Component,
            kind: $crate::ffi::Fmi2StatusKind,
            value: *mut $crate::ffi::Status,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_get_status::<$model>(c, kind, value) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetRealStatus(
            c: $crate::ffi::Fmi2Component,
            kind: $crate::ffi::Fmi2StatusKind,
            value: *mut $crate::ffi::Fmi2Real,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_get_real_status::<$model>(c, kind, value) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetIntegerStatus(
            c: $crate::ffi::Fmi2Component,
            kind: $crate::ffi::Fmi2StatusKind,
            value: *mut $crate::ffi::Fmi2Integer,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_get_integer_status::<$model>(c, kind, value) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetBooleanStatus(
            c: $crate::ffi::Fmi2Component,
            kind: $crate::ffi::Fmi2StatusKind,
            value: *mut $crate::ffi::Fmi2Boolean,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_get_boolean_status::<$model>(c, kind, value) }
        }

        /// # Safety
        /// The FMI 2.0 contract on every pointer argument.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetStringStatus(
            c: $crate::ffi::Fmi2Component,
            kind: $crate::ffi::Fmi2StatusKind,
            value: *mut $crate::ffi::Fmi2String,
        ) -> $crate::ffi::Status {
            unsafe { $crate::abi::fmi2_get_string_status::<$model>(c, kind, value) }
        }
    };
}
