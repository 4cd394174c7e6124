//! `harness bench`: what the master costs per communication step, measured in one run on the
//! coupled study system (scenario 1, `[controller, plant]`, h = 0.01 s):
//!
//! 1. **harness master**: [`Master::run`] as the study uses it (name-resolved exchange of the
//!    12 + 4 connected values, every output of both FMUs read and recorded per step).
//! 2. **raw fmi2 calls**: the same loaded FMUs, fresh instances, driven by a hand-written loop
//!    with pre-resolved value references: get the 12 plant outputs, set them on the controller,
//!    `fmi2DoStep`, get the 4 commands, set them on the plant, `fmi2DoStep`; nothing recorded.
//!    The Rust models themselves cannot be called directly (the harness knows the FMUs through
//!    the C ABI only), so this is the floor a master over this C ABI can reach.
//! 3. **fmpy**: the same hand loop in Python with `fmpy.fmi2.FMU2Slave` (`.venv`), timed inside
//!    Python around the loop, and, for scale, `scripts/cosim.py` end to end (process start to
//!    exit, including extraction, recording and metrics).
//!
//! Each figure is split into the time inside `fmi2DoStep` (the models' own work, identical in
//! all three up to noise) and the rest (the master's share: exchange, recording, bookkeeping).
//!
//! Then the whole-process figures ([`run_process`]), side by side in the same run:
//! 4. **a 10 s coupled `mpc` scenario**: `harness study --scenario 1 --controller mpc` from
//!    process start to exit, and its parts measured in this process (opening both FMUs through
//!    the extraction cache and without it, set-up = instantiate to initialized, stepping);
//! 5. **the plant alone, 20 000 steps + the CSV**: `harness simulate Quadcopter.fmu --stop-time
//!    200 --output-interval 0.01 -o FILE` against `fmpy.simulate_fmu` + `write_csv` on the same
//!    FMU (`scripts/bench_fmpy_loop.py simulate`), each timed as a whole process and inside
//!    (the harness inside as `harness simulate` runs: the CSV streamed while the FMU steps;
//!    the CSV written alone from the same rows is shown for scale).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use model_description::VarType;

use crate::study::{self, RunSpec, StudyFmus};
use fmi2_import::fmu::{Fmu, FmuError, Instance, OpenOptions};
use fmi2_import::isolate::AnyFmu;
use fmi2_import::master::{Master, Recording, RunOptions};
use fmi2_import::system::{Literal, VarRef};
use fmi2_import::table::CsvStream;

const MEASUREMENT: [&str; 12] = [
    "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
];
const COMMAND: [&str; 4] = ["T", "tau_phi", "tau_theta", "tau_psi"];

/// One measured loop: steps, wall time of the loop, time inside `fmi2DoStep` (controller, plant).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopTime {
    pub steps: usize,
    pub total: Duration,
    pub do_step: [Duration; 2],
}

impl LoopTime {
    pub fn per_step_us(&self) -> f64 {
        self.total.as_secs_f64() * 1e6 / self.steps.max(1) as f64
    }
    pub fn do_step_us(&self) -> [f64; 2] {
        self.do_step
            .map(|d| d.as_secs_f64() * 1e6 / self.steps.max(1) as f64)
    }
    /// Everything outside `fmi2DoStep`, per step (us).
    pub fn rest_us(&self) -> f64 {
        let d = self.do_step_us();
        self.per_step_us() - d[0] - d[1]
    }
    fn better(self, other: LoopTime) -> LoopTime {
        if other.total < self.total {
            other
        } else {
            self
        }
    }
}

#[derive(Clone, Debug)]
pub struct BenchOptions {
    pub fmus: StudyFmus,
    pub controllers: Vec<String>,
    pub stop: f64,
    /// Repetitions per figure; the fastest counts.
    pub repeat: usize,
    /// The Python with fmpy (`.venv/bin/python`), if any.
    pub python: Option<PathBuf>,
    /// `scripts/bench_fmpy_loop.py`, the fmpy loop, if any.
    pub fmpy_loop: Option<PathBuf>,
    /// `scripts/cosim.py`, if any.
    pub cosim: Option<PathBuf>,
}

