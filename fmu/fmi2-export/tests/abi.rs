//! The test model driven only through the exported `extern "C"` functions, as a master would.

mod common;

use std::ffi::{CStr, CString, c_char, c_int, c_void};

use common::*;
use fmi2_export::ffi::*;
use fmi2_export::model_description::{Causality, Initial, SimpleTypeKind, VarType};
use fmi2_export::{Declaration, DeclarationBuilder, Model};

const H: f64 = 0.01;

/// Runs `n` steps with the master's time accumulated as `t += h` (as masters do).
fn run(f: &Fmu, t0: f64, n: usize) -> f64 {
    let mut t = t0;
    for _ in 0..n {
        assert_eq!(f.step(t, H), Status::Ok, "{:?}", f.env.messages());
        t += H;
    }
    t
}

// ---- the generated XML ----------------------------------------------------------------------

#[test]
fn xml_is_valid_and_matches_the_declaration() {
    let d = description();
    let problems = d.check();
    assert!(problems.is_empty(), "{problems:?}");
    let decl = Dahlquist::declaration().unwrap();
    assert_eq!(d.guid, decl.guid());
    assert_eq!(d.model_name, "Dahlquist");
    let g = &d.guid;
    assert_eq!(g.len(), 38);
    assert!(g.starts_with('{') && g.ends_with('}'));
    assert_eq!(decl.model_description(), *d, "XML round trip");

    let cs = d.co_simulation.as_ref().unwrap();
    assert_eq!(cs.model_identifier, "Dahlquist");
    assert!(cs.can_handle_variable_communication_step_size);
    assert!(cs.can_get_and_set_fmu_state && cs.can_serialize_fmu_state);
    assert!(cs.can_not_use_memory_management_functions);
    assert!(!cs.can_interpolate_inputs && !cs.provides_directional_derivative);
    assert!(!cs.can_run_asynchronuously);
    assert_eq!(cs.max_output_derivative_order, 0);

    // Value references per space, in declaration order; Enumeration shares Integer's space.
    assert_eq!(vr_of("k", VarType::Real), 0);
    assert_eq!(vr_of("x0", VarType::Real), 1);
    assert_eq!(vr_of("steps", VarType::Integer), 0);
    assert_eq!(vr_of("method", VarType::Integer), 3);
    assert_eq!(vr_of("method_used", VarType::Integer), 4);
    assert_eq!(vr_of("request_discard", VarType::Boolean), 0);
    assert_eq!(vr_of("label", VarType::String), 0);

    // ModelStructure: every output; initial unknowns = calculated outputs + calculated parameters.
    let outputs: Vec<u32> = d.model_structure.outputs.iter().map(|u| u.index).collect();
    let expected: Vec<u32> = d
        .model_variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i as u32 + 1)
        .collect();
    assert_eq!(outputs, expected);
    let iu: Vec<&str> = d
        .model_structure
        .initial_unknowns
        .iter()
        .map(|u| d.variable_at(u.index).unwrap().name.as_str())
        .collect();
    assert!(iu.contains(&"time_constant"));
    assert!(iu.contains(&"x") && iu.contains(&"status"));
    assert!(
        !iu.contains(&"model_version"),
        "constant output is initial exact"
    );
    assert!(!iu.contains(&"k"));

    let x = d.variable("x").unwrap();
    assert_eq!(x.unit(), Some("m"));
    assert_eq!(x.real_attrs().unwrap().display_unit.as_deref(), Some("mm"));
    assert_eq!(x.effective_initial(), Some(Initial::Calculated));
    let rad = d.unit_definitions.iter().find(|u| u.name == "rad").unwrap();
    let deg = &rad.display_units[0];
    assert_eq!(deg.name, "deg");
    assert!((deg.factor - 57.29577951308232).abs() < 1e-12);
    assert!(matches!(
        &d.type_definitions[0].kind,
        SimpleTypeKind::Enumeration { items, .. } if items.len() == 2 && items[1].name == "euler"
    ));
    for cat in ["logStatusError", "logStatusWarning", "logAll", "logModel"] {
        assert!(d.log_categories.iter().any(|c| c.name == cat), "{cat}");
    }
    let de = d.default_experiment.as_ref().unwrap();
    assert_eq!(
        (de.start_time, de.stop_time, de.step_size),
        (Some(0.0), Some(10.0), Some(0.01))
    );
    // Non-Real variables carry an explicit variability.
    for v in &d.model_variables {
        if v.var_type() != VarType::Real {
            assert!(v.variability.is_some(), "{}", v.name);
        }
    }
}

#[test]
fn documentation_page_through_the_c_abi() {
    let p = unsafe { fmi2rsDocumentation() };
    assert!(!p.is_null());
    let html = unsafe { CStr::from_ptr(p) }.to_str().unwrap();
    assert!(html.contains(Dahlquist::usage_html()));
    assert_eq!(
        html,
        Dahlquist::declaration()
            .unwrap()
            .documentation_html(Dahlquist::usage_html())
    );
    assert_eq!(unsafe { fmi2rsDocumentation() }, p, "built once");
}

#[test]
fn types_platform_and_version() {
    let p = unsafe { CStr::from_ptr(fmi2GetTypesPlatform()) };
    let v = unsafe { CStr::from_ptr(fmi2GetVersion()) };
    assert_eq!(p.to_str().unwrap(), "default");
    assert_eq!(v.to_str().unwrap(), "2.0");
}

struct Tiny {
    a: f64,
}

fn tiny(start: f64) -> Result<Declaration<Tiny>, String> {
    let mut b = DeclarationBuilder::<Tiny>::new("Tiny", "Tiny");
    b.real("a", |m| m.a)
        .parameter()
        .start(start)
        .setter(|m, v| {
            m.a = v;
            Ok(())
        });
    b.build()
}

#[test]
fn guid_is_deterministic_and_follows_the_declaration() {
    let a = tiny(1.0).unwrap();
    let b = tiny(1.0).unwrap();
    let c = tiny(2.0).unwrap();
    assert_eq!(a.guid(), b.guid());
    assert_eq!(a.xml(), b.xml());
    assert_ne!(a.guid(), c.guid());
    assert!(a.xml().contains(a.guid()));
}

