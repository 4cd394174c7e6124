//! Closed-loop acceptance of the two-layer MPC (issue item 10), through the in-process study
//! (docs/design.md §7: from rest, 10 s, dt 0.01 s). Release only: `cargo test --release -p quad-controller`.

use quad_controller::build::{build_controller, reference_for};
use quad_controller::{ControllerKind, ReferenceConfig, Tuning};
use quad_model::{QuadParams, State};
use quad_plant::Plant;
use quad_sim::{RunResult, Scenario};
use std::sync::Arc;

fn run(sc: Scenario, kind: ControllerKind, tuning: &Tuning) -> RunResult {
    let r = quad_sim::run(sc, kind, tuning).expect("study run");
    let m = &r.metrics;
    eprintln!(
        "scenario {} {} {}: IAE {:.4} RMSE {:.4} max {:.4} m, violations {} (paper {}), worst {:.2e}, failures {}, p50 {:.0} us{}",
        sc.number(),
        kind.name(),
        tuning.kind.name(),
        m.iae,
        m.rmse,
        m.max_err,
        m.violations,
        m.violations_paper,
        m.worst_violation,
        m.solver_failures,
        m.step_us_p50,
        r.diverged
            .as_ref()
            .map(|(t, w)| format!(", diverged at {t} s: {w}"))
            .unwrap_or_default()
    );
    r
}

fn assert_clean(r: &RunResult) {
    assert!(r.diverged.is_none(), "diverged: {:?}", r.diverged);
    assert_eq!(r.samples.len(), 1000, "the run must cover the 10 s");
    assert_eq!(
        r.metrics.violations, 0,
        "violations of the enforced bounds, worst {:.3e}",
        r.metrics.worst_violation
    );
    assert_eq!(r.metrics.solver_failures, 0, "solver failures");
}

#[test]
#[cfg_attr(debug_assertions, ignore = "closed-loop runs are release-only")]
fn mpc_scenario1_beats_the_paper() {
    let r = run(
        Scenario::One,
        ControllerKind::Mpc,
        &Tuning::default_tuning(),
    );
    assert_clean(&r);
    assert!(
        r.metrics.iae <= 0.0134,
        "IAE {} > paper 0.0134",
        r.metrics.iae
    );
}

#[test]
#[cfg_attr(debug_assertions, ignore = "closed-loop runs are release-only")]
fn mpc_dob_scenario1_beats_the_paper() {
    let r = run(
        Scenario::One,
        ControllerKind::MpcDob,
        &Tuning::default_tuning(),
    );
    assert_clean(&r);
    assert!(
        r.metrics.iae <= 0.0134,
        "IAE {} > paper 0.0134",
        r.metrics.iae
    );
}

#[test]
#[cfg_attr(debug_assertions, ignore = "closed-loop runs are release-only")]
fn mpc_dob_scenario2_rejects_the_gust() {
    let r = run(
        Scenario::Two,
        ControllerKind::MpcDob,
        &Tuning::default_tuning(),
    );
    assert_clean(&r);
    assert!(
        r.metrics.iae <= 0.2688,
        "IAE {} > paper 0.2688",
        r.metrics.iae
    );
    assert!(r.metrics.iae <= 0.10, "IAE {} > target 0.10", r.metrics.iae);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "closed-loop runs are release-only")]
fn mpc_scenario2_stays_close() {
    let r = run(
        Scenario::Two,
        ControllerKind::Mpc,
        &Tuning::default_tuning(),
    );
    assert_clean(&r);
    assert!(
        r.metrics.max_err < 0.15,
        "max error {} m >= 0.15 m",
        r.metrics.max_err
    );
}

/// The printed tuning must run (docs/design.md §6b) whatever it does: no crash, no NaN in what it
/// outputs, and a clean end (to 10 s or a marked divergence). Figures are printed only.
#[test]
#[cfg_attr(debug_assertions, ignore = "closed-loop runs are release-only")]
fn paper_tuning_runs_both_scenarios() {
    for sc in Scenario::ALL {
        for kind in [ControllerKind::Mpc, ControllerKind::MpcDob] {
            let r = run(sc, kind, &Tuning::paper());
            assert!(!r.samples.is_empty());
            for s in &r.samples {
                let finite = s.thrust.is_finite()
                    && s.tau.iter().all(|v| v.is_finite())
                    && s.phi_star.is_finite()
                    && s.theta_star.is_finite()
                    && s.tau_prime.is_some_and(|t| t.iter().all(|v| v.is_finite()));
                assert!(finite, "non-finite output at t = {}", s.t);
            }
            if r.diverged.is_none() {
                assert_eq!(r.samples.len(), 1000);
            }
            assert!(r.metrics.iae.is_finite());
        }
    }
}

