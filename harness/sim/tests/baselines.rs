//! Closed-loop behaviour of the PID, LQR and SE(3) baselines (`docs/design.md §7-8`) through the
//! in-process study: both scenarios, both tunings. Release only (`cargo test --release`): a debug
//! run of the 10 s scenarios is slow.

use quad_controller::build::reference_for;
use quad_controller::{
    Controller, ControllerKind, Lqr, Pid, PidGains, Reference, ReferenceConfig, Se3, Se3Gains,
    Tuning,
};
use quad_model::{QuadParams, State};
use quad_plant::{Plant, WindModel};
use quad_sim::{RunOptions, RunResult, Scenario};
use std::sync::Arc;
use study_metrics::violations;

/// The bounds the baselines enforce by construction (the clamp of every output): none of these
/// may ever be violated, whatever the tuning or the scenario.
const OUTPUT_BOUNDS: [&str; 12] = [
    "T",
    "dT",
    "phi*",
    "theta*",
    "dphi*",
    "dtheta*",
    "tau'_phi",
    "tau'_theta",
    "tau'_psi",
    "dtau'_phi",
    "dtau'_theta",
    "dtau'_psi",
];

fn report(r: &RunResult) {
    let m = &r.metrics;
    let per_bound: Vec<String> =
        violations(&r.samples, &quad_sim::bounds_of(&r.tuning), 0.5 * 9.81)
            .per_bound
            .iter()
            .map(|(n, c)| format!("{n}: {} (worst {:.3})", c.count, c.worst))
            .collect();
    println!(
        "{} scenario {} tuning {}: IAE {:.4}  RMSE {:.4}  max_err {:.4} m  violations {} (paper {})  worst {:.3}  effort {:.4}  step p50 {:.1} us  p99 {:.1} us  diverged {:?}  enforced per bound [{}]",
        r.kind.name(),
        r.scenario.number(),
        r.tuning.kind.name(),
        m.iae,
        m.rmse,
        m.max_err,
        m.violations,
        m.violations_paper,
        m.worst_violation,
        m.effort,
        m.step_us_p50,
        m.step_us_p99,
        r.diverged,
        per_bound.join(", ")
    );
}

fn assert_outputs_within_bounds(r: &RunResult) {
    let v = violations(&r.samples, &quad_sim::bounds_of(&r.tuning), 0.5 * 9.81);
    for (name, c) in &v.per_bound {
        assert!(
            !OUTPUT_BOUNDS.contains(&name.as_str()),
            "{} scenario {}: output bound {name} violated {} times (worst {})",
            r.kind.name(),
            r.scenario.number(),
            c.count,
            c.worst
        );
    }
}

/// The default tuning: every baseline tracks both scenarios to within 0.5 m, with every
/// output inside its enforced bound.
#[test]
#[cfg_attr(debug_assertions, ignore)]
fn baselines_track_both_scenarios() {
    let tuning = Tuning::default_tuning();
    for kind in [
        ControllerKind::Pid,
        ControllerKind::Lqr,
        ControllerKind::Se3,
    ] {
        for scenario in Scenario::ALL {
            let r = quad_sim::run(scenario, kind, &tuning).expect("study run");
            report(&r);
            assert!(
                r.diverged.is_none(),
                "{} scenario {} diverged: {:?}",
                kind.name(),
                scenario.number(),
                r.diverged
            );
            assert_eq!(r.samples.len(), 1000);
            assert!(
                r.metrics.max_err < 0.5,
                "{} scenario {}: max error {} m",
                kind.name(),
                scenario.number(),
                r.metrics.max_err
            );
            assert_outputs_within_bounds(&r);
        }
    }
}

