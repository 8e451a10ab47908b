//! Compiles the shuttle's specs (`specs/`) into `OUT_DIR/shuttle.rs`; an error in the
//! specs stops the build with the compiler's diagnostics, and so does a warning.

fn main() -> Result<(), roarc::builder::BuildError> {
    roarc::Builder::new()
        .spec_dir("specs")
        .file_name("shuttle.rs")
        .warnings(roarc::Warnings::Deny) // or Cargo (the default: cargo:warning), Quiet
        .compile()?;
    Ok(())
}
