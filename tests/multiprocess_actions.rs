//! The action link on its own, in one process over loopback: a forwarded call runs on
//! the robot's functional layer, its publications reach the caller's publishing scope,
//! dropping it cancels it on the robot, a bad call is refused, and a robot that goes
//! away ends the calls in flight instead of leaving them waiting.
#![cfg(feature = "zenoh")]

use std::net::TcpListener;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use roar_rover::agents::spec::Dist;
use roar_rover::agents::{Rover, point, with_publish_relay};
use roar_rover::distributed::{ActionServer, ZenohForwarder};
use roar_rover::mission::{new_rover, scenario};
use roar_runtime::Value;
use roar_runtime::remote::{ActionCall, ActionFailure, ActionForwarder};
use roar_runtime::spec::SpecValue;
use zenoh::Session;

fn free_endpoint() -> String {
    match TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()) {
        Ok(addr) => format!("tcp/127.0.0.1:{}", addr.port()),
        Err(e) => panic!("a free loopback port: {e}"),
    }
}

async fn session(listen: &[&str], connect: &[&str]) -> Session {
    let mut config = zenoh::Config::default();
    let list = |l: &[&str]| serde_json::to_string(l).unwrap_or_else(|_| "[]".into());
    for (key, value) in [
        ("mode", "\"peer\"".to_string()),
        ("scouting/multicast/enabled", "false".to_string()),
        ("listen/endpoints", list(listen)),
        ("connect/endpoints", list(connect)),
    ] {
        if let Err(e) = config.insert_json5(key, &value) {
            panic!("{key}: {e}");
        }
    }
    match zenoh::open(config).await {
        Ok(s) => s,
        Err(e) => panic!("a zenoh session: {e}"),
    }
}

/// A robot serving on a fresh endpoint, a caller connected to it, and the world
/// ticking every 10 ms.
struct Link {
    rover: Rover,
    robot: Session,
    server: Option<ActionServer>,
    forwarder: ZenohForwarder,
    ticker: tokio::task::JoinHandle<()>,
}

async fn link(system: &str) -> Link {
    let s = scenario("reach").expect("a scenario");
    let rover = new_rover(&s, 1).expect("a rover");
    let endpoint = free_endpoint();
    let robot = session(&[&endpoint], &[]).await;
    let server = ActionServer::start(&robot, system, &rover)
        .await
        .expect("the server starts");
    let caller = session(&[], &[&endpoint]).await;
    let forwarder = ZenohForwarder::open(&caller, system)
        .await
        .expect("the forwarder opens");
    let mut up = forwarder.robot_up();
    tokio::time::timeout(Duration::from_secs(10), up.wait_for(|up| *up))
        .await
        .expect("the robot is seen")
        .expect("the forwarder lives");
    let ticker = tokio::spawn({
        let rover = rover.clone();
        async move {
            for tick in 1.. {
                tokio::time::sleep(Duration::from_millis(10)).await;
                if rover.step().is_err() {
                    return;
                }
                rover.announce(tick);
            }
        }
    });
    Link {
        rover,
        robot,
        server: Some(server),
        forwarder,
        ticker,
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        self.ticker.abort();
    }
}

/// `pos.localise_to` a point far away: it publishes `current` every tick, forever.
fn localise_far() -> ActionCall {
    ActionCall::new(
        "pos",
        "localise_to",
        vec![point(1000.0, 1000.0).to_value(), Dist(0.5).to_value()],
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn publications_reach_the_callers_scope_and_dropping_the_call_cancels_it() {
    let link = link(&format!("actions-publish-{}", std::process::id())).await;
    let seen: Arc<Mutex<Vec<(String, Value)>>> = Arc::default();
    let relay = {
        let seen = seen.clone();
        Arc::new(move |var: &str, value: Value| {
            seen.lock()
                .unwrap_or_else(PoisonError::into_inner)
                .push((var.to_string(), value));
        })
    };
    let call = link.forwarder.call(localise_far());
    let waited =
        tokio::time::timeout(Duration::from_millis(500), with_publish_relay(relay, call)).await;
    assert!(waited.is_err(), "the action runs until dropped: {waited:?}");
    let seen = seen.lock().unwrap_or_else(PoisonError::into_inner).clone();
    let currents = seen.iter().filter(|(var, _)| var == "current").count();
    assert!(currents >= 3, "{seen:?}");
    assert!(seen.iter().any(|(var, _)| var == "mode"), "{seen:?}");
    // The rover's estimate is what was published last (or close to it).
    let estimate = link.rover.lock().estimate;
    let Some((_, Value::Struct { fields, .. })) = seen.iter().rev().find(|(v, _)| v == "current")
    else {
        panic!("a point: {seen:?}");
    };
    let x = fields
        .iter()
        .find(|(name, _)| &**name == "x")
        .and_then(|(_, v)| v.as_f64().ok())
        .expect("x");
    assert!((x - estimate.x).abs() < 1.0, "{x} vs {}", estimate.x);
    // The cancel reaches the robot: no call stays in flight.
    let server = link.server.as_ref().expect("serving");
    let mut left = server.calls_in_flight();
    for _ in 0..100 {
        if left == 0 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
        left = server.calls_in_flight();
    }
    assert_eq!(left, 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_call_is_refused_not_run() {
    let link = link(&format!("actions-bad-{}", std::process::id())).await;
    let answer = tokio::time::timeout(
        Duration::from_secs(5),
        link.forwarder.call(ActionCall::new("pos", "fly", vec![])),
    )
    .await
    .expect("an answer");
    assert!(
        matches!(answer, Err(ActionFailure::BadCall(_))),
        "{answer:?}"
    );
    let answer = tokio::time::timeout(
        Duration::from_secs(5),
        link.forwarder.call(ActionCall::new(
            "pos",
            "localise_to",
            vec![Value::Bool(true)],
        )),
    )
    .await
    .expect("an answer");
    assert!(
        matches!(answer, Err(ActionFailure::BadCall(_))),
        "{answer:?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_robot_that_goes_away_ends_the_calls_in_flight() {
    let mut link = link(&format!("actions-gone-{}", std::process::id())).await;
    let call = tokio::spawn({
        let forwarder = link.forwarder.clone();
        async move { forwarder.call(localise_far()).await }
    });
    tokio::time::sleep(Duration::from_millis(200)).await;
    drop(link.server.take());
    let _ = link.robot.close().await;
    let answer = tokio::time::timeout(Duration::from_secs(10), call)
        .await
        .expect("the call ends within the lease")
        .expect("the call's task does not panic");
    assert!(
        matches!(&answer, Err(ActionFailure::Transport(why)) if why.contains("went down")),
        "{answer:?}"
    );
}
