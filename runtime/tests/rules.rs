//! The domain's rules at run time (LANGUAGE.md §6): an agent's model carries the rules
//! that name its vocabulary, and its decisions reason with them. A symmetry rule makes
//! a task's pre hold after a task whose post is written the other way round; an
//! inconsistency rule refuses a constraint that contradicts a held one, the rule named
//! in the failure.

mod support;

use roar_runtime::expr::build::*;
use roar_runtime::model::ModelError;
use roar_runtime::{
    AgentModel, Domain, Expr, FailureKind, RecipeContext, RecipeDecl, RuleDecl, System, TaskDecl,
    Value, VarRef, recipe,
};
use support::*;

/// `gap(a, b) < d`.
fn gap_below(a: Expr, b: Expr, d: Expr) -> Expr {
    lt(call("gap", vec![a, b]), d)
}

/// `|a - b|` on ints.
fn domain() -> Domain {
    Domain::new().with_function("gap", |args| match args {
        [Value::Int(a), Value::Int(b)] => Ok(Value::Int((a - b).abs())),
        _ => Err("gap takes two ints".into()),
    })
}

/// `symmetry: gap(A, B) < D |- gap(B, A) < D`.
fn symmetry() -> RuleDecl {
    RuleDecl::new("symmetry")
        .premise(gap_below(hole("A"), hole("B"), hole("D")))
        .conclusion(gap_below(hole("B"), hole("A"), hole("D")))
}

/// A gripper whose `approach` posts `gap(target, current) < 1` and whose `grab` needs
/// `gap(current, target) < 1`: the same fact, written the other way round.
fn gripper() -> AgentModel {
    let (current, target) = (var("gripper", "current"), var("gripper", "target"));
    AgentModel::new("gripper")
        .readable("current", 0i64)
        .readable("target", 5i64)
        .readable("holding", false)
        .task(TaskDecl::new("approach").post(gap_below(target.clone(), current.clone(), val(1))))
        .task(
            TaskDecl::new("grab")
                .pre(gap_below(current, target, val(1)))
                .post(is_true("gripper", "holding")),
        )
        .recipe(
            RecipeDecl::new(
                "move_to_target",
                recipe(|ctx: RecipeContext| async move { ctx.set("current", 5i64).await }),
            )
            .implements("approach"),
        )
        .recipe(
            RecipeDecl::new(
                "close_fingers",
                recipe(|ctx: RecipeContext| async move { ctx.set("holding", true).await }),
            )
            .implements("grab"),
        )
}

#[tokio::test(start_paused = true)]
async fn a_symmetry_rule_makes_a_task_pre_hold() {
    let without = System::new(domain());
    without.spawn(gripper()).expect("valid model");
    let err = without
        .make(is_true("gripper", "holding"))
        .await
        .expect_err("without the rule, grab never applies after approach");
    assert!(
        matches!(err.kind, FailureKind::Unsatisfiable { .. }),
        "{err}"
    );

    let system = System::new(domain());
    system
        .spawn(gripper().rule(symmetry()))
        .expect("valid model");
    system
        .make(is_true("gripper", "holding"))
        .await
        .unwrap_or_else(|err| panic!("the rule lets grab follow approach: {err}"));
    assert_eq!(
        system.value(&VarRef::new("gripper", "current")).await,
        Some(Value::Int(5)),
        "approach ran before grab"
    );
    assert_no_leak(&system).await;
}

/// A hatch that may be open or locked, never both at once.
fn hatch() -> AgentModel {
    AgentModel::new("hatch")
        .controllable("open", false)
        .controllable("locked", false)
}

fn never_both() -> RuleDecl {
    RuleDecl::new("never_both")
        .premise(is_true("hatch", "open"))
        .premise(is_true("hatch", "locked"))
}

#[tokio::test(start_paused = true)]
async fn an_inconsistency_rule_refuses_a_constraint_and_is_named() {
    let without = System::new(Domain::new());
    without.spawn(hatch()).expect("valid model");
    let _open = without
        .ensure(is_true("hatch", "open"))
        .await
        .expect("open");
    without
        .make(is_true("hatch", "locked"))
        .await
        .expect("without the rule, nothing forbids locking an open hatch");

    let system = System::new(Domain::new());
    system
        .spawn(hatch().rule(never_both()))
        .expect("valid model");
    let open = system.ensure(is_true("hatch", "open")).await.expect("open");
    let err = system
        .make(is_true("hatch", "locked"))
        .await
        .expect_err("the rule forbids locking an open hatch");
    let FailureKind::Conflict {
        with,
        with_goal,
        proof,
        ..
    } = &err.kind
    else {
        panic!("expected a conflict, got {err}");
    };
    assert_eq!(*with, open.id());
    assert_eq!(with_goal, "hatch::open == true");
    assert_eq!(
        proof,
        "rule `never_both` forbids hatch::open == true, hatch::locked == true together"
    );
    assert!(
        err.to_string().ends_with(&format!(
            "`hatch::locked == true`: conflict with {with} `hatch::open == true`, held for \
             mission: {proof}"
        )),
        "{err}"
    );
    assert_eq!(
        system.value(&VarRef::new("hatch", "locked")).await,
        Some(Value::Bool(false)),
        "the refused constraint changed nothing"
    );
    open.release().await;
    assert_no_leak(&system).await;
}

#[test]
fn a_rule_whose_conclusion_binds_nothing_is_refused_at_spawn() {
    let bad = RuleDecl::new("anything")
        .premise(is_true("hatch", "open"))
        .conclusion(eq(hole("X"), val(1)));
    let err = hatch()
        .rule(bad)
        .validate()
        .expect_err("X is bound by no premise");
    assert_eq!(
        err,
        ModelError::BadRule {
            agent: "hatch".into(),
            rule: "anything".into(),
            reason: "the logic variable `X` of a conclusion appears in no premise".into(),
        }
    );
}
