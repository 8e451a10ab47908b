//! Benchmarks of the agent runtime (issue 4, point 12).
//!
//! - `make_already_true`: a recipe of agent `a` makes a predicate of agent `b` that
//!   already holds, against a raw tokio mpsc + oneshot round trip measured in the
//!   same run (`raw_request_reply`: two wake-ups, as the make's offer to its target
//!   and the answer), and against the pattern of a make that goes through the sender's
//!   loop, in raw tokio (`raw_relay`: four wake-ups, recipe, agent, target, agent; see
//!   `raw/`).
//! - `constraints_per_second`: two threads (one per core), each a current-thread
//!   runtime with 16 requesters making constraints on one target.
//! - `decision_latency/{10,1000}_agents`: a make that needs a decision (a plan that
//!   assigns a controllable, checked against the 10 ensures the target holds) in a
//!   system of 10 agents holding 100 ensures vs 1,000 agents holding 10,000. The
//!   memory per agent of the large system is printed once (resident set growth).
//! - `failure_to_alternative`: in the Figure 5 scenario, the time from the failing
//!   recipe returning its error to the first line of the alternative recipe of `pos`.
//!
//! Run: `cargo bench -p roar-runtime --bench runtime`. Figures: `runtime/BENCHMARKS.md`.

mod raw;

use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use roar_runtime::expr::build::*;
use roar_runtime::{
    AgentModel, Domain, Expr, RecipeContext, RecipeDecl, System, TaskDecl, Value, recipe,
};
use tokio::runtime::Runtime;

fn runtime() -> Runtime {
    match tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => panic!("cannot build a tokio runtime: {e}"),
    }
}

fn is_true(agent: &str, v: &str) -> Expr {
    eq(var(agent, v), val(true))
}

type Slot = Arc<Mutex<Duration>>;

fn store(slot: &Slot, d: Duration) {
    *slot.lock().unwrap_or_else(PoisonError::into_inner) = d;
}

fn load(slot: &Slot) -> Duration {
    *slot.lock().unwrap_or_else(PoisonError::into_inner)
}

/// An agent whose only recipe makes `goal` `n` times and stores the time it took.
fn requester(
    name: &str,
    goal: impl Fn(u64) -> Expr + Send + Sync + 'static,
    n: u64,
    slot: Slot,
) -> AgentModel {
    let goal = Arc::new(goal);
    AgentModel::new(name)
        .readable("done", false)
        .task(TaskDecl::new("run").post(is_true(name, "done")))
        .recipe(
            RecipeDecl::new(
                "loop",
                recipe(move |ctx: RecipeContext| {
                    let (goal, slot) = (goal.clone(), slot.clone());
                    async move {
                        let start = Instant::now();
                        for i in 0..n {
                            ctx.make(goal(i)).await?;
                        }
                        store(&slot, start.elapsed());
                        ctx.set("done", true).await
                    }
                }),
            )
            .implements("run"),
        )
}

fn make_already_true(c: &mut Criterion) {
    let mut group = c.benchmark_group("request_reply");
    group.bench_function("raw_request_reply", |b| {
        b.iter_custom(|iters| runtime().block_on(raw::request_reply(iters)))
    });
    group.bench_function("raw_relay", |b| {
        b.iter_custom(|iters| runtime().block_on(raw::relay(iters)))
    });
    group.bench_function("make_already_true", |b| {
        b.iter_custom(|iters| {
            runtime().block_on(async {
                let system = System::new(Domain::new());
                let slot = Slot::default();
                let goal = eq(var("b", "x"), val(1));
                let spawned = system
                    .spawn(requester("a", move |_| goal.clone(), iters, slot.clone()))
                    .and_then(|()| system.spawn(AgentModel::new("b").controllable("x", 1)));
                if let Err(e) = spawned {
                    panic!("{e}");
                }
                if let Err(f) = system.make(is_true("a", "done")).await {
                    panic!("{f}");
                }
                load(&slot)
            })
        })
    });
    group.finish();
}

