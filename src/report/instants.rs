//! The key instants of a run, found in the recorder's events: the constraint graph
//! before and after a fault was recovered (the paper's Figure 5) and before and after a
//! negotiation (Figure 6).
//!
//! Only the records are read, never the agents' internals, so a report can be redrawn
//! from a `--trace` file. "Before" is the graph just before the first disturbance (a
//! constraint failing or failing temporarily, a recipe ending in failure, an agent going
//! down) after the fault, or just after the blocked constraint was sent. "After" is the
//! first *settled* graph once the repair took effect (a constraint holding or holding
//! again after it): no ensure pending, none paused or failing. Makes are
//! allowed to be pending: the goal is.

use roar_runtime::record::{ConstraintGraph, Event, Record};
use roar_runtime::{ConstraintId, ConstraintKind, LifeState};

/// How long after a disturbance the system may take to settle, s (simulated).
pub const SETTLE_WINDOW: f64 = 8.0;
/// At most this many episodes of each figure are drawn.
pub const MAX_EPISODES_PER_FIGURE: usize = 2;

/// Which of the paper's figures an episode redraws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Figure {
    /// A failure and the recovery around it (Figure 5).
    Recovery,
    /// A conflict and the negotiation that resolved it (Figure 6).
    Negotiation,
}

impl Figure {
    pub fn number(self) -> u8 {
        match self {
            Figure::Recovery => 5,
            Figure::Negotiation => 6,
        }
    }
}

pub use roar_monitor::graph::GraphPanel;

/// A before/after pair.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    pub figure: Figure,
    pub before: GraphPanel,
    /// While the repair was under way, when constraints were seen failing temporarily
    /// or paused (the paper's Figure 4): the instant with the most of them.
    pub during: Option<GraphPanel>,
    pub after: GraphPanel,
}

impl Episode {
    /// The panels in time order.
    pub fn panels(&self) -> Vec<&GraphPanel> {
        let mut out = vec![&self.before];
        out.extend(&self.during);
        out.push(&self.after);
        out
    }
}

/// A fault's start as the report knows it: when, and what to call it.
#[derive(Clone, Debug, PartialEq)]
pub struct FaultStart {
    pub time: f64,
    pub label: String,
}

/// Seconds on the recorder's clock.
pub fn seconds(record: &Record) -> f64 {
    record.at_us as f64 / 1e6
}

/// The episodes of a run, Figure 5 ones first, each figure in time order.
pub fn episodes(records: &[Record], faults: &[FaultStart]) -> Vec<Episode> {
    let mut out: Vec<Episode> = faults
        .iter()
        .filter_map(|f| recovery_episode(records, f))
        .collect();
    out.dedup_by(|b, a| a.before.upto == b.before.upto);
    out.truncate(MAX_EPISODES_PER_FIGURE);
    let mut negotiations: Vec<Episode> = negotiation_episodes(records);
    negotiations.truncate(MAX_EPISODES_PER_FIGURE);
    out.extend(negotiations);
    out
}

fn is_disturbance(event: &Event) -> bool {
    match event {
        Event::Transition { state, .. } => {
            matches!(state, LifeState::TemporarilyFailed | LifeState::Failed)
        }
        Event::RecipeEnded { failure, .. } => failure.is_some(),
        Event::AgentDown { .. } => true,
        _ => false,
    }
}

/// A constraint holding (again) after a disturbance or a conflict: the system's repair
/// has taken effect, not merely been decided.
fn is_repair(event: &Event) -> bool {
    matches!(
        event,
        Event::Transition {
            state: LifeState::HoldingAgain | LifeState::Holding,
            ..
        }
    )
}

fn is_settled(graph: &ConstraintGraph) -> bool {
    graph.edges.values().all(|e| match e.state {
        LifeState::Pending => e.kind == ConstraintKind::Make,
        LifeState::Paused | LifeState::TemporarilyFailed => false,
        _ => true,
    })
}

