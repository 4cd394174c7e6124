//! The FMU loader against crafted FMUs: broken archives, unsafe entries, bad descriptions,
//! missing binaries and symbols, and a real C FMU (tests/c/dahlquist.c) compiled with the system
//! `cc` and driven through the whole co-simulation calling sequence.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use fmi2_import::fmu::{
    FMI2_SYMBOLS, Fmu, FmuError, Instance, Status, StatusKind, StepOutcome, Value, file_uri,
};
use model_description::VarType;
use rayon::prelude::*;
use tempfile::TempDir;

const GUID: &str = "{dahlquist-1}";
const H: f64 = 0.125;
const X_START: f64 = 1.0;

fn c_source() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/dahlquist.c")
}

/// Compiles tests/c/dahlquist.c with extra `-D` flags into a shared library at `out`.
fn compile(flags: &[&str], out: &Path) -> Vec<u8> {
    let output = Command::new("cc")
        .args(["-shared", "-fPIC", "-O1", "-ffp-contract=off", "-o"])
        .arg(out)
        .arg(c_source())
        .args(flags)
        .arg("-lm")
        .output()
        .expect("run the system C compiler `cc`");
    assert!(
        output.status.success(),
        "cc failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    std::fs::read(out).unwrap()
}

fn xml(model_name: &str, model_identifier: &str, guid: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{model_name}" guid="{guid}"
    variableNamingConvention="flat" numberOfEventIndicators="0" vendorExtra="ignored">
  <CoSimulation modelIdentifier="{model_identifier}" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <LogCategories>
    <Category name="logEvents"/>
    <Category name="logStatusOK"/>
    <Category name="logStatusDiscard"/>
    <Category name="logStatusError"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.125"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="2" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="steps" valueReference="0" causality="output" variability="discrete" initial="exact"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="positive" valueReference="0" causality="output" variability="discrete" initial="exact"><Boolean start="true"/></ScalarVariable>
    <ScalarVariable name="resourceLocation" valueReference="0" causality="calculatedParameter" variability="fixed" initial="calculated"><String/></ScalarVariable>
    <ScalarVariable name="label" valueReference="1" causality="parameter" variability="fixed" initial="exact"><String start="dahlquist"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="4"/><Unknown index="5"/></Outputs>
    <InitialUnknowns><Unknown index="6"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"#
    )
}

/// Writes a zip archive with these entries (name, content) to `path`.
fn write_zip(path: &Path, entries: &[(&str, &[u8])]) {
    let file = std::fs::File::create(path).unwrap();
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for (name, content) in entries {
        zip.start_file(*name, options).unwrap();
        zip.write_all(content).unwrap();
    }
    zip.finish().unwrap();
}

/// Builds `<dir>/<model_name>.fmu` from tests/c/dahlquist.c compiled with `flags`.
fn build_fmu(dir: &Path, model_name: &str, flags: &[&str], xml_guid: &str) -> PathBuf {
    let so = dir.join(format!("{model_name}.so"));
    let binary = compile(flags, &so);
    let description = xml(model_name, model_name, xml_guid);
    let fmu = dir.join(format!("{model_name}.fmu"));
    let so_entry = format!("binaries/linux64/{model_name}.so");
    write_zip(
        &fmu,
        &[
            ("modelDescription.xml", description.as_bytes()),
            (&so_entry, &binary),
            ("resources/readme.txt", b"resource file"),
        ],
    );
    fmu
}

fn dahlquist(dir: &Path) -> PathBuf {
    build_fmu(dir, "Dahlquist", &[], GUID)
}

fn open_err(path: &Path) -> FmuError {
    match Fmu::open(path) {
        Ok(fmu) => panic!("{} opened: {fmu:?}", path.display()),
        Err(e) => e,
    }
}

/// The explicit Euler step of the C FMU, with the same operations in the same order.
fn euler(x: f64, k: f64, u: f64, t: f64, end: f64) -> f64 {
    x + (end - t) * (-k * x + u)
}

/// setup(0, stop), k before initialization, u during it.
fn initialize(inst: &mut Instance, k: f64, u: f64, stop: Option<f64>) {
    inst.setup_experiment(0.0, stop, None).unwrap();
    inst.set_real_by_name("k", k).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.set_real_by_name("u", u).unwrap();
    inst.exit_initialization_mode().unwrap();
}

