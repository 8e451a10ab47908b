//! `roar-runtime`: what ROAR agents run on.
//!
//! `logic` is the logic engine of every agent (facts, rules, consistency, planning over
//! tasks). It knows nothing of agents, messages or tokio.

pub mod logic;