#[test]
fn invalid_declarations_are_refused_naming_the_culprit() {
    type B = DeclarationBuilder<Tiny>;
    type Case = (Box<dyn Fn(&mut B)>, &'static [&'static str]);
    let cases: Vec<Case> = vec![
        (
            Box::new(|b: &mut B| {
                b.real("a", |m| m.a).output();
                b.real("a", |m| m.a).output();
            }),
            &["'a' is declared twice"],
        ),
        (
            Box::new(|b: &mut B| {
                b.real("i", |m| m.a).input().setter(|_, _| Ok(()));
            }),
            &["'i'", "needs a start value"],
        ),
        (
            Box::new(|b: &mut B| {
                b.real("o", |m| m.a).output().start(1.0);
            }),
            &["'o'", "must not have a start value"],
        ),
        (
            Box::new(|b: &mut B| {
                b.integer("n", |_| 0).output().continuous();
            }),
            &["'n'", "cannot be continuous"],
        ),
        (
            Box::new(|b: &mut B| {
                b.real("p", |m| m.a).parameter().start(1.0);
            }),
            &["'p'", "no setter"],
        ),
        (
            Box::new(|b: &mut B| {
                b.real("u", |m| m.a).output().unit("furlong");
            }),
            &["'u'", "unit 'furlong' is not declared"],
        ),
        (
            Box::new(|b: &mut B| {
                b.enumeration("E", None, &[("one", "")]);
                b.enumeration_var("e", "E", |_| 1)
                    .parameter()
                    .start(2)
                    .setter(|_, _| Ok(()));
            }),
            &["'e'", "start 2 is not a value of enumeration 'E'"],
        ),
        (
            Box::new(|b: &mut B| {
                b.real("c", |m| m.a).parameter().discrete();
            }),
            &["'c'", "causality parameter with variability discrete"],
        ),
        (
            Box::new(|b: &mut B| {
                b.real("q", |m| m.a)
                    .parameter()
                    .start(5.0)
                    .max(1.0)
                    .setter(|_, _| Ok(()));
            }),
            &["'q'", "above max"],
        ),
        (
            Box::new(|b: &mut B| {
                b.real("y", |m| m.a).output().initial(Initial::Exact);
            }),
            &["'y'", "needs a start value"],
        ),
    ];
    for (make, needles) in cases {
        let mut b = DeclarationBuilder::<Tiny>::new("Tiny", "Tiny");
        make(&mut b);
        let e = b.build().err().expect("must be refused");
        for n in needles {
            assert!(e.contains(n), "{needles:?} not in: {e}");
        }
    }
    let e = DeclarationBuilder::<Tiny>::new("Tiny", "not an identifier")
        .build()
        .err()
        .unwrap();
    assert!(e.contains("modelIdentifier"), "{e}");
}

#[test]
fn si_units_are_declared_on_demand_and_can_be_overridden() {
    let mut b = DeclarationBuilder::<Tiny>::new("Tiny", "Tiny");
    fmi2_export::si::declare_units(&mut b);
    // An explicit unit replaces the default of the same name.
    b.unit_with(
        "m",
        fmi2_export::BaseUnit {
            m: 1,
            ..Default::default()
        },
        &[("cm", 100.0)],
    );
    b.real("angle", |m| m.a)
        .output()
        .unit("rad")
        .display_unit("deg");
    b.real("pos", |m| m.a).output().unit("m").display_unit("cm");
    b.real("w", |m| m.a)
        .output()
        .with_unit("rad/s")
        .with_display_unit("rpm");
    b.real("ratio", |m| m.a)
        .output()
        .with_unit("")
        .with_display_unit("");
    let d = b.build().unwrap();
    let md = d.model_description();
    assert!(md.check().is_empty(), "{:?}", md.check());
    let names: Vec<&str> = md
        .unit_definitions
        .iter()
        .map(|u| u.name.as_str())
        .collect();
    assert_eq!(
        names,
        ["rad", "rad/s", "m"],
        "only the units in use, in declaration order"
    );
    let m = &md.unit_definitions[2];
    assert_eq!(m.display_units.len(), 1);
    assert_eq!(m.display_units[0].name, "cm");
    assert!(!d.xml().contains("kg/m3"));
    assert_eq!(md.variable("ratio").unwrap().unit(), None);
}

#[test]
fn documentation_lists_every_variable_and_the_usage() {
    let html = Dahlquist::declaration()
        .unwrap()
        .documentation_html("<p id=\"usage\">Run it.</p>");
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.contains("<p id=\"usage\">Run it.</p>"));
    for v in &description().model_variables {
        assert!(
            html.contains(&format!("<code>{}</code>", v.name)),
            "{}",
            v.name
        );
    }
    assert!(html.contains("&lt;all types&gt;"), "description is escaped");
    assert!(html.contains("Enumeration(Method)"));
    assert!(
        html.contains("fmi2DoStep(t<sub>k</sub>, h)"),
        "sampling semantics"
    );
    assert!(html.contains(Dahlquist::declaration().unwrap().guid()));
}

#[test]
fn documentation_fits_a_normal_window() {
    let html = Dahlquist::declaration()
        .unwrap()
        .documentation_html("<pre>a long line of code, a long line of code, a long line</pre>");
    let style = &html[html.find("<style>").unwrap()..html.find("</style>").unwrap()];
    // No fixed width anywhere (the only length in px is the 1 px cell border).
    assert_eq!(style.matches("px").count(), 1, "{style}");
    assert!(style.contains("border: 1px solid"), "{style}");
    assert!(
        !style.contains("width: 1200") && !style.contains("min-width"),
        "{style}"
    );
    // Tables take the page's width and wrap inside cells; code blocks wrap their lines.
    assert!(style.contains("table { border-collapse: collapse; width: 100%; }"));
    assert!(style.contains("overflow-wrap: anywhere"));
    assert!(style.contains("pre { white-space: pre-wrap;"));
    assert!(html.contains("<meta name=\"viewport\""));
    // Eight columns: unit with its display unit, min and max as one range.
    let header = html.lines().find(|l| l.contains("<th>name</th>")).unwrap();
    assert_eq!(header.matches("<th>").count(), 8, "{header}");
    assert!(
        html.contains("<td>m/s (km/h)</td><td>[-10, 10]</td>"),
        "u_bounded's row"
    );
}

// ---- instantiation --------------------------------------------------------------------------

