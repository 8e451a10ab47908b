//! A client of a running system (`transport::observe`), with a hand-made agent: what
//! it reads (descriptions, values, the graph, the records as they are recorded), and
//! the constraints it posts, refused unless the system allows them, followed to their
//! end, and released when the client releases them or goes away.

#![cfg(feature = "zenoh")]

#[path = "support/zenoh.rs"]
mod zenoh_support;

use roar_runtime::description::{TypeDescription, VarKind};
use roar_runtime::expr::build::*;
use roar_runtime::record::Event;
use roar_runtime::transport::observe::{ObserveError, Observer, Posted};
use roar_runtime::{
    AgentModel, ConstraintKind, FailureKind, LifeState, RecipeContext, RecipeDecl, TaskDecl,
    Update, Value, VarRef, ZenohConfig, recipe,
};
use zenoh_support::*;

/// A camera: a controllable switch, a readable pose, a private counter, and a task
/// that can never run (its pre is false), so that a make of `ready` fails.
fn camera() -> AgentModel {
    let at = Value::structure(
        "point",
        &[("x", Value::Double(0.0)), ("y", Value::Double(0.0))],
    );
    AgentModel::new("camera")
        .controllable("on", false)
        .readable("pose", at)
        .readable("mode", Value::enumeration("exposure", "auto"))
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

fn camera_on() -> roar_runtime::Expr {
    eq(var("camera", "on"), val(true))
}

/// The camera's system listening on a loopback port, and a client connected to it.
async fn system_and_client(name: &str, allow: bool) -> (Side, Observer) {
    let (side, observer, _) = system_client_and_port(name, allow).await;
    (side, observer)
}

async fn system_client_and_port(name: &str, allow: bool) -> (Side, Observer, u16) {
    let port = free_port();
    let config = ZenohConfig::loopback(name, Some(endpoint(port)), Vec::new())
        .allow_client_constraints(allow);
    let side = side(vec![camera()], config).await;
    let client = ZenohConfig::loopback(name, None, vec![endpoint(port)]);
    let observer = within("connect", Observer::connect(client))
        .await
        .expect("the client finds the system");
    (side, observer, port)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_reads_descriptions_values_and_the_graph() {
    let (side, observer) = system_and_client("observe-read", false).await;
    let agents = within("agents", observer.agents()).await.expect("agents");
    assert_eq!(agents.len(), 1, "{agents:?}");
    let camera = &agents[0];
    assert_eq!(camera.name, "camera");
    let vars: Vec<(&str, VarKind, Option<&str>)> = (camera.variables.iter())
        .map(|v| (v.name.as_str(), v.kind, v.ty.as_deref()))
        .collect();
    assert_eq!(
        vars,
        vec![
            ("on", VarKind::Controllable, Some("bool")),
            ("pose", VarKind::Readable, Some("point")),
            ("mode", VarKind::Readable, Some("exposure")),
            ("ready", VarKind::Readable, Some("bool")),
            ("frames", VarKind::Private, Some("int")),
        ]
    );
    assert_eq!(camera.errors, vec!["Blinded"]);
    assert_eq!(camera.tasks[0].name, "warm_up");
    assert_eq!(camera.tasks[0].post, vec!["camera::ready == true"]);
    assert_eq!(camera.recipes[0].name, "warm");
    assert!(camera.types.contains(&TypeDescription::Enum {
        name: "exposure".into(),
        variants: vec!["auto".into()],
    }));

    let on = VarRef::new("camera", "on");
    assert_eq!(
        within("value", observer.value(&on)).await.expect("read"),
        Some(Value::Bool(false))
    );
    let values = within("values", observer.values("camera"))
        .await
        .expect("read");
    let names: Vec<&str> = values.iter().flatten().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        ["on", "pose", "mode", "ready"],
        "no private variable"
    );
    assert_eq!(
        within("none", observer.values("lens")).await.expect("read"),
        None
    );

    // The mission's ensure shows in the graph a client reads.
    let held = within("ensure", side.system.ensure(camera_on()))
        .await
        .expect("held");
    let graph = within("graph", observer.graph()).await.expect("graph");
    assert_eq!(graph.len(), 1, "{graph:?}");
    assert_eq!(
        (graph[0].to.as_str(), graph[0].state),
        ("camera", LifeState::Holding)
    );
    assert_eq!(graph[0].goal, "camera::on == true");
    held.release().await;
    assert_eq!(
        within("graph", observer.graph()).await.expect("graph"),
        vec![]
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_follows_the_records_as_they_are_recorded() {
    let (side, observer) = system_and_client("observe-records", false).await;
    let mut records = within("subscribe", observer.records())
        .await
        .expect("records");
    // The subscriber reaches the system's process before the make is recorded.
    tokio::time::sleep(std::time::Duration::from_millis(300)).await;
    within("make", side.system.make(camera_on()))
        .await
        .expect("made");
    let sent = within("sent", async {
        loop {
            let record = records.next().await.expect("open");
            if let Event::ConstraintSent { to, goal, .. } = &record.event {
                return (record.agent.clone(), to.clone(), goal.clone());
            }
        }
    })
    .await;
    assert_eq!(
        sent,
        (
            "mission".into(),
            "camera".into(),
            "camera::on == true".into()
        )
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_system_refuses_client_constraints_unless_it_allows_them() {
    let (side, observer) = system_and_client("observe-refused", false).await;
    let refused = within(
        "constrain",
        observer.constrain(ConstraintKind::Make, camera_on()),
    )
    .await;
    match refused {
        Err(ObserveError::Refused {
            reason,
            failure: None,
        }) => {
            assert!(
                reason.contains("takes no constraint from its clients"),
                "{reason}"
            )
        }
        other => panic!("not refused: {:?}", other.map(|c| c.id())),
    }
    assert_eq!(
        side.system.recorder().len(),
        0,
        "nothing was sent nor recorded"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_make_succeeds_or_fails_with_its_tree() {
    let (side, observer) = system_and_client("observe-make", true).await;
    let mut made = within(
        "make",
        observer.constrain(ConstraintKind::Make, camera_on()),
    )
    .await
    .expect("sent");
    assert_eq!(
        within("answer", made.next()).await,
        Some(Posted::Update(Update::Succeeded))
    );
    assert_eq!(
        side.system.value(&VarRef::new("camera", "on")).await,
        Some(Value::Bool(true))
    );
    let ready = eq(var("camera", "ready"), val(true));
    let mut failing = within("make", observer.constrain(ConstraintKind::Make, ready))
        .await
        .expect("sent");
    match within("answer", failing.next()).await {
        Some(Posted::Update(Update::Failed(tree))) => {
            assert!(
                matches!(tree.kind, FailureKind::Unsatisfiable { .. }),
                "{tree}"
            );
            assert!(tree.to_string().contains("warm_up"), "{tree}");
        }
        other => panic!("not a failure: {other:?}"),
    }
    // A misspelt name is refused by the system with the nearest one, nothing sent.
    let typo = eq(var("camera", "of"), val(true));
    match within("typo", observer.constrain(ConstraintKind::Make, typo)).await {
        Err(ObserveError::Refused {
            failure: Some(f), ..
        }) => {
            assert!(f.to_string().contains("camera::on"), "{f}")
        }
        other => panic!("not refused: {:?}", other.map(|c| c.id())),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_ensure_is_released_when_released_and_when_the_client_goes() {
    let (side, observer) = system_and_client("observe-ensure", true).await;
    let mut held = within(
        "ensure",
        observer.constrain(ConstraintKind::Ensure, camera_on()),
    )
    .await
    .expect("sent");
    assert_eq!(
        within("holding", held.next()).await,
        Some(Posted::Update(Update::Holding))
    );
    assert_eq!(
        within("live", side.system.live_constraints()).await.len(),
        1
    );
    assert!(within("release", held.release()).await, "released in time");
    assert!(
        within("live", side.system.live_constraints())
            .await
            .is_empty()
    );

    let mut held = within(
        "ensure",
        observer.constrain(ConstraintKind::Ensure, camera_on()),
    )
    .await
    .expect("sent");
    assert_eq!(
        within("holding", held.next()).await,
        Some(Posted::Update(Update::Holding))
    );
    let id = held.id();
    // The client leaves without releasing: its liveliness token goes.
    within("close", observer.close()).await;
    eventually("released at the system", async || {
        side.system.live_constraints().await.is_empty()
    })
    .await;
    assert_eq!(
        side.system.recorder().states_of(id).last(),
        Some(&LifeState::Released)
    );
    drop(held);
}

/// What comes on a system's keys from a process that is not a well-behaved client is
/// refused and counted, never trusted: not an envelope, another version, a message that
/// is not a constraint, a goal with a logic variable.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_input_on_the_constrain_key_is_refused_and_counted() {
    let (side, _observer, port) = system_client_and_port("observe-hostile", true).await;
    let key = "roar/observe-hostile/observe/v1/constrain/camera";
    let raw = raw_session(port).await;
    // A release of nothing is valid: probe with it until the route is in place.
    let probe = br#"{"v":1,"from":"x","msg":{"release":{"client":"x","corr":99}}}"#;
    eventually("a route to the system", async || {
        raw.put(key, probe.to_vec()).await.expect("put");
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
        side.link.stats().received > 0
    })
    .await;
    tokio::time::sleep(std::time::Duration::from_millis(300)).await;
    let recorded = side.system.recorder().len();
    let before = side.link.stats();
    let hole = r#"{"Binary":["Eq",{"Var":{"agent":"camera","var":"on"}},{"Hole":"X"}]}"#;
    let messages = [
        b"not json".to_vec(),
        br#"{"v":7,"from":"x","msg":{}}"#.to_vec(),
        br#"{"v":1,"from":"x","msg":{"released":{"corr":1}}}"#.to_vec(),
        format!(
            r#"{{"v":1,"from":"x","msg":{{"constrain":{{"client":"x","corr":1,"kind":"make","goal":{hole}}}}}}}"#
        )
        .into_bytes(),
    ];
    for bytes in messages {
        raw.put(key, bytes).await.expect("put");
    }
    eventually("four refusals", async || {
        let now = side.link.stats();
        now.refused_malformed + now.refused_version
            >= before.refused_malformed + before.refused_version + 4
    })
    .await;
    assert_eq!(side.system.recorder().len(), recorded, "nothing was sent");
}

/// A plain Zenoh session connected to the system, which puts raw bytes.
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
