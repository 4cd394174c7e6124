//! The host side: an FMU process and its instances.

use std::collections::{HashMap, VecDeque};
use std::io::BufReader;
use std::os::unix::net::{UnixListener, UnixStream};
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use model_description::{ModelDescription, VarType};
use tempfile::TempDir;

use super::proto::{FrameError, Id, Request, Response, read_frame, write_frame};
use super::{Driver, ReadBack};
use crate::fmu::{FmuError, LogCounts, LogOptions, LogRecord, LogStore, StepOutcome};

/// How FMU processes are started and how long a call may take.
#[derive(Clone, Debug)]
pub struct IsolateOptions {
    /// The program to run; it must call [`super::serve`] with the socket path given as its
    /// last argument.
    pub program: PathBuf,
    /// Arguments before the socket path.
    pub args: Vec<String>,
    /// The longest wait for the process to start or to answer one call; then it is killed.
    pub timeout: Duration,
}

/// The default [`IsolateOptions::timeout`].
pub const TIMEOUT: Duration = Duration::from_secs(60);

impl IsolateOptions {
    /// This executable re-run with the hidden subcommand `subcommand` (the harness:
    /// `fmu-server`).
    pub fn current_exe(subcommand: &str, timeout: Duration) -> Result<IsolateOptions, String> {
        let program = std::env::current_exe()
            .map_err(|e| format!("cannot find the harness executable to isolate FMUs: {e}"))?;
        Ok(IsolateOptions {
            program,
            args: vec![subcommand.to_string()],
            timeout,
        })
    }
}

/// The names of the signals a crashing FMU dies of.
fn signal_name(sig: i32) -> String {
    let name = match sig {
        1 => "SIGHUP",
        2 => "SIGINT",
        4 => "SIGILL",
        5 => "SIGTRAP",
        6 => "SIGABRT",
        7 => "SIGBUS",
        8 => "SIGFPE",
        9 => "SIGKILL",
        11 => "SIGSEGV",
        13 => "SIGPIPE",
        15 => "SIGTERM",
        24 => "SIGXCPU",
        31 => "SIGSYS",
        _ => return format!("signal {sig}"),
    };
    format!("signal {sig}, {name}")
}

struct Conn {
    child: Child,
    reader: BufReader<UnixStream>,
    writer: UnixStream,
    rbuf: Vec<u8>,
    wbuf: Vec<u8>,
    timeout: Duration,
    /// Why the process is gone, once it is: every later call gets this.
    dead: Option<String>,
    logs: HashMap<Id, LogStore>,
    /// The deferred requests sent whose answers are not read yet, by the name of their call.
    pending: VecDeque<String>,
}

/// A call that got no answer: the call to blame (a deferred one still pending, else the call
/// itself) and what became of the process.
struct Failure {
    call: Option<String>,
    why: String,
}

impl Conn {
    /// The process ended (or must end): its exit status as text, after killing it if needed.
    fn reap(&mut self, kill: bool) -> String {
        if kill {
            let _ = self.child.kill();
        }
        // A process that closed its socket is exiting: wait for it, a bounded time.
        let deadline = Instant::now() + Duration::from_secs(2);
        loop {
            match self.child.try_wait() {
                Ok(Some(status)) => {
                    return match (status.signal(), status.code()) {
                        (Some(sig), _) => format!("killed by {}", signal_name(sig)),
                        (None, Some(code)) => format!("exited with status {code}"),
                        _ => "ended".into(),
                    };
                }
                Ok(None) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(2));
                }
                Ok(None) => {
                    let _ = self.child.kill();
                    let _ = self.child.wait();
                    return "closed its connection and was killed".into();
                }
                Err(e) => return format!("cannot be waited for: {e}"),
            }
        }
    }

    /// The process is gone (or must go): why, for this and every later call.
    fn lost(&mut self, e: FrameError, call: Option<String>) -> Failure {
        let why = match e {
            FrameError::Timeout => format!(
                "no answer within {} s: the FMU process was killed ({})",
                self.timeout.as_secs_f64(),
                self.reap(true)
            ),
            FrameError::Closed => format!("the FMU process died ({})", self.reap(false)),
            other => format!(
                "the FMU process broke the protocol ({other}) and was killed ({})",
                self.reap(true)
            ),
        };
        self.dead = Some(why.clone());
        self.pending.clear();
        Failure { call, why }
    }

    fn gone(&self) -> Option<Failure> {
        self.dead.as_ref().map(|why| Failure {
            call: None,
            why: format!("not called: the FMU process is gone ({why})"),
        })
    }

    /// Sends a request whose answer is read with the next call's (see [`Request::Deferred`]).
    fn defer(&mut self, call: String, request: Request) -> Result<(), Failure> {
        if let Some(f) = self.gone() {
            return Err(f);
        }
        let request = Request::Deferred(Box::new(request));
        if let Err(e) = write_frame(&mut self.writer, &mut self.wbuf, &request) {
            return Err(self.lost(e, Some(call)));
        }
        self.pending.push_back(call);
        Ok(())
    }

    /// One request and its response, after the answers of the deferred requests before it
    /// (the first of them that failed is the answer), the log records routed to their
    /// instances.
    fn call(&mut self, request: &Request) -> Result<Response, Failure> {
        if let Some(f) = self.gone() {
            return Err(f);
        }
        if let Err(e) = write_frame(&mut self.writer, &mut self.wbuf, request) {
            let call = self.pending.front().cloned();
            return Err(self.lost(e, call));
        }
        let mut failed: Option<Response> = None;
        loop {
            match read_frame::<_, Response>(&mut self.reader, &mut self.rbuf) {
                Ok(Response::Log { id, record }) => {
                    if let Some(store) = self.logs.get_mut(&id) {
                        store.push(record.into());
                    }
                }
                Ok(r) => {
                    if self.pending.pop_front().is_some() {
                        if failed.is_none() && matches!(r, Response::Error(_)) {
                            failed = Some(r);
                        }
                        continue;
                    }
                    return Ok(failed.unwrap_or(r));
                }
                Err(e) => {
                    let call = self.pending.front().cloned();
                    return Err(self.lost(e, call));
                }
            }
        }
    }
}

