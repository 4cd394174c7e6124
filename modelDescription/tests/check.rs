//! Each FMI rule of check() has a failing case; the valid description has none.

mod common;

use common::{full, idx, real_mut, var_mut};
use model_description::*;

fn problems(md: &ModelDescription) -> Vec<String> {
    md.check().into_iter().map(|p| p.message).collect()
}

/// Breaks the valid description with `f` and asserts that check() reports exactly the expected
/// messages (every problem is accounted for, so one rule does not hide behind another).
#[track_caller]
fn expect(f: impl FnOnce(&mut ModelDescription), expected: &[&str]) {
    let mut md = full();
    f(&mut md);
    let got = problems(&md);
    let want: Vec<String> = expected.iter().map(|s| s.to_string()).collect();
    assert_eq!(got, want);
}

#[test]
fn valid_description_has_no_problems() {
    assert_eq!(problems(&full()), Vec::<String>::new());
}

#[test]
fn fmi_version_must_be_2_0() {
    expect(
        |md| md.fmi_version = "3.0".into(),
        &["fmiModelDescription: fmiVersion is '3.0', expected '2.0'"],
    );
}

#[test]
fn model_name_and_guid_non_empty() {
    expect(
        |md| md.model_name.clear(),
        &["fmiModelDescription: modelName is empty"],
    );
    expect(
        |md| md.guid.clear(),
        &["fmiModelDescription: guid is empty"],
    );
}

#[test]
fn generation_date_and_time_is_an_xs_date_time() {
    for bad in [
        "yesterday",
        "2024-05-01",
        "2024-05-01 12:00:00",
        "2024-13-01T00:00:00Z",
        "2023-02-29T00:00:00",
        "2024-04-31T00:00:00",
        "2024-05-01T25:00:00",
        "2024-05-01T12:60:00",
        "2024-05-01T12:00:60",
        "2024-05-01T24:00:00.5",
        "2024-05-01T12:00:00.",
        "2024-05-01T12:00:00+15:00",
        "2024-05-01T12:00:00+0200",
        "24-05-01T12:00:00Z",
        "02024-05-01T12:00:00Z",
        "0000-05-01T12:00:00Z",
        "2024-05-01T12:00:00Zjunk",
    ] {
        let message = format!(
            "fmiModelDescription: generationDateAndTime '{bad}' is not an xs:dateTime (e.g. 2024-05-01T12:00:00Z)"
        );
        expect(
            |md| md.generation_date_and_time = Some(bad.into()),
            &[&message],
        );
    }
    for good in [
        "2024-05-01T12:30:00Z",
        "2024-02-29T23:59:59.999+14:00",
        "2000-02-29T00:00:00",
        "2024-05-01T24:00:00",
        "-0044-03-15T12:00:00-01:30",
        "12024-01-01T00:00:00Z",
    ] {
        expect(|md| md.generation_date_and_time = Some(good.into()), &[]);
    }
}

#[test]
fn variable_naming_convention_is_flat_or_structured() {
    expect(
        |md| md.variable_naming_convention = Some("camel".into()),
        &[
            "fmiModelDescription: variableNamingConvention 'camel' is neither 'flat' nor 'structured'",
        ],
    );
}

#[test]
fn co_simulation_is_present_with_a_c_identifier() {
    expect(
        |md| md.co_simulation = None,
        &["no <CoSimulation> element: not a co-simulation FMU"],
    );
    expect(
        |md| md.co_simulation.as_mut().unwrap().model_identifier.clear(),
        &["CoSimulation: modelIdentifier is empty"],
    );
    expect(
        |md| md.co_simulation.as_mut().unwrap().model_identifier = "lib/plant-1".into(),
        &[
            "CoSimulation: modelIdentifier 'lib/plant-1' is not a C identifier (letters, digits, '_')",
        ],
    );
    expect(
        |md| md.model_exchange.as_mut().unwrap().model_identifier = "9lives".into(),
        &["ModelExchange: modelIdentifier '9lives' is not a C identifier (letters, digits, '_')"],
    );
}

