//! Actions called in another process: the one that owns the robot.
//!
//! When agents run in several processes, only one of them holds the functional layer
//! (the hardware, or the simulator). An agent elsewhere still calls its actions as if
//! they were local: generated code gives every agent's action trait an implementation
//! over an [`ActionForwarder`] (`Forwarded<F>`), which turns each call into an
//! [`ActionCall`] of dynamic [`Value`]s, and a `dispatch` function that runs such a call
//! on the real implementation in the owning process.
//!
//! This module is transport-agnostic on purpose: it fixes only what crosses the wire
//! (both types are serde), the one method a forwarder implements and the one a server
//! runs calls with ([`ActionHandler`]). The Zenoh action link of [`crate::transport`],
//! a channel in a test, or a plain function call are all forwarders. An action's
//! context ([`ActionContext`]) travels with the call: the far side runs the action on a
//! relayed context, and its `set`s come back to be applied on the caller's.
//!
//! A spec's error enum can express only the spec's errors. The two other outcomes of a
//! remote call, a transport that could not deliver it and a call the robot refused as
//! malformed, are not errors of the agent's functional layer, and inventing a spec
//! error for them would let recipes "recover" from a failure they do not understand.
//! Generated code therefore ends the running action with [`unexpressible`]: a panic
//! with a clear message, which the runtime contains as the recipe's `Panic` failure
//! (the recipe fails, its `end` block runs, the execution layer chooses again).

use std::fmt;
use std::future::Future;

use serde::{Deserialize, Serialize};

use crate::action::ActionContext;
use crate::value::Value;

/// One call of an action of agent `agent`, its arguments in declaration order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActionCall {
    /// The agent's name in the spec.
    pub agent: String,
    /// The action's name in the spec.
    pub action: String,
    pub args: Vec<Value>,
}

impl ActionCall {
    pub fn new(agent: &str, action: &str, args: Vec<Value>) -> Self {
        ActionCall {
            agent: agent.to_string(),
            action: action.to_string(),
            args,
        }
    }
}

impl fmt::Display for ActionCall {
    /// `arm.reach(point { x: 1, y: 2 }, 0.5)`: the call as a log line names it.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}(", self.agent, self.action)?;
        for (i, arg) in self.args.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{arg}")?;
        }
        f.write_str(")")
    }
}

/// Why a remote action call gave no value.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, thiserror::Error)]
pub enum ActionFailure {
    /// The action failed with one of its agent's spec errors, by its name in the spec
    /// (`Out_of_reach`, without the agent).
    #[error("the action failed with `{0}`")]
    Spec(String),
    /// The call could not reach the robot or complete there (no answer, lost link).
    #[error("the call did not complete: {0}")]
    Transport(String),
    /// No such agent or action, a wrong number of arguments, or an argument (or an
    /// answer) of the wrong type.
    #[error("bad call: {0}")]
    BadCall(String),
}

/// A way to run an [`ActionCall`] where the functional layer lives.
///
/// The answer is the action's result as a [`Value`], or why there is none. An
/// implementation must answer every call, in bounded time when it crosses a network
/// (a lost reply is a [`ActionFailure::Transport`], not a hang). `ctx` is the calling
/// agent's side of the call: what the action sets over there is applied here with
/// [`ActionContext::set`], in order, before the answer.
pub trait ActionForwarder: Clone + Send + Sync + 'static {
    fn call(
        &self,
        call: ActionCall,
        ctx: ActionContext,
    ) -> impl Future<Output = Result<Value, ActionFailure>> + Send;
}

/// What runs forwarded calls where the functional layer lives: the generated
/// `dispatch` over the user's implementations, behind a transport's server.
pub trait ActionHandler: Send + Sync + 'static {
    /// Runs `call` with `ctx`, the action's context on this side (relayed to the caller).
    fn run(
        &self,
        call: ActionCall,
        ctx: ActionContext,
    ) -> impl Future<Output = Result<Value, ActionFailure>> + Send;
}

/// A function or closure of a call and its context is a handler.
impl<F, Fut> ActionHandler for F
where
    F: Fn(ActionCall, ActionContext) -> Fut + Send + Sync + 'static,
    Fut: Future<Output = Result<Value, ActionFailure>> + Send,
{
    fn run(
        &self,
        call: ActionCall,
        ctx: ActionContext,
    ) -> impl Future<Output = Result<Value, ActionFailure>> + Send {
        self(call, ctx)
    }
}

/// Ends an action whose remote outcome its spec cannot express (a transport failure,
/// a refused call, an answer of the wrong type, an error the spec does not declare).
///
/// It panics with the call and the failure in the message: inside a recipe the
/// runtime contains the panic as the recipe's `Panic` failure, whose message this is.
pub fn unexpressible(call: &str, failure: &ActionFailure) -> ! {
    panic!("remote action `{call}` failed outside its spec: {failure}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn call() -> ActionCall {
        ActionCall::new("arm", "reach", vec![Value::Int(3), Value::Double(0.5)])
    }

    #[test]
    fn a_call_reads_as_the_spec_writes_it() {
        assert_eq!(call().to_string(), "arm.reach(3, 0.5)");
        assert_eq!(
            ActionCall::new("arm", "home", vec![]).to_string(),
            "arm.home()"
        );
    }

    #[test]
    fn a_call_and_its_failures_survive_json() {
        let text = serde_json::to_string(&call()).expect("a call serializes");
        let back: ActionCall = serde_json::from_str(&text).expect("and deserializes");
        assert_eq!(back, call());
        for failure in [
            ActionFailure::Spec("Blocked".into()),
            ActionFailure::Transport("no reply in 2 s".into()),
            ActionFailure::BadCall("no agent `x`".into()),
        ] {
            let text = serde_json::to_string(&failure).expect("a failure serializes");
            let back: ActionFailure = serde_json::from_str(&text).expect("and deserializes");
            assert_eq!(back, failure);
        }
    }

    #[test]
    fn an_unexpressible_failure_panics_naming_the_call_and_the_failure() {
        let failure = ActionFailure::Transport("link lost".into());
        let panic = std::panic::catch_unwind(|| unexpressible("arm.home", &failure))
            .expect_err("it panics");
        let message = panic.downcast_ref::<String>().cloned().unwrap_or_default();
        assert_eq!(
            message,
            "remote action `arm.home` failed outside its spec: the call did not complete: link lost"
        );
    }
}
