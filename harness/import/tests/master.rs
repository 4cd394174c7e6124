//! The co-simulation master on two tiny C FMUs (tests/c_master/block.c): a gain and an
//! accumulator in a loop, whose rows are exactly predictable under Gauss-Seidel and Jacobi;
//! connection and parameter checks; failures mid-run keep the rows before them.

#[path = "c_master/support.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use fmi2_import::fmu::Value;
use fmi2_import::master::{End, Master, RunOptions};
use fmi2_import::system::{Algorithm, Literal, System, VarRef};

/// gain (y = 2 u) and accumulator (y += u, y0 = 1) fed back into each other.
fn loop_system(dir: &Path, algorithm: Algorithm) -> System {
    let fmu = support::block_fmu(dir, "block");
    let mut s = System::new(0.0, 0.5, 0.1);
    s.algorithm = algorithm;
    s.add_fmu("gain", &fmu).add_fmu("acc", &fmu);
    s.connect("gain.y", "acc.u").unwrap();
    s.connect("acc.y", "gain.u").unwrap();
    s.set("acc", "mode", Literal::Text("accumulate".into()))
        .unwrap();
    s.set("acc", "y0", Literal::Real(1.0)).unwrap();
    s
}

fn col(t: &fmi2_import::table::Table, name: &str) -> Vec<f64> {
    t.col(name).unwrap()
}

fn times(n: usize) -> Vec<f64> {
    (0..n).map(|k| k as f64 * 0.1).collect()
}

#[test]
fn gauss_seidel_rows_follow_the_recording_rule() {
    let dir = tempfile::tempdir().unwrap();
    let m = Master::new(&loop_system(dir.path(), Algorithm::GaussSeidel)).unwrap();
    assert_eq!(
        m.columns(),
        [
            "time",
            "gain.y",
            "gain.clock",
            "gain.steps",
            "gain.positive",
            "acc.y",
            "acc.clock",
            "acc.steps",
            "acc.positive"
        ]
    );
    // gain feeds the later acc: read after its step; acc feeds only the earlier gain: before.
    assert_eq!(m.reads_after_step("gain"), Some(true));
    assert_eq!(m.reads_after_step("acc"), Some(false));
    let out = m.run(&RunOptions::default()).unwrap();
    assert_eq!(out.end, End::Completed);
    let t = &out.table;
    assert_eq!(t.rows.len(), 5);
    assert_eq!(col(t, "time"), times(5));
    // Sweep k: gain takes acc.y(t_k) = 3^k and outputs 2 3^k; acc then adds it: 3^(k+1).
    let p3: Vec<f64> = (0..5).map(|k| 3f64.powi(k)).collect();
    assert_eq!(col(t, "acc.y"), p3);
    assert_eq!(
        col(t, "gain.y"),
        p3.iter().map(|v| 2.0 * v).collect::<Vec<_>>()
    );
    assert_eq!(col(t, "acc.steps"), [0.0, 1.0, 2.0, 3.0, 4.0]);
    assert_eq!(col(t, "gain.steps"), [1.0, 2.0, 3.0, 4.0, 5.0]);
    // The clock of an FMU read after its step is t_k + h (multiplied, not accumulated).
    assert_eq!(col(t, "acc.clock"), times(5));
    assert_eq!(
        col(t, "gain.clock"),
        (0..5).map(|k| k as f64 * 0.1 + 0.1).collect::<Vec<_>>()
    );
    assert_eq!(col(t, "gain.positive"), [1.0; 5]);
    assert_eq!(out.stats.steps, 5);
    assert_eq!(out.stats.do_step.len(), 2);
}

#[test]
fn jacobi_rows_are_the_values_at_t_k() {
    let dir = tempfile::tempdir().unwrap();
    let m = Master::new(&loop_system(dir.path(), Algorithm::Jacobi)).unwrap();
    assert_eq!(m.reads_after_step("gain"), Some(false));
    let out = m.run(&RunOptions::default()).unwrap();
    let t = &out.table;
    // gain(k+1) = 2 acc(k), acc(k+1) = acc(k) + gain(k), from gain(0) = 2 u_start = 2, acc(0) = 1.
    assert_eq!(col(t, "gain.y"), [2.0, 2.0, 6.0, 10.0, 22.0]);
    assert_eq!(col(t, "acc.y"), [1.0, 3.0, 5.0, 11.0, 21.0]);
    assert_eq!(col(t, "gain.steps"), [0.0, 1.0, 2.0, 3.0, 4.0]);
    assert_eq!(col(t, "gain.clock"), times(5));
}

