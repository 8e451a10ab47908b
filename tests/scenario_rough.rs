//! `rough`: a rough band between start and goal. `Nav` switches to rough before the
//! band and back after it; pos runs Listing 2 (3DMap fed by stereo, 3DPath) in between.

use roar_rover::mission::{MissionOptions, run_mission, scenario};

#[tokio::test(start_paused = true)]
async fn rough_crosses_the_band_with_3d_navigation_between_two_2d_legs() {
    let s = scenario("rough").expect("a scenario");
    let outcome = run_mission(&s, 1, &MissionOptions::default()).await;
    assert!(outcome.succeeded(), "{:?}", outcome.failure);
    assert_eq!(outcome.collisions, 0);
    assert_eq!(
        outcome.strategies(),
        [
            "2DPath_reach_goal via 2DMap<-stereo",
            "3DPath_reach_goal via 3DMap<-stereo",
            "2DPath_reach_goal via 2DMap<-stereo",
        ]
    );
    assert_eq!(outcome.legs, 3, "one leg per mode");
    // In the middle of the band (x from 7 to 23) the rover is in 3D mode.
    for sample in outcome
        .samples
        .iter()
        .filter(|p| (10.0..20.0).contains(&p.pose.x))
    {
        assert_eq!(sample.mode, "rough", "at {:?}", sample.pose);
        assert!(
            sample.strategy.starts_with("3DPath_reach_goal"),
            "{sample:?}"
        );
    }
    // Listing 1: the empty map first gets a panoramic view, then merges.
    assert_eq!(outcome.chosen("3DMap"), ["look_around", "merge_stereo"]);
    assert!(outcome.recoveries.is_empty(), "{:?}", outcome.recoveries);
    assert!(outcome.leaked.is_empty(), "{:?}", outcome.leaked);
}
