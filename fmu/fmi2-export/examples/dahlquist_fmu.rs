//! The test model as a real `cdylib`, as a model crate builds it: `tests/cdylib.rs` loads it
//! with `dlopen` and resolves every fmi2 symbol, as fmpy does.

#[path = "../tests/common/model.rs"]
mod model;

fmi2_export::export_fmu!(model::Dahlquist);
