//! The dependency rules of the README's "Architecture", as Cargo facts: the controller never
//! depends on the truth plant (normal, build or dev dependencies, transitively), the physics and
//! the control know nothing of FMI, and the FMI layers know nothing of quadcopters.

use std::collections::{BTreeSet, HashMap};
use std::process::Command;

use serde_json::Value;

/// Every workspace package's declared dependencies (all kinds, all platforms) by name, from
/// `cargo metadata --no-deps`: it reads only the workspace manifests, so it needs neither the
/// network nor the registry packages of other platforms (CI is offline).
fn graph() -> HashMap<String, Vec<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run cargo metadata");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: Value = serde_json::from_slice(&out.stdout).expect("cargo metadata JSON");
    meta["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .map(|p| {
            let deps = p["dependencies"]
                .as_array()
                .expect("dependencies")
                .iter()
                .map(|d| d["name"].as_str().expect("a name").to_string())
                .collect();
            (p["name"].as_str().expect("a name").to_string(), deps)
        })
        .collect()
}

/// `root` and everything it depends on, transitively through the workspace; a registry crate
/// appears when a workspace crate names it.
fn closure(g: &HashMap<String, Vec<String>>, root: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut todo = vec![root.to_string()];
    while let Some(p) = todo.pop() {
        if seen.insert(p.clone()) {
            todo.extend(g.get(&p).into_iter().flatten().cloned());
        }
    }
    seen
}

#[track_caller]
fn assert_free_of(g: &HashMap<String, Vec<String>>, root: &str, banned: &[&str]) {
    let deps = closure(g, root);
    let hits: Vec<&&str> = banned.iter().filter(|b| deps.contains(**b)).collect();
    assert!(hits.is_empty(), "{root} depends on {hits:?}");
}

const QUADCOPTER: [&str; 8] = [
    "quad-model",
    "quad-plant",
    "quad-controller",
    "quad-sim",
    "quad-fmi",
    "quad-plant-fmu",
    "quad-controller-fmu",
    "study-metrics",
];
const FMI: [&str; 5] = [
    "fmi2-sys",
    "fmi2-export",
    "fmi2-import",
    "model-description",
    "libloading",
];

#[test]
fn the_controller_never_sees_the_truth_plant() {
    let g = graph();
    assert_free_of(
        &g,
        "quad-controller",
        &["quad-plant", "quad-sim", "study-metrics"],
    );
    assert!(closure(&g, "quad-controller").contains("quad-model"));
}

#[test]
fn physics_and_control_know_nothing_of_fmi() {
    let g = graph();
    for c in [
        "quad-model",
        "quad-plant",
        "quad-controller",
        "quad-sim",
        "study-metrics",
        "dense-qp",
    ] {
        assert_free_of(&g, c, &FMI);
    }
}

/// The QP solver is generic: it knows neither quadcopters nor FMI.
#[test]
fn the_qp_solver_is_generic() {
    let g = graph();
    let mut banned = QUADCOPTER.to_vec();
    banned.extend(FMI);
    assert_free_of(&g, "dense-qp", &banned);
    assert!(closure(&g, "quad-controller").contains("dense-qp"));
}

#[test]
fn the_fmi_layers_know_nothing_of_quadcopters() {
    let g = graph();
    for c in [
        "fmi2-sys",
        "fmi2-export",
        "fmi2-import",
        "model-description",
    ] {
        assert_free_of(&g, c, &QUADCOPTER);
    }
}

#[test]
fn the_harness_knows_the_fmus_only_through_the_c_abi() {
    let g = graph();
    assert_free_of(
        &g,
        "harness",
        &[
            "quad-plant",
            "quad-controller",
            "quad-sim",
            "quad-plant-fmu",
            "quad-controller-fmu",
        ],
    );
}
