//! Negotiation by re-planning (docs/DESIGN.md, §5): the agent asked to give way has no other
//! recipe for the task that leads to the blocking constraint, but another plan of
//! several tasks reaches its own constraint without it.
//!
//! The scenario is the paper's Figure 6 with `pos` written as tasks rather than
//! recipes of one task: `navigate_3d` (through 3DMap, so stereo forward), or `unfold`
//! the laser then `navigate_2d` (through 2DMap). When targetPos needs stereo on the
//! target, only the re-plan `unfold, navigate_2d` frees stereo.

mod support;

use roar_runtime::record::ConstraintGraph;
use roar_runtime::{AgentModel, Domain, LifeState, RecipeContext, RecipeDecl, System, TaskDecl};
use roar_runtime::{Value, VarRef, recipe};
use support::*;

/// `pos` as tasks, with `via_2d` the recipes of `navigate_2d`.
fn pos_by_tasks(via_2d: Vec<RecipeDecl>) -> AgentModel {
    let pos = AgentModel::new("pos")
        .readable("moving", false)
        .private("laser_ready", false)
        .task(TaskDecl::new("navigate_3d").post(is_true("pos", "moving")))
        .task(TaskDecl::new("unfold").post(is_true("pos", "laser_ready")))
        .task(
            TaskDecl::new("navigate_2d")
                .pre(is_true("pos", "laser_ready"))
                .post(is_true("pos", "moving")),
        )
        .recipe(navigating("via_3DMap", "navigate_3d", "3DMap"))
        .recipe(
            RecipeDecl::new(
                "unfold_laser",
                recipe(|ctx: RecipeContext| async move { ctx.set("laser_ready", true).await }),
            )
            .implements("unfold"),
        );
    via_2d.into_iter().fold(pos, AgentModel::recipe)
}

fn via_2dmap() -> RecipeDecl {
    navigating("via_2DMap", "navigate_2d", "2DMap")
}

fn system_with(pos: AgentModel) -> System {
    let system = System::new(Domain::new());
    system.spawn(pos).expect("valid");
    for a in figure6_resources() {
        system.spawn(a).expect("valid");
    }
    system
}

/// The plans `pos` made, in order.
fn plans_of_pos(system: &System) -> Vec<Vec<String>> {
    system
        .recorder()
        .records()
        .into_iter()
        .filter(|r| r.agent == "pos")
        .filter_map(|r| match r.event {
            roar_runtime::Event::Planned { steps, .. } => Some(steps),
            _ => None,
        })
        .collect()
}

fn recipes_of(system: &System, agent: &str) -> Vec<String> {
    chosen(system)
        .into_iter()
        .filter(|(a, _)| a == agent)
        .map(|(_, r)| r)
        .collect()
}

#[tokio::test(start_paused = true)]
async fn pos_replans_through_2dmap_and_both_activities_run() {
    let system = system_with(pos_by_tasks(vec![via_2dmap()]));
    let navigating = system
        .ensure(is_true("pos", "moving"))
        .await
        .expect("pos moves via 3DMap");
    assert_eq!(plans_of_pos(&system), vec![vec!["navigate_3d".to_string()]]);
    let tracking = system
        .ensure(is_true("targetPos", "tracking"))
        .await
        .expect("negotiated by a re-plan");

    assert_eq!(
        negotiation_answers(&system),
        vec![
            ("3DMap".to_string(), None),
            (
                "pos".to_string(),
                Some("plan unfold, navigate_2d".to_string())
            )
        ],
        "{}",
        log(&system)
    );
    assert_eq!(
        plans_of_pos(&system),
        vec![
            vec!["navigate_3d".to_string()],
            vec!["unfold".to_string(), "navigate_2d".to_string()]
        ]
    );
    assert_eq!(
        recipes_of(&system, "pos"),
        vec!["via_3DMap", "unfold_laser", "via_2DMap"]
    );
    use LifeState::*;
    let forward = sent(&system, "stereo::orientation == orientation::forward");
    let on_target = sent(&system, "stereo::orientation == orientation::target");
    assert_eq!(
        system.recorder().states_of(forward),
        vec![Pending, Holding, Released]
    );
    assert_eq!(
        system.recorder().states_of(on_target),
        vec![Pending, Failed, Pending, Holding]
    );
    assert!(seq_of(&system, forward, Released) < seq_of(&system, on_target, Holding));
    // The mission's constraint on pos held throughout: the switch is not a failure.
    assert_eq!(
        system.recorder().states_of(navigating.id()),
        vec![Pending, Holding]
    );

    // Both activities run, pos through 2DMap and the laser.
    tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    let records = system.recorder().records();
    let graph = ConstraintGraph::at(&records, records.len() as u64);
    assert_eq!(
        graph.arrows(),
        vec![
            ("2DMap".into(), "laser2D".into()),
            ("mission".into(), "pos".into()),
            ("mission".into(), "targetPos".into()),
            ("pos".into(), "2DMap".into()),
            ("targetPos".into(), "stereo".into()),
        ],
        "{}",
        graph.to_dot()
    );
    assert_eq!(system.live_constraints().await.len(), 5);
    for (agent, var, value) in [
        ("pos", "moving", Value::Bool(true)),
        ("2DMap", "fresh", Value::Bool(true)),
        ("laser2D", "on", Value::Bool(true)),
        ("targetPos", "tracking", Value::Bool(true)),
        (
            "stereo",
            "orientation",
            Value::enumeration("orientation", "target"),
        ),
    ] {
        assert_eq!(
            system.value(&VarRef::new(agent, var)).await,
            Some(value),
            "{agent}::{var}"
        );
    }
    navigating.release().await;
    tracking.release().await;
    assert_no_leak(&system).await;
}