#[test]
fn order_changes_gauss_seidel_but_not_jacobi() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = loop_system(dir.path(), Algorithm::GaussSeidel);
    s.components.reverse();
    let out = Master::new(&s)
        .unwrap()
        .run(&RunOptions::default())
        .unwrap();
    let acc = col(&out.table, "acc.y");
    let gain = col(&out.table, "gain.y");
    // acc is read after its step: acc_k = acc_{k-1} + gain_k with acc_{-1} = 1, gain_0 = 2;
    // gain is read before its step: gain_k = 2 acc_{k-1}.
    assert_eq!(gain, [2.0, 6.0, 18.0, 54.0, 162.0]);
    assert_eq!(acc, [3.0, 9.0, 27.0, 81.0, 243.0]);
    s.algorithm = Algorithm::Jacobi;
    let jac = Master::new(&s)
        .unwrap()
        .run(&RunOptions::default())
        .unwrap();
    assert_eq!(col(&jac.table, "gain.y"), [2.0, 2.0, 6.0, 10.0, 22.0]);
}

#[test]
fn toml_system_runs_like_the_same_system_in_code() {
    let dir = tempfile::tempdir().unwrap();
    support::block_fmu(dir.path(), "block");
    let toml = r#"
        start = 0.0
        stop = 0.5
        step = 0.1
        algorithm = "gauss-seidel"
        connections = ["gain.y -> acc.u", "acc.y -> gain.u"]
        [[fmu]]
        name = "gain"
        path = "block.fmu"
        [[fmu]]
        name = "acc"
        path = "block.fmu"
        parameters = { mode = "accumulate", y0 = 1 }
    "#;
    let file = dir.path().join("loop.toml");
    std::fs::write(&file, toml).unwrap();
    let from_file = System::from_toml_file(&file).unwrap();
    assert_eq!(from_file.components[1].path, dir.path().join("block.fmu"));
    let a = Master::new(&from_file)
        .unwrap()
        .run(&RunOptions::default())
        .unwrap();
    let b = Master::new(&loop_system(dir.path(), Algorithm::GaussSeidel))
        .unwrap()
        .run(&RunOptions::default())
        .unwrap();
    assert_eq!(a.table, b.table);
}

fn connection_error(dir: &Path, from: &str, to: &str) -> String {
    let mut s = loop_system(dir, Algorithm::GaussSeidel);
    s.connect(from, to).unwrap();
    Master::new(&s).unwrap_err().to_string()
}

#[test]
fn ill_typed_and_unknown_connections_name_both_ends() {
    let dir = tempfile::tempdir().unwrap();
    let e = connection_error(dir.path(), "gain.y", "acc.n_in");
    assert!(e.contains("gain.y -> acc.n_in"), "{e}");
    assert!(
        e.contains("type mismatch: gain.y is Real (output) but acc.n_in is Integer (input)"),
        "{e}"
    );
    let e = connection_error(dir.path(), "gain.k", "acc.u");
    assert!(
        e.contains("gain.k -> acc.u") && e.contains("not an output but Real (parameter)"),
        "{e}"
    );
    let e = connection_error(dir.path(), "gain.y", "acc.y");
    assert!(
        e.contains("gain.y -> acc.y") && e.contains("not an input"),
        "{e}"
    );
    let e = connection_error(dir.path(), "gain.nope", "acc.u");
    assert!(
        e.contains("gain.nope -> acc.u") && e.contains("no variable named \"nope\""),
        "{e}"
    );
    let e = connection_error(dir.path(), "gain.clock", "acc.u");
    assert!(e.contains("acc.u is already driven by gain.y"), "{e}");
    let mut s = loop_system(dir.path(), Algorithm::GaussSeidel);
    s.connect("gain.y", "zzz.u").unwrap();
    let e = Master::new(&s).unwrap_err().to_string();
    assert!(e.contains("no FMU named \"zzz\""), "{e}");
}

