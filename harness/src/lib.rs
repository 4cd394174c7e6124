//! The harness: imports FMI 2.0 co-simulation FMUs through their C ABI only and drives them.

pub mod fmu;
pub mod master;
pub mod system;
pub mod table;

pub use fmu::{Fmu, FmuError, Instance, LogRecord, Status, StepOutcome};
