//! The quadcopter study application (docs/design.md §7): packages the two FMUs, runs the
//! paper's study and user studies through them with the generic importer `fmi2-import`, and
//! writes tables, CSVs, JSON lines and figures; Monte Carlo sweeps. Only `main` prints.

pub mod bench;
pub mod figures;
pub mod package;
pub mod readme;
pub mod scenario;
pub mod scorecard;
pub mod study;
pub mod sweep;
