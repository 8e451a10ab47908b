//! The action link (runtime/src/transport/zenoh_link/actions.rs) between two systems
//! in one process: a hand-made `lamp` agent runs in one, the functional layer of its
//! actions in the other. What the action sets there reaches the lamp's variables here
//! (a `wait` on them wakes), the action reads the values the call carried, a call
//! released here is cancelled there, a pause of the calling recipe here reads as a
//! pause there (and the resume as a resume), and a server that goes away fails the
//! call in bounded time instead of leaving the recipe waiting.

#![cfg(feature = "zenoh")]

mod support;
#[path = "support/zenoh.rs"]
mod zenoh_support;

use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use roar_runtime::action::CallState;
use roar_runtime::expr::build::*;
use roar_runtime::remote::{ActionCall, ActionFailure, ActionForwarder};
use roar_runtime::transport::{LinkForwarder, SERVER_PATIENCE, ServedActions};
use roar_runtime::{
    ActionContext, AgentModel, Domain, Link, MissionConstraint, RecipeContext, RecipeDecl, System,
    TaskDecl, Value, VarRef, ZenohConfig, recipe,
};
use support::*;
use zenoh_support::*;

/// `lamp`: `light` calls `glow(steps)` and is lit once the level it publishes reaches
/// the steps; `hum` (for `humming`) calls `hum()`, which never returns; `drone` (for
/// `droning`) ensures the switch is ready, then calls `hum()`.
fn lamp(forwarder: LinkForwarder) -> AgentModel {
    let glow = forwarder.clone();
    let drone = forwarder.clone();
    AgentModel::new("lamp")
        .readable("level", 0)
        .readable("lit", false)
        .readable("humming", false)
        .readable("droning", false)
        .task(TaskDecl::new("light").post(is_true("lamp", "lit")))
        .task(TaskDecl::new("hum").post(is_true("lamp", "humming")))
        .task(TaskDecl::new("drone").post(is_true("lamp", "droning")))
        .recipe(
            RecipeDecl::new(
                "drone_r",
                recipe(move |ctx: RecipeContext| {
                    let forwarder = drone.clone();
                    async move {
                        ctx.ensure(is_true("switch", "ready")).await?;
                        ctx.set("droning", true).await?;
                        let call = ActionCall::new("lamp", "hum", Vec::new());
                        ctx.action(|acting| Ok(remote(&forwarder, call, acting)))
                            .await?;
                        Ok(())
                    }
                }),
            )
            .implements("drone")
            .constrains("switch"),
        )
        .recipe(
            RecipeDecl::new(
                "glow",
                recipe(move |ctx: RecipeContext| {
                    let forwarder = glow.clone();
                    async move {
                        let call = ActionCall::new("lamp", "glow", vec![Value::Int(3)]);
                        let done = ctx
                            .action(|acting| Ok(remote(&forwarder, call, acting)))
                            .await?;
                        ctx.wait(ge(var("lamp", "level"), val(3))).await?;
                        ctx.set("lit", done).await
                    }
                }),
            )
            .implements("light"),
        )
        .recipe(
            RecipeDecl::new(
                "buzz",
                recipe(move |ctx: RecipeContext| {
                    let forwarder = forwarder.clone();
                    async move {
                        ctx.set("humming", true).await?;
                        let call = ActionCall::new("lamp", "hum", Vec::new());
                        ctx.action(|acting| Ok(remote(&forwarder, call, acting)))
                            .await?;
                        Ok(())
                    }
                }),
            )
            .implements("hum"),
        )
}

/// `switch`: ready once prepared; a glitch makes it unready for 200 ms, then it
/// repairs itself (a temporary failure, as `map` in the paper's Figure 4).
fn switch() -> AgentModel {
    AgentModel::new("switch")
        .readable("ready", false)
        .controllable("glitch", false)
        .task(TaskDecl::new("prepare").post(is_true("switch", "ready")))
        .recipe(
            RecipeDecl::new(
                "prepare_r",
                recipe(|ctx: RecipeContext| async move {
                    ctx.set("ready", true).await?;
                    loop {
                        ctx.wait(is_true("switch", "glitch")).await?;
                        ctx.set("ready", false).await?;
                        ctx.sleep(std::time::Duration::from_millis(200)).await?;
                        ctx.set("glitch", false).await?;
                        ctx.set("ready", true).await?;
                    }
                }),
            )
            .implements("prepare"),
        )
}

/// A forwarded call as an action: a failure the lamp has no error for is its message.
async fn remote(
    forwarder: &LinkForwarder,
    call: ActionCall,
    ctx: ActionContext,
) -> Result<Value, String> {
    forwarder.call(call, ctx).await.map_err(|e| e.to_string())
}

/// A call as the server received it: agent, calling recipe, the level it carried.
type SentCall = (String, Option<String>, Option<Value>);

