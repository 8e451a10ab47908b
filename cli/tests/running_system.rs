//! The `roar` binary against a running system: a hand-made camera agent in this test's
//! process, reachable over Zenoh on a loopback port, and `roar` run as a user runs it.
//! Real time (Zenoh needs it), every wait bounded.

#![cfg(feature = "zenoh")]

use std::future::Future;
use std::process::Output;
use std::time::Duration;

use roar_runtime::expr::build::*;
use roar_runtime::{
    AgentModel, Domain, LifeState, Link, RecipeContext, RecipeDecl, System, TaskDecl, Value,
    VarRef, ZenohConfig, recipe,
};
use tokio::process::Command;

const BOUND: Duration = Duration::from_secs(30);

async fn within<T>(what: &str, fut: impl Future<Output = T>) -> T {
    match tokio::time::timeout(BOUND, fut).await {
        Ok(v) => v,
        Err(_) => panic!("{what}: not done within {BOUND:?}"),
    }
}

fn point(x: f64, y: f64) -> Value {
    Value::structure("point", &[("x", Value::Double(x)), ("y", Value::Double(y))])
}

/// A camera: a switch, an aim, a private counter, and a task whose pre never holds (a
/// make of `ready` fails with its tree).
fn camera() -> AgentModel {
    AgentModel::new("camera")
        .controllable("on", false)
        .controllable("aim", point(0.0, 0.0))
        .readable("ready", false)
        .private("frames", 0)
        .error("Blinded")
        .task(
            TaskDecl::new("warm_up")
                .pre(eq(var("camera", "frames"), val(-1)))
                .post(eq(var("camera", "ready"), val(true))),
        )
        .recipe(
            RecipeDecl::new(
                "warm",
                recipe(|ctx: RecipeContext| async move { ctx.set("ready", true).await }),
            )
            .implements("warm_up"),
        )
}

/// The camera's system, listening on a loopback port of its own.
struct Running {
    system: System,
    _link: Link,
    endpoint: String,
    name: String,
}

async fn running(name: &str, allow_clients: bool) -> Running {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a loopback port")
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let system = System::new(Domain::new());
    system.spawn(camera()).expect("a valid model");
    let config = ZenohConfig::loopback(name, Some(endpoint.clone()), Vec::new())
        .allow_client_constraints(allow_clients);
    let link = system.connect(config).await.expect("a Zenoh session");
    Running {
        system,
        _link: link,
        endpoint,
        name: name.to_string(),
    }
}

impl Running {
    fn roar(&self, args: &[&str]) -> Command {
        let mut command = Command::new(env!("CARGO_BIN_EXE_roar"));
        command
            .args(["--connect", &self.endpoint, "--system", &self.name])
            .args(args)
            .kill_on_drop(true);
        command
    }

