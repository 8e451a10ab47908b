//! Plans respect the constraints an agent holds (docs/DESIGN.md, §3.1 step 3): a plan
//! whose steps would make false an ensure the agent serves for someone else is not
//! chosen while another plan exists; when every plan breaks one, the new constraint
//! conflicts with the held one and goes to negotiation (§5), both named.

mod support;

use roar_runtime::expr::build::*;
use roar_runtime::{
    AgentModel, ConstraintId, Domain, Event, Expr, FailureKind, LifeState, RecipeContext,
    RecipeDecl, System, TaskDecl, Value, VarRef, recipe,
};
use support::*;

fn x_is(v: &str, k: i64) -> Expr {
    eq(var("x", v), val(k))
}

/// A recipe of `x` for `task` that sets its posts.
fn setting(task: &str, sets: &'static [(&'static str, i64)]) -> RecipeDecl {
    RecipeDecl::new(
        &format!("do_{task}"),
        recipe(move |ctx: RecipeContext| async move {
            for (v, k) in sets {
                ctx.set(v, *k).await?;
            }
            Ok(())
        }),
    )
    .implements(task)
}

/// `x` reaches `b == 1` by `short`, which also sets `a = 2`, or (`with_long_way`) by
/// `prepare` then `finish`, which leave `a` alone.
fn x(with_long_way: bool) -> AgentModel {
    let mut model = AgentModel::new("x")
        .readable("a", 1i64)
        .readable("b", 0i64)
        .readable("c", 0i64)
        .task(TaskDecl::new("short").post(x_is("b", 1)).post(x_is("a", 2)))
        .recipe(setting("short", &[("b", 1), ("a", 2)]));
    if with_long_way {
        model = model
            .task(TaskDecl::new("prepare").post(x_is("c", 1)))
            .task(TaskDecl::new("finish").pre(x_is("c", 1)).post(x_is("b", 1)))
            .recipe(setting("prepare", &[("c", 1)]))
            .recipe(setting("finish", &[("b", 1)]));
    }
    model
}

/// `guard` (agent A) ensures `x::a == 1` while it guards; with `alone`, it can also
/// guard without `x`, a recipe it prefers less.
fn guard(alone: bool) -> AgentModel {
    let guarding = || {
        recipe(|ctx: RecipeContext| async move {
            ctx.set("on", true).await?;
            // Guards until the mission releases it.
            ctx.wait(is_true("guard", "stop")).await
        })
    };
    let mut model = AgentModel::new("guard")
        .readable("on", false)
        .readable("stop", false)
        .task(TaskDecl::new("guarding").post(is_true("guard", "on")))
        .recipe(
            RecipeDecl::new(
                "through_x",
                recipe(|ctx: RecipeContext| async move {
                    ctx.ensure(x_is("a", 1)).await?;
                    ctx.set("on", true).await?;
                    ctx.wait(is_true("guard", "stop")).await
                }),
            )
            .implements("guarding")
            .constrains("x")
            .prefer(1),
        );
    if alone {
        model = model.recipe(RecipeDecl::new("alone", guarding()).implements("guarding"));
    }
    model
}

/// `user` (agent B) needs `x::b == 1`.
fn user() -> AgentModel {
    AgentModel::new("user")
        .readable("done", false)
        .task(TaskDecl::new("use_b").post(is_true("user", "done")))
        .recipe(
            RecipeDecl::new(
                "via_x",
                recipe(|ctx: RecipeContext| async move {
                    ctx.make(x_is("b", 1)).await?;
                    ctx.set("done", true).await
                }),
            )
            .implements("use_b")
            .constrains("x"),
        )
}

fn system(models: Vec<AgentModel>) -> System {
    let system = System::new(Domain::new());
    for model in models {
        system.spawn(model).expect("valid model");
    }
    system
}

