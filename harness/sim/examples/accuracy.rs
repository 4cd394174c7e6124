//! Where the nominal scenario error of `mpc`/`mpc_dob` comes from (issue 10 item 6,
//! docs/design.md §5.6 "Nominal accuracy"): the default tuning's two-layer controller on the
//! truth plant, with the inner loop replaced by an ideal one in several ways.
//!
//! ```text
//! cargo run --release -p quad-sim --example accuracy -- [SCENARIO] [KIND]
//! ```
//!
//! Modes (each a closed loop of the docs/design.md §7 protocol, IAE printed):
//! The tuning comes from the environment (`TUNING=tracking`, `SAMPLED_LEAD=x`, ...:
//! `quad_sim::probe_tuning`); the forced-angle modes are meant for the paper's form (planned angles held over their step).
//!
//! - `normal`: the shipped controller; also the torque layer's tracking error of the planned
//!   angle it aims at (`eta(k+1)` against `phi*_k(k+1)`) and of the flat reference angles.
//! - `held`: the plant's roll and pitch set to the first planned angles `phi*(k), theta*(k)`
//!   at every `t_k` with zero rates and no torque, so they are held over the step exactly as the
//!   top layer's model assumes (an inner loop consistent with the top layer).
//! - `ramp`: set to `phi*(k)` with the rate `(phi*(k+1) - phi*(k))/dt` and zero `tau'`: what a
//!   perfect follower of the torque layer's "same" alignment does (sample `k+1` at `phi*(k+1)`).
//! - `mid`: set to the mean of `phi*(k-1)` and `phi*(k)` at `t_k` with the rate
//!   `(phi*(k) - phi*(k-1))/dt`, i.e. the angle crosses `phi*(k)` at the middle of its step.
use quad_controller::build::reference_for;
use quad_controller::ctc::ctc_torque;
use quad_controller::mpc::TwoLayerMpc;
use quad_controller::{Controller, ReferenceConfig};
use quad_model::kinematics::eta_dot_from_omega;
use quad_model::{QuadParams, State, Wrench};
use quad_plant::Plant;
use quad_sim::Scenario;
use std::sync::Arc;