fn run_error(dir: &Path, fmu: &str, var: &str, value: Literal) -> String {
    let mut s = loop_system(dir, Algorithm::GaussSeidel);
    s.set(fmu, var, value).unwrap();
    Master::new(&s)
        .unwrap()
        .run(&RunOptions::default())
        .unwrap_err()
        .to_string()
}

#[test]
fn parameter_values_are_typed_by_the_model_description() {
    let dir = tempfile::tempdir().unwrap();
    let e = run_error(dir.path(), "acc", "mode", Literal::Text("integrate".into()));
    assert!(
        e.contains("acc.mode") && e.contains("1 = gain, 2 = accumulate"),
        "{e}"
    );
    let e = run_error(dir.path(), "acc", "mode", Literal::Int(7));
    assert!(
        e.contains("7 is not an item of the enumeration BlockMode"),
        "{e}"
    );
    let e = run_error(dir.path(), "gain", "k", Literal::Text("abc".into()));
    assert!(
        e.contains("gain.k") && e.contains("expected a number"),
        "{e}"
    );
    let e = run_error(dir.path(), "gain", "steps", Literal::Int(1));
    assert!(
        e.contains("gain.steps: cannot be set") && e.contains("output"),
        "{e}"
    );
    let e = run_error(dir.path(), "gain", "fail_status", Literal::Real(2.5));
    assert!(e.contains("expected a whole number"), "{e}");
    let e = run_error(dir.path(), "gain", "nothing", Literal::Int(1));
    assert!(
        e.contains("gain.nothing") && e.contains("no such variable"),
        "{e}"
    );

    // Numbers for enumerations, integers for reals, strings; probes read after initialization.
    let mut s = loop_system(dir.path(), Algorithm::GaussSeidel);
    s.set("acc", "mode", Literal::Int(2)).unwrap();
    s.set("gain", "k", Literal::Int(3)).unwrap();
    s.set("gain", "label", Literal::Text("hello".into()))
        .unwrap();
    let probes = [
        VarRef::new("gain", "k"),
        VarRef::new("gain", "label"),
        VarRef::new("acc", "mode"),
    ];
    let overrides = [(VarRef::new("acc", "y0"), Literal::Real(2.0))];
    let out = Master::new(&s)
        .unwrap()
        .run(&RunOptions {
            probes: &probes,
            overrides: &overrides,
            ..RunOptions::default()
        })
        .unwrap();
    assert_eq!(
        out.probes,
        [
            Value::Real(3.0),
            Value::String("hello".into()),
            Value::Integer(2)
        ]
    );
    // acc(k) = 2 (1 + 3)^k with y0 = 2 and gain 3.
    assert_eq!(col(&out.table, "acc.y")[..3], [2.0, 8.0, 32.0]);
}

fn failing(dir: &Path, fmu: &str, status: i64) -> System {
    let mut s = loop_system(dir, Algorithm::GaussSeidel);
    s.set(fmu, "fail_at", Literal::Real(0.3)).unwrap();
    s.set(fmu, "fail_status", Literal::Int(status)).unwrap();
    s
}

#[test]
fn an_error_mid_run_keeps_the_rows_and_names_fmu_call_and_time() {
    let dir = tempfile::tempdir().unwrap();
    // gain fails at t = 0.3: its row values (after its step) do not exist, so rows 0..3 remain.
    let f = Master::new(&failing(dir.path(), "gain", 3))
        .unwrap()
        .run(&RunOptions::default())
        .unwrap_err();
    let e = f.to_string();
    assert!(
        e.starts_with("gain: Block: fmi2DoStep failed at t = 0.30000000000000004 s with fmi2Error"),
        "{e}"
    );
    assert!(e.contains("deliberate failure at t = 0.3 s"), "{e}");
    assert_eq!(col(&f.table, "time"), times(3));
    assert_eq!(col(&f.table, "acc.y"), [1.0, 3.0, 9.0]);

    // acc fails at 0.3: the row of t = 0.3 (measurement and gain's output) is complete: kept.
    let f = Master::new(&failing(dir.path(), "acc", 4))
        .unwrap()
        .run(&RunOptions::default())
        .unwrap_err();
    let e = f.to_string();
    assert!(
        e.starts_with("acc: Block: fmi2DoStep failed at t = 0.30000000000000004 s with fmi2Fatal"),
        "{e}"
    );
    assert_eq!(col(&f.table, "time"), times(4));
    assert_eq!(col(&f.table, "acc.y"), [1.0, 3.0, 9.0, 27.0]);
    assert_eq!(col(&f.table, "gain.y"), [2.0, 6.0, 18.0, 54.0]);
}

