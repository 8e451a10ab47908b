//! A client of a running system (`zenoh` feature): what the `roar` command line and a
//! monitor see of a system from another process, and how they command it.
//!
//! [`Observer::connect`] joins the Zenoh network of a system with a [`ZenohConfig`]
//! (the same configuration, TLS and access control included, as the system's own
//! processes) and finds the system by its agents' liveliness tokens. It then reads
//! what every process of the system shows on its keys (`roar/<system>/observe/v1/`,
//! ARCHITECTURE.md lists them): each agent's [`AgentDescription`], the decision
//! [`Record`]s as they are recorded ([`Observer::records`]), the current values
//! ([`Observer::value`], [`Observer::values`]) and the live constraint graph
//! ([`Observer::graph`]). It may post a constraint ([`Observer::constrain`]), which
//! the system sends as a mission's, if the system allows it
//! ([`ZenohConfig::allow_client_constraints`]); the constraint's updates come back in
//! order, and it is released when the [`PostedConstraint`] is released or dropped, or
//! when the client goes away (its liveliness token).
//!
//! Everything it receives passes the transport's checks (size, version, names) and
//! every wait is bounded by [`Observer::PATIENCE`]: a system that does not answer is an
//! error, never a hang. A client never checks goals itself: the system checks names
//! and types as for any mission goal (the command line checks them before, with the
//! compiler's front end over the descriptions).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use tokio::runtime::{Handle, RuntimeFlavor};
use tokio::sync::mpsc;
use zenoh::Session;
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::query::{ConsolidationMode, QueryTarget};
use zenoh::sample::{Sample, SampleKind};

use super::config::{TransportError, ZenohConfig};
use super::wire::{self, Envelope, ObserveKeys, ObserveMsg, WIRE_VERSION};
use crate::constraint::{ConstraintId, ConstraintKind};
use crate::description::AgentDescription;
use crate::expr::{Expr, VarRef};
use crate::failure::Failure;
use crate::mailbox::{LiveConstraint, MISSION, Update};
use crate::record::Record;
use crate::value::Value;

/// Why a client could not do what it was asked.
#[derive(Debug, thiserror::Error)]
pub enum ObserveError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("no agent of system `{system}` is reachable (waited {waited:?})")]
    NoSystem { system: String, waited: Duration },
    #[error("no process of the system answered {what} within {waited:?}")]
    NoAnswer { what: String, waited: Duration },
    #[error("the goal `{0}` names no agent")]
    NoTarget(String),
    /// The system did not send the constraint: it takes none from clients, or it
    /// refused the goal (then `failure` is the refusal, as a mission's would be).
    #[error("refused: {reason}")]
    Refused {
        reason: String,
        failure: Option<Failure>,
    },
}

/// A message for one of this client's constraints, or the news that its target left.
enum Routed {
    Msg(ObserveMsg),
    TargetGone,
}

type Routes = Arc<Mutex<BTreeMap<u64, mpsc::UnboundedSender<Routed>>>>;

fn routed(routes: &Routes) -> MutexGuard<'_, BTreeMap<u64, mpsc::UnboundedSender<Routed>>> {
    routes.lock().unwrap_or_else(PoisonError::into_inner)
}

fn zenoh_error(e: impl std::fmt::Display) -> TransportError {
    TransportError::Zenoh(e.to_string())
}

/// A client of one system.
pub struct Observer {
    session: Session,
    system: String,
    keys: ObserveKeys,
    id: String,
    limit: usize,
    next_corr: AtomicU64,
    routes: Routes,
    _replies: Subscriber<()>,
    _token: LivelinessToken,
}

impl Observer {
    /// How long a query, or the first answer to a constraint, is awaited.
    pub const PATIENCE: Duration = Duration::from_secs(5);