fn panel(records: &[Record], upto: u64, caption: String, blocked: Vec<ConstraintId>) -> GraphPanel {
    let time = records
        .iter()
        .take_while(|r| r.seq < upto)
        .last()
        .map_or(0.0, seconds);
    GraphPanel {
        caption,
        time,
        upto,
        graph: ConstraintGraph::at(records, upto),
        blocked,
    }
}

/// The first settled graph after a repair that follows the record at index `from`,
/// within the window; the graph at the window's end when it never settles.
fn settled_after(records: &[Record], from: usize) -> Option<u64> {
    let start = records.get(from).map(seconds)?;
    let mut reacted = false;
    let mut last = None;
    for (i, r) in records.iter().enumerate().skip(from + 1) {
        if seconds(r) > start + SETTLE_WINDOW {
            break;
        }
        reacted |= is_repair(&r.event);
        let upto = r.seq + 1;
        last = Some(upto);
        // Settled only once every record of this instant is in: the next one is later.
        let instant_done = records.get(i + 1).is_none_or(|n| n.at_us > r.at_us);
        if reacted && instant_done && is_settled(&ConstraintGraph::at(records, upto)) {
            return Some(upto);
        }
    }
    last
}

fn recovery_episode(records: &[Record], fault: &FaultStart) -> Option<Episode> {
    let start_us = (fault.time.max(0.0) * 1e6) as u64;
    let index = records
        .iter()
        .position(|r| r.at_us >= start_us && is_disturbance(&r.event))?;
    let disturbance = &records[index];
    let before = panel(
        records,
        disturbance.seq,
        format!("before: {} at {:.1} s", fault.label, fault.time),
        Vec::new(),
    );
    let cascade = recovery_cascade(records, index);
    let settle_from = cascade.last().map_or(index, |(i, _)| *i);
    let upto = settled_after(records, settle_from)?;
    let caption = if cascade.is_empty() {
        recovery_caption(records, index, upto)
    } else {
        // The last recovery is the most upstream one: it leads.
        let steps: Vec<&str> = cascade.iter().rev().map(|(_, s)| s.as_str()).collect();
        format!("recovered: {}", steps.join("; "))
    };
    let after = panel(records, upto, format!("after: {caption}"), Vec::new());
    let during = most_troubled(records, disturbance.seq, upto).map(|(at, n)| {
        let what = format!("while repairing: {n} constraint(s) failing temporarily or paused");
        panel(records, at, what, Vec::new())
    });
    Some(Episode {
        figure: Figure::Recovery,
        before,
        during,
        after,
    })
}

/// The instant in `from..upto` with the most constraints failing temporarily or paused,
/// and how many; `None` when there is none.
fn most_troubled(records: &[Record], from: u64, upto: u64) -> Option<(u64, usize)> {
    let mut best: Option<(u64, usize)> = None;
    for at in from + 1..upto {
        let n = ConstraintGraph::at(records, at)
            .edges
            .values()
            .filter(|e| matches!(e.state, LifeState::TemporarilyFailed | LifeState::Paused))
            .count();
        if n > 0 && best.is_none_or(|(_, m)| n > m) {
            best = Some((at, n));
        }
    }
    best
}

/// The recoveries that follow the disturbance at `from` within the window: each recipe
/// chosen for a task whose recipe failed since, as its index and `agent: failed → chosen`.
/// A failure climbs the graph, so the last one is the requester furthest up.
fn recovery_cascade(records: &[Record], from: usize) -> Vec<(usize, String)> {
    let Some(start) = records.get(from).map(seconds) else {
        return Vec::new();
    };
    let mut failed: Vec<(&str, &str, &str)> = Vec::new();
    let mut out = Vec::new();
    for (i, r) in records.iter().enumerate().skip(from) {
        if seconds(r) > start + SETTLE_WINDOW {
            break;
        }
        match &r.event {
            Event::RecipeEnded {
                task,
                recipe,
                failure: Some(_),
            } => failed.push((&r.agent, task, recipe)),
            Event::RecipeChosen { task, recipe, .. } => {
                if let Some(k) = failed
                    .iter()
                    .position(|(a, t, _)| *a == r.agent && t == task)
                {
                    let (agent, _, old) = failed.remove(k);
                    out.push((i, format!("{agent}: {old} → {recipe}")));
                }
            }
            _ => {}
        }
    }
    out
}