/// When every other plan still leads to the agent to avoid, the dry run says no and
/// nothing running is disturbed.
#[tokio::test(start_paused = true)]
async fn no_plan_that_avoids_the_blocking_agent_means_no_and_nothing_moves() {
    // The 2D navigation needs 3DMap as well: no plan avoids it.
    let system = system_with(pos_by_tasks(vec![via_2dmap().constrains("3DMap")]));
    let navigating = system
        .ensure(is_true("pos", "moving"))
        .await
        .expect("pos moves via 3DMap");
    let failed = system.ensure(is_true("targetPos", "tracking")).await;
    assert!(failed.is_err(), "nobody can give stereo up");
    assert_eq!(
        negotiation_answers(&system),
        vec![("3DMap".to_string(), None), ("pos".to_string(), None)]
    );
    assert_eq!(plans_of_pos(&system), vec![vec!["navigate_3d".to_string()]]);
    assert_eq!(recipes_of(&system, "pos"), vec!["via_3DMap"]);
    assert_eq!(
        system.value(&VarRef::new("pos", "laser_ready")).await,
        None,
        "private"
    );
    use LifeState::*;
    assert_eq!(
        states(&system, "stereo::orientation == orientation::forward"),
        vec![Pending, Holding]
    );
    navigating.release().await;
    assert_no_leak(&system).await;
}

/// After the re-plan, the constraint keeps away from the agent it gave up: a
/// preferred recipe of the new plan's task that constrains 3DMap is passed over.
#[tokio::test(start_paused = true)]
async fn the_new_plan_keeps_away_from_the_agent_given_up() {
    let through_3d = navigating("via_3DMap_too", "navigate_2d", "3DMap").prefer(5);
    let system = system_with(pos_by_tasks(vec![via_2dmap(), through_3d]));
    let navigating = system
        .ensure(is_true("pos", "moving"))
        .await
        .expect("pos moves via 3DMap");
    let tracking = system
        .ensure(is_true("targetPos", "tracking"))
        .await
        .expect("negotiated by a re-plan");
    assert_eq!(
        recipes_of(&system, "pos"),
        vec!["via_3DMap", "unfold_laser", "via_2DMap"]
    );
    let passed_over = system
        .recorder()
        .records()
        .into_iter()
        .find_map(|r| match r.event {
            roar_runtime::Event::RecipeChosen {
                recipe, rejected, ..
            } if recipe == "via_2DMap" => Some(rejected),
            _ => None,
        });
    assert_eq!(
        passed_over,
        Some(vec![(
            "via_3DMap_too".to_string(),
            "constrains 3DMap, which the negotiation avoids".to_string()
        )])
    );
    assert_eq!(
        system.value(&VarRef::new("stereo", "orientation")).await,
        Some(Value::enumeration("orientation", "target"))
    );
    navigating.release().await;
    tracking.release().await;
    assert_no_leak(&system).await;
}
