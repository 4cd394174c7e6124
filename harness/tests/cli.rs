//! The `harness` binary on crafted FMUs: every error is one line on stderr naming the FMU, the
//! call and the time, with a non-zero exit and no panic; the rows recorded before a failure are
//! still written; `simulate` records like `fmpy simulate`.

#[path = "../import/tests/c_master/support.rs"]
mod support;

use std::path::Path;
use std::process::{Command, Output};

fn harness(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_harness"))
        .args(args)
        .arg("--quiet")
        .output()
        .expect("run the harness binary")
}

fn path(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 temp path")
}

/// Asserts a failed run with exactly one error line containing every `needles`.
fn assert_error(out: &Output, needles: &[&str]) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        !out.status.success(),
        "expected a failure, stderr: {stderr}"
    );
    assert_eq!(out.status.code(), Some(1), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one error line expected: {stderr}");
    assert!(lines[0].starts_with("harness: error: "), "{stderr}");
    for n in needles {
        assert!(lines[0].contains(n), "missing {n:?} in: {stderr}");
    }
    stderr
}

#[test]
fn broken_fmus_give_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: Vec<(std::path::PathBuf, Vec<&str>)> = vec![
        (
            support::corrupt_fmu(d),
            vec!["corrupt.fmu", "not a valid FMU (zip) archive"],
        ),
        (
            support::zip_slip_fmu(d),
            vec!["zipslip.fmu", "refusing zip entry '../evil.txt'"],
        ),
        (
            support::bad_xml_fmu(d),
            vec!["badxml.fmu", "modelDescription.xml"],
        ),
        (
            support::no_guid_fmu(d),
            vec!["noguid.fmu", "modelDescription.xml", "guid"],
        ),
        (
            support::no_binary_fmu(d),
            vec![
                "nobinary.fmu",
                "no binary for this platform (linux64)",
                "binaries/linux64/Block.so",
            ],
        ),
        (
            support::missing_symbol_fmu(d),
            vec!["nosymbol.fmu", "missing symbol fmi2GetRealStatus"],
        ),
        (d.join("absent.fmu"), vec!["absent.fmu", "cannot open"]),
    ];
    for (fmu, needles) in &cases {
        for cmd in ["info", "simulate"] {
            assert_error(&harness(&[cmd, path(fmu)]), needles);
        }
    }
    // Nothing escaped the extraction folder.
    assert!(!d.join("evil.txt").exists());
    assert!(!std::env::temp_dir().join("evil.txt").exists());
}

#[test]
fn info_lists_capabilities_experiment_and_variables() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = support::block_fmu(dir.path(), "block");
    let out = harness(&["info", path(&fmu)]);
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "Model Name         Block",
        "GUID               {block-1}",
        "FMI Version        2.0",
        "Platforms          linux64",
        "canHandleVariableCommunicationStepSize  true",
        "canGetAndSetFMUstate                    false",
        "Step Size          0.1",
        "1 (gain)",
        "Enumeration BlockMode",
        "2 inputs, 4 outputs",
    ] {
        assert!(s.contains(needle), "missing {needle:?} in:\n{s}");
    }
    let fail_at = s
        .lines()
        .find(|l| l.trim_start().starts_with("fail_at"))
        .unwrap();
    for w in ["parameter", "fixed", "Real", "-1", "s"] {
        assert!(fail_at.split_whitespace().any(|x| x == w), "{fail_at}");
    }
}

