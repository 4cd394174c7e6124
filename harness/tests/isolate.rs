//! `--isolate` (each FMU in its own process), the streamed CSV and the log cap, on hostile
//! Block FMUs (tests/c/hostile.c): a segfault at load, in fmi2Instantiate or in fmi2DoStep, or a
//! hang, is one clean error naming the FMU, the call and the signal, with a non-zero exit, the
//! rows so far in the CSV and no extraction folder left behind.

#[path = "support/hostile.rs"]
mod hostile;

use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

use hostile::{csv_rows, harness, hostile_fmu, leftovers, one_fmu_system, support};

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// A failure with exit status 1 and one error line holding every needle.
fn assert_error(out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one error line expected: {stderr}");
    assert!(lines[0].starts_with("harness: error: "), "{stderr}");
    for n in needles {
        assert!(lines[0].contains(n), "missing {n:?} in: {stderr}");
    }
}

#[test]
fn isolate_survives_a_segfault_in_do_step_and_keeps_50_rows() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let tmp = d.join("tmp");
    std::fs::create_dir(&tmp).unwrap();
    let fmu = hostile_fmu(d, "crash50", "-DCRASH_AT_STEP=50");
    let sys = one_fmu_system(d, &fmu);

    // simulate: a row after initialization and one after each of the 49 steps before.
    let csv = d.join("sim.csv");
    let out = harness(&tmp)
        .args([
            "simulate",
            p(&fmu),
            "--stop-time",
            "10",
            "--isolate",
            "-q",
            "-o",
            p(&csv),
        ])
        .output()
        .unwrap();
    assert_error(
        &out,
        &[
            "Block: fmi2DoStep (instance 'Block'): the FMU process died (killed by signal 11, SIGSEGV)",
            "50 rows before the failure written to",
        ],
    );
    assert_eq!(csv_rows(&csv), 50);
    assert!(leftovers(&tmp).is_empty(), "{:?}", leftovers(&tmp));

    // run: the rows of sweeps 0..49, the failing sweep's row complete (recorded before its step).
    let csv = d.join("run.csv");
    let out = harness(&tmp)
        .args(["run", p(&sys), "--isolate", "-q", "-o", p(&csv)])
        .output()
        .unwrap();
    assert_error(
        &out,
        &[
            "block: Block: fmi2DoStep (instance 'block'): the FMU process died (killed by signal 11, SIGSEGV)",
            "50 rows before the failure written to",
        ],
    );
    let (_, rows) = support::read_csv(&csv);
    assert_eq!(rows.len(), 50);
    assert_eq!(rows[49][0], "4.9");
    assert!(leftovers(&tmp).is_empty(), "{:?}", leftovers(&tmp));

    // In-process the same FMU takes the harness down with it: what --isolate is for.
    let out = harness(&tmp)
        .args([
            "simulate",
            p(&fmu),
            "--stop-time",
            "10",
            "-q",
            "-o",
            p(&d.join("x.csv")),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.signal(), Some(11));
}

#[test]
fn isolate_survives_a_segfault_at_load_and_in_instantiate() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let tmp = d.join("tmp");
    std::fs::create_dir(&tmp).unwrap();
    let died = "the FMU process died (killed by signal 11, SIGSEGV)";
    let cases = [
        (
            hostile_fmu(d, "crashload", "-DCRASH_AT_LOAD"),
            "crashload.fmu: loading the FMU: ",
        ),
        (
            hostile_fmu(d, "crashinst", "-DCRASH_IN_INSTANTIATE"),
            "Block: fmi2Instantiate (instance '",
        ),
    ];
    for (fmu, needle) in &cases {
        let csv = d.join("out.csv");
        let out = harness(&tmp)
            .args(["simulate", p(fmu), "--isolate", "-q", "-o", p(&csv)])
            .output()
            .unwrap();
        assert_error(&out, &[needle, died]);
        // Nothing was recorded: no CSV.
        assert!(!csv.exists());
        let sys = one_fmu_system(d, fmu);
        let out = harness(&tmp)
            .args(["run", p(&sys), "--isolate", "-q"])
            .output()
            .unwrap();
        assert_error(&out, &["block: ", needle, died]);
        assert!(leftovers(&tmp).is_empty(), "{:?}", leftovers(&tmp));
    }
}

