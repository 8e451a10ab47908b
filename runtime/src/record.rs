//! Decision events, their JSON-lines recording, and the constraint graph rebuilt from
//! them (docs/DESIGN.md, §7).
//!
//! Every decision of the runtime goes through [`Recorder::record`], which both emits a
//! `tracing` event (target `roar`) and appends a [`Record`] in memory. The in-memory
//! log is what the tests assert on and what [`ConstraintGraph::at`] replays: the
//! graph at sequence number `n` is the set of constraints sent and not yet terminal
//! after the first `n` records. Timestamps come from tokio's clock, so they are
//! deterministic on a paused clock.
//!
//! Recording sits on the path of every constraint (three records per `make`), so the
//! log does not store [`Record`]s: it stores `Entry`s, where the two events of every
//! round trip (a constraint sent, a transition without failure) allocate nothing, and
//! a make answered at once is one entry for its three records. The
//! names are the agents' shared `Arc<str>`s and the goal is the very term that was
//! sent, formatted once, when the log is first read. [`Recorder::records`] turns
//! entries into the public records, which are what they were before.

use std::collections::BTreeMap;
use std::io::{self, Write};
use std::sync::{Arc, Mutex, OnceLock, PoisonError};

use serde::{Deserialize, Serialize};
use tokio::sync::Notify;
use tokio::time::Instant;

use crate::constraint::{ConstraintId, ConstraintKind, LifeState};
use crate::expr::Expr;
use crate::failure::Failure;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    /// `agent` (or the mission) sent a constraint; `serving` is what it was serving.
    ConstraintSent {
        id: ConstraintId,
        kind: ConstraintKind,
        to: String,
        goal: String,
        recipe: Option<String>,
        serving: Option<ConstraintId>,
        /// The agents the error context tells the receiver to avoid.
        avoid: Vec<String>,
    },
    /// The target moved the constraint to `state`.
    Transition {
        id: ConstraintId,
        state: LifeState,
        failure: Option<Failure>,
    },
    Planned {
        id: ConstraintId,
        steps: Vec<String>,
    },
    RecipeChosen {
        serving: Option<ConstraintId>,
        task: String,
        recipe: String,
        /// The recipes not chosen, and why.
        rejected: Vec<(String, String)>,
    },
    RecipeEnded {
        task: String,
        recipe: String,
        failure: Option<Failure>,
    },
    NegotiationAsked {
        blocked: ConstraintId,
        asked: String,
        serving: ConstraintId,
    },
    NegotiationAnswered {
        blocked: ConstraintId,
        asked: String,
        serving: ConstraintId,
        switched_to: Option<String>,
    },
    VariableSet {
        var: String,
        value: String,
    },
    AgentDown {
        agent: String,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    pub seq: u64,
    /// Microseconds since the system started, on tokio's clock.
    pub at_us: u64,
    pub agent: String,
    #[serde(flatten)]
    pub event: Event,
}

/// A constraint sent, as the agents record it: [`Event::ConstraintSent`] before its
/// names are copied and its goal formatted.
pub(crate) struct SentRecord {
    pub id: ConstraintId,
    pub kind: ConstraintKind,
    pub to: Arc<str>,
    pub goal: Arc<Expr>,
    pub recipe: Option<Arc<str>>,
    pub serving: Option<ConstraintId>,
    pub avoid: Vec<String>,
}

/// A constraint sent, its goal's text formatted on first read.
struct SentEntry {
    sent: SentRecord,
    goal_text: OnceLock<String>,
}

impl SentEntry {
    fn new(sent: SentRecord) -> SentEntry {
        SentEntry {
            sent,
            goal_text: OnceLock::new(),
        }
    }

    fn event(&self) -> Event {
        let sent = &self.sent;
        Event::ConstraintSent {
            id: sent.id,
            kind: sent.kind,
            to: sent.to.to_string(),
            goal: self.goal_text.get_or_init(|| sent.goal.to_string()).clone(),
            recipe: sent.recipe.as_deref().map(str::to_string),
            serving: sent.serving,
            avoid: sent.avoid.clone(),
        }
    }
}

/// What the log keeps of one or more records; [`Entry::events`] are the public events.
enum Entry {
    Sent(SentEntry),
    /// A make its target answered at once: sent (by the entry's agent), then pending
    /// and succeeded (by the target), three records in one entry.
    AnsweredAtOnce(SentEntry),
    /// A transition without failure.
    Transition {
        id: ConstraintId,
        state: LifeState,
    },
    Other(Box<Event>),
}

impl Entry {
    fn new(event: Event) -> Entry {
        match event {
            Event::Transition {
                id,
                state,
                failure: None,
            } => Entry::Transition { id, state },
            event => Entry::Other(Box::new(event)),
        }
    }

    /// How many records the entry stands for.
    fn len(&self) -> u64 {
        match self {
            Entry::AnsweredAtOnce(_) => 3,
            _ => 1,
        }
    }