#[test]
fn a_discard_stops_cleanly_at_the_last_successful_time() {
    let dir = tempfile::tempdir().unwrap();
    let out = Master::new(&failing(dir.path(), "acc", 2))
        .unwrap()
        .run(&RunOptions::default())
        .unwrap();
    assert_eq!(
        out.end,
        End::Discarded {
            unit: "acc".into(),
            at: 0.30000000000000004,
            last_successful_time: 0.30000000000000004,
            terminated: true
        }
    );
    assert_eq!(col(&out.table, "time").len(), 4);
}

#[test]
fn a_refused_step_size_is_an_error_naming_the_fmu() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = loop_system(dir.path(), Algorithm::GaussSeidel);
    s.step = 0.05;
    s.set("gain", "required_step", Literal::Real(0.1)).unwrap();
    let f = Master::new(&s)
        .unwrap()
        .run(&RunOptions::default())
        .unwrap_err();
    let e = f.to_string();
    assert!(
        e.starts_with("gain: Block: fmi2DoStep failed at t = 0 s"),
        "{e}"
    );
    assert!(
        e.contains("communication step size 0.05 s is not this FMU's fixed step 0.1 s"),
        "{e}"
    );
    assert!(f.table.rows.is_empty());
}

#[test]
fn load_errors_name_the_component_and_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = System::new(0.0, 1.0, 0.1);
    let bad: PathBuf = support::corrupt_fmu(dir.path());
    s.add_fmu("broken", &bad);
    let e = Master::new(&s).unwrap_err().to_string();
    assert!(
        e.starts_with("broken: ") && e.contains("corrupt.fmu"),
        "{e}"
    );
    assert!(e.contains("not a valid FMU (zip) archive"), "{e}");
}

#[test]
fn progress_is_reported_after_every_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let m = Master::new(&loop_system(dir.path(), Algorithm::GaussSeidel)).unwrap();
    let calls = AtomicUsize::new(0);
    let last = AtomicUsize::new(0);
    let progress = |done: usize, total: usize| {
        assert_eq!(total, 5);
        calls.fetch_add(1, Ordering::Relaxed);
        last.store(done, Ordering::Relaxed);
    };
    m.run(&RunOptions {
        progress: Some(&progress),
        ..RunOptions::default()
    })
    .unwrap();
    assert_eq!(calls.load(Ordering::Relaxed), 5);
    assert_eq!(last.load(Ordering::Relaxed), 5);
    // A master runs again with fresh instances: same rows.
    let a = m.run(&RunOptions::default()).unwrap();
    let b = m.run(&RunOptions::default()).unwrap();
    assert_eq!(a.table, b.table);
}

#[test]
fn bindings_pass_initialized_values_on_as_start_values() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = loop_system(dir.path(), Algorithm::GaussSeidel);
    // acc starts from gain's initial output 2 u_start = 2 instead of y0 = 1.
    s.bind("gain.y", "acc.y0").unwrap();
    let out = Master::new(&s)
        .unwrap()
        .run(&RunOptions::default())
        .unwrap();
    assert_eq!(col(&out.table, "acc.y")[..3], [2.0, 6.0, 18.0]);

    let mut s = loop_system(dir.path(), Algorithm::GaussSeidel);
    s.bind("acc.y", "gain.k").unwrap();
    let e = Master::new(&s).unwrap_err().to_string();
    assert!(
        e.contains("acc.y -> gain.k") && e.contains("must come before"),
        "{e}"
    );
    let mut s = loop_system(dir.path(), Algorithm::GaussSeidel);
    s.bind("gain.y", "acc.clock").unwrap();
    let e = Master::new(&s).unwrap_err().to_string();
    assert!(e.contains("cannot be set"), "{e}");
}
