//! The wire format: what a message looks like between processes, and the checks every
//! incoming one passes before it is trusted.
//!
//! A message is JSON in an envelope `{"v":1,"from":"<node>","msg":{"<kind>":{…}}}`.
//! Decoding checks, in order: the size (before reading a byte of it), the envelope and
//! its version, then every name it carries (agent, node, variable), which must be a
//! valid Zenoh key chunk because replies are addressed with them. Depth is bounded by
//! serde_json's recursion limit (128), so a hostile nesting is an error, not a stack
//! overflow; the sender checks the same bound ([`MAX_WIRE_EXPR_DEPTH`]) so that a
//! constraint too deep to be read fails at once on its side instead of vanishing.
//!
//! The envelope, its version, the size limit and the name check are the transport's;
//! what is inside is a [`Payload`]: the agents' messages ([`WireMsg`]), the action
//! link's calls ([`ActionMsg`]) and what a system shows its clients ([`ObserveMsg`],
//! on the keys of [`ObserveKeys`]), each with the checks of its own beside the shared
//! ones, the same counters and no second format.

use std::sync::atomic::{AtomicU64, Ordering};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::constraint::{ConstraintId, ConstraintKind};
use crate::description::AgentDescription;
use crate::expr::{Expr, VarRef};
use crate::failure::{ErrorContext, Failure, ProvenanceLink};
use crate::mailbox::{LiveConstraint, Update};
use crate::record::Record;
use crate::remote::{ActionCall, ActionFailure};
use crate::value::Value;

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

/// The version of the envelope this build speaks.
pub(crate) const WIRE_VERSION: u64 = 1;

/// The default largest message, in bytes (1 MiB).
pub const MAX_MESSAGE_BYTES: usize = 1 << 20;

/// The deepest term sent: serde_json reads at most 128 levels of nesting, and a term
/// level is two of them (`{"Binary":[op, lhs, rhs]}`), with the envelope around.
pub(crate) const MAX_WIRE_EXPR_DEPTH: usize = 56;

/// An inbox as it travels: the agent (or `mission`) and the node that runs it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Addr {
    pub agent: String,
    pub node: String,
}

/// The messages agents exchange, with their inboxes and reply channels translated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum WireMsg {
    Constrain {
        id: ConstraintId,
        kind: ConstraintKind,
        goal: Expr,
        from: Addr,
        provenance: Vec<ProvenanceLink>,
        context: ErrorContext,
    },
    Release {
        id: ConstraintId,
        /// The correlation number of the acknowledgement, if one is awaited.
        ack: Option<u64>,
    },
    Pause {
        id: ConstraintId,
    },
    Resume {
        id: ConstraintId,
    },
    Update {
        id: ConstraintId,
        update: Update,
    },
    Subscribe {
        var: String,
        subscriber: Addr,
    },
    VarChanged {
        var: VarRef,
        value: Value,
    },
    Negotiate {
        serving: ConstraintId,
        avoid: String,
        blocked: ConstraintId,
        reply: u64,
    },
    Live {
        reply: u64,
    },
    Read {
        var: String,
        reply: u64,
    },
    /// The answer to a correlation number, sent to the asking node.
    Reply {
        corr: u64,
        answer: Answer,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum Answer {
    Released,
    Negotiated {
        switched_to: Option<String>,
    },
    Live {
        constraints: Vec<LiveConstraint>,
    },
    Read {
        value: Option<Value>,
    },
    /// The agent dropped the reply channel without answering.
    Dropped,
}

/// The action link's messages (`transport::zenoh_link::actions`): a caller's calls and
/// cancels to the process that serves the agent's actions, and that process's
/// relayed `set`s and answers back, each with the caller's id for the call.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum ActionMsg {
    /// Run `call` for the calling recipe `recipe` of its agent, whose variables are
    /// `values`; what it sets and its answer go to the caller's node key.
    Call {
        id: u64,
        call: ActionCall,
        recipe: Option<String>,
        values: Vec<(String, Value)>,
    },
    /// The caller dropped call `id` (its recipe ended or was cancelled): stop it.
    Cancel { id: u64 },
    /// The calling recipe was paused (`running: false`) or resumed.
    Running { id: u64, running: bool },
    /// The action of call `id` set one of its agent's variables.
    Set { id: u64, var: String, value: Value },
    /// Call `id` ended.
    Done {
        id: u64,
        result: Result<Value, ActionFailure>,
    },
}

