//! The generic bodies of the fmi2 functions. [`export_fmu!`](crate::export_fmu) emits one
//! `extern "C"` symbol per function that calls the function of the same name here.
//!
//! Every function catches panics (a panic logs "internal error: ..." where a logger is
//! reachable, marks the instance Fatal and returns `fmi2Fatal`), and checks every pointer and
//! length before it is used.

#![allow(clippy::missing_safety_doc)] // The safety contract is the FMI 2.0 standard's, stated once below.

use std::any::Any;
use std::ffi::{CStr, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

use crate::Model;
use crate::ffi::*;
use crate::fmu_state::Snapshot;
use crate::instance::{Instance, MachineState, mask};
use crate::logger::Logger;
use crate::uri::resource_path_from_uri;

// Safety contract of every function here (the FMI 2.0 standard's): a non-NULL component is one
// returned by `fmi2Instantiate` of the same model and not freed; a non-NULL array argument holds
// at least the stated number of elements; a non-NULL string is NUL-terminated; a non-NULL
// `fmi2FMUstate` was produced by this FMU and not freed. NULL pointers, unknown value
// references and misaligned or unmarked components are detected and refused.

fn panic_message(p: &(dyn Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic with a non-string payload".to_string()
    }
}

/// Runs `f` on the instance behind `c` if the call is allowed in its state.
unsafe fn with_instance<M: Model>(
    c: Fmi2Component,
    function: &'static str,
    allowed: u8,
    f: impl FnOnce(&mut Instance<M>) -> Status,
) -> Status {
    // SAFETY: the FMI contract on `c`; NULL and unmarked pointers give None.
    let Some(inst) = (unsafe { Instance::<M>::from_component(c) }) else {
        return Status::Error;
    };
    let r = catch_unwind(AssertUnwindSafe(|| {
        if let Err(s) = inst.allowed(function, allowed) {
            return s;
        }
        f(inst)
    }));
    match r {
        Ok(s) => s,
        Err(p) => {
            inst.set_fatal();
            let msg = format!("{function}: internal error: {}", panic_message(p.as_ref()));
            // Logging must not unwind either (the message is already built; belt and braces).
            let _ = catch_unwind(AssertUnwindSafe(|| inst.logger.fatal(&msg)));
            Status::Fatal
        }
    }
}

/// A slice from a C array: empty for `n == 0` (the pointer may then be NULL), else an error
/// naming the argument if it is NULL, misaligned or impossibly long.
unsafe fn array<'a, T>(
    function: &str,
    what: &str,
    p: *const T,
    n: usize,
) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    check_array(function, what, p, n)?;
    // SAFETY: non-NULL, aligned, length representable; the FMI contract says n elements.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

unsafe fn array_mut<'a, T>(
    function: &str,
    what: &str,
    p: *mut T,
    n: usize,
) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    check_array(function, what, p.cast_const(), n)?;
    // SAFETY: as in `array`.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

fn check_array<T>(function: &str, what: &str, p: *const T, n: usize) -> Result<(), String> {
    if p.is_null() {
        return Err(format!("{function}: {what} is NULL but its length is {n}"));
    }
    if !p.is_aligned() {
        return Err(format!("{function}: {what} is misaligned"));
    }
    if n.checked_mul(size_of::<T>())
        .is_none_or(|b| b > isize::MAX as usize)
    {
        return Err(format!(
            "{function}: length {n} of {what} is impossibly large"
        ));
    }
    Ok(())
}

/// A `&mut T` from an out-pointer, or an error naming it if NULL or misaligned.
unsafe fn out<'a, T>(function: &str, what: &str, p: *mut T) -> Result<&'a mut T, String> {
    if p.is_null() {
        return Err(format!("{function}: {what} is NULL"));
    }
    if !p.is_aligned() {
        return Err(format!("{function}: {what} is misaligned"));
    }
    // SAFETY: non-NULL, aligned, and by the FMI contract points to a T.
    Ok(unsafe { &mut *p })
}

/// Converts a pointer-checking error into a logged `fmi2Error`.
fn refused<M: Model>(inst: &Instance<M>, e: String) -> Status {
    inst.logger.error(&e);
    Status::Error
}

macro_rules! tri {
    ($inst:expr, $e:expr) => {
        match $e {
            Ok(v) => v,
            Err(msg) => return refused($inst, msg),
        }
    };
}