#[derive(Clone, Debug)]
pub struct BenchResult {
    pub controller: String,
    pub columns: usize,
    pub master: LoopTime,
    pub raw: LoopTime,
    /// `Err` says why fmpy could not be measured.
    pub fmpy: Result<LoopTime, String>,
    pub cosim: Result<Duration, String>,
}

fn init(fmu: &Fmu, name: &str, values: &[(&str, i32)], stop: f64) -> Result<Instance, FmuError> {
    let mut inst = fmu.instantiate(name, false)?;
    inst.setup_experiment(0.0, Some(stop), None)?;
    for (n, v) in values {
        let vr = fmu.vrs_of(&[n], VarType::Integer)?;
        inst.set_integer(&vr, &[*v])?;
    }
    inst.enter_initialization_mode()?;
    inst.exit_initialization_mode()?;
    Ok(inst)
}

/// The raw loop over the fmi2 calls (figure 2).
fn raw_loop(
    ctrl: &Fmu,
    plant: &Fmu,
    controller: i32,
    steps: usize,
    h: f64,
) -> Result<LoopTime, FmuError> {
    let stop = steps as f64 * h;
    let mut c = init(
        ctrl,
        "controller",
        &[("controller", controller), ("tuning", 1)],
        stop,
    )?;
    let mut p = init(plant, "plant", &[("wind_model", 1)], stop)?;
    let p_meas = plant.vrs_of(&MEASUREMENT, VarType::Real)?;
    let c_meas = ctrl.vrs_of(&MEASUREMENT, VarType::Real)?;
    let c_cmd = ctrl.vrs_of(&COMMAND, VarType::Real)?;
    let p_cmd = plant.vrs_of(&COMMAND, VarType::Real)?;
    let mut y = [0.0; 12];
    let mut u = [0.0; 4];
    let mut do_step = [Duration::ZERO; 2];
    let t0 = Instant::now();
    for k in 0..steps {
        let t = k as f64 * h;
        p.get_real_into(&p_meas, &mut y)?;
        c.set_real(&c_meas, &y)?;
        let a = Instant::now();
        c.do_step(t, h)?;
        do_step[0] += a.elapsed();
        c.get_real_into(&c_cmd, &mut u)?;
        p.set_real(&p_cmd, &u)?;
        let a = Instant::now();
        p.do_step(t, h)?;
        do_step[1] += a.elapsed();
    }
    let total = t0.elapsed();
    c.terminate()?;
    p.terminate()?;
    Ok(LoopTime {
        steps,
        total,
        do_step,
    })
}

fn fmpy_loop(
    python: &Path,
    script: &Path,
    fmus: &StudyFmus,
    controller: i32,
    steps: usize,
    h: f64,
) -> Result<LoopTime, String> {
    let out = Command::new(python)
        .arg(script)
        .arg(&fmus.controller)
        .arg(&fmus.plant)
        .arg(controller.to_string())
        .arg(steps.to_string())
        .arg(h.to_string())
        .output()
        .map_err(|e| format!("{}: {e}", python.display()))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "fmpy loop failed: {}",
            err.lines().last().unwrap_or("(no message)")
        ));
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)
        .map_err(|e| format!("fmpy loop printed no JSON: {e}"))?;
    let secs = |x: &serde_json::Value| {
        x.as_f64()
            .map(Duration::from_secs_f64)
            .ok_or_else(|| "fmpy loop: malformed JSON".to_string())
    };
    Ok(LoopTime {
        steps,
        total: secs(&v["total"])?,
        do_step: [secs(&v["do_step"][0])?, secs(&v["do_step"][1])?],
    })
}