/// What the serving side saw: each call's agent, recipe and the level it was sent, how
/// each `hum` ended, and each pause (`true`) and resume (`false`) of a `hum`.
#[derive(Clone, Default)]
struct Seen {
    calls: Arc<Mutex<Vec<SentCall>>>,
    hums: Arc<Mutex<Vec<CallState>>>,
    pauses: Arc<Mutex<Vec<bool>>>,
}

/// The lamp's functional layer: `glow(n)` publishes the levels 1 to `n`; `hum()` runs
/// until cancelled.
async fn lamp_layer(
    seen: Seen,
    call: ActionCall,
    ctx: ActionContext,
) -> Result<Value, ActionFailure> {
    let sent = (
        ctx.agent().to_string(),
        ctx.recipe().map(str::to_string),
        ctx.get("level"),
    );
    seen.calls
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .push(sent);
    match (call.action.as_str(), call.args.as_slice()) {
        ("glow", [Value::Int(n)]) => {
            for level in 1..=*n {
                ctx.set("level", level)
                    .await
                    .map_err(|f| ActionFailure::Transport(f.to_string()))?;
            }
            Ok(Value::Bool(true))
        }
        ("hum", []) => {
            let hums = seen.hums.clone();
            let watcher = ctx.clone();
            tokio::spawn(async move {
                let how = watcher.ended().await;
                hums.lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .push(how);
            });
            // The action's own future is not polled while paused: a watcher sees it.
            let (pauses, watcher) = (seen.pauses.clone(), ctx.clone());
            tokio::spawn(async move {
                let push = |paused| {
                    pauses
                        .lock()
                        .unwrap_or_else(PoisonError::into_inner)
                        .push(paused)
                };
                loop {
                    watcher.paused().await;
                    if watcher.state() != CallState::Running {
                        return;
                    }
                    push(true);
                    watcher.resumed().await;
                    if watcher.state() != CallState::Running {
                        return;
                    }
                    push(false);
                }
            });
            std::future::pending().await
        }
        _ => Err(ActionFailure::BadCall(format!("no action {call}"))),
    }
}

struct Sides {
    caller: System,
    caller_link: Link,
    server: Option<(System, Link, ServedActions)>,
    seen: Seen,
}

/// The lamp in one system, its actions served by the other.
async fn sides(name: &str) -> Sides {
    let port = free_port();
    let server = System::new(Domain::new());
    let server_link = within(
        "the server connects",
        server.connect(ZenohConfig::loopback(
            name,
            Some(endpoint(port)),
            Vec::new(),
        )),
    )
    .await
    .expect("a session");
    let seen = Seen::default();
    let handler = {
        let seen = seen.clone();
        move |call, ctx| lamp_layer(seen.clone(), call, ctx)
    };
    let served = within("serving", server_link.serve_actions(&["lamp"], handler))
        .await
        .expect("serving lamp's actions");
    let caller = System::new(Domain::new());
    let caller_link = within(
        "the caller connects",
        caller.connect(ZenohConfig::loopback(name, None, vec![endpoint(port)])),
    )
    .await
    .expect("a session");
    let forwarder = within("a forwarder", caller_link.forward_actions())
        .await
        .expect("forwarding");
    let mut served_now = forwarder.served();
    within(
        "the server is seen",
        served_now.wait_for(|s| s.contains("lamp")),
    )
    .await
    .expect("the forwarder lives");
    caller.spawn(lamp(forwarder)).expect("a valid model");
    caller.spawn(switch()).expect("a valid model");
    Sides {
        caller,
        caller_link,
        server: Some((server, server_link, served)),
        seen,
    }
}

impl Sides {
    /// Ensures `lamp::var` (a recipe that calls `hum()`) and waits until the call runs
    /// in the serving process.
    async fn hum_running(&self, var: &str) -> MissionConstraint {
        let held = within(var, self.caller.ensure(is_true("lamp", var)))
            .await
            .expect("its recipe runs");
        let (_, _, served) = self.server.as_ref().expect("serving");
        eventually("hum runs there", async || {
            served.calls_in_flight().len() == 1
        })
        .await;
        held
    }
}

