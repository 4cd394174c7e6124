//! Hardening (issue 12): inputs, parameters and FMU states that used to kill or hang the host
//! are refused with a clean error through the C ABI of the packaged FMUs, within a bounded
//! time. Limits: docs/fmu-interface.md, "Limits".
//!
//! The loader and instance helpers are those of tests/fmu_abi.rs.
//!
//! Requires the packaged FMUs: `cargo run --release -p harness -- package` (scripts/test does).
#![allow(dead_code)]

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::ptr;
use std::sync::Mutex;

use fmi2_import::fmu::Fmu;
use fmi2_sys::{
    FMI2_CO_SIMULATION, FMI2_FALSE, FMI2_TRUE, Fmi2CallbackFunctions, Fmi2CallbackLogger,
    Fmi2Component, Fmi2FmuState, Fmi2Status, Functions,
};
use libloading::Library;
use model_description::{Causality, VarType};

include!("common/abi.rs");

// ---- hardening ----------------------------------------------------------------------------

use std::time::{Duration, Instant};

/// Every call below must answer within this (a refusal, never a multi-second wait).
const QUICK: Duration = Duration::from_secs(2);

#[track_caller]
fn quick<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let t0 = Instant::now();
    let r = f();
    let dt = t0.elapsed();
    assert!(dt < QUICK, "{what} took {dt:?}");
    r
}

/// FNV-1a 64 (the checksum of the serialized FMU state, docs/fmi.md).
fn fnv1a_64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// `blob` with every occurrence of `from` replaced by `to` (same length) and its checksum
/// recomputed: a forged FMU state that passes the checksum.
#[track_caller]
fn forge(blob: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    assert_eq!(from.len(), to.len());
    let mut b = blob[..blob.len() - 8].to_vec();
    let mut hits = 0;
    let mut i = 0;
    while i + from.len() <= b.len() {
        if &b[i..i + from.len()] == from {
            b[i..i + from.len()].copy_from_slice(to);
            hits += 1;
            i += from.len();
        } else {
            i += 1;
        }
    }
    assert!(hits > 0, "the pattern is not in the blob");
    let sum = fnv1a_64(&b);
    b.extend_from_slice(&sum.to_le_bytes());
    b
}

#[test]
fn size_like_controller_parameters_are_declared_and_refused_outside_their_range() {
    let m = Model::open(CONTROLLER);
    let d = m.fmu.model_description();
    for (name, lo, hi) in [
        ("att_Np", 1i32, 100i32),
        ("tq_Np", 1, 100),
        ("n_ctrl", 1, 400),
        ("spline_degree", 5, 9),
        ("n_waypoints", 2, 10),
        ("input_delay", 0, 4),
    ] {
        let v = d.variable(name).unwrap();
        let xml = format!("{v:?}");
        assert!(
            xml.contains(&format!("min: Some({lo})")) && xml.contains(&format!("max: Some({hi})")),
            "{name}: {xml}"
        );
        let c = m.instantiate(name);
        c.ok(c.setup(0.0, Some(10.0)), "setup");
        c.ok(c.enter(), "enter");
        for bad in [hi + 1, hi.saturating_mul(100), i32::MAX, lo - 1, i32::MIN] {
            let line = quick(name, || {
                refused(&c, name, &[name, &format!("[{lo}, {hi}]")], || {
                    c.set_integer(&[m.vr(name)], &[bad])
                })
            });
            assert!(line.contains(&bad.to_string()), "{line}");
        }
        // Refused values leave the instance usable: it initializes with the defaults.
        c.ok(quick(name, || c.exit()), "exit");
    }
    // att_Np = 10000 used to ask for 28.8 GB and abort the host.
    let c = m.instantiate("att_Np");
    c.ok(c.setup(0.0, Some(10.0)), "setup");
    c.ok(c.enter(), "enter");
    refused(&c, "att_Np = 10000", &["att_Np", "above max 100"], || {
        c.set_integer(&[m.vr("att_Np")], &[10_000])
    });
}

