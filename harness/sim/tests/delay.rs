//! Input-delay compensation (`quad_controller::delay`) through the in-process study: a loop
//! whose plant applies each command one sample late, as under a Jacobi master
//! (`quad_sim::RunOptions::plant_delay`, the hover command `(T_prev0, 0)` applied first), against
//! the Gauss-Seidel loop the controllers are designed for (`docs/design.md §7`). Release only.

use quad_controller::build::{build_controller, build_controller_with_delay, reference_for};
use quad_controller::{Controller, ControllerKind, DelayCompensated, ReferenceConfig, Tuning};
use quad_model::QuadParams;
use quad_sim::{RunOptions, RunResult, Scenario};
use std::sync::Arc;

struct Setup {
    tuning: Tuning,
    model: QuadParams,
    reference: Arc<quad_controller::Reference>,
}

fn setup() -> Setup {
    let tuning = Tuning::default_tuning();
    let model = QuadParams::default();
    let reference =
        Arc::new(reference_for(&tuning, &model, ReferenceConfig::default()).expect("reference"));
    Setup {
        tuning,
        model,
        reference,
    }
}

fn run(s: &Setup, sc: Scenario, ctrl: &mut dyn Controller, plant_delay: usize) -> RunResult {
    let opts = RunOptions {
        plant_delay,
        ..RunOptions::default()
    };
    quad_sim::run_with_options(sc, ctrl, &s.tuning, &s.model, &s.reference, &opts).expect("run")
}

/// Bit patterns of everything a run records but the wall times.
fn bits(r: &RunResult) -> Vec<u64> {
    let mut v = Vec::new();
    for x in &r.samples {
        for f in x
            .pos
            .iter()
            .chain(&x.pos_ref)
            .chain(&x.eta)
            .chain(&x.tau)
            .chain(&x.tau_prime.expect("tau'"))
            .chain(&[x.t, x.thrust, x.phi_star, x.theta_star])
        {
            v.push(f.to_bits());
        }
    }
    for w in &r.rows {
        for f in w.vel.iter().chain(&w.wind).chain(&w.diag.d_hat) {
            v.push(f.to_bits());
        }
    }
    v
}

/// The target of the brief: under the delayed loop, every controller with `input_delay = 1`
/// (default tuning) stays within 1.3x of its Gauss-Seidel IAE in both paper scenarios, with no
/// enforced violation and no solver failure the undelayed run does not have; and it does better
/// than the same controller uncompensated.
#[test]
#[cfg_attr(debug_assertions, ignore = "closed-loop runs are release-only")]
fn compensated_jacobi_loop_is_within_1_3x_of_gauss_seidel() {
    let s = setup();
    for kind in ControllerKind::ALL {
        for sc in Scenario::ALL {
            let build = |d: usize| {
                build_controller_with_delay(kind, &s.tuning, &s.model, s.reference.clone(), d)
                    .expect("controller")
            };
            let gs = run(&s, sc, build(0).as_mut(), 0);
            let late = run(&s, sc, build(0).as_mut(), 1);
            let comp = run(&s, sc, build(1).as_mut(), 1);
            let ratio = comp.metrics.iae / gs.metrics.iae;
            eprintln!(
                "{} scenario {}: IAE no delay {:.5}, delayed {:.5}, delayed + input_delay = 1 {:.5} (x{ratio:.3}); violations {} / {} / {}",
                kind.name(),
                sc.number(),
                gs.metrics.iae,
                late.metrics.iae,
                comp.metrics.iae,
                gs.metrics.violations,
                late.metrics.violations,
                comp.metrics.violations
            );
            for r in [&gs, &comp] {
                assert!(r.diverged.is_none(), "{:?}", r.diverged);
                assert_eq!(r.samples.len(), 1000);
            }
            assert!(
                ratio <= 1.3,
                "{} scenario {}: compensated IAE {} is {ratio:.3} x the undelayed {}",
                kind.name(),
                sc.number(),
                comp.metrics.iae,
                gs.metrics.iae
            );
            assert!(comp.metrics.violations <= gs.metrics.violations);
            assert!(comp.metrics.solver_failures <= gs.metrics.solver_failures);
            if sc == Scenario::One {
                assert!(
                    comp.metrics.iae < late.metrics.iae,
                    "{}: compensation does not help: {} vs {}",
                    kind.name(),
                    comp.metrics.iae,
                    late.metrics.iae
                );
            }
        }
    }
}