    async fn run(&self, args: &[&str]) -> Output {
        within("roar", self.roar(args).output())
            .await
            .expect("roar runs")
    }
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn agents_and_get_read_the_running_system() {
    let system = running("cli-read", false).await;
    let out = system.run(&["agents"]).await;
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let agents = text(&out.stdout);
    assert!(agents.starts_with("camera\n"), "{agents}");
    assert!(agents.contains("controllable bool on = false"), "{agents}");
    assert!(agents.contains("controllable point aim"), "{agents}");
    assert!(agents.contains("task         warm_up"), "{agents}");
    assert!(agents.contains("errors       Blinded"), "{agents}");

    let out = system.run(&["get", "camera::on"]).await;
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_eq!(text(&out.stdout), "camera::on = false\n");
    let out = system.run(&["get", "camera"]).await;
    let all = text(&out.stdout);
    assert_eq!(all.lines().count(), 3, "public variables only: {all}");
    assert!(all.contains("camera::ready = false"), "{all}");

    let out = system.run(&["get", "camera::of"]).await;
    assert_eq!(out.status.code(), Some(2));
    let refused = text(&out.stderr);
    assert!(refused.contains("did you mean `camera::on`"), "{refused}");
    let out = system.run(&["get", "camera::frames"]).await;
    assert_eq!(out.status.code(), Some(2), "a private variable is not read");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn make_succeeds_with_a_struct_literal_or_fails_with_its_tree() {
    let system = running("cli-make", true).await;
    let out = system.run(&["make", "camera::on == true"]).await;
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("succeeded"),
        "{}",
        text(&out.stdout)
    );
    assert_eq!(
        system.system.value(&VarRef::new("camera", "on")).await,
        Some(Value::Bool(true))
    );

    let out = system
        .run(&["make", "camera::aim == point { x = 40.0, y = 0.0 }"])
        .await;
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_eq!(
        system.system.value(&VarRef::new("camera", "aim")).await,
        Some(point(40.0, 0.0))
    );

    let out = system.run(&["make", "camera::ready == true"]).await;
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stdout));
    let tree = text(&out.stderr);
    assert!(tree.contains("failed"), "{tree}");
    assert!(tree.contains("warm_up"), "the tree names the task: {tree}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_typo_is_refused_before_anything_is_sent() {
    let system = running("cli-typo", true).await;
    let out = system.run(&["make", "camera::of == true"]).await;
    assert_eq!(out.status.code(), Some(2));
    let refused = text(&out.stderr);
    // The compiler's diagnostic, with its code, the goal's span and the nearest name.
    assert!(refused.contains("E0"), "{refused}");
    assert!(refused.contains("<goal>"), "{refused}");
    assert!(refused.contains("camera::on"), "{refused}");
    assert!(refused.contains("the goal was not sent"), "{refused}");
    let out = system.run(&["make", "camera::on == 3.0"]).await;
    assert_eq!(out.status.code(), Some(2), "a wrong type too");
    assert_eq!(
        system.system.recorder().len(),
        0,
        "nothing was sent nor recorded"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn client_constraints_are_refused_unless_the_system_allows_them() {
    let system = running("cli-refused", false).await;
    let out = system.run(&["make", "camera::on == true"]).await;
    assert_eq!(out.status.code(), Some(2));
    let refused = text(&out.stderr);
    assert!(
        refused.contains("takes no constraint from its clients"),
        "{refused}"
    );
    assert_eq!(system.system.recorder().len(), 0);
}

/// Waits until the system serves `count` constraints.
async fn live(system: &System, count: usize) {
    within("live constraints", async {
        while system.live_constraints().await.len() != count {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await
}

fn signal(child: &tokio::process::Child, signal: &str) {
    let pid = child.id().expect("running").to_string();
    let sent = std::process::Command::new("kill")
        .args([signal, &pid])
        .status()
        .expect("kill runs");
    assert!(sent.success());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ensure_holds_until_interrupted_then_is_released() {
    let system = running("cli-ensure", true).await;
    let mut ensure = system.roar(&["ensure", "camera::on == true"]);
    let child = ensure
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("roar starts");
    live(&system.system, 1).await;
    let id = system.system.live_constraints().await[0].id;
    signal(&child, "-INT");
    let out = within("exit", child.wait_with_output())
        .await
        .expect("exits");
    assert_eq!(out.status.code(), Some(0));
    let printed = text(&out.stdout);
    assert!(printed.contains(&format!("{id} holding")), "{printed}");
    assert!(printed.contains(&format!("{id} released")), "{printed}");
    live(&system.system, 0).await;
    assert_eq!(
        system.system.recorder().states_of(id).last(),
        Some(&LifeState::Released)
    );

    // Killed outright, the client's liveliness token goes: released all the same.
    let mut ensure = system.roar(&["ensure", "camera::on == true"]);
    let child = (ensure.stdout(std::process::Stdio::null()).spawn()).expect("starts");
    live(&system.system, 1).await;
    signal(&child, "-KILL");
    live(&system.system, 0).await;
}

/// `--zenoh-config` loads the file as the system's processes do (mode, endpoints, TLS,
/// access control): here a client configuration connecting to the system's endpoint.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_zenoh_configuration_file_is_loaded_as_the_systems_processes_load_it() {
    let system = running("cli-config", false).await;
    let dir = std::env::temp_dir().join(format!("roar-cli-config-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temp dir");
    let client = dir.join("client.json5");
    let file = format!(
        r#"{{ mode: "client", connect: {{ endpoints: ["{}"] }} }}"#,
        system.endpoint
    );
    std::fs::write(&client, file).expect("written");
    let roar = |args: &[&str]| {
        let mut command = Command::new(env!("CARGO_BIN_EXE_roar"));
        command.args(["--system", &system.name]).args(args);
        within("roar", command.output())
    };
    let config = client.display().to_string();
    let out = roar(&["--zenoh-config", &config, "get", "camera::on"])
        .await
        .expect("runs");
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_eq!(text(&out.stdout), "camera::on = false\n");

    let bad = dir.join("bad.json5");
    std::fs::write(&bad, "{ mode: 42 ").expect("written");
    let bad = bad.display().to_string();
    let out = roar(&["--zenoh-config", &bad, "agents"])
        .await
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("bad.json5"),
        "{}",
        text(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn graph_draws_the_live_constraints_as_the_report_does() {
    let system = running("cli-graph", false).await;
    let held = (system.system)
        .constrain(
            roar_runtime::ConstraintKind::Ensure,
            eq(var("camera", "on"), val(true)),
        )
        .expect("sent");
    live(&system.system, 1).await;
    let file = std::env::temp_dir().join(format!("roar-graph-{}.svg", std::process::id()));
    let out = (system.run(&["graph", "--svg", file.to_str().expect("utf-8")])).await;
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let svg = std::fs::read_to_string(&file).expect("the picture is written");
    let _ = std::fs::remove_file(&file);
    assert!(svg.contains("<svg "), "{svg}");
    for shown in ["mission", "camera", "on == true"] {
        assert!(svg.contains(shown), "{shown} drawn: {svg}");
    }
    held.release().await;
}

/// The monitor's JSON state, once its server answers (`None` while it does not).
async fn monitor_state(port: u16) -> Option<serde_json::Value> {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let mut stream = tokio::net::TcpStream::connect(("127.0.0.1", port))
        .await
        .ok()?;
    (stream.write_all(b"GET /state HTTP/1.0\r\nHost: localhost\r\n\r\n"))
        .await
        .ok()?;
    let mut response = String::new();
    stream.read_to_string(&mut response).await.ok()?;
    let (_, body) = response.split_once("\r\n\r\n")?;
    serde_json::from_str(body).ok()
}

/// `camera::on` as the monitor shows it.
fn camera_on(state: &serde_json::Value) -> Option<&str> {
    let agents = state["agents"].as_array()?;
    let camera = agents.iter().find(|a| a["name"] == "camera")?;
    let on = (camera["variables"].as_array()?.iter()).find(|v| v["name"] == "on")?;
    on["value"].as_str()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn monitor_serves_the_system_live_and_refuses_a_remote_address() {
    let system = running("cli-monitor", false).await;
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a loopback port")
        .port();
    let http = format!("127.0.0.1:{port}");
    let _monitor = (system
        .roar(&["monitor", "--http", &http])
        .stdout(std::process::Stdio::null()))
    .spawn()
    .expect("roar starts");
    let state = within("the monitor answers", async {
        loop {
            match monitor_state(port).await {
                Some(state) => return state,
                None => tokio::time::sleep(Duration::from_millis(100)).await,
            }
        }
    })
    .await;
    assert_eq!(state["system"], "cli-monitor");
    assert_eq!(camera_on(&state), Some("false"), "{state}");
    // What the system decides from now on reaches the page.
    (system.system)
        .make(eq(var("camera", "on"), val(true)))
        .await
        .expect("on is controllable");
    within("the page shows the new value", async {
        while monitor_state(port).await.as_ref().and_then(camera_on) != Some("true") {
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    })
    .await;

    let out = system.run(&["monitor", "--http", "0.0.0.0:0"]).await;
    assert_eq!(out.status.code(), Some(2));
    let refused = text(&out.stderr);
    assert!(refused.contains("loopback"), "{refused}");
}
