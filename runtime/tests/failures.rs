//! Failures and cancellation: abort with its `end` block (and the actions it
//! cancels), `abort x`, an assertion violated, panics in a recipe and in an action, an
//! `end` block that hangs.

mod support;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use roar_runtime::expr::build::*;
use roar_runtime::{
    AgentModel, ConstraintKind, Domain, FailureKind, LifeState, RecipeContext, RecipeDecl, System,
    TaskDecl, Update, Value, VarRef, recipe,
};
use support::*;

/// The user's action implementation for the arm: a slow move.
async fn slow_move(cancelled: Arc<AtomicBool>) -> Result<(), &'static str> {
    let _guard = DropFlag(cancelled);
    tokio::time::sleep(Duration::from_secs(10)).await;
    Ok(())
}

/// The arm's action that parks it, in its `end` block.
async fn park() -> Result<(), &'static str> {
    tokio::time::sleep(Duration::from_millis(5)).await;
    Ok(())
}

#[tokio::test(start_paused = true)]
async fn abort_cancels_the_recipe_and_its_action_and_runs_the_end_block() {
    let cancelled = Arc::new(AtomicBool::new(false));
    let action_state = cancelled.clone();
    let arm = AgentModel::new("arm")
        .readable("busy", false)
        .readable("holding", false)
        .task(TaskDecl::new("grip").post(is_true("arm", "holding")))
        .recipe(
            RecipeDecl::new(
                "grip_r",
                recipe(move |ctx: RecipeContext| {
                    let cancelled = action_state.clone();
                    async move {
                        ctx.set("busy", true).await?;
                        ctx.ensure(is_true("gripper", "closed")).await?;
                        ctx.action(|_| Ok(slow_move(cancelled))).await?;
                        ctx.set("holding", true).await
                    }
                }),
            )
            .implements("grip")
            .constrains("gripper")
            .end(recipe(|ctx: RecipeContext| async move {
                // An action in the `end` block runs to its end, never gated.
                ctx.action(|_| Ok(park())).await?;
                ctx.set("busy", false).await
            })),
        );
    let system = System::new(Domain::new());
    system.spawn(arm).expect("valid");
    system
        .spawn(AgentModel::new("gripper").controllable("closed", false))
        .expect("valid");
    let grip = system
        .constrain(ConstraintKind::Ensure, is_true("arm", "holding"))
        .expect("sent");
    tokio::time::sleep(Duration::from_millis(100)).await;
    assert_eq!(
        system.value(&VarRef::new("arm", "busy")).await,
        Some(Value::Bool(true))
    );
    assert_eq!(
        system.live_constraints().await.len(),
        2,
        "mission -> arm -> gripper"
    );
    let id = grip.id();
    grip.release().await;
    assert!(
        cancelled.load(Ordering::SeqCst),
        "the action in flight was cancelled"
    );
    assert_eq!(
        system.value(&VarRef::new("arm", "busy")).await,
        Some(Value::Bool(false)),
        "end ran"
    );
    assert_eq!(
        system.value(&VarRef::new("arm", "holding")).await,
        Some(Value::Bool(false))
    );
    use LifeState::*;
    assert_eq!(system.recorder().states_of(id), vec![Pending, Released]);
    assert_eq!(
        states(&system, "gripper::closed == true"),
        vec![Pending, Holding, Released]
    );
    // Released before the release of the mission's constraint was acknowledged.
    assert_eq!(system.live_constraints().await, vec![]);
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn abort_x_releases_one_constraint_at_once() {
    let worker = AgentModel::new("worker")
        .readable("done", false)
        .task(TaskDecl::new("work").post(is_true("worker", "done")))
        .recipe(
            RecipeDecl::new(
                "work_r",
                recipe(|ctx: RecipeContext| async move {
                    let light = ctx.ensure(is_true("lamp", "on")).await?;
                    ctx.sleep(Duration::from_millis(10)).await?;
                    ctx.abort(light).await;
                    ctx.sleep(Duration::from_millis(10)).await?;
                    ctx.set("done", true).await
                }),
            )
            .implements("work")
            .constrains("lamp"),
        );
    let system = System::new(Domain::new());
    system.spawn(worker).expect("valid");
    system
        .spawn(AgentModel::new("lamp").controllable("on", false))
        .expect("valid");
    system.make(is_true("worker", "done")).await.expect("done");
    let lamp = sent(&system, "lamp::on == true");
    assert_eq!(
        system.recorder().states_of(lamp),
        vec![LifeState::Pending, LifeState::Holding, LifeState::Released]
    );
    let released_at = system
        .recorder()
        .records()
        .iter()
        .find(|r| r.seq == seq_of(&system, lamp, LifeState::Released))
        .map(|r| r.at_us);
    assert_eq!(
        released_at,
        Some(10_000),
        "released by `abort`, not at the end of the recipe (20 ms)"
    );
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn a_violated_assertion_fails_the_recipe_and_the_failure_reaches_the_mission() {
    let oven = AgentModel::new("oven")
        .readable("baking", false)
        .controllable("temperature", 20)
        .task(TaskDecl::new("bake").post(is_true("oven", "baking")))
        .recipe(
            RecipeDecl::new(
                "bake_r",
                recipe(|ctx: RecipeContext| async move {
                    ctx.assert(lt(var("oven", "temperature"), val(250))).await?;
                    ctx.set("baking", true).await?;
                    loop {
                        ctx.sleep(Duration::from_millis(10)).await?;
                    }
                }),
            )
            .implements("bake")
            .end(recipe(|ctx: RecipeContext| async move {
                ctx.set("baking", false).await
            })),
        );
    let system = System::new(Domain::new());
    system.spawn(oven).expect("valid");
    let mut baking = system
        .ensure(is_true("oven", "baking"))
        .await
        .expect("bakes");
    system
        .make(eq(var("oven", "temperature"), val(300)))
        .await
        .expect("assignable");
    assert_eq!(baking.next_update().await, Some(Update::TemporarilyFailed));
    let Some(Update::Failed(f)) = baking.next_update().await else {
        panic!("the ensure must fail")
    };
    assert_eq!(
        f.to_string(),
        "oven #1 `oven::baking == true`: unsatisfiable: no plan (0 nodes explored); no task can \
         make true: oven::baking == true; already failed: bake\n  caused by: oven task bake: unsatisfiable: no recipe left for task bake; \
         bake_r: already tried for this task\n    caused by: oven task bake recipe bake_r: assertion violated: \
         `oven::temperature < 250`"
    );
    assert_eq!(
        system.value(&VarRef::new("oven", "baking")).await,
        Some(Value::Bool(false))
    );
    assert_no_leak(&system).await;
}

/// A user action with a bug.
async fn exploding_reading() -> Result<i64, &'static str> {
    panic!("action exploded")
}

#[tokio::test(start_paused = true)]
async fn a_panicking_recipe_or_action_fails_its_constraint_and_everything_else_keeps_running() {
    let flaky = AgentModel::new("flaky")
        .readable("ok", false)
        .readable("sure", false)
        .controllable("mode", 0)
        .task(TaskDecl::new("check").post(is_true("flaky", "ok")))
        .task(TaskDecl::new("verify").post(is_true("flaky", "sure")))
        .recipe(
            RecipeDecl::new(
                "boom",
                recipe(|ctx: RecipeContext| async move {
                    ctx.sleep(Duration::from_millis(1)).await?;
                    panic!("sensor driver crashed");
                }),
            )
            .implements("check"),
        )
        .recipe(
            RecipeDecl::new(
                "bad_action",
                recipe(|ctx: RecipeContext| async move {
                    let reading = ctx.action(|_| Ok(exploding_reading())).await?;
                    ctx.set("sure", reading > 0).await
                }),
            )
            .implements("verify"),
        );
    let system = System::new(Domain::new());
    system.spawn(flaky).expect("valid");
    system
        .spawn(AgentModel::new("steady").controllable("x", 0))
        .expect("valid");
    let err = system
        .make(is_true("flaky", "ok"))
        .await
        .expect_err("the recipe panicked");
    let panics: Vec<String> = err
        .nodes()
        .iter()
        .filter_map(|n| match &n.kind {
            FailureKind::Panic { message } => Some(format!(
                "{} {}: {message}",
                n.agent,
                n.recipe.clone().unwrap_or_default()
            )),
            _ => None,
        })
        .collect();
    assert_eq!(
        panics,
        vec!["flaky boom: sensor driver crashed".to_string()]
    );
    let err = system
        .make(is_true("flaky", "sure"))
        .await
        .expect_err("the action panicked");
    assert!(
        err.to_string()
            .contains("recipe bad_action: panic: action exploded"),
        "{err}"
    );
    // The process, the other agents and the panicking agent itself keep going.
    system
        .make(eq(var("steady", "x"), val(3)))
        .await
        .expect("steady still answers");
    system
        .make(eq(var("flaky", "mode"), val(2)))
        .await
        .expect("flaky still answers");
    assert_no_leak(&system).await;
}

/// LANGUAGE.md §8: the sender's variables are a snapshot, a third agent's are live.
#[tokio::test(start_paused = true)]
async fn the_senders_variables_are_snapshots_and_a_third_agents_are_live() {
    let pilot = AgentModel::new("pilot")
        .readable("cruise", 3)
        .readable("flying", false)
        .task(TaskDecl::new("fly").post(is_true("pilot", "flying")))
        .recipe(
            RecipeDecl::new(
                "fly_r",
                recipe(|ctx: RecipeContext| async move {
                    ctx.ensure(eq(var("control", "speed"), var("pilot", "cruise")))
                        .await?;
                    ctx.ensure(eq(var("control", "tracker"), var("3DPath", "plan")))
                        .await?;
                    ctx.set("cruise", 9).await?;
                    ctx.set("flying", true).await?;
                    loop {
                        ctx.sleep(Duration::from_millis(10)).await?;
                    }
                }),
            )
            .implements("fly")
            .constrains("control"),
        );
    let path = AgentModel::new("3DPath").controllable("plan", 1);
    let control = AgentModel::new("control")
        .controllable("speed", 0)
        .controllable("tracker", 0);
    let system = System::new(Domain::new());
    for a in [pilot, path, control] {
        system.spawn(a).expect("valid");
    }
    let flying = system
        .ensure(is_true("pilot", "flying"))
        .await
        .expect("flies");
    assert!(
        !system
            .recorder()
            .sent_with_goal("control::speed == 3")
            .is_empty(),
        "cruise was snapshot as 3"
    );
    for plan in [4, 7] {
        system
            .make(eq(var("3DPath", "plan"), val(plan)))
            .await
            .expect("assignable");
        tokio::time::sleep(Duration::from_millis(1)).await;
        assert_eq!(
            system.value(&VarRef::new("control", "tracker")).await,
            Some(Value::Int(plan)),
            "follows the plan"
        );
    }
    assert_eq!(
        system.value(&VarRef::new("control", "speed")).await,
        Some(Value::Int(3)),
        "not the new cruise"
    );
    use LifeState::*;
    assert_eq!(
        states(&system, "control::tracker == 3DPath::plan"),
        vec![
            Pending,
            Holding,
            TemporarilyFailed,
            HoldingAgain,
            TemporarilyFailed,
            HoldingAgain
        ]
    );
    flying.release().await;
    assert_no_leak(&system).await;
}

/// `boss` works with `left` (preferred) or `right`, each of which it ensures `on` of.
fn boss_left_and_right() -> System {
    let via = |name: &str, helper: &'static str, prefer: i64| {
        RecipeDecl::new(
            name,
            recipe(move |ctx: RecipeContext| async move {
                ctx.ensure(is_true(helper, "on")).await?;
                ctx.sleep(Duration::from_millis(50)).await?;
                ctx.set("done", true).await
            }),
        )
        .implements("work")
        .constrains(helper)
        .prefer(prefer)
    };
    let boss = AgentModel::new("boss")
        .readable("done", false)
        .task(TaskDecl::new("work").post(is_true("boss", "done")))
        .recipe(via("with_left", "left", 2))
        .recipe(via("with_right", "right", 1));
    let system = System::new(Domain::new());
    system.spawn(boss).expect("valid");
    system
        .spawn(AgentModel::new("left").controllable("on", false))
        .expect("valid");
    system
        .spawn(AgentModel::new("right").controllable("on", false))
        .expect("valid");
    system
}

