//! MPC-shaped QP sequences (attitude LTV layer, torque layer with L1 soft rows) in closed
//! loop: every solve certified, equal to Clarabel's, hot starts cheaper than cold ones.

#![allow(clippy::needless_range_loop)]

mod common;

use common::mpc::{AttitudeSeq, TorqueSeq};
use common::*;
use dense_qp::{DenseQp, RowState, Status};

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

#[test]
fn attitude_sequence_hot_vs_cold_vs_clarabel() {
    for (scenario, range_space) in [(0, true), (1, true), (1, false)] {
        let mut seq = AttitudeSeq::new(scenario);
        assert_eq!((seq.nv, seq.m, seq.one_sided_rows()), (39, 120, 240));
        let mut hot = DenseQp::new(39, 120);
        hot.settings_mut().range_space_hot = range_space;
        let mut cold = DenseQp::new(39, 120);
        let p0 = seq.qp();
        p0.load(&mut hot);
        p0.load(&mut cold);
        let (mut hot_it, mut cold_it, mut max_active) = (0, 0, 0);
        let steps = 120;
        for k in 0..steps {
            let p = seq.qp();
            hot.set_hessian(&p.h).unwrap();
            hot.set_linear(&p.q).unwrap();
            hot.set_bounds(&p.lo, &p.up).unwrap();
            assert_eq!(hot.solve(), Status::Solved, "step {k}: {:?}", hot.info());
            assert_eq!(hot.info().hot_started, k > 0);
            assert!(!hot.info().factor_reused, "H changed");
            assert!(hot.info().kkt.max() <= 1e-9);
            assert!(kkt_residual(&p, hot.x(), hot.y()) <= 1e-9);
            hot_it += hot.info().iterations;
            max_active = max_active.max(hot.info().active);
            cold.set_hessian(&p.h).unwrap();
            cold.set_linear(&p.q).unwrap();
            cold.set_bounds(&p.lo, &p.up).unwrap();
            assert_eq!(cold.solve_cold(), Status::Solved);
            cold_it += cold.info().iterations;
            assert!(max_abs_diff(hot.x(), cold.x()) <= 1e-9 * (1.0 + inf_norm(cold.x())));
            if k % 4 == 0 {
                let xc = clarabel_solve(&p).expect("clarabel");
                let dx = max_abs_diff(hot.x(), &xc);
                assert!(dx <= 1e-6 * (1.0 + inf_norm(&xc)), "step {k}: dx {dx:e}");
            }
            seq.advance(hot.x());
        }
        eprintln!(
            "attitude scenario {scenario} range-space {range_space}: iterations hot {hot_it} cold {cold_it}, max active {max_active}"
        );
        assert!(max_active >= 10, "the sequence should be constrained");
        assert!(hot_it * 3 < cold_it);
    }
}

fn torque_case(bounded: bool, kick: f64) {
    let mut seq = TorqueSeq::new(bounded, kick);
    let mut hot = DenseQp::new(8, 32);
    let mut cold = DenseQp::new(8, 32);
    let p0 = seq.qp();
    p0.load(&mut hot);
    p0.load(&mut cold);
    let (mut hot_it, mut cold_it, mut saturated, mut reused) = (0, 0, 0, 0);
    for k in 0..300 {
        let p = seq.qp();
        // Constant H: only q and the bounds change.
        hot.set_linear(&p.q).unwrap();
        hot.set_bounds(&p.lo, &p.up).unwrap();
        assert_eq!(hot.solve(), Status::Solved, "step {k}: {:?}", hot.info());
        assert!(kkt_residual(&p, hot.x(), hot.y()) <= 1e-9);
        hot_it += hot.info().iterations;
        reused += hot.info().factor_reused as usize;
        saturated += hot
            .row_states()
            .iter()
            .filter(|r| matches!(r, RowState::AboveUpper | RowState::BelowLower))
            .count();
        cold.set_linear(&p.q).unwrap();
        cold.set_bounds(&p.lo, &p.up).unwrap();
        assert_eq!(cold.solve_cold(), Status::Solved);
        cold_it += cold.info().iterations;
        assert!(max_abs_diff(hot.x(), cold.x()) <= 1e-9 * (1.0 + inf_norm(cold.x())));
        if k % 3 == 0 {
            // Clarabel on the slack form: 24 variables / 80 rows (16 / 56 for yaw).
            let xc = clarabel_solve(&p).expect("clarabel");
            let dx = max_abs_diff(hot.x(), &xc);
            assert!(dx <= 1e-6 * (1.0 + inf_norm(&xc)), "step {k}: dx {dx:e}");
            let (f, fc) = (p.objective(hot.x()), p.objective(&xc));
            assert!(f <= fc + 1e-9 * (1.0 + fc.abs()), "objective {f} vs {fc}");
        }
        seq.advance(hot.x());
    }
    eprintln!(
        "torque bounded={bounded} kick={kick}: iterations hot {hot_it} cold {cold_it}, saturated row-steps {saturated}, factor reused {reused}"
    );
    if kick > 0.0 {
        assert!(saturated > 0, "kicks should saturate soft rows");
    }
    assert!(hot_it < cold_it);
}

#[test]
fn torque_roll_sequence() {
    torque_case(true, 0.0);
    torque_case(true, 0.5);
}

#[test]
fn torque_yaw_sequence() {
    torque_case(false, 0.0);
    torque_case(false, 0.5);
}