    /// Joins `config.system`'s network and waits (at most [`Observer::PATIENCE`]) until
    /// one of its agents is seen. Needs a multi-threaded tokio runtime.
    pub async fn connect(config: ZenohConfig) -> Result<Observer, ObserveError> {
        if Handle::current().runtime_flavor() == RuntimeFlavor::CurrentThread {
            return Err(TransportError::CurrentThreadRuntime.into());
        }
        wire::check_chunk(&config.system).map_err(|reason| TransportError::InvalidName {
            name: config.system.clone(),
            reason,
        })?;
        let session = zenoh::open(config.to_zenoh()?).await.map_err(zenoh_error)?;
        let id = session.zid().to_string();
        let keys = ObserveKeys::new(&config.system);
        let routes: Routes = Arc::default();
        let (to_route, limit) = (routes.clone(), config.max_message_bytes);
        let replies = session
            .declare_subscriber(keys.client(&id))
            .callback(move |sample: Sample| {
                let Some(msg) = decode(&sample, limit) else {
                    return;
                };
                let corr = match &msg {
                    ObserveMsg::Accepted { corr, .. }
                    | ObserveMsg::Refused { corr, .. }
                    | ObserveMsg::Update { corr, .. }
                    | ObserveMsg::Released { corr } => *corr,
                    _ => return,
                };
                if let Some(tx) = routed(&to_route).get(&corr) {
                    let _ = tx.send(Routed::Msg(msg));
                }
            })
            .await
            .map_err(zenoh_error)?;
        let token = session
            .liveliness()
            .declare_token(keys.client_alive(&id))
            .await
            .map_err(zenoh_error)?;
        let observer = Observer {
            session,
            system: config.system,
            keys,
            id,
            limit,
            next_corr: AtomicU64::new(0),
            routes,
            _replies: replies,
            _token: token,
        };
        observer.wait_for_system().await?;
        Ok(observer)
    }

    /// The system's name.
    pub fn system(&self) -> &str {
        &self.system
    }

    /// Leaves the network: the system releases this client's constraints (its
    /// liveliness token goes away), as if the client had exited.
    pub async fn close(self) {
        if let Err(e) = self.session.close().await {
            tracing::warn!(target: "roar::transport", error = %e, "closing the Zenoh session");
        }
    }

