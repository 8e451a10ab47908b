//! The system: the agents of one process, and the mission's entry points
//! (docs/DESIGN.md, §6, in-process transport).
//!
//! Agents are tokio tasks that find each other by name in the directory and talk
//! over unbounded channels (an agent's loop never waits on a peer, so a full channel
//! could only deadlock). Nothing here blocks a thread; everything runs on whatever
//! tokio runtime calls [`System::spawn`], and a current-thread runtime is the fast
//! default on a small machine (docs/DESIGN.md, §9 trap 6).
//!
//! The system owns its agents' tasks (a `JoinSet`): [`System::stop`] ends one, as if
//! its process had died, and dropping the system ends them all, and with each agent the
//! recipe runs and helper tasks it owns; a connected system also leaves the distributed
//! system then ([`crate::transport`]). What the agents share of it (the directory, the
//! recorder, the ids) is in the directory module, so that nothing below the system
//! imports it.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use tokio::task::{AbortHandle, JoinSet};

use crate::agent;
use crate::constraint::ConstraintKind;
use crate::directory::Directory;
use crate::expr::{Domain, Expr, VarRef};
use crate::failure::Failure;
pub use crate::mailbox::MISSION;
use crate::mailbox::{AgentName, LiveConstraint, Msg, Update, ask};
use crate::mission;
pub use crate::mission::MissionConstraint;
use crate::model::{AgentModel, ModelError};
use crate::record::Recorder;
use crate::schema::{self, Schema};
use crate::transport::{self, Link, REMOTE_ANSWER_TIMEOUT, TransportError, ZenohConfig};
use crate::value::Value;

/// The tasks of a system's agents, and how to end each.
#[derive(Default)]
struct AgentTasks {
    running: JoinSet<()>,
    by_name: BTreeMap<AgentName, AbortHandle>,
}

/// A set of agents running in this process.
pub struct System {
    directory: Arc<Directory>,
    agents: Mutex<AgentTasks>,
}

impl System {
    pub fn new(domain: Domain) -> Self {
        System {
            directory: Arc::new(Directory::new(domain)),
            agents: Mutex::default(),
        }
    }

    /// Starts an agent on the current tokio runtime; its task belongs to the system.
    pub fn spawn(&self, model: AgentModel) -> Result<(), ModelError> {
        self.spawn_agent(model, None)
    }

    /// [`System::spawn`], for simulations and fault campaigns: the messages the agent
    /// receives go through `faults`, which may delay them or deliver some twice
    /// ([`crate::faults`]).
    pub fn spawn_with_message_faults(
        &self,
        model: AgentModel,
        faults: impl crate::faults::MessageFaults,
    ) -> Result<(), ModelError> {
        self.spawn_agent(model, Some(Box::new(faults)))
    }

    fn spawn_agent(
        &self,
        model: AgentModel,
        faults: Option<Box<dyn crate::faults::MessageFaults>>,
    ) -> Result<(), ModelError> {
        model.validate()?;
        let name = model.name.to_string();
        // Held throughout, so that a `stop` of the same name finds the task.
        let mut agents = self.agents();
        let schema = Schema::new(model.variables.iter().map(|v| (&v.name, &v.initial)));
        let description = model.description();
        let directory = self.directory.clone();
        let (inbox, actor): (_, std::pin::Pin<Box<dyn Future<Output = ()> + Send>>) = match faults {
            None => {
                let (inbox, actor) = agent::prepare(model, directory);
                (inbox, Box::pin(actor))
            }
            Some(faults) => {
                let (inbox, actor) = agent::prepare_with_message_faults(model, directory, faults);
                (inbox, Box::pin(actor))
            }
        };
        let key = inbox.name.clone();
        if !self.directory.register(inbox, schema, description) {
            return Err(ModelError::DuplicateAgent(name));
        }
        // Agents stopped earlier leave their finished tasks to collect.
        while agents.running.try_join_next().is_some() {}
        let task = agents.running.spawn(actor);
        agents.by_name.insert(key, task);
        Ok(())
    }

    fn agents(&self) -> MutexGuard<'_, AgentTasks> {
        self.agents.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Joins the distributed system: the agents spawned here become reachable from the
    /// other processes of `config.system`, and agents not spawned here are looked up
    /// remotely. Needs a multi-threaded tokio runtime, and the `zenoh` feature (without
    /// it: [`TransportError::NotBuilt`]).
    pub async fn connect(&self, config: ZenohConfig) -> Result<Link, TransportError> {
        transport::connect(&self.directory, config).await
    }

    pub fn recorder(&self) -> &Recorder {
        &self.directory.recorder
    }

    /// The mission asks for `goal` once and waits until it holds or fails. The goal is
    /// an [`Expr`] or a typed [`crate::Goal`] built from the generated handles.
    pub async fn make(&self, goal: impl Into<Expr>) -> Result<(), Failure> {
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
    pub async fn ensure(&self, goal: impl Into<Expr>) -> Result<MissionConstraint, Failure> {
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
        goal: impl Into<Expr>,
    ) -> Result<MissionConstraint, Failure> {
        mission::constrain(&self.directory, kind, goal.into())
    }

    /// Stops an agent, as if its process had died: its task is aborted (with its recipe
    /// runs and helpers), what it had not handled yet is lost, and what depends on it
    /// fails with *agent down* (docs/DESIGN.md, §6). False if there is no such agent.
    pub fn stop(&self, agent: &str) -> bool {
        let mut agents = self.agents();
        if let Some(task) = agents.by_name.remove(agent) {
            task.abort();
        }
        self.directory.remove(agent).is_some()
    }

    /// Every constraint alive in the system, sorted by id: those served here and, when
    /// connected, those served by the remote agents alive (an agent that does not
    /// answer within a few seconds is left out).
    pub async fn live_constraints(&self) -> Vec<LiveConstraint> {
        let mut out = Vec::new();
        for inbox in self.directory.local_inboxes() {
            out.extend(
                ask(&inbox, |reply| Msg::Live { reply }, None)
                    .await
                    .unwrap_or_default(),
            );
        }
        for inbox in self.directory.remote_inboxes() {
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

    /// `get`: the current value of `var`, refused at once when it names no agent or no
    /// variable of its agent, with the nearest name as for a goal
    /// ([`FailureKind::UnknownName`](crate::FailureKind::UnknownName)); `Ok(None)`
    /// while the value is not known yet, or when a remote agent does not answer in time.
    pub async fn get(&self, var: &VarRef) -> Result<Option<Value>, Failure> {
        schema::check_var(var, &*self.directory, &self.directory.domain)
            .map_err(|kind| Failure::new(MISSION, kind))?;
        Ok(self.value(var).await)
    }

    /// The current value of a readable or controllable variable (`None` for a name that
    /// does not exist, too: [`System::get`] tells the two apart).
    pub async fn value(&self, var: &VarRef) -> Option<Value> {
        let (inbox, limit) = match self.directory.local_inbox(&var.agent) {
            Some(local) => (local, None),
            None => (
                self.directory.inbox(&var.agent)?,
                Some(REMOTE_ANSWER_TIMEOUT),
            ),
        };
        let read = |reply| Msg::Read {
            var: var.var.clone(),
            reply,
        };
        ask(&inbox, read, limit).await.flatten()
    }
}

impl Drop for System {
    /// Ends every agent's task (and with it their recipe runs and helpers: dropping the
    /// `JoinSet` aborts them), and leaves the distributed system if connected.
    fn drop(&mut self) {
        self.agents().running.abort_all();
        self.directory.disconnect();
    }
}