impl Payload for ActionMsg {
    fn check_names(&self) -> Result<(), String> {
        match self {
            ActionMsg::Call {
                call,
                recipe,
                values,
                ..
            } => {
                check_chunk(&call.agent)?;
                check_chunk(&call.action)?;
                if let Some(recipe) = recipe {
                    check_chunk(recipe)?;
                }
                values.iter().try_for_each(|(var, _)| check_chunk(var))
            }
            ActionMsg::Set { var, .. } => check_chunk(var),
            ActionMsg::Cancel { .. } | ActionMsg::Running { .. } | ActionMsg::Done { .. } => Ok(()),
        }
    }
}

/// `roar/<system>/alive/<agent>`: the liveliness token of an agent, up while it runs.
pub(crate) fn agent_alive_key(system: &str, agent: &str) -> String {
    format!("roar/{system}/alive/{agent}")
}

/// The version of what a system shows its clients: the `v1` of its keys
/// (`roar/<system>/observe/v1/`). A change a client of this version cannot read gets new
/// keys.
pub const OBSERVE_VERSION: u32 = 1;

/// Where a system shows itself to clients (`transport::observe`), all under
/// `roar/<system>/observe/v1/`.
#[derive(Clone, Debug)]
pub(crate) struct ObserveKeys {
    prefix: String,
}

impl ObserveKeys {
    pub fn new(system: &str) -> ObserveKeys {
        ObserveKeys {
            prefix: format!("roar/{system}/observe/v{OBSERVE_VERSION}"),
        }
    }

    /// `agent/<name>`: the agent's description (put on spawn, and queryable).
    pub fn agent(&self, name: &str) -> String {
        format!("{}/agent/{name}", self.prefix)
    }

    /// `records/<node>`: the decision records of one process, as they are recorded.
    pub fn records(&self, node: &str) -> String {
        format!("{}/records/{node}", self.prefix)
    }

    /// `value/<agent>` (every public variable) or `value/<agent>/<var>`: queryable.
    pub fn value(&self, agent: &str, var: Option<&str>) -> String {
        match var {
            Some(var) => format!("{}/value/{agent}/{var}", self.prefix),
            None => format!("{}/value/{agent}", self.prefix),
        }
    }

    /// `graph/<node>`: the constraints alive at one process's agents (queryable).
    pub fn graph(&self, node: &str) -> String {
        format!("{}/graph/{node}", self.prefix)
    }

    /// `constrain/<agent>`: a client's constraints on `agent`, and their releases.
    pub fn constrain(&self, agent: &str) -> String {
        format!("{}/constrain/{agent}", self.prefix)
    }

    /// `client/<client>`: what the system answers a client's constraints.
    pub fn client(&self, client: &str) -> String {
        format!("{}/client/{client}", self.prefix)
    }

    /// `alive/client/<client>`: a client's liveliness token.
    pub fn client_alive(&self, client: &str) -> String {
        format!("{}/alive/client/{client}", self.prefix)
    }
}

