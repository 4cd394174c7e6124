//! The study through the FMUs (`harness study --json`) reproduces the in-process study
//! (`closed_loop --json` of quad-sim) on iae, rmse, max_err (to 1e-9) and violations
//! (exactly), for every scenario and controller, in both tunings, with the same JSON fields in
//! the same order.
//!
//! Release only (each tuning runs 8 closed loops twice): `cargo test --release -p harness --test
//! study`. The harness packages the FMUs first when they are older than their sources, so both
//! sides run the same code; the test checks that no source changed while it ran.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

use serde_json::Value;

fn root() -> PathBuf {
    harness::package::workspace_root()
}

/// Packages the FMUs when missing or stale, once at a time (tests run in parallel).
fn fmu_dir() -> PathBuf {
    static LOCK: Mutex<()> = Mutex::new(());
    let _guard = LOCK
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let root = root();
    if harness::package::is_stale(&root).unwrap() {
        harness::package::package(&harness::package::PackageOptions::new(root.clone()))
            .unwrap_or_else(|e| panic!("packaging the FMUs: {e}"));
    }
    harness::package::fmu_dir(&root)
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
    let controllers = harness::study::CONTROLLERS.len();
    assert_eq!(
        lines.len(),
        2 * controllers,
        "{what}: 2 scenarios x {controllers} controllers expected:\n{text}"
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

/// Equal to `tol`, relative to the size of the figure once it exceeds 1: the paper tuning's
/// runs diverge (IAE ~20), and a last-bit difference between the cdylib and the example binary
/// (the same code, compiled and inlined in two crates) grows chaotically there.
fn close(a: &Value, b: &Value, tol: f64) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => (x - y).abs() <= tol * x.abs().max(y.abs()).max(1.0),
        _ => false,
    }
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "release only: cargo test --release -p harness --test study"
)]
fn study_through_the_fmus_equals_the_in_process_study() {
    fmu_dir();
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
                "quad-sim",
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

/// The committed study of the default tuning (tests/data/study_default.jsonl, recorded before the
/// crates were split by role): every figure but the wall-clock step times, bit for bit. A change
/// of behaviour must show here and be recorded on purpose (`UPDATE_GOLDEN=1`).
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "release only: cargo test --release -p harness --test study"
)]
fn default_study_is_bitwise_the_recorded_one() {
    fmu_dir();
    let out = run(
        Command::new(env!("CARGO_BIN_EXE_harness"))
            .current_dir(root())
            .args(["study", "--json", "--quiet", "--tuning", "default"]),
        "harness study --json",
    );
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/study_default.jsonl");
    let strip = |m: &serde_json::Map<String, Value>| -> String {
        let mut m = m.clone();
        m.retain(|k, _| !k.starts_with("step_us"));
        serde_json::to_string(&m).expect("a JSON object")
    };
    let now: Vec<String> = json_lines(&out, "harness").iter().map(strip).collect();
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::write(&golden, now.join("\n") + "\n").expect("write the golden file");
        return;
    }
    let text = std::fs::read_to_string(&golden).expect("the golden file");
    let recorded: Vec<String> = text
        .lines()
        .map(|l| match serde_json::from_str::<Value>(l) {
            Ok(Value::Object(m)) => strip(&m),
            other => panic!("golden file: not a JSON object line: {l} ({other:?})"),
        })
        .collect();
    // serde_json prints each float in its shortest round-trip form: equal text is equal bits.
    for (a, b) in now.iter().zip(&recorded) {
        assert_eq!(a, b, "the study changed");
    }
    assert_eq!(now.len(), recorded.len());
}

/// The study's list of controllers is the controller FMU's `controller` enumeration, in order.
#[test]
fn the_study_knows_every_controller_of_the_fmu() {
    let fmu = fmi2_import::Fmu::open(&fmu_dir().join("QuadController.fmu")).expect("open");
    let md = fmu.model_description();
    let items: Vec<&str> = md
        .type_definitions
        .iter()
        .find(|t| t.name == "ControllerKind")
        .and_then(|t| match &t.kind {
            model_description::SimpleTypeKind::Enumeration { items, .. } => Some(items),
            _ => None,
        })
        .expect("the ControllerKind enumeration")
        .iter()
        .map(|i| i.name.as_str())
        .collect();
    assert_eq!(items, harness::study::CONTROLLERS);
}

