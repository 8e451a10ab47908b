//! What the monitor is fed: a plain description of the system's agents, then the
//! runtime's own records as they are made.
//!
//! Shape. The monitor never sees a `System`: it sees a [`SystemDescription`] (the
//! runtime's own descriptions of the agents, plain serde data, and the values known)
//! and batches of [`Record`]s, the recorder's events, on a channel. Whoever has them
//! feeds it: [`Feed::from_recorder`] follows an in-process [`Recorder`], and a remote
//! source (records received over a network) sends batches through a [`FeedSender`].
//! The feed ends when every sender is gone: the page then says the system is gone.

use std::collections::BTreeMap;
use std::time::Duration;

use roar_runtime::description::AgentDescription;
use roar_runtime::model::AgentModel;
use roar_runtime::record::{Record, Recorder};
use roar_runtime::value::Value;
use serde::{Deserialize, Serialize};
use tokio::sync::{mpsc, oneshot};

/// The system the monitor shows: its name and its agents.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SystemDescription {
    pub name: String,
    /// Its agents as the runtime describes them ([`AgentModel::description`], what a
    /// connected system publishes of each): variables with their kinds, types and
    /// initial values, tasks, recipes.
    pub agents: Vec<AgentDescription>,
    /// Values known when the description was made, by agent then variable, for a
    /// monitor that attaches to a system already running; a variable without one shows
    /// its initial value until a record (`Event::VariableSet`) sets it.
    pub values: BTreeMap<String, BTreeMap<String, Value>>,
    /// Seconds of the system's own time per second of the records' clock (`at_us`): 1
    /// for a system on its natural clock, more for a simulation sped up on the real
    /// clock, so that the page shows the system's time.
    pub time_scale: f64,
}

impl SystemDescription {
    /// The description of the agents built from `models`, their variables at their
    /// initial values.
    pub fn of_models(name: &str, models: &[AgentModel]) -> SystemDescription {
        SystemDescription {
            name: name.to_string(),
            agents: models.iter().map(AgentModel::description).collect(),
            values: BTreeMap::new(),
            time_scale: 1.0,
        }
    }

    /// The same description with another [`SystemDescription::time_scale`].
    pub fn with_time_scale(mut self, time_scale: f64) -> SystemDescription {
        self.time_scale = time_scale;
        self
    }

    /// The value of `agent::var` the description knows, as the runtime prints values.
    pub(crate) fn value(&self, agent: &AgentDescription, var: &str) -> Option<String> {
        let known = self.values.get(&agent.name).and_then(|vs| vs.get(var));
        let initial = || {
            let v = agent.variables.iter().find(|v| v.name == var)?;
            v.initial.as_ref()
        };
        known.or_else(initial).map(Value::to_string)
    }
}

/// The monitor's input: a description, then batches of records until every sender is
/// gone.
pub struct Feed {
    pub(crate) description: SystemDescription,
    pub(crate) records: mpsc::UnboundedReceiver<Vec<Record>>,
}

/// Sends records to a [`Feed`]; the feed ends when the last sender is dropped.
#[derive(Clone)]
pub struct FeedSender {
    records: mpsc::UnboundedSender<Vec<Record>>,
}

/// The monitor that read the feed is gone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the monitor is gone")]
pub struct MonitorGone;

impl FeedSender {
    /// Sends the next records, in order (each record once: the monitor numbers nothing
    /// itself and trusts the records' order).
    pub fn send(&self, records: Vec<Record>) -> Result<(), MonitorGone> {
        self.records.send(records).map_err(|_| MonitorGone)
    }
}

/// How often [`Feed::from_recorder`] reads the recorder, on tokio's clock.
pub const RECORDER_POLL: Duration = Duration::from_millis(50);

/// Keeps a [`Feed::from_recorder`] going; dropping it (or [`RecorderFeed::end`]) sends
/// what is left and ends the feed: the system is gone.
pub struct RecorderFeed {
    stop: Option<oneshot::Sender<()>>,
}

impl RecorderFeed {
    /// Ends the feed, after the records made until now.
    pub fn end(mut self) {
        self.stop.take();
    }
}

impl Drop for RecorderFeed {
    fn drop(&mut self) {
        self.stop.take();
    }
}

impl Feed {
    /// A feed and the sender that feeds it.
    pub fn channel(description: SystemDescription) -> (FeedSender, Feed) {
        let (records, rx) = mpsc::unbounded_channel();
        (
            FeedSender { records },
            Feed {
                description,
                records: rx,
            },
        )
    }

    /// A feed that follows `recorder`: every [`RECORDER_POLL`] it sends the records
    /// made since the last read (the recorder keeps them all, so reading in batches
    /// loses none, and a monitor costs the agents nothing but a lock per poll). It runs
    /// on the current tokio runtime until the returned handle is dropped.
    pub fn from_recorder(
        description: SystemDescription,
        recorder: Recorder,
    ) -> (Feed, RecorderFeed) {
        let (sender, feed) = Feed::channel(description);
        let (stop, mut stopped) = oneshot::channel::<()>();
        tokio::spawn(async move {
            let mut next = 0;
            let mut poll = tokio::time::interval(RECORDER_POLL);
            poll.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            loop {
                let last = tokio::select! {
                    _ = poll.tick() => false,
                    _ = &mut stopped => true,
                };
                let records = recorder.records_since(next);
                if let Some(r) = records.last() {
                    next = r.seq + 1;
                }
                if (!records.is_empty() && sender.send(records).is_err()) || last {
                    break;
                }
            }
        });
        (feed, RecorderFeed { stop: Some(stop) })
    }
}
