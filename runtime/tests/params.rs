//! Parametrised tasks (LANGUAGE.md §7.6) on the runtime: a goal shaped like a task's
//! post binds its parameter, the recipe reads it as a local, its `Pre` and the post
//! check see the bound value, and the records and the timeline show the binding.
//! A crane on a rail, on the paused clock.

use std::time::Duration;

use roar_runtime::expr::build::*;
use roar_runtime::{
    AgentModel, Domain, Event, Expr, FailureKind, ModelError, RecipeContext, RecipeDecl, System,
    TaskDecl, Value, VarRef, recipe,
};

fn gap(a: Expr, b: Expr) -> Expr {
    call("gap", vec![a, b])
}

fn domain() -> Domain {
    Domain::new().with_function("gap", |args: &[Value]| {
        let (Some(a), Some(b)) = (args[0].number(), args[1].number()) else {
            return Err("gap takes two numbers".to_string());
        };
        Ok(Value::Double((a - b).abs()))
    })
}

/// `crane`: `goto(double x)`, pre `x >= 0.0` (on the rail), post
/// `gap(position, x) < 0.5`; its recipe `drive` moves one metre every 100 ms towards
/// the parameter it reads from its context. `park` needs the crane near `dock`.
fn crane() -> AgentModel {
    let position = || var("crane", "position");
    AgentModel::new("crane")
        .readable("position", 0.0)
        .readable("dock", 3.0)
        .readable("parked", false)
        .task(
            TaskDecl::new("goto")
                .param("x")
                .pre(ge(hole("x"), val(0.0)))
                .post(lt(gap(position(), hole("x")), val(0.5))),
        )
        .task(
            TaskDecl::new("park")
                .pre(lt(gap(position(), var("crane", "dock")), val(0.5)))
                .post(eq(var("crane", "parked"), val(true))),
        )
        .recipe(
            RecipeDecl::new(
                "drive",
                recipe(|ctx: RecipeContext| async move {
                    let Some(Value::Double(x)) = ctx.param("x").cloned() else {
                        return Err(ctx.fail("NoTarget"));
                    };
                    loop {
                        let Some(Value::Double(at)) = ctx.get("position") else {
                            return Err(ctx.fail("NoTarget"));
                        };
                        if (at - x).abs() < 0.5 {
                            return Ok(());
                        }
                        ctx.sleep(Duration::from_millis(100)).await?;
                        ctx.set("position", at + (x - at).signum()).await?;
                    }
                }),
            )
            .implements("goto")
            // The recipe's `Pre` sees the parameter too: no drive beyond 10 m.
            .pre(lt(hole("x"), val(10.0))),
        )
        .recipe(
            RecipeDecl::new(
                "brake",
                recipe(|ctx: RecipeContext| async move { ctx.set("parked", true).await }),
            )
            .implements("park"),
        )
}

fn planned(system: &System) -> Vec<Vec<String>> {
    (system.recorder().records().into_iter())
        .filter_map(|r| match r.event {
            Event::Planned { steps, .. } => Some(steps),
            _ => None,
        })
        .collect()
}

#[tokio::test(start_paused = true)]
async fn a_goal_shaped_like_the_post_runs_the_task_with_its_parameter_bound() {
    let system = System::new(domain());
    system.spawn(crane()).expect("valid model");
    let start = tokio::time::Instant::now();
    system
        .make(lt(gap(var("crane", "position"), val(4.0)), val(0.5)))
        .await
        .expect("goto(x = 4.0)");
    assert_eq!(
        start.elapsed(),
        Duration::from_millis(400),
        "four metres at one per 100 ms: the recipe read x = 4.0"
    );
    assert_eq!(
        system.value(&VarRef::new("crane", "position")).await,
        Some(Value::Double(4.0))
    );
    assert_eq!(planned(&system), vec![vec!["goto(x = 4.0)".to_string()]]);
    let timeline = system.recorder().timeline();
    assert!(
        timeline.contains("planned: goto(x = 4.0)"),
        "the timeline shows the binding:\n{timeline}"
    );
}