/// The recipes chosen between the disturbance and the settled instant, or what held again.
fn recovery_caption(records: &[Record], from: usize, upto: u64) -> String {
    let window = records.iter().skip(from + 1).take_while(|r| r.seq < upto);
    let mut chosen: Vec<String> = Vec::new();
    let mut held_again = 0usize;
    for r in window {
        match &r.event {
            Event::RecipeChosen { recipe, .. } => {
                let item = format!("{}: {}", r.agent, recipe);
                if !chosen.contains(&item) {
                    chosen.push(item);
                }
            }
            Event::Transition {
                state: LifeState::HoldingAgain,
                ..
            } => held_again += 1,
            _ => {}
        }
    }
    if !chosen.is_empty() {
        let shown: Vec<&str> = chosen.iter().map(String::as_str).take(3).collect();
        format!("recovered with {}", shown.join(", "))
    } else if held_again > 0 {
        format!("{held_again} ensure(s) holding again")
    } else {
        "the system's reaction".to_string()
    }
}

fn negotiation_episodes(records: &[Record]) -> Vec<Episode> {
    let mut seen: Vec<ConstraintId> = Vec::new();
    let mut out = Vec::new();
    for (index, r) in records.iter().enumerate() {
        let Event::NegotiationAsked { blocked, .. } = &r.event else {
            continue;
        };
        if seen.contains(blocked) {
            continue;
        }
        seen.push(*blocked);
        if let Some(e) = negotiation_episode(records, index, *blocked) {
            out.push(e);
        }
    }
    out
}