#[test]
fn instantiate_refuses_bad_arguments_with_a_log_line() {
    let g = guid();
    let cases: [(Option<&str>, c_int, Option<&CStr>, &str); 6] = [
        (
            Some("a"),
            FMI2_CO_SIMULATION,
            Some(c"{00000000-0000-0000-0000-000000000000}"),
            "does not match",
        ),
        (Some("a"), FMI2_CO_SIMULATION, None, "fmuGUID is NULL"),
        (
            Some("a"),
            FMI2_MODEL_EXCHANGE,
            Some(&g),
            "fmi2ModelExchange is not supported",
        ),
        (Some("a"), 7, Some(&g), "invalid fmuType 7"),
        (None, FMI2_CO_SIMULATION, Some(&g), "instanceName is NULL"),
        (
            Some(""),
            FMI2_CO_SIMULATION,
            Some(&g),
            "instanceName is empty",
        ),
    ];
    for (name, ty, guid, needle) in cases {
        let (c, env) = Fmu::try_new(name, ty, guid, Some("file:///tmp"), false);
        assert!(c.is_null(), "{needle}");
        let r = env.expect(&["fmi2Instantiate", needle]);
        assert_eq!(r.status, Status::Error as c_int);
        assert_eq!(r.category, "logStatusError");
    }
    // NULL callbacks, or callbacks without a logger: NULL, nothing to log to.
    let c = unsafe {
        fmi2Instantiate(
            c"a".as_ptr(),
            FMI2_CO_SIMULATION,
            g.as_ptr(),
            std::ptr::null(),
            std::ptr::null(),
            0,
            0,
        )
    };
    assert!(c.is_null());
    let env = Env::default();
    let mut cb = callbacks(&env);
    cb.logger = None;
    let c = unsafe {
        fmi2Instantiate(
            c"a".as_ptr(),
            FMI2_CO_SIMULATION,
            g.as_ptr(),
            std::ptr::null(),
            &cb,
            0,
            0,
        )
    };
    assert!(c.is_null());
}

#[test]
fn resource_location_is_decoded_for_the_model() {
    let f = Fmu::with_resources("r", Some("file:///tmp/a%20b/resources"));
    f.setup(0.0, None);
    f.enter();
    assert_eq!(f.string("resource_dir"), "/tmp/a b/resources");
    drop(f);
    for (uri, path) in [("file:/x/y", "/x/y"), ("file://localhost/x", "/x")] {
        let f = Fmu::with_resources("r", Some(uri));
        f.enter();
        assert_eq!(f.string("resource_dir"), path);
    }
    for uri in [None, Some("http://example.org/r")] {
        let f = Fmu::with_resources("r", uri);
        let w = f.env.expect(&["fmi2Instantiate", "no resource folder"]);
        assert_eq!(w.status, Status::Warning as c_int);
        f.enter();
        assert_eq!(f.string("resource_dir"), "");
    }
}

// ---- the standard sequence ------------------------------------------------------------------

#[test]
fn standard_call_sequence_gives_the_exact_solution() {
    let f = Fmu::initialized("std", Some(10.0), &[("k", 2.0), ("x0", 3.0)]);
    assert_eq!(f.real("x"), 3.0);
    assert_eq!(f.real("y"), 6.0);
    assert_eq!(f.real("time_constant"), 0.5);
    let mut t = 0.0;
    let mut expected = 3.0f64;
    for _ in 0..1000 {
        assert_eq!(f.step(t, H), Status::Ok);
        t += H;
        expected *= (-2.0f64 * H).exp();
        assert_eq!(f.real("x").to_bits(), expected.to_bits());
    }
    assert!((f.real("x") - 3.0 * (-20.0f64).exp()).abs() < 1e-15);
    assert_eq!(f.integer("steps"), 1000);
    assert_eq!(f.string("status"), "dahlquist: step 1000");
    assert_eq!(f.last_successful_time().1.to_bits(), t.to_bits());
    assert_eq!(f.terminated(), (Status::Ok, 0));
    assert_eq!(f.terminate(), Status::Ok);
    // Outputs stay readable after fmi2Terminate.
    assert_eq!(f.integer("steps"), 1000);
    assert_eq!(
        f.env.count_status(Status::Error),
        0,
        "{:?}",
        f.env.messages()
    );
    assert_eq!(
        f.env.count_status(Status::Warning),
        0,
        "{:?}",
        f.env.messages()
    );
}

#[test]
fn get_and_set_every_type() {
    let f = Fmu::new("types");
    f.setup(0.0, None);
    assert_eq!(f.set_integer("method", model::METHOD_EULER), Status::Ok);
    assert_eq!(f.set_string("label", "renamed %s"), Status::Ok);
    assert_eq!(
        f.set_boolean_raw("request_discard", 2),
        Status::Ok,
        "any non-zero is true"
    );
    f.enter();
    assert_eq!(f.boolean("request_discard"), FMI2_TRUE);
    assert_eq!(f.set_boolean_raw("request_discard", FMI2_FALSE), Status::Ok);
    f.exit();
    assert_eq!(f.integer("method_used"), model::METHOD_EULER);
    assert_eq!(f.integer("model_version"), 3);
    assert_eq!(f.boolean("positive"), FMI2_TRUE);
    assert_eq!(f.string("label"), "renamed %s");

    // Several value references in one call, mixed spaces.
    let vrs = [vr("k"), vr("gain"), vr("x")];
    let mut vals = [0.0; 3];
    assert_eq!(
        unsafe { fmi2GetReal(f.c, vrs.as_ptr(), 3, vals.as_mut_ptr()) },
        Status::Ok
    );
    assert_eq!(vals, [1.0, 2.0, 1.0]);
    let ivrs = [vr("steps"), vr("method"), vr("model_version")];
    let mut ivals = [0; 3];
    assert_eq!(
        unsafe { fmi2GetInteger(f.c, ivrs.as_ptr(), 3, ivals.as_mut_ptr()) },
        Status::Ok
    );
    assert_eq!(ivals, [0, 2, 3]);

    // Inputs and tunable parameters in StepComplete.
    assert_eq!(f.set_real("gain", 5.0), Status::Ok);
    assert_eq!(f.real("y"), 5.0);
    assert_eq!(f.set_real("u", 1.0), Status::Ok);
    assert_eq!(f.step(0.0, 0.5), Status::Ok);
    assert_eq!(f.real("x"), 1.0 + 0.5 * (-1.0 + 1.0), "Euler");

    // Strings returned stay valid until the next fmi2GetString, even across other calls.
    let svrs = [vr("label"), vr("status")];
    let mut ptrs: [*const c_char; 2] = [std::ptr::null(); 2];
    assert_eq!(
        unsafe { fmi2GetString(f.c, svrs.as_ptr(), 2, ptrs.as_mut_ptr()) },
        Status::Ok
    );
    assert_eq!(f.real("x"), 1.0);
    assert_eq!(f.set_real("u", 0.0), Status::Ok);
    assert_eq!(
        unsafe { CStr::from_ptr(ptrs[0]) }.to_str().unwrap(),
        "renamed %s"
    );
    assert_eq!(
        unsafe { CStr::from_ptr(ptrs[1]) }.to_str().unwrap(),
        "renamed %s: step 1"
    );
}

