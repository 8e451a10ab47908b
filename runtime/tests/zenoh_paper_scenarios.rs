//! The paper's scenarios with their agents split between two systems, each with its
//! own Zenoh session: Figure 4 (an ensure's temporary failure pauses, then resumes,
//! what came after it, across processes), Figure 5 (the error context crosses the
//! wire and steers 2DMap to laser2D) and Figure 6 (a negotiation whose asker,
//! `targetPos`, runs in the other process, and whose mission is the other one's).
//!
//! The agents are those of `paper_scenarios.rs`, from `support`, on a longer step (real
//! time here: Zenoh needs a multi-threaded runtime, so the clock cannot be paused).
//! Each system records what its own agents did: a constraint's sender is in one log,
//! its states in the other.

#![cfg(feature = "zenoh")]

mod support;
#[path = "support/zenoh.rs"]
mod zenoh_support;

use std::time::Duration;

use roar_runtime::record::Event;
use roar_runtime::{ConstraintKind, LifeState, Update, Value, VarRef};
use support::*;
use zenoh_support::*;

/// The period of the agents' loops: longer than in one process, since the messages
/// cross a real network stack on the real clock.
const STEP: Duration = Duration::from_millis(20);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn figure_4_across_systems_a_temporary_failure_pauses_then_resumes_later_constraints() {
    let (here, there) = split(figure4_agents(STEP), &["nav", "follow"]);
    let (a, b) = pair("figure-4", here, there).await;
    let mut mission = a
        .system
        .constrain(ConstraintKind::Make, is_true("nav", "done"))
        .expect("sent");
    eventually("follow steps", async || {
        matches!(a.system.value(&VarRef::new("follow", "steps")).await, Some(Value::Int(s)) if s >= 2)
    })
    .await;
    within("glitch", a.system.make(is_true("map", "glitch")))
        .await
        .expect("glitch is controllable");
    assert_eq!(
        within("nav done", mission.next_update()).await,
        Some(Update::Succeeded),
        "{}\n---\n{}",
        log(&a.system),
        log(&b.system)
    );
    let (c1, c2, c3) = (
        sent(&a.system, "map::ready == true"),
        sent(&a.system, "follow::following == true"),
        sent(&a.system, "camera::on == true"),
    );
    use LifeState::*;
    eventually("released", async || {
        b.system.recorder().states_of(c3).last() == Some(&Released)
            && b.system.recorder().states_of(c1).last() == Some(&Released)
    })
    .await;
    assert_eq!(
        b.system.recorder().states_of(c1),
        vec![Pending, Holding, TemporarilyFailed, HoldingAgain, Released]
    );
    assert_eq!(
        a.system.recorder().states_of(c2),
        vec![Pending, Holding, Paused, Holding, Released]
    );
    // Recursively, and in the other process: the constraint `follow` made is paused.
    assert_eq!(
        b.system.recorder().states_of(c3),
        vec![Pending, Holding, Paused, Holding, Released]
    );
    // While paused, `follow` made no progress.
    let (paused, resumed) = (
        seq_of(&a.system, c2, Paused),
        a.system
            .recorder()
            .records()
            .iter()
            .filter(
                |r| matches!(&r.event, Event::Transition { id, state: Holding, .. } if *id == c2),
            )
            .map(|r| r.seq)
            .max()
            .expect("resumed"),
    );
    let steps_while_paused = a
        .system
        .recorder()
        .records()
        .iter()
        .filter(|r| r.seq > paused && r.seq < resumed)
        .filter(|r| matches!(&r.event, Event::VariableSet { var, .. } if var == "follow::steps"))
        .count();
    assert_eq!(steps_while_paused, 0, "{}", log(&a.system));
    assert_no_leak(&a.system).await;
    assert_no_leak(&b.system).await;
}

