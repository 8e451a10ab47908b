//! The planner's node budget, per agent (docs/DESIGN.md, §3.1 step 3): a budget that
//! runs out fails the constraint with its own reason, never "no plan", and the default
//! budget plans what a tiny one cannot.

mod support;

use roar_runtime::expr::build::*;
use roar_runtime::logic::PlanOptions;
use roar_runtime::{
    AgentModel, Domain, Expr, FailureKind, RecipeContext, RecipeDecl, System, TaskDecl, Value,
    VarRef, recipe,
};
use support::*;

fn stage_is(k: i64) -> Expr {
    eq(var("arm", "stage"), val(k))
}

/// An arm that unfolds in three stages, one task (and one recipe) per stage: reaching
/// stage 3 needs a plan of three tasks.
fn arm() -> AgentModel {
    let mut model = AgentModel::new("arm").readable("stage", 0i64);
    for k in 0..3i64 {
        let task = format!("unfold{k}");
        model = model
            .task(TaskDecl::new(&task).pre(stage_is(k)).post(stage_is(k + 1)))
            .recipe(
                RecipeDecl::new(
                    &format!("unfold_joint{k}"),
                    recipe(move |ctx: RecipeContext| async move { ctx.set("stage", k + 1).await }),
                )
                .implements(&task),
            );
    }
    model
}

fn reasons(kind: &FailureKind) -> &[String] {
    match kind {
        FailureKind::Unsatisfiable { reasons } => reasons,
        other => panic!("expected unsatisfiable, got {other}"),
    }
}

#[tokio::test(start_paused = true)]
async fn a_budget_run_out_is_its_own_failure_not_no_plan() {
    let system = System::new(Domain::new());
    system.spawn(arm().planner_budget(1)).expect("valid model");
    let err = system
        .make(stage_is(3))
        .await
        .expect_err("one node cannot find a plan of three tasks");
    assert_eq!(
        err.kind,
        FailureKind::PlannerBudgetExhausted {
            budget: 1,
            explored: 1
        },
        "{err}"
    );
    assert_eq!(
        err.to_string(),
        "arm #1 `arm::stage == 3`: the planner's budget of 1 node was exhausted (1 node \
         explored) before it found a plan or proved there is none"
    );
    assert!(!err.to_string().contains("no plan"), "{err}");
    assert_eq!(
        system.value(&VarRef::new("arm", "stage")).await,
        Some(Value::Int(0)),
        "nothing ran"
    );
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn a_budget_raised_on_the_model_finds_the_plan_a_small_one_cut_short() {
    // Two nodes are not enough for three tasks; the user raises the agent's budget on
    // the model it spawns, and the same goal is planned.
    let system = System::new(Domain::new());
    system.spawn(arm().planner_budget(2)).expect("valid model");
    let err = system.make(stage_is(3)).await.expect_err("two nodes");
    assert!(
        matches!(
            err.kind,
            FailureKind::PlannerBudgetExhausted { budget: 2, .. }
        ),
        "{err}"
    );
    let system = System::new(Domain::new());
    let mut model = arm();
    model.planner_budget = 3;
    system.spawn(model).expect("valid model");
    system
        .make(stage_is(3))
        .await
        .expect("three nodes find the plan of three tasks");
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn the_default_budget_plans_and_a_goal_out_of_reach_says_no_plan() {
    assert_eq!(arm().planner_budget, PlanOptions::DEFAULT_MAX_NODES);
    let system = System::new(Domain::new());
    system.spawn(arm()).expect("valid model");
    system
        .make(stage_is(3))
        .await
        .expect("three tasks within the default budget");
    assert_eq!(
        system.value(&VarRef::new("arm", "stage")).await,
        Some(Value::Int(3))
    );
    let chosen = chosen(&system);
    assert_eq!(
        chosen,
        pairs(&[
            ("arm", "unfold_joint0"),
            ("arm", "unfold_joint1"),
            ("arm", "unfold_joint2")
        ])
    );
    // Beyond the last stage no task leads: that is "no plan", and not the budget.
    let err = system
        .make(stage_is(9))
        .await
        .expect_err("no task reaches stage 9");
    let reasons = reasons(&err.kind);
    assert!(reasons[0].starts_with("no plan"), "{err}");
    assert!(!err.to_string().contains("budget"), "{err}");
    assert_no_leak(&system).await;
}
