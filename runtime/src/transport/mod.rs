//! The distributed transport: the agents of one system in several processes, over Zenoh
//! (docs/DESIGN.md, §6).
//!
//! Why it is shaped so:
//!
//! - **The agent actor does not know.** A remote agent is, locally, an ordinary
//!   `Inbox` whose receiver is a forwarder task: it encodes each `Msg` and puts it on
//!   the agent's key. Incoming messages are decoded and sent to the local inbox. So
//!   the actor's code paths (and their tests) are the same in one process and in
//!   many, and a remote agent that disappears is a closed inbox, which the actor
//!   already turns into *agent down*.
//! - **What cannot cross the wire is translated, not serialized.** An `Inbox` inside a
//!   message (a request's requester, a subscriber) travels as an `Addr` (agent
//!   name and node) and becomes a proxy inbox on the other side. A `oneshot` reply
//!   (release acknowledgement, negotiation answer, live constraints, a read) travels as
//!   a correlation number and comes back as a `reply` message to the asking node; the
//!   asker keeps the `oneshot` sender until then, and drops it (the receiver sees the
//!   peer gone) when the agent asked disappears. Messages an agent sends only to itself
//!   (recipe messages, a teardown's or a negotiation's end, a peer gone) are not
//!   `Msg`s at all but private to the agent, and stopping an agent is its system's
//!   business: a remote process cannot stop or impersonate the internals of an agent.
//! - **Keys.** `roar/<system>/agent/<name>` carries an agent's messages (one subscriber,
//!   in the process that runs it); `roar/<system>/node/<node>` carries what goes back to
//!   a process rather than an agent: replies, and updates for the mission, which may
//!   run in any process; `roar/<system>/alive/<name>` is the agent's liveliness token.
//! - **Liveness is Zenoh's.** Each local agent declares a liveliness token once its
//!   subscriber exists (so a peer that sees the token can reach it) and undeclares it
//!   when the agent stops; the transport subscribes to the tokens of the system. A
//!   token that goes away (the agent stopped, its process closed its session, or Zenoh's
//!   lease expired after a crash) closes the proxy: what depended on that agent gets
//!   *agent down* within the lease, never a hang. The loopback configuration shortens
//!   the lease to [`ZenohConfig::LOOPBACK_LEASE`].
//! - **Wire format: JSON in a versioned envelope** (`{"v":1,"from":node,"msg":{…}}`,
//!   see `wire.rs`): self-describing, readable in a capture, and serde_json is already a
//!   dependency. The size limit is checked before decoding, the version before the
//!   message is trusted, and every name is checked to be a valid key chunk. What is
//!   refused is logged (`tracing::warn!`) and counted in [`WireStats`], never a panic.
//! - **Constraint ids stay unique across processes**: on connect, a system's ids move
//!   to a range of their own (`node tag << 40`), the tag derived from the Zenoh id.
//! - **The action link shares it.** An agent whose functional layer lives in another
//!   process calls its actions over the same session: `Link::forward_actions` on the
//!   caller's side (the generated `Forwarded` actions' forwarder),
//!   `Link::serve_actions` where the actions run. Its messages are a payload of
//!   their own in the same envelope (`wire::ActionMsg`), under
//!   `roar/<system>/actions/` (`serve/<agent>`, `caller/<node>`, and the liveliness
//!   tokens `alive/serve/<agent>`, `alive/caller/<node>`); its tasks are the link's.
//!   `zenoh_link/actions.rs` says how calls, sets, pauses and cancels cross.
//! - **A running system shows itself to clients** on the same session, under
//!   `roar/<system>/observe/v1/` (the protocol's version in the keys, the messages in
//!   the same envelope): each agent's description, the decision records as they are
//!   recorded, its values and the live constraint graph on query, and, when the
//!   system allows it ([`ZenohConfig::allow_client_constraints`]), constraints posted
//!   by clients, each released when its client releases it or goes away.
//!   `zenoh_link/observe.rs` serves them, `observe` is the client (the `roar`
//!   command line's); ARCHITECTURE.md lists the keys.
//! - **The API exists without the `zenoh` feature** so that callers need no `cfg`:
//!   [`crate::System::connect`] then answers [`TransportError::NotBuilt`]. The action
//!   link's types exist only with the feature (a `Link` cannot exist without it).

// Without the feature only the codec's own tests use it.
mod config;
#[cfg(feature = "zenoh")]
pub mod observe;
#[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
pub(crate) mod wire;
#[cfg(feature = "zenoh")]
mod zenoh_link;

use std::sync::Arc;
use std::time::Duration;

use crate::directory::Directory;

