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

/// `pos` navigates through 3DMap (stereo forward) or, if it has `with_2d`, 2DMap.
pub fn figure6_agents(with_2d: bool) -> Vec<AgentModel> {
    let mut pos = AgentModel::new("pos")
        .readable("moving", false)
        .task(TaskDecl::new("navigate").post(is_true("pos", "moving")))
        .recipe(navigating("via_3DMap", "navigate", "3DMap").prefer(2));
    if with_2d {
        pos = pos.recipe(navigating("via_2DMap", "navigate", "2DMap").prefer(1));
    }
    let mut agents = vec![pos];
    agents.extend(figure6_resources());
    agents
}

// ----- Figures 4 and 5 ------------------------------------------------------------

/// An int variable of the recipe's agent (0 when unset).
pub fn int(ctx: &RecipeContext, v: &str) -> i64 {
    match ctx.get(v) {
        Some(Value::Int(i)) => i,
        _ => 0,
    }
}

/// The paper's Figure 4: `nav` ensures `map::ready`, then `follow::following` (which
/// ensures `camera::on` and counts `steps` every `step`), then waits for 10 steps.
/// `map`'s readiness glitches when asked (`map::glitch`) and is repaired after 10 steps.
pub fn figure4_agents(step: Duration) -> Vec<AgentModel> {
    let nav = AgentModel::new("nav")
        .readable("done", false)
        .task(TaskDecl::new("go").post(is_true("nav", "done")))
        .recipe(
            RecipeDecl::new(
                "go_r",
                recipe(|ctx: RecipeContext| async move {
                    ctx.ensure(is_true("map", "ready")).await?;
                    ctx.ensure(is_true("follow", "following")).await?;
                    ctx.wait(ge(var("follow", "steps"), val(10))).await?;
                    ctx.set("done", true).await
                }),
            )
            .implements("go")
            .constrains("map")
            .constrains("follow"),
        );
    let map = AgentModel::new("map")
        .readable("ready", false)
        .controllable("glitch", false)
        .task(TaskDecl::new("prepare").post(is_true("map", "ready")))
        .recipe(
            RecipeDecl::new(
                "prepare_r",
                recipe(move |ctx: RecipeContext| async move {
                    ctx.set("ready", true).await?;
                    loop {
                        // A temporary failure, repaired locally after 10 steps.
                        ctx.wait(is_true("map", "glitch")).await?;
                        ctx.set("ready", false).await?;
                        ctx.sleep(step * 10).await?;
                        ctx.set("glitch", false).await?;
                        ctx.set("ready", true).await?;
                    }
                }),
            )
            .implements("prepare"),
        );
    let follow = AgentModel::new("follow")
        .readable("following", false)
        .readable("steps", 0)
        .task(TaskDecl::new("track").post(is_true("follow", "following")))
        .recipe(
            RecipeDecl::new(
                "track_r",
                recipe(move |ctx: RecipeContext| async move {
                    ctx.ensure(is_true("camera", "on")).await?;
                    ctx.set("following", true).await?;
                    loop {
                        ctx.sleep(step).await?;
                        let steps = int(&ctx, "steps");
                        ctx.set("steps", steps + 1).await?;
                    }
                }),
            )
            .implements("track")
            .constrains("camera"),
        );
    let camera = AgentModel::new("camera").controllable("on", false);
    vec![nav, map, follow, camera]
}

/// A recipe of a map agent for `build`: ensures `source::flag`, sets `fresh`, merges
/// every `step` until released.
pub fn map_from(
    agent: &str,
    name: &str,
    source: &'static str,
    flag: &'static str,
    prefer: i64,
    step: Duration,
) -> RecipeDecl {
    RecipeDecl::new(
        name,
        recipe(move |ctx: RecipeContext| async move {
            ctx.ensure(is_true(source, flag)).await?;
            ctx.set("fresh", true).await?;
            loop {
                ctx.sleep(step).await?;
                let merges = int(&ctx, "merges");
                ctx.set("merges", merges + 1).await?;
            }
        }),
    )
    .implements("build")
    .constrains(source)
    .prefer(prefer)
    .end(recipe(|ctx: RecipeContext| async move {
        ctx.set("fresh", false).await
    }))
    .post(is_true(agent, "fresh"))
}

