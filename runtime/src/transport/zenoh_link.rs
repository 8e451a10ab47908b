//! The Zenoh side of the transport: the session, the proxies of remote agents, the
//! subscribers of local ones, liveliness and replies (see the module doc of
//! [`super`] for why it is shaped so).
//!
//! Zenoh calls subscriber callbacks on its own threads; they only decode and send on
//! unbounded channels (never block), and anything that must wait or spawn goes to the
//! tokio runtime that called [`crate::System::connect`], kept as a `Handle`. Every task
//! the link starts (a proxy's forwarder, a reply waiting for its agent, a local agent's
//! declaration and watch) belongs to the node's `JoinSet`, which is aborted when the
//! link closes or its system is dropped; the last one, which closes the session after
//! the link is dropped, holds the node until it is done.

use std::collections::{BTreeMap, BTreeSet};
use std::future::Future;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError, Weak};
use std::time::Duration;

use tokio::runtime::{Handle, RuntimeFlavor};
use tokio::sync::{oneshot, watch};
use tokio::task::{AbortHandle, JoinSet};
use zenoh::Session;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};

/// The action link, on this link's session (it reads the node's private state).
pub(super) mod actions;
/// What the system shows its clients, on this link's session.
mod observe;

use super::config::{TransportError, ZenohConfig};
use super::wire::{
    self, Addr, Answer, Envelope, ObserveKeys, Refusal, WIRE_VERSION, WireCounters, WireMsg,
    WireStats,
};
use crate::constraint::ConstraintId;
use crate::directory::{Directory, RemoteAgents};
use crate::expr::Expr;
use crate::failure::{Failure, FailureKind, ProvenanceStack};
use crate::mailbox::{AgentName, Inbox, LiveConstraint, MISSION, Msg, Request, Update};
use crate::value::Value;

/// Ids of a connected process: `tag << ID_TAG_SHIFT`, the tag 23 bits, never 0.
const ID_TAG_SHIFT: u32 = 40;
const ID_TAG_BITS: u32 = 23;

fn zenoh_error(e: impl std::fmt::Display) -> TransportError {
    TransportError::Zenoh(e.to_string())
}

/// A tag of 23 bits, never 0, from the process's Zenoh id (FNV-1a).
fn id_tag(zid: &str) -> u64 {
    let hash = zid.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    hash % ((1 << ID_TAG_BITS) - 1) + 1
}

/// A proxy inbox: its forwarder stops when `_stop` is dropped.
struct Proxy {
    inbox: Inbox,
    _stop: oneshot::Sender<()>,
}

/// What keeps a local agent reachable; dropping it undeclares both.
struct LocalAgent {
    _subscriber: Subscriber<()>,
    _token: LivelinessToken,
}

/// A reply channel of a local agent, waiting for the answer of a remote one.
enum Slot {
    Released(oneshot::Sender<()>),
    Negotiated(oneshot::Sender<Option<String>>),
    Live(oneshot::Sender<Vec<LiveConstraint>>),
    Read(oneshot::Sender<Option<Value>>),
}

struct Pending {
    agent: Arc<str>,
    slot: Slot,
}

#[derive(Default)]
struct State {
    closed: bool,
    /// Remote agents, by name.
    proxies: BTreeMap<Arc<str>, Proxy>,
    /// The missions of other processes, by node.
    missions_elsewhere: BTreeMap<String, Proxy>,
    /// This process's mission requests sent to remote agents, by constraint: the
    /// agent asked, and the mission's inbox (dropped when the agent goes down, so the
    /// mission sees it down as in one process).
    missions_here: BTreeMap<ConstraintId, (Arc<str>, Inbox)>,
    pending: BTreeMap<u64, Pending>,
    locals: BTreeMap<Arc<str>, LocalAgent>,
    /// Local agents whose subscriber and token are being declared.
    declaring: BTreeSet<Arc<str>>,
    subscribers: Vec<Subscriber<()>>,
    /// What shows the system to its clients (queryables, subscribers), `observe.rs`.
    observing: Vec<Box<dyn Send + Sync>>,
    /// The constraints clients posted, by client and its number: each one's release.
    clients: BTreeMap<(String, u64), oneshot::Sender<()>>,
}

