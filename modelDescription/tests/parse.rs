//! Reading real-world descriptions: exact fields, tolerance of vendor additions, and errors that
//! name the element and attribute at fault.

use model_description::*;

const BOUNCING_BALL: &str = include_str!("data/BouncingBall.xml");

fn real(
    name: &str,
    vr: u32,
    c: Causality,
    v: Variability,
    i: Option<Initial>,
    d: &str,
    a: RealAttrs,
) -> ScalarVariable {
    ScalarVariable {
        name: name.into(),
        value_reference: vr,
        description: Some(d.into()),
        causality: c,
        variability: Some(v),
        initial: i,
        can_handle_multiple_set_per_time_instant: None,
        kind: VariableKind::Real(a),
    }
}

fn typed(t: &str) -> RealAttrs {
    RealAttrs {
        declared_type: Some(t.into()),
        ..Default::default()
    }
}

fn real_type(name: &str, quantity: &str, unit: &str) -> SimpleType {
    SimpleType {
        name: name.into(),
        description: None,
        kind: SimpleTypeKind::Real {
            quantity: Some(quantity.into()),
            unit: Some(unit.into()),
            display_unit: None,
            relative_quantity: false,
            min: None,
            max: None,
            nominal: None,
            unbounded: false,
        },
    }
}

fn base(m: i32, s: i32) -> Option<BaseUnit> {
    Some(BaseUnit {
        m,
        s,
        ..Default::default()
    })
}

fn unknown(index: u32, deps: Option<&[u32]>, kinds: Option<&[&str]>) -> Unknown {
    Unknown {
        index,
        dependencies: deps.map(<[u32]>::to_vec),
        dependencies_kind: kinds.map(|k| k.iter().map(|s| s.to_string()).collect()),
    }
}

#[test]
fn bouncing_ball_parses_to_exact_fields() {
    use Causality as C;
    use Variability as V;
    let md = ModelDescription::from_xml(BOUNCING_BALL).unwrap();
    let expected = ModelDescription {
        fmi_version: "2.0".into(),
        model_name: "BouncingBall".into(),
        guid: "{1AE5E10D-9521-4DE3-80B9-D0EAAA7D5AF1}".into(),
        description: Some(
            "This model calculates the trajectory, over time, of a ball dropped from a height of 1 m.".into(),
        ),
        author: Some("Modelica Association & friends".into()),
        version: Some("0.0.14".into()),
        copyright: Some("Copyright (c) 2023".into()),
        license: Some("BSD-2-Clause".into()),
        generation_tool: Some("Reference FMUs (v0.0.14)".into()),
        generation_date_and_time: Some("2023-06-21T09:41:30+02:00".into()),
        variable_naming_convention: Some("structured".into()),
        number_of_event_indicators: Some(1),
        co_simulation: Some(CoSimulation {
            model_identifier: "BouncingBall".into(),
            can_handle_variable_communication_step_size: true,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            ..Default::default()
        }),
        model_exchange: Some(ModelExchange {
            model_identifier: "BouncingBall".into(),
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            ..Default::default()
        }),
        unit_definitions: vec![
            Unit {
                name: "m".into(),
                base_unit: base(1, 0),
                display_units: vec![DisplayUnit::new("cm", 100.0, 0.0)],
            },
            Unit {
                name: "m/s".into(),
                base_unit: base(1, -1),
                display_units: vec![],
            },
            Unit {
                name: "m/s2".into(),
                base_unit: base(1, -2),
                display_units: vec![],
            },
            Unit {
                name: "s".into(),
                base_unit: base(0, 1),
                display_units: vec![],
            },
        ],
        type_definitions: vec![
            real_type("Position", "Position", "m"),
            real_type("Velocity", "Velocity", "m/s"),
            real_type("Acceleration", "Acceleration", "m/s2"),
        ],
        log_categories: vec![
            LogCategory::new("logEvents", Some("Log events")),
            LogCategory::new("logStatusError", Some("Log error messages")),
        ],
        default_experiment: Some(DefaultExperiment {
            start_time: Some(0.0),
            stop_time: Some(3.0),
            tolerance: None,
            step_size: Some(0.01),
        }),
        model_variables: vec![
            real(
                "time",
                0,
                C::Independent,
                V::Continuous,
                None,
                "Simulation time",
                RealAttrs {
                    unit: Some("s".into()),
                    ..Default::default()
                },
            ),
            real(
                "h",
                1,
                C::Output,
                V::Continuous,
                Some(Initial::Exact),
                "Position of the ball",
                RealAttrs {
                    start: Some(1.0),
                    display_unit: Some("cm".into()),
                    ..typed("Position")
                },
            ),
            real(
                "der(h)",
                2,
                C::Local,
                V::Continuous,
                Some(Initial::Calculated),
                "Derivative of h",
                RealAttrs {
                    derivative: Some(2),
                    ..typed("Velocity")
                },
            ),
            real(
                "v",
                3,
                C::Output,
                V::Continuous,
                Some(Initial::Exact),
                "Velocity of the ball",
                RealAttrs {
                    start: Some(0.0),
                    reinit: true,
                    ..typed("Velocity")
                },
            ),
            real(
                "der(v)",
                4,
                C::Local,
                V::Continuous,
                Some(Initial::Calculated),
                "Derivative of v",
                RealAttrs {
                    derivative: Some(4),
                    ..typed("Acceleration")
                },
            ),
            real(
                "g",
                5,
                C::Parameter,
                V::Fixed,
                Some(Initial::Exact),
                "Gravity acting on the ball",
                RealAttrs {
                    start: Some(-9.81),
                    ..typed("Acceleration")
                },
            ),
            real(
                "e",
                6,
                C::Parameter,
                V::Tunable,
                Some(Initial::Exact),
                "Coefficient of restitution",
                RealAttrs {
                    start: Some(0.7),
                    min: Some(0.5),
                    max: Some(1.0),
                    ..Default::default()
                },
            ),
            real(
                "v_min",
                7,
                C::Local,
                V::Constant,
                None,
                "Velocity below which the ball stops bouncing",
                RealAttrs {
                    start: Some(0.1),
                    ..typed("Velocity")
                },
            ),
            ScalarVariable {
                name: "bounces".into(),
                value_reference: 8,
                description: None,
                causality: C::Output,
                variability: Some(V::Discrete),
                initial: None,
                can_handle_multiple_set_per_time_instant: Some(false),
                kind: VariableKind::Integer(IntegerAttrs::default()),
            },
        ],
        model_structure: ModelStructure {
            outputs: vec![
                unknown(2, None, None),
                unknown(4, Some(&[]), None),
                unknown(9, Some(&[2, 4]), Some(&["dependent", "dependent"])),
            ],
            derivatives: vec![
                unknown(3, Some(&[4]), Some(&["dependent"])),
                unknown(5, None, None),
            ],
            initial_unknowns: vec![unknown(3, None, None), unknown(5, None, None), unknown(9, None, None)],
        },
    };
    assert_eq!(md, expected);
}

