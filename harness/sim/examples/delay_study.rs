//! Delayed-master study (`quad_controller::delay`): every controller in both scenarios under
//! the Gauss-Seidel loop (no delay), and under a loop whose plant applies each command `d`
//! samples late (`d = 1`: a Jacobi master), without and with `input_delay = d` compensation.
//!
//! ```text
//! cargo run --release -p quad-controller --example delay_study            # d = 1, default tuning
//! cargo run --release -p quad-controller --example delay_study -- 2        # d = 2
//! cargo run --release -p quad-controller --example delay_study -- 1 7      # Dryden W20 = 10 m/s, seed 7
//! ```
//!
//! With a seed, both scenarios' wind is replaced by Dryden turbulence at low altitude (6 m,
//! W20 = 10 m/s, 5 m/s convection), as in the README's turbulence runs.

use quad_controller::build::{build_controller, build_controller_with_delay, reference_for};
use quad_controller::{ControllerKind, ReferenceConfig, Tuning};
use quad_model::QuadParams;
use quad_plant::WindModel;
use quad_sim::{RunOptions, RunResult, Scenario};
use std::process::ExitCode;
use std::sync::Arc;

/// IAE of the positions against the reference of the sample before, the pairing of a Jacobi
/// master's record (its row at `t_k` holds the controller outputs of `t_{k-1}`, `x_ref` among
/// them).
fn iae_lagged(r: &RunResult, dt: f64) -> f64 {
    (0..r.rows.len())
        .map(|k| {
            let rf = r.rows[k.saturating_sub(1)].pos_ref;
            let p = r.rows[k].pos;
            (0..3).map(|i| (p[i] - rf[i]).powi(2)).sum::<f64>().sqrt() * dt
        })
        .sum()
}

fn cell(r: &RunResult) -> String {
    let div = if r.diverged.is_some() {
        " DIVERGED"
    } else {
        ""
    };
    format!(
        "{:.4} ({:.1} mm, {}){div}",
        r.metrics.iae,
        r.metrics.max_err * 1e3,
        r.metrics.violations
    )
}

fn main() -> ExitCode {
    let d: usize = match std::env::args().nth(1).map(|a| a.parse()) {
        None => 1,
        Some(Ok(d)) => d,
        Some(Err(e)) => {
            eprintln!("usage: delay_study [DELAY [DRYDEN_SEED]]: {e}");
            return ExitCode::FAILURE;
        }
    };
    let dryden: Option<u64> = match std::env::args().nth(2).map(|a| a.parse()) {
        None => None,
        Some(Ok(s)) => Some(s),
        Some(Err(e)) => {
            eprintln!("usage: delay_study [DELAY [DRYDEN_SEED]]: {e}");
            return ExitCode::FAILURE;
        }
    };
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
        "| controller | scenario | no delay | delay {d}, uncompensated | delay {d}, input_delay = {d} | ratio | uncompensated, against x_ref one sample late |"
    );
    println!("|---|---|---|---|---|---|---|");
    for kind in ControllerKind::ALL {
        for sc in Scenario::ALL {
            let run = |ctrl_delay: usize, plant_delay: usize| -> Result<RunResult, String> {
                let mut c = if ctrl_delay == 0 {
                    build_controller(kind, &tuning, &model, reference.clone())
                } else {
                    build_controller_with_delay(
                        kind,
                        &tuning,
                        &model,
                        reference.clone(),
                        ctrl_delay,
                    )
                }
                .map_err(|e| e.to_string())?;
                let opts = RunOptions {
                    plant_delay,
                    wind: dryden.map(|seed| {
                        WindModel::dryden_low_altitude(6.0, 10.0, [0.0; 3], 5.0, seed, 0.01)
                    }),
                    ..RunOptions::default()
                };
                quad_sim::run_with_options(sc, c.as_mut(), &tuning, &model, &reference, &opts)
                    .map_err(|e| e.to_string())
            };
            let (a, b, c) = match (run(0, 0), run(0, d), run(d, d)) {
                (Ok(a), Ok(b), Ok(c)) => (a, b, c),
                (a, b, c) => {
                    eprintln!("error: {:?} {:?} {:?}", a.err(), b.err(), c.err());
                    return ExitCode::FAILURE;
                }
            };
            println!(
                "| {} | {} | {} | {} | {} | {:.3} | {:.4} |",
                kind.name(),
                sc.number(),
                cell(&a),
                cell(&b),
                cell(&c),
                c.metrics.iae / a.metrics.iae,
                iae_lagged(&b, tuning.dt)
            );
        }
    }
    ExitCode::SUCCESS
}
