//! Zero heap allocations per solve after construction, counted by a global allocator, and
//! bitwise determinism.

#![allow(clippy::needless_range_loop)]

mod common;

use common::mpc::{AttitudeSeq, TorqueSeq};
use common::*;
use dense_qp::{DenseQp, Status};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
#[global_allocator]
static GLOBAL: alloc_count::Counting = alloc_count::Counting;

/// Runs `f` and returns how many allocations it made on this thread.
fn count<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let (r, n) = alloc_count::counted(f);
    (n.allocs as usize, r)
}

#[test]
fn solves_do_not_allocate() {
    // The counter sees allocations at all.
    let (n, b) = count(|| std::hint::black_box(vec![1.0f64; 8]));
    assert_eq!((n, b.len()), (1, 8));
    // Attitude-shaped: H, q, b updated and solved hot and cold.
    let mut seq = AttitudeSeq::new(0);
    let qps: Vec<Qp> = (0..20)
        .map(|_| {
            let p = seq.qp();
            let mut s = DenseQp::new(39, 120);
            p.load(&mut s);
            s.solve();
            seq.advance(s.x());
            p
        })
        .collect();
    let mut s = DenseQp::new(39, 120);
    qps[0].load(&mut s);
    let mut total = 0;
    for p in &qps {
        let (n, st) = count(|| {
            s.set_hessian(&p.h).unwrap();
            s.set_linear(&p.q).unwrap();
            s.set_bounds(&p.lo, &p.up).unwrap();
            let a = s.solve();
            let b = s.solve_cold();
            (a, b)
        });
        assert_eq!(st, (Status::Solved, Status::Solved));
        total += n;
    }
    assert_eq!(total, 0, "attitude solves allocated");

    // Torque-shaped with soft rows (saturations happen with the kicks).
    let mut tseq = TorqueSeq::new(true, 0.5);
    let mut s = DenseQp::new(8, 32);
    tseq.qp().load(&mut s);
    let mut total = 0;
    for _ in 0..120 {
        let p = tseq.qp();
        let (n, st) = count(|| {
            s.set_linear(&p.q).unwrap();
            s.set_bounds(&p.lo, &p.up).unwrap();
            let a = s.solve();
            let x0 = s.x()[0];
            (a, x0)
        });
        assert_eq!(st.0, Status::Solved);
        total += n;
        tseq.advance(s.x());
    }
    assert_eq!(total, 0, "torque solves allocated");

    // Infeasible, degenerate and resized problems in a larger solver.
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let mut s = DenseQp::new(30, 100);
    for k in 0..10 {
        let o = RandOpts {
            duplicated: 0.2,
            soft: if k % 2 == 0 { 0.3 } else { 0.0 },
            n_eq: 2,
            ..RandOpts::default()
        };
        let mut p = random_qp(&mut rng, 10 + k, 30 + 5 * k, o);
        if k == 9 {
            p.lo[3] = 2.0;
            p.up[3] = 1.0;
            p.w[3] = INF;
        }
        let (n, _) = count(|| {
            p.load(&mut s);
            s.solve_cold();
            s.solve();
        });
        assert_eq!(n, 0, "random case {k} allocated");
    }
}

#[test]
fn bitwise_deterministic() {
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let o = RandOpts {
        soft: 0.3,
        duplicated: 0.1,
        ..RandOpts::default()
    };
    let ps: Vec<Qp> = (0..10).map(|_| random_qp(&mut rng, 20, 60, o)).collect();
    let run = || {
        let mut s = DenseQp::new(20, 60);
        let mut out = vec![];
        for p in &ps {
            p.load(&mut s);
            s.solve();
            out.extend(s.x().iter().map(|v| v.to_bits()));
            out.extend(s.y().iter().map(|v| v.to_bits()));
        }
        out
    };
    assert_eq!(run(), run());
}
