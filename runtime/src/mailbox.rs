//! The mailbox: what agents (and the mission) say to each other, and where they say it.
//!
//! An [`Inbox`] is the only way to reach an agent: its name and the sending half of an
//! unbounded channel (an agent's loop never waits on a peer, so a bounded channel could
//! only deadlock). [`Msg`] is everything a peer may send: a constraint ([`Request`]),
//! a make offered straight to its target ([`Probe`]), the life cycle of constraints,
//! subscriptions, negotiation, and the system's questions. It is exactly what the
//! transport carries between processes, which is why it holds nothing an agent tells
//! only itself: what its recipes and helper tasks report travels on channels private
//! to `agent/`, so no peer, local or remote, can stop an agent or impersonate its
//! internals.
//!
//! The life-cycle [`Update`] a target sends its requester and the [`LiveConstraint`]s
//! an agent lists are messages too, and public (`roar_runtime::Update`). This module
//! knows data types only (constraints, terms, failures, the record of a sent
//! constraint); it never spawns and never decides. The directory, the agents, the
//! recipe context, the system and the transport all build on it.

use std::borrow::Borrow;
use std::fmt;
use std::ops::Deref;
use std::sync::Arc;
use std::time::Duration;

use serde::{Deserialize, Serialize};
use tokio::sync::{mpsc, oneshot};

use crate::constraint::{ConstraintId, ConstraintKind, LifeState};
use crate::expr::{Expr, VarRef};
use crate::failure::{ErrorContext, Failure, ProvenanceStack};
use crate::record::SentRecord;
use crate::value::Value;

/// The name the operator's requests are recorded under, and the name of the inbox
/// their updates come back to.
pub const MISSION: &str = "mission";

/// The name an agent is found by: in the directory, among an agent's peers, on the
/// wire. It shares its text (`Arc<str>`) with everything that records the agent.
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) struct AgentName(Arc<str>);

impl AgentName {
    /// The shared text, for records and variable references.
    pub fn shared(&self) -> &Arc<str> {
        &self.0
    }
}

impl From<Arc<str>> for AgentName {
    fn from(name: Arc<str>) -> Self {
        AgentName(name)
    }
}

impl From<&str> for AgentName {
    fn from(name: &str) -> Self {
        AgentName(name.into())
    }
}

impl Deref for AgentName {
    type Target = str;
    fn deref(&self) -> &str {
        &self.0
    }
}

/// Maps keyed by name are looked up with a plain `&str`.
impl Borrow<str> for AgentName {
    fn borrow(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for AgentName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl fmt::Debug for AgentName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&*self.0, f)
    }
}

/// What the target tells the requester about a constraint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Update {
    Holding,
    TemporarilyFailed,
    HoldingAgain,
    Succeeded,
    Failed(Failure),
}

/// A constraint alive somewhere in the system, as [`crate::System::live_constraints`]
/// lists it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LiveConstraint {
    pub id: ConstraintId,
    pub kind: ConstraintKind,
    pub from: String,
    pub to: String,
    pub goal: String,
    pub state: LifeState,
}

/// Where to send an agent (or the mission) a message.
#[derive(Clone)]
pub(crate) struct Inbox {
    pub name: AgentName,
    tx: mpsc::UnboundedSender<Msg>,
}

impl Inbox {
    /// A new inbox named `name`, and the receiver its owner reads.
    pub fn open(name: AgentName) -> (Inbox, mpsc::UnboundedReceiver<Msg>) {
        let (tx, rx) = mpsc::unbounded_channel();
        (Inbox { name, tx }, rx)
    }

    /// False when the receiver is gone.
    pub fn send(&self, msg: Msg) -> bool {
        self.tx.send(msg).is_ok()
    }

    /// Completes when the receiver is gone: its owner stopped (or, for a proxy, the
    /// remote agent went down).
    pub async fn closed(&self) {
        self.tx.closed().await;
    }

    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub fn is_closed(&self) -> bool {
        self.tx.is_closed()
    }
}

/// A constraint as its target receives it.
pub(crate) struct Request {
    pub id: ConstraintId,
    pub kind: ConstraintKind,
    /// Shared with the sender's record of the constraint and with the recorder.
    pub goal: Arc<Expr>,
    pub from: Inbox,
    /// Who asked, nearest first, up to the mission. Shared with the sender.
    pub provenance: ProvenanceStack,
    pub context: ErrorContext,
}

/// A make offered to its target by the recipe itself: answered `true` when the goal
/// already holds on the target's values (recorded as sent, pending and succeeded), or
/// `false`, and then nothing was created or recorded (see `RecipeContext::post`).
pub(crate) struct Probe {
    pub from: Arc<str>,
    pub sent: SentRecord,
    pub answer: oneshot::Sender<bool>,
}

/// What a peer, the mission or the system may send an agent.
pub(crate) enum Msg {
    Constrain(Request),
    Probe(Probe),
    Release {
        id: ConstraintId,
        ack: Option<oneshot::Sender<()>>,
    },
    Pause {
        id: ConstraintId,
    },
    Resume {
        id: ConstraintId,
    },
    /// From a target, about a constraint this agent sent.
    Update {
        id: ConstraintId,
        update: Update,
    },
    Subscribe {
        var: Arc<str>,
        subscriber: Inbox,
    },
    VarChanged {
        var: VarRef,
        value: Value,
    },
    /// Can you keep `serving` without constraining `avoid`? Answers the recipe switched
    /// to, after the switch.
    Negotiate {
        serving: ConstraintId,
        avoid: String,
        blocked: ConstraintId,
        reply: oneshot::Sender<Option<String>>,
    },
    Live {
        reply: oneshot::Sender<Vec<LiveConstraint>>,
    },
    Read {
        var: Arc<str>,
        reply: oneshot::Sender<Option<Value>>,
    },
}

/// Sends `inbox` the message `question` builds around a reply channel and waits for
/// the answer (at most `limit`); `None` if the agent is gone or did not answer.
pub(crate) async fn ask<T>(
    inbox: &Inbox,
    question: impl FnOnce(oneshot::Sender<T>) -> Msg,
    limit: Option<Duration>,
) -> Option<T> {
    let (tx, rx) = oneshot::channel();
    if !inbox.send(question(tx)) {
        return None;
    }
    match limit {
        None => rx.await.ok(),
        Some(limit) => tokio::time::timeout(limit, rx).await.ok()?.ok(),
    }
}
