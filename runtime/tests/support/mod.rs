//! Helpers shared by the runtime's scenario tests.
//!
//! The agents of the tests are written the way generated code will look: a static
//! [`AgentModel`] plus recipe bodies as async closures over a `RecipeContext`.

#![allow(dead_code)]

use roar_runtime::record::Event;
use roar_runtime::{ConstraintId, LifeState, System};

/// Every test ends here: no constraint outlives the recipe (or mission) that made it.
pub async fn assert_no_leak(system: &System) {
    // Let in-flight releases land; on a paused clock this is instantaneous.
    tokio::time::sleep(std::time::Duration::from_millis(1)).await;
    let live = system.live_constraints().await;
    assert!(live.is_empty(), "constraints leaked: {live:#?}");
}

/// The single constraint sent with this goal text.
pub fn sent(system: &System, goal: &str) -> ConstraintId {
    let ids = system.recorder().sent_with_goal(goal);
    assert!(
        !ids.is_empty(),
        "no constraint `{goal}` was sent; log:\n{}",
        log(system)
    );
    ids[0]
}

pub fn states(system: &System, goal: &str) -> Vec<LifeState> {
    system.recorder().states_of(sent(system, goal))
}

/// The recorded log, one line per event, for assertion messages.
pub fn log(system: &System) -> String {
    system
        .recorder()
        .records()
        .iter()
        .map(|r| format!("{:>6}us {:>8} {:?}", r.at_us, r.agent, r.event))
        .collect::<Vec<_>>()
        .join("\n")
}

/// `(agent, recipe)` of every recipe chosen, in order.
pub fn chosen(system: &System) -> Vec<(String, String)> {
    system
        .recorder()
        .recipes_chosen()
        .into_iter()
        .map(|(a, _, r)| (a, r))
        .collect()
}

pub fn pairs(items: &[(&str, &str)]) -> Vec<(String, String)> {
    items
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect()
}

/// The position in the log of the transition of `id` to `state`.
pub fn seq_of(system: &System, id: ConstraintId, state: LifeState) -> u64 {
    system
        .recorder()
        .records()
        .iter()
        .find(|r| matches!(&r.event, Event::Transition { id: i, state: s, .. } if *i == id && *s == state))
        .map(|r| r.seq)
        .unwrap_or_else(|| panic!("{id} never reached {state:?}; log:\n{}", log(system)))
}
