//! `target-conflict`, the paper's Figure 6: the operator asks for the target to be
//! tracked while 3DMap holds the stereo bench forward. targetPos's constraint on the
//! bench conflicts; 3DMap has no other way, pos has (2DMap), so pos switches and both
//! activities run: pos on 2DMap, targetPos with the bench on the target.

use roar_rover::mission::{MissionOptions, run_mission, scenario};
use roar_runtime::LifeState::*;
use roar_runtime::record::{ConstraintGraph, Event};

#[tokio::test(start_paused = true)]
async fn target_conflict_moves_pos_to_2dmap_and_gives_targetpos_the_bench() {
    let s = scenario("target-conflict").expect("a scenario");
    let asked_at = s.track_target_at.expect("a tracking request");
    let outcome = run_mission(&s, 1, &MissionOptions::default()).await;
    assert!(outcome.succeeded(), "{:?}", outcome.failure);
    assert_eq!(outcome.target_tracked, Some(true));

    let before = outcome.sample_at(asked_at - 1.0).expect("samples");
    assert_eq!(before.strategy, "3DPath_reach_goal via 3DMap<-stereo");
    let after = outcome.sample_at(asked_at + 3.0).expect("samples");
    assert_eq!(
        after.strategy,
        "2DPath_reach_goal_any_ground via 2DMap<-laser2D"
    );

    // 3DMap is asked first and cannot; pos can.
    let answers: Vec<(String, Option<String>)> = outcome
        .negotiations
        .iter()
        .map(|n| (n.asked.clone(), n.switched_to.clone()))
        .collect();
    assert_eq!(
        answers[..2],
        [
            ("3DMap".to_string(), None),
            (
                "pos".to_string(),
                Some("2DPath_reach_goal_any_ground".to_string())
            )
        ]
    );
    // Rejected once (the conflict), then held once pos let the bench go.
    let on_target = outcome.states_of_goal("stereo::heading == orientation::target");
    assert_eq!(on_target[0][..4], [Pending, Failed, Pending, Holding]);

    // Figure 6(d), a few seconds later: both activities run.
    let upto = outcome
        .records
        .iter()
        .find(|r| r.at_us >= ((asked_at + 5.0) * 1e6) as u64)
        .map(|r| r.seq)
        .expect("the mission went on");
    let arrows = ConstraintGraph::at(&outcome.records, upto).arrows();
    for edge in [
        ("mission", "pos"),
        ("mission", "targetPos"),
        ("targetPos", "stereo"),
        ("pos", "2DMap"),
        ("2DMap", "laser2D"),
    ] {
        assert!(
            arrows.contains(&(edge.0.to_string(), edge.1.to_string())),
            "{edge:?} missing from {arrows:?}"
        );
    }
    assert!(!arrows.contains(&("3DMap".to_string(), "stereo".to_string())));
    let tracked = outcome.records.iter().any(
        |r| matches!(&r.event, Event::VariableSet { var, .. } if var == "targetPos::estimate"),
    );
    assert!(tracked, "targetPos saw the target");
    assert!(outcome.leaked.is_empty(), "{:?}", outcome.leaked);
}