// ---- functions without an instance ------------------------------------------------------

pub fn fmi2_get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

pub fn fmi2_get_version() -> *const c_char {
    c"2.0".as_ptr()
}

/// The generated documentation page (variables with units, sampling semantics, the model's
/// usage notes), NUL-terminated and cached in `cell`; NULL if it cannot be built.
pub fn fmi2rs_documentation<M: Model>(
    cell: &'static std::sync::OnceLock<std::ffi::CString>,
) -> *const c_char {
    let page = || -> Result<std::ffi::CString, String> {
        let html = M::declaration()?.documentation_html(M::usage_html());
        Ok(std::ffi::CString::new(html.replace('\0', "")).expect("NULs removed"))
    };
    cached("fmi2rsDocumentation", cell, page)
}

/// The generated modelDescription.xml, NUL-terminated and cached in `cell`; NULL if the
/// declaration cannot be built (the error is then printed to stderr, as there is no logger).
pub fn fmi2rs_model_description<M: Model>(
    cell: &'static std::sync::OnceLock<std::ffi::CString>,
) -> *const c_char {
    cached("fmi2rsModelDescription", cell, || {
        Ok(M::declaration()?.xml_cstr().to_owned())
    })
}

/// The string in `cell`, built by `make` on the first call; NULL (with the reason on stderr,
/// there is no logger) if it cannot be built. The cell lives as long as the library: only
/// packagers call these two symbols, once each.
fn cached(
    function: &str,
    cell: &'static std::sync::OnceLock<std::ffi::CString>,
    make: impl FnOnce() -> Result<std::ffi::CString, String>,
) -> *const c_char {
    let r = catch_unwind(AssertUnwindSafe(|| -> Result<*const c_char, String> {
        if let Some(c) = cell.get() {
            return Ok(c.as_ptr());
        }
        let c = make()?;
        Ok(cell.get_or_init(|| c).as_ptr())
    }));
    match r {
        Ok(Ok(p)) => p,
        Ok(Err(e)) => {
            eprintln!("{function}: {e}");
            std::ptr::null()
        }
        Err(p) => {
            eprintln!("{function}: internal error: {}", panic_message(p.as_ref()));
            std::ptr::null()
        }
    }
}

// ---- creation and destruction -----------------------------------------------------------

