//! The FMI 2.0 C ABI in Rust: the types of `fmi2TypesPlatform.h` ("default" platform) and
//! `fmi2FunctionTypes.h`, shared by the exporting layer (`fmi2-export`), the importer
//! (`fmi2-import`) and the end-to-end tests, so the two sides cannot drift apart.
//!
//! Features: `loader` adds the table of every fmi2 function resolved from a loaded library
//! ([`Functions`]); `logger` adds a variadic logger callback written in C ([`fmi2sys_logger`]),
//! which formats the FMU's message and hands the text to a sink reached through
//! `componentEnvironment` ([`LogEnvHead`]). docs/fmi.md describes the behaviour built on them.

use std::ffi::{c_char, c_int, c_uint, c_void};

/// `fmi2Component`: the instance pointer handed to the master.
pub type Fmi2Component = *mut c_void;
/// `fmi2ComponentEnvironment`: the master's pointer, passed back to every logger call.
pub type Fmi2ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`.
pub type Fmi2FmuState = *mut c_void;
/// `fmi2ValueReference`.
pub type Fmi2ValueReference = c_uint;
/// `fmi2Real`.
pub type Fmi2Real = f64;
/// `fmi2Integer`.
pub type Fmi2Integer = c_int;
/// `fmi2Boolean`: an `int`, read as `!= 0`.
pub type Fmi2Boolean = c_int;
/// `fmi2String`.
pub type Fmi2String = *const c_char;
/// `fmi2Byte`.
pub type Fmi2Byte = c_char;
/// `fmi2Type` arrives as a plain `int` (an out-of-range value must not be undefined behaviour).
pub type Fmi2Type = c_int;
/// `fmi2StatusKind` arrives as a plain `int` for the same reason.
pub type Fmi2StatusKind = c_int;

pub const FMI2_TRUE: Fmi2Boolean = 1;
pub const FMI2_FALSE: Fmi2Boolean = 0;

/// `fmi2ModelExchange`.
pub const FMI2_MODEL_EXCHANGE: Fmi2Type = 0;
/// `fmi2CoSimulation`.
pub const FMI2_CO_SIMULATION: Fmi2Type = 1;

/// `fmi2DoStepStatus`.
pub const FMI2_DO_STEP_STATUS: Fmi2StatusKind = 0;
/// `fmi2PendingStatus`.
pub const FMI2_PENDING_STATUS: Fmi2StatusKind = 1;
/// `fmi2LastSuccessfulTime`.
pub const FMI2_LAST_SUCCESSFUL_TIME: Fmi2StatusKind = 2;
/// `fmi2Terminated`.
pub const FMI2_TERMINATED: Fmi2StatusKind = 3;

/// `fmi2Status` as the C functions pass it: an `int`, which may hold any value when it comes
/// from a foreign binary.
pub type Fmi2Status = c_int;

/// `fmi2Status`. An FMU returns it directly (a `repr(C)` enum is an `int`); an importer reads
/// the raw [`Fmi2Status`] and converts it with [`Status::from_raw`], since a foreign value may be
/// outside the enum.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
    Pending = 5,
}

impl Status {
    /// The status for a C value; `None` for a value outside the enum.
    pub fn from_raw(raw: Fmi2Status) -> Option<Status> {
        Some(match raw {
            0 => Status::Ok,
            1 => Status::Warning,
            2 => Status::Discard,
            3 => Status::Error,
            4 => Status::Fatal,
            5 => Status::Pending,
            _ => return None,
        })
    }

    /// The `fmi2Status` constant's name, for messages.
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "fmi2OK",
            Status::Warning => "fmi2Warning",
            Status::Discard => "fmi2Discard",
            Status::Error => "fmi2Error",
            Status::Fatal => "fmi2Fatal",
            Status::Pending => "fmi2Pending",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// `fmi2CallbackLogger`: variadic. This project's FMUs always call it with the format `"%s"` and
/// the message as the single argument, so a message containing `%` is never interpreted.
pub type Fmi2CallbackLogger = unsafe extern "C" fn(
    env: Fmi2ComponentEnvironment,
    instance_name: Fmi2String,
    status: Fmi2Status,
    category: Fmi2String,
    message: Fmi2String,
    ...
);
/// `fmi2CallbackAllocateMemory`.
pub type Fmi2CallbackAllocateMemory = unsafe extern "C" fn(nobj: usize, size: usize) -> *mut c_void;
/// `fmi2CallbackFreeMemory`.
pub type Fmi2CallbackFreeMemory = unsafe extern "C" fn(obj: *mut c_void);
/// `fmi2StepFinished`.
pub type Fmi2StepFinished = unsafe extern "C" fn(env: Fmi2ComponentEnvironment, status: Fmi2Status);

/// `fmi2CallbackFunctions`, C layout, fields in header order. An FMU copies it at
/// instantiation: the master's struct is only valid during `fmi2Instantiate`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct Fmi2CallbackFunctions {
    pub logger: Option<Fmi2CallbackLogger>,
    pub allocate_memory: Option<Fmi2CallbackAllocateMemory>,
    pub free_memory: Option<Fmi2CallbackFreeMemory>,
    pub step_finished: Option<Fmi2StepFinished>,
    pub component_environment: Fmi2ComponentEnvironment,
}

/// The sink the C logger shim calls with the formatted text (and the raw format, for checks
/// of what the FMU passed); the strings are valid for the call only, `format` may be NULL.
#[cfg(feature = "logger")]
pub type LogSink = unsafe extern "C" fn(
    env: *mut c_void,
    instance: *const c_char,
    status: Fmi2Status,
    category: *const c_char,
    format: *const c_char,
    text: *const c_char,
);

/// The head of what an importer passes as `componentEnvironment` when it registers
/// [`fmi2sys_logger`]: the shim reads the sink from the first field, so the importer's own
/// environment struct must be `#[repr(C)]` with a `LogEnvHead` (or a `LogSink`) first.
#[cfg(feature = "logger")]
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct LogEnvHead {
    pub sink: LogSink,
}

