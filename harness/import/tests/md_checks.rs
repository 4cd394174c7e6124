//! The FMI 2.0 rules applied at load, on crafted modelDescriptions: what makes a description
//! ambiguous or unusable is refused with every problem named, the rest opens with warnings.

mod support;

use fmi2_import::fmu::{Fmu, FmuError, OpenOptions};
use tempfile::TempDir;

const VARS: &str = r#"    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="2" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
"#;

/// The Dahlquist description with `f` applied to its text.
fn open(f: impl Fn(String) -> String) -> Result<Fmu, FmuError> {
    let dir = TempDir::new().unwrap();
    let xml = f(support::xml("D"));
    let path = support::fmu(dir.path(), "D", "D", &xml, &[]);
    Fmu::open_with(&path, &OpenOptions::default())
}

fn refused(f: impl Fn(String) -> String) -> Vec<String> {
    match open(f) {
        Ok(fmu) => panic!("opened, warnings {:?}", fmu.warnings()),
        Err(FmuError::InvalidModelDescription { problems, .. }) => problems,
        Err(other) => panic!("{other:?}"),
    }
}

#[test]
fn the_crafted_description_is_valid() {
    let fmu = open(|x| x).unwrap();
    assert!(fmu.warnings().is_empty(), "{:?}", fmu.warnings());
    assert_eq!(support::xml("D").matches(VARS).count(), 1);
}

#[test]
fn duplicate_names_are_refused() {
    let problems = refused(|x| x.replace(r#"name="k""#, r#"name="x""#));
    assert_eq!(
        problems,
        ["ScalarVariable 'x': name is not unique (also ScalarVariable #1)"]
    );
}

#[test]
fn a_start_value_that_overflows_a_double_is_refused() {
    for (text, shown) in [
        ("1e999", "inf"),
        ("-1e999", "-inf"),
        ("NaN", "NaN"),
        ("INF", "inf"),
    ] {
        let problems = refused(|x| {
            x.replace(
                r#"initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="k""#,
                &format!(
                    r#"initial="exact"><Real start="{text}"/></ScalarVariable>
    <ScalarVariable name="k""#
                ),
            )
        });
        assert_eq!(
            problems,
            [format!("ScalarVariable 'x': start={shown} is not finite")],
            "{text}"
        );
    }
}

#[test]
fn model_structure_indices_out_of_range_are_refused() {
    let problems = refused(|x| {
        x.replace(
            r#"<Outputs><Unknown index="1"/></Outputs>"#,
            r#"<Outputs><Unknown index="1" dependencies="3 9"/><Unknown index="4"/></Outputs>"#,
        )
    });
    assert_eq!(
        problems,
        [
            "ModelStructure/Outputs/Unknown index=1: dependency 9 is out of range 1..=3",
            "ModelStructure/Outputs/Unknown index=4: index out of range 1..=3 (1-based into ModelVariables)",
        ]
    );
    // The error names the FMU and says what breaks.
    let err =
        open(|x| x.replace(r#"<Unknown index="1"/>"#, r#"<Unknown index="0"/>"#)).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("D.fmu: modelDescription.xml breaks FMI 2.0: "),
        "{text}"
    );
    assert!(text.contains("index=0: index out of range"), "{text}");
}

#[test]
fn aliases_are_legal_but_not_with_two_start_values() {
    // y reads x's value under a second name: FMI 2.0 allows it.
    let alias = |start: &str| {
        let start = start.to_string();
        move |x: String| {
            x.replace(
                "  </ModelVariables>",
                &format!(
                    r#"    <ScalarVariable name="y" valueReference="0" causality="output" variability="continuous" initial="calculated"><Real{start}/></ScalarVariable>
  </ModelVariables>"#
                ),
            )
            .replace(
                r#"<Outputs><Unknown index="1"/></Outputs>"#,
                r#"<Outputs><Unknown index="1"/><Unknown index="4"/></Outputs><InitialUnknowns><Unknown index="4"/></InitialUnknowns>"#,
            )
        }
    };
    let fmu = open(alias("")).unwrap();
    assert!(fmu.warnings().is_empty(), "{:?}", fmu.warnings());
    assert_eq!(fmu.vr_of("y").unwrap(), fmu.vr_of("x").unwrap());
    // Two start values for one value: which one holds?
    let problems = refused(|x| {
        alias(r#" start="2""#)(x)
            .replace(r#"initial="calculated"><Real"#, r#"initial="exact"><Real"#)
    });
    assert_eq!(
        problems,
        [
            "ScalarVariable 'y': aliases of valueReference 0 of type Real ('x', 'y') have more than one start value: at most one variable of an alias set may have one"
        ]
    );
    // The same number in another type's space is no alias at all.
    let fmu = open(|x| {
        x.replace(
            "  </ModelVariables>",
            r#"    <ScalarVariable name="n" valueReference="0" causality="parameter" variability="fixed"><Integer start="3"/></ScalarVariable>
  </ModelVariables>"#,
        )
    })
    .unwrap();
    assert!(fmu.warnings().is_empty(), "{:?}", fmu.warnings());
}

#[test]
fn what_an_importer_can_work_around_opens_with_warnings() {
    let fmu = open(|x| {
        x.replace(
            r#"guid="{dahlquist-1}""#,
            r#"guid="{dahlquist-1}" generationDateAndTime="yesterday""#,
        )
        .replace(r#"<Outputs><Unknown index="1"/></Outputs>"#, "")
        .replace(r#"<Real start="0"/>"#, r#"<Real start="0" unit="N"/>"#)
    })
    .unwrap();
    assert_eq!(
        fmu.warnings(),
        [
            "modelDescription.xml: fmiModelDescription: generationDateAndTime 'yesterday' is not an xs:dateTime (e.g. 2024-05-01T12:00:00Z)",
            "modelDescription.xml: ScalarVariable 'u': unit 'N' is not declared in UnitDefinitions",
            "modelDescription.xml: ScalarVariable 'x' (index 1) is missing from ModelStructure/Outputs",
        ]
    );
    // It runs.
    let mut inst = fmu.instantiate("w", false).unwrap();
    inst.setup_experiment(0.0, None, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    inst.do_step(0.0, 0.125).unwrap();
}

#[test]
fn many_problems_are_all_kept_and_the_message_stays_short() {
    let problems = refused(|x| {
        x.replace(r#"start="1""#, r#"start="1e999""#)
            .replace(r#"start="0""#, r#"start="1e999""#)
            .replace(r#"name="k""#, r#"name="x""#)
            .replace(r#"name="u""#, r#"name="x""#)
            .replace(r#"<Unknown index="1"/>"#, r#"<Unknown index="7"/>"#)
    });
    assert_eq!(problems.len(), 6, "{problems:#?}");
    let err = open(|x| {
        x.replace(r#"start="1""#, r#"start="1e999""#)
            .replace(r#"start="0""#, r#"start="1e999""#)
            .replace(r#"name="k""#, r#"name="x""#)
            .replace(r#"name="u""#, r#"name="x""#)
            .replace(r#"<Unknown index="1"/>"#, r#"<Unknown index="7"/>"#)
    })
    .unwrap_err();
    assert!(err.to_string().ends_with("; and 1 more"), "{err}");
}
