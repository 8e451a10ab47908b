//! What crosses the wire between an agent process and the robot process, and how.
//!
//! Messages are JSON (self-describing, readable in a capture) with a version number
//! first, and bounded in size: a message of another version, too large or malformed is
//! refused with a reason and counted ([`WireCounters`]), never half-trusted. The rover's
//! messages are small (a call, a point published every tick), so JSON's cost does not
//! matter here; the runtime's own transport carries the agents' traffic.
//!
//! Key expressions, under `roar/<system>/rover/`:
//!
//! | key | who publishes | what |
//! |---|---|---|
//! | `robot` | agent processes | [`ToRobot`]: calls, cancels, recipes started and ended |
//! | `caller/<id>` | the robot process | [`ToCaller`]: publications and answers of that caller's calls |
//! | `mission` | the robot process | [`MissionEnded`] |
//! | `alive/robot`, `alive/caller/<id>` | each process | liveliness tokens |

use std::sync::atomic::{AtomicU64, Ordering};

use roar_runtime::Value;
use roar_runtime::remote::{ActionCall, ActionFailure};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// The version of these messages; a peer speaking another one is refused.
pub const VERSION: u32 = 1;
/// The largest message accepted, bytes.
pub const MAX_MESSAGE: usize = 256 * 1024;

/// An agent process to the robot process.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ToRobot {
    /// Run `call` on the functional layer; answers go to `caller/<caller>`.
    Call {
        caller: String,
        id: u64,
        call: ActionCall,
    },
    /// The caller dropped call `id` (its recipe ended): stop it.
    Cancel { caller: String, id: u64 },
    /// Run `run` of `agent`'s recipe `recipe` started (the mission's active strategy).
    RecipeStarted {
        caller: String,
        agent: String,
        recipe: String,
        run: u64,
    },
    RecipeEnded {
        caller: String,
        agent: String,
        run: u64,
    },
}

/// The robot process to one caller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ToCaller {
    /// The action of call `id` published `var` (one of the calling agent's variables).
    Publish { id: u64, var: String, value: Value },
    /// Call `id` ended.
    Done {
        id: u64,
        result: Result<Value, ActionFailure>,
    },
}

/// The robot process's last word: the mission is over.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissionEnded {
    pub succeeded: bool,
    /// The summary's first line.
    pub summary: String,
    /// How long the mission ran, real µs (the others stamp their records from its start).
    pub real_us: u64,
}

/// A message with its version.
#[derive(Serialize, Deserialize)]
struct Envelope<T> {
    v: u32,
    msg: T,
}

/// Why a message was refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    #[error("message of {0} bytes, more than the {MAX_MESSAGE} accepted")]
    TooLarge(usize),
    #[error("message of version {0}, this process speaks version {VERSION}")]
    WrongVersion(u32),
    #[error("malformed message: {0}")]
    Malformed(String),
}

/// The bytes of `msg`.
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>, WireError> {
    let bytes = serde_json::to_vec(&Envelope { v: VERSION, msg })
        .map_err(|e| WireError::Malformed(e.to_string()))?;
    if bytes.len() > MAX_MESSAGE {
        return Err(WireError::TooLarge(bytes.len()));
    }
    Ok(bytes)
}

/// The message in `bytes`, if it is one of this version.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, WireError> {
    if bytes.len() > MAX_MESSAGE {
        return Err(WireError::TooLarge(bytes.len()));
    }
    #[derive(Deserialize)]
    struct Version {
        v: u32,
    }
    let version: Version =
        serde_json::from_slice(bytes).map_err(|e| WireError::Malformed(e.to_string()))?;
    if version.v != VERSION {
        return Err(WireError::WrongVersion(version.v));
    }
    let envelope: Envelope<T> =
        serde_json::from_slice(bytes).map_err(|e| WireError::Malformed(e.to_string()))?;
    Ok(envelope.msg)
}

/// Messages refused or lost by one process, for its log and its tests.
#[derive(Debug, Default)]
pub struct WireCounters {
    refused: AtomicU64,
    unsent: AtomicU64,
}