fn cosim_wall(
    python: &Path,
    cosim: &Path,
    fmus: &StudyFmus,
    controller: &str,
    stop: f64,
) -> Result<Duration, String> {
    let dir = fmus
        .controller
        .parent()
        .ok_or("the FMU path has no folder")?;
    let t0 = Instant::now();
    let out = Command::new(python)
        .arg(cosim)
        .args([
            "--scenario",
            "1",
            "--controller",
            controller,
            "--json",
            "--stop-time",
        ])
        .arg(stop.to_string())
        .arg("--fmu-dir")
        .arg(dir)
        .output()
        .map_err(|e| format!("{}: {e}", python.display()))?;
    let wall = t0.elapsed();
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "cosim.py failed: {}",
            err.lines().last().unwrap_or("(no message)")
        ));
    }
    Ok(wall)
}

/// Measures every figure for every controller; `note` is told what runs (for a spinner).
pub fn run(opts: &BenchOptions, note: &dyn Fn(&str)) -> Result<Vec<BenchResult>, String> {
    let system = study::system(&opts.fmus, opts.stop);
    let master = Master::new(&system).map_err(|e| e.to_string())?;
    let h = system.step;
    let steps = system.steps();
    let ctrl = master.fmu("controller").ok_or("no controller")?.clone();
    let plant = master.fmu("plant").ok_or("no plant")?.clone();
    let mut results = Vec::new();
    for name in &opts.controllers {
        let spec = RunSpec::new(1, name, "default").map_err(|e| e.to_string())?;
        // The raw loop sets the enumeration by its value: the item's, from the description.
        let (var, lit) = &spec.overrides()[0];
        let md = ctrl.model_description();
        let sv = md
            .variable(&var.var)
            .ok_or_else(|| format!("the controller FMU has no variable '{}'", var.var))?;
        let code = match fmi2_import::master::typed_value(md, sv, lit)? {
            fmi2_import::fmu::Value::Integer(i) => i,
            other => {
                return Err(format!(
                    "controller = {other:?} is not an enumeration value"
                ));
            }
        };
        let mut best_master: Option<LoopTime> = None;
        let mut best_raw: Option<LoopTime> = None;
        let mut best_fmpy: Option<Result<LoopTime, String>> = None;
        for rep in 0..opts.repeat.max(1) {
            note(&format!(
                "{name}: harness master ({}/{})",
                rep + 1,
                opts.repeat
            ));
            let overrides: Vec<(VarRef, Literal)> = spec.overrides();
            let out = master
                .run(&RunOptions {
                    overrides: &overrides,
                    ..RunOptions::default()
                })
                .map_err(|f| f.to_string())?;
            let m = LoopTime {
                steps: out.stats.steps,
                total: out.stats.sweeps,
                do_step: [out.stats.do_step[0], out.stats.do_step[1]],
            };
            best_master = Some(best_master.map_or(m, |b| b.better(m)));
            note(&format!(
                "{name}: raw fmi2 loop ({}/{})",
                rep + 1,
                opts.repeat
            ));
            let r = raw_loop(&ctrl, &plant, code, steps, h).map_err(|e| e.to_string())?;
            best_raw = Some(best_raw.map_or(r, |b| b.better(r)));
            if let (Some(py), Some(script)) = (&opts.python, &opts.fmpy_loop) {
                note(&format!("{name}: fmpy loop ({}/{})", rep + 1, opts.repeat));
                let f = fmpy_loop(py, script, &opts.fmus, code, steps, h);
                best_fmpy = Some(match (best_fmpy, f) {
                    (Some(Ok(b)), Ok(f)) => Ok(b.better(f)),
                    (_, f) => f,
                });
            }
        }
        let cosim = match (&opts.python, &opts.cosim) {
            (Some(py), Some(c)) => {
                note(&format!("{name}: scripts/cosim.py end to end"));
                cosim_wall(py, c, &opts.fmus, name, opts.stop)
            }
            _ => Err("no .venv/bin/python or scripts/cosim.py".into()),
        };
        results.push(BenchResult {
            controller: name.clone(),
            columns: master.columns().len(),
            master: best_master.expect("repeat >= 1"),
            raw: best_raw.expect("repeat >= 1"),
            fmpy: best_fmpy.unwrap_or_else(|| Err("no .venv/bin/python with fmpy".into())),
            cosim,
        });
    }
    Ok(results)
}