#[cfg(feature = "logger")]
unsafe extern "C" {
    /// The variadic logger of the C shim (csrc/logger.c): formats `format` with the arguments
    /// and calls the sink of `env` ([`LogEnvHead`]); a NULL `env` drops the message.
    pub fn fmi2sys_logger(
        env: Fmi2ComponentEnvironment,
        instance_name: Fmi2String,
        status: Fmi2Status,
        category: Fmi2String,
        format: Fmi2String,
        ...
    );
}

#[cfg(feature = "loader")]
unsafe extern "C" {
    /// libc's, with exactly the `fmi2CallbackAllocateMemory` signature.
    pub fn calloc(nobj: usize, size: usize) -> *mut c_void;
    /// libc's, with exactly the `fmi2CallbackFreeMemory` signature.
    pub fn free(ptr: *mut c_void);
}

#[cfg(feature = "loader")]
macro_rules! fmi2_functions {
    ($($field:ident = $name:literal : $ty:ty;)*) => {
        /// Every fmi2 function of a co-simulation FMU, resolved from its shared library.
        /// Plain function pointers: valid while the `Library` they came from is loaded,
        /// which the owner must guarantee by holding both.
        pub struct Functions {
            $(pub $field: $ty,)*
        }

        /// The names of every function resolved at load time, in the order of the standard's headers.
        pub const FMI2_SYMBOLS: &[&str] = &[$($name),*];

        impl Functions {
            /// Resolves every function; `Err` carries the name of the first missing one.
            ///
            /// # Safety
            /// The library must be an FMI 2.0 binary whose symbols have the standard types.
            pub unsafe fn load(lib: &libloading::Library) -> Result<Functions, &'static str> {
                Ok(Functions {
                    $($field: unsafe {
                        *lib.get::<$ty>(concat!($name, "\0").as_bytes()).map_err(|_| $name)?
                    },)*
                })
            }
        }
    };
}