#[test]
fn controller_hangs_are_refused() {
    let m = Model::open(CONTROLLER);
    // sample_period = 1e-10: declared range [1e-3, 1].
    let c = m.instantiate("sample_period");
    c.ok(c.setup(0.0, None), "setup");
    c.ok(c.enter(), "enter");
    for bad in [1e-10, 0.0, -1.0, 10.0, f64::NAN] {
        refused(
            &c,
            "sample_period",
            &["sample_period", "[0.001, 1]"],
            || c.set_real(&[m.vr("sample_period")], &[bad]),
        );
    }
    // Waypoint times are finite and within +-1e4 s (1e100 hung the reference design).
    for bad in [1e100, 1e5, f64::INFINITY, f64::NAN] {
        refused(&c, "wp2_t", &["wp2_t", "[-10000, 10000]"], || {
            c.set_real(&[m.vr("wp2_t")], &[bad])
        });
    }
    refused(&c, "wp3_x", &["wp3_x"], || {
        c.set_real(&[m.vr("wp3_x")], &[1e300])
    });
    c.ok(quick("exit", || c.exit()), "exit");
    // doStep with no stop time and h = 1e6 s: 1e8 ticks; more than 1000 answers fmi2Discard.
    let mark = c.mark();
    let s = quick("doStep(h = 1e6)", || c.step(0.0, 1e6));
    assert_eq!(s, 2, "fmi2Discard expected: {:#?}", c.lines_since(mark));
    assert!(
        c.lines_since(mark)
            .iter()
            .any(|l| l.message.contains("ticks") && l.message.contains("1000")),
        "{:#?}",
        c.lines_since(mark)
    );
}

#[test]
fn plant_hangs_are_refused() {
    let m = Model::open(PLANT);
    let d = m.fmu.model_description();
    let xml = format!("{:?}", d.variable("internal_step").unwrap());
    assert!(
        xml.contains("min: Some(1e-6)") || xml.contains("min: Some(0.000001)"),
        "{xml}"
    );
    let c = m.instantiate("internal_step");
    c.ok(c.setup(0.0, None), "setup");
    c.ok(c.enter(), "enter");
    for bad in [1e-12, 0.0, 1e-2, f64::NAN] {
        refused(
            &c,
            "internal_step",
            &["internal_step", "[0.000001, 0.001]"],
            || c.set_real(&[m.vr("internal_step")], &[bad]),
        );
    }
    c.set_r("internal_step", 1e-6);
    c.ok(c.exit(), "exit");
    // 1e6 substeps at most per doStep: h = 10 s at 1 us would need 1e7.
    let mark = c.mark();
    let s = quick("doStep(h = 10)", || c.step(0.0, 10.0));
    assert_eq!(s, 2, "fmi2Discard expected: {:#?}", c.lines_since(mark));
    assert!(
        c.lines_since(mark)
            .iter()
            .any(|l| l.message.contains("substeps")),
        "{:#?}",
        c.lines_since(mark)
    );
}

