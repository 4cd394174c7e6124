//! `T_prev0` outside the feasible band (issue 10 item 3): 1, 5.6 and 10 N never panic. The
//! MPC starts from the nearest thrust inside `[T_min, T_max]` (`AttitudeMpc::set_previous_thrust`),
//! so its first thrust-rate rows are feasible and every clip is ordered (docs/design.md §11).
//! The FMU's `T_prev0` goes through the same `Controller::set_previous_thrust`.

use quad_controller::build::{build_controller, reference_for};
use quad_controller::controller::ControllerKind;
use quad_controller::reference::ReferenceConfig;
use quad_controller::tuning::Tuning;
use quad_model::QuadParams;
use quad_sim::{RunOptions, Scenario, run_with_options};
use std::sync::Arc;

#[test]
fn previous_thrust_outside_the_band_runs() {
    let tuning = Tuning::default_tuning();
    let model = QuadParams::default();
    let reference = Arc::new(reference_for(&tuning, &model, ReferenceConfig::default()).unwrap());
    for kind in [ControllerKind::Mpc, ControllerKind::MpcDob] {
        for t_prev in [1.0, 5.6, 10.0, f64::NAN, f64::INFINITY] {
            let mut ctrl = build_controller(kind, &tuning, &model, reference.clone()).unwrap();
            let opts = RunOptions {
                previous_thrust: Some(t_prev),
                ..RunOptions::default()
            };
            let r = run_with_options(
                Scenario::One,
                ctrl.as_mut(),
                &tuning,
                &model,
                &reference,
                &opts,
            )
            .unwrap();
            assert!(
                r.diverged.is_none(),
                "{} T_prev0 {t_prev}: {:?}",
                kind.name(),
                r.diverged
            );
            assert_eq!(
                r.metrics.solver_failures,
                0,
                "{} T_prev0 {t_prev}",
                kind.name()
            );
            let first = r.samples[0].thrust;
            assert!(
                (tuning.attitude.t_min..=tuning.attitude.t_max).contains(&first),
                "{} T_prev0 {t_prev}: first thrust {first}",
                kind.name()
            );
        }
    }
}