/// The tasks of a link, and whether it still starts any.
struct Tasks {
    set: JoinSet<()>,
    open: bool,
}

/// This process in the distributed system.
struct Node {
    system: String,
    id: String,
    session: Session,
    /// The keys under which the system shows itself to clients.
    observe: ObserveKeys,
    /// Whether clients may post constraints ([`ZenohConfig::allow_client_constraints`]).
    allow_clients: bool,
    runtime: Handle,
    directory: Weak<Directory>,
    /// Every task the link started.
    tasks: Mutex<Tasks>,
    limit: usize,
    counters: WireCounters,
    next_corr: AtomicU64,
    /// Remote agents whose liveliness token is up.
    alive: watch::Sender<BTreeSet<Arc<str>>>,
    /// Remote agents whose token was ever up: one that went away (its process crashed,
    /// or its link dropped past the lease) still names an agent, so a constraint on it
    /// fails with *agent down*, not as a misspelt *unknown agent* (docs/DESIGN.md, §6).
    seen: Mutex<BTreeSet<Arc<str>>>,
    /// Set once the link closes: tasks waiting on local agents end.
    closing: watch::Sender<bool>,
    /// Set once the link has closed its session, or started to.
    session_closed: AtomicBool,
    state: Mutex<State>,
    /// The action link's caller side, made once: the answers to this node's calls
    /// share one key (`actions` owns its type; the node only keeps it).
    action_caller: tokio::sync::Mutex<Option<Arc<dyn std::any::Any + Send + Sync>>>,
    /// Itself, for the tasks it spawns.
    this: Weak<Node>,
}

pub(crate) struct LinkInner {
    node: Arc<Node>,
}

impl LinkInner {
    pub(crate) async fn open(
        directory: &Arc<Directory>,
        config: ZenohConfig,
    ) -> Result<LinkInner, TransportError> {
        let runtime = Handle::current();
        if runtime.runtime_flavor() == RuntimeFlavor::CurrentThread {
            return Err(TransportError::CurrentThreadRuntime);
        }
        if directory.is_connected() {
            return Err(TransportError::AlreadyConnected);
        }
        let invalid = |name: &str| {
            wire::check_chunk(name).map_err(|reason| TransportError::InvalidName {
                name: name.to_string(),
                reason,
            })
        };
        invalid(&config.system)?;
        let locals = directory.local_inboxes();
        for inbox in &locals {
            invalid(&inbox.name)?;
        }
        let session = zenoh::open(config.to_zenoh()?).await.map_err(zenoh_error)?;
        let id = session.zid().to_string();
        let node = Arc::new_cyclic(|this| Node {
            observe: ObserveKeys::new(&config.system),
            allow_clients: config.allow_client_constraints,
            system: config.system,
            id,
            session,
            runtime,
            directory: Arc::downgrade(directory),
            tasks: Mutex::new(Tasks {
                set: JoinSet::new(),
                open: true,
            }),
            limit: config.max_message_bytes,
            counters: WireCounters::default(),
            next_corr: AtomicU64::new(0),
            alive: watch::Sender::new(BTreeSet::new()),
            seen: Mutex::default(),
            closing: watch::Sender::new(false),
            session_closed: AtomicBool::new(false),
            state: Mutex::default(),
            action_caller: tokio::sync::Mutex::default(),
            this: this.clone(),
        });
        if !directory.set_remote(Some(node.clone())) {
            node.session.close().await.map_err(zenoh_error)?;
            return Err(TransportError::AlreadyConnected);
        }
        directory.set_id_base(id_tag(&node.id) << ID_TAG_SHIFT);
        let link = LinkInner { node };
        let declared = match link.node.declare_node_subscribers().await {
            Ok(()) => link.node.declare_observed().await,
            Err(e) => Err(e),
        };
        if let Err(e) = declared {
            link.node.shutdown();
            return Err(e);
        }
        for inbox in locals {
            if let Some(local) = link.node.declare_local(&inbox).await {
                link.node.publish_description(&inbox.name);
                link.node.clone().keep_local(inbox, local);
            }
        }
        Ok(link)
    }