    async fn wait_for_system(&self) -> Result<(), ObserveError> {
        let key = wire::agent_alive_key(&self.system, "*");
        let waiting = async {
            loop {
                if let Ok(replies) = self.session.liveliness().get(&key).await
                    && let Ok(reply) = replies.recv_async().await
                    && reply.result().is_ok()
                {
                    return;
                }
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
        };
        tokio::time::timeout(Self::PATIENCE, waiting)
            .await
            .map_err(|_| ObserveError::NoSystem {
                system: self.system.clone(),
                waited: Self::PATIENCE,
            })
    }

    /// Every reply of every process to a query on `selector`.
    async fn query(&self, selector: &str) -> Result<Vec<ObserveMsg>, ObserveError> {
        let replies = self
            .session
            .get(selector)
            .target(QueryTarget::All)
            .consolidation(ConsolidationMode::None)
            .timeout(Self::PATIENCE)
            .await
            .map_err(zenoh_error)?;
        let mut out = Vec::new();
        while let Ok(reply) = replies.recv_async().await {
            if let Ok(sample) = reply.result()
                && let Some(msg) = decode(sample, self.limit)
            {
                out.push(msg);
            }
        }
        Ok(out)
    }

    /// The description of every agent of the system, sorted by name.
    pub async fn agents(&self) -> Result<Vec<AgentDescription>, ObserveError> {
        let mut agents: BTreeMap<String, AgentDescription> = BTreeMap::new();
        for msg in self.query(&self.keys.agent("*")).await? {
            if let ObserveMsg::Description(d) = msg {
                agents.insert(d.name.clone(), d);
            }
        }
        Ok(agents.into_values().collect())
    }

    /// The values of `agent`'s public variables, in declaration order; `None` when no
    /// process of the system runs `agent`. A variable whose value is not known yet is
    /// left out.
    pub async fn values(&self, agent: &str) -> Result<Option<Vec<(String, Value)>>, ObserveError> {
        self.read(agent, None).await
    }

    /// The current value of `var` (`None`: not known yet, or not a public variable of
    /// a running agent).
    pub async fn value(&self, var: &VarRef) -> Result<Option<Value>, ObserveError> {
        let values = self.read(&var.agent, Some(&var.var)).await?;
        Ok(values.and_then(|vs| vs.into_iter().next().map(|(_, v)| v)))
    }

    async fn read(
        &self,
        agent: &str,
        var: Option<&str>,
    ) -> Result<Option<Vec<(String, Value)>>, ObserveError> {
        let checked = |name: &str| {
            wire::check_chunk(name).map_err(|reason| TransportError::InvalidName {
                name: name.to_string(),
                reason,
            })
        };
        checked(agent)?;
        if let Some(var) = var {
            checked(var)?;
        }
        let answers = self.query(&self.keys.value(agent, var)).await?;
        Ok(answers.into_iter().find_map(|msg| match msg {
            ObserveMsg::Values { agent: a, values } if a == agent => Some(values),
            _ => None,
        }))
    }

    /// The constraints alive in the system, sorted by id: each one's requester, target,
    /// goal and state (the edges of the constraint graph).
    pub async fn graph(&self) -> Result<Vec<LiveConstraint>, ObserveError> {
        let mut out = Vec::new();
        for msg in self.query(&self.keys.graph("*")).await? {
            if let ObserveMsg::Graph { constraints } = msg {
                out.extend(constraints);
            }
        }
        out.sort_by_key(|c| c.id);
        Ok(out)
    }

    /// Every decision record of every process of the system from now on, as it is
    /// recorded (the records of one process in order).
    pub async fn records(&self) -> Result<Records, ObserveError> {
        let (tx, rx) = mpsc::unbounded_channel();
        let limit = self.limit;
        let subscriber = self
            .session
            .declare_subscriber(self.keys.records("*"))
            .callback(move |sample: Sample| {
                if let Some(ObserveMsg::Records(records)) = decode(&sample, limit) {
                    for record in records {
                        let _ = tx.send(record);
                    }
                }
            })
            .await
            .map_err(zenoh_error)?;
        Ok(Records {
            rx,
            _subscriber: subscriber,
        })
    }

    /// Posts `goal` as a make or an ensure, as the system's mission would: returns once
    /// the system has sent it to its target (or refused it).
    pub async fn constrain(
        &self,
        kind: ConstraintKind,
        goal: impl Into<Expr>,
    ) -> Result<PostedConstraint, ObserveError> {
        let goal = goal.into();
        let target = goal
            .target(MISSION)
            .ok_or_else(|| ObserveError::NoTarget(goal.to_string()))?;
        let corr = self.next_corr.fetch_add(1, Ordering::Relaxed);
        let (tx, mut rx) = mpsc::unbounded_channel();
        routed(&self.routes).insert(corr, tx.clone());
        let unroute = Unroute {
            routes: self.routes.clone(),
            corr,
        };
        let gone = tx;
        let target_alive = self
            .session
            .liveliness()
            .declare_subscriber(wire::agent_alive_key(&self.system, &target))
            .callback(move |sample: Sample| {
                if sample.kind() == SampleKind::Delete {
                    let _ = gone.send(Routed::TargetGone);
                }
            })
            .await
            .map_err(zenoh_error)?;
        let constrain_key = self.keys.constrain(&target);
        let msg = ObserveMsg::Constrain {
            client: self.id.clone(),
            corr,
            kind,
            goal,
        };
        self.put(&constrain_key, msg)?;
        let first = tokio::time::timeout(Self::PATIENCE, rx.recv()).await;
        let no_answer = || ObserveError::NoAnswer {
            what: format!("a constraint on `{target}`"),
            waited: Self::PATIENCE,
        };
        match first {
            Ok(Some(Routed::Msg(ObserveMsg::Accepted { id, .. }))) => Ok(PostedConstraint {
                id,
                corr,
                rx,
                session: self.session.clone(),
                client: self.id.clone(),
                constrain_key,
                limit: self.limit,
                done: false,
                _unroute: unroute,
                _target_alive: target_alive,
            }),
            Ok(Some(Routed::Msg(ObserveMsg::Refused {
                reason, failure, ..
            }))) => Err(ObserveError::Refused { reason, failure }),
            _ => Err(no_answer()),
        }
    }

    fn put(&self, key: &str, msg: ObserveMsg) -> Result<(), ObserveError> {
        put(&self.session, &self.id, self.limit, key, msg)
    }
}

fn put(
    session: &Session,
    id: &str,
    limit: usize,
    key: &str,
    msg: ObserveMsg,
) -> Result<(), ObserveError> {
    let envelope = Envelope {
        v: WIRE_VERSION,
        from: id.to_string(),
        msg,
    };
    let bytes = wire::encode(&envelope, limit)
        .map_err(|e| TransportError::Zenoh(format!("cannot send: {e}")))?;
    session.put(key, bytes).wait().map_err(zenoh_error)?;
    Ok(())
}

/// The message in `sample`, or `None` (refused and logged).
fn decode(sample: &Sample, limit: usize) -> Option<ObserveMsg> {
    match wire::decode::<ObserveMsg>(&sample.payload().to_bytes(), limit) {
        Ok(envelope) => Some(envelope.msg),
        Err(refusal) => {
            let key = sample.key_expr().as_str();
            tracing::warn!(target: "roar::transport", key, %refusal, "message refused");
            None
        }
    }
}

/// Forgets the route of a constraint's answers when the constraint goes.
struct Unroute {
    routes: Routes,
    corr: u64,
}

impl Drop for Unroute {
    fn drop(&mut self) {
        routed(&self.routes).remove(&self.corr);
    }
}

/// The decision records of a system, as they are recorded.
pub struct Records {
    rx: mpsc::UnboundedReceiver<Record>,
    _subscriber: Subscriber<()>,
}

impl Records {
    /// The next record (`None` once the client is closed).
    pub async fn next(&mut self) -> Option<Record> {
        self.rx.recv().await
    }
}

/// A constraint this client posted; released when dropped.
pub struct PostedConstraint {
    id: ConstraintId,
    corr: u64,
    rx: mpsc::UnboundedReceiver<Routed>,
    session: Session,
    client: String,
    constrain_key: String,
    limit: usize,
    /// It ended (succeeded, failed, released): nothing to release.
    done: bool,
    _unroute: Unroute,
    _target_alive: Subscriber<()>,
}

/// What became of a posted constraint, in order.
#[derive(Clone, Debug, PartialEq)]
pub enum Posted {
    /// What its target told.
    Update(Update),
    /// Its target went away (its agent stopped, or its process).
    TargetGone,
    /// It was released.
    Released,
}

impl PostedConstraint {
    /// Its id in the system (in the system's records).
    pub fn id(&self) -> ConstraintId {
        self.id
    }

