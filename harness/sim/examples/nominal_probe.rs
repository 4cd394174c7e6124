//! Probe: `mpc_dob` and `mpc` IAE in both paper scenarios under `quad_sim::probe_tuning()`.
use quad_controller::build::{build_controller, reference_for};
use quad_controller::controller::ControllerKind;
use quad_controller::reference::ReferenceConfig;
use quad_model::QuadParams;
use quad_sim::{Scenario, run_with};
use std::sync::Arc;

fn main() {
    let tuning = quad_sim::probe_tuning().unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let model = QuadParams::default();
    let reference = Arc::new(reference_for(&tuning, &model, ReferenceConfig::default()).unwrap());
    for kind in [ControllerKind::MpcDob, ControllerKind::Mpc] {
        for sc in [Scenario::One, Scenario::Two] {
            let mut c = build_controller(kind, &tuning, &model, reference.clone()).unwrap();
            let r = run_with(sc, c.as_mut(), &tuning, &model, &reference).unwrap();
            let m = &r.metrics;
            println!(
                "{} s{} IAE {:.6} V {} F {}",
                kind.name(),
                sc.number(),
                m.iae,
                m.violations,
                m.solver_failures
            );
        }
    }
}