/// The plans `x` made for `goal`, in order.
fn plans_for(system: &System, goal: &str) -> Vec<Vec<String>> {
    let ids = system.recorder().sent_with_goal(goal);
    let records = system.recorder().records();
    (records.iter())
        .filter_map(|r| match &r.event {
            Event::Planned { id, steps } if ids.contains(id) => Some(steps.clone()),
            _ => None,
        })
        .collect()
}

fn guards_a(system: &System) -> ConstraintId {
    sent(system, "x::a == 1")
}

#[tokio::test(start_paused = true)]
async fn the_cheapest_plan_is_taken_when_nothing_is_held() {
    let system = system(vec![x(true), user()]);
    system.make(is_true("user", "done")).await.expect("made");
    assert_eq!(plans_for(&system, "x::b == 1"), [["short"]]);
    assert_eq!(
        system.value(&VarRef::new("x", "a")).await,
        Some(Value::Int(2))
    );
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn a_plan_that_would_break_a_held_ensure_gives_way_to_a_longer_one() {
    let system = system(vec![x(true), guard(false), user()]);
    let guarding = system
        .ensure(is_true("guard", "on"))
        .await
        .expect("guard holds x::a == 1");
    system.make(is_true("user", "done")).await.expect("made");
    assert_eq!(plans_for(&system, "x::b == 1"), [["prepare", "finish"]]);
    assert_eq!(
        system.value(&VarRef::new("x", "a")).await,
        Some(Value::Int(1))
    );
    assert_eq!(
        system.recorder().states_of(guards_a(&system)),
        [LifeState::Pending, LifeState::Holding],
        "the held ensure never stopped holding: {}",
        log(&system)
    );
    guarding.release().await;
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn when_every_plan_breaks_a_held_ensure_the_conflict_is_negotiated_naming_both() {
    let system = system(vec![x(false), guard(false), user()]);
    let guarding = system
        .ensure(is_true("guard", "on"))
        .await
        .expect("guard holds x::a == 1");
    let err = system
        .make(is_true("user", "done"))
        .await
        .expect_err("guard cannot do without x");
    let held = guards_a(&system);
    let conflict = err
        .nodes()
        .into_iter()
        .find(|n| matches!(n.kind, FailureKind::Conflict { .. }))
        .unwrap_or_else(|| panic!("a conflict in the tree: {err}"));
    assert_eq!(conflict.agent, "x");
    assert_eq!(
        conflict.constraint.as_ref().map(|c| c.goal.as_str()),
        Some("x::b == 1"),
        "the new constraint is named: {err}"
    );
    let FailureKind::Conflict {
        with,
        with_goal,
        provenance,
        proof,
    } = &conflict.kind
    else {
        unreachable!()
    };
    assert_eq!((*with, with_goal.as_str()), (held, "x::a == 1"), "{err}");
    assert_eq!(proof, "every plan would make it false");
    let chain: Vec<&str> = provenance.iter().map(|l| l.agent.as_str()).collect();
    assert_eq!(chain, ["guard", "mission"]);
    assert_eq!(
        negotiation_answers(&system),
        [("guard".to_string(), None)],
        "user asked guard, which had no other way: {}",
        log(&system)
    );
    assert_eq!(
        system.value(&VarRef::new("x", "a")).await,
        Some(Value::Int(1)),
        "nothing broke the held ensure"
    );
    guarding.release().await;
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn a_negotiated_conflict_releases_the_held_ensure_and_the_cheap_plan_runs() {
    let system = system(vec![x(false), guard(true), user()]);
    let guarding = system
        .ensure(is_true("guard", "on"))
        .await
        .expect("guard holds x::a == 1");
    system
        .make(is_true("user", "done"))
        .await
        .expect("guard gives way: it guards alone");
    assert_eq!(
        negotiation_answers(&system),
        [("guard".to_string(), Some("alone".to_string()))]
    );
    assert_eq!(
        plans_for(&system, "x::b == 1").last().map(Vec::as_slice),
        Some(&["short".to_string()][..])
    );
    assert_eq!(
        system.value(&VarRef::new("x", "a")).await,
        Some(Value::Int(2))
    );
    guarding.release().await;
    assert_no_leak(&system).await;
}
