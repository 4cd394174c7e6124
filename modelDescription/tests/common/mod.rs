//! A valid description using every feature of the crate (shared by the round-trip and check tests).

#![allow(dead_code)]

use model_description::*;

pub fn unit(name: &str, base: Option<BaseUnit>, display: Vec<DisplayUnit>) -> Unit {
    Unit {
        name: name.to_string(),
        base_unit: base,
        display_units: display,
    }
}

pub fn real(name: &str, vr: u32, c: Causality, v: Variability, attrs: RealAttrs) -> ScalarVariable {
    ScalarVariable::new(name, vr, c, VariableKind::Real(attrs)).with_variability(v)
}

/// Variable indices (1-based) in [`full`], named for the tests that break them.
pub mod idx {
    pub const TIME: u32 = 1;
    pub const U_THRUST: u32 = 2;
    pub const PHI: u32 = 3;
    pub const SPEED: u32 = 4;
    pub const TEMP: u32 = 5;
    pub const X: u32 = 6;
    pub const DER_X: u32 = 7;
    pub const MASS: u32 = 8;
    pub const K_CALC: u32 = 9;
    pub const N_STEPS: u32 = 10;
    pub const I_PARAM: u32 = 11;
    pub const ENABLED: u32 = 12;
    pub const FLAG_OUT: u32 = 13;
    pub const LABEL: u32 = 14;
    pub const MODE: u32 = 15;
    pub const MODE_OUT: u32 = 16;
    pub const C_CONST: u32 = 17;
    pub const TINY: u32 = 18;
    pub const NEG_ZERO: u32 = 19;
    pub const P_THIRD: u32 = 20;
    pub const CAL: u32 = 21;
}

pub fn var_mut(md: &mut ModelDescription, index: u32) -> &mut ScalarVariable {
    &mut md.model_variables[index as usize - 1]
}

pub fn real_mut(md: &mut ModelDescription, index: u32) -> &mut RealAttrs {
    match &mut var_mut(md, index).kind {
        VariableKind::Real(r) => r,
        other => panic!("variable {index} is {other:?}, not Real"),
    }
}

fn dep(index: u32, deps: &[u32], kinds: Option<&[&str]>) -> Unknown {
    Unknown {
        index,
        dependencies: Some(deps.to_vec()),
        dependencies_kind: kinds.map(|k| k.iter().map(|s| s.to_string()).collect()),
    }
}

pub const NASTY: &str = "a & b < c > \"d\" 'e'\n\tsecond line\r ünïcödé € 😀";

