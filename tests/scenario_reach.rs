//! `reach`: coordinates on flat ground among rocks.

use roar_rover::mission::{MissionOptions, run_mission, scenario};

#[tokio::test(start_paused = true)]
async fn reach_gets_to_the_goal_on_flat_ground_with_2d_navigation() {
    let s = scenario("reach").expect("a scenario");
    let outcome = run_mission(&s, 1, &MissionOptions::default()).await;
    eprintln!(
        "reached {} t={} d={} legs={} fail={:?}",
        outcome.reached, outcome.sim_time, outcome.distance, outcome.legs, outcome.failure
    );
    eprintln!("strategies {:?}", outcome.strategies());
    eprintln!("recoveries {:?}", outcome.recoveries);
    eprintln!("leaked {:?}", outcome.leaked);
    eprintln!("records {}", outcome.records.len());
    std::fs::write("/tmp/rv/reach.jsonl", outcome.trace_json_lines()).ok();
    assert!(outcome.reached);
}