pub use config::{Mode, TransportError, ZenohConfig};
pub use wire::{MAX_MESSAGE_BYTES, OBSERVE_VERSION, WireStats};
#[cfg(feature = "zenoh")]
pub use zenoh_link::actions::{LinkForwarder, SERVER_PATIENCE, ServedActions};

/// The wire's decoders on bytes from outside, without a Zenoh session: for fuzzing
/// them and for tools that read a capture. Each does what a process does with a
/// sample before it trusts it (the size limit, the version, the message's shape, every
/// name a valid key chunk), and nothing else.
pub mod decoding {
    use super::wire::{self, ActionMsg, Envelope, MAX_MESSAGE_BYTES, Payload, WireMsg};

    /// Decodes `bytes` as a message of the agents' transport (`roar/<system>/agent/…`
    /// and `node/…` keys). `Err`: why a process refuses it. `Ok(Some(bytes))`: accepted,
    /// and what the process would send of it again; `Ok(None)`: accepted, but refused
    /// if sent again (a term deeper than the sender lets onto the wire).
    pub fn agents_message(bytes: &[u8]) -> Result<Option<Vec<u8>>, String> {
        decoded::<WireMsg>(bytes)
    }

    /// [`agents_message`] for the action link's messages (`roar/<system>/actions/…`).
    pub fn action_message(bytes: &[u8]) -> Result<Option<Vec<u8>>, String> {
        decoded::<ActionMsg>(bytes)
    }

    fn decoded<M: Payload>(bytes: &[u8]) -> Result<Option<Vec<u8>>, String> {
        let envelope: Envelope<M> =
            wire::decode(bytes, MAX_MESSAGE_BYTES).map_err(|r| r.to_string())?;
        Ok(wire::encode(&envelope, MAX_MESSAGE_BYTES).ok())
    }
}

/// How long the system waits for a remote agent's answer to `live_constraints` or
/// `value` before leaving it out (the agent is alive, its answer lost).
pub(crate) const REMOTE_ANSWER_TIMEOUT: Duration = Duration::from_secs(5);

/// The connection of a [`crate::System`] to the others: keeps the Zenoh session, the
/// liveliness tokens and the proxies alive. Dropping it (or [`Link::close`]) leaves
/// the distributed system: local agents become unreachable, remote ones look down.
pub struct Link {
    #[cfg(feature = "zenoh")]
    inner: zenoh_link::LinkInner,
    #[cfg(not(feature = "zenoh"))]
    never: std::convert::Infallible,
}

impl Link {
    /// What crossed the wire so far.
    pub fn stats(&self) -> WireStats {
        #[cfg(feature = "zenoh")]
        return self.inner.stats();
        #[cfg(not(feature = "zenoh"))]
        match self.never {}
    }

    /// Waits until every agent in `agents` is reachable (local, or its liveliness
    /// token seen), at most `timeout`.
    pub async fn wait_for(&self, agents: &[&str], timeout: Duration) -> Result<(), TransportError> {
        #[cfg(feature = "zenoh")]
        return self.inner.wait_for(agents, timeout).await;
        #[cfg(not(feature = "zenoh"))]
        {
            let _ = (agents, timeout);
            match self.never {}
        }
    }

    /// Serves the actions of `agents` to the other processes of the system, each call
    /// run by `handler` (the generated `dispatch` over your implementations) with a
    /// relayed action context; until the result is dropped. See the action link in
    /// the module docs.
    #[cfg(feature = "zenoh")]
    pub async fn serve_actions<H: crate::remote::ActionHandler>(
        &self,
        agents: &[&str],
        handler: H,
    ) -> Result<ServedActions, TransportError> {
        self.inner.serve_actions(agents, handler).await
    }

    /// The forwarder of this process's action calls to the processes that serve them
    /// (give it to the generated `Forwarded` actions).
    #[cfg(feature = "zenoh")]
    pub async fn forward_actions(&self) -> Result<LinkForwarder, TransportError> {
        self.inner.forward_actions().await
    }

    /// Leaves the distributed system and closes the Zenoh session.
    pub async fn close(self) {
        #[cfg(feature = "zenoh")]
        self.inner.close().await;
        #[cfg(not(feature = "zenoh"))]
        match self.never {}
    }
}

/// Plugs the remote half into `directory` (see [`crate::directory::RemoteAgents`]).
#[cfg(feature = "zenoh")]
pub(crate) async fn connect(
    directory: &Arc<Directory>,
    config: ZenohConfig,
) -> Result<Link, TransportError> {
    let inner = zenoh_link::LinkInner::open(directory, config).await?;
    Ok(Link { inner })
}

#[cfg(not(feature = "zenoh"))]
pub(crate) async fn connect(
    _directory: &Arc<Directory>,
    _config: ZenohConfig,
) -> Result<Link, TransportError> {
    Err(TransportError::NotBuilt)
}
