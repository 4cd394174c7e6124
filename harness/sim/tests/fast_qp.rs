//! The fast QP path (docs/design.md §12.1) against Clarabel alone in the closed loop: the study's
//! figures agree to 1e-4 relative (IAE) and the violations and failed solves are the same, for
//! both MPC controllers, both tunings and both paper scenarios.

use quad_controller::tuning::QpSolver;
use quad_controller::{ControllerKind, Tuning};
use quad_sim::{Scenario, run};

#[test]
fn fast_path_gives_the_study_of_clarabel() {
    for base in [Tuning::default_tuning(), Tuning::paper()] {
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
                assert!(
                    rel <= 1e-4,
                    "{what}: IAE {} vs {} ({rel:.1e})",
                    f.iae,
                    s.iae
                );
                assert_eq!(f.violations, s.violations, "{what}: violations");
                assert_eq!(f.violations_paper, s.violations_paper, "{what}: printed");
                assert_eq!(f.solver_failures, s.solver_failures, "{what}: failures");
                assert_eq!(fast.diverged.is_some(), slow.diverged.is_some(), "{what}");
                eprintln!("{what}: IAE {} vs {} ({rel:.1e})", f.iae, s.iae);
            }
        }
    }
}
