//! The action link: an agent's actions called in the process that serves them
//! (docs/DESIGN.md, §6; `crate::remote`).
//!
//! When agents run in several processes, the functional layer of an agent may live in
//! another process than the agent (a robot's hardware is driven by one process). The
//! caller's side is a [`LinkForwarder`], the `ActionForwarder` of the generated
//! `Forwarded` actions; the serving side runs each call on an `ActionHandler` (the
//! generated `dispatch` over the user's implementations) with a relayed action
//! context, whose `set`s come back to the caller's context, in order, before the
//! answer. Why it is shaped so:
//!
//! - **One protocol.** The calls travel on this link's session, in the transport's
//!   envelope ([`ActionMsg`] is a payload beside the agents' messages): same version,
//!   same size limit, same name checks, same counters ([`crate::WireStats`]), and the
//!   link's liveliness and tasks.
//! - **Keys**, under `roar/<system>/actions/`: `serve/<agent>` carries the calls and
//!   cancels for the actions of `<agent>` (one subscriber, in the process that serves
//!   them); `caller/<node>` carries the sets and answers of that caller's calls;
//!   `alive/serve/<agent>` and `alive/caller/<node>` are the liveliness tokens of
//!   both sides.
//! - **Nothing waits for ever.** A call waits at most [`SERVER_PATIENCE`] for a server
//!   of its agent to be seen, and not at all once the link is closing; when the server's token goes away (its process stopped
//!   serving, closed, or crashed: Zenoh's lease), every pending call for that agent
//!   ends with a `Transport` failure, as when the link closes. When the caller's token
//!   goes away, the server aborts its calls.
//! - **Cancel and pause cross too.** Dropping a call's future (its recipe ended, was
//!   aborted or released) sends `Cancel`: the server aborts the action's task, which
//!   drops its future as in one process, and its context reads as cancelled. A pause
//!   of the calling recipe is sent as `Running { running: false }`: the server stops
//!   polling the action until the resume, and the action's context reads as paused.
//! - **Ordered.** A call's sets and its answer are put on one key, by the one task
//!   that runs the call, so they arrive in order.

use std::collections::{BTreeMap, BTreeSet};
use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError, Weak};
use std::time::Duration;

use tokio::sync::{mpsc, watch};
use tokio::task::AbortHandle;
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

use super::super::config::TransportError;
use super::super::wire::{self, ActionMsg, Envelope, Refusal, WIRE_VERSION};
use super::{LinkInner, Node, zenoh_error};
use crate::action::{ActionContext, CallHandle, CallState};
use crate::remote::{ActionCall, ActionFailure, ActionForwarder, ActionHandler};
use crate::value::Value;

/// How long a call waits for a server of its agent to be seen, real time.
pub const SERVER_PATIENCE: Duration = Duration::from_secs(5);

type BoxedAnswer = Pin<Box<dyn Future<Output = Result<Value, ActionFailure>> + Send>>;
type Handler = Arc<dyn Fn(ActionCall, ActionContext) -> BoxedAnswer + Send + Sync>;

fn prefix(node: &Node) -> String {
    format!("roar/{}/actions", node.system)
}

fn serve_key(node: &Node, agent: &str) -> String {
    format!("{}/serve/{agent}", prefix(node))
}

fn caller_key(node: &Node, caller: &str) -> String {
    format!("{}/caller/{caller}", prefix(node))
}

/// Encodes and puts `msg` on `key`, counted; false (logged) when it could not be sent.
fn put(node: &Node, key: &str, msg: ActionMsg) -> bool {
    let envelope = Envelope {
        v: WIRE_VERSION,
        from: node.id.clone(),
        msg,
    };
    let sent = match wire::encode(&envelope, node.limit) {
        Ok(bytes) => node
            .session
            .put(key, bytes)
            .wait()
            .map_err(|e| e.to_string()),
        Err(e) => Err(e.to_string()),
    };
    match sent {
        Ok(()) => {
            node.counters.sent();
            true
        }
        Err(reason) => {
            tracing::warn!(target: "roar::transport", key, %reason, "action message not sent");
            false
        }
    }
}

