//! Pres and posts over other agents' variables: an agent plans with the live values
//! of every other agent's variable its tasks and recipes read, subscribed to before
//! it plans, without anything else priming it; the subscriptions end with it.

mod support;

use roar_runtime::expr::build::*;
use roar_runtime::{
    AgentModel, Domain, Expr, RecipeContext, RecipeDecl, System, TaskDecl, Value, VarRef, recipe,
};
use support::*;

/// `|a - b|` on ints.
fn domain() -> Domain {
    Domain::new().with_function("gap", |args| match args {
        [Value::Int(a), Value::Int(b)] => Ok(Value::Int((a - b).abs())),
        _ => Err("gap takes two ints".into()),
    })
}

fn within_reach() -> Expr {
    lt(
        call(
            "gap",
            vec![var("arm", "current"), var("objectPos", "location")],
        ),
        var("arm", "tolerance"),
    )
}

/// An arm at 5 that cannot move: `grab` applies when the object is within reach,
/// which only `objectPos` knows (`location`, where the mission may put it).
fn agents(location: i64) -> Vec<AgentModel> {
    let arm = AgentModel::new("arm")
        .readable("current", 5i64)
        .readable("tolerance", 1i64)
        .readable("holding", false)
        .task(
            TaskDecl::new("grab")
                .pre(within_reach())
                .post(is_true("arm", "holding")),
        )
        .recipe(
            RecipeDecl::new(
                "close_fingers",
                recipe(|ctx: RecipeContext| async move { ctx.set("holding", true).await }),
            )
            .implements("grab"),
        );
    let object = AgentModel::new("objectPos").controllable("location", location);
    vec![arm, object]
}

#[tokio::test(start_paused = true)]
async fn a_task_pre_on_another_agents_variable_is_planned_on_its_live_value() {
    let system = System::new(domain());
    for model in agents(5) {
        system.spawn(model).expect("valid model");
    }
    system
        .make(is_true("arm", "holding"))
        .await
        .unwrap_or_else(|err| panic!("grab applies: the object is within reach: {err}"));
    assert_eq!(
        system.value(&VarRef::new("arm", "holding")).await,
        Some(Value::Bool(true))
    );
    assert_no_leak(&system).await;
}

fn alive() -> usize {
    tokio::runtime::Handle::current()
        .metrics()
        .num_alive_tasks()
}

/// The tasks alive after the runtime has had 100 turns to run what is ready.
async fn quiet() -> usize {
    for _ in 0..100 {
        tokio::task::yield_now().await;
    }
    alive()
}

#[tokio::test(start_paused = true)]
async fn the_arm_follows_the_object_and_its_subscription_ends_with_it() {
    let system = System::new(domain());
    for model in agents(9) {
        system.spawn(model).expect("valid model");
    }
    let err = system
        .make(is_true("arm", "holding"))
        .await
        .expect_err("the object is out of reach and nothing moves the arm");
    assert!(
        matches!(err.kind, roar_runtime::FailureKind::Unsatisfiable { .. }),
        "{err}"
    );
    // The object comes within reach: the arm, subscribed, sees it move.
    system
        .make(eq(var("objectPos", "location"), val(5i64)))
        .await
        .expect("the mission puts the object down");
    system
        .make(is_true("arm", "holding"))
        .await
        .unwrap_or_else(|err| panic!("now within reach: {err}"));
    assert_no_leak(&system).await;
    // The two loops, and the arm's watch of objectPos, the agent it subscribed to.
    assert_eq!(quiet().await, 3, "{}", log(&system));
    assert!(system.stop("arm"));
    assert_eq!(
        quiet().await,
        1,
        "the arm's loop and its watch ended with it"
    );
}
