//! Scratch: clairvoyant LP floor of the vertical IAE under the thrust-rate bound, for a
//! controller starting at its model's hover. Tn_k = thrust of the nominal run (CSV arg 1),
//! plant mass 0.5, e'' = (T - Tn)/m. min sum |e| dt s.t. |T_k - T_{k-1}| <= 0.003, T_{-1} = f m g.
use clarabel::algebra::CscMatrix;
use clarabel::solver::*;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 3 {
        eprintln!(
            "usage: mismatch_floor (NOMINAL_RUN.csv | ref:MARGIN:NCTRL) F1,F2,...\n  \
             e.g. cargo run --release -p quad-controller --example mismatch_floor -- ref:0.05:26 0.952,1.048\n  \
             F: the start thrust as a fraction of the plant's m g"
        );
        std::process::exit(2);
    }
    let tn: Vec<f64> = if a[1].starts_with("ref:") {
        // ref:MARGIN:NCTRL -> flat thrust of that bound-aware reference (plant params)
        let parts: Vec<&str> = a[1].split(':').collect();
        let margin: f64 = parts[1].parse().unwrap();
        let nc: usize = parts[2].parse().unwrap();
        let model = quad_model::QuadParams::default();
        let mut tun = quad_controller::Tuning::default_tuning();
        tun.n_ctrl = nc;
        let mut cfg = quad_controller::ReferenceConfig {
            n_ctrl: nc,
            ..Default::default()
        };
        cfg.limits = quad_controller::reference::DerivativeLimits::for_bounds(
            &quad_controller::reference::enforced_bounds(&tun),
            &model,
            0.01,
            cfg.psi,
            margin,
        )
        .unwrap();
        match quad_controller::Reference::new(&cfg, &model) {
            Ok(r) => (0..1000)
                .map(|k| r.sample(k as f64 * 0.01).thrust)
                .collect(),
            Err(e) => {
                println!("margin {margin} n_ctrl {nc}: {e}");
                return;
            }
        }
    } else {
        let txt = std::fs::read_to_string(&a[1]).unwrap();
        txt.lines()
            .skip(1)
            .map(|l| l.split(',').nth(4).unwrap().parse().unwrap())
            .collect()
    };
    if a[1].starts_with("ref:") {
        print!("{} ", a[1]);
    }
    let rate: f64 = a.get(3).map(|s| s.parse().unwrap()).unwrap_or(0.003);
    for f in a[2].split(',').map(|s| s.parse::<f64>().unwrap()) {
        let n = tn.len();
        let (m, dt) = (0.5, 0.01);
        let t0 = f * 0.5 * 9.81;
        // vars: T 0..n, e n..2n+1, v 2n+1..3n+2, s 3n+2..4n+3
        let it = |k: usize| k;
        let ie = |k: usize| n + k;
        let iv = |k: usize| 2 * n + 1 + k;
        let is = |k: usize| 3 * n + 2 + k;
        let nv = 4 * n + 3;
        let (mut ri, mut ci, mut vv, mut b) = (vec![], vec![], vec![], vec![]);
        let mut row = 0;
        let push = |r: usize,
                    c: usize,
                    v: f64,
                    ri: &mut Vec<usize>,
                    ci: &mut Vec<usize>,
                    vv: &mut Vec<f64>| {
            ri.push(r);
            ci.push(c);
            vv.push(v);
        };
        // equalities
        push(row, ie(0), 1.0, &mut ri, &mut ci, &mut vv);
        b.push(0.0);
        row += 1;
        push(row, iv(0), 1.0, &mut ri, &mut ci, &mut vv);
        b.push(0.0);
        row += 1;
        for (k, tn_k) in tn.iter().copied().enumerate().take(n) {
            // e_{k+1} - e_k - dt v_k - dt^2/2/m T_k = -dt^2/2/m Tn_k
            push(row, ie(k + 1), 1.0, &mut ri, &mut ci, &mut vv);
            push(row, ie(k), -1.0, &mut ri, &mut ci, &mut vv);
            push(row, iv(k), -dt, &mut ri, &mut ci, &mut vv);
            push(row, it(k), -dt * dt / 2.0 / m, &mut ri, &mut ci, &mut vv);
            b.push(-dt * dt / 2.0 / m * tn_k);
            row += 1;
            push(row, iv(k + 1), 1.0, &mut ri, &mut ci, &mut vv);
            push(row, iv(k), -1.0, &mut ri, &mut ci, &mut vv);
            push(row, it(k), -dt / m, &mut ri, &mut ci, &mut vv);
            b.push(-dt / m * tn_k);
            row += 1;
        }
        let neq = row;
        for k in 0..n {
            // T_k - T_{k-1} <= rate ; -(..) <= rate
            push(row, it(k), 1.0, &mut ri, &mut ci, &mut vv);
            if k > 0 {
                push(row, it(k - 1), -1.0, &mut ri, &mut ci, &mut vv);
            }
            b.push(rate + if k == 0 { t0 } else { 0.0 });
            row += 1;
            push(row, it(k), -1.0, &mut ri, &mut ci, &mut vv);
            if k > 0 {
                push(row, it(k - 1), 1.0, &mut ri, &mut ci, &mut vv);
            }
            b.push(rate - if k == 0 { t0 } else { 0.0 });
            row += 1;
        }
        for k in 0..=n {
            push(row, ie(k), 1.0, &mut ri, &mut ci, &mut vv);
            push(row, is(k), -1.0, &mut ri, &mut ci, &mut vv);
            b.push(0.0);
            row += 1;
            push(row, ie(k), -1.0, &mut ri, &mut ci, &mut vv);
            push(row, is(k), -1.0, &mut ri, &mut ci, &mut vv);
            b.push(0.0);
            row += 1;
        }
        let nin = row - neq;
        let amat = CscMatrix::new_from_triplets(row, nv, ri, ci, vv);
        let p = CscMatrix::zeros((nv, nv));
        let mut q = vec![0.0; nv];
        for k in 0..n {
            q[is(k)] = dt;
        }
        let cones = [ZeroConeT(neq), NonnegativeConeT(nin)];
        let st = DefaultSettings {
            verbose: false,
            ..DefaultSettings::default()
        };
        let mut s = DefaultSolver::new(&p, &q, &amat, &b, &cones, st).unwrap();
        s.solve();
        let x = &s.solution.x;
        let emax = (0..=n).map(|k| x[ie(k)].abs()).fold(0.0, f64::max);
        println!(
            "f {f:.3} rate {rate}: status {:?} vertical IAE floor {:.4} max {:.4}",
            s.solution.status, s.solution.obj_val, emax
        );
    }
}