#[test]
fn implausible_measurements_never_give_non_finite_commands_with_ok() {
    let m = Model::open(CONTROLLER);
    for (names, v) in [
        (&["p", "q", "r"][..], 1e300),
        (&["vx", "vy", "vz"][..], 1e308),
        (&["p"][..], 1e154),
        (&["x"][..], 2e6),
    ] {
        for controller in [1, 2, 3, 4, 5] {
            let c = m.instantiate("implausible");
            c.initialize(&[P::I("controller", controller)]);
            c.set_real(&m.vrs(names), &vec![v; names.len()]);
            let mark = c.mark();
            let s = quick("doStep", || c.step(0.0, H));
            assert_eq!(
                s,
                ERROR,
                "{names:?} = {v}, controller {controller}: {:#?}",
                c.lines_since(mark)
            );
            expect_logged(
                &c.lines_since(mark),
                CONTROLLER,
                "doStep",
                &[names[0], "implausible"],
            );
        }
    }
    // A NaN measurement: refused by the setter or by the step, never a NaN command.
    let c = m.instantiate("nan");
    c.initialize(&[]);
    if c.set_real(&[m.vr("x")], &[f64::NAN]) == OK {
        assert_eq!(c.step(0.0, H), ERROR);
    } else {
        c.step_ok(0);
        assert!(c.get_r("T").is_finite());
    }
    // Just inside the limits (1e3 m/s, 1e3 rad/s): a finite command or a refusal, never NaN
    // with fmi2OK.
    let o = m.outputs();
    for controller in [1, 2, 3, 4, 5] {
        let c = m.instantiate("edge");
        c.initialize(&[P::I("controller", controller)]);
        c.set_real(&m.vrs(&["vx", "vy", "vz", "p", "q", "r"]), &[999.0; 6]);
        for k in 0..5 {
            let s = c.step(k as f64 * H, H);
            if s != OK {
                assert_eq!(s, ERROR);
                break;
            }
            let row = c.record(&o);
            for (bits, name) in row.iter().zip(o.names()).take(o.reals.len()) {
                assert!(
                    f64::from_bits(*bits).is_finite(),
                    "{name} not finite with fmi2OK"
                );
            }
        }
    }
}

#[test]
fn plant_beyond_the_plausibility_limits_is_a_divergence() {
    let m = Model::open(PLANT);
    let c = m.instantiate("fast");
    // A 1 g vehicle without drag under full thrust: beyond 1e3 m/s within a few steps, which
    // is fmi2Discard (a divergence), never a state beyond the limits with fmi2OK.
    c.initialize(&[P::R("m", 1e-3), P::R("C_D", 0.0), P::R("vz0", 900.0)]);
    c.set_r("T", 1e300);
    let mark = c.mark();
    let mut k = 0;
    loop {
        let s = c.step(k as f64 * H, H);
        if s == OK {
            let v = c.get_r("vx");
            assert!(v.is_finite() && v.abs() <= 1e3, "vx = {v} with fmi2OK");
            k += 1;
            assert!(k < 1000, "the plant never reported the divergence");
            continue;
        }
        assert_eq!(s, 2, "{:#?}", c.lines_since(mark));
        break;
    }
    assert!(
        c.lines_since(mark)
            .iter()
            .any(|l| l.message.contains("implausible")),
        "{:#?}",
        c.lines_since(mark)
    );
    // An initial state beyond the limits is refused by the setter (declared range).
    let refused_init = m.instantiate("x0");
    refused_init.ok(refused_init.setup(0.0, None), "setup");
    refused_init.ok(refused_init.enter(), "enter");
    refused(
        &refused_init,
        "x0 = 1e300",
        &["x0", "[-1000000, 1000000]"],
        || refused_init.set_real(&[m.vr("x0")], &[1e300]),
    );
    refused_init.ok(refused_init.exit(), "exit with the start values");
}

