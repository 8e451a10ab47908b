//! `roar-runtime`: what ROAR agents run on.
//!
//! - [`logic`]: the logic engine of every agent (facts, rules, consistency, planning
//!   over tasks). It knows nothing of agents, messages or tokio. Its [`ops`] are the
//!   language's operators for the interpreter, the engine and generated code alike.
//! - [`model`]: an agent's static model, the shape generated code emits.
//! - [`context`]: the recipe context, one method per body statement; [`action`]: what
//!   an action works with (its agent's variables, its pause and cancellation).
//! - [`System`]: agents running in one process, and the mission's requests.
//! - [`transport`]: the same agents over several processes (Zenoh, `zenoh` feature).
//! - [`failure`], [`record`]: failure trees and error contexts; decision events, their
//!   JSON-lines recording and the constraint graph rebuilt from them.
//! - [`goal`]: typed goals, the terms a mission builds from the generated handles
//!   (`pos::current().eq(..)`), checked by rustc.
//! - [`spec`]: what generated code needs beside the model ([`spec::SpecValue`], the
//!   conversions of a spec's types to [`Value`]s), and [`serde`], re-exported so that
//!   the generated types derive it with no dependency of the user's crate but this one.
//!
//! The actor itself (`agent`), what agents say to each other (`mailbox`) and the
//! registry they share (`directory`) are internal: generated code only sees models,
//! contexts and the system. The module map, and the rule that no module imports one
//! that imports it back, are in ARCHITECTURE.md (`tests/layers.rs` checks the rule).

pub mod action;
mod agent;
pub mod constraint;
pub mod context;
pub mod description;
mod directory;
pub mod expr;
pub mod failure;
pub mod faults;
pub mod goal;
mod mailbox;
mod mission;
pub mod model;
pub mod reasoner;
pub mod record;
pub mod remote;
mod schema;
pub mod spec;
pub mod system;
pub mod timeline;
pub mod transport;

pub use action::ActionContext;
pub use constraint::{ConstraintId, ConstraintKind, LifeState};
pub use context::{AgentError, Bindings, RecipeContext, Retry, Within};
pub use expr::{Domain, Expr, VarRef};
pub use failure::{ErrorContext, Failure, FailureKind, NameKind};
pub use goal::{Goal, Term};
pub use mailbox::{LiveConstraint, Update};
pub use model::{
    AgentModel, Condition, ModelError, RecipeDecl, RecipeId, RuleDecl, TaskDecl, TaskId, VarKind,
    recipe,
};
pub use record::{ConstraintGraph, Event, Record, Recorder};
/// The logic engine, its own crate: it depends on neither tokio nor this runtime.
pub use roar_logic as logic;
/// The language's operators and what they compute, which generated code calls.
pub use roar_logic::ops;
pub use roar_logic::value;
/// The serde generated types derive (`#[serde(crate = "::roar_runtime::serde")]`): a
/// crate with generated code depends on the runtime alone.
pub use serde;
pub use system::{MISSION, MissionConstraint, System};
pub use transport::{Link, TransportError, WireStats, ZenohConfig};
pub use value::{Opaque, Value};
