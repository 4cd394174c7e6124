//! The FMI 2.0 C ABI as the harness sees it (`fmi2TypesPlatform.h` "default", `fmi2FunctionTypes.h`).
//!
//! Every common and every co-simulation function is resolved when the FMU is loaded
//! (FMI.md, "Harness side"): a missing one is an error naming it, not a crash later.

use std::ffi::{c_char, c_int, c_uint, c_void};

use libloading::Library;

pub type Fmi2Component = *mut c_void;
pub type Fmi2ComponentEnvironment = *mut c_void;
pub type Fmi2FmuState = *mut c_void;
pub type Fmi2ValueReference = c_uint;
pub type Fmi2Real = f64;
pub type Fmi2Integer = c_int;
/// 4 bytes; read as `!= 0`.
pub type Fmi2Boolean = c_int;
pub type Fmi2String = *const c_char;
pub type Fmi2Byte = c_char;
/// `fmi2Status`, a C enum.
pub type Fmi2Status = c_int;
/// `fmi2Type`, a C enum: ModelExchange = 0, CoSimulation = 1.
pub type Fmi2Type = c_int;
/// `fmi2StatusKind`, a C enum.
pub type Fmi2StatusKind = c_int;

pub const FMI2_TRUE: Fmi2Boolean = 1;
pub const FMI2_FALSE: Fmi2Boolean = 0;
pub const FMI2_CO_SIMULATION: Fmi2Type = 1;

pub type Fmi2CallbackLogger = unsafe extern "C" fn(
    Fmi2ComponentEnvironment,
    Fmi2String,
    Fmi2Status,
    Fmi2String,
    Fmi2String,
    ...
);
pub type Fmi2CallbackAllocateMemory = unsafe extern "C" fn(usize, usize) -> *mut c_void;
pub type Fmi2CallbackFreeMemory = unsafe extern "C" fn(*mut c_void);
pub type Fmi2StepFinished = unsafe extern "C" fn(Fmi2ComponentEnvironment, Fmi2Status);

/// `fmi2CallbackFunctions`, C layout in the order of the standard header.
#[repr(C)]
pub struct Fmi2CallbackFunctions {
    pub logger: Option<Fmi2CallbackLogger>,
    pub allocate_memory: Option<Fmi2CallbackAllocateMemory>,
    pub free_memory: Option<Fmi2CallbackFreeMemory>,
    pub step_finished: Option<Fmi2StepFinished>,
    pub component_environment: Fmi2ComponentEnvironment,
}

unsafe extern "C" {
    /// The variadic logger of the C shim (csrc/logger.c).
    pub fn harness_logger(
        env: Fmi2ComponentEnvironment,
        instance_name: Fmi2String,
        status: Fmi2Status,
        category: Fmi2String,
        message: Fmi2String,
        ...
    );
    /// libc's, with exactly the `fmi2CallbackAllocateMemory` signature.
    pub fn calloc(nobj: usize, size: usize) -> *mut c_void;
    /// libc's, with exactly the `fmi2CallbackFreeMemory` signature.
    pub fn free(ptr: *mut c_void);
}

macro_rules! fmi2_functions {
    ($($field:ident = $name:literal : $ty:ty;)*) => {
        /// Every fmi2 function of a co-simulation FMU, resolved from its shared library.
        /// Plain function pointers: valid while the `Library` they came from is loaded,
        /// which the owner (`FmuInner`) guarantees by holding both.
        pub struct Functions {
            $(pub $field: $ty,)*
        }

        /// The names of every function resolved at load time, in the order of FMI.md.
        pub const FMI2_SYMBOLS: &[&str] = &[$($name),*];

        impl Functions {
            /// Resolves every function; `Err` carries the name of the first missing one.
            ///
            /// # Safety
            /// The library must be an FMI 2.0 binary whose symbols have the standard types.
            pub unsafe fn load(lib: &Library) -> Result<Functions, &'static str> {
                Ok(Functions {
                    $($field: unsafe {
                        *lib.get::<$ty>(concat!($name, "\0").as_bytes()).map_err(|_| $name)?
                    },)*
                })
            }
        }
    };
}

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
