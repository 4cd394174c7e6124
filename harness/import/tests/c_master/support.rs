//! Test FMUs for the master and CLI tests: `block.c` compiled with the system `cc`, zipped with
//! a generated modelDescription.xml, plus deliberately broken archives.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

pub fn c_source() -> PathBuf {
    // Next to this file, which the harness app's CLI tests include too: `file!()` is relative to
    // the workspace root, the first ancestor of the including crate that holds Cargo.lock.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|d| d.join("Cargo.lock").is_file())
        .expect("the workspace root");
    root.join(file!()).with_file_name("block.c")
}

/// Compiles block.c into a shared library with extra `-D` flags.
pub fn compile(flags: &[&str], out: &Path) -> Vec<u8> {
    let output = Command::new("cc")
        .args(["-shared", "-fPIC", "-O1", "-Wall", "-Wextra", "-o"])
        .arg(out)
        .arg(c_source())
        .args(flags)
        .arg("-lm")
        .output()
        .expect("run the system C compiler `cc`");
    assert!(
        output.status.success(),
        "cc failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    std::fs::read(out).expect("read the compiled library")
}

/// The modelDescription.xml of block.c.
pub fn block_xml(model_identifier: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Block" guid="{{block-1}}"
  description="gain or accumulator for the master tests" generationTool="harness tests">
  <CoSimulation modelIdentifier="{model_identifier}" canHandleVariableCommunicationStepSize="true"/>
  <TypeDefinitions>
    <SimpleType name="BlockMode">
      <Enumeration><Item name="gain" value="1"/><Item name="accumulate" value="2"/></Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="k" valueReference="2" causality="parameter" variability="fixed"><Real start="2"/></ScalarVariable>
    <ScalarVariable name="y0" valueReference="3" causality="parameter" variability="fixed"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="fail_at" valueReference="4" causality="parameter" variability="fixed"><Real start="-1" unit="s"/></ScalarVariable>
    <ScalarVariable name="required_step" valueReference="5" causality="parameter" variability="fixed"><Real start="0" unit="s"/></ScalarVariable>
    <ScalarVariable name="clock" valueReference="6" causality="output" variability="discrete" initial="calculated"><Real unit="s"/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="0" causality="parameter" variability="fixed"><Enumeration declaredType="BlockMode" start="1"/></ScalarVariable>
    <ScalarVariable name="steps" valueReference="1" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <ScalarVariable name="fail_status" valueReference="2" causality="parameter" variability="fixed"><Integer start="3"/></ScalarVariable>
    <ScalarVariable name="n_in" valueReference="3" causality="input" variability="discrete"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="positive" valueReference="0" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <ScalarVariable name="label" valueReference="0" causality="parameter" variability="fixed"><String start="block"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2"/><Unknown index="7"/><Unknown index="9"/><Unknown index="12"/></Outputs>
    <InitialUnknowns><Unknown index="2"/><Unknown index="7"/><Unknown index="9"/><Unknown index="12"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"#
    )
}

pub fn write_zip(path: &Path, entries: &[(&str, &[u8])]) {
    let file = std::fs::File::create(path).expect("create the zip");
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default();
    for (name, data) in entries {
        zip.start_file(*name, options).expect("zip entry");
        zip.write_all(data).expect("zip data");
    }
    zip.finish().expect("finish the zip");
}

/// `dir/<file>.fmu` with block.c built with `flags`, the given XML and binary path.
pub fn fmu_from(
    dir: &Path,
    file: &str,
    xml: &str,
    binary_entry: Option<&str>,
    flags: &[&str],
) -> PathBuf {
    let so = dir.join(format!("{file}.so"));
    let lib = compile(flags, &so);
    let path = dir.join(format!("{file}.fmu"));
    let mut entries: Vec<(&str, &[u8])> = vec![("modelDescription.xml", xml.as_bytes())];
    if let Some(b) = binary_entry {
        entries.push((b, &lib));
    }
    write_zip(&path, &entries);
    path
}

/// A good Block FMU at `dir/<file>.fmu`.
pub fn block_fmu(dir: &Path, file: &str) -> PathBuf {
    fmu_from(
        dir,
        file,
        &block_xml("Block"),
        Some("binaries/linux64/Block.so"),
        &[],
    )
}

/// Not a zip archive at all.
pub fn corrupt_fmu(dir: &Path) -> PathBuf {
    let p = dir.join("corrupt.fmu");
    std::fs::write(&p, b"PK\x03\x04 this is not really a zip archive").unwrap();
    p
}

/// A zip with an entry that escapes the extraction folder.
pub fn zip_slip_fmu(dir: &Path) -> PathBuf {
    let p = dir.join("zipslip.fmu");
    let xml = block_xml("Block");
    write_zip(
        &p,
        &[
            ("modelDescription.xml", xml.as_bytes()),
            ("../evil.txt", b"escaped"),
        ],
    );
    p
}

/// modelDescription.xml that is not well-formed XML.
pub fn bad_xml_fmu(dir: &Path) -> PathBuf {
    let p = dir.join("badxml.fmu");
    write_zip(
        &p,
        &[(
            "modelDescription.xml",
            b"<fmiModelDescription fmiVersion=\"2.0\" <ModelVariables>",
        )],
    );
    p
}

/// modelDescription.xml without the required `guid`.
pub fn no_guid_fmu(dir: &Path) -> PathBuf {
    let p = dir.join("noguid.fmu");
    let xml = block_xml("Block").replace(r#" guid="{block-1}""#, "");
    write_zip(&p, &[("modelDescription.xml", xml.as_bytes())]);
    p
}

/// No binaries/linux64 (only a win64 DLL entry).
pub fn no_binary_fmu(dir: &Path) -> PathBuf {
    let p = dir.join("nobinary.fmu");
    let xml = block_xml("Block");
    write_zip(
        &p,
        &[
            ("modelDescription.xml", xml.as_bytes()),
            ("binaries/win64/Block.dll", b"MZ"),
        ],
    );
    p
}

/// fmi2GetRealStatus missing from the binary.
pub fn missing_symbol_fmu(dir: &Path) -> PathBuf {
    fmu_from(
        dir,
        "nosymbol",
        &block_xml("Block"),
        Some("binaries/linux64/Block.so"),
        &["-DOMIT_GET_REAL_STATUS"],
    )
}

/// Reads a CSV written by the harness: header names and rows of raw fields.
pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("a header line")
        .split(',')
        .map(|s| s.trim_matches('"').to_string())
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}
