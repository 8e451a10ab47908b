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
    /// Whether clients of the system (the `roar` command line, through
    /// `transport::observe`) may post constraints to the agents of this process; off
    /// unless asked for: a client then only reads.
    pub allow_client_constraints: bool,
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
            allow_client_constraints: false,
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
            allow_client_constraints: false,
        })
    }

    pub fn mode(mut self, mode: Mode) -> Self {
        self.mode = Some(mode);
        self
    }

    /// Lets clients of the system (`transport::observe`) post constraints to its
    /// agents; refused unless set.
    pub fn allow_client_constraints(mut self, allow: bool) -> Self {
        self.allow_client_constraints = allow;
        self
    }

    /// The Zenoh configuration this describes: the file's (TLS, access control, modes),
    /// with the fields set here overriding it. The one place a session's configuration
    /// is made, for a system's link and for a client alike.
    #[cfg(feature = "zenoh")]
    pub(crate) fn to_zenoh(&self) -> Result<zenoh::Config, TransportError> {
        let config = self;
        let mut z = match &config.config_file {
            Some(path) => zenoh::Config::from_file(path).map_err(|e| TransportError::Config {
                path: path.display().to_string(),
                reason: e.to_string(),
            })?,
            None => zenoh::Config::default(),
        };
        let mut set = |key: &str, value: String| {
            z.insert_json5(key, &value)
                .map_err(|e| TransportError::Zenoh(format!("{key} = {value}: {e}")))
        };
        let list = |items: &[String]| serde_json::to_string(items).unwrap_or_else(|_| "[]".into());
        if let Some(mode) = config.mode {
            set("mode", format!("\"{}\"", mode.name()))?;
        }
        // Without a file, listen only where asked: Zenoh's default peer listens on every
        // interface.
        if !config.listen.is_empty() || config.config_file.is_none() {
            set("listen/endpoints", list(&config.listen))?;
        }
        if !config.connect.is_empty() {
            set("connect/endpoints", list(&config.connect))?;
        }
        set(
            "scouting/multicast/enabled",
            config.multicast_scouting.to_string(),
        )?;
        if let Some(lease) = config.lease {
            set("transport/link/tx/lease", lease.as_millis().to_string())?;
        }
        Ok(z)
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
