//! What several test files share. Each file is a crate of its own that compiles this
//! module and uses part of it, hence the `dead_code` allowance.
#![allow(dead_code)]

pub mod processes;

/// The seed a `replay_one_seed` test replays: `ROAR_FAULT_SEED`, which its campaign's
/// failure message names.
pub fn replayed_seed() -> u64 {
    std::env::var("ROAR_FAULT_SEED")
        .expect("ROAR_FAULT_SEED=<seed>")
        .parse()
        .expect("ROAR_FAULT_SEED is a number")
}
