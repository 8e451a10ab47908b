//! The paper's scenarios with hand-built agents: Figure 4 (ensure causality across
//! agents), Figure 5 (the error context steers recovery), Listing 3 (a recovery recipe
//! selected by `failure == 3DPath::Path_not_found`) and Figure 6 (negotiation).
//! Each asserts the recorded life-cycle sequence, the final state and that no
//! constraint leaked.

mod support;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use roar_runtime::expr::build::*;
use roar_runtime::record::{ConstraintGraph, Event};
use roar_runtime::{
    AgentModel, ConstraintKind, Domain, LifeState, RecipeContext, RecipeDecl, System, TaskDecl,
    Value, VarRef, recipe,
};
use support::*;

// ----- Figure 4 ------------------------------------------------------------------

/// The period of the agents' loops, on the paused clock.
const STEP: Duration = Duration::from_millis(10);

#[tokio::test(start_paused = true)]
async fn figure_4_a_temporary_failure_pauses_then_resumes_later_constraints() {
    let system = System::new(Domain::new());
    for a in figure4_agents(STEP) {
        system.spawn(a).expect("valid model");
    }
    let start = tokio::time::Instant::now();
    let (mission, glitch) = tokio::join!(system.make(is_true("nav", "done")), async {
        tokio::time::sleep(Duration::from_millis(35)).await;
        system.make(is_true("map", "glitch")).await
    });
    mission.expect("nav gets done");
    glitch.expect("glitch is controllable");
    let (c1, c2, c3) = (
        sent(&system, "map::ready == true"),
        sent(&system, "follow::following == true"),
        sent(&system, "camera::on == true"),
    );
    use LifeState::*;
    assert_eq!(
        system.recorder().states_of(c1),
        vec![Pending, Holding, TemporarilyFailed, HoldingAgain, Released]
    );
    assert_eq!(
        system.recorder().states_of(c2),
        vec![Pending, Holding, Paused, Holding, Released]
    );
    // Recursively: the constraint `follow` made is paused with it.
    assert_eq!(
        system.recorder().states_of(c3),
        vec![Pending, Holding, Paused, Holding, Released]
    );
    let order = [
        seq_of(&system, c1, TemporarilyFailed),
        seq_of(&system, c2, Paused),
        seq_of(&system, c3, Paused),
        seq_of(&system, c1, HoldingAgain),
    ];
    assert!(
        order.windows(2).all(|w| w[0] < w[1]),
        "causal order {order:?}:\n{}",
        log(&system)
    );
    // While paused, `follow` made no progress: no step between pause and resume.
    let records = system.recorder().records();
    let (paused, resumed) = (order[1], seq_of(&system, c1, HoldingAgain));
    let steps_while_paused = records
        .iter()
        .filter(|r| r.seq > paused && r.seq < resumed)
        .filter(|r| matches!(&r.event, Event::VariableSet { var, .. } if var == "follow::steps"))
        .count();
    assert_eq!(steps_while_paused, 0, "{}", log(&system));
    // 3 steps before the glitch at 35 ms; the sleep in progress ends at 40 ms but its
    // step waits for the repair (135 ms); then 6 more steps of 10 ms.
    assert_eq!(start.elapsed(), Duration::from_millis(195));
    assert_eq!(
        system.value(&VarRef::new("follow", "steps")).await,
        Some(Value::Int(10))
    );
    assert_no_leak(&system).await;
}

/// When each step of [`counting_action`] happened, since the mission started.
type StepLog = Arc<Mutex<Vec<Duration>>>;

/// A functional-layer action of ten steps of 10 ms that logs when each step ends.
async fn counting_action(
    log: StepLog,
    start: tokio::time::Instant,
    dropped: Arc<AtomicBool>,
) -> Result<(), &'static str> {
    let _guard = DropFlag(dropped);
    for _ in 0..10 {
        tokio::time::sleep(Duration::from_millis(10)).await;
        log.lock().map_err(|_| "poisoned")?.push(start.elapsed());
    }
    Ok(())
}

/// Figure 4's agents, with `follow`'s steps made by one long action.
fn figure4_with_action(log: StepLog, dropped: Arc<AtomicBool>) -> Vec<AgentModel> {
    let start = tokio::time::Instant::now();
    let follow = AgentModel::new("follow")
        .readable("following", false)
        .readable("steps", 0)
        .task(TaskDecl::new("track").post(is_true("follow", "following")))
        .recipe(
            RecipeDecl::new(
                "track_r",
                recipe(move |ctx: RecipeContext| {
                    let (log, dropped) = (log.clone(), dropped.clone());
                    async move {
                        ctx.ensure(is_true("camera", "on")).await?;
                        ctx.set("following", true).await?;
                        ctx.action(counting_action(log, start, dropped)).await?;
                        ctx.set("steps", 10).await?;
                        // Keep following until released.
                        ctx.wait(val(false)).await
                    }
                }),
            )
            .implements("track")
            .constrains("camera"),
        );
    let mut agents = figure4_agents(STEP);
    agents[2] = follow;
    agents
}

