//! Fault injection at given simulated times.
//!
//! A [`FaultSchedule`] is data (serialisable, validated on construction) so a mission
//! scenario can declare its faults up front and a trace can record them. Each fault is
//! active on `[at, at + duration)`, or from `at` on when it has no duration. The
//! simulator consults the schedule where the real failure would arise: the stereo
//! bench sees the glare, the laser reports itself down, `3DPath` finds no path. A
//! killed agent is only a flag: the mission layer reads it and stops that agent. The
//! action faults (an error, a panic, a hang) are flags too: the simulated hardware does
//! not know the agents, so the mission's fault-injecting action layer
//! (`crate::mission::injected`) applies them to the first call of the agent's actions
//! running at or after their time, once. The message faults (a link's messages
//! delayed, or delivered twice) are flags as well: the mission spawns the agent they
//! name behind the runtime's message-fault forwarder (`crate::mission::messages`).

use serde::{Deserialize, Serialize};
use std::fmt;

/// Glare of an over-exposure that no exposure setting can compensate.
pub const BLINDING_GLARE: f64 = 100.0;

/// What goes wrong.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FaultKind {
    /// The scene is `glare` times brighter than normal. With the bench's exposure range
    /// (see [`crate::sim::sensors::USABLE_LEVELS`]) a glare up to 4 can be compensated
    /// by lowering the exposure; [`BLINDING_GLARE`] cannot.
    StereoOverExposed { glare: f64 },
    /// The laser scanner produces nothing.
    LaserDown,
    /// `3DPath` finds no path whatever the DTM.
    PathNotFound,
    /// The named agent is killed.
    AgentKilled { agent: String },
    /// An action of `agent` fails with `error`, one of the agent's spec errors (its
    /// name in the spec, without the agent: `Overexposed`).
    ActionError { agent: String, error: String },
    /// An action of `agent` panics.
    ActionPanic { agent: String },
    /// An action of `agent` hangs: it never returns, until its recipe cancels it.
    ActionHang { agent: String },
    /// Every message `agent` receives while the fault is active is held `delay`
    /// seconds first, in order (a latency spike on its link).
    MessagesDelayed { agent: String, delay: f64 },
    /// Every message `agent` receives while the fault is active that means the same
    /// twice (a value, an update, a pause, a resume) is delivered twice (a
    /// retransmission).
    MessagesDuplicated { agent: String },
}

impl FaultKind {
    /// The agent whose actions the fault hits, for the action faults.
    pub fn action_agent(&self) -> Option<&str> {
        match self {
            FaultKind::ActionError { agent, .. }
            | FaultKind::ActionPanic { agent }
            | FaultKind::ActionHang { agent } => Some(agent),
            _ => None,
        }
    }

    /// The agent whose incoming messages the fault hits, for the message faults.
    pub fn message_agent(&self) -> Option<&str> {
        match self {
            FaultKind::MessagesDelayed { agent, .. } | FaultKind::MessagesDuplicated { agent } => {
                Some(agent)
            }
            _ => None,
        }
    }
}

/// One fault and when it is active.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fault {
    /// Simulated time it starts, s.
    pub at: f64,
    /// How long it lasts, s; `None` for the rest of the mission.
    pub duration: Option<f64>,
    pub kind: FaultKind,
}

impl Fault {
    /// A blinding over-exposure of the stereo bench.
    pub fn stereo_over_exposed(at: f64, duration: Option<f64>) -> Self {
        Self {
            at,
            duration,
            kind: FaultKind::StereoOverExposed {
                glare: BLINDING_GLARE,
            },
        }
    }

    pub fn laser_down(at: f64, duration: Option<f64>) -> Self {
        Self {
            at,
            duration,
            kind: FaultKind::LaserDown,
        }
    }

    pub fn path_not_found(at: f64, duration: Option<f64>) -> Self {
        Self {
            at,
            duration,
            kind: FaultKind::PathNotFound,
        }
    }

    pub fn agent_killed(at: f64, agent: impl Into<String>) -> Self {
        Self {
            at,
            duration: None,
            kind: FaultKind::AgentKilled {
                agent: agent.into(),
            },
        }
    }

    pub fn is_active(&self, time: f64) -> bool {
        time >= self.at && self.duration.is_none_or(|d| time < self.at + d)
    }

