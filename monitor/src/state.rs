//! What the page shows, rebuilt from the records as they come: the agents' values,
//! the live constraint graph, the failures, the negotiations and the recipes run.
//!
//! Shape. [`MonitorState`] folds records one at a time and keeps only what the page
//! needs, never the records themselves; the graph is the runtime's own
//! [`ConstraintGraph`], one record at a time ([`ConstraintGraph::apply`]), and the
//! picture the report's drawing ([`crate::graph`]), so the monitor and the report
//! cannot disagree on what a recording means. [`MonitorState::snapshot`] is the serde value the JSON
//! endpoint returns and the page renders.

use std::collections::BTreeMap;

use roar_runtime::record::{ConstraintGraph, Edge, Event, Record};
use roar_runtime::{ConstraintId, LifeState};
use serde::{Deserialize, Serialize};

use crate::feed::SystemDescription;
use crate::graph::{self, GraphPanel};
use crate::layout::{self, GraphLayout};

/// At most this many failures, negotiations and recipe runs are kept (the latest).
pub const KEPT: usize = 200;

/// The state of the page, as the JSON endpoint returns it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub system: String,
    /// False once the feed ended: the system is gone.
    pub live: bool,
    /// How many records were read.
    pub records: u64,
    /// The system's time of the last record, s.
    pub time: f64,
    /// The pages following the events now.
    pub clients: usize,
    pub agents: Vec<AgentView>,
    pub graph: GraphView,
    pub failures: Vec<FailureView>,
    pub negotiations: Vec<NegotiationView>,
    /// The recipes run, in the order they were chosen.
    pub timeline: Vec<RecipeSpan>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentView {
    pub name: String,
    /// The recipes it runs now, in the order they were chosen.
    pub running: Vec<String>,
    pub variables: Vec<VariableView>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VariableView {
    pub name: String,
    pub kind: String,
    pub ty: String,
    pub value: Option<String>,
}

/// The constraints alive now, and their picture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraphView {
    pub edges: Vec<Edge>,
    /// Constraints blocked by a conflict while a negotiation about them goes on.
    pub blocked: Vec<ConstraintId>,
    /// The graph drawn as the report draws it, one SVG document.
    pub svg: String,
}

/// A constraint failing (for good or for a while), a recipe failing, an agent down.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FailureView {
    pub time: f64,
    pub agent: String,
    /// What failed, in a line.
    pub what: String,
    /// The failure tree as the runtime prints it (empty for an agent down).
    pub tree: String,
}

/// A negotiation: an agent asked to do without the constraint that blocks another.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NegotiationView {
    pub time: f64,
    /// The agent whose constraint is blocked.
    pub agent: String,
    pub blocked: ConstraintId,
    pub asked: String,
    pub answer: Answer,
    /// The recipe it switched to, when it could.
    pub switched_to: Option<String>,
}

/// Where a negotiation stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Answer {
    Waiting,
    Switched,
    Refused,
}

/// One recipe run by one agent, from its choice to its end.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecipeSpan {
    pub agent: String,
    pub task: String,
    pub recipe: String,
    pub start: f64,
    /// `None` while it runs.
    pub end: Option<f64>,
    pub failed: bool,
}

/// The state folded from the records so far.
pub struct MonitorState {
    description: SystemDescription,
    live: bool,
    /// How many records were read, and the last one's stamp.
    read: u64,
    last_at_us: Option<u64>,
    /// The constraints alive, one record at a time (never replayed: a long run costs
    /// what it keeps alive, not what it recorded).
    graph: ConstraintGraph,
    values: BTreeMap<(String, String), String>,
    /// The sent constraints' edges, for the layout.
    arrows: Vec<(String, String)>,
    layout: GraphLayout,
    layout_stale: bool,
    failures: Vec<FailureView>,
    negotiations: Vec<NegotiationView>,
    timeline: Vec<RecipeSpan>,
}

