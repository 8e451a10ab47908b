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
//!   message (a request's requester, a subscriber) travels as an [`wire::Addr`] (agent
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
//!   see [`wire`]): self-describing, readable in a capture, and serde_json is already a
//!   dependency. The size limit is checked before decoding, the version before the
//!   message is trusted, and every name is checked to be a valid key chunk. What is
//!   refused is logged (`tracing::warn!`) and counted in [`WireStats`], never a panic.
//! - **Constraint ids stay unique across processes**: on connect, a system's ids move
//!   to a range of their own (`node tag << 40`), the tag derived from the Zenoh id.
//! - **The API exists without the `zenoh` feature** so that callers need no `cfg`:
//!   [`crate::System::connect`] then answers [`TransportError::NotBuilt`].

// Without the feature only the codec's own tests use it.
#[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
pub(crate) mod wire;
#[cfg(feature = "zenoh")]
mod zenoh_link;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use crate::directory::Directory;

pub use wire::MAX_MESSAGE_BYTES;

/// How a process takes part in Zenoh: as a peer (the default: processes connect to
/// each other directly), a client of a router, or a router.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Peer,
    Client,
    Router,
}

impl Mode {
    /// Zenoh's name of the mode.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Peer => "peer",
            Mode::Client => "client",
            Mode::Router => "router",
        }
    }
}

/// How to join a distributed system.
#[derive(Clone, Debug)]
pub struct ZenohConfig {
    /// The distributed system's name: processes of the same system see each other's
    /// agents, other systems on the same Zenoh network are invisible.
    pub system: String,
    /// `None`: as the configuration file says (Zenoh's default, peer, without one).
    pub mode: Option<Mode>,
    /// Endpoints to listen on (`tcp/127.0.0.1:7447`); empty: as the file says.
    pub listen: Vec<String>,
    /// Endpoints to connect to; empty: as the file says.
    pub connect: Vec<String>,
    /// A Zenoh JSON5 configuration file, passed through (TLS, access control, router
    /// and client set-ups); the fields above override it.
    pub config_file: Option<PathBuf>,
    /// Multicast scouting; off unless asked for (no traffic leaves loopback by default).
    pub multicast_scouting: bool,
    /// Zenoh's link lease: how long a crashed peer may go unnoticed. `None`: as the file
    /// says (Zenoh's default is 10 s).
    pub lease: Option<Duration>,
    /// The largest message accepted or sent, in bytes.
    pub max_message_bytes: usize,
}

impl ZenohConfig {
    /// The lease of [`ZenohConfig::loopback`]: a crashed process is noticed within it.
    pub const LOOPBACK_LEASE: Duration = Duration::from_secs(3);

    /// Peer on loopback, multicast scouting off, listening on `listen` (e.g.
    /// `"tcp/127.0.0.1:7447"`), connecting to `connect`.
    pub fn loopback(system: &str, listen: Option<String>, connect: Vec<String>) -> Self {
        ZenohConfig {
            system: system.to_string(),
            mode: Some(Mode::Peer),
            listen: listen.into_iter().collect(),
            connect,
            config_file: None,
            multicast_scouting: false,
            lease: Some(Self::LOOPBACK_LEASE),
            max_message_bytes: MAX_MESSAGE_BYTES,
        }
    }

    /// Everything as the Zenoh configuration file at `path` says (mode, endpoints, TLS,
    /// access control, lease), except multicast scouting, which stays off unless
    /// [`ZenohConfig::multicast_scouting`] is set. Checks that the file can be read
    /// (and, with the `zenoh` feature, parsed).
    pub fn from_file(system: &str, path: &Path) -> Result<Self, TransportError> {
        let unreadable = |reason: String| TransportError::Config {
            path: path.display().to_string(),
            reason,
        };
        std::fs::metadata(path).map_err(|e| unreadable(e.to_string()))?;
        #[cfg(feature = "zenoh")]
        zenoh_link::check_config_file(path).map_err(unreadable)?;
        Ok(ZenohConfig {
            system: system.to_string(),
            mode: None,
            listen: Vec::new(),
            connect: Vec::new(),
            config_file: Some(path.to_path_buf()),
            multicast_scouting: false,
            lease: None,
            max_message_bytes: MAX_MESSAGE_BYTES,
        })
    }

    pub fn mode(mut self, mode: Mode) -> Self {
        self.mode = Some(mode);
        self
    }
}

/// Why the transport could not start or wait.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    #[error("built without the `zenoh` feature: rebuild with --features zenoh")]
    NotBuilt,
    #[error("this system is already connected")]
    AlreadyConnected,
    #[error(
        "Zenoh needs a multi-threaded tokio runtime (`#[tokio::main]` or \
         `#[tokio::test(flavor = \"multi_thread\")]`)"
    )]
    CurrentThreadRuntime,
    #[error("`{name}` cannot be part of a key expression: {reason}")]
    InvalidName { name: String, reason: String },
    #[error("Zenoh configuration {path}: {reason}")]
    Config { path: String, reason: String },
    #[error("Zenoh: {0}")]
    Zenoh(String),
    #[error("agents not reachable after {waited:?}: {}", missing.join(", "))]
    Timeout {
        missing: Vec<String>,
        waited: Duration,
    },
}

/// What crossed the wire, and what was refused.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WireStats {
    /// Messages put on the wire.
    pub sent: u64,
    /// Messages received and delivered.
    pub received: u64,
    /// Refused: not an envelope, an unknown message, an invalid name, a reply nobody
    /// waits for, a message on the wrong key.
    pub refused_malformed: u64,
    /// Refused before decoding: larger than the limit.
    pub refused_oversized: u64,
    /// Refused: an envelope of another version.
    pub refused_version: u64,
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