/// The message in `sample`, or None (refused, counted and logged).
fn decode(node: &Node, key: &str, sample: &Sample) -> Option<Envelope<ActionMsg>> {
    match wire::decode::<ActionMsg>(&sample.payload().to_bytes(), node.limit) {
        Ok(envelope) => Some(envelope),
        Err(refusal) => {
            node.counters.refused(key, &refusal);
            None
        }
    }
}

fn check_agents(agents: &[&str]) -> Result<(), TransportError> {
    for agent in agents {
        wire::check_chunk(agent).map_err(|reason| TransportError::InvalidName {
            name: agent.to_string(),
            reason,
        })?;
    }
    Ok(())
}

// ----- the serving side ----------------------------------------------------------

/// Serves the actions of some agents to the other processes until dropped.
pub struct ServedActions {
    server: Arc<Server>,
    /// Subscribers and tokens, undeclared when dropped.
    _declared: Vec<Box<dyn Send + Sync>>,
}

/// A call running here for a caller elsewhere.
struct Running {
    agent: String,
    recipe: Option<String>,
    task: AbortHandle,
    /// Pauses and resumes the call's context; dropped with the call (cancelled).
    handle: CallHandle,
}

struct Server {
    node: Weak<Node>,
    handler: Handler,
    agents: BTreeSet<String>,
    calls: Mutex<BTreeMap<(String, u64), Running>>,
}

impl ServedActions {
    /// `(agent, recipe)` of every call running here now, for callers elsewhere (the
    /// recipe when the caller said).
    pub fn calls_in_flight(&self) -> Vec<(String, Option<String>)> {
        (self.server.calls().values())
            .map(|r| (r.agent.clone(), r.recipe.clone()))
            .collect()
    }
}

impl Drop for ServedActions {
    fn drop(&mut self) {
        for (_, call) in std::mem::take(&mut *self.server.calls()) {
            call.task.abort();
        }
    }
}

impl Server {
    fn calls(&self) -> MutexGuard<'_, BTreeMap<(String, u64), Running>> {
        self.calls.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn on_sample(self: &Arc<Self>, agent: &str, key: &str, sample: &Sample) {
        let Some(node) = self.node.upgrade() else {
            return;
        };
        let Some(envelope) = decode(&node, key, sample) else {
            return;
        };
        let caller = envelope.from;
        let outcome = match envelope.msg {
            ActionMsg::Call {
                id,
                call,
                recipe,
                values,
            } if call.agent == agent => {
                self.start(&node, caller, id, call, recipe, values);
                Ok(())
            }
            ActionMsg::Call { call, .. } => Err(format!(
                "a call of `{}` on the key of `{agent}`",
                call.agent
            )),
            ActionMsg::Cancel { id } => {
                if let Some(call) = self.calls().remove(&(caller, id)) {
                    call.task.abort();
                }
                Ok(())
            }
            ActionMsg::Running { id, running } => {
                if let Some(call) = self.calls().get(&(caller, id)) {
                    call.handle.set_running(running);
                }
                Ok(())
            }
            ActionMsg::Set { .. } | ActionMsg::Done { .. } => {
                Err("an answer sent to a server".to_string())
            }
        };
        match outcome {
            Ok(()) => node.counters.received(),
            Err(why) => node.counters.refused(key, &Refusal::Malformed(why)),
        }
    }

    /// Runs `call` in a task of the link, its sets and answer put on the caller's key.
    fn start(
        self: &Arc<Self>,
        node: &Arc<Node>,
        caller: String,
        id: u64,
        call: ActionCall,
        recipe: Option<String>,
        values: Vec<(String, Value)>,
    ) {
        let reply_to = caller_key(node, &caller);
        let relay = {
            let (node, key) = (Arc::downgrade(node), reply_to.clone());
            move |var: &str, value: &Value| {
                if let Some(node) = node.upgrade() {
                    let (var, value) = (var.to_string(), value.clone());
                    put(&node, &key, ActionMsg::Set { id, var, value });
                }
            }
        };
        let (ctx, handle) = ActionContext::relayed(&call.agent, recipe.as_deref(), values, relay);
        let (agent, work) = (call.agent.clone(), (self.handler)(call, ctx.clone()));
        let server = Arc::downgrade(self);
        let weak_node = Arc::downgrade(node);
        let key = (caller, id);
        let done_key = key.clone();
        // Noted before the task can end and remove itself.
        let mut calls = self.calls();
        let task = node.spawn(async move {
            let result = gated(&ctx, work).await;
            if let Some(server) = server.upgrade() {
                let running = server.calls().remove(&done_key);
                if let Some(call) = running {
                    call.handle.returned();
                }
            }
            if let Some(node) = weak_node.upgrade() {
                put(&node, &reply_to, ActionMsg::Done { id, result });
            }
        });
        if let Some(task) = task {
            calls.insert(
                key,
                Running {
                    agent,
                    recipe,
                    task,
                    handle,
                },
            );
        }
    }