/// The report: per controller, each figure per step and its split.
pub fn report(results: &[BenchResult], opts: &BenchOptions) -> String {
    let mut s = format!(
        "harness bench: scenario 1, {} s at h = {} s, fastest of {} run(s) each; times per communication step (us).\n\
         'in doStep' is the models' own work (controller + plant); 'rest' is the master's share.\n",
        opts.stop,
        study::STEP,
        opts.repeat.max(1)
    );
    let line = |label: &str, t: &LoopTime| {
        let d = t.do_step_us();
        format!(
            "  {label:<46} {:>10.2}  in doStep {:>10.2} ({:.2} + {:.2})  rest {:>8.2}\n",
            t.per_step_us(),
            d[0] + d[1],
            d[0],
            d[1],
            t.rest_us()
        )
    };
    for r in results {
        s.push_str(&format!("controller {}:\n", r.controller));
        s.push_str(&line(
            &format!("harness master (Master::run, {} columns)", r.columns),
            &r.master,
        ));
        s.push_str(&line("raw fmi2 calls (same FMUs, no recording)", &r.raw));
        match &r.fmpy {
            Ok(f) => s.push_str(&line("fmpy FMU2Slave (same hand loop in Python)", f)),
            Err(e) => s.push_str(&format!("  fmpy: not measured: {e}\n")),
        }
        s.push_str(&format!(
            "  => master bookkeeping over the raw calls: {:+.2} us/step",
            r.master.rest_us() - r.raw.rest_us()
        ));
        if let Ok(f) = &r.fmpy {
            s.push_str(&format!(
                "; fmpy's rest is {:.1}x the harness master's",
                f.rest_us() / r.master.rest_us().max(1e-9)
            ));
        }
        s.push('\n');
        match &r.cosim {
            Ok(w) => s.push_str(&format!(
                "  scripts/cosim.py end to end (python start to exit, 1 run): {:.2} s\n",
                w.as_secs_f64()
            )),
            Err(e) => s.push_str(&format!("  scripts/cosim.py: not measured: {e}\n")),
        }
    }
    s
}

// ---- whole-process figures ---------------------------------------------------------------

/// The plant-alone run of figure 5: 20 000 communication steps of 0.01 s.
pub const SIM_STOP: f64 = 200.0;
pub const SIM_STEP: f64 = 0.01;

/// Figures 4 and 5, each the fastest of `repeat` runs.
#[derive(Clone, Debug)]
pub struct ProcessFigures {
    pub repeat: usize,
    /// `harness study --scenario 1 --controller mpc` (process start to exit).
    pub study_wall: Result<Duration, String>,
    /// Both FMUs opened through the cache (warm) and without it.
    pub open_cached: Duration,
    pub open_uncached: Duration,
    /// How often a one-scenario study opens each FMU (once: the first worker takes the master
    /// the up-front check opened).
    pub opens_per_study: usize,
    /// Instantiate to initialized, both FMUs (`RunStats::init`).
    pub setup: Duration,
    /// The 1000 communication steps (`RunStats::sweeps`) and the time in `fmi2DoStep` of it.
    pub stepping: Duration,
    pub in_do_step: Duration,
    /// `harness simulate` of the plant (process start to exit).
    pub simulate_wall: Result<Duration, String>,
    /// The same inside this process: open, simulate with the CSV streamed (as `harness
    /// simulate` does), and for scale the CSV alone (the same rows written in one go; not part
    /// of the run's time).
    pub simulate_parts: [Duration; 3],
    /// fmpy: (whole process, inside Python: simulate_fmu, write_csv).
    pub fmpy: Result<FmpyTimes, String>,
}