#[cfg(feature = "loader")]
fmi2_functions! {
    // Common functions.
    get_types_platform = "fmi2GetTypesPlatform": unsafe extern "C" fn() -> *const c_char;
    get_version = "fmi2GetVersion": unsafe extern "C" fn() -> *const c_char;
    set_debug_logging = "fmi2SetDebugLogging":
        unsafe extern "C" fn(Fmi2Component, Fmi2Boolean, usize, *const Fmi2String) -> Fmi2Status;
    instantiate = "fmi2Instantiate":
        unsafe extern "C" fn(
            Fmi2String,
            Fmi2Type,
            Fmi2String,
            Fmi2String,
            *const Fmi2CallbackFunctions,
            Fmi2Boolean,
            Fmi2Boolean,
        ) -> Fmi2Component;
    free_instance = "fmi2FreeInstance": unsafe extern "C" fn(Fmi2Component);
    setup_experiment = "fmi2SetupExperiment":
        unsafe extern "C" fn(Fmi2Component, Fmi2Boolean, Fmi2Real, Fmi2Real, Fmi2Boolean, Fmi2Real)
            -> Fmi2Status;
    enter_initialization_mode = "fmi2EnterInitializationMode":
        unsafe extern "C" fn(Fmi2Component) -> Fmi2Status;
    exit_initialization_mode = "fmi2ExitInitializationMode":
        unsafe extern "C" fn(Fmi2Component) -> Fmi2Status;
    terminate = "fmi2Terminate": unsafe extern "C" fn(Fmi2Component) -> Fmi2Status;
    reset = "fmi2Reset": unsafe extern "C" fn(Fmi2Component) -> Fmi2Status;
    get_real = "fmi2GetReal":
        unsafe extern "C" fn(Fmi2Component, *const Fmi2ValueReference, usize, *mut Fmi2Real)
            -> Fmi2Status;
    get_integer = "fmi2GetInteger":
        unsafe extern "C" fn(Fmi2Component, *const Fmi2ValueReference, usize, *mut Fmi2Integer)
            -> Fmi2Status;
    get_boolean = "fmi2GetBoolean":
        unsafe extern "C" fn(Fmi2Component, *const Fmi2ValueReference, usize, *mut Fmi2Boolean)
            -> Fmi2Status;
    get_string = "fmi2GetString":
        unsafe extern "C" fn(Fmi2Component, *const Fmi2ValueReference, usize, *mut Fmi2String)
            -> Fmi2Status;
    set_real = "fmi2SetReal":
        unsafe extern "C" fn(Fmi2Component, *const Fmi2ValueReference, usize, *const Fmi2Real)
            -> Fmi2Status;
    set_integer = "fmi2SetInteger":
        unsafe extern "C" fn(Fmi2Component, *const Fmi2ValueReference, usize, *const Fmi2Integer)
            -> Fmi2Status;
    set_boolean = "fmi2SetBoolean":
        unsafe extern "C" fn(Fmi2Component, *const Fmi2ValueReference, usize, *const Fmi2Boolean)
            -> Fmi2Status;
    set_string = "fmi2SetString":
        unsafe extern "C" fn(Fmi2Component, *const Fmi2ValueReference, usize, *const Fmi2String)
            -> Fmi2Status;
    get_fmu_state = "fmi2GetFMUstate":
        unsafe extern "C" fn(Fmi2Component, *mut Fmi2FmuState) -> Fmi2Status;
    set_fmu_state = "fmi2SetFMUstate":
        unsafe extern "C" fn(Fmi2Component, Fmi2FmuState) -> Fmi2Status;
    free_fmu_state = "fmi2FreeFMUstate":
        unsafe extern "C" fn(Fmi2Component, *mut Fmi2FmuState) -> Fmi2Status;
    serialized_fmu_state_size = "fmi2SerializedFMUstateSize":
        unsafe extern "C" fn(Fmi2Component, Fmi2FmuState, *mut usize) -> Fmi2Status;
    serialize_fmu_state = "fmi2SerializeFMUstate":
        unsafe extern "C" fn(Fmi2Component, Fmi2FmuState, *mut Fmi2Byte, usize) -> Fmi2Status;
    deserialize_fmu_state = "fmi2DeSerializeFMUstate":
        unsafe extern "C" fn(Fmi2Component, *const Fmi2Byte, usize, *mut Fmi2FmuState)
            -> Fmi2Status;
    get_directional_derivative = "fmi2GetDirectionalDerivative":
        unsafe extern "C" fn(
            Fmi2Component,
            *const Fmi2ValueReference,
            usize,
            *const Fmi2ValueReference,
            usize,
            *const Fmi2Real,
            *mut Fmi2Real,
        ) -> Fmi2Status;
    // Co-simulation functions.
    set_real_input_derivatives = "fmi2SetRealInputDerivatives":
        unsafe extern "C" fn(
            Fmi2Component,
            *const Fmi2ValueReference,
            usize,
            *const Fmi2Integer,
            *const Fmi2Real,
        ) -> Fmi2Status;
    get_real_output_derivatives = "fmi2GetRealOutputDerivatives":
        unsafe extern "C" fn(
            Fmi2Component,
            *const Fmi2ValueReference,
            usize,
            *const Fmi2Integer,
            *mut Fmi2Real,
        ) -> Fmi2Status;
    do_step = "fmi2DoStep":
        unsafe extern "C" fn(Fmi2Component, Fmi2Real, Fmi2Real, Fmi2Boolean) -> Fmi2Status;
    cancel_step = "fmi2CancelStep": unsafe extern "C" fn(Fmi2Component) -> Fmi2Status;
    get_status = "fmi2GetStatus":
        unsafe extern "C" fn(Fmi2Component, Fmi2StatusKind, *mut Fmi2Status) -> Fmi2Status;
    get_real_status = "fmi2GetRealStatus":
        unsafe extern "C" fn(Fmi2Component, Fmi2StatusKind, *mut Fmi2Real) -> Fmi2Status;
    get_integer_status = "fmi2GetIntegerStatus":
        unsafe extern "C" fn(Fmi2Component, Fmi2StatusKind, *mut Fmi2Integer) -> Fmi2Status;
    get_boolean_status = "fmi2GetBooleanStatus":
        unsafe extern "C" fn(Fmi2Component, Fmi2StatusKind, *mut Fmi2Boolean) -> Fmi2Status;
    get_string_status = "fmi2GetStringStatus":
        unsafe extern "C" fn(Fmi2Component, Fmi2StatusKind, *mut Fmi2String) -> Fmi2Status;
}