#[test]
fn illegal_causality_variability_combinations() {
    use Causality as C;
    use Variability as V;
    let cases = [
        (idx::MASS, C::Parameter, V::Continuous),
        (idx::MASS, C::Parameter, V::Constant),
        (idx::K_CALC, C::CalculatedParameter, V::Discrete),
        (idx::U_THRUST, C::Input, V::Fixed),
        (idx::U_THRUST, C::Input, V::Constant),
        (idx::PHI, C::Output, V::Tunable),
        (idx::TIME, C::Independent, V::Discrete),
    ];
    for (i, c, v) in cases {
        let mut md = full();
        let var = var_mut(&mut md, i);
        var.causality = c;
        var.variability = Some(v);
        let message = format!(
            "ScalarVariable '{}': causality '{c}' with variability '{v}' is not allowed",
            var.name
        );
        let got = problems(&md);
        assert!(got.contains(&message), "{message} not in {got:#?}");
    }
}

#[test]
fn illegal_initial_values() {
    expect(
        |md| var_mut(md, idx::MASS).initial = Some(Initial::Approx),
        &[
            "ScalarVariable 'mass': initial 'approx' is not allowed with causality 'parameter' and variability 'fixed' (allowed: exact)",
        ],
    );
    expect(
        |md| var_mut(md, idx::K_CALC).initial = Some(Initial::Exact),
        &[
            "ScalarVariable 'k_calc': initial 'exact' is not allowed with causality 'calculatedParameter' and variability 'fixed' (allowed: calculated, approx)",
        ],
    );
    expect(
        |md| var_mut(md, idx::U_THRUST).initial = Some(Initial::Exact),
        &[
            "ScalarVariable 'u_thrust': causality 'input' with variability 'continuous' allows no initial attribute, found 'exact'",
        ],
    );
    expect(
        |md| var_mut(md, idx::TIME).initial = Some(Initial::Calculated),
        &[
            "ScalarVariable 'time': causality 'independent' with variability 'continuous' allows no initial attribute, found 'calculated'",
        ],
    );
    expect(
        |md| var_mut(md, idx::C_CONST).initial = Some(Initial::Approx),
        &[
            "ScalarVariable 'c_const': initial 'approx' is not allowed with causality 'local' and variability 'constant' (allowed: exact)",
        ],
    );
    expect(
        |md| var_mut(md, idx::CAL).initial = Some(Initial::Exact),
        &[
            "ScalarVariable 'cal': initial 'exact' is not allowed with causality 'local' and variability 'fixed' (allowed: calculated, approx)",
        ],
    );
}

#[test]
fn only_real_may_be_continuous_and_others_need_explicit_variability() {
    expect(
        |md| var_mut(md, idx::I_PARAM).variability = None,
        &[
            "ScalarVariable 'i_param': a Integer variable needs an explicit variability (the default, continuous, is for Real only)",
            "ScalarVariable 'i_param': causality 'parameter' with variability 'continuous' is not allowed",
        ],
    );
    expect(
        |md| var_mut(md, idx::FLAG_OUT).variability = Some(Variability::Continuous),
        &["ScalarVariable 'flag_out': a Boolean variable cannot be continuous (only Real can)"],
    );
    expect(
        |md| var_mut(md, idx::MODE_OUT).variability = None,
        &[
            "ScalarVariable 'mode_out': a Enumeration variable needs an explicit variability (the default, continuous, is for Real only)",
        ],
    );
    expect(
        |md| var_mut(md, idx::LABEL).variability = Some(Variability::Continuous),
        &[
            "ScalarVariable 'label': a String variable cannot be continuous (only Real can)",
            "ScalarVariable 'label': causality 'parameter' with variability 'continuous' is not allowed",
        ],
    );
}

#[test]
fn start_required() {
    expect(
        |md| real_mut(md, idx::MASS).start = None,
        &["ScalarVariable 'mass': a start value is required for initial 'exact'"],
    );
    expect(
        |md| real_mut(md, idx::U_THRUST).start = None,
        &["ScalarVariable 'u_thrust': a start value is required for an input"],
    );
    expect(
        |md| {
            var_mut(md, idx::ENABLED).kind = VariableKind::Boolean { start: None };
        },
        &["ScalarVariable 'enabled': a start value is required for an input"],
    );
    expect(
        |md| real_mut(md, idx::SPEED).start = None,
        &["ScalarVariable 'rotor[1].speed': a start value is required for initial 'approx'"],
    );
    expect(
        |md| real_mut(md, idx::C_CONST).start = None,
        &["ScalarVariable 'c_const': a start value is required for initial 'exact'"],
    );
}

