//! The in-process system: the directory of agents, the shared recorder and the
//! mission's entry points (docs/DESIGN.md, §6, in-process transport).
//!
//! Agents are tokio tasks that find each other by name in the directory and talk over
//! unbounded channels (an agent's loop never waits on a peer, so a full channel could
//! only deadlock). Nothing here blocks a thread; everything runs on whatever tokio
//! runtime calls [`System::spawn`], and a current-thread runtime is the fast default
//! on a small machine (docs/DESIGN.md, §9 trap 6).
//!
//! The directory has a remote half once the system is connected
//! ([`System::connect`], [`crate::transport`]): a name not found among the local agents
//! is looked up there, and comes back as a proxy inbox, so agents never know whether
//! a peer runs in this process.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use tokio::sync::{mpsc, oneshot};

use crate::agent::{self, Inbox, Msg, Request};
use crate::constraint::{ConstraintId, ConstraintKind, LiveConstraint, Update};
use crate::expr::{Domain, Expr, VarRef};
use crate::failure::{ErrorContext, Failure, FailureKind, ProvenanceStack};
use crate::model::{AgentModel, ModelError};
use crate::record::{Recorder, SentRecord};
use crate::transport::{
    self, Link, REMOTE_ANSWER_TIMEOUT, RemoteAgents, TransportError, ZenohConfig,
};
use crate::value::Value;

/// The name the operator's requests are recorded under.
pub const MISSION: &str = "mission";

pub(crate) struct Shared {
    directory: Mutex<BTreeMap<Arc<str>, Inbox>>,
    pub(crate) recorder: Recorder,
    next_id: AtomicU64,
    /// Added to every id: a range of its own per process once connected.
    id_base: AtomicU64,
    pub(crate) domain: Arc<Domain>,
    remote: Mutex<Option<Arc<dyn RemoteAgents>>>,
}

impl Shared {
    pub(crate) fn next_id(&self) -> ConstraintId {
        let n = self.next_id.fetch_add(1, Ordering::Relaxed) + 1;
        ConstraintId(self.id_base.load(Ordering::Relaxed) + n)
    }

    /// A local agent's inbox, or a proxy for a remote one.
    pub(crate) fn inbox(&self, agent: &str) -> Option<Inbox> {
        self.local_inbox(agent)
            .or_else(|| self.remote().and_then(|r| r.inbox(agent)))
    }

    /// The inbox of an agent spawned in this process.
    pub(crate) fn local_inbox(&self, agent: &str) -> Option<Inbox> {
        self.directory
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .get(agent)
            .cloned()
    }

    fn remote(&self) -> Option<Arc<dyn RemoteAgents>> {
        self.remote
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// Plugs in (or, with `None`, unplugs) the remote half of the directory; false if
    /// one is already plugged in.
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub(crate) fn set_remote(&self, remote: Option<Arc<dyn RemoteAgents>>) -> bool {
        let mut slot = self.remote.lock().unwrap_or_else(PoisonError::into_inner);
        if slot.is_some() && remote.is_some() {
            return false;
        }
        *slot = remote;
        true
    }

    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub(crate) fn is_connected(&self) -> bool {
        self.remote().is_some()
    }

    /// Moves the ids allocated from now on to the range of `base`.
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub(crate) fn set_id_base(&self, base: u64) {
        self.id_base.store(base, Ordering::Relaxed);
    }

    /// The inboxes of the agents spawned in this process, sorted by name.
    pub(crate) fn local_inboxes(&self) -> Vec<Inbox> {
        self.directory
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .values()
            .cloned()
            .collect()
    }

    fn remote_inboxes(&self) -> Vec<Inbox> {
        self.remote().map(|r| r.inboxes()).unwrap_or_default()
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
                id_base: AtomicU64::new(0),
                domain: Arc::new(domain),
                remote: Mutex::default(),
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
        dir.insert(inbox.name.clone(), inbox.clone());
        drop(dir);
        if let Some(remote) = self.shared.remote() {
            remote.spawned(&inbox);
        }
        Ok(())
    }

    /// Joins the distributed system: the agents spawned here become reachable from the
    /// other processes of `config.system`, and agents not spawned here are looked up
    /// remotely. Needs a multi-threaded tokio runtime, and the `zenoh` feature (without
    /// it: [`TransportError::NotBuilt`]).
    pub async fn connect(&self, config: ZenohConfig) -> Result<Link, TransportError> {
        transport::connect(&self.shared, config).await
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
    /// *agent down* (docs/DESIGN.md, §6). False if there is no such agent.
    pub fn stop(&self, agent: &str) -> bool {
        let removed = self
            .shared
            .directory
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .remove(agent);
        removed.is_some_and(|inbox| inbox.send(Msg::Stop))
    }

    /// Every constraint alive in the system, sorted by id: those served here and, when
    /// connected, those served by the remote agents alive (an agent that does not
    /// answer within a few seconds is left out).
    pub async fn live_constraints(&self) -> Vec<LiveConstraint> {
        let mut out = Vec::new();
        for inbox in self.shared.local_inboxes() {
            out.extend(
                ask(&inbox, |reply| Msg::Live { reply }, None)
                    .await
                    .unwrap_or_default(),
            );
        }
        for inbox in self.shared.remote_inboxes() {
            let live = ask(
                &inbox,
                |reply| Msg::Live { reply },
                Some(REMOTE_ANSWER_TIMEOUT),
            );
            out.extend(live.await.unwrap_or_default());
        }
        out.sort_by_key(|c| c.id);
        out
    }

    /// The current value of a readable or controllable variable.
    pub async fn value(&self, var: &VarRef) -> Option<Value> {
        let (inbox, limit) = match self.shared.local_inbox(&var.agent) {
            Some(local) => (local, None),
            None => (self.shared.inbox(&var.agent)?, Some(REMOTE_ANSWER_TIMEOUT)),
        };
        let read = |reply| Msg::Read {
            var: var.var.clone(),
            reply,
        };
        ask(&inbox, read, limit).await.flatten()
    }
}

/// Sends `inbox` the message `question` builds around a reply channel and waits for
/// the answer (at most `limit`); `None` if the agent is gone or did not answer.
async fn ask<T>(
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

impl Drop for System {
    fn drop(&mut self) {
        for inbox in self.shared.local_inboxes() {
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
