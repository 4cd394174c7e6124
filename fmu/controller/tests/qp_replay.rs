//! Replay of recorded closed-loop QPs through the controller's solve path (docs/design.md
//! §12.3; issue: performance).
//!
//! `tests/data/qp_replay.bin.gz` holds 2104 QPs the two MPC layers solved while `mpc_dob`
//! (default tuning) flew both paper scenarios (recorded by `cargo run --release -p quad-sim
//! --example record_qps`): the attitude QP of every 20th step and the three torque QPs of every
//! 3rd. Each sequence is replayed in order, so the fast path hot-starts as in the closed loop,
//! and then again with random data of the same shapes. For every QP:
//! - the fast path's answer, when it certifies one, satisfies the KKT conditions of the
//!   original problem (slack variables and all), computed here from the data, to 1e-9;
//! - it equals Clarabel's (run alone on the same QP) to 1e-6;
//! - a QP the fast path declines is solved by the fallback.

use flate2::read::GzDecoder;
use quad_controller::SolveStatus;
use quad_controller::mpc::record::{QpReplay, QpSequence, QpStep, ReplayStep};
use std::io::Read;

fn recorded() -> Vec<QpSequence> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/qp_replay.bin.gz");
    let file = std::fs::File::open(path).expect("the recorded QPs");
    let mut bytes = Vec::new();
    GzDecoder::new(file)
        .read_to_end(&mut bytes)
        .expect("gzip of the recorded QPs");
    bincode::deserialize(&bytes).expect("bincode of the recorded QPs")
}

/// `P` (upper pattern, values `p`) times `x`.
fn p_times(seq: &QpSequence, p: &[f64], x: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; x.len()];
    for j in 0..seq.p.n {
        let (lo, hi) = (seq.p.colptr[j], seq.p.colptr[j + 1]);
        for (&i, &pk) in seq.p.rowval[lo..hi].iter().zip(&p[lo..hi]) {
            out[i] += pk * x[j];
            if i != j {
                out[j] += pk * x[i];
            }
        }
    }
    out
}

/// Worst KKT residual of the original problem `min 1/2 x'Px + q'x, A x <= b` at the fast
/// path's `x` (slacks included) with multipliers built from its row multipliers `y`, each
/// relative to the size of the terms it compares.
fn kkt_residual(seq: &QpSequence, p: &[f64], st: &QpStep, r: &ReplayStep) -> f64 {
    let (nf, rows) = seq.fast.as_ref().expect("a fast path");
    let y = r.y.as_ref().expect("multipliers of a certified step");
    let x = &r.x;
    let (n, m) = seq.dims();
    let a: Vec<Vec<f64>> = (0..m).map(|i| seq.a.row(i)).collect();
    let ax: Vec<f64> = a
        .iter()
        .map(|row| row.iter().zip(x).map(|(u, v)| u * v).sum())
        .collect();
    // Multipliers of the original rows: the upper row takes y > 0, the lower row y < 0; each
    // slack's own row (`-s <= 0`) takes what its cost leaves.
    let mut lam = vec![0.0; m];
    for (row, &yr) in rows.iter().zip(y) {
        if yr > 0.0 {
            lam[row.upper] = yr;
        } else if let Some(l) = row.lower {
            lam[l] = -yr;
        }
    }
    for (i, row) in a.iter().enumerate() {
        let slack_only = (0..n).filter(|&j| row[j] != 0.0).collect::<Vec<_>>();
        if let [c] = slack_only[..]
            && c >= *nf
            && row[c] == -1.0
            && st.b[i] == 0.0
        {
            let used: f64 = (0..m)
                .filter(|&k| k != i && a[k][c] != 0.0)
                .map(|k| lam[k])
                .sum();
            lam[i] = st.q[c] - used;
        }
    }
    let px = p_times(seq, p, x);
    let mut worst: f64 = 0.0;
    for j in 0..n {
        let at_lam: f64 = (0..m).map(|i| a[i][j] * lam[i]).sum();
        let g = px[j] + st.q[j] + at_lam;
        let scale = 1.0 + px[j].abs() + st.q[j].abs() + at_lam.abs();
        worst = worst.max(g.abs() / scale);
    }
    for i in 0..m {
        let scale = 1.0 + st.b[i].abs() + ax[i].abs();
        // Primal feasibility, dual feasibility, complementarity.
        worst = worst.max((ax[i] - st.b[i]).max(0.0) / scale);
        worst = worst.max((-lam[i]).max(0.0) / (1.0 + lam[i].abs()));
        worst = worst.max((lam[i] * (st.b[i] - ax[i])).abs() / (scale * (1.0 + lam[i].abs())));
    }
    worst
}