/// What is forged, the parameter set first, the bytes replaced, by what, the needles of the error.
type Forgery = (&'static str, P, Vec<u8>, Vec<u8>, &'static [&'static str]);

#[test]
fn forged_controller_states_are_refused_as_the_setters_refuse() {
    let m = Model::open(CONTROLLER);
    let forged_cases: [Forgery; 4] = [
        (
            "att_Np = 10000",
            P::I("att_Np", 37),
            [&[1u8][..], &37i32.to_le_bytes()].concat(),
            [&[1u8][..], &10_000i32.to_le_bytes()].concat(),
            &["att_Np", "100"],
        ),
        (
            "wp2_t = 1e100",
            P::R("wp2_t", 3.0625),
            3.0625f64.to_le_bytes().to_vec(),
            1e100f64.to_le_bytes().to_vec(),
            &["wp2_t"],
        ),
        (
            "psi_ref_const = NaN",
            P::R("psi_ref_const", 0.3125),
            0.3125f64.to_le_bytes().to_vec(),
            f64::NAN.to_le_bytes().to_vec(),
            &["psi"],
        ),
        (
            "sample_period = 1e-10",
            P::R("sample_period", 0.005),
            [&[1u8][..], &0.005f64.to_le_bytes()].concat(),
            [&[1u8][..], &1e-10f64.to_le_bytes()].concat(),
            &["sample_period"],
        ),
    ];
    for (what, p, from, to, needles) in forged_cases {
        for initialized in [false, true] {
            let c = m.instantiate(what);
            if initialized {
                c.initialize(&[p]);
                c.step_ok(0);
            } else {
                c.ok(c.setup(0.0, Some(10.0)), "setup");
                c.ok(c.enter(), "enter");
                c.set_params(&[p]);
            }
            let st = c.get_state();
            let blob = forge(&c.serialize(st), &from, &to);
            c.free_state(st);
            let (s, forged) = c.deserialize(&blob);
            c.ok(s, "fmi2DeSerializeFMUstate (the checksum is valid)");
            let mark = c.mark();
            let s = quick(what, || c.set_state(forged));
            // Before initialization too: a NaN parameter is refused on restore as by the setter.
            c.error(s, mark, what, needles);
            c.free_state(forged);
            // Nothing was taken: the instance goes on (or initializes) as before.
            if initialized {
                c.step_ok(1);
                let t = c.get_r("T");
                assert!(t.is_finite(), "{what}: T = {t}");
            } else {
                c.ok(c.exit(), "exit");
            }
        }
    }
}

#[test]
fn forged_plant_states_are_refused() {
    let m = Model::open(PLANT);
    let cases: [(&str, P, f64, f64, &[&str]); 3] = [
        (
            "internal_step = 1e-12",
            P::R("internal_step", 0.000_125),
            0.000_125,
            1e-12,
            &["internal_step"],
        ),
        ("x0 = 1e300", P::R("x0", 0.4375), 0.4375, 1e300, &["x0"]),
        ("m = NaN", P::R("m", 0.5625), 0.5625, f64::NAN, &["m"]),
    ];
    for (what, p, from, to, needles) in cases {
        let c = m.instantiate(what);
        c.initialize(&[p]);
        c.step_ok(0);
        let st = c.get_state();
        let blob = forge(&c.serialize(st), &from.to_le_bytes(), &to.to_le_bytes());
        c.free_state(st);
        let (s, forged) = c.deserialize(&blob);
        c.ok(s, "fmi2DeSerializeFMUstate (the checksum is valid)");
        let mark = c.mark();
        let s = quick(what, || c.set_state(forged));
        c.error(s, mark, what, needles);
        c.free_state(forged);
        c.step_ok(1);
    }
}

#[test]
fn a_component_of_the_other_fmu_is_refused() {
    let ctrl = Model::open(CONTROLLER);
    let plant = Model::open(PLANT);
    let c = ctrl.instantiate("controller");
    let p = plant.instantiate("plant");
    c.initialize(&[]);
    p.initialize(&[]);
    // SAFETY: deliberately the wrong FMU's component (undefined by the standard): the FMU must
    // refuse it by its mark, reading only the first 8 bytes.
    unsafe {
        assert_eq!((plant.f.do_step)(c.c, 0.0, H, FMI2_TRUE), ERROR);
        assert_eq!((ctrl.f.do_step)(p.c, 0.0, H, FMI2_TRUE), ERROR);
        assert_eq!((plant.f.exit_initialization_mode)(c.c), ERROR);
        assert_eq!((ctrl.f.reset)(p.c), ERROR);
        let mut v = 0.0;
        let vr = 0;
        assert_eq!((plant.f.get_real)(c.c, &vr, 1, &mut v), ERROR);
        (plant.f.free_instance)(c.c);
        (ctrl.f.free_instance)(p.c);
    }
    // Both are still alive and work.
    c.step_ok(0);
    p.step_ok(0);
}

// ---- the same behaviour in every FMI tool ---------------------------------------------------

use model_description::{Variability, VariableKind};

/// The declared `(min, max)` of a Real variable.
fn declared_range(m: &Model, name: &str) -> (Option<f64>, Option<f64>) {
    let d = m.fmu.model_description();
    let v = d
        .variable(name)
        .unwrap_or_else(|| panic!("{}: no variable {name}", m.name));
    match &v.kind {
        VariableKind::Real(r) => (r.min, r.max),
        other => panic!("{name} is not a Real: {other:?}"),
    }
}

#[test]
fn physical_real_parameters_are_declared_with_a_range_and_refused_outside_it() {
    // (FMU, parameter, declared min, declared max): the vehicle's parameters on both FMUs (the
    // controller's as model_*), the initial state, the wind, the bounds and weights.
    let vehicle = [
        ("m", 1e-3, 1e3),
        ("g", 1e-3, 1e2),
        ("KT", 1e-12, 1.0),
        ("b", 1e-15, 1.0),
        ("L", 1e-3, 1e2),
        ("Ixx", 1e-9, 1e3),
        ("Iyy", 1e-9, 1e3),
        ("Izz", 1e-9, 1e3),
        ("C_D", 0.0, 1e2),
        ("rho", 0.0, 1e2),
        ("Ax", 0.0, 1e3),
        ("Az", 0.0, 1e3),
        ("w_max", 1.0, 1e6),
    ];
    let plant_only = [
        ("x0", -1e6, 1e6),
        ("vz0", -1e3, 1e3),
        ("psi0", -1e6, 1e6),
        ("r0", -1e3, 1e3),
        ("wind_vmax", 0.0, 1e3),
        ("wind_d", 1e-6, 1e6),
        ("wind_intensity", 0.0, 1e3),
        ("internal_step", 1e-6, 1e-3),
    ];
    let controller_only = [
        ("att_angle_max", 1e-6, std::f64::consts::FRAC_PI_2),
        ("tq_dangle_max", 1e-9, std::f64::consts::PI),
        ("T_min", 0.0, 1e4),
        ("T_max", 1e-6, 1e4),
        ("dT_max", 1e-9, 1e4),
        ("taup_max", 1e-9, 1e6),
        ("dtaup_max", 1e-9, 1e6),
        ("slack_weight", 1e-9, 1e12),
        ("att_Qx_1", 0.0, 1e12),
        ("tq_Qdu_3", 0.0, 1e12),
        ("T_prev0", 1e-6, 1e4),
        ("psi_ref_const", -1e6, 1e6),
    ];
    let model_names: Vec<(String, f64, f64)> = vehicle
        .iter()
        .map(|(n, lo, hi)| (format!("model_{n}"), *lo, *hi))
        .collect();
    let plant: Vec<(String, f64, f64)> = vehicle
        .iter()
        .chain(&plant_only)
        .map(|(n, lo, hi)| (n.to_string(), *lo, *hi))
        .collect();
    let controller: Vec<(String, f64, f64)> = model_names
        .into_iter()
        .chain(
            controller_only
                .iter()
                .map(|(n, lo, hi)| (n.to_string(), *lo, *hi)),
        )
        .collect();
    for (fmu, params) in [(PLANT, plant), (CONTROLLER, controller)] {
        let m = Model::open(fmu);
        let c = m.instantiate("ranges");
        c.ok(c.setup(0.0, Some(10.0)), "setup");
        c.ok(c.enter(), "enter");
        for (name, lo, hi) in &params {
            assert_eq!(
                declared_range(&m, name),
                (Some(*lo), Some(*hi)),
                "{fmu}: declared range of {name}"
            );
            let range = format!("[{lo}, {hi}]");
            let below = if *lo > 0.0 { -lo } else { lo - 1.0 };
            for bad in [below, hi * 2.0 + 1.0, f64::NAN, f64::INFINITY] {
                let line = quick(name, || {
                    refused(&c, name, &[&format!("'{name}'"), &range], || {
                        c.set_real(&[m.vr(name)], &[bad])
                    })
                });
                assert!(line.contains("fmi2SetReal"), "{line}");
            }
            // Both ends are accepted (FMI's bounds are inclusive) and the last value stays.
            c.set_r(name, *lo);
            c.set_r(name, *hi);
            assert_eq!(c.get_r(name), *hi, "{fmu}: {name}");
        }
    }
    // m = 0 and a negative mass are refused by the setter now, not only at initialization.
    let m = Model::open(PLANT);
    let c = m.instantiate("m = 0");
    c.ok(c.setup(0.0, Some(10.0)), "setup");
    c.ok(c.enter(), "enter");
    for bad in [0.0, -0.5] {
        refused(&c, "m", &["'m'", "below min 0.001"], || {
            c.set_real(&[m.vr("m")], &[bad])
        });
    }
    c.ok(c.exit(), "exit with the default mass");
}

#[test]
fn a_non_finite_unbounded_parameter_is_refused_by_the_setter_and_on_restore() {
    // wind_dir_x has no physical range (the constant wind normalises any nonzero vector).
    let m = Model::open(PLANT);
    assert_eq!(declared_range(&m, "wind_dir_x"), (None, None));
    let c = m.instantiate("wind_dir_x");
    c.ok(c.setup(0.0, Some(10.0)), "setup");
    c.ok(c.enter(), "enter");
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        refused(&c, "wind_dir_x", &["'wind_dir_x'", "finite"], || {
            c.set_real(&[m.vr("wind_dir_x")], &[bad])
        });
    }
    c.set_r("wind_dir_x", 0.4375);
    c.ok(c.exit(), "exit");
    c.step_ok(0);
    let st = c.get_state();
    let blob = forge(
        &c.serialize(st),
        &0.4375f64.to_le_bytes(),
        &f64::NAN.to_le_bytes(),
    );
    c.free_state(st);
    let (s, forged) = c.deserialize(&blob);
    c.ok(s, "fmi2DeSerializeFMUstate (the checksum is valid)");
    refused(
        &c,
        "restore wind_dir_x = NaN",
        &["wind_dir_x", "finite"],
        || c.set_state(forged),
    );
    c.free_state(forged);
    assert_eq!(c.get_r("wind_dir_x"), 0.4375, "the instance is unchanged");
    c.step_ok(1);
}

#[test]
fn controller_outputs_are_discrete_and_plant_outputs_continuous() {
    for (fmu, expected) in [
        (CONTROLLER, Variability::Discrete),
        (PLANT, Variability::Continuous),
    ] {
        let m = Model::open(fmu);
        let d = m.fmu.model_description();
        let reals: Vec<_> = d
            .model_variables
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .filter(|v| matches!(v.kind, VariableKind::Real(_)))
            .collect();
        assert!(reals.len() >= 23, "{fmu}: {} Real outputs", reals.len());
        for v in reals {
            assert_eq!(v.effective_variability(), expected, "{fmu}: {}", v.name);
        }
    }
}

/// The lines of category `logInfo` in `lines`.
fn info_lines(lines: &[LogLine]) -> Vec<String> {
    lines
        .iter()
        .filter(|l| l.category == "logInfo")
        .inspect(|l| assert_eq!(l.status, OK, "{l:?}"))
        .map(|l| l.message.clone())
        .collect()
}

#[test]
fn exit_initialization_logs_what_the_fmu_runs_at_info_level() {
    let on = [c"logInfo".as_ptr()];
    // The controller: which controller, which tuning, the key settings and the overrides.
    let m = Model::open(CONTROLLER);
    let c = m.instantiate("info");
    // SAFETY: a live component and one valid category string.
    let s = unsafe { (m.f.set_debug_logging)(c.c, FMI2_TRUE, 1, on.as_ptr()) };
    c.ok(s, "fmi2SetDebugLogging(logInfo)");
    c.initialize(&[
        P::I("controller", 2),
        P::I("tuning", 2),
        P::R("dT_max", 0.004),
    ]);
    let lines = info_lines(&c.env.lines());
    assert_eq!(lines.len(), 1, "{lines:#?}");
    for needle in [
        "controller = mpc_dob",
        "tuning = paper",
        "att_Np = 10",
        "tq_Np = 8",
        "sample_period = 0.01 s",
        "overridden: dT_max = 0.004",
        "5 waypoints from t = 0 to 10 s",
        "model_m = 0.5 kg",
    ] {
        assert!(lines[0].contains(needle), "{needle} not in {}", lines[0]);
    }
    // The plant: which wind model with its settings.
    let m = Model::open(PLANT);
    let c = m.instantiate("info");
    // SAFETY: as above.
    let s = unsafe { (m.f.set_debug_logging)(c.c, FMI2_TRUE, 1, on.as_ptr()) };
    c.ok(s, "fmi2SetDebugLogging(logInfo)");
    c.initialize(&[P::I("wind_model", 3)]);
    let lines = info_lines(&c.env.lines());
    assert_eq!(lines.len(), 1, "{lines:#?}");
    for needle in [
        "wind_model = gust",
        "peak 6.944444444444445 m/s",
        "m = 0.5 kg",
        "internal_step = 0.001 s",
    ] {
        assert!(lines[0].contains(needle), "{needle} not in {}", lines[0]);
    }
    // Status-OK messages follow the logging settings (FMI 2.0): none with logging off.
    let c = m.instantiate("quiet");
    c.initialize(&[]);
    assert!(info_lines(&c.env.lines()).is_empty());
}

#[test]
fn writing_every_start_value_keeps_the_selected_tuning() {
    // As fmpy and many importers do: every parameter's start value written before
    // initialization, in any order around `tuning`; a start value is not an override.
    let m = Model::open(CONTROLLER);
    let d = m.fmu.model_description();
    let starts: Vec<P> = d
        .model_variables
        .iter()
        .filter(|v| v.causality == Causality::Parameter && v.name != "tuning")
        .filter_map(|v| match &v.kind {
            VariableKind::Real(r) => r.start.map(|s| P::R(leak(&v.name), s)),
            VariableKind::Integer(i) => i.start.map(|s| P::I(leak(&v.name), s)),
            VariableKind::Enumeration(e) => e.start.map(|s| P::I(leak(&v.name), s)),
            _ => None,
        })
        .collect();
    assert!(starts.len() > 100, "{} start values", starts.len());
    let probes = ["att_Np", "tq_Np", "T_min", "dT_max", "att_Qx_1", "tq_Qu_1"];
    let read = |c: &Comp<'_>| -> Vec<f64> {
        probes
            .iter()
            .map(|n| match *n {
                "att_Np" | "tq_Np" => f64::from(c.get_i(n)),
                _ => c.get_r(n),
            })
            .collect()
    };
    let only_tuning = m.instantiate("only tuning");
    only_tuning.initialize(&[P::I("tuning", 2)]);
    let paper = read(&only_tuning);
    assert_eq!(paper[..2], [10.0, 8.0], "the paper's horizons");
    let reference: Vec<Vec<u64>> = (0..20)
        .map(|k| {
            only_tuning.step_ok(k);
            only_tuning.record(&m.outputs())
        })
        .collect();
    for tuning_first in [true, false] {
        let c = m.instantiate("every start value");
        c.ok(c.setup(0.0, Some(10.0)), "setup");
        c.ok(c.enter(), "enter");
        if tuning_first {
            c.set_i("tuning", 2);
        }
        c.set_params(&starts);
        if !tuning_first {
            c.set_i("tuning", 2);
        }
        c.ok(c.exit(), "exit");
        assert_eq!(read(&c), paper, "tuning first: {tuning_first}");
        for (k, row) in reference.iter().enumerate() {
            c.step_ok(k);
            assert_eq!(
                &c.record(&m.outputs()),
                row,
                "step {k}, tuning first: {tuning_first}"
            );
        }
    }
    // A value other than the start value still overrides the tuning.
    let c = m.instantiate("override");
    c.initialize(&[P::I("tuning", 2), P::R("dT_max", 0.004), P::I("att_Np", 12)]);
    let got = read(&c);
    assert_eq!((got[0], got[3]), (12.0, 0.004));
    assert_eq!(got[2], paper[2], "T_min stays the paper's");
}