/// Steps `n` times from t = 0 and returns x after each step.
fn run(inst: &mut Instance, n: usize) -> Vec<f64> {
    run_from(inst, 0, n)
}

/// Steps `n` times from t = `first` * H and returns x after each step.
fn run_from(inst: &mut Instance, first: usize, n: usize) -> Vec<f64> {
    let mut xs = Vec::with_capacity(n);
    let mut out = [0.0];
    for i in first..first + n {
        let t = i as f64 * H;
        assert_eq!(inst.do_step(t, H).unwrap(), StepOutcome::Ok);
        inst.get_real_into(&[0], &mut out).unwrap();
        xs.push(out[0]);
    }
    xs
}

fn reference(k: f64, u: f64, n: usize) -> Vec<f64> {
    let mut x = X_START;
    (0..n)
        .map(|i| {
            let t = i as f64 * H;
            x = euler(x, k, u, t, t + H);
            x
        })
        .collect()
}

// ---- broken archives ---------------------------------------------------------------------

#[test]
fn random_bytes_are_not_an_fmu() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("random.fmu");
    // Deterministic pseudo-random bytes (xorshift64).
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let bytes: Vec<u8> = (0..4096)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s as u8
        })
        .collect();
    std::fs::write(&path, bytes).unwrap();
    let err = open_err(&path);
    assert!(matches!(err, FmuError::Zip { .. }), "{err:?}");
    let text = err.to_string();
    assert!(text.starts_with(&path.display().to_string()), "{text}");
    assert!(text.contains("not a valid FMU (zip) archive"), "{text}");

    std::fs::write(&path, b"").unwrap();
    assert!(matches!(open_err(&path), FmuError::Zip { .. }));

    let missing = dir.path().join("nowhere.fmu");
    let err = open_err(&missing);
    assert!(matches!(err, FmuError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("nowhere.fmu"), "{err}");
}

#[test]
fn zip_slip_entries_are_refused_and_nothing_is_written() {
    for bad in [
        "../evil.txt",
        "resources/../../evil.txt",
        "/abs",
        "/tmp/evil.txt",
        "a\\b",
        "..\\evil.txt",
        "C:/evil.txt",
        "c:evil.txt",
    ] {
        let root = TempDir::new().unwrap();
        let work = root.path().join("work");
        std::fs::create_dir(&work).unwrap();
        let path = root.path().join("slip.fmu");
        let description = xml("Dahlquist", "Dahlquist", GUID);
        write_zip(
            &path,
            &[
                ("modelDescription.xml", description.as_bytes()),
                (bad, b"escaped"),
            ],
        );
        let err = Fmu::open_in(&path, &work).expect_err(bad);
        match &err {
            FmuError::UnsafeEntry { entry, .. } => assert_eq!(entry, bad),
            other => panic!("{bad}: {other:?}"),
        }
        let text = err.to_string();
        assert!(
            text.contains(&format!("refusing zip entry '{bad}'")),
            "{text}"
        );
        assert!(text.starts_with(&path.display().to_string()), "{text}");
        // The private folder is gone and nothing landed beside it or above it.
        let in_work: Vec<_> = std::fs::read_dir(&work).unwrap().collect();
        assert!(in_work.is_empty(), "{bad}: {in_work:?}");
        let mut in_root: Vec<String> = std::fs::read_dir(root.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        in_root.sort();
        assert_eq!(in_root, ["slip.fmu", "work"], "{bad}");
    }
}

// ---- bad descriptions ----------------------------------------------------------------------

fn fmu_with_xml(dir: &Path, xml: &str) -> PathBuf {
    let path = dir.join("bad.fmu");
    write_zip(&path, &[("modelDescription.xml", xml.as_bytes())]);
    path
}

#[test]
fn malformed_xml_names_the_fmu() {
    let dir = TempDir::new().unwrap();
    let path = fmu_with_xml(
        dir.path(),
        r#"<fmiModelDescription fmiVersion="2.0" modelName="#,
    );
    let err = open_err(&path);
    assert!(matches!(err, FmuError::ModelDescription { .. }), "{err:?}");
    let text = err.to_string();
    assert!(
        text.starts_with(&format!("{}: modelDescription.xml: ", path.display())),
        "{text}"
    );
}

#[test]
fn missing_guid_is_named() {
    let dir = TempDir::new().unwrap();
    let without_guid = xml("Dahlquist", "Dahlquist", GUID).replace(r#"guid="{dahlquist-1}""#, "");
    assert!(!without_guid.contains("guid="));
    let path = fmu_with_xml(dir.path(), &without_guid);
    let err = open_err(&path);
    match &err {
        FmuError::ModelDescription {
            source: model_description::Error::Missing { attribute, .. },
            ..
        } => assert_eq!(attribute, "guid"),
        other => panic!("{other:?}"),
    }
    assert!(err.to_string().contains("'guid'"), "{err}");
    assert!(err.to_string().contains("bad.fmu"), "{err}");
}

#[test]
fn model_exchange_only_is_refused() {
    let dir = TempDir::new().unwrap();
    let me = xml("Dahlquist", "Dahlquist", GUID).replace("<CoSimulation", "<ModelExchange");
    let err = open_err(&fmu_with_xml(dir.path(), &me));
    assert!(matches!(err, FmuError::Unsupported { .. }), "{err:?}");
    assert!(err.to_string().contains("<CoSimulation>"), "{err}");
}

#[test]
fn missing_model_description_is_named() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("empty.fmu");
    write_zip(&path, &[("resources/readme.txt", b"no description")]);
    let err = open_err(&path);
    assert!(matches!(err, FmuError::MissingFile { .. }), "{err:?}");
    assert!(err.to_string().contains("no modelDescription.xml"), "{err}");
}

// ---- binaries ------------------------------------------------------------------------------

#[test]
fn no_linux64_binary() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("win.fmu");
    let description = xml("Dahlquist", "Dahlquist", GUID);
    write_zip(
        &path,
        &[
            ("modelDescription.xml", description.as_bytes()),
            ("binaries/win64/Dahlquist.dll", b"MZ"),
        ],
    );
    let err = open_err(&path);
    match &err {
        FmuError::NoBinary { expected, .. } => {
            assert!(
                expected.ends_with("binaries/linux64/Dahlquist.so"),
                "{expected:?}"
            )
        }
        other => panic!("{other:?}"),
    }
    let text = err.to_string();
    assert!(
        text.contains("no binary for this platform (linux64): /"),
        "{text}"
    );
    assert!(text.ends_with("binaries/linux64/Dahlquist.so"), "{text}");
}