#[test]
fn start_forbidden() {
    expect(
        |md| real_mut(md, idx::PHI).start = Some(0.5),
        &["ScalarVariable 'body.phi': a start value is not allowed with initial 'calculated'"],
    );
    expect(
        |md| real_mut(md, idx::K_CALC).start = Some(0.5),
        &["ScalarVariable 'k_calc': a start value is not allowed with initial 'calculated'"],
    );
    expect(
        |md| real_mut(md, idx::TIME).start = Some(0.0),
        &["ScalarVariable 'time': an independent variable may not have a start value"],
    );
}

#[test]
fn independent_is_real_and_unique() {
    expect(
        |md| {
            let v = var_mut(md, idx::CAL);
            v.causality = Causality::Independent;
            v.variability = Some(Variability::Continuous);
        },
        &["ModelVariables: at most one independent variable is allowed, found 'time', 'cal'"],
    );
    expect(
        |md| {
            let v = var_mut(md, idx::TIME);
            v.kind = VariableKind::Integer(IntegerAttrs::default());
        },
        &[
            "ScalarVariable 'time': an independent variable must be Real, not Integer",
            "ScalarVariable 'time': a Integer variable needs an explicit variability (the default, continuous, is for Real only)",
        ],
    );
}

#[test]
fn value_references_unique_per_type_except_aliases() {
    // An alias set is one value: two start values in it are an error (mass and u_thrust both
    // have one), and an input aliased to a parameter is suspect (a warning).
    expect(
        |md| var_mut(md, idx::MASS).value_reference = 1,
        &[
            "ScalarVariable 'mass': aliases of valueReference 1 of type Real ('u_thrust', 'mass') have more than one start value: at most one variable of an alias set may have one",
            "aliases of valueReference 1 of type Real ('u_thrust', 'mass') differ in causality or variability",
        ],
    );
    // Integer and Enumeration share one space: mode (an input) joins n_steps (an output).
    expect(
        |md| var_mut(md, idx::MODE).value_reference = 10,
        &[
            "aliases of valueReference 10 of type Integer ('n_steps', 'mode') differ in causality or variability",
        ],
    );
    // A plain alias is legal FMI 2.0: the continuous output body.phi read under a second name.
    let mut md = full();
    let mut alias = md.model_variables[idx::PHI as usize - 1].clone();
    alias.name = "phi_alias".into();
    md.model_variables.push(alias);
    let n = md.model_variables.len() as u32;
    md.model_structure.outputs.push(Unknown::new(n));
    md.model_structure.initial_unknowns.push(Unknown::new(n));
    assert_eq!(problems(&md), Vec::<String>::new());
    // Two constants of one value may both say it.
    let mut md = full();
    let mut c = md.model_variables[idx::C_CONST as usize - 1].clone();
    c.name = "c_const_alias".into();
    md.model_variables.push(c.clone());
    assert_eq!(problems(&md), Vec::<String>::new());
    // ... but not two different values.
    if let VariableKind::Real(r) = &mut c.kind {
        r.start = Some(2.0);
    }
    c.name = "c_other".into();
    md.model_variables.push(c);
    assert_eq!(
        problems(&md),
        [
            "ScalarVariable 'c_const_alias': aliases of valueReference 4294967295 of type Real ('c_const', 'c_const_alias', 'c_other') have more than one start value: at most one variable of an alias set may have one"
        ]
    );
    // Different types may share a number: Real 0, Boolean 0 and String 0 are all in the valid fixture.
    let md = full();
    assert_eq!(md.variable("time").unwrap().value_reference, 0);
    assert_eq!(md.variable("enabled").unwrap().value_reference, 0);
    assert_eq!(md.variable("label").unwrap().value_reference, 0);
}

