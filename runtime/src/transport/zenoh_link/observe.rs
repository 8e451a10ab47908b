//! What a connected system shows its clients (the serving half of
//! `transport::observe`): its agents' descriptions, its decision records as they are
//! recorded, its current values and constraint graph on query, and, when the system
//! allows it, constraints posted by clients.
//!
//! Why it is shaped so:
//!
//! - **Each process answers for its own agents.** The queryables reply for the local
//!   agents only, so a client's query to every process of a system (`QueryTarget::All`)
//!   gathers the whole system without any process knowing the others' models.
//! - **A client's constraint is the mission's.** It is sent with the same function as
//!   [`crate::System::constrain`] (`crate::mission`): checked by the schema, recorded
//!   under `mission`, answered by its target as any mission request. Its updates go
//!   back to the client's key in order, from the one task that follows it.
//! - **Nothing outlives its client.** Each constraint is released when the client asks,
//!   when the client's liveliness token goes away (it exited, crashed, or lost its
//!   session), or when the client's token is not there when the constraint arrives.
//! - **Refused unless allowed** ([`ZenohConfig::allow_client_constraints`]): a system
//!   that did not ask to be commanded only shows itself.
//!
//! [`ZenohConfig::allow_client_constraints`]: super::super::ZenohConfig

use std::sync::Arc;
use std::time::Duration;

use tokio::sync::oneshot;
use zenoh::Wait;
use zenoh::key_expr::KeyExpr;
use zenoh::query::Query;
use zenoh::sample::{Sample, SampleKind};

use super::super::config::TransportError;
use super::super::wire::{self, Envelope, ObserveMsg, Refusal, WIRE_VERSION};
use super::{Node, zenoh_error};
use crate::constraint::ConstraintKind;
use crate::expr::Expr;
use crate::mailbox::{MISSION, Msg, Update, ask};
use crate::mission::{self, MissionConstraint};
use crate::value::Value;

/// Records per message: a burst of decisions travels in a few messages, each far
/// below the size limit.
const RECORDS_PER_MESSAGE: usize = 64;

/// How long a constraint waits to see its client's liveliness token before it takes
/// the client as gone.
const CLIENT_PATIENCE: Duration = Duration::from_secs(5);

impl Node {
    /// Encodes and puts `msg` on `key`, counted; false (logged) when it could not be
    /// sent.
    fn put_observed(&self, key: &str, msg: ObserveMsg) -> bool {
        match wire::encode(&self.observe_envelope(msg), self.limit) {
            Ok(bytes) => match self.session.put(key, bytes).wait() {
                Ok(()) => {
                    self.counters.sent();
                    true
                }
                Err(e) => {
                    tracing::warn!(target: "roar::transport", key, error = %e, "not published");
                    false
                }
            },
            Err(e) => {
                tracing::warn!(target: "roar::transport", key, error = %e, "not published");
                false
            }
        }
    }

    fn observe_envelope(&self, msg: ObserveMsg) -> Envelope<ObserveMsg> {
        Envelope {
            v: WIRE_VERSION,
            from: self.id.clone(),
            msg,
        }
    }

    /// Replies `msg` to `query` on `key`.
    fn reply(&self, query: &Query, key: &str, msg: ObserveMsg) {
        match wire::encode(&self.observe_envelope(msg), self.limit) {
            Ok(bytes) => match query.reply(key, bytes).wait() {
                Ok(()) => self.counters.sent(),
                Err(e) => tracing::warn!(target: "roar::transport", key, error = %e, "no reply"),
            },
            Err(e) => tracing::warn!(target: "roar::transport", key, error = %e, "no reply"),
        }
    }

    /// Puts the description of local agent `agent` on its key (a client following the
    /// system sees the agent appear).
    pub(super) fn publish_description(&self, agent: &str) {
        let Some(description) = self.directory.upgrade().and_then(|d| d.description(agent)) else {
            return;
        };
        let key = self.observe.agent(agent);
        self.put_observed(&key, ObserveMsg::Description((*description).clone()));
    }