impl Drop for Conn {
    fn drop(&mut self) {
        if self.dead.is_none() {
            // The process ends at the end of its input.
            let _ = self.writer.shutdown(std::net::Shutdown::Both);
            self.reap(false);
        }
    }
}

/// Field order is drop order: the process ends before its folder is removed.
struct Remote {
    conn: Mutex<Conn>,
    description: ModelDescription,
    variables: HashMap<String, (VarType, u32)>,
    model_name: String,
    warnings: Vec<String>,
    path: PathBuf,
    next_id: AtomicU64,
    _dir: TempDir,
}

impl Remote {
    fn lock(&self) -> std::sync::MutexGuard<'_, Conn> {
        self.conn.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// An FMU opened in its own process (see the module docs). Cheap to clone (shared); its
/// instances keep it alive. The process and the folder the FMU was extracted into (a private
/// folder of the host, removed when the last user is dropped, whatever became of the process)
/// live as long as it.
#[derive(Clone)]
pub struct IsolatedFmu {
    inner: Arc<Remote>,
}

impl std::fmt::Debug for IsolatedFmu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IsolatedFmu")
            .field("model_name", &self.inner.model_name)
            .field("path", &self.inner.path)
            .finish()
    }
}

impl IsolatedFmu {
    /// Starts the FMU process, which extracts and loads `path`.
    pub fn open(path: &Path, opts: &IsolateOptions) -> Result<IsolatedFmu, FmuError> {
        let file = path.display().to_string();
        let fail = |call: &str, why: String| FmuError::Isolated {
            fmu: file.clone(),
            call: call.to_string(),
            why,
        };
        let io = |what: &str| {
            let file = file.clone();
            let what = what.to_string();
            move |source| FmuError::Io {
                fmu: file,
                what,
                source,
            }
        };
        let abs = std::path::absolute(path).map_err(io("cannot resolve the path"))?;
        let dir = tempfile::Builder::new()
            .prefix("fmu-isolated-")
            .tempdir()
            .map_err(io("cannot create a temporary folder"))?;
        let socket = dir.path().join("ipc");
        let listener = UnixListener::bind(&socket).map_err(io("cannot create the FMU socket"))?;
        listener
            .set_nonblocking(true)
            .map_err(io("cannot create the FMU socket"))?;
        // What the FMU prints goes to stderr: stdout may be the host's CSV.
        let stdout = {
            use std::os::fd::AsFd;
            std::io::stderr()
                .as_fd()
                .try_clone_to_owned()
                .map_or(Stdio::null(), Stdio::from)
        };
        let mut child = Command::new(&opts.program)
            .args(&opts.args)
            .arg(&socket)
            .stdin(Stdio::null())
            .stdout(stdout)
            .spawn()
            .map_err(|e| {
                fail(
                    "starting the FMU process",
                    format!("{}: {e}", opts.program.display()),
                )
            })?;
        let deadline = Instant::now() + opts.timeout;
        let stream = loop {
            match listener.accept() {
                Ok((s, _)) => break s,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    let status = child.try_wait().ok().flatten();
                    if let Some(status) = status {
                        return Err(fail(
                            "starting the FMU process",
                            format!("it exited before connecting ({status})"),
                        ));
                    }
                    if Instant::now() > deadline {
                        let _ = child.kill();
                        let _ = child.wait();
                        return Err(fail(
                            "starting the FMU process",
                            format!(
                                "no connection within {} s: killed",
                                opts.timeout.as_secs_f64()
                            ),
                        ));
                    }
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(e) => {
                    let _ = child.kill();
                    let _ = child.wait();
                    return Err(io("cannot accept the FMU process")(e));
                }
            }
        };
        let _ = std::fs::remove_file(&socket);
        let setup = |s: &UnixStream| -> std::io::Result<UnixStream> {
            s.set_nonblocking(false)?;
            s.set_read_timeout(Some(opts.timeout))?;
            s.set_write_timeout(Some(opts.timeout))?;
            s.try_clone()
        };
        let writer = match setup(&stream) {
            Ok(w) => w,
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(io("cannot set up the FMU socket")(e));
            }
        };
        let mut conn = Conn {
            child,
            reader: BufReader::with_capacity(1 << 16, stream),
            writer,
            rbuf: Vec::new(),
            wbuf: Vec::new(),
            timeout: opts.timeout,
            dead: None,
            logs: HashMap::new(),
            pending: VecDeque::new(),
        };
        let open = Request::Open {
            path: abs,
            parent: dir.path().to_path_buf(),
        };
        let (xml, warnings) = match conn.call(&open) {
            Ok(Response::Opened { xml, warnings }) => (xml, warnings),
            Ok(Response::Error(e)) => return Err(e.into()),
            Ok(other) => return Err(fail("loading the FMU", format!("protocol: {other:?}"))),
            Err(f) => return Err(fail("loading the FMU", f.why)),
        };
        let description =
            ModelDescription::from_xml(&xml).map_err(|source| FmuError::ModelDescription {
                fmu: file.clone(),
                source,
            })?;
        let mut variables = HashMap::with_capacity(description.model_variables.len());
        for v in &description.model_variables {
            variables
                .entry(v.name.clone())
                .or_insert((v.var_type(), v.value_reference));
        }
        let model_name = description.model_name.clone();
        Ok(IsolatedFmu {
            inner: Arc::new(Remote {
                conn: Mutex::new(conn),
                description,
                variables,
                model_name,
                warnings,
                path: path.to_path_buf(),
                next_id: AtomicU64::new(0),
                _dir: dir,
            }),
        })
    }

    pub fn model_description(&self) -> &ModelDescription {
        &self.inner.description
    }

    pub fn model_name(&self) -> &str {
        &self.inner.model_name
    }

    pub fn path(&self) -> &Path {
        &self.inner.path
    }

    /// The private folder the FMU process extracted the FMU into (removed with this).
    pub fn folder(&self) -> &Path {
        self.inner._dir.path()
    }

    /// What the loader in the FMU process worked around ([`crate::fmu::Fmu::warnings`]).
    pub fn warnings(&self) -> &[String] {
        &self.inner.warnings
    }

    /// Whether the FMU process is still there.
    pub fn alive(&self) -> bool {
        self.inner.lock().dead.is_none()
    }

    /// `fmi2Instantiate` (co-simulation) in the FMU process; its log comes back as records,
    /// kept and written as `log` says.
    pub fn instantiate(
        &self,
        instance_name: &str,
        logging_on: bool,
        log: &LogOptions,
    ) -> Result<IsolatedInstance, FmuError> {
        let id = self.inner.next_id.fetch_add(1, Ordering::Relaxed);
        let mut inst = IsolatedInstance {
            fmu: self.clone(),
            id,
            name: instance_name.to_string(),
            live: false,
        };
        self.inner
            .lock()
            .logs
            .insert(id, LogStore::new(log.clone()));
        let r = inst.call(
            "fmi2Instantiate",
            Request::Instantiate {
                id,
                name: instance_name.to_string(),
                logging: logging_on,
            },
        );
        match r {
            Ok(Response::Done) => {
                inst.live = true;
                Ok(inst)
            }
            Ok(other) => Err(inst.unexpected("fmi2Instantiate", other)),
            Err(e) => {
                self.inner.lock().logs.remove(&id);
                Err(e)
            }
        }
    }
}