#[test]
fn a_binary_that_is_not_a_library() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("garbage.fmu");
    let description = xml("Dahlquist", "Dahlquist", GUID);
    write_zip(
        &path,
        &[
            ("modelDescription.xml", description.as_bytes()),
            ("binaries/linux64/Dahlquist.so", b"not an ELF file"),
        ],
    );
    let err = open_err(&path);
    assert!(matches!(err, FmuError::Load { .. }), "{err:?}");
    assert!(err.to_string().contains("Dahlquist.so"), "{err}");
}

#[test]
fn every_fmi2_function_is_required() {
    assert_eq!(FMI2_SYMBOLS.len(), 34);
    let mut names = FMI2_SYMBOLS.to_vec();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), 34);
    for name in ["fmi2GetTypesPlatform", "fmi2DoStep", "fmi2GetStringStatus"] {
        assert!(FMI2_SYMBOLS.contains(&name), "{name}");
    }
}

#[test]
fn missing_symbol_is_named() {
    let dir = TempDir::new().unwrap();
    let path = build_fmu(dir.path(), "NoStep", &["-DOMIT_DO_STEP"], GUID);
    let err = open_err(&path);
    match &err {
        FmuError::MissingSymbol { symbol, .. } => assert_eq!(*symbol, "fmi2DoStep"),
        other => panic!("{other:?}"),
    }
    assert_eq!(
        err.to_string(),
        format!("{}: missing symbol fmi2DoStep", path.display())
    );
}

