//! `path-not-found`, the paper's Listing 3: 3DPath finds no path for a while. pos's
//! recipe for `failure == 3DPath::Path_not_found` clears the map, has a panoramic view
//! taken (Listing 1's `clear` then `panoramicView`) and runs the regular method again.

use roar_rover::mission::{MissionOptions, run_mission, scenario};
use roar_runtime::LifeState::*;
use roar_runtime::record::Event;

#[tokio::test(start_paused = true)]
async fn path_not_found_runs_listing_3_then_3d_navigation_again() {
    let s = scenario("path-not-found").expect("a scenario");
    let fault_at = s.faults[0].at;
    let outcome = run_mission(&s, 1, &MissionOptions::default()).await;
    assert!(outcome.succeeded(), "{:?}", outcome.failure);

    let recovery = outcome
        .recoveries
        .iter()
        .find(|r| r.agent == "pos")
        .expect("pos recovered");
    assert_eq!(recovery.failed, "3DPath_reach_goal");
    assert_eq!(recovery.chosen, "3DPath_reach_goal_planning_failed");
    assert!(
        recovery.cause.contains("3DPath::Path_not_found"),
        "{}",
        recovery.cause
    );
    assert!(recovery.time > fault_at);
    let why = outcome.records.iter().find_map(|r| match &r.event {
        Event::RecipeChosen {
            recipe, rejected, ..
        } if recipe == "3DPath_reach_goal_planning_failed" => Some(rejected.clone()),
        _ => None,
    });
    assert!(why.expect("chosen").contains(&(
        "3DPath_reach_goal".to_string(),
        "Pre `failure == none` does not hold".to_string()
    )));
    // The map was cleared, then a panoramic view taken, then merging resumed.
    let map = outcome.chosen("3DMap");
    let cleared = map.iter().position(|r| r == "reset_map").expect("cleared");
    assert_eq!(
        map[cleared..cleared + 3],
        ["reset_map", "look_around", "merge_stereo"]
    );
    assert_eq!(
        outcome.states_of_goal("3DMap::isEmpty == true"),
        [vec![Pending, Succeeded]]
    );
    assert_eq!(
        outcome.states_of_goal("3DMap::isEmpty == false"),
        [vec![Pending, Succeeded]]
    );
    // And 3D navigation went on through the recovery recipe.
    let later = outcome.sample_at(fault_at + 5.0).expect("samples");
    assert_eq!(
        later.strategy,
        "3DPath_reach_goal_planning_failed via 3DMap<-stereo"
    );
    assert!(outcome.leaked.is_empty(), "{:?}", outcome.leaked);
}
