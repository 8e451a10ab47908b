//! The readable timeline of a recording (docs/DESIGN.md, §7), on a small kitchen: who
//! asked what of whom, the plan, the recipe chosen and why the other was not, what
//! changed, and a "no plan" that names the pre-condition that does not hold with the
//! value it read. On the paused clock the text is the same on every run: snapshotted.

mod support;

use std::time::Duration;

use roar_runtime::expr::build::*;
use roar_runtime::{
    AgentModel, Domain, FailureKind, RecipeContext, RecipeDecl, System, TaskDecl, recipe, timeline,
};
use support::*;

/// A kettle boils on the plug (two seconds) or on gas, which it does not have.
fn kettle() -> AgentModel {
    AgentModel::new("kettle")
        .readable("hot", false)
        .readable("gas", false)
        .task(TaskDecl::new("boil").post(is_true("kettle", "hot")))
        .recipe(
            RecipeDecl::new(
                "on_gas",
                recipe(|ctx: RecipeContext| async move { ctx.set("hot", true).await }),
            )
            .implements("boil")
            .pre(is_true("kettle", "gas")),
        )
        .recipe(
            RecipeDecl::new(
                "on_plug",
                recipe(|ctx: RecipeContext| async move {
                    ctx.sleep(Duration::from_secs(2)).await?;
                    ctx.set("hot", true).await
                }),
            )
            .implements("boil"),
        )
}

/// A cook brews tea with hot water, and serves it in a cup it does not have.
fn cook() -> AgentModel {
    AgentModel::new("cook")
        .readable("tea", false)
        .readable("served", false)
        .readable("cups", 0i64)
        .task(TaskDecl::new("brew").post(is_true("cook", "tea")))
        .task(
            TaskDecl::new("serve")
                .pre(gt(var("cook", "cups"), val(0)))
                .post(is_true("cook", "served")),
        )
        .recipe(
            RecipeDecl::new(
                "steep",
                recipe(|ctx: RecipeContext| async move {
                    ctx.ensure(is_true("kettle", "hot")).await?;
                    ctx.sleep(Duration::from_secs(1)).await?;
                    ctx.set("tea", true).await
                }),
            )
            .implements("brew")
            .constrains("kettle"),
        )
        .recipe(
            RecipeDecl::new(
                "pour",
                recipe(|ctx: RecipeContext| async move { ctx.set("served", true).await }),
            )
            .implements("serve"),
        )
}

#[tokio::test(start_paused = true)]
async fn a_kitchen_reads_as_a_timeline_and_no_plan_names_the_pre_that_fails() {
    let system = System::new(Domain::new());
    system.spawn(kettle()).expect("valid model");
    system.spawn(cook()).expect("valid model");
    system
        .make(is_true("cook", "tea"))
        .await
        .expect("the cook brews with the kettle");
    let err = system
        .make(is_true("cook", "served"))
        .await
        .expect_err("no cup");
    let FailureKind::Unsatisfiable { reasons } = &err.kind else {
        panic!("expected no plan: {err}");
    };
    assert!(
        reasons
            .iter()
            .any(|r| r == "task `serve` needs `cook::cups > 0`, which is false (cook::cups = 0)"),
        "{err}"
    );
    assert_no_leak(&system).await;
    let text = system.recorder().timeline();
    // A recording read back from JSON lines reads the same.
    let mut json = Vec::new();
    system
        .recorder()
        .write_json_lines(&mut json)
        .expect("in memory");
    let records = roar_runtime::Recorder::read_json_lines(&String::from_utf8_lossy(&json))
        .expect("its own JSON");
    assert_eq!(timeline::timeline(&records), text);
    insta::assert_snapshot!(text);
}
