//! Quick per-solve timing on the MPC-shaped sequences: min and median over repeated passes
//! (the minimum is the least disturbed by other load on the machine).
//! `cargo run --release -p dense-qp --example timing`

#[path = "../tests/common/mod.rs"]
mod common;

use common::Qp;
use common::mpc::{AttitudeSeq, TorqueSeq};
use dense_qp::{DenseQp, Status};
use std::time::Instant;

fn run(name: &str, qps: &[Qp], set_h: bool) {
    for hot in [false, true] {
        let p0 = &qps[0];
        let mut s = DenseQp::new(p0.n, p0.m);
        p0.load(&mut s);
        let mut per: Vec<f64> = vec![f64::INFINITY; qps.len()];
        let mut iters = 0;
        let (mut rs, mut reused) = (0, 0);
        for pass in 0..20 {
            for (k, p) in qps.iter().enumerate() {
                let t = Instant::now();
                if set_h {
                    s.set_hessian(&p.h).unwrap();
                }
                s.set_linear(&p.q).unwrap();
                s.set_bounds(&p.lo, &p.up).unwrap();
                let st = if hot { s.solve() } else { s.solve_cold() };
                let dt = t.elapsed().as_secs_f64() * 1e6;
                assert_eq!(st, Status::Solved);
                per[k] = per[k].min(dt);
                if pass == 0 {
                    iters += s.info().iterations;
                    rs += s.info().range_space as usize;
                    reused += s.info().factor_reused as usize;
                }
            }
        }
        let mut sorted = per.clone();
        sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let mean: f64 = per.iter().sum::<f64>() / per.len() as f64;
        println!(
            "{name:>16} {:>4}: mean {:7.2} us  median {:7.2}  p90 {:7.2}  max {:7.2}  (iters/solve {:.2}, range-space accepted {rs}, factor reused {reused} of {})",
            if hot { "hot" } else { "cold" },
            mean,
            sorted[sorted.len() / 2],
            sorted[sorted.len() * 9 / 10],
            sorted[sorted.len() - 1],
            iters as f64 / qps.len() as f64,
            qps.len()
        );
    }
}

fn main() {
    let att = |sc| {
        let mut seq = AttitudeSeq::new(sc);
        let mut s = DenseQp::new(39, 120);
        (0..200)
            .map(|_| {
                let p = seq.qp();
                p.load(&mut s);
                s.solve_cold();
                seq.advance(s.x());
                p
            })
            .collect::<Vec<_>>()
    };
    let tq = |b, kick| {
        let mut seq = TorqueSeq::new(b, kick);
        let mut s = DenseQp::new(8, 32);
        (0..300)
            .map(|_| {
                let p = seq.qp();
                p.load(&mut s);
                s.solve_cold();
                seq.advance(s.x());
                p
            })
            .collect::<Vec<_>>()
    };
    run("attitude_step", &att(0), true);
    run("attitude_circle", &att(1), true);
    run("torque_roll", &tq(true, 0.5), false);
    run("torque_yaw", &tq(false, 0.5), false);
}
