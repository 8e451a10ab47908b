//! `reach`: coordinates on flat ground among rocks, by 2D navigation on stereo depth.

use roar_rover::mission::{MissionOptions, run_mission, scenario};

#[tokio::test(start_paused = true)]
async fn reach_gets_to_the_goal_by_2d_navigation_without_collision_or_leak() {
    let s = scenario("reach").expect("a scenario");
    let outcome = run_mission(&s, 1, &MissionOptions::default()).await;
    assert!(outcome.succeeded(), "{:?}", outcome.failure);
    assert!(
        outcome.distance_to_goal < 1.5,
        "{}",
        outcome.distance_to_goal
    );
    assert_eq!(outcome.collisions, 0);
    assert_eq!(
        outcome.strategies(),
        ["2DPath_reach_goal via 2DMap<-stereo"],
        "flat ground all the way"
    );
    assert!(
        outcome.chosen("3DMap").is_empty(),
        "no terrain model on flat ground"
    );
    assert!(outcome.recoveries.is_empty() && outcome.negotiations.is_empty());
    assert!(outcome.leaked.is_empty(), "{:?}", outcome.leaked);
    // It went round the rock that sits on the straight line.
    let offset = outcome
        .samples
        .iter()
        .map(|p| (p.pose.y - 10.0).abs())
        .fold(0.0, f64::max);
    assert!(offset > 1.0, "never left the straight line: {offset}");
}
