//! A fixed number of round trips, for instruction counts under callgrind (the
//! criterion bench `request_reply` measures time; this measures work).
//!
//! `round_trip_count <raw|relay|make> <n>`: `n` raw tokio request/replies (mpsc +
//! oneshot); or `n` of the make's message pattern in raw tokio (`relay`: the caller asks
//! a relay task, which asks a server and is answered on its own channel before it
//! answers: four wake-ups, as recipe, agent, target, agent); or `n` makes of an
//! already-true predicate by a recipe of `a` on agent `b`, as in `benches/runtime.rs`. Run it for two values of `n` under
//! `valgrind --tool=callgrind`: the difference of the totals divided by the
//! difference of the `n`s is the cost of one round trip, without the set-up.

use roar_runtime::expr::build::*;
use roar_runtime::{AgentModel, Domain, RecipeContext, RecipeDecl, System, TaskDecl, recipe};
use tokio::sync::{mpsc, oneshot};

async fn raw(n: u64) {
    let (tx, mut rx) = mpsc::unbounded_channel::<oneshot::Sender<u64>>();
    tokio::spawn(async move {
        while let Some(reply) = rx.recv().await {
            let _ = reply.send(1);
        }
    });
    for _ in 0..n {
        let (otx, orx) = oneshot::channel();
        let _ = tx.send(otx);
        let _ = std::hint::black_box(orx.await);
    }
}

enum RelayMsg {
    Ask(oneshot::Sender<u64>),
    Answered(u64),
}

async fn relay(n: u64) {
    let (server, mut requests) = mpsc::unbounded_channel::<mpsc::UnboundedSender<RelayMsg>>();
    tokio::spawn(async move {
        while let Some(back) = requests.recv().await {
            let _ = back.send(RelayMsg::Answered(1));
        }
    });
    let (tx, mut inbox) = mpsc::unbounded_channel::<RelayMsg>();
    let me = tx.clone();
    tokio::spawn(async move {
        let mut waiting = None;
        while let Some(msg) = inbox.recv().await {
            match msg {
                RelayMsg::Ask(reply) => {
                    waiting = Some(reply);
                    let _ = server.send(me.clone());
                }
                RelayMsg::Answered(v) => {
                    if let Some(reply) = waiting.take() {
                        let _ = reply.send(v);
                    }
                }
            }
        }
    });
    for _ in 0..n {
        let (otx, orx) = oneshot::channel();
        let _ = tx.send(RelayMsg::Ask(otx));
        let _ = std::hint::black_box(orx.await);
    }
}

async fn make(n: u64) -> Result<(), String> {
    let system = System::new(Domain::new());
    let requester = AgentModel::new("a")
        .readable("done", false)
        .task(TaskDecl::new("run").post(eq(var("a", "done"), val(true))))
        .recipe(
            RecipeDecl::new(
                "loop",
                recipe(move |ctx: RecipeContext| async move {
                    for _ in 0..n {
                        ctx.make(eq(var("b", "x"), val(1))).await?;
                    }
                    ctx.set("done", true).await
                }),
            )
            .implements("run"),
        );
    system.spawn(requester).map_err(|e| e.to_string())?;
    system
        .spawn(AgentModel::new("b").controllable("x", 1))
        .map_err(|e| e.to_string())?;
    system
        .make(eq(var("a", "done"), val(true)))
        .await
        .map_err(|f| f.to_string())
}

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let (what, n) = (args.next(), args.next().and_then(|n| n.parse::<u64>().ok()));
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .build()
        .map_err(|e| e.to_string())?;
    match (what.as_deref(), n) {
        (Some("raw"), Some(n)) => {
            rt.block_on(raw(n));
            Ok(())
        }
        (Some("relay"), Some(n)) => {
            rt.block_on(relay(n));
            Ok(())
        }
        (Some("make"), Some(n)) => rt.block_on(make(n)),
        _ => Err("usage: round_trip_count <raw|relay|make> <n>".into()),
    }
}