    pub(crate) fn stats(&self) -> WireStats {
        self.node.counters.snapshot()
    }

    pub(crate) async fn wait_for(
        &self,
        agents: &[&str],
        timeout: Duration,
    ) -> Result<(), TransportError> {
        let directory = self.node.directory.upgrade();
        let missing = |alive: &BTreeSet<Arc<str>>| -> Vec<String> {
            agents
                .iter()
                .filter(|a| {
                    !alive.contains(**a)
                        && directory
                            .as_ref()
                            .is_none_or(|d| d.local_inbox(a).is_none())
                })
                .map(|a| a.to_string())
                .collect()
        };
        let mut alive = self.node.alive.subscribe();
        let waited = tokio::time::timeout(timeout, alive.wait_for(|a| missing(a).is_empty()));
        match waited.await {
            Ok(Ok(_)) => Ok(()),
            _ => Err(TransportError::Timeout {
                missing: missing(&self.node.alive.borrow()),
                waited: timeout,
            }),
        }
    }

    pub(crate) async fn close(self) {
        self.node.shutdown();
        self.node.session_closed.store(true, Ordering::Relaxed);
        if let Err(e) = self.node.session.close().await {
            tracing::warn!(target: "roar::transport", error = %e, "closing the Zenoh session");
        }
    }
}

impl Drop for LinkInner {
    fn drop(&mut self) {
        self.node.shutdown();
        // Left already if its system was dropped first; the session is still open.
        if !self.node.session_closed.swap(true, Ordering::Relaxed) {
            // Closing is async and `drop` is not: a last task closes the session, and
            // holds the node (whose set owns it) until it has.
            let node = self.node.clone();
            let task = async move {
                let _ = node.session.close().await;
            };
            self.node.tasks().set.spawn_on(task, &self.node.runtime);
        }
    }
}

impl RemoteAgents for Node {
    fn inbox(&self, agent: &str) -> Option<Inbox> {
        if agent == MISSION {
            return None;
        }
        let known = self.state().proxies.get(agent).map(|p| p.inbox.clone());
        known.or_else(|| {
            let alive = self.alive.borrow().contains(agent);
            alive.then(|| self.agent_proxy(agent.into())).flatten()
        })
    }

    fn inboxes(&self) -> Vec<Inbox> {
        let alive: Vec<Arc<str>> = self.alive.borrow().iter().cloned().collect();
        alive.into_iter().filter_map(|a| self.inbox(&a)).collect()
    }

    fn existed(&self, agent: &str) -> bool {
        let seen = (self.seen.lock())
            .unwrap_or_else(PoisonError::into_inner)
            .contains(agent);
        seen || self.inbox(agent).is_some()
    }

    fn seen(&self) -> Vec<Arc<str>> {
        let seen = self.seen.lock().unwrap_or_else(PoisonError::into_inner);
        seen.iter().cloned().collect()
    }

    fn spawned(&self, inbox: &Inbox) {
        let Some(node) = self.me() else { return };
        let inbox = inbox.clone();
        self.spawn(async move {
            if let Some(local) = node.declare_local(&inbox).await {
                node.publish_description(&inbox.name);
                node.keep_local(inbox, local);
            }
        });
    }

    fn disconnect(&self) {
        self.shutdown();
    }
}