#[test]
fn severities() {
    let errors = |md: &ModelDescription| -> Vec<String> {
        md.check()
            .into_iter()
            .filter(Problem::is_error)
            .map(|p| p.message)
            .collect()
    };
    let warnings = |md: &ModelDescription| -> Vec<String> {
        md.check()
            .into_iter()
            .filter(|p| p.severity == Severity::Warning)
            .map(|p| p.message)
            .collect()
    };
    // Refused: what makes the description ambiguous or unusable.
    let mut md = full();
    var_mut(&mut md, idx::MASS).name = "u_thrust".into();
    assert_eq!(errors(&md).len(), 1, "{:?}", md.check());
    let mut md = full();
    real_mut(&mut md, idx::MASS).start = Some(f64::INFINITY);
    assert_eq!(
        errors(&md),
        ["ScalarVariable 'mass': start=inf is not finite"]
    );
    let mut md = full();
    md.model_structure.outputs.push(Unknown::new(999));
    assert!(
        errors(&md).iter().any(|m| m.contains("index out of range")),
        "{:?}",
        md.check()
    );
    // Warned: what an importer can work around.
    let mut md = full();
    md.generation_date_and_time = Some("yesterday".into());
    md.model_structure.outputs.clear();
    assert!(errors(&md).is_empty(), "{:?}", md.check());
    assert_eq!(warnings(&md).len(), 1 + 5, "{:?}", md.check());
}

#[test]
fn names_unique_non_empty_and_legal() {
    expect(
        |md| var_mut(md, idx::CAL).name = "mass".into(),
        &["ScalarVariable 'mass': name is not unique (also ScalarVariable #8)"],
    );
    expect(
        |md| var_mut(md, idx::CAL).name = "1st".into(),
        &["ScalarVariable '1st': not a legal name for variableNamingConvention 'structured'"],
    );
    for bad in [
        "a..b",
        "a[",
        "a[1,]",
        "der(x",
        "der(x,)",
        "'unclosed",
        "''",
        "a b",
        "x[1]junk",
        "der()",
    ] {
        let message = format!(
            "ScalarVariable '{bad}': not a legal name for variableNamingConvention 'structured'"
        );
        expect(|md| var_mut(md, idx::CAL).name = bad.into(), &[&message]);
    }
    for good in [
        "a.b[1,2].c",
        "'quoted name with spaces.and.dots'",
        "der(a.b,2)",
        "_x1",
        "'esc\\'aped'",
        "der('q x')",
    ] {
        expect(|md| var_mut(md, idx::CAL).name = good.into(), &[]);
    }
    expect(
        |md| {
            md.variable_naming_convention = None;
            var_mut(md, idx::CAL).name = "line\nbreak".into();
        },
        &[
            "ScalarVariable 'line\nbreak': a 'flat' name may not contain tab, line feed or carriage return",
        ],
    );
    expect(
        |md| {
            md.variable_naming_convention = Some("flat".into());
            var_mut(md, idx::CAL).name = "1st two words!".into();
        },
        &[],
    );
    expect(
        |md| {
            md.variable_naming_convention = None;
            var_mut(md, idx::CAL).name.clear();
        },
        &["ScalarVariable #21: name is empty"],
    );
}

#[test]
fn units_must_be_declared() {
    expect(
        |md| real_mut(md, idx::MASS).unit = Some("lb".into()),
        &["ScalarVariable 'mass': unit 'lb' is not declared in UnitDefinitions"],
    );
    expect(
        |md| real_mut(md, idx::SPEED).display_unit = Some("mph".into()),
        &["ScalarVariable 'rotor[1].speed': displayUnit 'mph' is not a DisplayUnit of unit 'm/s'"],
    );
    // The unit comes from the declared type: rad has deg, not degC.
    expect(
        |md| real_mut(md, idx::PHI).display_unit = Some("degC".into()),
        &["ScalarVariable 'body.phi': displayUnit 'degC' is not a DisplayUnit of unit 'rad'"],
    );
    expect(
        |md| real_mut(md, idx::TINY).display_unit = Some("deg".into()),
        &["ScalarVariable 'tiny': displayUnit 'deg' given without a unit"],
    );
    expect(
        |md| md.unit_definitions.retain(|u| u.name != "K"),
        &["SimpleType 'Temperature': unit 'K' is not declared in UnitDefinitions"],
    );
    expect(
        |md| {
            md.unit_definitions[1]
                .display_units
                .push(DisplayUnit::new("mm", 1e3, 0.0))
        },
        &["Unit 'm' DisplayUnit 'mm': display unit name is not unique in its unit"],
    );
    expect(
        |md| md.unit_definitions.push(common::unit("m", None, vec![])),
        &["Unit 'm': unit name is not unique"],
    );
}

