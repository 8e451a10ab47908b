//! `tour`: flat ground, then a rough band where the operator asks for a moving target
//! while pos drives on 3DMap (the paper's Figure 6: pos gives the stereo bench up and
//! goes on 2DMap fed by laser2D), and a blinding glare then hits the bench: the target
//! is lost, so pos takes its 3D strategy back, which the glare fails; pos recovers on
//! 2DMap fed by laser2D because stereo is in the error context (Figure 5), and the
//! operator asks for the target again once the bench streams.

use roar_rover::mission::{MissionOptions, MissionOutcome, run_mission, scenario};
use roar_runtime::LifeState::*;
use roar_runtime::record::ConstraintGraph;

/// The constraint graph's arrows `from -> to` at `time`, simulated seconds.
fn arrows_at(outcome: &MissionOutcome, time: f64) -> Vec<(String, String)> {
    let upto = outcome
        .records
        .iter()
        .find(|r| r.at_us >= (time * 1e6) as u64)
        .map(|r| r.seq)
        .expect("the mission went on");
    ConstraintGraph::at(&outcome.records, upto).arrows()
}

fn has(arrows: &[(String, String)], from: &str, to: &str) -> bool {
    arrows.contains(&(from.to_string(), to.to_string()))
}

#[tokio::test(start_paused = true)]
async fn tour_negotiates_the_bench_for_the_target_and_recovers_from_the_glare() {
    let s = scenario("tour").expect("a scenario");
    let asked_at = s.track_target_at.expect("a tracking request");
    let glare_at = s.faults.first().expect("a glare").at;
    assert!(asked_at < glare_at, "the negotiation comes first");
    let outcome = run_mission(&s, 1, &MissionOptions::default()).await;
    assert!(outcome.succeeded(), "{:?}", outcome.failure);
    assert!(outcome.reached);
    assert_eq!(outcome.target_tracked, Some(true));
    assert!(outcome.leaked.is_empty(), "{:?}", outcome.leaked);

    // Flat ground, the rough band on 3DMap, 2DMap on laser for the target, 3DMap again
    // once the target is lost, and 2DMap on laser again when the glare fails it.
    assert_eq!(
        outcome.strategies(),
        [
            "2DPath_reach_goal via 2DMap<-stereo",
            "3DPath_reach_goal via 3DMap<-stereo",
            "2DPath_reach_goal_any_ground via 2DMap<-laser2D",
            "3DPath_reach_goal via 3DMap<-stereo",
            "2DPath_reach_goal_without_stereo via 2DMap<-laser2D",
        ]
    );
    let before = outcome.sample_at(asked_at - 0.5).expect("samples");
    assert_eq!(before.strategy, "3DPath_reach_goal via 3DMap<-stereo");
    let after = outcome.sample_at(asked_at + 2.0).expect("samples");
    assert_eq!(
        after.strategy,
        "2DPath_reach_goal_any_ground via 2DMap<-laser2D"
    );

    // Figure 6: 3DMap cannot do without the bench, pos can, and targetPos gets it.
    let won: Vec<_> = outcome
        .negotiations
        .iter()
        .filter(|n| n.asked == "pos")
        .collect();
    assert_eq!(won.len(), 1, "{:?}", outcome.negotiations);
    assert_eq!(
        won[0].switched_to.as_deref(),
        Some("2DPath_reach_goal_any_ground")
    );
    assert!((won[0].time - asked_at).abs() < 0.5, "{:?}", won[0]);
    assert!(
        outcome
            .negotiations
            .iter()
            .any(|n| n.asked == "3DMap" && n.switched_to.is_none())
    );
    let on_target = outcome.states_of_goal("stereo::heading == orientation::target");
    assert_eq!(on_target[0][..4], [Pending, Failed, Pending, Holding]);
    let arrows = arrows_at(&outcome, asked_at + 2.0);
    for (from, to) in [
        ("mission", "pos"),
        ("mission", "targetPos"),
        ("targetPos", "stereo"),
        ("pos", "2DMap"),
        ("2DMap", "laser2D"),
    ] {
        assert!(has(&arrows, from, to), "{from} -> {to} missing: {arrows:?}");
    }
    assert!(!has(&arrows, "3DMap", "stereo"), "{arrows:?}");

    // The glare: it starts and ends, and what used the bench recovers from it.
    assert_eq!(outcome.faults.len(), 2, "the glare starts and ends");
    let from_glare: Vec<_> = outcome
        .recoveries
        .iter()
        .filter(|r| r.time >= glare_at && r.cause.contains("stereo::Overexposed"))
        .collect();
    assert!(
        from_glare
            .iter()
            .any(|r| r.agent == "travmap" && r.chosen == "without_stereo"),
        "{from_glare:?}"
    );
    assert!(
        from_glare
            .iter()
            .any(|r| r.agent == "stereo" && r.chosen == "adjust_exposure"),
        "{from_glare:?}"
    );
    // The bench is free again once the target is lost: pos takes its 3D strategy
    // back, and the glare fails it (a leg ended, and a recovery on pos).
    let back: Vec<_> = outcome
        .samples
        .iter()
        .filter(|p| p.time > glare_at && p.time < glare_at + 2.0)
        .map(|p| p.strategy.as_str())
        .collect();
    assert!(
        back.contains(&"3DPath_reach_goal via 3DMap<-stereo"),
        "{back:?}"
    );
    assert_eq!(
        outcome.legs, 3,
        "the leg that gave the bench back ended short"
    );
    assert!(
        from_glare.iter().any(|r| r.agent == "pos"
            && r.failed == "3DPath_reach_goal"
            && r.chosen == "2DPath_reach_goal_without_stereo"),
        "{from_glare:?}"
    );
    // Figure 5: 2DMap takes laser2D, not stereo, which is in the error context; pos
    // drives on it through the glare and to the goal.
    let in_glare = outcome.sample_at(glare_at + 5.0).expect("samples");
    assert_eq!(
        in_glare.strategy,
        "2DPath_reach_goal_without_stereo via 2DMap<-laser2D"
    );
    let fig5 = arrows_at(&outcome, glare_at + 5.0);
    assert!(
        has(&fig5, "pos", "2DMap") && has(&fig5, "2DMap", "laser2D"),
        "{fig5:?}"
    );
    assert!(
        !has(&fig5, "2DMap", "stereo") && !has(&fig5, "pos", "3DMap"),
        "{fig5:?}"
    );
    // The operator's last request for the target holds to the end, on the bench.
    let last = on_target.last().expect("tracking requests");
    assert!(on_target.len() > 1, "asked again after the glare");
    assert_eq!(last.last(), Some(&Released), "{last:?}");
    assert!(last.contains(&Holding), "{last:?}");
}