fn negotiation_episode(records: &[Record], asked: usize, blocked: ConstraintId) -> Option<Episode> {
    let sent = records
        .iter()
        .take(asked)
        .rev()
        .find(|r| matches!(&r.event, Event::ConstraintSent { id, .. } if *id == blocked));
    let (before_upto, who) = match sent {
        Some(r) => (r.seq + 1, r.agent.clone()),
        None => (records[asked].seq, records[asked].agent.clone()),
    };
    let before = panel(
        records,
        before_upto,
        format!("before: {who}'s constraint {blocked} conflicts"),
        vec![blocked],
    );
    // The final answer about this blocked constraint: a switch, or the last refusal.
    let answers: Vec<(usize, Option<String>, String)> = records
        .iter()
        .enumerate()
        .skip(asked)
        .filter_map(|(i, r)| match &r.event {
            Event::NegotiationAnswered {
                blocked: b,
                asked,
                switched_to,
                ..
            } if *b == blocked => Some((i, switched_to.clone(), asked.clone())),
            _ => None,
        })
        .collect();
    let (answer, switched, asked_agent) = answers
        .iter()
        .find(|(_, s, _)| s.is_some())
        .or(answers.last())
        .cloned()?;
    let upto = settled_after(records, answer).unwrap_or(records[answer].seq + 1);
    let caption = match switched {
        Some(recipe) => format!("after: {asked_agent} switched to {recipe}"),
        None => format!("after: nobody could give way ({asked_agent} asked last)"),
    };
    let after = panel(records, upto, caption, Vec::new());
    Some(Episode {
        figure: Figure::Negotiation,
        before,
        during: None,
        after,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn rec(seq: u64, at_s: f64, agent: &str, event: Event) -> Record {
        Record {
            seq,
            at_us: (at_s * 1e6) as u64,
            agent: agent.to_string(),
            event,
        }
    }

    fn sent(id: u64, to: &str, kind: ConstraintKind) -> Event {
        Event::ConstraintSent {
            id: ConstraintId(id),
            kind,
            to: to.to_string(),
            goal: format!("goal{id}"),
            recipe: None,
            serving: None,
            avoid: Vec::new(),
        }
    }

    fn state(id: u64, state: LifeState) -> Event {
        Event::Transition {
            id: ConstraintId(id),
            state,
            failure: None,
        }
    }

    fn chosen(recipe: &str) -> Event {
        Event::RecipeChosen {
            serving: None,
            task: "t".to_string(),
            recipe: recipe.to_string(),
            rejected: Vec::new(),
        }
    }

    /// Figure 5 in miniature: 2DMap on stereo, stereo fails, 2DMap moves to laser2D.
    pub(crate) fn stereo_failure_records() -> Vec<Record> {
        use ConstraintKind::{Ensure, Make};
        let events = [
            (0.0, "mission", sent(1, "pos", Make)),
            (0.0, "pos", chosen("2DPath_reach_goal")),
            (0.1, "pos", sent(2, "2DMap", Ensure)),
            (0.1, "2DMap", chosen("segments_from_stereo")),
            (0.2, "2DMap", sent(3, "stereo", Ensure)),
            (0.3, "stereo", state(3, LifeState::Holding)),
            (0.3, "2DMap", state(2, LifeState::Holding)),
            (5.0, "stereo", state(3, LifeState::Failed)),
            (5.0, "2DMap", chosen("segments_from_laser")),
            (5.1, "2DMap", sent(4, "laser2D", Ensure)),
            (5.2, "laser2D", state(4, LifeState::Holding)),
            (9.0, "pos", state(1, LifeState::Succeeded)),
        ];
        events
            .into_iter()
            .enumerate()
            .map(|(i, (t, a, e))| rec(i as u64, t, a, e))
            .collect()
    }

    #[test]
    fn a_fault_gives_the_graph_before_and_after_its_recovery() {
        let records = stereo_failure_records();
        let faults = [FaultStart {
            time: 4.9,
            label: "stereo over-exposed".to_string(),
        }];
        let eps = episodes(&records, &faults);
        assert_eq!(eps.len(), 1);
        let e = &eps[0];
        assert_eq!(e.figure, Figure::Recovery);
        let arrows = |p: &GraphPanel| p.graph.arrows();
        assert!(arrows(&e.before).contains(&("2DMap".into(), "stereo".into())));
        assert!(!arrows(&e.before).contains(&("2DMap".into(), "laser2D".into())));
        assert!(arrows(&e.after).contains(&("2DMap".into(), "laser2D".into())));
        assert!(!arrows(&e.after).contains(&("2DMap".into(), "stereo".into())));
        assert!(
            e.after.caption.contains("segments_from_laser"),
            "{}",
            e.after.caption
        );
        assert!(e.before.caption.contains("stereo over-exposed"));
        assert!((e.after.time - 5.2).abs() < 1e-9);
    }

    #[test]
    fn a_temporary_failure_shows_the_graph_while_it_is_repaired() {
        use ConstraintKind::{Ensure, Make};
        let events = [
            (0.0, "mission", sent(1, "pos", Make)),
            (0.1, "pos", sent(2, "2DMap", Ensure)),
            (0.2, "2DMap", sent(3, "stereo", Ensure)),
            (0.3, "stereo", state(3, LifeState::Holding)),
            (0.3, "2DMap", state(2, LifeState::Holding)),
            (8.0, "stereo", state(3, LifeState::TemporarilyFailed)),
            (8.0, "2DMap", state(2, LifeState::Paused)),
            (8.0, "stereo", chosen("adjust_exposure")),
            (8.5, "stereo", state(3, LifeState::HoldingAgain)),
            (8.5, "2DMap", state(2, LifeState::HoldingAgain)),
        ];
        let records: Vec<Record> = events
            .into_iter()
            .enumerate()
            .map(|(i, (t, a, e))| rec(i as u64, t, a, e))
            .collect();
        let faults = [FaultStart {
            time: 8.0,
            label: "glare".to_string(),
        }];
        let eps = episodes(&records, &faults);
        assert_eq!(eps.len(), 1);
        let Some(during) = &eps[0].during else {
            panic!("the repair is shown");
        };
        let states: Vec<LifeState> = during.graph.edges.values().map(|e| e.state).collect();
        assert_eq!(
            states,
            [
                LifeState::Pending,
                LifeState::Paused,
                LifeState::TemporarilyFailed
            ]
        );
        assert!(during.caption.contains("2 constraint(s)"));
        let after: Vec<LifeState> = eps[0].after.graph.edges.values().map(|e| e.state).collect();
        assert_eq!(
            after[1..],
            [LifeState::HoldingAgain, LifeState::HoldingAgain]
        );
        assert_eq!(eps[0].panels().len(), 3);
        // The stereo failure of Figure 5 has nothing in between.
        let fig5 = episodes(
            &stereo_failure_records(),
            &[FaultStart {
                time: 4.9,
                label: String::new(),
            }],
        );
        assert!(fig5[0].during.is_none());
    }

    #[test]
    fn no_fault_and_no_negotiation_means_no_episode() {
        let records = stereo_failure_records();
        assert!(episodes(&records, &[]).is_empty());
        // A fault after the last disturbance finds nothing to show.
        let late = [FaultStart {
            time: 20.0,
            label: "late".to_string(),
        }];
        assert!(episodes(&records, &late).is_empty());
        assert!(episodes(&[], &late).is_empty());
    }

    #[test]
    fn a_negotiation_shows_the_blocked_constraint_then_both_activities() {
        use ConstraintKind::{Ensure, Make};
        let events = [
            (0.0, "mission", sent(1, "pos", Make)),
            (0.1, "pos", sent(2, "3DMap", Ensure)),
            (0.2, "3DMap", sent(3, "stereo", Ensure)),
            (0.3, "stereo", state(3, LifeState::Holding)),
            (0.3, "3DMap", state(2, LifeState::Holding)),
            (3.0, "mission", sent(4, "targetPos", Ensure)),
            (3.1, "targetPos", sent(5, "stereo", Ensure)),
            (
                3.1,
                "targetPos",
                Event::NegotiationAsked {
                    blocked: ConstraintId(5),
                    asked: "pos".to_string(),
                    serving: ConstraintId(1),
                },
            ),
            (3.2, "pos", state(2, LifeState::Released)),
            (3.2, "pos", chosen("2DPath_reach_goal")),
            (3.2, "3DMap", state(3, LifeState::Released)),
            (
                3.2,
                "targetPos",
                Event::NegotiationAnswered {
                    blocked: ConstraintId(5),
                    asked: "pos".to_string(),
                    serving: ConstraintId(1),
                    switched_to: Some("2DPath_reach_goal".to_string()),
                },
            ),
            (3.3, "pos", sent(6, "2DMap", Ensure)),
            (3.4, "2DMap", state(6, LifeState::Holding)),
            (3.4, "stereo", state(5, LifeState::Holding)),
            (3.4, "targetPos", state(4, LifeState::Holding)),
        ];
        let records: Vec<Record> = events
            .into_iter()
            .enumerate()
            .map(|(i, (t, a, e))| rec(i as u64, t, a, e))
            .collect();
        let eps = episodes(&records, &[]);
        assert_eq!(eps.len(), 1);
        let e = &eps[0];
        assert_eq!(e.figure, Figure::Negotiation);
        assert_eq!(e.before.blocked, vec![ConstraintId(5)]);
        let before = e.before.graph.arrows();
        assert!(before.contains(&("3DMap".into(), "stereo".into())));
        assert!(before.contains(&("targetPos".into(), "stereo".into())));
        let after = e.after.graph.arrows();
        assert!(after.contains(&("pos".into(), "2DMap".into())));
        assert!(after.contains(&("targetPos".into(), "stereo".into())));
        assert!(!after.contains(&("3DMap".into(), "stereo".into())));
        assert!(
            e.after
                .caption
                .contains("pos switched to 2DPath_reach_goal")
        );
    }
}
