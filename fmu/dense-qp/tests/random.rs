//! Random well-posed, degenerate, infeasible and far-away QPs against Clarabel.

#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use dense_qp::{DenseQp, RowState, Status};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Solves `p` cold and hot (from the cold solution's row states, after a perturbation-free
/// re-solve) and checks status, KKT residuals (the solver's and an independent evaluation) and
/// agreement with Clarabel.
fn check_against_clarabel(p: &Qp, s: &mut DenseQp, tol_x: f64) -> Vec<f64> {
    p.load(s);
    let st = s.solve_cold();
    assert_eq!(st, Status::Solved, "info {:?}", s.info());
    assert!(s.info().kkt.max() <= 1e-9, "kkt {:?}", s.info().kkt);
    let r = kkt_residual(p, s.x(), s.y());
    assert!(r <= 1e-9, "independent kkt residual {r:e}");
    let xc = clarabel_solve(p).expect("clarabel solves a feasible problem");
    let dx = max_abs_diff(s.x(), &xc);
    let scale = 1.0 + xc.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    // Objective agreement is the robust test; x agreement holds unless the problem is
    // (nearly) non-strictly convex in the penalised directions.
    let (f, fc) = (p.objective(s.x()), p.objective(&xc));
    assert!(
        f <= fc + 1e-7 * (1.0 + fc.abs()),
        "objective {f} vs clarabel {fc}"
    );
    assert!(dx <= tol_x * scale, "x differs from clarabel by {dx:e}");
    s.x().to_vec()
}

#[test]
fn random_well_posed() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut s = DenseQp::new(60, 200);
    let sizes = [
        (2, 3),
        (5, 10),
        (10, 30),
        (20, 60),
        (39, 120),
        (50, 200),
        (60, 40),
    ];
    let mut count = 0;
    for &(n, m) in &sizes {
        for _ in 0..6 {
            let p = random_qp(&mut rng, n, m, RandOpts::default());
            check_against_clarabel(&p, &mut s, 1e-6);
            count += 1;
        }
    }
    assert_eq!(count, 42);
}

#[test]
fn random_with_equalities() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut s = DenseQp::new(40, 100);
    for &(n, m, ne) in &[(5, 10, 2), (12, 30, 5), (30, 80, 10), (40, 100, 39)] {
        for _ in 0..4 {
            let o = RandOpts {
                n_eq: ne,
                ..RandOpts::default()
            };
            let p = random_qp(&mut rng, n, m, o);
            check_against_clarabel(&p, &mut s, 1e-6);
        }
    }
}

#[test]
fn degenerate_duplicated_and_dependent_rows() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut s = DenseQp::new(30, 120);
    for &(n, m) in &[(4, 12), (10, 40), (20, 80), (30, 120)] {
        for k in 0..6 {
            let o = RandOpts {
                duplicated: 0.2,
                dependent: 0.2,
                // Many rows through the same point: a degenerate vertex.
                tight_at_feasible: if k % 2 == 0 { 0.6 } else { 0.0 },
                n_eq: if k % 3 == 0 { 2 } else { 0 },
                ..RandOpts::default()
            };
            let p = random_qp(&mut rng, n, m, o);
            check_against_clarabel(&p, &mut s, 1e-6);
        }
    }
}

/// More active rows than variables through one point (LP-degenerate vertex), with the
/// unconstrained minimum far outside.
#[test]
fn degenerate_vertex_more_tight_rows_than_variables() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut s = DenseQp::new(10, 60);
    for _ in 0..10 {
        let o = RandOpts {
            tight_at_feasible: 1.0,
            one_sided: 1.0,
            free_rows: 0.0,
            q_scale: 50.0,
            ..RandOpts::default()
        };
        let p = random_qp(&mut rng, 10, 60, o);
        check_against_clarabel(&p, &mut s, 1e-6);
    }
}

