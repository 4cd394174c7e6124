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

/// The CSV text of `harness simulate` on stdout, after asserting success.
fn simulate_stdout(args: &[&str]) -> Vec<String> {
    let out = harness(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

fn cells(line: &str) -> Vec<f64> {
    line.split(',')
        .map(|c| match c {
            "True" => 1.0,
            "False" => 0.0,
            _ => c.parse().unwrap(),
        })
        .collect()
}

#[test]
fn simulate_input_file_output_variables_and_start_values() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = support::block_fmu(dir.path(), "block");
    // u ramps 0 -> 0.5 over [0, 0.25], steps to 1 at 0.25 (a repeated time) and stays; the
    // Integer input n_in steps 0 -> 2 at 0.25. `"time"` quoted as fmpy writes it.
    let input = dir.path().join("in.csv");
    std::fs::write(
        &input,
        "\"time\",\"u\",\"n_in\"\n0,0,0\n0.25,0.5,0\n0.25,1,2\n1,1,2\n",
    )
    .unwrap();
    let csv = dir.path().join("out.csv");
    let out = harness(&[
        "simulate",
        path(&fmu),
        "--input-file",
        path(&input),
        "--output-variables",
        "n_in",
        "steps",
        "y",
        "u",
        "--start-values",
        "mode",
        "2",
        "y0",
        "-0.5",
        "--start-value",
        "k=3",
        "--output",
        path(&csv),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (header, rows) = support::read_csv(&csv);
    // Recorded in the FMU's order, Real before Integer, whatever the order asked (as fmpy).
    assert_eq!(header, ["time", "u", "y", "steps", "n_in"]);
    // The variable-step FMU gets a step ending at the input event 0.25, and a row there.
    let t: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(
        t,
        [
            "0.0",
            "0.1",
            "0.2",
            "0.25",
            "0.30000000000000004",
            "0.4",
            "0.5",
            "0.6000000000000001",
            "0.7000000000000001",
            "0.8",
            "0.9",
            "1.0"
        ]
    );
    // u as set before the step that ended at the row: interpolated 2 t before the event, the
    // value after the step from the event on. y accumulates u from y0 = -0.5.
    let u: Vec<f64> = rows.iter().map(|r| r[1].parse().unwrap()).collect();
    let y: Vec<f64> = rows.iter().map(|r| r[2].parse().unwrap()).collect();
    let u_set = [0.0, 0.0, 0.2, 0.4, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
    let mut acc = -0.5;
    for k in 0..rows.len() {
        assert!((u[k] - u_set[k]).abs() < 1e-12, "row {k}: u {}", u[k]);
        if k > 0 {
            acc += u_set[k];
        }
        assert!((y[k] - acc).abs() < 1e-12, "row {k}: y {} != {acc}", y[k]);
        assert_eq!(rows[k][3], k.to_string(), "steps, row {k}");
    }
    // The Integer input is held: 0 up to the event, 2 from the step that starts there.
    let n_in: Vec<&str> = rows.iter().map(|r| r[4].as_str()).collect();
    assert_eq!(
        n_in,
        ["0", "0", "0", "0", "2", "2", "2", "2", "2", "2", "2", "2"]
    );
}

#[test]
fn simulate_output_interval_as_fmpy_and_step_size_below_it() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = support::block_fmu(dir.path(), "block");
    let acc = ["--start-value", "mode=accumulate"];
    // The output interval alone is fmpy's: one step per row.
    let mut a = vec!["simulate", path(&fmu), "--output-interval", "0.25"];
    a.extend(acc);
    let lines = simulate_stdout(&a);
    assert_eq!(lines[0], r#""time","y","clock","steps","positive""#);
    let rows: Vec<Vec<f64>> = lines[1..].iter().map(|l| cells(l)).collect();
    assert_eq!(rows.len(), 5);
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r[0], 0.25 * k as f64);
        assert_eq!(r[3], k as f64, "one step per row");
    }
    // With a step size below it: two steps per row, rows at the output points only.
    let mut a = vec![
        "simulate",
        path(&fmu),
        "--output-interval",
        "0.2",
        "--step-size",
        "0.1",
    ];
    a.extend(acc);
    let lines = simulate_stdout(&a);
    let t: Vec<&str> = lines[1..]
        .iter()
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(t, ["0.0", "0.2", "0.4", "0.6000000000000001", "0.8", "1.0"]);
    for (k, l) in lines[1..].iter().enumerate() {
        let r = cells(l);
        assert_eq!(r[3], (2 * k) as f64, "two steps per row: {l}");
        assert_eq!(r[1], (2 * k) as f64, "y accumulates u = 1 per step: {l}");
    }
    // A stop time off the output grid: the variable-step FMU ends with a shorter step and a row.
    let mut a = vec![
        "simulate",
        path(&fmu),
        "--output-interval",
        "0.2",
        "--step-size",
        "0.1",
        "--stop-time",
        "0.5",
    ];
    a.extend(acc);
    let lines = simulate_stdout(&a);
    let t: Vec<&str> = lines[1..]
        .iter()
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(t, ["0.0", "0.2", "0.4", "0.5"]);
}

#[test]
fn simulate_configuration_errors_write_no_csv() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fmu = support::block_fmu(d, "block");
    let file = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let unknown = file("unknown.csv", "time,u,nope\n0,1,2\n");
    let output = file("output.csv", "time,y\n0,1\n");
    let half = file("half.csv", "time,n_in\n0,0\n1,0.5\n");
    let word = file("word.csv", "time,u\n0,one\n");
    let late = file("late.csv", "t,u\n0,1\n");
    let absent = d.join("absent.csv");
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--start-value", "nope=1"],
            vec!["Block.nope", "no such variable"],
        ),
        (
            vec!["--start-values", "mode", "integrate"],
            vec!["Block.mode", "\"integrate\" is not an item"],
        ),
        (
            vec!["--start-values", "mode"],
            vec![
                "--start-values takes NAME VALUE pairs",
                "\"mode\" has no value",
            ],
        ),
        (
            vec!["--start-value", "u=1", "--start-values", "u", "2"],
            vec!["start value of u", "both --start-value and --start-values"],
        ),
        (
            vec!["--output-variables", "y", "nope"],
            vec!["Block.nope", "no such variable to record"],
        ),
        (
            vec!["--output-variables", "label"],
            vec!["Block.label", "String"],
        ),
        (
            vec!["--output-interval", "0.15", "--step-size", "0.1"],
            vec!["output interval 0.15 s is not a whole multiple of the step size 0.1 s"],
        ),
        (vec!["--step-size", "0"], vec!["step size 0 s must be > 0"]),
        (
            vec!["--input-file", path(&absent)],
            vec!["absent.csv", "cannot read the input file"],
        ),
        (
            vec!["--input-file", path(&unknown)],
            vec![
                "unknown.csv",
                "column \"nope\"",
                "Block has no variable \"nope\"",
            ],
        ),
        (
            vec!["--input-file", path(&output)],
            vec![
                "output.csv",
                "column \"y\"",
                "only inputs and tunable variables",
            ],
        ),
        (
            vec!["--input-file", path(&half)],
            vec!["half.csv line 3, column \"n_in\"", "0.5", "whole number"],
        ),
        (
            vec!["--input-file", path(&word)],
            vec!["word.csv line 2, column \"u\"", "\"one\" is not a number"],
        ),
        (
            vec!["--input-file", path(&late)],
            vec!["late.csv", "the first column is \"t\", expected \"time\""],
        ),
    ];
    for (args, needles) in &cases {
        let csv = d.join("never.csv");
        let mut a = vec!["simulate", path(&fmu), "--output", path(&csv)];
        a.extend(args);
        assert_error(&harness(&a), needles);
        assert!(!csv.exists(), "{args:?} wrote {}", csv.display());
        // Nor a header on stdout.
        let mut a = vec!["simulate", path(&fmu)];
        a.extend(args);
        let out = harness(&a);
        assert!(out.stdout.is_empty(), "{args:?}: {:?}", out.stdout);
    }
    // A failure after the first row still writes the rows before it.
    let csv = d.join("partial.csv");
    let out = harness(&[
        "simulate",
        path(&fmu),
        "--start-value",
        "fail_at=0",
        "--output",
        path(&csv),
    ]);
    assert_error(
        &out,
        &["fmi2DoStep failed at t = 0 s", "1 rows before the failure"],
    );
    assert_eq!(support::read_csv(&csv).1.len(), 1);
}

