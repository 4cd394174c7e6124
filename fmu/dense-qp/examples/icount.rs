//! Deterministic cost measure for tuning: run under `valgrind --tool=callgrind` with
//! passes 1 and 2 and difference the instruction counts. Args: case hot|cold passes.
#[path = "../tests/common/mod.rs"]
mod common;
use common::mpc::{AttitudeSeq, TorqueSeq};
use dense_qp::DenseQp;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = args[1].as_str();
    let hot = args[2] == "hot";
    let passes: usize = args[3].parse().unwrap();
    let (qps, set_h) = match case {
        "attitude" => {
            let mut seq = AttitudeSeq::new(1);
            let mut s = DenseQp::new(39, 120);
            (
                (0..100)
                    .map(|_| {
                        let p = seq.qp();
                        p.load(&mut s);
                        s.solve_cold();
                        seq.advance(s.x());
                        p
                    })
                    .collect::<Vec<_>>(),
                true,
            )
        }
        _ => {
            let mut seq = TorqueSeq::new(true, 0.5);
            let mut s = DenseQp::new(8, 32);
            (
                (0..100)
                    .map(|_| {
                        let p = seq.qp();
                        p.load(&mut s);
                        s.solve_cold();
                        seq.advance(s.x());
                        p
                    })
                    .collect::<Vec<_>>(),
                false,
            )
        }
    };
    let mut s = DenseQp::new(qps[0].n, qps[0].m);
    qps[0].load(&mut s);
    let mut acc = 0.0;
    for _ in 0..passes {
        for p in &qps {
            if set_h {
                s.set_hessian(&p.h).unwrap();
            }
            s.set_linear(&p.q).unwrap();
            s.set_bounds(&p.lo, &p.up).unwrap();
            if hot {
                s.solve();
            } else {
                s.solve_cold();
            }
            acc += s.x()[0];
        }
    }
    println!("{acc}");
}
