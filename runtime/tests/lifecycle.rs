//! The basic life cycle: make, ensure, planning through recipes, controllable
//! assignment, post-condition checks, monitoring and repair, and release.

mod support;

use std::time::Duration;

use roar_runtime::expr::build::*;
use roar_runtime::{
    AgentModel, Domain, FailureKind, LifeState, RecipeContext, RecipeDecl, System, TaskDecl, Value,
    VarRef, recipe,
};
use support::*;

#[tokio::test(start_paused = true)]
async fn make_plans_init_then_move_and_assigns_controllables() {
    let system = System::new(Domain::new());
    system.spawn(locomotion()).expect("valid model");
    system
        .make(eq(var("loco", "goal"), val(5)))
        .await
        .expect("goal is controllable");
    let start = tokio::time::Instant::now();
    system
        .make(eq(var("loco", "goal"), var("loco", "pos")))
        .await
        .expect("reachable");
    assert_eq!(
        start.elapsed(),
        Duration::from_millis(50),
        "five steps of 10 ms on the paused clock"
    );
    assert_eq!(
        system.value(&VarRef::new("loco", "pos")).await,
        Some(Value::Int(5))
    );
    assert_eq!(
        system.value(&VarRef::new("loco", "init")).await,
        None,
        "private variables stay private"
    );
    let plans: Vec<Vec<String>> = system
        .recorder()
        .records()
        .into_iter()
        .filter_map(|r| match r.event {
            roar_runtime::Event::Planned { steps, .. } => Some(steps),
            _ => None,
        })
        .collect();
    assert_eq!(
        plans,
        vec![
            vec!["set goal 5".to_string()],
            vec!["init".to_string(), "move".to_string()]
        ]
    );
    assert_eq!(
        states(&system, "loco::goal == loco::pos"),
        vec![LifeState::Pending, LifeState::Succeeded]
    );
    assert_eq!(
        chosen(&system),
        pairs(&[("loco", "initialise"), ("loco", "step")])
    );
    // Already true: accepted at once, without a plan.
    system
        .make(eq(var("loco", "pos"), val(5)))
        .await
        .expect("already holds");
    assert_eq!(
        states(&system, "loco::pos == 5"),
        vec![LifeState::Pending, LifeState::Succeeded]
    );
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn unsatisfiable_goals_fail_with_reasons_and_unknown_agents_are_rejected() {
    let system = System::new(Domain::new());
    system.spawn(locomotion()).expect("valid model");
    let err = system
        .make(eq(var("loco", "pos"), val(7)))
        .await
        .expect_err("pos is readable, no task sets it to 7");
    assert!(
        matches!(err.kind, FailureKind::Unsatisfiable { .. }),
        "{err}"
    );
    assert_eq!(
        err.to_string(),
        "loco #1 `loco::pos == 7`: unsatisfiable: no plan (4 nodes explored); every reachable state \
         explored, the tasks never apply; task `move` needs `loco::goal != loco::pos`, which is \
         false (loco::goal = 0, loco::pos = 0)"
    );
    let err = system
        .make(eq(var("nobody", "x"), val(1)))
        .await
        .expect_err("no such agent");
    assert!(err.to_string().contains("unknown agent `nobody`"), "{err}");
    assert!(system.spawn(locomotion()).is_err(), "one agent per name");
    assert_no_leak(&system).await;
}

/// A recipe that ends without making its task's post-condition true has failed.
#[tokio::test(start_paused = true)]
async fn a_recipe_that_misses_its_post_condition_fails_and_the_next_is_chosen() {
    let done = || eq(var("a", "done"), val(true));
    let model = AgentModel::new("a")
        .readable("done", false)
        .task(TaskDecl::new("finish").post(done()))
        .recipe(
            RecipeDecl::new("lazy", recipe(|_ctx: RecipeContext| async move { Ok(()) }))
                .implements("finish")
                .prefer(5),
        )
        .recipe(
            RecipeDecl::new(
                "diligent",
                recipe(|ctx: RecipeContext| async move { ctx.set("done", true).await }),
            )
            .implements("finish"),
        );
    let system = System::new(Domain::new());
    system.spawn(model).expect("valid model");
    system.make(done()).await.expect("diligent reaches it");
    assert_eq!(chosen(&system), pairs(&[("a", "lazy"), ("a", "diligent")]));
    let ended: Vec<Option<FailureKind>> = system
        .recorder()
        .records()
        .into_iter()
        .filter_map(|r| match r.event {
            roar_runtime::Event::RecipeEnded { failure, .. } => {
                Some(failure.map(|f| f.kind.clone()))
            }
            _ => None,
        })
        .collect();
    assert_eq!(
        ended,
        vec![
            Some(FailureKind::PostConditionNotReached {
                post: "a::done == true".into(),
                recipe: None,
            }),
            None
        ]
    );
    assert_no_leak(&system).await;
}

/// An ensure is monitored: when it turns false the agent repairs it and says so.
#[tokio::test(start_paused = true)]
async fn an_ensure_is_monitored_and_repaired() {
    let lit = || eq(var("lamp", "lit"), val(true));
    let power = |b: bool| eq(var("lamp", "power"), val(b));
    let model = AgentModel::new("lamp")
        .readable("lit", false)
        .controllable("power", true)
        .task(TaskDecl::new("light").post(lit()))
        .task(TaskDecl::new("cut").post(power(false)))
        .recipe(
            RecipeDecl::new(
                "switch_on",
                recipe(move |ctx: RecipeContext| async move {
                    ctx.wait(eq(var("lamp", "power"), val(true))).await?;
                    ctx.sleep(Duration::from_millis(5)).await?;
                    ctx.set("lit", true).await
                }),
            )
            .implements("light"),
        )
        .recipe(
            RecipeDecl::new(
                "pull_the_plug",
                recipe(|ctx: RecipeContext| async move {
                    ctx.set("power", false).await?;
                    ctx.set("lit", false).await
                }),
            )
            .implements("cut"),
        );
    let system = System::new(Domain::new());
    system.spawn(model).expect("valid model");
    let mut held = system.ensure(lit()).await.expect("lights up");
    // A power cut: the ensure fails temporarily, the repair waits for the power.
    system
        .make(power(false))
        .await
        .expect("the plug can be pulled");
    assert_eq!(
        held.next_update().await,
        Some(roar_runtime::Update::TemporarilyFailed)
    );
    tokio::time::sleep(Duration::from_millis(100)).await;
    system.make(power(true)).await.expect("assignable");
    assert_eq!(
        held.next_update().await,
        Some(roar_runtime::Update::HoldingAgain)
    );
    let id = held.id();
    held.release().await;
    assert_eq!(
        system.recorder().states_of(id),
        vec![
            LifeState::Pending,
            LifeState::Holding,
            LifeState::TemporarilyFailed,
            LifeState::HoldingAgain,
            LifeState::Released
        ]
    );
    assert_eq!(
        chosen(&system),
        pairs(&[
            ("lamp", "switch_on"),
            ("lamp", "pull_the_plug"),
            ("lamp", "switch_on")
        ])
    );
    assert_no_leak(&system).await;
}

/// A map agent whose `survey` recipe first makes a sub-goal of its own (`isEmpty ==
/// true`, LANGUAGE.md §8: no other agent named), then fills the map. Its `clear` task's
/// post is written `true == isEmpty`, the other way round from the requests.
fn map_with_sub_goal() -> AgentModel {
    let empty = |b: bool| eq(var("map", "isEmpty"), val(b));
    AgentModel::new("map")
        .controllable("isEmpty", false)
        .readable("surveyed", false)
        .task(
            TaskDecl::new("clear")
                .pre(empty(false))
                .post(eq(val(true), var("map", "isEmpty"))),
        )
        .task(TaskDecl::new("survey").post(eq(var("map", "surveyed"), val(true))))
        .recipe(
            RecipeDecl::new(
                "wipe",
                recipe(|ctx: RecipeContext| async move { ctx.set("isEmpty", true).await }),
            )
            .implements("clear"),
        )
        .recipe(
            RecipeDecl::new(
                "fresh_survey",
                recipe(|ctx: RecipeContext| async move {
                    ctx.make(eq(var("map", "isEmpty"), val(true))).await?;
                    ctx.set("isEmpty", false).await?;
                    ctx.set("surveyed", true).await
                }),
            )
            .implements("survey"),
        )
}

#[tokio::test(start_paused = true)]
async fn a_sub_goal_on_the_agent_itself_stays_symbolic_and_a_reversed_post_is_a_task() {
    let system = System::new(Domain::new());
    system.spawn(map_with_sub_goal()).expect("valid model");
    system
        .make(eq(var("map", "surveyed"), val(true)))
        .await
        .expect("the sub-goal is planned, not snapshotted into `false == true`");
    assert_eq!(
        states(&system, "map::isEmpty == true"),
        vec![LifeState::Pending, LifeState::Succeeded]
    );
    assert_eq!(
        chosen(&system),
        pairs(&[("map", "fresh_survey"), ("map", "wipe")]),
        "`clear` (post written `true == isEmpty`) runs instead of a direct assignment"
    );
    assert_eq!(
        system.value(&VarRef::new("map", "surveyed")).await,
        Some(Value::Bool(true))
    );
    assert_no_leak(&system).await;
}
