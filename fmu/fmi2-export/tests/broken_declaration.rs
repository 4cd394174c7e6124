//! A model whose declaration does not build: the library must refuse to instantiate, say why,
//! and not crash the host.

#[path = "common/logger.rs"]
mod logger;

use fmi2_export::ffi::*;
use fmi2_export::{
    Declaration, DeclarationBuilder, InstanceContext, Logger, Model, ModelError, StepError,
};
use logger::{Env, callbacks};

struct Broken;

impl Model for Broken {
    fn declaration() -> Result<Declaration<Self>, String> {
        let mut b = DeclarationBuilder::<Broken>::new("Broken", "Broken");
        b.real("x", |_| 0.0).output().start(1.0);
        b.build()
    }
    fn new(_ctx: &InstanceContext<'_>) -> Result<Self, ModelError> {
        Ok(Broken)
    }
    fn exit_initialization(&mut self, _log: &Logger) -> Result<(), ModelError> {
        Ok(())
    }
    fn do_step(&mut self, _t: f64, _h: f64, _log: &Logger) -> Result<(), StepError> {
        Ok(())
    }
    fn save_state(&self) -> Result<Vec<u8>, ModelError> {
        Ok(Vec::new())
    }
    fn load_state(&mut self, _bytes: &[u8]) -> Result<(), ModelError> {
        Ok(())
    }
}

fmi2_export::export_fmu!(Broken);

#[test]
fn an_invalid_declaration_refuses_instantiation_with_the_reason() {
    assert!(unsafe { fmi2rsModelDescription() }.is_null());
    assert!(unsafe { fmi2rsDocumentation() }.is_null());
    let env = Env::default();
    let cb = callbacks(&env);
    let c = unsafe {
        fmi2Instantiate(
            c"b".as_ptr(),
            FMI2_CO_SIMULATION,
            c"{00000000-0000-0000-0000-000000000000}".as_ptr(),
            std::ptr::null(),
            &cb,
            0,
            0,
        )
    };
    assert!(c.is_null());
    let r = env.expect(&[
        "fmi2Instantiate: declaration of model 'Broken' is invalid",
        "variable 'x'",
        "must not have a start value",
    ]);
    assert_eq!(r.status, Status::Error as i32);
    assert!(env.bad_format.lock().unwrap().is_none());
}
