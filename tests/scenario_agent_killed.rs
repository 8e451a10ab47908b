//! `agent-killed`: the stereo bench is blinded on rough ground, pos goes on with 2DMap
//! fed by laser2D (Figure 5), then laser2D's process dies (`System::stop`, as the
//! mission applies an `AgentKilled` fault). What depended on it fails with *agent
//! down*: 2DMap has no source left (stereo is in the error context), pos no strategy
//! left, and the mission fails at once with the whole failure tree, every constraint
//! released, instead of driving on blind or hanging until its time limit.

use roar_rover::mission::{MissionOptions, run_mission, scenario};
use roar_rover::sim::FaultKind;
use roar_runtime::record::Event;

#[tokio::test(start_paused = true)]
async fn a_killed_laser_fails_what_depends_on_it_with_agent_down_and_the_mission_stops_cleanly() {
    let s = scenario("agent-killed").expect("a scenario");
    let killed_at = s
        .faults
        .iter()
        .find(|f| matches!(&f.kind, FaultKind::AgentKilled { agent } if agent == "laser2D"))
        .expect("laser2D is killed")
        .at;
    let outcome = run_mission(&s, 1, &MissionOptions::default()).await;

    // Before the kill: Figure 5, pos on 2DMap fed by laser2D.
    let before = outcome.sample_at(killed_at - 1.0).expect("samples");
    assert_eq!(
        before.strategy,
        "2DPath_reach_goal_without_stereo via 2DMap<-laser2D"
    );

    // The kill: the agents that served laser2D's constraints see it go down.
    let down: Vec<_> = outcome
        .records
        .iter()
        .filter(|r| matches!(&r.event, Event::AgentDown { agent } if agent == "laser2D"))
        .map(|r| r.agent.as_str())
        .collect();
    assert!(down.contains(&"2DMap"), "{down:?}");

    // The mission fails right away, with the cause at the root of its tree.
    assert!(!outcome.reached);
    assert!(!outcome.succeeded());
    assert!(
        outcome.sim_time < killed_at + 2.0,
        "failed at once, not at the time limit: {}",
        outcome.sim_time
    );
    let tree = outcome.failure.as_deref().expect("a failure tree");
    for part in [
        "agent `laser2D` is down",
        "segments_from_stereo: constrains failing agent stereo",
        "error stereo::Overexposed",
        "no recipe left for task reach_goal",
    ] {
        assert!(tree.contains(part), "{part:?} missing from:\n{tree}");
    }
    // Nothing left behind: every constraint released, the killed agent's included.
    assert!(outcome.leaked.is_empty(), "{:?}", outcome.leaked);
}

#[test]
fn the_mission_fails_the_same_clean_way_on_seeds_1_to_4() {
    let s = scenario("agent-killed").expect("a scenario");
    for seed in 1..=4 {
        let outcome =
            roar_rover::mission::run_mission_blocking(&s, seed, &MissionOptions::default())
                .expect("a runtime");
        let tree = outcome.failure.clone().unwrap_or_default();
        assert!(
            tree.contains("agent `laser2D` is down") && outcome.leaked.is_empty(),
            "seed {seed}: {tree} {:?}",
            outcome.leaked
        );
        assert!(outcome.sim_time < 45.0, "seed {seed}: {}", outcome.sim_time);
    }
}
