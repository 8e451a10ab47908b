//! The paper's scenarios with their agents split between two systems, each with its
//! own Zenoh session: Figure 4 (an ensure's temporary failure pauses, then resumes,
//! what came after it, across processes), Figure 5 (the error context crosses the
//! wire and steers 2DMap to laser2D) and Figure 6 (a negotiation whose asker,
//! `targetPos`, runs in the other process, and whose mission is the other one's).
//!
//! The agents are those of `paper_scenarios.rs` (real time here: Zenoh needs a
//! multi-threaded runtime, so the clock cannot be paused). Each system records what
//! its own agents did: a constraint's sender is in one log, its states in the other.

#![cfg(feature = "zenoh")]

mod support;
#[path = "support/zenoh.rs"]
mod zenoh_support;

use std::time::Duration;

use roar_runtime::expr::build::*;
use roar_runtime::record::Event;
use roar_runtime::{
    AgentModel, ConstraintKind, Expr, LifeState, RecipeContext, RecipeDecl, TaskDecl, Update,
    Value, VarRef, recipe,
};
use support::*;
use zenoh_support::*;

fn is_true(agent: &str, v: &str) -> Expr {
    eq(var(agent, v), val(true))
}

fn int(ctx: &RecipeContext, v: &str) -> i64 {
    match ctx.get(v) {
        Some(Value::Int(i)) => i,
        _ => 0,
    }
}

// ----- Figure 4 ------------------------------------------------------------------

