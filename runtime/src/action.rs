//! What an action works with: its agent's variables, its pause and its cancellation.
//!
//! An action is the functional layer's code, called by a recipe (LANGUAGE.md §7). A
//! sensor's action runs for as long as the recipe that called it and must publish
//! what it measures meanwhile, so every action receives an [`ActionContext`]: `set`
//! assigns one of its agent's variables exactly as a `set` in the recipe body would
//! (same gate, same events), `get` reads the agent's current values, and the call's
//! state (paused, cancelled) can be polled or awaited by whatever the action hands
//! work to (a thread driving hardware, a helper task). Generated code wraps it in a
//! typed context per agent (`ArmContext::set_at(point)`).
//!
//! Why it is shaped so:
//!
//! - **One type, wherever the action runs.** In the recipe's process the variables are
//!   the recipe's own ([`AgentVariables`], which the recipe context implements, so this
//!   module never names it: the context imports this one). In another process (the
//!   action link, `transport`) or a test, [`ActionContext::relayed`] starts from a
//!   snapshot of the agent's values and hands every `set` to a relay that carries it
//!   back to the caller, whose own context applies it.
//! - **The future is still the call.** Cancelling an action drops its future, as
//!   before; the context only lets what outlives a poll (a spawned task, a thread) know
//!   that the call is over. A [`CallHandle`] is held by whoever runs the call: it says
//!   the call returned, and dropping it before says the call was cancelled.
//! - **Progress is said, not guessed.** A control loop has no end a `within` could
//!   bound, so the runtime cannot tell a stuck one from a busy one unless it says so:
//!   [`ActionContext::alive`] at every step arms the caller's watchdog (its agent's
//!   stall limit); silence then fails the call. Only what the caller's process sees is
//!   watched: over the action link the serving process's beats are not relayed.
//! - **A pause is the recipe's gate.** While the recipe is suspended (docs/DESIGN.md,
//!   §3.3) the action's future is not polled; [`ActionContext::is_paused`] and
//!   [`ActionContext::paused`] tell what it handed work to, so that hardware can be
//!   halted on a pause.

use std::collections::BTreeMap;
use std::future::Future;
use std::pin::Pin;
use std::sync::{Arc, Mutex, PoisonError};

use tokio::sync::watch;

use crate::failure::Failure;
use crate::value::Value;

/// A future of the variables' `set`.
pub type SetFuture<'a> = Pin<Box<dyn Future<Output = Result<(), Failure>> + Send + 'a>>;

/// The variables of the agent an action runs for.
pub trait AgentVariables: Send + Sync {
    /// Assigns `var`, as a `set` in the recipe body would.
    fn set<'a>(&'a self, var: &'a str, value: Value) -> SetFuture<'a>;
    /// The current value of `var`, one of the agent's own variables.
    fn get(&self, var: &str) -> Option<Value>;
    /// Every variable of the agent with its current value.
    fn values(&self) -> Vec<(String, Value)>;
}

/// Where a call stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CallState {
    Running,
    /// The action's future completed.
    Returned,
    /// The action's future was dropped before it completed (abort, release, a lost
    /// caller).
    Cancelled,
}

/// What an action works with. Cheap to clone; a clone may outlive the call (it then
/// reads as cancelled or returned).
#[derive(Clone)]
pub struct ActionContext {
    inner: Arc<Inner>,
}

struct Inner {
    agent: Arc<str>,
    /// The recipe that called the action, when known.
    recipe: Option<Arc<str>>,
    variables: Arc<dyn AgentVariables>,
    /// Open (true) while the calling recipe runs, closed while it is paused.
    gate: watch::Receiver<bool>,
    state: watch::Receiver<CallState>,
    /// How many times the action said it is alive ([`ActionContext::alive`]).
    beats: watch::Sender<u64>,
}

/// Held by whoever runs a call: [`CallHandle::returned`] when the action's future
/// completed; dropped before, the call reads as cancelled.
pub struct CallHandle {
    state: watch::Sender<CallState>,
    /// The gate of a call run away from its recipe (None: the recipe's own).
    gate: Option<watch::Sender<bool>>,
}

impl CallHandle {
    /// The action's future completed.
    pub fn returned(self) {
        self.state.send_replace(CallState::Returned);
    }