#[test]
fn declared_types_exist_with_the_right_kind() {
    expect(
        |md| real_mut(md, idx::MASS).declared_type = Some("Mass".into()),
        &["ScalarVariable 'mass': declaredType 'Mass' is not in TypeDefinitions"],
    );
    expect(
        |md| real_mut(md, idx::MASS).declared_type = Some("Count".into()),
        &["ScalarVariable 'mass': declaredType 'Count' is not a Real type"],
    );
    expect(
        |md| {
            if let VariableKind::Integer(a) = &mut var_mut(md, idx::N_STEPS).kind {
                a.declared_type = Some("Mode".into());
            }
        },
        &["ScalarVariable 'n_steps': declaredType 'Mode' is not a Integer type"],
    );
    expect(
        |md| {
            if let VariableKind::Enumeration(a) = &mut var_mut(md, idx::MODE).kind {
                a.declared_type = "Modes".into();
            }
        },
        &["ScalarVariable 'mode': declaredType 'Modes' is not in TypeDefinitions"],
    );
    expect(
        |md| {
            if let VariableKind::Enumeration(a) = &mut var_mut(md, idx::MODE).kind {
                a.declared_type = "Label".into();
            }
        },
        &["ScalarVariable 'mode': declaredType 'Label' is not a Enumeration type"],
    );
    expect(
        |md| md.type_definitions[3].name = "Count".into(),
        &["SimpleType 'Count': type name is not unique"],
    );
}

#[test]
fn enumeration_start_within_items_and_items_sound() {
    expect(
        |md| {
            if let VariableKind::Enumeration(a) = &mut var_mut(md, idx::MODE).kind {
                a.start = Some(7);
            }
        },
        &[
            "ScalarVariable 'mode': start=7 is not a value of enumeration 'Mode'",
            "ScalarVariable 'mode': start=7 is above max=2",
        ],
    );
    expect(
        |md| {
            if let SimpleTypeKind::Enumeration { items, .. } = &mut md.type_definitions[5].kind {
                items[2].value = 1;
                items[1].name = "Off".into();
            }
        },
        &[
            "SimpleType 'Mode': Item name 'Off' is not unique",
            "SimpleType 'Mode': Item 'Track' repeats the value 1",
        ],
    );
    expect(
        |md| {
            md.type_definitions.push(SimpleType {
                name: "Empty".into(),
                description: None,
                kind: SimpleTypeKind::Enumeration {
                    quantity: None,
                    items: vec![],
                },
            })
        },
        &["SimpleType 'Empty': an Enumeration needs at least one Item"],
    );
}

#[test]
fn min_start_max_ordered() {
    expect(
        |md| real_mut(md, idx::U_THRUST).start = Some(11.0),
        &["ScalarVariable 'u_thrust': start=11 is above max=10"],
    );
    expect(
        |md| real_mut(md, idx::U_THRUST).start = Some(-2.0),
        &["ScalarVariable 'u_thrust': start=-2 is below min=-1"],
    );
    expect(
        |md| real_mut(md, idx::U_THRUST).min = Some(20.0),
        &[
            "ScalarVariable 'u_thrust': min=20 > max=10",
            "ScalarVariable 'u_thrust': start=0 is below min=20",
        ],
    );
    // The declared type's min applies when the variable has none (Temperature: min 0 K).
    expect(
        |md| real_mut(md, idx::TEMP).start = Some(-1.0),
        &["ScalarVariable 'T': start=-1 is below min=0"],
    );
    expect(
        |md| {
            if let VariableKind::Integer(a) = &mut var_mut(md, idx::I_PARAM).kind {
                a.max = Some(41);
            }
        },
        &["ScalarVariable 'i_param': start=42 is above max=41"],
    );
    expect(
        |md| {
            if let SimpleTypeKind::Integer { min, .. } = &mut md.type_definitions[2].kind {
                *min = Some(101);
            }
        },
        &["SimpleType 'Count': min=101 > max=100"],
    );
}

