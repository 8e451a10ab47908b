//! The directory: the registry every agent of a system shares.
//!
//! It holds who is where: the inboxes of the agents spawned in this process, by name,
//! and, once the system is connected, the remote half, which the transport plugs in as
//! a [`RemoteAgents`]: a name not found among the local agents is looked up there and
//! comes back as a proxy inbox, so an agent never knows whether a peer runs in this
//! process. Beside the names, it holds what every agent, recipe context and the
//! transport need of their system: the variables of the local agents (what a term may
//! name, `crate::schema`) and their descriptions (what a client of the system sees),
//! the allocator of constraint ids, the recorder and the domain's functions.
//!
//! Why it is a module of its own: the agents and the transport need this much of the
//! system and nothing else (not its tasks, not the mission's API), so they depend on
//! the directory and never on `system`, and the directory depends on the mailbox
//! alone. It never spawns, never sends and never decides: it answers lookups.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

use crate::constraint::ConstraintId;
use crate::description::AgentDescription;
use crate::expr::Domain;
use crate::mailbox::{AgentName, Inbox};
use crate::record::Recorder;
use crate::schema::{Names, Schema, Schemas};

/// The remote half of the directory: agents of other processes by name, and the hooks
/// by which the transport follows the local half.
pub(crate) trait RemoteAgents: Send + Sync {
    /// A proxy inbox for a remote agent that is alive.
    fn inbox(&self, agent: &str) -> Option<Inbox>;
    /// The proxies of every remote agent alive, sorted by name.
    fn inboxes(&self) -> Vec<Inbox>;
    /// Whether a remote agent of that name is alive or was: one whose process went
    /// away still names an agent, as a stopped local one does ([`Directory::remove`]).
    fn existed(&self, agent: &str) -> bool;
    /// Every remote agent seen, alive or gone: what still names an agent once the
    /// remote half is unplugged.
    fn seen(&self) -> Vec<Arc<str>>;
    /// A local agent was spawned after connecting: make it reachable.
    fn spawned(&self, inbox: &Inbox);
    /// The system is gone: leave the distributed system, end every task of the link.
    fn disconnect(&self);
}

/// Who is where in one system, and what its agents share.
pub(crate) struct Directory {
    local: Mutex<BTreeMap<AgentName, Inbox>>,
    /// The variables of the local agents, what a term may name of them. Copied on
    /// write: agents come and go rarely, and every term checked takes one snapshot
    /// (one lock, one count) instead of a lock and a count per variable it names.
    schemas: Mutex<Arc<Schemas>>,
    /// What a tool outside the process sees of each local agent.
    descriptions: Mutex<BTreeMap<AgentName, Arc<AgentDescription>>>,
    remote: Mutex<Option<Arc<dyn RemoteAgents>>>,
    /// The remote agents seen before the remote half was unplugged (the link closed):
    /// they still name agents, down ones, as a stopped local agent's name does.
    departed: Mutex<std::collections::BTreeSet<Arc<str>>>,
    next_id: AtomicU64,
    /// Added to every id: a range of its own per process once connected.
    id_base: AtomicU64,
    pub recorder: Recorder,
    pub domain: Arc<Domain>,
}

impl Directory {
    pub fn new(domain: Domain) -> Self {
        Directory {
            local: Mutex::default(),
            schemas: Mutex::default(),
            descriptions: Mutex::default(),
            remote: Mutex::default(),
            departed: Mutex::default(),
            next_id: AtomicU64::new(0),
            id_base: AtomicU64::new(0),
            recorder: Recorder::new(),
            domain: Arc::new(domain),
        }
    }

    pub fn next_id(&self) -> ConstraintId {
        let n = self.next_id.fetch_add(1, Ordering::Relaxed) + 1;
        ConstraintId(self.id_base.load(Ordering::Relaxed) + n)
    }

    /// A local agent's inbox, or a proxy for a remote one.
    pub fn inbox(&self, agent: &str) -> Option<Inbox> {
        self.local_inbox(agent)
            .or_else(|| self.remote().and_then(|r| r.inbox(agent)))
    }

    /// The inbox of an agent spawned in this process.
    pub fn local_inbox(&self, agent: &str) -> Option<Inbox> {
        self.locals().get(agent).cloned()
    }

    /// The inboxes of the agents spawned in this process, sorted by name.
    pub fn local_inboxes(&self) -> Vec<Inbox> {
        self.locals().values().cloned().collect()
    }

