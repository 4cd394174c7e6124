//! Per-phase timing on one attitude-shaped QP (min over repeated batches): `set_hessian`
//! (Cholesky), `set_hessian` + hot solve (range-space start), a hot solve reusing the `J`
//! factorisation (H unchanged, as in the torque layer), and a cold solve.
#[path = "../tests/common/mod.rs"]
mod common;
use common::mpc::AttitudeSeq;
use dense_qp::DenseQp;
use std::time::Instant;

fn best(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut b = f64::INFINITY;
    for _ in 0..40 {
        let t = Instant::now();
        for _ in 0..reps {
            f();
        }
        b = b.min(t.elapsed().as_secs_f64() * 1e6 / reps as f64);
    }
    b
}

fn main() {
    let mut seq = AttitudeSeq::new(1);
    let mut s = DenseQp::new(39, 120);
    for _ in 0..60 {
        let p = seq.qp();
        p.load(&mut s);
        s.solve();
        seq.advance(s.x());
    }
    let p = seq.qp();
    p.load(&mut s);
    s.solve();
    let h = p.h.clone();
    let t_h = best(200, || s.set_hessian(&h).unwrap());
    let t_hs = best(100, || {
        s.set_hessian(&h).unwrap();
        s.solve();
    });
    let active = s.info().active;
    // Same H without the range-space start: the first solve builds J, the next ones reuse it.
    s.settings_mut().range_space_hot = false;
    s.set_hessian(&h).unwrap();
    s.solve();
    let t_reuse = best(200, || {
        s.solve();
    });
    assert!(s.info().factor_reused);
    let t_cold = best(20, || {
        s.solve_cold();
    });
    println!(
        "attitude (active {active}): set_hessian {t_h:.2} us, set_hessian + hot solve {t_hs:.2} us (range-space), hot solve with reused factorisation {t_reuse:.2} us, cold {t_cold:.2} us"
    );
}