#[test]
fn simulate_records_like_fmpy() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = support::block_fmu(dir.path(), "block");
    let csv = dir.path().join("out.csv");
    let out = harness(&[
        "simulate",
        path(&fmu),
        "--start-value",
        "mode=accumulate",
        "y0=1",
        "--start-value",
        "u=0.5",
        "--output",
        path(&csv),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (header, rows) = support::read_csv(&csv);
    // Real, then Integer, then Boolean outputs; DefaultExperiment 0..1 s at 0.1 s.
    assert_eq!(header, ["time", "y", "clock", "steps", "positive"]);
    assert_eq!(rows.len(), 11);
    for (k, r) in rows.iter().enumerate() {
        let t = k as f64 * 0.1;
        assert_eq!(r[0].parse::<f64>().unwrap(), t, "row {k}");
        assert_eq!(
            r[1].parse::<f64>().unwrap(),
            1.0 + 0.5 * k as f64,
            "row {k}"
        );
        assert_eq!(r[3], k.to_string());
        assert_eq!(r[4], "True");
    }
    assert_eq!(rows[1][0], "0.1");
    assert_eq!(rows[3][0], "0.30000000000000004");

    // Stop time and step from the command line, CSV to stdout.
    let out = harness(&[
        "simulate",
        path(&fmu),
        "--stop-time",
        "0.5",
        "--step-size",
        "0.25",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], r#""time","y","clock","steps","positive""#);
    assert_eq!(
        &lines[1..],
        [
            "0.0,2.0,0.0,0,True",
            "0.25,2.0,0.25,1,True",
            "0.5,2.0,0.5,2,True"
        ]
    );
}

#[test]
fn simulate_errors_keep_the_rows_and_name_call_and_time() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = support::block_fmu(dir.path(), "block");
    let csv = dir.path().join("partial.csv");
    let out = harness(&[
        "simulate",
        path(&fmu),
        "--start-value",
        "fail_at=0.35",
        "--output",
        path(&csv),
    ]);
    assert_error(
        &out,
        &[
            "Block: fmi2DoStep failed at t = 0.4 s with fmi2Error",
            "deliberate failure at t = 0.4 s",
            "5 rows before the failure written to",
        ],
    );
    let (_, rows) = support::read_csv(&csv);
    assert_eq!(rows.len(), 5);
    assert_eq!(rows[3][0], "0.30000000000000004");
    assert_eq!(rows[4][0], "0.4");

    // A step size the FMU refuses.
    let out = harness(&[
        "simulate",
        path(&fmu),
        "--start-value",
        "required_step=0.1",
        "--step-size",
        "0.05",
    ]);
    assert_error(
        &out,
        &[
            "Block: fmi2DoStep failed at t = 0 s with fmi2Error",
            "communication step size 0.05 s is not this FMU's fixed step 0.1 s",
        ],
    );

    // Start values that do not fit.
    let out = harness(&["simulate", path(&fmu), "--start-value", "mode=integrate"]);
    assert_error(
        &out,
        &[
            "Block.mode",
            "\"integrate\" is not an item",
            "1 = gain, 2 = accumulate",
        ],
    );
    let out = harness(&["simulate", path(&fmu), "--start-value", "nope=1"]);
    assert_error(&out, &["Block.nope", "no such variable"]);
    let out = harness(&["simulate", path(&fmu), "--start-value", "steps=1"]);
    assert_error(&out, &["Block.steps", "cannot be set"]);
    let out = harness(&["simulate", path(&fmu), "--start-value", "k"]);
    assert_error(&out, &["\"k\" is not NAME=VALUE"]);
}

#[test]
fn simulate_stops_cleanly_on_discard() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = support::block_fmu(dir.path(), "block");
    let csv = dir.path().join("discard.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_harness"))
        .args(["simulate", path(&fmu), "--output", path(&csv)])
        .args(["--start-value", "fail_at=0.15", "fail_status=2"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("fmi2Discard at t = 0.2 s"), "{stderr}");
    assert!(stderr.contains("last successful time 0.2 s"), "{stderr}");
    let (_, rows) = support::read_csv(&csv);
    // Start, 0.1, 0.2, then (as fmpy) a row at the last successful time.
    let t: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(t, ["0.0", "0.1", "0.2", "0.2"]);
}

fn write_system(dir: &Path, extra_gain: &str, connections: &str) -> std::path::PathBuf {
    support::block_fmu(dir, "block");
    let toml = format!(
        r#"
        stop = 1.0
        step = 0.1
        connections = [{connections}]
        [[fmu]]
        name = "gain"
        path = "block.fmu"
        parameters = {{ {extra_gain} }}
        [[fmu]]
        name = "acc"
        path = "block.fmu"
        parameters = {{ mode = "accumulate", y0 = 1.0 }}
        "#
    );
    let p = dir.join("system.toml");
    std::fs::write(&p, toml).unwrap();
    p
}

