//! Wind claims (docs/design.md §3): the scenario-2 gust and Dryden turbulence.

use quad_plant::{Wind, WindModel};

#[test]
fn paper_gust_peaks_toward_south_west_at_5_s() {
    let mut w = Wind::new(WindModel::paper_gust()).unwrap();
    let peak = 6.944;
    let v = w.velocity_at(5.0);
    println!("gust at 5 s: {v:?}");
    let c = -peak / 2f64.sqrt();
    assert!((v[0] - c).abs() < 1e-3 && (v[1] - c).abs() < 1e-3, "{v:?}");
    assert_eq!(v[2], 0.0);
    assert!((quad_model::kinematics::norm(v) - peak).abs() < 1e-3);
    // Maximum over the gust is at t0 + d/2.
    for i in 0..=800 {
        let t = 1.0 + i as f64 * 0.01;
        assert!(quad_model::kinematics::norm(w.velocity_at(t)) <= quad_model::kinematics::norm(v));
    }
    for t in [-1.0, 0.0, 0.5, 0.999, 9.001, 9.5, 20.0] {
        assert_eq!(w.velocity_at(t), [0.0; 3], "t = {t}");
    }
    // Continuous at both ends.
    assert!(quad_model::kinematics::norm(w.velocity_at(1.0)) < 1e-12);
    assert!(quad_model::kinematics::norm(w.velocity_at(9.0)) < 1e-12);
}

#[test]
fn constant_and_none() {
    let mut w = Wind::new(WindModel::Constant {
        velocity: [1.0, -2.0, 0.5],
    })
    .unwrap();
    assert_eq!(w.velocity_at(123.0), [1.0, -2.0, 0.5]);
    assert_eq!(
        Wind::new(WindModel::None).unwrap().velocity_at(1.0),
        [0.0; 3]
    );
}

fn series(model: WindModel, ts: f64, n: usize) -> Vec<[f64; 3]> {
    let mut w = Wind::new(model).unwrap();
    (0..n).map(|k| w.velocity_at(k as f64 * ts)).collect()
}

#[test]
fn dryden_seeded_series() {
    let a = series(WindModel::dryden_light(1), 0.01, 5000);
    let b = series(WindModel::dryden_light(1), 0.01, 5000);
    let c = series(WindModel::dryden_light(2), 0.01, 5000);
    assert_eq!(a, b);
    assert!(a.iter().zip(&c).all(|(x, y)| x != y));
    // Held between samples, and independent of how often it is queried (the plant queries at
    // every 1 ms substep).
    let mut w = Wind::new(WindModel::dryden_light(1)).unwrap();
    for (k, ak) in a.iter().enumerate().take(500) {
        let t0 = k as f64 * 0.01;
        for j in 0..10 {
            assert_eq!(w.velocity_at(t0 + j as f64 * 1e-3), *ak, "k={k} j={j}");
        }
    }
    // reset replays the series.
    w.reset();
    assert_eq!(w.velocity_at(0.0), a[0]);
    assert_eq!(w.velocity_at(0.25), a[25]);
}

#[test]
fn dryden_statistics_match_the_shaping_filters() {
    let model = WindModel::dryden_low_altitude(6.0, 5.0, [2.0, -1.0, 0.0], 5.0, 2024, 0.01);
    let WindModel::Dryden {
        intensity,
        length,
        airspeed,
        sample_time,
        ..
    } = model.clone()
    else {
        unreachable!()
    };
    // 20000 s: the u correlation time L_u/V = 8.6 s leaves about 1.5 % standard error on sigma_u
    // (sqrt(T/2D)), so the 10 % bound is a real check, not luck.
    let n = (20_000.0 / sample_time) as usize;
    let s = series(model, sample_time, n);
    let mean: [f64; 3] = std::array::from_fn(|i| s.iter().map(|v| v[i]).sum::<f64>() / n as f64);
    let sd: [f64; 3] = std::array::from_fn(|i| {
        (s.iter().map(|v| (v[i] - mean[i]).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    });
    let ratio: [f64; 3] = std::array::from_fn(|i| sd[i] / intensity[i]);
    println!("Dryden: mean {mean:?}, sd {sd:?}, sd/sigma {ratio:?}");
    for (i, r) in ratio.iter().enumerate() {
        assert!((r - 1.0).abs() < 0.1, "component {i}: ratio {r}");
    }
    assert!((mean[0] - 2.0).abs() < 0.2 && (mean[1] + 1.0).abs() < 0.2 && mean[2].abs() < 0.1);

    // Autocorrelation at lag T = L/V: e^-1 for u (first order), e^-1 / 2 for v, w
    // (R(tau) = sigma^2 e^{-tau/T} (1 - tau/(2T)), MIL-F-8785C Dryden).
    let rho = |i: usize, lag_s: f64| {
        let lag = (lag_s / sample_time).round() as usize;
        let c: f64 = (0..n - lag)
            .map(|k| (s[k][i] - mean[i]) * (s[k + lag][i] - mean[i]))
            .sum::<f64>()
            / (n - lag) as f64;
        c / (sd[i] * sd[i])
    };
    let r = [
        rho(0, length[0] / airspeed),
        rho(1, length[1] / airspeed),
        rho(2, length[2] / airspeed),
    ];
    let expected = [(-1f64).exp(), 0.5 * (-1f64).exp(), 0.5 * (-1f64).exp()];
    println!("Dryden: autocorrelation at lag L/V {r:?}, expected {expected:?}");
    // Standard error of these estimates is about sqrt(T/D): 0.021 for u, v; 0.008 for w.
    for i in 0..3 {
        let tol = if i == 2 { 0.03 } else { 0.08 };
        assert!((r[i] - expected[i]).abs() < tol, "component {i}: {}", r[i]);
    }
}

#[test]
fn dryden_light_defaults_are_as_documented() {
    let WindModel::Dryden {
        mean,
        intensity,
        length,
        airspeed,
        sample_time,
        seed,
    } = WindModel::dryden_light(9)
    else {
        panic!("dryden_light is not Dryden")
    };
    assert_eq!(mean, [0.0; 3]);
    assert!((intensity[0] - 0.965).abs() < 1e-3 && intensity[0] == intensity[1]);
    assert!((intensity[2] - 0.5).abs() < 1e-12);
    assert!((length[0] - 43.15).abs() < 0.01 && length[0] == length[1]);
    assert_eq!(length[2], 6.0);
    assert_eq!((airspeed, sample_time, seed), (5.0, 0.01, 9));
}