/// The failure `with_left` ended with, as its record prints it.
fn with_left_failure(system: &System) -> Option<String> {
    system
        .recorder()
        .records()
        .iter()
        .find_map(|r| match &r.event {
            roar_runtime::Event::RecipeEnded {
                recipe,
                failure: Some(f),
                ..
            } if recipe == "with_left" => Some(f.to_string()),
            _ => None,
        })
}

/// docs/DESIGN.md, §6: an agent that disappears turns what depends on it into *agent
/// down* failures, and recovery proceeds as for any failure; nothing hangs.
#[tokio::test(start_paused = true)]
async fn an_agent_that_disappears_fails_what_depends_on_it_and_recovery_follows() {
    let system = boss_left_and_right();
    let (done, stopped) = tokio::join!(system.make(is_true("boss", "done")), async {
        tokio::time::sleep(Duration::from_millis(10)).await;
        system.stop("left")
    });
    assert!(stopped);
    done.expect("boss recovers through right");
    assert_eq!(
        chosen(&system),
        pairs(&[("boss", "with_left"), ("boss", "with_right")])
    );
    assert_eq!(
        with_left_failure(&system).as_deref(),
        Some(
            "boss task work recipe with_left #2 `left::on == true`: a constraint it needs failed\n  \
             caused by: left: agent `left` is down"
        )
    );
    assert_no_leak(&system).await;
}

