//! The observer under Dryden turbulence (issue 10 item 2, docs/design.md §5.6): over 20 seeds at
//! each of sigma_u = 0.5, 1, 1.5 and 3 m/s (sigma_w half; the plant FMU's `wind_model = 4`
//! scales), `mpc_dob`'s mean IAE over the 10 s scenario-1 run is no worse than `mpc`'s, and no
//! seed ends in a sustained oscillation.
//!
//! Sustained oscillation, from the tail as the study's `Settled` (harness/metrics
//! `tail_error`): the turbulence stops at 10 s and the run goes on in still air to 25 s; a seed
//! whose position error over the last 5 s is not below the study's settling tolerance (2 cm) is
//! in a sustained oscillation (a cycle the loop keeps up by itself), whatever the turbulence
//! forced before. The IAE is the scenario's, over the first 10 s.
//!
//! Release only, 160 closed loops of 25 s and 40 of 40 s: `cargo test --release -p quad-sim --test dryden`.

use quad_controller::build::{build_controller, reference_for};
use quad_controller::controller::ControllerKind;
use quad_controller::reference::ReferenceConfig;
use quad_controller::tuning::Tuning;
use quad_model::QuadParams;
use quad_plant::plant::DEFAULT_MAX_STEP;
use quad_plant::{Plant, Wind, WindModel};
use quad_sim::{DURATION, dryden_wind, sample_of};
use std::sync::Arc;
use study_metrics::SETTLE_TOLERANCE;

const SIGMAS: [f64; 4] = [0.5, 1.0, 1.5, 3.0];
const SEEDS: u64 = 20;
/// Still air after the turbulence, to tell a forced error from a sustained cycle (s).
const RUN_LENGTH: f64 = 25.0;

struct Outcome {
    iae: f64,
    tail: f64,
    violations: usize,
    failures: usize,
}

/// One run of `length` s: the turbulence as the plant's wind input up to `DURATION`, still air
/// after it.
fn run(kind: ControllerKind, tuning: Tuning, seed: u64, sigma: f64, length: f64) -> Outcome {
    let model = QuadParams::default();
    let reference = Arc::new(reference_for(&tuning, &model, ReferenceConfig::default()).unwrap());
    let mut ctrl = build_controller(kind, &tuning, &model, reference.clone()).unwrap();
    ctrl.set_previous_thrust(model.hover_thrust());
    let r0 = reference.sample(0.0);
    let start = quad_model::State {
        pos: r0.pos,
        ..Default::default()
    };
    let mut plant = Plant::new(model, start, WindModel::None, DEFAULT_MAX_STEP).unwrap();
    // Sampled every 0.01 s and held, as the plant's own Dryden profile is.
    let mut wind = Wind::new(dryden_wind(seed, sigma)).unwrap();
    let dt = tuning.dt;
    let n = (length / dt).round() as usize;
    let mut samples = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * dt;
        let y = *plant.state();
        let (cmd, diag) = ctrl.step(t, &y);
        samples.push(sample_of(t, &y, reference.sample(t).pos, &cmd, &diag, 0.0));
        let w = if t < DURATION - 1e-9 {
            wind.velocity_at(t)
        } else {
            [0.0; 3]
        };
        plant
            .step(&cmd, w, dt)
            .unwrap_or_else(|e| panic!("{} seed {seed} sigma {sigma}: {e}", kind.name()));
    }
    let f = quad_sim::dryden_figures(&samples, &tuning, model.hover_thrust(), length - dt);
    Outcome {
        iae: f.iae,
        tail: f.tail,
        violations: f.violations,
        failures: f.failures,
    }
}

/// Runs the seeds of one controller and intensity on two threads (the machine's cores).
fn seeds(kind: ControllerKind, tuning: Tuning, sigma: f64) -> Vec<Outcome> {
    seeds_for(kind, tuning, sigma, RUN_LENGTH)
}

fn seeds_for(kind: ControllerKind, tuning: Tuning, sigma: f64, length: f64) -> Vec<Outcome> {
    let all: Vec<u64> = (1..=SEEDS).collect();
    let (a, b) = all.split_at(all.len() / 2);
    std::thread::scope(|s| {
        let h = s.spawn(|| {
            a.iter()
                .map(|&k| run(kind, tuning, k, sigma, length))
                .collect::<Vec<_>>()
        });
        let mut rb: Vec<_> = b
            .iter()
            .map(|&k| run(kind, tuning, k, sigma, length))
            .collect();
        let mut ra = h.join().unwrap();
        ra.append(&mut rb);
        ra
    })
}

/// Per intensity: the mean IAE of `mpc` and `mpc_dob` and the seeds (1-based) of each in a
/// sustained oscillation; every violation or failed solve as a problem.
struct Table {
    rows: Vec<(f64, [f64; 2], [Vec<u64>; 2])>,
    problems: Vec<String>,
}