fn steps_ms(log: &StepLog) -> Vec<u128> {
    log.lock()
        .map(|l| l.iter().map(|d| d.as_millis()).collect())
        .unwrap_or_default()
}

/// DESIGN §3.3 inside an action: the pause reaches the action already running, which
/// stops counting while `map` repairs and goes on from where it was after the resume.
#[tokio::test(start_paused = true)]
async fn figure_4_a_running_action_is_suspended_while_paused_and_resumes() {
    let (steps, dropped) = (StepLog::default(), Arc::new(AtomicBool::new(false)));
    let system = System::new(Domain::new());
    for a in figure4_with_action(steps.clone(), dropped.clone()) {
        system.spawn(a).expect("valid model");
    }
    let start = tokio::time::Instant::now();
    let (mission, glitch) = tokio::join!(system.make(is_true("nav", "done")), async {
        tokio::time::sleep(Duration::from_millis(35)).await;
        system.make(is_true("map", "glitch")).await
    });
    mission.expect("nav gets done");
    glitch.expect("glitch is controllable");
    use LifeState::*;
    assert_eq!(
        states(&system, "follow::following == true"),
        vec![Pending, Holding, Paused, Holding, Released]
    );
    // Three steps before the glitch at 35 ms; none while `map` repairs (until 135 ms);
    // the step whose sleep ended at 40 ms completes at the resume, then six more.
    assert_eq!(
        steps_ms(&steps),
        vec![10, 20, 30, 135, 145, 155, 165, 175, 185, 195],
        "{}",
        log(&system)
    );
    assert_eq!(start.elapsed(), Duration::from_millis(195));
    assert!(dropped.load(Ordering::SeqCst), "the action ended");
    assert_no_leak(&system).await;
}

/// A paused action is still cancelled at once when what it serves is released.
#[tokio::test(start_paused = true)]
async fn a_paused_action_is_cancelled_at_once_by_a_release() {
    let (steps, dropped) = (StepLog::default(), Arc::new(AtomicBool::new(false)));
    let system = System::new(Domain::new());
    for a in figure4_with_action(steps.clone(), dropped.clone()) {
        system.spawn(a).expect("valid model");
    }
    let nav = system
        .constrain(ConstraintKind::Ensure, is_true("nav", "done"))
        .expect("sent");
    tokio::time::sleep(Duration::from_millis(35)).await;
    system
        .make(is_true("map", "glitch"))
        .await
        .expect("glitch is controllable");
    tokio::time::sleep(Duration::from_millis(25)).await;
    let follow = sent(&system, "follow::following == true");
    assert_eq!(
        system.recorder().states_of(follow).last(),
        Some(&LifeState::Paused)
    );
    assert!(!dropped.load(Ordering::SeqCst), "paused, not cancelled");
    let released_at = tokio::time::Instant::now();
    nav.release().await;
    assert!(
        dropped.load(Ordering::SeqCst),
        "the paused action was dropped"
    );
    assert_eq!(released_at.elapsed(), Duration::ZERO, "at once");
    assert_eq!(steps_ms(&steps), vec![10, 20, 30]);
    assert_no_leak(&system).await;
}

// ----- Figure 5 ------------------------------------------------------------------

#[tokio::test(start_paused = true)]
async fn figure_5_the_error_context_makes_2dmap_take_laser2d() {
    let system = System::new(Domain::new());
    for a in figure5_agents(STEP) {
        system.spawn(a).expect("valid");
    }

    system
        .make(is_true("pos", "arrived"))
        .await
        .expect("pos arrives through 2DMap and laser2D");

    assert_eq!(
        chosen(&system),
        pairs(&[
            ("pos", "reach_3d"),
            ("3DMap", "from_stereo"),
            ("stereo", "capture"),
            ("pos", "reach_2d"),
            ("2DMap", "from_laser"),
            ("laser2D", "sweep"),
        ]),
        "{}",
        log(&system)
    );
    let records = system.recorder().records();
    let why_not_stereo = records.iter().find_map(|r| match &r.event {
        Event::RecipeChosen {
            recipe, rejected, ..
        } if r.agent == "2DMap" && recipe == "from_laser" => Some(rejected.clone()),
        _ => None,
    });
    assert_eq!(
        why_not_stereo,
        Some(vec![(
            "from_stereo".to_string(),
            "constrains failing agent stereo".to_string()
        )])
    );
    let avoid = records.iter().find_map(|r| match &r.event {
        Event::ConstraintSent { goal, avoid, .. } if goal == "2DMap::fresh == true" => {
            Some(avoid.clone())
        }
        _ => None,
    });
    assert_eq!(
        avoid,
        Some(vec!["stereo".to_string()]),
        "the recovery constraint carries the context"
    );
    use LifeState::*;
    assert_eq!(
        states(&system, "stereo::streaming == true"),
        vec![Pending, Holding, TemporarilyFailed, Failed]
    );
    assert_eq!(
        states(&system, "3DMap::fresh == true"),
        vec![Pending, Holding, TemporarilyFailed, Failed]
    );
    assert_eq!(
        states(&system, "laser2D::scanning == true"),
        vec![Pending, Holding, Released]
    );
    assert_eq!(
        system.value(&VarRef::new("3DMap", "fresh")).await,
        Some(Value::Bool(false)),
        "end blocks ran"
    );
    assert_no_leak(&system).await;
}