impl WireCounters {
    /// Counts and logs a refused incoming message.
    pub fn refused(&self, key: &str, e: &WireError) {
        self.refused.fetch_add(1, Ordering::Relaxed);
        tracing::warn!(target: "roar::rover::wire", key, error = %e, "message refused");
    }

    /// Counts and logs a message that could not be sent.
    pub fn unsent(&self, key: &str, e: &dyn std::fmt::Display) {
        self.unsent.fetch_add(1, Ordering::Relaxed);
        tracing::warn!(target: "roar::rover::wire", key, error = %e, "message not sent");
    }

    pub fn refused_count(&self) -> u64 {
        self.refused.load(Ordering::Relaxed)
    }

    pub fn unsent_count(&self) -> u64 {
        self.unsent.load(Ordering::Relaxed)
    }
}

/// The key expressions of one system (module docs).
#[derive(Clone, Debug)]
pub struct Keys {
    prefix: String,
}

impl Keys {
    pub fn new(system: &str) -> Self {
        Keys {
            prefix: format!("roar/{system}/rover"),
        }
    }

    pub fn robot(&self) -> String {
        format!("{}/robot", self.prefix)
    }

    pub fn caller(&self, caller: &str) -> String {
        format!("{}/caller/{caller}", self.prefix)
    }

    pub fn mission(&self) -> String {
        format!("{}/mission", self.prefix)
    }

    pub fn robot_alive(&self) -> String {
        format!("{}/alive/robot", self.prefix)
    }

    pub fn caller_alive(&self, caller: &str) -> String {
        format!("{}/alive/caller/{caller}", self.prefix)
    }

    /// Every caller's liveliness token.
    pub fn callers_alive(&self) -> String {
        format!("{}/alive/caller/*", self.prefix)
    }

    /// The caller whose liveliness token is `key`.
    pub fn caller_of_token<'k>(&self, key: &'k str) -> Option<&'k str> {
        key.strip_prefix(&self.prefix)?
            .strip_prefix("/alive/caller/")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn call() -> ToRobot {
        ToRobot::Call {
            caller: "c1".into(),
            id: 7,
            call: ActionCall::new("stereo", "capture", vec![Value::Bool(true)]),
        }
    }

    #[test]
    fn a_message_survives_the_wire() {
        let bytes = encode(&call()).expect("encodes");
        assert_eq!(decode::<ToRobot>(&bytes), Ok(call()));
        let done = ToCaller::Done {
            id: 3,
            result: Err(ActionFailure::Spec("Overexposed".into())),
        };
        let bytes = encode(&done).expect("encodes");
        assert_eq!(decode::<ToCaller>(&bytes), Ok(done));
    }

    #[test]
    fn another_version_garbage_and_oversized_messages_are_refused() {
        let text = String::from_utf8(encode(&call()).expect("encodes")).expect("utf-8");
        let other = text.replacen("\"v\":1", "\"v\":2", 1);
        assert_eq!(
            decode::<ToRobot>(other.as_bytes()),
            Err(WireError::WrongVersion(2))
        );
        assert!(matches!(
            decode::<ToRobot>(b"{\"v\":1,\"msg\":{\"Launch\":{}}}"),
            Err(WireError::Malformed(_))
        ));
        assert!(matches!(
            decode::<ToRobot>(b"\xff\x00"),
            Err(WireError::Malformed(_))
        ));
        let huge = vec![b' '; MAX_MESSAGE + 1];
        assert_eq!(
            decode::<ToRobot>(&huge),
            Err(WireError::TooLarge(MAX_MESSAGE + 1))
        );
    }

    #[test]
    fn a_callers_token_names_the_caller() {
        let keys = Keys::new("sys");
        assert_eq!(keys.caller_of_token(&keys.caller_alive("abc")), Some("abc"));
        assert_eq!(keys.caller_of_token(&keys.robot_alive()), None);
    }
}