    /// The proxies of the remote agents alive (none unless connected).
    pub fn remote_inboxes(&self) -> Vec<Inbox> {
        self.remote().map(|r| r.inboxes()).unwrap_or_default()
    }

    /// Adds a local agent and its variables; false if the name is taken. Once
    /// connected, the transport is told, so that the agent becomes reachable from the
    /// other processes.
    pub fn register(&self, inbox: Inbox, schema: Schema, description: AgentDescription) -> bool {
        {
            let mut local = self.locals();
            if local.contains_key(&inbox.name) {
                return false;
            }
            local.insert(inbox.name.clone(), inbox.clone());
            Arc::make_mut(&mut self.schemas()).insert(inbox.name.clone(), Arc::new(schema));
            self.descriptions_map()
                .insert(inbox.name.clone(), Arc::new(description));
        }
        // Outside the lock: the transport may look names up while it declares.
        if let Some(remote) = self.remote() {
            remote.spawned(&inbox);
        }
        true
    }

    /// Removes a local agent; its inbox if it was there. Its schema stays: the agent
    /// existed, so a term that names it still checks, and a constraint on it fails
    /// with *agent down* (no inbox to deliver to), not as a misspelt *unknown agent*
    /// (docs/DESIGN.md, §6). Spawning one of that name again replaces it.
    pub fn remove(&self, agent: &str) -> Option<Inbox> {
        self.descriptions_map().remove(agent);
        self.locals().remove(agent)
    }

    /// Plugs in (or, with `None`, unplugs) the remote half; false if one is already
    /// plugged in.
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub fn set_remote(&self, remote: Option<Arc<dyn RemoteAgents>>) -> bool {
        let mut slot = self.remote.lock().unwrap_or_else(PoisonError::into_inner);
        if slot.is_some() && remote.is_some() {
            return false;
        }
        if let Some(old) = std::mem::replace(&mut *slot, remote) {
            self.depart(old.as_ref());
        }
        true
    }

    /// Keeps the names `remote` saw, as it is unplugged.
    fn depart(&self, remote: &dyn RemoteAgents) {
        (self.departed.lock())
            .unwrap_or_else(PoisonError::into_inner)
            .extend(remote.seen());
    }

    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub fn is_connected(&self) -> bool {
        self.remote().is_some()
    }

    /// Leaves the distributed system, if connected (the system is being dropped).
    pub fn disconnect(&self) {
        let remote = self
            .remote
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take();
        if let Some(remote) = remote {
            self.depart(remote.as_ref());
            remote.disconnect();
        }
    }

    /// Moves the ids allocated from now on to the range of `base`.
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub fn set_id_base(&self, base: u64) {
        self.id_base.store(base, Ordering::Relaxed);
    }

    fn locals(&self) -> std::sync::MutexGuard<'_, BTreeMap<AgentName, Inbox>> {
        self.local.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn schemas(&self) -> std::sync::MutexGuard<'_, Arc<Schemas>> {
        self.schemas.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The description of a local agent.
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub fn description(&self, agent: &str) -> Option<Arc<AgentDescription>> {
        self.descriptions_map().get(agent).cloned()
    }

    /// The descriptions of the local agents, sorted by name.
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub fn descriptions(&self) -> Vec<Arc<AgentDescription>> {
        self.descriptions_map().values().cloned().collect()
    }

    fn descriptions_map(
        &self,
    ) -> std::sync::MutexGuard<'_, BTreeMap<AgentName, Arc<AgentDescription>>> {
        self.descriptions
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
    }

    fn remote(&self) -> Option<Arc<dyn RemoteAgents>> {
        self.remote
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }
}

/// A local agent's variables are known; a remote one only exists (or existed).
impl Names for Directory {
    fn schemas(&self) -> Arc<Schemas> {
        self.schemas().clone()
    }

    fn exists_elsewhere(&self, name: &str) -> bool {
        self.remote().is_some_and(|r| r.existed(name))
            || (self.departed.lock())
                .unwrap_or_else(PoisonError::into_inner)
                .contains(name)
    }

    fn agents(&self) -> Vec<Arc<str>> {
        let inboxes = self
            .local_inboxes()
            .into_iter()
            .chain(self.remote_inboxes());
        inboxes.map(|i| i.name.shared().clone()).collect()
    }
}