/// Reads an optional C string (NULL gives `None`); invalid UTF-8 is replaced.
unsafe fn opt_str(p: *const c_char) -> Option<String> {
    // SAFETY: the FMI contract: a non-NULL string is NUL-terminated.
    (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

pub unsafe fn fmi2_instantiate<M: Model>(
    instance_name: Fmi2String,
    fmu_type: Fmi2Type,
    guid: Fmi2String,
    resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    if functions.is_null() || !functions.is_aligned() {
        return std::ptr::null_mut();
    }
    // Copied: the master's struct is valid only during this call.
    // SAFETY: non-NULL and aligned; the FMI contract says it is an fmi2CallbackFunctions.
    let callbacks = unsafe { functions.read() };
    if callbacks.logger.is_none() {
        return std::ptr::null_mut();
    }
    // SAFETY: the FMI contract on the strings.
    let name = unsafe { opt_str(instance_name) };
    let guid = unsafe { opt_str(guid) };
    let resource_location = unsafe { opt_str(resource_location) };
    let r = catch_unwind(AssertUnwindSafe(|| {
        let decl = match M::declaration() {
            Ok(d) => d,
            Err(e) => {
                let logger = Logger::new(name.as_deref().unwrap_or(""), callbacks, &[], false);
                logger.error(&format!("fmi2Instantiate: {e}"));
                return std::ptr::null_mut();
            }
        };
        let logger = Logger::new(
            name.as_deref().unwrap_or(""),
            callbacks,
            decl.log_categories(),
            logging_on != FMI2_FALSE,
        );
        let fail = |msg: String| {
            logger.error(&format!("fmi2Instantiate: {msg}"));
            std::ptr::null_mut()
        };
        let name = match name.as_deref() {
            None => return fail("instanceName is NULL".into()),
            Some("") => return fail("instanceName is empty".into()),
            Some(n) => n.to_string(),
        };
        match fmu_type {
            FMI2_CO_SIMULATION => {}
            FMI2_MODEL_EXCHANGE => {
                return fail(format!(
                    "'{}' is a co-simulation FMU; fmuType fmi2ModelExchange is not supported",
                    decl.model_name()
                ));
            }
            other => {
                return fail(format!(
                    "invalid fmuType {other} (expected fmi2CoSimulation = 1)"
                ));
            }
        }
        match guid.as_deref() {
            None => return fail("fmuGUID is NULL".into()),
            Some(g) if g != decl.guid() => {
                return fail(format!(
                    "fmuGUID '{g}' does not match this binary's GUID '{}': the modelDescription.xml \
                     and the binary are from different builds",
                    decl.guid()
                ));
            }
            Some(_) => {}
        }
        let resource_dir = match resource_location.as_deref() {
            None => {
                logger.warning(
                    "fmi2Instantiate: fmuResourceLocation is NULL; the model gets no resource folder",
                );
                None
            }
            Some(uri) => match resource_path_from_uri(uri) {
                Ok(p) => Some(p),
                Err(e) => {
                    logger.warning(&format!(
                        "fmi2Instantiate: {e}; the model gets no resource folder"
                    ));
                    None
                }
            },
        };
        if logger.enabled("logFmiCalls") {
            logger.debug(
                "logFmiCalls",
                &format!(
                    "fmi2Instantiate(instanceName = '{name}', resources = {:?}, visible = {}, loggingOn = {})",
                    resource_dir,
                    visible != FMI2_FALSE,
                    logging_on != FMI2_FALSE
                ),
            );
        }
        match Instance::<M>::create(
            decl,
            logger.clone(),
            name,
            resource_location.clone(),
            resource_dir,
            visible != FMI2_FALSE,
        ) {
            Ok(inst) => Box::into_raw(Box::new(inst)).cast::<c_void>(),
            Err(e) => fail(e),
        }
    }));
    match r {
        Ok(c) => c,
        Err(p) => {
            let msg = format!(
                "fmi2Instantiate: internal error: {}",
                panic_message(p.as_ref())
            );
            let _ = catch_unwind(AssertUnwindSafe(|| {
                let logger = Logger::new(name.as_deref().unwrap_or(""), callbacks, &[], false);
                logger.fatal(&msg);
            }));
            std::ptr::null_mut()
        }
    }
}

/// Frees the instance in every state (also Fatal: leaving it allocated helps nobody).
pub unsafe fn fmi2_free_instance<M: Model>(c: Fmi2Component) {
    // SAFETY: the FMI contract on `c`.
    let Some(inst) = (unsafe { Instance::<M>::from_component(c) }) else {
        return;
    };
    inst.unmark();
    let logger = inst.logger.clone();
    // SAFETY: `c` came from Box::into_raw in fmi2_instantiate and is freed exactly once here
    // (the mark is cleared, so a repeated free is refused while the memory is still mapped).
    let boxed = unsafe { Box::from_raw(c.cast::<Instance<M>>()) };
    if let Err(p) = catch_unwind(AssertUnwindSafe(move || drop(boxed))) {
        let msg = format!(
            "fmi2FreeInstance: internal error: {}",
            panic_message(p.as_ref())
        );
        let _ = catch_unwind(AssertUnwindSafe(|| logger.fatal(&msg)));
    }
}

// ---- common functions -------------------------------------------------------------------

pub unsafe fn fmi2_set_debug_logging<M: Model>(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n_categories: usize,
    categories: *const Fmi2String,
) -> Status {
    const F: &str = "fmi2SetDebugLogging";
    unsafe {
        with_instance::<M>(c, F, mask::SET_DEBUG_LOGGING, |inst| {
            let ptrs = tri!(inst, array(F, "categories[]", categories, n_categories));
            let mut names = Vec::with_capacity(ptrs.len());
            for (i, &p) in ptrs.iter().enumerate() {
                if p.is_null() {
                    return refused(inst, format!("{F}: categories[{i}] is NULL"));
                }
                match CStr::from_ptr(p).to_str() {
                    Ok(s) => names.push(s),
                    Err(_) => return refused(inst, format!("{F}: categories[{i}] is not UTF-8")),
                }
            }
            inst.set_debug_logging(logging_on != FMI2_FALSE, &names)
        })
    }
}

pub unsafe fn fmi2_setup_experiment<M: Model>(
    c: Fmi2Component,
    tolerance_defined: Fmi2Boolean,
    tolerance: Fmi2Real,
    start_time: Fmi2Real,
    stop_time_defined: Fmi2Boolean,
    stop_time: Fmi2Real,
) -> Status {
    unsafe {
        with_instance::<M>(c, "fmi2SetupExperiment", mask::SETUP_EXPERIMENT, |inst| {
            inst.setup_experiment(
                (tolerance_defined != FMI2_FALSE).then_some(tolerance),
                start_time,
                (stop_time_defined != FMI2_FALSE).then_some(stop_time),
            )
        })
    }
}

pub unsafe fn fmi2_enter_initialization_mode<M: Model>(c: Fmi2Component) -> Status {
    unsafe {
        with_instance::<M>(
            c,
            "fmi2EnterInitializationMode",
            mask::ENTER_INITIALIZATION,
            |inst| inst.enter_initialization_mode(),
        )
    }
}

pub unsafe fn fmi2_exit_initialization_mode<M: Model>(c: Fmi2Component) -> Status {
    unsafe {
        with_instance::<M>(
            c,
            "fmi2ExitInitializationMode",
            mask::EXIT_INITIALIZATION,
            |inst| inst.exit_initialization_mode(),
        )
    }
}

pub unsafe fn fmi2_terminate<M: Model>(c: Fmi2Component) -> Status {
    unsafe { with_instance::<M>(c, "fmi2Terminate", mask::TERMINATE, |inst| inst.terminate()) }
}

pub unsafe fn fmi2_reset<M: Model>(c: Fmi2Component) -> Status {
    unsafe { with_instance::<M>(c, "fmi2Reset", mask::RESET, |inst| inst.reset()) }
}

macro_rules! getter {
    ($name:ident, $fname:literal, $t:ty, $method:ident) => {
        pub unsafe fn $name<M: Model>(
            c: Fmi2Component,
            vr: *const Fmi2ValueReference,
            nvr: usize,
            value: *mut $t,
        ) -> Status {
            const F: &str = $fname;
            unsafe {
                with_instance::<M>(c, F, mask::GET, |inst| {
                    let vr = tri!(inst, array(F, "vr[]", vr, nvr));
                    let value = tri!(inst, array_mut(F, "value[]", value, nvr));
                    inst.$method(vr, value)
                })
            }
        }
    };
}

getter!(fmi2_get_real, "fmi2GetReal", Fmi2Real, get_real);
getter!(fmi2_get_integer, "fmi2GetInteger", Fmi2Integer, get_integer);
getter!(fmi2_get_boolean, "fmi2GetBoolean", Fmi2Boolean, get_boolean);
getter!(fmi2_get_string, "fmi2GetString", Fmi2String, get_string);

macro_rules! setter {
    ($name:ident, $fname:literal, $t:ty, $method:ident) => {
        pub unsafe fn $name<M: Model>(
            c: Fmi2Component,
            vr: *const Fmi2ValueReference,
            nvr: usize,
            value: *const $t,
        ) -> Status {
            const F: &str = $fname;
            unsafe {
                with_instance::<M>(c, F, mask::SET, |inst| {
                    let vr = tri!(inst, array(F, "vr[]", vr, nvr));
                    let value = tri!(inst, array(F, "value[]", value, nvr));
                    inst.$method(vr, value)
                })
            }
        }
    };
}

setter!(fmi2_set_real, "fmi2SetReal", Fmi2Real, set_real);
setter!(fmi2_set_integer, "fmi2SetInteger", Fmi2Integer, set_integer);
setter!(fmi2_set_boolean, "fmi2SetBoolean", Fmi2Boolean, set_boolean);

pub unsafe fn fmi2_set_string<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2String,
) -> Status {
    const F: &str = "fmi2SetString";
    unsafe {
        with_instance::<M>(c, F, mask::SET, |inst| {
            let vr = tri!(inst, array(F, "vr[]", vr, nvr));
            let value = tri!(inst, array(F, "value[]", value, nvr));
            // SAFETY: the FMI contract: each non-NULL element is NUL-terminated.
            let strings: Vec<Option<&CStr>> = value
                .iter()
                .map(|&p| (!p.is_null()).then(|| CStr::from_ptr(p)))
                .collect();
            inst.set_string(vr, &strings)
        })
    }
}

// ---- FMU state --------------------------------------------------------------------------

/// The snapshot behind a master's `fmi2FMUstate`, or an error if it is NULL or not one of ours.
unsafe fn snapshot_ref<'a>(function: &str, p: Fmi2FmuState) -> Result<&'a mut Snapshot, String> {
    let s = p.cast::<Snapshot>();
    if s.is_null() {
        return Err(format!("{function}: FMUstate is NULL"));
    }
    if !s.is_aligned() {
        return Err(format!("{function}: FMUstate is misaligned"));
    }
    // SAFETY: non-NULL and aligned; by the FMI contract it was produced by this FMU.
    let s = unsafe { &mut *s };
    if !s.is_live() {
        return Err(format!(
            "{function}: FMUstate is not a live FMU state of this FMU (freed, or foreign)"
        ));
    }
    Ok(s)
}

fn capability_check<M: Model>(
    inst: &Instance<M>,
    function: &str,
    serialize: bool,
) -> Result<(), Status> {
    let caps = inst.declaration().capabilities();
    let (ok, flag) = if serialize {
        (caps.can_serialize_fmu_state, "canSerializeFMUstate")
    } else {
        (caps.can_get_and_set_fmu_state, "canGetAndSetFMUstate")
    };
    if ok {
        Ok(())
    } else {
        inst.logger.error(&format!(
            "{function}: not supported by this FMU ({flag} is false)"
        ));
        Err(Status::Error)
    }
}

/// Stores `snap` into `*slot`: reuses the snapshot already there, or allocates one.
unsafe fn store_snapshot<M: Model>(
    inst: &Instance<M>,
    function: &str,
    slot: &mut Fmi2FmuState,
    snap: Snapshot,
) -> Status {
    if slot.is_null() {
        *slot = Box::into_raw(Box::new(snap)).cast::<c_void>();
        return Status::Ok;
    }
    // SAFETY: the FMI contract: a non-NULL *FMUstate was produced by this FMU.
    match unsafe { snapshot_ref(function, *slot) } {
        Ok(existing) => {
            *existing = snap;
            Status::Ok
        }
        Err(e) => refused(inst, e),
    }
}

pub unsafe fn fmi2_get_fmu_state<M: Model>(c: Fmi2Component, state: *mut Fmi2FmuState) -> Status {
    const F: &str = "fmi2GetFMUstate";
    unsafe {
        with_instance::<M>(c, F, mask::FMU_STATE, |inst| {
            if let Err(s) = capability_check(inst, F, false) {
                return s;
            }
            let slot = tri!(inst, out(F, "FMUstate pointer", state));
            let snap = match inst.snapshot() {
                Ok(s) => s,
                Err(s) => return s,
            };
            store_snapshot(inst, F, slot, snap)
        })
    }
}

pub unsafe fn fmi2_set_fmu_state<M: Model>(c: Fmi2Component, state: Fmi2FmuState) -> Status {
    const F: &str = "fmi2SetFMUstate";
    unsafe {
        with_instance::<M>(c, F, mask::FMU_STATE, |inst| {
            if let Err(s) = capability_check(inst, F, false) {
                return s;
            }
            let snap = tri!(inst, snapshot_ref(F, state));
            inst.restore(snap)
        })
    }
}

pub unsafe fn fmi2_free_fmu_state<M: Model>(c: Fmi2Component, state: *mut Fmi2FmuState) -> Status {
    const F: &str = "fmi2FreeFMUstate";
    unsafe {
        with_instance::<M>(c, F, mask::FMU_STATE, |inst| {
            if let Err(s) = capability_check(inst, F, false) {
                return s;
            }
            let slot = tri!(inst, out(F, "FMUstate pointer", state));
            if slot.is_null() {
                return Status::Ok; // FMI 2.0: freeing a NULL state is a no-op.
            }
            let snap = tri!(inst, snapshot_ref(F, *slot));
            snap.kill();
            // SAFETY: allocated by Box::into_raw in store_snapshot, freed once (tag cleared).
            drop(Box::from_raw((*slot).cast::<Snapshot>()));
            *slot = std::ptr::null_mut();
            Status::Ok
        })
    }
}

pub unsafe fn fmi2_serialized_fmu_state_size<M: Model>(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Status {
    const F: &str = "fmi2SerializedFMUstateSize";
    unsafe {
        with_instance::<M>(c, F, mask::FMU_STATE, |inst| {
            if let Err(s) = capability_check(inst, F, true) {
                return s;
            }
            let snap = tri!(inst, snapshot_ref(F, state));
            let size = tri!(inst, out(F, "size", size));
            *size = snap.serialized_size();
            Status::Ok
        })
    }
}

pub unsafe fn fmi2_serialize_fmu_state<M: Model>(
    c: Fmi2Component,
    state: Fmi2FmuState,
    bytes: *mut Fmi2Byte,
    size: usize,
) -> Status {
    const F: &str = "fmi2SerializeFMUstate";
    unsafe {
        with_instance::<M>(c, F, mask::FMU_STATE, |inst| {
            if let Err(s) = capability_check(inst, F, true) {
                return s;
            }
            let snap = tri!(inst, snapshot_ref(F, state));
            let needed = snap.serialized_size();
            if size < needed {
                return refused(
                    inst,
                    format!(
                        "{F}: the buffer of {size} bytes is too small: the state needs {needed} \
                         (see fmi2SerializedFMUstateSize)"
                    ),
                );
            }
            let buf = tri!(
                inst,
                array_mut(F, "serializedState[]", bytes.cast::<u8>(), needed)
            );
            buf.copy_from_slice(&snap.serialize());
            Status::Ok
        })
    }
}

pub unsafe fn fmi2_de_serialize_fmu_state<M: Model>(
    c: Fmi2Component,
    bytes: *const Fmi2Byte,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Status {
    const F: &str = "fmi2DeSerializeFMUstate";
    unsafe {
        with_instance::<M>(c, F, mask::FMU_STATE, |inst| {
            if let Err(s) = capability_check(inst, F, true) {
                return s;
            }
            let blob = tri!(
                inst,
                array(F, "serializedState[]", bytes.cast::<u8>(), size)
            );
            let slot = tri!(inst, out(F, "FMUstate pointer", state));
            let snap = match Snapshot::deserialize(blob, inst.declaration().guid()) {
                Ok(s) => s,
                Err(e) => return refused(inst, format!("{F}: {e}")),
            };
            store_snapshot(inst, F, slot, snap)
        })
    }
}

// ---- unsupported ------------------------------------------------------------------------

unsafe fn unsupported<M: Model>(
    c: Fmi2Component,
    function: &'static str,
    allowed: u8,
    why: &str,
) -> Status {
    unsafe {
        with_instance::<M>(c, function, allowed, |inst| {
            refused(
                inst,
                format!("{function}: not supported by this FMU ({why})"),
            )
        })
    }
}

pub unsafe fn fmi2_get_directional_derivative<M: Model>(
    c: Fmi2Component,
    _v_unknown_ref: *const Fmi2ValueReference,
    _n_unknown: usize,
    _v_known_ref: *const Fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const Fmi2Real,
    _dv_unknown: *mut Fmi2Real,
) -> Status {
    unsafe {
        unsupported::<M>(
            c,
            "fmi2GetDirectionalDerivative",
            mask::DIRECTIONAL_DERIVATIVE,
            "providesDirectionalDerivative is false",
        )
    }
}

pub unsafe fn fmi2_set_real_input_derivatives<M: Model>(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const Fmi2Integer,
    _value: *const Fmi2Real,
) -> Status {
    unsafe {
        unsupported::<M>(
            c,
            "fmi2SetRealInputDerivatives",
            mask::SET_INPUT_DERIVATIVES,
            "canInterpolateInputs is false: inputs are held constant over a step",
        )
    }
}

pub unsafe fn fmi2_get_real_output_derivatives<M: Model>(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const Fmi2Integer,
    _value: *mut Fmi2Real,
) -> Status {
    unsafe {
        unsupported::<M>(
            c,
            "fmi2GetRealOutputDerivatives",
            mask::GET_OUTPUT_DERIVATIVES,
            "maxOutputDerivativeOrder is 0",
        )
    }
}

pub unsafe fn fmi2_cancel_step<M: Model>(c: Fmi2Component) -> Status {
    // Legal only in stepInProgress, which this FMU never enters (fmi2DoStep is synchronous and
    // canRunAsynchronuously is false): the state check always logs "illegal call sequence".
    unsafe { with_instance::<M>(c, "fmi2CancelStep", mask::CANCEL_STEP, |_| Status::Error) }
}

// ---- co-simulation ----------------------------------------------------------------------

pub unsafe fn fmi2_do_step<M: Model>(
    c: Fmi2Component,
    current_communication_point: Fmi2Real,
    communication_step_size: Fmi2Real,
    _no_set_fmu_state_prior_current_point: Fmi2Boolean,
) -> Status {
    unsafe {
        with_instance::<M>(c, "fmi2DoStep", mask::DO_STEP, |inst| {
            inst.do_step(current_communication_point, communication_step_size)
        })
    }
}

fn kind_name(kind: Fmi2StatusKind) -> String {
    match kind {
        FMI2_DO_STEP_STATUS => "fmi2DoStepStatus".into(),
        FMI2_PENDING_STATUS => "fmi2PendingStatus".into(),
        FMI2_LAST_SUCCESSFUL_TIME => "fmi2LastSuccessfulTime".into(),
        FMI2_TERMINATED => "fmi2Terminated".into(),
        other => format!("invalid status kind {other}"),
    }
}

fn no_such_status<M: Model>(
    inst: &Instance<M>,
    function: &str,
    kind: Fmi2StatusKind,
    what: &str,
) -> Status {
    refused(
        inst,
        format!("{function}: {} is not available ({what})", kind_name(kind)),
    )
}

pub unsafe fn fmi2_get_status<M: Model>(
    c: Fmi2Component,
    kind: Fmi2StatusKind,
    value: *mut Status,
) -> Status {
    const F: &str = "fmi2GetStatus";
    unsafe {
        with_instance::<M>(c, F, mask::GET_STATUS, |inst| {
            let _ = tri!(inst, out(F, "value", value));
            no_such_status(
                inst,
                F,
                kind,
                "fmi2DoStep never returns fmi2Pending, so no asynchronous step status exists",
            )
        })
    }
}

pub unsafe fn fmi2_get_real_status<M: Model>(
    c: Fmi2Component,
    kind: Fmi2StatusKind,
    value: *mut Fmi2Real,
) -> Status {
    const F: &str = "fmi2GetRealStatus";
    unsafe {
        with_instance::<M>(c, F, mask::GET_STATUS, |inst| {
            let value = tri!(inst, out(F, "value", value));
            if kind == FMI2_LAST_SUCCESSFUL_TIME {
                *value = inst.last_successful_time();
                Status::Ok
            } else {
                no_such_status(
                    inst,
                    F,
                    kind,
                    "only fmi2LastSuccessfulTime is a Real status",
                )
            }
        })
    }
}

pub unsafe fn fmi2_get_integer_status<M: Model>(
    c: Fmi2Component,
    kind: Fmi2StatusKind,
    value: *mut Fmi2Integer,
) -> Status {
    const F: &str = "fmi2GetIntegerStatus";
    unsafe {
        with_instance::<M>(c, F, mask::GET_STATUS, |inst| {
            let _ = tri!(inst, out(F, "value", value));
            no_such_status(inst, F, kind, "FMI 2.0 defines no Integer status")
        })
    }
}

pub unsafe fn fmi2_get_boolean_status<M: Model>(
    c: Fmi2Component,
    kind: Fmi2StatusKind,
    value: *mut Fmi2Boolean,
) -> Status {
    const F: &str = "fmi2GetBooleanStatus";
    unsafe {
        with_instance::<M>(c, F, mask::GET_STATUS, |inst| {
            let value = tri!(inst, out(F, "value", value));
            if kind == FMI2_TERMINATED {
                *value = c_int::from(inst.terminated_flag());
                Status::Ok
            } else {
                no_such_status(inst, F, kind, "only fmi2Terminated is a Boolean status")
            }
        })
    }
}

pub unsafe fn fmi2_get_string_status<M: Model>(
    c: Fmi2Component,
    kind: Fmi2StatusKind,
    value: *mut Fmi2String,
) -> Status {
    const F: &str = "fmi2GetStringStatus";
    unsafe {
        with_instance::<M>(c, F, mask::GET_STATUS, |inst| {
            let _ = tri!(inst, out(F, "value", value));
            no_such_status(
                inst,
                F,
                kind,
                "fmi2DoStep never returns fmi2Pending, so there is no pending-status text",
            )
        })
    }
}

/// The calling-sequence state of an instance, for tests and diagnostics (None for NULL or an
/// unmarked pointer).
///
/// # Safety
/// As every function here: `c` is NULL or a live component of this model.
pub unsafe fn instance_state<M: Model>(c: Fmi2Component) -> Option<MachineState> {
    // SAFETY: forwarded contract.
    unsafe { Instance::<M>::from_component(c) }.map(|i| i.state())
}
