//! `tour`: flat ground, a rough band where a blinding glare hits the stereo bench, and
//! a moving target to track on the way to the goal, in one mission.

use roar_rover::mission::{MissionOptions, run_mission, scenario};

#[tokio::test(start_paused = true)]
async fn tour_recovers_from_the_glare_and_tracks_the_target_on_the_way() {
    let s = scenario("tour").expect("a scenario");
    let outcome = run_mission(&s, 1, &MissionOptions::default()).await;
    assert!(outcome.succeeded(), "{:?}", outcome.failure);
    assert_eq!(outcome.target_tracked, Some(true));
    assert_eq!(
        outcome.strategies(),
        [
            "2DPath_reach_goal via 2DMap<-stereo",
            "3DPath_reach_goal via 3DMap<-stereo",
            "2DPath_reach_goal_without_stereo via 2DMap<-laser2D",
        ]
    );
    assert_eq!(outcome.faults.len(), 2, "the glare starts and ends");
    assert!(outcome.recoveries.iter().any(|r| r.agent == "pos"));
    assert!(outcome.leaked.is_empty(), "{:?}", outcome.leaked);
}
