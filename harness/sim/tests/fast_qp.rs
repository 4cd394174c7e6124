//! The fast QP path (docs/design.md §12.1) against Clarabel alone in the closed loop: the study's
//! figures agree to 1e-4 relative (IAE) and the violations and failed solves are the same, for
//! both MPC controllers, every tuning and both paper scenarios.
//!
//! Clarabel alone solves to 1e-12 (`qp::accurate_settings`): at its 1e-8 defaults the paths
//! differed by 5e-9 in the scenario-1 IAE of 1.4e-5 (3e-4 relative), Clarabel's own error;
//! now by 3e-8 relative (docs/design.md §12.1). `tracking` is `default` under another name.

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
                assert_eq!(
                    f.violations_paper, s.violations_paper,
                    "{what}: printed violations"
                );
                assert_eq!(f.solver_failures, s.solver_failures, "{what}: failures");
                assert_eq!(fast.diverged.is_some(), slow.diverged.is_some(), "{what}");
                eprintln!("{what}: IAE {} vs {} ({rel:.1e})", f.iae, s.iae);
            }
        }
    }
}
