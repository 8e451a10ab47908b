//! The ROAR rover: the functional layer of the paper's outdoor rover (section 2.2,
//! Figure 1), simulated.
//!
//! The decisional layer (the resource agents generated from `specs/`) and the mission
//! CLI drive this layer through action traits; everything here is plain, synchronous,
//! seeded Rust so that a mission on a virtual clock is reproducible bit for bit.
//! See [`sim`] for the model and its simplifications.

pub mod agents;
pub mod campaign;
pub mod cli;
#[cfg(feature = "zenoh")]
pub mod distributed;
pub mod mission;
pub mod report;
pub mod sim;
