//! to_xml -> from_xml round trips, XML form details, and the accessors.

mod common;

use common::{NASTY, full, idx, real_mut};
use model_description::*;

#[test]
fn full_description_is_valid() {
    let problems = full().check();
    assert!(problems.is_empty(), "{problems:#?}");
}

#[test]
fn full_description_round_trips_exactly() {
    let md = full();
    let xml = md.to_xml();
    let back = ModelDescription::from_xml(&xml).unwrap_or_else(|e| panic!("{e}\n{xml}"));
    assert_eq!(back, md);
    // Writing again gives the same text: the writer is deterministic and loses nothing.
    assert_eq!(back.to_xml(), xml);
    assert!(back.check().is_empty());
}

#[test]
fn floats_round_trip_bitwise() {
    let values = [
        0.0,
        -0.0,
        0.1 + 0.2,
        1.0 / 3.0,
        -2.5e-7,
        1e-5,
        f64::from_bits(1e16f64.to_bits() - 1),
        1e16,
        1e300,
        5e-324,
        f64::MIN_POSITIVE,
        f64::MAX,
        f64::MIN,
        f64::EPSILON,
        123456789.12345679,
        -9.81,
    ];
    for x in values {
        let mut md = full();
        real_mut(&mut md, idx::P_THIRD).start = Some(x);
        let xml = md.to_xml();
        let back = ModelDescription::from_xml(&xml).unwrap();
        let got = back
            .variable("p_third")
            .unwrap()
            .real_attrs()
            .unwrap()
            .start;
        assert_eq!(
            got.map(f64::to_bits),
            Some(x.to_bits()),
            "{x:e} came back as {got:?}"
        );
    }
}

#[test]
fn large_and_small_floats_use_exponent_form() {
    let xml = full().to_xml();
    assert!(xml.contains("start=\"1e300\""), "{xml}");
    assert!(xml.contains("start=\"5e-324\""), "{xml}");
    assert!(xml.contains("start=\"0.30000000000000004\""), "{xml}");
    assert!(xml.contains("start=\"-0\""), "{xml}");
    assert!(!xml.to_lowercase().contains("inf"), "{xml}");
}

#[test]
fn non_finite_floats_are_written_as_xs_double_and_refused_by_check() {
    let mut md = full();
    real_mut(&mut md, idx::P_THIRD).start = Some(f64::INFINITY);
    real_mut(&mut md, idx::MASS).max = Some(f64::NAN);
    real_mut(&mut md, idx::TINY).start = Some(f64::NEG_INFINITY);
    let xml = md.to_xml();
    assert!(xml.contains("start=\"INF\""));
    assert!(xml.contains("max=\"NaN\""));
    assert!(xml.contains("start=\"-INF\""));
    let back = ModelDescription::from_xml(&xml).unwrap();
    let r = |n: &str| back.variable(n).unwrap().real_attrs().unwrap().clone();
    assert_eq!(r("p_third").start, Some(f64::INFINITY));
    assert!(r("mass").max.unwrap().is_nan());
    assert_eq!(r("tiny").start, Some(f64::NEG_INFINITY));
    let problems: Vec<String> = back.check().iter().map(|p| p.to_string()).collect();
    for needle in [
        "ScalarVariable 'p_third': start=inf is not finite",
        "ScalarVariable 'mass': max=NaN is not finite",
        "ScalarVariable 'tiny': start=-inf is not finite",
    ] {
        assert!(
            problems.iter().any(|p| p == needle),
            "{needle} not in {problems:#?}"
        );
    }
}

#[test]
fn special_characters_survive_in_every_text_attribute() {
    let md = ModelDescription::from_xml(&full().to_xml()).unwrap();
    assert_eq!(md.description.as_deref(), Some(NASTY));
    assert_eq!(md.model_name, "Full & <Featured>");
    assert_eq!(md.log_categories[2].description.as_deref(), Some(NASTY));
    assert_eq!(md.type_definitions[4].description.as_deref(), Some(NASTY));
    assert_eq!(
        md.variable("u_thrust").unwrap().description.as_deref(),
        Some(NASTY)
    );
    assert_eq!(
        md.variable("label").unwrap().kind,
        VariableKind::String {
            start: Some(NASTY.to_string())
        }
    );
}

