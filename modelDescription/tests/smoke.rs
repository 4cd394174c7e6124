use model_description::*;

#[test]
fn smoke_round_trip() {
    let mut md = ModelDescription {
        model_name: "M".into(),
        guid: "{g}".into(),
        co_simulation: Some(CoSimulation::new("m")),
        ..Default::default()
    };
    md.model_variables.push(ScalarVariable::real(
        "x",
        0,
        Causality::Output,
        Variability::Continuous,
        None,
        None,
    ));
    md.model_variables.push(ScalarVariable::boolean(
        "b",
        0,
        Causality::Parameter,
        Variability::Fixed,
        Some(true),
    ));
    md.model_structure = md.derived_model_structure();
    let xml = md.to_xml();
    println!("{xml}");
    let back = ModelDescription::from_xml(&xml).unwrap();
    assert_eq!(back, md);
}