#[test]
fn values_outside_the_declaration_are_refused_naming_the_variable() {
    let f = Fmu::initialized("bounds", None, &[]);
    for v in [11.0, -10.5, f64::NAN] {
        assert_eq!(f.set_real("u_bounded", v), Status::Error);
    }
    f.env
        .expect(&["fmi2SetReal", "'u_bounded'", "above max 10"]);
    f.env.expect(&["'u_bounded'", "below min -10"]);
    assert_eq!(f.real("u_bounded"), 0.0, "unchanged");
    assert_eq!(f.set_real("u_bounded", 10.0), Status::Ok);

    let f = Fmu::new("enum");
    assert_eq!(f.set_integer("method", 3), Status::Error);
    f.env.expect(&[
        "fmi2SetInteger",
        "'method'",
        "not a value of enumeration 'Method'",
    ]);
    // A setter's own refusal is reported with the variable and the value, the '%' kept verbatim.
    assert_eq!(f.set_string("label", "100%s%n!"), Status::Error);
    f.env
        .expect(&["fmi2SetString", "'label'", "100%s%n!", "no '!' allowed"]);
    f.enter();
    assert_eq!(f.string("label"), "dahlquist");
}

// ---- illegal call sequences -----------------------------------------------------------------

#[test]
fn illegal_call_sequences_are_refused_and_leave_the_state() {
    let f = Fmu::new("seq");
    assert_eq!(f.step(0.0, H), Status::Error);
    f.env
        .expect(&["fmi2DoStep", "illegal call sequence", "Instantiated"]);
    assert_eq!(
        f.get_real("x").0,
        Status::Error,
        "get before initialization mode"
    );
    f.env.expect(&["fmi2GetReal", "illegal call sequence"]);
    assert_eq!(f.exit(), Status::Error);
    assert_eq!(f.terminate(), Status::Error);
    assert_eq!(f.set_real("x", 1.0), Status::Error, "an output");
    f.env
        .expect(&["fmi2SetReal", "'x'", "calculated by the model"]);
    assert_eq!(
        f.set_integer("model_version", 4),
        Status::Error,
        "a constant"
    );
    f.env.expect(&["'model_version'", "constant"]);

    assert_eq!(
        f.enter(),
        Status::Ok,
        "the refusals left the state as it was"
    );
    assert_eq!(
        f.setup(0.0, None),
        Status::Error,
        "setupExperiment after enter"
    );
    f.env
        .expect(&["fmi2SetupExperiment", "illegal call sequence"]);
    assert_eq!(f.enter(), Status::Error);
    assert_eq!(
        f.set_real("k", 3.0),
        Status::Ok,
        "fixed parameter in initialization mode"
    );
    assert_eq!(f.exit(), Status::Ok);

    f.env.clear();
    assert_eq!(
        f.set_real("k", 4.0),
        Status::Error,
        "fixed parameter after initialization"
    );
    let r = f.env.expect(&[
        "fmi2SetReal",
        "illegal call sequence",
        "'k'",
        "fixed parameter",
    ]);
    assert_eq!(r.category, "logStatusError");
    assert_eq!(f.set_string("label", "late"), Status::Error);
    f.env
        .expect(&["fmi2SetString", "illegal call sequence", "'label'"]);
    assert_eq!(f.set_integer("method", 2), Status::Error);
    assert_eq!(f.real("k"), 3.0);
    assert_eq!(f.set_integer("panic_at_step", 100), Status::Ok, "tunable");
    assert_eq!(f.step(0.0, H), Status::Ok);
    assert_eq!(f.terminate(), Status::Ok);
    assert_eq!(f.step(H, H), Status::Error);
    f.env
        .expect(&["fmi2DoStep", "illegal call sequence", "Terminated"]);
    assert_eq!(
        f.set_real("u", 1.0),
        Status::Error,
        "no set after terminate"
    );
    assert_eq!(f.real("x"), f.real("x"), "get after terminate");
}

#[test]
fn null_component_and_null_pointers_are_refused() {
    let null = std::ptr::null_mut();
    let r = 0u32;
    let mut x = 0.0;
    unsafe {
        assert_eq!(fmi2GetReal(null, &r, 1, &mut x), Status::Error);
        assert_eq!(fmi2DoStep(null, 0.0, H, 0), Status::Error);
        assert_eq!(fmi2EnterInitializationMode(null), Status::Error);
        assert_eq!(fmi2Reset(null), Status::Error);
        fmi2FreeInstance(null); // ignored
    }
    // A pointer that is not an instance is refused, not trusted.
    let mut not_an_instance = [0u64; 16];
    let bogus = not_an_instance.as_mut_ptr().cast::<c_void>();
    assert_eq!(unsafe { fmi2Terminate(bogus) }, Status::Error);

    let f = Fmu::initialized("nulls", None, &[]);
    let fc = f.c;
    unsafe {
        assert_eq!(fmi2GetReal(fc, std::ptr::null(), 1, &mut x), Status::Error);
        f.env
            .expect(&["fmi2GetReal", "vr[] is NULL but its length is 1"]);
        assert_eq!(fmi2GetReal(fc, &r, 1, std::ptr::null_mut()), Status::Error);
        f.env.expect(&["fmi2GetReal", "value[] is NULL"]);
        assert_eq!(fmi2SetReal(fc, &r, 2, std::ptr::null()), Status::Error);
        assert_eq!(
            fmi2GetInteger(fc, std::ptr::null(), 3, std::ptr::null_mut()),
            Status::Error
        );
        assert_eq!(
            fmi2GetBoolean(fc, &r, 1, std::ptr::null_mut()),
            Status::Error
        );
        assert_eq!(
            fmi2GetString(fc, &r, 1, std::ptr::null_mut()),
            Status::Error
        );
        // nvr = 0 with NULL arrays is a valid no-op.
        assert_eq!(
            fmi2GetReal(fc, std::ptr::null(), 0, std::ptr::null_mut()),
            Status::Ok
        );
        assert_eq!(
            fmi2SetString(fc, std::ptr::null(), 0, std::ptr::null()),
            Status::Ok
        );
        let u = vr("u");
        assert_eq!(f.set_real("u", 0.5), Status::Ok);
        let label_null: *const c_char = std::ptr::null();
        let svr = vr("label");
        f.reset();
        assert_eq!(fmi2SetString(fc, &svr, 1, &label_null), Status::Error);
        f.env
            .expect(&["fmi2SetString", "value for 'label'", "NULL"]);
        let _ = u;
        assert_eq!(
            fmi2SetDebugLogging(fc, 1, 2, std::ptr::null()),
            Status::Error
        );
        f.env
            .expect(&["fmi2SetDebugLogging", "categories[] is NULL"]);
        let cats = [c"logAll".as_ptr(), std::ptr::null()];
        assert_eq!(fmi2SetDebugLogging(fc, 1, 2, cats.as_ptr()), Status::Error);
        f.env.expect(&["categories[1] is NULL"]);
        assert_eq!(fmi2GetFMUstate(fc, std::ptr::null_mut()), Status::Error);
        f.env
            .expect(&["fmi2GetFMUstate", "FMUstate pointer is NULL"]);
        assert_eq!(fmi2SetFMUstate(fc, std::ptr::null_mut()), Status::Error);
        let mut size = 0usize;
        assert_eq!(
            fmi2SerializedFMUstateSize(fc, std::ptr::null_mut(), &mut size),
            Status::Error
        );
        assert_eq!(
            fmi2DeSerializeFMUstate(fc, std::ptr::null(), 10, std::ptr::null_mut()),
            Status::Error
        );
        assert_eq!(fmi2FreeFMUstate(fc, std::ptr::null_mut()), Status::Error);
        let mut none: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!(
            fmi2FreeFMUstate(fc, &mut none),
            Status::Ok,
            "freeing a NULL state is a no-op"
        );
    }
    let f = Fmu::initialized("nulls2", None, &[]);
    unsafe {
        assert_eq!(
            fmi2GetRealStatus(f.c, FMI2_LAST_SUCCESSFUL_TIME, std::ptr::null_mut()),
            Status::Error
        );
        f.env.expect(&["fmi2GetRealStatus", "value is NULL"]);
        assert_eq!(
            fmi2GetBooleanStatus(f.c, FMI2_TERMINATED, std::ptr::null_mut()),
            Status::Error
        );
    }
}