/// `T_prev0` at its start value stands for the model's hover `model_m g` (docs/fmu-interface.md,
/// "Tuning and overrides"): with `model_m = 0.52` and `T_prev0` left, or written at its start
/// value as a tool does, it reads `0.52 g` and the run is bitwise the one with `T_prev0 = 0.52 g`
/// set; any other value is used as given.
#[test]
fn previous_thrust_at_its_start_value_is_the_models_hover() {
    let m = Model::open(CONTROLLER);
    let o = m.outputs();
    let start = 0.5 * 9.81;
    let hover = 0.52 * 9.81;
    let fly = |params: &[P]| {
        let c = m.instantiate("t_prev0_rule");
        c.initialize(params);
        let read = c.get_r("T_prev0");
        for k in 0..50 {
            c.step_ok(k);
        }
        (read, c.record(&o))
    };
    let kind = P::I("controller", 2);
    let (r_left, left) = fly(&[kind, P::R("model_m", 0.52)]);
    let (r_start, written) = fly(&[kind, P::R("model_m", 0.52), P::R("T_prev0", start)]);
    let (r_set, set) = fly(&[kind, P::R("model_m", 0.52), P::R("T_prev0", hover)]);
    assert_eq!((r_left, r_start, r_set), (hover, hover, hover));
    assert_eq!(left, set);
    assert_eq!(written, set);
    // Another value is used as given.
    let (r_other, _) = fly(&[kind, P::R("model_m", 0.52), P::R("T_prev0", 5.0)]);
    assert_eq!(r_other, 5.0);
}

