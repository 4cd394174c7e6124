//! Hardening (issue 12): inputs, parameters and FMU states that used to kill or hang the host
//! are refused with a clean error through the C ABI of the packaged FMUs, within a bounded
//! time. Limits: docs/fmu-interface.md, "Limits".
//!
//! The loader and instance helpers are those of tests/fmu_abi.rs.
//!
//! Requires the packaged FMUs: `cargo run --release -p harness -- package` (scripts/test does).
#![allow(dead_code)]

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::ptr;
use std::sync::Mutex;

use fmi2_import::fmu::Fmu;
use fmi2_sys::{
    FMI2_CO_SIMULATION, FMI2_FALSE, FMI2_TRUE, Fmi2CallbackFunctions, Fmi2CallbackLogger,
    Fmi2Component, Fmi2FmuState, Fmi2Status, Functions,
};
use libloading::Library;
use model_description::{Causality, VarType};

const OK: Fmi2Status = 0;
const WARNING: Fmi2Status = 1;
const ERROR: Fmi2Status = 3;
const FMI2_MODEL_EXCHANGE: c_int = 0;

/// The communication step of every scenario (the controller's default sample period).
const H: f64 = 0.01;
/// Hover thrust of the default vehicle, `m g` (docs/design.md §2: m = 0.5 kg, g = 9.81 m/s2).
const HOVER_T: f64 = 4.905;

const CONTROLLER: &str = "QuadController";
const PLANT: &str = "Quadcopter";

/// The controller's inputs (docs/fmu-interface.md), which are also the plant's state outputs.
const STATE_NAMES: [&str; 12] = [
    "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
];
/// The plant's command inputs, which are also the controller's first outputs.
const COMMAND_NAMES: [&str; 4] = ["T", "tau_phi", "tau_theta", "tau_psi"];
/// Controller outputs that measure wall-clock time: not reproducible by nature, so they are
/// left out of the bitwise comparisons (every other output is compared).
const WALL_CLOCK: [&str; 3] = ["att_solve_time", "tq_solve_time", "step_time"];

// ---- the logger ---------------------------------------------------------------------------

/// One line the FMU logged.
#[derive(Clone, Debug)]
struct LogLine {
    instance: String,
    status: Fmi2Status,
    category: String,
    /// The format string the FMU passed (docs/fmi.md §12: always `"%s"`).
    format: Option<String>,
    message: String,
}

/// What `componentEnvironment` points at. `repr(C)`: the logger shim of `fmi2-sys` reads the
/// sink from the first field.
#[repr(C)]
struct LogEnv {
    head: fmi2_sys::LogEnvHead,
    lines: Mutex<Vec<LogLine>>,
}

impl LogEnv {
    fn new() -> Box<LogEnv> {
        Box::new(LogEnv {
            head: fmi2_sys::LogEnvHead { sink: log_sink },
            lines: Mutex::new(Vec::new()),
        })
    }

    fn lines(&self) -> Vec<LogLine> {
        self.lines.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    fn len(&self) -> usize {
        self.lines.lock().unwrap_or_else(|e| e.into_inner()).len()
    }

    fn as_env(&self) -> *mut c_void {
        ptr::from_ref(self).cast_mut().cast()
    }
}

/// # Safety
/// Each string is NULL or NUL-terminated and valid for the call.
unsafe fn text(p: *const c_char) -> Option<String> {
    // SAFETY: per the function contract.
    (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

unsafe extern "C" fn log_sink(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    format: *const c_char,
    message: *const c_char,
) {
    // No panic may unwind into the FMU's frames.
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: env is the LogEnv passed to fmi2Instantiate (alive until after
        // fmi2FreeInstance); the strings come from the FMU and the shim, valid for the call.
        let env = unsafe { &*env.cast::<LogEnv>() };
        let line = unsafe {
            LogLine {
                instance: text(instance).unwrap_or_default(),
                status,
                category: text(category).unwrap_or_default(),
                format: text(format),
                message: text(message).unwrap_or_default(),
            }
        };
        env.lines
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(line);
    }));
}

/// The variadic logger: the C shim of `fmi2-sys`, which the importer uses too.
fn logger() -> Fmi2CallbackLogger {
    fmi2_sys::fmi2sys_logger
}

// ---- the loaded FMU -----------------------------------------------------------------------

fn fmu_file(model: &str) -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target"));
    let path = target.join("fmu").join(format!("{model}.fmu"));
    assert!(
        path.is_file(),
        "{} not found: run `cargo run --release -p harness -- package` first (scripts/test does)",
        path.display()
    );
    path
}

