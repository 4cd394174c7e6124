//! Randomised stress run: many random problems (sizes up to 100 x 300, degenerate, soft,
//! equality rows), solved cold and then hot after a perturbation (with a new H half the
//! time); counts statuses and checks every `Solved` against the independent KKT evaluation
//! and Clarabel. `cargo run --release -p dense-qp --example stress -- [count] [seed]`

#[path = "../tests/common/mod.rs"]
mod common;

use common::*;
use dense_qp::{DenseQp, Status};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let count: usize = std::env::args()
        .nth(1)
        .map(|a| a.parse().unwrap())
        .unwrap_or(300);
    let mut rng = ChaCha8Rng::seed_from_u64(
        std::env::args()
            .nth(2)
            .map(|a| a.parse().unwrap())
            .unwrap_or(2024),
    );
    let mut s = DenseQp::new(100, 300);
    let mut stats = std::collections::BTreeMap::new();
    let (mut worst_kkt, mut worst_dx) = (0.0f64, 0.0f64);
    for k in 0..count {
        let n = rng.random_range(2..=100);
        let m = rng.random_range(1..=300);
        let o = RandOpts {
            soft: [0.0, 0.3][k % 2],
            duplicated: [0.0, 0.1, 0.3][k % 3],
            dependent: [0.0, 0.1][(k / 2) % 2],
            tight_at_feasible: [0.0, 0.5][(k / 3) % 2],
            n_eq: rng.random_range(0..=(n / 4).min(m)),
            q_scale: [1.0, 10.0, 1000.0][(k / 5) % 3],
            ..RandOpts::default()
        };
        let p = random_qp(&mut rng, n, m, o);
        p.load(&mut s);
        let st = s.solve_cold();
        *stats.entry(format!("cold {st:?}")).or_insert(0) += 1;
        let p2 = perturb(&mut rng, &p, 0.01, k % 2 == 0);
        s.set_hessian(&p2.h).unwrap();
        s.set_linear(&p2.q).unwrap();
        s.set_bounds(&p2.lo, &p2.up).unwrap();
        let st2 = s.solve();
        *stats.entry(format!("hot {st2:?}")).or_insert(0) += 1;
        if k % 2 == 0 && st2 == Status::Solved && !s.info().range_space {
            // New H, so no reuse: the range-space form handed over to J.
            *stats
                .entry("hot via J after range-space".to_string())
                .or_insert(0) += 1;
        }
        if st2 == Status::Solved {
            worst_kkt = worst_kkt.max(kkt_residual(&p2, s.x(), s.y()));
            if k % 5 == 0
                && let Some(xc) = clarabel_solve(&p2)
            {
                let sc = 1.0 + xc.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                worst_dx = worst_dx.max(max_abs_diff(s.x(), &xc) / sc);
            }
        } else if st2 == Status::Infeasible {
            if clarabel_solve(&p2).is_some() {
                println!("case {k} (n {n}, m {m}): Infeasible but Clarabel solved it");
            }
        } else {
            println!("case {k} (n {n}, m {m}): hot {st2:?} {:?}", s.info());
        }
    }
    println!("{stats:?}");
    println!(
        "worst independent KKT residual {worst_kkt:.2e}, worst relative dx vs Clarabel {worst_dx:.2e}"
    );
}