// ----- Listing 3 -----------------------------------------------------------------

#[tokio::test(start_paused = true)]
async fn listing_3_the_recipe_for_path_not_found_runs_after_that_failure() {
    let system = System::new(Domain::new());
    let regular = recipe(|ctx: RecipeContext| async move {
        ctx.make(is_true("3DPath", "planned")).await?;
        ctx.set("arrived", true).await
    });
    let pos = AgentModel::new("pos")
        .readable("arrived", false)
        .task(TaskDecl::new("reach").post(is_true("pos", "arrived")))
        .recipe(
            RecipeDecl::new("3DPath_reach_goal", regular)
                .implements("reach")
                .pre(no_failure())
                .constrains("3DPath"),
        )
        .recipe(
            RecipeDecl::new(
                "3DPath_reach_goal_planning_failed",
                recipe(|ctx: RecipeContext| async move {
                    // Often 3DPath fails because the map is wrong: clear it, then retry.
                    ctx.make(is_true("3DMap", "isEmpty")).await?;
                    ctx.call_recipe("3DPath_reach_goal").await
                }),
            )
            .implements("reach")
            .pre(failure_is("3DPath::Path_not_found"))
            .constrains("3DMap")
            .constrains("3DPath"),
        );
    let path = AgentModel::new("3DPath")
        .readable("planned", false)
        .private("attempts", 0)
        .task(TaskDecl::new("plan").post(is_true("3DPath", "planned")))
        .recipe(
            RecipeDecl::new(
                "compute",
                recipe(|ctx: RecipeContext| async move {
                    let attempts = int(&ctx, "attempts");
                    ctx.set("attempts", attempts + 1).await?;
                    if attempts == 0 {
                        return Err(ctx.fail("Path_not_found"));
                    }
                    ctx.set("planned", true).await
                }),
            )
            .implements("plan"),
        );
    let map = AgentModel::new("3DMap").controllable("isEmpty", false);
    for a in [pos, path, map] {
        system.spawn(a).expect("valid");
    }
    system
        .make(is_true("pos", "arrived"))
        .await
        .expect("recovered");
    assert_eq!(
        chosen(&system),
        pairs(&[
            ("pos", "3DPath_reach_goal"),
            ("3DPath", "compute"),
            ("pos", "3DPath_reach_goal_planning_failed"),
            ("3DPath", "compute"),
        ]),
        "{}",
        log(&system)
    );
    let rejected = system
        .recorder()
        .records()
        .into_iter()
        .find_map(|r| match r.event {
            Event::RecipeChosen {
                recipe, rejected, ..
            } if recipe == "3DPath_reach_goal_planning_failed" => Some(rejected),
            _ => None,
        });
    assert_eq!(
        rejected,
        Some(vec![(
            "3DPath_reach_goal".to_string(),
            "Pre `failure == none` does not hold".to_string()
        )])
    );
    use LifeState::*;
    let planned = system.recorder().sent_with_goal("3DPath::planned == true");
    assert_eq!(planned.len(), 2);
    assert_eq!(
        system.recorder().states_of(planned[0]),
        vec![Pending, Failed]
    );
    assert_eq!(
        system.recorder().states_of(planned[1]),
        vec![Pending, Succeeded]
    );
    assert_eq!(
        states(&system, "3DMap::isEmpty == true"),
        vec![Pending, Succeeded]
    );
    assert_no_leak(&system).await;
}

// ----- Figure 6 ------------------------------------------------------------------

