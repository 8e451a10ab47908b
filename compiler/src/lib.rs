//! `roarc`: the compiler of the ROAR specification language.
//!
//! The core is IO-free and runs in one direction, one module per representation:
//! `source` (bytes of a spec set) → `syntax` (tokens with logos, an AST with spans with
//! lalrpop) → `check` (names resolved, types checked, a typed `model`) → Rust (later:
//! code generation). Every phase reports into one [`diagnostics::Diagnostics`] sink and
//! keeps going; a later phase runs on whatever the earlier one could recover. The CLI
//! (`main.rs`) and the tests are thin shells that read files and print diagnostics.

pub mod builder;
pub mod check;
pub mod codegen;
pub mod diagnostics;
pub mod driver;
pub mod graph;
pub mod model;
pub mod source;
pub mod syntax;

pub use builder::{Builder, Warnings};
