//! State prediction through the controller's own nominal model, for input-delay compensation
//! ([`crate::delay`]). The model is what the controller knows (docs/design.md §5): the equations
//! of motion of `quad-model` (docs/design.md §2, paper eq. 1-3) with its own `QuadParams` (mass,
//! inertia, nominal drag law), no wind, the commanded wrench applied as it is (no rotor model),
//! plus an optional constant acceleration disturbance (the estimate of an offset-free
//! controller), integrated with classical RK4 in substeps no longer than [`MAX_SUBSTEP`], the
//! command held. The controller never sees the truth plant.

use quad_model::dynamics;
use quad_model::{QuadParams, State, Wrench};

/// Longest RK4 substep (s): the plant's own bound (docs/design.md §2: at most 1 ms), so the
/// prediction's integration error is far below the model's.
pub const MAX_SUBSTEP: f64 = 1e-3;

/// Time derivative of the state under the nominal model with the wrench `u` held and the
/// acceleration disturbance `d` (m/s^2).
pub fn derivative(model: &QuadParams, s: &State, u: &Wrench, d: [f64; 3]) -> State {
    let mut x = dynamics::derivative(model, s, u, [0.0; 3]);
    for (v, di) in x.vel.iter_mut().zip(d) {
        *v += di;
    }
    x
}

fn rk4(model: &QuadParams, s: &State, u: &Wrench, d: [f64; 3], h: f64) -> State {
    let x0 = s.to_array();
    let f = |x: &[f64; 12]| derivative(model, &State::from_array(x), u, d).to_array();
    let at = |a: f64, k: &[f64; 12]| -> [f64; 12] { std::array::from_fn(|i| x0[i] + a * k[i]) };
    let k1 = f(&x0);
    let k2 = f(&at(0.5 * h, &k1));
    let k3 = f(&at(0.5 * h, &k2));
    let k4 = f(&at(h, &k3));
    State::from_array(&std::array::from_fn(|i| {
        x0[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    }))
}

/// The state `dt` after `s` with `u` held over the interval. `dt` must be finite and > 0 (the
/// sample period, validated with the tuning). No heap allocation.
pub fn predict(model: &QuadParams, s: &State, u: &Wrench, d: [f64; 3], dt: f64) -> State {
    // The tolerance keeps dt = 0.01 at 10 substeps, not 11, as the plant does.
    let n = ((dt / MAX_SUBSTEP - 1e-9).ceil() as usize).max(1);
    let h = dt / n as f64;
    let mut x = *s;
    for _ in 0..n {
        x = rk4(model, &x, u, d, h);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Without a disturbance the prediction is the shared equations of motion, integrated as
    /// `quad_model::dynamics::rk4_step` does (the truth plant's comparison is in quad-sim).
    #[test]
    fn without_a_disturbance_it_is_the_models_rk4() {
        let p = QuadParams::default();
        let s = State {
            pos: [0.3, -0.2, 5.1],
            vel: [0.4, -0.3, 0.2],
            eta: [0.05, -0.04, 0.3],
            omega: [0.2, -0.1, 0.05],
        };
        let u = Wrench {
            thrust: 5.1,
            tau: [2e-3, -1e-3, 5e-4],
        };
        let mut y = s;
        for _ in 0..10 {
            y = dynamics::rk4_step(&p, &y, &u, [0.0; 3], 1e-3);
        }
        assert_eq!(predict(&p, &s, &u, [0.0; 3], 0.01), y);
    }

    /// At rest in hover nothing moves; a disturbance `d` adds `d dt^2/2` to the position and
    /// `d dt` to the velocity (exact for a constant acceleration under RK4).
    #[test]
    fn hover_is_an_equilibrium_and_the_disturbance_accelerates() {
        let p = QuadParams::default();
        let s = State {
            pos: [1.0, 2.0, 5.0],
            ..State::default()
        };
        let hover = Wrench {
            thrust: p.hover_thrust(),
            tau: [0.0; 3],
        };
        let x = predict(&p, &s, &hover, [0.0; 3], 0.01);
        assert_eq!(x, s);
        let d = [0.3, -0.2, 0.0];
        let x = predict(&p, &s, &hover, d, 0.01);
        for (i, di) in d.iter().enumerate().take(2) {
            // The drag of the velocity gained is 1e-6 of d here.
            assert!((x.vel[i] - di * 0.01).abs() < 1e-9 * di.abs().max(1.0));
            assert!((x.pos[i] - s.pos[i] - 0.5 * di * 1e-4).abs() < 1e-10);
        }
    }
}
