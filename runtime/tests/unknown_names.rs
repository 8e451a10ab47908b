//! A term that names an agent, a variable, a field or a function that does not exist,
//! or puts together values of types that cannot go together, is refused at once with
//! the nearest name (docs/DESIGN.md, §3.1 step 0): by the mission, by a recipe, and
//! nothing is left waiting, served or subscribed to for it.

mod support;

use std::sync::Arc;
use std::time::Duration;

use roar_runtime::expr::build::*;
use roar_runtime::{
    AgentModel, Domain, Event, Expr, Failure, FailureKind, NameKind, RecipeContext, RecipeDecl,
    System, TaskDecl, Value, VarRef, recipe,
};
use support::*;

fn pose(fields: &[(&str, f64)]) -> Value {
    let fields: Vec<(Arc<str>, Value)> = fields
        .iter()
        .map(|(n, v)| (Arc::from(*n), Value::Double(*v)))
        .collect();
    Value::Struct {
        ty: "Pose".into(),
        fields: fields.into(),
    }
}

/// A gripper with a bool, an int and a struct variable.
fn arm() -> AgentModel {
    AgentModel::new("arm")
        .controllable("holding", false)
        .readable("stage", 0i64)
        .readable("pose", pose(&[("x", 0.0), ("y", 0.0)]))
}

/// An agent whose one recipe makes `goal` of the arm.
fn hand(goal: Expr) -> AgentModel {
    let goal = Arc::new(goal);
    AgentModel::new("hand")
        .controllable("ready", false)
        .task(TaskDecl::new("grip").post(eq(var("hand", "ready"), val(true))))
        .recipe(
            RecipeDecl::new(
                "grip_with_arm",
                recipe(move |ctx: RecipeContext| {
                    let goal = goal.clone();
                    async move {
                        ctx.make((*goal).clone()).await?;
                        ctx.set("ready", true).await
                    }
                }),
            )
            .implements("grip"),
        )
}

/// The mission's make of `goal`, which must fail without the clock moving: a make
/// left waiting would see the paused clock jump to the timeout.
async fn refused(system: &System, goal: Expr) -> Failure {
    let start = tokio::time::Instant::now();
    let answer = tokio::time::timeout(Duration::from_secs(3600), system.make(goal))
        .await
        .expect("refused at once, not left waiting");
    assert_eq!(start.elapsed(), Duration::ZERO, "no time passed");
    answer.expect_err("the goal is refused")
}

fn unknown(what: NameKind, name: &str, nearest: Option<&str>) -> FailureKind {
    FailureKind::UnknownName {
        what,
        name: name.into(),
        nearest: nearest.map(str::to_string),
    }
}

/// Nothing lives and nothing was recorded for the refused goals: the mission refuses
/// them before sending.
async fn nothing_left(system: &System) {
    assert_no_leak(system).await;
    assert!(system.recorder().records().is_empty(), "{}", log(system));
}

#[tokio::test(start_paused = true)]
async fn an_unknown_agent_is_refused_with_the_nearest_name() {
    let system = System::new(Domain::new());
    system.spawn(arm()).expect("valid model");
    let err = refused(&system, eq(var("armm", "holding"), val(true))).await;
    assert_eq!(
        err.kind,
        unknown(NameKind::Agent, "armm", Some("arm")),
        "{err}"
    );
    assert_eq!(
        err.to_string(),
        "mission #1 `armm::holding == true`: unknown agent `armm`; did you mean `arm`?"
    );
    // A third agent read by the goal, not only its target.
    let err = refused(&system, eq(var("arm", "stage"), var("conveyor", "stage"))).await;
    assert_eq!(err.kind, unknown(NameKind::Agent, "conveyor", None));
    nothing_left(&system).await;
}

#[tokio::test(start_paused = true)]
async fn a_get_of_an_unknown_agent_or_variable_is_refused_with_the_nearest_name() {
    let system = System::new(Domain::new());
    system.spawn(arm()).expect("valid model");
    let start = tokio::time::Instant::now();
    let err = system
        .get(&VarRef::new("arm", "holdng"))
        .await
        .expect_err("no such variable");
    assert_eq!(
        err.kind,
        unknown(NameKind::Variable, "arm::holdng", Some("arm::holding")),
        "{err}"
    );
    let err = system
        .get(&VarRef::new("armm", "holding"))
        .await
        .expect_err("no such agent");
    assert_eq!(err.kind, unknown(NameKind::Agent, "armm", Some("arm")));
    assert_eq!(start.elapsed(), Duration::ZERO, "answered at once");
    let known = system.get(&VarRef::new("arm", "holding")).await;
    assert_eq!(known.expect("a variable of arm"), Some(Value::Bool(false)));
    nothing_left(&system).await;
}

