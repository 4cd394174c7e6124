//! `harness info` on crafted FMUs as loading sees them: the importer's warnings printed by
//! `main` (and silenced by --quiet), a description that breaks FMI 2.0 and a path that is not a
//! file refused in one line without waiting.

#[path = "../import/tests/support/mod.rs"]
mod support;

use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn harness(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_harness"))
        .args(args)
        .env("FMI2_IMPORT_CACHE", "off")
        .output()
        .expect("run the harness binary")
}

#[test]
fn info_prints_the_importers_warnings() {
    let dir = tempfile::tempdir().unwrap();
    let xml = support::xml("D").replace(
        r#"guid="{dahlquist-1}""#,
        r#"guid="{dahlquist-1}" generationDateAndTime="yesterday""#,
    );
    let fmu = support::fmu(dir.path(), "D", "D", &xml, &[]);
    let p = fmu.to_str().unwrap();
    let out = harness(&["info", p]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert_eq!(
        stderr.trim_end(),
        format!(
            "harness: warning: {p}: modelDescription.xml: fmiModelDescription: generationDateAndTime 'yesterday' is not an xs:dateTime (e.g. 2024-05-01T12:00:00Z)"
        )
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("Model Name         D"));
    let quiet = harness(&["info", p, "--quiet"]);
    assert!(quiet.status.success());
    assert!(
        quiet.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&quiet.stderr)
    );
}

#[test]
fn info_refuses_a_broken_description_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let xml = support::xml("D").replace(r#"name="k""#, r#"name="x""#);
    let fmu = support::fmu(dir.path(), "D", "D", &xml, &[]);
    let out = harness(&["info", fmu.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains(
            "modelDescription.xml breaks FMI 2.0: ScalarVariable 'x': name is not unique"
        ),
        "{stderr}"
    );
    assert!(out.stdout.is_empty());
}

#[test]
fn info_on_a_fifo_or_a_directory_returns_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.fmu");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    for (p, what) in [
        (fifo.to_str().unwrap(), "a FIFO (named pipe)"),
        (dir.path().to_str().unwrap(), "a directory"),
    ] {
        let t0 = Instant::now();
        let mut child = Command::new(env!("CARGO_BIN_EXE_harness"))
            .args(["info", p])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // A harness that waits on the FIFO is killed after 5 s and fails the test.
        loop {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            if t0.elapsed() > Duration::from_secs(5) {
                let _ = child.kill();
                panic!("harness info {p} still running after 5 s");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert_eq!(
            stderr.trim_end(),
            format!("harness: error: {p}: not an FMU file: it is {what}")
        );
    }
}