    /// Declares what the system shows its clients, and starts publishing its records.
    pub(super) async fn declare_observed(self: &Arc<Self>) -> Result<(), TransportError> {
        let mut declared: Vec<Box<dyn Send + Sync>> = Vec::new();
        let me = self.clone();
        let descriptions = self
            .session
            .declare_queryable(self.observe.agent("*"))
            .callback(move |query: Query| me.on_description_query(&query))
            .await
            .map_err(zenoh_error)?;
        declared.push(Box::new(descriptions));
        let me = self.clone();
        let values = self
            .session
            .declare_queryable(format!("{}/**", self.observe.value("*", None)))
            .callback(move |query: Query| me.on_value_query(query))
            .await
            .map_err(zenoh_error)?;
        declared.push(Box::new(values));
        // Also as `value/<agent>`: `**` does not match zero chunks after `*`.
        let me = self.clone();
        let agent_values = self
            .session
            .declare_queryable(self.observe.value("*", None))
            .callback(move |query: Query| me.on_value_query(query))
            .await
            .map_err(zenoh_error)?;
        declared.push(Box::new(agent_values));
        let me = self.clone();
        let graph = self
            .session
            .declare_queryable(self.observe.graph(&self.id))
            .callback(move |query: Query| me.on_graph_query(query))
            .await
            .map_err(zenoh_error)?;
        declared.push(Box::new(graph));
        let me = self.clone();
        let constrain = self
            .session
            .declare_subscriber(self.observe.constrain("*"))
            .callback(move |sample: Sample| me.on_constrain_sample(&sample))
            .await
            .map_err(zenoh_error)?;
        declared.push(Box::new(constrain));
        let me = self.clone();
        let clients = self
            .session
            .liveliness()
            .declare_subscriber(self.observe.client_alive("*"))
            .callback(move |sample: Sample| {
                let prefix = me.observe.client_alive("");
                if sample.kind() == SampleKind::Delete
                    && let Some(client) = sample.key_expr().as_str().strip_prefix(&prefix)
                {
                    me.client_gone(client);
                }
            })
            .await
            .map_err(zenoh_error)?;
        declared.push(Box::new(clients));
        {
            let mut state = self.state();
            if state.closed {
                return Err(TransportError::Zenoh("closed while connecting".into()));
            }
            state.observing.extend(declared);
        }
        self.publish_records();
        Ok(())
    }

    /// Publishes every record from now on, in batches, as the recorder appends them.
    fn publish_records(self: &Arc<Self>) {
        let Some(directory) = self.directory.upgrade() else {
            return;
        };
        let recorder = directory.recorder.clone();
        drop(directory);
        let followed = recorder.follow();
        let node = self.clone();
        let key = self.observe.records(&self.id);
        let mut next = recorder.len();
        self.spawn(async move {
            loop {
                let batch = recorder.records_since(next);
                if let Some(last) = batch.last() {
                    next = last.seq + 1;
                }
                for chunk in batch.chunks(RECORDS_PER_MESSAGE) {
                    if !node.put_observed(&key, ObserveMsg::Records(chunk.to_vec())) {
                        // Too large together: each on its own (one too large is lost,
                        // and logged).
                        for record in chunk {
                            node.put_observed(&key, ObserveMsg::Records(vec![record.clone()]));
                        }
                    }
                }
                followed.notified().await;
            }
        });
    }

    fn on_description_query(&self, query: &Query) {
        let Some(directory) = self.directory.upgrade() else {
            return;
        };
        for description in directory.descriptions() {
            let key = self.observe.agent(&description.name);
            let wanted =
                KeyExpr::try_from(key.as_str()).is_ok_and(|k| query.key_expr().intersects(&k));
            if wanted {
                self.reply(query, &key, ObserveMsg::Description((*description).clone()));
            }
        }
    }

    /// `value/<agent>` or `value/<agent>/<var>` of a local agent: its public variables'
    /// values (a private or unknown variable has none).
    fn on_value_query(self: &Arc<Self>, query: Query) {
        let key = query.key_expr().as_str().to_string();
        let Some(path) = key.strip_prefix(&self.observe.value("", None)) else {
            return;
        };
        let (agent, var) = match path.split_once('/') {
            Some((agent, var)) => (agent.to_string(), Some(var.to_string())),
            None => (path.to_string(), None),
        };
        let Some(directory) = self.directory.upgrade() else {
            return;
        };
        let (Some(inbox), Some(description)) =
            (directory.local_inbox(&agent), directory.description(&agent))
        else {
            return;
        };
        drop(directory);
        let public: Vec<String> = (description.variables.iter())
            .filter(|v| v.kind != crate::description::VarKind::Private)
            .filter(|v| var.as_ref().is_none_or(|wanted| *wanted == v.name))
            .map(|v| v.name.clone())
            .collect();
        let node = self.clone();
        self.spawn(async move {
            let mut values: Vec<(String, Value)> = Vec::new();
            for name in public {
                let read = |reply| Msg::Read {
                    var: name.as_str().into(),
                    reply,
                };
                if let Some(Some(value)) = ask(&inbox, read, None).await {
                    values.push((name, value));
                }
            }
            node.reply(&query, &key, ObserveMsg::Values { agent, values });
        });
    }

