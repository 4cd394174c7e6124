use super::*;
use quad_model::kinematics::r_e3;

fn model() -> QuadParams {
    QuadParams::default()
}

fn plain(n_ctrl: usize) -> Reference {
    let cfg = ReferenceConfig {
        n_ctrl,
        ..ReferenceConfig::default()
    };
    Reference::new(&cfg, &model()).expect("plain reference")
}

/// The fewest control points with which the bound-aware reference fits the `default` tuning's
/// bounds (23 does not converge, 20 cannot meet the printed thrust rate bound: see
/// `twenty_control_points_cannot_fit_the_thrust_rate_bound`).
const N_FIT: usize = 24;

fn default_tuning_fit() -> Tuning {
    Tuning {
        n_ctrl: N_FIT,
        ..Tuning::default_tuning()
    }
}

fn bound_aware() -> Reference {
    let t = default_tuning_fit();
    let cfg = ReferenceConfig::for_tuning(&t, &model()).expect("config");
    Reference::new(&cfg, &model()).expect("bound-aware reference")
}

/// Non-default configurations: degree 7, three waypoints, other times, a yaw.
fn custom_configs() -> Vec<ReferenceConfig> {
    vec![
        ReferenceConfig {
            degree: 7,
            n_ctrl: 16,
            ..ReferenceConfig::default()
        },
        ReferenceConfig {
            waypoints: vec![[1.0, -2.0, 3.0], [2.0, -1.0, 3.5], [0.5, 0.5, 3.0]],
            times: vec![2.0, 6.0, 12.0],
            degree: 5,
            n_ctrl: 14,
            psi: 0.6,
            limits: DerivativeLimits::default(),
        },
        ReferenceConfig {
            waypoints: vec![[0.0, 0.0, 1.0], [0.3, 0.1, 1.2], [0.0, 0.4, 1.0]],
            times: vec![0.0, 2.5, 6.0],
            degree: 7,
            n_ctrl: 15,
            psi: -1.2,
            limits: DerivativeLimits::default(),
        },
    ]
}

fn all_references() -> Vec<Reference> {
    let mut v = vec![plain(16), plain(20), bound_aware()];
    for cfg in custom_configs() {
        v.push(Reference::new(&cfg, &model()).expect("custom reference"));
    }
    v
}

