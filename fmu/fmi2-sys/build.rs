//! With the `logger` feature (importers), compiles the C shim that formats an FMU's variadic
//! log messages (csrc/logger.c): formatting a C varargs list needs `vsnprintf`, and stable Rust
//! cannot walk a `va_list`. The exporting side only calls the host's logger and needs no C.

fn main() {
    println!("cargo::rerun-if-changed=csrc/logger.c");
    #[cfg(feature = "logger")]
    cc::Build::new()
        .file("csrc/logger.c")
        .warnings(true)
        .extra_warnings(true)
        .compile("fmi2sys_logger");
}
