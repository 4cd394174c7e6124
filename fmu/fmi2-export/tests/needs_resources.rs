//! A model that reads its resources folder in `new` and opts out of the FMU-state features.

#[path = "common/logger.rs"]
mod logger;

use std::ffi::{CString, c_int};
use std::path::Path;

use fmi2_export::ffi::*;
use fmi2_export::{
    Capabilities, Declaration, DeclarationBuilder, InstanceContext, Logger, Model, ModelError,
    StepError,
};
use logger::{Env, callbacks};

struct Needy {
    value: f64,
}

impl Model for Needy {
    fn declaration() -> Result<Declaration<Self>, String> {
        let mut b = DeclarationBuilder::<Needy>::new("Needy", "Needy");
        b.capabilities(Capabilities {
            can_handle_variable_communication_step_size: false,
            can_get_and_set_fmu_state: false,
            can_serialize_fmu_state: false,
        });
        b.real("value", |m| m.value).output();
        b.build()
    }
    fn new(ctx: &InstanceContext<'_>) -> Result<Self, ModelError> {
        let dir = ctx.resource_dir.ok_or_else(|| {
            ModelError::Failed("Needy needs its resources folder (table.txt)".into())
        })?;
        let file = dir.join("table.txt");
        let text = std::fs::read_to_string(&file)
            .map_err(|e| ModelError::Failed(format!("cannot read '{}': {e}", file.display())))?;
        if text.trim() == "panic" {
            panic!("table.txt says panic");
        }
        let value = text
            .trim()
            .parse()
            .map_err(|e| ModelError::Failed(format!("'{}': {e}", file.display())))?;
        Ok(Needy { value })
    }
    fn exit_initialization(&mut self, _log: &Logger) -> Result<(), ModelError> {
        Ok(())
    }
    fn do_step(&mut self, _t: f64, _h: f64, _log: &Logger) -> Result<(), StepError> {
        Ok(())
    }
    fn save_state(&self) -> Result<Vec<u8>, ModelError> {
        Ok(self.value.to_le_bytes().to_vec())
    }
    fn load_state(&mut self, _bytes: &[u8]) -> Result<(), ModelError> {
        Err(ModelError::State(
            "never called: canGetAndSetFMUstate is false".into(),
        ))
    }
}

fmi2_export::export_fmu!(Needy);

fn guid() -> CString {
    CString::new(Needy::declaration().unwrap().guid()).unwrap()
}

/// `file://` URI of a path, with the characters a path may contain percent-encoded.
fn uri(p: &Path) -> String {
    let mut s = String::from("file://");
    for b in p.to_str().unwrap().bytes() {
        if b.is_ascii_alphanumeric() || b"/-_.~".contains(&b) {
            s.push(b as char);
        } else {
            s.push_str(&format!("%{b:02X}"));
        }
    }
    s
}

fn instantiate(env: &Env, resources: Option<&str>) -> Fmi2Component {
    let cb = callbacks(env);
    let r = resources.map(|r| CString::new(r).unwrap());
    unsafe {
        fmi2Instantiate(
            c"needy".as_ptr(),
            FMI2_CO_SIMULATION,
            guid().as_ptr(),
            r.as_ref().map_or(std::ptr::null(), |r| r.as_ptr()),
            &cb,
            0,
            0,
        )
    }
}

#[test]
fn a_model_that_needs_resources_fails_in_new_without_them() {
    let env = Env::default();
    assert!(instantiate(&env, None).is_null());
    env.expect(&["fmuResourceLocation is NULL"]);
    env.expect(&["fmi2Instantiate", "needs its resources folder"]);
    let env = Env::default();
    assert!(instantiate(&env, Some("file:///nonexistent/dir")).is_null());
    env.expect(&[
        "fmi2Instantiate",
        "cannot read '/nonexistent/dir/table.txt'",
    ]);
}

#[test]
fn resources_are_read_and_state_functions_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let res = dir.path().join("with space é").join("resources");
    std::fs::create_dir_all(&res).unwrap();
    std::fs::write(res.join("table.txt"), "42.5\n").unwrap();
    let env = Env::default();
    let c = instantiate(&env, Some(&uri(&res)));
    assert!(!c.is_null(), "{:?}", env.messages());
    unsafe {
        assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
        assert_eq!(fmi2ExitInitializationMode(c), Status::Ok);
        let mut v = 0.0;
        assert_eq!(fmi2GetReal(c, &0, 1, &mut v), Status::Ok);
        assert_eq!(v, 42.5);

        let mut s: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut s), Status::Error);
        env.expect(&["fmi2GetFMUstate", "canGetAndSetFMUstate is false"]);
        assert!(s.is_null());
        let mut size = 0usize;
        let fake = [0u8; 64];
        assert_eq!(
            fmi2DeSerializeFMUstate(c, fake.as_ptr().cast(), fake.len(), &mut s),
            Status::Error
        );
        env.expect(&["fmi2DeSerializeFMUstate", "canSerializeFMUstate is false"]);
        assert_eq!(fmi2SerializedFMUstateSize(c, s, &mut size), Status::Error);

        // Reset re-creates the model; without its resources that fails, the instance enters
        // Error and keeps the old model readable.
        std::fs::remove_file(res.join("table.txt")).unwrap();
        assert_eq!(fmi2Reset(c), Status::Error);
        env.expect(&["fmi2Reset", "cannot read"]);
        assert_eq!(fmi2GetReal(c, &0, 1, &mut v), Status::Ok);
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 0), Status::Error);
        env.expect(&["fmi2DoStep", "illegal call sequence", "state Error"]);
        std::fs::write(res.join("table.txt"), "7").unwrap();
        assert_eq!(fmi2Reset(c), Status::Ok);
        assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
        assert_eq!(fmi2GetReal(c, &0, 1, &mut v), Status::Ok);
        assert_eq!(v, 7.0);
        fmi2FreeInstance(c);
    }
    let decl = Needy::declaration().unwrap();
    let xml = decl.xml();
    assert!(xml.contains("canGetAndSetFMUstate=\"false\""));
    assert!(xml.contains("canHandleVariableCommunicationStepSize=\"false\""));
    assert!(env.bad_format.lock().unwrap().is_none());
}

#[test]
fn a_panic_in_new_returns_null_and_is_logged() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("table.txt"), "panic").unwrap();
    let env = Env::default();
    assert!(instantiate(&env, Some(&uri(dir.path()))).is_null());
    let r = env.expect(&["fmi2Instantiate: internal error: table.txt says panic"]);
    assert_eq!(r.status, Status::Fatal as c_int);
}