#[derive(Default)]
struct Tally {
    qps: usize,
    fast: usize,
    declined: usize,
    worst_kkt: f64,
    worst_diff: f64,
}

fn replay(seq: &QpSequence, steps: &[QpStep], tally: &mut Tally) {
    let mut rp = QpReplay::new(seq).unwrap_or_else(|e| panic!("{}: {e}", seq.name));
    let mut p = seq.p.nzval.clone();
    for (k, st) in steps.iter().enumerate() {
        if !st.p.is_empty() {
            p.clone_from(&st.p);
        }
        let r = rp
            .step(st)
            .unwrap_or_else(|e| panic!("{} step {k}: {e}", seq.name));
        tally.qps += 1;
        assert_ne!(
            r.clarabel_status,
            SolveStatus::Failed,
            "{} step {k}: Clarabel",
            seq.name
        );
        assert_ne!(
            r.status,
            SolveStatus::Failed,
            "{} step {k}: the controller's solve (fast path {}, fallback)",
            seq.name,
            if r.fast { "certified" } else { "declined" }
        );
        if !r.fast {
            tally.declined += 1;
            continue;
        }
        tally.fast += 1;
        let kkt = kkt_residual(seq, &p, st, &r);
        assert!(kkt <= 1e-9, "{} step {k}: KKT residual {kkt:e}", seq.name);
        let scale = 1.0 + r.clarabel_x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff =
            r.x.iter()
                .zip(&r.clarabel_x)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
                / scale;
        assert!(
            diff <= 1e-6,
            "{} step {k}: fast path and Clarabel differ by {diff:e}",
            seq.name
        );
        tally.worst_kkt = tally.worst_kkt.max(kkt);
        tally.worst_diff = tally.worst_diff.max(diff);
    }
}

#[test]
fn recorded_closed_loop_qps_match_clarabel() {
    let all = recorded();
    let mut tally = Tally::default();
    for seq in &all {
        replay(seq, &seq.steps, &mut tally);
    }
    println!(
        "{} recorded QPs: {} certified by the fast path, {} declined (solved by the fallback); worst KKT residual {:e}, worst difference to Clarabel {:e}",
        tally.qps, tally.fast, tally.declined, tally.worst_kkt, tally.worst_diff
    );
    assert!(tally.qps >= 2000, "{} QPs recorded", tally.qps);
    assert!(all.iter().any(|s| s.name.starts_with("attitude")));
    assert!(all.iter().any(|s| s.name.starts_with("torque")));
}

/// Random well-posed QPs of the recorded shapes: each sequence's own `P` and `A`, random `q`
/// and a random `b` that a random point satisfies (so every QP is feasible), seeded.
#[test]
fn random_qps_of_the_recorded_shapes_match_clarabel() {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut uniform = move || {
        // xorshift64*: a fixed, seeded stream (no dependency for a test generator).
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut tally = Tally::default();
    for seq in recorded() {
        let (n, m) = seq.dims();
        let nf = seq.fast.as_ref().map_or(n, |f| f.0);
        let base = &seq.steps[0];
        let scale_q = base.q.iter().fold(1e-3f64, |s, v| s.max(v.abs()));
        let steps: Vec<QpStep> = (0..60)
            .map(|_| {
                // Slacks at zero: the soft rows hold at x0 too; a slack's own row keeps its
                // recorded `-s <= 0`.
                let x0: Vec<f64> = (0..n)
                    .map(|j| if j < nf { uniform() - 0.5 } else { 0.0 })
                    .collect();
                let b = (0..m)
                    .map(|i| {
                        let row = seq.a.row(i);
                        if row[..nf].iter().all(|&v| v == 0.0) {
                            return base.b[i];
                        }
                        let ax: f64 = row.iter().zip(&x0).map(|(a, x)| a * x).sum();
                        ax + 0.5 * uniform()
                    })
                    .collect();
                let q = (0..n)
                    .map(|j| {
                        if j < nf {
                            scale_q * (2.0 * uniform() - 1.0)
                        } else {
                            base.q[j]
                        }
                    })
                    .collect();
                QpStep {
                    p: Vec::new(),
                    q,
                    b,
                }
            })
            .collect();
        let mut s = seq.clone();
        s.steps = steps.clone();
        replay(&s, &steps, &mut tally);
    }
    println!(
        "{} random QPs: {} certified by the fast path, {} declined; worst KKT {:e}, worst difference {:e}",
        tally.qps, tally.fast, tally.declined, tally.worst_kkt, tally.worst_diff
    );
    assert!(
        tally.fast > tally.qps / 2,
        "the fast path certified {} of {}",
        tally.fast,
        tally.qps
    );
}
