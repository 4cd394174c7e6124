//! Probe of the torque layer's braking options (docs/design.md §6): the measurements of the
//! two-layer horizontal cycle (docs/region-of-attraction.md, "Tried and rejected"; docs/design.md
//! §5.6, "Under Dryden turbulence") with the torque tuning changed from the environment, so an
//! option can be flown on and off without a shared probe knowing it.
//!
//! ```text
//! cargo run --release -p quad-sim --example torque_probe -- dryden mpc_dob 1.5 [SEEDS] [TRACE_SEED]
//! cargo run --release -p quad-sim --example torque_probe -- roa mpc dx dy dz dvx dvy dvz droll dpitch dyaw dp dq dr
//! cargo run --release -p quad-sim --example torque_probe -- combined      # COMBINED=n,seed
//! cargo run --release -p quad-sim --example torque_probe -- grid          # tests/roa.rs starts
//! cargo run --release -p quad-sim --example torque_probe -- scenarios
//! cargo run --release -p quad-sim --example torque_probe -- qp ETA0 RATE0 TARGET   # deg, deg/s
//! ```
//!
//! `scenarios` also prints the torque layer's iterations per step and median solve time; `qp`
//! solves the roll QP three times from one state toward a target held over the horizon and
//! prints the applied `tau'` and the plan (deg/s^2).
//!
//! The tuning is `quad_sim::probe_tuning` (TUNING, PROBE_SET, ...) with `TQ=name=value,...` on
//! its torque layer: `np`, `qa`, `qr` (stage angle and rate weights of roll and pitch), `qta`,
//! `qtr` (terminal), `qu`, `qdu`, `taup_max_deg` (a diagnostic: the bound is enforced), `lqr_qu`
//! (`terminal_lqr_qu`), `lqr_schedule` (`terminal_lqr_schedule`, 0 or 1), `lqr_hold`
//! (`terminal_lqr_hold`, s).
//!
//! Every mode counts the steps at which an applied roll or pitch `tau'` sat at its bound (within
//! 1e-9 relative, the schedule's test, docs/design.md §6.5): `at bound` (scenarios: also the
//! largest `|tau'| / taup_max`).
//! SEEDS: `1-20` (default) or a list `8,12,19`; TRACE_SEED prints that seed every 0.1 s from
//! 10 s on (`FROM=t`, `EVERY=samples`).

use quad_controller::build::{build_controller, reference_for};
use quad_controller::controller::ControllerKind;
use quad_controller::reference::ReferenceConfig;
use quad_controller::tuning::Tuning;
use quad_model::QuadParams;
use quad_plant::plant::DEFAULT_MAX_STEP;
use quad_plant::{Plant, Wind, WindModel};
use quad_sim::roa::{Perturbation, combined_full_starts, run_tuned};
use quad_sim::{DURATION, Scenario, bounds_of, dryden_wind, sample_of};
use std::sync::Arc;
use study_metrics::SETTLE_TOLERANCE;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// `probe_tuning` with the `TQ` settings on its torque layer.
fn tuning() -> Tuning {
    let mut t = quad_sim::probe_tuning().unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let q = &mut t.torque;
    if let Ok(set) = std::env::var("TQ") {
        for kv in set.split(',').filter(|s| !s.is_empty()) {
            let (k, v) = kv.split_once('=').expect("TQ: name=value");
            let v: f64 = v.parse().expect("TQ: number");
            match k {
                "np" => q.np = v as usize,
                "qa" => q.qx[..2].fill(v),
                "qr" => q.qx[3..5].fill(v),
                "qta" => q.qtx[..2].fill(v),
                "qtr" => q.qtx[3..5].fill(v),
                "qu" => q.qu[..2].fill(v),
                "qdu" => q.qdu[..2].fill(v),
                "taup_max_deg" => q.taup_max = v * DEG,
                "lqr_qu" => q.terminal_lqr_qu = v,
                "lqr_schedule" => q.terminal_lqr_schedule = v != 0.0,
                "lqr_hold" => q.terminal_lqr_hold = v,
                _ => panic!("TQ: no field {k}"),
            }
        }
    }
    t.validate().unwrap_or_else(|e| {
        eprintln!("tuning: {e}");
        std::process::exit(2)
    });
    t
}