    /// A caller went away: its calls stop.
    fn forget(&self, caller: &str) {
        let gone: Vec<Running> = {
            let mut calls = self.calls();
            let keys: Vec<(String, u64)> = (calls.keys())
                .filter(|(c, _)| c == caller)
                .cloned()
                .collect();
            keys.iter().filter_map(|k| calls.remove(k)).collect()
        };
        if !gone.is_empty() {
            tracing::info!(target: "roar::transport", caller, calls = gone.len(), "caller gone: its calls stopped");
        }
        for call in gone {
            call.task.abort();
        }
    }
}

/// Drives `work` while the call is not paused, as a recipe's gate does in one process.
async fn gated<T>(ctx: &ActionContext, work: impl Future<Output = T>) -> T {
    let mut work = std::pin::pin!(work);
    loop {
        if ctx.is_paused() {
            ctx.resumed().await;
            continue;
        }
        tokio::select! {
            biased;
            out = &mut work => return out,
            () = ctx.paused() => {
                // Paused, or over (then the task is being aborted, or it returns).
                if ctx.state() != CallState::Running {
                    return work.await;
                }
            }
        }
    }
}

impl LinkInner {
    /// Serves the actions of `agents` on `handler` (see the module docs).
    pub(crate) async fn serve_actions<H: ActionHandler>(
        &self,
        agents: &[&str],
        handler: H,
    ) -> Result<ServedActions, TransportError> {
        check_agents(agents)?;
        let node = &self.node;
        let handler = Arc::new(handler);
        let handler: Handler = Arc::new(move |call, ctx| {
            let handler = handler.clone();
            Box::pin(async move { handler.run(call, ctx).await })
        });
        let server = Arc::new(Server {
            node: Arc::downgrade(node),
            handler,
            agents: agents.iter().map(|a| a.to_string()).collect(),
            calls: Mutex::default(),
        });
        let mut declared: Vec<Box<dyn Send + Sync>> = Vec::new();
        let callers_prefix = format!("{}/alive/caller/", prefix(node));
        let weak = Arc::downgrade(&server);
        let callers = node
            .session
            .liveliness()
            .declare_subscriber(format!("{callers_prefix}*"))
            .callback(move |sample: Sample| {
                if sample.kind() == SampleKind::Delete
                    && let Some(caller) = sample.key_expr().as_str().strip_prefix(&callers_prefix)
                    && let Some(server) = weak.upgrade()
                {
                    server.forget(caller);
                }
            })
            .await
            .map_err(zenoh_error)?;
        declared.push(Box::new(callers));
        for agent in &server.agents {
            let key = serve_key(node, agent);
            let (weak, agent_name, sample_key) =
                (Arc::downgrade(&server), agent.clone(), key.clone());
            let calls: Subscriber<()> = node
                .session
                .declare_subscriber(key)
                .callback(move |sample: Sample| {
                    if let Some(server) = weak.upgrade() {
                        server.on_sample(&agent_name, &sample_key, &sample);
                    }
                })
                .await
                .map_err(zenoh_error)?;
            // The token after the subscriber: a caller that sees it can reach it.
            let token: LivelinessToken = node
                .session
                .liveliness()
                .declare_token(format!("{}/alive/serve/{agent}", prefix(node)))
                .await
                .map_err(zenoh_error)?;
            declared.push(Box::new(calls));
            declared.push(Box::new(token));
        }
        Ok(ServedActions {
            server,
            _declared: declared,
        })
    }