    fn validate(&self) -> Result<(), FaultError> {
        let bad = |reason| {
            Err(FaultError {
                fault: self.clone(),
                reason,
            })
        };
        if !(self.at.is_finite() && self.at >= 0.0) {
            return bad("the start time must be a finite, non-negative number of seconds");
        }
        if self.duration.is_some_and(|d| !(d.is_finite() && d > 0.0)) {
            return bad("the duration must be a finite, positive number of seconds");
        }
        match &self.kind {
            FaultKind::StereoOverExposed { glare } if !(glare.is_finite() && *glare > 0.0) => {
                bad("the glare must be a finite, positive factor")
            }
            FaultKind::AgentKilled { agent }
            | FaultKind::ActionError { agent, .. }
            | FaultKind::ActionPanic { agent }
            | FaultKind::ActionHang { agent }
            | FaultKind::MessagesDelayed { agent, .. }
            | FaultKind::MessagesDuplicated { agent }
                if agent.trim().is_empty() =>
            {
                bad("the agent name is empty")
            }
            FaultKind::MessagesDelayed { delay, .. } if !(delay.is_finite() && *delay > 0.0) => {
                bad("the delay must be a finite, positive number of seconds")
            }
            FaultKind::ActionError { error, .. } if error.trim().is_empty() => {
                bad("the error name is empty")
            }
            FaultKind::ActionError { .. }
            | FaultKind::ActionPanic { .. }
            | FaultKind::ActionHang { .. }
                if self.duration.is_some() =>
            {
                bad("an action fault hits one call: it has no duration")
            }
            _ => Ok(()),
        }
    }
}

/// A fault that cannot be scheduled, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct FaultError {
    pub fault: Fault,
    pub reason: &'static str,
}

impl fmt::Display for FaultError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "invalid fault {:?} at t={}: {}",
            self.fault.kind, self.fault.at, self.reason
        )
    }
}

impl std::error::Error for FaultError {}

/// A fault starting or ending, as reported by [`crate::sim::Simulator::step`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "transition", rename_all = "snake_case")]
pub enum FaultTransition {
    Started { fault: Fault },
    Ended { fault: Fault },
}

/// The faults of a mission, sorted by start time.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<Fault>", into = "Vec<Fault>")]
pub struct FaultSchedule {
    faults: Vec<Fault>,
}

impl TryFrom<Vec<Fault>> for FaultSchedule {
    type Error = FaultError;

    fn try_from(faults: Vec<Fault>) -> Result<Self, FaultError> {
        Self::new(faults)
    }
}

impl From<FaultSchedule> for Vec<Fault> {
    fn from(schedule: FaultSchedule) -> Self {
        schedule.faults
    }
}

impl FaultSchedule {
    pub fn new(faults: Vec<Fault>) -> Result<Self, FaultError> {
        let mut schedule = Self::default();
        for fault in faults {
            schedule.push(fault)?;
        }
        Ok(schedule)
    }

    /// Adds a fault, keeping the schedule sorted by start time (stable for equal times).
    pub fn push(&mut self, fault: Fault) -> Result<(), FaultError> {
        fault.validate()?;
        let at = self.faults.partition_point(|f| f.at <= fault.at);
        self.faults.insert(at, fault);
        Ok(())
    }

    pub fn faults(&self) -> &[Fault] {
        &self.faults
    }

    pub fn active(&self, time: f64) -> impl Iterator<Item = &Fault> {
        self.faults.iter().filter(move |f| f.is_active(time))
    }

    /// The scene's glare at `time`: 1 in normal light, the strongest active glare
    /// otherwise.
    pub fn glare(&self, time: f64) -> f64 {
        self.active(time)
            .filter_map(|f| match f.kind {
                FaultKind::StereoOverExposed { glare } => Some(glare),
                _ => None,
            })
            .fold(1.0, f64::max)
    }

    pub fn laser_down(&self, time: f64) -> bool {
        self.active(time).any(|f| f.kind == FaultKind::LaserDown)
    }

    pub fn path_not_found(&self, time: f64) -> bool {
        self.active(time).any(|f| f.kind == FaultKind::PathNotFound)
    }

    pub fn is_agent_killed(&self, agent: &str, time: f64) -> bool {
        self.active(time)
            .any(|f| matches!(&f.kind, FaultKind::AgentKilled { agent: a } if a == agent))
    }

    /// The agents killed at `time`, sorted, without duplicates.
    pub fn killed_agents(&self, time: f64) -> Vec<&str> {
        let mut agents: Vec<&str> = self
            .active(time)
            .filter_map(|f| match &f.kind {
                FaultKind::AgentKilled { agent } => Some(agent.as_str()),
                _ => None,
            })
            .collect();
        agents.sort_unstable();
        agents.dedup();
        agents
    }

