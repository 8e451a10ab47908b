//! The message faults of a schedule, applied by the runtime's message-fault forwarder
//! (`roar_runtime::faults`) to the agents they name.
//!
//! Why it is shaped so. The runtime draws no randomness and knows no simulated time:
//! it asks a [`MessageFaults`] what to do with each message an agent receives. Here
//! that is the schedule's message faults of that agent, active or not at the
//! simulator's time when the message arrives, so a seeded mission delays and repeats
//! the same messages on every run. Only agents that a message fault names are spawned
//! behind the forwarder: a mission without message faults keeps the trace it always
//! had. What the faults did is counted in [`MessageFaultCounts`].

use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use roar_runtime::faults::{MessageFault, MessageFaults};
use serde::Serialize;

use crate::agents::Rover;
use crate::sim::{Fault, FaultKind};

/// How many messages the message faults hit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct MessageFaultCounts {
    pub delayed: usize,
    /// Asked to be duplicated (the runtime duplicates only those that mean the same
    /// twice).
    pub duplicated: usize,
}

impl std::ops::AddAssign for MessageFaultCounts {
    fn add_assign(&mut self, other: Self) {
        self.delayed += other.delayed;
        self.duplicated += other.duplicated;
    }
}

/// The [`MessageFaults`] of one agent: the schedule's message faults that name it.
pub struct ScheduledMessageFaults {
    rover: Rover,
    faults: Vec<Fault>,
    counts: Arc<Mutex<MessageFaultCounts>>,
}

impl ScheduledMessageFaults {
    /// The message faults of `agent` in `faults`, or `None` when it has none (it is
    /// then spawned without a forwarder). `counts` is shared by every agent's.
    pub fn of(
        agent: &str,
        faults: &[Fault],
        rover: &Rover,
        counts: &Arc<Mutex<MessageFaultCounts>>,
    ) -> Option<Self> {
        let faults: Vec<Fault> = faults
            .iter()
            .filter(|f| f.kind.message_agent() == Some(agent))
            .cloned()
            .collect();
        (!faults.is_empty()).then(|| ScheduledMessageFaults {
            rover: rover.clone(),
            faults,
            counts: counts.clone(),
        })
    }
}

impl MessageFaults for ScheduledMessageFaults {
    fn next(&mut self, _agent: &str, _kind: &'static str) -> MessageFault {
        let time = self.rover.lock().sim.time();
        let mut fault = MessageFault::default();
        for f in self.faults.iter().filter(|f| f.is_active(time)) {
            match f.kind {
                FaultKind::MessagesDelayed { delay, .. } => {
                    fault.delay = fault.delay.max(Duration::from_secs_f64(delay));
                }
                FaultKind::MessagesDuplicated { .. } => fault.duplicate = true,
                _ => {}
            }
        }
        let mut counts = self.counts.lock().unwrap_or_else(PoisonError::into_inner);
        counts.delayed += usize::from(!fault.delay.is_zero());
        counts.duplicated += usize::from(fault.duplicate);
        fault
    }
}