#[test]
fn run_writes_the_rows_before_a_failure_mid_run() {
    let dir = tempfile::tempdir().unwrap();
    let sys = write_system(
        dir.path(),
        "fail_at = 0.5",
        r#""gain.y -> acc.u", "acc.y -> gain.u""#,
    );
    let csv = dir.path().join("rows.csv");
    let out = harness(&["run", path(&sys), "--output", path(&csv)]);
    assert_error(
        &out,
        &[
            "gain: Block: fmi2DoStep failed at t = 0.5 s with fmi2Error",
            "deliberate failure",
            "5 rows before the failure written to",
        ],
    );
    let (header, rows) = support::read_csv(&csv);
    assert_eq!(header[..3], ["time", "gain.y", "gain.clock"]);
    let acc = header.iter().position(|h| h == "acc.y").unwrap();
    let acc_y: Vec<f64> = rows.iter().map(|r| r[acc].parse().unwrap()).collect();
    assert_eq!(acc_y, [1.0, 3.0, 9.0, 27.0, 81.0]);

    // The same system completes without the failure; Jacobi from the command line.
    let out = harness(&[
        "run",
        path(&sys),
        "--set",
        "gain.fail_at=-1",
        "--algorithm",
        "jacobi",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 11);
    assert!(
        text.lines().nth(2).unwrap().starts_with("0.1,2.0,"),
        "{text}"
    );
}

#[test]
fn run_rejects_ill_typed_and_unknown_connections() {
    let dir = tempfile::tempdir().unwrap();
    let sys = write_system(dir.path(), "", r#""gain.y -> acc.n_in""#);
    assert_error(
        &harness(&["run", path(&sys)]),
        &[
            "connection gain.y -> acc.n_in",
            "type mismatch",
            "Real (output)",
            "Integer (input)",
        ],
    );
    let sys = write_system(dir.path(), "", r#""gain.w -> acc.u""#);
    assert_error(
        &harness(&["run", path(&sys)]),
        &["connection gain.w -> acc.u", "no variable named \"w\""],
    );
    let sys = write_system(dir.path(), "", r#""gain.y -> nobody.u""#);
    assert_error(
        &harness(&["run", path(&sys)]),
        &["system.toml", "no FMU named \"nobody\""],
    );
    let sys = write_system(dir.path(), "k = true", r#""gain.y -> acc.u""#);
    assert_error(
        &harness(&["run", path(&sys)]),
        &["gain.k", "expected a number"],
    );
}

#[test]
fn study_reports_a_missing_fmu() {
    let dir = tempfile::tempdir().unwrap();
    let out = harness(&["study", "--json", "--fmu-dir", path(dir.path())]);
    assert_error(&out, &["controller: ", "QuadController.fmu", "cannot open"]);
    let out = harness(&["study", "--scenario", "3", "--fmu-dir", path(dir.path())]);
    assert_error(&out, &["scenario 3: expected 1 or 2"]);
}

/// `harness simulate` against `fmpy simulate` on the same FMU: the same CSV, byte for byte.
#[test]
#[ignore = "needs fmpy in .venv (scripts/test creates it): cargo test -p harness -- --ignored"]
fn simulate_csv_equals_fmpy() {
    let python = Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python");
    assert!(
        python.is_file(),
        "{} missing: run scripts/test",
        python.display()
    );
    let dir = tempfile::tempdir().unwrap();
    let fmu = support::block_fmu(dir.path(), "block");
    for (args, py_args) in [
        (
            vec!["--start-value", "mode=2", "u=0.25"],
            vec!["--start-values", "mode", "2", "u", "0.25"],
        ),
        (vec!["--stop-time", "3"], vec!["--stop-time", "3"]),
        (
            vec!["--stop-time", "0.5", "--step-size", "0.05"],
            vec!["--stop-time", "0.5", "--output-interval", "0.05"],
        ),
    ] {
        let ours = dir.path().join("ours.csv");
        let theirs = dir.path().join("theirs.csv");
        let mut a = vec!["simulate", path(&fmu), "--output", path(&ours)];
        a.extend(&args);
        let out = harness(&a);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let out = Command::new(&python)
            .args([
                "-m",
                "fmpy.cli",
                "simulate",
                path(&fmu),
                "--output-file",
                path(&theirs),
            ])
            .args(&py_args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            std::fs::read_to_string(&ours).unwrap(),
            std::fs::read_to_string(&theirs).unwrap(),
            "{args:?}"
        );
    }
}
