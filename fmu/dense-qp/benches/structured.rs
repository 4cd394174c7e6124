//! Per-solve time on the MPC-shaped sequences (`tests/common/mpc.rs`), cold and hot.
//!
//! Each iteration solves the next QP of a closed-loop sequence (cyclic). Attitude: the Hessian
//! changes every step, so `set_hessian` (Cholesky) is inside the timed region for both cold
//! and hot; hot = from the previous step's active set. Torque: constant Hessian, only `q` and
//! the bounds change; hot reuses the previous factorisation when the active set allows.

#[path = "../tests/common/mod.rs"]
mod common;

use common::Qp;
use common::mpc::{AttitudeSeq, TorqueSeq};
use criterion::{Criterion, criterion_group, criterion_main};
use dense_qp::{DenseQp, Status};
use std::hint::black_box;
use std::time::Duration;

fn attitude_qps(scenario: usize, len: usize) -> Vec<Qp> {
    let mut seq = AttitudeSeq::new(scenario);
    let mut s = DenseQp::new(39, 120);
    seq.qp().load(&mut s);
    (0..len)
        .map(|_| {
            let p = seq.qp();
            p.load(&mut s);
            assert_eq!(s.solve_cold(), Status::Solved);
            seq.advance(s.x());
            p
        })
        .collect()
}

fn torque_qps(bounded: bool, kick: f64, len: usize) -> Vec<Qp> {
    let mut seq = TorqueSeq::new(bounded, kick);
    let mut s = DenseQp::new(8, 32);
    (0..len)
        .map(|_| {
            let p = seq.qp();
            p.load(&mut s);
            assert_eq!(s.solve_cold(), Status::Solved);
            seq.advance(s.x());
            p
        })
        .collect()
}

fn bench_seq(c: &mut Criterion, name: &str, qps: &[Qp], set_h: bool) {
    let p0 = &qps[0];
    for hot in [false, true] {
        let mut s = DenseQp::new(p0.n, p0.m);
        p0.load(&mut s);
        let mut k = 0usize;
        let label = format!("{name}/{}", if hot { "hot" } else { "cold" });
        c.bench_function(&label, |b| {
            b.iter(|| {
                let p = &qps[k % qps.len()];
                k += 1;
                if set_h {
                    s.set_hessian(&p.h).unwrap();
                }
                s.set_linear(&p.q).unwrap();
                s.set_bounds(&p.lo, &p.up).unwrap();
                let st = if hot { s.solve() } else { s.solve_cold() };
                debug_assert_eq!(st, Status::Solved);
                black_box(s.x()[0])
            })
        });
    }
}

fn benches(c: &mut Criterion) {
    bench_seq(c, "attitude_step", &attitude_qps(0, 200), true);
    bench_seq(c, "attitude_circle", &attitude_qps(1, 200), true);
    bench_seq(c, "torque_roll", &torque_qps(true, 0.5, 300), false);
    bench_seq(c, "torque_yaw", &torque_qps(false, 0.5, 300), false);
}

criterion_group! {
    name = structured;
    config = Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    targets = benches
}
criterion_main!(structured);
