//! A generic FMI 2.0 co-simulation importer (docs/fmi.md): extracts an FMU into a private
//! folder, loads its binary and resolves every fmi2 function through the C ABI (`fmu`), drives
//! instances through a safe API, couples several FMUs in a master with Gauss-Seidel or Jacobi
//! steps (`master`, from a TOML system file: `system`, docs/systems.md), and simulates one FMU the
//! way `fmpy simulate` does (`simulate`, with input signals from `input`). It knows nothing of
//! quadcopters.

pub mod fmu;
pub mod input;
pub mod isolate;
pub mod master;
pub mod simulate;
pub mod system;
pub mod table;

pub use fmu::{Fmu, FmuError, Instance, LogRecord, Status, StepOutcome};
