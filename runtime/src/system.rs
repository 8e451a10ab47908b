//! The in-process system: the directory of agents, the shared recorder and the
//! mission's entry points (DESIGN.md §6, in-process transport).
//!
//! Agents are tokio tasks that find each other by name in the directory and talk over
//! unbounded channels (an agent's loop never waits on a peer, so a full channel could
//! only deadlock). Nothing here blocks a thread; everything runs on whatever tokio
//! runtime calls [`System::spawn`], and a current-thread runtime is the fast default
//! on a small machine (CRATES.md trap 6).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

use tokio::sync::{mpsc, oneshot};

use crate::agent::{self, Inbox, Msg, Request};
use crate::constraint::{ConstraintId, ConstraintKind, LiveConstraint, Update};
use crate::expr::{Domain, Expr, VarRef};
use crate::failure::{ErrorContext, Failure, FailureKind, ProvenanceStack};
use crate::model::{AgentModel, ModelError};
use crate::record::{Recorder, SentRecord};
use crate::value::Value;

/// The name the operator's requests are recorded under.
pub const MISSION: &str = "mission";

pub(crate) struct Shared {
    directory: Mutex<BTreeMap<Arc<str>, Inbox>>,
    pub(crate) recorder: Recorder,
    next_id: AtomicU64,
    pub(crate) domain: Arc<Domain>,
}

impl Shared {
    pub(crate) fn next_id(&self) -> ConstraintId {
        ConstraintId(self.next_id.fetch_add(1, Ordering::Relaxed) + 1)
    }

    pub(crate) fn inbox(&self, agent: &str) -> Option<Inbox> {
        self.directory
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .get(agent)
            .cloned()
    }

    fn inboxes(&self) -> Vec<Inbox> {
        self.directory
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .values()
            .cloned()
            .collect()
    }
}

/// A set of agents running in this process.
pub struct System {
    shared: Arc<Shared>,
}

impl System {
    pub fn new(domain: Domain) -> Self {
        System {
            shared: Arc::new(Shared {
                directory: Mutex::default(),
                recorder: Recorder::new(),
                next_id: AtomicU64::new(0),
                domain: Arc::new(domain),
            }),
        }
    }

    /// Starts an agent on the current tokio runtime.
    pub fn spawn(&self, model: AgentModel) -> Result<(), ModelError> {
        model.validate()?;
        let mut dir = self
            .shared
            .directory
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        if dir.contains_key(&model.name) {
            return Err(ModelError::DuplicateAgent(model.name.to_string()));
        }
        let inbox = agent::start(model, self.shared.clone());
        dir.insert(inbox.name.clone(), inbox);
        Ok(())
    }

    pub fn recorder(&self) -> &Recorder {
        &self.shared.recorder
    }

    /// The mission asks for `goal` once and waits until it holds or fails.
    pub async fn make(&self, goal: Expr) -> Result<(), Failure> {
        let mut request = self.constrain(ConstraintKind::Make, goal)?;
        loop {
            match request.next_update().await {
                Some(Update::Succeeded) => return Ok(()),
                Some(Update::Failed(f)) => return Err(f),
                Some(_) => {}
                None => return Err(request.down()),
            }
        }
    }

    /// The mission asks for `goal` to hold until it releases the returned handle; this
    /// returns when the goal first holds.
    pub async fn ensure(&self, goal: Expr) -> Result<MissionConstraint, Failure> {
        let mut request = self.constrain(ConstraintKind::Ensure, goal)?;
        loop {
            match request.next_update().await {
                Some(Update::Holding) | Some(Update::HoldingAgain) => return Ok(request),
                Some(Update::Failed(f)) => return Err(f),
                Some(_) => {}
                None => return Err(request.down()),
            }
        }
    }

    /// Sends a constraint without waiting: follow it with
    /// [`MissionConstraint::next_update`], end it with [`MissionConstraint::release`].
    pub fn constrain(
        &self,
        kind: ConstraintKind,
        goal: Expr,
    ) -> Result<MissionConstraint, Failure> {
        let id = self.shared.next_id();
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
        let inbox = self
            .shared
            .inbox(&target)
            .ok_or_else(|| unsatisfiable(format!("no agent `{target}`")))?;
        let (tx, rx) = mpsc::unbounded_channel();
        let mission: Arc<str> = MISSION.into();
        self.shared.recorder.record_sent(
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
            from: Inbox {
                name: mission.clone(),
                tx,
            },
            provenance: ProvenanceStack::new(mission, None),
            context: ErrorContext::default(),
        };
        let target_inbox = inbox.clone();
        if !inbox.send(Msg::Constrain(request)) {
            return Err(unsatisfiable(format!("agent `{target}` is down")));
        }
        Ok(MissionConstraint {
            id,
            target: target_inbox,
            rx,
        })
    }

    /// Stops an agent, as if its process had died: what depends on it fails with
    /// *agent down* (DESIGN.md §6). False if there is no such agent.
    pub fn stop(&self, agent: &str) -> bool {
        let removed = self
            .shared
            .directory
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .remove(agent);
        removed.is_some_and(|inbox| inbox.send(Msg::Stop))
    }

    /// Every constraint alive in the system, sorted by id.
    pub async fn live_constraints(&self) -> Vec<LiveConstraint> {
        let mut out = Vec::new();
        for inbox in self.shared.inboxes() {
            let (tx, rx) = oneshot::channel();
            if inbox.send(Msg::Live { reply: tx })
                && let Ok(live) = rx.await
            {
                out.extend(live);
            }
        }
        out.sort_by_key(|c| c.id);
        out
    }

    /// The current value of a readable or controllable variable.
    pub async fn value(&self, var: &VarRef) -> Option<Value> {
        let inbox = self.shared.inbox(&var.agent)?;
        let (tx, rx) = oneshot::channel();
        if !inbox.send(Msg::Read {
            var: var.var.clone(),
            reply: tx,
        }) {
            return None;
        }
        rx.await.ok().flatten()
    }
}

impl Drop for System {
    fn drop(&mut self) {
        for inbox in self.shared.inboxes() {
            inbox.send(Msg::Stop);
        }
    }
}

/// A constraint the mission holds; release it to end it.
pub struct MissionConstraint {
    id: ConstraintId,
    target: Inbox,
    rx: mpsc::UnboundedReceiver<Msg>,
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

    fn down(&self) -> Failure {
        Failure::new(
            MISSION,
            FailureKind::AgentDown {
                agent: self.target.name.to_string(),
            },
        )
    }

    /// Releases the constraint and waits until everything that served it is torn down.
    pub async fn release(self) {
        let (tx, rx) = oneshot::channel();
        if self.target.send(Msg::Release {
            id: self.id,
            ack: Some(tx),
        }) {
            let _ = rx.await;
        }
    }
}
