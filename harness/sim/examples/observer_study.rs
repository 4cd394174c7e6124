//! Observer and mass study of `mpc_dob` (issue 10 items 2, 3, 6; docs/design.md §5.6):
//!
//! - `dryden [SEEDS]`: Dryden turbulence (the plant FMU's `wind_model = 4` scales, sigma_u =
//!   sigma_v = 0.5, 1, 1.5, 3 m/s, sigma_w half), seeds 1..=SEEDS (20), 10 s, scenario-1
//!   reference: mean IAE of `mpc` and `mpc_dob` per intensity, and the seeds whose tail error
//!   (largest position error over the last 2 s) is above `TAIL` (0.1 m).
//! - `mass [f ...]`: plant mass factors (controller model nominal), scenario 1: IAE, violations.
//! - `range`: the plant-mass range in which the thrust the reference needs stays inside the
//!   band the reference was designed in.
//! - `nominal`: every controller in both paper scenarios.
//!
//! `BW` sets the observer bandwidth (rad/s); `KINDS` the controllers (`mpc,mpc_dob`).

use quad_controller::build::{build_controller, reference_for};
use quad_controller::controller::{Controller, ControllerKind};
use quad_controller::mpc::TwoLayerMpc;
use quad_controller::mpc::observer::ObserverConfig;
use quad_controller::reference::ReferenceConfig;
use quad_controller::tuning::Tuning;
use quad_model::QuadParams;
use quad_plant::WindModel;
use quad_sim::{RunOptions, RunResult, Scenario, run_with_options};
use std::sync::Arc;

fn env<T: std::str::FromStr>(k: &str) -> Option<T> {
    std::env::var(k).ok().and_then(|v| v.parse().ok())
}

fn controller(kind: ControllerKind, t: &Tuning, m: &QuadParams) -> Box<dyn Controller> {
    let r = Arc::new(reference_for(t, m, ReferenceConfig::default()).unwrap());
    if kind != ControllerKind::MpcDob || std::env::var("BW").is_err() {
        return build_controller(kind, t, m, r).unwrap();
    }
    // BW="x,y,z" (or one value).
    let list = |k: &str, d: f64| -> [f64; 3] {
        let v: Vec<f64> = std::env::var(k)
            .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
            .unwrap_or(vec![d]);
        std::array::from_fn(|i| v[i.min(v.len() - 1)])
    };
    let d = ObserverConfig::default();
    let cfg = ObserverConfig {
        bandwidth: list("BW", d.bandwidth[0]),
    };
    Box::new(TwoLayerMpc::with_observer_config(t, m, r, true, &cfg).unwrap())
}

/// The default tuning with `SET="name=value,..."` (the controller FMU's parameter names).
fn tuning() -> Tuning {
    let mut t = Tuning::default_tuning();
    if let Ok(set) = std::env::var("SET") {
        for kv in set.split(',').filter(|s| !s.is_empty()) {
            let (k, v) = kv.split_once('=').expect("name=value");
            let (f, i) = <Tuning as quad_model::Fields>::find(k).expect("field");
            (f.setter(i))(&mut t, v.parse().expect("number"));
        }
    }
    t
}

fn run(kind: ControllerKind, sc: Scenario, plant: &QuadParams, opts: &RunOptions) -> RunResult {
    let t = tuning();
    let model = QuadParams::default();
    let reference = reference_for(&t, &model, ReferenceConfig::default()).unwrap();
    let mut c = controller(kind, &t, &model);
    run_with_options(sc, c.as_mut(), &t, plant, &reference, opts).unwrap()
}

fn kinds() -> Vec<ControllerKind> {
    std::env::var("KINDS")
        .unwrap_or("mpc,mpc_dob".into())
        .split(',')
        .map(|s| ControllerKind::from_name(s).expect("controller"))
        .collect()
}