#[tokio::test(start_paused = true)]
async fn an_unknown_variable_is_refused_with_the_nearest_name() {
    let system = System::new(Domain::new());
    system.spawn(arm()).expect("valid model");
    let err = refused(&system, eq(var("arm", "holdng"), val(true))).await;
    assert_eq!(
        err.kind,
        unknown(NameKind::Variable, "arm::holdng", Some("arm::holding")),
        "{err}"
    );
    assert!(
        err.to_string()
            .ends_with("unknown variable `arm::holdng`; did you mean `arm::holding`?"),
        "{err}"
    );
    let err = refused(&system, is_true("arm", "speed")).await;
    assert_eq!(err.kind, unknown(NameKind::Variable, "arm::speed", None));
    nothing_left(&system).await;
}

#[tokio::test(start_paused = true)]
async fn an_unknown_field_or_function_is_refused_with_the_nearest_name() {
    let system = System::new(Domain::new().with_function("reach", |_| Ok(Value::Bool(true))));
    system.spawn(arm()).expect("valid model");
    let err = refused(&system, eq(field(var("arm", "pose"), "xx"), val(1.0))).await;
    assert_eq!(
        err.kind,
        unknown(NameKind::Field, "arm::pose.xx", Some("arm::pose.x")),
        "{err}"
    );
    let err = refused(&system, call("rech", vec![var("arm", "pose")])).await;
    assert_eq!(
        err.kind,
        unknown(NameKind::Function, "rech", Some("reach")),
        "{err}"
    );
    nothing_left(&system).await;
}

#[tokio::test(start_paused = true)]
async fn a_value_of_the_wrong_type_is_refused() {
    let system = System::new(Domain::new());
    system.spawn(arm()).expect("valid model");
    let err = refused(&system, eq(var("arm", "holding"), val(2.5))).await;
    assert_eq!(
        err.kind,
        FailureKind::WrongType {
            term: "arm::holding == 2.5".into(),
            expected: "bool".into(),
            found: "double".into(),
        },
        "{err}"
    );
    assert!(
        err.to_string()
            .ends_with("wrong type in `arm::holding == 2.5`: expected bool, found double"),
        "{err}"
    );
    // A struct without one of its fields.
    let err = refused(&system, eq(var("arm", "pose"), val(pose(&[("x", 1.0)])))).await;
    assert!(
        matches!(&err.kind, FailureKind::WrongType { expected, found, .. }
            if expected == "Pose { x, y }" && found == "Pose { x }"),
        "{err}"
    );
    // A number where a condition is due, an order on a bool.
    let err = refused(&system, var("arm", "stage")).await;
    assert!(
        matches!(&err.kind, FailureKind::WrongType { expected, found, .. }
            if expected == "a condition" && found == "int"),
        "{err}"
    );
    let err = refused(&system, lt(var("arm", "holding"), val(3))).await;
    assert!(
        matches!(&err.kind, FailureKind::WrongType { expected, .. } if expected == "a number"),
        "{err}"
    );
    // Ints and doubles compare: not refused.
    system
        .make(eq(var("arm", "stage"), val(0.0)))
        .await
        .expect("`0 == 0.0` holds");
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn a_recipe_that_asks_for_an_unknown_variable_fails_at_once_and_sends_nothing() {
    let system = System::new(Domain::new());
    system.spawn(arm()).expect("valid model");
    system
        .spawn(hand(eq(var("arm", "holdng"), val(true))))
        .expect("valid model");
    let err = refused(&system, eq(var("hand", "ready"), val(true))).await;
    let culprit = err
        .nodes()
        .into_iter()
        .find(|n| matches!(n.kind, FailureKind::UnknownName { .. }))
        .unwrap_or_else(|| panic!("an unknown name in the tree: {err}"));
    assert_eq!(
        culprit.kind,
        unknown(NameKind::Variable, "arm::holdng", Some("arm::holding"))
    );
    assert_eq!(
        (culprit.agent.as_str(), culprit.recipe.as_deref()),
        ("hand", Some("grip_with_arm")),
        "the recipe refused it: {err}"
    );
    let sent_to_arm = system
        .recorder()
        .records()
        .into_iter()
        .any(|r| matches!(&r.event, Event::ConstraintSent { to, .. } if to == "arm"));
    assert!(!sent_to_arm, "nothing was sent to arm: {}", log(&system));
    assert_no_leak(&system).await;
}
