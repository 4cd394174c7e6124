//! The scenario catalogue (harness/scenarios/, docs/scenarios.md): every file parses, and every
//! value it sets names an existing variable of the FMUs and is a valid value of its type (an
//! enumeration item, a number for a Real, ...), checked against the packaged FMUs'
//! modelDescriptions as the master checks them.

use std::sync::Arc;

use fmi2_import::Fmu;
use fmi2_import::master::typed_value;
use harness::scenario::{self, Scenario};
use harness::study::{CONTROLLERS, RunSpec};

#[test]
fn every_catalogue_file_parses_and_names_existing_variables() {
    let root = harness::package::workspace_root();
    if harness::package::is_stale(&root).unwrap() {
        harness::package::package(&harness::package::PackageOptions::new(root.clone()))
            .unwrap_or_else(|e| panic!("packaging the FMUs: {e}"));
    }
    let dir = harness::package::fmu_dir(&root);
    let controller = Fmu::open(&dir.join("QuadController.fmu")).expect("controller FMU");
    let plant = Fmu::open(&dir.join("Quadcopter.fmu")).expect("plant FMU");
    let catalogue = scenario::catalogue(&scenario::catalogue_dir()).expect("the catalogue");
    assert!(catalogue.len() >= 14, "{} scenarios", catalogue.len());
    let mut problems = Vec::new();
    for s in catalogue {
        let s = Arc::new(s);
        let controllers = s.controllers.clone().unwrap_or_default();
        for c in &controllers {
            if !CONTROLLERS.contains(&c.as_str()) {
                problems.push(format!("{}: unknown controller {c}", s.name));
            }
        }
        for spec in RunSpec::all_of(&s, None, None).expect("runs") {
            for (r, lit) in spec.overrides() {
                let fmu = if r.fmu == "controller" {
                    &controller
                } else {
                    &plant
                };
                let md = fmu.model_description();
                match md.variable(&r.var) {
                    None => problems.push(format!("{}: {r} does not exist", s.name)),
                    Some(v) => {
                        if let Err(e) = typed_value(md, v, &lit) {
                            problems.push(format!("{}: {r} = {lit}: {e}", s.name));
                        }
                    }
                }
            }
        }
        for b in s.bindings() {
            for end in [&b.from, &b.to] {
                let fmu = if end.fmu == "controller" {
                    &controller
                } else {
                    &plant
                };
                if fmu.model_description().variable(&end.var).is_none() {
                    problems.push(format!("{}: binding {b}: {end} does not exist", s.name));
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_paper_files_are_the_paper_scenarios() {
    for n in [1, 2] {
        let s = Scenario::from_file(&scenario::catalogue_dir().join(format!("paper_{n}.toml")))
            .expect("the paper's scenario");
        assert_eq!(s.paper, Some(n));
        assert_eq!((s.duration, s.step), (10.0, 0.01));
        assert!(s.waypoints.is_none(), "the controller's default waypoints");
        assert_eq!(s.offset, [0.0; 3]);
        assert!(s.plant.is_empty() && s.controller.is_empty());
    }
}