/// Found by the fault campaign (`tests/fault_campaign.rs`, seed 7: stereo stopped,
/// then targetPos ensured `stereo::heading`): a constraint on an agent stopped
/// *before* it was made was refused as naming an *unknown agent*, a mistake of the
/// goal no recipe recovers from, instead of failing with *agent down*. A stopped agent
/// existed: its names still check, and the constraint fails as on any agent that
/// went away, so recovery follows.
#[tokio::test(start_paused = true)]
async fn a_constraint_on_an_agent_stopped_before_fails_with_agent_down_not_unknown_name() {
    let system = boss_left_and_right();
    assert!(system.stop("left"));
    system
        .make(is_true("boss", "done"))
        .await
        .expect("boss recovers through right");
    assert_eq!(
        with_left_failure(&system).as_deref(),
        Some(
            "boss task work recipe with_left #2 `left::on == true`: a constraint it needs failed\n  \
             caused by: left: agent `left` is down"
        )
    );
    assert_no_leak(&system).await;
}

/// The other direction: when a requester disappears, the constraints it held on
/// others are released, so nothing leaks.
#[tokio::test(start_paused = true)]
async fn the_constraints_of_an_agent_that_disappears_are_released() {
    let holder = AgentModel::new("holder")
        .readable("holding", false)
        .task(TaskDecl::new("hold").post(is_true("holder", "holding")))
        .recipe(
            RecipeDecl::new(
                "hold_r",
                recipe(|ctx: RecipeContext| async move {
                    ctx.ensure(is_true("door", "open")).await?;
                    ctx.set("holding", true).await?;
                    loop {
                        ctx.sleep(Duration::from_millis(10)).await?;
                    }
                }),
            )
            .implements("hold")
            .constrains("door"),
        );
    let system = System::new(Domain::new());
    system.spawn(holder).expect("valid");
    system
        .spawn(AgentModel::new("door").controllable("open", false))
        .expect("valid");
    let mut held = system
        .ensure(is_true("holder", "holding"))
        .await
        .expect("holds");
    assert_eq!(system.live_constraints().await.len(), 2);
    assert!(system.stop("holder"));
    assert_eq!(
        held.next_update().await,
        None,
        "the mission sees its target go"
    );
    assert_eq!(
        states(&system, "door::open == true"),
        vec![LifeState::Pending, LifeState::Holding, LifeState::Released]
    );
    assert_no_leak(&system).await;
}