/// The `paper` tuning must run and be reported (docs/design.md §6b), whatever it does; the baselines
/// still keep every output inside the (tighter) printed bounds.
#[test]
#[cfg_attr(debug_assertions, ignore)]
fn baselines_under_the_paper_tuning_keep_their_output_bounds() {
    let tuning = Tuning::paper();
    for kind in [
        ControllerKind::Pid,
        ControllerKind::Lqr,
        ControllerKind::Se3,
    ] {
        for scenario in Scenario::ALL {
            let r = quad_sim::run(scenario, kind, &tuning).expect("study run");
            report(&r);
            assert_outputs_within_bounds(&r);
        }
    }
}

/// Largest position error over `t >= 7 s` of a 10 s run from rest at `offset` from the reference
/// start, no wind (an error above 1 km, or a plant error, counts as infinite).
fn recovery(
    ctrl: &mut dyn Controller,
    reference: &Reference,
    tuning: &Tuning,
    offset: [f64; 3],
) -> f64 {
    let model = QuadParams::default();
    let r0 = reference.sample(0.0);
    let init = State {
        pos: std::array::from_fn(|i| r0.pos[i] + offset[i]),
        ..State::default()
    };
    let mut plant = Plant::new(model, init, WindModel::None, 1e-3).expect("plant");
    let mut worst = 0.0_f64;
    for k in 0..1000 {
        let t = k as f64 * tuning.dt;
        let y = *plant.state();
        let r = reference.sample(t);
        let err = (0..3)
            .map(|i| (y.pos[i] - r.pos[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        if err.is_nan() || err >= 1e3 {
            return f64::INFINITY;
        }
        if t >= 7.0 {
            worst = worst.max(err);
        }
        let (cmd, _) = ctrl.step(t, &y);
        if plant.step(&cmd, [0.0; 3], tuning.dt).is_err() {
            return f64::INFINITY;
        }
    }
    worst
}

fn gains(omega: f64, zeta: f64, omega_a: f64, zeta_a: f64) -> PidGains {
    let lambda = omega / 2.0;
    PidGains {
        pos_kp: [omega * omega + 2.0 * zeta * omega * lambda; 3],
        pos_kd: [lambda + 2.0 * zeta * omega; 3],
        pos_ki: [lambda * omega * omega; 3],
        att_kp: [omega_a * omega_a; 3],
        att_kd: [2.0 * zeta_a * omega_a; 3],
        ..PidGains::DEFAULT
    }
}

/// Least damping ratio of the horizontal cascade's poles, continuous-time approximation: the
/// roots of `s^5 + Kd_a s^4 + Kp_a s^3 + Kp_a (Kd s^2 + Kp s + Ki)` (position PID around the
/// attitude PD, `theta = a/g`, `x'' = g theta`).
fn cascade_damping(g: &PidGains) -> f64 {
    let (kp, kd, ki, ka, kr) = (
        g.pos_kp[0],
        g.pos_kd[0],
        g.pos_ki[0],
        g.att_kp[0],
        g.att_kd[0],
    );
    let c = [kr, ka, ka * kd, ka * kp, ka * ki];
    // Companion matrix of the monic polynomial.
    let mut m = nalgebra::DMatrix::<f64>::zeros(5, 5);
    for (j, cj) in c.iter().enumerate() {
        m[(0, j)] = -cj;
    }
    for i in 1..5 {
        m[(i, i - 1)] = 1.0;
    }
    m.complex_eigenvalues()
        .iter()
        .map(|s| -s.re / s.norm())
        .fold(f64::INFINITY, f64::min)
}

const OFFSETS: [f64; 3] = [0.1, 0.3, 1.0];

fn offset(d: f64) -> [f64; 3] {
    [d, -d, -0.5 * d]
}

/// The PID gain table of the `baselines` module docs, and the two claims it supports: the
/// default recovers from a 1 m offset, a faster pair that tracks the scenarios better does not
/// survive a 10 cm one.
#[test]
#[cfg_attr(debug_assertions, ignore)]
fn pid_gain_choice() {
    let tuning = Tuning::default_tuning();
    let model = QuadParams::default();
    let reference =
        Arc::new(reference_for(&tuning, &model, ReferenceConfig::default()).expect("reference"));
    assert_eq!(gains(1.0, 0.7, 5.0, 1.0), PidGains::DEFAULT);
    let sets = [
        (1.0, 0.7, 5.0, 1.0),
        (1.0, 0.7, 3.0, 1.0),
        (1.0, 0.7, 8.0, 1.0),
        (1.0, 1.0, 4.0, 1.0),
        (0.8, 0.7, 5.0, 1.0),
        (1.5, 0.7, 7.5, 1.0),
        (2.0, 0.9, 8.0, 0.8),
    ];
    println!(
        "| omega, zeta, omega_a, zeta_a | cascade damping | scen. 1 IAE | scen. 2 IAE | scen. 2 max err | max err after 7 s from d = 0.1 / 0.3 / 1 m |"
    );
    let mut table = Vec::new();
    for (w, z, wa, za) in sets {
        let g = gains(w, z, wa, za);
        let mut m = Vec::new();
        for scenario in Scenario::ALL {
            let mut c = Pid::with_gains(&tuning, &model, reference.clone(), g).expect("PID");
            m.push(
                quad_sim::run_with(scenario, &mut c, &tuning, &model, &reference)
                    .expect("run")
                    .metrics,
            );
        }
        let rec: Vec<f64> = OFFSETS
            .iter()
            .map(|&d| {
                let mut c = Pid::with_gains(&tuning, &model, reference.clone(), g).expect("PID");
                recovery(&mut c, &reference, &tuning, offset(d))
            })
            .collect();
        println!(
            "| {w}, {z}, {wa}, {za} | {:.2} | {:.4} | {:.3} | {:.3} m | {:.3} / {:.3} / {:.3} m |",
            cascade_damping(&g),
            m[0].iae,
            m[1].iae,
            m[1].max_err,
            rec[0],
            rec[1],
            rec[2]
        );
        table.push((m, rec));
    }
    let (m, rec) = &table[0];
    assert!(
        m[1].max_err < 0.5,
        "default: scenario 2 max error {}",
        m[1].max_err
    );
    assert!(rec[1] < 0.05 && rec[2] < 0.1, "default: recovery {rec:?}");
    let (m_fast, rec_fast) = &table[6];
    assert!(
        m_fast[1].iae < m[1].iae,
        "the fast pair should track scenario 2 better"
    );
    assert!(
        rec_fast[0] > 0.5,
        "the fast pair recovered from 10 cm: {rec_fast:?}"
    );
}

/// The clipped LQR tracks best of the baselines when started on the reference, and is linear
/// only within a fraction of a millimetre of it: from a 2 cm offset (in fact from 0.5 mm) it
/// falls into a growing saturated oscillation (reported in the `lqr` module docs).
#[test]
#[cfg_attr(debug_assertions, ignore)]
fn lqr_recovery_from_offsets() {
    let tuning = Tuning::default_tuning();
    let model = QuadParams::default();
    let reference =
        Arc::new(reference_for(&tuning, &model, ReferenceConfig::default()).expect("reference"));
    let mut rec = Vec::new();
    for d in [0.0002, 0.0005, 0.001, 0.002, 0.005, 0.02, 0.1, 1.0] {
        let mut c = Lqr::new(&tuning, &model, reference.clone()).expect("LQR");
        let e = recovery(&mut c, &reference, &tuning, offset(d));
        println!("LQR from d = {d} m: max error after 7 s {e:.4} m");
        rec.push(e);
    }
    assert!(rec[0] < 1e-3, "LQR from 0.2 mm: {}", rec[0]);
    assert!(rec[5] > 0.5, "LQR recovered from 2 cm: {}", rec[5]);
}

/// Least damping ratio of the SE(3) controller's horizontal cascade near hover, continuous-time
/// approximation: the roots of `s^4 + k_w s^3 + k_R s^2 + k_R (k_v s + k_x)` (PD position loop
/// around the PD attitude loop, `theta_d = a/g`, `x'' = g theta`).
fn se3_cascade_damping(g: &Se3Gains) -> f64 {
    let (kx, kv, kr, kw) = (g.kx[0], g.kv[0], g.kr[1], g.kw[1]);
    let c = [kw, kr, kr * kv, kr * kx];
    let mut m = nalgebra::DMatrix::<f64>::zeros(4, 4);
    for (j, cj) in c.iter().enumerate() {
        m[(0, j)] = -cj;
    }
    for i in 1..4 {
        m[(i, i - 1)] = 1.0;
    }
    m.complex_eigenvalues()
        .iter()
        .map(|s| -s.re / s.norm())
        .fold(f64::INFINITY, f64::min)
}

/// Offsets of the SE(3) gain table: the PID's three and the 5 cm of the outside measurement.
const SE3_OFFSETS: [f64; 4] = [0.05, 0.1, 0.3, 1.0];

/// RotorPy's `se3_control` defaults (per unit mass and inertia): `kp_pos = 6.5`,
/// `kd_pos = 4.0`, `kp_att = 544`, `kd_att = 46.64`.
const ROTORPY: Se3Gains = Se3Gains {
    kx: [6.5; 3],
    kv: [4.0; 3],
    kr: [544.0; 3],
    kw: [46.64; 3],
};

/// The SE(3) gain table of the `baselines` module docs, by the PID's procedure (pole placement
/// with bandwidth separation, then the fastest pair that still recovers from 0.3 m and 1 m
/// offsets, with the PID's thresholds), and the claims it supports: the default recovers, and
/// the fast pairs that track the scenarios better (the outside tester's 7.1 rad/s, RotorPy's
/// gains) do not survive a 5 cm offset once their outputs are saturated.
#[test]
#[cfg_attr(debug_assertions, ignore)]
fn se3_gain_choice() {
    let tuning = Tuning::default_tuning();
    let model = QuadParams::default();
    let reference =
        Arc::new(reference_for(&tuning, &model, ReferenceConfig::default()).expect("reference"));
    assert_eq!(Se3Gains::from_poles(1.4, 0.9, 6.0, 1.3), Se3Gains::DEFAULT);
    let sets: [(&str, Se3Gains); 7] = [
        ("1.4, 0.9, 6, 1.3 (default)", Se3Gains::DEFAULT),
        ("1.4, 0.9, 6, 1", Se3Gains::from_poles(1.4, 0.9, 6.0, 1.0)),
        ("1, 0.9, 5, 1", Se3Gains::from_poles(1.0, 0.9, 5.0, 1.0)),
        ("1.5, 0.9, 6, 1.2", Se3Gains::from_poles(1.5, 0.9, 6.0, 1.2)),
        ("2, 0.9, 8, 1", Se3Gains::from_poles(2.0, 0.9, 8.0, 1.0)),
        ("RotorPy (2.55, 0.78, 23.3, 1.0)", ROTORPY),
        (
            "7.07, 0.7, 30, 0.9",
            Se3Gains::from_poles(7.07, 0.7, 30.0, 0.9),
        ),
    ];
    println!(
        "| `omega, zeta, omega_a, zeta_a` | cascade damping | scen. 1 IAE | scen. 2 IAE | scen. 2 max err | from 5 cm: IAE, enforced violations | max err after 7 s from d = 0.05 / 0.1 / 0.3 / 1 m |"
    );
    let mut table = Vec::new();
    for (name, g) in sets {
        let mut m = Vec::new();
        for scenario in Scenario::ALL {
            let mut c = Se3::with_gains(&tuning, &model, reference.clone(), g).expect("SE(3)");
            let r = quad_sim::run_with(scenario, &mut c, &tuning, &model, &reference).expect("run");
            assert_outputs_within_bounds(&r);
            m.push(r.metrics);
        }
        let mut c = Se3::with_gains(&tuning, &model, reference.clone(), g).expect("SE(3)");
        let opts = RunOptions {
            offset: offset(0.05),
            ..RunOptions::default()
        };
        let off =
            quad_sim::run_with_options(Scenario::One, &mut c, &tuning, &model, &reference, &opts)
                .expect("run");
        assert_outputs_within_bounds(&off);
        let rec: Vec<f64> = SE3_OFFSETS
            .iter()
            .map(|&d| {
                let mut c = Se3::with_gains(&tuning, &model, reference.clone(), g).expect("SE(3)");
                recovery(&mut c, &reference, &tuning, offset(d))
            })
            .collect();
        println!(
            "| {name} | {:.2} | {:.5} | {:.4} | {:.3} m | {:.3}, {} | {:.4} / {:.4} / {:.4} / {:.4} m |",
            se3_cascade_damping(&g),
            m[0].iae,
            m[1].iae,
            m[1].max_err,
            off.metrics.iae,
            off.metrics.violations,
            rec[0],
            rec[1],
            rec[2],
            rec[3]
        );
        table.push((m, off.metrics, rec));
    }
    let (m, off, rec) = &table[0];
    assert!(
        m[1].max_err < 0.5,
        "default: scenario 2 max error {}",
        m[1].max_err
    );
    // The PID's recovery thresholds.
    assert!(rec[2] < 0.05 && rec[3] < 0.1, "default: recovery {rec:?}");
    assert!(rec[0] < 0.002, "default: recovery from 5 cm {}", rec[0]);
    assert_eq!(off.violations, 0, "default from 5 cm: enforced violations");
    // Less attitude damping, same bandwidths: the 1 m offset is lost.
    assert!(
        table[1].2[3] > 0.5,
        "zeta_a = 1 recovered from 1 m: {:?}",
        table[1].2
    );
    for (i, what) in [(5, "RotorPy"), (6, "7.1 rad/s")] {
        let (m_fast, _, rec_fast) = &table[i];
        assert!(
            m_fast[1].iae < m[1].iae && m_fast[0].iae < m[0].iae,
            "{what} should track both scenarios better"
        );
        assert!(
            rec_fast[0] > 0.5,
            "{what} recovered from 5 cm: {rec_fast:?}"
        );
    }
}

/// The default SE(3) controller from rest 5 cm (per horizontal axis, 2.5 cm vertically) off the
/// reference, in both scenarios: the run ends on the reference, every enforced bound holds at
/// every sample (the `tau'` it reports included), and the error is gone by half time.
#[test]
#[cfg_attr(debug_assertions, ignore)]
fn se3_recovers_from_a_5cm_offset_within_every_bound() {
    let tuning = Tuning::default_tuning();
    let model = QuadParams::default();
    let reference =
        Arc::new(reference_for(&tuning, &model, ReferenceConfig::default()).expect("reference"));
    for scenario in Scenario::ALL {
        let mut c = Se3::new(&tuning, &model, reference.clone()).expect("SE(3)");
        let opts = RunOptions {
            offset: offset(0.05),
            ..RunOptions::default()
        };
        let r = quad_sim::run_with_options(scenario, &mut c, &tuning, &model, &reference, &opts)
            .expect("run");
        report(&r);
        assert!(r.diverged.is_none(), "{:?}", r.diverged);
        assert_eq!(r.samples.len(), 1000);
        assert_eq!(r.metrics.violations, 0, "enforced violations");
        let late = r
            .samples
            .iter()
            .filter(|s| s.t >= 5.0)
            .map(|s| {
                (0..3)
                    .map(|i| (s.pos[i] - s.pos_ref[i]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max);
        println!(
            "scenario {}: max error after 5 s {late:.5} m",
            scenario.number()
        );
        let bound = if scenario == Scenario::One {
            0.005
        } else {
            0.3
        };
        assert!(
            late < bound,
            "scenario {}: max error after 5 s {late} m",
            scenario.number()
        );
    }
}
