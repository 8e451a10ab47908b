//! What every mission of a campaign must keep, checked from its outcome and record.
//!
//! Why from the record. The record is what the runtime says it did (docs/DESIGN.md,
//! §7): checking it after the mission needs no hook in the runtime, sees every agent,
//! and is the same record a replay must reproduce. What it cannot say (the constraints
//! still alive, the tasks left) the outcome and the campaign's runner measure.

use std::collections::BTreeMap;

use roar_runtime::record::{Event, Record};
use roar_runtime::{ConstraintId, Failure, FailureKind};
use serde::Serialize;

use super::END_MARGIN;
use crate::agents::TICK;
use crate::mission::{ActionFaultHit, INJECTED_PANIC, MissionOutcome, Scenario};
use crate::sim::FaultKind;

/// How long a holding ensure may be contradicted by its variable before its agent must
/// have said so (moved it out of holding), simulated seconds: the value travels to the
/// agent that holds it in a message, so a tick or two may pass.
pub const CONTRADICTION_GRACE: f64 = 0.5;

/// A broken invariant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Violation {
    /// The mission was still running [`END_MARGIN`] after its time limit.
    Hung,
    /// It ended, but after its time limit.
    OverTimeLimit { sim_time: f64, limit: f64 },
    /// Tasks still alive once the mission's system was dropped.
    TasksOutliveTheMission(usize),
    /// Constraints alive after the mission released everything.
    Leaked(Vec<String>),
    /// A recipe chosen and never ended.
    RecipeRunLeft { agent: String, recipe: String },
    /// A failure whose root cause no injected fault explains.
    Unexplained {
        at: f64,
        agent: String,
        cause: String,
    },
    /// An agent reported an ensure as holding while its variable said otherwise.
    Contradiction {
        at: f64,
        agent: String,
        goal: String,
        value: String,
    },
    /// The same seed did not give the same record.
    NotReplayed { first_difference: String },
}

/// The invariants of `outcome`, a run of `scenario`; `replay` is a second run of the
/// same case when one was made (`Some(None)`: it hung).
pub fn invariants(
    scenario: &Scenario,
    outcome: &MissionOutcome,
    replay: Option<Option<&MissionOutcome>>,
) -> Vec<Violation> {
    let mut out = Vec::new();
    if outcome.sim_time > scenario.time_limit + END_MARGIN {
        out.push(Violation::OverTimeLimit {
            sim_time: outcome.sim_time,
            limit: scenario.time_limit,
        });
    }
    if !outcome.leaked.is_empty() {
        out.push(Violation::Leaked(
            outcome
                .leaked
                .iter()
                .map(|c| format!("{} -> {}: {} ({:?})", c.from, c.to, c.goal, c.state))
                .collect(),
        ));
    }
    out.extend(record_invariants(
        scenario,
        &outcome.records,
        &[],
        &outcome.action_faults,
    ));
    if let Some(replay) = replay {
        let first = outcome.trace_json_lines();
        let again = replay.map(MissionOutcome::trace_json_lines);
        if again.as_deref() != Some(first.as_str()) {
            let again = again.unwrap_or_default();
            let first_difference = first
                .lines()
                .zip(again.lines())
                .find(|(a, b)| a != b)
                .map(|(a, b)| format!("{a}\n  vs\n{b}"))
                .unwrap_or_else(|| {
                    format!(
                        "{} records, then {}",
                        first.lines().count(),
                        again.lines().count()
                    )
                });
            out.push(Violation::NotReplayed { first_difference });
        }
    }
    out
}

/// The invariants of one record of a run of `scenario` on its own: no recipe run left,
/// every failure explained by the scenario's faults or the action faults that hit
/// (`action_faults`), no holding ensure contradicted. [`invariants`] checks them on a
/// mission's record; a mission over several processes checks them on the record of
/// each process that survived (`tests/multiprocess_campaign.rs`), with the records of
/// the others as `elsewhere`: the next link of a cause chain (a negotiation, a failing
/// agent's own failure) may have been recorded by the process of another agent.
pub fn record_invariants(
    scenario: &Scenario,
    records: &[Record],
    elsewhere: &[Record],
    action_faults: &[ActionFaultHit],
) -> Vec<Violation> {
    let mut out = recipe_runs_left(records, &crate::mission::stopped_agents(&scenario.faults));
    out.extend(unexplained(scenario, records, elsewhere, action_faults));
    out.extend(contradictions(records));
    out
}