/// The same against a plant of another mass than the model's, `T_prev0` its hover: the MPC
/// controllers take that mass for their layers (docs/design.md §5.6) and the prediction of
/// `input_delay` takes it too. Measured through the FMUs before the prediction took it: `mpc_dob`
/// scenario 1 at x1.04, 0.0083 against 2.0e-5 undelayed (415x); now 1.01x.
#[test]
#[cfg_attr(debug_assertions, ignore = "closed-loop runs are release-only")]
fn compensated_jacobi_loop_is_within_1_3x_for_a_plant_of_another_mass() {
    let s = setup();
    for f in [0.98, 1.04] {
        let mut plant = s.model;
        plant.m *= f;
        for kind in [ControllerKind::Mpc, ControllerKind::MpcDob] {
            for sc in Scenario::ALL {
                let build = |d: usize| {
                    build_controller_with_delay(kind, &s.tuning, &s.model, s.reference.clone(), d)
                        .expect("controller")
                };
                let fly = |ctrl: &mut dyn Controller, plant_delay: usize| {
                    let opts = RunOptions {
                        plant_delay,
                        ..RunOptions::default()
                    };
                    quad_sim::run_with_options(sc, ctrl, &s.tuning, &plant, &s.reference, &opts)
                        .expect("run")
                };
                let gs = fly(build(0).as_mut(), 0);
                let comp = fly(build(1).as_mut(), 1);
                let ratio = comp.metrics.iae / gs.metrics.iae;
                eprintln!(
                    "mass x{f} {} scenario {}: IAE {:.3e} / {:.3e} (x{ratio:.3})",
                    kind.name(),
                    sc.number(),
                    gs.metrics.iae,
                    comp.metrics.iae
                );
                assert!(comp.diverged.is_none(), "{:?}", comp.diverged);
                assert_eq!(comp.metrics.violations, 0, "mass x{f} {}", kind.name());
                assert!(
                    ratio <= 1.3,
                    "mass x{f} {} scenario {}: compensated IAE {} is {ratio:.3} x the undelayed {}",
                    kind.name(),
                    sc.number(),
                    comp.metrics.iae,
                    gs.metrics.iae
                );
            }
        }
    }
}

/// `input_delay = 0` is today's controller, bitwise: through the builder, through an explicit
/// zero-delay wrapper, and through the study's general run with default options.
#[test]
#[cfg_attr(debug_assertions, ignore = "closed-loop runs are release-only")]
fn zero_input_delay_is_bitwise_identical() {
    let s = setup();
    for kind in ControllerKind::ALL {
        for sc in Scenario::ALL {
            let mut a = build_controller(kind, &s.tuning, &s.model, s.reference.clone())
                .expect("controller");
            let ra =
                quad_sim::run_with(sc, a.as_mut(), &s.tuning, &s.model, &s.reference).expect("run");
            let mut b =
                build_controller_with_delay(kind, &s.tuning, &s.model, s.reference.clone(), 0)
                    .expect("controller");
            let rb = run(&s, sc, b.as_mut(), 0);
            let inner = build_controller(kind, &s.tuning, &s.model, s.reference.clone())
                .expect("controller");
            let mut c = DelayCompensated::new(inner, &s.model, s.tuning.dt, 0).expect("wrapper");
            let rc = run(&s, sc, &mut c, 0);
            assert_eq!(
                bits(&ra),
                bits(&rb),
                "{} scenario {}",
                kind.name(),
                sc.number()
            );
            assert_eq!(
                bits(&ra),
                bits(&rc),
                "{} scenario {}",
                kind.name(),
                sc.number()
            );
        }
    }
}

/// Two samples of delay (a Jacobi master plus one sample of transport), compensated with
/// `input_delay = 2`: the baselines still track within 1.3x (the prediction is two steps of an
/// exact model in scenario 1, of a model with a learnt gust drag in scenario 2).
#[test]
#[cfg_attr(debug_assertions, ignore = "closed-loop runs are release-only")]
fn two_samples_of_delay_are_compensated_too() {
    let s = setup();
    for kind in [
        ControllerKind::Pid,
        ControllerKind::Lqr,
        ControllerKind::Se3,
    ] {
        for sc in Scenario::ALL {
            let build = |d: usize| {
                build_controller_with_delay(kind, &s.tuning, &s.model, s.reference.clone(), d)
                    .expect("controller")
            };
            let gs = run(&s, sc, build(0).as_mut(), 0);
            let comp = run(&s, sc, build(2).as_mut(), 2);
            let ratio = comp.metrics.iae / gs.metrics.iae;
            assert!(comp.diverged.is_none(), "{:?}", comp.diverged);
            assert!(
                ratio <= 1.3,
                "{} scenario {}: x{ratio:.3}",
                kind.name(),
                sc.number()
            );
            assert_eq!(comp.metrics.violations, gs.metrics.violations);
        }
    }
}
