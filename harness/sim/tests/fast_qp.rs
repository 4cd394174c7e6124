//! The fast QP path (docs/design.md §12.1) against Clarabel alone in the closed loop: the study's
//! figures agree to 1e-4 relative (IAE) and the violations and failed solves are the same, for
//! both MPC controllers, every tuning and both paper scenarios.
//!
//! `tracking` is compared at 1e-3: its scenario-1 IAE is 1.7e-5, and the two paths differ by
//! 5e-9 (2.9e-4 relative, `mpc`), the scale of Clarabel's own 1e-8 default tolerances per QP
//! (docs/design.md §12.1); at the other tunings' IAE (2e-3 and up) that is below 1e-5 relative.

use quad_controller::tuning::QpSolver;
use quad_controller::{ControllerKind, Tuning, TuningKind};
use quad_sim::{Scenario, run};

#[test]
fn fast_path_gives_the_study_of_clarabel() {
    for base in [
        Tuning::default_tuning(),
        Tuning::paper(),
        Tuning::tracking(),
    ] {
        for kind in [ControllerKind::Mpc, ControllerKind::MpcDob] {
            for sc in Scenario::ALL {
                let fast = run(sc, kind, &base).unwrap();
                let slow = run(
                    sc,
                    kind,
                    &Tuning {
                        qp_solver: QpSolver::Clarabel,
                        ..base
                    },
                )
                .unwrap();
                let (f, s) = (&fast.metrics, &slow.metrics);
                let what = format!("{:?} {} {:?}", base.kind, kind.name(), sc);
                let rel = (f.iae - s.iae).abs() / s.iae;
                let tol = if base.kind == TuningKind::Tracking {
                    1e-3
                } else {
                    1e-4
                };
                assert!(rel <= tol, "{what}: IAE {} vs {} ({rel:.1e})", f.iae, s.iae);
                assert_eq!(f.violations, s.violations, "{what}: violations");
                // The printed bounds `tracking` does not enforce (the tau' rate among them) are
                // counted, not kept; in its scenario 2 one sample of `mpc` lies within the
                // solvers' tolerance of the printed tau' rate bound (436 against 435 of 1000).
                let printed_slack = usize::from(base.kind == TuningKind::Tracking);
                assert!(
                    f.violations_paper.abs_diff(s.violations_paper) <= printed_slack,
                    "{what}: printed {} vs {}",
                    f.violations_paper,
                    s.violations_paper
                );
                assert_eq!(f.solver_failures, s.solver_failures, "{what}: failures");
                assert_eq!(fast.diverged.is_some(), slow.diverged.is_some(), "{what}");
                eprintln!("{what}: IAE {} vs {} ({rel:.1e})", f.iae, s.iae);
            }
        }
    }
}
