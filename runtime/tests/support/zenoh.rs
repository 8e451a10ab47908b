//! Two systems in one test process, each with its own Zenoh session on loopback.
//!
//! Zenoh needs a multi-threaded runtime, where tokio's clock cannot be paused: these
//! tests run on real time, every wait bounded by [`within`].

#![allow(dead_code)]

use std::future::Future;
use std::time::Duration;

use roar_runtime::{AgentModel, Domain, Link, System, ZenohConfig};

/// Generous for a loaded 2-core machine, still a bound: nothing may hang.
pub const BOUND: Duration = Duration::from_secs(20);

/// A port nobody listens on right now.
pub fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("loopback port");
    listener.local_addr().expect("bound").port()
}

pub fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// `fut`, or a panic naming `what` after [`BOUND`].
pub async fn within<T>(what: &str, fut: impl Future<Output = T>) -> T {
    match tokio::time::timeout(BOUND, fut).await {
        Ok(v) => v,
        Err(_) => panic!("{what}: not done within {BOUND:?}"),
    }
}

/// One process's half: its system and its link.
pub struct Side {
    pub system: System,
    pub link: Link,
}

/// Systems `a` (listening) and `b` (connecting) of distributed system `name`, each
/// running its agents, each seeing the other's.
pub async fn pair(name: &str, a: Vec<AgentModel>, b: Vec<AgentModel>) -> (Side, Side) {
    let port = free_port();
    let names = |models: &[AgentModel]| -> Vec<String> {
        models.iter().map(|m| m.name.to_string()).collect()
    };
    let (a_names, b_names) = (names(&a), names(&b));
    let side_a = side(
        a,
        ZenohConfig::loopback(name, Some(endpoint(port)), Vec::new()),
    )
    .await;
    let side_b = side(b, ZenohConfig::loopback(name, None, vec![endpoint(port)])).await;
    side_a
        .wait_for(&b_names)
        .await
        .expect("a sees the agents of b");
    side_b
        .wait_for(&a_names)
        .await
        .expect("b sees the agents of a");
    (side_a, side_b)
}

impl Side {
    pub async fn wait_for(&self, agents: &[String]) -> Result<(), roar_runtime::TransportError> {
        let agents: Vec<&str> = agents.iter().map(String::as_str).collect();
        self.link.wait_for(&agents, BOUND).await
    }
}

pub async fn side(agents: Vec<AgentModel>, config: ZenohConfig) -> Side {
    let system = System::new(Domain::new());
    for a in agents {
        system.spawn(a).expect("valid model");
    }
    let link = system.connect(config).await.expect("zenoh session");
    Side { system, link }
}

/// Polls `check` until it is true, at most [`BOUND`].
pub async fn eventually(what: &str, mut check: impl AsyncFnMut() -> bool) {
    within(what, async {
        while !check().await {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await
}
