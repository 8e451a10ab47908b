//! Helpers shared by the runtime's scenario tests.
//!
//! The agents of the tests are written the way generated code will look: a static
//! [`AgentModel`] plus recipe bodies as async closures over a `RecipeContext`.

#![allow(dead_code)]

use std::time::Duration;

use roar_runtime::expr::build::*;
use roar_runtime::record::Event;
use roar_runtime::{
    AgentModel, ConstraintId, LifeState, RecipeContext, RecipeDecl, System, TaskDecl, Value, recipe,
};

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

/// Issue 5's one-dimensional locomotion agent, as generated code would build it.
pub fn locomotion() -> AgentModel {
    let init = |b: bool| eq(var("loco", "init"), val(b));
    AgentModel::new("loco")
        .controllable("goal", 0)
        .readable("pos", 0)
        .private("init", false)
        .task(TaskDecl::new("init").pre(init(false)).post(init(true)))
        .task(
            TaskDecl::new("move")
                .pre(init(true))
                .pre(ne(var("loco", "goal"), var("loco", "pos")))
                .post(eq(var("loco", "goal"), var("loco", "pos"))),
        )
        .recipe(
            RecipeDecl::new(
                "initialise",
                recipe(|ctx: RecipeContext| async move { ctx.set("init", true).await }),
            )
            .implements("init"),
        )
        .recipe(
            RecipeDecl::new(
                "step",
                recipe(|ctx: RecipeContext| async move {
                    loop {
                        let (Some(Value::Int(pos)), Some(Value::Int(goal))) =
                            (ctx.get("pos"), ctx.get("goal"))
                        else {
                            return Err(ctx.fail("Broken"));
                        };
                        if pos == goal {
                            return Ok(());
                        }
                        ctx.sleep(Duration::from_millis(10)).await?;
                        ctx.set("pos", pos + (goal - pos).signum()).await?;
                    }
                }),
            )
            .implements("move"),
        )
}
