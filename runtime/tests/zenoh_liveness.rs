//! Liveness over Zenoh: an agent whose process leaves (its link closed, its system
//! dropped) or that is stopped turns what depends on it into *agent down* within a
//! bound, and the rest recovers as from any failure (docs/DESIGN.md, §4, §6).

#![cfg(feature = "zenoh")]

mod support;
#[path = "support/zenoh.rs"]
mod zenoh_support;

use std::time::Duration;

use roar_runtime::expr::build::*;
use roar_runtime::record::Event;
use roar_runtime::{
    AgentModel, Expr, FailureKind, RecipeContext, RecipeDecl, TaskDecl, Update, recipe,
};
use support::*;
use zenoh_support::*;

fn is_true(agent: &str, v: &str) -> Expr {
    eq(var(agent, v), val(true))
}

/// `pos` moves through the map `far` (preferred, in the other process) or `near`.
fn pos() -> AgentModel {
    let via = |name: &str, map: &'static str, prefer: i64| {
        RecipeDecl::new(
            name,
            recipe(move |ctx: RecipeContext| async move {
                ctx.ensure(is_true(map, "fresh")).await?;
                ctx.set("moving", true).await?;
                loop {
                    ctx.sleep(Duration::from_millis(20)).await?;
                }
            }),
        )
        .implements("navigate")
        .constrains(map)
        .prefer(prefer)
    };
    AgentModel::new("pos")
        .readable("moving", false)
        .task(TaskDecl::new("navigate").post(is_true("pos", "moving")))
        .recipe(via("via_far", "far", 2))
        .recipe(via("via_near", "near", 1))
}

fn map(name: &str) -> AgentModel {
    AgentModel::new(name).controllable("fresh", false)
}