#[test]
fn unknown_value_references_are_refused() {
    let f = Fmu::initialized("vr", None, &[]);
    let bad = [0u32, 999];
    let mut v = [0.0; 2];
    assert_eq!(
        unsafe { fmi2GetReal(f.c, bad.as_ptr(), 2, v.as_mut_ptr()) },
        Status::Error
    );
    f.env
        .expect(&["fmi2GetReal", "unknown value reference 999"]);
    let n = description()
        .model_variables
        .iter()
        .filter(|v| v.var_type() == VarType::Boolean)
        .count() as u32;
    let mut b = 0;
    assert_eq!(unsafe { fmi2GetBoolean(f.c, &n, 1, &mut b) }, Status::Error);
    f.env
        .expect(&["fmi2GetBoolean", &format!("unknown value reference {n}")]);
    let s = 77u32;
    let p = c"x".as_ptr();
    assert_eq!(unsafe { fmi2SetString(f.c, &s, 1, &p) }, Status::Error);
    f.env
        .expect(&["fmi2SetString", "unknown value reference 77"]);
}

// ---- model failures -------------------------------------------------------------------------

#[test]
fn exit_initialization_refuses_a_negative_parameter() {
    let f = Fmu::new("negk");
    assert_eq!(
        f.set_real("k", -1.0),
        Status::Ok,
        "no min declared: the model decides"
    );
    f.enter();
    assert_eq!(f.exit(), Status::Error);
    let r = f
        .env
        .expect(&["fmi2ExitInitializationMode", "'k'", "-1", ">= 0"]);
    assert_eq!(r.category, "logStatusError");
    assert_eq!(f.step(0.0, H), Status::Error, "Error state");
    f.env
        .expect(&["fmi2DoStep", "illegal call sequence", "state Error"]);
    assert_eq!(f.real("k"), -1.0, "get is allowed in Error");
    assert_eq!(f.reset(), Status::Ok);
    f.enter();
    assert_eq!(f.exit(), Status::Ok);
}

#[test]
fn nan_input_makes_the_step_fail() {
    let f = Fmu::initialized("nan", None, &[]);
    let t = run(&f, 0.0, 3);
    assert_eq!(f.set_real("u", f64::NAN), Status::Ok);
    assert_eq!(f.step(t, H), Status::Error);
    f.env.expect(&["fmi2DoStep", "failed", "input 'u' is NaN"]);
    assert_eq!(f.step(t, H), Status::Error);
    f.env.expect(&["illegal call sequence", "state Error"]);
    assert_eq!(f.terminate(), Status::Error);
    assert_eq!(f.integer("steps"), 3);
    assert_eq!(f.reset(), Status::Ok);
}

#[test]
fn discard_on_request_is_reported_through_the_status_functions() {
    let f = Fmu::initialized("discard", None, &[]);
    let t = run(&f, 0.0, 10);
    assert_eq!(f.terminated(), (Status::Ok, FMI2_FALSE));
    assert_eq!(f.set_boolean_raw("request_discard", FMI2_TRUE), Status::Ok);
    assert_eq!(f.step(t, H), Status::Discard);
    let r = f.env.expect(&["discard requested"]);
    assert_eq!(r.status, Status::Discard as c_int);
    assert_eq!(f.terminated(), (Status::Ok, FMI2_TRUE));
    assert_eq!(f.last_successful_time(), (Status::Ok, t));
    assert_eq!(f.step(t, H), Status::Error, "StepFailed");
    assert_eq!(f.integer("steps"), 10);
    assert_eq!(f.terminate(), Status::Ok);
}

// ---- time -----------------------------------------------------------------------------------

#[test]
fn communication_points_are_compared_with_a_relative_tolerance() {
    let f = Fmu::initialized("tol", None, &[]);
    let t = run(&f, 0.0, 295);
    assert!((t - 2.95).abs() < 1e-12, "{t}");
    // The value a master's accumulated time can reach (the brief's example), written out.
    #[allow(clippy::excessive_precision)]
    let late = 2.9500000000030000;
    assert_eq!(f.step(late, H), Status::Ok, "{:?}", f.env.messages());
    let now = late + H;
    assert_eq!(f.last_successful_time().1, now);
    assert_eq!(f.step(now + 1e-3, H), Status::Error);
    f.env.expect(&["fmi2DoStep", "is not the FMU's time"]);
    assert_eq!(f.step(now - 1e-3, H), Status::Error);
    for h in [0.0, -H, f64::NAN, f64::INFINITY] {
        assert_eq!(f.step(now, h), Status::Error, "h = {h}");
    }
    f.env
        .expect(&["communicationStepSize", "must be finite and > 0"]);
    assert_eq!(f.step(f64::NAN, H), Status::Error);
    assert_eq!(
        f.step(now, H),
        Status::Ok,
        "refusals left the state as it was"
    );
    assert_eq!(f.integer("steps"), 297);
}

