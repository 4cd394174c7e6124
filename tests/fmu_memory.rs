//! 1000 instantiate / initialize / step / FMU-state / free cycles of each packaged FMU in one
//! process: resident memory must not grow (docs/fmi.md §13: "no leak over thousands of
//! instantiate/free cycles") and no thread may be left running after `fmi2FreeInstance`.
//!
//! Its own test file, so its own process: no other test allocates while the resident set is
//! read. The two tests share one lock so that they do not disturb each other either.
//!
//! Requires the packaged FMUs: `cargo run --release -p harness -- package` (scripts/test does).

use std::path::PathBuf;
use std::sync::Mutex;

use fmi2_import::fmu::{Fmu, Value};

const WARM_UP: usize = 50;
const CYCLES: usize = 1000;
/// Allowed growth of VmRSS over the 1000 cycles.
const MAX_GROWTH_KB: u64 = 1024;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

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

/// A field of /proc/self/status, in its unit (kB for VmRSS).
fn proc_status(field: &str) -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").expect("read /proc/self/status");
    let line = status
        .lines()
        .find_map(|l| l.strip_prefix(field)?.strip_prefix(':'))
        .unwrap_or_else(|| panic!("no {field} in /proc/self/status"));
    line.split_whitespace()
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("cannot parse {field}: {line:?}"))
}

/// One full life of an instance: instantiate, setupExperiment, initialization with `params`,
/// two steps, an FMU state got, serialized, deserialized and freed, terminate, free.
fn cycle(fmu: &Fmu, params: &[(&str, Value)]) {
    let run = || -> Result<(), fmi2_import::FmuError> {
        let mut i = fmu.instantiate("cycle", false)?;
        i.setup_experiment(0.0, Some(10.0), None)?;
        i.enter_initialization_mode()?;
        for (name, value) in params {
            i.set_by_name(name, value)?;
        }
        i.exit_initialization_mode()?;
        i.do_step(0.0, 0.01)?;
        let state = i.get_fmu_state()?;
        let bytes = i.serialize_fmu_state(&state)?;
        let copy = i.deserialize_fmu_state(&bytes)?;
        i.set_fmu_state(&copy)?;
        i.free_fmu_state(copy)?;
        i.free_fmu_state(state)?;
        i.do_step(0.01, 0.01)?;
        i.terminate()?;
        Ok(()) // dropping `i` calls fmi2FreeInstance
    };
    run().unwrap_or_else(|e| panic!("{e}"));
}

/// Runs the warm-up, reads VmRSS, runs the cycles, reads it again; returns (before, after).
fn measure(model: &str, params: impl Fn(usize) -> Vec<(&'static str, Value)>) -> (u64, u64) {
    let _lock = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let fmu = Fmu::open(&fmu_file(model)).unwrap_or_else(|e| panic!("{e}"));
    let threads = proc_status("Threads");
    for k in 0..WARM_UP {
        cycle(&fmu, &params(k));
    }
    let before = proc_status("VmRSS");
    for k in 0..CYCLES {
        cycle(&fmu, &params(k));
    }
    let after = proc_status("VmRSS");
    assert_eq!(
        proc_status("Threads"),
        threads,
        "{model}: threads left running after fmi2FreeInstance"
    );
    eprintln!(
        "{model}: VmRSS {before} kB after {WARM_UP} warm-up cycles, {after} kB after {CYCLES} more: \
         growth {} kB",
        after as i64 - before as i64
    );
    (before, after)
}

#[test]
fn controller_1000_cycles_do_not_grow_resident_memory() {
    // Every controller kind in turn (1 mpc, 2 mpc_dob, 3 pid, 4 lqr), each built at
    // fmi2ExitInitializationMode.
    let (before, after) = measure("QuadController", |k| {
        vec![
            ("controller", Value::Integer((k % 4) as i32 + 1)),
            ("model_m", Value::Real(0.5 + 0.001 * (k % 7) as f64)),
        ]
    });
    assert!(
        after.saturating_sub(before) < MAX_GROWTH_KB,
        "QuadController: VmRSS grew by {} kB over {CYCLES} cycles ({before} -> {after} kB)",
        after - before
    );
}

#[test]
fn plant_1000_cycles_do_not_grow_resident_memory() {
    // Every wind model in turn (1 none, 2 constant, 3 gust, 4 dryden).
    let (before, after) = measure("Quadcopter", |k| {
        vec![
            ("wind_model", Value::Integer((k % 4) as i32 + 1)),
            ("wind_seed", Value::Integer(k as i32)),
            ("m", Value::Real(0.5 + 0.001 * (k % 7) as f64)),
        ]
    });
    assert!(
        after.saturating_sub(before) < MAX_GROWTH_KB,
        "Quadcopter: VmRSS grew by {} kB over {CYCLES} cycles ({before} -> {after} kB)",
        after - before
    );
}