#[tokio::test(start_paused = true)]
async fn figure_6_pos_switches_to_2dmap_and_both_activities_run() {
    let system = System::new(Domain::new());
    for a in figure6_agents(true) {
        system.spawn(a).expect("valid");
    }
    let navigating = system
        .ensure(is_true("pos", "moving"))
        .await
        .expect("pos moves via 3DMap");
    let records_before = system.recorder().records();
    let graph_a = ConstraintGraph::at(&records_before, records_before.len() as u64);
    assert_eq!(
        graph_a.arrows(),
        vec![
            ("3DMap".into(), "stereo".into()),
            ("mission".into(), "pos".into()),
            ("pos".into(), "3DMap".into())
        ]
    );
    let tracking = system
        .ensure(is_true("targetPos", "tracking"))
        .await
        .expect("negotiated");

    let records = system.recorder().records();
    let negotiation = negotiation_answers(&system);
    assert_eq!(
        negotiation,
        vec![
            ("3DMap".to_string(), None),
            ("pos".to_string(), Some("via_2DMap".to_string()))
        ]
    );
    use LifeState::*;
    let forward = sent(&system, "stereo::orientation == orientation::forward");
    let on_target = sent(&system, "stereo::orientation == orientation::target");
    assert_eq!(
        system.recorder().states_of(forward),
        vec![Pending, Holding, Released]
    );
    // Rejected once (conflict), then accepted after pos switched.
    assert_eq!(
        system.recorder().states_of(on_target),
        vec![Pending, Failed, Pending, Holding]
    );
    assert!(seq_of(&system, forward, Released) < seq_of(&system, on_target, Holding));
    // Figure 6(d): both activities run.
    let graph_d = ConstraintGraph::at(&records, records.len() as u64);
    assert_eq!(
        graph_d.arrows(),
        vec![
            ("2DMap".into(), "laser2D".into()),
            ("mission".into(), "pos".into()),
            ("mission".into(), "targetPos".into()),
            ("pos".into(), "2DMap".into()),
            ("targetPos".into(), "stereo".into()),
        ],
        "{}",
        graph_d.to_dot()
    );
    assert_eq!(system.live_constraints().await.len(), 5);
    assert_eq!(
        system.value(&VarRef::new("stereo", "orientation")).await,
        Some(Value::enumeration("orientation", "target"))
    );
    // The recording rebuilds the same graph after a JSON-lines round trip.
    let mut jsonl = Vec::new();
    system
        .recorder()
        .write_json_lines(&mut jsonl)
        .expect("in memory");
    let reread = roar_runtime::Recorder::read_json_lines(&String::from_utf8_lossy(&jsonl))
        .expect("valid JSON lines");
    assert_eq!(ConstraintGraph::at(&reread, reread.len() as u64), graph_d);
    navigating.release().await;
    tracking.release().await;
    assert_no_leak(&system).await;
}

/// Figure 6 without 2DMap: nobody can give stereo up, so the tracking constraint
/// fails with the conflict, and the readable failure tree reaches the mission.
#[tokio::test(start_paused = true)]
async fn an_unresolvable_conflict_fails_with_a_tree_that_reaches_the_top() {
    let system = System::new(Domain::new());
    for a in figure6_agents(false) {
        system.spawn(a).expect("valid");
    }
    let navigating = system
        .ensure(is_true("pos", "moving"))
        .await
        .expect("pos moves via 3DMap");
    let err = match system.ensure(is_true("targetPos", "tracking")).await {
        Ok(_) => panic!("nobody can release stereo"),
        Err(err) => err,
    };
    let tree = err.to_string();
    assert_eq!(
        tree,
        "targetPos #4 `targetPos::tracking == true`: unsatisfiable: no plan (0 nodes explored); \
         no task can make true: targetPos::tracking == true; already failed: track\n\
         \x20 caused by: targetPos task track: unsatisfiable: no recipe left for task track; \
         stereo_on_target: already tried for this task\n\
         \x20   caused by: targetPos task track recipe stereo_on_target #5 \
         `stereo::orientation == orientation::target`: a constraint it needs failed\n\
         \x20     caused by: stereo #5 `stereo::orientation == orientation::target`: conflict with #3 \
         `stereo::orientation == orientation::forward`, held for 3DMap <- pos <- mission: \
         `stereo::orientation` is orientation::forward and `orientation::target` is \
         orientation::target, yet they must be equal"
    );
    let answers = negotiation_answers(&system);
    assert_eq!(
        answers,
        vec![("3DMap".to_string(), None), ("pos".to_string(), None)]
    );
    // Nothing running was disturbed by the dry runs.
    use LifeState::*;
    assert_eq!(
        states(&system, "stereo::orientation == orientation::forward"),
        vec![Pending, Holding]
    );
    assert_eq!(
        system.value(&VarRef::new("stereo", "orientation")).await,
        Some(Value::enumeration("orientation", "forward"))
    );
    navigating.release().await;
    assert_no_leak(&system).await;
}