fn constraints_per_second(c: &mut Criterion) {
    const THREADS: u64 = 2;
    const REQUESTERS: u64 = 16;
    let mut group = c.benchmark_group("throughput");
    group.throughput(Throughput::Elements(1));
    group.bench_function("constraints_per_second", |b| {
        b.iter_custom(|iters| {
            let per_agent = (iters / (THREADS * REQUESTERS)).max(1);
            let threads: Vec<_> = (0..THREADS)
                .map(|_| {
                    std::thread::spawn(move || {
                        runtime().block_on(async move {
                            let system = Arc::new(System::new(Domain::new()));
                            let goal = eq(var("target", "x"), val(1));
                            for i in 0..REQUESTERS {
                                let goal = goal.clone();
                                let model = requester(
                                    &format!("r{i}"),
                                    move |_| goal.clone(),
                                    per_agent,
                                    Slot::default(),
                                );
                                if let Err(e) = system.spawn(model) {
                                    panic!("{e}");
                                }
                            }
                            if let Err(e) =
                                system.spawn(AgentModel::new("target").controllable("x", 1))
                            {
                                panic!("{e}");
                            }
                            let start = Instant::now();
                            let missions: Vec<_> = (0..REQUESTERS)
                                .map(|i| {
                                    let system = system.clone();
                                    tokio::spawn(async move {
                                        system.make(is_true(&format!("r{i}"), "done")).await
                                    })
                                })
                                .collect();
                            for m in missions {
                                if !matches!(m.await, Ok(Ok(()))) {
                                    panic!("a requester failed");
                                }
                            }
                            start.elapsed()
                        })
                    })
                })
                .collect();
            let slowest = threads
                .into_iter()
                .filter_map(|t| t.join().ok())
                .max()
                .unwrap_or_default();
            // Scale to the iterations asked (per_agent was rounded).
            slowest.mul_f64(iters as f64 / (per_agent * THREADS * REQUESTERS) as f64)
        })
    });
    group.finish();
}

fn resident_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

/// `agents` agents of 10 controllables each, every one held by a mission ensure.
async fn crowded_system(agents: usize) -> (System, Vec<roar_runtime::MissionConstraint>) {
    let system = System::new(Domain::new());
    for a in 0..agents {
        let mut model = AgentModel::new(&format!("g{a}")).controllable("w", 0);
        for v in 0..10 {
            model = model.controllable(&format!("v{v}"), 0);
        }
        if let Err(e) = system.spawn(model) {
            panic!("{e}");
        }
    }
    let mut held = Vec::with_capacity(agents * 10);
    for a in 0..agents {
        for v in 0..10 {
            match system
                .ensure(eq(var(&format!("g{a}"), &format!("v{v}")), val(1)))
                .await
            {
                Ok(h) => held.push(h),
                Err(f) => panic!("{f}"),
            }
        }
    }
    (system, held)
}

fn decision_latency(c: &mut Criterion) {
    let mut group = c.benchmark_group("decision_latency");
    {
        // Memory first, on a heap no benchmark has grown yet.
        let rt = runtime();
        let before = resident_bytes();
        let (system, held) = rt.block_on(crowded_system(1000));
        if let (Some(b), Some(a)) = (before, resident_bytes()) {
            eprintln!(
                "memory: 1000 agents holding {} ensures: {} bytes per agent (resident set growth)",
                held.len(),
                a.saturating_sub(b) / 1000
            );
        }
        drop((held, system));
    }
    for agents in [10usize, 1000] {
        // One crowded system per size, kept alive across samples: spawned agents wait
        // between `block_on` calls of the current-thread runtime.
        let rt = runtime();
        let (system, held) = rt.block_on(crowded_system(agents));
        let mut round = 0u64;
        group.bench_function(format!("{agents}_agents"), |b| {
            b.iter_custom(|iters| {
                round += 1;
                let name = format!("req{round}");
                rt.block_on(async {
                    let slot = Slot::default();
                    let goal = move |i: u64| {
                        let value = Value::Int((round * 1_000_000 + i) as i64);
                        eq(var(&format!("g{}", i as usize % agents), "w"), val(value))
                    };
                    if let Err(e) = system.spawn(requester(&name, goal, iters, slot.clone())) {
                        panic!("{e}");
                    }
                    if let Err(f) = system.make(is_true(&name, "done")).await {
                        panic!("{f}");
                    }
                    load(&slot)
                })
            })
        });
        drop(held);
    }
    group.finish();
}

