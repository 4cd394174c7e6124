//! Statuses and errors at the edges: iteration limit, non-positive-definite or non-finite data,
//! dimensions, resizing, and ill-conditioned problems (certified or refused, never wrong).

#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use dense_qp::{DenseQp, QpError, Status};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn iteration_limit_is_reported() {
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let p = random_qp(
        &mut rng,
        20,
        60,
        RandOpts {
            q_scale: 50.0,
            ..RandOpts::default()
        },
    );
    let mut s = DenseQp::new(20, 60);
    p.load(&mut s);
    assert_eq!(s.solve_cold(), Status::Solved);
    let needed = s.info().iterations;
    assert!(needed > 3);
    s.settings_mut().max_iter = 2;
    assert_eq!(s.solve_cold(), Status::IterationLimit);
    assert_eq!(s.info().iterations, 2);
    // A failed solve keeps the last successful hint; with the limit lifted the hot start works.
    s.settings_mut().max_iter = 0;
    assert_eq!(s.solve(), Status::Solved);
    assert!(s.info().hot_started);
}

#[test]
fn bad_data() {
    let mut s = DenseQp::new(2, 1);
    assert_eq!(
        s.set_hessian(&[1.0, 2.0, 2.0, 1.0]),
        Err(QpError::NotPositiveDefinite)
    );
    assert_eq!(s.solve(), Status::NumericalFailure);
    assert_eq!(
        s.set_hessian(&[1.0, 0.0, f64::NAN, 1.0]),
        Err(QpError::InvalidData("H"))
    );
    s.set_hessian(&[2.0, 0.0, 0.0, 1.0]).unwrap();
    assert!(matches!(
        s.set_linear(&[1.0]),
        Err(QpError::Dimension { expected: 2, .. })
    ));
    assert_eq!(
        s.set_soft_weights(&[0.0]),
        Err(QpError::InvalidData("soft weights"))
    );
    s.set_constraints(&[1.0, 1.0]).unwrap();
    s.set_bounds(&[-1.0], &[1.0]).unwrap();
    s.linear_mut()[0] = f64::NAN;
    assert_eq!(s.solve(), Status::NumericalFailure);
    s.linear_mut()[0] = 1.0;
    assert_eq!(s.solve(), Status::Solved);
    // Bounds in place; l > u on a hard row is infeasible.
    let (lo, up) = s.bounds_mut();
    lo[0] = 2.0;
    up[0] = 1.0;
    assert_eq!(s.solve(), Status::Infeasible);
    assert_eq!(s.resize(3, 1), Err(QpError::Capacity));
    s.resize(1, 1).unwrap();
    s.set_hessian(&[4.0]).unwrap();
    s.set_linear(&[-8.0]).unwrap();
    s.set_constraints(&[1.0]).unwrap();
    s.set_bounds(&[f64::NEG_INFINITY], &[1.0]).unwrap();
    assert_eq!(s.solve(), Status::Solved);
    assert!((s.x()[0] - 1.0).abs() < 1e-15);
    assert!((s.y()[0] - 4.0).abs() < 1e-12);
}

/// Hessians with condition numbers up to ~1e10 and nearly dependent rows: every `Solved`
/// answer must pass the independent KKT check and match Clarabel's objective; refusals
/// (`NumericalFailure`) are allowed but must be rare.
#[test]
fn ill_conditioned_problems_are_certified_or_refused() {
    let mut rng = ChaCha8Rng::seed_from_u64(32);
    let mut s = DenseQp::new(20, 60);
    let (mut solved, mut refused) = (0, 0);
    for k in 0..30 {
        let mut p = random_qp(
            &mut rng,
            20,
            60,
            RandOpts {
                dependent: 0.1,
                ..RandOpts::default()
            },
        );
        // Rescale H's spectrum: H <- D H D with D spanning 10^(-2.5 .. 2.5).
        let n = p.n;
        let spread = [1.0, 3.0, 5.0][k % 3];
        let d: Vec<f64> = (0..n)
            .map(|i| 10f64.powf(spread * (i as f64 / (n - 1) as f64 - 0.5)))
            .collect();
        for i in 0..n {
            for j in 0..n {
                p.h[i * n + j] *= d[i] * d[j];
            }
        }
        // Nearly parallel row pairs.
        for r in 0..5 {
            let src = p.row(r).to_vec();
            let dst = p.m - 1 - r;
            for j in 0..n {
                p.a[dst * n + j] = src[j] * (1.0 + 1e-7 * gauss(&mut rng));
            }
            // Same bounds as the source row, slightly widened: still feasible.
            p.lo[dst] = p.lo[r] - 1e-3;
            p.up[dst] = p.up[r] + 1e-3;
            p.w[dst] = INF;
        }
        p.load(&mut s);
        match s.solve_cold() {
            Status::Solved => {
                solved += 1;
                assert!(kkt_residual(&p, s.x(), s.y()) <= 1e-9);
                if let Some(xc) = clarabel_solve(&p) {
                    let (f, fc) = (p.objective(s.x()), p.objective(&xc));
                    assert!(f <= fc + 1e-6 * (1.0 + fc.abs()), "case {k}: {f} vs {fc}");
                }
            }
            Status::NumericalFailure => {
                refused += 1;
                eprintln!(
                    "case {k} spread {spread}: refused, kkt {:?} iters {}",
                    s.info().kkt,
                    s.info().iterations
                );
            }
            Status::Infeasible => {
                assert!(clarabel_solve(&p).is_none(), "case {k}: infeasible claimed");
            }
            st => panic!("case {k}: {st:?}"),
        }
    }
    assert!(solved >= 25, "solved {solved}, refused {refused}");
}