/// The mission's ensure holds through `far`; `leave` makes far disappear; pos must
/// report the trouble, recover through `near`, and hold again, all within the bound.
async fn far_goes_away(name: &str, leave: impl AsyncFnOnce(Side)) {
    let (a, b) = pair(name, vec![pos(), map("near")], vec![map("far")]).await;
    let mut navigating = a
        .system
        .constrain(
            roar_runtime::ConstraintKind::Ensure,
            is_true("pos", "moving"),
        )
        .expect("sent");
    assert_eq!(
        within("holding", navigating.next_update()).await,
        Some(Update::Holding)
    );
    assert_eq!(
        chosen(&a.system),
        pairs(&[("pos", "via_far")]),
        "{}",
        log(&a.system)
    );
    leave(b).await;
    assert_eq!(
        within("trouble", navigating.next_update()).await,
        Some(Update::TemporarilyFailed),
        "{}",
        log(&a.system)
    );
    assert_eq!(
        within("recovered", navigating.next_update()).await,
        Some(Update::HoldingAgain),
        "{}",
        log(&a.system)
    );
    assert_eq!(
        chosen(&a.system),
        pairs(&[("pos", "via_far"), ("pos", "via_near")])
    );
    let down = a.system.recorder().records().into_iter().any(
        |r| matches!(&r.event, Event::AgentDown { agent } if agent == "far" && r.agent == "pos"),
    );
    assert!(down, "pos saw far down:\n{}", log(&a.system));
    within("release", navigating.release()).await;
    assert_no_leak(&a.system).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_process_that_closes_its_link_mid_ensure_is_agent_down_and_the_rest_recovers() {
    far_goes_away("leave-close", async |b: Side| b.link.close().await).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_process_dropped_mid_ensure_is_agent_down_and_the_rest_recovers() {
    far_goes_away("leave-drop", async |b: Side| drop(b)).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_remote_agent_stopped_mid_ensure_is_agent_down_and_the_rest_recovers() {
    far_goes_away("leave-stop", async |b: Side| {
        assert!(b.system.stop("far"));
        // The process stays: only the agent's token goes.
        tokio::time::sleep(Duration::from_millis(200)).await;
        drop(b);
    })
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_missions_make_on_an_agent_whose_process_leaves_fails_with_agent_down() {
    let slow = AgentModel::new("slow")
        .readable("done", false)
        .task(TaskDecl::new("work").post(is_true("slow", "done")))
        .recipe(
            RecipeDecl::new(
                "forever",
                recipe(|ctx: RecipeContext| async move {
                    ctx.sleep(Duration::from_secs(600)).await?;
                    ctx.set("done", true).await
                }),
            )
            .implements("work"),
        );
    let (a, b) = pair("make-down", Vec::new(), vec![slow]).await;
    let mut working = a
        .system
        .constrain(roar_runtime::ConstraintKind::Make, is_true("slow", "done"))
        .expect("sent");
    eventually("the recipe runs", async || {
        !b.system.recorder().recipes_chosen().is_empty()
    })
    .await;
    b.link.close().await;
    // The target is gone: no update ever comes, the mission's wait ends.
    assert_eq!(within("down", working.next_update()).await, None);
    // slow existed: a new goal on it fails with agent down, as on a stopped local
    // agent, not as a misspelt name (docs/DESIGN.md, §6).
    let err = within("make", a.system.make(is_true("slow", "done")))
        .await
        .expect_err("nobody runs slow any more");
    assert!(
        matches!(&err.kind, FailureKind::AgentDown { agent } if agent == "slow"),
        "{err}"
    );
}

/// Found by the multi-process campaign (the rover's `tests/multiprocess_campaign.rs`,
/// seeds 4, 12, 20, 36: nav's process stopped past the lease, then pos asked nav for a
/// path): a constraint on a remote agent whose process had gone *before* it was made
/// was refused as naming an *unknown agent*, a mistake of the goal no recipe recovers
/// from, instead of failing with *agent down*, as on a stopped local agent. A remote
/// agent seen once still names an agent: pos recovers through near.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_constraint_on_an_agent_whose_process_left_before_fails_with_agent_down() {
    let (a, b) = pair("gone-before", vec![pos(), map("near")], vec![map("far")]).await;
    b.link.close().await;
    eventually("a sees far go", async || {
        a.system.make(is_true("far", "fresh")).await.is_err()
    })
    .await;
    let mut navigating = a
        .system
        .constrain(
            roar_runtime::ConstraintKind::Ensure,
            is_true("pos", "moving"),
        )
        .expect("sent");
    assert_eq!(
        within("holding", navigating.next_update()).await,
        Some(Update::Holding),
        "{}",
        log(&a.system)
    );
    assert_eq!(
        chosen(&a.system),
        pairs(&[("pos", "via_far"), ("pos", "via_near")])
    );
    let via_far = a
        .system
        .recorder()
        .records()
        .into_iter()
        .find_map(|r| match r.event {
            Event::RecipeEnded {
                recipe,
                failure: Some(f),
                ..
            } if recipe == "via_far" => Some(f.to_string()),
            _ => None,
        });
    assert!(
        via_far
            .as_deref()
            .is_some_and(|f| f.ends_with("caused by: far: agent `far` is down")),
        "{via_far:?}"
    );
    within("release", navigating.release()).await;
    assert_no_leak(&a.system).await;
}

/// A process that closed its own link (its mission ended, its peers went away) still
/// has agents that may plan: a constraint of theirs on a remote agent it saw is an
/// agent down, not a misspelt name (the directory keeps the names its link saw).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn after_its_own_link_closed_a_process_still_knows_the_remote_agents_it_saw() {
    let (a, _b) = pair("closed-here", vec![pos(), map("near")], vec![map("far")]).await;
    eventually("a sees far", async || {
        a.system.make(is_true("far", "fresh")).await.is_ok()
    })
    .await;
    a.link.close().await;
    let refused = within("refused", a.system.make(is_true("far", "fresh"))).await;
    let Err(failure) = refused else {
        panic!("far is gone for a: the make must fail")
    };
    assert!(
        matches!(&failure.kind, FailureKind::AgentDown { agent } if agent == "far"),
        "{failure}"
    );
    let typo = within("refused", a.system.make(is_true("fra", "fresh"))).await;
    assert!(
        matches!(
            typo.as_ref().map_err(|f| &f.kind),
            Err(FailureKind::UnknownName { .. })
        ),
        "a name never seen is still refused as unknown"
    );
}
