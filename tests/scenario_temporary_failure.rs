//! `temporary-failure`, the paper's Figure 4: glare over-exposes the stereo bench. Its
//! streaming constraint is temporarily failed; the constraint 2DMap made after it is
//! paused meanwhile; stereo lowers its exposure and the constraint holds again. Nothing
//! above 2DMap changes strategy.

use roar_rover::mission::{MissionOptions, run_mission, scenario};
use roar_runtime::LifeState::*;

#[tokio::test(start_paused = true)]
async fn temporary_failure_pauses_what_follows_and_resumes_without_changing_strategy() {
    let s = scenario("temporary-failure").expect("a scenario");
    let outcome = run_mission(&s, 1, &MissionOptions::default()).await;
    assert!(outcome.succeeded(), "{:?}", outcome.failure);
    assert_eq!(
        outcome.strategies(),
        ["2DPath_reach_goal via 2DMap<-stereo"]
    );
    assert!(outcome.recoveries.iter().all(|r| r.agent == "stereo"));
    let stereo = outcome
        .recoveries
        .iter()
        .find(|r| r.agent == "stereo")
        .expect("stereo recovered");
    assert_eq!(
        (stereo.failed.as_str(), stereo.chosen.as_str()),
        ("capture", "adjust_exposure")
    );

    let streaming = outcome.states_of_goal("stereo::streaming == true");
    let temporarily = streaming
        .iter()
        .find(|s| s.contains(&TemporarilyFailed))
        .expect("a temporary failure");
    let k = temporarily
        .iter()
        .position(|s| *s == TemporarilyFailed)
        .expect("found");
    assert_eq!(temporarily[k + 1], HoldingAgain, "{temporarily:?}");
    let heading = outcome.states_of_goal("stereo::heading == orientation::forward");
    assert!(
        heading
            .iter()
            .any(|s| s.windows(2).any(|w| w == [Paused, Holding])),
        "{heading:?}"
    );
    assert!(outcome.leaked.is_empty(), "{:?}", outcome.leaked);
}
