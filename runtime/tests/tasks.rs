//! Every task the runtime starts is owned (ARCHITECTURE.md, "Invariants"): a system owns
//! its agents' tasks, an agent its recipe runs and helper tasks (the watch of each peer
//! it met, a teardown waiting for its acknowledgements, a negotiation walk). Releasing
//! a mission leaves only the agents' loops and their watches; stopping an agent ends
//! its tasks; dropping the system ends them all. Counted with tokio's own figure of
//! the tasks alive on the test's runtime (nothing else spawns there).

mod support;

use std::time::Duration;

use roar_runtime::{
    AgentModel, Domain, MissionConstraint, RecipeContext, RecipeDecl, System, TaskDecl, recipe,
};
use support::*;

fn alive() -> usize {
    tokio::runtime::Handle::current()
        .metrics()
        .num_alive_tasks()
}

/// The tasks alive once the runtime has run what is ready (an aborted task ends when
/// it is next polled), waiting at most 100 turns for the count to be `expected`.
async fn settled(expected: usize) -> usize {
    for _ in 0..100 {
        if alive() == expected {
            break;
        }
        tokio::task::yield_now().await;
    }
    alive()
}

/// The tasks alive after the runtime has had 100 turns to run what is ready.
async fn quiet() -> usize {
    for _ in 0..100 {
        tokio::task::yield_now().await;
    }
    alive()
}

/// `boss` ensures `left::on` for as long as its recipe runs, which waits a while, then
/// sets `done`.
fn boss_and_left() -> Vec<AgentModel> {
    let boss = AgentModel::new("boss")
        .readable("done", false)
        .task(TaskDecl::new("work").post(is_true("boss", "done")))
        .recipe(
            RecipeDecl::new(
                "with_left",
                recipe(|ctx: RecipeContext| async move {
                    ctx.ensure(is_true("left", "on")).await?;
                    ctx.sleep(Duration::from_millis(50)).await?;
                    ctx.set("done", true).await
                }),
            )
            .implements("work")
            .constrains("left"),
        );
    vec![boss, AgentModel::new("left").controllable("on", false)]
}

#[tokio::test(start_paused = true)]
async fn a_mission_done_leaves_the_loops_and_their_watches_and_stop_and_drop_end_the_rest() {
    assert_eq!(alive(), 0, "a fresh runtime");
    let system = System::new(Domain::new());
    for a in boss_and_left() {
        system.spawn(a).expect("valid");
    }
    assert_eq!(settled(2).await, 2, "one loop per agent");
    let (done, during) = tokio::join!(system.make(is_true("boss", "done")), async {
        tokio::time::sleep(Duration::from_millis(10)).await;
        alive()
    });
    done.expect("boss works with left");
    // The loops, boss's recipe, and each agent's watch of the other.
    assert_eq!(during, 5, "{}", log(&system));
    // Done and torn down: the recipe and the teardown's wait are gone, the watches of
    // the peers met stay as long as the peers do.
    assert_no_leak(&system).await;
    assert_eq!(settled(4).await, 4, "{}", log(&system));
    // Stopping left ends its loop and its watch of boss, and boss's watch of it.
    assert!(system.stop("left"));
    assert_eq!(settled(1).await, 1);
    drop(system);
    assert_eq!(
        settled(0).await,
        0,
        "dropping the system ends its last agent"
    );
}

#[tokio::test(start_paused = true)]
async fn dropping_a_system_mid_mission_ends_its_agents_their_recipes_and_helpers() {
    let system = System::new(Domain::new());
    for a in figure6_agents(true) {
        system.spawn(a).expect("valid");
    }
    let agents = 6;
    assert_eq!(settled(agents).await, agents);
    let (navigating, tracking) = figure6_mission(&system).await;
    assert!(alive() > agents, "recipes are running");
    drop(system);
    assert_eq!(settled(0).await, 0);
    // The mission's handles see their targets gone.
    let (mut navigating, mut tracking) = (navigating, tracking);
    assert_eq!(navigating.next_update().await, None);
    assert_eq!(tracking.next_update().await, None);
}

/// Figure 6's mission: pos navigates, then targetPos tracks, which pos gives way to
/// (a negotiation); both held when this returns.
async fn figure6_mission(system: &System) -> (MissionConstraint, MissionConstraint) {
    let navigating = system
        .ensure(is_true("pos", "moving"))
        .await
        .expect("pos moves via 3DMap");
    let tracking = system
        .ensure(is_true("targetPos", "tracking"))
        .await
        .expect("negotiated");
    (navigating, tracking)
}

/// Figure 6, each recipe resetting its agent's flag in its `end` block, so that the
/// same mission runs (and negotiates) again once released.
fn figure6_repeatable() -> Vec<AgentModel> {
    let mut agents = figure6_agents(true);
    for model in &mut agents {
        let Some(flag) = model.variables.first().map(|v| v.name.clone()) else {
            continue;
        };
        for r in &mut model.recipes {
            let flag = flag.clone();
            r.end = Some(recipe(move |ctx: RecipeContext| {
                let flag = flag.clone();
                async move { ctx.set(&flag, false).await }
            }));
        }
    }
    agents
}

#[tokio::test(start_paused = true)]
async fn a_negotiated_mission_released_twice_leaves_no_more_tasks_the_second_time() {
    let system = System::new(Domain::new());
    for a in figure6_repeatable() {
        system.spawn(a).expect("valid");
    }
    let mut after = Vec::new();
    for _ in 0..2 {
        let (navigating, tracking) = figure6_mission(&system).await;
        navigating.release().await;
        tracking.release().await;
        assert_no_leak(&system).await;
        after.push(quiet().await);
    }
    assert_eq!(
        negotiation_answers(&system).len(),
        4,
        "each round negotiates: {}",
        log(&system)
    );
    // Only loops and watches are left, and the second round adds none: no recipe run,
    // teardown or negotiation task outlives its work.
    assert_eq!(after[0], after[1], "tasks left after each round: {after:?}");
    assert!(after[0] >= 6, "the six loops at least: {after:?}");
    drop(system);
    assert_eq!(settled(0).await, 0);
}