/// Figure 5, compressed: stereo fails at once; `pos` falls back to `reach_2d`.
fn figure5(
    failed_at: Arc<Mutex<Option<Instant>>>,
    alternative_at: Arc<Mutex<Option<Instant>>>,
) -> Vec<AgentModel> {
    let reach = |name: &str, map: &'static str, at: Option<Arc<Mutex<Option<Instant>>>>| {
        RecipeDecl::new(
            name,
            recipe(move |ctx: RecipeContext| {
                let at = at.clone();
                async move {
                    let Some(at) = at else {
                        // The first strategy only ends by failing.
                        ctx.ensure(is_true(map, "fresh")).await?;
                        std::future::pending::<()>().await;
                        return Ok(());
                    };
                    *at.lock().unwrap_or_else(PoisonError::into_inner) = Some(Instant::now());
                    ctx.ensure(is_true(map, "fresh")).await?;
                    ctx.set("arrived", true).await
                }
            }),
        )
        .implements("reach")
        .constrains(map)
    };
    let pos = AgentModel::new("pos")
        .readable("arrived", false)
        .task(TaskDecl::new("reach").post(is_true("pos", "arrived")))
        .recipe(reach("reach_3d", "3DMap", None).pre(no_failure()).prefer(2))
        .recipe(reach("reach_2d", "2DMap", Some(alternative_at)));
    let map = |name: &str, source: &'static str| {
        AgentModel::new(name)
            .readable("fresh", false)
            .task(TaskDecl::new("build").post(is_true(name, "fresh")))
            .recipe(
                RecipeDecl::new(
                    "from_source",
                    recipe(move |ctx: RecipeContext| async move {
                        ctx.ensure(is_true(source, "on")).await?;
                        ctx.set("fresh", true).await?;
                        std::future::pending::<()>().await;
                        Ok(())
                    }),
                )
                .implements("build")
                .constrains(source)
                .end(recipe(|ctx: RecipeContext| async move {
                    ctx.set("fresh", false).await
                })),
            )
    };
    let stereo = AgentModel::new("stereo")
        .readable("on", false)
        .task(TaskDecl::new("stream").post(is_true("stereo", "on")))
        .recipe(
            RecipeDecl::new(
                "capture",
                recipe(move |ctx: RecipeContext| {
                    let failed_at = failed_at.clone();
                    async move {
                        ctx.set("on", true).await?;
                        tokio::task::yield_now().await;
                        *failed_at.lock().unwrap_or_else(PoisonError::into_inner) =
                            Some(Instant::now());
                        Err(ctx.fail("Overexposed"))
                    }
                }),
            )
            .implements("stream")
            .end(recipe(|ctx: RecipeContext| async move {
                ctx.set("on", false).await
            })),
        );
    let laser = AgentModel::new("laser2D").controllable("on", false);
    vec![
        pos,
        map("3DMap", "stereo"),
        map("2DMap", "laser2D"),
        stereo,
        laser,
    ]
}

fn failure_to_alternative(c: &mut Criterion) {
    c.bench_function("failure_to_alternative", |b| {
        b.iter_custom(|iters| {
            let rt = runtime();
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let (failed, alternative) = (Arc::default(), Arc::default());
                rt.block_on(async {
                    let system = System::new(Domain::new());
                    for a in figure5(Arc::clone(&failed), Arc::clone(&alternative)) {
                        if let Err(e) = system.spawn(a) {
                            panic!("{e}");
                        }
                    }
                    if let Err(f) = system.make(is_true("pos", "arrived")).await {
                        panic!("{f}");
                    }
                });
                let at = |slot: &Arc<Mutex<Option<Instant>>>| {
                    *slot.lock().unwrap_or_else(PoisonError::into_inner)
                };
                match (at(&failed), at(&alternative)) {
                    (Some(f), Some(a)) => total += a.saturating_duration_since(f),
                    _ => panic!("the scenario did not fail over"),
                }
            }
            total
        })
    });
}

// `decision_latency` first: its memory figure needs a heap that earlier benches have
// not already grown.
criterion_group!(
    benches,
    decision_latency,
    make_already_true,
    constraints_per_second,
    failure_to_alternative
);
criterion_main!(benches);