const DRYDEN_LENGTH: f64 = 25.0;

/// Whether an applied roll or pitch `tau'` sits at the bound (the schedule's test in
/// `mpc/torque.rs`, docs/design.md §6.5).
fn at_bound(t: &Tuning, taup: &[f64; 3]) -> bool {
    taup[..2]
        .iter()
        .any(|v| v.abs() >= t.torque.taup_max * (1.0 - 1e-9))
}

/// As `examples/dryden_probe`: IAE over 10 s, tail error, enforced violations, failed solves,
/// fast-path fallbacks, steps with roll or pitch `tau'` at its bound.
fn dryden(kind: ControllerKind, seed: u64, sigma: f64, trace: bool) -> [f64; 6] {
    let tuning = tuning();
    let model = QuadParams::default();
    let reference = Arc::new(
        reference_for(&tuning, &model, ReferenceConfig::default()).expect("reference designs"),
    );
    let mut ctrl = build_controller(kind, &tuning, &model, reference.clone()).expect("controller");
    ctrl.set_previous_thrust(model.hover_thrust());
    let r0 = reference.sample(0.0);
    let start = quad_model::State {
        pos: r0.pos,
        ..Default::default()
    };
    let mut plant = Plant::new(model, start, WindModel::None, DEFAULT_MAX_STEP).expect("plant");
    let mut wind = Wind::new(dryden_wind(seed, sigma)).expect("wind");
    let dt = tuning.dt;
    let n = (DRYDEN_LENGTH / dt).round() as usize;
    let mut samples = Vec::with_capacity(n);
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    let from = env("FROM").unwrap_or(DURATION);
    let every = env("EVERY").unwrap_or(10.0) as usize;
    let mut fallbacks = 0u32;
    let mut bound_steps = 0u32;
    for k in 0..n {
        let t = k as f64 * dt;
        let y = *plant.state();
        let (cmd, diag) = ctrl.step(t, &y);
        fallbacks += diag.torque.fallbacks + diag.attitude.fallbacks;
        bound_steps += u32::from(at_bound(&tuning, &diag.tau_prime));
        let pos_ref = reference.sample(t).pos;
        if trace && k % every == 0 && t >= from - 1e-9 {
            println!(
                "t {t:5.2} e {:8.4} {:8.4} {:8.4}  eta {:6.3} {:6.3} deg  star {:6.3} {:6.3} deg  tau' {:7.2} {:7.2} deg/s2  T {:.3}  d {:6.3} {:6.3} {:6.3}  tq {:?}",
                y.pos[0] - pos_ref[0],
                y.pos[1] - pos_ref[1],
                y.pos[2] - pos_ref[2],
                y.eta[0].to_degrees(),
                y.eta[1].to_degrees(),
                diag.phi_star.to_degrees(),
                diag.theta_star.to_degrees(),
                diag.tau_prime[0].to_degrees(),
                diag.tau_prime[1].to_degrees(),
                cmd.thrust,
                diag.d_hat[0],
                diag.d_hat[1],
                diag.d_hat[2],
                diag.torque.status,
            );
        }
        samples.push(sample_of(t, &y, pos_ref, &cmd, &diag, 0.0));
        let w = if t < DURATION - 1e-9 {
            wind.velocity_at(t)
        } else {
            [0.0; 3]
        };
        if let Err(e) = plant.step(&cmd, w, dt) {
            eprintln!("seed {seed}: plant {e}");
            break;
        }
    }
    let hover = model.hover_thrust();
    let all = quad_sim::dryden_figures(&samples, &tuning, hover, DRYDEN_LENGTH - dt);
    if all.violations > 0 {
        let v = study_metrics::violations(&samples, &bounds_of(&tuning), hover);
        for (name, c) in &v.per_bound {
            println!("  seed {seed}: {name} {} (worst {:.3e})", c.count, c.worst);
        }
    }
    [
        all.iae,
        all.tail,
        all.violations as f64,
        all.failures as f64,
        fallbacks as f64,
        f64::from(bound_steps),
    ]
}