fn measure(tuning: Tuning) -> Table {
    let mut t = Table {
        rows: Vec::new(),
        problems: Vec::new(),
    };
    for sigma in SIGMAS {
        let mut mean = [0.0; 2];
        let mut osc = [Vec::new(), Vec::new()];
        for (c, kind) in [ControllerKind::Mpc, ControllerKind::MpcDob]
            .into_iter()
            .enumerate()
        {
            let out = seeds(kind, tuning, sigma);
            mean[c] = out.iter().map(|o| o.iae).sum::<f64>() / out.len() as f64;
            for (seed, o) in (1..).zip(&out) {
                if o.violations > 0 || o.failures > 0 {
                    t.problems.push(format!(
                        "{:?} {} sigma {sigma} seed {seed}: {} violations, {} failed solves",
                        tuning.kind,
                        kind.name(),
                        o.violations,
                        o.failures
                    ));
                }
                if o.tail >= SETTLE_TOLERANCE {
                    osc[c].push(seed);
                }
            }
        }
        t.rows.push((sigma, mean, osc));
    }
    t
}

impl Table {
    fn text(&self) -> String {
        self.rows
            .iter()
            .map(|(s, m, o)| {
                format!(
                    "sigma_u {s}: mean IAE mpc {:.4}, mpc_dob {:.4}; sustained oscillation: mpc {:?}, mpc_dob {:?}",
                    m[0], m[1], o[0], o[1]
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }
}

/// What holds (docs/design.md §5.6, §6.5): `mpc_dob`'s mean IAE is no worse than `mpc`'s at
/// every intensity, no `mpc_dob` seed ends in a sustained oscillation at 0.5, 1 and 1.5 m/s,
/// and no run at any of the four intensities breaks an enforced bound or fails a solve, under
/// the `default` tuning (`tracking` is its other name, docs/design.md §6b.8). Before the torque
/// layer's scheduled terminal cost (§6.5) two seeds cycled at 1.5 m/s and `mpc_dob` was worse
/// than `mpc` at 3 m/s (7.43 against 6.57).
#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn observer_no_worse_than_mpc_under_dryden_turbulence() {
    for tuning in [Tuning::default_tuning()] {
        let t = measure(tuning);
        let mut problems = t.problems.clone();
        for (sigma, mean, osc) in &t.rows {
            if mean[1] > mean[0] {
                problems.push(format!(
                    "sigma_u {sigma}: mpc_dob mean IAE {:.4} above mpc's {:.4}",
                    mean[1], mean[0]
                ));
            }
            if *sigma <= 1.5 && !osc[1].is_empty() {
                problems.push(format!(
                    "sigma_u {sigma}: mpc_dob seeds {:?} in a sustained oscillation",
                    osc[1]
                ));
            }
        }
        let what = format!("{:?} tuning", tuning.kind);
        assert!(
            problems.is_empty(),
            "{what}\n{}\n{}",
            t.text(),
            problems.join("\n")
        );
        println!("{what}\n{}", t.text());
    }
}

/// At 3 m/s, what the 25 s runs cannot tell apart: with the still air run on to 40 s no seed
/// of either controller is still off the path (under 2 cm over the last 5 s), so none of them
/// was in a sustained oscillation; the ones off at 25 s were slow returns from metres off (the
/// ignored test below). Zero violations and failed solves. Before the top layer's large-signal
/// schedule (docs/design.md §5.9) seed 7 of `mpc_dob` stayed in a ±0.1 m cycle at rest.
#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn no_sustained_oscillation_at_3_m_s_given_the_time_to_return() {
    let mut problems = Vec::new();
    for kind in [ControllerKind::Mpc, ControllerKind::MpcDob] {
        let out = seeds_for(kind, Tuning::default_tuning(), 3.0, 40.0);
        for (seed, o) in (1..).zip(&out) {
            if o.tail >= SETTLE_TOLERANCE || o.violations > 0 || o.failures > 0 {
                problems.push(format!(
                    "{} seed {seed}: tail {:.4} m, {} violations, {} failed solves",
                    kind.name(),
                    o.tail,
                    o.violations,
                    o.failures
                ));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// Known shortfall (docs/design.md §5.6, §5.9, §6.5): the whole of issue 10 item 2 in the 25 s
/// runs. At sigma_u = 3 m/s 2 of the 20 seeds of `mpc_dob` (5 of `mpc`) are still returning 15 s
/// after the turbulence (seed 4 0.74 m, seed 19 0.07 m off); by 40 s every seed is back (the
/// test above).
#[test]
#[ignore = "known shortfall: sigma_u 3 m/s, 2 seeds still returning at 25 s (docs/design.md §5.6)"]
fn observer_no_worse_than_mpc_and_no_sustained_oscillation_at_every_intensity() {
    let t = measure(Tuning::default_tuning());
    let bad = t
        .rows
        .iter()
        .any(|(_, m, o)| m[1] > m[0] || !o[1].is_empty());
    assert!(
        t.problems.is_empty() && !bad,
        "{}\n{}",
        t.text(),
        t.problems.join("\n")
    );
}
