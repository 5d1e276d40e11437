//! Builds the C logger shim (csrc/logger_shim.c): FMI's logger callback is
//! variadic, which stable Rust cannot define.

fn main() {
    println!("cargo:rerun-if-changed=csrc/logger_shim.c");
    cc::Build::new()
        .file("csrc/logger_shim.c")
        .warnings(true)
        .extra_warnings(true)
        .compile("rsddpg_harness_logger_shim");
}
