//! The monitor's server from a user's side: the page, its live events and the JSON
//! state, fed by a running system of hand-made agents (the workshop of `support`) or
//! by records sent by hand, as a remote source would.

mod support;

use std::net::SocketAddr;

use roar_monitor::state::Answer;
use roar_monitor::{Feed, MonitorOptions, ServeError, SystemDescription, serve};
use roar_runtime::record::{Event, Record};
use roar_runtime::{ConstraintId, ConstraintKind, LifeState, MISSION};
use support::*;

fn loopback() -> SocketAddr {
    "127.0.0.1:0".parse().expect("an address")
}

fn arrows(s: &roar_monitor::Snapshot) -> Vec<(String, String)> {
    let mut out: Vec<_> = s
        .graph
        .edges
        .iter()
        .map(|e| (e.from.clone(), e.to.clone()))
        .collect();
    out.sort();
    out
}

fn pair(a: &str, b: &str) -> (String, String) {
    (a.to_string(), b.to_string())
}

fn value_of(s: &roar_monitor::Snapshot, agent: &str, var: &str) -> Option<String> {
    s.agents
        .iter()
        .find(|a| a.name == agent)?
        .variables
        .iter()
        .find(|v| v.name == var)?
        .value
        .clone()
}

#[tokio::test]
async fn the_page_is_one_self_contained_document() {
    let (_sender, feed) = Feed::channel(SystemDescription::of_models("empty", &[]));
    let monitor = serve(loopback(), feed, MonitorOptions::default())
        .await
        .expect("serves");
    let (head, page) = get(monitor.local_addr(), "/").await;
    assert!(head.starts_with("HTTP/1.0 200"), "{head}");
    assert!(head.contains("text/html"), "{head}");
    assert!(page.contains("<style>") && page.contains("<script>"));
    assert!(page.contains("new EventSource(\"events\")"));
    // Nothing is loaded from elsewhere: it works offline.
    for outside in ["src=\"http", "href=\"http", "<link", "@import", "src=\"//"] {
        assert!(!page.contains(outside), "the page loads {outside}…");
    }
    let (head, _) = get(monitor.local_addr(), "/nothing-here").await;
    assert!(head.starts_with("HTTP/1.0 404"), "{head}");
}

#[tokio::test]
async fn the_state_shows_the_agents_values_graph_negotiation_and_failures_of_a_running_system() {
    let (system, description) = workshop();
    let (feed, _following) = Feed::from_recorder(description, system.recorder().clone());
    let monitor = serve(loopback(), feed, MonitorOptions::default())
        .await
        .expect("serves");
    let addr = monitor.local_addr();

    let first = state(addr).await;
    assert_eq!(first.system, "workshop");
    assert!(first.live);
    let names: Vec<&str> = first.agents.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(
        names,
        ["arm", "inspect", "measure", "picker", "camera", "gauge"]
    );
    let aim = &first.agents[4].variables[0];
    assert_eq!(
        (aim.name.as_str(), aim.kind.as_str(), aim.ty.as_str()),
        ("aim", "controllable", "aim")
    );
    assert_eq!(aim.value.as_deref(), Some("aim::down"));

    let working = system
        .ensure(is_true("arm", "working"))
        .await
        .expect("the arm works");
    let s = state_when(addr, "the arm working through inspect", |s| {
        arrows(s).contains(&pair("inspect", "camera"))
            && value_of(s, "camera", "aim").as_deref() == Some("aim::belt")
    })
    .await;
    assert_eq!(
        arrows(&s),
        [
            pair("arm", "inspect"),
            pair("inspect", "camera"),
            pair(MISSION, "arm")
        ]
    );
    let arm = s.agents.iter().find(|a| a.name == "arm").expect("arm");
    assert_eq!(arm.running, ["via_inspect"]);
    assert!(s.graph.svg.contains(">inspect</text>") && s.graph.svg.contains(">camera</text>"));
    assert!(
        s.timeline
            .iter()
            .any(|r| r.agent == "arm" && r.recipe == "via_inspect" && r.end.is_none())
    );

    // The picker needs the camera on the part: the arm gives way, through the gauge.
    let picking = system
        .ensure(is_true("picker", "holding"))
        .await
        .expect("negotiated");
    let s = state_when(addr, "the arm switched to the gauge", |s| {
        arrows(s).contains(&pair("measure", "gauge"))
            && arrows(s).contains(&pair("picker", "camera"))
    })
    .await;
    assert!(
        !arrows(&s).contains(&pair("inspect", "camera")),
        "{:?}",
        arrows(&s)
    );
    let switched: Vec<_> = s
        .negotiations
        .iter()
        .filter(|n| n.answer == Answer::Switched)
        .map(|n| (n.asked.as_str(), n.switched_to.as_deref()))
        .collect();
    assert_eq!(switched, [("arm", Some("via_measure"))]);
    let ended = s
        .timeline
        .iter()
        .find(|r| r.recipe == "via_inspect")
        .expect("the first run");
    assert!(ended.end.is_some() && !ended.failed);

    // A goal nobody can reach fails with its tree.
    let failure = system
        .make(eq_false("picker", "holding"))
        .await
        .expect_err("no task makes the picker let go");
    let tree = failure.to_string();
    let s = state_when(addr, "the failure", |s| {
        s.failures.iter().any(|f| f.tree == tree)
    })
    .await;
    let shown = s.failures.iter().find(|f| f.tree == tree).expect("shown");
    assert_eq!(shown.agent, "picker");
    assert!(shown.what.ends_with("failed"), "{}", shown.what);
    // The conflict that started the negotiation was shown too, with its tree.
    assert!(
        s.failures
            .iter()
            .any(|f| f.agent == "camera" && f.tree.contains("conflict with")),
        "{:#?}",
        s.failures
    );
    drop((working, picking));
}