/// The modelDescription of tests/c/crafted_plant.c: the Quadcopter variables the study uses.
fn crafted_plant_xml() -> String {
    let names = [
        "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
    ];
    let mut vars = String::new();
    for (i, n) in names.iter().enumerate() {
        vars += &format!(
            "<ScalarVariable name=\"{n}\" valueReference=\"{i}\" causality=\"output\" variability=\"discrete\" initial=\"calculated\"><Real/></ScalarVariable>\n"
        );
    }
    for (i, n) in names.iter().enumerate() {
        let start = if *n == "z" { 5 } else { 0 };
        vars += &format!(
            "<ScalarVariable name=\"{n}0\" valueReference=\"{}\" causality=\"parameter\" variability=\"fixed\"><Real start=\"{start}\"/></ScalarVariable>\n",
            12 + i
        );
    }
    for (i, n) in ["T", "tau_phi", "tau_theta", "tau_psi"].iter().enumerate() {
        vars += &format!(
            "<ScalarVariable name=\"{n}\" valueReference=\"{}\" causality=\"input\" variability=\"continuous\"><Real start=\"0\"/></ScalarVariable>\n",
            24 + i
        );
    }
    vars += "<ScalarVariable name=\"wind_model\" valueReference=\"0\" causality=\"parameter\" variability=\"fixed\"><Enumeration declaredType=\"WindModelKind\" start=\"1\"/></ScalarVariable>\n";
    vars += "<ScalarVariable name=\"fail_step\" valueReference=\"1\" causality=\"parameter\" variability=\"fixed\"><Integer start=\"0\"/></ScalarVariable>\n";
    let outputs: String = (1..=12)
        .map(|i| format!("<Unknown index=\"{i}\"/>"))
        .collect();
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Quadcopter" guid="{{crafted-plant-1}}">
  <CoSimulation modelIdentifier="Quadcopter" canHandleVariableCommunicationStepSize="true"/>
  <TypeDefinitions>
    <SimpleType name="WindModelKind"><Enumeration><Item name="none" value="1"/><Item name="constant" value="2"/><Item name="gust" value="3"/><Item name="dryden" value="4"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <ModelVariables>
{vars}  </ModelVariables>
  <ModelStructure><Outputs>{outputs}</Outputs><InitialUnknowns>{outputs}</InitialUnknowns></ModelStructure>
</fmiModelDescription>
"#
    )
}

/// A plant that returns fmi2Error at its 50th step: the study's JSON line says `error` and
/// names the plant, the exit code is non-zero, and the 49 rows recorded before the failing step
/// are kept in the run's CSV, with the row of that step (its measurement and command).
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "release only: cargo test --release -p harness --test study"
)]
fn a_failing_plant_is_an_error_and_its_rows_are_kept() {
    let fmus = fmu_dir();
    let dir = tempfile::tempdir().unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/crafted_plant.c");
    let so = dir.path().join("Quadcopter.so");
    let cc = Command::new("cc")
        .args(["-shared", "-fPIC", "-O1", "-o"])
        .arg(&so)
        .arg(&src)
        .output()
        .expect("run cc");
    assert!(
        cc.status.success(),
        "{}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let fmu_dir = dir.path().join("fmus");
    std::fs::create_dir_all(&fmu_dir).unwrap();
    std::fs::copy(
        fmus.join("QuadController.fmu"),
        fmu_dir.join("QuadController.fmu"),
    )
    .unwrap();
    {
        use std::io::Write;
        let f = std::fs::File::create(fmu_dir.join("Quadcopter.fmu")).unwrap();
        let mut zip = zip::ZipWriter::new(f);
        let o = zip::write::SimpleFileOptions::default();
        zip.start_file("modelDescription.xml", o).unwrap();
        zip.write_all(crafted_plant_xml().as_bytes()).unwrap();
        zip.start_file("binaries/linux64/Quadcopter.so", o).unwrap();
        zip.write_all(&std::fs::read(&so).unwrap()).unwrap();
        zip.finish().unwrap();
    }
    let out = dir.path().join("out");
    let run = Command::new(env!("CARGO_BIN_EXE_harness"))
        .args([
            "study",
            "--quiet",
            "--json",
            "--scenario",
            "1",
            "--controller",
            "lqr",
        ])
        .args(["--set", "plant.fail_step=50", "--fmu-dir"])
        .arg(&fmu_dir)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run the harness");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stdout}\n{stderr}");
    let line: Value = serde_json::from_str(stdout.trim()).expect("one JSON line");
    let status = line["status"].as_str().unwrap();
    assert!(
        status.starts_with("error: ") && status.contains("plant"),
        "{status}"
    );
    assert!(
        status.contains("fmi2DoStep") && status.contains("0.49"),
        "{status}"
    );
    assert!(line["iae"].is_null(), "an error has no metrics: {line}");
    assert!(
        stderr.contains("error") && stderr.contains("plant"),
        "{stderr}"
    );
    let csv = std::fs::read_to_string(out.join("paper_1_lqr_default.csv")).expect("the CSV");
    // The header, the 49 steps before the failure, and the failing step's row.
    assert_eq!(
        csv.lines().count(),
        1 + 49 + 1,
        "{}",
        &csv[..csv.len().min(400)]
    );
}

