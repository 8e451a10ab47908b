//! `stereo-failure`, the paper's Figure 5: the stereo bench is blinded while pos runs
//! the 3D strategy. The failure goes up to pos, which takes 2DMap and 2DPath; thanks to
//! the error context, 2DMap takes laser2D and not stereo.

use roar_rover::mission::{MissionOptions, run_mission, scenario};
use roar_runtime::record::Event;

#[tokio::test(start_paused = true)]
async fn stereo_failure_moves_pos_from_3dmap_on_stereo_to_2dmap_on_laser2d() {
    let s = scenario("stereo-failure").expect("a scenario");
    let fault_at = s.faults[0].at;
    let outcome = run_mission(&s, 1, &MissionOptions::default()).await;
    assert!(outcome.succeeded(), "{:?}", outcome.failure);

    let before = outcome.sample_at(fault_at - 1.0).expect("samples");
    assert_eq!(before.strategy, "3DPath_reach_goal via 3DMap<-stereo");
    let after = outcome.sample_at(fault_at + 3.0).expect("samples");
    assert_eq!(
        after.strategy,
        "2DPath_reach_goal_without_stereo via 2DMap<-laser2D"
    );
    assert_eq!(outcome.faults.len(), 1);
    assert!((outcome.faults[0].time - fault_at).abs() < 0.2);

    // pos's recovery, caused by stereo's over-exposure.
    let recovery = outcome
        .recoveries
        .iter()
        .find(|r| r.agent == "pos")
        .expect("pos recovered");
    assert_eq!(recovery.failed, "3DPath_reach_goal");
    assert_eq!(recovery.chosen, "2DPath_reach_goal_without_stereo");
    assert!(
        recovery.cause.contains("stereo::Overexposed"),
        "{}",
        recovery.cause
    );

    // The constraint to 2DMap carries stereo in its error context, and 2DMap says why
    // it did not take stereo.
    let avoid = outcome.records.iter().find_map(|r| match &r.event {
        Event::ConstraintSent { to, avoid, .. }
            if to == "2DMap" && r.at_us > 1_000_000 * fault_at as u64 =>
        {
            Some(avoid.clone())
        }
        _ => None,
    });
    assert_eq!(avoid, Some(vec!["stereo".to_string()]));
    let why_not_stereo = outcome.records.iter().find_map(|r| match &r.event {
        Event::RecipeChosen {
            recipe, rejected, ..
        } if r.agent == "2DMap" && recipe == "segments_from_laser" => Some(rejected.clone()),
        _ => None,
    });
    assert_eq!(
        why_not_stereo,
        Some(vec![(
            "segments_from_stereo".to_string(),
            "constrains failing agent stereo".to_string()
        )])
    );
    assert!(outcome.leaked.is_empty(), "{:?}", outcome.leaked);
}
