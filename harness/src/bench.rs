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

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use model_description::VarType;

use crate::study::{self, RunSpec, StudyFmus};
use fmi2_import::fmu::{Fmu, FmuError, Instance};
use fmi2_import::master::{Master, RunOptions};
use fmi2_import::system::{Literal, VarRef};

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