/// Issue item 7: save after 300 steps, record 200 more; a fresh controller of the same
/// configuration loaded with the saved state reproduces them bitwise.
#[test]
fn save_load_continues_bitwise() {
    let model = QuadParams::default();
    let tuning = Tuning::default_tuning();
    let reference =
        Arc::new(reference_for(&tuning, &model, ReferenceConfig::default()).expect("reference"));
    for kind in [ControllerKind::Mpc, ControllerKind::MpcDob] {
        let mut a = build_controller(kind, &tuning, &model, reference.clone()).unwrap();
        let init = State {
            pos: reference.sample(0.0).pos,
            ..State::default()
        };
        let mut plant = Plant::new(model, init, Scenario::Two.wind(), 1e-3).unwrap();
        let dt = tuning.dt;
        for k in 0..300 {
            let (cmd, _) = a.step(k as f64 * dt, plant.state());
            plant.step(&cmd, [0.0; 3], dt).unwrap();
        }
        let saved = a.save_state();
        let plant_saved = plant.save_state();
        let mut first = Vec::new();
        for k in 300..500 {
            let (cmd, d) = a.step(k as f64 * dt, plant.state());
            first.push((cmd, d.phi_star, d.theta_star, d.tau_prime, d.d_hat));
            plant.step(&cmd, [0.0; 3], dt).unwrap();
        }
        let mut b = build_controller(kind, &tuning, &model, reference.clone()).unwrap();
        b.load_state(&saved).unwrap();
        plant.load_state(&plant_saved).unwrap();
        for (i, k) in (300..500).enumerate() {
            let (cmd, d) = b.step(k as f64 * dt, plant.state());
            let got = (cmd, d.phi_star, d.theta_star, d.tau_prime, d.d_hat);
            let want = first[i];
            let bits = |x: &(quad_model::Wrench, f64, f64, [f64; 3], [f64; 3])| -> Vec<u64> {
                [x.0.thrust, x.1, x.2]
                    .iter()
                    .chain(&x.0.tau)
                    .chain(&x.3)
                    .chain(&x.4)
                    .map(|v| v.to_bits())
                    .collect()
            };
            assert_eq!(
                bits(&got),
                bits(&want),
                "{}: step {k} differs after load",
                kind.name()
            );
            plant.step(&cmd, [0.0; 3], dt).unwrap();
        }
        // A state of the other kind or a truncated one is refused.
        assert!(b.load_state(&saved[..saved.len() - 1]).is_err());
    }
}

/// docs/design.md §9b: the default tuning's reference is the bound-aware spline (its 26 control points
/// are chosen so that the spline problem is feasible) and fits every enforced bound.
#[test]
fn default_reference_is_bound_aware_and_fits() {
    let model = QuadParams::default();
    let tuning = Tuning::default_tuning();
    let r = reference_for(&tuning, &model, ReferenceConfig::default()).unwrap();
    assert!(
        r.config().limits.any(),
        "fell back to the plain min-snap reference"
    );
    assert_eq!(r.config().n_ctrl, tuning.n_ctrl);
    let report = r.bound_report(tuning.dt);
    if let Err(e) = report.fits(&quad_sim::bounds_of(&tuning)) {
        panic!("{e}");
    }
}