/// A map agent with its `build` task (its recipes: [`map_from`]).
pub fn map_agent(name: &str) -> AgentModel {
    AgentModel::new(name)
        .readable("fresh", false)
        .readable("merges", 0)
        .task(TaskDecl::new("build").post(is_true(name, "fresh")))
}

/// A sensor whose one recipe sets `flag` and streams until released, or fails with
/// `Overexposed` after `fails_after`.
pub fn sensor(
    name: &str,
    flag: &'static str,
    task: &str,
    recipe_name: &str,
    fails_after: Option<Duration>,
    step: Duration,
) -> AgentModel {
    AgentModel::new(name)
        .readable(flag, false)
        .task(TaskDecl::new(task).post(is_true(name, flag)))
        .recipe(
            RecipeDecl::new(
                recipe_name,
                recipe(move |ctx: RecipeContext| async move {
                    ctx.set(flag, true).await?;
                    match fails_after {
                        Some(after) => {
                            ctx.sleep(after).await?;
                            Err(ctx.fail("Overexposed"))
                        }
                        None => loop {
                            ctx.sleep(step).await?;
                        },
                    }
                }),
            )
            .implements(task)
            .end(recipe(move |ctx: RecipeContext| async move {
                ctx.set(flag, false).await
            })),
        )
}

/// A recipe of `pos` for `reach`: ensures `map::fresh`, then arrives after `steps` steps.
pub fn reach(name: &str, map: &'static str, steps: u32, prefer: i64, step: Duration) -> RecipeDecl {
    RecipeDecl::new(
        name,
        recipe(move |ctx: RecipeContext| async move {
            ctx.ensure(is_true(map, "fresh")).await?;
            for _ in 0..steps {
                ctx.sleep(step).await?;
            }
            ctx.set("arrived", true).await
        }),
    )
    .implements("reach")
    .constrains(map)
    .prefer(prefer)
}

/// The paper's Figure 5: `pos` reaches through 3DMap (stereo) while nothing failed, or
/// through 2DMap, which prefers stereo to laser2D; stereo fails with `Overexposed`
/// after 3 steps.
pub fn figure5_agents(step: Duration) -> Vec<AgentModel> {
    let pos = AgentModel::new("pos")
        .readable("arrived", false)
        .task(TaskDecl::new("reach").post(is_true("pos", "arrived")))
        .recipe(reach("reach_3d", "3DMap", 10, 2, step).pre(no_failure()))
        .recipe(reach("reach_2d", "2DMap", 2, 1, step));
    let map3d = map_agent("3DMap").recipe(map_from(
        "3DMap",
        "from_stereo",
        "stereo",
        "streaming",
        0,
        step,
    ));
    let map2d = map_agent("2DMap")
        .recipe(map_from(
            "2DMap",
            "from_stereo",
            "stereo",
            "streaming",
            2,
            step,
        ))
        .recipe(map_from(
            "2DMap",
            "from_laser",
            "laser2D",
            "scanning",
            1,
            step,
        ));
    let stereo = sensor(
        "stereo",
        "streaming",
        "stream",
        "capture",
        Some(step * 3),
        step,
    );
    let laser = sensor("laser2D", "scanning", "scan", "sweep", None, step);
    vec![pos, map3d, map2d, stereo, laser]
}

/// The agents named in `here`, and the others.
pub fn split(agents: Vec<AgentModel>, here: &[&str]) -> (Vec<AgentModel>, Vec<AgentModel>) {
    agents.into_iter().partition(|a| here.contains(&&*a.name))
}
