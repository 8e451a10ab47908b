//! The generated code of every test spec set compiles against the runtime: `build.rs`
//! generates the golden `ok` cases (`tests/golden/ok`) and the codegen cases
//! (`tests/codegen/cases`) into `OUT_DIR`, and this test crate includes them all, so a
//! generated module that does not compile (or warns, under `-D warnings`) fails the
//! build of this test. The tests below then build each case's models and check what a
//! user relies on: names, kinds, tasks and recipes as the spec declares them.

#[allow(dead_code)]
mod cases {
    include!(concat!(env!("OUT_DIR"), "/codegen_cases.rs"));
}

mod models;
mod operators;