fn seconds(at_us: u64) -> f64 {
    at_us as f64 / 1e6
}

/// Recipes chosen and never ended: a recipe run left behind. A stopped agent's runs
/// end with it, unrecorded (its tasks are aborted; the runner counts the tasks left).
fn recipe_runs_left(records: &[Record], killed: &[&str]) -> Vec<Violation> {
    crate::mission::open_recipe_runs(records, killed)
        .into_iter()
        .map(|(agent, recipe)| Violation::RecipeRunLeft { agent, recipe })
        .collect()
}

/// Every root cause of every failure in the record that no fault explains.
fn unexplained(
    scenario: &Scenario,
    records: &[Record],
    elsewhere: &[Record],
    action_faults: &[ActionFaultHit],
) -> Vec<Violation> {
    let chain = [records, elsewhere];
    let mut out: Vec<Violation> = Vec::new();
    for (r, failure) in failures(records) {
        let at = seconds(r.at_us);
        let id = match &r.event {
            Event::Transition { id, .. } => Some(*id),
            _ => None,
        };
        for cause in failure.root_causes() {
            let negotiated = match &cause.kind {
                // Negotiated, or sent by an agent whose record is lost (its process was
                // killed): the negotiation, in that record, cannot be seen.
                FailureKind::Conflict { with, .. } => {
                    negotiated(&chain, *with)
                        || id.is_some_and(|id| negotiated(&chain, id) || !sent(&chain, id))
                }
                _ => false,
            };
            if !(negotiated || explained(cause, at, scenario, &chain, action_faults)) {
                let v = Violation::Unexplained {
                    at,
                    agent: cause.agent.clone(),
                    cause: cause.kind.to_string(),
                };
                if !out.contains(&v) {
                    out.push(v);
                }
            }
        }
    }
    out
}

/// Whether the runtime negotiated constraint `id` (blocked by a conflict, or blocking
/// one): the paper's answer to a conflict (its Figure 6), not a failure a fault must
/// explain.
fn negotiated(records: &[&[Record]], id: ConstraintId) -> bool {
    records
        .iter()
        .flat_map(|r| r.iter())
        .any(|r| matches!(&r.event, Event::NegotiationAsked { blocked, .. } if *blocked == id))
}

/// Whether some record says constraint `id` was sent.
fn sent(records: &[&[Record]], id: ConstraintId) -> bool {
    (records.iter().flat_map(|r| r.iter()))
        .any(|r| matches!(&r.event, Event::ConstraintSent { id: sent, .. } if *sent == id))
}

