//! `harness sweep` as a user drives it (docs/sweeps.md): SIGINT keeps every finished run in the
//! CSV and exits 130, `--resume` completes the sweep without running any pair twice, the result
//! is the uninterrupted sweep's, a CSV of another sweep is refused in one line, and a bad
//! definition is one line naming the key at fault.
//!
//! The FMUs are packaged first when missing or stale (as tests/study.rs does).

use std::collections::{BTreeSet, HashSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

fn fmu_dir() -> PathBuf {
    static LOCK: Mutex<()> = Mutex::new(());
    let _guard = LOCK
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let root = harness::package::workspace_root();
    if harness::package::is_stale(&root).unwrap() {
        harness::package::package(&harness::package::PackageOptions::new(root.clone()))
            .unwrap_or_else(|e| panic!("packaging the FMUs: {e}"));
    }
    harness::package::fmu_dir(&root)
}

fn harness() -> Command {
    Command::new(env!("CARGO_BIN_EXE_harness"))
}

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 temp path")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The header and the data lines of a CSV, as text.
fn lines(p: &Path) -> (String, Vec<String>) {
    let text = std::fs::read_to_string(p).unwrap();
    assert!(text.ends_with('\n'), "a torn last line in {}", p.display());
    let mut it = text.lines().map(String::from);
    let head = it.next().expect("a header");
    (head, it.collect())
}

fn pair(line: &str) -> (usize, String) {
    let mut f = line.split(',');
    let run = f.next().unwrap().parse().unwrap();
    (run, f.next().unwrap().to_string())
}

/// The fields that do not depend on the machine: all but the step times and the wall time.
fn deterministic(head: &str, line: &str) -> Vec<String> {
    let names: Vec<&str> = head.split(',').collect();
    let volatile = ["step_us_p50", "step_us_p99", "step_us_max", "wall_time"];
    // The sweep's own rows hold no quoted field (no error), so a split is exact here.
    line.split(',')
        .zip(&names)
        .filter(|(_, n)| !volatile.contains(n))
        .map(|(v, _)| v.to_string())
        .collect()
}

const RUNS: usize = 30;
const CONTROLLERS: [&str; 2] = ["pid", "lqr"];

fn sweep_args(fmus: &Path, out: &Path, workers: usize) -> Vec<String> {
    [
        "sweep",
        "--quiet",
        "--fmu-dir",
        s(fmus),
        "--runs",
        &RUNS.to_string(),
        "--controllers",
        &CONTROLLERS.join(","),
        "--stop-time",
        "1",
        "--workers",
        &workers.to_string(),
        "--out",
        s(out),
    ]
    .iter()
    .map(|a| a.to_string())
    .collect()
}

#[test]
fn sigint_keeps_the_finished_runs_and_resume_completes_without_repeating() {
    let fmus = fmu_dir();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep.csv");
    let total = RUNS * CONTROLLERS.len();

    let mut child = harness()
        .args(sweep_args(&fmus, &out, 2))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start harness sweep");
    // Wait for a few finished runs in the CSV, then Ctrl-C.
    let started = Instant::now();
    loop {
        let rows = std::fs::read_to_string(&out).map_or(0, |t| t.lines().count().saturating_sub(1));
        if rows >= 3 {
            break;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the sweep ended ({status}) before it was interrupted");
        }
        assert!(
            started.elapsed() < Duration::from_secs(600),
            "no run finished in 600 s"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(kill.success());
    let interrupted = child.wait_with_output().unwrap();
    let err = stderr(&interrupted);
    assert_eq!(interrupted.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted: "), "{err}");
    assert!(err.contains("--resume"), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    let (head, first) = lines(&out);
    let n = first.len();
    assert!(n >= 3 && n < total, "{n} rows after the interrupt");
    assert!(
        err.contains(&format!("{n} of {total} runs are in")),
        "{err}"
    );
    let pairs: HashSet<_> = first.iter().map(|l| pair(l)).collect();
    assert_eq!(pairs.len(), n, "a pair twice in the interrupted CSV");
    for l in &first {
        assert_eq!(l.split(',').count(), head.split(',').count(), "{l}");
    }

    let resumed = harness()
        .args(sweep_args(&fmus, &out, 1))
        .arg("--resume")
        .output()
        .unwrap();
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let (head2, all) = lines(&out);
    assert_eq!(head2, head);
    assert_eq!(all.len(), total);
    // Every pair exactly once, in run then controller order.
    let want: Vec<(usize, String)> = (0..RUNS)
        .flat_map(|r| CONTROLLERS.iter().map(move |c| (r, c.to_string())))
        .collect();
    assert_eq!(all.iter().map(|l| pair(l)).collect::<Vec<_>>(), want);
    // The rows of the interrupted sweep are kept verbatim (their wall times among them): none
    // was run again.
    let kept: BTreeSet<&String> = all.iter().collect();
    for l in &first {
        assert!(
            kept.contains(l),
            "a row of the interrupted sweep changed: {l}"
        );
    }

    // The same as an uninterrupted sweep (a prefix of it, on one worker where the interrupted
    // part ran on two).
    let fresh = dir.path().join("fresh.csv");
    let mut args = sweep_args(&fmus, &fresh, 1);
    let i = args.iter().position(|a| a == "--runs").unwrap();
    args[i + 1] = "4".into();
    let o = harness().args(&args).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, rows) = lines(&fresh);
    assert_eq!(rows.len(), 4 * CONTROLLERS.len());
    for (a, b) in rows.iter().zip(&all) {
        assert_eq!(deterministic(&head, a), deterministic(&head, b));
    }
}

#[test]
fn resume_refuses_a_csv_of_another_sweep() {
    let fmus = fmu_dir();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("one.csv");
    // The sweep's options, with `over` in place of the values of the same options.
    let args = |over: &[(&str, &str)]| -> Vec<String> {
        let mut a: Vec<String> = [
            "sweep",
            "--quiet",
            "--fmu-dir",
            s(&fmus),
            "--runs",
            "1",
            "--controllers",
            "pid",
            "--stop-time",
            "0.1",
            "--out",
            s(&out),
        ]
        .iter()
        .map(|x| x.to_string())
        .collect();
        for (k, v) in over {
            match a.iter().position(|x| x == k) {
                Some(i) => a[i + 1] = v.to_string(),
                None => a.extend([k.to_string(), v.to_string()]),
            }
        }
        a
    };
    let o = harness().args(args(&[])).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let before = std::fs::read_to_string(&out).unwrap();
    for (extra, needle) in [
        (
            ("--seed", "2"),
            "line 2: run 0 has wind_seed = `1601554128`, this sweep draws `1608786696` (another seed or definition?)",
        ),
        (
            ("--tuning", "paper"),
            "line 2: tuning `default`, this sweep's is `paper`",
        ),
        (
            ("--controllers", "lqr"),
            "line 2: controller `pid` is not one of this sweep's (lqr)",
        ),
    ] {
        let o = harness()
            .args(args(&[extra]))
            .arg("--resume")
            .output()
            .unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with("harness: error: "), "{err}");
        assert!(err.contains(s(&out)) && err.contains(needle), "{err}");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), before);
    }
    // A torn last line (a kill in the middle of a write) is dropped, and its run is run again.
    std::fs::write(&out, format!("{before}1,pid,def")).unwrap();
    let o = harness()
        .args(args(&[("--runs", "2")]))
        .arg("--resume")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, rows) = lines(&out);
    assert_eq!(
        rows.iter().map(|l| pair(l)).collect::<Vec<_>>(),
        [(0, "pid".to_string()), (1, "pid".to_string())]
    );
    assert_eq!(before.lines().nth(1), Some(rows[0].as_str()));
}

