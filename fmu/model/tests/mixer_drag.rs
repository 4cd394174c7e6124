//! Mixer and drag claims (docs/design.md §2).

use quad_model::dynamics::derivative;
use quad_model::mixer::{inverse_mix_squared, mix, rotor_speeds};
use quad_model::{QuadParams, State, Wrench};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale
}

#[test]
fn mixer_round_trip_within_the_unclamped_range() {
    let p = QuadParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut worst_w, mut worst_wrench): (f64, f64) = (0.0, 0.0);
    for _ in 0..10_000 {
        // Speeds well inside (0, w_max): sqrt amplifies the rounding of small w^2.
        let w: [f64; 4] = std::array::from_fn(|_| rng.random_range(50.0..p.w_max));
        let u = mix(&p, w);
        let back = rotor_speeds(&p, &u);
        for j in 0..4 {
            worst_w = worst_w.max(rel(back[j], w[j], w[j]));
        }
        // wrench -> speeds -> wrench, relative to the size of each channel at full speed.
        let u2 = mix(&p, back);
        let t_full = 4.0 * p.kt * p.w_max * p.w_max;
        let scales = [t_full * p.l, t_full * p.l, 4.0 * p.b * p.w_max * p.w_max];
        worst_wrench = worst_wrench.max(rel(u2.thrust, u.thrust, u.thrust));
        for (i, scale) in scales.iter().enumerate() {
            worst_wrench = worst_wrench.max(rel(u2.tau[i], u.tau[i], *scale));
        }
        // The squared inverse is exact algebra: no sqrt involved.
        let w2 = inverse_mix_squared(&p, &u);
        for j in 0..4 {
            worst_w = worst_w.max(rel(w2[j], w[j] * w[j], w[j] * w[j]));
        }
    }
    println!("mixer round trip: worst speed rel {worst_w:e}, worst wrench rel {worst_wrench:e}");
    assert!(worst_w <= 1e-9);
    assert!(worst_wrench <= 1e-9);
}

#[test]
fn clamp_keeps_speeds_in_range() {
    let p = QuadParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut clamped_low = 0;
    let mut clamped_high = 0;
    for _ in 0..10_000 {
        let u = Wrench {
            thrust: rng.random_range(-20.0..40.0),
            tau: std::array::from_fn(|_| rng.random_range(-3.0..3.0)),
        };
        for w in rotor_speeds(&p, &u) {
            assert!((0.0..=p.w_max).contains(&w), "{w} for {u:?}");
            clamped_low += usize::from(w == 0.0);
            clamped_high += usize::from(w == p.w_max);
        }
    }
    // Both bounds were exercised.
    assert!(clamped_low > 0 && clamped_high > 0);
    let huge = Wrench {
        thrust: 1e300,
        tau: [-1e300, 1e300, 0.0],
    };
    assert!(
        rotor_speeds(&p, &huge)
            .iter()
            .all(|w| (0.0..=p.w_max).contains(w))
    );
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[test]
fn drag_opposes_air_relative_velocity_including_wind() {
    let p = QuadParams::default();
    assert_eq!(p.drag_force([0.0; 3]), [0.0; 3]);
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let hover = Wrench {
        thrust: p.hover_thrust(),
        tau: [0.0; 3],
    };
    for _ in 0..10_000 {
        let vel: [f64; 3] = std::array::from_fn(|_| rng.random_range(-10.0..10.0));
        let wind: [f64; 3] = std::array::from_fn(|_| rng.random_range(-10.0..10.0));
        let v_air = std::array::from_fn(|i| vel[i] - wind[i]);
        let f = p.drag_force(v_air);
        assert!(dot(f, v_air) < 0.0, "{f:?} vs {v_air:?}");
        // Through the plant dynamics: level hover thrust cancels gravity, so the acceleration
        // is drag / m on the air-relative velocity.
        let s = State {
            vel,
            ..State::default()
        };
        let acc = derivative(&p, &s, &hover, wind).vel;
        assert!(dot(acc, v_air) < 0.0);
        for i in 0..3 {
            assert!((acc[i] - f[i] / p.m).abs() <= 1e-12 * (1.0 + f[i].abs() / p.m));
        }
        // Moving with the air: no drag.
        let s_air = State {
            vel: wind,
            ..State::default()
        };
        let acc = derivative(&p, &s_air, &hover, wind).vel;
        assert!(acc.iter().all(|a| a.abs() < 1e-15), "{acc:?}");
    }
}
