// The C-ABI test harness shared by tests/fmu_abi.rs and tests/hardening.rs, included textually
// (`include!`) so that both keep the items private to their own test crate: the loader, the
// logger capture, the model and instance wrappers with their checked calls.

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