/// Whether a fault of the mission explains root cause `cause`, met at `at`, in a
/// mission that recorded `records` (one record per process).
fn explained(
    cause: &Failure,
    at: f64,
    scenario: &Scenario,
    records: &[&[Record]],
    action_faults: &[ActionFaultHit],
) -> bool {
    // The simulator's time and the recorder's stamps are both on tokio's clock, but the
    // simulator's sums ticks of 0.1 s: they agree within a tick.
    let at = at + TICK;
    let started = |pred: &dyn Fn(&FaultKind) -> bool| {
        scenario.faults.iter().any(|f| f.at <= at && pred(&f.kind))
    };
    let hit = |pred: &dyn Fn(&FaultKind) -> bool| {
        action_faults.iter().any(|h| h.time <= at && pred(&h.kind))
    };
    // Something went wrong before: what the runtime names without a cause of its own
    // (a timeout, a plan that no longer exists) follows from it.
    let any_fault = || started(&|_| true);
    match &cause.kind {
        FailureKind::ActionError { error } => {
            let (agent, name) = error.split_once("::").unwrap_or(("", error));
            WORLD_ERRORS.contains(&error.as_str())
                || hit(
                    &|k| matches!(k, FaultKind::ActionError { agent: a, error: e } if a == agent && e == name),
                )
                || started(&|k| world_fault_raises(k, agent, name))
        }
        FailureKind::Panic { message } => {
            message.starts_with(INJECTED_PANIC)
                && hit(&|k| matches!(k, FaultKind::ActionPanic { agent } if *agent == cause.agent))
        }
        FailureKind::AgentDown { agent } => {
            started(&|k| matches!(k, FaultKind::AgentKilled { agent: a } if a == agent))
        }
        // The spec's own end of a navigation leg (`specs/pos.roar`): no failure.
        FailureKind::PostConditionNotReached { .. } if cause.agent == "pos" => true,
        // A timeout is a wait that lasted: a call that hung (cut by a `within` or by
        // the agent's stall limit), or messages held up on the way.
        FailureKind::Timeout => {
            hit(&|k| matches!(k, FaultKind::ActionHang { .. }))
                || started(&|k| matches!(k, FaultKind::MessagesDelayed { .. }))
        }
        // No recipe left because each constrains an agent the error context names as
        // failing: that agent's own failure, earlier in the record, is the next link
        // of the chain (and is itself checked, as every failure of the record is).
        FailureKind::Unsatisfiable { reasons } if !failing_agents(reasons).is_empty() => {
            failing_agents(reasons)
                .iter()
                .all(|agent| failed_before(records, agent, at))
        }
        FailureKind::PostConditionNotReached { .. }
        | FailureKind::Unsatisfiable { .. }
        | FailureKind::Conflict { .. }
        | FailureKind::PlannerBudgetExhausted { .. }
        | FailureKind::ConstraintFailed => any_fault(),
        FailureKind::AssertionViolated { .. }
        | FailureKind::UnknownName { .. }
        | FailureKind::WrongType { .. } => false,
    }
}

/// The agents a "no recipe left" names as failing (the recipes rejected because they
/// constrain one: `constrains failing agent stereo`).
fn failing_agents(reasons: &[String]) -> Vec<&str> {
    let mut agents: Vec<&str> = reasons
        .iter()
        .flat_map(|r| r.split("; "))
        .filter_map(|r| r.split("constrains failing agent ").nth(1))
        .map(|a| a.split([';', ' ', ',']).next().unwrap_or(a))
        .collect();
    agents.sort_unstable();
    agents.dedup();
    agents
}

/// Whether a failure of the record at or before `at` (simulated s, within a tick)
/// has a node at `agent`.
fn failed_before(records: &[&[Record]], agent: &str, at: f64) -> bool {
    records.iter().any(|records| {
        failures(records)
            .any(|(r, f)| seconds(r.at_us) <= at && f.nodes().iter().any(|n| n.agent == agent))
    })
}

/// The errors the simulated world raises of itself, without a fault: the 3D planner
/// finds no arc through some mounds of the rough band (the paper's Listing 3 recovers:
/// clear the map, take a panoramic view). A campaign counts them apart
/// ([`world_failures`]).
pub const WORLD_ERRORS: [&str; 1] = ["3DPath::Path_not_found"];

/// The sensor a fault takes away, if any: `stereo` or `laser2D`.
fn sensor_lost(kind: &FaultKind) -> Option<&str> {
    match kind {
        FaultKind::StereoOverExposed { .. } => Some("stereo"),
        FaultKind::LaserDown => Some("laser2D"),
        FaultKind::AgentKilled { agent }
        | FaultKind::ActionError { agent, .. }
        | FaultKind::ActionPanic { agent }
        | FaultKind::ActionHang { agent } => ["stereo", "laser2D"].into_iter().find(|s| s == agent),
        FaultKind::PathNotFound
        | FaultKind::MessagesDelayed { .. }
        | FaultKind::MessagesDuplicated { .. } => None,
    }
}