/// What a system shows its clients and what a client asks of it, on the keys of
/// [`ObserveKeys`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum ObserveMsg {
    /// An agent's description (on `agent/<name>`).
    Description(AgentDescription),
    /// Decision records, in order (on `records/<node>`).
    Records(Vec<Record>),
    /// The values of an agent's variables (a reply on `value/...`).
    Values {
        agent: String,
        values: Vec<(String, Value)>,
    },
    /// The constraints alive at one process's agents (a reply on `graph/<node>`).
    Graph { constraints: Vec<LiveConstraint> },
    /// A client asks for `goal`; its answers go to `client/<client>` as `corr`.
    Constrain {
        client: String,
        corr: u64,
        kind: ConstraintKind,
        goal: Expr,
    },
    /// The client ends its constraint `corr`.
    Release { client: String, corr: u64 },
    /// The constraint `corr` was sent to its target as `id`.
    Accepted { corr: u64, id: ConstraintId },
    /// Not sent: the system takes no constraint from clients, or its goal was refused.
    Refused {
        corr: u64,
        reason: String,
        failure: Option<Failure>,
    },
    /// What the target told of constraint `corr`.
    Update { corr: u64, update: Update },
    /// Constraint `corr` was released, and what served it torn down.
    Released { corr: u64 },
}

impl Payload for ObserveMsg {
    fn check_names(&self) -> Result<(), String> {
        match self {
            ObserveMsg::Description(d) => {
                check_chunk(&d.name)?;
                d.variables.iter().try_for_each(|v| check_chunk(&v.name))
            }
            ObserveMsg::Records(records) => records.iter().try_for_each(|r| check_chunk(&r.agent)),
            ObserveMsg::Values { agent, values } => {
                check_chunk(agent)?;
                values.iter().try_for_each(|(var, _)| check_chunk(var))
            }
            ObserveMsg::Constrain { client, goal, .. } => match goal.holes().first() {
                Some(hole) => Err(format!("the goal holds the logic variable `{hole}`")),
                None => check_chunk(client),
            },
            ObserveMsg::Release { client, .. } => check_chunk(client),
            ObserveMsg::Graph { .. }
            | ObserveMsg::Accepted { .. }
            | ObserveMsg::Refused { .. }
            | ObserveMsg::Update { .. }
            | ObserveMsg::Released { .. } => Ok(()),
        }
    }

    fn check_encodable(&self) -> Result<(), EncodeError> {
        if let ObserveMsg::Constrain { goal, .. } = self {
            let depth = expr_depth(goal);
            if depth > MAX_WIRE_EXPR_DEPTH {
                return Err(EncodeError::TooDeep { depth });
            }
        }
        Ok(())
    }
}

/// What an envelope carries: one kind of traffic, with the checks of its own.
pub(crate) trait Payload: Serialize + DeserializeOwned {
    /// Every name it carries (agent, node, variable) is a valid key chunk.
    fn check_names(&self) -> Result<(), String>;
    /// Refuses, before encoding, what the receiver could not read (too deep a term).
    fn check_encodable(&self) -> Result<(), EncodeError> {
        Ok(())
    }
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Envelope<M = WireMsg> {
    pub v: u64,
    pub from: String,
    pub msg: M,
}

/// Only the version, to tell a message of another version from a malformed one.
#[derive(Deserialize)]
struct VersionOnly {
    v: u64,
}

/// Why an incoming message was refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub(crate) enum Refusal {
    #[error("oversized: {size} bytes, the limit is {limit}")]
    Oversized { size: usize, limit: usize },
    #[error("wire version {0}, this process speaks {WIRE_VERSION}")]
    Version(u64),
    #[error("malformed: {0}")]
    Malformed(String),
}

/// Why an outgoing message could not be encoded.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub(crate) enum EncodeError {
    #[error("the message is {size} bytes, the limit is {limit}")]
    Oversized { size: usize, limit: usize },
    #[error("a term {depth} deep, the wire carries at most {MAX_WIRE_EXPR_DEPTH}")]
    TooDeep { depth: usize },
    #[error("{0}")]
    Unencodable(String),
}

pub(crate) fn encode<M: Payload>(
    envelope: &Envelope<M>,
    limit: usize,
) -> Result<Vec<u8>, EncodeError> {
    envelope.msg.check_encodable()?;
    let bytes =
        serde_json::to_vec(envelope).map_err(|e| EncodeError::Unencodable(e.to_string()))?;
    if bytes.len() > limit {
        return Err(EncodeError::Oversized {
            size: bytes.len(),
            limit,
        });
    }
    Ok(bytes)
}