// ----- Figure 5 ------------------------------------------------------------------

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn figure_5_across_systems_the_error_context_makes_2dmap_take_laser2d() {
    let (here, there) = split(figure5_agents(STEP), &["pos", "3DMap", "2DMap"]);
    let (a, b) = pair("figure-5", here, there).await;

    within("arrive", a.system.make(is_true("pos", "arrived")))
        .await
        .expect("pos arrives through 2DMap and laser2D");

    assert_eq!(
        chosen(&a.system),
        pairs(&[
            ("pos", "reach_3d"),
            ("3DMap", "from_stereo"),
            ("pos", "reach_2d"),
            ("2DMap", "from_laser"),
        ]),
        "{}",
        log(&a.system)
    );
    assert_eq!(
        chosen(&b.system),
        pairs(&[("stereo", "capture"), ("laser2D", "sweep")])
    );
    let why_not_stereo = a
        .system
        .recorder()
        .records()
        .into_iter()
        .find_map(|r| match r.event {
            Event::RecipeChosen {
                recipe, rejected, ..
            } if r.agent == "2DMap" && recipe == "from_laser" => Some(rejected),
            _ => None,
        });
    assert_eq!(
        why_not_stereo,
        Some(vec![(
            "from_stereo".to_string(),
            "constrains failing agent stereo".to_string()
        )]),
        "the failure that crossed the wire is in 2DMap's context"
    );
    use LifeState::*;
    assert_eq!(
        b.system
            .recorder()
            .states_of(sent(&a.system, "stereo::streaming == true")),
        vec![Pending, Holding, TemporarilyFailed, Failed]
    );
    eventually("laser2D released", async || {
        b.system
            .recorder()
            .states_of(sent(&a.system, "laser2D::scanning == true"))
            == vec![Pending, Holding, Released]
    })
    .await;
    assert_eq!(
        within("read", b.system.value(&VarRef::new("3DMap", "fresh"))).await,
        Some(Value::Bool(false)),
        "end blocks ran (read from the other process)"
    );
    assert_no_leak(&a.system).await;
    assert_no_leak(&b.system).await;
}

// ----- Figure 6 ------------------------------------------------------------------

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn figure_6_across_systems_pos_switches_to_2dmap_for_a_target_pos_in_the_other_process() {
    let (here, there) = split(figure6_agents(true), &["pos", "3DMap", "2DMap", "laser2D"]);
    let (a, b) = pair("figure-6", here, there).await;
    let navigating = within("navigate", a.system.ensure(is_true("pos", "moving")))
        .await
        .expect("pos moves via 3DMap");
    // The other process's mission asks for tracking; targetPos negotiates with 3DMap
    // and pos, which run here.
    let tracking = within("track", b.system.ensure(is_true("targetPos", "tracking")))
        .await
        .expect("negotiated");
    let answers: Vec<(String, Option<String>)> = a
        .system
        .recorder()
        .records()
        .iter()
        .filter_map(|r| match &r.event {
            Event::NegotiationAnswered {
                asked, switched_to, ..
            } => Some((asked.clone(), switched_to.clone())),
            _ => None,
        })
        .collect();
    assert_eq!(
        answers,
        vec![
            ("3DMap".to_string(), None),
            ("pos".to_string(), Some("via_2DMap".to_string()))
        ],
        "{}",
        log(&a.system)
    );
    let asked: Vec<String> = b
        .system
        .recorder()
        .records()
        .iter()
        .filter_map(|r| match &r.event {
            Event::NegotiationAsked { asked, .. } if r.agent == "targetPos" => Some(asked.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(asked, vec!["3DMap".to_string(), "pos".to_string()]);
    use LifeState::*;
    let on_target = sent(&b.system, "stereo::orientation == orientation::target");
    assert_eq!(
        b.system.recorder().states_of(on_target),
        vec![Pending, Failed, Pending, Holding]
    );
    // Figure 6(d), seen from either process: both activities run.
    for system in [&a.system, &b.system] {
        let mut arrows: Vec<(String, String)> = within("live", system.live_constraints())
            .await
            .into_iter()
            .map(|c| (c.from, c.to))
            .collect();
        arrows.sort();
        assert_eq!(
            arrows,
            pairs(&[
                ("2DMap", "laser2D"),
                ("mission", "pos"),
                ("mission", "targetPos"),
                ("pos", "2DMap"),
                ("targetPos", "stereo"),
            ])
        );
    }
    assert_eq!(
        within(
            "read",
            a.system.value(&VarRef::new("stereo", "orientation"))
        )
        .await,
        Some(Value::enumeration("orientation", "target"))
    );
    within("release", navigating.release()).await;
    within("release", tracking.release()).await;
    assert_no_leak(&a.system).await;
    assert_no_leak(&b.system).await;
}