/// Whether fault `kind` makes agent `agent` report `error`: the sensor's own error, and
/// *no data* from the maps fed by a sensor that stopped producing.
fn world_fault_raises(kind: &FaultKind, agent: &str, error: &str) -> bool {
    let own = match kind {
        FaultKind::StereoOverExposed { .. } => {
            agent == "stereo" && matches!(error, "Overexposed" | "Underexposed")
        }
        FaultKind::LaserDown => agent == "laser2D" && error == "Down",
        FaultKind::PathNotFound => agent == "3DPath" && error == "Path_not_found",
        _ => false,
    };
    let starved = error == "No_data"
        && match sensor_lost(kind) {
            Some("stereo") => matches!(agent, "3DMap" | "2DMap" | "travmap"),
            Some(_) => matches!(agent, "2DMap" | "travmap"),
            None => false,
        };
    own || starved
}

/// How many root causes of the record's failures are [`WORLD_ERRORS`].
pub fn world_failures(records: &[Record]) -> usize {
    failures(records)
        .flat_map(|(_, f)| f.root_causes())
        .filter(|c| {
            matches!(&c.kind, FailureKind::ActionError { error } if WORLD_ERRORS.contains(&error.as_str()))
        })
        .count()
}

/// Every failure of the record, with the record.
fn failures(records: &[Record]) -> impl Iterator<Item = (&Record, &Failure)> {
    records.iter().filter_map(|r| match &r.event {
        Event::RecipeEnded {
            failure: Some(f), ..
        }
        | Event::Transition {
            failure: Some(f), ..
        } => Some((r, f)),
        _ => None,
    })
}

/// `agent::var == value`, the shape of the ensures the rover's recipes hold.
fn equality(goal: &str) -> Option<(&str, &str)> {
    let (var, value) = goal.split_once(" == ")?;
    let plain = |c: char| c.is_alphanumeric() || c == '_' || c == ':';
    (var.contains("::") && var.chars().all(plain)).then_some((var, value))
}

/// How many constraints of shape `agent::var == value` the record shows holding: the
/// ones [`invariants`] checks against their variable.
pub fn equality_ensures_held(records: &[Record]) -> usize {
    let equalities: std::collections::BTreeSet<ConstraintId> = records
        .iter()
        .filter_map(|r| match &r.event {
            Event::ConstraintSent { id, goal, .. } => equality(goal).map(|_| *id),
            _ => None,
        })
        .collect();
    let held: std::collections::BTreeSet<ConstraintId> = records
        .iter()
        .filter_map(|r| match &r.event {
            Event::Transition { id, state, .. }
                if state.is_holding() && equalities.contains(id) =>
            {
                Some(*id)
            }
            _ => None,
        })
        .collect();
    held.len()
}

/// Holding ensures of shape `agent::var == value` whose variable said otherwise for
/// longer than [`CONTRADICTION_GRACE`] without their agent moving them out of holding.
fn contradictions(records: &[Record]) -> Vec<Violation> {
    struct Held {
        agent: String,
        goal: String,
        var: String,
        value: String,
        holding: bool,
        /// Since when the variable contradicts it, while holding.
        since: Option<f64>,
    }
    let mut values: BTreeMap<String, String> = BTreeMap::new();
    let mut held: BTreeMap<u64, Held> = BTreeMap::new();
    let mut out = Vec::new();
    for r in records {
        let at = seconds(r.at_us);
        match &r.event {
            Event::ConstraintSent { id, goal, to, .. } => {
                if let Some((var, value)) = equality(goal) {
                    held.insert(
                        id.0,
                        Held {
                            agent: to.clone(),
                            goal: goal.clone(),
                            var: var.to_string(),
                            value: value.to_string(),
                            holding: false,
                            since: None,
                        },
                    );
                }
            }
            Event::Transition { id, state, .. } => {
                if let Some(h) = held.get_mut(&id.0) {
                    h.holding = state.is_holding();
                    if !h.holding {
                        h.since = None;
                    } else if values.get(&h.var).is_some_and(|v| *v != h.value) {
                        h.since.get_or_insert(at);
                    }
                    if !state.is_live() {
                        held.remove(&id.0);
                    }
                }
            }
            Event::VariableSet { var, value } => {
                // The recorder names the variable with its agent.
                let key = if var.contains("::") {
                    var.clone()
                } else {
                    format!("{}::{var}", r.agent)
                };
                for h in held.values_mut().filter(|h| h.var == key && h.holding) {
                    if *value == h.value {
                        h.since = None;
                    } else {
                        h.since.get_or_insert(at);
                    }
                }
                values.insert(key, value.clone());
            }
            _ => {}
        }
        for h in held.values_mut() {
            if let Some(since) = h.since
                && at - since > CONTRADICTION_GRACE
            {
                out.push(Violation::Contradiction {
                    at: since,
                    agent: h.agent.clone(),
                    goal: h.goal.clone(),
                    value: values.get(&h.var).cloned().unwrap_or_default(),
                });
                h.since = None;
            }
        }
    }
    out
}