fn dryden_main(args: &[String]) {
    let kind = args
        .first()
        .and_then(|k| ControllerKind::from_name(k))
        .unwrap_or(ControllerKind::MpcDob);
    let sigma: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1.5);
    let seeds: Vec<u64> = match args.get(2).map(String::as_str) {
        None | Some("1-20") => (1..=20).collect(),
        Some(list) => list.split(',').filter_map(|s| s.parse().ok()).collect(),
    };
    let trace: Option<u64> = args.get(3).and_then(|s| s.parse().ok());
    let (a, b) = seeds.split_at(seeds.len() / 2);
    let out: Vec<(u64, [f64; 6])> = std::thread::scope(|s| {
        let h = s.spawn(|| {
            a.iter()
                .map(|&k| (k, dryden(kind, k, sigma, trace == Some(k))))
                .collect::<Vec<_>>()
        });
        let mut rb: Vec<_> = b
            .iter()
            .map(|&k| (k, dryden(kind, k, sigma, trace == Some(k))))
            .collect();
        let mut ra = h.join().unwrap_or_default();
        ra.append(&mut rb);
        ra
    });
    let mean = out.iter().map(|(_, o)| o[0]).sum::<f64>() / out.len().max(1) as f64;
    let osc: Vec<u64> = out
        .iter()
        .filter(|(_, o)| o[1] >= SETTLE_TOLERANCE)
        .map(|(k, _)| *k)
        .collect();
    let sum = |i: usize| out.iter().map(|(_, o)| o[i]).sum::<f64>();
    println!(
        "{} sigma_u {sigma}: mean IAE {mean:.4}, oscillating {osc:?}, violations {}, failed {}, fallbacks {}, at bound {} steps in {} seeds",
        kind.name(),
        sum(2),
        sum(3),
        sum(4),
        sum(5),
        out.iter().filter(|(_, o)| o[5] > 0.0).count()
    );
    for (k, o) in &out {
        if osc.contains(k) {
            println!("  seed {k}: IAE {:.4} tail {:.4} m", o[0], o[1]);
        }
    }
}

