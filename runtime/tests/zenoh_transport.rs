//! The Zenoh transport between two systems in one process, each with its own session:
//! a make, an ensure and its release, remote reads and the `live_constraints` view,
//! ids that stay unique, and the configuration errors that must not panic.

#![cfg(feature = "zenoh")]

mod support;
#[path = "support/zenoh.rs"]
mod zenoh_support;

use roar_runtime::expr::build::*;
use roar_runtime::{
    AgentModel, ConstraintKind, Domain, LifeState, System, TransportError, Update, Value, VarRef,
    ZenohConfig,
};
use support::*;
use zenoh_support::*;

fn camera() -> AgentModel {
    AgentModel::new("camera")
        .controllable("on", false)
        .readable("frames", 0)
}

fn camera_on() -> roar_runtime::Expr {
    eq(var("camera", "on"), val(true))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_make_from_one_system_is_served_by_an_agent_of_the_other() {
    let (a, b) = pair("make-across", Vec::new(), vec![camera()]).await;
    within("make", a.system.make(camera_on()))
        .await
        .expect("camera::on is controllable");
    // Served and recorded on b's side, the agent's process.
    let id = sent(&a.system, "camera::on == true");
    assert_eq!(
        b.system.recorder().states_of(id),
        vec![LifeState::Pending, LifeState::Succeeded],
        "{}",
        log(&b.system)
    );
    assert_eq!(
        within("read", a.system.value(&VarRef::new("camera", "on"))).await,
        Some(Value::Bool(true)),
        "a reads the remote variable"
    );
    // Constrain and read out of a, update and reply out of b; counted once `put` returns.
    for side in [&a, &b] {
        eventually("two sent, two received", async || {
            let stats = side.link.stats();
            stats.sent >= 2 && stats.received >= 2
        })
        .await;
        let stats = side.link.stats();
        assert_eq!(
            (
                stats.refused_malformed,
                stats.refused_oversized,
                stats.refused_version
            ),
            (0, 0, 0)
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_ensure_across_systems_shows_in_both_live_views_and_its_release_is_acknowledged() {
    let (a, b) = pair("ensure-release", Vec::new(), vec![camera()]).await;
    let held = within("ensure", a.system.ensure(camera_on()))
        .await
        .expect("held");
    for system in [&a.system, &b.system] {
        let live = within("live", system.live_constraints()).await;
        assert_eq!(live.len(), 1, "{live:?}");
        assert_eq!(
            (
                live[0].id,
                live[0].kind,
                live[0].from.as_str(),
                live[0].to.as_str()
            ),
            (held.id(), ConstraintKind::Ensure, "mission", "camera")
        );
        assert_eq!(live[0].state, LifeState::Holding);
    }
    // `release` returns once the target acknowledged over the wire.
    within("release", held.release()).await;
    assert_eq!(
        b.system
            .recorder()
            .states_of(sent(&a.system, "camera::on == true")),
        vec![LifeState::Pending, LifeState::Holding, LifeState::Released]
    );
    assert_no_leak(&a.system).await;
    assert_no_leak(&b.system).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_mission_may_run_in_either_process() {
    let (a, b) = pair("two-missions", vec![camera()], Vec::new()).await;
    let mut remote = b
        .system
        .constrain(ConstraintKind::Ensure, camera_on())
        .expect("sent");
    assert_eq!(
        within("b's update", remote.next_update()).await,
        Some(Update::Holding)
    );
    // a's own mission asks the same agent locally; both are live there.
    let local = within("a's ensure", a.system.ensure(camera_on()))
        .await
        .expect("held");
    assert_ne!(local.id(), remote.id(), "ids are unique across processes");
    assert_eq!(within("live", a.system.live_constraints()).await.len(), 2);
    within("release b", remote.release()).await;
    within("release a", local.release()).await;
    assert_no_leak(&a.system).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_goal_on_an_agent_nobody_runs_fails_at_once() {
    let (a, _b) = pair("unknown-agent", Vec::new(), vec![camera()]).await;
    let err = a
        .system
        .make(eq(var("lidar", "on"), val(true)))
        .await
        .expect_err("no such agent");
    assert!(err.to_string().contains("unknown agent `lidar`"), "{err}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_second_connect_and_a_bad_name_are_errors() {
    let (a, _b) = pair("twice", Vec::new(), vec![camera()]).await;
    let again = a
        .system
        .connect(ZenohConfig::loopback("twice", None, Vec::new()))
        .await;
    assert!(matches!(again, Err(TransportError::AlreadyConnected)));
    let other = System::new(Domain::new());
    let bad = other
        .connect(ZenohConfig::loopback("roar/*", None, Vec::new()))
        .await;
    assert!(matches!(bad, Err(TransportError::InvalidName { .. })));
}

#[test]
fn a_current_thread_runtime_is_an_error_not_a_panic() {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("runtime");
    let result = rt.block_on(async {
        System::new(Domain::new())
            .connect(ZenohConfig::loopback("ct", None, Vec::new()))
            .await
    });
    assert!(matches!(result, Err(TransportError::CurrentThreadRuntime)));
}

#[test]
fn an_unreadable_config_file_is_an_error() {
    let missing = std::path::Path::new("/nonexistent/zenoh.json5");
    assert!(matches!(
        ZenohConfig::from_file("sys", missing),
        Err(TransportError::Config { .. })
    ));
    let dir = std::env::temp_dir().join(format!("roar-zenoh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let bad = dir.join("bad.json5");
    std::fs::write(&bad, "{ mode: 42 ").expect("write");
    assert!(matches!(
        ZenohConfig::from_file("sys", &bad),
        Err(TransportError::Config { .. })
    ));
    let good = dir.join("router.json5");
    std::fs::write(
        &good,
        r#"{ mode: "client", connect: { endpoints: ["tcp/127.0.0.1:7447"] } }"#,
    )
    .expect("write");
    let config = ZenohConfig::from_file("sys", &good).expect("valid file");
    assert_eq!(config.config_file.as_deref(), Some(good.as_path()));
    assert!(!config.multicast_scouting);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Router and client set-ups come from Zenoh configuration files, passed through.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_reaches_agents_through_a_router_configured_by_files() {
    let port = free_port();
    let dir = std::env::temp_dir().join(format!("roar-zenoh-router-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let write = |name: &str, text: String| {
        let path = dir.join(name);
        std::fs::write(&path, text).expect("write");
        path
    };
    let router = write(
        "router.json5",
        format!(
            r#"{{ mode: "router", listen: {{ endpoints: ["{}"] }},
                 scouting: {{ multicast: {{ enabled: false }} }} }}"#,
            endpoint(port)
        ),
    );
    let client = write(
        "client.json5",
        format!(
            r#"{{ mode: "client", connect: {{ endpoints: ["{}"] }} }}"#,
            endpoint(port)
        ),
    );
    let a = side(
        vec![camera()],
        ZenohConfig::from_file("routed", &router).expect("router file"),
    )
    .await;
    let b = side(
        Vec::new(),
        ZenohConfig::from_file("routed", &client).expect("client file"),
    )
    .await;
    b.wait_for(&["camera".to_string()])
        .await
        .expect("the client sees the router's agent");
    within("make", b.system.make(camera_on()))
        .await
        .expect("made through the router");
    assert_eq!(
        within("read", a.system.value(&VarRef::new("camera", "on"))).await,
        Some(Value::Bool(true))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_misspelt_variable_of_a_remote_agent_is_refused_at_once_by_its_process() {
    let (a, b) = pair("misspelt-across", Vec::new(), vec![camera()]).await;
    // a knows that camera exists, not its variables: camera's process refuses it as it
    // comes in, and serves, watches and subscribes to nothing for it.
    let err = within(
        "refused",
        a.system.make(eq(var("camera", "onn"), val(true))),
    )
    .await
    .expect_err("camera has no variable `onn`");
    assert_eq!(
        err.kind,
        roar_runtime::FailureKind::UnknownName {
            what: roar_runtime::NameKind::Variable,
            name: "camera::onn".into(),
            nearest: Some("camera::on".into()),
        },
        "{err}"
    );
    assert_eq!(err.agent, "camera", "refused where the agent is: {err}");
    assert!(b.system.live_constraints().await.is_empty());
    // A local agent's name is still checked on a's side: no such agent anywhere.
    let err = within("refused", a.system.make(eq(var("camra", "on"), val(true))))
        .await
        .expect_err("no agent `camra`");
    assert!(
        err.to_string()
            .ends_with("unknown agent `camra`; did you mean `camera`?"),
        "{err}"
    );
}

/// An arm whose `grab` applies when `objectPos::placed`, a variable of an agent in the
/// other process, is true.
fn arm() -> AgentModel {
    use roar_runtime::{RecipeContext, RecipeDecl, TaskDecl, recipe};
    AgentModel::new("arm")
        .readable("holding", false)
        .task(
            TaskDecl::new("grab")
                .pre(eq(var("objectPos", "placed"), val(true)))
                .post(eq(var("arm", "holding"), val(true))),
        )
        .recipe(
            RecipeDecl::new(
                "close_fingers",
                recipe(|ctx: RecipeContext| async move { ctx.set("holding", true).await }),
            )
            .implements("grab"),
        )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_task_pre_on_a_variable_of_the_other_process_is_planned_on_its_value() {
    let object = AgentModel::new("objectPos").readable("placed", true);
    let (a, _b) = pair("remote-pre", vec![arm()], vec![object]).await;
    within("make", a.system.make(eq(var("arm", "holding"), val(true))))
        .await
        .unwrap_or_else(|err| panic!("grab applies once the arm knows the object: {err}"));
}
