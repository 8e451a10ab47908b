//! What several test files share. Each file is a crate of its own that compiles this
//! module and uses part of it, hence the `dead_code` allowance.
#![allow(dead_code)]

pub mod processes;