#[test]
fn a_step_past_the_stop_time_is_discarded() {
    let f = Fmu::initialized("stop", Some(0.05), &[]);
    let t = run(&f, 0.0, 5); // 0.05 accumulated as 0.01 + ... is 0.05000000000000001
    assert_eq!(f.step(t, H), Status::Discard);
    f.env
        .expect(&["fmi2DoStep", "would pass the stop time 0.05"]);
    assert_eq!(f.terminated(), (Status::Ok, FMI2_TRUE));
    assert_eq!(f.last_successful_time(), (Status::Ok, t));
    assert_eq!(f.integer("steps"), 5, "the step was not taken");
    assert_eq!(f.terminate(), Status::Ok);

    let f = Fmu::initialized("stop2", Some(1.0), &[]);
    assert_eq!(f.step(0.0, 0.5), Status::Ok);
    assert_eq!(
        f.step(0.5, 0.5 + 1e-12),
        Status::Ok,
        "within tolerance of the stop time"
    );
    assert_eq!(f.step(1.0 + 1e-12, 0.5), Status::Discard);
}

#[test]
fn setup_experiment_start_time_is_the_first_communication_point() {
    let f = Fmu::new("start");
    assert_eq!(f.setup(100.0, Some(101.0)), Status::Ok);
    f.enter();
    f.exit();
    assert_eq!(f.step(0.0, H), Status::Error);
    assert_eq!(f.step(100.0, H), Status::Ok);
    let f = Fmu::new("badsetup");
    assert_eq!(f.setup(1.0, Some(0.5)), Status::Error);
    f.env.expect(&["fmi2SetupExperiment", "stopTime 0.5"]);
    assert_eq!(f.setup(f64::NAN, None), Status::Error);
}

// ---- FMU state ------------------------------------------------------------------------------

fn trajectory(f: &Fmu, t0: f64, n: usize) -> Vec<Vec<u64>> {
    let mut t = t0;
    let mut rows = Vec::new();
    for i in 0..n {
        assert_eq!(f.set_real("u", (i as f64 * 0.37).sin()), Status::Ok);
        assert_eq!(f.step(t, H), Status::Ok);
        t += H;
        rows.push(f.outputs());
    }
    rows
}

#[test]
fn restored_state_continues_bitwise_identically() {
    let f = Fmu::initialized("save", None, &[("k", 0.7)]);
    assert_eq!(f.set_real("gain", 1.5), Status::Ok);
    trajectory(&f, 0.0, 50);
    let t = 50.0 * H; // not the accumulated time: restore must bring the FMU's own time back
    let mut state: Fmi2FmuState = std::ptr::null_mut();
    assert_eq!(unsafe { fmi2GetFMUstate(f.c, &mut state) }, Status::Ok);
    assert!(!state.is_null());
    let (_, saved_time) = f.last_successful_time();
    let first = trajectory(&f, saved_time, 50);
    assert_eq!(
        f.set_real("gain", 9.0),
        Status::Ok,
        "changed after the snapshot"
    );
    assert_eq!(unsafe { fmi2SetFMUstate(f.c, state) }, Status::Ok);
    assert_eq!(f.real("gain"), 1.5);
    assert_eq!(f.last_successful_time().1, saved_time);
    let second = trajectory(&f, saved_time, 50);
    assert_eq!(first, second);
    assert!((saved_time - t).abs() < 1e-12);

    // Reusing the same state object overwrites it.
    let before = state;
    assert_eq!(unsafe { fmi2GetFMUstate(f.c, &mut state) }, Status::Ok);
    assert_eq!(state, before);
    let now = f.last_successful_time().1;
    let third = trajectory(&f, now, 5);
    assert_eq!(unsafe { fmi2SetFMUstate(f.c, state) }, Status::Ok);
    assert_eq!(trajectory(&f, now, 5), third);

    // Restoring recovers from the Error state.
    assert_eq!(f.set_real("u", f64::NAN), Status::Ok);
    assert_eq!(f.step(f.last_successful_time().1, H), Status::Error);
    assert_eq!(unsafe { fmi2SetFMUstate(f.c, state) }, Status::Ok);
    assert_eq!(trajectory(&f, now, 5), third);

    assert_eq!(unsafe { fmi2FreeFMUstate(f.c, &mut state) }, Status::Ok);
    assert!(state.is_null());
}

#[test]
fn serialized_state_round_trips_and_corrupt_blobs_are_refused() {
    let a = Fmu::initialized("ser-a", Some(5.0), &[("k", 1.3), ("x0", -2.0)]);
    a.set_integer("panic_at_step", 1000);
    trajectory(&a, 0.0, 30);
    let mut state: Fmi2FmuState = std::ptr::null_mut();
    assert_eq!(unsafe { fmi2GetFMUstate(a.c, &mut state) }, Status::Ok);
    let mut size = 0usize;
    assert_eq!(
        unsafe { fmi2SerializedFMUstateSize(a.c, state, &mut size) },
        Status::Ok
    );
    let mut blob = vec![0u8; size];
    // Too small a buffer is refused.
    assert_eq!(
        unsafe { fmi2SerializeFMUstate(a.c, state, blob.as_mut_ptr().cast(), size - 1) },
        Status::Error
    );
    a.env.expect(&["fmi2SerializeFMUstate", "too small"]);
    assert_eq!(
        unsafe { fmi2SerializeFMUstate(a.c, state, blob.as_mut_ptr().cast(), size) },
        Status::Ok
    );
    assert_eq!(&blob[..8], b"FMI2RSST");
    let t = a.last_successful_time().1;
    let expected = trajectory(&a, t, 40);

    // Another instance, in another state, takes the blob and continues identically.
    let b = Fmu::new("ser-b");
    let mut bstate: Fmi2FmuState = std::ptr::null_mut();
    assert_eq!(
        unsafe { fmi2DeSerializeFMUstate(b.c, blob.as_ptr().cast(), size, &mut bstate) },
        Status::Ok
    );
    assert_eq!(unsafe { fmi2SetFMUstate(b.c, bstate) }, Status::Ok);
    assert_eq!(b.real("k"), 1.3);
    assert_eq!(trajectory(&b, t, 40), expected);
    // The restored stop time holds too.
    let (_, now) = b.last_successful_time();
    assert!(now < 5.0);

    let refuse = |bytes: &[u8], needle: &str| {
        let mut s: Fmi2FmuState = std::ptr::null_mut();
        let st =
            unsafe { fmi2DeSerializeFMUstate(b.c, bytes.as_ptr().cast(), bytes.len(), &mut s) };
        assert_eq!(st, Status::Error, "{needle}");
        assert!(s.is_null());
        b.env.expect(&["fmi2DeSerializeFMUstate", needle]);
    };
    let mut corrupt = blob.clone();
    let n = corrupt.len();
    corrupt[n - 20] ^= 1;
    refuse(&corrupt, "checksum");
    refuse(&blob[..n - 3], "wrong size");
    refuse(&blob[..6], "shorter than");
    let mut magic = blob.clone();
    magic[1] = b'#';
    refuse(&magic, "magic");
    let mut version = blob.clone();
    version[8] = 9;
    refuse(&version, "format version 9");
    let mut other = blob.clone();
    other[16] = if other[16] == b'0' { b'1' } else { b'0' }; // a GUID digit
    refuse(&other, "GUID");

    unsafe {
        assert_eq!(fmi2FreeFMUstate(a.c, &mut state), Status::Ok);
        assert_eq!(fmi2FreeFMUstate(b.c, &mut bstate), Status::Ok);
    }
}

