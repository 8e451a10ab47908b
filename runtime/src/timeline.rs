//! The recording as a timeline people read (docs/DESIGN.md, §7): one line per
//! decision, in order, with the time on the runtime's clock and the agent that took
//! it: who asked what of whom, which plan and which recipe were chosen (and why the
//! other recipes were not), what changed, what failed (the failure tree, indented
//! under its line) and what was negotiated.
//!
//! Why a module of its own, beside the recorder rather than in it: it only reads
//! records, as a user's tool would, and the same text comes from a live recorder
//! ([`Recorder::timeline`]) or from a recording read back from JSON lines
//! ([`timeline`]). The text is a function of the records alone: on a paused clock it is
//! the same on every run, so a test can snapshot it; nothing here needs `RUST_LOG`.

use std::fmt::Write as _;

use crate::constraint::{ConstraintKind, LifeState};
use crate::record::{Event, Record, Recorder};

impl Recorder {
    /// Every record so far as a readable timeline (see [`timeline`]).
    pub fn timeline(&self) -> String {
        timeline(&self.records())
    }
}

/// `records` as a readable timeline, one line per record:
///
/// ```text
///   0.000 s  mission  #1 make `arm::holding == true`, asked of arm
///   0.000 s  arm      #1 pending
///   0.000 s  arm      #1 planned: grasp
/// ```
///
/// A failure's tree follows its line, indented.
pub fn timeline(records: &[Record]) -> String {
    let width = records.iter().map(|r| r.agent.len()).max().unwrap_or(0);
    let mut out = String::new();
    for r in records {
        let time = format!("{}.{:03} s", r.at_us / 1_000_000, (r.at_us / 1_000) % 1_000);
        let head = format!("{time:>10}  {:width$}  ", r.agent);
        let text = describe(&r.event);
        let mut lines = text.lines();
        let _ = writeln!(out, "{head}{}", lines.next().unwrap_or_default());
        for line in lines {
            let _ = writeln!(out, "{:indent$}{line}", "", indent = head.len() + 2);
        }
    }
    out
}

/// What one event says, on one line (a failure tree on the lines after it).
fn describe(event: &Event) -> String {
    match event {
        Event::ConstraintSent {
            id,
            kind,
            to,
            goal,
            recipe,
            serving,
            avoid,
        } => {
            let kind = match kind {
                ConstraintKind::Make => "make",
                ConstraintKind::Ensure => "ensure",
            };
            let mut text = format!("{id} {kind} `{goal}`, asked of {to}");
            if let Some(recipe) = recipe {
                let _ = write!(text, " by recipe {recipe}");
            }
            if let Some(serving) = serving {
                let _ = write!(text, " serving {serving}");
            }
            if !avoid.is_empty() {
                let _ = write!(text, ", avoiding {}", avoid.join(", "));
            }
            text
        }
        Event::Transition { id, state, failure } => {
            let state = state_text(*state);
            match failure {
                None => format!("{id} {state}"),
                Some(f) => format!("{id} {state}:\n{f}"),
            }
        }
        Event::Planned { id, steps } if steps.is_empty() => {
            format!("{id} planned: nothing to do")
        }
        Event::Planned { id, steps } => format!("{id} planned: {}", steps.join(", ")),
        Event::RecipeChosen {
            serving,
            task,
            recipe,
            rejected,
        } => {
            let mut text = format!("task {task} by recipe {recipe}");
            if let Some(serving) = serving {
                let _ = write!(text, " for {serving}");
            }
            for (other, why) in rejected {
                let _ = write!(text, "; not {other}: {why}");
            }
            text
        }
        Event::RecipeEnded {
            task,
            recipe,
            failure,
        } => match failure {
            None => format!("task {task} by recipe {recipe} ended"),
            Some(f) => format!("task {task} by recipe {recipe} failed:\n{f}"),
        },
        Event::NegotiationAsked {
            blocked,
            asked,
            serving,
        } => format!("asks {asked} to serve {serving} without what blocks {blocked}"),
        // Recorded by the agent asked.
        Event::NegotiationAnswered {
            blocked,
            serving,
            switched_to,
            ..
        } => match switched_to {
            Some(to) => format!("serves {serving} by {to} instead, to unblock {blocked}"),
            None => format!("cannot serve {serving} otherwise: {blocked} stays blocked"),
        },
        Event::VariableSet { var, value } => format!("{var} = {value}"),
        Event::AgentDown { agent } => format!("agent {agent} is down"),
    }
}

fn state_text(state: LifeState) -> &'static str {
    match state {
        LifeState::Pending => "pending",
        LifeState::Holding => "holding",
        LifeState::Paused => "paused",
        LifeState::TemporarilyFailed => "temporarily failed",
        LifeState::HoldingAgain => "holding again",
        LifeState::Succeeded => "succeeded",
        LifeState::Failed => "failed",
        LifeState::Released => "released",
    }
}
