//! Constraint identities, kinds and the life cycle (docs/DESIGN.md, §3.1, §3.3).
//!
//! The life cycle is explicit so that every transition is one recorded event and one
//! message: the target owns the state of a constraint it serves and tells the requester
//! each change through an [`Update`](crate::Update) (a message, so it is the mailbox's);
//! the requester only pauses, resumes and releases. This module names what a constraint
//! is and nothing else: failures and messages refer to it, it refers to none of them.

use std::fmt;

use serde::{Deserialize, Serialize};

/// Unique in a [`crate::System`]; also the `identifier` that `ensure` and `assert` return.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct ConstraintId(pub u64);

impl fmt::Display for ConstraintId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "#{}", self.0)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConstraintKind {
    /// Hold once, then the constraint is done.
    Make,
    /// Hold for as long as the requesting recipe runs.
    Ensure,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LifeState {
    /// Received; being decided, planned or executed.
    Pending,
    Holding,
    /// Kept, but the work that serves it is suspended (its requester asked).
    Paused,
    /// An ensure that stopped holding; the target is repairing it.
    TemporarilyFailed,
    HoldingAgain,
    /// A make that was reached.
    Succeeded,
    Failed,
    Released,
}

impl LifeState {
    /// Whether the constraint is still alive (not succeeded, failed or released).
    pub fn is_live(self) -> bool {
        !matches!(
            self,
            LifeState::Succeeded | LifeState::Failed | LifeState::Released
        )
    }

    /// Whether an ensure in this state currently holds.
    pub fn is_holding(self) -> bool {
        matches!(self, LifeState::Holding | LifeState::HoldingAgain)
    }
}