// ---- reset ----------------------------------------------------------------------------------

#[test]
fn reset_returns_to_the_start_values() {
    let fresh = Fmu::initialized("fresh", None, &[]);
    let reference = trajectory(&fresh, 0.0, 20);

    let f = Fmu::new("reset");
    f.setup(3.0, Some(4.0));
    f.set_real("k", 5.0);
    f.set_string("label", "changed");
    f.set_integer("method", model::METHOD_EULER);
    f.set_boolean_raw("request_discard", 1);
    f.enter();
    f.exit();
    assert_eq!(f.step(3.0, H), Status::Discard);
    assert_eq!(f.reset(), Status::Ok);
    assert_eq!(
        f.get_real("k").0,
        Status::Error,
        "Instantiated again: no get"
    );
    f.enter();
    assert_eq!(f.real("k"), 1.0);
    assert_eq!(f.real("gain"), 2.0);
    assert_eq!(f.string("label"), "dahlquist");
    assert_eq!(f.integer("method"), model::METHOD_EXACT);
    assert_eq!(f.boolean("request_discard"), FMI2_FALSE);
    f.exit();
    assert_eq!(f.terminated(), (Status::Ok, FMI2_FALSE));
    assert_eq!(f.last_successful_time(), (Status::Ok, 0.0));
    assert_eq!(
        trajectory(&f, 0.0, 20),
        reference,
        "time 0 and no stop time again"
    );
}

// ---- instances and threads ------------------------------------------------------------------

#[test]
fn instances_on_threads_are_independent() {
    let solo = |k: f64| {
        let f = Fmu::initialized("solo", None, &[("k", k)]);
        trajectory(&f, 0.0, 300)
    };
    let expected = [solo(0.5), solo(3.0)];
    assert_ne!(expected[0], expected[1]);
    let handles: Vec<_> = [0.5, 3.0]
        .into_iter()
        .enumerate()
        .map(|(i, k)| {
            std::thread::spawn(move || {
                let f = Fmu::initialized(&format!("thread{i}"), None, &[("k", k)]);
                f.set_debug_logging(true, &[]);
                let rows = trajectory(&f, 0.0, 300);
                let names: Vec<String> = f
                    .env
                    .records
                    .lock()
                    .unwrap()
                    .iter()
                    .map(|r| r.instance.clone())
                    .collect();
                (rows, names)
            })
        })
        .collect();
    for (i, h) in handles.into_iter().enumerate() {
        let (rows, names) = h.join().unwrap();
        assert_eq!(rows, expected[i]);
        assert!(!names.is_empty());
        assert!(
            names.iter().all(|n| *n == format!("thread{i}")),
            "{names:?}"
        );
    }
}

#[test]
fn many_instantiate_free_cycles() {
    let g = guid();
    let env = Env::default();
    let cb = callbacks(&env);
    for _ in 0..2000 {
        let c = unsafe {
            fmi2Instantiate(
                c"cycle".as_ptr(),
                FMI2_CO_SIMULATION,
                g.as_ptr(),
                std::ptr::null(),
                &cb,
                0,
                0,
            )
        };
        assert!(!c.is_null());
        unsafe {
            assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
            assert_eq!(fmi2ExitInitializationMode(c), Status::Ok);
            assert_eq!(fmi2DoStep(c, 0.0, H, 0), Status::Ok);
            let mut s: Fmi2FmuState = std::ptr::null_mut();
            assert_eq!(fmi2GetFMUstate(c, &mut s), Status::Ok);
            assert_eq!(fmi2FreeFMUstate(c, &mut s), Status::Ok);
            fmi2FreeInstance(c);
        }
    }
    // Only the NULL-resource warnings were logged.
    assert_eq!(env.count_status(Status::Warning), 2000);
    assert_eq!(env.count_status(Status::Error), 0);
}

// ---- panics ---------------------------------------------------------------------------------

#[test]
fn a_panic_in_the_model_is_fatal_for_the_instance_only() {
    let f = Fmu::initialized("panic", None, &[]);
    let other = Fmu::initialized("bystander", None, &[]);
    assert_eq!(f.set_integer("panic_at_step", 3), Status::Ok);
    let t = run(&f, 0.0, 3);
    assert_eq!(f.step(t, H), Status::Fatal);
    let r = f
        .env
        .expect(&["fmi2DoStep", "internal error: test panic at step 3"]);
    assert_eq!(r.status, Status::Fatal as c_int);
    assert_eq!(f.step(t, H), Status::Error);
    f.env.expect(&["illegal call sequence", "state Fatal"]);
    assert_eq!(f.get_real("x").0, Status::Error);
    assert_eq!(f.reset(), Status::Error);
    let mut s: Fmi2FmuState = std::ptr::null_mut();
    assert_eq!(unsafe { fmi2GetFMUstate(f.c, &mut s) }, Status::Error);
    // The other instance is untouched.
    run(&other, 0.0, 10);
    drop(f); // fmi2FreeInstance is accepted in Fatal
}

// ---- logging and unsupported functions ------------------------------------------------------

#[test]
fn debug_logging_follows_the_declared_categories() {
    let f = Fmu::initialized("log", None, &[]);
    f.env.clear();
    run(&f, 0.0, 1);
    assert!(
        f.env.messages().is_empty(),
        "logging off: {:?}",
        f.env.messages()
    );
    assert_eq!(f.set_debug_logging(true, &["logFmiCalls"]), Status::Ok);
    run(&f, H, 1);
    let r = f
        .env
        .expect(&["fmi2DoStep(currentCommunicationPoint = 0.01"]);
    assert_eq!(
        (r.status, r.category.as_str()),
        (Status::Ok as c_int, "logFmiCalls")
    );
    assert_eq!(r.instance, "log");

    assert_eq!(f.set_debug_logging(true, &["logNope"]), Status::Error);
    let r = f.env.expect(&[
        "unknown log category 'logNope'",
        "logStatusError",
        "logModel",
    ]);
    assert_eq!(r.category, "logStatusError");

    f.set_debug_logging(false, &[]);
    f.env.clear();
    run(&f, 2.0 * H, 1);
    assert!(f.env.messages().is_empty());

    // loggingOn at instantiation enables every category, the model's own included.
    let (c, env) = Fmu::try_new(Some("on"), FMI2_CO_SIMULATION, Some(&guid()), None, true);
    assert!(!c.is_null());
    let on = Fmu { c, env };
    on.env.expect(&["creating Dahlquist"]);
    on.env.expect(&["fmi2Instantiate(instanceName = 'on'"]);
    on.enter();
    on.exit();
    on.env.expect(&["initialized"]);
    assert_eq!(
        on.set_debug_logging(false, &["logModel", "logFmiCalls", "logAll"]),
        Status::Ok
    );
    on.env.clear();
    run(&on, 0.0, 1);
    assert!(on.env.messages().is_empty(), "{:?}", on.env.messages());
}