fn show(kind: ControllerKind, t: &Tuning, p: &Perturbation) -> bool {
    let (v, r) = run_tuned(kind, t, p).expect("run");
    let fb: u32 = r
        .rows
        .iter()
        .map(|row| row.diag.torque.fallbacks + row.diag.attitude.fallbacks)
        .sum();
    let bound = r
        .rows
        .iter()
        .filter(|row| at_bound(t, &row.diag.tau_prime))
        .count();
    if let Ok(every) = std::env::var("ROA_TRACE") {
        let every: usize = every.parse().expect("ROA_TRACE: samples");
        for row in r.rows.iter().step_by(every) {
            println!(
                "  t {:6.2} e {:7.3} {:7.3} {:7.3} eta {:6.2} {:6.2} star {:6.2} {:6.2} tau' {:7.2} {:7.2}",
                row.t,
                row.pos[0] - row.pos_ref[0],
                row.pos[1] - row.pos_ref[1],
                row.pos[2] - row.pos_ref[2],
                row.eta[0].to_degrees(),
                row.eta[1].to_degrees(),
                row.diag.phi_star.to_degrees(),
                row.diag.theta_star.to_degrees(),
                row.diag.tau_prime[0].to_degrees(),
                row.diag.tau_prime[1].to_degrees(),
            );
        }
    }
    // The size of a cycle that stays: the largest error over the last 5 s, per axis.
    let late = |i: usize| {
        r.rows
            .iter()
            .filter(|row| row.t >= r.rows.last().map_or(0.0, |l| l.t) - 5.0)
            .map(|row| (row.pos[i] - row.pos_ref[i]).abs())
            .fold(0.0, f64::max)
    };
    println!(
        "{:8} dp {:?} dv {:?} eta {:?} w {:?}: settled {} late {:.4} ({:.3} {:.3} {:.3}) iae {:.3} viol {} [{}] fail {} fallbacks {fb} at bound {bound}",
        kind.name(),
        p.dp.map(|v| (v * 1000.0).round() / 1000.0),
        p.dv.map(|v| (v * 1000.0).round() / 1000.0),
        p.deta_deg,
        p.dw_deg,
        v.settled(),
        v.late_max,
        late(0),
        late(1),
        late(2),
        v.iae,
        v.violations,
        v.broken,
        v.failures,
    );
    v.settled()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("dryden") => dryden_main(&args[1..]),
        Some("roa") => {
            let kind = ControllerKind::from_name(&args[1]).expect("kind");
            let v: Vec<f64> = args[2..]
                .iter()
                .map(|s| s.parse().expect("number"))
                .collect();
            let g = |i: usize| v.get(i).copied().unwrap_or(0.0);
            let p = Perturbation {
                dp: [g(0), g(1), g(2)],
                dv: [g(3), g(4), g(5)],
                deta_deg: [g(6), g(7), g(8)],
                dw_deg: [g(9), g(10), g(11)],
            };
            show(kind, &tuning(), &p);
        }
        Some("combined") => {
            let spec = std::env::var("COMBINED").unwrap_or_else(|_| "40,1".into());
            let (count, seed) = spec.split_once(',').unwrap_or((&spec, "1"));
            let t = tuning();
            let starts = combined_full_starts(
                &t,
                count.parse().expect("count"),
                seed.parse().expect("seed"),
            );
            let kinds = [ControllerKind::Mpc, ControllerKind::MpcDob];
            let (a, b) = starts.split_at(starts.len() / 2);
            let run = |ps: &[Perturbation]| {
                let mut ok = 0;
                for p in ps {
                    for kind in kinds {
                        ok += usize::from(show(kind, &t, p));
                    }
                }
                ok
            };
            let ok = std::thread::scope(|s| {
                let h = s.spawn(|| run(a));
                run(b) + h.join().unwrap_or(0)
            });
            println!("{ok}/{} settled", 2 * starts.len());
        }
        Some("grid") => {
            // The position and velocity starts of tests/roa.rs (1 m, 0.5 m/s in 26 directions).
            let t = tuning();
            let mut starts = Vec::new();
            let c = 1.0 / 3f64.sqrt();
            let tilt = |r: f64, p: f64| Perturbation {
                deta_deg: [r, p, 0.0],
                ..Default::default()
            };
            // The attitude, rate and combined starts of tests/roa.rs (examples/roa `corners`),
            // and the two full combined starts of its last test.
            starts.extend([
                Perturbation {
                    dw_deg: [10.0, -10.0, 10.0],
                    ..Default::default()
                },
                Perturbation {
                    dw_deg: [-10.0, -10.0, -10.0],
                    ..Default::default()
                },
                Perturbation {
                    dp: [0.5 * c; 3],
                    dv: [0.25 * c; 3],
                    deta_deg: [2.5, 2.5, 5.0],
                    dw_deg: [5.0; 3],
                },
                Perturbation {
                    dp: [c; 3],
                    dv: [0.5 * c; 3],
                    deta_deg: [5.0, 5.0, 0.0],
                    ..Default::default()
                },
                tilt(5.0, 5.0),
                tilt(-5.0, 5.0),
                tilt(5.0, -5.0),
                tilt(-5.0, -5.0),
                Perturbation {
                    deta_deg: [0.0, 0.0, 10.0],
                    ..Default::default()
                },
                Perturbation {
                    deta_deg: [0.0, 0.0, -10.0],
                    ..Default::default()
                },
                Perturbation {
                    dp: [c; 3],
                    dv: [0.5 * c; 3],
                    deta_deg: [-5.0, 5.0, -10.0],
                    dw_deg: [-10.0; 3],
                },
            ]);
            for d in quad_sim::roa::directions26() {
                starts.push(Perturbation {
                    dp: d,
                    ..Default::default()
                });
                starts.push(Perturbation {
                    dv: d.map(|c| 0.5 * c),
                    ..Default::default()
                });
            }
            let kinds = [ControllerKind::Mpc, ControllerKind::MpcDob];
            let (a, b) = starts.split_at(starts.len() / 2);
            let run = |ps: &[Perturbation]| {
                let mut ok = 0;
                for p in ps {
                    for kind in kinds {
                        ok += usize::from(show(kind, &t, p));
                    }
                }
                ok
            };
            let ok = std::thread::scope(|s| {
                let h = s.spawn(|| run(a));
                run(b) + h.join().unwrap_or(0)
            });
            println!("{ok}/{} settled", 2 * starts.len());
        }
        Some("scenarios") => {
            let t = tuning();
            for kind in [ControllerKind::Mpc, ControllerKind::MpcDob] {
                for sc in Scenario::ALL {
                    let r = quad_sim::run(sc, kind, &t).expect("run");
                    let fb: u32 = r
                        .rows
                        .iter()
                        .map(|row| row.diag.torque.fallbacks + row.diag.attitude.fallbacks)
                        .sum();
                    // The torque layer's work per step: iterations (three axes) and the
                    // median solve time.
                    let iters = r
                        .rows
                        .iter()
                        .map(|row| f64::from(row.diag.torque.iterations))
                        .sum::<f64>()
                        / r.rows.len().max(1) as f64;
                    let mut times: Vec<f64> = r
                        .rows
                        .iter()
                        .map(|row| row.diag.torque.solve_time)
                        .collect();
                    times.sort_by(f64::total_cmp);
                    let p50 = times.get(times.len() / 2).copied().unwrap_or(0.0);
                    // Whether nominal tracking reaches the tau' bound (the schedule's trigger).
                    let bound = r
                        .rows
                        .iter()
                        .filter(|row| at_bound(&t, &row.diag.tau_prime))
                        .count();
                    let peak = r
                        .rows
                        .iter()
                        .flat_map(|row| row.diag.tau_prime[..2].iter().map(|v| v.abs()))
                        .fold(0.0, f64::max)
                        / t.torque.taup_max;
                    println!(
                        "{:8} scenario {}: IAE {:.17} violations {} failed {} fallbacks {fb} torque iterations/step {iters:.2} solve p50 {:.1} us at bound {bound} max |tau'|/taup_max {peak:.3}",
                        kind.name(),
                        sc.number(),
                        r.metrics.iae,
                        r.metrics.violations,
                        r.metrics.solver_failures,
                        p50 * 1e6
                    );
                }
            }
        }
        Some("qp") => {
            use quad_controller::mpc::torque::{AxisInput, TorqueMpc};
            let t = tuning();
            let n = t.torque.np;
            let v: Vec<f64> = args[1..]
                .iter()
                .map(|s| s.parse().expect("qp ETA0 RATE0 TARGET: numbers"))
                .collect();
            assert!(v.len() >= 3, "qp ETA0 RATE0 TARGET");
            let mut m = TorqueMpc::new(&t.torque, t.dt, t.slack_weight, t.qp_solver).unwrap();
            let eta_ref = vec![v[2] * DEG; n];
            let z = vec![0.0; n];
            let inp = AxisInput {
                eta0: v[0] * DEG,
                rate0: v[1] * DEG,
                eta_ref: &eta_ref,
                rate_ref: &z,
                taup_ref: &z,
            };
            for _ in 0..3 {
                let (u, st) = m.step_axis(0, &inp);
                println!(
                    "u {:.4} deg/s2 {:?} plan {:?}",
                    u / DEG,
                    st.status,
                    m.plan(0)
                        .iter()
                        .map(|x| (x / DEG * 100.0).round() / 100.0)
                        .collect::<Vec<_>>()
                );
            }
        }
        _ => eprintln!("torque_probe dryden|roa|combined|scenarios ..."),
    }
}