/// The longest a task waited, after a recipe of it failed, for the next recipe chosen
/// for the same constraint: the slowest recovery of the mission, simulated seconds.
pub fn slowest_recovery(records: &[Record]) -> Option<f64> {
    let mut failed_at: BTreeMap<(String, String), f64> = BTreeMap::new();
    let mut slowest: Option<f64> = None;
    for r in records {
        match &r.event {
            Event::RecipeEnded {
                task,
                failure: Some(f),
                ..
            } if !matches!(f.kind, FailureKind::PostConditionNotReached { .. }) => {
                failed_at.insert((r.agent.clone(), task.clone()), seconds(r.at_us));
            }
            Event::RecipeChosen { task, .. } => {
                if let Some(t) = failed_at.remove(&(r.agent.clone(), task.clone())) {
                    let waited = seconds(r.at_us) - t;
                    slowest = Some(slowest.map_or(waited, |s: f64| s.max(waited)));
                }
            }
            _ => {}
        }
    }
    slowest
}

#[cfg(test)]
mod tests {
    use super::*;
    use roar_runtime::{ConstraintKind, LifeState};

    fn record(seq: u64, at: f64, agent: &str, event: Event) -> Record {
        Record {
            seq,
            at_us: (at * 1e6) as u64,
            agent: agent.to_string(),
            event,
        }
    }

    fn sent(at: f64, id: u64, goal: &str) -> Record {
        record(
            0,
            at,
            "pos",
            Event::ConstraintSent {
                id: ConstraintId(id),
                kind: ConstraintKind::Ensure,
                to: "stereo".into(),
                goal: goal.into(),
                recipe: None,
                serving: None,
                avoid: Vec::new(),
            },
        )
    }

    fn state(at: f64, id: u64, state: LifeState) -> Record {
        record(
            0,
            at,
            "stereo",
            Event::Transition {
                id: ConstraintId(id),
                state,
                failure: None,
            },
        )
    }

    fn set(at: f64, value: &str) -> Record {
        record(
            0,
            at,
            "stereo",
            Event::VariableSet {
                var: "stereo::streaming".into(),
                value: value.into(),
            },
        )
    }

    #[test]
    fn a_holding_ensure_contradicted_past_the_grace_is_a_violation() {
        let goal = "stereo::streaming == true";
        let told = [
            sent(0.0, 1, goal),
            set(0.1, "true"),
            state(0.2, 1, LifeState::Holding),
            set(1.0, "false"),
            // Its agent says so in time: no violation.
            state(1.2, 1, LifeState::TemporarilyFailed),
            set(2.0, "true"),
            state(2.1, 1, LifeState::HoldingAgain),
        ];
        assert_eq!(contradictions(&told), vec![]);
        let untold = [
            sent(0.0, 1, goal),
            set(0.1, "true"),
            state(0.2, 1, LifeState::Holding),
            set(1.0, "false"),
            set(2.0, "false"),
        ];
        assert_eq!(
            contradictions(&untold),
            vec![Violation::Contradiction {
                at: 1.0,
                agent: "stereo".into(),
                goal: goal.into(),
                value: "false".into(),
            }]
        );
    }

