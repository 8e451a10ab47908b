//! A make that already holds on its target is offered to the target by the recipe
//! itself and answered at once, without a trip through the sender's loop: what is
//! recorded is the same as for any make, and a run torn down with such a make in
//! flight leaves nothing alive.

mod support;

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use roar_runtime::expr::build::*;
use roar_runtime::record::{ConstraintGraph, Event};
use roar_runtime::{
    AgentModel, ConstraintKind, Domain, LifeState, RecipeContext, RecipeDecl, System, TaskDecl,
    recipe,
};
use support::*;

/// `a`'s recipe `twice` makes `b::x == 1` (true already) then `b::y == 2` (a plan: `y`
/// is controllable), then sets `done`.
fn sender() -> AgentModel {
    AgentModel::new("a")
        .readable("done", false)
        .task(TaskDecl::new("run").post(is_true("a", "done")))
        .recipe(
            RecipeDecl::new(
                "twice",
                recipe(|ctx: RecipeContext| async move {
                    ctx.make(eq(var("b", "x"), val(1))).await?;
                    ctx.make(eq(var("b", "y"), val(2))).await?;
                    ctx.set("done", true).await
                }),
            )
            .implements("run"),
        )
}

fn target() -> AgentModel {
    AgentModel::new("b")
        .controllable("x", 1)
        .controllable("y", 0)
}

#[tokio::test(start_paused = true)]
async fn a_make_already_true_is_recorded_as_sent_pending_and_succeeded() {
    let system = System::new(Domain::new());
    system.spawn(sender()).expect("valid model");
    system.spawn(target()).expect("valid model");
    system.make(is_true("a", "done")).await.expect("runs");

    let mission = sent(&system, "a::done == true");
    let records = system.recorder().records();
    for goal in ["b::x == 1", "b::y == 2"] {
        let id = sent(&system, goal);
        let sends: Vec<_> = records
            .iter()
            .filter_map(|r| match &r.event {
                Event::ConstraintSent {
                    id: i,
                    kind,
                    to,
                    recipe,
                    serving,
                    ..
                } if *i == id => Some((r.agent.as_str(), *kind, to.as_str(), recipe, *serving)),
                _ => None,
            })
            .collect();
        assert_eq!(
            sends,
            vec![(
                "a",
                ConstraintKind::Make,
                "b",
                &Some("twice".to_string()),
                Some(mission)
            )],
            "`{goal}` is recorded as sent once, by its recipe; log:\n{}",
            log(&system)
        );
        assert_eq!(
            system.recorder().states_of(id),
            vec![LifeState::Pending, LifeState::Succeeded],
            "{goal}"
        );
        let sent_at = records
            .iter()
            .find(|r| matches!(&r.event, Event::ConstraintSent { id: i, .. } if *i == id))
            .map(|r| r.seq)
            .expect("recorded");
        // The graph at the instant it was sent shows the edge, and the target's
        // transitions come after the send in the log.
        let graph = ConstraintGraph::at(&records, sent_at + 1);
        assert!(graph.arrows().contains(&("a".into(), "b".into())), "{goal}");
        assert!(seq_of(&system, id, LifeState::Pending) > sent_at, "{goal}");
    }
    // The first make was answered at once (no plan); the second was planned by `b`.
    let planned: Vec<_> = records
        .iter()
        .filter_map(|r| match &r.event {
            Event::Planned { id, .. } => Some(*id),
            _ => None,
        })
        .collect();
    assert!(!planned.contains(&sent(&system, "b::x == 1")));
    assert!(planned.contains(&sent(&system, "b::y == 2")));
    assert_no_leak(&system).await;
}

/// `a`'s recipe makes, forever, one goal already true and one that needs a plan
/// (a fresh value of `b::y` each time), counting its makes.
fn busy_sender(count: Arc<AtomicU64>) -> AgentModel {
    AgentModel::new("a")
        .readable("done", false)
        .task(TaskDecl::new("run").post(is_true("a", "done")))
        .recipe(
            RecipeDecl::new(
                "forever",
                recipe(move |ctx: RecipeContext| {
                    let count = count.clone();
                    async move {
                        for i in 0.. {
                            ctx.make(eq(var("b", "x"), val(1))).await?;
                            ctx.make(eq(var("b", "y"), val(i))).await?;
                            count.fetch_add(2, Ordering::Relaxed);
                        }
                        ctx.set("done", true).await
                    }
                }),
            )
            .implements("run"),
        )
}

/// On two worker threads, a run is torn down at many points of its makes, at once or
/// planned: each time, once the release returns, nothing is alive anywhere.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_torn_down_with_makes_in_flight_leaves_nothing_alive() {
    let count = Arc::new(AtomicU64::new(0));
    let system = System::new(Domain::new());
    system
        .spawn(busy_sender(count.clone()))
        .expect("valid model");
    system.spawn(target()).expect("valid model");
    for round in 0..40u64 {
        let mission = system
            .constrain(ConstraintKind::Make, is_true("a", "done"))
            .expect("sent");
        let before = count.load(Ordering::Relaxed);
        // Let the recipe run a varying while, then tear it down mid-make.
        for _ in 0..(round % 7) * 13 {
            tokio::task::yield_now().await;
        }
        tokio::time::sleep(Duration::from_micros(round * 37 % 400)).await;
        mission.release().await;
        let live = system.live_constraints().await;
        assert!(
            live.is_empty(),
            "round {round}: constraints outlived their recipe: {live:#?}"
        );
        assert!(count.load(Ordering::Relaxed) >= before);
    }
    assert!(
        count.load(Ordering::Relaxed) > 0,
        "the recipe made constraints between tear-downs"
    );
    let records = system.recorder().records();
    let at_once = records
        .iter()
        .filter(|r| matches!(&r.event, Event::ConstraintSent { goal, .. } if goal == "b::x == 1"))
        .count();
    assert!(at_once > 0, "makes answered at once were recorded");
}
