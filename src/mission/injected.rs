//! The fault-injecting action layer: the rover's functional layer behind the generated
//! `Forwarded` actions, with the action faults of a schedule applied on the way.
//!
//! Why it is shaped so. The simulated hardware does not know the agents, and an action
//! error, panic or hang belongs to one agent's call, not to the world: so the faults
//! are applied where every call of every agent passes, the [`ActionForwarder`] the
//! generated code forwards calls to (the same path as a call to the robot in another
//! process, here a plain function call on the real [`FunctionalLayer`] with the
//! caller's own context). The agents' code is untouched and every spec error of every
//! agent can be injected by its name. A mission without action faults does not use
//! this layer at all, so its trace is the one it always had.
//!
//! Each action fault hits one call, once: the first call of its agent's actions that
//! runs at or after its time. A call running when the time comes is interrupted there
//! (its work is dropped, as hardware failing mid-way); a call starting later is hit as
//! it starts. An error ends the call with the spec error, a panic panics (the runtime
//! contains it as the recipe's `Panic` failure), a hang never returns until the recipe
//! cancels the call. Which call was hit, when, is kept in [`ActionFaultHit`]s.

use std::sync::{Arc, Mutex, PoisonError};

use roar_runtime::remote::{ActionCall, ActionFailure, ActionForwarder};
use roar_runtime::{ActionContext, Value};
use serde::Serialize;

use crate::agents::spec;
use crate::agents::{FunctionalLayer, Rover, with_forwarded_actions};
use crate::sim::{Fault, FaultKind};

/// What an injected panic's message starts with, so that a campaign can tell it from a
/// real one (and keep it out of the test's output).
pub const INJECTED_PANIC: &str = "injected fault:";

/// An action fault that hit a call.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ActionFaultHit {
    /// Simulated time of the hit, s.
    pub time: f64,
    /// The call it hit, `agent.action(args)`.
    pub call: String,
    pub kind: FaultKind,
}

/// The action faults still to apply, in schedule order, and those applied.
#[derive(Default)]
struct Plan {
    pending: Vec<Fault>,
    hits: Vec<ActionFaultHit>,
}

/// The [`ActionForwarder`] over the functional layer that applies the action faults of
/// a schedule (module docs). Cheap to clone; clones share the plan.
#[derive(Clone)]
pub struct InjectedActions {
    layer: FunctionalLayer,
    rover: Rover,
    plan: Arc<Mutex<Plan>>,
}

impl InjectedActions {
    /// The functional layer of `rover`, with the action faults of `faults` (the others
    /// are the simulator's and the mission's business).
    pub fn new(rover: &Rover, faults: &[Fault]) -> Self {
        let pending = faults
            .iter()
            .filter(|f| f.kind.action_agent().is_some())
            .cloned()
            .collect();
        InjectedActions {
            layer: FunctionalLayer::new(rover.clone()),
            rover: rover.clone(),
            plan: Arc::new(Mutex::new(Plan {
                pending,
                hits: Vec::new(),
            })),
        }
    }

    /// The faults applied so far, in order.
    pub fn hits(&self) -> Vec<ActionFaultHit> {
        self.lock().hits.clone()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Plan> {
        self.plan.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn has_pending(&self, agent: &str) -> bool {
        self.lock()
            .pending
            .iter()
            .any(|f| f.kind.action_agent() == Some(agent))
    }

    /// Takes the first fault of `call`'s agent that is due now, if any.
    fn claim(&self, call: &ActionCall) -> Option<FaultKind> {
        let time = self.rover.lock().sim.time();
        let mut plan = self.lock();
        let i = plan
            .pending
            .iter()
            .position(|f| f.kind.action_agent() == Some(&call.agent) && f.at <= time)?;
        let fault = plan.pending.remove(i);
        plan.hits.push(ActionFaultHit {
            time,
            call: call.to_string(),
            kind: fault.kind.clone(),
        });
        Some(fault.kind)
    }

    /// Waits, tick after tick, for a fault of `call`'s agent to be due.
    async fn due(&self, call: &ActionCall) -> FaultKind {
        loop {
            self.rover.next_tick().await;
            if let Some(kind) = self.claim(call) {
                return kind;
            }
        }
    }

    /// What the call does once `kind` hit it.
    async fn apply(call: &ActionCall, kind: FaultKind) -> Result<Value, ActionFailure> {
        match kind {
            FaultKind::ActionError { error, .. } => Err(ActionFailure::Spec(error)),
            FaultKind::ActionPanic { .. } => panic!("{INJECTED_PANIC} {call} panics"),
            // Never returns: the recipe that called it cancels it by dropping it.
            _ => std::future::pending().await,
        }
    }

    /// The generated actions of every agent over this layer.
    pub fn agents(&self, rover: &Rover) -> spec::Agents {
        with_forwarded_actions(rover.clone(), self.clone())
    }
}

impl ActionForwarder for InjectedActions {
    async fn call(&self, call: ActionCall, ctx: ActionContext) -> Result<Value, ActionFailure> {
        if !self.has_pending(&call.agent) {
            return spec::dispatch(&self.layer, ctx, call).await;
        }
        // Due already: the call is hit as it starts (a short action would otherwise
        // complete before the first tick).
        if let Some(kind) = self.claim(&call) {
            return Self::apply(&call, kind).await;
        }
        let work = spec::dispatch(&self.layer, ctx, call.clone());
        let kind = tokio::select! {
            biased;
            out = work => return out,
            kind = self.due(&call) => kind,
        };
        Self::apply(&call, kind).await
    }
}
