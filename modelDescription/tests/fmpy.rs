//! Cross-check against fmpy 0.3.32's validator (XSD schema plus its FMI rules). Needs the project
//! venv (`scripts/test` creates it), so it is opt-in: `cargo test -p model-description -- --ignored`.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use model_description::ModelDescription;

const VALIDATE: &str = r#"
import sys
from fmpy.model_description import read_model_description, ValidationError
try:
    read_model_description(sys.argv[1], validate=True, validate_variable_names=True,
                           validate_model_structure=True)
except ValidationError as e:
    print("\n".join(e.problems))
    sys.exit(1)
"#;

fn python() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python")
}

/// fmpy's problems for this XML text, empty when it is valid.
fn fmpy_problems(name: &str, xml: &str) -> String {
    let dir = std::env::temp_dir().join(format!(
        "model-description-fmpy-{}-{name}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.xml"));
    std::fs::write(&path, xml).unwrap();
    let out = Command::new(python())
        .arg("-c")
        .arg(VALIDATE)
        .arg(&path)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python().display()));
    std::fs::remove_dir_all(&dir).ok();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(out.status.success(), text.trim().is_empty(), "{text}");
    text
}

#[test]
#[ignore = "needs fmpy in /work/main/.venv"]
fn fmpy_accepts_the_generated_full_description() {
    let xml = common::full().to_xml();
    assert_eq!(fmpy_problems("full", &xml), "", "{xml}");
}

#[test]
#[ignore = "needs fmpy in /work/main/.venv"]
fn fmpy_accepts_the_rewritten_bouncing_ball() {
    let md = ModelDescription::from_xml(include_str!("data/BouncingBall.xml")).unwrap();
    assert_eq!(fmpy_problems("bouncing_ball", &md.to_xml()), "");
}

#[test]
#[ignore = "needs fmpy in /work/main/.venv"]
fn fmpy_agrees_on_broken_descriptions() {
    use common::{full, idx, real_mut, var_mut};
    type Break = fn(&mut ModelDescription);
    // Rules both validators have; `needle` is a piece of fmpy's message.
    let cases: [(&str, Break, &str); 6] = [
        (
            "no_start",
            |md| real_mut(md, idx::MASS).start = None,
            "\"mass\"",
        ),
        (
            "unit",
            |md| real_mut(md, idx::MASS).unit = Some("lb".into()),
            "\"lb\"",
        ),
        (
            "initial_unknowns",
            |md| {
                md.model_structure
                    .initial_unknowns
                    .retain(|u| u.index != idx::K_CALC)
            },
            "InitialUnknowns",
        ),
        (
            "outputs",
            |md| {
                md.model_structure.outputs.pop();
            },
            "Outputs",
        ),
        (
            "names",
            |md| var_mut(md, idx::CAL).name = "mass".into(),
            "not unique",
        ),
        (
            "date",
            |md| md.generation_date_and_time = Some("2024-05-01 12:00".into()),
            "generationDateAndTime",
        ),
    ];
    for (name, f, needle) in cases {
        let mut md = full();
        f(&mut md);
        assert_eq!(md.check().len(), 1, "{name}: {:#?}", md.check());
        let problems = fmpy_problems(name, &md.to_xml());
        assert!(problems.contains(needle), "{name}: {problems}");
    }
}