    /// The public events, in order, each with the agent it is recorded under (`agent`
    /// is the entry's).
    fn events<'a>(
        &'a self,
        agent: &'a Arc<str>,
    ) -> impl Iterator<Item = (&'a Arc<str>, Event)> + 'a {
        let (first, answered) = match self {
            Entry::Sent(sent) => (sent.event(), None),
            Entry::AnsweredAtOnce(sent) => (sent.event(), Some(&sent.sent)),
            Entry::Transition { id, state } => (
                Event::Transition {
                    id: *id,
                    state: *state,
                    failure: None,
                },
                None,
            ),
            Entry::Other(event) => ((**event).clone(), None),
        };
        let answered = answered.into_iter().flat_map(|sent| {
            [LifeState::Pending, LifeState::Succeeded].map(|state| {
                let event = Event::Transition {
                    id: sent.id,
                    state,
                    failure: None,
                };
                (&sent.to, event)
            })
        });
        std::iter::once((agent, first)).chain(answered)
    }
}

struct Stored {
    /// The sequence number of the entry's first record.
    seq: u64,
    at_us: u64,
    agent: Arc<str>,
    entry: Entry,
}

impl Stored {
    fn records(&self) -> impl Iterator<Item = Record> + '_ {
        self.entry
            .events(&self.agent)
            .zip(self.seq..)
            .map(|((agent, event), seq)| Record {
                seq,
                at_us: self.at_us,
                agent: agent.to_string(),
                event,
            })
    }
}

/// The shared event log of a system.
#[derive(Clone)]
pub struct Recorder {
    inner: Arc<Mutex<Log>>,
    start: Instant,
    /// Told of every append once something follows the log as it grows (a connected
    /// system publishing its records, `Recorder::follow`); unset, an append pays one
    /// atomic load for it.
    followed: Arc<OnceLock<Arc<Notify>>>,
}

/// Entries in fixed-size chunks: appending never moves what is already recorded
/// (a growing `Vec` would copy the whole log on every reallocation).
#[derive(Default)]
struct Log {
    chunks: Vec<Vec<Stored>>,
    len: u64,
}

const CHUNK: usize = 4096;

impl Default for Recorder {
    fn default() -> Self {
        Recorder::new()
    }
}

impl Recorder {
    pub fn new() -> Self {
        Recorder {
            inner: Arc::default(),
            start: Instant::now(),
            followed: Arc::default(),
        }
    }

    pub fn record(&self, agent: &str, event: Event) {
        self.append(&agent.into(), Entry::new(event));
    }

    /// [`Recorder::record`] for the runtime's agents, whose names are already shared.
    pub(crate) fn record_as(&self, agent: &Arc<str>, event: Event) {
        self.append(agent, Entry::new(event));
    }

    /// Several events of one decision: one clock read and one lock for all.
    pub(crate) fn record_all_as<const N: usize>(&self, agent: &Arc<str>, events: [Event; N]) {
        self.append_all(events.map(|e| (agent, Entry::new(e))));
    }

    /// Records [`Event::ConstraintSent`] without formatting the goal now.
    pub(crate) fn record_sent(&self, agent: &Arc<str>, sent: SentRecord) {
        self.append_all([(agent, Entry::Sent(SentEntry::new(sent)))]);
    }

    /// A make of `from` that its target answered at once: sent, pending, succeeded.
    pub(crate) fn record_answered_at_once(&self, from: &Arc<str>, sent: SentRecord) {
        self.append_all([(from, Entry::AnsweredAtOnce(SentEntry::new(sent)))]);
    }

    fn append(&self, agent: &Arc<str>, entry: Entry) {
        self.append_all([(agent, entry)]);
    }

    /// One clock read and one lock for all the entries.
    fn append_all<const N: usize>(&self, entries: [(&Arc<str>, Entry); N]) {
        if tracing::enabled!(target: "roar", tracing::Level::INFO) {
            for (agent, entry) in &entries {
                for (agent, event) in entry.events(agent) {
                    tracing::info!(target: "roar", agent = &**agent, event = ?event);
                }
            }
        }
        let at_us = u64::try_from(self.start.elapsed().as_micros()).unwrap_or(u64::MAX);
        let mut log = self.inner.lock().unwrap_or_else(PoisonError::into_inner);
        for (agent, entry) in entries {
            let seq = log.len;
            log.len += entry.len();
            if log.chunks.last().is_none_or(|c| c.len() == CHUNK) {
                log.chunks.push(Vec::with_capacity(CHUNK));
            }
            if let Some(chunk) = log.chunks.last_mut() {
                chunk.push(Stored {
                    seq,
                    at_us,
                    agent: agent.clone(),
                    entry,
                });
            }
        }
        drop(log);
        if let Some(followed) = self.followed.get() {
            followed.notify_one();
        }
    }

    /// Notified after every append from now on (a permit is kept when nobody waits, so
    /// a follower that reads [`Recorder::records_since`] after each wake-up misses
    /// nothing). Every caller shares the one notifier.
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub(crate) fn follow(&self) -> Arc<Notify> {
        self.followed.get_or_init(Arc::default).clone()
    }