impl Node {
    fn state(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn me(&self) -> Option<Arc<Node>> {
        self.this.upgrade()
    }

    fn tasks(&self) -> MutexGuard<'_, Tasks> {
        self.tasks.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Starts `task` on the link's runtime, in the link's set (none once closed).
    fn spawn(&self, task: impl Future<Output = ()> + Send + 'static) -> Option<AbortHandle> {
        let mut tasks = self.tasks();
        if !tasks.open {
            return None;
        }
        // Tasks that ended (replies sent, proxies stopped) are collected as others start.
        while tasks.set.try_join_next().is_some() {}
        Some(tasks.set.spawn_on(task, &self.runtime))
    }

    fn agent_key(&self, agent: &str) -> String {
        format!("roar/{}/agent/{agent}", self.system)
    }

    fn node_key(&self, node: &str) -> String {
        format!("roar/{}/node/{node}", self.system)
    }

    fn alive_prefix(&self) -> String {
        wire::agent_alive_key(&self.system, "")
    }

    /// Closes everything; false if it already was.
    fn shutdown(&self) -> bool {
        let state = {
            let mut state = self.state();
            if state.closed {
                return false;
            }
            state.closed = true;
            std::mem::take(&mut *state)
        };
        if let Some(directory) = self.directory.upgrade() {
            directory.set_remote(None);
        }
        self.closing.send_replace(true);
        {
            let mut tasks = self.tasks();
            tasks.open = false;
            tasks.set.abort_all();
        }
        // Proxies, tokens, subscribers and pending replies go here: remote agents look
        // down to local ones, local ones disappear for the others.
        drop(state);
        true
    }

    async fn declare_node_subscribers(self: &Arc<Self>) -> Result<(), TransportError> {
        let me = self.clone();
        let key = self.node_key(&self.id);
        let replies = self
            .session
            .declare_subscriber(key.clone())
            .callback(move |sample: Sample| me.on_node_sample(&key, &sample))
            .await
            .map_err(zenoh_error)?;
        let me = self.clone();
        let alive = self
            .session
            .liveliness()
            .declare_subscriber(format!("{}*", self.alive_prefix()))
            .history(true)
            .callback(move |sample: Sample| me.on_liveliness(&sample))
            .await
            .map_err(zenoh_error)?;
        let mut state = self.state();
        if state.closed {
            return Err(TransportError::Zenoh("closed while connecting".into()));
        }
        state.subscribers.extend([replies, alive]);
        Ok(())
    }

    // ----- local agents ----------------------------------------------------------

    /// Declares the subscriber, then the token, of a local agent: a peer that sees the
    /// token can reach it.
    async fn declare_local(self: &Arc<Self>, inbox: &Inbox) -> Option<LocalAgent> {
        let name = inbox.name.shared().clone();
        {
            let mut state = self.state();
            if state.closed || state.locals.contains_key(&name) {
                return None;
            }
            if !state.declaring.insert(name.clone()) {
                return None;
            }
        }
        let me = self.clone();
        let (agent, key) = (name.clone(), self.agent_key(&name));
        let subscriber = self
            .session
            .declare_subscriber(key.clone())
            .callback(move |sample: Sample| me.on_agent_sample(&agent, &key, &sample))
            .await;
        let token = match subscriber {
            Ok(_) => Some(
                self.session
                    .liveliness()
                    .declare_token(format!("{}{name}", self.alive_prefix()))
                    .await,
            ),
            Err(_) => None,
        };
        self.state().declaring.remove(&name);
        match (subscriber, token) {
            (Ok(subscriber), Some(Ok(token))) => Some(LocalAgent {
                _subscriber: subscriber,
                _token: token,
            }),
            (Err(e), _) | (_, Some(Err(e))) => {
                tracing::warn!(target: "roar::transport", agent = %name, error = %e, "agent not reachable");
                None
            }
            (Ok(_), None) => None,
        }
    }

    /// Keeps `local` declared until the agent stops (its inbox closes) or the link does.
    ///
    /// Zenoh entities are never dropped under the state lock: undeclaring a token
    /// runs this node's liveliness callback on the spot, which takes the lock.
    fn keep_local(self: Arc<Self>, inbox: Inbox, local: LocalAgent) {
        let refused = {
            let mut state = self.state();
            if state.closed {
                Some(local)
            } else {
                state.locals.insert(inbox.name.shared().clone(), local)
            }
        };
        drop(refused);
        let mut closing = self.closing.subscribe();
        let node = self.clone();
        self.spawn(async move {
            tokio::select! {
                () = inbox.closed() => {
                    let gone = node.state().locals.remove(&*inbox.name);
                    drop(gone);
                }
                _ = closing.wait_for(|c| *c) => {}
            }
        });
    }

    // ----- proxies -----------------------------------------------------------------

    /// The proxy of a remote agent, created if needed (None once closed).
    fn agent_proxy(&self, agent: Arc<str>) -> Option<Inbox> {
        let node = self.me()?;
        let mut state = self.state();
        if state.closed {
            return None;
        }
        if let Some(p) = state.proxies.get(&agent) {
            return Some(p.inbox.clone());
        }
        let proxy = node.start_proxy(agent.clone(), self.agent_key(&agent));
        let inbox = proxy.inbox.clone();
        state.proxies.insert(agent, proxy);
        Some(inbox)
    }

    /// The proxy of the mission of node `node`.
    fn mission_proxy(&self, node: &str) -> Option<Inbox> {
        let me = self.me()?;
        let mut state = self.state();
        if state.closed {
            return None;
        }
        if let Some(p) = state.missions_elsewhere.get(node) {
            return Some(p.inbox.clone());
        }
        let proxy = me.start_proxy(MISSION.into(), self.node_key(node));
        let inbox = proxy.inbox.clone();
        state.missions_elsewhere.insert(node.to_string(), proxy);
        Some(inbox)
    }

    /// An inbox named `agent` whose messages are put, in order, on `key`.
    fn start_proxy(self: Arc<Self>, agent: Arc<str>, key: String) -> Proxy {
        let (inbox, mut rx) = Inbox::open(AgentName::from(agent.clone()));
        let (stop, mut stopped) = oneshot::channel::<()>();
        let node = self.clone();
        self.spawn(async move {
            let publisher = node
                .session
                .declare_publisher(key.clone())
                .congestion_control(CongestionControl::Block)
                .express(true)
                .await;
            let publisher = match publisher {
                Ok(p) => p,
                Err(e) => {
                    tracing::warn!(target: "roar::transport", key, error = %e, "no publisher");
                    return;
                }
            };
            loop {
                tokio::select! {
                    biased;
                    _ = &mut stopped => break,
                    msg = rx.recv() => match msg {
                        Some(msg) => node.forward(&publisher, &agent, msg).await,
                        None => break,
                    },
                }
            }
        });
        Proxy { inbox, _stop: stop }
    }

    // ----- outgoing ----------------------------------------------------------------

    fn envelope(&self, msg: WireMsg) -> Envelope {
        Envelope {
            v: WIRE_VERSION,
            from: self.id.clone(),
            msg,
        }
    }

    async fn forward(&self, publisher: &Publisher<'_>, target: &Arc<str>, msg: Msg) {
        let Some((msg, requester)) = self.outgoing(target, msg) else {
            return;
        };
        let sent = match wire::encode(&self.envelope(msg), self.limit) {
            Ok(bytes) => publisher.put(bytes).await.map_err(|e| e.to_string()),
            Err(e) => Err(e.to_string()),
        };
        match sent {
            Ok(()) => self.counters.sent(),
            Err(reason) => {
                tracing::warn!(target: "roar::transport", agent = %target, %reason, "message not sent");
                // A constraint that cannot be sent fails at once rather than vanish.
                if let Some((from, id, goal)) = requester {
                    let failure = Failure::new(
                        target,
                        FailureKind::Unsatisfiable {
                            reasons: vec![format!("cannot be sent to {target}: {reason}")],
                        },
                    )
                    .on(id, goal);
                    from.send(Msg::Update {
                        id,
                        update: Update::Failed(failure),
                    });
                }
            }
        }
    }

    /// `msg` as it travels to `target`, and for a constraint, who to tell if it cannot.
    #[allow(clippy::type_complexity)]
    fn outgoing(
        &self,
        target: &Arc<str>,
        msg: Msg,
    ) -> Option<(WireMsg, Option<(Inbox, ConstraintId, String)>)> {
        let wire = match msg {
            Msg::Constrain(req) => {
                let from = self.addr_out(&req.from, req.id, target);
                let requester = (req.from, req.id, req.goal.to_string());
                let wire = WireMsg::Constrain {
                    id: req.id,
                    kind: req.kind,
                    goal: Expr::clone(&req.goal),
                    from,
                    provenance: req.provenance.to_vec(),
                    context: req.context,
                };
                return Some((wire, Some(requester)));
            }
            Msg::Release { id, ack } => {
                self.state().missions_here.remove(&id);
                WireMsg::Release {
                    id,
                    ack: ack.map(|tx| self.expect(target, Slot::Released(tx))),
                }
            }
            Msg::Pause { id } => WireMsg::Pause { id },
            Msg::Resume { id } => WireMsg::Resume { id },
            Msg::Update { id, update } => WireMsg::Update { id, update },
            Msg::Subscribe { var, subscriber } => WireMsg::Subscribe {
                var: var.to_string(),
                subscriber: self.addr_out(&subscriber, ConstraintId(0), target),
            },
            Msg::VarChanged { var, value } => WireMsg::VarChanged { var, value },
            Msg::Negotiate {
                serving,
                avoid,
                blocked,
                reply,
            } => WireMsg::Negotiate {
                serving,
                avoid,
                blocked,
                reply: self.expect(target, Slot::Negotiated(reply)),
            },
            Msg::Live { reply } => WireMsg::Live {
                reply: self.expect(target, Slot::Live(reply)),
            },
            Msg::Read { var, reply } => WireMsg::Read {
                var: var.to_string(),
                reply: self.expect(target, Slot::Read(reply)),
            },
            // A recipe offers a make only to a target in its own process; one that
            // reached a proxy anyway is declined, and goes the usual way.
            Msg::Probe(probe) => {
                let _ = probe.answer.send(false);
                return None;
            }
        };
        Some((wire, None))
    }

    /// How `inbox` (a local agent, or the mission asking `target` for `id`) is
    /// addressed from afar.
    fn addr_out(&self, inbox: &Inbox, id: ConstraintId, target: &Arc<str>) -> Addr {
        if &*inbox.name == MISSION {
            let mut state = self.state();
            state.missions_here.retain(|_, (_, m)| !m.is_closed());
            state
                .missions_here
                .insert(id, (target.clone(), inbox.clone()));
        }
        Addr {
            agent: inbox.name.to_string(),
            node: self.id.clone(),
        }
    }

    /// A correlation number for the answer `slot` waits for from `agent`.
    fn expect(&self, agent: &Arc<str>, slot: Slot) -> u64 {
        let corr = self.next_corr.fetch_add(1, Ordering::Relaxed);
        let mut state = self.state();
        if !state.closed {
            let agent = agent.clone();
            state.pending.insert(corr, Pending { agent, slot });
        }
        corr
    }

    async fn put(&self, key: &str, msg: WireMsg) {
        let sent = match wire::encode(&self.envelope(msg), self.limit) {
            Ok(bytes) => self
                .session
                .put(key, bytes)
                .congestion_control(CongestionControl::Block)
                .express(true)
                .await
                .map_err(|e| e.to_string()),
            Err(e) => Err(e.to_string()),
        };
        match sent {
            Ok(()) => self.counters.sent(),
            Err(reason) => {
                tracing::warn!(target: "roar::transport", key, %reason, "reply not sent")
            }
        }
    }

    /// A reply channel for a local agent; its answer goes back to `node` as `corr`.
    fn answer_later<T: Send + 'static>(
        &self,
        node: &str,
        corr: u64,
        answer: impl FnOnce(T) -> Answer + Send + 'static,
    ) -> Option<oneshot::Sender<T>> {
        let me = self.me()?;
        let (tx, rx) = oneshot::channel();
        let key = self.node_key(node);
        self.spawn(async move {
            // A reply channel dropped unanswered is told too: the asker's waits end.
            let answer = rx.await.map(answer).unwrap_or(Answer::Dropped);
            me.put(&key, WireMsg::Reply { corr, answer }).await;
        });
        Some(tx)
    }

