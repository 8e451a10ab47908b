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

const ACTIONS_KEY: &str = "roar/wire/actions/serve/camera";

/// A system serving camera's actions (each answers `true`), a raw session with a route
/// to it.
async fn action_side() -> (Side, roar_runtime::transport::ServedActions, zenoh::Session) {
    let port = free_port();
    let side = side(
        Vec::new(),
        ZenohConfig::loopback(SYSTEM, Some(endpoint(port)), Vec::new()),
    )
    .await;
    let handler = |_call, _ctx| async { Ok(roar_runtime::Value::Bool(true)) };
    let served = within("serving", side.link.serve_actions(&["camera"], handler))
        .await
        .expect("serving camera's actions");
    let raw = raw_session(port).await;
    let token = raw
        .liveliness()
        .get("roar/wire/actions/alive/serve/camera")
        .await
        .expect("liveliness query");
    within("the server's token", token.recv_async())
        .await
        .expect("a token");
    // A cancel of no call is valid and harmless: probe with it until one arrives.
    eventually("a route to the server", async || {
        raw.put(ACTIONS_KEY, CANCEL.to_vec()).await.expect("put");
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
        side.link.stats().received > 0
    })
    .await;
    tokio::time::sleep(std::time::Duration::from_millis(300)).await;
    (side, served, raw)
}

const CANCEL: &[u8] = br#"{"v":1,"from":"raw","msg":{"cancel":{"id":9}}}"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_action_messages_are_refused_and_counted_and_a_good_call_is_answered() {
    let (side, served, raw) = action_side().await;
    let before = side.link.stats();
    let put = async |bytes: Vec<u8>| raw.put(ACTIONS_KEY, bytes).await.expect("put");
    put(b"{not an action".to_vec()).await;
    put(vec![b' '; roar_runtime::transport::MAX_MESSAGE_BYTES + 1]).await;
    put(br#"{"v":7,"from":"raw","msg":{"cancel":{"id":1}}}"#.to_vec()).await;
    // A call whose action would make a bad key, one for another agent on camera's key,
    // an answer sent to a server, and an agents' message on the action link.
    put(br#"{"v":1,"from":"raw","msg":{"call":{"id":1,"call":{"agent":"camera","action":"a/**","args":[]},"recipe":null,"values":[]}}}"#.to_vec()).await;
    put(br#"{"v":1,"from":"raw","msg":{"call":{"id":1,"call":{"agent":"arm","action":"x","args":[]},"recipe":null,"values":[]}}}"#.to_vec()).await;
    put(br#"{"v":1,"from":"raw","msg":{"done":{"id":1,"result":{"Ok":{"Bool":true}}}}}"#.to_vec())
        .await;
    put(br#"{"v":1,"from":"raw","msg":{"live":{"reply":1}}}"#.to_vec()).await;
    eventually("seven refusals", async || {
        refused(side.link.stats()) == refused(before) + 7
    })
    .await;
    let stats = side.link.stats();
    assert_eq!(
        (
            stats.refused_malformed - before.refused_malformed,
            stats.refused_oversized - before.refused_oversized,
            stats.refused_version - before.refused_version,
        ),
        (5, 1, 1)
    );
    assert!(served.calls_in_flight().is_empty(), "none of them ran");
    // A well-formed call from a plain session is run and answered on its caller key.
    let answers = raw
        .declare_subscriber("roar/wire/actions/caller/raw")
        .await
        .expect("subscriber");
    put(br#"{"v":1,"from":"raw","msg":{"call":{"id":5,"call":{"agent":"camera","action":"snap","args":[]},"recipe":"look","values":[["on",{"Bool":true}]]}}}"#.to_vec()).await;
    let answer = within("an answer", answers.recv_async())
        .await
        .expect("an answer");
    let text = String::from_utf8(answer.payload().to_bytes().to_vec()).expect("utf-8");
    let answer: serde_json::Value = serde_json::from_str(&text).expect("json");
    assert_eq!(answer["v"], 1);
    assert_eq!(
        answer["msg"],
        serde_json::json!({"done": {"id": 5, "result": {"Ok": {"Bool": true}}}}),
        "{text}"
    );
}
