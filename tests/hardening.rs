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
    let refused_init = m.instantiate("x0");
    refused_init.ok(refused_init.setup(0.0, None), "setup");
    refused_init.ok(refused_init.enter(), "enter");
    refused_init.set_r("x0", 1e300);
    let mark = refused_init.mark();
    let s = refused_init.exit();
    refused_init.error(s, mark, "exit", &["x0", "implausible"]);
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
            if !initialized && what.starts_with("psi") {
                // The setter takes a NaN psi_ref_const too: ExitInitializationMode refuses it.
                c.ok(s, what);
                c.free_state(forged);
                let mark = c.mark();
                let s = quick("exit", || c.exit());
                c.error(s, mark, what, needles);
                continue;
            }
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