fn figure4_agents() -> (Vec<AgentModel>, Vec<AgentModel>) {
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
                recipe(|ctx: RecipeContext| async move {
                    ctx.set("ready", true).await?;
                    loop {
                        ctx.wait(is_true("map", "glitch")).await?;
                        ctx.set("ready", false).await?;
                        ctx.sleep(Duration::from_millis(150)).await?;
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
                recipe(|ctx: RecipeContext| async move {
                    ctx.ensure(is_true("camera", "on")).await?;
                    ctx.set("following", true).await?;
                    loop {
                        ctx.sleep(Duration::from_millis(20)).await?;
                        let steps = int(&ctx, "steps");
                        ctx.set("steps", steps + 1).await?;
                    }
                }),
            )
            .implements("track")
            .constrains("camera"),
        );
    let camera = AgentModel::new("camera").controllable("on", false);
    (vec![nav, follow], vec![map, camera])
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn figure_4_across_systems_a_temporary_failure_pauses_then_resumes_later_constraints() {
    let (here, there) = figure4_agents();
    let (a, b) = pair("figure-4", here, there).await;
    let mut mission = a
        .system
        .constrain(ConstraintKind::Make, is_true("nav", "done"))
        .expect("sent");
    eventually("follow steps", async || {
        matches!(a.system.value(&VarRef::new("follow", "steps")).await, Some(Value::Int(s)) if s >= 2)
    })
    .await;
    within("glitch", a.system.make(is_true("map", "glitch")))
        .await
        .expect("glitch is controllable");
    assert_eq!(
        within("nav done", mission.next_update()).await,
        Some(Update::Succeeded),
        "{}\n---\n{}",
        log(&a.system),
        log(&b.system)
    );
    let (c1, c2, c3) = (
        sent(&a.system, "map::ready == true"),
        sent(&a.system, "follow::following == true"),
        sent(&a.system, "camera::on == true"),
    );
    use LifeState::*;
    eventually("released", async || {
        b.system.recorder().states_of(c3).last() == Some(&Released)
            && b.system.recorder().states_of(c1).last() == Some(&Released)
    })
    .await;
    assert_eq!(
        b.system.recorder().states_of(c1),
        vec![Pending, Holding, TemporarilyFailed, HoldingAgain, Released]
    );
    assert_eq!(
        a.system.recorder().states_of(c2),
        vec![Pending, Holding, Paused, Holding, Released]
    );
    // Recursively, and in the other process: the constraint `follow` made is paused.
    assert_eq!(
        b.system.recorder().states_of(c3),
        vec![Pending, Holding, Paused, Holding, Released]
    );
    // While paused, `follow` made no progress.
    let (paused, resumed) = (
        seq_of(&a.system, c2, Paused),
        a.system
            .recorder()
            .records()
            .iter()
            .filter(
                |r| matches!(&r.event, Event::Transition { id, state: Holding, .. } if *id == c2),
            )
            .map(|r| r.seq)
            .max()
            .expect("resumed"),
    );
    let steps_while_paused = a
        .system
        .recorder()
        .records()
        .iter()
        .filter(|r| r.seq > paused && r.seq < resumed)
        .filter(|r| matches!(&r.event, Event::VariableSet { var, .. } if var == "follow::steps"))
        .count();
    assert_eq!(steps_while_paused, 0, "{}", log(&a.system));
    assert_no_leak(&a.system).await;
    assert_no_leak(&b.system).await;
}

// ----- Figure 5 ------------------------------------------------------------------

fn map_from(
    agent: &str,
    name: &str,
    source: &'static str,
    flag: &'static str,
    prefer: i64,
) -> RecipeDecl {
    RecipeDecl::new(
        name,
        recipe(move |ctx: RecipeContext| async move {
            ctx.ensure(is_true(source, flag)).await?;
            ctx.set("fresh", true).await?;
            loop {
                ctx.sleep(Duration::from_millis(10)).await?;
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

fn map_agent(name: &str) -> AgentModel {
    AgentModel::new(name)
        .readable("fresh", false)
        .task(TaskDecl::new("build").post(is_true(name, "fresh")))
}

fn sensor(
    name: &str,
    flag: &'static str,
    task: &str,
    recipe_name: &str,
    fails: bool,
) -> AgentModel {
    AgentModel::new(name)
        .readable(flag, false)
        .task(TaskDecl::new(task).post(is_true(name, flag)))
        .recipe(
            RecipeDecl::new(
                recipe_name,
                recipe(move |ctx: RecipeContext| async move {
                    ctx.set(flag, true).await?;
                    if fails {
                        ctx.sleep(Duration::from_millis(60)).await?;
                        return Err(ctx.fail("Overexposed"));
                    }
                    loop {
                        ctx.sleep(Duration::from_millis(10)).await?;
                    }
                }),
            )
            .implements(task)
            .end(recipe(move |ctx: RecipeContext| async move {
                ctx.set(flag, false).await
            })),
        )
}

fn reach(name: &str, map: &'static str, steps: u32, prefer: i64) -> RecipeDecl {
    RecipeDecl::new(
        name,
        recipe(move |ctx: RecipeContext| async move {
            ctx.ensure(is_true(map, "fresh")).await?;
            for _ in 0..steps {
                ctx.sleep(Duration::from_millis(20)).await?;
            }
            ctx.set("arrived", true).await
        }),
    )
    .implements("reach")
    .constrains(map)
    .prefer(prefer)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn figure_5_across_systems_the_error_context_makes_2dmap_take_laser2d() {
    let pos = AgentModel::new("pos")
        .readable("arrived", false)
        .task(TaskDecl::new("reach").post(is_true("pos", "arrived")))
        .recipe(reach("reach_3d", "3DMap", 20, 2).pre(no_failure()))
        .recipe(reach("reach_2d", "2DMap", 2, 1));
    let map3d =
        map_agent("3DMap").recipe(map_from("3DMap", "from_stereo", "stereo", "streaming", 0));
    let map2d = map_agent("2DMap")
        .recipe(map_from("2DMap", "from_stereo", "stereo", "streaming", 2))
        .recipe(map_from("2DMap", "from_laser", "laser2D", "scanning", 1));
    let stereo = sensor("stereo", "streaming", "stream", "capture", true);
    let laser = sensor("laser2D", "scanning", "scan", "sweep", false);
    let (a, b) = pair("figure-5", vec![pos, map3d, map2d], vec![stereo, laser]).await;

    within("arrive", a.system.make(is_true("pos", "arrived")))
        .await
        .expect("pos arrives through 2DMap and laser2D");

    assert_eq!(
        chosen(&a.system),
        pairs(&[
            ("pos", "reach_3d"),
            ("3DMap", "from_stereo"),
            ("pos", "reach_2d"),
            ("2DMap", "from_laser"),
        ]),
        "{}",
        log(&a.system)
    );
    assert_eq!(
        chosen(&b.system),
        pairs(&[("stereo", "capture"), ("laser2D", "sweep")])
    );
    let why_not_stereo = a
        .system
        .recorder()
        .records()
        .into_iter()
        .find_map(|r| match r.event {
            Event::RecipeChosen {
                recipe, rejected, ..
            } if r.agent == "2DMap" && recipe == "from_laser" => Some(rejected),
            _ => None,
        });
    assert_eq!(
        why_not_stereo,
        Some(vec![(
            "from_stereo".to_string(),
            "constrains failing agent stereo".to_string()
        )]),
        "the failure that crossed the wire is in 2DMap's context"
    );
    use LifeState::*;
    assert_eq!(
        b.system
            .recorder()
            .states_of(sent(&a.system, "stereo::streaming == true")),
        vec![Pending, Holding, TemporarilyFailed, Failed]
    );
    eventually("laser2D released", async || {
        b.system
            .recorder()
            .states_of(sent(&a.system, "laser2D::scanning == true"))
            == vec![Pending, Holding, Released]
    })
    .await;
    assert_eq!(
        within("read", b.system.value(&VarRef::new("3DMap", "fresh"))).await,
        Some(Value::Bool(false)),
        "end blocks ran (read from the other process)"
    );
    assert_no_leak(&a.system).await;
    assert_no_leak(&b.system).await;
}

// ----- Figure 6 ------------------------------------------------------------------

fn orientation(o: &str) -> Expr {
    eq(
        var("stereo", "orientation"),
        val(Value::enumeration("orientation", o)),
    )
}

fn figure6_agents() -> (Vec<AgentModel>, Vec<AgentModel>) {
    let moving = |name: &str, map: &'static str, prefer: i64| {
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
        .implements("navigate")
        .constrains(map)
        .prefer(prefer)
    };
    let pos = AgentModel::new("pos")
        .readable("moving", false)
        .task(TaskDecl::new("navigate").post(is_true("pos", "moving")))
        .recipe(moving("via_3DMap", "3DMap", 2))
        .recipe(moving("via_2DMap", "2DMap", 1));
    let needs = |agent: &str, name: &str, goal: Expr, flag: &'static str, on: &str| {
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
        .implements(agent)
        .constrains(on)
    };
    let map3d = AgentModel::new("3DMap")
        .readable("fresh", false)
        .task(TaskDecl::new("build3d").post(is_true("3DMap", "fresh")))
        .recipe(needs(
            "build3d",
            "stereo_forward",
            orientation("forward"),
            "fresh",
            "stereo",
        ));
    let map2d = AgentModel::new("2DMap")
        .readable("fresh", false)
        .task(TaskDecl::new("build2d").post(is_true("2DMap", "fresh")))
        .recipe(needs(
            "build2d",
            "laser",
            is_true("laser2D", "on"),
            "fresh",
            "laser2D",
        ));
    let target = AgentModel::new("targetPos")
        .readable("tracking", false)
        .task(TaskDecl::new("track").post(is_true("targetPos", "tracking")))
        .recipe(needs(
            "track",
            "stereo_on_target",
            orientation("target"),
            "tracking",
            "stereo",
        ));
    let stereo = AgentModel::new("stereo")
        .controllable("orientation", Value::enumeration("orientation", "down"));
    let laser = AgentModel::new("laser2D").controllable("on", false);
    (vec![pos, map3d, map2d, laser], vec![target, stereo])
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn figure_6_across_systems_pos_switches_to_2dmap_for_a_target_pos_in_the_other_process() {
    let (here, there) = figure6_agents();
    let (a, b) = pair("figure-6", here, there).await;
    let navigating = within("navigate", a.system.ensure(is_true("pos", "moving")))
        .await
        .expect("pos moves via 3DMap");
    // The other process's mission asks for tracking; targetPos negotiates with 3DMap
    // and pos, which run here.
    let tracking = within("track", b.system.ensure(is_true("targetPos", "tracking")))
        .await
        .expect("negotiated");
    let answers: Vec<(String, Option<String>)> = a
        .system
        .recorder()
        .records()
        .iter()
        .filter_map(|r| match &r.event {
            Event::NegotiationAnswered {
                asked, switched_to, ..
            } => Some((asked.clone(), switched_to.clone())),
            _ => None,
        })
        .collect();
    assert_eq!(
        answers,
        vec![
            ("3DMap".to_string(), None),
            ("pos".to_string(), Some("via_2DMap".to_string()))
        ],
        "{}",
        log(&a.system)
    );
    let asked: Vec<String> = b
        .system
        .recorder()
        .records()
        .iter()
        .filter_map(|r| match &r.event {
            Event::NegotiationAsked { asked, .. } if r.agent == "targetPos" => Some(asked.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(asked, vec!["3DMap".to_string(), "pos".to_string()]);
    use LifeState::*;
    let on_target = sent(&b.system, "stereo::orientation == orientation::target");
    assert_eq!(
        b.system.recorder().states_of(on_target),
        vec![Pending, Failed, Pending, Holding]
    );
    // Figure 6(d), seen from either process: both activities run.
    for system in [&a.system, &b.system] {
        let mut arrows: Vec<(String, String)> = within("live", system.live_constraints())
            .await
            .into_iter()
            .map(|c| (c.from, c.to))
            .collect();
        arrows.sort();
        assert_eq!(
            arrows,
            pairs(&[
                ("2DMap", "laser2D"),
                ("mission", "pos"),
                ("mission", "targetPos"),
                ("pos", "2DMap"),
                ("targetPos", "stereo"),
            ])
        );
    }
    assert_eq!(
        within(
            "read",
            a.system.value(&VarRef::new("stereo", "orientation"))
        )
        .await,
        Some(Value::enumeration("orientation", "target"))
    );
    within("release", navigating.release()).await;
    within("release", tracking.release()).await;
    assert_no_leak(&a.system).await;
    assert_no_leak(&b.system).await;
}
