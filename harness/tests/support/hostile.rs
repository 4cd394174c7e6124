//! Hostile Block FMUs (tests/c/hostile.c compiled with the Block FMU of the importer's tests)
//! and the harness binary run on them.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

#[path = "../../import/tests/c_master/support.rs"]
pub mod support;

/// `dir/<file>.fmu`: the Block FMU whose binary misbehaves as `flag` says (see hostile.c).
pub fn hostile_fmu(dir: &Path, file: &str, flag: &str) -> PathBuf {
    let so = dir.join(format!("{file}.so"));
    let hostile = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/hostile.c");
    let out = Command::new("cc")
        .args(["-shared", "-fPIC", "-O1", "-Wall", "-Wextra", "-o"])
        .arg(&so)
        .arg(support::c_source())
        .arg(&hostile)
        .args([
            "-Dfmi2Instantiate=block_fmi2Instantiate",
            "-Dfmi2DoStep=block_fmi2DoStep",
            flag,
            "-lm",
        ])
        .output()
        .expect("run the system C compiler `cc`");
    assert!(
        out.status.success(),
        "cc failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lib = std::fs::read(&so).unwrap();
    let path = dir.join(format!("{file}.fmu"));
    let xml = support::block_xml("Block");
    support::write_zip(
        &path,
        &[
            ("modelDescription.xml", xml.as_bytes()),
            ("binaries/linux64/Block.so", &lib),
        ],
    );
    path
}

/// A system of one FMU at `fmu`, 100 steps of 0.1 s.
pub fn one_fmu_system(dir: &Path, fmu: &Path) -> PathBuf {
    let toml = format!(
        "stop = 10.0\nstep = 0.1\n[[fmu]]\nname = \"block\"\npath = {:?}\n",
        fmu.to_str().unwrap()
    );
    let p = dir.join(format!(
        "{}.toml",
        fmu.file_stem().unwrap().to_str().unwrap()
    ));
    std::fs::write(&p, toml).unwrap();
    p
}

/// The harness binary with its temporary folders in `tmp` (to see what it leaves behind).
pub fn harness(tmp: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_harness"));
    c.env("TMPDIR", tmp);
    c
}

/// What is left in `tmp`.
pub fn leftovers(tmp: &Path) -> Vec<String> {
    std::fs::read_dir(tmp)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

pub fn csv_rows(path: &Path) -> usize {
    support::read_csv(path).1.len()
}
