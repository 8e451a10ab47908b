//! The record of a round trip between two agents is complete (docs/DESIGN.md, §7), however
//! the recorder stores it: the hot path records shared names and the term sent, and
//! the public records read back as if every field had been a `String` from the start.

mod support;

use roar_runtime::expr::build::*;
use roar_runtime::{
    AgentModel, ConstraintGraph, ConstraintId, ConstraintKind, Domain, Event, LifeState,
    RecipeContext, RecipeDecl, Recorder, System, TaskDecl, recipe,
};
use support::*;

/// `a` makes `b::x == a::y` twice; both already hold on `b`.
fn requester() -> AgentModel {
    AgentModel::new("a")
        .readable("done", false)
        .readable("y", 1)
        .task(TaskDecl::new("run").post(eq(var("a", "done"), val(true))))
        .recipe(
            RecipeDecl::new(
                "twice",
                recipe(|ctx: RecipeContext| async move {
                    for _ in 0..2 {
                        ctx.make(eq(var("b", "x"), var("a", "y"))).await?;
                    }
                    ctx.set("done", true).await
                }),
            )
            .implements("run"),
        )
}

async fn two_makes() -> System {
    let system = System::new(Domain::new());
    system.spawn(requester()).expect("valid model");
    system
        .spawn(AgentModel::new("b").controllable("x", 1))
        .expect("valid model");
    system
        .make(eq(var("a", "done"), val(true)))
        .await
        .expect("b::x is already 1");
    system
}

#[tokio::test(start_paused = true)]
async fn a_make_that_already_holds_is_sent_pending_and_succeeded_in_that_order() {
    let system = two_makes().await;
    let records = system.recorder().records();
    let mission = sent(&system, "a::done == true");
    // The sender's variable is snapshotted: the goal recorded is the term sent.
    let ids = system.recorder().sent_with_goal("b::x == 1");
    assert_eq!(ids.len(), 2, "{}", log(&system));
    for id in ids {
        let about: Vec<(&str, &Event)> = records
            .iter()
            .filter(|r| match &r.event {
                Event::ConstraintSent { id: i, .. } | Event::Transition { id: i, .. } => *i == id,
                _ => false,
            })
            .map(|r| (r.agent.as_str(), &r.event))
            .collect();
        let expected_sent = Event::ConstraintSent {
            id,
            kind: ConstraintKind::Make,
            to: "b".to_string(),
            goal: "b::x == 1".to_string(),
            recipe: Some("twice".to_string()),
            serving: Some(mission),
            avoid: Vec::new(),
        };
        let transition = |state| Event::Transition {
            id,
            state,
            failure: None,
        };
        assert_eq!(
            about,
            vec![
                ("a", &expected_sent),
                ("b", &transition(LifeState::Pending)),
                ("b", &transition(LifeState::Succeeded)),
            ],
            "{}",
            log(&system)
        );
    }
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn the_graph_and_the_json_lines_are_rebuilt_from_the_compact_log() {
    let system = two_makes().await;
    let records = system.recorder().records();
    let first = system.recorder().sent_with_goal("b::x == 1")[0];
    let sent_at = records
        .iter()
        .find(|r| matches!(r.event, Event::ConstraintSent { id, .. } if id == first))
        .map(|r| r.seq)
        .expect("recorded");
    // Just after it was sent, `a -> b` is in the graph, pending, with its goal.
    let graph = ConstraintGraph::at(&records, sent_at + 1);
    let edge = graph.edges.get(&first).expect("the make is alive");
    assert_eq!(
        (edge.from.as_str(), edge.to.as_str(), edge.goal.as_str()),
        ("a", "b", "b::x == 1")
    );
    assert_eq!(edge.state, LifeState::Pending);
    // Once it succeeded, it is gone.
    let done = seq_of(&system, first, LifeState::Succeeded);
    let later = ConstraintGraph::at(&records, done + 1);
    assert!(!later.edges.contains_key(&first));
    // A reader that follows the log one record at a time sees the same graphs.
    let mut followed = ConstraintGraph::default();
    for r in &records {
        followed.apply(r);
        assert_eq!(
            followed,
            ConstraintGraph::at(&records, r.seq + 1),
            "after #{}",
            r.seq
        );
    }
    assert_eq!(followed.edges.get(&first), None);
    // The JSON lines read back as the records, and reading twice gives the same text.
    let mut out = Vec::new();
    system
        .recorder()
        .write_json_lines(&mut out)
        .expect("in memory");
    let text = String::from_utf8(out).expect("JSON is UTF-8");
    assert_eq!(Recorder::read_json_lines(&text).expect("valid"), records);
    assert_eq!(system.recorder().records(), records);
    assert_eq!(
        records.iter().map(|r| r.seq).collect::<Vec<_>>(),
        (0..system.recorder().len()).collect::<Vec<_>>()
    );
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn events_recorded_through_the_public_api_read_back_unchanged() {
    let recorder = Recorder::new();
    let id = ConstraintId(7);
    let events = [
        Event::ConstraintSent {
            id,
            kind: ConstraintKind::Ensure,
            to: "b".into(),
            goal: "b::x == 2".into(),
            recipe: None,
            serving: None,
            avoid: vec!["stereo".into()],
        },
        Event::Transition {
            id,
            state: LifeState::Holding,
            failure: None,
        },
        Event::AgentDown { agent: "b".into() },
    ];
    for e in &events {
        recorder.record("mission", e.clone());
    }
    let back: Vec<Event> = recorder.records().into_iter().map(|r| r.event).collect();
    assert_eq!(back, events);
    assert_eq!(recorder.states_of(id), vec![LifeState::Holding]);
    assert_eq!(recorder.sent_with_goal("b::x == 2"), vec![id]);
}

#[tokio::test(start_paused = true)]
async fn a_reader_that_follows_the_log_reads_each_record_once() {
    let system = two_makes().await;
    let recorder = system.recorder();
    // More than one chunk of the log, after answered-at-once entries (three records).
    for i in 0..5000 {
        recorder.record(
            "mission",
            Event::AgentDown {
                agent: format!("x{i}"),
            },
        );
    }
    let all = recorder.records();
    assert!(all.len() > 5000);
    let mut followed = Vec::new();
    let mut next = 0;
    for step in [
        0,
        1,
        2,
        4095,
        4097,
        5002,
        5003,
        all.len() as u64,
        all.len() as u64 + 9,
    ] {
        let since = recorder.records_since(step.max(next));
        assert!(since.iter().all(|r| r.seq >= step.max(next)));
        if let Some(last) = since.last() {
            next = last.seq + 1;
        }
        followed.extend(since);
    }
    assert_eq!(followed, all);
    assert_eq!(recorder.records_since(3), all[3..]);
}