#[test]
fn unsupported_functions_return_error_and_say_why() {
    let f = Fmu::initialized("unsupported", None, &[]);
    let r = [0u32];
    let o = [1];
    let mut v = [0.0];
    unsafe {
        assert_eq!(
            fmi2GetDirectionalDerivative(
                f.c,
                r.as_ptr(),
                1,
                r.as_ptr(),
                1,
                v.as_ptr(),
                v.as_mut_ptr()
            ),
            Status::Error
        );
        f.env
            .expect(&["fmi2GetDirectionalDerivative", "not supported"]);
        assert_eq!(
            fmi2SetRealInputDerivatives(f.c, r.as_ptr(), 1, o.as_ptr(), v.as_ptr()),
            Status::Error
        );
        f.env
            .expect(&["fmi2SetRealInputDerivatives", "not supported"]);
        assert_eq!(
            fmi2GetRealOutputDerivatives(f.c, r.as_ptr(), 1, o.as_ptr(), v.as_mut_ptr()),
            Status::Error
        );
        f.env
            .expect(&["fmi2GetRealOutputDerivatives", "not supported"]);
        assert_eq!(fmi2CancelStep(f.c), Status::Error);
        f.env.expect(&["fmi2CancelStep", "illegal call sequence"]);
        let mut st = Status::Ok;
        assert_eq!(
            fmi2GetStatus(f.c, FMI2_DO_STEP_STATUS, &mut st),
            Status::Error
        );
        f.env.expect(&[
            "fmi2GetStatus",
            "fmi2DoStepStatus",
            "never returns fmi2Pending",
        ]);
        let mut i = 0;
        assert_eq!(
            fmi2GetIntegerStatus(f.c, FMI2_LAST_SUCCESSFUL_TIME, &mut i),
            Status::Error
        );
        let mut s: *const c_char = std::ptr::null();
        assert_eq!(
            fmi2GetStringStatus(f.c, FMI2_PENDING_STATUS, &mut s),
            Status::Error
        );
        let mut x = 0.0;
        assert_eq!(
            fmi2GetRealStatus(f.c, FMI2_TERMINATED, &mut x),
            Status::Error
        );
        let mut b = 0;
        assert_eq!(fmi2GetBooleanStatus(f.c, 42, &mut b), Status::Error);
        f.env.expect(&["invalid status kind 42"]);
    }
    // None of these changed the state.
    run(&f, 0.0, 1);
}

#[test]
fn the_logger_always_gets_the_percent_s_format() {
    // Every Fmu checks this on drop; here with messages full of format directives.
    let f = Fmu::new("%s%n%d");
    assert_eq!(f.set_string("label", "%n%n%s!"), Status::Error);
    let r = f.env.expect(&["%n%n%s!"]);
    assert_eq!(r.instance, "%s%n%d");
    let name = CString::new("x").unwrap();
    drop(name);
}

/// FNV-1a 64, the checksum that ends a serialized FMU state (docs/fmi.md §11).
fn fnv1a_64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[test]
fn a_non_finite_parameter_is_refused_by_the_setter_and_on_restore() {
    // `gain` has no declared range and a setter that takes anything: the layer refuses NaN and
    // the infinities itself, before fmi2ExitInitializationMode can meet them.
    let f = Fmu::new("nan-param");
    assert_eq!(f.setup(0.0, None), Status::Ok);
    assert_eq!(f.enter(), Status::Ok);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(f.set_real("gain", bad), Status::Error, "{bad}");
        f.env.expect(&[
            "fmi2SetReal",
            "'gain'",
            "refused",
            "a parameter must be finite",
        ]);
        assert_eq!(f.real("gain"), 2.0, "the refused value was not applied");
    }
    assert_eq!(f.exit(), Status::Ok);

    // A forged state (valid checksum) with gain = NaN is refused on restore, as the setter
    // refuses it, and the instance is unchanged.
    assert_eq!(f.set_real("gain", 1.25), Status::Ok);
    let mut state: Fmi2FmuState = std::ptr::null_mut();
    assert_eq!(unsafe { fmi2GetFMUstate(f.c, &mut state) }, Status::Ok);
    let mut size = 0usize;
    assert_eq!(
        unsafe { fmi2SerializedFMUstateSize(f.c, state, &mut size) },
        Status::Ok
    );
    let mut blob = vec![0u8; size];
    assert_eq!(
        unsafe { fmi2SerializeFMUstate(f.c, state, blob.as_mut_ptr().cast(), size) },
        Status::Ok
    );
    let (from, to) = (1.25f64.to_le_bytes(), f64::NAN.to_le_bytes());
    let body = &mut blob[..size - 8];
    let at = body
        .windows(8)
        .position(|w| w == from)
        .expect("gain in the blob");
    body[at..at + 8].copy_from_slice(&to);
    let sum = fnv1a_64(&blob[..size - 8]);
    blob[size - 8..].copy_from_slice(&sum.to_le_bytes());
    let mut forged: Fmi2FmuState = std::ptr::null_mut();
    assert_eq!(
        unsafe { fmi2DeSerializeFMUstate(f.c, blob.as_ptr().cast(), size, &mut forged) },
        Status::Ok,
        "the blob is well formed: {:?}",
        f.env.messages()
    );
    assert_eq!(f.set_real("gain", 3.0), Status::Ok);
    assert_eq!(unsafe { fmi2SetFMUstate(f.c, forged) }, Status::Error);
    f.env.expect(&[
        "fmi2SetFMUstate",
        "'gain'",
        "a parameter must be finite",
        "the instance is unchanged",
    ]);
    assert_eq!(f.real("gain"), 3.0);
    for mut s in [state, forged] {
        assert_eq!(unsafe { fmi2FreeFMUstate(f.c, &mut s) }, Status::Ok);
    }
}