impl MonitorState {
    pub fn new(mut description: SystemDescription) -> MonitorState {
        // A scale that is not a positive number would make every time meaningless
        // (and NaN is no JSON number): the records' own clock is shown instead.
        if !(description.time_scale.is_finite() && description.time_scale > 0.0) {
            tracing::warn!(
                target: "roar::monitor",
                "time scale {} is not a positive number: showing the records' clock",
                description.time_scale
            );
            description.time_scale = 1.0;
        }
        let mut state = MonitorState {
            description,
            live: true,
            read: 0,
            last_at_us: None,
            graph: ConstraintGraph::default(),
            values: BTreeMap::new(),
            arrows: Vec::new(),
            layout: GraphLayout::default(),
            layout_stale: true,
            failures: Vec::new(),
            negotiations: Vec::new(),
            timeline: Vec::new(),
        };
        state.relayout();
        state
    }

    /// The feed ended: the system is gone.
    pub fn end(&mut self) {
        self.live = false;
        let now = self.time();
        for span in self.timeline.iter_mut().filter(|s| s.end.is_none()) {
            span.end = Some(now);
        }
    }

    fn seconds(&self, at_us: u64) -> f64 {
        at_us as f64 / 1e6 * self.description.time_scale
    }

    fn time(&self) -> f64 {
        self.last_at_us.map_or(0.0, |at| self.seconds(at))
    }

    /// Folds `records` in, in order.
    pub fn apply(&mut self, records: Vec<Record>) {
        for r in records {
            self.apply_one(&r);
            self.graph.apply(&r);
            self.read += 1;
            self.last_at_us = Some(r.at_us);
        }
    }

    fn apply_one(&mut self, r: &Record) {
        let time = self.seconds(r.at_us);
        let agent = r.agent.clone();
        match &r.event {
            Event::VariableSet { var, value } => {
                // `agent::var`, as the runtime names a variable.
                let (owner, name) = var.split_once("::").unwrap_or((agent.as_str(), var));
                self.values
                    .insert((owner.to_string(), name.to_string()), value.clone());
            }
            Event::ConstraintSent { to, .. } => {
                let arrow = (agent.clone(), to.clone());
                if !self.arrows.contains(&arrow) {
                    self.arrows.push(arrow);
                    self.layout_stale = true;
                }
            }
            Event::Transition {
                id,
                state,
                failure: Some(failure),
            } => self.failures.push(FailureView {
                time,
                agent,
                what: format!("constraint {id} {}", state_text(*state)),
                tree: failure.to_string(),
            }),
            Event::RecipeChosen { task, recipe, .. } => self.timeline.push(RecipeSpan {
                agent,
                task: task.clone(),
                recipe: recipe.clone(),
                start: time,
                end: None,
                failed: false,
            }),
            Event::RecipeEnded {
                task,
                recipe,
                failure,
            } => {
                let open = self.timeline.iter_mut().rev().find(|s| {
                    s.end.is_none() && s.agent == agent && s.task == *task && s.recipe == *recipe
                });
                if let Some(span) = open {
                    span.end = Some(time);
                    span.failed = failure.is_some();
                }
                if let Some(failure) = failure {
                    self.failures.push(FailureView {
                        time,
                        agent,
                        what: format!("recipe {recipe} of task {task} failed"),
                        tree: failure.to_string(),
                    });
                }
            }
            Event::NegotiationAsked { blocked, asked, .. } => {
                self.negotiations.push(NegotiationView {
                    time,
                    agent,
                    blocked: *blocked,
                    asked: asked.clone(),
                    answer: Answer::Waiting,
                    switched_to: None,
                })
            }
            Event::NegotiationAnswered {
                blocked,
                asked,
                switched_to,
                ..
            } => {
                let open = self.negotiations.iter_mut().rev().find(|n| {
                    n.answer == Answer::Waiting && n.blocked == *blocked && n.asked == *asked
                });
                if let Some(n) = open {
                    n.answer = match switched_to {
                        Some(_) => Answer::Switched,
                        None => Answer::Refused,
                    };
                    n.switched_to = switched_to.clone();
                }
            }
            Event::AgentDown { agent: down } => self.failures.push(FailureView {
                time,
                agent,
                what: format!("agent {down} is down"),
                tree: String::new(),
            }),
            Event::Transition { .. } | Event::Planned { .. } => {}
        }
        trim(&mut self.failures);
        trim(&mut self.negotiations);
        if self.timeline.len() > KEPT {
            // Runs that ended go first: a long run's recipe stays on the timeline.
            if let Some(i) = self.timeline.iter().position(|s| s.end.is_some()) {
                self.timeline.remove(i);
            }
        }
    }

