//! Printed bench of the control step (issue item 11): the full two-layer step and each layer,
//! median and p99 over the closed-loop scenarios, plus heap allocations per step.
//!
//! `cargo bench -p quad-sim --bench controller_step` (add `-- --quick` for one pass,
//! `-- --setup-only` for the set-up section alone).
//! `min` is the fastest step: on a shared machine it is the best estimate of the uncontended cost.
//! Timings come from closed-loop runs, so each step solves a realistic QP (an open-loop
//! repetition of one state would time a single warm case). Targets (issue: performance): full
//! `mpc_dob` step p50 <= 50 us and p99 <= 250 us on the 2-core development machine (paper: 61 ms
//! in MATLAB/YALMIP). `fallbacks`: QPs the fast path left to Clarabel (docs/design.md §12.1).

use quad_controller::build::{build_controller, reference_for};
use quad_controller::{ControllerKind, ReferenceConfig, Tuning};
use quad_model::{QuadParams, State};
use quad_plant::Plant;
use quad_sim::Scenario;
use std::sync::Arc;
use std::time::Instant;

#[global_allocator]
static GLOBAL: alloc_count::Counting = alloc_count::Counting;

fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let rank = ((p / 100.0) * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

fn main() -> Result<(), String> {
    let quick = std::env::args().any(|a| a == "--quick");
    let passes = if quick { 1 } else { 3 };
    let model = QuadParams::default();
    setup_times(&model, if quick { 3 } else { 10 })?;
    // `--setup-only`: the set-up section alone (for profiling it, e.g. under callgrind).
    if std::env::args().any(|a| a == "--setup-only") {
        return Ok(());
    }
    // `tracking` is `default` under another name (docs/design.md §6b.8).
    for tuning in [Tuning::default_tuning(), Tuning::paper()] {
        let reference = Arc::new(
            reference_for(&tuning, &model, ReferenceConfig::default())
                .or_else(|_| {
                    quad_controller::Reference::new(
                        &ReferenceConfig {
                            n_ctrl: tuning.n_ctrl,
                            ..ReferenceConfig::default()
                        },
                        &model,
                    )
                    .map_err(Into::into)
                })
                .map_err(|e: quad_controller::ControllerError| e.to_string())?,
        );
        for kind in ControllerKind::ALL {
            let (mut full, mut att, mut tq) = (Vec::new(), Vec::new(), Vec::new());
            let (mut allocs, mut steps, mut fallbacks) = (0u64, 0u64, 0u64);
            let (mut att_iter, mut tq_iter, mut att_iter_max) = (0u64, 0u64, 0u32);
            for _ in 0..passes {
                for sc in Scenario::ALL {
                    let mut ctrl = build_controller(kind, &tuning, &model, reference.clone())
                        .map_err(|e| e.to_string())?;
                    let r0 = reference.sample(0.0);
                    let init = State {
                        pos: r0.pos,
                        ..State::default()
                    };
                    let mut plant =
                        Plant::new(model, init, sc.wind(), 1e-3).map_err(|e| e.to_string())?;
                    for k in 0..1000 {
                        let y = *plant.state();
                        let ((cmd, d, el), n) = alloc_count::counted(|| {
                            let t0 = Instant::now();
                            let (cmd, d) = ctrl.step(k as f64 * tuning.dt, &y);
                            (cmd, d, t0.elapsed().as_secs_f64())
                        });
                        // The first step may fill lazily sized buffers; count from the second.
                        if k > 0 {
                            allocs += n.allocs;
                            steps += 1;
                        }
                        fallbacks += u64::from(d.attitude.fallbacks + d.torque.fallbacks);
                        att_iter += u64::from(d.attitude.iterations);
                        att_iter_max = att_iter_max.max(d.attitude.iterations);
                        tq_iter += u64::from(d.torque.iterations);
                        full.push(el * 1e6);
                        att.push(d.attitude.solve_time * 1e6);
                        tq.push(d.torque.solve_time * 1e6);
                        if plant.step(&cmd, [0.0; 3], tuning.dt).is_err() {
                            break;
                        }
                    }
                }
            }
            println!(
                "{:<8} {:<8} full step p50 {:>7.1} us p99 {:>7.1} us max {:>7.1} min {:>6.1} | attitude p50 {:>7.1} p99 {:>7.1} min {:>6.1} iterations mean {:.1} max {} | torque (3 axes) p50 {:>7.1} p99 {:>7.1} min {:>6.1} iterations mean {:.1} | allocations/step {:.2} | fallbacks {}",
                tuning.kind.name(),
                kind.name(),
                pct(&mut full, 50.0),
                pct(&mut full, 99.0),
                pct(&mut full, 100.0),
                pct(&mut full, 0.0),
                pct(&mut att, 50.0),
                pct(&mut att, 99.0),
                pct(&mut att, 0.0),
                att_iter as f64 / full.len().max(1) as f64,
                att_iter_max,
                pct(&mut tq, 50.0),
                pct(&mut tq, 99.0),
                pct(&mut tq, 0.0),
                tq_iter as f64 / full.len().max(1) as f64,
                allocs as f64 / steps.max(1) as f64,
                fallbacks
            );
        }
    }
    Ok(())
}

/// Set-up (issue: performance, item 4): the bound-aware reference design and building each
/// controller on it, median and max over `reps` repetitions. Target: both within 5 ms together.
fn setup_times(model: &QuadParams, reps: usize) -> Result<(), String> {
    let tuning = Tuning::default_tuning();
    let mut design = Vec::new();
    let mut reference = None;
    for _ in 0..reps {
        let t0 = Instant::now();
        let r =
            reference_for(&tuning, model, ReferenceConfig::default()).map_err(|e| e.to_string())?;
        design.push(t0.elapsed().as_secs_f64() * 1e3);
        reference = Some(Arc::new(r));
    }
    let reference = reference.ok_or("no repetition")?;
    // Median, max and min (the fastest: on a shared machine the best estimate of the
    // uncontended cost).
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2], v[v.len() - 1], v[0])
    };
    let (d50, dmax, dmin) = med(&mut design);
    print!(
        "set-up (default tuning): reference design median {d50:.2} ms max {dmax:.2} ms min {dmin:.2} ms | build"
    );
    for kind in ControllerKind::ALL {
        let mut build = Vec::new();
        for _ in 0..reps {
            let t0 = Instant::now();
            let c = build_controller(kind, &tuning, model, reference.clone())
                .map_err(|e| e.to_string())?;
            build.push(t0.elapsed().as_secs_f64() * 1e3);
            drop(c);
        }
        let (b50, _, bmin) = med(&mut build);
        print!(" {} {b50:.2} ms (min {bmin:.2})", kind.name());
    }
    println!();
    Ok(())
}