pub(crate) fn decode<M: Payload>(bytes: &[u8], limit: usize) -> Result<Envelope<M>, Refusal> {
    if bytes.len() > limit {
        return Err(Refusal::Oversized {
            size: bytes.len(),
            limit,
        });
    }
    let envelope: Envelope<M> = match serde_json::from_slice(bytes) {
        Ok(e) => e,
        Err(e) => {
            return Err(match serde_json::from_slice::<VersionOnly>(bytes) {
                Ok(VersionOnly { v }) if v != WIRE_VERSION => Refusal::Version(v),
                _ => Refusal::Malformed(e.to_string()),
            });
        }
    };
    if envelope.v != WIRE_VERSION {
        return Err(Refusal::Version(envelope.v));
    }
    check_names(&envelope).map_err(Refusal::Malformed)?;
    Ok(envelope)
}

/// A name that goes into a key expression or names an agent: non-empty, no `/`, no
/// wildcard or special character.
pub(crate) fn check_chunk(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("empty name".into());
    }
    match name
        .chars()
        .find(|c| matches!(c, '/' | '*' | '$' | '?' | '#' | '@') || c.is_control())
    {
        Some(c) => Err(format!("`{}` contains {c:?}", name.escape_debug())),
        None => Ok(()),
    }
}

fn check_names<M: Payload>(envelope: &Envelope<M>) -> Result<(), String> {
    check_chunk(&envelope.from)?;
    envelope.msg.check_names()
}

impl Payload for WireMsg {
    fn check_names(&self) -> Result<(), String> {
        let addr = |a: &Addr| check_chunk(&a.agent).and_then(|()| check_chunk(&a.node));
        match self {
            WireMsg::Constrain { from, goal, .. } => match goal.holes().first() {
                // A rule's logic variable belongs in a rule, never in a constraint.
                Some(hole) => Err(format!("the goal holds the logic variable `{hole}`")),
                None => addr(from),
            },
            WireMsg::Subscribe { var, subscriber } => {
                check_chunk(var).and_then(|()| addr(subscriber))
            }
            WireMsg::VarChanged { var, .. } => {
                check_chunk(&var.agent).and_then(|()| check_chunk(&var.var))
            }
            WireMsg::Negotiate { avoid, .. } => check_chunk(avoid),
            WireMsg::Read { var, .. } => check_chunk(var),
            WireMsg::Release { .. }
            | WireMsg::Pause { .. }
            | WireMsg::Resume { .. }
            | WireMsg::Update { .. }
            | WireMsg::Live { .. }
            | WireMsg::Reply { .. } => Ok(()),
        }
    }

    fn check_encodable(&self) -> Result<(), EncodeError> {
        if let WireMsg::Constrain { goal, .. } = self {
            let depth = expr_depth(goal);
            if depth > MAX_WIRE_EXPR_DEPTH {
                return Err(EncodeError::TooDeep { depth });
            }
        }
        Ok(())
    }
}

fn expr_depth(e: &Expr) -> usize {
    1 + match e {
        Expr::Const(_) | Expr::Var(_) | Expr::Failure(_) | Expr::Hole(_) => 0,
        Expr::Call(_, args) => args.iter().map(expr_depth).max().unwrap_or(0),
        Expr::Struct(_, fields) => fields.iter().map(|(_, e)| expr_depth(e)).max().unwrap_or(0),
        Expr::Field(inner, _) | Expr::Unary(_, inner) => expr_depth(inner),
        Expr::Binary(_, a, b) => expr_depth(a).max(expr_depth(b)),
    }
}

/// The counters behind [`WireStats`], shared by the transport's tasks and callbacks.
#[derive(Default)]
pub(crate) struct WireCounters {
    sent: AtomicU64,
    received: AtomicU64,
    malformed: AtomicU64,
    oversized: AtomicU64,
    version: AtomicU64,
}

