//! Plant-level claims (docs/design.md §2): hover, torque-free rigid body, clamp, determinism,
//! save/load, and input validation.

use quad_model::kinematics::{mat_vec, rotation};
use quad_model::{QuadParams, State, Wrench};
use quad_plant::plant::DEFAULT_MAX_STEP;
use quad_plant::{Plant, WindModel};

fn hover(p: &QuadParams) -> Wrench {
    Wrench {
        thrust: p.hover_thrust(),
        tau: [0.0; 3],
    }
}

#[test]
fn hover_holds_position() {
    let p = QuadParams::default();
    let start = State {
        pos: [1.0, -2.0, 3.0],
        ..State::default()
    };
    let mut plant = Plant::new(p, start, WindModel::None, DEFAULT_MAX_STEP).unwrap();
    let mut drift: f64 = 0.0;
    for _ in 0..1000 {
        plant.step(&hover(&p), [0.0; 3], 0.01).unwrap();
        let s = plant.state();
        for i in 0..3 {
            drift = drift.max((s.pos[i] - start.pos[i]).abs());
        }
    }
    println!("hover: max position drift over 10 s = {drift:e} m");
    assert!(drift <= 1e-9, "drift {drift}");
    assert!((plant.time() - 10.0).abs() < 1e-12);
    assert!(plant.state().eta.iter().all(|&a| a == 0.0));
}

/// Torque-free rigid body: zero command gives zero rotor speeds, so zero thrust and torque;
/// only gravity acts (on translation). Inertial angular momentum `R I omega` and the kinetic
/// energy must be conserved.
#[test]
fn torque_free_spin_conserves_angular_momentum() {
    let p = QuadParams::default();
    let start = State {
        eta: [0.3, -0.2, 1.0],
        omega: [3.0, -2.0, 12.0],
        ..State::default()
    };
    let mut plant = Plant::new(p, start, WindModel::None, 1e-4).unwrap();
    let inertia = [p.ixx, p.iyy, p.izz];
    let momentum = |s: &State| {
        let body = std::array::from_fn(|i| inertia[i] * s.omega[i]);
        mat_vec(&rotation(s.eta), body)
    };
    let energy = |s: &State| {
        (0..3)
            .map(|i| 0.5 * inertia[i] * s.omega[i].powi(2))
            .sum::<f64>()
    };
    let l0 = momentum(&start);
    let n0 = quad_model::kinematics::norm(l0);
    let e0 = energy(&start);
    let (mut worst_l, mut worst_e, mut max_theta): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for _ in 0..100 {
        let a = plant.step(&Wrench::default(), [0.0; 3], 0.01).unwrap();
        assert_eq!(a.thrust, 0.0);
        assert_eq!(a.tau, [0.0; 3]);
        let s = plant.state();
        let l = momentum(s);
        let d = quad_model::kinematics::norm(std::array::from_fn(|i| l[i] - l0[i]));
        worst_l = worst_l.max(d / n0);
        worst_e = worst_e.max((energy(s) - e0).abs() / e0);
        max_theta = max_theta.max(s.eta[1].abs());
    }
    println!(
        "spin: max |dL|/|L| = {worst_l:e}, max |dE|/E = {worst_e:e}, max |theta| = {max_theta:.3} rad"
    );
    // The spin must really tumble the attitude for the check to mean something.
    assert!(max_theta > 0.3);
    assert!(worst_l <= 1e-9, "momentum drift {worst_l}");
    assert!(worst_e <= 1e-9, "energy drift {worst_e}");
}

#[test]
fn clamp_is_applied_and_reported() {
    // Drag off, so the vertical velocity below has a closed form.
    let p = QuadParams {
        cd: 0.0,
        ..QuadParams::default()
    };
    let mut plant = Plant::new(p, State::default(), WindModel::None, DEFAULT_MAX_STEP).unwrap();
    let a = plant
        .step(
            &Wrench {
                thrust: 100.0,
                tau: [0.0; 3],
            },
            [0.0; 3],
            0.01,
        )
        .unwrap();
    assert_eq!(a.rotor_speeds, [p.w_max; 4]);
    let t_max = 4.0 * p.kt * p.w_max * p.w_max;
    assert!((a.thrust - t_max).abs() <= 1e-12 * t_max);
    // Vertical velocity after 0.01 s under the clamped thrust, not the commanded one.
    let expected = (t_max / p.m - p.g) * 0.01;
    let vz = plant.state().vel[2];
    assert!(
        (vz - expected).abs() < 1e-12 * expected.abs(),
        "{vz} vs {expected}"
    );

    // A roll torque beyond what the rotors can give: rotor 4 clamps at 0.
    let a = plant
        .step(
            &Wrench {
                thrust: p.hover_thrust(),
                tau: [5.0, 0.0, 0.0],
            },
            [0.0; 3],
            0.01,
        )
        .unwrap();
    assert_eq!(a.rotor_speeds[3], 0.0);
    assert!(a.rotor_speeds.iter().all(|&w| (0.0..=p.w_max).contains(&w)));
    assert!(a.tau[0] < 5.0);
}

