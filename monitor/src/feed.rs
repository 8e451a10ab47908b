//! What the monitor is fed: a plain description of the system's agents, then the
//! runtime's own records as they are made.
//!
//! Shape. The monitor never sees a `System`: it sees a [`SystemDescription`] (the
//! agents, their variables with their types and first values, all plain serde data)
//! and batches of [`Record`]s, the recorder's events, on a channel. Whoever has them
//! feeds it: [`Feed::from_recorder`] follows an in-process [`Recorder`], and a remote
//! source (records received over a network) sends batches through a [`FeedSender`].
//! The feed ends when every sender is gone: the page then says the system is gone.

use std::time::Duration;

use roar_runtime::model::{AgentModel, VarKind};
use roar_runtime::record::{Record, Recorder};
use roar_runtime::value::Value;
use serde::{Deserialize, Serialize};
use tokio::sync::{mpsc, oneshot};

/// The system the monitor shows: its name and its agents.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SystemDescription {
    pub name: String,
    pub agents: Vec<AgentDescription>,
    /// Seconds of the system's own time per second of the records' clock (`at_us`): 1
    /// for a system on its natural clock, more for a simulation sped up on the real
    /// clock, so that the page shows the system's time.
    pub time_scale: f64,
}

/// One agent: its name and its variables.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentDescription {
    pub name: String,
    pub variables: Vec<VariableDescription>,
}

/// One variable of an agent, with its value when the description was made.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VariableDescription {
    pub name: String,
    /// `controllable`, `readable` or `private`.
    pub kind: String,
    /// The type of its values as the language names it (`bool`, `double`, `point`, ...).
    pub ty: String,
    /// Its value then, as the runtime prints values; later values come from the
    /// records (`Event::VariableSet`).
    pub value: Option<String>,
}

impl SystemDescription {
    /// The description of the agents built from `models`, their variables at their
    /// initial values.
    pub fn of_models(name: &str, models: &[AgentModel]) -> SystemDescription {
        SystemDescription {
            name: name.to_string(),
            agents: models.iter().map(AgentDescription::of_model).collect(),
            time_scale: 1.0,
        }
    }

    /// The same description with another [`SystemDescription::time_scale`].
    pub fn with_time_scale(mut self, time_scale: f64) -> SystemDescription {
        self.time_scale = time_scale;
        self
    }
}

impl AgentDescription {
    pub fn of_model(model: &AgentModel) -> AgentDescription {
        AgentDescription {
            name: model.name.to_string(),
            variables: model
                .variables
                .iter()
                .map(|v| VariableDescription {
                    name: v.name.to_string(),
                    kind: match v.kind {
                        VarKind::Controllable => "controllable",
                        VarKind::Readable => "readable",
                        VarKind::Private => "private",
                    }
                    .to_string(),
                    ty: type_name(&v.initial).to_string(),
                    value: Some(v.initial.to_string()),
                })
                .collect(),
        }
    }
}

/// The language's name of the type of `value`.
fn type_name(value: &Value) -> &str {
    match value {
        Value::Bool(_) => "bool",
        Value::Int(_) => "int",
        Value::Double(_) => "double",
        Value::Str(_) => "string",
        Value::Enum { ty, .. } | Value::Struct { ty, .. } => ty,
        Value::Opaque(o) => o.type_name(),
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