    /// Pauses (`false`) or resumes (`true`) a call run away from its recipe; a call
    /// in the recipe's process follows the recipe's own gate and ignores this.
    pub fn set_running(&self, running: bool) {
        if let Some(gate) = &self.gate {
            gate.send_replace(running);
        }
    }
}

impl Drop for CallHandle {
    fn drop(&mut self) {
        self.state.send_if_modified(|state| {
            let running = *state == CallState::Running;
            if running {
                *state = CallState::Cancelled;
            }
            running
        });
    }
}

impl ActionContext {
    /// A call for `agent`'s `recipe` over `variables`, paused while `gate` is closed.
    pub(crate) fn new(
        agent: Arc<str>,
        recipe: Option<Arc<str>>,
        variables: Arc<dyn AgentVariables>,
        gate: watch::Receiver<bool>,
    ) -> (ActionContext, CallHandle) {
        let (state_tx, state) = watch::channel(CallState::Running);
        let context = ActionContext {
            inner: Arc::new(Inner {
                agent,
                recipe,
                variables,
                gate,
                state,
                beats: watch::Sender::new(0),
            }),
        };
        let handle = CallHandle {
            state: state_tx,
            gate: None,
        };
        (context, handle)
    }

    /// A call of an action of `agent` (from its recipe `recipe`, if known) run away
    /// from its recipe (in another process, in a test): it reads `values` (the agent's,
    /// as the caller sent them) and what it sets itself, and every `set` is handed to
    /// `relay`, in order, to be applied where the agent runs. The handle pauses it
    /// ([`CallHandle::set_running`]) and ends it.
    pub fn relayed(
        agent: &str,
        recipe: Option<&str>,
        values: impl IntoIterator<Item = (String, Value)>,
        relay: impl Fn(&str, &Value) + Send + Sync + 'static,
    ) -> (ActionContext, CallHandle) {
        let variables = Relayed {
            values: Mutex::new(values.into_iter().collect()),
            relay: Box::new(relay),
        };
        let (gate_tx, gate) = watch::channel(true);
        let recipe = recipe.map(Arc::from);
        let (context, mut handle) =
            ActionContext::new(agent.into(), recipe, Arc::new(variables), gate);
        handle.gate = Some(gate_tx);
        (context, handle)
    }

    /// The agent the action runs for.
    pub fn agent(&self) -> &str {
        &self.inner.agent
    }

    /// The recipe that called the action, when known.
    pub fn recipe(&self) -> Option<&str> {
        self.inner.recipe.as_deref()
    }

    /// Assigns one of the agent's variables, as a `set` in the calling recipe would:
    /// through its gate, with the same events. Refused (the recipe's failure) when the
    /// agent has no such variable or is going down.
    pub async fn set(&self, var: &str, value: impl Into<Value>) -> Result<(), Failure> {
        self.inner.variables.set(var, value.into()).await
    }

    /// The current value of one of the agent's variables.
    pub fn get(&self, var: &str) -> Option<Value> {
        self.inner.variables.get(var)
    }

    /// Every variable of the agent with its current value.
    pub fn values(&self) -> Vec<(String, Value)> {
        self.inner.variables.values()
    }

    /// Whether the calling recipe is paused now (the action's future is not polled
    /// meanwhile: this is for what it handed work to).
    pub fn is_paused(&self) -> bool {
        !*self.inner.gate.borrow() && self.state() == CallState::Running
    }

    /// Waits until the call is paused, or over.
    pub async fn paused(&self) {
        let mut gate = self.inner.gate.clone();
        let mut state = self.inner.state.clone();
        tokio::select! {
            _ = gate.wait_for(|open| !*open) => {}
            _ = state.wait_for(|s| *s != CallState::Running) => {}
        }
    }

    /// Waits until the call runs (is not paused), or is over.
    pub async fn resumed(&self) {
        let mut gate = self.inner.gate.clone();
        let mut state = self.inner.state.clone();
        tokio::select! {
            _ = gate.wait_for(|open| *open) => {}
            _ = state.wait_for(|s| *s != CallState::Running) => {}
        }
    }