#[test]
fn applied_wind_is_profile_plus_input_at_step_start() {
    let p = QuadParams::default();
    let mut plant = Plant::new(
        p,
        State::default(),
        WindModel::paper_gust(),
        DEFAULT_MAX_STEP,
    )
    .unwrap();
    for _ in 0..500 {
        plant.step(&hover(&p), [0.0; 3], 0.01).unwrap();
    }
    let a = plant.step(&hover(&p), [0.5, 0.0, -0.25], 0.01).unwrap();
    let t = plant.time() - 0.01;
    let mut w = quad_plant::Wind::new(WindModel::paper_gust()).unwrap();
    let g = w.velocity_at(t);
    assert_eq!(a.wind, [g[0] + 0.5, g[1], g[2] - 0.25]);
    // The gust pushes the hovering vehicle toward the south-west.
    assert!(plant.state().vel[0] < 0.0 && plant.state().vel[1] < 0.0);
}

fn run(plant: &mut Plant, steps: usize, k0: usize) -> Vec<[f64; 12]> {
    let p = *plant.params();
    (k0..k0 + steps)
        .map(|k| {
            let c = Wrench {
                thrust: p.hover_thrust() * (1.0 + 0.05 * (k as f64 * 0.07).sin()),
                tau: [
                    1e-4 * (k as f64 * 0.11).sin(),
                    -1e-4 * (k as f64 * 0.05).cos(),
                    5e-5,
                ],
            };
            plant.step(&c, [0.1, 0.0, 0.0], 0.01).unwrap();
            plant.state().to_array()
        })
        .collect()
}

#[test]
fn deterministic_and_save_load_continue_bitwise_with_dryden() {
    let p = QuadParams::default();
    let make = || {
        Plant::new(
            p,
            State::default(),
            WindModel::dryden_light(42),
            DEFAULT_MAX_STEP,
        )
        .unwrap()
    };
    let mut a = make();
    let mut b = make();
    assert_eq!(run(&mut a, 150, 0), run(&mut b, 150, 0));

    let saved = a.save_state();
    let t_saved = a.time();
    let cont_a = run(&mut a, 200, 150);

    // Into a fresh plant of the same configuration.
    let mut c = make();
    c.load_state(&saved).unwrap();
    assert_eq!(c.time(), t_saved);
    let cont_c = run(&mut c, 200, 150);
    assert_eq!(cont_a, cont_c);
    assert_eq!(a.save_state(), c.save_state());

    // Rewinding the same plant.
    a.load_state(&saved).unwrap();
    assert_eq!(run(&mut a, 200, 150), cont_a);

    // Dryden really moved the vehicle differently from still air.
    let mut still = Plant::new(p, State::default(), WindModel::None, DEFAULT_MAX_STEP).unwrap();
    assert_ne!(run(&mut still, 350, 0).last(), cont_a.last());

    // reset() replays the same wind series.
    a.reset(State::default()).unwrap();
    let mut d = make();
    assert_eq!(run(&mut a, 50, 0), run(&mut d, 50, 0));
}

#[test]
fn load_state_rejects_foreign_or_damaged_data() {
    let p = QuadParams::default();
    let mut dry = Plant::new(
        p,
        State::default(),
        WindModel::dryden_light(1),
        DEFAULT_MAX_STEP,
    )
    .unwrap();
    let mut gust = Plant::new(
        p,
        State::default(),
        WindModel::paper_gust(),
        DEFAULT_MAX_STEP,
    )
    .unwrap();
    let before = gust.save_state();
    let e = gust.load_state(&dry.save_state()).unwrap_err().to_string();
    assert!(e.contains("wind"), "{e}");
    assert_eq!(gust.save_state(), before);
    let mut s = dry.save_state();
    s[3] = f64::NAN;
    let e = dry.load_state(&s).unwrap_err().to_string();
    assert!(e.contains("pos[1]"), "{e}");
    let e = dry.load_state(&s[..10]).unwrap_err().to_string();
    assert!(e.contains("length"), "{e}");
}

fn err_of<T: std::fmt::Debug>(r: Result<T, quad_plant::PlantError>) -> String {
    r.unwrap_err().to_string()
}

