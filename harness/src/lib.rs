//! The harness: imports FMI 2.0 co-simulation FMUs through their C ABI only and drives them.

pub mod bench;
pub mod figures;
pub mod fmu;
pub mod master;
pub mod package;
pub mod simulate;
pub mod study;
pub mod sweep;
pub mod system;
pub mod table;

pub use fmu::{Fmu, FmuError, Instance, LogRecord, Status, StepOutcome};
