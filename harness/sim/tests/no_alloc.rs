//! Issue item 6: no heap allocation per control step after initialisation.
//!
//! A counting global allocator watches closed-loop steps of every controller: none allocates.
//! The MPC layers solve on the dense active-set fast path (docs/design.md §12.1), which allocates
//! nothing. Clarabel 0.11's `solve()`, the fallback, allocates exactly once per call, inside the
//! solver: every solve resets its internal timer tree (`info.reset` clears the "solve" timer's
//! children, dropping the "IP iteration" timer's hash map, which the first timed section of the
//! iteration loop then allocates again). The timers are not optional in 0.11 and their fields
//! are private; a step that falls back therefore allocates once per Clarabel solve, which the
//! tests show exactly (and that no step of any tuning falls back in scenario 2).

use alloc_count::Counting;
use quad_controller::build::{build_controller_with_delay, reference_for};
use quad_controller::tuning::QpSolver;
use quad_controller::{ControllerKind, ReferenceConfig, Tuning};
use quad_model::{QuadParams, State};
use quad_plant::Plant;
use quad_sim::Scenario;
use std::sync::Arc;

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Runs `f` with counting on; returns (allocations, deallocations).
fn counted<R>(f: impl FnOnce() -> R) -> (R, u64, u64) {
    let (r, n) = alloc_count::counted(f);
    (r, n.allocs, n.frees)
}

/// A bare Clarabel QP, built once and re-solved: one allocation (and one free) per `solve()`.
#[test]
fn clarabel_solve_allocates_once_per_call() {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT};
    let p = CscMatrix::new(2, 2, vec![0, 1, 3], vec![0, 0, 1], vec![2.0, 0.5, 1.0]);
    let a = CscMatrix::new(2, 2, vec![0, 1, 2], vec![0, 1], vec![1.0, 1.0]);
    let settings = DefaultSettings {
        verbose: false,
        presolve_enable: false,
        ..DefaultSettings::default()
    };
    let mut s = DefaultSolver::new(
        &p,
        &[1.0, -1.0],
        &a,
        &[0.3, 0.3],
        &[NonnegativeConeT(2)],
        settings,
    )
    .unwrap();
    s.solve();
    for _ in 0..50 {
        let ((), allocs, frees) = counted(|| s.solve());
        assert_eq!(
            (allocs, frees),
            (1, 1),
            "Clarabel solve: allocations, frees"
        );
    }
}

/// As `per_step_allocations`, the controller built for `input_delay` (delay-compensated when
/// not 0; the plant is stepped without delay, which changes nothing for the allocations).
fn per_step_allocations_with_delay(
    kind: ControllerKind,
    steps: usize,
    input_delay: usize,
) -> Vec<(u64, u64)> {
    per_step(kind, &Tuning::default_tuning(), steps, input_delay)
        .into_iter()
        .map(|(a, f, _)| (a, f))
        .collect()
}

/// Allocations, frees and QP fallbacks (Clarabel solves) of each step, scenario 2.
fn per_step(
    kind: ControllerKind,
    tuning: &Tuning,
    steps: usize,
    input_delay: usize,
) -> Vec<(u64, u64, u64)> {
    per_step_from(kind, tuning, steps, input_delay, |_| {})
        .into_iter()
        .map(|(a, f, fb, _)| (a, f, fb))
        .collect()
}

/// As `per_step`, from the reference's first point changed by `perturb`; also whether the
/// step's roll or pitch `tau'` sat at its bound (where the torque layer's terminal cost
/// switches, docs/design.md §6.5).
fn per_step_from(
    kind: ControllerKind,
    tuning: &Tuning,
    steps: usize,
    input_delay: usize,
    perturb: impl Fn(&mut State),
) -> Vec<(u64, u64, u64, bool)> {
    let model = QuadParams::default();
    let reference =
        Arc::new(reference_for(tuning, &model, ReferenceConfig::default()).expect("reference"));
    let mut c =
        build_controller_with_delay(kind, tuning, &model, reference.clone(), input_delay).unwrap();
    let mut init = State {
        pos: reference.sample(0.0).pos,
        ..State::default()
    };
    perturb(&mut init);
    let mut plant = Plant::new(model, init, Scenario::Two.wind(), 1e-3).unwrap();
    let bound = tuning.torque.taup_max * (1.0 - 1e-9);
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let y = *plant.state();
        let ((cmd, d), allocs, frees) = counted(|| c.step(k as f64 * tuning.dt, &y));
        out.push((
            allocs,
            frees,
            u64::from(d.attitude.fallbacks + d.torque.fallbacks),
            d.tau_prime[..2].iter().any(|t| t.abs() >= bound),
        ));
        plant.step(&cmd, [0.0; 3], tuning.dt).unwrap();
    }
    out
}

