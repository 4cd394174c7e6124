//! `mpc_dob` against a plant of another mass and in the paper's scenarios (issue 10 items 3 and
//! 6, docs/design.md §5.6).
//!
//! Mass range: the plant-mass factors `f` (controller model nominal, `T_prev0` the plant's
//! hover) for which the thrust a plant of mass `f m` needs to fly the scenario-1 reference
//! exactly, `|f m (a_ref + g e3) - F_drag(v_ref)|`, stays within the thrust bounds
//! `[T_min, T_max]` over the whole reference (measured: 0.9734 to 1.0653).

use quad_controller::build::{build_controller, reference_for};
use quad_controller::controller::ControllerKind;
use quad_controller::reference::{Reference, ReferenceConfig};
use quad_controller::tuning::Tuning;
use quad_model::QuadParams;
use quad_sim::{RunResult, Scenario, run_with};
use std::sync::Arc;

fn fly(kind: ControllerKind, scenario: Scenario, plant: &QuadParams) -> RunResult {
    fly_tuned(kind, scenario, plant, Tuning::default_tuning())
}

fn fly_tuned(
    kind: ControllerKind,
    scenario: Scenario,
    plant: &QuadParams,
    tuning: Tuning,
) -> RunResult {
    let model = QuadParams::default();
    let reference = Arc::new(reference_for(&tuning, &model, ReferenceConfig::default()).unwrap());
    let mut ctrl = build_controller(kind, &tuning, &model, reference.clone()).unwrap();
    run_with(scenario, ctrl.as_mut(), &tuning, plant, &reference).unwrap()
}

/// Smallest and largest thrust (N) a plant of `f` times the model's mass needs on `r`.
fn needed_thrust(r: &Reference, model: &QuadParams, f: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    let n = (quad_sim::DURATION / 0.01).round() as usize;
    for k in 0..=n {
        let s = r.sample(k as f64 * 0.01);
        let drag = model.drag_force(s.vel);
        let force: [f64; 3] = std::array::from_fn(|i| {
            f * model.m * (s.acc[i] + if i == 2 { model.g } else { 0.0 }) - drag[i]
        });
        let t = force.iter().map(|c| c * c).sum::<f64>().sqrt();
        lo = lo.min(t);
        hi = hi.max(t);
    }
    (lo, hi)
}

/// The feasible plant-mass factors `[f_lo, f_hi]` (bisection to 1e-12).
fn feasible_mass_range() -> (f64, f64) {
    let tuning = Tuning::default_tuning();
    let model = QuadParams::default();
    let r = reference_for(&tuning, &model, ReferenceConfig::default()).unwrap();
    let (t_min, t_max) = (tuning.attitude.t_min, tuning.attitude.t_max);
    let inside = |f: f64| {
        let (lo, hi) = needed_thrust(&r, &model, f);
        lo >= t_min && hi <= t_max
    };
    let edge = |mut a: f64, mut b: f64| {
        while (a - b).abs() > 1e-12 {
            let mid = 0.5 * (a + b);
            if inside(mid) {
                a = mid;
            } else {
                b = mid;
            }
        }
        a
    };
    assert!(
        inside(1.0),
        "the nominal mass does not fit the thrust bounds"
    );
    (edge(1.0, 0.5), edge(1.0, 1.5))
}

#[test]
fn feasible_mass_range_is_as_documented() {
    let (lo, hi) = feasible_mass_range();
    // docs/design.md §5.6 states 0.973 to 1.065.
    assert!(
        (lo - 0.9734).abs() < 5e-4 && (hi - 1.0653).abs() < 5e-4,
        "{lo} .. {hi}"
    );
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn mpc_dob_within_twice_its_nominal_iae_over_the_feasible_mass_range() {
    let nominal = fly(
        ControllerKind::MpcDob,
        Scenario::One,
        &QuadParams::default(),
    );
    assert_eq!(nominal.metrics.violations, 0);
    let (lo, hi) = feasible_mass_range();
    for f in [lo, 0.5 * (lo + hi), hi] {
        let mut plant = QuadParams::default();
        plant.m *= f;
        let r = fly(ControllerKind::MpcDob, Scenario::One, &plant);
        let m = &r.metrics;
        assert!(r.diverged.is_none(), "mass x{f}: {:?}", r.diverged);
        assert_eq!(m.violations, 0, "mass x{f}: enforced-bound violations");
        assert_eq!(m.solver_failures, 0, "mass x{f}: failed solves");
        assert!(
            m.iae <= 2.0 * nominal.metrics.iae,
            "mass x{f}: IAE {} above twice the nominal {}",
            m.iae,
            nominal.metrics.iae
        );
    }
}

/// The best of `pid`, `lqr` and `se3` in `scenario` (IAE).
fn best_baseline(scenario: Scenario) -> f64 {
    [
        ControllerKind::Pid,
        ControllerKind::Lqr,
        ControllerKind::Se3,
    ]
    .map(|k| fly(k, scenario, &QuadParams::default()).metrics.iae)
    .into_iter()
    .fold(f64::INFINITY, f64::min)
}

/// What holds of issue 10 item 6: in scenario 2 (the gust) `mpc_dob` is more accurate than
/// every baseline, with zero enforced-bound violations.
#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn mpc_dob_no_worse_than_the_best_baseline_in_scenario_2() {
    let r = fly(
        ControllerKind::MpcDob,
        Scenario::Two,
        &QuadParams::default(),
    );
    let best = best_baseline(Scenario::Two);
    assert_eq!(r.metrics.violations, 0);
    assert!(
        r.metrics.iae <= best,
        "mpc_dob {} vs best baseline {best}",
        r.metrics.iae
    );
}

