//! The study through the FMUs (`harness study --json`) reproduces the in-process study
//! (`closed_loop --json` of quad-controller) on iae, rmse, max_err (to 1e-9) and violations
//! (exactly), for every scenario and controller, in both tunings, with the same JSON fields in
//! the same order.
//!
//! Release only (each tuning runs 8 closed loops twice): `cargo test --release -p harness --test
//! study`. The harness packages the FMUs first when they are older than their sources, so both
//! sides run the same code; the test checks that no source changed while it ran.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn root() -> PathBuf {
    harness::package::workspace_root()
}

fn json_lines(stdout: &[u8], what: &str) -> Vec<serde_json::Map<String, Value>> {
    let text = String::from_utf8_lossy(stdout);
    let lines: Vec<_> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| match serde_json::from_str::<Value>(l) {
            Ok(Value::Object(m)) => m,
            other => panic!("{what}: not a JSON object line: {l} ({other:?})"),
        })
        .collect();
    assert_eq!(
        lines.len(),
        8,
        "{what}: 2 scenarios x 4 controllers expected:\n{text}"
    );
    lines
}

/// The keys of each flat JSON line in the order they are written (a quoted string followed by
/// a colon; the values here hold no quotes or colons of their own).
fn keys_in_text_order(stdout: &[u8]) -> Vec<Vec<String>> {
    String::from_utf8_lossy(stdout)
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let parts: Vec<&str> = l.split('"').collect();
            (1..parts.len())
                .step_by(2)
                .filter(|&i| {
                    parts
                        .get(i + 1)
                        .is_some_and(|n| n.trim_start().starts_with(':'))
                })
                .map(|i| parts[i].to_string())
                .collect()
        })
        .collect()
}

fn run(cmd: &mut Command, what: &str) -> Vec<u8> {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot run: {e}"));
    assert!(
        out.status.success(),
        "{what} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

fn close(a: &Value, b: &Value, tol: f64) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => (x - y).abs() <= tol,
        _ => false,
    }
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "release only: cargo test --release -p harness --test study"
)]
fn study_through_the_fmus_equals_the_in_process_study() {
    let root = root();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut failures = Vec::new();
    for tuning in ["default", "paper"] {
        let ours = run(
            Command::new(env!("CARGO_BIN_EXE_harness"))
                .current_dir(&root)
                .args(["study", "--json", "--quiet", "--tuning", tuning]),
            "harness study --json",
        );
        let theirs = run(
            Command::new(&cargo).current_dir(&root).args([
                "run",
                "--release",
                "-q",
                "-p",
                "quad-controller",
                "--example",
                "closed_loop",
                "--",
                "--json",
                "--tuning",
                tuning,
            ]),
            "closed_loop --json",
        );
        assert_eq!(
            keys_in_text_order(&ours),
            keys_in_text_order(&theirs),
            "the JSON fields (and their order) differ"
        );
        let a = json_lines(&ours, "harness");
        let b = json_lines(&theirs, "closed_loop");
        for (x, y) in a.iter().zip(&b) {
            let id = format!("scenario {} {} ({tuning})", y["scenario"], y["controller"]);
            for k in ["scenario", "controller", "tuning"] {
                assert_eq!(x[k], y[k], "{id}: runs in a different order");
            }
            for k in ["iae", "rmse", "max_err"] {
                if !close(&x[k], &y[k], 1e-9) {
                    failures.push(format!(
                        "{id}: {k} {} (FMUs) vs {} (in-process)",
                        x[k], y[k]
                    ));
                }
            }
            if x["violations"] != y["violations"] {
                failures.push(format!(
                    "{id}: violations {} (FMUs) vs {} (in-process)",
                    x["violations"], y["violations"]
                ));
            }
        }
    }
    assert!(
        !harness::package::is_stale(Path::new(&root)).unwrap(),
        "the FMU sources changed while the test ran: rerun it"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
