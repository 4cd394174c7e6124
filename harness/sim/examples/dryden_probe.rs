//! Probe of `tests/dryden.rs` (docs/design.md §5.6, "Under Dryden turbulence"): the same runs
//! (the turbulence up to 10 s, still air to 25 s, the tail over the last 5 s) for a chosen
//! controller, intensity and seeds, with the same figures, so a change can be measured on the
//! seeds that matter before the 160-run test.
//!
//! ```text
//! cargo run --release -p quad-sim --example dryden_probe -- mpc_dob 1.5 [SEEDS] [TRACE_SEED]
//! ```
//!
//! SEEDS: `1-20` (default) or a list `8,12,19`. With TRACE_SEED, that seed's roll, pitch,
//! planned angles, `tau'`, thrust, estimate and position error every 0.1 s from 10 s on
//! (`FROM=t` to start elsewhere); every enforced bound a seed breaks, by name; `VIOL=1`
//! also every sample near the torque layer's angle-change bound (realised, predicted, least).
//! The tuning comes from the environment (`TUNING=tracking`, `PROBE_SET=replan_err=0.2`,
//! `SAMPLED_LEAD=x`, ...: `quad_sim::probe_tuning`).
use quad_controller::build::{build_controller, reference_for};
use quad_controller::controller::ControllerKind;
use quad_controller::reference::ReferenceConfig;
use quad_model::QuadParams;
use quad_plant::plant::DEFAULT_MAX_STEP;
use quad_plant::{Plant, Wind, WindModel};
use quad_sim::{DURATION, bounds_of, dryden_wind, sample_of};
use std::sync::Arc;
use study_metrics::SETTLE_TOLERANCE;

const RUN_LENGTH: f64 = 25.0;

/// The run's length (s): `RUN=s` to look past the test's 25 s.
fn run_length() -> f64 {
    std::env::var("RUN")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(RUN_LENGTH)
}

/// IAE over 10 s, tail error, enforced violations and failed solves (as `tests/dryden.rs`).
fn run(kind: ControllerKind, seed: u64, sigma: f64, trace: bool) -> (f64, f64, usize, usize) {
    // TUNING, PROBE_SET, SAMPLED_LEAD, ... (`quad_sim::probe_tuning`).
    let tuning = quad_sim::probe_tuning().unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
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
    let n = (run_length() / dt).round() as usize;
    let mut samples = Vec::with_capacity(n);
    // FROM=t: the trace starts at t (s), 10 s by default.
    let from: f64 = std::env::var("FROM")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DURATION);
    let viol = std::env::var("VIOL").is_ok_and(|v| v == "1");
    let mut taup_prev = [0.0; 3];
    for k in 0..n {
        let t = k as f64 * dt;
        let y = *plant.state();
        let (cmd, diag) = ctrl.step(t, &y);
        let pos_ref = reference.sample(t).pos;
        if trace && k % 10 == 0 && t >= from - 1e-9 {
            println!(
                "t {t:5.2} e {:8.4} {:8.4} {:8.4}  eta {:6.3} {:6.3} deg  star {:6.3} {:6.3} deg  tau' {:7.2} {:7.2} deg/s2  T {:.3}  d {:6.3} {:6.3} {:6.3}",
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
                diag.d_hat[2]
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
        if trace && viol {
            // VIOL=1: every sample whose roll/pitch change comes within 1e-4 of the torque
            // layer's per-step bound: the realised change, the torque layer's own ZOH prediction
            // of it (`eta_dot dt + tau' dt^2/2`) and the least change the hard `tau'` bounds
            // allow from this state (all relative to the bound, minus 1).
            let yn = plant.state();
            let rate = quad_model::kinematics::eta_dot_from_omega(y.eta, y.omega);
            let tq = &tuning.torque;
            for ax in 0..2 {
                let real = yn.eta[ax] - y.eta[ax];
                if real.abs() < tq.dangle_max * (1.0 - 1e-4) {
                    continue;
                }
                let tp = diag.tau_prime[ax];
                let lo = (-tq.taup_max).max(taup_prev[ax] - tq.dtaup_max);
                let hi = tq.taup_max.min(taup_prev[ax] + tq.dtaup_max);
                let dz = |u: f64| rate[ax] * dt + 0.5 * dt * dt * u;
                let least = if dz(lo) * dz(hi) <= 0.0 {
                    0.0
                } else {
                    dz(lo).abs().min(dz(hi).abs())
                };
                let b = tq.dangle_max;
                println!(
                    "  t {t:6.2} ax {ax}: real {:+.3e} zoh {:+.3e} least {:+.3e}  tau' {:8.3} deg/s2 window [{:8.3}, {:8.3}]",
                    real.abs() / b - 1.0,
                    dz(tp).abs() / b - 1.0,
                    least / b - 1.0,
                    tp.to_degrees(),
                    lo.to_degrees(),
                    hi.to_degrees()
                );
            }
        }
        taup_prev = diag.tau_prime;
    }
    let hover = model.hover_thrust();
    let all = quad_sim::dryden_figures(&samples, &tuning, hover, run_length() - dt);
    if all.violations > 0 {
        let v = study_metrics::violations(&samples, &bounds_of(&tuning), hover);
        for (name, c) in &v.per_bound {
            println!("  seed {seed}: {name} {} (worst {:.3e})", c.count, c.worst);
        }
    }
    (all.iae, all.tail, all.violations, all.failures)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = args
        .get(1)
        .and_then(|k| ControllerKind::from_name(k))
        .unwrap_or(ControllerKind::MpcDob);
    let sigma: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1.5);
    let seeds: Vec<u64> = match args.get(3).map(String::as_str) {
        None | Some("1-20") => (1..=20).collect(),
        Some(list) => list.split(',').filter_map(|s| s.parse().ok()).collect(),
    };
    let trace: Option<u64> = args.get(4).and_then(|s| s.parse().ok());
    let (a, b) = seeds.split_at(seeds.len() / 2);
    let out: Vec<(u64, (f64, f64, usize, usize))> = std::thread::scope(|s| {
        let h = s.spawn(|| {
            a.iter()
                .map(|&k| (k, run(kind, k, sigma, trace == Some(k))))
                .collect::<Vec<_>>()
        });
        let mut rb: Vec<_> = b
            .iter()
            .map(|&k| (k, run(kind, k, sigma, trace == Some(k))))
            .collect();
        let mut ra = h.join().unwrap_or_default();
        ra.append(&mut rb);
        ra
    });
    let mean = out.iter().map(|(_, o)| o.0).sum::<f64>() / out.len().max(1) as f64;
    let osc: Vec<u64> = out
        .iter()
        .filter(|(_, o)| o.1 >= SETTLE_TOLERANCE)
        .map(|(k, _)| *k)
        .collect();
    let bad: Vec<String> = out
        .iter()
        .filter(|(_, o)| o.2 > 0 || o.3 > 0)
        .map(|(k, o)| format!("seed {k}: {} violations, {} failed", o.2, o.3))
        .collect();
    println!(
        "{} sigma_u {sigma}: mean IAE {mean:.4}, oscillating {osc:?}, {bad:?}",
        kind.name()
    );
    // ALL=1: every seed, not only the oscillating ones.
    let all = std::env::var("ALL").is_ok_and(|v| v == "1");
    for (k, o) in &out {
        if all || osc.contains(k) {
            println!("  seed {k}: IAE {:.4} tail {:.4} m", o.0, o.1);
        }
    }
}