/// fmpy on the plant: (whole process, `simulate_fmu`, `write_csv`).
pub type FmpyTimes = (Duration, Duration, Duration);

fn best(a: Option<Duration>, b: Duration) -> Option<Duration> {
    Some(a.map_or(b, |a| a.min(b)))
}

/// Runs `exe args`, discarding its output; its wall time.
fn wall(exe: &Path, args: &[&std::ffi::OsStr]) -> Result<Duration, String> {
    let t0 = Instant::now();
    let out = Command::new(exe)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .output()
        .map_err(|e| format!("{}: {e}", exe.display()))?;
    let t = t0.elapsed();
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "{} failed: {}",
            exe.display(),
            err.lines().last().unwrap_or("(no message)")
        ));
    }
    Ok(t)
}

/// Measures figures 4 and 5 (see the module docs); `harness` is this program's executable.
pub fn run_process(
    opts: &BenchOptions,
    harness: &Path,
    note: &dyn Fn(&str),
) -> Result<ProcessFigures, String> {
    let tmp = tempfile::tempdir().map_err(|e| e.to_string())?;
    let fmu_dir = opts
        .fmus
        .controller
        .parent()
        .ok_or("the FMU path has no folder")?
        .as_os_str()
        .to_owned();
    let plant = opts.fmus.plant.as_os_str().to_owned();
    let csv = tmp.path().join("plant.csv");
    let os = |s: &str| std::ffi::OsString::from(s);
    let study_args = [
        os("-q"),
        os("study"),
        os("--scenario"),
        os("1"),
        os("--controller"),
        os("mpc"),
        os("--fmu-dir"),
        fmu_dir,
    ];
    let sim_args = [
        os("-q"),
        os("simulate"),
        plant.clone(),
        os("--stop-time"),
        os(&SIM_STOP.to_string()),
        os("--output-interval"),
        os(&SIM_STEP.to_string()),
        os("-o"),
        csv.as_os_str().to_owned(),
    ];
    let refs = |a: &[std::ffi::OsString]| -> Vec<std::ffi::OsString> { a.to_vec() };
    let system = study::system(&opts.fmus, study::DURATION);
    let spec = RunSpec::new(1, "mpc", "default").map_err(|e| e.to_string())?;
    let uncached = OpenOptions {
        cache: None,
        ..OpenOptions::from_env().map_err(|e| e.to_string())?
    };
    let cached = OpenOptions::from_env().map_err(|e| e.to_string())?;
    // Warm the cache (and the page cache) once.
    for p in [&opts.fmus.controller, &opts.fmus.plant] {
        Fmu::open_with(p, &cached).map_err(|e| e.to_string())?;
    }
    let (mut study_wall, mut open_c, mut open_u, mut setup, mut stepping, mut in_do_step) =
        (None, None, None, None, None, Duration::ZERO);
    let mut sim_wall: Option<Duration> = None;
    let mut parts: Option<[Duration; 3]> = None;
    let mut fmpy: Option<Result<FmpyTimes, String>> = None;
    let mut study_err = None;
    let mut sim_err = None;
    for rep in 0..opts.repeat.max(1) {
        let n = opts.repeat.max(1);
        note(&format!("harness study, whole process ({}/{n})", rep + 1));
        match wall(
            harness,
            &refs(&study_args)
                .iter()
                .map(|a| a.as_os_str())
                .collect::<Vec<_>>(),
        ) {
            Ok(t) => study_wall = best(study_wall, t),
            Err(e) => study_err = Some(e),
        }
        note(&format!("opening the FMUs ({}/{n})", rep + 1));
        for (o, slot) in [(&cached, &mut open_c), (&uncached, &mut open_u)] {
            let t0 = Instant::now();
            let mut open = Vec::with_capacity(2);
            for p in [&opts.fmus.controller, &opts.fmus.plant] {
                open.push(Fmu::open_with(p, o).map_err(|e| e.to_string())?);
            }
            *slot = best(*slot, t0.elapsed());
            drop(open); // unloading and removing the folders is not opening
        }
        note(&format!("set-up and stepping ({}/{n})", rep + 1));
        let master = Master::new(&system).map_err(|e| e.to_string())?;
        let overrides = spec.overrides();
        let out = master
            .run(&RunOptions {
                overrides: &overrides,
                ..RunOptions::default()
            })
            .map_err(|f| f.to_string())?;
        setup = best(setup, out.stats.init);
        if stepping.is_none_or(|s| out.stats.sweeps < s) {
            in_do_step = out.stats.do_step.iter().sum();
        }
        stepping = best(stepping, out.stats.sweeps);

        note(&format!(
            "harness simulate, whole process ({}/{n})",
            rep + 1
        ));
        match wall(
            harness,
            &refs(&sim_args)
                .iter()
                .map(|a| a.as_os_str())
                .collect::<Vec<_>>(),
        ) {
            Ok(t) => sim_wall = best(sim_wall, t),
            Err(e) => sim_err = Some(e),
        }
        note(&format!("harness simulate, in process ({}/{n})", rep + 1));
        // As `harness simulate` runs it: the rows streamed to the CSV as they come (formatted
        // by the stream's writer thread while the FMU steps) and not kept.
        let sim_opts = fmi2_import::simulate::SimulateOptions {
            start: None,
            stop: Some(SIM_STOP),
            step: None,
            output_interval: Some(SIM_STEP),
            start_values: Vec::new(),
            output_variables: Vec::new(),
            input: None,
        };
        let t0 = Instant::now();
        let fmu = Fmu::open(&opts.fmus.plant).map_err(|e| e.to_string())?;
        let t1 = Instant::now();
        let stream = CsvStream::new(Some(&csv));
        let rec = Recording {
            sink: Some(&stream),
            drop_rows: true,
            log: Default::default(),
        };
        fmi2_import::simulate::simulate_with(&AnyFmu::Local(fmu.clone()), &sim_opts, None, &rec)
            .map_err(|e| e.to_string())?;
        stream.finish(true)?;
        let t2 = Instant::now();
        // The CSV alone, for scale: the same rows kept, then written in one go.
        let sim =
            fmi2_import::simulate::simulate(&fmu, &sim_opts, None).map_err(|e| e.to_string())?;
        let t3 = Instant::now();
        sim.table.write_csv(&csv)?;
        let p = [t1 - t0, t2 - t1, t3.elapsed()];
        if parts.is_none_or(|b| p[0] + p[1] < b[0] + b[1]) {
            parts = Some(p);
        }

        if let (Some(py), Some(script)) = (&opts.python, &opts.fmpy_loop) {
            note(&format!("fmpy simulate_fmu + write_csv ({}/{n})", rep + 1));
            let f = fmpy_simulate(py, script, &opts.fmus.plant, &tmp.path().join("fmpy.csv"));
            fmpy = Some(match (fmpy, f) {
                (Some(Ok(b)), Ok(f)) => Ok(if f.0 < b.0 { f } else { b }),
                (_, f) => f,
            });
        }
    }
    Ok(ProcessFigures {
        repeat: opts.repeat.max(1),
        study_wall: study_wall.ok_or_else(|| study_err.unwrap_or_default()),
        open_cached: open_c.unwrap_or_default(),
        open_uncached: open_u.unwrap_or_default(),
        opens_per_study: 1,
        setup: setup.unwrap_or_default(),
        stepping: stepping.unwrap_or_default(),
        in_do_step,
        simulate_wall: sim_wall.ok_or_else(|| sim_err.unwrap_or_default()),
        simulate_parts: parts.unwrap_or_default(),
        fmpy: fmpy.unwrap_or_else(|| Err("no .venv/bin/python with fmpy".into())),
    })
}

