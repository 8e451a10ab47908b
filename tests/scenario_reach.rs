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

/// The CLI's live line: one report per simulated second, the distance to the goal
/// shrinking, the strategy named.
#[tokio::test(start_paused = true)]
async fn reach_reports_progress_every_simulated_second() {
    use std::sync::{Arc, Mutex};
    let s = scenario("reach").expect("a scenario");
    let seen = Arc::new(Mutex::new(Vec::new()));
    let sink = seen.clone();
    let options = MissionOptions {
        progress: Some(Arc::new(move |p| {
            sink.lock().expect("not poisoned").push(p.clone());
        })),
        ..MissionOptions::default()
    };
    let outcome = run_mission(&s, 1, &options).await;
    assert!(outcome.succeeded(), "{:?}", outcome.failure);
    let seen = seen.lock().expect("not poisoned").clone();
    assert_eq!(seen.len(), outcome.sim_time.floor() as usize);
    let (first, last) = (&seen[0], &seen[seen.len() - 1]);
    assert!((first.time - 1.0).abs() < 1e-6, "{first:?}");
    assert!(
        last.distance_to_goal < first.distance_to_goal - 20.0,
        "{last:?}"
    );
    assert_eq!(last.mode, "flat");
    assert_eq!(
        seen[seen.len() / 2].strategy,
        "2DPath_reach_goal via 2DMap<-stereo"
    );
}

/// A mission that runs out of time fails, says why, and leaves nothing behind.
#[tokio::test(start_paused = true)]
async fn a_mission_out_of_time_fails_with_its_reason_and_releases_everything() {
    let s = scenario("reach").expect("a scenario");
    let options = MissionOptions {
        time_limit: Some(5.0),
        ..MissionOptions::default()
    };
    let outcome = run_mission(&s, 1, &options).await;
    assert!(!outcome.reached && !outcome.succeeded());
    assert_eq!(
        outcome.failure.as_deref(),
        Some("time limit of 5 s reached")
    );
    assert!(outcome.sim_time < 6.0, "{}", outcome.sim_time);
    assert!(outcome.leaked.is_empty(), "{:?}", outcome.leaked);
}
