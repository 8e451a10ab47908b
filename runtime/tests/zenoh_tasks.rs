//! Every task of a connected system is owned (ARCHITECTURE.md, "Invariants"): the
//! link's tasks (proxies' forwarders, replies waiting for their agent, the declaration
//! and watch of each local agent) belong to the link, the agents' to the system. A
//! mission across two processes, run twice, leaves no more tasks the second time;
//! dropping the systems ends every task, the links' included, and dropping the links
//! then leaves nothing (their last task closes the session and ends). Counted with
//! tokio's own figure of the tasks alive on the test's runtime, where both systems
//! and both links run (Zenoh's own threads are not tokio tasks of it).

#![cfg(feature = "zenoh")]

mod support;
#[path = "support/zenoh.rs"]
mod zenoh_support;

use std::time::Duration;

use roar_runtime::{AgentModel, RecipeContext, RecipeDecl, TaskDecl, recipe};
use support::*;
use zenoh_support::*;

fn alive() -> usize {
    tokio::runtime::Handle::current()
        .metrics()
        .num_alive_tasks()
}

/// `boss` (in one process) works while it ensures `left::on` (in the other); its
/// `end` block resets `working`, so that the same mission runs again once released.
fn boss() -> AgentModel {
    AgentModel::new("boss")
        .readable("working", false)
        .task(TaskDecl::new("work").post(is_true("boss", "working")))
        .recipe(
            RecipeDecl::new(
                "with_left",
                recipe(|ctx: RecipeContext| async move {
                    ctx.ensure(is_true("left", "on")).await?;
                    ctx.set("working", true).await?;
                    loop {
                        ctx.sleep(Duration::from_millis(20)).await?;
                    }
                }),
            )
            .end(recipe(|ctx: RecipeContext| async move {
                ctx.set("working", false).await
            }))
            .implements("work")
            .constrains("left"),
        )
}

/// The tasks alive once the count has stayed put for a while (replies and their
/// acknowledgements land on the real clock), at most [`BOUND`].
async fn steady() -> usize {
    within("a steady count", async {
        let mut last = alive();
        loop {
            tokio::time::sleep(Duration::from_millis(200)).await;
            let now = alive();
            if now == last {
                return now;
            }
            last = now;
        }
    })
    .await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_connected_system_owns_its_tasks_and_dropping_it_ends_them() {
    assert_eq!(alive(), 0, "a fresh runtime");
    let (a, b) = pair(
        "tasks",
        vec![boss()],
        vec![AgentModel::new("left").controllable("on", false)],
    )
    .await;
    assert!(alive() > 2, "agents and link tasks run");
    let mut after = Vec::new();
    for round in 0..2 {
        let working = within("ensure", a.system.ensure(is_true("boss", "working")))
            .await
            .unwrap_or_else(|f| panic!("round {round}: {f}"));
        within("release", working.release()).await;
        eventually("nothing alive", async || {
            a.system.live_constraints().await.is_empty()
                && b.system.live_constraints().await.is_empty()
        })
        .await;
        after.push(steady().await);
    }
    assert_eq!(
        after[0], after[1],
        "no run, reply or proxy task outlives its work: {after:?}"
    );
    // Dropping a system ends its agents and leaves the distributed system: the link's
    // tasks end with it, though the link itself is still held.
    let (
        Side {
            system: sa,
            link: la,
        },
        Side {
            system: sb,
            link: lb,
        },
    ) = (a, b);
    drop((sa, sb));
    eventually("every task ended", async || alive() == 0).await;
    // The links then close their sessions in a last task each, which ends.
    drop((la, lb));
    eventually("the closing tasks ended", async || alive() == 0).await;
}