    fn relayout(&mut self) {
        let nodes: Vec<String> = self
            .description
            .agents
            .iter()
            .map(|a| a.name.clone())
            .chain(self.arrows.iter().flat_map(|(a, b)| [a.clone(), b.clone()]))
            .collect();
        self.layout = layout::layout(&nodes, &self.arrows, roar_runtime::MISSION);
        self.layout_stale = false;
    }

    /// What the page shows now; `clients` is how many pages follow it.
    pub fn snapshot(&mut self, clients: usize) -> Snapshot {
        if self.layout_stale {
            self.relayout();
        }
        let upto = self.read;
        let graph = self.graph.clone();
        let blocked: Vec<ConstraintId> = self
            .negotiations
            .iter()
            .filter(|n| n.answer == Answer::Waiting && graph.edges.contains_key(&n.blocked))
            .map(|n| n.blocked)
            .collect();
        let panel = GraphPanel {
            caption: format!("now: {} constraints alive", graph.edges.len()),
            time: self.time(),
            upto,
            graph,
            blocked,
        };
        let svg = graph::panel_svg(&self.layout, &panel);
        let agents = self
            .description
            .agents
            .iter()
            .map(|a| AgentView {
                name: a.name.clone(),
                running: self
                    .timeline
                    .iter()
                    .filter(|s| s.agent == a.name && s.end.is_none())
                    .map(|s| s.recipe.clone())
                    .collect(),
                variables: a
                    .variables
                    .iter()
                    .map(|v| VariableView {
                        name: v.name.clone(),
                        kind: v.kind.section().to_string(),
                        ty: v.ty.clone().unwrap_or_else(|| "opaque".to_string()),
                        value: (self.values.get(&(a.name.clone(), v.name.clone())).cloned())
                            .or_else(|| self.description.value(a, &v.name)),
                    })
                    .collect(),
            })
            .collect();
        Snapshot {
            system: self.description.name.clone(),
            live: self.live,
            records: self.read,
            time: self.time(),
            clients,
            agents,
            graph: GraphView {
                edges: panel.graph.edges.into_values().collect(),
                blocked: panel.blocked,
                svg,
            },
            failures: self.failures.clone(),
            negotiations: self.negotiations.clone(),
            timeline: self.timeline.clone(),
        }
    }
}

fn trim<T>(items: &mut Vec<T>) {
    if items.len() > KEPT {
        items.drain(..items.len() - KEPT);
    }
}

fn state_text(state: LifeState) -> &'static str {
    match state {
        LifeState::TemporarilyFailed => "failed temporarily",
        LifeState::Failed => "failed",
        _ => "changed state",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use roar_runtime::MISSION;

    #[test]
    fn a_time_scale_that_is_not_a_positive_number_shows_the_records_clock() {
        for scale in [f64::NAN, 0.0, -2.0, f64::INFINITY] {
            let description = SystemDescription::of_models("s", &[]).with_time_scale(scale);
            let mut state = MonitorState::new(description);
            state.apply(vec![Record {
                seq: 0,
                at_us: 1_500_000,
                agent: MISSION.into(),
                event: Event::AgentDown { agent: "a".into() },
            }]);
            let snapshot = state.snapshot(0);
            assert_eq!(snapshot.time, 1.5, "scale {scale}");
            assert_eq!(snapshot.failures[0].what, "agent a is down");
            serde_json::to_string(&snapshot).expect("JSON");
        }
    }
}