    /// The forwarder of this process's calls to the processes that serve the actions
    /// (the same one every time: the answers to this node's calls share one key).
    pub(crate) async fn forward_actions(&self) -> Result<LinkForwarder, TransportError> {
        let node = &self.node;
        // Held across the declarations, so that two first calls make one caller.
        let mut slot = node.action_caller.lock().await;
        if let Some(caller) = slot.clone().and_then(|c| c.downcast::<Caller>().ok()) {
            return Ok(LinkForwarder { caller });
        }
        let caller = Arc::new(Caller {
            node: Arc::downgrade(node),
            pending: Mutex::default(),
            next_id: AtomicU64::new(0),
            servers: watch::Sender::new(BTreeSet::new()),
            declared: Mutex::default(),
        });
        let key = caller_key(node, &node.id);
        let (weak, sample_key) = (Arc::downgrade(&caller), key.clone());
        let answers = node
            .session
            .declare_subscriber(key)
            .callback(move |sample: Sample| {
                if let Some(caller) = weak.upgrade() {
                    caller.on_sample(&sample_key, &sample);
                }
            })
            .await
            .map_err(zenoh_error)?;
        let servers_prefix = format!("{}/alive/serve/", prefix(node));
        let weak = Arc::downgrade(&caller);
        let servers = node
            .session
            .liveliness()
            .declare_subscriber(format!("{servers_prefix}*"))
            .history(true)
            .callback(move |sample: Sample| {
                let Some(agent) = sample.key_expr().as_str().strip_prefix(&servers_prefix) else {
                    return;
                };
                if let Some(caller) = weak.upgrade() {
                    caller.server_is(agent, sample.kind() == SampleKind::Put);
                }
            })
            .await
            .map_err(zenoh_error)?;
        let token = node
            .session
            .liveliness()
            .declare_token(format!("{}/alive/caller/{}", prefix(node), node.id))
            .await
            .map_err(zenoh_error)?;
        caller.declared().extend([
            Box::new(answers) as Box<dyn Send + Sync>,
            Box::new(servers),
            Box::new(token),
        ]);
        *slot = Some(caller.clone() as Arc<dyn std::any::Any + Send + Sync>);
        Ok(LinkForwarder { caller })
    }
}

// ----- the calling side ----------------------------------------------------------

/// What a call waiting here receives: the sets of its action, then its answer.
enum Reply {
    Set(String, Value),
    Done(Result<Value, ActionFailure>),
}

/// A call waiting here for its answer.
struct Pending {
    agent: String,
    replies: mpsc::UnboundedSender<Reply>,
}

struct Caller {
    node: Weak<Node>,
    pending: Mutex<BTreeMap<u64, Pending>>,
    next_id: AtomicU64,
    /// The agents whose actions some process serves (their token is up).
    servers: watch::Sender<BTreeSet<String>>,
    declared: Mutex<Vec<Box<dyn Send + Sync>>>,
}

/// Forwards this process's action calls over the link (the `ActionForwarder` of the
/// generated `Forwarded` actions). Cheap to clone; it works while its link is open,
/// and its calls end with a `Transport` failure once it closes.
#[derive(Clone)]
pub struct LinkForwarder {
    caller: Arc<Caller>,
}

impl LinkForwarder {
    /// The agents whose actions a process serves now, as their tokens say; follow it.
    pub fn served(&self) -> watch::Receiver<BTreeSet<String>> {
        self.caller.servers.subscribe()
    }
}

impl Caller {
    fn pending(&self) -> MutexGuard<'_, BTreeMap<u64, Pending>> {
        self.pending.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn declared(&self) -> MutexGuard<'_, Vec<Box<dyn Send + Sync>>> {
        self.declared.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn on_sample(&self, key: &str, sample: &Sample) {
        let Some(node) = self.node.upgrade() else {
            return;
        };
        let Some(envelope) = decode(&node, key, sample) else {
            return;
        };
        let (id, reply) = match envelope.msg {
            ActionMsg::Set { id, var, value } => (id, Reply::Set(var, value)),
            ActionMsg::Done { id, result } => (id, Reply::Done(result)),
            _ => {
                let why = Refusal::Malformed("a call sent to a caller".into());
                return node.counters.refused(key, &why);
            }
        };
        node.counters.received();
        // A call already dropped has no one to tell.
        if let Some(pending) = self.pending().get(&id) {
            let _ = pending.replies.send(reply);
        }
    }