/// A packaged FMU, extracted into a private temporary folder, with its binary loaded and the
/// whole fmi2 function table resolved.
struct Model {
    f: Functions,
    /// Field order is drop order: this handle on the binary goes before the loader's.
    _library: Library,
    fmu: Fmu,
    guid: CString,
    resource_uri: CString,
    name: &'static str,
}

impl Model {
    fn open(name: &'static str) -> Model {
        let fmu = Fmu::open(&fmu_file(name)).unwrap_or_else(|e| panic!("{e}"));
        let d = fmu.model_description();
        let cs = d.co_simulation.as_ref().expect("a co-simulation FMU");
        assert_eq!(cs.model_identifier, name);
        assert!(cs.can_get_and_set_fmu_state && cs.can_serialize_fmu_state);
        let binary = fmu
            .extracted_dir()
            .join("binaries/linux64")
            .join(format!("{name}.so"));
        // SAFETY: the FMU's own binary; loading it again only adds a reference.
        let library = unsafe { Library::new(&binary) }.unwrap();
        // SAFETY: an FMI 2.0 binary.
        let f = unsafe { Functions::load(&library) }.unwrap_or_else(|s| panic!("missing {s}"));
        let guid = CString::new(d.guid.as_str()).unwrap();
        let resource_uri = CString::new(fmu.resource_uri()).unwrap();
        Model {
            f,
            _library: library,
            fmu,
            guid,
            resource_uri,
            name,
        }
    }

    fn vr(&self, name: &str) -> u32 {
        self.fmu.vr_of(name).unwrap_or_else(|e| panic!("{e}")).1
    }

    fn vrs(&self, names: &[&str]) -> Vec<u32> {
        names.iter().map(|n| self.vr(n)).collect()
    }

    /// `fmi2Instantiate` with these arguments. The callback struct and the instance name live
    /// only during the call and are overwritten right after it: the FMU must copy them.
    fn instantiate_raw(
        &self,
        instance_name: Option<&str>,
        fmu_type: c_int,
        guid: &CStr,
        resource_uri: &CStr,
    ) -> (Fmi2Component, Box<LogEnv>) {
        let env = LogEnv::new();
        let name = instance_name.map(|n| CString::new(n).unwrap());
        let mut callbacks = Fmi2CallbackFunctions {
            logger: Some(logger()),
            allocate_memory: Some(fmi2_sys::calloc),
            free_memory: Some(fmi2_sys::free),
            step_finished: None,
            component_environment: env.as_env(),
        };
        // SAFETY: every pointer is valid for the duration of the call.
        let c = unsafe {
            (self.f.instantiate)(
                name.as_ref().map_or(ptr::null(), |n| n.as_ptr()),
                fmu_type,
                guid.as_ptr(),
                resource_uri.as_ptr(),
                &callbacks,
                FMI2_FALSE,
                FMI2_FALSE,
            )
        };
        // The FMU may not keep these (FMI 2.0 section 2.1.5): make any later use visible
        // (volatile, so that the compiler keeps the stores to the dying locals).
        let dead = Fmi2CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: ptr::null_mut(),
        };
        // SAFETY: a valid, aligned local.
        unsafe { ptr::write_volatile(&mut callbacks, dead) };
        if let Some(mut n) = name.map(CString::into_bytes) {
            n.fill(b'#');
            std::hint::black_box(&n);
        }
        (c, env)
    }

    fn instantiate(&self, instance_name: &str) -> Comp<'_> {
        let (c, env) = self.instantiate_raw(
            Some(instance_name),
            FMI2_CO_SIMULATION,
            &self.guid,
            &self.resource_uri,
        );
        assert!(
            !c.is_null(),
            "{}: fmi2Instantiate returned NULL: {:#?}",
            self.name,
            env.lines()
        );
        Comp { m: self, c, env }
    }

    /// The outputs compared bitwise: every Real and Integer output but the wall-clock ones.
    fn outputs(&self) -> Outputs {
        let mut o = Outputs::default();
        for v in &self.fmu.model_description().model_variables {
            if v.causality != Causality::Output || WALL_CLOCK.contains(&v.name.as_str()) {
                continue;
            }
            match v.var_type() {
                VarType::Real => o.reals.push((v.name.clone(), v.value_reference)),
                VarType::Integer => o.ints.push((v.name.clone(), v.value_reference)),
                other => panic!("{}: unexpected {other:?} output {}", self.name, v.name),
            }
        }
        assert!(!o.reals.is_empty());
        o
    }
}