#[test]
fn isolate_kills_a_hung_step_after_the_timeout() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let tmp = d.join("tmp");
    std::fs::create_dir(&tmp).unwrap();
    let fmu = hostile_fmu(d, "hang50", "-DHANG_AT_STEP=50");
    let csv = d.join("sim.csv");
    let started = Instant::now();
    let out = harness(&tmp)
        .args([
            "simulate",
            p(&fmu),
            "--stop-time",
            "10",
            "-q",
            "-o",
            p(&csv),
        ])
        .args(["--isolate", "--isolate-timeout", "1"])
        .output()
        .unwrap();
    assert!(started.elapsed() < Duration::from_secs(10));
    assert_error(
        &out,
        &[
            "Block: fmi2DoStep (instance 'Block'): no answer within 1 s: the FMU process was killed (killed by signal 9, SIGKILL)",
            "50 rows before the failure written to",
        ],
    );
    assert_eq!(csv_rows(&csv), 50);
    assert!(leftovers(&tmp).is_empty(), "{:?}", leftovers(&tmp));
}

/// Polls `csv` until it holds `rows` rows (the harness is hung after them), within seconds.
fn wait_for_rows(csv: &Path, rows: usize) {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        if csv.exists() && std::fs::read_to_string(csv).unwrap().lines().count() == rows + 1 {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "{} never had {rows} rows",
            csv.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_hung_harness_has_its_rows_on_disk_at_ctrl_c_and_at_sigkill() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fmu = hostile_fmu(d, "hang50", "-DHANG_AT_STEP=50");
    let sys = one_fmu_system(d, &fmu);
    let tmp = d.join("tmp");
    std::fs::create_dir(&tmp).unwrap();

    // Ctrl-C (SIGINT) of a hung in-process simulate: the rows so far, exit status 130, the
    // extraction folder removed.
    let csv = d.join("int.csv");
    let child = harness(&tmp)
        .args(["simulate", p(&fmu), "--stop-time", "10", "-o", p(&csv)])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_rows(&csv, 50);
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("interrupted: 50 rows written to"),
        "{stderr}"
    );
    assert_eq!(csv_rows(&csv), 50);
    assert!(leftovers(&tmp).is_empty(), "{:?}", leftovers(&tmp));

    // SIGKILL of a hung run (no handler runs): the rows were flushed while it hung.
    let csv = d.join("kill.csv");
    let mut child = harness(d)
        .args(["run", p(&sys), "-q", "-o", p(&csv)])
        .spawn()
        .unwrap();
    wait_for_rows(&csv, 49);
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(csv_rows(&csv), 49);
}

#[test]
fn isolated_results_are_bitwise_the_in_process_ones() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    support::block_fmu(d, "block");
    let fmu = d.join("block.fmu");
    let toml = r#"
        stop = 3.0
        step = 0.1
        connections = ["gain.y -> acc.u", "acc.y -> gain.u"]
        [[fmu]]
        name = "gain"
        path = "block.fmu"
        parameters = { k = 0.7 }
        [[fmu]]
        name = "acc"
        path = "block.fmu"
        parameters = { mode = "accumulate", y0 = 1.0 }
    "#;
    let sys = d.join("sys.toml");
    std::fs::write(&sys, toml).unwrap();
    for args in [
        vec![
            "simulate",
            p(&fmu),
            "--stop-time",
            "3",
            "--start-value",
            "mode=accumulate",
        ],
        vec!["run", p(&sys)],
        vec!["run", p(&sys), "--algorithm", "jacobi"],
    ] {
        let local = harness(d).args(&args).arg("-q").output().unwrap();
        let isolated = harness(d)
            .args(&args)
            .args(["-q", "--isolate"])
            .output()
            .unwrap();
        assert!(
            local.status.success() && isolated.status.success(),
            "{args:?}"
        );
        assert!(local.stdout.len() > 100);
        assert_eq!(
            String::from_utf8(local.stdout).unwrap(),
            String::from_utf8(isolated.stdout).unwrap(),
            "{args:?}"
        );
    }
}

#[test]
fn dropped_log_messages_are_counted_and_all_are_in_the_log_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fmu = hostile_fmu(d, "chatty", "-DLOG_BYTES=1000");
    let mut all_warnings = Vec::new();
    for isolate in [false, true] {
        let csv = d.join(format!("out{isolate}.csv"));
        let mut cmd = harness(d);
        cmd.args(["simulate", p(&fmu), "--stop-time", "10", "--log-keep", "5"])
            .args(["-o", p(&csv)]);
        if isolate {
            cmd.arg("--isolate");
        }
        let out = cmd.output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{stderr}");
        let log = d.join(format!("out{isolate}.csv.log"));
        // The loader's warnings about the Block description (units), the same through
        // --isolate, then the note.
        let lines: Vec<&str> = stderr.lines().collect();
        let (note, warnings) = lines.split_last().unwrap();
        assert_eq!(
            *note,
            format!(
                "harness: Block: 95 of 100 log messages dropped from memory (--log-keep 5); every message is in {}",
                log.display()
            )
        );
        assert!(
            warnings.iter().all(|w| w.starts_with("harness: warning: ")),
            "{stderr}"
        );
        all_warnings.push(warnings.join("\n"));
        let text = std::fs::read_to_string(&log).unwrap();
        assert_eq!(text.lines().count(), 100);
        let line = format!("[fmi2OK] Block [logAll]: {}", "x".repeat(1000));
        assert!(text.lines().all(|l| l == line));
        assert_eq!(csv_rows(&csv), 101);
    }
    assert_eq!(all_warnings[0], all_warnings[1]);
}