    /// The server of `agent`'s actions appeared or went away; gone, the calls waiting
    /// for it end (their channels close).
    fn server_is(&self, agent: &str, up: bool) {
        self.servers.send_modify(|s| {
            if up {
                s.insert(agent.to_string());
            } else {
                s.remove(agent);
            }
        });
        if !up {
            self.pending().retain(|_, p| p.agent != agent);
        }
    }
}

/// A call in flight: dropped unanswered, it is cancelled where it runs.
struct InFlight {
    caller: Arc<Caller>,
    node: Arc<Node>,
    key: String,
    id: u64,
    answered: bool,
}

impl Drop for InFlight {
    fn drop(&mut self) {
        self.caller.pending().remove(&self.id);
        if !self.answered {
            put(&self.node, &self.key, ActionMsg::Cancel { id: self.id });
        }
    }
}

impl ActionForwarder for LinkForwarder {
    async fn call(&self, call: ActionCall, ctx: ActionContext) -> Result<Value, ActionFailure> {
        let caller = &self.caller;
        let closed = || ActionFailure::Transport("the link is closed".into());
        let node = caller.node.upgrade().ok_or_else(closed)?;
        let agent = call.agent.clone();
        // Right after start-up the server's token may not have reached this process;
        // once the link closes no server can be seen (the process is leaving: its
        // recipes' `end` blocks must not wait for a server that went away).
        let mut closing = node.closing.subscribe();
        let mut served = caller.servers.subscribe();
        let seen = tokio::select! {
            biased;
            _ = closing.wait_for(|c| *c) => return Err(closed()),
            seen = tokio::time::timeout(SERVER_PATIENCE, served.wait_for(|s| s.contains(&agent))) => {
                matches!(seen, Ok(Ok(_)))
            }
        };
        if !seen {
            return Err(ActionFailure::Transport(format!(
                "no process serves the actions of `{agent}`"
            )));
        }
        let id = caller.next_id.fetch_add(1, Ordering::Relaxed) + 1;
        let (tx, mut rx) = mpsc::unbounded_channel();
        caller.pending().insert(
            id,
            Pending {
                agent: agent.clone(),
                replies: tx,
            },
        );
        let key = serve_key(&node, &agent);
        let mut in_flight = InFlight {
            caller: caller.clone(),
            node: node.clone(),
            key: key.clone(),
            id,
            answered: false,
        };
        let what = call.to_string();
        // What cannot cross (an opaque value) stays here.
        let values = (ctx.values().into_iter())
            .filter(|(_, v)| !matches!(v, Value::Opaque(_)))
            .collect();
        let recipe = ctx.recipe().map(str::to_string);
        if !put(
            &node,
            &key,
            ActionMsg::Call {
                id,
                call,
                recipe,
                values,
            },
        ) {
            in_flight.answered = true;
            return Err(ActionFailure::Transport(format!(
                "{what} could not be sent"
            )));
        }
        relay_pauses(&node, &key, id, &ctx);
        drop(node);
        loop {
            let reply = tokio::select! {
                reply = rx.recv() => reply,
                _ = closing.wait_for(|c| *c) => None,
            };
            match reply {
                Some(Reply::Set(var, value)) => {
                    // Refused only when the calling agent is going down, which drops
                    // this future (and cancels the call) anyway.
                    let _ = ctx.set(&var, value).await;
                }
                Some(Reply::Done(result)) => {
                    in_flight.answered = true;
                    return result;
                }
                None => {
                    in_flight.answered = true;
                    return Err(ActionFailure::Transport(format!(
                        "{what}: the process serving `{agent}` went away"
                    )));
                }
            }
        }
    }
}

/// Tells the server when the calling recipe pauses and resumes, until the call ends.
fn relay_pauses(node: &Arc<Node>, key: &str, id: u64, ctx: &ActionContext) {
    let (weak, key, ctx) = (Arc::downgrade(node), key.to_string(), ctx.clone());
    node.spawn(async move {
        let tell = |running: bool| {
            weak.upgrade()
                .is_some_and(|node| put(&node, &key, ActionMsg::Running { id, running }))
        };
        loop {
            ctx.paused().await;
            if ctx.state() != CallState::Running || !tell(false) {
                return;
            }
            ctx.resumed().await;
            if ctx.state() != CallState::Running || !tell(true) {
                return;
            }
        }
    });
}