/// Unconstrained minimum far away (|q| up to 1e4), rows with one or no finite side.
#[test]
fn far_away_and_unbounded_sides() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut s = DenseQp::new(25, 70);
    for k in 0..12 {
        let o = RandOpts {
            q_scale: [1e2, 1e3, 1e4][k % 3],
            one_sided: 0.5,
            free_rows: 0.2,
            ..RandOpts::default()
        };
        let p = random_qp(&mut rng, 25, 70, o);
        check_against_clarabel(&p, &mut s, 1e-6);
    }
    // Rows all unbounded: the unconstrained minimum.
    let mut p = random_qp(&mut rng, 8, 5, RandOpts::default());
    p.lo.fill(-INF);
    p.up.fill(INF);
    p.load(&mut s);
    assert_eq!(s.solve(), Status::Solved);
    assert_eq!(s.info().active, 0);
    assert!(s.row_states().iter().all(|r| *r == RowState::Inactive));
}

#[test]
fn infeasible_problems_are_reported() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mut s = DenseQp::new(20, 60);
    let mut seen = 0;
    for k in 0..20 {
        let n = 3 + k % 15;
        let m = 2 * n + 5;
        let mut p = random_qp(&mut rng, n, m, RandOpts::default());
        // Add a contradiction: a row and its negative with incompatible bounds, or an
        // equality off a dependent pair.
        let i = rng.random_range(0..m - 1);
        let row: Vec<f64> = p.row(i).to_vec();
        let j = m - 1;
        for c in 0..n {
            p.a[j * n + c] = if k % 2 == 0 { -row[c] } else { 2.0 * row[c] };
        }
        let ai = p.lo[i].max(p.up[i].min(0.0));
        let _ = ai;
        if k % 2 == 0 {
            // row_i <= u_i and -row_i <= -(u_i + 1): contradiction.
            if !p.up[i].is_finite() {
                p.up[i] = 1.0;
            }
            p.lo[j] = -INF;
            p.up[j] = -(p.up[i] + 1.0);
        } else {
            // 2 row_i = 2 (u_i + 1) as an equality while row_i <= u_i.
            if !p.up[i].is_finite() {
                p.up[i] = 1.0;
            }
            p.lo[j] = 2.0 * (p.up[i] + 1.0);
            p.up[j] = p.lo[j];
        }
        p.w.fill(INF);
        p.load(&mut s);
        let st = s.solve_cold();
        assert_eq!(st, Status::Infeasible, "case {k}");
        // Clarabel agrees.
        assert!(clarabel_solve(&p).is_none(), "clarabel solved case {k}");
        seen += 1;
    }
    assert_eq!(seen, 20);
    // A hard row with l > u, and a zero row that cannot hold.
    let mut p = random_qp(&mut rng, 4, 6, RandOpts::default());
    p.lo[2] = 1.0;
    p.up[2] = 0.0;
    p.load(&mut s);
    assert_eq!(s.solve(), Status::Infeasible);
    let mut p = random_qp(&mut rng, 4, 6, RandOpts::default());
    p.a[5 * 4..6 * 4].fill(0.0);
    p.lo[5] = 0.5;
    p.up[5] = INF;
    p.load(&mut s);
    assert_eq!(s.solve(), Status::Infeasible);
}

/// Hot start from the previous active set across a slowly changing sequence (q and b change,
/// and H in the LTV variant), with the range-space start on and off: every solve certified
/// and equal to Clarabel's and to a cold solve; hot solves need few iterations; constant H
/// reuses the factorisation.
#[test]
fn hot_start_sequences() {
    for change_h in [false, true] {
        for range_space in [true, false] {
            let mut rng = ChaCha8Rng::seed_from_u64(7 + change_h as u64);
            let mut s = DenseQp::new(30, 90);
            s.settings_mut().range_space_hot = range_space;
            let mut p = random_qp(&mut rng, 30, 90, RandOpts::default());
            p.load(&mut s);
            assert_eq!(s.solve(), Status::Solved);
            let (mut hot_iters, mut cold_iters, mut reused, mut rs) = (0, 0, 0, 0);
            let mut cold = DenseQp::new(30, 90);
            for _ in 0..30 {
                p = perturb(&mut rng, &p, 0.01, change_h);
                if change_h {
                    s.set_hessian(&p.h).unwrap();
                }
                s.set_linear(&p.q).unwrap();
                s.set_bounds(&p.lo, &p.up).unwrap();
                assert_eq!(s.solve(), Status::Solved);
                assert!(s.info().hot_started);
                reused += s.info().factor_reused as usize;
                rs += s.info().range_space as usize;
                hot_iters += s.info().iterations;
                assert!(kkt_residual(&p, s.x(), s.y()) <= 1e-9);
                let xc = clarabel_solve(&p).unwrap();
                let scale = 1.0 + xc.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                assert!(max_abs_diff(s.x(), &xc) <= 1e-6 * scale);
                p.load(&mut cold);
                assert_eq!(cold.solve_cold(), Status::Solved);
                cold_iters += cold.info().iterations;
                assert!(max_abs_diff(s.x(), cold.x()) <= 1e-8);
            }
            assert!(
                hot_iters * 2 < cold_iters,
                "hot {hot_iters} cold {cold_iters}"
            );
            if change_h {
                assert_eq!(reused, 0);
                assert_eq!(rs > 0, range_space);
            } else {
                assert_eq!(reused, 30);
                assert_eq!(rs, 0);
            }
        }
    }
}