/// An instance in an FMU process (see [`Instance`](crate::fmu::Instance) for each call).
/// Dropping it frees the instance in the process.
pub struct IsolatedInstance {
    fmu: IsolatedFmu,
    id: Id,
    name: String,
    live: bool,
}

impl std::fmt::Debug for IsolatedInstance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IsolatedInstance")
            .field("fmu", &self.fmu.inner.model_name)
            .field("name", &self.name)
            .finish()
    }
}

impl IsolatedInstance {
    fn label(&self, call: &str) -> String {
        format!("{call} (instance '{}')", self.name)
    }

    fn isolated(&self, call: &str, f: Failure) -> FmuError {
        FmuError::Isolated {
            fmu: self.fmu.inner.model_name.clone(),
            call: f.call.unwrap_or_else(|| self.label(call)),
            why: f.why,
        }
    }

    fn call(&mut self, call: &'static str, request: Request) -> Result<Response, FmuError> {
        let r = self.fmu.inner.lock().call(&request);
        match r {
            Ok(Response::Error(e)) => Err(e.into()),
            Ok(r) => Ok(r),
            Err(f) => Err(self.isolated(call, f)),
        }
    }

    /// A setter: sent at once, its answer read with the next call's.
    fn defer(&mut self, call: &'static str, request: Request) -> Result<(), FmuError> {
        let label = self.label(call);
        let r = self.fmu.inner.lock().defer(label, request);
        r.map_err(|f| self.isolated(call, f))
    }