#[test]
fn wrong_fmi_version_is_refused() {
    let dir = TempDir::new().unwrap();
    let path = build_fmu(
        dir.path(),
        "Three",
        &[r#"-DFMI_VERSION_STRING="3.0""#],
        GUID,
    );
    let err = open_err(&path);
    assert!(matches!(err, FmuError::Platform { .. }), "{err:?}");
    assert!(
        err.to_string()
            .ends_with(r#"fmi2GetVersion returned "3.0", expected "2.0""#),
        "{err}"
    );
}

#[test]
fn instantiate_null_reports_the_logged_reason() {
    let dir = TempDir::new().unwrap();
    let path = build_fmu(dir.path(), "OtherGuid", &[], "{not-the-compiled-guid}");
    let fmu = Fmu::open(&path).unwrap();
    let err = fmu.instantiate("one", false).unwrap_err();
    match &err {
        FmuError::Instantiate {
            fmu,
            instance,
            reason,
        } => {
            assert_eq!(fmu, "OtherGuid");
            assert_eq!(instance, "one");
            assert_eq!(
                reason.as_deref(),
                Some("wrong GUID {not-the-compiled-guid}, expected {dahlquist-1}")
            );
        }
        other => panic!("{other:?}"),
    }
    assert!(
        err.to_string()
            .starts_with("OtherGuid: fmi2Instantiate returned NULL")
    );
}

// ---- a working FMU -------------------------------------------------------------------------

#[test]
fn full_calling_sequence() {
    let dir = TempDir::new().unwrap();
    let fmu = Fmu::open(&dahlquist(dir.path())).unwrap();
    let md = fmu.model_description();
    assert_eq!(md.model_name, "Dahlquist");
    assert_eq!(md.guid, GUID);
    assert_eq!(
        md.co_simulation.as_ref().unwrap().model_identifier,
        "Dahlquist"
    );
    assert_eq!(fmu.vr_of("x").unwrap(), (VarType::Real, 0));
    assert_eq!(fmu.vr_of("steps").unwrap(), (VarType::Integer, 0));
    assert_eq!(
        fmu.vrs_of(&["u", "k", "x"], VarType::Real).unwrap(),
        [2, 1, 0]
    );

    let (k, u, n) = (2.0, 0.5, 8);
    let mut inst = fmu.instantiate("dq", true).unwrap();
    assert_eq!(inst.time(), None);
    initialize(&mut inst, k, u, Some(1.0));
    assert_eq!(inst.time(), Some(0.0));
    assert_eq!(inst.get_real(&[1, 2]).unwrap(), [k, u]);

    let xs = run(&mut inst, n);
    // Bitwise: the same operations as the C FMU.
    assert_eq!(xs, reference(k, u, n));
    assert_eq!(inst.time(), Some(1.0));
    assert_eq!(inst.get_integer(&[0]).unwrap(), [n as i32]);
    assert_eq!(inst.get_boolean(&[0]).unwrap(), [true]);
    assert_eq!(inst.get_by_name("steps").unwrap(), Value::Integer(n as i32));
    assert_eq!(inst.get_by_name("positive").unwrap(), Value::Boolean(true));
    assert_eq!(inst.get_real_by_name("x").unwrap(), xs[n - 1]);

    assert_eq!(inst.get_string(&[1]).unwrap(), ["dahlquist"]);
    inst.set_string(&[1], &["renamed"]).unwrap();
    inst.set_by_name("label", &Value::String("by name".into()))
        .unwrap();
    assert_eq!(
        inst.get_by_name("label").unwrap(),
        Value::String("by name".into())
    );
    inst.terminate().unwrap();

    let log = inst.log();
    let messages: Vec<&str> = log.iter().map(|r| r.message.as_str()).collect();
    // "%s %d" formatted by the C shim.
    assert_eq!(messages[0], "instantiated, GUID length 13");
    for i in 1..=n {
        let wanted = format!("steps done: {i}");
        assert!(
            messages.contains(&wanted.as_str()),
            "{wanted} in {messages:?}"
        );
    }
    let steps = log.iter().find(|r| r.message == "steps done: 1").unwrap();
    assert_eq!(steps.instance, "dq");
    assert_eq!(steps.category, "logStatusOK");
    assert_eq!(steps.status, Some(Status::Ok));
    // The long message of fmi2Terminate (NULL category): longer than the shim's stack buffer.
    let long = log.last().unwrap();
    assert_eq!(long.category, "");
    assert_eq!(long.message, format!("{}|3000", "x".repeat(3000)));
    assert_eq!(inst.take_log().len(), log.len());
    assert!(inst.log().is_empty());
}

#[test]
fn no_log_when_logging_is_off_and_reset_restarts() {
    let dir = TempDir::new().unwrap();
    let fmu = Fmu::open(&dahlquist(dir.path())).unwrap();
    let mut inst = fmu.instantiate("quiet", false).unwrap();
    initialize(&mut inst, 3.0, 0.0, None);
    let first = run(&mut inst, 4);
    assert!(inst.log().is_empty(), "{:?}", inst.log());

    inst.reset().unwrap();
    assert_eq!(inst.time(), None);
    assert_eq!(inst.get_real(&[0, 1]).unwrap(), [X_START, 1.0]);
    assert_eq!(inst.get_integer(&[0]).unwrap(), [0]);
    initialize(&mut inst, 3.0, 0.0, None);
    assert_eq!(run(&mut inst, 4), first);

    inst.set_debug_logging(true, &["logStatusOK"]).unwrap();
    inst.do_step(4.0 * H, H).unwrap();
    assert_eq!(inst.log()[0].message, "steps done: 5");
}

#[test]
fn discard_reports_terminated_and_last_successful_time() {
    let dir = TempDir::new().unwrap();
    let fmu = Fmu::open(&dahlquist(dir.path())).unwrap();
    let mut inst = fmu.instantiate("stopper", false).unwrap();
    initialize(&mut inst, 1.0, 0.0, Some(0.3));
    assert_eq!(inst.do_step(0.0, H).unwrap(), StepOutcome::Ok);
    assert_eq!(inst.do_step(H, H).unwrap(), StepOutcome::Ok);
    assert_eq!(
        inst.do_step(2.0 * H, H).unwrap(),
        StepOutcome::Discard {
            terminated: true,
            last_successful_time: 0.3
        }
    );
    assert_eq!(inst.time(), Some(0.3));
    let x1 = euler(X_START, 1.0, 0.0, 0.0, H);
    let x2 = euler(x1, 1.0, 0.0, H, 2.0 * H);
    assert_eq!(
        inst.get_real(&[0]).unwrap(),
        [euler(x2, 1.0, 0.0, 2.0 * H, 0.3)]
    );
    assert_eq!(inst.log().last().unwrap().status, Some(Status::Discard));
}

#[test]
fn a_failing_step_names_fmu_call_and_time() {
    let dir = TempDir::new().unwrap();
    let fmu = Fmu::open(&build_fmu(dir.path(), "Failing", &["-DFAIL_AT=0.5"], GUID)).unwrap();
    let mut inst = fmu.instantiate("f", false).unwrap();
    initialize(&mut inst, 1.0, 0.0, None);
    let mut t = 0.0;
    let err = loop {
        match inst.do_step(t, H) {
            Ok(StepOutcome::Ok) => t += H,
            Ok(other) => panic!("{other:?}"),
            Err(e) => break e,
        }
    };
    assert_eq!(t, 0.5);
    match &err {
        FmuError::Call {
            fmu,
            instance,
            call,
            time,
            status,
            last_log,
        } => {
            assert_eq!(fmu, "Failing");
            assert_eq!(instance, "f");
            assert_eq!(*call, "fmi2DoStep");
            assert_eq!(*time, Some(0.5));
            assert_eq!(*status, Status::Error);
            assert_eq!(last_log.as_deref(), Some("deliberate failure at t = 0.5"));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(err.status(), Some(Status::Error));
    assert_eq!(
        err.to_string(),
        "Failing: fmi2DoStep failed at t = 0.5 s with fmi2Error: deliberate failure at t = 0.5"
    );
    // What was computed before the failure can still be read (FMI 2.0: get after fmi2Error).
    assert_eq!(inst.get_integer(&[0]).unwrap(), [4]);
}

#[test]
fn call_errors_and_argument_checks() {
    let dir = TempDir::new().unwrap();
    let fmu = Fmu::open(&dahlquist(dir.path())).unwrap();
    let mut inst = fmu.instantiate("args", false).unwrap();
    inst.setup_experiment(0.0, None, Some(1e-6)).unwrap();

    let err = inst.set_real(&[0], &[2.0]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "Dahlquist: fmi2SetReal failed at t = 0 s with fmi2Error: variable x is an output and cannot be set"
    );
    let err = inst.get_real(&[99]).unwrap_err();
    assert!(
        err.to_string().ends_with(
            "fmi2GetReal failed at t = 0 s with fmi2Error: fmi2GetReal: unknown value reference 99"
        ),
        "{err}"
    );
    let err = inst.set_real(&[1, 2], &[1.0]).unwrap_err();
    assert!(matches!(err, FmuError::Argument { .. }), "{err:?}");
    assert_eq!(
        err.to_string(),
        "Dahlquist: fmi2SetReal: 2 value references but 1 values"
    );
    let mut short = [0.0; 1];
    assert!(matches!(
        inst.get_real_into(&[0, 1], &mut short).unwrap_err(),
        FmuError::Argument { .. }
    ));
    assert!(matches!(
        inst.set_string(&[1], &["nul\0inside"]).unwrap_err(),
        FmuError::Argument { .. }
    ));

    let err = inst.vr_of("nope").unwrap_err();
    assert_eq!(err.to_string(), "Dahlquist: no variable named 'nope'");
    let err = inst.get_real_by_name("steps").unwrap_err();
    assert!(matches!(
        err,
        FmuError::WrongType {
            expected: VarType::Real,
            actual: VarType::Integer,
            ..
        }
    ));
    assert!(matches!(
        inst.set_by_name("k", &Value::Integer(1)).unwrap_err(),
        FmuError::WrongType { .. }
    ));

    // Unsupported functions: fmi2Error with the FMU's reason; the NULL message and instance name
    // logged before it by fmi2CancelStep arrive as text.
    let err = inst.cancel_step().unwrap_err();
    assert_eq!(
        err.to_string(),
        "Dahlquist: fmi2CancelStep failed at t = 0 s with fmi2Error: fmi2CancelStep is not supported by this FMU"
    );
    let null_record = inst
        .log()
        .into_iter()
        .find(|r| r.message == "(NULL message)")
        .unwrap();
    assert_eq!(null_record.instance, "");
    assert_eq!(null_record.category, "");
    assert_eq!(null_record.status, Some(Status::Warning));
    assert!(inst.get_status(StatusKind::DoStepStatus).is_err());
    let mut dv = [0.0];
    let err = inst
        .get_directional_derivative(&[0], &[2], &[1.0], &mut dv)
        .unwrap_err();
    assert!(
        err.to_string().contains("fmi2GetDirectionalDerivative"),
        "{err}"
    );

    // An instance name the FMU refuses (empty): NULL with the logged reason.
    let err = fmu.instantiate("", false).unwrap_err();
    assert!(err.to_string().ends_with("empty instance name"), "{err}");
}

#[test]
fn fmu_state_round_trips() {
    let dir = TempDir::new().unwrap();
    let fmu = Fmu::open(&dahlquist(dir.path())).unwrap();
    let mut inst = fmu.instantiate("state", false).unwrap();
    initialize(&mut inst, 1.5, 0.25, None);
    run(&mut inst, 2);
    let saved_x = inst.get_real(&[0]).unwrap();
    let state = inst.get_fmu_state().unwrap();
    let bytes = inst.serialize_fmu_state(&state).unwrap();

    let later = run_from(&mut inst, 2, 3);
    assert_eq!(later, reference(1.5, 0.25, 5)[2..]);
    inst.set_fmu_state(&state).unwrap();
    assert_eq!(inst.get_real(&[0]).unwrap(), saved_x);
    assert_eq!(inst.get_integer(&[0]).unwrap(), [2]);

    // Continue from the restored state (its time is 2 H): the same trajectory again.
    assert_eq!(run_from(&mut inst, 2, 3), later);

    let restored = inst.deserialize_fmu_state(&bytes).unwrap();
    inst.set_fmu_state(&restored).unwrap();
    assert_eq!(inst.get_real(&[0]).unwrap(), saved_x);

    let mut reused = restored;
    inst.do_step(2.0 * H, H).unwrap();
    inst.update_fmu_state(&mut reused).unwrap();
    let bytes3 = inst.serialize_fmu_state(&reused).unwrap();
    assert_ne!(bytes3, bytes);

    let err = inst
        .deserialize_fmu_state(&bytes[..bytes.len() - 1])
        .unwrap_err();
    assert!(
        err.to_string().contains("fmi2DeSerializeFMUstate failed"),
        "{err}"
    );
    assert!(err.to_string().contains("deserialize: "), "{err}");

    // A state belongs to the instance that made it.
    let mut other = fmu.instantiate("other", false).unwrap();
    let err = other.set_fmu_state(&state).unwrap_err();
    assert!(matches!(err, FmuError::Argument { .. }), "{err:?}");
    assert!(err.to_string().contains("another instance"), "{err}");

    inst.free_fmu_state(state).unwrap();
    inst.free_fmu_state(reused).unwrap();
    // Dropping `inst` frees nothing twice; `other` is independent.
    drop(inst);
    other.setup_experiment(0.0, None, None).unwrap();
}

#[test]
fn resource_uri_is_percent_encoded_real_path() {
    let dir = TempDir::new().unwrap();
    let fmu_path = dahlquist(dir.path());
    let parent = dir.path().join("with space#ü");
    std::fs::create_dir(&parent).unwrap();
    let fmu = Fmu::open_in(&fmu_path, &parent).unwrap();
    let extracted = fmu.extracted_dir().to_path_buf();
    assert!(extracted.starts_with(parent.canonicalize().unwrap()));
    assert!(extracted.join("resources/readme.txt").is_file());

    let uri = fmu.resource_uri().to_string();
    assert_eq!(uri, file_uri(&extracted.join("resources")));
    assert!(uri.starts_with("file:///"), "{uri}");
    assert!(uri.contains("/with%20space%23%C3%BC/"), "{uri}");
    assert!(uri.ends_with("/resources"), "{uri}");

    // What the FMU received in fmi2Instantiate.
    let mut inst = fmu.instantiate("uri", false).unwrap();
    assert_eq!(inst.get_string(&[0]).unwrap(), [uri]);

    // The folder lives as long as an instance does, and goes with the last one.
    drop(fmu);
    assert!(extracted.is_dir());
    drop(inst);
    assert!(!extracted.exists());
}

#[test]
fn several_instances_keep_separate_logs() {
    let dir = TempDir::new().unwrap();
    let fmu = Fmu::open(&dahlquist(dir.path())).unwrap();
    let mut a = fmu.instantiate("a", true).unwrap();
    let mut b = fmu.instantiate("b", true).unwrap();
    initialize(&mut a, 1.0, 0.0, None);
    initialize(&mut b, 4.0, 1.0, None);
    let (mut xa, mut xb) = (Vec::new(), Vec::new());
    for i in 0..6 {
        let t = i as f64 * H;
        a.do_step(t, H).unwrap();
        b.do_step(t, H).unwrap();
        xa.push(a.get_real(&[0]).unwrap()[0]);
        xb.push(b.get_real(&[0]).unwrap()[0]);
    }
    assert_eq!(xa, reference(1.0, 0.0, 6));
    assert_eq!(xb, reference(4.0, 1.0, 6));
    assert!(a.log().iter().all(|r| r.instance == "a"));
    assert!(b.log().iter().all(|r| r.instance == "b"));
    assert_eq!(a.log().len(), 7);
    assert_eq!(b.log().len(), 7);
}

#[test]
fn instances_on_many_threads() {
    let dir = TempDir::new().unwrap();
    let path = dahlquist(dir.path());
    let ks = [0.5, 1.0, 2.0, 4.0, 8.0, 0.25];

    // One Fmu per rayon worker task, each with its own extracted copy of the library.
    let results: Vec<Vec<f64>> = ks
        .par_iter()
        .map(|&k| {
            let fmu = Fmu::open(&path).unwrap();
            let mut inst = fmu.instantiate("worker", false).unwrap();
            initialize(&mut inst, k, 0.0, None);
            run(&mut inst, 8)
        })
        .collect();
    for (k, xs) in ks.iter().zip(&results) {
        assert_eq!(*xs, reference(*k, 0.0, 8));
    }

    // One shared Fmu, one instance per thread.
    let fmu = Fmu::open(&path).unwrap();
    std::thread::scope(|s| {
        let handles: Vec<_> = ks
            .iter()
            .map(|&k| {
                let fmu = &fmu;
                s.spawn(move || {
                    let mut inst = fmu.instantiate(&format!("k={k}"), false).unwrap();
                    initialize(&mut inst, k, 1.0, None);
                    (k, run(&mut inst, 8))
                })
            })
            .collect();
        for h in handles {
            let (k, xs) = h.join().unwrap();
            assert_eq!(xs, reference(k, 1.0, 8));
        }
    });

    // Many instantiate/free cycles on one Fmu.
    for i in 0..500 {
        let mut inst = fmu.instantiate(&format!("cycle{i}"), false).unwrap();
        inst.setup_experiment(0.0, None, None).unwrap();
    }
}