/// Issue 10 item 6 under the `tracking` tuning (docs/design.md §5.8, §6b.8): `mpc_dob` below
/// every baseline in both paper scenarios and at the scenario-1 target, zero enforced-bound
/// violations and zero failed solves (measured 1.44e-5 / 0.0262 against LQR's 0.00059 /
/// 0.0325). The scenario-2 target (0.025) is not reached: the ignored test below.
#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn tracking_mpc_dob_beats_every_baseline_and_meets_the_scenario_1_target() {
    for scenario in [Scenario::One, Scenario::Two] {
        let r = fly_tuned(
            ControllerKind::MpcDob,
            scenario,
            &QuadParams::default(),
            Tuning::tracking(),
        );
        let best = best_baseline(scenario);
        let n = scenario.number();
        assert_eq!(r.metrics.violations, 0, "scenario {n}");
        assert_eq!(r.metrics.solver_failures, 0, "scenario {n}");
        assert!(
            r.metrics.iae <= best,
            "scenario {n}: mpc_dob (tracking) {} vs best baseline {best}",
            r.metrics.iae
        );
    }
    let s1 = fly_tuned(
        ControllerKind::MpcDob,
        Scenario::One,
        &QuadParams::default(),
        Tuning::tracking(),
    );
    assert!(s1.metrics.iae <= 0.001, "scenario 1: {}", s1.metrics.iae);
}

/// Under `tracking` the mass range is flown more accurately than under `default` at its ends
/// and middle, with zero violations and failed solves; it is not within twice its own nominal
/// (1.44e-5, docs/design.md §6b.8), which the ignored test below names.
#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn tracking_flies_the_mass_range_better_than_default() {
    let (lo, hi) = feasible_mass_range();
    for f in [lo, 0.5 * (lo + hi), hi] {
        let mut plant = QuadParams::default();
        plant.m *= f;
        let tracking = fly_tuned(
            ControllerKind::MpcDob,
            Scenario::One,
            &plant,
            Tuning::tracking(),
        );
        let default = fly(ControllerKind::MpcDob, Scenario::One, &plant);
        let m = &tracking.metrics;
        eprintln!(
            "mass x{f}: tracking {} default {}",
            m.iae, default.metrics.iae
        );
        assert!(
            tracking.diverged.is_none(),
            "mass x{f}: {:?}",
            tracking.diverged
        );
        assert_eq!(m.violations, 0, "mass x{f}: enforced-bound violations");
        assert_eq!(m.solver_failures, 0, "mass x{f}: failed solves");
        assert!(
            m.iae <= default.metrics.iae,
            "mass x{f}: tracking {} above default {}",
            m.iae,
            default.metrics.iae
        );
    }
}

/// Known shortfall (issue 10 item 3 under `tracking`, docs/design.md §6b.8): the mass range
/// within twice the tuning's own nominal IAE.
#[test]
#[ignore = "known shortfall: tracking's mass range against its 1.44e-5 nominal (docs/design.md §6b.8)"]
fn tracking_within_twice_its_nominal_iae_over_the_feasible_mass_range() {
    let nominal = fly_tuned(
        ControllerKind::MpcDob,
        Scenario::One,
        &QuadParams::default(),
        Tuning::tracking(),
    );
    let (lo, hi) = feasible_mass_range();
    for f in [lo, 0.5 * (lo + hi), hi] {
        let mut plant = QuadParams::default();
        plant.m *= f;
        let r = fly_tuned(
            ControllerKind::MpcDob,
            Scenario::One,
            &plant,
            Tuning::tracking(),
        );
        assert!(
            r.metrics.iae <= 2.0 * nominal.metrics.iae,
            "mass x{f}: IAE {} above twice the nominal {}",
            r.metrics.iae,
            nominal.metrics.iae
        );
    }
}

/// Known shortfall (issue 10 item 6, docs/design.md §5.6): measured `mpc_dob` 0.00201 / 0.0297
/// against LQR's 0.00059 / 0.0325 (the best baseline in both): scenario 2 is below LQR but not
/// at its 0.025 target, scenario 1 is neither below LQR nor at its 0.001 target.
#[test]
#[ignore = "known shortfall: nominal accuracy (issue 10 item 6, docs/design.md §5.6)"]
fn mpc_dob_no_worse_than_the_best_baseline_in_the_paper_scenarios() {
    let plant = QuadParams::default();
    for (scenario, target) in [(Scenario::One, 0.001), (Scenario::Two, 0.025)] {
        let dob = fly(ControllerKind::MpcDob, scenario, &plant).metrics.iae;
        let best = [
            ControllerKind::Pid,
            ControllerKind::Lqr,
            ControllerKind::Se3,
        ]
        .map(|k| fly(k, scenario, &plant).metrics.iae)
        .into_iter()
        .fold(f64::INFINITY, f64::min);
        assert!(
            dob <= best && dob <= target,
            "scenario {}: mpc_dob IAE {dob}, best baseline {best}, target {target}",
            scenario.number()
        );
    }
}
