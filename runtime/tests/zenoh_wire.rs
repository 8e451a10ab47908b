//! What a hostile or broken peer puts on an agent's key: garbage, oversized, another
//! version, names that would make bad keys, replies where they do not belong, random
//! and mutated bytes. Each is refused and counted, nothing panics, and the agent keeps
//! working. A well-formed message from a plain Zenoh session is served.

#![cfg(feature = "zenoh")]

#[path = "support/zenoh.rs"]
mod zenoh_support;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use roar_runtime::expr::build::*;
use roar_runtime::{AgentModel, WireStats, ZenohConfig};
use zenoh::Wait;
use zenoh_support::*;

const SYSTEM: &str = "wire";
const KEY: &str = "roar/wire/agent/camera";

async fn raw_session(port: u16) -> zenoh::Session {
    let mut config = zenoh::Config::default();
    for (key, value) in [
        ("mode", "\"peer\"".to_string()),
        ("listen/endpoints", "[]".to_string()),
        ("connect/endpoints", format!("[\"{}\"]", endpoint(port))),
        ("scouting/multicast/enabled", "false".to_string()),
    ] {
        config.insert_json5(key, &value).expect("config");
    }
    zenoh::open(config).await.expect("raw session")
}

fn refused(stats: WireStats) -> u64 {
    stats.refused_malformed + stats.refused_oversized + stats.refused_version
}

async fn camera_side() -> (Side, zenoh::Session) {
    let port = free_port();
    let side = side(
        vec![AgentModel::new("camera").controllable("on", false)],
        ZenohConfig::loopback(SYSTEM, Some(endpoint(port)), Vec::new()),
    )
    .await;
    let raw = raw_session(port).await;
    // The raw session sees the agent's token once routes are in place.
    let token = raw
        .liveliness()
        .get("roar/wire/alive/camera")
        .await
        .expect("liveliness query");
    within("camera's token", token.recv_async())
        .await
        .expect("a token");
    // The token may come before the route to the agent's subscriber: probe with a
    // valid message until one is delivered, so that none of the test's is lost.
    eventually("a route to camera", async || {
        raw.put(KEY, PROBE.to_vec()).await.expect("put");
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
        side.link.stats().received > 0
    })
    .await;
    // Probes still in flight land before the test counts from here.
    tokio::time::sleep(std::time::Duration::from_millis(300)).await;
    (side, raw)
}

/// A valid message: a read of `camera::on` whose answer goes to node `probe`.
const PROBE: &[u8] = br#"{"v":1,"from":"probe","msg":{"read":{"var":"on","reply":0}}}"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_kind_of_bad_message_is_refused_and_counted() {
    let (side, raw) = camera_side().await;
    let before = side.link.stats();
    let put = async |bytes: Vec<u8>| raw.put(KEY, bytes).await.expect("put");
    put(b"not json at all".to_vec()).await;
    put(vec![b' '; roar_runtime::transport::MAX_MESSAGE_BYTES + 1]).await;
    put(br#"{"v":7,"from":"raw","msg":{"pause":{"id":1}}}"#.to_vec()).await;
    put(br#"{"v":1,"from":"raw/**","msg":{"pause":{"id":1}}}"#.to_vec()).await;
    put(br#"{"v":1,"from":"raw","msg":{"reply":{"corr":1,"answer":"released"}}}"#.to_vec()).await;
    put(br#"{"v":1,"from":"raw","msg":{"stop":null}}"#.to_vec()).await;
    eventually("six refusals", async || refused(side.link.stats()) == 6).await;
    let stats = side.link.stats();
    assert_eq!(
        (
            stats.refused_malformed,
            stats.refused_oversized,
            stats.refused_version,
            stats.received
        ),
        (4, 1, 1, before.received)
    );
    // The agent was never disturbed.
    within("make", side.system.make(eq(var("camera", "on"), val(true))))
        .await
        .expect("camera still answers");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plain_zenoh_peer_speaking_the_envelope_is_answered() {
    let (side, raw) = camera_side().await;
    let before = side.link.stats().received;
    let replies = raw
        .declare_subscriber("roar/wire/node/raw")
        .await
        .expect("subscriber");
    raw.put(
        KEY,
        br#"{"v":1,"from":"raw","msg":{"read":{"var":"on","reply":42}}}"#.to_vec(),
    )
    .await
    .expect("put");
    let reply = within("reply", replies.recv_async())
        .await
        .expect("a reply");
    let text = String::from_utf8(reply.payload().to_bytes().to_vec()).expect("utf-8");
    let reply: serde_json::Value = serde_json::from_str(&text).expect("json");
    assert_eq!(reply["v"], 1);
    assert_eq!(
        reply["msg"]["reply"],
        serde_json::json!({"corr": 42, "answer": {"read": {"value": {"Bool": false}}}}),
        "{text}"
    );
    // Counted once the callback that delivered it returns, which may be after the reply.
    eventually("counted", async || side.link.stats().received == before + 1).await;
    assert_eq!(refused(side.link.stats()), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn random_and_mutated_bytes_never_panic_and_are_all_accounted_for() {
    let (side, raw) = camera_side().await;
    let before = side.link.stats().received;
    let valid = br#"{"v":1,"from":"raw","msg":{"read":{"var":"on","reply":1}}}"#.to_vec();
    let cases = 48;
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    let strategy = prop_oneof![
        proptest::collection::vec(any::<u8>(), 0..256),
        (any::<prop::sample::Index>(), any::<u8>()).prop_map(move |(at, byte)| {
            let mut bytes = valid.clone();
            let i = at.index(bytes.len());
            bytes[i] = byte;
            bytes
        }),
    ];
    let sent = std::sync::atomic::AtomicU64::new(0);
    // Sequential puts from a plain session: `wait` is Zenoh's blocking form.
    tokio::task::block_in_place(|| {
        runner
            .run(&strategy, |bytes| {
                raw.put(KEY, bytes).wait().expect("put");
                sent.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                Ok(())
            })
            .expect("puts");
    });
    assert_eq!(sent.into_inner(), u64::from(cases));
    eventually("every message accounted for", async || {
        let stats = side.link.stats();
        stats.received + refused(stats) == before + u64::from(cases)
    })
    .await;
    within("make", side.system.make(eq(var("camera", "on"), val(true))))
        .await
        .expect("camera still answers");
}