    fn unexpected(&self, call: &'static str, r: Response) -> FmuError {
        FmuError::Isolated {
            fmu: self.fmu.inner.model_name.clone(),
            call: call.to_string(),
            why: format!("protocol: unexpected answer {r:?}"),
        }
    }

    fn done(&mut self, call: &'static str, request: Request) -> Result<(), FmuError> {
        match self.call(call, request)? {
            Response::Done => Ok(()),
            other => Err(self.unexpected(call, other)),
        }
    }

    fn fill<T: Copy>(
        &self,
        call: &'static str,
        got: Vec<T>,
        out: &mut [T],
    ) -> Result<(), FmuError> {
        if got.len() != out.len() {
            return Err(FmuError::Isolated {
                fmu: self.fmu.inner.model_name.clone(),
                call: call.to_string(),
                why: format!("protocol: {} values for {}", got.len(), out.len()),
            });
        }
        out.copy_from_slice(&got);
        Ok(())
    }

    fn lengths(&self, call: &'static str, nvr: usize, n: usize) -> Result<(), FmuError> {
        if nvr != n {
            return Err(FmuError::Argument {
                fmu: self.fmu.inner.model_name.clone(),
                call,
                why: format!("{nvr} value references but {n} values"),
            });
        }
        Ok(())
    }
}

impl Drop for IsolatedInstance {
    fn drop(&mut self) {
        let id = self.id;
        let mut conn = self.fmu.inner.lock();
        if self.live && conn.dead.is_none() {
            let _ = conn.call(&Request::Free { id });
        }
        conn.logs.remove(&id);
    }
}

