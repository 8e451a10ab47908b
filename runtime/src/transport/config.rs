//! How a process joins a distributed system ([`ZenohConfig`], [`Mode`]) and why it
//! could not ([`TransportError`]): the part of the transport's API that exists with or
//! without the `zenoh` feature, so that callers need no `cfg`. A leaf of the
//! transport: the link and the system import it, it imports only the wire's size
//! limit.

use std::path::{Path, PathBuf};
use std::time::Duration;

use super::wire::MAX_MESSAGE_BYTES;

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
        zenoh::Config::from_file(path)
            .map(drop)
            .map_err(|e| unreadable(e.to_string()))?;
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
