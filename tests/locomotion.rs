//! The end-to-end test through generated code (issue 5, point 6): the one-dimensional
//! locomotion agent of `compiler/tests/codegen/cases/locomotion.roar`, compiled with
//! roarc by the test-only crate `codegen-cases`, run on the runtime. Asking for
//! `pos == goal` with goal 5 must plan `init` then `move`, and end with pos 5.

use roar_codegen_cases::codegen_locomotion as loco;
use roar_runtime::{Event, Goal, Value, VarRef};

struct NoFunctions;

impl loco::Domain for NoFunctions {}

/// Issue 5's goal, `pos == goal`. `goal` is controllable, but `move`'s post
/// (`goal == pos`) mentions it, so the planner reaches it through the tasks rather than
/// by assigning `goal := pos` (LANGUAGE.md §10, Runtime).
fn pos_equals_goal() -> Goal {
    loco::loco::pos().eq(loco::loco::goal())
}

/// The same goal written as `move`'s post.
fn goal_equals_pos() -> Goal {
    loco::loco::goal().eq(loco::loco::pos())
}

fn plans(system: &roar_runtime::System) -> Vec<Vec<String>> {
    system
        .recorder()
        .records()
        .into_iter()
        .filter_map(|r| match r.event {
            Event::Planned { steps, .. } => Some(steps),
            _ => None,
        })
        .collect()
}

#[tokio::test(start_paused = true)]
async fn pos_equals_goal_plans_init_then_move_and_ends_at_the_goal() {
    let system = loco::agents(loco::Implementations {
        domain: NoFunctions,
    })
    .spawn()
    .expect("the generated model is valid");

    system
        .make(loco::loco::goal().eq(5))
        .await
        .expect("goal is controllable");
    system
        .make(pos_equals_goal())
        .await
        .expect("init then move reach the goal");

    let pos = system.value(&VarRef::new("loco", "pos")).await;
    assert!(matches!(pos, Some(Value::Int(5))), "pos is {pos:?}");
    let goal = system.value(&VarRef::new("loco", "goal")).await;
    assert!(
        matches!(goal, Some(Value::Int(5))),
        "the goal is reached, not moved to pos: {goal:?}"
    );
    assert!(
        system.value(&VarRef::new("loco", "init")).await.is_none(),
        "init is private"
    );
    assert_eq!(
        plans(&system),
        [
            vec!["set goal 5".to_string()],
            vec!["init".into(), "move".into()]
        ]
    );
    let chosen: Vec<(String, String)> = system
        .recorder()
        .recipes_chosen()
        .into_iter()
        .map(|(_, task, recipe)| (task, recipe))
        .collect();
    assert_eq!(
        chosen,
        [
            ("init".to_string(), "initialise".to_string()),
            ("move".to_string(), "drive".to_string())
        ]
    );
}

#[tokio::test(start_paused = true)]
async fn the_private_flag_is_not_readable_from_outside_and_init_runs_once() {
    let system = loco::agents(loco::Implementations {
        domain: NoFunctions,
    })
    .spawn()
    .expect("the generated model is valid");
    for goal in [5i64, -3] {
        system
            .make(loco::loco::goal().eq(goal))
            .await
            .expect("goal is controllable");
        system.make(pos_equals_goal()).await.expect("reachable");
        let pos = system.value(&VarRef::new("loco", "pos")).await;
        assert!(
            matches!(pos, Some(Value::Int(p)) if p == goal),
            "pos is {pos:?}"
        );
    }
    let inits = system
        .recorder()
        .recipes_chosen()
        .iter()
        .filter(|(_, t, _)| t == "init")
        .count();
    assert_eq!(inits, 1, "init is planned only while the flag is false");
}

#[tokio::test(start_paused = true)]
async fn goal_equals_pos_written_as_the_post_plans_the_same() {
    let system = loco::agents(loco::Implementations {
        domain: NoFunctions,
    })
    .spawn()
    .expect("the generated model is valid");
    system
        .make(loco::loco::goal().eq(5))
        .await
        .expect("goal is controllable");
    system
        .make(goal_equals_pos())
        .await
        .expect("init then move reach the goal");
    let pos = system.value(&VarRef::new("loco", "pos")).await;
    assert!(matches!(pos, Some(Value::Int(5))), "pos is {pos:?}");
    let goal = system.value(&VarRef::new("loco", "goal")).await;
    assert!(
        matches!(goal, Some(Value::Int(5))),
        "goal is kept: {goal:?}"
    );
    assert_eq!(
        plans(&system),
        [
            vec!["set goal 5".to_string()],
            vec!["init".into(), "move".into()]
        ]
    );
}