#[test]
fn bad_inputs_give_errors_naming_the_thing() {
    let p = QuadParams::default();
    let mut plant = Plant::new(p, State::default(), WindModel::None, DEFAULT_MAX_STEP).unwrap();
    let nan_t = Wrench {
        thrust: f64::NAN,
        tau: [0.0; 3],
    };
    let e = err_of(plant.step(&nan_t, [0.0; 3], 0.01));
    assert!(e.contains("command thrust"), "{e}");
    let inf_tau = Wrench {
        thrust: 1.0,
        tau: [0.0, f64::INFINITY, 0.0],
    };
    let e = err_of(plant.step(&inf_tau, [0.0; 3], 0.01));
    assert!(e.contains("command tau[1]"), "{e}");
    let e = err_of(plant.step(&hover(&p), [0.0, 0.0, f64::NAN], 0.01));
    assert!(e.contains("wind input [2]"), "{e}");
    for h in [0.0, -0.01, f64::NAN] {
        let e = err_of(plant.step(&hover(&p), [0.0; 3], h));
        assert!(e.contains("communication step h"), "{e}");
    }
    // Refused steps changed nothing.
    assert_eq!(plant.time(), 0.0);
    assert_eq!(*plant.state(), State::default());

    let neg_m = QuadParams { m: -0.5, ..p };
    let e = err_of(Plant::new(neg_m, State::default(), WindModel::None, 1e-3));
    assert!(e.contains("'m'") && e.contains("-0.5"), "{e}");
    for step in [2e-3, 0.0, -1e-4, f64::NAN] {
        let e = err_of(Plant::new(p, State::default(), WindModel::None, step));
        assert!(e.contains("max_internal_step"), "{e}");
    }
    let bad_init = State {
        omega: [0.0, 0.0, f64::INFINITY],
        ..State::default()
    };
    let e = err_of(Plant::new(p, bad_init, WindModel::None, 1e-3));
    assert!(e.contains("initial state omega[2]"), "{e}");
    let e = err_of(plant.set_state(State {
        vel: [f64::NAN, 0.0, 0.0],
        ..State::default()
    }));
    assert!(e.contains("state vel[0]"), "{e}");

    let bad_gust = WindModel::Gust {
        direction: [0.0; 3],
        vmax: 1.0,
        t0: 0.0,
        d: 1.0,
    };
    let e = err_of(Plant::new(p, State::default(), bad_gust, 1e-3));
    assert!(e.contains("wind Gust direction"), "{e}");
    let bad_d = WindModel::Gust {
        direction: [1.0, 0.0, 0.0],
        vmax: 1.0,
        t0: 0.0,
        d: 0.0,
    };
    let e = err_of(Plant::new(p, State::default(), bad_d, 1e-3));
    assert!(e.contains("wind Gust d"), "{e}");
    let mut dry = WindModel::dryden_light(3);
    if let WindModel::Dryden { length, .. } = &mut dry {
        length[1] = 0.0;
    }
    let e = err_of(Plant::new(p, State::default(), dry, 1e-3));
    assert!(e.contains("L_v"), "{e}");
    let mut dry = WindModel::dryden_light(3);
    if let WindModel::Dryden { sample_time, .. } = &mut dry {
        *sample_time = -1.0;
    }
    let e = err_of(Plant::new(p, State::default(), dry, 1e-3));
    assert!(e.contains("sample_time"), "{e}");
}

#[test]
fn overflowing_state_is_an_error_and_leaves_the_plant_unchanged() {
    let p = QuadParams::default();
    // omega x I omega overflows to infinity: the step must refuse, not store a non-finite state.
    let start = State {
        omega: [1e200, -1e200, 1e200],
        ..State::default()
    };
    let mut plant = Plant::new(p, start, WindModel::dryden_light(5), DEFAULT_MAX_STEP).unwrap();
    let wind_before = plant.wind().save_state();
    let e = err_of(plant.step(&hover(&p), [0.0; 3], 0.01));
    assert!(e.contains("non-finite") && e.contains("t = 0"), "{e}");
    assert_eq!(*plant.state(), start);
    assert_eq!(plant.time(), 0.0);
    assert_eq!(plant.wind().save_state(), wind_before);
}

#[test]
fn rewinding_to_a_mark_continues_bitwise_as_a_clone_would() {
    let p = QuadParams::default();
    let cmd = Wrench {
        thrust: p.hover_thrust() * 1.01,
        tau: [2e-4, -1e-4, 5e-5],
    };
    for wind in [
        WindModel::None,
        WindModel::paper_gust(),
        WindModel::dryden_light(7),
    ] {
        let mut plant = Plant::new(p, State::default(), wind, DEFAULT_MAX_STEP).unwrap();
        for _ in 0..30 {
            plant.step(&cmd, [0.5, 0.0, 0.0], 0.01).unwrap();
        }
        let clone = plant.clone();
        let mark = plant.mark();
        // Steps that are not kept (the FMU discards an implausible one), then back.
        for _ in 0..25 {
            plant.step(&cmd, [0.5, 0.0, 0.0], 0.01).unwrap();
        }
        plant.rewind(&mark);
        let mut reference = clone;
        assert_eq!(plant.time(), reference.time());
        assert_eq!(plant.wind().save_state(), reference.wind().save_state());
        for _ in 0..40 {
            let a = plant.step(&cmd, [0.5, 0.0, 0.0], 0.01).unwrap();
            let b = reference.step(&cmd, [0.5, 0.0, 0.0], 0.01).unwrap();
            assert_eq!(a, b);
            let bits = |s: &State| s.to_array().map(f64::to_bits);
            assert_eq!(bits(plant.state()), bits(reference.state()));
        }
    }
}
