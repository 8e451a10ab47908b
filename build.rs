//! Compiles the rover's specs (`specs/`) into `OUT_DIR/rover.rs` with roarc's build API;
//! an error in the specs stops the build with the rendered diagnostics, and so does a
//! warning: the rover's specs are kept free of them.
//!
//! The rover's specs only: the compiler's test cases are generated and compiled by the
//! test-only crate `codegen-cases/`, so that building the rover builds no test case.

fn main() -> Result<(), roarc::builder::BuildError> {
    roarc::Builder::new()
        .spec_dir("specs")
        .file_name("rover.rs")
        .warnings(roarc::Warnings::Deny)
        .compile()?;
    Ok(())
}