    /// The faults that start or end between `from` (exclusive) and `to` (inclusive),
    /// in schedule order, starts before ends.
    pub fn transitions(&self, from: f64, to: f64) -> Vec<FaultTransition> {
        let mut out: Vec<FaultTransition> = self
            .faults
            .iter()
            .filter(|f| f.at > from && f.at <= to)
            .map(|f| FaultTransition::Started { fault: f.clone() })
            .collect();
        out.extend(
            self.faults
                .iter()
                .filter(|f| {
                    f.duration
                        .is_some_and(|d| f.at + d > from && f.at + d <= to)
                })
                .map(|f| FaultTransition::Ended { fault: f.clone() }),
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_are_active_on_their_window_only() {
        let s = FaultSchedule::new(vec![
            Fault::laser_down(10.0, Some(5.0)),
            Fault::stereo_over_exposed(2.0, None),
            Fault::agent_killed(3.0, "3DPath"),
        ])
        .expect("valid");
        assert_eq!(s.faults()[0].at, 2.0, "sorted by start");
        assert!(
            !s.laser_down(9.9) && s.laser_down(10.0) && s.laser_down(14.9) && !s.laser_down(15.0)
        );
        assert_eq!(s.glare(1.0), 1.0);
        assert_eq!(s.glare(1000.0), BLINDING_GLARE);
        assert!(!s.is_agent_killed("3DPath", 2.9) && s.is_agent_killed("3DPath", 3.0));
        assert_eq!(s.killed_agents(5.0), vec!["3DPath"]);
        assert!(!s.path_not_found(12.0));
    }

    #[test]
    fn invalid_faults_are_rejected_not_scheduled() {
        assert!(FaultSchedule::new(vec![Fault::laser_down(f64::NAN, None)]).is_err());
        assert!(FaultSchedule::new(vec![Fault::laser_down(1.0, Some(-1.0))]).is_err());
        assert!(FaultSchedule::new(vec![Fault::agent_killed(1.0, " ")]).is_err());
        let hang = |duration| Fault {
            at: 1.0,
            duration,
            kind: FaultKind::ActionHang {
                agent: "stereo".into(),
            },
        };
        assert!(FaultSchedule::new(vec![hang(None)]).is_ok());
        assert!(FaultSchedule::new(vec![hang(Some(2.0))]).is_err());
        let error = FaultKind::ActionError {
            agent: "stereo".into(),
            error: String::new(),
        };
        assert!(
            FaultSchedule::new(vec![Fault {
                at: 1.0,
                duration: None,
                kind: error
            }])
            .is_err()
        );
        let delayed = |delay| Fault {
            at: 1.0,
            duration: Some(2.0),
            kind: FaultKind::MessagesDelayed {
                agent: "pos".into(),
                delay,
            },
        };
        assert!(FaultSchedule::new(vec![delayed(0.2)]).is_ok());
        assert!(FaultSchedule::new(vec![delayed(0.0)]).is_err());
        assert!(FaultSchedule::new(vec![delayed(f64::INFINITY)]).is_err());
        let bad_json = r#"[{"at": 1.0, "duration": 0.0, "kind": {"kind": "path_not_found"}}]"#;
        assert!(serde_json::from_str::<FaultSchedule>(bad_json).is_err());
    }

    #[test]
    fn schedules_round_trip_through_json() {
        let s = FaultSchedule::new(vec![Fault::path_not_found(4.0, Some(2.0))]).expect("valid");
        let json = serde_json::to_string(&s).expect("serialisable");
        assert_eq!(
            serde_json::from_str::<FaultSchedule>(&json).expect("valid"),
            s
        );
    }

    #[test]
    fn transitions_report_each_start_and_end_once() {
        let s = FaultSchedule::new(vec![
            Fault::laser_down(1.0, Some(0.5)),
            Fault::path_not_found(1.05, Some(0.01)),
        ])
        .expect("valid");
        let mut log = Vec::new();
        let mut t = 0.0;
        for _ in 0..30 {
            log.extend(s.transitions(t, t + 0.1));
            t += 0.1;
        }
        let starts = log
            .iter()
            .filter(|e| matches!(e, FaultTransition::Started { .. }))
            .count();
        let ends = log
            .iter()
            .filter(|e| matches!(e, FaultTransition::Ended { .. }))
            .count();
        assert_eq!((starts, ends), (2, 2), "{log:?}");
    }
}
