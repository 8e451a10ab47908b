//! The operator's constraints: a goal asked from outside every recipe, sent to its
//! target, followed and released ([`MissionConstraint`]).
//!
//! Why a module of its own, below the system: the system's `make`, `ensure` and
//! `constrain` ask through it, and so does the transport for the constraints a client
//! of a connected system posts from another process (`transport::observe`), which must
//! not import the system. It needs the directory alone.

use std::sync::Arc;

use tokio::sync::{mpsc, oneshot};

use crate::constraint::{ConstraintId, ConstraintKind};
use crate::directory::Directory;
use crate::expr::Expr;
use crate::failure::{ErrorContext, Failure, FailureKind, ProvenanceStack};
use crate::mailbox::{AgentName, Inbox, MISSION, Msg, Request, Update};
use crate::record::SentRecord;
use crate::schema;

/// Sends `goal` to its target as the mission's, checked and recorded first; refused at
/// once (nothing sent) when it names no agent, names what does not exist, or its target
/// is down.
pub(crate) fn constrain(
    directory: &Directory,
    kind: ConstraintKind,
    goal: Expr,
) -> Result<MissionConstraint, Failure> {
    let id = directory.next_id();
    let goal = Arc::new(goal);
    let goal_text = goal.clone();
    let unsatisfiable = |reason: String| {
        Failure::new(
            MISSION,
            FailureKind::Unsatisfiable {
                reasons: vec![reason],
            },
        )
        .on(id, &*goal_text)
    };
    let target = goal
        .target(MISSION)
        .ok_or_else(|| unsatisfiable("the goal names no agent".into()))?;
    // A misspelt name is refused before anything is sent or recorded.
    schema::check(&goal, directory, &directory.domain)
        .map_err(|kind| Failure::new(MISSION, kind).on(id, &*goal_text))?;
    // The goal checked: its target exists or existed (docs/DESIGN.md, §6), so without
    // an inbox it is down.
    let down = || {
        Failure::new(
            MISSION,
            FailureKind::AgentDown {
                agent: target.to_string(),
            },
        )
        .on(id, &*goal_text)
    };
    let inbox = directory.inbox(&target).ok_or_else(down)?;
    let mission: Arc<str> = MISSION.into();
    let (from, rx) = Inbox::open(AgentName::from(mission.clone()));
    directory.recorder.record_sent(
        &mission,
        SentRecord {
            id,
            kind,
            to: target.clone(),
            goal: goal.clone(),
            recipe: None,
            serving: None,
            avoid: Vec::new(),
        },
    );
    let request = Request {
        id,
        kind,
        goal,
        from,
        provenance: ProvenanceStack::new(mission, None),
        context: ErrorContext::default(),
    };
    let target_inbox = inbox.clone();
    if !inbox.send(Msg::Constrain(request)) {
        return Err(down());
    }
    Ok(MissionConstraint {
        id,
        target: target_inbox,
        rx,
        released: false,
    })
}

/// A constraint the mission holds; release it to end it. Dropped without a release
/// (the future of a `make` or an `ensure` cancelled before it answered, a handle let
/// go), it is released all the same, without waiting: the mission is no agent whose
/// going its target would notice, so nothing else would end it.
pub struct MissionConstraint {
    id: ConstraintId,
    target: Inbox,
    rx: mpsc::UnboundedReceiver<Msg>,
    /// Released by [`MissionConstraint::release`] already.
    released: bool,
}

impl Drop for MissionConstraint {
    fn drop(&mut self) {
        if !self.released {
            // A target already gone has nothing to release.
            let _ = self.target.send(Msg::Release {
                id: self.id,
                ack: None,
            });
        }
    }
}

impl MissionConstraint {
    pub fn id(&self) -> ConstraintId {
        self.id
    }

    /// The next life-cycle update from the target (`None`: the target is gone).
    pub async fn next_update(&mut self) -> Option<Update> {
        loop {
            match self.rx.recv().await? {
                Msg::Update { id, update } if id == self.id => return Some(update),
                _ => {}
            }
        }
    }

    /// The failure of a constraint whose target went away.
    pub(crate) fn down(&self) -> Failure {
        Failure::new(
            MISSION,
            FailureKind::AgentDown {
                agent: self.target.name.to_string(),
            },
        )
    }

    /// Releases the constraint and waits until everything that served it is torn down.
    pub async fn release(mut self) {
        self.released = true;
        let (tx, rx) = oneshot::channel();
        if self.target.send(Msg::Release {
            id: self.id,
            ack: Some(tx),
        }) {
            let _ = rx.await;
        }
    }
}