#[test]
fn bouncing_ball_is_valid_and_round_trips() {
    let md = ModelDescription::from_xml(BOUNCING_BALL).unwrap();
    let problems = md.check();
    assert!(problems.is_empty(), "{problems:#?}");
    assert_eq!(ModelDescription::from_xml(&md.to_xml()).unwrap(), md);
    assert_eq!(md.unit_of(md.variable("der(v)").unwrap()), Some("m/s2"));
}

#[test]
fn minimal_dahlquist_with_defaults() {
    // Reference FMU "Dahlquist" (CS part), with every optional attribute left out.
    let xml = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Dahlquist" guid="{221063D2-EF4A-45FE-B954-B5BFEEA9A59B}">
  <CoSimulation modelIdentifier="Dahlquist"/>
  <ModelVariables>
    <ScalarVariable name="time" valueReference="0" causality="independent"><Real/></ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="2"><Real derivative="2"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="3" causality="parameter" variability="fixed"><Real start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2"/></Outputs>
    <Derivatives><Unknown index="3"/></Derivatives>
    <InitialUnknowns><Unknown index="3"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>"#;
    let md = ModelDescription::from_xml(xml).unwrap();
    assert_eq!(md.co_simulation, Some(CoSimulation::new("Dahlquist")));
    assert_eq!(md.description, None);
    assert_eq!(md.default_experiment, None);
    assert!(
        md.unit_definitions.is_empty()
            && md.type_definitions.is_empty()
            && md.log_categories.is_empty()
    );
    let der = md.variable("der(x)").unwrap();
    assert_eq!(der.causality, Causality::Local);
    assert_eq!(der.variability, None);
    assert_eq!(der.effective_variability(), Variability::Continuous);
    assert_eq!(der.initial, None);
    assert_eq!(der.effective_initial(), Some(Initial::Calculated));
    assert_eq!(
        md.variable("k").unwrap().effective_initial(),
        Some(Initial::Exact)
    );
    assert!(md.check().is_empty(), "{:#?}", md.check());
}

fn minimal_with_variable(var: &str) -> String {
    format!(
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g">
  <CoSimulation modelIdentifier="m"/>
  <TypeDefinitions><SimpleType name="E"><Enumeration><Item name="a" value="1"/></Enumeration></SimpleType></TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="ok" valueReference="0"><Real/></ScalarVariable>
    {var}
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>"#
    )
}

