//! Gain study of the SE(3) baseline (`baselines::se3`): for each pole set `omega, zeta,
//! omega_a, zeta_a` (position and attitude loops), both scenarios from rest on the reference
//! and scenario 1 from rest at offsets `(d, -d, -d/2)` m.
//!
//! ```text
//! cargo run --release -p quad-controller --example se3_gains -- 1,0.9,5,1 2,0.9,8,1
//! ```

use quad_controller::build::reference_for;
use quad_controller::{ReferenceConfig, Se3, Se3Gains, Tuning};
use quad_model::QuadParams;
use quad_sim::{RunOptions, Scenario};
use std::process::ExitCode;
use std::sync::Arc;

const OFFSETS: [f64; 4] = [0.05, 0.1, 0.3, 1.0];

fn main() -> ExitCode {
    let sets: Vec<[f64; 4]> = std::env::args()
        .skip(1)
        .filter_map(|a| {
            let v: Vec<f64> = a.split(',').filter_map(|x| x.parse().ok()).collect();
            (v.len() == 4).then(|| [v[0], v[1], v[2], v[3]])
        })
        .collect();
    if sets.is_empty() {
        eprintln!("usage: se3_gains OMEGA,ZETA,OMEGA_A,ZETA_A ...");
        return ExitCode::FAILURE;
    }
    let tuning = Tuning::default_tuning();
    let model = QuadParams::default();
    let reference = match reference_for(&tuning, &model, ReferenceConfig::default()) {
        Ok(r) => Arc::new(r),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    println!(
        "| omega, zeta, omega_a, zeta_a | s1 IAE | s1 max | s2 IAE | s2 max | viol s1/s2 | from d = {OFFSETS:?} m: IAE / max err after 7 s / viol |"
    );
    for [w, z, wa, za] in sets {
        let gains = Se3Gains::from_poles(w, z, wa, za);
        let mut cells = Vec::new();
        let mut nominal = Vec::new();
        for sc in Scenario::ALL {
            let mut c = Se3::with_gains(&tuning, &model, reference.clone(), gains).expect("se3");
            let r = quad_sim::run_with(sc, &mut c, &tuning, &model, &reference).expect("run");
            nominal.push(r.metrics);
        }
        for d in OFFSETS {
            let mut c = Se3::with_gains(&tuning, &model, reference.clone(), gains).expect("se3");
            let opts = RunOptions {
                offset: [d, -d, -0.5 * d],
                ..RunOptions::default()
            };
            let r = quad_sim::run_with_options(
                Scenario::One,
                &mut c,
                &tuning,
                &model,
                &reference,
                &opts,
            )
            .expect("run");
            let late = r
                .samples
                .iter()
                .filter(|s| s.t >= 7.0)
                .map(|s| {
                    (0..3)
                        .map(|i| (s.pos[i] - s.pos_ref[i]).powi(2))
                        .sum::<f64>()
                        .sqrt()
                })
                .fold(0.0, f64::max);
            let late = if r.diverged.is_some() {
                f64::INFINITY
            } else {
                late
            };
            cells.push(format!(
                "{:.3} / {:.4} / {}",
                r.metrics.iae, late, r.metrics.violations
            ));
        }
        println!(
            "| {w}, {z}, {wa}, {za} | {:.5} | {:.5} | {:.4} | {:.4} | {}/{} | {} |",
            nominal[0].iae,
            nominal[0].max_err,
            nominal[1].iae,
            nominal[1].max_err,
            nominal[0].violations,
            nominal[1].violations,
            cells.join(" ; ")
        );
    }
    ExitCode::SUCCESS
}
