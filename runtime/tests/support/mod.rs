//! Helpers shared by the runtime's scenario tests.
//!
//! The agents of the tests are written the way generated code will look: a static
//! [`AgentModel`] plus recipe bodies as async closures over a `RecipeContext`.

#![allow(dead_code)]

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use roar_runtime::expr::build::*;
use roar_runtime::record::Event;
use roar_runtime::{
    AgentModel, ConstraintId, Expr, LifeState, RecipeContext, RecipeDecl, System, TaskDecl, Value,
    recipe,
};

/// `agent::v == true`.
pub fn is_true(agent: &str, v: &str) -> Expr {
    eq(var(agent, v), val(true))
}

/// Sets its flag when dropped: shows that an action's future was dropped (it ended or
/// was cancelled).
pub struct DropFlag(pub Arc<AtomicBool>);

impl Drop for DropFlag {
    fn drop(&mut self) {
        self.0.store(true, Ordering::SeqCst);
    }
}

/// Every `(asked, switched_to)` answer of a negotiation, in order.
pub fn negotiation_answers(system: &System) -> Vec<(String, Option<String>)> {
    system
        .recorder()
        .records()
        .iter()
        .filter_map(|r| match &r.event {
            Event::NegotiationAnswered {
                asked, switched_to, ..
            } => Some((asked.clone(), switched_to.clone())),
            _ => None,
        })
        .collect()
}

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

// ----- Figure 6's resources ------------------------------------------------------

/// `stereo::orientation == orientation::<o>`.
pub fn orientation(o: &str) -> Expr {
    eq(
        var("stereo", "orientation"),
        val(Value::enumeration("orientation", o)),
    )
}

/// A recipe of `pos` for `task` that navigates through `map`: it ensures the map is
/// fresh, sets `moving`, and goes on until released.
pub fn navigating(name: &str, task: &str, map: &'static str) -> RecipeDecl {
    RecipeDecl::new(
        name,
        recipe(move |ctx: RecipeContext| async move {
            ctx.ensure(is_true(map, "fresh")).await?;
            ctx.set("moving", true).await?;
            loop {
                ctx.sleep(Duration::from_millis(10)).await?;
            }
        }),
    )
    .implements(task)
    .constrains(map)
}

/// A recipe for `task` that ensures `goal` on agent `on`, then sets `flag` and goes on
/// until released.
fn needing(task: &str, name: &str, goal: Expr, flag: &'static str, on: &str) -> RecipeDecl {
    RecipeDecl::new(
        name,
        recipe(move |ctx: RecipeContext| {
            let goal = goal.clone();
            async move {
                ctx.ensure(goal).await?;
                ctx.set(flag, true).await?;
                loop {
                    ctx.sleep(Duration::from_millis(10)).await?;
                }
            }
        }),
    )
    .implements(task)
    .constrains(on)
}

/// The paper's Figure 6 without `pos`: 3DMap needs stereo forward, 2DMap the laser,
/// targetPos stereo on the target.
pub fn figure6_resources() -> Vec<AgentModel> {
    let map3d = AgentModel::new("3DMap")
        .readable("fresh", false)
        .task(TaskDecl::new("build3d").post(is_true("3DMap", "fresh")))
        .recipe(needing(
            "build3d",
            "stereo_forward",
            orientation("forward"),
            "fresh",
            "stereo",
        ));
    let map2d = AgentModel::new("2DMap")
        .readable("fresh", false)
        .task(TaskDecl::new("build2d").post(is_true("2DMap", "fresh")))
        .recipe(needing(
            "build2d",
            "laser",
            is_true("laser2D", "on"),
            "fresh",
            "laser2D",
        ));
    let target = AgentModel::new("targetPos")
        .readable("tracking", false)
        .task(TaskDecl::new("track").post(is_true("targetPos", "tracking")))
        .recipe(needing(
            "track",
            "stereo_on_target",
            orientation("target"),
            "tracking",
            "stereo",
        ));
    let stereo = AgentModel::new("stereo")
        .controllable("orientation", Value::enumeration("orientation", "down"));
    let laser = AgentModel::new("laser2D").controllable("on", false);
    vec![map3d, map2d, target, stereo, laser]
}