/// Runs `f` over `items` on two threads (the machine's cores), keeping the order.
fn par<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let half = items.len().div_ceil(2);
    std::thread::scope(|s| {
        let (a, b) = items.split_at(half);
        let h = s.spawn(|| a.iter().map(&f).collect::<Vec<_>>());
        let mut rb: Vec<R> = b.iter().map(&f).collect();
        let mut ra = h.join().unwrap();
        ra.append(&mut rb);
        ra
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mode = args.first().map(String::as_str).unwrap_or("dryden");
    let plant = QuadParams::default();
    println!(
        "observer BW {:?} SET {:?}",
        std::env::var("BW").ok(),
        std::env::var("SET").ok()
    );
    match mode {
        "dryden" => {
            let seeds: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20);
            let tail_max: f64 = env("TAIL").unwrap_or(0.1);
            let sigmas: Vec<f64> = std::env::var("SIGMAS")
                .unwrap_or("0.5,1,1.5,3".into())
                .split(',')
                .map(|s| s.parse().unwrap())
                .collect();
            for &sigma in &sigmas {
                for kind in kinds() {
                    let jobs: Vec<u64> = (1..=seeds).collect();
                    let res = par(&jobs, |&seed| {
                        let opts = RunOptions {
                            wind: Some(quad_sim::dryden_wind(seed, sigma)),
                            ..RunOptions::default()
                        };
                        let r = run(kind, Scenario::One, &plant, &opts);
                        if env::<u64>("TRACE") == Some(seed) {
                            for w in r.rows.iter().step_by(20) {
                                let e: [f64; 3] = std::array::from_fn(|i| w.pos[i] - w.pos_ref[i]);
                                println!(
                                    "t {:5.2} e {:7.3} {:7.3} {:7.3} d {:7.3} {:7.3} {:7.3} T {:.3} star {:6.2} {:6.2} wind {:6.2} {:6.2} {:6.2}",
                                    w.t,
                                    e[0],
                                    e[1],
                                    e[2],
                                    w.diag.d_hat[0],
                                    w.diag.d_hat[1],
                                    w.diag.d_hat[2],
                                    w.command.thrust,
                                    w.diag.phi_star.to_degrees(),
                                    w.diag.theta_star.to_degrees(),
                                    w.wind[0],
                                    w.wind[1],
                                    w.wind[2]
                                );
                            }
                        }
                        let tail = study_metrics::tail_error(&r.samples, 10.0, 2.0);
                        (
                            r.metrics.iae,
                            tail,
                            r.metrics.violations,
                            r.metrics.solver_failures,
                        )
                    });
                    let mean = res.iter().map(|r| r.0).sum::<f64>() / res.len() as f64;
                    let worst = res.iter().map(|r| r.0).fold(0.0, f64::max);
                    let osc: Vec<String> = res
                        .iter()
                        .zip(&jobs)
                        .filter(|(r, _)| r.1 > tail_max)
                        .map(|(r, s)| format!("{s}:{:.2}", r.1))
                        .collect();
                    let viol: usize = res.iter().map(|r| r.2).sum();
                    let fail: usize = res.iter().map(|r| r.3).sum();
                    println!(
                        "sigma {sigma:4} {:8} mean IAE {mean:.4} worst {worst:.4} viol {viol} fail {fail} tail>{tail_max}: [{}]",
                        kind.name(),
                        osc.join(" ")
                    );
                }
            }
        }
        "calm" => {
            // calm KIND SEED SIGMA [LEN]: turbulence to 10 s, still air after it, traced.
            let kind = ControllerKind::from_name(&args[1]).expect("controller");
            let seed: u64 = args[2].parse().unwrap();
            let sigma: f64 = args[3].parse().unwrap();
            let len: f64 = args.get(4).map_or(25.0, |s| s.parse().unwrap());
            let t = tuning();
            let model = QuadParams::default();
            let reference = reference_for(&t, &model, ReferenceConfig::default()).unwrap();
            let mut c = controller(kind, &t, &model);
            c.set_previous_thrust(model.hover_thrust());
            let start = quad_model::State {
                pos: reference.sample(0.0).pos,
                ..Default::default()
            };
            let mut p = quad_plant::Plant::new(
                model,
                start,
                WindModel::None,
                quad_plant::plant::DEFAULT_MAX_STEP,
            )
            .unwrap();
            let mut w = quad_plant::Wind::new(quad_sim::dryden_wind(seed, sigma)).unwrap();
            for k in 0..(len / t.dt).round() as usize {
                let tk = k as f64 * t.dt;
                let y = *p.state();
                let (cmd, diag) = c.step(tk, &y);
                let r = reference.sample(tk);
                if k % 25 == 0 {
                    let e: [f64; 3] = std::array::from_fn(|i| y.pos[i] - r.pos[i]);
                    println!(
                        "t {tk:5.2} e {:7.3} {:7.3} {:7.3} v {:6.2} {:6.2} {:6.2} d {:6.3} {:6.3} {:6.3} T {:.3} star {:5.2} {:5.2}",
                        e[0],
                        e[1],
                        e[2],
                        y.vel[0],
                        y.vel[1],
                        y.vel[2],
                        diag.d_hat[0],
                        diag.d_hat[1],
                        diag.d_hat[2],
                        cmd.thrust,
                        diag.phi_star.to_degrees(),
                        diag.theta_star.to_degrees()
                    );
                }
                let wind = if tk < 10.0 - 1e-9 {
                    w.velocity_at(tk)
                } else {
                    [0.0; 3]
                };
                p.step(&cmd, wind, t.dt).unwrap();
            }
        }
        "mass" => {
            let fs: Vec<f64> = if args.len() > 1 {
                args[1..].iter().map(|s| s.parse().unwrap()).collect()
            } else {
                vec![1.0, 0.975, 1.0, 1.06]
            };
            for kind in kinds() {
                let res = par(&fs, |&f| {
                    let mut p = plant;
                    p.m *= f;
                    let r = run(kind, Scenario::One, &p, &RunOptions::default());
                    (
                        f,
                        r.metrics.iae,
                        r.metrics.violations,
                        r.metrics.solver_failures,
                    )
                });
                for (f, iae, v, fl) in res {
                    println!(
                        "{:8} mass x{f:.4}: IAE {iae:.5} viol {v} fail {fl}",
                        kind.name()
                    );
                }
            }
        }
        "range" => {
            let t = Tuning::default_tuning();
            let r = reference_for(&t, &plant, ReferenceConfig::default()).unwrap();
            let b = &t.attitude;
            let hover = plant.hover_thrust();
            let m = 0.05;
            let (lo, hi) = (
                b.t_min + m * (hover - b.t_min),
                b.t_max - m * (b.t_max - hover),
            );
            // Thrust a plant of mass f m needs to fly the reference exactly (its own drag).
            let need = |f: f64| {
                let (mut tmin, mut tmax) = (f64::INFINITY, 0.0f64);
                for k in 0..=1000 {
                    let s = r.sample(k as f64 * 0.01);
                    let drag = plant.drag_force(s.vel);
                    let fv: [f64; 3] = std::array::from_fn(|i| {
                        f * plant.m * (s.acc[i] + if i == 2 { plant.g } else { 0.0 }) - drag[i]
                    });
                    let tn = (fv[0] * fv[0] + fv[1] * fv[1] + fv[2] * fv[2]).sqrt();
                    tmin = tmin.min(tn);
                    tmax = tmax.max(tn);
                }
                (tmin, tmax)
            };
            let (a, z) = need(1.0);
            println!("nominal reference thrust {a:.4}..{z:.4} N, design band {lo:.4}..{hi:.4} N");
            let bisect = |inside: &dyn Fn(f64) -> bool, mut a: f64, mut z: f64| {
                for _ in 0..60 {
                    let mid = 0.5 * (a + z);
                    if inside(mid) { a = mid } else { z = mid }
                }
                a
            };
            for (name, l, h) in [("bounds", b.t_min, b.t_max), ("design band", lo, hi)] {
                let ok = |f: f64| {
                    let (x, y) = need(f);
                    x >= l && y <= h
                };
                let fl = bisect(&ok, 1.0, 0.5);
                let fh = bisect(&ok, 1.0, 1.5);
                println!("{name} [{l:.4}, {h:.4}] N: plant mass factor {fl:.4} .. {fh:.4}");
            }
        }
        "nominal" => {
            for sc in Scenario::ALL {
                for kind in kinds() {
                    let r = run(kind, sc, &plant, &RunOptions::default());
                    println!(
                        "s{} {:8} IAE {:.5} viol {} fail {}",
                        sc.number(),
                        kind.name(),
                        r.metrics.iae,
                        r.metrics.violations,
                        r.metrics.solver_failures
                    );
                }
            }
        }
        "printed" => {
            // Printed-bound violations per bound, fast path against Clarabel alone.
            for solver in [
                quad_controller::tuning::QpSolver::ActiveSet,
                quad_controller::tuning::QpSolver::Clarabel,
            ] {
                let t = Tuning {
                    qp_solver: solver,
                    ..Tuning::default_tuning()
                };
                let reference = reference_for(&t, &plant, ReferenceConfig::default()).unwrap();
                let mut c = controller(ControllerKind::MpcDob, &t, &plant);
                let r =
                    quad_sim::run_with(Scenario::Two, c.as_mut(), &t, &plant, &reference).unwrap();
                let v = study_metrics::violations(
                    &r.samples,
                    &quad_sim::paper_bounds(),
                    plant.hover_thrust(),
                );
                println!("{solver:?}: {} {:?}", v.samples, v.per_bound);
            }
        }
        m => panic!("unknown mode {m}"),
    }
}
