//! `rough` with a 3D leg bounded tighter than it drives: pos's `localise_in(...) within
//! legTimeout` (specs/pos.roar) times out on the virtual clock, and the recovery chosen
//! on `failure == roar::timeout` takes the rover to the goal in 2D navigation.

use roar_rover::agents::with_functional_layer;
use roar_rover::mission::{MissionOptions, new_rover, operate, scenario};
use roar_runtime::Value;

#[tokio::test(start_paused = true)]
async fn a_3d_leg_out_of_time_is_recovered_by_2d_navigation() {
    let s = scenario("rough").expect("a scenario");
    let rover = new_rover(&s, 1).expect("a rover");
    let mut agents = with_functional_layer(&rover);
    let pos = agents
        .models
        .iter_mut()
        .find(|m| &*m.name == "pos")
        .expect("pos");
    let bound = pos
        .variables
        .iter_mut()
        .find(|v| &*v.name == "legTimeout")
        .expect("pos bounds its 3D legs");
    bound.initial = Value::Double(5.0);
    let system = agents.spawn().expect("the rover's agents");
    let outcome = operate(&s, 1, &MissionOptions::default(), &rover, &system).await;
    assert!(outcome.succeeded(), "{:?}", outcome.failure);
    let timed_out: Vec<_> = outcome
        .recoveries
        .iter()
        .filter(|r| r.agent == "pos" && r.chosen == "2DPath_reach_goal_after_timeout")
        .collect();
    assert_eq!(timed_out.len(), 1, "{:?}", outcome.recoveries);
    assert_eq!(timed_out[0].failed, "3DPath_reach_goal");
    assert!(timed_out[0].cause.contains("timeout"), "{:?}", timed_out[0]);
    assert!(
        outcome
            .strategies()
            .iter()
            .any(|s| s.starts_with("2DPath_reach_goal_after_timeout")),
        "{:?}",
        outcome.strategies()
    );
    assert!(outcome.leaked.is_empty(), "{:?}", outcome.leaked);
}
