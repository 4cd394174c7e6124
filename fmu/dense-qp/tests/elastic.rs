//! Exact L1-penalised soft rows against Clarabel on the explicit slack formulation.

#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use dense_qp::{DenseQp, RowState, Status};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn solve_and_compare(p: &Qp, s: &mut DenseQp) {
    p.load(s);
    assert_eq!(s.solve_cold(), Status::Solved, "{:?}", s.info());
    let r = kkt_residual(p, s.x(), s.y());
    assert!(r <= 1e-9, "kkt {r:e}");
    let xc = clarabel_solve(p).expect("clarabel");
    let scale = 1.0 + xc.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let (f, fc) = (p.objective(s.x()), p.objective(&xc));
    assert!(f <= fc + 1e-8 * (1.0 + fc.abs()), "objective {f} vs {fc}");
    let dx = max_abs_diff(s.x(), &xc);
    assert!(dx <= 1e-6 * scale, "x differs by {dx:e}");
    // Soft multipliers inside their boxes; saturated rows pay the penalty.
    for i in 0..p.m {
        if p.w[i].is_finite() {
            assert!(s.y()[i].abs() <= p.w[i] * (1.0 + 1e-9));
            match s.row_states()[i] {
                RowState::AboveUpper => assert!(s.y()[i] >= p.w[i] * (1.0 - 1e-9)),
                RowState::BelowLower => assert!(s.y()[i] <= -p.w[i] * (1.0 - 1e-9)),
                _ => {}
            }
        }
    }
}

#[test]
fn random_soft_rows() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut s = DenseQp::new(40, 120);
    let mut saturated = 0;
    for &(n, m) in &[(3, 6), (8, 20), (16, 40), (24, 80), (40, 120)] {
        for k in 0..8 {
            let o = RandOpts {
                soft: [0.3, 0.6, 1.0][k % 3],
                n_eq: if k % 4 == 3 { 2 } else { 0 },
                ..RandOpts::default()
            };
            let p = random_qp(&mut rng, n, m, o);
            solve_and_compare(&p, &mut s);
            saturated += s
                .row_states()
                .iter()
                .filter(|r| matches!(r, RowState::AboveUpper | RowState::BelowLower))
                .count();
        }
    }
    // The set exercises the saturated (penalised) state, not only the hard solution.
    assert!(saturated > 20, "only {saturated} saturated rows");
}

#[test]
fn soft_rows_degenerate_and_duplicated() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut s = DenseQp::new(20, 80);
    for k in 0..16 {
        let o = RandOpts {
            soft: 0.5,
            duplicated: 0.2,
            dependent: 0.1,
            tight_at_feasible: if k % 2 == 0 { 0.5 } else { 0.0 },
            ..RandOpts::default()
        };
        let p = random_qp(&mut rng, 20, 80, o);
        solve_and_compare(&p, &mut s);
    }
}

/// With weights large enough the L1 solution is the hard one (exact penalty); with hard rows
/// made contradictory only through soft rows the problem stays solvable.
#[test]
fn exact_penalty_and_soft_contradictions() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let mut s = DenseQp::new(15, 40);
    let mut hard = DenseQp::new(15, 40);
    for _ in 0..10 {
        let mut p = random_qp(&mut rng, 15, 40, RandOpts::default());
        p.load(&mut hard);
        assert_eq!(hard.solve_cold(), Status::Solved);
        let ymax = hard.y().iter().fold(0.0f64, |a, v| a.max(v.abs()));
        // Soften every other row with a weight above its hard multiplier.
        for i in (0..p.m).step_by(2) {
            p.w[i] = 2.0 * ymax + 1.0;
        }
        p.load(&mut s);
        assert_eq!(s.solve_cold(), Status::Solved);
        assert!(max_abs_diff(s.x(), hard.x()) <= 1e-8);
        // Contradictory soft rows: a row and its negative, both soft.
        let mut p2 = p.clone();
        let n = p2.n;
        let row = p2.row(0).to_vec();
        for c in 0..n {
            p2.a[(p2.m - 1) * n + c] = -row[c];
        }
        p2.lo[0] = 1.0;
        p2.up[0] = INF;
        p2.lo[p2.m - 1] = 0.5;
        p2.up[p2.m - 1] = INF;
        p2.w[0] = 1.0;
        p2.w[p2.m - 1] = 3.0;
        solve_and_compare(&p2, &mut s);
    }
}

/// Hot starts across a sequence of slowly changing soft problems stay exact.
#[test]
fn soft_hot_start_sequence() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let mut p = random_qp(
        &mut rng,
        20,
        60,
        RandOpts {
            soft: 0.5,
            ..RandOpts::default()
        },
    );
    let mut s = DenseQp::new(20, 60);
    p.load(&mut s);
    assert_eq!(s.solve(), Status::Solved);
    for _ in 0..40 {
        p = perturb(&mut rng, &p, 0.02, false);
        s.set_linear(&p.q).unwrap();
        s.set_bounds(&p.lo, &p.up).unwrap();
        assert_eq!(s.solve(), Status::Solved);
        assert!(s.info().hot_started);
        assert!(kkt_residual(&p, s.x(), s.y()) <= 1e-9);
        let xc = clarabel_solve(&p).unwrap();
        assert!(
            max_abs_diff(s.x(), &xc)
                <= 1e-6 * (1.0 + xc.iter().fold(0.0f64, |a, v| a.max(v.abs())))
        );
    }
}