#[test]
fn xml_has_the_xsd_element_order_and_spelling() {
    let xml = full().to_xml();
    assert!(xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription "));
    let order = [
        "<ModelExchange ",
        "<CoSimulation ",
        "<UnitDefinitions>",
        "<TypeDefinitions>",
        "<LogCategories>",
        "<DefaultExperiment ",
        "<ModelVariables>",
        "<ModelStructure>",
        "<Outputs>",
        "<Derivatives>",
        "<InitialUnknowns>",
        "</fmiModelDescription>",
    ];
    let positions: Vec<usize> = order
        .iter()
        .map(|t| {
            xml.find(t)
                .unwrap_or_else(|| panic!("{t} missing in\n{xml}"))
        })
        .collect();
    assert!(
        positions.windows(2).all(|w| w[0] < w[1]),
        "{positions:?}\n{xml}"
    );
    // Within BaseUnit and the CoSimulation flags, the XSD's capitalisation and spelling.
    for s in [
        "canRunAsynchronuously=\"false\"",
        "canGetAndSetFMUstate=\"true\"",
        "canSerializeFMUstate=\"true\"",
        "canHandleVariableCommunicationStepSize=\"true\"",
        "<BaseUnit kg=\"1\" m=\"2\" s=\"-3\" A=\"-1\" K=\"4\" mol=\"-5\" cd=\"6\" rad=\"-7\" factor=\"0.001\" offset=\"-0.5\"/>",
        "<DisplayUnit name=\"degC\" offset=\"-273.15\"/>",
        "dependencies=\"2 12\" dependenciesKind=\"dependent discrete\"",
        "<Unknown index=\"10\" dependencies=\"\"/>",
        "<Boolean start=\"true\"/>",
        "<Unit name=\"1\"/>",
        "&amp; b &lt; c &gt; &quot;d&quot; 'e'&#10;&#9;second line&#13;",
    ] {
        assert!(xml.contains(s), "{s} missing in\n{xml}");
    }
}

#[test]
fn empty_optional_sections_are_omitted_and_read_back_empty() {
    let md = ModelDescription {
        model_name: "Tiny".into(),
        guid: "{0}".into(),
        co_simulation: Some(CoSimulation::new("tiny")),
        model_variables: vec![ScalarVariable::real(
            "y",
            0,
            Causality::Output,
            Variability::Continuous,
            None,
            None,
        )],
        model_structure: ModelStructure {
            outputs: vec![Unknown::new(1)],
            derivatives: vec![],
            initial_unknowns: vec![Unknown::new(1)],
        },
        ..Default::default()
    };
    let xml = md.to_xml();
    for absent in [
        "UnitDefinitions",
        "TypeDefinitions",
        "LogCategories",
        "DefaultExperiment",
        "Derivatives",
        "ModelExchange",
    ] {
        assert!(!xml.contains(absent), "{absent} in\n{xml}");
    }
    let back = ModelDescription::from_xml(&xml).unwrap();
    assert_eq!(back, md);
    assert!(back.check().is_empty(), "{:#?}", back.check());
}

#[test]
fn accessors() {
    let md = full();
    assert_eq!(md.variable("mass").unwrap().value_reference, 7);
    assert!(md.variable("nope").is_none());
    // Enumerations share the Integer value-reference space.
    assert_eq!(
        md.variable_by_vr(VarType::Integer, 12).unwrap().name,
        "mode"
    );
    assert_eq!(
        md.variable_by_vr(VarType::Integer, 10).unwrap().name,
        "n_steps"
    );
    assert_eq!(md.variable_by_vr(VarType::Real, 0).unwrap().name, "time");
    assert_eq!(
        md.variable_by_vr(VarType::Boolean, 0).unwrap().name,
        "enabled"
    );
    assert_eq!(md.variable_by_vr(VarType::String, 0).unwrap().name, "label");
    assert!(md.variable_by_vr(VarType::String, 1).is_none());
    assert!(md.variable_by_vr(VarType::Real, 12).is_none());
    let outputs: Vec<&str> = md.outputs().map(|v| v.name.as_str()).collect();
    assert_eq!(
        outputs,
        [
            "body.phi",
            "rotor[1].speed",
            "n_steps",
            "flag_out",
            "mode_out"
        ]
    );
    assert_eq!(md.index_of("der(x)"), Some(idx::DER_X));
    assert_eq!(md.variable_at(idx::DER_X).unwrap().name, "der(x)");
    assert!(md.variable_at(0).is_none());
    assert_eq!(md.unit_of(md.variable("body.phi").unwrap()), Some("rad"));
    assert_eq!(md.unit_of(md.variable("mass").unwrap()), Some("kg"));
    assert_eq!(md.unit_of(md.variable("label").unwrap()), None);
    assert_eq!(md.unit("K").unwrap().display_units[0].name, "degC");
    assert!(md.simple_type("Mode").is_some());
}

#[test]
fn effective_initial_follows_the_fmi_table() {
    use Causality as C;
    use Initial as I;
    use Variability as V;
    let cases = [
        (C::Parameter, V::Fixed, Some(I::Exact)),
        (C::Parameter, V::Tunable, Some(I::Exact)),
        (C::CalculatedParameter, V::Fixed, Some(I::Calculated)),
        (C::Local, V::Tunable, Some(I::Calculated)),
        (C::Local, V::Constant, Some(I::Exact)),
        (C::Output, V::Constant, Some(I::Exact)),
        (C::Output, V::Discrete, Some(I::Calculated)),
        (C::Output, V::Continuous, Some(I::Calculated)),
        (C::Local, V::Continuous, Some(I::Calculated)),
        (C::Input, V::Continuous, None),
        (C::Independent, V::Continuous, None),
    ];
    for (c, v, expected) in cases {
        let var = ScalarVariable::real("v", 0, c, v, None, None);
        assert_eq!(var.effective_initial(), expected, "{c} {v}");
        assert_eq!(default_initial(c, v), expected, "{c} {v}");
    }
    // An explicit attribute wins; an absent variability means continuous.
    let var = ScalarVariable::new("v", 0, C::Output, VariableKind::Real(RealAttrs::default()))
        .with_initial(I::Exact);
    assert_eq!(var.effective_variability(), V::Continuous);
    assert_eq!(var.effective_initial(), Some(I::Exact));
}

#[test]
fn derived_model_structure_is_what_check_expects() {
    let mut md = full();
    // Without continuous states, derived_model_structure is the complete required structure.
    md.model_structure.derivatives.clear();
    real_mut(&mut md, idx::DER_X).derivative = None;
    md.model_structure = md.derived_model_structure();
    assert!(md.check().is_empty(), "{:#?}", md.check());
    let outputs: Vec<u32> = md.model_structure.outputs.iter().map(|u| u.index).collect();
    assert_eq!(
        outputs,
        [
            idx::PHI,
            idx::SPEED,
            idx::N_STEPS,
            idx::FLAG_OUT,
            idx::MODE_OUT
        ]
    );
    let initial: Vec<u32> = md
        .model_structure
        .initial_unknowns
        .iter()
        .map(|u| u.index)
        .collect();
    assert_eq!(
        initial,
        [
            idx::PHI,
            idx::SPEED,
            idx::K_CALC,
            idx::N_STEPS,
            idx::MODE_OUT
        ]
    );
}

#[test]
fn error_and_problem_messages_display() {
    let e = Error::Missing {
        element: "ScalarVariable 'x'".into(),
        attribute: "valueReference".into(),
    };
    assert_eq!(
        e.to_string(),
        "ScalarVariable 'x': missing required attribute 'valueReference'"
    );
    let e = Error::Invalid {
        element: "ScalarVariable 'x'".into(),
        attribute: "causality".into(),
        value: "sideways".into(),
        why: "expected one of input, output".into(),
    };
    assert_eq!(
        e.to_string(),
        "ScalarVariable 'x': attribute 'causality' has invalid value 'sideways': expected one of input, output"
    );
    assert_eq!(Problem::new("p").to_string(), "p");
}