    #[test]
    fn a_recipe_chosen_and_never_ended_is_left_unless_its_agent_was_stopped() {
        let chosen = record(
            0,
            1.0,
            "nav",
            Event::RecipeChosen {
                serving: None,
                task: "select".into(),
                recipe: "select_from_travmap".into(),
                rejected: Vec::new(),
            },
        );
        let left = Violation::RecipeRunLeft {
            agent: "nav".into(),
            recipe: "select_from_travmap".into(),
        };
        assert_eq!(
            recipe_runs_left(std::slice::from_ref(&chosen), &[]),
            vec![left]
        );
        assert_eq!(recipe_runs_left(&[chosen], &["nav"]), vec![]);
    }

    #[test]
    fn no_recipe_left_for_a_failing_agent_is_explained_by_that_agents_earlier_failure() {
        let scenario = crate::mission::scenario("reach").expect("a scenario");
        let no_recipe = Failure::new(
            "2DMap",
            FailureKind::Unsatisfiable {
                reasons: vec![
                    "no recipe left for task build_segments; segments_from_stereo: \
                     constrains failing agent stereo"
                        .into(),
                ],
            },
        );
        let FailureKind::Unsatisfiable { reasons } = &no_recipe.kind else {
            unreachable!("built above")
        };
        assert_eq!(failing_agents(reasons), vec!["stereo"]);
        // No failure of stereo in the record: nothing explains it.
        assert!(!explained(&no_recipe, 20.0, &scenario, &[], &[]));
        let stereo_failed = [record(
            0,
            10.0,
            "stereo",
            Event::RecipeEnded {
                task: "stream".into(),
                recipe: "acquire".into(),
                failure: Some(Failure::new(
                    "stereo",
                    FailureKind::ActionError {
                        error: "stereo::Overexposed".into(),
                    },
                )),
            },
        )];
        assert!(explained(
            &no_recipe,
            20.0,
            &scenario,
            &[&stereo_failed],
            &[]
        ));
        assert!(
            !explained(&no_recipe, 5.0, &scenario, &[&stereo_failed], &[]),
            "not before it"
        );
    }

    #[test]
    fn a_timeout_is_explained_by_a_call_that_hung_before_it() {
        let scenario = crate::mission::scenario("reach").expect("a scenario");
        let timeout = Failure::new("control", FailureKind::Timeout);
        assert!(!explained(&timeout, 20.0, &scenario, &[], &[]));
        let hung = [crate::mission::ActionFaultHit {
            time: 10.0,
            call: "control.follow_arcs()".into(),
            kind: FaultKind::ActionHang {
                agent: "control".into(),
            },
        }];
        assert!(explained(&timeout, 20.0, &scenario, &[], &hung));
        assert!(!explained(&timeout, 5.0, &scenario, &[], &hung));
    }

    #[test]
    fn an_error_is_explained_by_its_injected_fault_or_the_world_fault_raising_it() {
        let scenario = crate::mission::scenario("stereo-failure").expect("a scenario");
        // No action fault hit a call.
        let hits = &[];
        let error = |e: &str| Failure::new("stereo", FailureKind::ActionError { error: e.into() });
        // The scenario blinds the bench at 30 s.
        assert!(!explained(
            &error("stereo::Overexposed"),
            10.0,
            &scenario,
            &[],
            hits
        ));
        assert!(explained(
            &error("stereo::Overexposed"),
            31.0,
            &scenario,
            &[],
            hits
        ));
        assert!(!explained(
            &error("stereo::Bench_stuck"),
            31.0,
            &scenario,
            &[],
            hits
        ));
        let down = Failure::new(
            "pos",
            FailureKind::AgentDown {
                agent: "nav".into(),
            },
        );
        assert!(!explained(&down, 31.0, &scenario, &[], hits));
    }
}