impl Driver for IsolatedInstance {
    fn name(&self) -> &str {
        &self.name
    }
    fn model_name(&self) -> &str {
        &self.fmu.inner.model_name
    }
    fn vr_of(&self, name: &str) -> Result<(VarType, u32), FmuError> {
        self.fmu
            .inner
            .variables
            .get(name)
            .copied()
            .ok_or_else(|| FmuError::UnknownVariable {
                fmu: self.fmu.inner.model_name.clone(),
                name: name.to_string(),
            })
    }
    fn setup_experiment(
        &mut self,
        start: f64,
        stop: Option<f64>,
        tolerance: Option<f64>,
    ) -> Result<(), FmuError> {
        let id = self.id;
        self.done(
            "fmi2SetupExperiment",
            Request::SetupExperiment {
                id,
                start,
                stop,
                tolerance,
            },
        )
    }
    fn enter_initialization_mode(&mut self) -> Result<(), FmuError> {
        let id = self.id;
        self.done(
            "fmi2EnterInitializationMode",
            Request::EnterInitializationMode { id },
        )
    }
    fn exit_initialization_mode(&mut self) -> Result<(), FmuError> {
        let id = self.id;
        self.done(
            "fmi2ExitInitializationMode",
            Request::ExitInitializationMode { id },
        )
    }
    fn terminate(&mut self) -> Result<(), FmuError> {
        let id = self.id;
        self.done("fmi2Terminate", Request::Terminate { id })
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<StepOutcome, FmuError> {
        const CALL: &str = "fmi2DoStep";
        let id = self.id;
        match self.call(CALL, Request::DoStep { id, t, h })? {
            Response::Step(None) => Ok(StepOutcome::Ok),
            Response::Step(Some((terminated, last_successful_time))) => Ok(StepOutcome::Discard {
                terminated,
                last_successful_time,
            }),
            other => Err(self.unexpected(CALL, other)),
        }
    }
    fn get_real_into(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2GetReal";
        self.lengths(CALL, vrs.len(), out.len())?;
        let id = self.id;
        let vrs = vrs.to_vec();
        match self.call(CALL, Request::GetReal { id, vrs })? {
            Response::Reals(v) => self.fill(CALL, v, out),
            other => Err(self.unexpected(CALL, other)),
        }
    }
    fn get_integer_into(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2GetInteger";
        self.lengths(CALL, vrs.len(), out.len())?;
        let id = self.id;
        let vrs = vrs.to_vec();
        match self.call(CALL, Request::GetInteger { id, vrs })? {
            Response::Integers(v) => self.fill(CALL, v, out),
            other => Err(self.unexpected(CALL, other)),
        }
    }
    fn get_boolean_into(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2GetBoolean";
        self.lengths(CALL, vrs.len(), out.len())?;
        let id = self.id;
        let vrs = vrs.to_vec();
        match self.call(CALL, Request::GetBoolean { id, vrs })? {
            Response::Booleans(v) => self.fill(CALL, v, out),
            other => Err(self.unexpected(CALL, other)),
        }
    }
    fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>, FmuError> {
        const CALL: &str = "fmi2GetString";
        let id = self.id;
        let n = vrs.len();
        let vrs = vrs.to_vec();
        match self.call(CALL, Request::GetString { id, vrs })? {
            Response::Strings(v) if v.len() == n => Ok(v),
            other => Err(self.unexpected(CALL, other)),
        }
    }
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2SetReal";
        self.lengths(CALL, vrs.len(), values.len())?;
        let (id, vrs, values) = (self.id, vrs.to_vec(), values.to_vec());
        self.defer(CALL, Request::SetReal { id, vrs, values })
    }
    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2SetInteger";
        self.lengths(CALL, vrs.len(), values.len())?;
        let (id, vrs, values) = (self.id, vrs.to_vec(), values.to_vec());
        self.defer(CALL, Request::SetInteger { id, vrs, values })
    }
    fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2SetBoolean";
        self.lengths(CALL, vrs.len(), values.len())?;
        let (id, vrs, values) = (self.id, vrs.to_vec(), values.to_vec());
        self.defer(CALL, Request::SetBoolean { id, vrs, values })
    }
    fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<(), FmuError> {
        const CALL: &str = "fmi2SetString";
        self.lengths(CALL, vrs.len(), values.len())?;
        let id = self.id;
        let vrs = vrs.to_vec();
        let values = values.iter().map(|s| s.to_string()).collect();
        self.defer(CALL, Request::SetString { id, vrs, values })
    }
    fn batches(&self) -> bool {
        true
    }
    fn do_step_read(&mut self, t: f64, h: f64, out: ReadBack<'_>) -> Result<StepOutcome, FmuError> {
        const CALL: &str = "fmi2DoStep";
        self.lengths("fmi2GetReal", out.real_vrs.len(), out.real.len())?;
        self.lengths("fmi2GetInteger", out.int_vrs.len(), out.int.len())?;
        self.lengths("fmi2GetBoolean", out.bool_vrs.len(), out.boolean.len())?;
        let request = Request::DoStepRead {
            id: self.id,
            t,
            h,
            reals: out.real_vrs.to_vec(),
            ints: out.int_vrs.to_vec(),
            bools: out.bool_vrs.to_vec(),
        };
        match self.call(CALL, request)? {
            Response::StepRead {
                outcome: None,
                reals,
                ints,
                bools,
            } => {
                self.fill("fmi2GetReal", reals, out.real)?;
                self.fill("fmi2GetInteger", ints, out.int)?;
                self.fill("fmi2GetBoolean", bools, out.boolean)?;
                Ok(StepOutcome::Ok)
            }
            Response::StepRead {
                outcome: Some((terminated, last_successful_time)),
                ..
            } => Ok(StepOutcome::Discard {
                terminated,
                last_successful_time,
            }),
            other => Err(self.unexpected(CALL, other)),
        }
    }
    fn log(&self) -> Vec<LogRecord> {
        let conn = self.fmu.inner.lock();
        conn.logs
            .get(&self.id)
            .map(LogStore::snapshot)
            .unwrap_or_default()
    }
    fn log_counts(&self) -> LogCounts {
        let conn = self.fmu.inner.lock();
        conn.logs
            .get(&self.id)
            .map(LogStore::counts)
            .unwrap_or_default()
    }
}
