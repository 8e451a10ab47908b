//! Faults of the in-process transport, for simulations and fault campaigns: the
//! messages an agent receives delayed, or some of them twice.
//!
//! Why it is shaped so. In one process an agent's messages are a channel, which never
//! loses, delays or repeats one; a network may do the last two (a latency spike, a
//! retransmission). So that a campaign can try the agents against that without
//! Zenoh, [`crate::System::spawn_with_message_faults`] puts a forwarder between an
//! agent's channel and its loop, inside the agent's own task (it lives and dies with
//! the agent, and owns nothing else). The forwarder asks a [`MessageFaults`] what to do
//! with each message: the randomness (seeded, on virtual time) is the caller's, the
//! runtime draws none. Delays keep the order (one forwarder, one queue): a network
//! slows a stream, it does not reorder TCP. Only the messages that mean the same when
//! they come twice can be duplicated (a variable's value, a constraint's update, a
//! pause, a resume, a release nobody waits for); the others carry a reply channel,
//! which a network would never duplicate either.

use std::time::Duration;

use tokio::sync::mpsc;

use crate::mailbox::Msg;

/// What happens to one message.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MessageFault {
    /// Held this long before it (and whatever follows it) is delivered.
    pub delay: Duration,
    /// Delivered twice, if it is a message that can be (module docs).
    pub duplicate: bool,
}

/// Decides the fault of each message an agent receives, in order.
pub trait MessageFaults: Send + 'static {
    /// The fault of the next message to `agent`; `kind` names the message
    /// (`constrain`, `update`, `var_changed`, …).
    fn next(&mut self, agent: &str, kind: &'static str) -> MessageFault;
}

impl Msg {
    /// The message's name, for [`MessageFaults::next`].
    fn kind(&self) -> &'static str {
        match self {
            Msg::Constrain(_) => "constrain",
            Msg::Probe(_) => "probe",
            Msg::Release { .. } => "release",
            Msg::Pause { .. } => "pause",
            Msg::Resume { .. } => "resume",
            Msg::Update { .. } => "update",
            Msg::Subscribe { .. } => "subscribe",
            Msg::VarChanged { .. } => "var_changed",
            Msg::Negotiate { .. } => "negotiate",
            Msg::Live { .. } => "live",
            Msg::Read { .. } => "read",
        }
    }

    /// A copy of the message, when it means the same twice.
    fn duplicate(&self) -> Option<Msg> {
        Some(match self {
            Msg::VarChanged { var, value } => Msg::VarChanged {
                var: var.clone(),
                value: value.clone(),
            },
            Msg::Update { id, update } => Msg::Update {
                id: *id,
                update: update.clone(),
            },
            Msg::Pause { id } => Msg::Pause { id: *id },
            Msg::Resume { id } => Msg::Resume { id: *id },
            Msg::Release { id, ack: None } => Msg::Release { id: *id, ack: None },
            _ => return None,
        })
    }
}

/// Moves `agent`'s messages from `from` to `to`, as `faults` says; ends when either
/// side closes. A message delayed by `d` is delivered `d` after it arrived, or right
/// after the message before it if that one is later (the order is kept): a latency,
/// as a network's, not one message per `d` (messages arriving meanwhile wait in the
/// queue, they are not held back one after the other).
pub(crate) async fn forward(
    agent: std::sync::Arc<str>,
    mut from: mpsc::UnboundedReceiver<Msg>,
    to: mpsc::UnboundedSender<Msg>,
    mut faults: Box<dyn MessageFaults>,
) {
    use tokio::time::Instant;
    // Due time, the message, its copy when it is delivered twice.
    let mut queue: std::collections::VecDeque<(Instant, Msg, Option<Msg>)> =
        std::collections::VecDeque::new();
    let deliver = |msg: Msg, copy: Option<Msg>| {
        to.send(msg).is_ok() && copy.is_none_or(|c| to.send(c).is_ok())
    };
    loop {
        let next_due = queue.front().map(|(due, ..)| *due);
        tokio::select! {
            biased;
            () = tokio::time::sleep_until(next_due.unwrap_or_else(Instant::now)), if next_due.is_some() => {
                let now = Instant::now();
                while let Some((_, msg, copy)) = queue.pop_front_if(|(due, ..)| *due <= now) {
                    if !deliver(msg, copy) {
                        return;
                    }
                }
            }
            msg = from.recv() => {
                let Some(msg) = msg else { return };
                let fault = faults.next(&agent, msg.kind());
                let copy = fault.duplicate.then(|| msg.duplicate()).flatten();
                if fault.delay.is_zero() && queue.is_empty() {
                    if !deliver(msg, copy) {
                        return;
                    }
                    continue;
                }
                let due = queue
                    .back()
                    .map_or(Instant::now(), |(last, ..)| *last)
                    .max(Instant::now() + fault.delay);
                queue.push_back((due, msg, copy));
            }
        }
    }
}
