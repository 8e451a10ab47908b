//! A recipe's `Post` is what it promises (LANGUAGE.md §7): after its body, every atom
//! of it must hold, the task's post-conditions and the recipe's own extras, or the
//! recipe has failed, the atom and the recipe named, and the agent chooses another.

mod support;

use roar_runtime::expr::build::*;
use roar_runtime::record::Event;
use roar_runtime::{
    AgentModel, Domain, Expr, FailureKind, RecipeContext, RecipeDecl, System, TaskDecl, Value,
    VarRef, recipe,
};
use support::*;

fn extra_is_7() -> Expr {
    eq(var("a", "extra"), val(7i64))
}

/// `finish` posts `done`; `sloppy` promises `extra == 7` too but only sets `done`;
/// `careful` keeps both promises.
fn agent(with_careful: bool) -> AgentModel {
    let promise = |r: RecipeDecl| {
        r.implements("finish")
            .post(is_true("a", "done"))
            .post(extra_is_7())
    };
    let model = AgentModel::new("a")
        .readable("done", false)
        .readable("extra", 0i64)
        .task(TaskDecl::new("finish").post(is_true("a", "done")))
        .recipe(
            promise(RecipeDecl::new(
                "sloppy",
                recipe(|ctx: RecipeContext| async move { ctx.set("done", true).await }),
            ))
            .prefer(1),
        );
    if !with_careful {
        return model;
    }
    model.recipe(promise(RecipeDecl::new(
        "careful",
        recipe(|ctx: RecipeContext| async move {
            ctx.set("extra", 7i64).await?;
            ctx.set("done", true).await
        }),
    )))
}

/// Every recipe that ended, with its failure.
fn ended(system: &System) -> Vec<(String, Option<FailureKind>)> {
    system
        .recorder()
        .records()
        .into_iter()
        .filter_map(|r| match r.event {
            Event::RecipeEnded {
                recipe, failure, ..
            } => Some((recipe, failure.map(|f| f.kind.clone()))),
            _ => None,
        })
        .collect()
}

fn missed_by_sloppy() -> FailureKind {
    FailureKind::PostConditionNotReached {
        post: "a::extra == 7".into(),
        recipe: Some("sloppy".into()),
    }
}

#[tokio::test(start_paused = true)]
async fn a_recipe_post_not_reached_fails_it_and_names_atom_and_recipe() {
    let system = System::new(Domain::new());
    system.spawn(agent(false)).expect("valid model");
    // The goal holds once sloppy has set `done`, so the make is answered; the recipe
    // still broke its promise, and failed.
    system
        .make(is_true("a", "done"))
        .await
        .expect("the goal holds after sloppy's body");
    assert_eq!(
        ended(&system),
        [("sloppy".into(), Some(missed_by_sloppy()))]
    );
    let failure = system
        .recorder()
        .records()
        .into_iter()
        .find_map(|r| match r.event {
            Event::RecipeEnded { failure, .. } => failure,
            _ => None,
        })
        .expect("sloppy failed");
    assert_eq!(
        failure.to_string(),
        "a task finish recipe sloppy: post-condition of recipe `sloppy` not reached: \
         `a::extra == 7`"
    );
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn a_recipe_post_reached_succeeds_and_another_recipe_keeps_the_promise() {
    let system = System::new(Domain::new());
    system.spawn(agent(true)).expect("valid model");
    system
        .make(is_true("a", "done"))
        .await
        .expect("careful keeps both promises");
    assert_eq!(
        ended(&system),
        [
            ("sloppy".into(), Some(missed_by_sloppy())),
            ("careful".into(), None)
        ]
    );
    assert_eq!(
        system.value(&VarRef::new("a", "extra")).await,
        Some(Value::Int(7))
    );
    assert_no_leak(&system).await;
}
