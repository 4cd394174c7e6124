//! Region-of-attraction probe (docs/region-of-attraction.md): one 30 s run per line of
//! arguments `kind dx dy dz dvx dvy dvz droll dpitch dyaw dp dq dr` (m, m/s, deg, deg/s),
//! or `grid [pos|vel|corners|combined]` for the acceptance grid of `tests/roa.rs` (`corners`: the
//! attitude, rate and combined starts, rates first; `combined`: `COMBINED=n,seed` random starts
//! at the set's full magnitudes, `roa::combined_full_starts`).

use quad_controller::controller::ControllerKind;
use quad_sim::roa::{Perturbation, combined_full_starts, directions26, run_tuned};

fn show(kind: ControllerKind, p: &Perturbation) -> bool {
    // The tuning from TUNING, PROBE_SET, SAMPLED_LEAD, ... (`quad_sim::probe_tuning`).
    let t = quad_sim::probe_tuning().unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let (v, r) = run_tuned(kind, &t, p).expect("run");
    let d = r.diverged.as_ref().map_or(String::new(), |d| d.1.clone());
    if let Ok(every) = std::env::var("ROA_TRACE") {
        let every: usize = every.parse().expect("ROA_TRACE: samples");
        for row in r.rows.iter().step_by(every) {
            println!(
                "  t {:6.2} pos {:7.3} {:7.3} {:7.3} ref {:7.3} {:7.3} {:7.3} eta {:6.2} {:6.2} {:6.2} T {:.3} star {:6.2} {:6.2}",
                row.t,
                row.pos[0],
                row.pos[1],
                row.pos[2],
                row.pos_ref[0],
                row.pos_ref[1],
                row.pos_ref[2],
                row.eta[0].to_degrees(),
                row.eta[1].to_degrees(),
                row.eta[2].to_degrees(),
                row.command.thrust,
                row.diag.phi_star.to_degrees(),
                row.diag.theta_star.to_degrees()
            );
        }
    }
    println!(
        "{:8} dp {:?} dv {:?} eta {:?} w {:?}: settled {} late {:.4} iae {:.3} viol {} [{}] fail {} {}",
        kind.name(),
        p.dp.map(|v| (v * 1000.0).round() / 1000.0),
        p.dv.map(|v| (v * 1000.0).round() / 1000.0),
        p.deta_deg,
        p.dw_deg,
        v.settled(),
        v.late_max,
        v.iae,
        v.violations,
        v.broken,
        v.failures,
        d
    );
    v.settled()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kinds = [ControllerKind::Mpc, ControllerKind::MpcDob];
    if args.first().map(String::as_str) == Some("grid") {
        let what = args.get(1).map_or("all", String::as_str);
        let mut ok = 0;
        let mut n = 0;
        if what == "combined" {
            // COMBINED=n[,seed]: n starts at full magnitude, combined (roa::combined_full_starts).
            let spec = std::env::var("COMBINED").unwrap_or_else(|_| "40,1".into());
            let (count, seed) = spec.split_once(',').unwrap_or((&spec, "1"));
            let count: usize = count.parse().expect("COMBINED: count");
            let seed: u64 = seed.parse().expect("COMBINED: seed");
            let tuning = quad_sim::probe_tuning().expect("tuning");
            for p in combined_full_starts(&tuning, count, seed) {
                for kind in kinds {
                    n += 1;
                    ok += usize::from(show(kind, &p));
                }
            }
            println!("{ok}/{n} settled");
            return;
        }
        if what == "corners" {
            // The starts of tests/roa.rs `attitude_and_rate_corners_and_combined_starts`.
            let c = 1.0 / 3f64.sqrt();
            let tilt = |r: f64, p: f64| Perturbation {
                deta_deg: [r, p, 0.0],
                ..Default::default()
            };
            let starts = [
                Perturbation {
                    dw_deg: [10.0, -10.0, 10.0],
                    ..Default::default()
                },
                Perturbation {
                    dw_deg: [-10.0, -10.0, -10.0],
                    ..Default::default()
                },
                Perturbation {
                    dp: [0.5 * c; 3],
                    dv: [0.25 * c; 3],
                    deta_deg: [2.5, 2.5, 5.0],
                    dw_deg: [5.0; 3],
                },
                Perturbation {
                    dp: [c, c, c],
                    dv: [0.5 * c, 0.5 * c, 0.5 * c],
                    deta_deg: [5.0, 5.0, 0.0],
                    ..Default::default()
                },
                tilt(5.0, 5.0),
                tilt(-5.0, 5.0),
                tilt(5.0, -5.0),
                tilt(-5.0, -5.0),
                Perturbation {
                    deta_deg: [0.0, 0.0, 10.0],
                    ..Default::default()
                },
                Perturbation {
                    deta_deg: [0.0, 0.0, -10.0],
                    ..Default::default()
                },
            ];
            for kind in kinds {
                for p in &starts {
                    n += 1;
                    ok += usize::from(show(kind, p));
                }
            }
            println!("{ok}/{n} settled");
            return;
        }
        for kind in kinds {
            for d in directions26() {
                if what == "all" || what == "pos" {
                    n += 1;
                    ok += usize::from(show(
                        kind,
                        &Perturbation {
                            dp: d,
                            ..Default::default()
                        },
                    ));
                }
                if what == "all" || what == "vel" {
                    n += 1;
                    ok += usize::from(show(
                        kind,
                        &Perturbation {
                            dv: d.map(|c| 0.5 * c),
                            ..Default::default()
                        },
                    ));
                }
            }
        }
        println!("{ok}/{n} settled");
        return;
    }
    let kind = ControllerKind::from_name(&args[0]).expect("kind");
    let v: Vec<f64> = args[1..]
        .iter()
        .map(|s| s.parse().expect("number"))
        .collect();
    let g = |i: usize| v.get(i).copied().unwrap_or(0.0);
    let p = Perturbation {
        dp: [g(0), g(1), g(2)],
        dv: [g(3), g(4), g(5)],
        deta_deg: [g(6), g(7), g(8)],
        dw_deg: [g(9), g(10), g(11)],
    };
    show(kind, &p);
}