/// Two nearly parallel rows (angle 1e-7) both active at the optimum, the second with a large
/// multiplier (holding only the first violates the second beyond the tolerance). The
/// range-space form sees them as dependent (threshold `1e-6`), the `J` form does not
/// (`1e-10`); cold, hinted range-space and hinted `J` starts all end certified at the vertex.
#[test]
fn nearly_parallel_active_rows() {
    let eps = 1e-7;
    let (l1, l2) = (1.0, 1e6);
    // min 1/2 |x - t|^2 s.t. x0 <= 1, x0 + eps x1 <= 1 - eps; vertex (1, -1) with
    // multipliers (l1, l2): t = (1, -1) + l1 (1, 0) + l2 (1, eps).
    let t = [1.0 + l1 + l2, -1.0 + eps * l2];
    let mut s = DenseQp::new(2, 2);
    s.set_hessian(&[1.0, 0.0, 0.0, 1.0]).unwrap();
    s.set_linear(&[-t[0], -t[1]]).unwrap();
    s.set_constraints(&[1.0, 0.0, 1.0, eps]).unwrap();
    s.set_bounds(&[f64::NEG_INFINITY; 2], &[1.0, 1.0 - eps])
        .unwrap();
    let p = Qp {
        n: 2,
        m: 2,
        h: vec![1.0, 0.0, 0.0, 1.0],
        q: vec![-t[0], -t[1]],
        a: vec![1.0, 0.0, 1.0, eps],
        lo: vec![f64::NEG_INFINITY; 2],
        up: vec![1.0, 1.0 - eps],
        w: vec![INF; 2],
    };
    // The multipliers' split between the two rows is only determined to about eps relative
    // precision; x and the KKT residuals are what is checked.
    let check = |s: &DenseQp| {
        let x = s.x();
        assert!(
            (x[0] - 1.0).abs() < 1e-9 && (x[1] + 1.0).abs() < 1e-6,
            "{x:?}"
        );
        assert!(kkt_residual(&p, x, s.y()) <= 1e-9);
    };
    assert_eq!(s.solve_cold(), Status::Solved);
    check(&s);
    assert!(!s.info().range_space);
    // Hinted start with a new factorisation: range-space form.
    s.set_hint(&[dense_qp::RowState::AtUpper; 2]).unwrap();
    assert_eq!(s.solve(), Status::Solved, "{:?}", s.info());
    check(&s);
    // The same with the range-space start off: J form.
    s.settings_mut().range_space_hot = false;
    s.set_hint(&[dense_qp::RowState::AtUpper; 2]).unwrap();
    assert_eq!(s.solve(), Status::Solved, "{:?}", s.info());
    check(&s);
    assert!(!s.info().range_space);
}

/// The hand-over from the range-space form to `J`: with no active-set changes allowed in the
/// range-space form, every hot start that needs one continues in the `J` form, certified and
/// equal to the cold solution.
#[test]
fn range_space_hands_over_to_j() {
    let mut rng = ChaCha8Rng::seed_from_u64(33);
    let mut s = DenseQp::new(30, 90);
    s.settings_mut().range_space_changes = Some(0);
    let mut cold = DenseQp::new(30, 90);
    let mut handed_over = 0;
    for k in 0..20 {
        let p = random_qp(
            &mut rng,
            30,
            90,
            RandOpts {
                soft: if k % 2 == 0 { 0.3 } else { 0.0 },
                ..RandOpts::default()
            },
        );
        p.load(&mut cold);
        assert_eq!(cold.solve_cold(), Status::Solved);
        p.load(&mut s);
        // A poor hint: every row at its upper bound.
        s.set_hint(&vec![dense_qp::RowState::AtUpper; p.m]).unwrap();
        assert_eq!(s.solve(), Status::Solved, "case {k}: {:?}", s.info());
        assert!(kkt_residual(&p, s.x(), s.y()) <= 1e-9);
        assert!(max_abs_diff(s.x(), cold.x()) <= 1e-8);
        handed_over += (!s.info().range_space) as usize;
    }
    assert!(handed_over >= 15, "handed over {handed_over}");
}