fn omega_from_eta_dot(eta: [f64; 3], eta_dot: [f64; 3]) -> [f64; 3] {
    let w = quad_model::kinematics::w_matrix(eta);
    quad_model::kinematics::mat_vec(&w, eta_dot)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenario = match args.get(1).map(String::as_str) {
        Some("2") => Scenario::Two,
        _ => Scenario::One,
    };
    let dob = args.get(2).map(String::as_str) != Some("mpc");
    let modes: Vec<String> = match args.get(3) {
        Some(m) => m.split(',').map(str::to_string).collect(),
        None => ["normal", "held", "ramp", "mid"]
            .map(str::to_string)
            .to_vec(),
    };
    // TUNING, PROBE_SET, SAMPLED_LEAD, ... (`quad_sim::probe_tuning`).
    let tuning = quad_sim::probe_tuning().unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let model = QuadParams::default();
    let reference = match reference_for(&tuning, &model, ReferenceConfig::default()) {
        Ok(r) => Arc::new(r),
        Err(e) => {
            eprintln!("reference: {e}");
            std::process::exit(1);
        }
    };
    for mode in &modes {
        let mut ctrl = match TwoLayerMpc::new(&tuning, &model, reference.clone(), dob) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("controller: {e}");
                std::process::exit(1);
            }
        };
        ctrl.set_previous_thrust(model.hover_thrust());
        let r0 = reference.sample(0.0);
        let init = State {
            pos: r0.pos,
            vel: [0.0; 3],
            eta: [0.0; 3],
            omega: [0.0; 3],
        };
        let mut plant = match Plant::new(
            model,
            init,
            scenario.wind(),
            quad_plant::plant::DEFAULT_MAX_STEP,
        ) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("plant: {e}");
                std::process::exit(1);
            }
        };
        let dt = tuning.dt;
        let n = (quad_sim::DURATION / dt).round() as usize;
        let mut iae = 0.0;
        let mut iae_axis = [0.0; 3];
        // Tracking of the torque layer: eta(k) against phi*_{k-1}(1) and against the flat
        // reference; and the first planned angle against the flat reference.
        let mut aim: Option<[f64; 2]> = None;
        let mut e_aim = [0.0f64; 2];
        let mut e_flat = [0.0f64; 2];
        let mut e_plan_flat = [0.0f64; 2];
        let mut e_aim_max = 0.0f64;
        let mut prev_plan: Option<[f64; 2]> = None;
        for k in 0..n {
            let t = k as f64 * dt;
            let y = *plant.state();
            let r = reference.sample(t);
            let e: [f64; 3] = std::array::from_fn(|i| y.pos[i] - r.pos[i]);
            iae += dt * e.iter().map(|v| v * v).sum::<f64>().sqrt();
            for (acc, ei) in iae_axis.iter_mut().zip(&e) {
                *acc += dt * ei.abs();
            }
            if let Some(a) = aim {
                for (c, acc) in e_aim.iter_mut().enumerate() {
                    let d = (y.eta[c] - a[c]).abs();
                    *acc += dt * d;
                    e_aim_max = e_aim_max.max(d);
                }
            }
            for (c, acc) in e_flat.iter_mut().enumerate() {
                *acc += dt * (y.eta[c] - r.eta[c]).abs();
            }
            let cmd = {
                let (cmd, _) = ctrl.step(t, &y);
                let plan = ctrl.attitude_plan();
                let p0 = [plan[0][1], plan[0][2]];
                let p1 = [plan[1][1], plan[1][2]];
                // The angle the torque layer aims at for t_{k+1}, and the flat angle at the time
                // the first planned angle stands for: held over [t_k, t_{k+1}] in the paper's
                // form, the sample at t_{k+1} with sampled angles (docs/design.md §5.8).
                let (aim_now, flat_at) = if tuning.attitude.sampled_angles {
                    (p0, reference.sample(t + dt).eta)
                } else {
                    (p1, r.eta)
                };
                for (c, acc) in e_plan_flat.iter_mut().enumerate() {
                    *acc += dt * (p0[c] - flat_at[c]).abs();
                }
                aim = Some(aim_now);
                let set = |eta: [f64; 2], rate: [f64; 2], plant: &mut Plant| {
                    let mut s = y;
                    s.eta = [eta[0], eta[1], y.eta[2]];
                    let ed = eta_dot_from_omega(y.eta, y.omega);
                    s.omega = omega_from_eta_dot(s.eta, [rate[0], rate[1], ed[2]]);
                    if let Err(e) = plant.set_state(s) {
                        eprintln!("set_state: {e}");
                        std::process::exit(1);
                    }
                    Wrench {
                        thrust: cmd.thrust,
                        tau: ctc_torque(&model, s.eta, [rate[0], rate[1], ed[2]], [0.0; 3]),
                    }
                };
                let out = match mode.as_str() {
                    "normal" => cmd,
                    "held" => set(p0, [0.0; 2], &mut plant),
                    "ramp" => set(
                        p0,
                        std::array::from_fn(|c| (p1[c] - p0[c]) / dt),
                        &mut plant,
                    ),
                    "mid" => {
                        let pp = prev_plan.unwrap_or(p0);
                        set(
                            std::array::from_fn(|c| 0.5 * (pp[c] + p0[c])),
                            std::array::from_fn(|c| (p0[c] - pp[c]) / dt),
                            &mut plant,
                        )
                    }
                    other => {
                        eprintln!("unknown mode {other}");
                        std::process::exit(2);
                    }
                };
                prev_plan = Some(p0);
                out
            };
            if let Err(e) = plant.step(&cmd, [0.0; 3], dt) {
                eprintln!("plant: {e}");
                std::process::exit(1);
            }
        }
        println!(
            "{mode:<7} IAE {iae:.6}  per axis {:.6} {:.6} {:.6}  |eta - aim| {:.3e} {:.3e} (max {:.2e} rad)  |eta - flat| {:.3e} {:.3e}  |phi*(k) - flat| {:.3e} {:.3e}",
            iae_axis[0],
            iae_axis[1],
            iae_axis[2],
            e_aim[0],
            e_aim[1],
            e_aim_max,
            e_flat[0],
            e_flat[1],
            e_plan_flat[0],
            e_plan_flat[1]
        );
    }
}
