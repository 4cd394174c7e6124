//! Crafted FMUs for the extraction, description-check and fuzz tests: the C FMU of
//! tests/c/dahlquist.c compiled once per test binary, any description, any extra entries.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The Dahlquist description with `id` as modelName and modelIdentifier.
pub fn xml(id: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{id}" guid="{{dahlquist-1}}">
  <CoSimulation modelIdentifier="{id}" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.125"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="2" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/></Outputs>
  </ModelStructure>
</fmiModelDescription>
"#
    )
}

/// The compiled tests/c/dahlquist.c (once per test binary).
pub fn binary() -> &'static [u8] {
    static SO: OnceLock<Vec<u8>> = OnceLock::new();
    SO.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("d.so");
        // Relative to this file, so the harness crate's tests can include it too: file!() is
        // relative to the workspace root, an ancestor of the crate's folder.
        let this = Path::new(file!());
        let root = Path::new(env!("CARGO_MANIFEST_DIR"))
            .ancestors()
            .find(|a| a.join(this).is_file())
            .expect("the workspace root");
        let src = root.join(this).parent().unwrap().join("../c/dahlquist.c");
        let o = Command::new("cc")
            .args(["-shared", "-fPIC", "-O1", "-o"])
            .arg(&out)
            .arg(src)
            .arg("-lm")
            .output()
            .expect("run the system C compiler `cc`");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read(out).unwrap()
    })
}

/// Writes a deflated zip archive with these entries to `path`.
pub fn write_zip(path: &Path, entries: &[(&str, &[u8])]) {
    let file = std::fs::File::create(path).unwrap();
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for (name, content) in entries {
        if name.ends_with('/') {
            zip.add_directory(*name, options).unwrap();
        } else {
            zip.start_file(*name, options).unwrap();
            zip.write_all(content).unwrap();
        }
    }
    zip.finish().unwrap();
}

/// `<dir>/<name>.fmu` with `description`, the Dahlquist binary under the description's
/// identifier `id`, and `extra` entries.
pub fn fmu(
    dir: &Path,
    name: &str,
    id: &str,
    description: &str,
    extra: &[(&str, &[u8])],
) -> PathBuf {
    let path = dir.join(format!("{name}.fmu"));
    let so = format!("binaries/linux64/{id}.so");
    let mut entries: Vec<(&str, &[u8])> = vec![
        ("modelDescription.xml", description.as_bytes()),
        (&so, binary()),
    ];
    entries.extend_from_slice(extra);
    write_zip(&path, &entries);
    path
}