fn eq_false(agent: &str, v: &str) -> roar_runtime::Expr {
    use roar_runtime::expr::build::*;
    eq(var(agent, v), val(false))
}

/// Records made by hand, as a source that received them from elsewhere would send them.
fn records_of_one_ensure() -> Vec<Record> {
    let record = |seq: u64, agent: &str, event| Record {
        seq,
        at_us: seq * 250_000,
        agent: agent.to_string(),
        event,
    };
    vec![
        record(
            0,
            MISSION,
            Event::ConstraintSent {
                id: ConstraintId(1),
                kind: ConstraintKind::Ensure,
                to: "gauge".into(),
                goal: "gauge::on == true".into(),
                recipe: None,
                serving: None,
                avoid: Vec::new(),
            },
        ),
        record(
            1,
            "gauge",
            Event::VariableSet {
                var: "gauge::on".into(),
                value: "true".into(),
            },
        ),
        record(
            2,
            "gauge",
            Event::Transition {
                id: ConstraintId(1),
                state: LifeState::Holding,
                failure: None,
            },
        ),
    ]
}

#[tokio::test]
async fn events_deliver_each_change_to_every_page_and_end_with_the_feed() {
    let description =
        SystemDescription::of_models("workshop", &workshop_models()).with_time_scale(4.0);
    let (sender, feed) = Feed::channel(description);
    let monitor = serve(loopback(), feed, MonitorOptions::default())
        .await
        .expect("serves");
    let addr = monitor.local_addr();
    let mut pages = Vec::new();
    for _ in 0..5 {
        let mut page = Events::open(addr).await;
        let first = page.next().await.expect("the state at once");
        assert_eq!((first.records, first.live), (0, true));
        pages.push(page);
    }
    state_when(addr, "five pages", |s| s.clients == 5).await;

    sender
        .send(records_of_one_ensure())
        .expect("the monitor reads");
    for page in &mut pages {
        let s = page.until("the records", |s| s.records == 3).await;
        assert_eq!(arrows(&s), [pair(MISSION, "gauge")]);
        assert_eq!(s.graph.edges[0].state, LifeState::Holding);
        assert_eq!(value_of(&s, "gauge", "on").as_deref(), Some("true"));
        // 0.5 s on the records' clock, four times faster than the system's.
        assert_eq!(s.time, 2.0);
    }

    drop(sender);
    for page in &mut pages {
        let last = page.until("the end", |s| !s.live).await;
        assert_eq!(last.records, 3);
        assert!(
            page.next().await.is_none(),
            "the stream ends after the last state"
        );
    }
    assert!(!state(addr).await.live);
}

