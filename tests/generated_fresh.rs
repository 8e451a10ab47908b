//! `generated/rover.rs` is the checked-in copy of what `build.rs` emits for `specs/`, so
//! that people can read and review the generated code. This test fails when the copy is
//! stale, and says how to refresh it.

use std::path::Path;

/// The generated code compiles against the runtime even before the rover uses it.
#[allow(dead_code)]
mod rover {
    include!(concat!(env!("OUT_DIR"), "/rover.rs"));
}

const REFRESH: &str = "cargo run -p roarc -- build specs -o generated/rover.rs";
/// Set to refresh the copy from this test instead (works when `specs/` does not exist).
const REFRESH_VAR: &str = "ROAR_REFRESH_GENERATED";

#[test]
fn the_checked_in_generated_code_is_what_build_rs_emits() {
    let emitted = include_str!(concat!(env!("OUT_DIR"), "/rover.rs"));
    let copy_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("generated/rover.rs");
    let copy = std::fs::read_to_string(&copy_path).unwrap_or_default();
    if copy == emitted {
        return;
    }
    if std::env::var_os(REFRESH_VAR).is_some() {
        std::fs::write(&copy_path, emitted).expect("generated/rover.rs is writable");
        return;
    }
    let first_difference = copy
        .lines()
        .zip(emitted.lines())
        .position(|(a, b)| a != b)
        .unwrap_or_else(|| copy.lines().count().min(emitted.lines().count()))
        + 1;
    panic!(
        "generated/rover.rs is stale (first difference at line {first_difference}).\n\
         Refresh it with:\n    {REFRESH}\n\
         (or `{REFRESH_VAR}=1 cargo test --test generated_fresh`), then review and commit it."
    );
}
