//! The log cap: an FMU logging 1 MB per step keeps the host's memory bounded (peak RSS, VmHWM of
//! /proc/self/status, read around an in-process run in this test's own process), the dropped
//! records are counted, and every record is in the log file; the same through --isolate.

#[path = "support/hostile.rs"]
mod hostile;

use std::time::Duration;

use fmi2_import::fmu::{LogFile, LogOptions};
use fmi2_import::isolate::{AnyFmu, IsolateOptions};
use fmi2_import::master::Recording;
use fmi2_import::simulate::{SimulateOptions, simulate_with};

/// Peak resident memory of this process (kB).
fn vm_hwm_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("VmHWM:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

const STEPS: u64 = 200;
const MB: u64 = 1_000_000;

#[test]
fn a_megabyte_per_step_stays_out_of_memory() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fmu = hostile::hostile_fmu(d, "chatty", "-DLOG_BYTES=1000000");
    let isolate = IsolateOptions {
        program: env!("CARGO_BIN_EXE_harness").into(),
        args: vec!["fmu-server".into()],
        timeout: Duration::from_secs(30),
    };
    let opts = SimulateOptions {
        stop: Some(STEPS as f64 * 0.1),
        step: Some(0.1),
        ..SimulateOptions::default()
    };
    for iso in [None, Some(&isolate)] {
        let log_path = d.join(format!("run{}.log", iso.is_some()));
        let file = LogFile::new(&log_path);
        let rec = Recording {
            log: LogOptions {
                keep_records: 5,
                file: Some(file.clone()),
                ..LogOptions::default()
            },
            ..Recording::default()
        };
        let before = vm_hwm_kb();
        let f = AnyFmu::open(&fmu, iso).unwrap();
        let sim = simulate_with(&f, &opts, None, &rec).unwrap();
        let grown = vm_hwm_kb().saturating_sub(before);
        assert_eq!(sim.table.rows.len() as u64, STEPS + 1);
        assert_eq!(sim.log.total, STEPS);
        assert_eq!(sim.log.kept, 5);
        assert_eq!(sim.log.dropped, STEPS - 5);
        // 200 MB logged; kept: 5 records of 1 MB, plus the buffers of one message in flight.
        assert!(
            grown < 40_000,
            "peak RSS grew by {grown} kB (isolated: {})",
            iso.is_some()
        );
        assert_eq!(file.finish().unwrap(), STEPS);
        let len = std::fs::metadata(&log_path).unwrap().len();
        let line = "[fmi2OK] Block [logAll]: ".len() as u64 + MB + 1;
        assert_eq!(len, STEPS * line);
        std::fs::remove_file(&log_path).unwrap();
    }
}