    /// Every record so far, in order.
    pub fn records(&self) -> Vec<Record> {
        let log = self.inner.lock().unwrap_or_else(PoisonError::into_inner);
        log.chunks
            .iter()
            .flatten()
            .flat_map(Stored::records)
            .collect()
    }

    /// How many records so far.
    /// The records numbered `seq` and after, in order: what a reader that follows the
    /// log (a live display) has not seen yet, without copying what it has.
    pub fn records_since(&self, seq: u64) -> Vec<Record> {
        let log = self.inner.lock().unwrap_or_else(PoisonError::into_inner);
        // Chunks are in order: skip those that end before `seq`.
        let first = log
            .chunks
            .partition_point(|c| c.last().is_some_and(|s| s.seq + s.entry.len() <= seq));
        log.chunks[first..]
            .iter()
            .flatten()
            .filter(|s| s.seq + s.entry.len() > seq)
            .flat_map(Stored::records)
            .filter(|r| r.seq >= seq)
            .collect()
    }

    pub fn len(&self) -> u64 {
        self.inner
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .len
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn write_json_lines(&self, out: &mut dyn Write) -> io::Result<()> {
        for r in self.records() {
            serde_json::to_writer(&mut *out, &r)?;
            out.write_all(b"\n")?;
        }
        Ok(())
    }

    /// Reads back what [`Recorder::write_json_lines`] wrote.
    pub fn read_json_lines(text: &str) -> Result<Vec<Record>, serde_json::Error> {
        text.lines()
            .filter(|l| !l.trim().is_empty())
            .map(serde_json::from_str)
            .collect()
    }

    /// The life-cycle transitions of constraint `id`, in order.
    pub fn states_of(&self, id: ConstraintId) -> Vec<LifeState> {
        self.records()
            .iter()
            .filter_map(|r| match &r.event {
                Event::Transition { id: i, state, .. } if *i == id => Some(*state),
                _ => None,
            })
            .collect()
    }

    /// The constraints sent with exactly this goal text, in order.
    pub fn sent_with_goal(&self, goal: &str) -> Vec<ConstraintId> {
        self.records()
            .iter()
            .filter_map(|r| match &r.event {
                Event::ConstraintSent { id, goal: g, .. } if g == goal => Some(*id),
                _ => None,
            })
            .collect()
    }

    /// `(agent, task, recipe)` of every recipe chosen, in order.
    pub fn recipes_chosen(&self) -> Vec<(String, String, String)> {
        self.records()
            .iter()
            .filter_map(|r| match &r.event {
                Event::RecipeChosen { task, recipe, .. } => {
                    Some((r.agent.clone(), task.clone(), recipe.clone()))
                }
                _ => None,
            })
            .collect()
    }
}

/// An edge of the constraint graph: `from` constrains `to`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Edge {
    pub id: ConstraintId,
    pub from: String,
    pub to: String,
    pub kind: ConstraintKind,
    pub goal: String,
    pub state: LifeState,
}

/// The constraints alive at one instant, rebuilt from a recording.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ConstraintGraph {
    pub edges: BTreeMap<ConstraintId, Edge>,
}

impl ConstraintGraph {
    /// The graph after the records with `seq < upto`.
    pub fn at(records: &[Record], upto: u64) -> ConstraintGraph {
        let mut graph = ConstraintGraph::default();
        for r in records.iter().take_while(|r| r.seq < upto) {
            graph.apply(r);
        }
        graph
    }

    /// The graph after one more record: what a reader following the log as it grows
    /// (a live display) does instead of replaying it.
    pub fn apply(&mut self, r: &Record) {
        match &r.event {
            Event::ConstraintSent {
                id, kind, to, goal, ..
            } => {
                self.edges.insert(
                    *id,
                    Edge {
                        id: *id,
                        from: r.agent.clone(),
                        to: to.clone(),
                        kind: *kind,
                        goal: goal.clone(),
                        state: LifeState::Pending,
                    },
                );
            }
            Event::Transition { id, state, .. } if state.is_live() => {
                if let Some(e) = self.edges.get_mut(id) {
                    e.state = *state;
                }
            }
            Event::Transition { id, .. } => {
                self.edges.remove(id);
            }
            _ => {}
        }
    }

    /// `(from, to)` pairs, sorted, for assertions.
    pub fn arrows(&self) -> Vec<(String, String)> {
        let mut out: Vec<_> = self
            .edges
            .values()
            .map(|e| (e.from.clone(), e.to.clone()))
            .collect();
        out.sort();
        out
    }

    /// Graphviz DOT, edges labelled by goal and state.
    pub fn to_dot(&self) -> String {
        let mut out = String::from("digraph constraints {\n");
        for e in self.edges.values() {
            let label = format!("{} {} ({:?})", e.id, e.goal, e.state).replace('"', "\\\"");
            out.push_str(&format!(
                "  \"{}\" -> \"{}\" [label=\"{}\"];\n",
                e.from, e.to, label
            ));
        }
        out.push_str("}\n");
        out
    }
}