impl WireCounters {
    pub fn sent(&self) {
        self.sent.fetch_add(1, Ordering::Relaxed);
    }

    pub fn received(&self) {
        self.received.fetch_add(1, Ordering::Relaxed);
    }

    /// Counts a refusal and logs it; `key` is where the message came in.
    pub fn refused(&self, key: &str, refusal: &Refusal) {
        let counter = match refusal {
            Refusal::Oversized { .. } => &self.oversized,
            Refusal::Version(_) => &self.version,
            Refusal::Malformed(_) => &self.malformed,
        };
        counter.fetch_add(1, Ordering::Relaxed);
        tracing::warn!(target: "roar::transport", key, %refusal, "message refused");
    }

    pub fn snapshot(&self) -> WireStats {
        WireStats {
            sent: self.sent.load(Ordering::Relaxed),
            received: self.received.load(Ordering::Relaxed),
            refused_malformed: self.malformed.load(Ordering::Relaxed),
            refused_oversized: self.oversized.load(Ordering::Relaxed),
            refused_version: self.version.load(Ordering::Relaxed),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::build::*;
    use crate::failure::{Failure, FailureKind};
    use proptest::prelude::*;

    /// The agents' messages: what these tests decode.
    fn decode(bytes: &[u8], limit: usize) -> Result<Envelope, Refusal> {
        super::decode(bytes, limit)
    }

    /// Each message in the envelope this node sends it in.
    fn enveloped<P>(msgs: impl IntoIterator<Item = P>) -> Vec<Envelope<P>> {
        msgs.into_iter()
            .map(|msg| Envelope {
                v: WIRE_VERSION,
                from: node(),
                msg,
            })
            .collect()
    }

    fn node() -> String {
        "a1b2c3".to_string()
    }

    fn samples() -> Vec<Envelope> {
        let goal = and(
            eq(
                var("stereo", "orientation"),
                val(Value::enumeration("o", "target")),
            ),
            ge(var("pos", "x"), val(Value::Double(1.5))),
        );
        let failure = Failure::new(
            "stereo",
            FailureKind::Conflict {
                with: ConstraintId(3),
                with_goal: "stereo::orientation == o::forward".into(),
                provenance: vec![ProvenanceLink {
                    agent: "3DMap".into(),
                    serving: Some(ConstraintId(2)),
                }],
                proof: "`stereo::orientation` cannot be both".into(),
            },
        );
        let msgs = vec![
            WireMsg::Constrain {
                id: ConstraintId(1 << 40 | 7),
                kind: ConstraintKind::Ensure,
                goal,
                from: Addr {
                    agent: "mission".into(),
                    node: node(),
                },
                provenance: vec![ProvenanceLink {
                    agent: "mission".into(),
                    serving: None,
                }],
                context: ErrorContext::default(),
            },
            WireMsg::Release {
                id: ConstraintId(4),
                ack: Some(9),
            },
            WireMsg::Update {
                id: ConstraintId(5),
                update: Update::Failed(failure),
            },
            WireMsg::VarChanged {
                var: VarRef::new("pos", "at"),
                value: Value::structure("point", &[("x", Value::Int(1)), ("y", Value::str("é"))]),
            },
            WireMsg::Reply {
                corr: 3,
                answer: Answer::Negotiated {
                    switched_to: Some("via_2DMap".into()),
                },
            },
        ];
        enveloped(msgs)
    }

    #[test]
    fn every_message_kind_round_trips() {
        for envelope in samples() {
            let bytes = encode(&envelope, MAX_MESSAGE_BYTES).expect("encodable");
            assert_eq!(decode(&bytes, MAX_MESSAGE_BYTES), Ok(envelope));
        }
    }

    #[test]
    fn the_size_is_checked_before_decoding() {
        let bytes = vec![b'{'; 2000];
        assert_eq!(
            decode(&bytes, 1000),
            Err(Refusal::Oversized {
                size: 2000,
                limit: 1000
            })
        );
    }

    #[test]
    fn another_version_is_told_apart_from_garbage() {
        let v2 = br#"{"v":2,"from":"n","msg":{"future":{"x":1}}}"#;
        assert_eq!(decode(v2, MAX_MESSAGE_BYTES), Err(Refusal::Version(2)));
        let garbage = br#"{"v":1,"from":"n","msg":{"future":{"x":1}}}"#;
        assert!(matches!(
            decode(garbage, MAX_MESSAGE_BYTES),
            Err(Refusal::Malformed(_))
        ));
    }

    #[test]
    fn names_that_would_make_a_bad_key_are_refused() {
        let bad = br#"{"v":1,"from":"n/**","msg":{"live":{"reply":1}}}"#;
        assert!(matches!(
            decode(bad, MAX_MESSAGE_BYTES),
            Err(Refusal::Malformed(m)) if m.contains("'/'")
        ));
        let empty = br#"{"v":1,"from":"n","msg":{"read":{"var":"","reply":1}}}"#;
        assert!(matches!(
            decode(empty, MAX_MESSAGE_BYTES),
            Err(Refusal::Malformed(_))
        ));
    }

    #[test]
    fn hostile_nesting_is_an_error_not_a_stack_overflow() {
        let deep = format!(
            r#"{{"v":1,"from":"n","msg":{{"update":{{"id":1,"update":{}}}}}}}"#,
            "[".repeat(100_000)
        );
        assert!(matches!(
            decode(deep.as_bytes(), MAX_MESSAGE_BYTES),
            Err(Refusal::Malformed(_))
        ));
    }

    #[test]
    fn a_term_too_deep_for_the_reader_is_refused_by_the_sender() {
        let mut goal = val(true);
        for _ in 1..MAX_WIRE_EXPR_DEPTH {
            goal = not(goal);
        }
        let envelope = |goal: Expr| Envelope {
            v: WIRE_VERSION,
            from: node(),
            msg: WireMsg::Constrain {
                id: ConstraintId(1),
                kind: ConstraintKind::Make,
                goal,
                from: Addr {
                    agent: "a".into(),
                    node: node(),
                },
                provenance: Vec::new(),
                context: ErrorContext::default(),
            },
        };
        // The deepest term the sender accepts is one the reader reads.
        let bytes = encode(&envelope(goal.clone()), MAX_MESSAGE_BYTES).expect("at the bound");
        assert!(decode(&bytes, MAX_MESSAGE_BYTES).is_ok());
        assert_eq!(
            encode(&envelope(not(goal)), MAX_MESSAGE_BYTES),
            Err(EncodeError::TooDeep {
                depth: MAX_WIRE_EXPR_DEPTH + 1
            })
        );
    }

    #[test]
    fn an_opaque_value_does_not_cross() {
        let envelope = Envelope {
            v: WIRE_VERSION,
            from: node(),
            msg: WireMsg::VarChanged {
                var: VarRef::new("cam", "image"),
                value: Value::Opaque(crate::value::Opaque::new("image", 3u8)),
            },
        };
        assert!(matches!(
            encode(&envelope, MAX_MESSAGE_BYTES),
            Err(EncodeError::Unencodable(_))
        ));
    }

    fn action_samples() -> Vec<Envelope<ActionMsg>> {
        let call = ActionCall::new("arm", "reach", vec![Value::Double(0.5)]);
        let msgs = [
            ActionMsg::Call {
                id: 1,
                call,
                recipe: Some("go".into()),
                values: vec![("at".into(), Value::Int(3))],
            },
            ActionMsg::Cancel { id: 1 },
            ActionMsg::Running {
                id: 1,
                running: false,
            },
            ActionMsg::Set {
                id: 1,
                var: "at".into(),
                value: Value::str("é"),
            },
            ActionMsg::Done {
                id: 1,
                result: Err(ActionFailure::Spec("Blocked".into())),
            },
        ];
        enveloped(msgs)
    }

    #[test]
    fn the_action_links_messages_travel_in_the_same_envelope_with_the_same_checks() {
        for envelope in action_samples() {
            let bytes = encode(&envelope, MAX_MESSAGE_BYTES).expect("encodable");
            assert_eq!(
                super::decode::<ActionMsg>(&bytes, MAX_MESSAGE_BYTES),
                Ok(envelope)
            );
        }
        let v2 = br#"{"v":2,"from":"n","msg":{"cancel":{"id":1}}}"#;
        assert_eq!(
            super::decode::<ActionMsg>(v2, MAX_MESSAGE_BYTES),
            Err(Refusal::Version(2))
        );
        let bad_agent = br#"{"v":1,"from":"n","msg":{"call":{"id":1,"call":{"agent":"a/*","action":"x","args":[]},"recipe":null,"values":[]}}}"#;
        assert!(matches!(
            super::decode::<ActionMsg>(bad_agent, MAX_MESSAGE_BYTES),
            Err(Refusal::Malformed(m)) if m.contains("'/'")
        ));
        // An agents' message is not an action message, nor the other way round.
        let agents = br#"{"v":1,"from":"n","msg":{"live":{"reply":1}}}"#;
        assert!(matches!(
            super::decode::<ActionMsg>(agents, MAX_MESSAGE_BYTES),
            Err(Refusal::Malformed(_))
        ));
        let bytes = encode(&action_samples()[1], MAX_MESSAGE_BYTES).expect("encodable");
        assert!(matches!(
            decode(&bytes, MAX_MESSAGE_BYTES),
            Err(Refusal::Malformed(_))
        ));
    }

    /// The corpus of the wire's fuzz target (`tests/fuzz_wire.rs`) is these samples,
    /// encoded: real messages of both kinds. `ROAR_REFRESH_CORPUS=1` rewrites it.
    #[test]
    fn the_fuzz_corpus_is_the_samples_encoded() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/wire");
        let agents = samples().into_iter().map(|e| encode(&e, MAX_MESSAGE_BYTES));
        let actions = action_samples()
            .into_iter()
            .map(|e| encode(&e, MAX_MESSAGE_BYTES));
        let files = agents
            .enumerate()
            .map(|(i, b)| (format!("agents-{i}.json"), b))
            .chain(
                actions
                    .enumerate()
                    .map(|(i, b)| (format!("action-{i}.json"), b)),
            );
        let refresh = std::env::var_os("ROAR_REFRESH_CORPUS").is_some();
        for (name, bytes) in files {
            let bytes = bytes.expect("a sample encodes");
            let path = dir.join(&name);
            if refresh {
                std::fs::create_dir_all(&dir).expect("the corpus directory");
                std::fs::write(&path, &bytes).expect("write the corpus");
            }
            assert_eq!(
                std::fs::read(&path).ok(),
                Some(bytes),
                "{name} is stale: ROAR_REFRESH_CORPUS=1 cargo test -p roar-runtime --lib fuzz_corpus"
            );
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        #[test]
        fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
            let _ = decode(&bytes, MAX_MESSAGE_BYTES);
        }

        /// A valid message with one byte changed, inserted or removed is either refused
        /// or decodes to a message whose names are all valid.
        #[test]
        fn mutated_messages_never_panic(
            which in 0usize..5,
            at in any::<prop::sample::Index>(),
            byte in any::<u8>(),
            op in 0u8..3,
        ) {
            let envelope = &samples()[which];
            let mut bytes = encode(envelope, MAX_MESSAGE_BYTES).expect("encodable");
            let i = at.index(bytes.len());
            match op {
                0 => bytes[i] = byte,
                1 => bytes.insert(i, byte),
                _ => { bytes.remove(i); }
            }
            if let Ok(decoded) = decode(&bytes, MAX_MESSAGE_BYTES) {
                prop_assert_eq!(decoded.v, WIRE_VERSION);
                prop_assert!(check_names(&decoded).is_ok());
            }
        }
    }
}