/// Found by the fault campaign (`tests/fault_campaign.rs`, seeds 1903 and 5247: the
/// operator stopped waiting for an `ensure` still pending when the mission ended):
/// a mission's `make` or `ensure` whose future is dropped before it answers left its
/// constraint alive for ever, with everything serving it, since the mission is no
/// agent whose going the target watches. Dropped, it is released.
#[tokio::test(start_paused = true)]
async fn a_mission_request_dropped_before_it_answers_is_released() {
    let system = boss_left_and_right();
    tokio::select! {
        _ = system.make(is_true("boss", "done")) => panic!("boss takes 50 ms"),
        () = tokio::time::sleep(Duration::from_millis(10)) => {}
    }
    assert_no_leak(&system).await;
    let mut held = tokio::select! {
        held = system.ensure(is_true("left", "on")) => held.expect("left is controllable"),
        () = tokio::time::sleep(Duration::from_millis(10)) => panic!("left holds at once"),
    };
    drop(held.next_update());
    drop(held);
    assert_no_leak(&system).await;
}

/// A crane whose `end` block parks the hook with an action that never returns (its
/// hardware stopped answering): the release of what the recipe served must not wait
/// for it for ever.
fn crane_with_a_hanging_end() -> AgentModel {
    AgentModel::new("crane")
        .readable("lifting", false)
        .task(TaskDecl::new("lift").post(is_true("crane", "lifting")))
        .recipe(
            RecipeDecl::new(
                "lift_r",
                recipe(|ctx: RecipeContext| async move { ctx.set("lifting", true).await }),
            )
            .implements("lift")
            .end(recipe(|ctx: RecipeContext| async move {
                ctx.action(|_| Ok(std::future::pending::<Result<(), &str>>()))
                    .await?;
                ctx.set("lifting", false).await
            })),
        )
}