    /// The next thing that became of it; `None` after it ended (succeeded, failed,
    /// released, its target gone).
    pub async fn next(&mut self) -> Option<Posted> {
        if self.done {
            return None;
        }
        let posted = match self.rx.recv().await? {
            Routed::Msg(ObserveMsg::Update { update, .. }) => Posted::Update(update),
            Routed::Msg(ObserveMsg::Released { .. }) => Posted::Released,
            Routed::Msg(_) => return None,
            Routed::TargetGone => Posted::TargetGone,
        };
        self.done = matches!(
            posted,
            Posted::Update(Update::Succeeded | Update::Failed(_))
                | Posted::Released
                | Posted::TargetGone
        );
        Some(posted)
    }

    /// Releases it and waits (at most [`Observer::PATIENCE`]) until the system has torn
    /// down what served it; false if the system did not say so in time.
    pub async fn release(mut self) -> bool {
        if self.done {
            return true;
        }
        self.send_release();
        let released = async {
            loop {
                match self.rx.recv().await {
                    Some(Routed::Msg(ObserveMsg::Released { .. })) | None => return,
                    Some(Routed::TargetGone) => return,
                    Some(_) => {}
                }
            }
        };
        let done = tokio::time::timeout(Observer::PATIENCE, released)
            .await
            .is_ok();
        self.done = true;
        done
    }

    fn send_release(&self) {
        let msg = ObserveMsg::Release {
            client: self.client.clone(),
            corr: self.corr,
        };
        let sent = put(
            &self.session,
            &self.client,
            self.limit,
            &self.constrain_key,
            msg,
        );
        if let Err(e) = sent {
            tracing::warn!(target: "roar::transport", error = %e, "release not sent");
        }
    }
}

impl Drop for PostedConstraint {
    fn drop(&mut self) {
        if !self.done {
            self.send_release();
        }
    }
}