#[derive(Default)]
struct Outputs {
    reals: Vec<(String, u32)>,
    ints: Vec<(String, u32)>,
}

impl Outputs {
    fn names(&self) -> impl Iterator<Item = &str> {
        self.reals.iter().chain(&self.ints).map(|(n, _)| n.as_str())
    }

    fn index(&self, name: &str) -> usize {
        self.names().position(|n| n == name).unwrap()
    }
}

/// One row per step: the bits of every compared output, Reals then Integers.
type Record = Vec<Vec<u64>>;

/// A parameter (or input) value set in initialization mode.
#[derive(Clone, Copy, Debug)]
enum P {
    R(&'static str, f64),
    I(&'static str, i32),
}

// ---- an instance --------------------------------------------------------------------------

/// An instance (`fmi2Component`) called through the raw table. Methods return the raw status;
/// the `*_ok` helpers assert fmi2OK and show the log otherwise.
struct Comp<'m> {
    m: &'m Model,
    c: Fmi2Component,
    /// `componentEnvironment`: alive until after `fmi2FreeInstance` (dropped after `drop`).
    env: Box<LogEnv>,
}

// SAFETY: FMI 2.0 lets an instance be called from any thread as long as calls do not overlap,
// which the missing `Sync` guarantees (one thread at a time); the log is behind a Mutex.
unsafe impl Send for Comp<'_> {}

impl Drop for Comp<'_> {
    fn drop(&mut self) {
        // SAFETY: a live component, freed once.
        unsafe { (self.m.f.free_instance)(self.c) };
    }
}