/// fmpy on the plant: (whole process, simulate_fmu, write_csv).
fn fmpy_simulate(
    python: &Path,
    script: &Path,
    fmu: &Path,
    csv: &Path,
) -> Result<FmpyTimes, String> {
    let t0 = Instant::now();
    let out = Command::new(python)
        .arg(script)
        .arg("simulate")
        .arg(fmu)
        .arg(SIM_STOP.to_string())
        .arg(SIM_STEP.to_string())
        .arg(csv)
        .output()
        .map_err(|e| format!("{}: {e}", python.display()))?;
    let whole = t0.elapsed();
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "fmpy simulate failed: {}",
            err.lines().last().unwrap_or("(no message)")
        ));
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)
        .map_err(|e| format!("fmpy simulate printed no JSON: {e}"))?;
    let secs = |x: &serde_json::Value| {
        x.as_f64()
            .map(Duration::from_secs_f64)
            .ok_or_else(|| "fmpy simulate: malformed JSON".to_string())
    };
    Ok((whole, secs(&v["simulate"])?, secs(&v["write_csv"])?))
}

/// The report of figures 4 and 5.
pub fn report_process(f: &ProcessFigures) -> String {
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let mut s = format!("Whole process, fastest of {} run(s) each (ms):\n", f.repeat);
    match &f.study_wall {
        Ok(w) => {
            let parts = ms(f.open_cached) * f.opens_per_study as f64 + ms(f.setup) + ms(f.stepping);
            s.push_str(&format!(
                "  harness study --scenario 1 --controller mpc (10 s, 1000 steps): {:>8.1}  (target <= 100)\n",
                ms(*w)
            ));
            s.push_str(&format!(
                "    open both FMUs: {:.1} through the cache ({:.1} without), x{} in a study\n    set-up (instantiate to initialized, both): {:.1}\n    stepping: {:.1} ({:.1} in fmi2DoStep, {:.1} us per step)\n    the rest (process start, scenario, metrics, output): {:.1}\n",
                ms(f.open_cached),
                ms(f.open_uncached),
                f.opens_per_study,
                ms(f.setup),
                ms(f.stepping),
                ms(f.in_do_step),
                f.stepping.as_secs_f64() * 1e6 / 1000.0,
                ms(*w) - parts
            ));
        }
        Err(e) => s.push_str(&format!("  harness study: not measured: {e}\n")),
    }
    let steps = (SIM_STOP / SIM_STEP).round();
    match &f.simulate_wall {
        Ok(w) => {
            let [o, sim, csv] = f.simulate_parts;
            s.push_str(&format!(
                "  harness simulate Quadcopter.fmu, {steps} steps + CSV: {:>8.1}  (in process: open {:.1}, simulate with the CSV streamed {:.1}; total {:.1}; the CSV alone {:.1})\n",
                ms(*w),
                ms(o),
                ms(sim),
                ms(o + sim),
                ms(csv)
            ));
            match &f.fmpy {
                Ok((whole, sim_f, csv_f)) => {
                    s.push_str(&format!(
                        "  fmpy simulate_fmu + write_csv, same work:          {:>8.1}  (in Python: simulate_fmu {:.1}, write_csv {:.1}; total {:.1})\n",
                        ms(*whole),
                        ms(*sim_f),
                        ms(*csv_f),
                        ms(*sim_f + *csv_f)
                    ));
                    s.push_str(&format!(
                        "  => harness {:.1}x faster as whole processes, {:.1}x inside (target >= 20x)\n",
                        whole.as_secs_f64() / w.as_secs_f64(),
                        (*sim_f + *csv_f).as_secs_f64() / (o + sim).as_secs_f64()
                    ));
                }
                Err(e) => s.push_str(&format!("  fmpy: not measured: {e}\n")),
            }
        }
        Err(e) => s.push_str(&format!("  harness simulate: not measured: {e}\n")),
    }
    s
}