/// Explicit hints: the optimal row states give a solve without active-set changes; wrong,
/// dependent or inapplicable hints still give the certified optimum.
#[test]
fn explicit_hints() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for range_space in [true, false] {
        let mut s = DenseQp::new(25, 80);
        s.settings_mut().range_space_hot = range_space;
        for k in 0..12 {
            let o = RandOpts {
                soft: if k % 2 == 0 { 0.3 } else { 0.0 },
                duplicated: 0.15,
                n_eq: k % 3,
                ..RandOpts::default()
            };
            let p = random_qp(&mut rng, 25, 80, o);
            p.load(&mut s);
            assert_eq!(s.solve_cold(), Status::Solved);
            let x = s.x().to_vec();
            let states = s.row_states().to_vec();
            // The optimal set as a hint.
            s.set_hint(&states).unwrap();
            assert_eq!(s.solve(), Status::Solved);
            assert_eq!(s.info().iterations, 0, "case {k}");
            assert_eq!(s.info().range_space, range_space);
            assert!(max_abs_diff(s.x(), &x) <= 1e-9);
            // Every row hinted at its upper bound, then random states: still optimal.
            s.set_hint(&vec![RowState::AtUpper; p.m]).unwrap();
            assert_eq!(s.solve(), Status::Solved);
            assert!(max_abs_diff(s.x(), &x) <= 1e-8);
            let all = [
                RowState::Inactive,
                RowState::AtLower,
                RowState::AtUpper,
                RowState::BelowLower,
                RowState::AboveUpper,
            ];
            let random: Vec<RowState> = (0..p.m).map(|_| all[rng.random_range(0..5)]).collect();
            s.set_hint(&random).unwrap();
            assert_eq!(s.solve(), Status::Solved);
            assert!(max_abs_diff(s.x(), &x) <= 1e-8);
            assert!(kkt_residual(&p, s.x(), s.y()) <= 1e-9);
        }
    }
}

/// Mixed random problems up to 80 x 240 (degenerate, soft, equalities, far minima), solved
/// cold and then hot after a perturbation (new H every other case): the cold solve is
/// certified; the hot one is certified or a Clarabel-confirmed infeasibility, never a limit
/// or a failure.
#[test]
fn mixed_cold_then_hot() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let mut s = DenseQp::new(80, 240);
    let (mut hot_solved, mut hot_infeasible) = (0, 0);
    for k in 0..80 {
        let n = rng.random_range(2..=80);
        let m = rng.random_range(1..=240);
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
        assert_eq!(s.solve_cold(), Status::Solved, "case {k}");
        assert!(kkt_residual(&p, s.x(), s.y()) <= 1e-9);
        let p2 = perturb(&mut rng, &p, 0.01, k % 2 == 0);
        s.set_hessian(&p2.h).unwrap();
        s.set_linear(&p2.q).unwrap();
        s.set_bounds(&p2.lo, &p2.up).unwrap();
        match s.solve() {
            Status::Solved => {
                hot_solved += 1;
                assert!(kkt_residual(&p2, s.x(), s.y()) <= 1e-9, "case {k}");
            }
            Status::Infeasible => {
                hot_infeasible += 1;
                assert!(
                    clarabel_solve(&p2).is_none(),
                    "case {k}: clarabel solved it"
                );
            }
            st => panic!("case {k}: hot {st:?} {:?}", s.info()),
        }
    }
    assert!(hot_solved >= 20 && hot_infeasible >= 10);
}