/// Times strictly inside `(t0, tN)`, staying `margin` away from every knot (derivatives of
/// order `degree` jump there).
fn interior_times(r: &Reference, margin: f64) -> Vec<f64> {
    let (t0, t1) = (r.t_start(), r.t_end());
    (1..400)
        .map(|k| t0 + (t1 - t0) * (k as f64 + 0.137) / 400.0)
        .filter(|t| r.knots().iter().all(|k| (t - k).abs() > margin))
        .filter(|&t| t > t0 + margin && t < t1 - margin)
        .collect()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
fn reference_is_clone_send_sync_debug() {
    fn check<T: Clone + Send + Sync + std::fmt::Debug>() {}
    check::<Reference>();
    check::<BoundReport>();
}

#[test]
fn every_waypoint_is_hit_at_its_time() {
    for r in all_references() {
        let cfg = r.config().clone();
        for (w, &t) in cfg.waypoints.iter().zip(&cfg.times) {
            // Through the spline itself, not the rest hold: just inside the ends.
            let s = r.sample(t);
            for i in 0..3 {
                assert!(
                    (s.pos[i] - w[i]).abs() < 1e-9,
                    "degree {} n {}: waypoint {w:?} at t = {t}: {:?}",
                    cfg.degree,
                    cfg.n_ctrl,
                    s.pos
                );
            }
        }
        let last = r.spans.len() - 1;
        let start = r.eval_span(0, 0.0)[0];
        let end = r.eval_span(last, 1.0)[0];
        for i in 0..3 {
            assert!((start[i] - cfg.waypoints[0][i]).abs() < 1e-9);
            assert!((end[i] - cfg.waypoints[cfg.waypoints.len() - 1][i]).abs() < 1e-9);
        }
    }
}

#[test]
fn spline_derivatives_match_central_differences() {
    let h = 1e-4;
    for r in all_references() {
        for t in interior_times(&r, 2.0 * h) {
            let (m, c, p) = (r.sample(t - h), r.sample(t), r.sample(t + h));
            let pairs = [
                ("vel", m.pos, c.vel, p.pos),
                ("acc", m.vel, c.acc, p.vel),
                ("jerk", m.acc, c.jerk, p.acc),
                ("snap", m.jerk, c.snap, p.jerk),
            ];
            for (name, lo, d, hi) in pairs {
                for i in 0..3 {
                    let fd = (hi[i] - lo[i]) / (2.0 * h);
                    let scale = 1.0 + d[i].abs();
                    assert!(
                        (fd - d[i]).abs() < 1e-5 * scale,
                        "{name}[{i}] at t = {t}: {} vs central difference {fd}",
                        d[i]
                    );
                }
            }
        }
    }
}

/// Eq. 2 with the nominal drag: `acc = (T/m) R e3 - g e3 + F_drag(vel)/m`.
#[test]
fn flat_inputs_reproduce_the_reference_acceleration() {
    let m = model();
    for r in all_references() {
        for t in interior_times(&r, 0.0) {
            let s = r.sample(t);
            let z = r_e3(s.eta);
            let drag = m.drag_force(s.vel);
            for i in 0..3 {
                let g = if i == 2 { m.g } else { 0.0 };
                let acc = s.thrust / m.m * z[i] - g + drag[i] / m.m;
                assert!(
                    (acc - s.acc[i]).abs() < 1e-9,
                    "t = {t}, axis {i}: {acc} vs {}",
                    s.acc[i]
                );
            }
            assert_eq!(s.eta[2], r.config().psi);
        }
    }
}

#[test]
fn flat_thrust_angles_with_disturbance_and_without_drag() {
    let m = model();
    let acc = [0.3, -0.4, 0.2];
    let vel = [1.5, -0.7, 0.4];
    let d_hat = [0.1, 0.05, -0.2];
    for psi in [0.0, 0.7, -2.0] {
        let (t, phi, theta) = flat_thrust_angles(&m, acc, vel, psi, d_hat);
        let z = r_e3([phi, theta, psi]);
        let drag = m.drag_force(vel);
        for i in 0..3 {
            let g = if i == 2 { m.g } else { 0.0 };
            let back = t / m.m * z[i] - g + drag[i] / m.m + d_hat[i];
            assert!((back - acc[i]).abs() < 1e-12, "psi {psi} axis {i}");
        }
    }
    // A drag-free model drops the drag term.
    let free = QuadParams { cd: 0.0, ..m };
    let (t, phi, theta) = flat_thrust_angles(&free, acc, vel, 0.0, [0.0; 3]);
    let (t0, phi0, theta0) = flat_thrust_angles(&free, acc, [0.0; 3], 0.0, [0.0; 3]);
    assert_eq!((t, phi, theta), (t0, phi0, theta0));
    // Free fall has no thrust direction.
    assert_eq!(
        flat_thrust_angles(&m, [0.0, 0.0, -m.g], [0.0; 3], 0.0, [0.0; 3]),
        (0.0, 0.0, 0.0)
    );
}

/// Whether some velocity component changes sign within `h` of `t`: the drag law `|v| v` is
/// only C^1 there, so `eta_ddot` jumps (by about 1e-3 rad/s^2) and differences straddling it
/// do not converge.
fn near_velocity_zero(r: &Reference, t: f64, h: f64) -> bool {
    let (a, b) = (r.sample(t - h).vel, r.sample(t + h).vel);
    (0..3).any(|i| a[i] * b[i] <= 0.0 && (a[i] != 0.0 || b[i] != 0.0))
}

#[test]
fn eta_derivatives_match_central_differences() {
    let free = QuadParams { cd: 0.0, ..model() };
    let mut refs = all_references();
    refs.push(Reference::new(&ReferenceConfig::default(), &free).unwrap());
    for r in refs {
        let h1 = 1e-5;
        let h2 = 1e-3;
        for t in interior_times(&r, 2.0 * h2) {
            let c = r.sample(t);
            if !near_velocity_zero(&r, t, 2.0 * h2) {
                let (m1, p1) = (r.sample(t - h1), r.sample(t + h1));
                let (m2, p2) = (r.sample(t - h2), r.sample(t + h2));
                for i in 0..3 {
                    let d1 = (p1.eta[i] - m1.eta[i]) / (2.0 * h1);
                    assert!(
                        (d1 - c.eta_dot[i]).abs() < 1e-5,
                        "eta_dot[{i}] at t = {t}: {} vs {d1}",
                        c.eta_dot[i]
                    );
                    let dd1 = (p1.eta_dot[i] - m1.eta_dot[i]) / (2.0 * h1);
                    assert!(
                        (dd1 - c.eta_ddot[i]).abs() < 1e-5,
                        "eta_ddot[{i}] at t = {t}: {} vs {dd1}",
                        c.eta_ddot[i]
                    );
                    let dd2 = (p2.eta[i] - 2.0 * c.eta[i] + m2.eta[i]) / (h2 * h2);
                    assert!(
                        (dd2 - c.eta_ddot[i]).abs() < 1e-5,
                        "eta_ddot[{i}] at t = {t}: {} vs second difference {dd2}",
                        c.eta_ddot[i]
                    );
                }
            }
        }
    }
}

#[test]
fn ends_are_at_rest() {
    let m = model();
    for r in all_references() {
        let cfg = r.config().clone();
        let last = r.spans.len() - 1;
        // The spline's own values at the ends.
        for (j, s) in [(0, 0.0), (last, 1.0)] {
            let d = r.eval_span(j, s);
            for (order, v) in d.iter().enumerate().skip(1) {
                assert!(
                    max_abs(v) < 1e-9,
                    "degree {} n {}: derivative {order} at the end {j}: {v:?}",
                    cfg.degree,
                    cfg.n_ctrl
                );
            }
        }
        // The samples at, before and after the ends, and just inside them.
        let (t0, t1) = (r.t_start(), r.t_end());
        for t in [t0 - 1.0, t0, t0 + 1e-9, t1 - 1e-9, t1, t1 + 5.0] {
            let s = r.sample(t);
            for v in [s.vel, s.acc, s.jerk, s.snap, s.eta_dot, s.eta_ddot] {
                assert!(max_abs(&v) < 1e-6, "t = {t}: {s:?}");
            }
            assert!(max_abs(&s.eta[..2]) < 1e-9, "t = {t}: {s:?}");
            assert!((s.thrust - m.m * m.g).abs() < 1e-9, "t = {t}: {s:?}");
        }
        assert_eq!(r.sample(t0 - 1.0).pos, cfg.waypoints[0]);
        assert_eq!(r.sample(t1 + 1.0).pos, *cfg.waypoints.last().unwrap());
        assert_eq!(r.sample(f64::NAN), r.sample(t0 - 1.0));
    }
}

#[test]
fn snap_cost_is_the_integral_of_the_squared_snap() {
    for r in [plain(20), bound_aware()] {
        // Composite Simpson on the samples, per knot span (the snap is smooth inside each).
        let mut integral = 0.0;
        let k = r.knots();
        for w in k.windows(2).filter(|w| w[1] > w[0]) {
            let n = 200;
            let h = (w[1] - w[0]) / n as f64;
            let f = |t: f64| {
                let s = r.sample(t.clamp(w[0] + 1e-12, w[1] - 1e-12)).snap;
                s.iter().map(|v| v * v).sum::<f64>()
            };
            let mut acc = f(w[0]) + f(w[1]);
            for i in 1..n {
                acc += if i % 2 == 1 { 4.0 } else { 2.0 } * f(w[0] + i as f64 * h);
            }
            integral += acc * h / 3.0;
        }
        let rel = (integral - r.snap_cost()).abs() / r.snap_cost();
        assert!(rel < 1e-6, "{integral} vs {}", r.snap_cost());
    }
    // The bounds cost smoothness: the plain reference is the cheaper one.
    let p = plain(N_FIT);
    assert!(p.snap_cost() < bound_aware().snap_cost());
}

/// docs/design.md §9b measured the plain, fully resting min-snap reference with an independent Python
/// prototype (16 / 18 / 20 control points). The same figures, to their printed rounding.
#[test]
fn plain_reference_needs_what_spec_9b_measured() {
    let expect = [
        (16, 0.44, 23.6, 0.0043),
        (18, 0.45, 20.5, 0.0036),
        (20, 0.49, 17.7, 0.0033),
    ];
    for (n, deta_ddot, eta_ddot, dthrust) in expect {
        let rep = plain(n).bound_report(0.01);
        assert!(
            (rep.deta_ddot_max.to_degrees() - deta_ddot).abs() < 0.005,
            "{n}: {rep:?}"
        );
        assert!(
            (rep.eta_ddot_max.to_degrees() - eta_ddot).abs() < 0.05,
            "{n}: {rep:?}"
        );
        assert!((rep.dthrust_max - dthrust).abs() < 0.00005, "{n}: {rep:?}");
    }
}

#[test]
fn plain_reference_does_not_fit_the_bounds() {
    let rep = plain(20).bound_report(0.01);
    let paper = rep.fits(&enforced_bounds(&Tuning::paper())).unwrap_err();
    assert!(paper.contains("dtaup"), "{paper}");
    let ratio = rep
        .ratios(&enforced_bounds(&Tuning::paper()))
        .into_iter()
        .find(|r| r.0 == "dtaup")
        .unwrap()
        .1;
    assert!(ratio > 4.0, "{ratio}");
    let default = rep
        .fits(&enforced_bounds(&Tuning::default_tuning()))
        .unwrap_err();
    assert!(
        default.contains("taup") && default.contains("dt_max"),
        "{default}"
    );
}

/// `fits` is Ok, a few percent inside every bound: the symmetric ones by ratio, the thrust
/// range by the distance from hover.
fn assert_fits_with_margin(t: &Tuning) {
    let b = enforced_bounds(t);
    let cfg = ReferenceConfig::for_tuning(t, &model()).unwrap();
    assert_eq!(cfg.n_ctrl, t.n_ctrl);
    let r = Reference::new(&cfg, &model()).unwrap();
    let rep = r.bound_report(t.dt);
    rep.fits(&b).unwrap();
    let hover = model().m * model().g;
    for (name, ratio) in rep.ratios(&b) {
        if name != "t_min" && name != "t_max" {
            assert!(ratio <= 0.96, "n_ctrl {}: {name}: {ratio}", t.n_ctrl);
        }
    }
    assert!(
        hover - rep.thrust_min <= 0.96 * (hover - b.t_min),
        "{rep:?}"
    );
    assert!(
        rep.thrust_max - hover <= 0.96 * (b.t_max - hover),
        "{rep:?}"
    );
}

#[test]
fn bound_aware_reference_of_the_default_tuning_fits_its_bounds() {
    assert_fits_with_margin(&Tuning::default_tuning());
}

#[test]
fn bound_aware_reference_fits_from_24_control_points() {
    assert_fits_with_margin(&default_tuning_fit());
}

#[test]
fn twenty_control_points_cannot_fit_the_thrust_rate_bound() {
    let t = Tuning {
        n_ctrl: 20,
        ..Tuning::default_tuning()
    };
    let cfg = ReferenceConfig::for_tuning(&t, &model()).unwrap();
    match Reference::new(&cfg, &model()) {
        Err(ReferenceError::Infeasible(msg)) => assert!(msg.contains("20 control points"), "{msg}"),
        other => panic!("expected infeasible, got {other:?}"),
    }
    // Only the thrust rate: the smallest achievable with 20 points is above the printed bound.
    let mut cfg = ReferenceConfig::default();
    cfg.limits.thrust_rate = Some(t.attitude.dt_max / t.dt);
    assert!(matches!(
        Reference::new(&cfg, &model()),
        Err(ReferenceError::Infeasible(_))
    ));
}

#[test]
fn bound_aware_design_holds_the_limits_on_the_exact_map() {
    // With a yaw and only flat-map limits: the limits hold for the nonlinear map on a finer
    // grid than the design's.
    let (eta_ddot, rate, angle) = (12.5f64.to_radians(), 0.29, 4.3f64.to_radians());
    let limits = DerivativeLimits {
        eta_ddot: Some(eta_ddot),
        thrust_rate: Some(rate),
        angle: Some(angle),
        ..DerivativeLimits::default()
    };
    let cfg = ReferenceConfig {
        n_ctrl: 26,
        psi: 0.4,
        limits,
        ..ReferenceConfig::default()
    };
    let r = Reference::new(&cfg, &model()).unwrap();
    assert!(r.design_iterations() >= 1);
    let mut prev = r.sample(r.t_start());
    let dt = 1e-3;
    for k in 1..=10_000 {
        let t = k as f64 * dt;
        let s = r.sample(t);
        for i in 0..2 {
            assert!(s.eta_ddot[i].abs() <= eta_ddot * 1.001, "t {t}: {s:?}");
            assert!(s.eta[i].abs() <= angle * 1.001, "t {t}: {s:?}");
        }
        assert!(
            ((s.thrust - prev.thrust) / dt).abs() <= rate * 1.001,
            "t {t}"
        );
        prev = s;
    }
    // The plain reference of the same configuration exceeds them.
    let rp = Reference::new(
        &ReferenceConfig {
            limits: DerivativeLimits::default(),
            ..cfg
        },
        &model(),
    )
    .unwrap();
    let rep = rp.bound_report(0.01);
    assert!(rep.eta_ddot_max > eta_ddot, "{rep:?}");
    assert!(rep.dthrust_max > rate * 0.01, "{rep:?}");
}

#[test]
fn linear_limits_hold() {
    let (snap, jerk_z, acc) = (2.3, 0.6, 0.65);
    let limits = DerivativeLimits {
        snap_xy: Some(snap),
        jerk_z: Some(jerk_z),
        acc_xy: Some(acc),
        ..DerivativeLimits::default()
    };
    let cfg = ReferenceConfig {
        n_ctrl: N_FIT,
        limits,
        ..ReferenceConfig::default()
    };
    let r = Reference::new(&cfg, &model()).unwrap();
    for k in 0..=10_000 {
        let s = r.sample(k as f64 * 1e-3);
        for i in 0..2 {
            // Snap is piecewise linear for degree 5: bounded exactly by the grid's knots.
            assert!(s.snap[i].abs() <= snap * (1.0 + 1e-6), "{s:?}");
            assert!(s.acc[i].abs() <= acc * (1.0 + 1e-3), "{s:?}");
        }
        assert!(s.jerk[2].abs() <= jerk_z * (1.0 + 1e-3), "{s:?}");
    }
    // The plain reference exceeds each.
    let p = plain(N_FIT);
    let peak = |f: &dyn Fn(&RefSample) -> f64| {
        (0..=1000)
            .map(|k| f(&p.sample(k as f64 * 0.01)))
            .fold(0.0, f64::max)
    };
    assert!(peak(&|s| s.snap[0].abs().max(s.snap[1].abs())) > snap);
    assert!(peak(&|s| s.acc[0].abs().max(s.acc[1].abs())) > acc);
    assert!(peak(&|s| s.jerk[2].abs()) > jerk_z);
}

#[test]
fn construction_is_deterministic() {
    let (a, b) = (bound_aware(), bound_aware());
    for k in 0..1000 {
        let t = k as f64 * 0.0101;
        assert_eq!(a.sample(t), b.sample(t));
    }
}

fn invalid(cfg: ReferenceConfig, field: &str) {
    match Reference::new(&cfg, &model()) {
        Err(ReferenceError::Invalid(msg)) => {
            assert!(msg.contains(field), "message {msg:?} should name {field:?}")
        }
        other => panic!("{field}: expected Invalid, got {other:?}"),
    }
}

#[test]
fn bad_inputs_are_refused_with_the_field_named() {
    let d = ReferenceConfig::default;
    invalid(
        ReferenceConfig {
            times: vec![0.0, 5.5, 3.0, 7.0, 10.0],
            ..d()
        },
        "times[2]",
    );
    invalid(
        ReferenceConfig {
            times: vec![0.0, 3.0, 3.0, 7.0, 10.0],
            ..d()
        },
        "strictly increasing",
    );
    invalid(
        ReferenceConfig {
            waypoints: vec![[0.0, 0.0, 5.0]],
            times: vec![0.0],
            ..d()
        },
        "waypoints",
    );
    let mut nan = d();
    nan.waypoints[2][1] = f64::NAN;
    invalid(nan, "waypoints[2]");
    let mut inf = d();
    inf.times[4] = f64::INFINITY;
    invalid(inf, "times[4]");
    invalid(
        ReferenceConfig {
            times: vec![0.0, 10.0],
            ..d()
        },
        "times",
    );
    invalid(ReferenceConfig { degree: 3, ..d() }, "degree");
    invalid(ReferenceConfig { degree: 10, ..d() }, "degree");
    invalid(ReferenceConfig { n_ctrl: 12, ..d() }, "n_ctrl");
    invalid(
        ReferenceConfig {
            n_ctrl: 100_000,
            ..d()
        },
        "n_ctrl",
    );
    invalid(
        ReferenceConfig {
            psi: f64::NAN,
            ..d()
        },
        "psi",
    );
    let mut neg = d();
    neg.limits.eta_ddot = Some(-1.0);
    invalid(neg, "limits.eta_ddot");
    let mut over = d();
    over.limits.thrust_min = Some(6.0);
    invalid(over, "limits.thrust_min");
    let bad_model = QuadParams { m: -1.0, ..model() };
    match Reference::new(&d(), &bad_model) {
        Err(ReferenceError::Invalid(msg)) => assert!(msg.contains("model"), "{msg}"),
        other => panic!("{other:?}"),
    }
    // The fewest control points that are enough: 5 waypoints + 8 rest conditions.
    assert!(Reference::new(&ReferenceConfig { n_ctrl: 13, ..d() }, &model()).is_ok());
}

#[test]
fn for_bounds_refuses_bad_arguments() {
    let b = enforced_bounds(&Tuning::default_tuning());
    let m = model();
    assert!(DerivativeLimits::for_bounds(&b, &m, 0.0, 0.0, 0.05).is_err());
    assert!(DerivativeLimits::for_bounds(&b, &m, 0.01, 0.0, 1.0).is_err());
    assert!(DerivativeLimits::for_bounds(&b, &m, 0.01, f64::NAN, 0.05).is_err());
    let heavy = QuadParams { m: 0.6, ..m };
    let e = DerivativeLimits::for_bounds(&b, &heavy, 0.01, 0.0, 0.05).unwrap_err();
    assert!(e.to_string().contains("hover"), "{e}");
    let l = DerivativeLimits::for_bounds(&b, &m, 0.01, 0.0, 0.05).unwrap();
    assert!(l.any());
    assert!(!DerivativeLimits::default().any());
}

#[test]
fn bound_report_with_a_bad_period_is_nan_and_does_not_fit() {
    let rep = plain(20).bound_report(0.0);
    assert!(rep.angle_max.is_nan());
    assert!(
        rep.fits(&enforced_bounds(&Tuning::default_tuning()))
            .is_err()
    );
}

/// Prints the figures of the README (`cargo test -p quad-controller --lib reference::tests::print
/// -- --nocapture`); the same as `examples/reference_report.rs`.
#[test]
fn print_bound_reports() {
    let paper = enforced_bounds(&Tuning::paper());
    let default = enforced_bounds(&Tuning::default_tuning());
    for (name, r) in [
        ("plain 16", plain(16)),
        ("plain 18", plain(18)),
        ("plain 20", plain(20)),
        ("bound-aware 24 (default tuning)", bound_aware()),
    ] {
        let rep = r.bound_report(0.01);
        println!(
            "{name}: snap cost {:.3}\n-- paper\n{}-- default\n{}",
            r.snap_cost(),
            rep.table(&paper),
            rep.table(&default)
        );
    }
}

/// The value-only flat map the attitude layer uses is the value part of the jet map, bit for
/// bit, over velocities of both signs (the drag law's branch), yaw, and a disturbance.
#[test]
fn value_only_flat_map_equals_the_jets_bitwise() {
    let model = model();
    for k in 0..500 {
        let f = |a: usize, s: f64| (((k * 37 + a * 11) % 97) as f64 / 48.5 - 1.0) * s;
        let acc = [f(0, 3.0), f(1, 3.0), f(2, 5.0)];
        let vel = [f(3, 4.0), f(4, 4.0), f(5, 2.0)];
        let psi = f(6, 3.0);
        let d_hat = [f(7, 0.5), f(8, 0.5), f(9, 0.5)];
        let (t, phi, theta) = flat_jets(&model, vel, acc, [0.0; 3], [0.0; 3], psi.sin_cos(), d_hat);
        let v = flat_thrust_angles(&model, acc, vel, psi, d_hat);
        assert_eq!(
            (t.v.to_bits(), phi.v.to_bits(), theta.v.to_bits()),
            (v.0.to_bits(), v.1.to_bits(), v.2.to_bits()),
            "case {k}"
        );
    }
}

/// What `check_flat_map` decided before its certificate (issue: performance, item 4): every
/// sample of the grid checked. The first failing time and thrust, or `None`.
fn first_flat_map_failure(r: &Reference) -> Option<(f64, f64)> {
    let (t0, t1) = (r.t_start(), r.t_end());
    let n = ((t1 - t0) / CHECK_GRID).ceil().min(CHECK_POINTS) as usize;
    let floor = 1e-6 * r.model.m * r.model.g;
    (0..=n).find_map(|i| {
        let t = t0 + (t1 - t0) * i as f64 / n as f64;
        let s = r.sample(t);
        let ok = s.thrust > floor
            && s.eta
                .iter()
                .chain(&s.eta_dot)
                .chain(&s.eta_ddot)
                .all(|v| v.is_finite());
        (!ok).then_some((t, s.thrust))
    })
}

/// The flat-map check with its certificate decides as checking every sample did, with the
/// same first failing point; the certificate passes nearly every point of a normal reference,
/// and only points whose sample passes.
#[test]
fn flat_map_certificate_decides_as_checking_every_sample() {
    let m = model();
    let mut cases: Vec<(String, ReferenceConfig, QuadParams)> = vec![
        ("plain 20".into(), ReferenceConfig::default(), m),
        (
            "bound-aware".into(),
            ReferenceConfig::for_tuning(&default_tuning_fit(), &m).expect("config"),
            m,
        ),
        (
            "yaw 2.5".into(),
            ReferenceConfig {
                psi: 2.5,
                ..ReferenceConfig::default()
            },
            m,
        ),
        (
            "no drag".into(),
            ReferenceConfig::default(),
            QuadParams { cd: 0.0, ..m },
        ),
    ];
    // Dives whose downward acceleration passes g (the thrust turns through small values).
    // A sideways dash tilts the thrust past the certificate's 0.99 (those points are sampled).
    for (drop, dy) in [(5.0, 0.0), (3.0, 0.0), (3.0, 2.0), (0.0, 20.0), (2.0, 30.0)] {
        cases.push((
            format!("dive {drop} m, {dy} m sideways in 1 s"),
            ReferenceConfig {
                waypoints: vec![[0.0, 0.0, 5.0], [0.2 * dy, dy, 5.0 - drop]],
                times: vec![0.0, 1.0],
                n_ctrl: 14,
                ..ReferenceConfig::default()
            },
            m,
        ));
    }
    // Moves so large that the flat map's jets overflow (refused: their angles are not finite).
    for dist in [1e100, 1e160] {
        cases.push((
            format!("move of {dist} m"),
            ReferenceConfig {
                waypoints: vec![[0.0, 0.0, 5.0], [dist, 0.0, 5.0]],
                times: vec![0.0, 1.0],
                n_ctrl: 14,
                ..ReferenceConfig::default()
            },
            m,
        ));
    }
    let (mut refused, mut certified, mut points) = (0, 0, 0);
    for (name, cfg, model) in &cases {
        let r = Reference::unchecked(cfg, model).expect(name);
        let brute = first_flat_map_failure(&r);
        let floor = 1e-6 * model.m * model.g;
        let n = ((r.t_end() - r.t_start()) / 1e-4).ceil() as usize;
        let certified_before = certified;
        let mut cert = Certifier::new(&r, floor);
        for i in 0..=n {
            let t = r.t_start() + (r.t_end() - r.t_start()) * i as f64 / n as f64;
            if cert.certified(t) {
                certified += 1;
                let s = r.sample(t);
                assert!(
                    s.thrust > floor,
                    "{name} t {t}: certified, thrust {}",
                    s.thrust
                );
                assert!(
                    s.eta
                        .iter()
                        .chain(&s.eta_dot)
                        .chain(&s.eta_ddot)
                        .all(|v| v.is_finite()),
                    "{name} t {t}: certified, not finite"
                );
            }
            if brute.is_none() {
                points += 1;
            }
        }
        if name.contains("30 m sideways") {
            assert!(
                certified - certified_before < n,
                "{name}: the steep tilt is certified"
            );
        }
        match (r.check_flat_map(), brute) {
            (Ok(()), None) => {}
            (Err(ReferenceError::Invalid(msg)), Some((t, thrust))) => {
                refused += 1;
                let want = format!("needs a thrust of {thrust} N at t = {t} s");
                assert!(msg.contains(&want), "{name}: {msg} (every sample: {want})");
            }
            (got, want) => panic!("{name}: {got:?}, every sample: {want:?}"),
        }
    }
    assert_eq!(refused, 2, "the two largest moves are refused");
    // Nearly all points of the references that pass are certified (the rest are sampled).
    assert!(
        certified as f64 > 0.9 * points as f64,
        "{certified} of {points} points certified"
    );
}

/// The re-design of a start join (docs/design.md §4.6) is decided from the saved state alone:
/// a start at the tilt bound with 10 deg/s tilt rates (no join passes its check) re-designs at
/// 1 s and 2 s, and a controller that loads the state saved at 1.5 s continues bitwise like
/// the one that saved it. The measured state is held fixed: only the decisions are tested.
#[test]
fn start_join_redesign_follows_the_saved_state() {
    use crate::controller::Controller;
    use crate::mpc::TwoLayerMpc;
    use quad_model::State;
    use std::sync::Arc;
    let tuning = Tuning::default_tuning();
    let m = model();
    let r = Arc::new(crate::build::reference_for(&tuning, &m, ReferenceConfig::default()).unwrap());
    let deg = std::f64::consts::PI / 180.0;
    let p0 = r.sample(0.0).pos;
    let y = State {
        pos: [p0[0] + 0.6, p0[1] - 0.5, p0[2] + 0.6],
        vel: [0.3, -0.3, 0.2],
        eta: [5.0 * deg, -5.0 * deg, 10.0 * deg],
        omega: [10.0 * deg, -10.0 * deg, 10.0 * deg],
    };
    let mut a = TwoLayerMpc::new(&tuning, &m, r.clone(), true).unwrap();
    a.set_previous_thrust(m.hover_thrust());
    let dt = tuning.dt;
    let mut saved = Vec::new();
    let mut out_a = Vec::new();
    for k in 0..250 {
        if k == 150 {
            saved = a.save_state();
        }
        let (w, _) = a.step(k as f64 * dt, &y);
        if k >= 150 {
            out_a.push(w);
        }
        let t0 = a.tracked().join().expect("joined").t0;
        let want = if k < 100 {
            0.0
        } else if k < 200 {
            100.0 * dt
        } else {
            200.0 * dt
        };
        assert_eq!(t0, want, "step {k}: join from t0 = {t0}");
    }
    let mut b = TwoLayerMpc::new(&tuning, &m, r, true).unwrap();
    b.set_previous_thrust(m.hover_thrust());
    b.load_state(&saved).unwrap();
    for (i, k) in (150..250).enumerate() {
        let (w, _) = b.step(k as f64 * dt, &y);
        assert_eq!(w, out_a[i], "step {k}");
    }
    assert_eq!(a.save_state(), b.save_state());
}