async fn lamp_value(system: &System, var: &str) -> Option<Value> {
    system.value(&VarRef::new("lamp", var)).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn what_the_remote_action_sets_reaches_the_caller_and_wakes_its_wait() {
    let sides = sides(&format!("actions-set-{}", std::process::id())).await;
    within("light", sides.caller.make(is_true("lamp", "lit")))
        .await
        .expect("glow published level 3 and answered true");
    assert_eq!(
        lamp_value(&sides.caller, "level").await,
        Some(Value::Int(3))
    );
    assert_eq!(
        lamp_value(&sides.caller, "lit").await,
        Some(Value::Bool(true))
    );
    let calls = sides
        .seen
        .calls
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .clone();
    assert_eq!(
        calls,
        [(
            "lamp".to_string(),
            Some("glow".to_string()),
            Some(Value::Int(0))
        )],
        "the call carried its recipe and the lamp's values"
    );
    let stats = sides.caller_link.stats();
    assert_eq!(
        stats.refused_malformed + stats.refused_version,
        0,
        "{stats:?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_call_released_here_is_cancelled_there() {
    let sides = sides(&format!("actions-cancel-{}", std::process::id())).await;
    let humming = sides.hum_running("humming").await;
    let (_, _, served) = sides.server.as_ref().expect("serving");
    assert_eq!(
        served.calls_in_flight(),
        [("lamp".to_string(), Some("buzz".to_string()))]
    );
    within("release", humming.release()).await;
    eventually("no call left there", async || {
        served.calls_in_flight().is_empty()
    })
    .await;
    eventually("the action's watcher saw the cancel", async || {
        *sides
            .seen
            .hums
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            == [CallState::Cancelled]
    })
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pause_of_the_calling_recipe_pauses_the_call_there_until_the_resume() {
    let sides = sides(&format!("actions-pause-{}", std::process::id())).await;
    let droning = sides.hum_running("droning").await;
    let (_, _, served) = sides.server.as_ref().expect("serving");
    let pauses = || {
        sides
            .seen
            .pauses
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    };
    assert_eq!(pauses(), [false; 0], "not paused before the glitch");
    // The switch's glitch breaks drone_r's ensure: the recipe pauses (docs/DESIGN.md,
    // §3.3), and so does its call in the other process; the repair resumes both.
    within("glitch", sides.caller.make(is_true("switch", "glitch")))
        .await
        .expect("glitch is controllable");
    eventually("the call there reads paused", async || pauses() == [true]).await;
    assert_eq!(
        served.calls_in_flight(),
        [("lamp".to_string(), Some("drone_r".to_string()))],
        "paused, not cancelled"
    );
    eventually("and resumed once the switch is ready again", async || {
        pauses() == [true, false]
    })
    .await;
    within("release", droning.release()).await;
    eventually("no call left there", async || {
        served.calls_in_flight().is_empty()
    })
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_that_goes_away_fails_the_call_in_bounded_time() {
    let mut sides = sides(&format!("actions-gone-{}", std::process::id())).await;
    let humming = sides.hum_running("humming").await;
    if let Some((system, link, served)) = sides.server.take() {
        drop(served);
        link.close().await;
        drop(system);
    }
    // buzz fails with the transport's reason: its action ended, it does not wait.
    let failed = |records: &[roar_runtime::Record]| {
        records.iter().find_map(|r| match &r.event {
            roar_runtime::Event::RecipeEnded {
                recipe,
                failure: Some(f),
                ..
            } if recipe == "buzz" => Some(f.to_string()),
            _ => None,
        })
    };
    eventually("buzz fails", async || {
        failed(&sides.caller.recorder().records()).is_some()
    })
    .await;
    let failure = failed(&sides.caller.recorder().records()).unwrap_or_default();
    assert!(
        failure.contains("went away"),
        "the reason names the lost server: {failure}"
    );
    drop(humming);
    // Unserved, a new call fails within the patience rather than waiting for ever.
    let light = within("light", sides.caller.make(is_true("lamp", "lit"))).await;
    let failure = light.expect_err("nobody serves glow");
    assert!(
        failure
            .to_string()
            .contains("no process serves the actions of `lamp`"),
        "{failure}"
    );
}

/// Found by the rover's multi-process campaign (`tests/multiprocess_campaign.rs`, seed
/// 36: a process whose link dropped found the robot gone, and control's `end` block
/// called `halt()`): a call waiting for a server went on waiting the whole
/// [`SERVER_PATIENCE`] after its link closed, so the recipe run outlived its process's
/// last record. A closing link ends it at once.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_call_waiting_for_a_server_ends_when_its_link_closes() {
    let sides = sides(&format!("actions-closing-{}", std::process::id())).await;
    let forwarder = within("a forwarder", sides.caller_link.forward_actions())
        .await
        .expect("forwarding");
    let (ctx, _call) = ActionContext::relayed("nobody", None, [], |_, _| {});
    let waiting = tokio::spawn(async move {
        let call = ActionCall::new("nobody", "work", Vec::new());
        forwarder.call(call, ctx).await
    });
    tokio::time::sleep(Duration::from_millis(200)).await;
    assert!(!waiting.is_finished(), "nobody serves `nobody` yet");
    within("close", sides.caller_link.close()).await;
    let ended = tokio::time::timeout(SERVER_PATIENCE / 5, waiting).await;
    match ended {
        Ok(Ok(Err(ActionFailure::Transport(reason)))) => {
            assert!(reason.contains("closed"), "{reason}")
        }
        other => panic!("the call ends with the link, as a transport failure: {other:?}"),
    }
}
