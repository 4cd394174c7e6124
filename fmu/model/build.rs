//! Turns `data/paper.toml` (the paper's printed figures and the study protocol, the one source
//! of these numbers, also read by the Python scripts) into Rust constants: one module per TOML
//! table, one `const` per key, named in upper case (`[table1.attitude] T_min` becomes
//! `paper::table1::attitude::T_MIN`). Floats print in their shortest round-trip form, so every
//! constant has the exact bits of the value the file states.

use std::fmt::Write as _;
use std::path::PathBuf;

fn main() {
    let src = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("set by cargo"))
        .join("data/paper.toml");
    println!("cargo::rerun-if-changed={}", src.display());
    let text = std::fs::read_to_string(&src)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", src.display()));
    let table: toml::Table = text
        .parse()
        .unwrap_or_else(|e| panic!("{} is not valid TOML: {e}", src.display()));
    let mut out = String::new();
    emit_table(&mut out, &table, "");
    let dest = PathBuf::from(std::env::var("OUT_DIR").expect("set by cargo")).join("paper.rs");
    std::fs::write(&dest, out).unwrap_or_else(|e| panic!("cannot write {}: {e}", dest.display()));
}

fn emit_table(out: &mut String, table: &toml::Table, path: &str) {
    for (key, value) in table {
        let here = format!("{path}{key}");
        match value {
            toml::Value::Table(t) => {
                writeln!(out, "pub mod {key} {{").unwrap();
                emit_table(out, t, &format!("{here}."));
                writeln!(out, "}}").unwrap();
            }
            v => {
                let (ty, lit) = rust_const(v, &here);
                writeln!(out, "/// `{here}` of data/paper.toml.").unwrap();
                writeln!(out, "pub const {}: {ty} = {lit};", key.to_uppercase()).unwrap();
            }
        }
    }
}

/// The Rust type and literal of a TOML value: floats, integers (as `usize`), strings and
/// (nested) arrays of one of these.
fn rust_const(v: &toml::Value, at: &str) -> (String, String) {
    match v {
        toml::Value::Float(x) => ("f64".into(), format!("{x:?}")),
        toml::Value::Integer(i) => {
            let n = usize::try_from(*i).unwrap_or_else(|_| panic!("{at}: {i} is not a count"));
            ("usize".into(), n.to_string())
        }
        toml::Value::String(s) => ("&str".into(), format!("{s:?}")),
        toml::Value::Array(items) => {
            let parts: Vec<(String, String)> = items.iter().map(|i| rust_const(i, at)).collect();
            let ty = parts
                .first()
                .map(|p| p.0.clone())
                .unwrap_or_else(|| panic!("{at}: empty arrays have no type"));
            assert!(parts.iter().all(|p| p.0 == ty), "{at}: mixed element types");
            let lits: Vec<&str> = parts.iter().map(|p| p.1.as_str()).collect();
            (
                format!("[{ty}; {}]", parts.len()),
                format!("[{}]", lits.join(", ")),
            )
        }
        other => panic!("{at}: unsupported value {other}"),
    }
}
