//! A fixed number of round trips, for instruction counts under callgrind (the
//! criterion bench `request_reply` measures time; this measures work).
//!
//! `round_trip_count <raw|relay|make> <n>`: `n` raw tokio request/replies (mpsc +
//! oneshot); or `n` of the make's message pattern in raw tokio (`relay`: the caller asks
//! a relay task, which asks a server and is answered on its own channel before it
//! answers: four wake-ups, as recipe, agent, target, agent: a make that goes through
//! the sender's loop); or `n` makes of an already-true predicate by a recipe of `a` on
//! agent `b`, as in `benches/runtime.rs`. Run it for two values of `n` under
//! `valgrind --tool=callgrind`: the difference of the totals divided by the
//! difference of the `n`s is the cost of one round trip, without the set-up.

#[path = "../benches/raw/mod.rs"]
mod raw;

use roar_runtime::expr::build::*;
use roar_runtime::{AgentModel, Domain, RecipeContext, RecipeDecl, System, TaskDecl, recipe};

async fn make(n: u64) -> Result<(), String> {
    let system = System::new(Domain::new());
    let requester = AgentModel::new("a")
        .readable("done", false)
        .task(TaskDecl::new("run").post(eq(var("a", "done"), val(true))))
        .recipe(
            RecipeDecl::new(
                "loop",
                recipe(move |ctx: RecipeContext| async move {
                    // As the criterion bench does: the goal is built once and cloned.
                    let goal = eq(var("b", "x"), val(1));
                    for _ in 0..n {
                        ctx.make(goal.clone()).await?;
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
            rt.block_on(raw::request_reply(n));
            Ok(())
        }
        (Some("relay"), Some(n)) => {
            rt.block_on(raw::relay(n));
            Ok(())
        }
        (Some("make"), Some(n)) => rt.block_on(make(n)),
        _ => Err("usage: round_trip_count <raw|relay|make> <n>".into()),
    }
}