#[test]
fn fmu_dir_belongs_to_the_commands_that_use_it() {
    let dir = tempfile::tempdir().unwrap();
    let empty = path(dir.path());
    let out = harness(&["--fmu-dir", empty, "study", "--json"]);
    assert_error(&out, &["--fmu-dir before a command", "after the command"]);
    let fmu = support::block_fmu(dir.path(), "block");
    let out = harness(&["simulate", path(&fmu), "--fmu-dir", empty]);
    assert_eq!(out.status.code(), Some(2), "clap's usage error");
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("unexpected argument '--fmu-dir'"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for cmd in [
        vec!["sweep", "--runs", "1", "--fmu-dir", empty],
        vec!["bench", "--repeat", "1", "--fmu-dir", empty],
    ] {
        assert_error(&harness(&cmd), &["QuadController.fmu", "cannot open"]);
    }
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
    assert_error(&out, &["--scenario 3: the paper has scenarios 1 and 2"]);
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
    // Input events off the output grid (a repeated time, a change of the Integer input), a
    // ramp, and times before the first and after the last row.
    let input = dir.path().join("in.csv");
    std::fs::write(
        &input,
        "\"time\",\"u\",\"n_in\"\n0.05,0,0\n0.33,0.7,0\n0.33,-1,4\n0.61,2,4\n0.8,3,7\n",
    )
    .unwrap();
    let fmpy_style = [
        "--input-file",
        path(&input),
        "--output-variables",
        "n_in",
        "y",
        "u",
        "steps",
        "--start-values",
        "mode",
        "2",
        "y0",
        "-0.5",
    ];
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
        (
            vec!["--stop-time", "0.5", "--output-interval", "0.05"],
            vec!["--stop-time", "0.5", "--output-interval", "0.05"],
        ),
        (fmpy_style.to_vec(), fmpy_style.to_vec()),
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

#[test]
fn step_counts_beyond_the_limit_are_refused_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fmu = support::block_fmu(d, "block");
    let t0 = std::time::Instant::now();
    for (stop, step) in [
        ("1e12", "0.1"),
        ("1e300", "0.1"),
        ("1", "1e-300"),
        ("1e7", "1"),
    ] {
        let out = harness(&[
            "simulate",
            path(&fmu),
            "--stop-time",
            stop,
            "--step-size",
            step,
        ]);
        assert_error(
            &out,
            &["communication steps", "more than the limit of 1000000"],
        );

        let toml = format!(
            "stop = {stop}\nstep = {step}\n[[fmu]]\nname = \"gain\"\npath = \"block.fmu\"\n"
        );
        let sys = d.join("big.toml");
        std::fs::write(&sys, toml).unwrap();
        let out = harness(&["run", path(&sys)]);
        assert_error(
            &out,
            &["communication steps", "more than the limit of 1000000"],
        );
    }
    assert!(t0.elapsed() < std::time::Duration::from_secs(20));
    // At the limit's side: a long stop time with fmpy's automatic interval stays bounded.
    let out = harness(&["simulate", path(&fmu), "--stop-time", "1e300"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn info_cuts_long_cells() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let long = "n".repeat(70_000);
    let text = "s".repeat(100_000);
    let xml = support::block_xml("Block")
        .replace(r#"name="k""#, &format!(r#"name="{long}""#))
        .replace(
            r#"<String start="block"/>"#,
            &format!(r#"<String start="{text}"/>"#),
        )
        .replace(
            r#"name="u" valueReference="0""#,
            &format!(r#"name="u" description="{text}" valueReference="0""#),
        );
    let fmu = support::fmu_from(d, "long", &xml, Some("binaries/linux64/Block.so"), &[]);
    let out = harness(&["info", path(&fmu)]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let s = String::from_utf8(out.stdout).unwrap();
    let longest = s.lines().map(|l| l.chars().count()).max().unwrap();
    assert!(longest < 2000, "a line of {longest} characters");
    assert!(s.contains(&format!("{}...", "n".repeat(61))), "{s}");
}