    // ----- incoming ----------------------------------------------------------------

    fn decode(&self, key: &str, sample: &Sample) -> Option<Envelope> {
        match wire::decode(&sample.payload().to_bytes(), self.limit) {
            Ok(envelope) => Some(envelope),
            Err(refusal) => {
                self.counters.refused(key, &refusal);
                None
            }
        }
    }

    fn on_agent_sample(&self, agent: &Arc<str>, key: &str, sample: &Sample) {
        let Some(envelope) = self.decode(key, sample) else {
            return;
        };
        match self.to_agent(agent, envelope) {
            Ok(()) => self.counters.received(),
            Err(why) => self.counters.refused(key, &Refusal::Malformed(why)),
        }
    }

    fn to_agent(&self, agent: &Arc<str>, envelope: Envelope) -> Result<(), String> {
        let node = envelope.from;
        let msg = match envelope.msg {
            WireMsg::Constrain {
                id,
                kind,
                goal,
                from,
                provenance,
                context,
            } => Msg::Constrain(Request {
                id,
                kind,
                goal: Arc::new(goal),
                from: self.inbox_in(&from)?,
                provenance: ProvenanceStack::from_links(provenance)
                    .ok_or("a constraint without provenance")?,
                context,
            }),
            WireMsg::Release { id, ack } => Msg::Release {
                id,
                ack: ack.and_then(|corr| self.answer_later(&node, corr, |()| Answer::Released)),
            },
            WireMsg::Pause { id } => Msg::Pause { id },
            WireMsg::Resume { id } => Msg::Resume { id },
            WireMsg::Update { id, update } => Msg::Update { id, update },
            WireMsg::Subscribe { var, subscriber } => Msg::Subscribe {
                var: var.into(),
                subscriber: self.inbox_in(&subscriber)?,
            },
            WireMsg::VarChanged { var, value } => Msg::VarChanged { var, value },
            WireMsg::Negotiate {
                serving,
                avoid,
                blocked,
                reply,
            } => {
                let answer = |switched_to| Answer::Negotiated { switched_to };
                let Some(reply) = self.answer_later(&node, reply, answer) else {
                    return Ok(());
                };
                Msg::Negotiate {
                    serving,
                    avoid,
                    blocked,
                    reply,
                }
            }
            WireMsg::Live { reply } => {
                let answer = |constraints| Answer::Live { constraints };
                let Some(reply) = self.answer_later(&node, reply, answer) else {
                    return Ok(());
                };
                Msg::Live { reply }
            }
            WireMsg::Read { var, reply } => {
                let answer = |value| Answer::Read { value };
                let Some(reply) = self.answer_later(&node, reply, answer) else {
                    return Ok(());
                };
                Msg::Read {
                    var: var.into(),
                    reply,
                }
            }
            WireMsg::Reply { .. } => return Err("a reply sent to an agent".into()),
        };
        // An agent that stopped meanwhile drops it, as a closed inbox would.
        if let Some(inbox) = self.directory.upgrade().and_then(|d| d.local_inbox(agent)) {
            inbox.send(msg);
        }
        Ok(())
    }