impl Comp<'_> {
    fn mark(&self) -> usize {
        self.env.len()
    }

    fn lines_since(&self, mark: usize) -> Vec<LogLine> {
        self.env.lines().split_off(mark)
    }

    #[track_caller]
    fn ok(&self, status: Fmi2Status, call: &str) {
        assert_eq!(
            status,
            OK,
            "{}: {call} returned {status}; log: {:#?}",
            self.m.name,
            self.env.lines()
        );
    }

    /// Asserts `status` is fmi2Error and that the call logged an error line containing every
    /// needle (case-insensitive); returns that line.
    #[track_caller]
    fn error(&self, status: Fmi2Status, mark: usize, call: &str, needles: &[&str]) -> String {
        let lines = self.lines_since(mark);
        assert_eq!(
            status, ERROR,
            "{}: {call} returned {status}, expected fmi2Error; log: {lines:#?}",
            self.m.name
        );
        expect_logged(&lines, self.m.name, call, needles)
    }

    fn setup(&self, start: f64, stop: Option<f64>) -> Fmi2Status {
        let defined = if stop.is_some() {
            FMI2_TRUE
        } else {
            FMI2_FALSE
        };
        // SAFETY: a live component; scalars only.
        unsafe {
            (self.m.f.setup_experiment)(
                self.c,
                FMI2_FALSE,
                0.0,
                start,
                defined,
                stop.unwrap_or(0.0),
            )
        }
    }

    fn enter(&self) -> Fmi2Status {
        // SAFETY: a live component.
        unsafe { (self.m.f.enter_initialization_mode)(self.c) }
    }

    fn exit(&self) -> Fmi2Status {
        // SAFETY: a live component.
        unsafe { (self.m.f.exit_initialization_mode)(self.c) }
    }

    fn terminate(&self) -> Fmi2Status {
        // SAFETY: a live component.
        unsafe { (self.m.f.terminate)(self.c) }
    }

    fn reset(&self) -> Fmi2Status {
        // SAFETY: a live component.
        unsafe { (self.m.f.reset)(self.c) }
    }

    fn step(&self, t: f64, h: f64) -> Fmi2Status {
        // SAFETY: a live component; scalars only.
        unsafe { (self.m.f.do_step)(self.c, t, h, FMI2_TRUE) }
    }

    fn set_real(&self, vrs: &[u32], values: &[f64]) -> Fmi2Status {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: both arrays hold vrs.len() elements.
        unsafe { (self.m.f.set_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    fn get_real(&self, vrs: &[u32]) -> (Fmi2Status, Vec<f64>) {
        let mut out = vec![f64::NAN; vrs.len()];
        // SAFETY: both arrays hold vrs.len() elements.
        let s = unsafe { (self.m.f.get_real)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s, out)
    }

    fn set_integer(&self, vrs: &[u32], values: &[i32]) -> Fmi2Status {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: both arrays hold vrs.len() elements.
        unsafe { (self.m.f.set_integer)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    fn get_integer(&self, vrs: &[u32]) -> (Fmi2Status, Vec<i32>) {
        let mut out = vec![i32::MIN; vrs.len()];
        // SAFETY: both arrays hold vrs.len() elements.
        let s =
            unsafe { (self.m.f.get_integer)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s, out)
    }

    #[track_caller]
    fn set_r(&self, name: &str, v: f64) {
        let s = self.set_real(&[self.m.vr(name)], &[v]);
        self.ok(s, &format!("fmi2SetReal({name} = {v})"));
    }

    #[track_caller]
    fn get_r(&self, name: &str) -> f64 {
        let (s, v) = self.get_real(&[self.m.vr(name)]);
        self.ok(s, &format!("fmi2GetReal({name})"));
        v[0]
    }

    #[track_caller]
    fn set_i(&self, name: &str, v: i32) {
        let s = self.set_integer(&[self.m.vr(name)], &[v]);
        self.ok(s, &format!("fmi2SetInteger({name} = {v})"));
    }

    #[track_caller]
    fn get_i(&self, name: &str) -> i32 {
        let (s, v) = self.get_integer(&[self.m.vr(name)]);
        self.ok(s, &format!("fmi2GetInteger({name})"));
        v[0]
    }

    #[track_caller]
    fn set_params(&self, params: &[P]) {
        for p in params {
            match *p {
                P::R(n, v) => self.set_r(n, v),
                P::I(n, v) => self.set_i(n, v),
            }
        }
    }

    /// setupExperiment(0, 10), enterInitializationMode, the parameters,
    /// exitInitializationMode, all fmi2OK.
    #[track_caller]
    fn initialize(&self, params: &[P]) {
        let s = self.setup(0.0, Some(10.0));
        self.ok(s, "fmi2SetupExperiment(0, 10)");
        let s = self.enter();
        self.ok(s, "fmi2EnterInitializationMode");
        self.set_params(params);
        let s = self.exit();
        self.ok(s, "fmi2ExitInitializationMode");
    }

    #[track_caller]
    fn step_ok(&self, k: usize) {
        let t = k as f64 * H;
        let s = self.step(t, H);
        self.ok(s, &format!("fmi2DoStep({t}, {H})"));
    }

    fn record(&self, o: &Outputs) -> Vec<u64> {
        let vrs: Vec<u32> = o.reals.iter().map(|(_, vr)| *vr).collect();
        let (s, reals) = self.get_real(&vrs);
        self.ok(s, "fmi2GetReal(outputs)");
        let vrs: Vec<u32> = o.ints.iter().map(|(_, vr)| *vr).collect();
        let (s, ints) = self.get_integer(&vrs);
        self.ok(s, "fmi2GetInteger(outputs)");
        let ints = ints.into_iter().map(|i| i64::from(i) as u64);
        reals.into_iter().map(f64::to_bits).chain(ints).collect()
    }

    // ---- FMU state --------------------------------------------------------------------------

    #[track_caller]
    fn get_state(&self) -> Fmi2FmuState {
        let mut state: Fmi2FmuState = ptr::null_mut();
        // SAFETY: a live component; a NULL *state asks for a new one.
        let s = unsafe { (self.m.f.get_fmu_state)(self.c, &mut state) };
        self.ok(s, "fmi2GetFMUstate");
        assert!(
            !state.is_null(),
            "{}: fmi2GetFMUstate gave NULL",
            self.m.name
        );
        state
    }

    fn set_state(&self, state: Fmi2FmuState) -> Fmi2Status {
        // SAFETY: a live component; the state is this FMU's, or NULL.
        unsafe { (self.m.f.set_fmu_state)(self.c, state) }
    }

    #[track_caller]
    fn free_state(&self, mut state: Fmi2FmuState) {
        // SAFETY: a live component and a state of this FMU, freed once.
        let s = unsafe { (self.m.f.free_fmu_state)(self.c, &mut state) };
        self.ok(s, "fmi2FreeFMUstate");
        assert!(
            state.is_null(),
            "fmi2FreeFMUstate must set the state to NULL"
        );
    }

    #[track_caller]
    fn serialize(&self, state: Fmi2FmuState) -> Vec<u8> {
        let mut size = 0usize;
        // SAFETY: a live component, a state of this FMU, a valid out pointer.
        let s = unsafe { (self.m.f.serialized_fmu_state_size)(self.c, state, &mut size) };
        self.ok(s, "fmi2SerializedFMUstateSize");
        assert!(size > 0);
        let mut bytes = vec![0u8; size];
        // SAFETY: bytes holds size bytes.
        let s = unsafe {
            (self.m.f.serialize_fmu_state)(self.c, state, bytes.as_mut_ptr().cast(), size)
        };
        self.ok(s, "fmi2SerializeFMUstate");
        bytes
    }

    fn deserialize(&self, bytes: &[u8]) -> (Fmi2Status, Fmi2FmuState) {
        let mut state: Fmi2FmuState = ptr::null_mut();
        // SAFETY: bytes holds bytes.len() bytes; a NULL *state asks for a new one.
        let s = unsafe {
            (self.m.f.deserialize_fmu_state)(self.c, bytes.as_ptr().cast(), bytes.len(), &mut state)
        };
        (s, state)
    }
}

#[track_caller]
fn expect_logged(lines: &[LogLine], model: &str, call: &str, needles: &[&str]) -> String {
    let hit = lines.iter().find(|l| {
        let m = l.message.to_lowercase();
        l.status == ERROR && needles.iter().all(|n| m.contains(&n.to_lowercase()))
    });
    match hit {
        Some(l) => l.message.clone(),
        None => panic!(
            "{model}: {call}: no error line containing {needles:?} was logged; log of the call: {lines:#?}"
        ),
    }
}

/// Runs `call`, asserts it returned fmi2Error and logged an error line with every needle.
#[track_caller]
fn refused(
    c: &Comp<'_>,
    what: &str,
    needles: &[&str],
    call: impl FnOnce() -> Fmi2Status,
) -> String {
    let mark = c.mark();
    let s = call();
    c.error(s, mark, what, needles)
}

// ---- hardening ----------------------------------------------------------------------------

use std::time::{Duration, Instant};

/// Every call below must answer within this (a refusal, never a multi-second wait).
const QUICK: Duration = Duration::from_secs(2);

#[track_caller]
fn quick<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let t0 = Instant::now();
    let r = f();
    let dt = t0.elapsed();
    assert!(dt < QUICK, "{what} took {dt:?}");
    r
}

/// FNV-1a 64 (the checksum of the serialized FMU state, docs/fmi.md).
fn fnv1a_64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// `blob` with every occurrence of `from` replaced by `to` (same length) and its checksum
/// recomputed: a forged FMU state that passes the checksum.
#[track_caller]
fn forge(blob: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    assert_eq!(from.len(), to.len());
    let mut b = blob[..blob.len() - 8].to_vec();
    let mut hits = 0;
    let mut i = 0;
    while i + from.len() <= b.len() {
        if &b[i..i + from.len()] == from {
            b[i..i + from.len()].copy_from_slice(to);
            hits += 1;
            i += from.len();
        } else {
            i += 1;
        }
    }
    assert!(hits > 0, "the pattern is not in the blob");
    let sum = fnv1a_64(&b);
    b.extend_from_slice(&sum.to_le_bytes());
    b
}

#[test]
fn size_like_controller_parameters_are_declared_and_refused_outside_their_range() {
    let m = Model::open(CONTROLLER);
    let d = m.fmu.model_description();
    for (name, lo, hi) in [
        ("att_Np", 1i32, 100i32),
        ("tq_Np", 1, 100),
        ("n_ctrl", 1, 400),
        ("spline_degree", 5, 9),
        ("n_waypoints", 2, 10),
        ("input_delay", 0, 4),
    ] {
        let v = d.variable(name).unwrap();
        let xml = format!("{v:?}");
        assert!(
            xml.contains(&format!("min: Some({lo})")) && xml.contains(&format!("max: Some({hi})")),
            "{name}: {xml}"
        );
        let c = m.instantiate(name);
        c.ok(c.setup(0.0, Some(10.0)), "setup");
        c.ok(c.enter(), "enter");
        for bad in [hi + 1, hi.saturating_mul(100), i32::MAX, lo - 1, i32::MIN] {
            let line = quick(name, || {
                refused(&c, name, &[name, &format!("[{lo}, {hi}]")], || {
                    c.set_integer(&[m.vr(name)], &[bad])
                })
            });
            assert!(line.contains(&bad.to_string()), "{line}");
        }
        // Refused values leave the instance usable: it initializes with the defaults.
        c.ok(quick(name, || c.exit()), "exit");
    }
    // att_Np = 10000 used to ask for 28.8 GB and abort the host.
    let c = m.instantiate("att_Np");
    c.ok(c.setup(0.0, Some(10.0)), "setup");
    c.ok(c.enter(), "enter");
    refused(&c, "att_Np = 10000", &["att_Np", "above max 100"], || {
        c.set_integer(&[m.vr("att_Np")], &[10_000])
    });
}

#[test]
fn controller_hangs_are_refused() {
    let m = Model::open(CONTROLLER);
    // sample_period = 1e-10: declared range [1e-3, 1].
    let c = m.instantiate("sample_period");
    c.ok(c.setup(0.0, None), "setup");
    c.ok(c.enter(), "enter");
    for bad in [1e-10, 0.0, -1.0, 10.0, f64::NAN] {
        refused(
            &c,
            "sample_period",
            &["sample_period", "[0.001, 1]"],
            || c.set_real(&[m.vr("sample_period")], &[bad]),
        );
    }
    // Waypoint times are finite and within +-1e4 s (1e100 hung the reference design).
    for bad in [1e100, 1e5, f64::INFINITY, f64::NAN] {
        refused(&c, "wp2_t", &["wp2_t", "[-10000, 10000]"], || {
            c.set_real(&[m.vr("wp2_t")], &[bad])
        });
    }
    refused(&c, "wp3_x", &["wp3_x"], || {
        c.set_real(&[m.vr("wp3_x")], &[1e300])
    });
    c.ok(quick("exit", || c.exit()), "exit");
    // doStep with no stop time and h = 1e6 s: 1e8 ticks; more than 1000 answers fmi2Discard.
    let mark = c.mark();
    let s = quick("doStep(h = 1e6)", || c.step(0.0, 1e6));
    assert_eq!(s, 2, "fmi2Discard expected: {:#?}", c.lines_since(mark));
    assert!(
        c.lines_since(mark)
            .iter()
            .any(|l| l.message.contains("ticks") && l.message.contains("1000")),
        "{:#?}",
        c.lines_since(mark)
    );
}

#[test]
fn plant_hangs_are_refused() {
    let m = Model::open(PLANT);
    let d = m.fmu.model_description();
    let xml = format!("{:?}", d.variable("internal_step").unwrap());
    assert!(
        xml.contains("min: Some(1e-6)") || xml.contains("min: Some(0.000001)"),
        "{xml}"
    );
    let c = m.instantiate("internal_step");
    c.ok(c.setup(0.0, None), "setup");
    c.ok(c.enter(), "enter");
    for bad in [1e-12, 0.0, 1e-2, f64::NAN] {
        refused(
            &c,
            "internal_step",
            &["internal_step", "[0.000001, 0.001]"],
            || c.set_real(&[m.vr("internal_step")], &[bad]),
        );
    }
    c.set_r("internal_step", 1e-6);
    c.ok(c.exit(), "exit");
    // 1e6 substeps at most per doStep: h = 10 s at 1 us would need 1e7.
    let mark = c.mark();
    let s = quick("doStep(h = 10)", || c.step(0.0, 10.0));
    assert_eq!(s, 2, "fmi2Discard expected: {:#?}", c.lines_since(mark));
    assert!(
        c.lines_since(mark)
            .iter()
            .any(|l| l.message.contains("substeps")),
        "{:#?}",
        c.lines_since(mark)
    );
}

#[test]
fn implausible_measurements_never_give_non_finite_commands_with_ok() {
    let m = Model::open(CONTROLLER);
    for (names, v) in [
        (&["p", "q", "r"][..], 1e300),
        (&["vx", "vy", "vz"][..], 1e308),
        (&["p"][..], 1e154),
        (&["x"][..], 2e6),
    ] {
        for controller in [1, 2, 3, 4, 5] {
            let c = m.instantiate("implausible");
            c.initialize(&[P::I("controller", controller)]);
            c.set_real(&m.vrs(names), &vec![v; names.len()]);
            let mark = c.mark();
            let s = quick("doStep", || c.step(0.0, H));
            assert_eq!(
                s,
                ERROR,
                "{names:?} = {v}, controller {controller}: {:#?}",
                c.lines_since(mark)
            );
            expect_logged(
                &c.lines_since(mark),
                CONTROLLER,
                "doStep",
                &[names[0], "implausible"],
            );
        }
    }
    // A NaN measurement: refused by the setter or by the step, never a NaN command.
    let c = m.instantiate("nan");
    c.initialize(&[]);
    if c.set_real(&[m.vr("x")], &[f64::NAN]) == OK {
        assert_eq!(c.step(0.0, H), ERROR);
    } else {
        c.step_ok(0);
        assert!(c.get_r("T").is_finite());
    }
    // Just inside the limits (1e3 m/s, 1e3 rad/s): a finite command or a refusal, never NaN
    // with fmi2OK.
    let o = m.outputs();
    for controller in [1, 2, 3, 4, 5] {
        let c = m.instantiate("edge");
        c.initialize(&[P::I("controller", controller)]);
        c.set_real(&m.vrs(&["vx", "vy", "vz", "p", "q", "r"]), &[999.0; 6]);
        for k in 0..5 {
            let s = c.step(k as f64 * H, H);
            if s != OK {
                assert_eq!(s, ERROR);
                break;
            }
            let row = c.record(&o);
            for (bits, name) in row.iter().zip(o.names()).take(o.reals.len()) {
                assert!(
                    f64::from_bits(*bits).is_finite(),
                    "{name} not finite with fmi2OK"
                );
            }
        }
    }
}

#[test]
fn plant_beyond_the_plausibility_limits_is_a_divergence() {
    let m = Model::open(PLANT);
    let c = m.instantiate("fast");
    // A 1 g vehicle without drag under full thrust: beyond 1e3 m/s within a few steps, which
    // is fmi2Discard (a divergence), never a state beyond the limits with fmi2OK.
    c.initialize(&[P::R("m", 1e-3), P::R("C_D", 0.0), P::R("vz0", 900.0)]);
    c.set_r("T", 1e300);
    let mark = c.mark();
    let mut k = 0;
    loop {
        let s = c.step(k as f64 * H, H);
        if s == OK {
            let v = c.get_r("vx");
            assert!(v.is_finite() && v.abs() <= 1e3, "vx = {v} with fmi2OK");
            k += 1;
            assert!(k < 1000, "the plant never reported the divergence");
            continue;
        }
        assert_eq!(s, 2, "{:#?}", c.lines_since(mark));
        break;
    }
    assert!(
        c.lines_since(mark)
            .iter()
            .any(|l| l.message.contains("implausible")),
        "{:#?}",
        c.lines_since(mark)
    );
    let refused_init = m.instantiate("x0");
    refused_init.ok(refused_init.setup(0.0, None), "setup");
    refused_init.ok(refused_init.enter(), "enter");
    refused_init.set_r("x0", 1e300);
    let mark = refused_init.mark();
    let s = refused_init.exit();
    refused_init.error(s, mark, "exit", &["x0", "implausible"]);
}

/// What is forged, the parameter set first, the bytes replaced, by what, the needles of the error.
type Forgery = (&'static str, P, Vec<u8>, Vec<u8>, &'static [&'static str]);

#[test]
fn forged_controller_states_are_refused_as_the_setters_refuse() {
    let m = Model::open(CONTROLLER);
    let forged_cases: [Forgery; 4] = [
        (
            "att_Np = 10000",
            P::I("att_Np", 37),
            [&[1u8][..], &37i32.to_le_bytes()].concat(),
            [&[1u8][..], &10_000i32.to_le_bytes()].concat(),
            &["att_Np", "100"],
        ),
        (
            "wp2_t = 1e100",
            P::R("wp2_t", 3.0625),
            3.0625f64.to_le_bytes().to_vec(),
            1e100f64.to_le_bytes().to_vec(),
            &["wp2_t"],
        ),
        (
            "psi_ref_const = NaN",
            P::R("psi_ref_const", 0.3125),
            0.3125f64.to_le_bytes().to_vec(),
            f64::NAN.to_le_bytes().to_vec(),
            &["psi"],
        ),
        (
            "sample_period = 1e-10",
            P::R("sample_period", 0.005),
            [&[1u8][..], &0.005f64.to_le_bytes()].concat(),
            [&[1u8][..], &1e-10f64.to_le_bytes()].concat(),
            &["sample_period"],
        ),
    ];
    for (what, p, from, to, needles) in forged_cases {
        for initialized in [false, true] {
            let c = m.instantiate(what);
            if initialized {
                c.initialize(&[p]);
                c.step_ok(0);
            } else {
                c.ok(c.setup(0.0, Some(10.0)), "setup");
                c.ok(c.enter(), "enter");
                c.set_params(&[p]);
            }
            let st = c.get_state();
            let blob = forge(&c.serialize(st), &from, &to);
            c.free_state(st);
            let (s, forged) = c.deserialize(&blob);
            c.ok(s, "fmi2DeSerializeFMUstate (the checksum is valid)");
            let mark = c.mark();
            let s = quick(what, || c.set_state(forged));
            if !initialized && what.starts_with("psi") {
                // The setter takes a NaN psi_ref_const too: ExitInitializationMode refuses it.
                c.ok(s, what);
                c.free_state(forged);
                let mark = c.mark();
                let s = quick("exit", || c.exit());
                c.error(s, mark, what, needles);
                continue;
            }
            c.error(s, mark, what, needles);
            c.free_state(forged);
            // Nothing was taken: the instance goes on (or initializes) as before.
            if initialized {
                c.step_ok(1);
                let t = c.get_r("T");
                assert!(t.is_finite(), "{what}: T = {t}");
            } else {
                c.ok(c.exit(), "exit");
            }
        }
    }
}

#[test]
fn forged_plant_states_are_refused() {
    let m = Model::open(PLANT);
    let cases: [(&str, P, f64, f64, &[&str]); 3] = [
        (
            "internal_step = 1e-12",
            P::R("internal_step", 0.000_125),
            0.000_125,
            1e-12,
            &["internal_step"],
        ),
        ("x0 = 1e300", P::R("x0", 0.4375), 0.4375, 1e300, &["x0"]),
        ("m = NaN", P::R("m", 0.5625), 0.5625, f64::NAN, &["m"]),
    ];
    for (what, p, from, to, needles) in cases {
        let c = m.instantiate(what);
        c.initialize(&[p]);
        c.step_ok(0);
        let st = c.get_state();
        let blob = forge(&c.serialize(st), &from.to_le_bytes(), &to.to_le_bytes());
        c.free_state(st);
        let (s, forged) = c.deserialize(&blob);
        c.ok(s, "fmi2DeSerializeFMUstate (the checksum is valid)");
        let mark = c.mark();
        let s = quick(what, || c.set_state(forged));
        c.error(s, mark, what, needles);
        c.free_state(forged);
        c.step_ok(1);
    }
}

#[test]
fn a_component_of_the_other_fmu_is_refused() {
    let ctrl = Model::open(CONTROLLER);
    let plant = Model::open(PLANT);
    let c = ctrl.instantiate("controller");
    let p = plant.instantiate("plant");
    c.initialize(&[]);
    p.initialize(&[]);
    // SAFETY: deliberately the wrong FMU's component (undefined by the standard): the FMU must
    // refuse it by its mark, reading only the first 8 bytes.
    unsafe {
        assert_eq!((plant.f.do_step)(c.c, 0.0, H, FMI2_TRUE), ERROR);
        assert_eq!((ctrl.f.do_step)(p.c, 0.0, H, FMI2_TRUE), ERROR);
        assert_eq!((plant.f.exit_initialization_mode)(c.c), ERROR);
        assert_eq!((ctrl.f.reset)(p.c), ERROR);
        let mut v = 0.0;
        let vr = 0;
        assert_eq!((plant.f.get_real)(c.c, &vr, 1, &mut v), ERROR);
        (plant.f.free_instance)(c.c);
        (ctrl.f.free_instance)(p.c);
    }
    // Both are still alive and work.
    c.step_ok(0);
    p.step_ok(0);
}