fn harness_cmd(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_harness"))
        .args(args)
        .arg("--quiet")
        .output()
        .expect("run the harness binary")
}

/// The real FMUs in a TOML system: a step that is not a multiple of the controller's sample
/// period is refused with a one-line error naming the FMU, the call and the time.
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "release only: cargo test --release -p harness --test study"
)]
fn real_fmus_in_a_toml_system_and_a_refused_step() {
    let fmus = fmu_dir();
    let dir = tempfile::tempdir().unwrap();
    let system = |step: f64| {
        let p = dir.path().join(format!("quad_{step}.toml"));
        std::fs::write(
            &p,
            format!(
                "stop = 0.1\nstep = {step}\nconnect_by_name = true\n\
                 bindings = [\"controller.x_ref -> plant.x0\"]\n\
                 [[fmu]]\nname = \"controller\"\npath = \"{}\"\nparameters = {{ controller = \"lqr\" }}\n\
                 [[fmu]]\nname = \"plant\"\npath = \"{}\"\nparameters = {{ wind_model = \"gust\" }}\n",
                fmus.join("QuadController.fmu").display(),
                fmus.join("Quadcopter.fmu").display()
            ),
        )
        .unwrap();
        p
    };
    let out = harness_cmd(&["run", system(0.015).to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("controller: QuadController: fmi2DoStep failed at t = 0 s with fmi2Error"),
        "{stderr}"
    );
    assert!(stderr.contains("sample_period"), "{stderr}");

    let csv = dir.path().join("ok.csv");
    let out = harness_cmd(&[
        "run",
        system(0.02).to_str().unwrap(),
        "--output",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for c in [
        "\"time\"",
        "\"T\"",
        "\"x\"",
        "\"x_ref\"",
        "\"att_status\"",
        "\"T_applied\"",
    ] {
        assert!(header.contains(&c), "{c} missing from {header:?}");
    }
    let times: Vec<&str> = lines.map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(times, ["0.0", "0.02", "0.04", "0.06", "0.08"]);
}

/// `harness simulate` and `fmpy simulate` on the packaged FMUs: the same CSV, except the
/// controller's wall-clock columns.
#[test]
#[ignore = "needs fmpy in .venv (scripts/test creates it) and a release build: cargo test --release -p harness --test study -- --ignored"]
fn simulate_real_fmus_like_fmpy() {
    let python = root().join(".venv/bin/python");
    assert!(
        python.is_file(),
        "{} missing: run scripts/test",
        python.display()
    );
    let fmus = fmu_dir();
    let dir = tempfile::tempdir().unwrap();
    for (fmu, ours_args, py_args) in [
        (
            "Quadcopter.fmu",
            vec!["--start-value", "wind_model=3"],
            vec!["--start-values", "wind_model", "3"],
        ),
        (
            "QuadController.fmu",
            vec!["--stop-time", "0.3", "--start-value", "controller=3"],
            vec!["--stop-time", "0.3", "--start-values", "controller", "3"],
        ),
    ] {
        let path = fmus.join(fmu);
        let ours = dir.path().join("ours.csv");
        let theirs = dir.path().join("theirs.csv");
        let mut a = vec![
            "simulate",
            path.to_str().unwrap(),
            "--output",
            ours.to_str().unwrap(),
        ];
        a.extend(&ours_args);
        let out = harness_cmd(&a);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let out = Command::new(&python)
            .args(["-m", "fmpy.cli", "simulate"])
            .arg(&path)
            .arg("--output-file")
            .arg(&theirs)
            .args(&py_args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let strip = |p: &Path| -> Vec<Vec<String>> {
            let text = std::fs::read_to_string(p).unwrap();
            let header: Vec<String> = text
                .lines()
                .next()
                .unwrap()
                .split(',')
                .map(String::from)
                .collect();
            let wall: Vec<usize> = header
                .iter()
                .enumerate()
                .filter(|(_, h)| h.contains("solve_time") || h.contains("step_time"))
                .map(|(i, _)| i)
                .collect();
            text.lines()
                .map(|l| {
                    l.split(',')
                        .enumerate()
                        .filter(|(i, _)| !wall.contains(i))
                        .map(|(_, v)| v.to_string())
                        .collect()
                })
                .collect()
        };
        let (a, b) = (strip(&ours), strip(&theirs));
        assert_eq!(a.len(), b.len(), "{fmu}: row counts");
        assert_eq!(a, b, "{fmu}");
    }
}

/// docs/design.md, delay compensation: under the harness's Jacobi master with
/// `input_delay = 1`, every controller's IAE through the FMUs stays within 1.3x of its
/// Gauss-Seidel IAE in both paper scenarios, with no enforced violation added.
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "release only: cargo test --release -p harness --test study"
)]
fn jacobi_with_delay_compensation_is_within_1_3x_of_gauss_seidel() {
    fmu_dir();
    let dir = tempfile::tempdir().unwrap();
    let jacobi_2 = dir.path().join("jacobi_2.toml");
    std::fs::write(
        &jacobi_2,
        "description = \"scenario 2 under Jacobi\"\ngroup = \"master\"\npaper = 2\n\
         algorithm = \"jacobi\"\n[wind]\nmodel = \"gust\"\n[controller]\ninput_delay = 1\n",
    )
    .unwrap();
    let jacobi_1 = root().join("harness/scenarios/jacobi.toml");
    let jac = run(
        Command::new(env!("CARGO_BIN_EXE_harness"))
            .current_dir(root())
            .args(["study", "--json", "--quiet", "--tuning", "default"])
            .arg(&jacobi_1)
            .arg(&jacobi_2),
        "harness study (Jacobi)",
    );
    let gs = run(
        Command::new(env!("CARGO_BIN_EXE_harness"))
            .current_dir(root())
            .args(["study", "--json", "--quiet", "--tuning", "default"]),
        "harness study (Gauss-Seidel)",
    );
    let (jac, gs) = (json_lines(&jac, "Jacobi"), json_lines(&gs, "Gauss-Seidel"));
    for (j, g) in jac.iter().zip(&gs) {
        assert_eq!(j["controller"], g["controller"]);
        let (ij, ig) = (j["iae"].as_f64().unwrap(), g["iae"].as_f64().unwrap());
        let what = format!("{} {}", g["scenario"], g["controller"]);
        assert!(
            ij <= 1.3 * ig,
            "{what}: Jacobi IAE {ij} vs Gauss-Seidel {ig}"
        );
        assert!(
            j["violations"].as_u64() <= g["violations"].as_u64(),
            "{what}: violations {} vs {}",
            j["violations"],
            g["violations"]
        );
        assert_eq!(j["status"], "completed", "{what}");
    }
}

/// `study --out`: every log message of a run's FMUs goes to `LABEL.log` beside its CSV (the
/// memory keeps only the capped records). A refused parameter is such a message.
#[test]
fn study_out_writes_each_runs_log_messages_to_a_file() {
    let dir = fmu_dir();
    let out = tempfile::tempdir().expect("temp dir");
    let res = Command::new(env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .args(["study", "--scenario", "1", "--controller", "mpc"])
        .args(["--set", "controller.att_Np=1000", "--fmu-dir"])
        .arg(&dir)
        .arg("--out")
        .arg(out.path())
        .output()
        .expect("run harness");
    assert!(!res.status.success(), "a refused parameter fails the run");
    let log = std::fs::read_to_string(out.path().join("paper_1_mpc_default.log"))
        .expect("the run's log file");
    assert!(
        log.contains("[fmi2Error] controller") && log.contains("'att_Np'") && log.contains("1000"),
        "log file: {log}"
    );
    assert!(out.path().join("paper_1_mpc_default.csv").exists());
}