/// A `&'static str` for a parameter name (the test's `P` holds static names).
fn leak(s: &str) -> &'static str {
    Box::leak(s.to_string().into_boxed_str())
}

/// The thrust before the start (`T_prev0`) far from the feasible band once made the first
/// attitude QP infeasible and the fallback's clamp panic (fmi2Fatal at t = 0). 1, 5.6 and 10 N:
/// both MPC controllers initialize with a warning that names the parameter, and fly 100 steps
/// with fmi2OK and finite commands inside the thrust box (they start from the nearest bound).
#[test]
fn previous_thrust_far_from_hover_runs_through_the_fmu() {
    let m = Model::open(CONTROLLER);
    let o = m.outputs();
    let t_vr = m.vr("T");
    for kind in [1, 2] {
        for t_prev0 in [1.0, 5.6, 10.0] {
            let c = m.instantiate("t_prev0");
            let mark = c.mark();
            c.initialize(&[P::I("controller", kind), P::R("T_prev0", t_prev0)]);
            // Said at initialization, not only clipped (the MPC keeps model_m's mass then).
            let said = c.lines_since(mark).iter().any(|l| {
                l.status == WARNING
                    && l.message.contains("T_prev0")
                    && l.message.contains("model_m")
            });
            assert!(
                said,
                "controller {kind}, T_prev0 = {t_prev0}: no warning logged"
            );
            let (t_min, t_max) = (c.get_r("T_min"), c.get_r("T_max"));
            // Before the first step the command is the held thrust, clipped as every command is:
            // a Jacobi master applies it over the first step.
            let (s, t) = c.get_real(&[t_vr]);
            c.ok(s, "fmi2GetReal(T) before the first step");
            assert_eq!(
                t[0],
                t_prev0.clamp(t_min, t_max),
                "controller {kind}, T_prev0 = {t_prev0}: resting thrust"
            );
            for k in 0..100 {
                c.step_ok(k);
                let (s, t) = c.get_real(&[t_vr]);
                c.ok(s, "fmi2GetReal(T)");
                assert!(
                    t[0].is_finite() && t[0] >= t_min - 1e-9 && t[0] <= t_max + 1e-9,
                    "controller {kind}, T_prev0 = {t_prev0}: step {k} thrust {}",
                    t[0]
                );
            }
            // Every output finite after the run (`record` asserts fmi2OK on the read).
            let bits = c.record(&o);
            assert!(bits.iter().all(|b| f64::from_bits(*b).is_finite()));
        }
    }
}