#[tokio::test(start_paused = true)]
async fn a_pre_of_another_task_binds_the_parameter_to_a_variable_read_when_the_step_starts() {
    let system = System::new(domain());
    system.spawn(crane()).expect("valid model");
    system
        .make(eq(var("crane", "parked"), val(true)))
        .await
        .expect("goto(x = crane::dock), then park");
    assert_eq!(
        planned(&system),
        vec![vec![
            "goto(x = crane::dock)".to_string(),
            "park".to_string()
        ]]
    );
    assert_eq!(
        system.value(&VarRef::new("crane", "position")).await,
        Some(Value::Double(3.0))
    );
}

#[tokio::test(start_paused = true)]
async fn bound_pres_decide_a_plan_and_a_recipe() {
    let system = System::new(domain());
    system.spawn(crane()).expect("valid model");
    // Off the rail: the task's bound pre `-2.0 >= 0.0` is false, no plan.
    let failure = system
        .make(lt(gap(var("crane", "position"), val(-2.0)), val(0.5)))
        .await
        .expect_err("x = -2.0 is off the rail");
    assert!(
        matches!(failure.kind, FailureKind::Unsatisfiable { .. }),
        "{failure}"
    );
    // On the rail but beyond the recipe's `Pre`: the plan runs out of recipes.
    let failure = system
        .make(lt(gap(var("crane", "position"), val(12.0)), val(0.5)))
        .await
        .expect_err("no recipe drives to 12 m");
    let text = failure.to_string();
    assert!(
        text.contains("no recipe left for task goto") && text.contains("12.0 < 10.0"),
        "the recipe's bound Pre is named: {text}"
    );
    assert_eq!(
        system.value(&VarRef::new("crane", "position")).await,
        Some(Value::Double(0.0)),
        "nothing moved"
    );
}

#[tokio::test(start_paused = true)]
async fn a_goal_that_binds_no_parameter_has_no_plan_and_a_bad_task_is_refused() {
    let system = System::new(domain());
    system.spawn(crane()).expect("valid model");
    // `< 2.0` is not the post's `< 0.5`: matching binds nothing.
    let failure = system
        .make(lt(gap(var("crane", "position"), val(4.0)), val(2.0)))
        .await
        .expect_err("nothing binds x");
    assert!(
        matches!(failure.kind, FailureKind::Unsatisfiable { .. }),
        "{failure}"
    );
    let bad = AgentModel::new("bad").readable("position", 0.0).task(
        TaskDecl::new("goto")
            .param("x")
            .post(lt(var("bad", "position"), val(1.0))),
    );
    assert!(matches!(
        System::new(domain()).spawn(bad),
        Err(ModelError::BadTask { .. })
    ));
}

#[tokio::test(start_paused = true)]
async fn a_controllable_a_parametrised_task_posts_is_planned_not_assigned() {
    let target = || var("aimer", "target");
    let aimer = AgentModel::new("aimer")
        .controllable("target", 0)
        .readable("aims", 0)
        .task(
            TaskDecl::new("aim")
                .param("t")
                .post(eq(target(), hole("t"))),
        )
        .recipe(
            RecipeDecl::new(
                "turn",
                recipe(|ctx: RecipeContext| async move {
                    let t = ctx.param("t").cloned().unwrap_or(Value::Int(-1));
                    ctx.set("aims", 1).await?;
                    ctx.set("target", t).await
                }),
            )
            .implements("aim"),
        );
    let system = System::new(Domain::new());
    system.spawn(aimer).expect("valid model");
    system.make(eq(target(), val(5))).await.expect("aim(t = 5)");
    assert_eq!(planned(&system), vec![vec!["aim(t = 5)".to_string()]]);
    assert_eq!(
        system.value(&VarRef::new("aimer", "aims")).await,
        Some(Value::Int(1)),
        "the task ran: `target` was not assigned directly"
    );
}