#[test]
fn derivative_attribute_refers_to_a_real_variable() {
    expect(
        |md| real_mut(md, idx::DER_X).derivative = Some(99),
        &["ScalarVariable 'der(x)': derivative=99 is not an index into ModelVariables (1..=21)"],
    );
    expect(
        |md| real_mut(md, idx::DER_X).derivative = Some(idx::I_PARAM),
        &["ScalarVariable 'der(x)': derivative=11 refers to 'i_param', which is not Real"],
    );
}

fn indices(list: &[Unknown]) -> Vec<u32> {
    list.iter().map(|u| u.index).collect()
}

#[test]
fn outputs_list_exactly_every_output() {
    expect(
        |md| {
            md.model_structure.outputs.remove(3);
        },
        &["ScalarVariable 'flag_out' (index 13) is missing from ModelStructure/Outputs"],
    );
    expect(
        |md| {
            md.model_structure
                .outputs
                .insert(0, Unknown::new(idx::U_THRUST))
        },
        &["ModelStructure/Outputs/Unknown index=2: 'u_thrust' is not an output"],
    );
    expect(
        |md| md.model_structure.outputs.swap(0, 1),
        &[
            "ModelStructure/Outputs/Unknown index=3 ('body.phi'): indices must be strictly ascending",
        ],
    );
    expect(
        |md| md.model_structure.outputs.push(Unknown::new(22)),
        &[
            "ModelStructure/Outputs/Unknown index=22: index out of range 1..=21 (1-based into ModelVariables)",
            "ModelStructure/Outputs/Unknown index=22: '?' is not an output",
        ],
    );
    expect(
        |md| md.model_structure.outputs[0].index = 0,
        &[
            "ModelStructure/Outputs/Unknown index=0: index out of range 1..=21 (1-based into ModelVariables)",
            "ScalarVariable 'body.phi' (index 3) is missing from ModelStructure/Outputs",
            "ModelStructure/Outputs/Unknown index=0: '?' is not an output",
        ],
    );
    let md = full();
    assert_eq!(indices(&md.model_structure.outputs), [3, 4, 10, 13, 16]);
}

#[test]
fn initial_unknowns_list_exactly_the_required_variables() {
    const WHAT: &str = "an initial unknown (an output with initial approx/calculated, a calculatedParameter, or a state or derivative with initial approx/calculated)";
    expect(
        |md| {
            md.model_structure
                .initial_unknowns
                .retain(|u| u.index != idx::K_CALC)
        },
        &["ScalarVariable 'k_calc' (index 9) is missing from ModelStructure/InitialUnknowns"],
    );
    expect(
        |md| {
            md.model_structure
                .initial_unknowns
                .retain(|u| u.index != idx::DER_X)
        },
        &["ScalarVariable 'der(x)' (index 7) is missing from ModelStructure/InitialUnknowns"],
    );
    let flag = format!("ModelStructure/InitialUnknowns/Unknown index=13: 'flag_out' is not {WHAT}");
    expect(
        |md| {
            md.model_structure
                .initial_unknowns
                .insert(5, Unknown::new(idx::FLAG_OUT))
        },
        &[&flag],
    );
    // An output whose initial changes from exact to calculated (and drops its start) must appear.
    expect(
        |md| {
            let v = var_mut(md, idx::FLAG_OUT);
            v.initial = None;
            v.kind = VariableKind::Boolean { start: None };
        },
        &["ScalarVariable 'flag_out' (index 13) is missing from ModelStructure/InitialUnknowns"],
    );
    // A state with initial approx is an initial unknown too.
    expect(
        |md| var_mut(md, idx::X).initial = Some(Initial::Approx),
        &["ScalarVariable 'x' (index 6) is missing from ModelStructure/InitialUnknowns"],
    );
}

#[test]
fn derivatives_refer_to_derivative_variables() {
    expect(
        |md| {
            md.model_structure.derivatives = vec![Unknown::new(idx::X), Unknown::new(idx::DER_X)];
        },
        &[
            "ModelStructure/Derivatives/Unknown index=6: 'x' is not a Real variable with a derivative attribute",
        ],
    );
}