/// A named start: its tuning and how it changes the state at the reference's first point.
type Start = (&'static str, Tuning, fn(&mut State));

/// Off the reference, where the loop rides its bounds: the torque layer's scheduled terminal
/// cost switches (docs/design.md §6.5) and the joins are designed and re-designed inside the
/// step (§4.6). 0.233 m off in x with no join (the old cycle's threshold), and the corner start
/// of 5 deg roll and pitch, 10 deg yaw, 10 deg/s on every axis (a start join no length makes
/// feasible, re-designed at 1 s and 2 s), and 1 m + 0.5 m/s along the diagonal (a start join):
/// no step allocates or falls back, and in the first two `tau'` does sit at its bound, so the
/// switch is exercised.
#[test]
fn mpc_steps_off_the_reference_allocate_nothing() {
    let mut no_join = Tuning::default_tuning();
    no_join.join_start = 0.0;
    no_join.replan_err = 0.0;
    let starts: [Start; 4] = [
        ("0.233 m, no join", no_join, |s| s.pos[0] += 0.233),
        ("corner", Tuning::default_tuning(), |s| {
            s.eta = [5.0, 5.0, 10.0].map(|v| v * std::f64::consts::PI / 180.0);
            s.omega = [10.0; 3].map(|v| v * std::f64::consts::PI / 180.0);
        }),
        ("corner, tracking", Tuning::tracking(), |s| {
            s.eta = [5.0, 5.0, 10.0].map(|v| v * std::f64::consts::PI / 180.0);
            s.omega = [10.0; 3].map(|v| v * std::f64::consts::PI / 180.0);
        }),
        ("1 m, 0.5 m/s diagonal", Tuning::default_tuning(), |s| {
            let c = 1.0 / 3f64.sqrt();
            for i in 0..3 {
                s.pos[i] += c;
                s.vel[i] += 0.5 * c;
            }
        }),
    ];
    for (what, tuning, perturb) in &starts {
        for kind in [ControllerKind::Mpc, ControllerKind::MpcDob] {
            let counts = per_step_from(kind, tuning, 2500, 0, perturb);
            for (k, &(a, f, fb, _)) in counts.iter().enumerate() {
                assert_eq!(
                    (a, f, fb),
                    (0, 0, 0),
                    "{} {what} step {k}: allocations, frees, fallbacks",
                    kind.name()
                );
            }
            // The diagonal start's join keeps the tilt off the tau' bound; the others ride it.
            let at_bound = counts.iter().filter(|c| c.3).count();
            if !what.starts_with("1 m") {
                assert!(
                    at_bound > 0,
                    "{} {what}: tau' never at its bound",
                    kind.name()
                );
            }
        }
    }
}

/// QP solves per step of the two-layer controller: attitude + three torque axes.
const SOLVES_PER_STEP: u64 = 4;

/// The fast path (docs/design.md §12.1) solves every QP of both tunings in scenario 2 (the gust
/// included) without a fallback, so an MPC step allocates nothing.
#[test]
fn mpc_steps_allocate_nothing() {
    for tuning in [
        Tuning::default_tuning(),
        Tuning::paper(),
        Tuning::tracking(),
    ] {
        for kind in [ControllerKind::Mpc, ControllerKind::MpcDob] {
            let counts = per_step(kind, &tuning, 1000, 0);
            for (k, &(a, f, fb)) in counts.iter().enumerate() {
                assert_eq!(
                    (a, f, fb),
                    (0, 0, 0),
                    "{} {:?} step {k}: allocations, frees, fallbacks",
                    kind.name(),
                    tuning.kind
                );
            }
        }
    }
}

/// With Clarabel alone each solve allocates once (its timers: `InnerTimer::reset` clears a
/// `HashMap`; Clarabel 0.11 has no switch for it): what the fast path removes.
#[test]
fn clarabel_path_allocates_once_per_solve() {
    let tuning = Tuning {
        qp_solver: QpSolver::Clarabel,
        ..Tuning::default_tuning()
    };
    for kind in [ControllerKind::Mpc, ControllerKind::MpcDob] {
        for (k, &(a, f, fb)) in per_step(kind, &tuning, 100, 0).iter().enumerate() {
            assert_eq!(
                (a, f, fb),
                (SOLVES_PER_STEP, SOLVES_PER_STEP, 0),
                "{} step {k}: allocations, frees, fallbacks",
                kind.name()
            );
        }
    }
}

#[test]
fn baseline_steps_do_not_allocate() {
    for tuning in [
        Tuning::default_tuning(),
        Tuning::paper(),
        Tuning::tracking(),
    ] {
        for kind in [
            ControllerKind::Pid,
            ControllerKind::Lqr,
            ControllerKind::Se3,
        ] {
            let counts = per_step(kind, &tuning, 200, 0);
            for (k, &(a, f, _)) in counts.iter().enumerate() {
                assert_eq!(
                    (a, f),
                    (0, 0),
                    "{} ({:?} tuning) step {k}: allocations, frees",
                    kind.name(),
                    tuning.kind
                );
            }
        }
    }
}

/// The delay compensation allocates nothing per step, around any controller.
#[test]
fn delay_compensated_steps_allocate_nothing_of_their_own() {
    for kind in ControllerKind::ALL {
        let counts = per_step_allocations_with_delay(kind, 100, quad_controller::MAX_INPUT_DELAY);
        for (k, &(a, f)) in counts.iter().enumerate() {
            assert_eq!(
                (a, f),
                (0, 0),
                "{} step {k}: allocations, frees",
                kind.name()
            );
        }
    }
}