    /// The inbox an address received from another node stands for here.
    fn inbox_in(&self, addr: &Addr) -> Result<Inbox, String> {
        if addr.node == self.id {
            return Err(format!("`{}` claims to be in this process", addr.agent));
        }
        if addr.agent == MISSION {
            return self
                .mission_proxy(&addr.node)
                .ok_or_else(|| "closed".into());
        }
        let directory = self.directory.upgrade().ok_or("the system is gone")?;
        if directory.local_inbox(&addr.agent).is_some() {
            return Err(format!("`{}` is an agent of this process", addr.agent));
        }
        // The sender is alive even if its token has not arrived yet.
        self.agent_proxy(addr.agent.as_str().into())
            .ok_or_else(|| "closed".into())
    }

    fn on_node_sample(&self, key: &str, sample: &Sample) {
        let Some(envelope) = self.decode(key, sample) else {
            return;
        };
        match self.to_node(envelope.msg) {
            Ok(()) => self.counters.received(),
            Err(why) => self.counters.refused(key, &Refusal::Malformed(why)),
        }
    }

    fn to_node(&self, msg: WireMsg) -> Result<(), String> {
        match msg {
            WireMsg::Update { id, update } => {
                let mut state = self.state();
                let done = matches!(update, Update::Succeeded | Update::Failed(_));
                let mission = if done {
                    state.missions_here.remove(&id)
                } else {
                    state.missions_here.get(&id).cloned()
                };
                let mission = mission.map(|(_, inbox)| inbox);
                drop(state);
                if let Some(mission) = mission {
                    mission.send(Msg::Update { id, update });
                }
                Ok(())
            }
            WireMsg::Reply { corr, answer } => {
                let Some(pending) = self.state().pending.remove(&corr) else {
                    // Its agent went down meanwhile.
                    return Ok(());
                };
                answered(pending.slot, answer)
            }
            _ => Err("a message for an agent sent to a node".into()),
        }
    }