/// A run that blows up ends cleanly: the study stops at the first non-finite command, keeps
/// the samples so far and reports an IAE padded with the last error to the full 10 s.
#[test]
fn a_diverging_run_ends_cleanly_with_its_figures() {
    use quad_controller::{Controller, ControllerError, Diagnostics};
    use quad_model::Wrench;
    struct Faulty(usize);
    impl Controller for Faulty {
        fn kind(&self) -> ControllerKind {
            ControllerKind::Pid
        }
        fn step(&mut self, _t: f64, _y: &State) -> (Wrench, Diagnostics) {
            self.0 += 1;
            // Hover (slightly too little thrust) for 50 steps, then a NaN command.
            let thrust = if self.0 > 50 { f64::NAN } else { 4.8 };
            (
                Wrench {
                    thrust,
                    tau: [0.0; 3],
                },
                Diagnostics::default(),
            )
        }
        fn set_previous_thrust(&mut self, _thrust: f64) {}
        fn reset(&mut self) {
            self.0 = 0;
        }
        fn save_state(&self) -> Vec<f64> {
            vec![self.0 as f64]
        }
        fn load_state(&mut self, s: &[f64]) -> Result<(), ControllerError> {
            self.0 = s[0] as usize;
            Ok(())
        }
    }
    let model = QuadParams::default();
    let tuning = Tuning::default_tuning();
    let reference = reference_for(&tuning, &model, ReferenceConfig::default()).unwrap();
    let r = quad_sim::run_with(Scenario::One, &mut Faulty(0), &tuning, &model, &reference).unwrap();
    let (t, why) = r.diverged.clone().expect("marked diverged");
    assert!(
        (t - 0.5).abs() < 1e-9 && why.contains("non-finite"),
        "{t} {why}"
    );
    assert_eq!(r.samples.len(), 50);
    let last = r.samples.last().unwrap();
    let last_err = (0..3)
        .map(|i| (last.pos[i] - last.pos_ref[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    let recorded: f64 = r
        .samples
        .iter()
        .map(|s| {
            0.01 * (0..3)
                .map(|i| (s.pos[i] - s.pos_ref[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .sum();
    assert!((r.metrics.iae - (recorded + 950.0 * 0.01 * last_err)).abs() < 1e-12);
    assert!(r.metrics.iae > recorded);
}

/// Why the default terminal velocity weight is 200 (`Tuning::default_tuning`): started 20 cm
/// off the reference (x + 0.2 m, y - 0.2 m, at rest), the loop converges instead of falling into
/// the saturated oscillation it showed with the printed weight of 1.
#[test]
#[cfg_attr(debug_assertions, ignore = "closed-loop runs are release-only")]
fn mpc_recovers_from_an_initial_offset() {
    let model = QuadParams::default();
    let tuning = Tuning::default_tuning();
    let reference = Arc::new(reference_for(&tuning, &model, ReferenceConfig::default()).unwrap());
    for kind in [ControllerKind::Mpc, ControllerKind::MpcDob] {
        let mut c = build_controller(kind, &tuning, &model, reference.clone()).unwrap();
        let mut pos = reference.sample(0.0).pos;
        pos[0] += 0.2;
        pos[1] -= 0.2;
        let mut plant = Plant::new(
            model,
            State {
                pos,
                ..State::default()
            },
            Scenario::One.wind(),
            1e-3,
        )
        .unwrap();
        let mut late_max: f64 = 0.0;
        for k in 0..1000 {
            let t = k as f64 * tuning.dt;
            let y = *plant.state();
            let r = reference.sample(t);
            let e = (0..3)
                .map(|i| (y.pos[i] - r.pos[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            if t >= 6.0 {
                late_max = late_max.max(e);
            }
            let (cmd, d) = c.step(t, &y);
            assert!(d.attitude.status != quad_controller::SolveStatus::Failed);
            plant.step(&cmd, [0.0; 3], tuning.dt).unwrap();
        }
        eprintln!("{}: max error after 6 s {late_max:.2e} m", kind.name());
        assert!(
            late_max < 0.01,
            "{}: still {late_max} m off after 6 s",
            kind.name()
        );
    }
}

/// Model-mass mismatch (README, "Model mismatch"): the plant at docs/design.md §2, the controller's model
/// mass at -4.8 % and +4.8 %. Started, as docs/design.md §7 says, at rest with the previous thrust at the
/// hover that held the vehicle (the plant's `m g`, `quad_sim::run_with`), `mpc_dob` stays offset-free
/// in both scenarios (measured: 0.023 / 0.016 in scenario 1, 0.055 / 0.047 in scenario 2). With
/// the model's own `m g` as previous thrust it was 14.1 / 5.2 in scenario 1, and no controller
/// can do better than about 1.7 / 0.18 from there under the 0.003 N thrust rate bound.
#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn mpc_dob_tolerates_a_five_percent_mass_error() {
    let tuning = Tuning::default_tuning();
    let plant = QuadParams::default();
    for f in [0.952, 1.048] {
        let mut model = plant;
        model.m = plant.m * f;
        let reference = Arc::new(
            reference_for(&tuning, &model, ReferenceConfig::default()).expect("reference"),
        );
        for sc in Scenario::ALL {
            let mut ctrl =
                build_controller(ControllerKind::MpcDob, &tuning, &model, reference.clone())
                    .expect("controller");
            let r =
                quad_sim::run_with(sc, ctrl.as_mut(), &tuning, &plant, &reference).expect("run");
            eprintln!(
                "mass x{f}: scenario {} mpc_dob IAE {:.4} max {:.4} m, violations {}, failures {}",
                sc.number(),
                r.metrics.iae,
                r.metrics.max_err,
                r.metrics.violations,
                r.metrics.solver_failures
            );
            assert_clean(&r);
            assert!(
                r.metrics.iae < 0.1,
                "mass x{f}, scenario {}: IAE {}",
                sc.number(),
                r.metrics.iae
            );
        }
    }
}