#[tokio::test]
async fn a_page_that_goes_away_is_forgotten_and_the_others_go_on() {
    let (sender, feed) =
        Feed::channel(SystemDescription::of_models("workshop", &workshop_models()));
    let monitor = serve(loopback(), feed, MonitorOptions::default())
        .await
        .expect("serves");
    let addr = monitor.local_addr();
    let mut staying = Events::open(addr).await;
    staying.next().await.expect("a first state");
    let mut leaving = Events::open(addr).await;
    leaving.next().await.expect("a first state");
    state_when(addr, "two pages", |s| s.clients == 2).await;
    drop(leaving);

    sender
        .send(records_of_one_ensure())
        .expect("the monitor reads");
    let s = staying.until("the records", |s| s.records == 3).await;
    assert_eq!(arrows(&s), [pair(MISSION, "gauge")]);
    // The server finds the closed connection when it writes to it, and forgets it.
    state_when(addr, "one page left", |s| s.clients == 1).await;
}

#[tokio::test]
async fn only_loopback_is_served_unless_remote_access_is_allowed() {
    let everywhere: SocketAddr = "0.0.0.0:0".parse().expect("an address");
    let (_s, feed) = Feed::channel(SystemDescription::of_models("workshop", &[]));
    match serve(everywhere, feed, MonitorOptions::default()).await {
        Err(ServeError::RemoteRefused(addr)) => assert_eq!(addr, everywhere),
        Err(e) => panic!("refused for another reason: {e}"),
        Ok(_) => panic!("served on every interface without being allowed to"),
    }
    let (_s, feed) = Feed::channel(SystemDescription::of_models("workshop", &[]));
    let allowed = MonitorOptions {
        allow_remote: true,
        ..MonitorOptions::default()
    };
    let monitor = serve(everywhere, feed, allowed).await.expect("allowed");
    let port = monitor.local_addr().port();
    let (head, _) = get(SocketAddr::from(([127, 0, 0, 1], port)), "/state").await;
    assert!(head.starts_with("HTTP/1.0 200"), "{head}");

    let (_s, feed) = Feed::channel(SystemDescription::of_models("workshop", &[]));
    let v6: SocketAddr = "[::1]:0".parse().expect("an address");
    match serve(v6, feed, MonitorOptions::default()).await {
        Ok(_) | Err(ServeError::Bind { .. }) => {} // loopback, if the machine has IPv6
        Err(e) => panic!("::1 is loopback: {e}"),
    }
}

#[tokio::test]
async fn an_address_in_use_is_an_error_not_a_panic() {
    let (_s, feed) = Feed::channel(SystemDescription::of_models("workshop", &[]));
    let first = serve(loopback(), feed, MonitorOptions::default())
        .await
        .expect("serves");
    let (_s, feed) = Feed::channel(SystemDescription::of_models("workshop", &[]));
    match serve(first.local_addr(), feed, MonitorOptions::default()).await {
        Err(ServeError::Bind { addr, .. }) => assert_eq!(addr, first.local_addr()),
        Err(e) => panic!("another error: {e}"),
        Ok(_) => panic!("two monitors on one port"),
    }
}

#[tokio::test]
async fn a_recorder_feed_sends_every_record_once_and_its_end_reaches_the_pages() {
    let (system, description) = workshop();
    let recorder = system.recorder().clone();
    let (feed, following) = Feed::from_recorder(description, recorder.clone());
    let monitor = serve(loopback(), feed, MonitorOptions::default())
        .await
        .expect("serves");
    let mut page = Events::open(monitor.local_addr()).await;
    page.next().await.expect("a first state");
    let working = system
        .ensure(is_true("arm", "working"))
        .await
        .expect("the arm works");
    working.release().await;
    system
        .make(is_true("gauge", "on"))
        .await
        .expect("the gauge goes on");
    let made = system.recorder().len();
    following.end();
    let last = page.until("the end of the feed", |s| !s.live).await;
    // Nothing lost, nothing twice: the monitor counted what the recorder holds.
    assert_eq!(last.records, made);
    assert_eq!(value_of(&last, "gauge", "on").as_deref(), Some("true"));
    assert!(
        last.timeline.iter().all(|r| r.end.is_some()),
        "{:?}",
        last.timeline
    );
    assert!(page.next().await.is_none());
}
