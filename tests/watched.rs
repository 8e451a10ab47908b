//! The rover watched from another process (issue 15 point 4): `--transport zenoh`
//! without `--agents` runs every agent and the robot in one process, reachable over
//! Zenoh; a client of the system (the runtime's `transport::observe`, what the `roar`
//! command line is built on) lists the agents, reads a value and follows the decisions
//! as they happen. Real time, every wait bounded, the child killed when the test ends.
#![cfg(feature = "zenoh")]

use std::net::TcpListener;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use roar_runtime::record::Event;
use roar_runtime::transport::observe::{ObserveError, Observer};
use roar_runtime::{ConstraintKind, Value, VarRef, ZenohConfig};

const BOUND: Duration = Duration::from_secs(60);

/// The rover process, killed when dropped.
struct Rover(Child);

impl Drop for Rover {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn start(system: &str, endpoint: &str) -> Rover {
    let child = Command::new(env!("CARGO_BIN_EXE_roar-rover"))
        .args([
            "--transport",
            "zenoh",
            "--time-scale",
            "2",
            "--scenario",
            "reach",
        ])
        .args(["--system", system, "--listen", endpoint])
        .args(["--report", "target/roar-watched.svg"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("the roar-rover binary runs");
    Rover(child)
}

async fn within<T>(what: &str, fut: impl std::future::Future<Output = T>) -> T {
    tokio::time::timeout(BOUND, fut)
        .await
        .unwrap_or_else(|_| panic!("{what}: not done within {BOUND:?}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_whole_rover_in_one_process_is_watched_from_another() {
    let port = TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a loopback port")
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let system = format!("watched-{}", std::process::id());
    let _rover = start(&system, &endpoint);
    let config = ZenohConfig::loopback(&system, None, vec![endpoint]);
    // The rover process takes a moment to start: the client retries until it is seen.
    let observer = within("connect", async {
        loop {
            match Observer::connect(config.clone()).await {
                Ok(observer) => return observer,
                Err(ObserveError::NoSystem { .. }) => {}
                Err(e) => panic!("connect: {e}"),
            }
        }
    })
    .await;
    let mut records = within("records", observer.records())
        .await
        .expect("records");
    let agents = within("agents", async {
        loop {
            let agents = observer.agents().await.expect("agents");
            if agents.len() == 11 {
                return agents;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    })
    .await;
    let pos = agents.iter().find(|a| a.name == "pos").expect("pos");
    let goal = pos
        .variables
        .iter()
        .find(|v| v.name == "goal")
        .expect("goal");
    assert_eq!(goal.ty.as_deref(), Some("point"));
    let current = within("get", observer.value(&VarRef::new("pos", "current")))
        .await
        .expect("read");
    assert!(
        matches!(current, Some(Value::Struct { .. })),
        "pos::current is a point: {current:?}"
    );
    // Driving to its goal, pos publishes where the rover is: recorded, and seen here.
    within("pos's records", async {
        loop {
            let record = records.next().await.expect("open");
            if record.agent == "pos" && matches!(record.event, Event::VariableSet { .. }) {
                return;
            }
        }
    })
    .await;
    // Started without --allow-clients: it only shows itself.
    let goal = roar_runtime::expr::build::eq(
        roar_runtime::expr::build::var("nav", "selecting"),
        roar_runtime::expr::build::val(true),
    );
    let refused = within("refused", observer.constrain(ConstraintKind::Make, goal)).await;
    assert!(
        matches!(refused, Err(ObserveError::Refused { .. })),
        "{:?}",
        refused.map(|c| c.id())
    );
}