pub fn full() -> ModelDescription {
    use Causality as C;
    use Variability as V;
    let si = |kg, m, s, k, rad| BaseUnit {
        kg,
        m,
        s,
        k,
        rad,
        ..Default::default()
    };
    let unit_definitions = vec![
        unit("s", Some(si(0, 0, 1, 0, 0)), vec![]),
        unit(
            "m",
            Some(si(0, 1, 0, 0, 0)),
            vec![DisplayUnit::new("mm", 1000.0, 0.0)],
        ),
        unit(
            "m/s",
            Some(si(0, 1, -1, 0, 0)),
            vec![DisplayUnit::new("km/h", 3.6, 0.0)],
        ),
        unit("kg", Some(si(1, 0, 0, 0, 0)), vec![]),
        unit("N", Some(si(1, 1, -2, 0, 0)), vec![]),
        unit(
            "rad",
            Some(si(0, 0, 0, 0, 1)),
            vec![DisplayUnit::new("deg", 57.29577951308232, 0.0)],
        ),
        unit(
            "K",
            Some(si(0, 0, 0, 1, 0)),
            vec![DisplayUnit::new("degC", 1.0, -273.15)],
        ),
        unit(
            "degF",
            Some(BaseUnit {
                k: 1,
                factor: 5.0 / 9.0,
                offset: 255.37222222222223,
                ..Default::default()
            }),
            vec![],
        ),
        unit(
            "all",
            Some(BaseUnit {
                kg: 1,
                m: 2,
                s: -3,
                a: -1,
                k: 4,
                mol: -5,
                cd: 6,
                rad: -7,
                factor: 1e-3,
                offset: -0.5,
            }),
            vec![],
        ),
        unit("1", None, vec![]),
    ];
    let type_definitions = vec![
        SimpleType {
            name: "Angle".into(),
            description: Some("an angle".into()),
            kind: SimpleTypeKind::Real {
                quantity: Some("Angle".into()),
                unit: Some("rad".into()),
                display_unit: Some("deg".into()),
                relative_quantity: false,
                min: Some(-10.0),
                max: Some(10.0),
                nominal: Some(1.0),
                unbounded: true,
            },
        },
        SimpleType {
            name: "Temperature".into(),
            description: None,
            kind: SimpleTypeKind::Real {
                quantity: Some("ThermodynamicTemperature".into()),
                unit: Some("K".into()),
                display_unit: Some("degC".into()),
                relative_quantity: true,
                min: Some(0.0),
                max: None,
                nominal: Some(300.0),
                unbounded: false,
            },
        },
        SimpleType {
            name: "Count".into(),
            description: None,
            kind: SimpleTypeKind::Integer {
                quantity: Some("Count".into()),
                min: Some(0),
                max: Some(100),
            },
        },
        SimpleType {
            name: "Flag".into(),
            description: None,
            kind: SimpleTypeKind::Boolean,
        },
        SimpleType {
            name: "Label".into(),
            description: Some(NASTY.into()),
            kind: SimpleTypeKind::String,
        },
        SimpleType {
            name: "Mode".into(),
            description: Some("flight mode".into()),
            kind: SimpleTypeKind::Enumeration {
                quantity: Some("Mode".into()),
                items: vec![
                    EnumerationItem {
                        name: "Off".into(),
                        value: 0,
                        description: None,
                    },
                    EnumerationItem {
                        name: "Hover".into(),
                        value: 1,
                        description: Some("hold position".into()),
                    },
                    EnumerationItem {
                        name: "Track".into(),
                        value: 2,
                        description: Some("follow the reference".into()),
                    },
                ],
            },
        },
    ];

    let mut u_thrust = real(
        "u_thrust",
        1,
        C::Input,
        V::Continuous,
        RealAttrs {
            unit: Some("N".into()),
            min: Some(-1.0),
            max: Some(10.0),
            nominal: Some(5.0),
            start: Some(0.0),
            ..Default::default()
        },
    )
    .with_description(NASTY);
    u_thrust.can_handle_multiple_set_per_time_instant = Some(false);

    let model_variables = vec![
        // 1
        ScalarVariable::new(
            "time",
            0,
            C::Independent,
            VariableKind::Real(RealAttrs {
                unit: Some("s".into()),
                ..Default::default()
            }),
        ),
        // 2
        u_thrust,
        // 3
        real(
            "body.phi",
            2,
            C::Output,
            V::Continuous,
            RealAttrs {
                declared_type: Some("Angle".into()),
                display_unit: Some("deg".into()),
                ..Default::default()
            },
        ),
        // 4
        real(
            "rotor[1].speed",
            3,
            C::Output,
            V::Continuous,
            RealAttrs {
                unit: Some("m/s".into()),
                display_unit: Some("km/h".into()),
                start: Some(1.5),
                ..Default::default()
            },
        )
        .with_initial(Initial::Approx),
        // 5
        real(
            "T",
            4,
            C::Local,
            V::Continuous,
            RealAttrs {
                declared_type: Some("Temperature".into()),
                start: Some(293.15),
                ..Default::default()
            },
        )
        .with_initial(Initial::Exact),
        // 6
        real(
            "x",
            5,
            C::Local,
            V::Continuous,
            RealAttrs {
                unit: Some("m".into()),
                start: Some(0.0),
                reinit: true,
                ..Default::default()
            },
        )
        .with_initial(Initial::Exact),
        // 7
        real(
            "der(x)",
            6,
            C::Local,
            V::Continuous,
            RealAttrs {
                unit: Some("m/s".into()),
                derivative: Some(idx::X),
                ..Default::default()
            },
        ),
        // 8
        real(
            "mass",
            7,
            C::Parameter,
            V::Fixed,
            RealAttrs {
                unit: Some("kg".into()),
                quantity: Some("Mass".into()),
                min: Some(0.0),
                start: Some(1.25),
                ..Default::default()
            },
        )
        .with_initial(Initial::Exact),
        // 9
        real(
            "k_calc",
            8,
            C::CalculatedParameter,
            V::Fixed,
            RealAttrs::default(),
        ),
        // 10
        ScalarVariable::new(
            "n_steps",
            10,
            C::Output,
            VariableKind::Integer(IntegerAttrs {
                declared_type: Some("Count".into()),
                ..Default::default()
            }),
        )
        .with_variability(V::Discrete),
        // 11
        ScalarVariable::new(
            "i_param",
            11,
            C::Parameter,
            VariableKind::Integer(IntegerAttrs {
                declared_type: None,
                quantity: Some("Number".into()),
                min: Some(i32::MIN),
                max: Some(i32::MAX),
                start: Some(42),
            }),
        )
        .with_variability(V::Tunable),
        // 12
        ScalarVariable::boolean("enabled", 0, C::Input, V::Discrete, Some(true)),
        // 13
        ScalarVariable::boolean("flag_out", 1, C::Output, V::Discrete, Some(false))
            .with_initial(Initial::Exact),
        // 14
        ScalarVariable::string("label", 0, C::Parameter, V::Fixed, Some(NASTY)),
        // 15
        ScalarVariable::enumeration("mode", 12, C::Input, V::Discrete, "Mode", Some(1)),
        // 16
        ScalarVariable::new(
            "mode_out",
            13,
            C::Output,
            VariableKind::Enumeration(EnumAttrs {
                declared_type: "Mode".into(),
                quantity: Some("Mode".into()),
                min: Some(0),
                max: Some(2),
                start: None,
            }),
        )
        .with_variability(V::Discrete)
        .with_initial(Initial::Calculated),
        // 17
        real(
            "c_const",
            u32::MAX,
            C::Local,
            V::Constant,
            RealAttrs {
                min: Some(f64::MIN),
                max: Some(f64::MAX),
                start: Some(1e300),
                ..Default::default()
            },
        ),
        // 18
        real(
            "tiny",
            9,
            C::Local,
            V::Tunable,
            RealAttrs {
                nominal: Some(f64::MIN_POSITIVE),
                start: Some(5e-324),
                relative_quantity: true,
                ..Default::default()
            },
        )
        .with_initial(Initial::Approx),
        // 19
        real(
            "neg_zero",
            20,
            C::Parameter,
            V::Tunable,
            RealAttrs {
                start: Some(-0.0),
                ..Default::default()
            },
        ),
        // 20
        real(
            "p_third",
            21,
            C::Parameter,
            V::Fixed,
            RealAttrs {
                start: Some(0.1 + 0.2),
                ..Default::default()
            },
        ),
        // 21
        real(
            "cal",
            22,
            C::Local,
            V::Fixed,
            RealAttrs {
                unit: Some("degF".into()),
                ..Default::default()
            },
        ),
    ];

    let model_structure = ModelStructure {
        outputs: vec![
            dep(idx::PHI, &[idx::U_THRUST], Some(&["dependent"])),
            dep(
                idx::SPEED,
                &[idx::U_THRUST, idx::ENABLED],
                Some(&["dependent", "discrete"]),
            ),
            dep(idx::N_STEPS, &[], None),
            Unknown::new(idx::FLAG_OUT),
            dep(idx::MODE_OUT, &[idx::MODE], Some(&["discrete"])),
        ],
        derivatives: vec![dep(idx::DER_X, &[idx::U_THRUST, idx::X], None)],
        initial_unknowns: vec![
            dep(
                idx::PHI,
                &[idx::U_THRUST, idx::MASS],
                Some(&["dependent", "dependent"]),
            ),
            Unknown::new(idx::SPEED),
            Unknown::new(idx::DER_X),
            Unknown::new(idx::K_CALC),
            Unknown::new(idx::N_STEPS),
            Unknown::new(idx::MODE_OUT),
        ],
    };

    ModelDescription {
        fmi_version: "2.0".into(),
        model_name: "Full & <Featured>".into(),
        guid: "{8c4e810f-3df3-4a00-8276-176fa3c9f000}".into(),
        description: Some(NASTY.into()),
        author: Some("Q. Uad".into()),
        version: Some("1.2.3".into()),
        copyright: Some("© 2024".into()),
        license: Some("MIT".into()),
        generation_tool: Some("model-description tests".into()),
        generation_date_and_time: Some("2024-05-01T12:30:00Z".into()),
        variable_naming_convention: Some("structured".into()),
        number_of_event_indicators: Some(0),
        co_simulation: Some(CoSimulation {
            model_identifier: "full_featured".into(),
            needs_execution_tool: false,
            can_handle_variable_communication_step_size: true,
            can_interpolate_inputs: false,
            max_output_derivative_order: 0,
            can_run_asynchronuously: false,
            can_be_instantiated_only_once_per_process: false,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: false,
        }),
        model_exchange: Some(ModelExchange {
            model_identifier: "full_featured_me".into(),
            completed_integrator_step_not_needed: true,
            can_get_and_set_fmu_state: true,
            ..Default::default()
        }),
        unit_definitions,
        type_definitions,
        log_categories: vec![
            LogCategory::new("logEvents", Some("Log events")),
            LogCategory::new("logStatusError", None),
            LogCategory::new("logAll", Some(NASTY)),
        ],
        default_experiment: Some(DefaultExperiment {
            start_time: Some(0.0),
            stop_time: Some(10.0),
            tolerance: Some(1e-6),
            step_size: Some(0.01),
        }),
        model_variables,
        model_structure,
    }
}
