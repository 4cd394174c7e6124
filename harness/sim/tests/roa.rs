//! Region of attraction (issue 10 item 1, docs/region-of-attraction.md): `mpc` and `mpc_dob`
//! return to the paper's scenario-1 reference and settle (position error under 2 cm over the
//! last 5 s of a 30 s run) with zero enforced-bound violations and zero failed solves, from
//! starts off it: 1 m of position and 0.5 m/s of velocity in each of 26 directions, the
//! roll/pitch, yaw and body-rate corners, and combined starts, 40 of them with every component
//! at its full magnitude; under the `default` tuning (`tracking` is its other name).
//!
//! Release only, about 215 closed loops of 30 s (about 25-40 s on 2 cores):
//! `cargo test --release -p quad-sim --test roa`.

use quad_controller::controller::ControllerKind;
use quad_controller::tuning::Tuning;
use quad_sim::roa::{
    Perturbation, SETTLE_ERR, combined_full_starts, directions26, min_yaw_rate_violations,
    run_tuned,
};

const KINDS: [ControllerKind; 2] = [ControllerKind::Mpc, ControllerKind::MpcDob];

/// The tunings with a region of attraction to keep: `default` (`tracking` is its other name,
/// docs/design.md §6b.8); `paper` has no joining reference and is the paper's controller.
fn tunings() -> [Tuning; 1] {
    [Tuning::default_tuning()]
}

/// Runs every start for both controllers under the tunings; fails with the list of those that
/// did not settle.
fn check(starts: &[Perturbation]) {
    let mut failed = Vec::new();
    for tuning in tunings() {
        for kind in KINDS {
            for p in starts {
                let (v, _) = run_tuned(kind, &tuning, p).expect("run");
                if !v.settled() {
                    failed.push(format!("{:?} {} {p:?}: {v:?}", tuning.kind, kind.name()));
                }
            }
        }
    }
    assert!(failed.is_empty(), "not settled:\n{}", failed.join("\n"));
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn position_offsets_of_1_m_in_26_directions() {
    let starts: Vec<_> = directions26()
        .into_iter()
        .map(|d| Perturbation {
            dp: d,
            ..Default::default()
        })
        .collect();
    check(&starts);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn velocities_of_half_a_metre_per_second_in_26_directions() {
    let starts: Vec<_> = directions26()
        .into_iter()
        .map(|d| Perturbation {
            dv: d.map(|c| 0.5 * c),
            ..Default::default()
        })
        .collect();
    check(&starts);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn attitude_and_rate_corners_and_combined_starts() {
    let tilt = |r: f64, p: f64| Perturbation {
        deta_deg: [r, p, 0.0],
        ..Default::default()
    };
    let c = 1.0 / 3f64.sqrt();
    let starts = [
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
        Perturbation {
            dw_deg: [10.0, -10.0, 10.0],
            ..Default::default()
        },
        Perturbation {
            dw_deg: [-10.0, -10.0, -10.0],
            ..Default::default()
        },
        // 1 m and 0.5 m/s along the cube diagonal with the full tilt corner.
        Perturbation {
            dp: [c, c, c],
            dv: [0.5 * c, 0.5 * c, 0.5 * c],
            deta_deg: [5.0, 5.0, 0.0],
            ..Default::default()
        },
        // Half of every magnitude of the set at once.
        Perturbation {
            dp: [0.5 * c; 3],
            dv: [0.25 * c; 3],
            deta_deg: [2.5, 2.5, 5.0],
            dw_deg: [5.0; 3],
        },
    ];
    check(&starts);
}

/// The yaw-rate violations of the corner roll and pitch 5°, yaw 10°, rates (10, 10, 10) °/s are
/// out of reach: its yaw rate at the start, 10.87 °/s, is above the 10 °/s bound, and braking
/// as hard as the enforced `tau'` bounds allow still breaks it on 6 samples; both controllers
/// break it on exactly those 6 and on no other bound. The starts with the yaw rate within the
/// bound have a floor of zero.
#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn yaw_rate_violations_of_the_full_corner_are_the_clairvoyant_floor() {
    let tuning = quad_controller::tuning::Tuning::default_tuning();
    let deg = std::f64::consts::PI / 180.0;
    let corner = Perturbation {
        deta_deg: [5.0, 5.0, 10.0],
        dw_deg: [10.0; 3],
        ..Default::default()
    };
    let floor = min_yaw_rate_violations(
        &tuning,
        corner.deta_deg.map(|v| v * deg),
        corner.dw_deg.map(|v| v * deg),
    );
    assert_eq!(floor, 6);
    for (eta, w) in [([0.0, 0.0, 10.0], [10.0; 3]), ([2.5, 2.5, 5.0], [5.0; 3])] {
        assert_eq!(
            min_yaw_rate_violations(&tuning, eta.map(|v| v * deg), w.map(|v| v * deg)),
            0
        );
    }
    for tuning in tunings() {
        for kind in KINDS {
            let (v, _) = run_tuned(kind, &tuning, &corner).expect("run");
            let what = format!("{:?} {}", tuning.kind, kind.name());
            assert_eq!(v.broken, format!("dpsi {floor}"), "{what}: {v:?}");
            assert_eq!(v.violations, floor, "{what}");
            // Apart from the floor it settles (it ended 0.27 m off before the re-arming of
            // docs/region-of-attraction.md).
            assert!(
                v.failures == 0 && v.diverged.is_none() && v.complete && v.late_max < SETTLE_ERR,
                "{what}: {v:?}"
            );
        }
    }
}

/// The full yaw offset together with the full body rates, along the diagonal with 1 m and 0.5
/// m/s (no bound needs breaking): settles. It used to end 0.30 m off in the two layers' own
/// cycle, never re-armed for an in-flight re-plan (docs/region-of-attraction.md, "Re-arming").
#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn full_yaw_with_full_rates_and_diagonal_offsets() {
    let c = 1.0 / 3f64.sqrt();
    check(&[
        Perturbation {
            dp: [c; 3],
            dv: [0.5 * c; 3],
            deta_deg: [0.0, 0.0, 10.0],
            dw_deg: [10.0; 3],
        },
        Perturbation {
            dp: [c; 3],
            dv: [0.5 * c; 3],
            // Roll and pitch at their 5 deg too, with the rates signed so that the yaw rate
            // (9.1 deg/s) is inside its bound and the floor is zero.
            deta_deg: [-5.0, 5.0, -10.0],
            dw_deg: [-10.0, -10.0, -10.0],
        },
    ]);
}

/// Every component of the start set at its full magnitude at once: the 40 seeded starts of
/// `roa::combined_full_starts(_, 40, 1)` (1 m and 0.5 m/s in random directions, roll and pitch
/// ±5°, yaw ±10°, every rate ±10 °/s, none with a violation floor) settle with zero
/// enforced-bound violations and zero failed solves. Before the start join's re-design
/// (docs/design.md §4.6) 23 of the 40 settled under `default`; before the torque layer's
/// scheduled terminal cost (§6.5) 39.
#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn combined_starts_at_full_magnitude() {
    check(&combined_full_starts(&Tuning::default_tuning(), 40, 1));
}
