//! Bad input never panics: arbitrary (including non-finite) commands, settings, steps,
//! poses and goals go through the public API, and the rover stays a valid body in
//! the world.

use super::*;
use proptest::prelude::*;

/// Finite values most of the time, and the troublemakers.
fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -3.0..3.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => any::<f64>(),
    ]
}

#[derive(Clone, Debug)]
enum Action {
    Velocity(f64, f64),
    Arc(f64, f64, f64),
    Pan(f64),
    ForwardDown,
    Exposure(f64),
    Stop,
}

fn action() -> impl Strategy<Value = Action> {
    prop_oneof![
        (number(), number()).prop_map(|(v, w)| Action::Velocity(v, w)),
        (number(), number(), number()).prop_map(|(v, k, l)| Action::Arc(v, k, 10.0 * l)),
        number().prop_map(Action::Pan),
        Just(Action::ForwardDown),
        number().prop_map(Action::Exposure),
        Just(Action::Stop),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_commands_and_steps_keep_the_rover_valid(
        seed in 0u64..3,
        script in proptest::collection::vec((action(), number()), 1..40),
    ) {
        let mut sim = Simulator::preset(Preset::Reach, seed);
        let (mut map, mut dtm, mut trav) =
            (SegmentMap::new(), Dtm::for_world(sim.world()), TravMap::for_world(sim.world()));
        for (action, dt) in script {
            let _ = match action {
                Action::Velocity(v, w) => sim.command_velocity(VelocityCommand::new(v, w)).is_ok(),
                Action::Arc(speed, curvature, length) => {
                    sim.follow_arc(MotionArc { speed, curvature, length }).is_ok()
                }
                Action::Pan(pan) => sim.set_stereo_orientation(BenchOrientation::Towards { pan }).is_ok(),
                Action::ForwardDown => sim.set_stereo_orientation(BenchOrientation::ForwardDown).is_ok(),
                Action::Exposure(e) => sim.set_stereo_exposure(e).is_ok(),
                Action::Stop => {
                    sim.stop();
                    true
                }
            };
            let _ = sim.step(dt.abs());
            if let Ok(scan) = sim.laser_scan() {
                map.merge_scan(&scan);
            }
            if let Ok(patch) = sim.stereo_acquire() {
                map.merge_depth(&patch);
                dtm.merge(&patch);
                trav.merge(&patch);
            }
            let _ = sim.detect_target();
            let pose = sim.true_pose();
            prop_assert!(pose.x.is_finite() && pose.y.is_finite() && pose.heading.is_finite());
            prop_assert!(sim.world().contains(&pose.position()));
            let radius = sim.limits().radius;
            prop_assert!(sim.world().rocks.iter().all(|r| r.distance_to(&pose.position()) >= radius));
            prop_assert!(sim.stereo().exposure().is_finite());
        }
    }

    #[test]
    fn planners_answer_any_pose_and_goal(
        x in number(), y in number(), heading in number(), gx in number(), gy in number(),
    ) {
        let mut sim = Simulator::preset(Preset::Rough, 1);
        let (mut map, mut dtm, mut trav) =
            (SegmentMap::new(), Dtm::for_world(sim.world()), TravMap::for_world(sim.world()));
        map.merge_scan(&sim.laser_scan().expect("laser up"));
        let patch = sim.stereo_acquire().expect("normal light");
        dtm.merge(&patch);
        trav.merge(&patch);
        let pose = Pose { x: 10.0 * x, y: 10.0 * y, heading };
        let goal = Point2::new(10.0 * gx, 10.0 * gy);
        let cmd = Avoid::default().command(&map, &pose, &goal);
        prop_assert!(cmd.is_finite());
        if let Ok(arc) = ArcPlanner::default().select(&dtm, &pose, &goal) {
            prop_assert!(arc.speed.is_finite() && arc.curvature.is_finite() && arc.length.is_finite());
        }
        let decision = ModeSelector::default().select(&trav, &pose, &goal);
        prop_assert!(decision.rough_fraction.is_finite());
    }
}
