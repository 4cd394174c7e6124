//! Compiles the C shim that formats the FMU's variadic log messages (csrc/logger.c).
//! Formatting a C varargs list needs `vsnprintf`; stable Rust cannot walk a `va_list`.

fn main() {
    println!("cargo:rerun-if-changed=csrc/logger.c");
    cc::Build::new()
        .file("csrc/logger.c")
        .warnings(true)
        .extra_warnings(true)
        .compile("harness_logger");
}