#[tokio::test(start_paused = true)]
async fn an_end_block_that_hangs_is_cancelled_at_the_end_limit_and_the_release_completes() {
    let system = System::new(Domain::new());
    system
        .spawn(crane_with_a_hanging_end().end_limit(Duration::from_secs(2)))
        .expect("valid");
    let lifting = system
        .ensure(is_true("crane", "lifting"))
        .await
        .expect("lifts");
    let id = lifting.id();
    let began = tokio::time::Instant::now();
    tokio::time::timeout(Duration::from_secs(60), lifting.release())
        .await
        .expect("the release completes");
    assert_eq!(
        began.elapsed(),
        Duration::from_secs(2),
        "released once the end block was cancelled at its limit"
    );
    use LifeState::*;
    assert_eq!(
        system.recorder().states_of(id),
        vec![Pending, Holding, Released]
    );
    // The run ends with the timeout in it, located at the recipe.
    let ended = system
        .recorder()
        .records()
        .into_iter()
        .find_map(|r| match r.event {
            roar_runtime::record::Event::RecipeEnded {
                recipe, failure, ..
            } if recipe == "lift_r" => Some(failure),
            _ => None,
        });
    let failure = ended.flatten().expect("the run ended with a failure");
    assert_eq!(failure.kind, FailureKind::Timeout);
    assert_eq!(failure.recipe.as_deref(), Some("lift_r"));
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn the_end_limit_defaults_to_ten_seconds() {
    assert_eq!(
        crane_with_a_hanging_end().end_limit,
        AgentModel::DEFAULT_END_LIMIT
    );
    let system = System::new(Domain::new());
    system.spawn(crane_with_a_hanging_end()).expect("valid");
    let lifting = system
        .ensure(is_true("crane", "lifting"))
        .await
        .expect("lifts");
    let began = tokio::time::Instant::now();
    tokio::time::timeout(Duration::from_secs(60), lifting.release())
        .await
        .expect("the release completes");
    assert_eq!(began.elapsed(), Duration::from_secs(10));
    assert_no_leak(&system).await;
}

/// A belt whose driver loop says it is alive every 100 ms for `beats` steps, then
/// stops answering without returning (the driver hung), or, with `beats` at 0, never
/// says anything and returns after 30 s.
fn belt(beats: u32) -> AgentModel {
    AgentModel::new("belt")
        .readable("running", false)
        .task(TaskDecl::new("run").post(is_true("belt", "running")))
        .recipe(
            RecipeDecl::new(
                "drive",
                recipe(move |ctx: RecipeContext| async move {
                    ctx.set("running", true).await?;
                    ctx.action(|acting| {
                        Ok(async move {
                            if beats == 0 {
                                tokio::time::sleep(Duration::from_secs(30)).await;
                                return Ok::<(), &str>(());
                            }
                            for _ in 0..beats {
                                tokio::time::sleep(Duration::from_millis(100)).await;
                                acting.alive();
                            }
                            std::future::pending().await
                        })
                    })
                    .await
                }),
            )
            .implements("run")
            .end(recipe(|ctx: RecipeContext| async move {
                ctx.set("running", false).await
            })),
        )
        .stall_limit(Duration::from_secs(2))
}

#[tokio::test(start_paused = true)]
async fn an_action_that_said_it_is_alive_and_falls_silent_fails_with_a_timeout_at_the_stall_limit()
{
    let system = System::new(Domain::new());
    system.spawn(belt(10)).expect("valid");
    let began = tokio::time::Instant::now();
    let mut running = system
        .ensure(is_true("belt", "running"))
        .await
        .expect("runs");
    let failure = loop {
        match tokio::time::timeout(Duration::from_secs(60), running.next_update()).await {
            Ok(Some(Update::Failed(f))) => break f,
            Ok(Some(_)) => {}
            other => panic!("the stalled drive must fail the ensure, got {other:?}"),
        }
    };
    // Ten beats (1 s), then the stall limit (2 s).
    assert_eq!(began.elapsed(), Duration::from_secs(3));
    let cause = failure.root_causes();
    assert_eq!(cause.len(), 1, "{failure}");
    assert_eq!(cause[0].kind, FailureKind::Timeout, "{failure}");
    assert_eq!(cause[0].recipe.as_deref(), Some("drive"), "{failure}");
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn an_action_that_never_says_it_is_alive_is_not_watched() {
    let system = System::new(Domain::new());
    system.spawn(belt(0)).expect("valid");
    let mut running = system
        .ensure(is_true("belt", "running"))
        .await
        .expect("runs");
    // Well past the stall limit, the call (30 s, silent) is still running: nothing
    // failed.
    let update = tokio::time::timeout(Duration::from_secs(20), running.next_update()).await;
    assert!(update.is_err(), "no update while it runs: {update:?}");
    assert_eq!(
        AgentModel::new("x").stall_limit,
        AgentModel::DEFAULT_STALL_LIMIT
    );
    running.release().await;
    assert_no_leak(&system).await;
}