#[test]
fn a_failed_setter_is_the_error_of_the_next_call_and_nothing_after_it_runs() {
    use fmi2_import::fmu::{Fmu, LogOptions};
    use fmi2_import::isolate::{Driver, IsolateOptions, IsolatedFmu};
    let dir = tempfile::tempdir().unwrap();
    let fmu = support::block_fmu(dir.path(), "block");
    let opts = IsolateOptions {
        program: env!("CARGO_BIN_EXE_harness").into(),
        args: vec!["fmu-server".into()],
        timeout: Duration::from_secs(30),
    };
    let isolated = IsolatedFmu::open(&fmu, &opts).unwrap();
    let local = Fmu::open(&fmu).unwrap();
    let log = LogOptions::default();
    let mut a = isolated.instantiate("b", false, &log).unwrap();
    let mut b = local.instantiate_logged("b", false, &log).unwrap();
    for inst in [&mut a as &mut dyn Driver, &mut b] {
        inst.setup_experiment(0.0, Some(1.0), None).unwrap();
        inst.enter_initialization_mode().unwrap();
        inst.exit_initialization_mode().unwrap();
    }
    // The setter is sent without waiting: its error comes with the next call, whose own request
    // the FMU process skips (the step is not taken).
    Driver::set_real(&mut a, &[99], &[1.0]).unwrap();
    let isolated_error = Driver::do_step(&mut a, 0.0, 0.1).unwrap_err().to_string();
    let local_error = Driver::set_real(&mut b, &[99], &[1.0])
        .unwrap_err()
        .to_string();
    assert_eq!(isolated_error, local_error);
    assert!(
        isolated_error.contains("fmi2SetReal failed"),
        "{isolated_error}"
    );
    let mut clock = [0.0];
    Driver::get_real_into(&mut a, &[6], &mut clock).unwrap();
    assert_eq!(clock[0], 0.0, "the step after the failed setter ran");
}

#[test]
fn a_killed_study_has_the_rows_so_far_in_its_csv() {
    let root = harness::package::workspace_root();
    if harness::package::is_stale(&root).unwrap() {
        harness::package::package(&harness::package::PackageOptions::new(root.clone()))
            .unwrap_or_else(|e| panic!("packaging the FMUs: {e}"));
    }
    let fmus = harness::package::fmu_dir(&root);
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The paper's scenario 1, long enough to be killed mid-run.
    let paper = std::fs::read_to_string(root.join("harness/scenarios/paper_1.toml")).unwrap();
    let long = paper.replace("duration = 10.0", "duration = 5000.0");
    assert_ne!(long, paper);
    let scenario = d.join("long.toml");
    std::fs::write(&scenario, long).unwrap();
    let out = d.join("out");
    let mut child = harness(d)
        .args([
            "study",
            p(&scenario),
            "--controller",
            "lqr",
            "--figures",
            "none",
            "-q",
        ])
        .args(["--out", p(&out), "--fmu-dir", p(&fmus)])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    let csv = loop {
        let found = std::fs::read_dir(&out).ok().and_then(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .find(|p| p.extension().is_some_and(|x| x == "csv"))
        });
        if let Some(csv) = found
            && std::fs::read_to_string(&csv).unwrap().lines().count() > 1000
        {
            break csv;
        }
        assert!(Instant::now() < deadline, "no rows streamed");
        assert!(child.try_wait().unwrap().is_none(), "the study ended first");
        std::thread::sleep(Duration::from_millis(20));
    };
    child.kill().unwrap();
    child.wait().unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let width = lines.next().unwrap().split(',').count();
    let rows: Vec<&str> = lines.collect();
    assert!(
        rows.len() > 1000 && rows.len() < 500_000,
        "{} rows",
        rows.len()
    );
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r.split(',').count(), width, "row {k}: {r}");
        let t: f64 = r.split(',').next().unwrap().parse().unwrap();
        assert!((t - k as f64 * 0.01).abs() < 1e-9, "row {k}: {r}");
    }
}