fn err(xml: &str) -> String {
    match ModelDescription::from_xml(xml) {
        Ok(md) => panic!("parsed: {md:#?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn missing_value_reference_is_reported_by_name() {
    let xml = minimal_with_variable(
        r#"<ScalarVariable name="x" causality="output"><Real/></ScalarVariable>"#,
    );
    let e = ModelDescription::from_xml(&xml).unwrap_err();
    assert_eq!(
        e,
        Error::Missing {
            element: "ScalarVariable 'x'".into(),
            attribute: "valueReference".into()
        }
    );
    assert_eq!(
        e.to_string(),
        "ScalarVariable 'x': missing required attribute 'valueReference'"
    );
}

#[test]
fn missing_variable_name_is_reported_with_its_position() {
    let xml =
        minimal_with_variable(r#"<ScalarVariable valueReference="3"><Real/></ScalarVariable>"#);
    assert_eq!(
        err(&xml),
        "ScalarVariable #2: missing required attribute 'name'"
    );
}

#[test]
fn missing_enumeration_declared_type_is_reported() {
    let xml = minimal_with_variable(
        r#"<ScalarVariable name="mode" valueReference="1" variability="discrete"><Enumeration start="1"/></ScalarVariable>"#,
    );
    assert_eq!(
        err(&xml),
        "ScalarVariable 'mode' Enumeration: missing required attribute 'declaredType'"
    );
}

#[test]
fn missing_root_attributes_are_reported() {
    for (attr, xml) in [
        (
            "guid",
            r#"<fmiModelDescription fmiVersion="2.0" modelName="M"><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
        ),
        (
            "modelName",
            r#"<fmiModelDescription fmiVersion="2.0" guid="g"><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
        ),
        (
            "fmiVersion",
            r#"<fmiModelDescription modelName="M" guid="g"><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
        ),
    ] {
        assert_eq!(
            err(xml),
            format!("fmiModelDescription: missing required attribute '{attr}'")
        );
    }
}

#[test]
fn other_missing_required_attributes_are_reported() {
    let cases = [
        (
            r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g"><CoSimulation canGetAndSetFMUstate="true"/><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
            "CoSimulation: missing required attribute 'modelIdentifier'",
        ),
        (
            r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g"><ModelVariables/><ModelStructure><Outputs><Unknown index="1"/><Unknown dependencies="1"/></Outputs></ModelStructure></fmiModelDescription>"#,
            "ModelStructure/Outputs/Unknown #2: missing required attribute 'index'",
        ),
        (
            r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g"><TypeDefinitions><SimpleType name="E"><Enumeration><Item name="a"/></Enumeration></SimpleType></TypeDefinitions><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
            "SimpleType 'E' Enumeration Item 'a': missing required attribute 'value'",
        ),
        (
            r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g"><UnitDefinitions><Unit><BaseUnit m="1"/></Unit></UnitDefinitions><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
            "UnitDefinitions/Unit #1: missing required attribute 'name'",
        ),
        (
            r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g"><LogCategories><Category description="d"/></LogCategories><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
            "LogCategories/Category #1: missing required attribute 'name'",
        ),
    ];
    for (xml, expected) in cases {
        assert_eq!(err(xml), expected);
    }
}

#[test]
fn missing_required_elements_are_reported() {
    assert_eq!(
        err(&minimal_with_variable(
            r#"<ScalarVariable name="x" valueReference="1"/>"#
        )),
        "ScalarVariable 'x': missing required element <Real|Integer|Boolean|String|Enumeration>"
    );
    assert_eq!(
        err(
            r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g"><ModelStructure/></fmiModelDescription>"#
        ),
        "fmiModelDescription: missing required element <ModelVariables>"
    );
    assert_eq!(
        err(
            r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g"><ModelVariables/></fmiModelDescription>"#
        ),
        "fmiModelDescription: missing required element <ModelStructure>"
    );
}

#[test]
fn invalid_values_are_reported_with_element_attribute_and_value() {
    let cases = [
        (
            r#"<ScalarVariable name="x" valueReference="-1"><Real/></ScalarVariable>"#,
            "ScalarVariable 'x': attribute 'valueReference' has invalid value '-1': not an unsigned 32-bit integer (xs:unsignedInt)",
        ),
        (
            r#"<ScalarVariable name="x" valueReference="1" causality="sideways"><Real/></ScalarVariable>"#,
            "ScalarVariable 'x': attribute 'causality' has invalid value 'sideways': expected one of parameter, calculatedParameter, input, output, local, independent",
        ),
        (
            r#"<ScalarVariable name="x" valueReference="1" variability="sometimes"><Real/></ScalarVariable>"#,
            "ScalarVariable 'x': attribute 'variability' has invalid value 'sometimes': expected one of constant, fixed, tunable, discrete, continuous",
        ),
        (
            r#"<ScalarVariable name="x" valueReference="1" initial="maybe"><Real/></ScalarVariable>"#,
            "ScalarVariable 'x': attribute 'initial' has invalid value 'maybe': expected one of exact, approx, calculated",
        ),
        (
            r#"<ScalarVariable name="x" valueReference="1"><Real start="1,5"/></ScalarVariable>"#,
            "ScalarVariable 'x' Real: attribute 'start' has invalid value '1,5': not a number (xs:double)",
        ),
        (
            r#"<ScalarVariable name="b" valueReference="1" variability="discrete"><Boolean start="yes"/></ScalarVariable>"#,
            "ScalarVariable 'b' Boolean: attribute 'start' has invalid value 'yes': not an xs:boolean (true/false)",
        ),
        (
            r#"<ScalarVariable name="i" valueReference="1" variability="discrete"><Integer start="2147483648"/></ScalarVariable>"#,
            "ScalarVariable 'i' Integer: attribute 'start' has invalid value '2147483648': not a 32-bit integer (xs:int)",
        ),
        (
            r#"<ScalarVariable name="x" valueReference="1"><Real/><Integer/></ScalarVariable>"#,
            "modelDescription XML: ScalarVariable 'x': more than one type element (Real, Integer, Boolean, String, Enumeration)",
        ),
        (
            r#"<ScalarVariable name="x" valueReference="1"><Real/><Real start="1"/></ScalarVariable>"#,
            "modelDescription XML: ScalarVariable 'x': more than one type element (Real, Integer, Boolean, String, Enumeration)",
        ),
    ];
    for (var, expected) in cases {
        assert_eq!(err(&minimal_with_variable(var)), expected);
    }
    let bad_dep = r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g"><ModelVariables/><ModelStructure><Outputs><Unknown index="1" dependencies="1 x"/></Outputs></ModelStructure></fmiModelDescription>"#;
    assert_eq!(
        err(bad_dep),
        "ModelStructure/Outputs/Unknown #1: attribute 'dependencies' has invalid value '1 x': 'x' is not an unsigned integer"
    );
    let bad_flag = r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g"><CoSimulation modelIdentifier="m" canGetAndSetFMUstate="TRUE"/><ModelVariables/><ModelStructure/></fmiModelDescription>"#;
    assert_eq!(
        err(bad_flag),
        "CoSimulation: attribute 'canGetAndSetFMUstate' has invalid value 'TRUE': not an xs:boolean (true/false)"
    );
}

#[test]
fn xs_lexical_forms_are_accepted() {
    let xml = minimal_with_variable(
        r#"<ScalarVariable name="x" valueReference=" 7 " causality="parameter" variability="fixed"><Real start=" -1.5E+3 " min="-INF" max="INF"/></ScalarVariable>
    <ScalarVariable name="b" valueReference="+8" causality="parameter" variability="fixed"><Boolean start="0"/></ScalarVariable>
    <ScalarVariable name="i" valueReference="9" causality="parameter" variability="fixed"><Integer start="+12" min="-2147483648"/></ScalarVariable>"#,
    );
    let md = ModelDescription::from_xml(&xml).unwrap();
    let x = md.variable("x").unwrap();
    assert_eq!(x.value_reference, 7);
    let r = x.real_attrs().unwrap();
    assert_eq!(
        (r.start, r.min, r.max),
        (Some(-1500.0), Some(f64::NEG_INFINITY), Some(f64::INFINITY))
    );
    assert_eq!(
        md.variable("b").unwrap().kind,
        VariableKind::Boolean { start: Some(false) }
    );
    assert_eq!(md.variable("b").unwrap().value_reference, 8);
    assert_eq!(
        md.variable("i").unwrap().kind,
        VariableKind::Integer(IntegerAttrs {
            start: Some(12),
            min: Some(i32::MIN),
            ..Default::default()
        })
    );
}

#[test]
fn not_a_model_description_is_an_xml_error() {
    assert!(matches!(
        ModelDescription::from_xml("<fmiModelDescription fmiVersion=\"2.0\""),
        Err(Error::Xml(_))
    ));
    assert!(matches!(ModelDescription::from_xml(""), Err(Error::Xml(_))));
    assert_eq!(
        err(
            r#"<?xml version="1.0"?><!-- c --><fmiModelDescriptionX fmiVersion="2.0" modelName="M" guid="g"/>"#
        ),
        "modelDescription XML: root element is <fmiModelDescriptionX>, expected <fmiModelDescription>"
    );
    assert!(err("<a><b></a>").starts_with("modelDescription XML: "));
}