    fn on_liveliness(&self, sample: &Sample) {
        let prefix = self.alive_prefix();
        let Some(agent) = sample.key_expr().as_str().strip_prefix(&prefix) else {
            return;
        };
        let local = self
            .directory
            .upgrade()
            .is_some_and(|d| d.local_inbox(agent).is_some());
        if local || wire::check_chunk(agent).is_err() {
            return;
        }
        let agent: Arc<str> = agent.into();
        match sample.kind() {
            SampleKind::Put => {
                tracing::debug!(target: "roar::transport", %agent, "agent up");
                (self.seen.lock())
                    .unwrap_or_else(PoisonError::into_inner)
                    .insert(agent.clone());
                self.alive.send_modify(|a| {
                    a.insert(agent);
                });
            }
            SampleKind::Delete => {
                tracing::info!(target: "roar::transport", %agent, "agent down");
                self.alive.send_modify(|a| {
                    a.remove(&agent);
                });
                // Dropped outside the lock: the proxy's forwarder stops, its inbox
                // closes, and the agents that watch it see it down.
                let (proxy, unanswered, missions) = {
                    let mut state = self.state();
                    let proxy = state.proxies.remove(&agent);
                    let asked: Vec<ConstraintId> = (state.missions_here.iter())
                        .filter(|(_, (target, _))| *target == agent)
                        .map(|(id, _)| *id)
                        .collect();
                    let missions: Vec<_> = (asked.iter())
                        .filter_map(|id| state.missions_here.remove(id))
                        .collect();
                    let corrs: Vec<u64> = (state.pending.iter())
                        .filter(|(_, p)| p.agent == agent)
                        .map(|(corr, _)| *corr)
                        .collect();
                    let unanswered: Vec<Pending> = (corrs.iter())
                        .filter_map(|corr| state.pending.remove(corr))
                        .collect();
                    (proxy, unanswered, missions)
                };
                drop((proxy, unanswered, missions));
            }
        }
    }
}

/// Hands `answer` to the local agent waiting in `slot`.
fn answered(slot: Slot, answer: Answer) -> Result<(), String> {
    match (slot, answer) {
        (_, Answer::Dropped) => {}
        (Slot::Released(tx), Answer::Released) => {
            let _ = tx.send(());
        }
        (Slot::Negotiated(tx), Answer::Negotiated { switched_to }) => {
            let _ = tx.send(switched_to);
        }
        (Slot::Live(tx), Answer::Live { constraints }) => {
            let _ = tx.send(constraints);
        }
        (Slot::Read(tx), Answer::Read { value }) => {
            let _ = tx.send(value);
        }
        _ => return Err("a reply of the wrong kind".into()),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn id_tags_fit_their_bits_and_are_never_zero() {
        for zid in [
            "",
            "0",
            "a1b2c3d4e5f60718",
            "ffffffffffffffffffffffffffffffff",
        ] {
            let tag = id_tag(zid);
            assert!((1..1 << ID_TAG_BITS).contains(&tag), "{zid}: {tag}");
        }
        assert_ne!(id_tag("a1"), id_tag("a2"));
    }
}
