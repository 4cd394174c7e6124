//! The packaged FMUs (target/fmu/QuadController.fmu and Quadcopter.fmu) driven through the
//! FMI 2.0 C ABI only: the archive is extracted by the harness loader, its
//! binaries/linux64/<modelIdentifier>.so is dlopened and every call goes through the raw fmi2
//! function table with raw pointers, so that NULL arguments, wrong GUIDs and illegal call
//! sequences can be sent exactly as a faulty master would send them.
//!
//! The variables and the sampling order are those of docs/fmu-interface.md; the required
//! behaviour is that of docs/fmi.md. Every log line the FMUs emit is captured through the C
//! logger shim of `fmi2-sys` (the message is variadic; only C can walk a `va_list`).
//!
//! Requires the packaged FMUs: `cargo run --release -p harness -- package` (scripts/test does).

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::ptr;
use std::sync::Mutex;

use fmi2_import::fmu::Fmu;
use fmi2_sys::{
    FMI2_CO_SIMULATION, FMI2_FALSE, FMI2_TRUE, Fmi2CallbackFunctions, Fmi2CallbackLogger,
    Fmi2Component, Fmi2FmuState, Fmi2Status, Fmi2String, Functions,
};
use libloading::Library;
use model_description::{Causality, VarType};

include!("common/abi.rs");

// ---- scenarios ----------------------------------------------------------------------------

/// A smooth synthetic measurement near the start point (0, 0, 5) at rest, at `t = k h`: small
/// enough to keep the MPC in its bounds, rich enough to move its internal state (warm start,
/// previous inputs, the observer of mpc_dob, the PID integrators).
fn measurement(k: usize) -> [f64; 12] {
    let t = k as f64 * H;
    [
        0.02 * (1.3 * t).sin(),
        -0.015 * (0.9 * t).sin(),
        5.0 - 0.03 * (0.7 * t).sin(),
        0.026 * (1.3 * t).cos(),
        -0.0135 * (0.9 * t).cos(),
        -0.021 * (0.7 * t).cos(),
        0.004 * (2.0 * t).sin(),
        -0.003 * (1.7 * t).sin(),
        0.002 * t.sin(),
        0.008 * (2.0 * t).cos(),
        -0.0051 * (1.7 * t).cos(),
        0.002 * t.cos(),
    ]
}

/// A command near hover at `t = k h`.
fn command(k: usize) -> [f64; 4] {
    let t = k as f64 * H;
    [
        HOVER_T + 0.01 * (0.9 * t).sin(),
        1e-4 * (2.0 * t).sin(),
        -1e-4 * (1.3 * t).sin(),
        5e-5 * t.cos(),
    ]
}

/// Sets the scenario's inputs of step `k` (the measurement for the controller, the command for
/// the plant), steps, and records the outputs.
fn drive(c: &Comp<'_>, o: &Outputs, k: usize) -> Vec<u64> {
    let (names, values): (&[&str], Vec<f64>) = if c.m.name == CONTROLLER {
        (&STATE_NAMES, measurement(k).to_vec())
    } else {
        (&COMMAND_NAMES, command(k).to_vec())
    };
    let s = c.set_real(&c.m.vrs(names), &values);
    c.ok(s, "fmi2SetReal(inputs)");
    c.step_ok(k);
    c.record(o)
}

/// A fresh instance initialized with `params`, driven over steps `0..n`.
fn run(m: &Model, params: &[P], n: usize) -> Record {
    let o = m.outputs();
    let c = m.instantiate("run");
    c.initialize(params);
    let r = (0..n).map(|k| drive(&c, &o, k)).collect();
    let s = c.terminate();
    c.ok(s, "fmi2Terminate");
    r
}

#[track_caller]
fn assert_bitwise(a: &Record, b: &Record, o: &Outputs, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: different numbers of steps");
    for (k, (ra, rb)) in a.iter().zip(b).enumerate() {
        if let Some(i) = ra.iter().zip(rb).position(|(x, y)| x != y) {
            let name = o.names().nth(i).unwrap();
            let show = |bits: u64| {
                if i < o.reals.len() {
                    format!("{:e}", f64::from_bits(bits))
                } else {
                    format!("{}", bits as i64)
                }
            };
            panic!(
                "{what}: step {k}, output '{name}': {} vs {} (not bitwise equal)",
                show(ra[i]),
                show(rb[i])
            );
        }
    }
}

fn column(r: &Record, o: &Outputs, name: &str) -> Vec<f64> {
    let i = o.index(name);
    r.iter().map(|row| f64::from_bits(row[i])).collect()
}

fn controller_kind(kind: i32) -> [P; 2] {
    [P::I("controller", kind), P::I("tuning", 1)]
}

const MPC: i32 = 1;
const MPC_DOB: i32 = 2;
const PID: i32 = 3;
const DRYDEN: i32 = 4;

fn dryden() -> [P; 3] {
    [
        P::I("wind_model", DRYDEN),
        P::I("wind_seed", 7),
        P::R("wind_intensity", 1.5),
    ]
}

// ---- the standard call sequence ----------------------------------------------------------