#[test]
fn dependencies_and_kinds_consistent() {
    expect(
        |md| md.model_structure.outputs[1].dependencies_kind = Some(vec!["dependent".into()]),
        &[
            "ModelStructure/Outputs/Unknown index=4: dependencies has 2 entries but dependenciesKind has 1",
        ],
    );
    expect(
        |md| md.model_structure.outputs[3].dependencies_kind = Some(vec![]),
        &["ModelStructure/Outputs/Unknown index=13: dependenciesKind given without dependencies"],
    );
    expect(
        |md| md.model_structure.derivatives[0].dependencies = Some(vec![2, 0, 30]),
        &[
            "ModelStructure/Derivatives/Unknown index=7: dependency 0 is out of range 1..=21",
            "ModelStructure/Derivatives/Unknown index=7: dependency 30 is out of range 1..=21",
        ],
    );
    expect(
        |md| md.model_structure.outputs[0].dependencies_kind = Some(vec!["weak".into()]),
        &[
            "ModelStructure/Outputs/Unknown index=3: dependenciesKind 'weak' is not one of dependent, constant, fixed, tunable, discrete",
        ],
    );
    expect(
        |md| {
            md.model_structure.initial_unknowns[0].dependencies_kind =
                Some(vec!["dependent".into(), "fixed".into()])
        },
        &[
            "ModelStructure/InitialUnknowns/Unknown index=3: dependenciesKind 'fixed' is not one of dependent, constant",
        ],
    );
}

#[test]
fn default_experiment_sound() {
    let de = |md: &mut ModelDescription| md.default_experiment.as_mut().unwrap().clone();
    expect(
        |md| {
            let mut d = de(md);
            d.stop_time = Some(0.0);
            md.default_experiment = Some(d);
        },
        &["DefaultExperiment: startTime=0 is not before stopTime=0"],
    );
    expect(
        |md| md.default_experiment.as_mut().unwrap().step_size = Some(0.0),
        &["DefaultExperiment: stepSize=0 is not positive"],
    );
    expect(
        |md| md.default_experiment.as_mut().unwrap().tolerance = Some(-1e-3),
        &["DefaultExperiment: tolerance=-0.001 is not positive"],
    );
    expect(
        |md| md.default_experiment.as_mut().unwrap().stop_time = Some(f64::INFINITY),
        &["DefaultExperiment: stopTime=inf is not finite"],
    );
    expect(
        |md| md.default_experiment.as_mut().unwrap().step_size = Some(f64::NAN),
        &["DefaultExperiment: stepSize=NaN is not finite"],
    );
    // Every field is optional.
    expect(
        |md| md.default_experiment = Some(DefaultExperiment::default()),
        &[],
    );
}

#[test]
fn all_floats_finite() {
    expect(
        |md| real_mut(md, idx::MASS).nominal = Some(f64::NAN),
        &["ScalarVariable 'mass': nominal=NaN is not finite"],
    );
    expect(
        |md| md.unit_definitions[7].base_unit.as_mut().unwrap().factor = f64::INFINITY,
        &["Unit 'degF' BaseUnit: factor=inf is not finite"],
    );
    expect(
        |md| md.unit_definitions[6].display_units[0].offset = f64::NEG_INFINITY,
        &["Unit 'K' DisplayUnit 'degC': offset=-inf is not finite"],
    );
    expect(
        |md| {
            if let SimpleTypeKind::Real { nominal, .. } = &mut md.type_definitions[0].kind {
                *nominal = Some(f64::NAN);
            }
        },
        &["SimpleType 'Angle': nominal=NaN is not finite"],
    );
}

#[test]
fn log_categories_unique() {
    expect(
        |md| md.log_categories.push(LogCategory::new("logEvents", None)),
        &["LogCategories/Category 'logEvents': category name is not unique"],
    );
}

#[test]
fn text_must_be_representable_in_xml() {
    expect(
        |md| var_mut(md, idx::CAL).description = Some("bell\u{7}".into()),
        &["ScalarVariable 'cal': description contains U+0007, which XML 1.0 cannot represent"],
    );
    expect(
        |md| md.author = Some("nul\0".into()),
        &["fmiModelDescription: author contains U+0000, which XML 1.0 cannot represent"],
    );
}

#[test]
fn every_problem_displays_its_message() {
    let mut md = full();
    real_mut(&mut md, idx::MASS).start = None;
    let p = md.check();
    assert_eq!(p.len(), 1);
    assert_eq!(p[0].to_string(), p[0].message);
}