    /// Says the action is making progress: a loop that runs for as long as its recipe
    /// (a controller following a path, a sensor streaming) calls it at every step.
    /// Once it has, a silence longer than its agent's stall limit while the recipe is
    /// not paused (`AgentModel::stall_limit`) cancels the call, which fails with
    /// `roar::timeout`, as a stuck driver would otherwise hold its recipe for ever
    /// without failing. An action that never calls it is never watched.
    pub fn alive(&self) {
        self.inner.beats.send_modify(|n| *n = n.wrapping_add(1));
    }

    /// Follows [`ActionContext::alive`], for the caller's watchdog.
    pub(crate) fn beats(&self) -> watch::Receiver<u64> {
        self.inner.beats.subscribe()
    }

    /// Where the call stands.
    pub fn state(&self) -> CallState {
        *self.inner.state.borrow()
    }

    /// Whether the call was cancelled (its future dropped before it completed).
    pub fn is_cancelled(&self) -> bool {
        self.state() == CallState::Cancelled
    }

    /// Waits until the call is over: cancelled, or returned ([`ActionContext::state`]
    /// tells which).
    pub async fn ended(&self) -> CallState {
        let mut state = self.inner.state.clone();
        // A sender gone without a word is a call cancelled.
        match state.wait_for(|s| *s != CallState::Running).await {
            Ok(s) => *s,
            Err(_) => CallState::Cancelled,
        }
    }
}

/// Hands one `set` (variable, value) to where the agent runs.
type Relay = Box<dyn Fn(&str, &Value) + Send + Sync>;

/// The variables of a call run away from its agent.
struct Relayed {
    values: Mutex<BTreeMap<String, Value>>,
    relay: Relay,
}

impl AgentVariables for Relayed {
    fn set<'a>(&'a self, var: &'a str, value: Value) -> SetFuture<'a> {
        (self.relay)(var, &value);
        self.values
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .insert(var.to_string(), value);
        Box::pin(std::future::ready(Ok(())))
    }

    fn get(&self, var: &str) -> Option<Value> {
        let values = self.values.lock().unwrap_or_else(PoisonError::into_inner);
        values.get(var).cloned()
    }

    fn values(&self) -> Vec<(String, Value)> {
        let values = self.values.lock().unwrap_or_else(PoisonError::into_inner);
        values.iter().map(|(k, v)| (k.clone(), v.clone())).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_relayed_call_reads_its_snapshot_and_relays_its_sets_in_order() {
        let seen: Arc<Mutex<Vec<(String, Value)>>> = Arc::default();
        let relay = {
            let seen = seen.clone();
            move |var: &str, value: &Value| {
                if let Ok(mut seen) = seen.lock() {
                    seen.push((var.to_string(), value.clone()));
                }
            }
        };
        let values = [("at".to_string(), Value::Int(0))];
        let (ctx, handle) = ActionContext::relayed("arm", Some("go"), values, relay);
        assert_eq!((ctx.agent(), ctx.recipe()), ("arm", Some("go")));
        assert_eq!(ctx.get("at"), Some(Value::Int(0)));
        assert_eq!(ctx.set("at", 3).await, Ok(()));
        assert_eq!(ctx.set("busy", true).await, Ok(()));
        assert_eq!(ctx.get("at"), Some(Value::Int(3)));
        let seen = seen.lock().map(|s| s.clone()).unwrap_or_default();
        assert_eq!(
            seen,
            [
                ("at".to_string(), Value::Int(3)),
                ("busy".to_string(), Value::Bool(true))
            ]
        );
        assert_eq!(ctx.state(), CallState::Running);
        handle.returned();
        assert_eq!(ctx.ended().await, CallState::Returned);
        assert!(!ctx.is_cancelled());
    }

    #[tokio::test]
    async fn a_handle_dropped_early_cancels_and_wakes_the_waiters() {
        let (ctx, handle) = ActionContext::relayed("arm", None, [], |_, _| {});
        let waiter = tokio::spawn({
            let ctx = ctx.clone();
            async move { ctx.ended().await }
        });
        handle.set_running(false);
        assert!(ctx.is_paused());
        handle.set_running(true);
        ctx.resumed().await;
        assert!(!ctx.is_paused());
        drop(handle);
        assert_eq!(waiter.await.ok(), Some(CallState::Cancelled));
        assert!(ctx.is_cancelled());
        // Over: neither wait hangs, and a cancelled call is not paused.
        ctx.paused().await;
        ctx.resumed().await;
        assert!(!ctx.is_paused());
    }
}
