//! `mpc_dob` against a plant of another mass and in the paper's scenarios (issue 10 items 3 and
//! 6, docs/design.md §5.6).
//!
//! Mass range: the plant-mass factors `f` (controller model nominal, `T_prev0` the plant's
//! hover) for which the thrust a plant of mass `f m` needs to fly the scenario-1 reference
//! exactly, `|f m (a_ref + g e3) - F_drag(v_ref)|`, stays within the thrust bounds
//! `[T_min, T_max]` and changes by at most `dT_max` per step over the whole reference
//! (measured: 0.9734 to 1.0528; the magnitude alone: to 1.0653). The controller takes the mass
//! `T_prev0 / g` (docs/design.md §5.6).

use quad_controller::build::{build_controller, reference_for};
use quad_controller::controller::ControllerKind;
use quad_controller::reference::{Reference, ReferenceConfig};
use quad_controller::tuning::Tuning;
use quad_model::QuadParams;
use quad_sim::{RunResult, Scenario, run_with};
use std::sync::Arc;

/// `kind` under the `default` tuning, its model nominal, flying `plant` in `scenario`.
fn fly(kind: ControllerKind, scenario: Scenario, plant: &QuadParams) -> RunResult {
    let tuning = Tuning::default_tuning();
    let model = QuadParams::default();
    let reference = Arc::new(reference_for(&tuning, &model, ReferenceConfig::default()).unwrap());
    let mut ctrl = build_controller(kind, &tuning, &model, reference.clone()).unwrap();
    run_with(scenario, ctrl.as_mut(), &tuning, plant, &reference).unwrap()
}

/// Smallest and largest thrust (N), and the largest change of thrust per step (N), a plant of
/// `f` times the model's mass needs on `r`.
fn needed_thrust(r: &Reference, model: &QuadParams, f: f64) -> (f64, f64, f64) {
    let (mut lo, mut hi, mut rate) = (f64::INFINITY, 0.0f64, 0.0f64);
    let n = (quad_sim::DURATION / 0.01).round() as usize;
    let mut prev: Option<f64> = None;
    for k in 0..=n {
        let s = r.sample(k as f64 * 0.01);
        let drag = model.drag_force(s.vel);
        let force: [f64; 3] = std::array::from_fn(|i| {
            f * model.m * (s.acc[i] + if i == 2 { model.g } else { 0.0 }) - drag[i]
        });
        let t = force.iter().map(|c| c * c).sum::<f64>().sqrt();
        lo = lo.min(t);
        hi = hi.max(t);
        if let Some(p) = prev {
            rate = rate.max((t - p).abs());
        }
        prev = Some(t);
    }
    (lo, hi, rate)
}

/// The plant-mass factors `[f_lo, f_hi]` (bisection to 1e-12) for which a plant of `f` times
/// the model's mass can fly the scenario-1 reference exactly: the thrust it needs stays in
/// `[T_min, T_max]` and, with `rate`, changes by at most `dT_max` per step.
fn feasible_mass_range_with(rate: bool) -> (f64, f64) {
    let tuning = Tuning::default_tuning();
    let model = QuadParams::default();
    let r = reference_for(&tuning, &model, ReferenceConfig::default()).unwrap();
    let a = &tuning.attitude;
    let inside = |f: f64| {
        let (lo, hi, dt) = needed_thrust(&r, &model, f);
        lo >= a.t_min && hi <= a.t_max && (!rate || dt <= a.dt_max)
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

/// The feasible range: both thrust bounds, the magnitude and the per-step rate.
fn feasible_mass_range() -> (f64, f64) {
    feasible_mass_range_with(true)
}

#[test]
fn feasible_mass_range_is_as_documented() {
    // docs/design.md §5.6: 0.9734 to 1.0528 under both thrust bounds; the magnitude alone
    // would allow up to 1.0653, where the reference needs a thrust rate 1.2 % above dT_max.
    let (lo, hi) = feasible_mass_range();
    assert!(
        (lo - 0.9734).abs() < 5e-4 && (hi - 1.0528).abs() < 5e-4,
        "{lo} .. {hi}"
    );
    let (lo_m, hi_m) = feasible_mass_range_with(false);
    assert!(
        (lo_m - lo).abs() < 1e-9 && (hi_m - 1.0653).abs() < 5e-4,
        "{lo_m} .. {hi_m}"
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
    let (_, hi_magnitude) = feasible_mass_range_with(false);
    for f in [lo, 0.5 * (lo + hi), hi, hi_magnitude] {
        let mut plant = QuadParams::default();
        plant.m *= f;
        let r = fly(ControllerKind::MpcDob, Scenario::One, &plant);
        let m = &r.metrics;
        eprintln!("mass x{f}: IAE {} (nominal {})", m.iae, nominal.metrics.iae);
        assert!(r.diverged.is_none(), "mass x{f}: {:?}", r.diverged);
        assert_eq!(m.violations, 0, "mass x{f}: enforced-bound violations");
        assert_eq!(m.solver_failures, 0, "mass x{f}: failed solves");
        // Past hi the reference needs more thrust rate than dT_max: no controller tracks it
        // exactly there, so only the bounds and the solves are asserted.
        if f <= hi {
            assert!(
                m.iae <= 2.0 * nominal.metrics.iae,
                "mass x{f}: IAE {} above twice the nominal {}",
                m.iae,
                nominal.metrics.iae
            );
        }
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

/// Issue 10 item 6 (docs/design.md §5.8): `mpc_dob` no worse than every baseline in both paper
/// scenarios and at both targets (scenario 1 <= 0.001, scenario 2 <= 0.025), zero enforced-bound
/// violations and zero failed solves (measured 1.43e-5 / 0.0224 against LQR's 0.00059 / 0.0325).
#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn mpc_dob_no_worse_than_the_best_baseline_and_at_the_targets_in_the_paper_scenarios() {
    for (scenario, target) in [(Scenario::One, 0.001), (Scenario::Two, 0.025)] {
        let r = fly(ControllerKind::MpcDob, scenario, &QuadParams::default());
        let best = best_baseline(scenario);
        let n = scenario.number();
        assert_eq!(r.metrics.violations, 0, "scenario {n}");
        assert_eq!(r.metrics.solver_failures, 0, "scenario {n}");
        assert!(
            r.metrics.iae <= best && r.metrics.iae <= target,
            "scenario {n}: mpc_dob {} vs best baseline {best}, target {target}",
            r.metrics.iae
        );
    }
}
