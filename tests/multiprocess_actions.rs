//! The runtime's action link on the rover's actions, in one process over loopback: a
//! forwarded call runs on the robot's functional layer, what it sets reaches the
//! caller's action context,
//! dropping it cancels it on the robot, a bad call is refused, and a robot that goes
//! away ends the calls in flight instead of leaving them waiting.
#![cfg(feature = "zenoh")]

use std::net::TcpListener;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use roar_rover::agents::spec::{Dist, dispatch};
use roar_rover::agents::{FunctionalLayer, Rover, point};
use roar_rover::mission::{new_rover, scenario};
use roar_runtime::remote::{ActionCall, ActionFailure, ActionForwarder};
use roar_runtime::spec::SpecValue;
use roar_runtime::transport::{LinkForwarder, ServedActions};
use roar_runtime::{ActionContext, Domain, System, Value, ZenohConfig};

fn free_endpoint() -> String {
    match TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()) {
        Ok(addr) => format!("tcp/127.0.0.1:{}", addr.port()),
        Err(e) => panic!("a free loopback port: {e}"),
    }
}

/// A robot process serving pos's actions on the rover's functional layer, a caller
/// connected to it, and the world ticking every 10 ms.
struct Link {
    rover: Rover,
    robot: Option<(System, roar_runtime::Link)>,
    served: Option<ServedActions>,
    forwarder: LinkForwarder,
    _caller: (System, roar_runtime::Link),
    ticker: tokio::task::JoinHandle<()>,
}

async fn link(system: &str) -> Link {
    let s = scenario("reach").expect("a scenario");
    let rover = new_rover(&s, 1).expect("a rover");
    let endpoint = free_endpoint();
    let robot = System::new(Domain::new());
    let robot_link = robot
        .connect(ZenohConfig::loopback(
            system,
            Some(endpoint.clone()),
            Vec::new(),
        ))
        .await
        .expect("the robot connects");
    let layer = FunctionalLayer::new(rover.clone());
    let handler = move |call: ActionCall, ctx: ActionContext| {
        let layer = layer.clone();
        async move { dispatch(&layer, ctx, call).await }
    };
    let served = robot_link
        .serve_actions(&["pos"], handler)
        .await
        .expect("the robot serves");
    let caller = System::new(Domain::new());
    let caller_link = caller
        .connect(ZenohConfig::loopback(system, None, vec![endpoint]))
        .await
        .expect("the caller connects");
    let forwarder = caller_link.forward_actions().await.expect("a forwarder");
    let mut served_now = forwarder.served();
    tokio::time::timeout(
        Duration::from_secs(10),
        served_now.wait_for(|s| s.contains("pos")),
    )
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
        robot: Some((robot, robot_link)),
        served: Some(served),
        forwarder,
        _caller: (caller, caller_link),
        ticker,
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        self.ticker.abort();
    }
}

/// A caller's context that keeps nothing of what the action sets.
fn detached() -> ActionContext {
    ActionContext::relayed("pos", None, [], |_, _| {}).0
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
        move |var: &str, value: &Value| {
            seen.lock()
                .unwrap_or_else(PoisonError::into_inner)
                .push((var.to_string(), value.clone()));
        }
    };
    // The caller's side of the call: what it is set to is what the robot relayed.
    let (ctx, _call) = ActionContext::relayed("pos", None, [], relay);
    let call = link.forwarder.call(localise_far(), ctx);
    let waited = tokio::time::timeout(Duration::from_millis(500), call).await;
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
    let served = link.served.as_ref().expect("serving");
    let mut left = served.calls_in_flight().len();
    for _ in 0..100 {
        if left == 0 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
        left = served.calls_in_flight().len();
    }
    assert_eq!(left, 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_call_is_refused_not_run() {
    let link = link(&format!("actions-bad-{}", std::process::id())).await;
    let answer = tokio::time::timeout(
        Duration::from_secs(5),
        link.forwarder
            .call(ActionCall::new("pos", "fly", vec![]), detached()),
    )
    .await
    .expect("an answer");
    assert!(
        matches!(answer, Err(ActionFailure::BadCall(_))),
        "{answer:?}"
    );
    let answer = tokio::time::timeout(
        Duration::from_secs(5),
        link.forwarder.call(
            ActionCall::new("pos", "localise_to", vec![Value::Bool(true)]),
            detached(),
        ),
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
        async move { forwarder.call(localise_far(), detached()).await }
    });
    tokio::time::sleep(Duration::from_millis(200)).await;
    drop(link.served.take());
    if let Some((_system, robot)) = link.robot.take() {
        robot.close().await;
    }
    let answer = tokio::time::timeout(Duration::from_secs(10), call)
        .await
        .expect("the call ends within the lease")
        .expect("the call's task does not panic");
    assert!(
        matches!(&answer, Err(ActionFailure::Transport(why)) if why.contains("went away")),
        "{answer:?}"
    );
}
