//! docs/fmu-interface.md lists every variable of the QuadController FMU exactly as its
//! declaration (and so its modelDescription.xml) has it. `UPDATE_DOCS=1` regenerates the table.

use fmi2_export::Model;
use std::path::Path;

#[test]
fn the_interface_document_lists_the_declared_variables() {
    let doc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/fmu-interface.md");
    let table = QuadController::QuadControllerFmu::declaration()
        .unwrap_or_else(|e| panic!("{e}"))
        .markdown_table();
    let update = std::env::var_os("UPDATE_DOCS").is_some();
    fmi2_export::sync_generated_section(&doc, "QuadController variables", &table, update)
        .unwrap_or_else(|e| panic!("{e}"));
}

/// The FMU ships none of the project's documents: its modelDescription.xml and its
/// documentation/index.html cite none of them (no `docs/...`, no section sign).
#[test]
fn the_fmu_speaks_for_itself() {
    let d = QuadController::QuadControllerFmu::declaration().unwrap_or_else(|e| panic!("{e}"));
    let html = d.documentation_html(QuadController::QuadControllerFmu::usage_html());
    for (what, text) in [
        ("modelDescription.xml", d.xml()),
        ("index.html", html.as_str()),
    ] {
        for cited in ["docs/", "§", "design.md", "README"] {
            assert!(!text.contains(cited), "{what} cites {cited}: {}", {
                let i = text.find(cited).unwrap();
                &text[i.saturating_sub(80)..(i + 40).min(text.len())]
            });
        }
    }
}
