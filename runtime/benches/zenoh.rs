//! Benchmarks of the Zenoh transport (issue 7, point 5), two systems in one process,
//! each with its own Zenoh session, connected on loopback:
//!
//! - `make_round_trip`: the mission of system `a` makes a predicate of agent `camera`
//!   of system `b` that already holds (a `constrain` out, a `succeeded` back), against
//! - `raw_query_round_trip`: a plain Zenoh `get` from `a`'s session answered by a
//!   queryable of `b`'s session, measured in the same run (target: make ≤ 1.5× raw);
//! - `makes_per_second`: 64 makes in flight at once from `a`'s mission.
//!
//! Run: `cargo bench -p roar-runtime --features zenoh --bench zenoh`. Figures:
//! `runtime/BENCHMARKS.md`.

use std::sync::Arc;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use roar_runtime::expr::build::*;
use roar_runtime::{AgentModel, Domain, Expr, Link, System, ZenohConfig};
use tokio::runtime::Runtime;
use zenoh::Wait;

const SYSTEM: &str = "bench";
const RAW_KEY: &str = "bench-raw/echo";

fn runtime() -> Runtime {
    match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => panic!("cannot build a tokio runtime: {e}"),
    }
}

fn camera_on() -> Expr {
    eq(var("camera", "on"), val(true))
}

fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("loopback port");
    listener.local_addr().expect("bound").port()
}

/// The two systems (`camera` on `b`, already on), their links, and one raw session
/// each for the raw round trip.
struct Bench {
    a: Arc<System>,
    _b: System,
    _links: (Link, Link),
    raw_a: zenoh::Session,
    _raw_b: (zenoh::Session, zenoh::query::Queryable<()>),
}

fn raw_session(listen: Option<u16>, connect: Option<u16>) -> zenoh::Config {
    let mut config = zenoh::Config::default();
    let list = |port: Option<u16>| match port {
        Some(p) => format!("[\"tcp/127.0.0.1:{p}\"]"),
        None => "[]".to_string(),
    };
    for (key, value) in [
        ("mode", "\"peer\"".to_string()),
        ("listen/endpoints", list(listen)),
        ("connect/endpoints", list(connect)),
        ("scouting/multicast/enabled", "false".to_string()),
    ] {
        config.insert_json5(key, &value).expect("config");
    }
    config
}

async fn setup() -> Bench {
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let a = System::new(Domain::new());
    let b = System::new(Domain::new());
    b.spawn(AgentModel::new("camera").controllable("on", true))
        .expect("valid");
    let link_b = b
        .connect(ZenohConfig::loopback(
            SYSTEM,
            Some(endpoint.clone()),
            Vec::new(),
        ))
        .await
        .expect("b");
    let link_a = a
        .connect(ZenohConfig::loopback(SYSTEM, None, vec![endpoint]))
        .await
        .expect("a");
    link_a
        .wait_for(&["camera"], Duration::from_secs(20))
        .await
        .expect("camera reachable");
    let raw_port = free_port();
    let raw_b = zenoh::open(raw_session(Some(raw_port), None))
        .await
        .expect("raw b");
    let queryable = raw_b
        .declare_queryable(RAW_KEY)
        .callback(|query| {
            let _ = query.reply(RAW_KEY, b"{\"ok\":true}".to_vec()).wait();
        })
        .await
        .expect("queryable");
    let raw_a = zenoh::open(raw_session(None, Some(raw_port)))
        .await
        .expect("raw a");
    // Routes settle before measuring: the first answered query says so.
    let started = Instant::now();
    while raw_get(&raw_a).await.is_none() {
        assert!(started.elapsed() < Duration::from_secs(20), "no raw route");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    Bench {
        a: Arc::new(a),
        _b: b,
        _links: (link_a, link_b),
        raw_a,
        _raw_b: (raw_b, queryable),
    }
}

async fn raw_get(session: &zenoh::Session) -> Option<()> {
    let replies = session.get(RAW_KEY).await.ok()?;
    let reply = replies.recv_async().await.ok()?;
    reply.result().ok().map(drop)
}

/// `iters` runs of `one`, one after the other, on `rt`.
fn timed<F: Future<Output = ()>>(rt: &Runtime, iters: u64, mut one: impl FnMut() -> F) -> Duration {
    rt.block_on(async {
        let start = Instant::now();
        for _ in 0..iters {
            one().await;
        }
        start.elapsed()
    })
}

fn transport(c: &mut Criterion) {
    let rt = runtime();
    let bench = rt.block_on(setup());
    let mut group = c.benchmark_group("zenoh");
    group
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4))
        .sample_size(30);
    group.bench_function("make_round_trip", |bn| {
        bn.iter_custom(|iters| {
            timed(&rt, iters, || async {
                bench.a.make(camera_on()).await.expect("already true");
            })
        })
    });
    group.bench_function("raw_query_round_trip", |bn| {
        bn.iter_custom(|iters| {
            timed(&rt, iters, || async {
                raw_get(&bench.raw_a).await.expect("answered");
            })
        })
    });
    const IN_FLIGHT: u64 = 64;
    group.throughput(Throughput::Elements(IN_FLIGHT));
    group.bench_function("makes_per_second", |bn| {
        bn.iter_custom(|iters| {
            timed(&rt, iters, || async {
                let mut makes = tokio::task::JoinSet::new();
                for _ in 0..IN_FLIGHT {
                    let a = bench.a.clone();
                    makes.spawn(async move { a.make(camera_on()).await });
                }
                while let Some(done) = makes.join_next().await {
                    done.expect("joined").expect("already true");
                }
            })
        })
    });
    group.finish();
}

criterion_group!(benches, transport);
criterion_main!(benches);