#[test]
fn bad_definitions_and_options_are_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let default = std::fs::read_to_string(
        harness::package::workspace_root().join("harness/sweeps/default.toml"),
    )
    .unwrap();
    let cases = [
        (
            default.replace("direction = [0.0, 360.0]", "dir = [0.0, 360.0]"),
            "bad.toml: wind.gust.dir: unknown key (expected one of speed, direction)",
        ),
        (
            default.replace("intensity = [0.25, 1.5]", "intensity = [-1.0, 1.5]"),
            "bad.toml: wind.dryden.intensity: [-1.0, 1.5] must satisfy 0.0 <= low <= high, both finite",
        ),
        (
            default.replace("\"se3\"]", "\"se4\"]"),
            "bad.toml: controllers: unknown controller `se4` (expected one of mpc, mpc_dob, pid, lqr, se3)",
        ),
    ];
    for (text, want) in cases {
        let p = dir.path().join("bad.toml");
        std::fs::write(&p, text).unwrap();
        let o = harness()
            .args(["sweep", "--list-conditions", "--definition", s(&p)])
            .output()
            .unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            err.starts_with("harness: error: ") && err.trim_end().ends_with(want),
            "{err}"
        );
    }
    let o = harness()
        .args(["sweep", "--list-conditions", "--controllers", "pid,PID"])
        .output()
        .unwrap();
    assert_eq!(
        stderr(&o).trim_end(),
        "harness: error: --controllers: unknown controller `PID` (expected one of mpc, mpc_dob, pid, lqr, se3)"
    );
    // The conditions of run i do not depend on --runs.
    let list = |runs: &str| {
        let o = harness()
            .args(["sweep", "--list-conditions", "--runs", runs])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        String::from_utf8(o.stdout).unwrap()
    };
    let (short, long) = (list("5"), list("50"));
    assert_eq!(short.lines().count(), 5);
    assert_eq!(long.lines().count(), 50);
    assert!(long.starts_with(&short));
}