    fn on_graph_query(self: &Arc<Self>, query: Query) {
        let Some(directory) = self.directory.upgrade() else {
            return;
        };
        let inboxes = directory.local_inboxes();
        drop(directory);
        let (node, key) = (self.clone(), self.observe.graph(&self.id));
        self.spawn(async move {
            let mut constraints = Vec::new();
            for inbox in inboxes {
                let live = ask(&inbox, |reply| Msg::Live { reply }, None).await;
                constraints.extend(live.unwrap_or_default());
            }
            constraints.sort_by_key(|c| c.id);
            node.reply(&query, &key, ObserveMsg::Graph { constraints });
        });
    }

    fn on_constrain_sample(self: &Arc<Self>, sample: &Sample) {
        let key = sample.key_expr().as_str();
        let Some(agent) = key.strip_prefix(&self.observe.constrain("")) else {
            return;
        };
        let local = self
            .directory
            .upgrade()
            .is_some_and(|d| d.local_inbox(agent).is_some());
        if !local {
            return;
        }
        let envelope = match wire::decode::<ObserveMsg>(&sample.payload().to_bytes(), self.limit) {
            Ok(envelope) => envelope,
            Err(refusal) => return self.counters.refused(key, &refusal),
        };
        match envelope.msg {
            ObserveMsg::Constrain {
                client,
                corr,
                kind,
                goal,
            } => {
                self.counters.received();
                self.client_constraint(agent, client, corr, kind, goal);
            }
            ObserveMsg::Release { client, corr } => {
                self.counters.received();
                let release = self.state().clients.remove(&(client, corr));
                if let Some(release) = release {
                    let _ = release.send(());
                }
            }
            _ => self.counters.refused(
                key,
                &Refusal::Malformed("not a client's constraint nor its release".into()),
            ),
        }
    }

    fn client_constraint(
        self: &Arc<Self>,
        agent: &str,
        client: String,
        corr: u64,
        kind: ConstraintKind,
        goal: Expr,
    ) {
        let reply_key = self.observe.client(&client);
        let refuse = |reason: String, failure| {
            let refused = ObserveMsg::Refused {
                corr,
                reason,
                failure,
            };
            self.put_observed(&reply_key, refused);
        };
        if !self.allow_clients {
            return refuse(
                format!(
                    "system `{}` takes no constraint from its clients (a system allows them \
                     with `ZenohConfig::allow_client_constraints`)",
                    self.system
                ),
                None,
            );
        }
        if goal.target(MISSION).as_deref() != Some(agent) {
            return refuse(format!("the goal `{goal}` is not `{agent}`'s"), None);
        }
        let Some(directory) = self.directory.upgrade() else {
            return;
        };
        let constraint = match mission::constrain(&directory, kind, goal) {
            Ok(constraint) => constraint,
            Err(failure) => return refuse(failure.to_string(), Some(failure)),
        };
        drop(directory);
        let id = constraint.id();
        let (release, released) = oneshot::channel();
        let previous = (self.state().clients).insert((client.clone(), corr), release);
        drop(previous);
        self.put_observed(&reply_key, ObserveMsg::Accepted { corr, id });
        let node = self.clone();
        let alive = self.observe.client_alive(&client);
        self.spawn(async move {
            node.follow_client_constraint(constraint, &alive, &reply_key, corr, released)
                .await;
            node.state().clients.remove(&(client, corr));
        });
    }

    /// Relays the updates of a client's constraint until it ends, or releases it when
    /// the client asks or is gone.
    async fn follow_client_constraint(
        &self,
        mut constraint: MissionConstraint,
        alive: &str,
        reply_key: &str,
        corr: u64,
        mut released: oneshot::Receiver<()>,
    ) {
        let client_here = self.session.liveliness().get(alive).await;
        let seen = match client_here {
            Ok(replies) => tokio::time::timeout(CLIENT_PATIENCE, replies.recv_async())
                .await
                .is_ok_and(|r| r.is_ok_and(|reply| reply.result().is_ok())),
            Err(_) => false,
        };
        if seen {
            loop {
                let update = tokio::select! {
                    update = constraint.next_update() => update,
                    _ = &mut released => break,
                };
                let update = update.unwrap_or_else(|| Update::Failed(constraint.down()));
                let done = matches!(update, Update::Succeeded | Update::Failed(_));
                self.put_observed(reply_key, ObserveMsg::Update { corr, update });
                if done {
                    return;
                }
            }
        }
        constraint.release().await;
        self.put_observed(reply_key, ObserveMsg::Released { corr });
    }

    /// Releases every constraint of `client`, which is gone.
    fn client_gone(&self, client: &str) {
        let gone: Vec<oneshot::Sender<()>> = {
            let mut state = self.state();
            let keys: Vec<(String, u64)> = (state.clients.keys())
                .filter(|(c, _)| c == client)
                .cloned()
                .collect();
            keys.iter()
                .filter_map(|k| state.clients.remove(k))
                .collect()
        };
        for release in gone {
            let _ = release.send(());
        }
    }
}