#[test]
fn plant_standard_sequence_hovers_in_place() {
    let m = Model::open(PLANT);
    let c = m.instantiate("plant");
    c.initialize(&[
        P::R("m", 0.5),
        P::R("g", 9.81),
        P::R("x0", 0.0),
        P::R("y0", 0.0),
        P::R("z0", 5.0),
        P::I("wind_model", 1),
    ]);
    let state = m.vrs(&STATE_NAMES);
    let cmd = m.vrs(&COMMAND_NAMES);
    let (s, x0) = c.get_real(&state);
    c.ok(s, "fmi2GetReal(state) at t = 0");
    assert_eq!(
        x0,
        [0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    );
    for k in 0..100 {
        let s = c.set_real(&cmd, &[HOVER_T, 0.0, 0.0, 0.0]);
        c.ok(s, "fmi2SetReal(T, tau)");
        c.step_ok(k);
        let (s, x) = c.get_real(&state);
        c.ok(s, "fmi2GetReal(state)");
        let target = [0.0, 0.0, 5.0];
        for i in 0..12 {
            let want = if i < 3 { target[i] } else { 0.0 };
            assert!(
                (x[i] - want).abs() < 1e-9,
                "hover: {} = {} after step {k}, expected {want}",
                STATE_NAMES[i],
                x[i]
            );
        }
        let t_applied = c.get_r("T_applied");
        assert!(
            (t_applied - HOVER_T).abs() < 1e-9,
            "T_applied = {t_applied}"
        );
        let (s, w) = c.get_real(&m.vrs(&["w1", "w2", "w3", "w4"]));
        c.ok(s, "fmi2GetReal(w1..w4)");
        assert!(
            w.iter().all(|wi| (wi - w[0]).abs() < 1e-9 && *wi > 0.0),
            "hover rotor speeds {w:?}"
        );
    }
    let s = c.terminate();
    c.ok(s, "fmi2Terminate");
    // fmi2FreeInstance when `c` is dropped; the FMU must have passed our environment back.
    assert!(
        c.env.lines().iter().all(|l| l.status <= WARNING),
        "{:#?}",
        c.env.lines()
    );
}

#[test]
fn controller_standard_sequence_commands_hover_at_rest() {
    let m = Model::open(CONTROLLER);
    let c = m.instantiate("controller");
    c.initialize(&[
        P::I("controller", MPC),
        P::I("tuning", 1),
        P::R("model_m", 0.5),
        P::R("model_g", 9.81),
    ]);
    let inputs = m.vrs(&STATE_NAMES);
    let at_rest = [0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let t_min = c.get_r("T_min");
    let t_max = c.get_r("T_max");
    let dt_max = c.get_r("dT_max");
    let angle_max = c.get_r("att_angle_max");
    let taup_max = c.get_r("taup_max");
    let inertia = [
        c.get_r("model_Ixx"),
        c.get_r("model_Iyy"),
        c.get_r("model_Izz"),
    ];
    let mut previous_t = HOVER_T;
    for k in 0..100 {
        let s = c.set_real(&inputs, &at_rest);
        c.ok(s, "fmi2SetReal(measurement)");
        c.step_ok(k);
        let thrust = c.get_r("T");
        if k == 0 {
            // The reference starts at rest at the measured point (the first command itself is
            // checked in controller_first_command_at_the_start_point_is_m_g).
            for (name, want) in [
                ("x_ref", 0.0),
                ("y_ref", 0.0),
                ("z_ref", 5.0),
                ("vz_ref", 0.0),
            ] {
                let v = c.get_r(name);
                assert!(
                    (v - want).abs() <= 1e-9,
                    "{name} = {v} at t = 0, expected {want}"
                );
            }
        }
        // Close to hover: the thrust inside its bounds and rate bound (Table 1), the angle
        // plan inside its bound.
        assert!(
            (t_min - 1e-9..=t_max + 1e-9).contains(&thrust),
            "step {k}: T = {thrust} outside [{t_min}, {t_max}]"
        );
        assert!(
            (thrust - previous_t).abs() <= dt_max * (1.0 + 1e-6) + 1e-9,
            "step {k}: |dT| = {} > dT_max = {dt_max}",
            (thrust - previous_t).abs()
        );
        previous_t = thrust;
        for name in ["phi_star", "theta_star"] {
            let a = c.get_r(name);
            assert!(
                a.abs() <= angle_max * (1.0 + 1e-6),
                "step {k}: {name} = {a}"
            );
        }
        // At rest eq. 11 reduces to tau = I tau' (W = 1, V = 0), with |tau'| <= taup_max.
        let axes = [
            ("tau_phi", "tau_prime_phi"),
            ("tau_theta", "tau_prime_theta"),
            ("tau_psi", "tau_prime_psi"),
        ];
        for (i, (tau_name, taup_name)) in axes.iter().enumerate() {
            let tau = c.get_r(tau_name);
            let taup = c.get_r(taup_name);
            assert!(
                taup.abs() <= taup_max * (1.0 + 1e-6),
                "step {k}: {taup_name} = {taup}"
            );
            assert!(
                (tau - inertia[i] * taup).abs() <= 1e-12,
                "step {k}: {tau_name} = {tau} but I tau' = {}",
                inertia[i] * taup
            );
        }
        for name in ["att_status", "tq_status"] {
            let st = c.get_i(name);
            assert!(
                st == 0 || st == 1,
                "step {k}: {name} = {st} (solve not successful)"
            );
        }
    }
    let s = c.terminate();
    c.ok(s, "fmi2Terminate");
    assert!(
        c.env.lines().iter().all(|l| l.status <= WARNING),
        "{:#?}",
        c.env.lines()
    );
}

/// At the start point at rest, the first command is hover, T = m g (docs/design.md §7: previous inputs at
/// hover). With a resting reference (every waypoint at the start point) all four kinds hold
/// m g to the QP tolerance. On the default reference, which starts at rest but moves at once,
/// pid and lqr still give m g exactly at t = 0, and the MPCs, which look 0.2 s ahead and see the
/// rate-bounded thrust (0.003 N per step) it will need, may begin to raise it: measured
/// 2.6e-5 N, under 1 % of one step's rate bound.
#[test]
fn controller_first_command_at_the_start_point_is_m_g() {
    let m = Model::open(CONTROLLER);
    let inputs = m.vrs(&STATE_NAMES);
    let at_rest = [0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let mut wrong = Vec::new();
    for resting_reference in [true, false] {
        for (kind, label) in [(MPC, "mpc"), (MPC_DOB, "mpc_dob"), (PID, "pid"), (4, "lqr")] {
            let c = m.instantiate(label);
            let mut params = vec![P::I("controller", kind)];
            if resting_reference {
                for (x, y, z) in [
                    ("wp2_x", "wp2_y", "wp2_z"),
                    ("wp3_x", "wp3_y", "wp3_z"),
                    ("wp4_x", "wp4_y", "wp4_z"),
                    ("wp5_x", "wp5_y", "wp5_z"),
                ] {
                    params.extend([P::R(x, 0.0), P::R(y, 0.0), P::R(z, 5.0)]);
                }
            }
            c.initialize(&params);
            // Before any step the outputs are the resting command.
            assert_eq!(
                c.get_r("T"),
                HOVER_T,
                "{label}: T after fmi2ExitInitializationMode"
            );
            let s = c.set_real(&inputs, &at_rest);
            c.ok(s, "fmi2SetReal(measurement at rest)");
            let steps = if resting_reference { 100 } else { 1 };
            for k in 0..steps {
                c.step_ok(k);
                let thrust = c.get_r("T");
                let tol = match (resting_reference, kind == MPC || kind == MPC_DOB) {
                    (true, _) => 1e-6,
                    (false, true) => 1e-4,
                    (false, false) => 1e-9,
                };
                if (thrust - HOVER_T).abs() > tol {
                    wrong.push(format!(
                        "{label} (resting reference: {resting_reference}) step {k}: T = {thrust:.16} (T - m g = {:e}, tolerance {tol:e})",
                        thrust - HOVER_T
                    ));
                    break;
                }
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "at (0, 0, 5) at rest the command is not m g = {HOVER_T}:\n{}",
        wrong.join("\n")
    );
}

/// docs/fmu-interface.md: "The tuning sets the defaults of every bound and weight below; a bound
/// or weight set explicitly overrides it." With tuning = paper the defaults are Tables 1-2 as
/// printed (docs/design.md §5, §6, §6b).
#[test]
fn controller_tuning_paper_sets_the_printed_tables_as_defaults() {
    let m = Model::open(CONTROLLER);
    let deg = std::f64::consts::PI / 180.0;
    let c = m.instantiate("paper");
    c.ok(c.setup(0.0, Some(10.0)), "fmi2SetupExperiment");
    c.ok(c.enter(), "fmi2EnterInitializationMode");
    c.set_i("tuning", 2);
    let mut wrong = Vec::new();
    for (name, want) in [("att_Np", 10), ("tq_Np", 8)] {
        let got = c.get_i(name);
        if got != want {
            wrong.push(format!("{name} = {got}, Table 2 prints {want}"));
        }
    }
    for (name, want) in [
        ("T_min", 4.5),
        ("T_max", 5.5),
        ("dT_max", 0.003),
        ("att_angle_max", 5.0 * deg),
        ("tq_Qu_1", 1.5),
        ("tq_Qx_1", 1000.0),
        ("att_Qtx_3", 200.0),
        ("dtaup_max", 0.1 * deg),
        ("taup_max", 17.0 * deg),
    ] {
        let got = c.get_r(name);
        if (got - want).abs() > 1e-12 * want.abs() {
            wrong.push(format!("{name} = {got}, Table 1-2 prints {want}"));
        }
    }
    // An explicit value wins over the tuning, whatever the order of the calls.
    c.set_i("att_Np", 12);
    c.set_i("tuning", 1);
    c.set_i("tuning", 2);
    if c.get_i("att_Np") != 12 {
        wrong.push(format!(
            "att_Np = {} after setting it to 12",
            c.get_i("att_Np")
        ));
    }
    assert!(
        wrong.is_empty(),
        "after fmi2SetInteger(tuning = 2 (paper)) in initialization mode:\n{}",
        wrong.join("\n")
    );
}

/// docs/fmi.md §5: accept `file:///path`, `file:/path` and `file://localhost/path`; copy the
/// instance name; pass `componentEnvironment` back; format `"%s"` with the message.
#[test]
fn instantiate_accepts_every_file_uri_spelling_and_copies_its_arguments() {
    for name in [CONTROLLER, PLANT] {
        let m = Model::open(name);
        let uri = m.resource_uri.to_str().unwrap().to_string();
        let path = uri
            .strip_prefix("file://")
            .expect("the loader writes file:///path");
        for spelling in [
            uri.clone(),
            format!("file:{path}"),
            format!("file://localhost{path}"),
        ] {
            let uri = CString::new(spelling.clone()).unwrap();
            let (c, env) = m.instantiate_raw(Some("uri"), FMI2_CO_SIMULATION, &m.guid, &uri);
            assert!(
                !c.is_null(),
                "{name}: {spelling} refused: {:#?}",
                env.lines()
            );
            let comp = Comp { m: &m, c, env };
            assert!(
                comp.env.lines().is_empty(),
                "{name}: resource location {spelling} gave log lines {:#?}",
                comp.env.lines()
            );
            // A refused call after instantiation logs with the copied name and callbacks.
            let mark = comp.mark();
            let s = comp.step(0.0, H);
            comp.error(
                s,
                mark,
                "fmi2DoStep before initialization",
                &["illegal call sequence"],
            );
            for l in comp.env.lines() {
                assert_eq!(l.instance, "uri", "{name}: instance name not copied");
                assert_eq!(l.format.as_deref(), Some("%s"), "{name}: format of {l:?}");
                assert!(!l.category.is_empty(), "{name}: no category in {l:?}");
            }
        }
    }
}

// ---- get / set of every type ---------------------------------------------------------------

#[test]
fn controller_get_set_real_integer_enumeration() {
    let m = Model::open(CONTROLLER);
    let c = m.instantiate("getset");
    c.ok(c.setup(0.0, Some(10.0)), "fmi2SetupExperiment");
    c.ok(c.enter(), "fmi2EnterInitializationMode");
    // Start values as documented.
    assert_eq!(c.get_i("controller"), MPC);
    assert_eq!(c.get_i("tuning"), 1);
    assert_eq!(c.get_r("sample_period"), 0.01);
    assert_eq!(c.get_r("model_m"), 0.5);
    assert_eq!(c.get_r("z"), 5.0);
    // Real: parameters and inputs read back bitwise.
    for (name, v) in [
        ("model_m", 0.55),
        ("model_Izz", 9.1e-3),
        ("wp2_t", 3.25),
        ("x", 0.125),
    ] {
        c.set_r(name, v);
        assert_eq!(c.get_r(name).to_bits(), v.to_bits(), "{name}");
    }
    let reals = m.vrs(&["psi_ref_const", "wp5_z", "T_max"]);
    let values = [0.1, 5.25, 5.75];
    c.ok(c.set_real(&reals, &values), "fmi2SetReal(3 values)");
    assert_eq!(c.get_real(&reals), (OK, values.to_vec()));
    // Integer.
    for (name, v) in [
        ("att_Np", 12),
        ("tq_Np", 9),
        ("n_waypoints", 4),
        ("n_ctrl", 18),
    ] {
        c.set_i(name, v);
        assert_eq!(c.get_i(name), v, "{name}");
    }
    // Enumerations through fmi2Get/SetInteger.
    for (name, v) in [
        ("controller", PID),
        ("controller", MPC_DOB),
        ("tuning", 2),
        ("tuning", 1),
    ] {
        c.set_i(name, v);
        assert_eq!(c.get_i(name), v, "{name}");
    }
    // Out of the declared range: refused, value kept.
    for (name, v, why) in [
        ("controller", 6, "enumeration"),
        ("tuning", 0, "enumeration"),
        ("n_waypoints", 11, "max"),
        ("att_Np", 0, "min"),
    ] {
        let before = c.get_i(name);
        let mark = c.mark();
        let s = c.set_integer(&[m.vr(name)], &[v]);
        c.error(
            s,
            mark,
            &format!("fmi2SetInteger({name} = {v})"),
            &[name, why],
        );
        assert_eq!(c.get_i(name), before, "{name} changed by a refused set");
    }
    c.set_params(&[P::I("tq_Np", 8), P::I("att_Np", 12), P::I("n_waypoints", 5)]);
    c.ok(c.exit(), "fmi2ExitInitializationMode");
    // After initialization the values stay readable, and the Integer outputs too.
    assert_eq!(c.get_i("controller"), MPC_DOB);
    assert_eq!(c.get_r("model_m"), 0.55);
    assert_eq!(c.get_i("att_Np"), 12);
    let (s, outs) =
        c.get_integer(&m.vrs(&["att_status", "tq_status", "att_iterations", "tq_iterations"]));
    c.ok(s, "fmi2GetInteger(Integer outputs)");
    assert!(outs.iter().all(|&v| v >= -1), "{outs:?}");
    // Inputs stay settable between steps.
    c.set_r("z", 5.01);
    assert_eq!(c.get_r("z"), 5.01);
}

#[test]
fn plant_get_set_real_integer_enumeration() {
    let m = Model::open(PLANT);
    let c = m.instantiate("getset");
    c.ok(c.setup(0.0, Some(10.0)), "fmi2SetupExperiment");
    c.ok(c.enter(), "fmi2EnterInitializationMode");
    assert_eq!(c.get_i("wind_model"), 1);
    assert_eq!(c.get_r("m"), 0.5);
    assert_eq!(c.get_r("T"), HOVER_T, "T starts at hover");
    for (name, v) in [
        ("m", 0.6),
        ("z0", 7.0),
        ("x0", -1.5),
        ("wind_vmax", 3.5),
        ("tau_phi", 1e-3),
    ] {
        c.set_r(name, v);
        assert_eq!(c.get_r(name).to_bits(), v.to_bits(), "{name}");
    }
    for (name, v) in [
        ("wind_seed", 123_456),
        ("wind_seed", -3),
        ("wind_model", 3),
        ("wind_model", DRYDEN),
    ] {
        c.set_i(name, v);
        assert_eq!(c.get_i(name), v, "{name}");
    }
    let mark = c.mark();
    let s = c.set_integer(&[m.vr("wind_model")], &[5]);
    c.error(
        s,
        mark,
        "fmi2SetInteger(wind_model = 5)",
        &["wind_model", "enumeration"],
    );
    assert_eq!(c.get_i("wind_model"), DRYDEN);
    c.ok(c.exit(), "fmi2ExitInitializationMode");
    // The initial state reflects the parameters.
    assert_eq!(c.get_r("z"), 7.0);
    assert_eq!(c.get_r("x"), -1.5);
    assert_eq!(c.get_i("wind_seed"), -3);
}

/// Neither FMU declares Boolean or String variables (docs/fmu-interface.md): the functions
/// still work for empty requests and refuse any value reference.
#[test]
fn boolean_and_string_functions_with_no_such_variables() {
    for name in [CONTROLLER, PLANT] {
        let m = Model::open(name);
        let d = m.fmu.model_description();
        assert!(
            d.model_variables
                .iter()
                .all(|v| !matches!(v.var_type(), VarType::Boolean | VarType::String)),
            "{name} declares Boolean/String variables: test them here"
        );
        let c = m.instantiate("bool-string");
        c.initialize(&[]);
        let f = &m.f;
        let vr = [0u32];
        let mut b: c_int = 7;
        let mut s: Fmi2String = ptr::null();
        let bt: c_int = FMI2_TRUE;
        let text = c"text";
        let st: Fmi2String = text.as_ptr();
        // SAFETY (all calls below): a live component; arrays of at least nvr elements.
        unsafe {
            assert_eq!(
                (f.get_boolean)(c.c, vr.as_ptr(), 0, &mut b),
                OK,
                "{name}: fmi2GetBoolean nvr = 0"
            );
            assert_eq!(
                (f.get_boolean)(c.c, ptr::null(), 0, ptr::null_mut()),
                OK,
                "{name}: fmi2GetBoolean NULL, 0"
            );
            assert_eq!(
                (f.set_boolean)(c.c, vr.as_ptr(), 0, &bt),
                OK,
                "{name}: fmi2SetBoolean nvr = 0"
            );
            assert_eq!(
                (f.get_string)(c.c, vr.as_ptr(), 0, &mut s),
                OK,
                "{name}: fmi2GetString nvr = 0"
            );
            assert_eq!(
                (f.get_string)(c.c, ptr::null(), 0, ptr::null_mut()),
                OK,
                "{name}: fmi2GetString NULL, 0"
            );
            assert_eq!(
                (f.set_string)(c.c, vr.as_ptr(), 0, &st),
                OK,
                "{name}: fmi2SetString nvr = 0"
            );
        }
        assert_eq!(b, 7, "{name}: fmi2GetBoolean with nvr = 0 wrote a value");
        assert!(
            s.is_null(),
            "{name}: fmi2GetString with nvr = 0 wrote a value"
        );
        let unknown = ["unknown value reference 0"];
        let mut b1: c_int = 0;
        let mut s1: Fmi2String = ptr::null();
        // SAFETY (the four calls): a live component, one-element arrays.
        refused(&c, "fmi2GetBoolean(vr = 0)", &unknown, || unsafe {
            (f.get_boolean)(c.c, vr.as_ptr(), 1, &mut b1)
        });
        refused(&c, "fmi2SetBoolean(vr = 0)", &unknown, || unsafe {
            (f.set_boolean)(c.c, vr.as_ptr(), 1, &bt)
        });
        refused(&c, "fmi2GetString(vr = 0)", &unknown, || unsafe {
            (f.get_string)(c.c, vr.as_ptr(), 1, &mut s1)
        });
        refused(&c, "fmi2SetString(vr = 0)", &unknown, || unsafe {
            (f.set_string)(c.c, vr.as_ptr(), 1, &st)
        });
        c.ok(c.terminate(), "fmi2Terminate");
    }
}

// ---- FMU state -----------------------------------------------------------------------------

const WARM_UP: usize = 30;
const N: usize = 40;

/// Get the state after a warm-up, run N steps, restore, run the same N steps: bitwise equal.
/// Then serialize it, deserialize it into a fresh instance with the same parameters, set it
/// there and run the same N steps: bitwise equal again. Returns the recorded continuation.
fn save_restore_round_trip(m: &Model, params: &[P]) -> Record {
    let o = m.outputs();
    let a = m.instantiate("a");
    a.initialize(params);
    for k in 0..WARM_UP {
        drive(&a, &o, k);
    }
    let saved = a.get_state();
    let first: Record = (WARM_UP..WARM_UP + N).map(|k| drive(&a, &o, k)).collect();
    a.ok(a.set_state(saved), "fmi2SetFMUstate");
    let again: Record = (WARM_UP..WARM_UP + N).map(|k| drive(&a, &o, k)).collect();
    assert_bitwise(
        &first,
        &again,
        &o,
        &format!("{}: after fmi2SetFMUstate", m.name),
    );

    let blob = a.serialize(saved);
    let b = m.instantiate("b");
    b.initialize(params);
    let (s, restored) = b.deserialize(&blob);
    b.ok(s, "fmi2DeSerializeFMUstate");
    assert!(!restored.is_null());
    assert_eq!(
        b.serialize(restored),
        blob,
        "{}: serialize(deserialize(blob)) != blob",
        m.name
    );
    b.ok(b.set_state(restored), "fmi2SetFMUstate (deserialized)");
    let fresh: Record = (WARM_UP..WARM_UP + N).map(|k| drive(&b, &o, k)).collect();
    assert_bitwise(
        &first,
        &fresh,
        &o,
        &format!("{}: deserialized on a fresh instance", m.name),
    );
    b.free_state(restored);
    a.free_state(saved);
    a.ok(a.terminate(), "fmi2Terminate");
    b.ok(b.terminate(), "fmi2Terminate");
    first
}

#[test]
fn controller_mpc_state_save_restore_serialize() {
    let m = Model::open(CONTROLLER);
    let o = m.outputs();
    let r = save_restore_round_trip(&m, &controller_kind(MPC));
    let thrust = column(&r, &o, "T");
    assert!(
        thrust.iter().any(|t| *t != thrust[0]),
        "the command must move over the run"
    );
}

#[test]
fn controller_mpc_dob_state_save_restore_serialize() {
    let m = Model::open(CONTROLLER);
    let o = m.outputs();
    let r = save_restore_round_trip(&m, &controller_kind(MPC_DOB));
    // The observer state is part of what must be saved: it must be active.
    let d_hat: Vec<f64> = ["d_hat_x", "d_hat_y", "d_hat_z"]
        .iter()
        .flat_map(|n| column(&r, &o, n))
        .collect();
    assert!(
        d_hat.iter().any(|d| *d != 0.0),
        "mpc_dob: the disturbance estimate stays 0"
    );
}

#[test]
fn plant_dryden_state_save_restore_serialize() {
    let m = Model::open(PLANT);
    let o = m.outputs();
    let r = save_restore_round_trip(&m, &dryden());
    let wind = column(&r, &o, "wind_used_x");
    assert!(
        wind.iter().any(|w| *w != wind[0]),
        "Dryden wind must vary over the run: {wind:?}"
    );
}

#[test]
fn corrupt_serialized_states_are_refused() {
    for (name, params) in [
        (CONTROLLER, controller_kind(MPC_DOB).to_vec()),
        (PLANT, dryden().to_vec()),
    ] {
        let m = Model::open(name);
        let o = m.outputs();
        let a = m.instantiate("a");
        a.initialize(&params);
        for k in 0..5 {
            drive(&a, &o, k);
        }
        let saved = a.get_state();
        let blob = a.serialize(saved);
        // The versioned format of fmi2-export (fmu/fmi2-export/src/fmu_state.rs): 8 bytes
        // magic, then the format version as a little-endian u32.
        assert_eq!(&blob[..8], b"FMI2RSST", "{name}: serialized state magic");
        assert_eq!(
            u32::from_le_bytes(blob[8..12].try_into().unwrap()),
            1,
            "{name}: format version"
        );

        let b = m.instantiate("b");
        b.initialize(&params);
        let mut flipped_version = blob.clone();
        flipped_version[8] ^= 0xff;
        let mut flipped_payload = blob.clone();
        // The last payload byte: just before the 8-byte checksum.
        let last = blob.len() - 9;
        flipped_payload[last] ^= 0x10;
        let cases: [(&str, &[u8], &[&str]); 5] = [
            ("truncated by 1 byte", &blob[..blob.len() - 1], &["size"]),
            ("truncated to 10 bytes", &blob[..10], &["shorter"]),
            ("flipped version byte", &flipped_version, &["version"]),
            ("flipped payload byte", &flipped_payload, &["checksum"]),
            ("empty", &[], &["serialized"]),
        ];
        for (what, bytes, needles) in cases {
            let mark = b.mark();
            let (s, state) = b.deserialize(bytes);
            b.error(
                s,
                mark,
                &format!("fmi2DeSerializeFMUstate({what})"),
                needles,
            );
            assert!(
                state.is_null(),
                "{name}: {what}: a state was returned with fmi2Error"
            );
        }
        // NULL bytes with a length, a buffer too small to serialize into, a NULL state to set.
        let mut state: Fmi2FmuState = ptr::null_mut();
        refused(&b, "fmi2DeSerializeFMUstate(NULL, 16)", &["NULL"], || {
            // SAFETY: a live component; the NULL array is the point of the test.
            unsafe { (m.f.deserialize_fmu_state)(b.c, ptr::null(), 16, &mut state) }
        });
        assert!(state.is_null());
        let mut small = vec![0u8; blob.len() - 1];
        refused(
            &a,
            "fmi2SerializeFMUstate(buffer 1 byte short)",
            &["too small"],
            || {
                // SAFETY: small holds small.len() bytes.
                unsafe {
                    (m.f.serialize_fmu_state)(a.c, saved, small.as_mut_ptr().cast(), small.len())
                }
            },
        );
        refused(&b, "fmi2SetFMUstate(NULL)", &["NULL"], || {
            b.set_state(ptr::null_mut())
        });
        // Nothing was touched by the refusals: b still steps from its own time 0.
        b.ok(b.step(0.0, H), "fmi2DoStep after refused states");
        a.free_state(saved);
    }
    // A state of the other FMU is refused by GUID.
    let plant = Model::open(PLANT);
    let ctrl = Model::open(CONTROLLER);
    let p = plant.instantiate("p");
    p.initialize(&[]);
    let ps = p.get_state();
    let blob = p.serialize(ps);
    p.free_state(ps);
    let c = ctrl.instantiate("c");
    c.initialize(&[]);
    let mark = c.mark();
    let (s, st) = c.deserialize(&blob);
    c.error(s, mark, "fmi2DeSerializeFMUstate(plant state)", &["GUID"]);
    assert!(st.is_null());
}

// ---- reset ---------------------------------------------------------------------------------

fn reset_reproduces_first_run(m: &Model, params: &[P], start_values: &[P]) {
    let o = m.outputs();
    let c = m.instantiate("reset");
    c.initialize(params);
    let first: Record = (0..100).map(|k| drive(&c, &o, k)).collect();
    c.ok(c.terminate(), "fmi2Terminate");
    c.ok(c.reset(), "fmi2Reset");
    // Back to the just-instantiated state with the start values.
    c.ok(
        c.setup(0.0, Some(10.0)),
        "fmi2SetupExperiment after fmi2Reset",
    );
    c.ok(c.enter(), "fmi2EnterInitializationMode after fmi2Reset");
    for p in start_values {
        match *p {
            P::R(n, v) => assert_eq!(c.get_r(n), v, "{}: {n} after fmi2Reset", m.name),
            P::I(n, v) => assert_eq!(c.get_i(n), v, "{}: {n} after fmi2Reset", m.name),
        }
    }
    c.set_params(params);
    c.ok(c.exit(), "fmi2ExitInitializationMode after fmi2Reset");
    let second: Record = (0..100).map(|k| drive(&c, &o, k)).collect();
    assert_bitwise(
        &first,
        &second,
        &o,
        &format!("{}: run after fmi2Reset", m.name),
    );
    // Reset also from the middle of a run (StepComplete), not only after fmi2Terminate.
    c.ok(c.reset(), "fmi2Reset from StepComplete");
    c.initialize(params);
    let third: Record = (0..100).map(|k| drive(&c, &o, k)).collect();
    assert_bitwise(
        &first,
        &third,
        &o,
        &format!("{}: run after a mid-run fmi2Reset", m.name),
    );
}

#[test]
fn controller_reset_reproduces_the_first_run() {
    let m = Model::open(CONTROLLER);
    let params = [
        P::I("controller", MPC_DOB),
        P::R("model_m", 0.52),
        P::I("att_Np", 14),
    ];
    let starts = [
        P::I("controller", MPC),
        P::R("model_m", 0.5),
        P::R("x", 0.0),
        P::R("z", 5.0),
    ];
    reset_reproduces_first_run(&m, &params, &starts);
}

#[test]
fn plant_reset_reproduces_the_first_run() {
    let m = Model::open(PLANT);
    let starts = [
        P::I("wind_model", 1),
        P::I("wind_seed", 1),
        P::R("T", HOVER_T),
        P::R("z0", 5.0),
    ];
    reset_reproduces_first_run(&m, &dryden(), &starts);
}

// ---- several instances, several threads ----------------------------------------------------

const STEPS: usize = 100;

fn controller_a() -> Vec<P> {
    controller_kind(MPC).to_vec()
}
fn controller_b() -> Vec<P> {
    controller_kind(PID).to_vec()
}
fn plant_a() -> Vec<P> {
    let mut p = dryden().to_vec();
    p.push(P::R("m", 0.5));
    p
}
fn plant_b() -> Vec<P> {
    let mut p = dryden().to_vec();
    p.push(P::R("m", 0.6));
    p
}

/// Two instances alive at once, stepped alternately: each gives its own result, equal bitwise
/// to the same run alone, and the two differ.
fn two_instances_interleaved(m: &Model, pa: &[P], pb: &[P]) -> (Record, Record) {
    let o = m.outputs();
    let alone_a = run(m, pa, STEPS);
    let alone_b = run(m, pb, STEPS);
    assert_bitwise(
        &alone_a,
        &run(m, pa, STEPS),
        &o,
        &format!("{}: A run twice", m.name),
    );
    let a = m.instantiate("A");
    let b = m.instantiate("B");
    a.initialize(pa);
    b.initialize(pb);
    let mut ra = Vec::new();
    let mut rb = Vec::new();
    for k in 0..STEPS {
        ra.push(drive(&a, &o, k));
        rb.push(drive(&b, &o, k));
    }
    assert_bitwise(
        &alone_a,
        &ra,
        &o,
        &format!("{}: A interleaved with B", m.name),
    );
    assert_bitwise(
        &alone_b,
        &rb,
        &o,
        &format!("{}: B interleaved with A", m.name),
    );
    assert_ne!(
        ra, rb,
        "{}: different parameters gave identical runs",
        m.name
    );
    for l in a.env.lines() {
        assert_eq!(
            l.instance, "A",
            "A's log got a line of another instance: {l:?}"
        );
    }
    for l in b.env.lines() {
        assert_eq!(
            l.instance, "B",
            "B's log got a line of another instance: {l:?}"
        );
    }
    (alone_a, alone_b)
}

#[test]
fn two_controller_instances_mpc_and_pid() {
    let m = Model::open(CONTROLLER);
    let o = m.outputs();
    let (a, b) = two_instances_interleaved(&m, &controller_a(), &controller_b());
    assert_ne!(
        column(&a, &o, "T"),
        column(&b, &o, "T"),
        "mpc and pid gave the same thrust"
    );
}

#[test]
fn two_plant_instances_with_different_masses() {
    let m = Model::open(PLANT);
    let o = m.outputs();
    let (a, b) = two_instances_interleaved(&m, &plant_a(), &plant_b());
    let (za, zb) = (column(&a, &o, "z"), column(&b, &o, "z"));
    // The same thrust lifts the lighter vehicle more.
    assert!(
        za[STEPS - 1] > zb[STEPS - 1] + 0.01,
        "z: {} vs {}",
        za[STEPS - 1],
        zb[STEPS - 1]
    );
}

/// Each thread its own instance of the same loaded binary, all running at once: the results
/// are bitwise those of the single-threaded runs.
#[test]
fn instances_on_several_threads_match_single_threaded_runs() {
    let ctrl = Model::open(CONTROLLER);
    let plant = Model::open(PLANT);
    let jobs: Vec<(&Model, Vec<P>)> = vec![
        (&ctrl, controller_a()),
        (&ctrl, controller_b()),
        (&ctrl, controller_kind(MPC_DOB).to_vec()),
        (&plant, plant_a()),
        (&plant, plant_b()),
    ];
    let single: Vec<Record> = jobs.iter().map(|(m, p)| run(m, p, STEPS)).collect();
    let threaded: Vec<Record> = std::thread::scope(|s| {
        let handles: Vec<_> = jobs
            .iter()
            .map(|(m, p)| s.spawn(move || run(m, p, STEPS)))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (i, ((m, p), (a, b))) in jobs.iter().zip(single.iter().zip(&threaded)).enumerate() {
        assert_bitwise(
            a,
            b,
            &m.outputs(),
            &format!("{} job {i} {p:?} on a thread", m.name),
        );
    }
}

// ---- error paths ---------------------------------------------------------------------------

#[test]
fn illegal_call_sequences_are_refused_with_a_log_line() {
    for (name, fixed) in [(CONTROLLER, "model_m"), (PLANT, "m")] {
        let m = Model::open(name);
        let c = m.instantiate("sequence");
        let seq = ["illegal call sequence"];
        let mark = c.mark();
        let s = c.step(0.0, H);
        c.error(s, mark, "fmi2DoStep right after fmi2Instantiate", &seq);
        let mark = c.mark();
        let s = c.get_real(&[m.vr(fixed)]).0;
        c.error(
            s,
            mark,
            "fmi2GetReal before fmi2EnterInitializationMode",
            &seq,
        );
        c.ok(c.setup(0.0, Some(10.0)), "fmi2SetupExperiment");
        let mark = c.mark();
        let s = c.exit();
        c.error(
            s,
            mark,
            "fmi2ExitInitializationMode before fmi2EnterInitializationMode",
            &seq,
        );
        c.ok(c.enter(), "fmi2EnterInitializationMode");
        let mark = c.mark();
        let s = c.enter();
        c.error(s, mark, "fmi2EnterInitializationMode twice", &seq);
        let mark = c.mark();
        let s = c.setup(0.0, Some(10.0));
        c.error(s, mark, "fmi2SetupExperiment in initialization mode", &seq);
        let mark = c.mark();
        let s = c.step(0.0, H);
        c.error(s, mark, "fmi2DoStep in initialization mode", &seq);
        c.ok(c.exit(), "fmi2ExitInitializationMode");
        // A fixed parameter after initialization: refused, value kept; an input is fine.
        let before = c.get_r(fixed);
        let mark = c.mark();
        let s = c.set_real(&[m.vr(fixed)], &[0.7]);
        c.error(
            s,
            mark,
            &format!("fmi2SetReal({fixed}) after initialization"),
            &[&format!("'{fixed}'"), "illegal call sequence", "fixed"],
        );
        assert_eq!(
            c.get_r(fixed),
            before,
            "{name}: refused set changed {fixed}"
        );
        let input = if name == CONTROLLER { "x" } else { "T" };
        let v = c.get_r(input);
        c.set_r(input, v);
        c.ok(c.step(0.0, H), "fmi2DoStep");
        c.ok(c.terminate(), "fmi2Terminate");
        let mark = c.mark();
        let s = c.step(H, H);
        c.error(s, mark, "fmi2DoStep after fmi2Terminate", &seq);
        let mark = c.mark();
        let s = c.terminate();
        c.error(s, mark, "fmi2Terminate twice", &seq);
    }
}

#[test]
fn unknown_value_references_and_null_arrays_are_refused() {
    for name in [CONTROLLER, PLANT] {
        let m = Model::open(name);
        let c = m.instantiate("args");
        c.initialize(&[]);
        let bad = 999_999u32;
        let good = m.vr("x");
        let unknown = ["unknown value reference 999999"];
        refused(&c, "fmi2GetReal(unknown)", &unknown, || {
            c.get_real(&[bad]).0
        });
        refused(&c, "fmi2GetReal(good, unknown)", &unknown, || {
            c.get_real(&[good, bad]).0
        });
        refused(&c, "fmi2SetReal(unknown)", &unknown, || {
            c.set_real(&[bad], &[1.0])
        });
        refused(&c, "fmi2GetInteger(unknown)", &unknown, || {
            c.get_integer(&[bad]).0
        });
        refused(&c, "fmi2SetInteger(unknown)", &unknown, || {
            c.set_integer(&[bad], &[1])
        });
        // A Real value reference is not an Integer one (the FMUs number the types apart).
        let real_only = (0..10_000u32)
            .find(|vr| {
                let d = m.fmu.model_description();
                d.variable_by_vr(VarType::Real, *vr).is_some()
                    && d.variable_by_vr(VarType::Integer, *vr).is_none()
            })
            .expect("a Real value reference not used by an Integer variable");
        refused(
            &c,
            "fmi2GetInteger(a Real-only VR)",
            &["unknown value reference"],
            || c.get_integer(&[real_only]).0,
        );

        let f = &m.f;
        let vr = [good];
        let ivr = [m.vr(if name == CONTROLLER {
            "att_status"
        } else {
            "wind_seed"
        })];
        let mut r = [0.0f64];
        let mut i: [c_int; 1] = [0];
        let null = ["NULL"];
        // SAFETY (every call below): a live component; the NULL array is the point of the test,
        // every other array holds nvr = 1 element.
        refused(&c, "fmi2GetReal(value NULL, nvr 1)", &null, || unsafe {
            (f.get_real)(c.c, vr.as_ptr(), 1, ptr::null_mut())
        });
        refused(&c, "fmi2GetReal(vr NULL, nvr 1)", &null, || unsafe {
            (f.get_real)(c.c, ptr::null(), 1, r.as_mut_ptr())
        });
        refused(&c, "fmi2SetReal(value NULL, nvr 1)", &null, || unsafe {
            (f.set_real)(c.c, vr.as_ptr(), 1, ptr::null())
        });
        refused(&c, "fmi2SetReal(vr NULL, nvr 1)", &null, || unsafe {
            (f.set_real)(c.c, ptr::null(), 1, r.as_ptr())
        });
        refused(&c, "fmi2GetInteger(value NULL, nvr 1)", &null, || unsafe {
            (f.get_integer)(c.c, ivr.as_ptr(), 1, ptr::null_mut())
        });
        refused(&c, "fmi2GetInteger(vr NULL, nvr 1)", &null, || unsafe {
            (f.get_integer)(c.c, ptr::null(), 1, i.as_mut_ptr())
        });
        refused(&c, "fmi2SetInteger(value NULL, nvr 1)", &null, || unsafe {
            (f.set_integer)(c.c, ivr.as_ptr(), 1, ptr::null())
        });
        refused(&c, "fmi2SetInteger(vr NULL, nvr 1)", &null, || unsafe {
            (f.set_integer)(c.c, ptr::null(), 1, i.as_ptr())
        });
        // After the refusals the instance is intact.
        c.ok(c.step(0.0, H), "fmi2DoStep after refused calls");
    }
}

#[test]
fn null_component_is_refused() {
    for name in [CONTROLLER, PLANT] {
        let m = Model::open(name);
        let f = &m.f;
        let null: Fmi2Component = ptr::null_mut();
        let vr = [0u32];
        let mut r = [0.0f64];
        let mut state: Fmi2FmuState = ptr::null_mut();
        // SAFETY: a NULL component must be detected before anything is dereferenced.
        let statuses = unsafe {
            [
                (
                    "fmi2SetupExperiment",
                    (f.setup_experiment)(null, FMI2_FALSE, 0.0, 0.0, FMI2_FALSE, 0.0),
                ),
                (
                    "fmi2EnterInitializationMode",
                    (f.enter_initialization_mode)(null),
                ),
                (
                    "fmi2ExitInitializationMode",
                    (f.exit_initialization_mode)(null),
                ),
                ("fmi2DoStep", (f.do_step)(null, 0.0, H, FMI2_TRUE)),
                (
                    "fmi2GetReal",
                    (f.get_real)(null, vr.as_ptr(), 1, r.as_mut_ptr()),
                ),
                (
                    "fmi2SetReal",
                    (f.set_real)(null, vr.as_ptr(), 1, r.as_ptr()),
                ),
                ("fmi2Terminate", (f.terminate)(null)),
                ("fmi2Reset", (f.reset)(null)),
                (
                    "fmi2SetDebugLogging",
                    (f.set_debug_logging)(null, FMI2_TRUE, 0, ptr::null()),
                ),
                ("fmi2GetFMUstate", (f.get_fmu_state)(null, &mut state)),
            ]
        };
        for (call, s) in statuses {
            assert_eq!(s, ERROR, "{name}: {call}(NULL component) returned {s}");
        }
        assert!(state.is_null());
        // SAFETY: freeing NULL must be a no-op.
        unsafe { (f.free_instance)(null) };
    }
}

#[test]
fn instantiate_refuses_wrong_guid_fmu_type_and_name() {
    for name in [CONTROLLER, PLANT] {
        let m = Model::open(name);
        let wrong = c"{00000000-0000-0000-0000-000000000000}";
        /// What is wrong, instance name, fmuType, GUID, expected words of the log line.
        type Case<'a> = (&'a str, Option<&'a str>, c_int, &'a CStr, &'a [&'a str]);
        let cases: [Case<'_>; 4] = [
            (
                "wrong GUID",
                Some("i"),
                FMI2_CO_SIMULATION,
                wrong,
                &["GUID", "00000000-0000"],
            ),
            (
                "fmi2ModelExchange",
                Some("i"),
                FMI2_MODEL_EXCHANGE,
                &m.guid,
                &["ModelExchange"],
            ),
            ("fmuType 7", Some("i"), 7, &m.guid, &["fmuType"]),
            (
                "empty instance name",
                Some(""),
                FMI2_CO_SIMULATION,
                &m.guid,
                &["instanceName"],
            ),
        ];
        for (what, inst, ty, guid, needles) in cases {
            let (c, env) = m.instantiate_raw(inst, ty, guid, &m.resource_uri);
            assert!(
                c.is_null(),
                "{name}: fmi2Instantiate with {what} returned an instance"
            );
            expect_logged(
                &env.lines(),
                name,
                &format!("fmi2Instantiate({what})"),
                needles,
            );
        }
        // No callbacks at all, or no logger: NULL (nothing to log through).
        // SAFETY: the NULL callbacks are the point of the test.
        let c = unsafe {
            (m.f.instantiate)(
                c"i".as_ptr(),
                FMI2_CO_SIMULATION,
                m.guid.as_ptr(),
                m.resource_uri.as_ptr(),
                ptr::null(),
                FMI2_FALSE,
                FMI2_FALSE,
            )
        };
        assert!(c.is_null(), "{name}: fmi2Instantiate with NULL callbacks");
        let no_logger = Fmi2CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: ptr::null_mut(),
        };
        // SAFETY: valid pointers for the call.
        let c = unsafe {
            (m.f.instantiate)(
                c"i".as_ptr(),
                FMI2_CO_SIMULATION,
                m.guid.as_ptr(),
                m.resource_uri.as_ptr(),
                &no_logger,
                FMI2_FALSE,
                FMI2_FALSE,
            )
        };
        assert!(c.is_null(), "{name}: fmi2Instantiate with a NULL logger");
    }
}

#[test]
fn nan_inputs_are_refused() {
    for (name, input) in [(CONTROLLER, "x"), (PLANT, "T")] {
        let m = Model::open(name);
        let c = m.instantiate("nan");
        c.initialize(&[]);
        let before = c.get_r(input);
        for v in [f64::NAN, f64::INFINITY] {
            let mark = c.mark();
            let s = c.set_real(&[m.vr(input)], &[v]);
            c.error(
                s,
                mark,
                &format!("fmi2SetReal({input} = {v})"),
                &[input, "finite"],
            );
            assert_eq!(
                c.get_r(input).to_bits(),
                before.to_bits(),
                "{name}: {input} took the refused value"
            );
        }
        c.ok(c.step(0.0, H), "fmi2DoStep after the refused NaN");
    }
}

#[test]
fn controller_refuses_a_step_that_is_not_a_multiple_of_the_sample_period() {
    let m = Model::open(CONTROLLER);
    // Multiples are fine: 0.02 runs two controller ticks.
    let ok = m.instantiate("h-ok");
    ok.initialize(&[]);
    ok.ok(ok.step(0.0, 0.02), "fmi2DoStep(0, 0.02)");
    ok.ok(ok.step(0.02, 0.01), "fmi2DoStep(0.02, 0.01)");
    for h in [0.015, 0.005] {
        let c = m.instantiate("h");
        c.initialize(&[]);
        let mark = c.mark();
        let s = c.step(0.0, h);
        let msg = c.error(
            s,
            mark,
            &format!("fmi2DoStep(0, {h})"),
            &["sample_period", "multiple"],
        );
        assert!(
            msg.contains(&h.to_string()),
            "the message does not name h = {h}: {msg}"
        );
    }
}

#[test]
fn controller_refuses_inconsistent_parameters_at_exit_initialization() {
    let m = Model::open(CONTROLLER);
    let cases: [(&str, Vec<P>, &[&str]); 4] = [
        (
            "att_Np = 5 with tq_Np = 8",
            vec![P::I("att_Np", 5), P::I("tq_Np", 8)],
            &["attitude horizon 5", "torque horizon 8"],
        ),
        (
            // Each within its declared range (a negative mass is refused by the setter).
            "T_min = 5.2 above T_max = 5.1",
            vec![P::R("T_min", 5.2), P::R("T_max", 5.1)],
            &["T_min < T_max"],
        ),
        (
            "wp3_t = 1.0 (unsorted)",
            vec![P::R("wp3_t", 1.0)],
            &["increasing"],
        ),
        (
            "controller with its paper tuning and att_Np = 8",
            vec![P::I("tuning", 2), P::I("att_Np", 8)],
            &["horizon"],
        ),
    ];
    for (what, params, needles) in cases {
        let c = m.instantiate("inconsistent");
        c.ok(c.setup(0.0, Some(10.0)), "fmi2SetupExperiment");
        c.ok(c.enter(), "fmi2EnterInitializationMode");
        c.set_params(&params);
        let mark = c.mark();
        let s = c.exit();
        let msg = c.error(
            s,
            mark,
            &format!("fmi2ExitInitializationMode({what})"),
            needles,
        );
        assert!(msg.contains("fmi2ExitInitializationMode"), "{what}: {msg}");
        // The instance did not start: stepping is refused.
        let mark = c.mark();
        let s = c.step(0.0, H);
        c.error(
            s,
            mark,
            &format!("fmi2DoStep after the refused init ({what})"),
            &["illegal call sequence"],
        );
    }
}

#[test]
fn unsupported_functions_return_error_with_a_reason() {
    for name in [CONTROLLER, PLANT] {
        let m = Model::open(name);
        let c = m.instantiate("unsupported");
        c.initialize(&[]);
        let f = &m.f;
        let vr = [m.vr("x")];
        let order: [c_int; 1] = [1];
        let mut v = [0.0f64];
        let dv = [1.0f64];
        let mut st: c_int = 0;
        // SAFETY (every call below): a live component and one-element arrays.
        refused(
            &c,
            "fmi2GetDirectionalDerivative",
            &["fmi2GetDirectionalDerivative", "not supported"],
            || unsafe {
                (f.get_directional_derivative)(
                    c.c,
                    vr.as_ptr(),
                    1,
                    vr.as_ptr(),
                    1,
                    dv.as_ptr(),
                    v.as_mut_ptr(),
                )
            },
        );
        refused(
            &c,
            "fmi2GetRealOutputDerivatives",
            &["fmi2GetRealOutputDerivatives", "not supported"],
            || unsafe {
                (f.get_real_output_derivatives)(c.c, vr.as_ptr(), 1, order.as_ptr(), v.as_mut_ptr())
            },
        );
        refused(
            &c,
            "fmi2SetRealInputDerivatives",
            &["fmi2SetRealInputDerivatives", "not supported"],
            || unsafe {
                (f.set_real_input_derivatives)(c.c, vr.as_ptr(), 1, order.as_ptr(), dv.as_ptr())
            },
        );
        refused(
            &c,
            "fmi2CancelStep",
            &["fmi2CancelStep", "illegal call sequence"],
            || unsafe { (f.cancel_step)(c.c) },
        );
        refused(
            &c,
            "fmi2GetStatus(fmi2DoStepStatus)",
            &["fmi2GetStatus"],
            || unsafe { (f.get_status)(c.c, 0, &mut st) },
        );
        // The supported status queries.
        let mut t = -1.0;
        let mut term: c_int = 7;
        // SAFETY: a live component, valid out pointers.
        let (s1, s2) = unsafe {
            (
                (f.get_real_status)(c.c, 2, &mut t),
                (f.get_boolean_status)(c.c, 3, &mut term),
            )
        };
        assert_eq!(
            (s1, s2),
            (OK, OK),
            "{name}: fmi2GetRealStatus / fmi2GetBooleanStatus"
        );
        assert_eq!(
            (t, term),
            (0.0, FMI2_FALSE),
            "{name}: last successful time / terminated at t = 0"
        );
    }
}
