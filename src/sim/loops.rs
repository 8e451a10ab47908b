//! The paper's sensori-motor loops closed by hand over the simulator (no agents): the
//! 2D loop (laser, `Segs`, `Avoid`, `Control`), the 3D loop (stereo, `DTM`, `3DPath`,
//! `Control`), both under `Nav`'s mode selection, and the faults and target
//! behaviour the supervision layer will rely on.

use super::*;

/// 10 Hz, as the agents will run.
const DT: f64 = 0.1;

/// What a closed-loop run did.
#[derive(Debug, Default)]
struct Run {
    trajectory: Vec<Pose>,
    events: Vec<SimEvent>,
    modes: Vec<Zone>,
    path_failures: usize,
}

impl Run {
    fn record(&mut self, report: StepReport) {
        self.trajectory.push(report.pose);
        self.events.extend(report.events);
    }

    fn collisions(&self) -> Vec<&SimEvent> {
        self.events
            .iter()
            .filter(|e| matches!(e, SimEvent::Collision { .. }))
            .collect()
    }

    fn reached(&self) -> bool {
        self.events
            .iter()
            .any(|e| matches!(e, SimEvent::GoalReached { .. }))
    }
}

/// One tick of the 2D loop.
fn tick_2d(sim: &mut Simulator, map: &mut SegmentMap, avoid: &Avoid) {
    let pose = sim.localise();
    if let Ok(scan) = sim.laser_scan() {
        map.merge_scan(&scan);
    }
    let goal = sim.world().goal;
    sim.command_velocity(avoid.command(map, &pose, &goal))
        .expect("Avoid gives finite commands");
}

/// One tick of the 3D loop; false when `3DPath` found nothing.
fn tick_3d(sim: &mut Simulator, dtm: &mut Dtm, planner: &ArcPlanner) -> bool {
    let pose = sim.localise();
    if let Ok(patch) = sim.stereo_acquire() {
        dtm.merge(&patch);
    }
    let goal = sim.world().goal;
    match sim.select_arc(planner, dtm, &pose, &goal) {
        Ok(arc) => {
            sim.follow_arc(arc).expect("3DPath gives valid arcs");
            true
        }
        Err(PathError::NotFound) => {
            sim.stop();
            false
        }
    }
}

fn run_2d(sim: &mut Simulator, max_time: f64) -> Run {
    let (mut map, avoid, mut run) = (SegmentMap::new(), Avoid::default(), Run::default());
    while sim.time() < max_time && !run.reached() {
        tick_2d(sim, &mut map, &avoid);
        run.record(sim.step(DT).expect("valid step"));
    }
    run
}

fn run_3d(sim: &mut Simulator, max_time: f64) -> Run {
    let (mut dtm, planner, mut run) = (
        Dtm::for_world(sim.world()),
        ArcPlanner::default(),
        Run::default(),
    );
    while sim.time() < max_time && !run.reached() {
        if !tick_3d(sim, &mut dtm, &planner) {
            run.path_failures += 1;
        }
        run.record(sim.step(DT).expect("valid step"));
    }
    run
}

/// The whole functional layer: `Nav` picks the mode from the traversability map and
/// the matching loop drives.
fn run_with_mode_selection(sim: &mut Simulator, max_time: f64) -> Run {
    let mut run = Run::default();
    let (mut map, avoid) = (SegmentMap::new(), Avoid::default());
    let (mut dtm, planner) = (Dtm::for_world(sim.world()), ArcPlanner::default());
    let (mut trav, mut nav) = (TravMap::for_world(sim.world()), ModeSelector::default());
    let goal = sim.world().goal;
    while sim.time() < max_time && !run.reached() {
        let pose = sim.localise();
        if let Ok(patch) = sim.stereo_acquire() {
            trav.merge(&patch);
        }
        let mode = nav.select(&trav, &pose, &goal).zone;
        run.modes.push(mode);
        match mode {
            Zone::Flat => tick_2d(sim, &mut map, &avoid),
            Zone::Rough => {
                if !tick_3d(sim, &mut dtm, &planner) {
                    run.path_failures += 1;
                }
            }
        }
        run.record(sim.step(DT).expect("valid step"));
    }
    run
}

#[test]
fn the_2d_loop_reaches_the_goal_on_flat_ground_without_collision() {
    for seed in [1, 2, 3] {
        let mut sim = Simulator::preset(Preset::Reach, seed);
        let run = run_2d(&mut sim, 120.0);
        assert!(
            run.reached(),
            "seed {seed}: stopped {:.1} m from the goal",
            sim.distance_to_goal()
        );
        assert!(
            run.collisions().is_empty(),
            "seed {seed}: {:?}",
            run.collisions()
        );
        // It had to go round rock 0, which sits on the straight line.
        let max_offset = run
            .trajectory
            .iter()
            .map(|p| (p.y - 10.0).abs())
            .fold(0.0, f64::max);
        assert!(
            max_offset > 1.0,
            "seed {seed}: never left the straight line"
        );
    }
}

#[test]
fn the_2d_loop_also_runs_on_a_segment_map_built_from_stereo_depth() {
    let mut sim = Simulator::preset(Preset::Reach, 4);
    let (mut map, avoid, mut run) = (SegmentMap::new(), Avoid::default(), Run::default());
    let goal = sim.world().goal;
    while sim.time() < 120.0 && !run.reached() {
        let pose = sim.localise();
        map.merge_depth(&sim.stereo_acquire().expect("normal light"));
        sim.command_velocity(avoid.command(&map, &pose, &goal))
            .expect("finite");
        run.record(sim.step(DT).expect("valid step"));
    }
    assert!(
        run.reached(),
        "stopped {:.1} m from the goal",
        sim.distance_to_goal()
    );
    assert!(run.collisions().is_empty(), "{:?}", run.collisions());
}

#[test]
fn the_3d_loop_crosses_rough_terrain_without_collision() {
    for seed in [1, 2, 3] {
        let mut sim = Simulator::preset(Preset::Rough, seed);
        let run = run_3d(&mut sim, 200.0);
        assert!(
            run.reached(),
            "seed {seed}: stopped {:.1} m from the goal at {:?}",
            sim.distance_to_goal(),
            sim.true_pose()
        );
        assert!(
            run.collisions().is_empty(),
            "seed {seed}: {:?}",
            run.collisions()
        );
        // Rough ground is driven slowly.
        assert!(
            sim.time() > 16.0 / sim.limits().max_speed_rough,
            "seed {seed}: too fast ({:.1} s)",
            sim.time()
        );
    }
}

/// The 2D loop on rough ground, with or without the obstacles the rover felt.
fn run_2d_feeling(sim: &mut Simulator, max_time: f64, feel: bool) -> Run {
    let (mut map, avoid, mut run) = (SegmentMap::new(), Avoid::default(), Run::default());
    let mut felt = 0;
    while sim.time() < max_time && !run.reached() {
        if feel {
            let pose = sim.localise();
            for contact in &sim.contacts()[felt..] {
                map.merge_contact(&pose, contact.time);
            }
            felt = sim.contacts().len();
        }
        tick_2d(sim, &mut map, &avoid);
        run.record(sim.step(DT).expect("valid step"));
    }
    run
}

#[test]
fn the_2d_loop_on_rough_ground_is_stopped_by_slopes_it_cannot_see_and_gets_round_what_it_felt() {
    // Seed 3's rough band has a steep mound near the straight line to the goal.
    let mut blind = Simulator::preset(Preset::Rough, 3);
    let run = run_2d_feeling(&mut blind, 120.0, false);
    assert!(!run.reached(), "the laser sweeps over the mounds");
    assert!(
        run.collisions().iter().any(|e| matches!(
            e,
            SimEvent::Collision {
                collision: Collision::Slope,
                ..
            }
        )),
        "{:?}",
        run.collisions()
    );
    assert_eq!(blind.contacts().len(), run.collisions().len());

    let mut feeling = Simulator::preset(Preset::Rough, 3);
    let run = run_2d_feeling(&mut feeling, 200.0, true);
    assert!(
        run.reached(),
        "stopped {:.1} m from the goal at {:?}: {:?}",
        feeling.distance_to_goal(),
        feeling.true_pose(),
        feeling.contacts()
    );
    assert!(run.collisions().len() <= 10, "{:?}", run.collisions());
}

#[test]
fn listing_3_recovery_clear_and_panoramic_view_rebuilds_the_model_around_the_rover() {
    // After `3DPath` fails, Listing 3 clears the map and takes new information: the
    // panoramic view must give a model that knows the sides, not only the front.
    let mut sim = Simulator::preset(Preset::Rough, 1);
    let mut dtm = Dtm::for_world(sim.world());
    dtm.merge(&sim.stereo_acquire().expect("normal light"));
    let forward_only = dtm.known_cells();
    let pose = sim.true_pose();
    let side = pose.project(3.0, std::f64::consts::FRAC_PI_2);
    assert_eq!(
        dtm.elevation(&side),
        None,
        "the forward view does not see the left side"
    );
    dtm.clear();
    assert!(dtm.is_empty());
    for patch in sim.stereo_panorama().expect("normal light") {
        dtm.merge(&patch);
    }
    assert!(!dtm.is_empty() && dtm.known_cells() > 3 * forward_only);
    let truth = sim.world().terrain.elevation_at(&side);
    let modelled = dtm
        .elevation(&side)
        .expect("the panorama sees the left side");
    assert!((modelled - truth).abs() < 0.1, "{modelled} vs {truth}");
    assert_eq!(
        sim.stereo().orientation(),
        BenchOrientation::ForwardDown,
        "the bench is back"
    );
    let over_exposed =
        FaultSchedule::new(vec![Fault::stereo_over_exposed(0.0, None)]).expect("valid");
    let mut blind = Simulator::new(Preset::Rough.build(1), over_exposed, 1);
    assert!(matches!(
        blind.stereo_panorama(),
        Err(StereoError::OverExposed { .. })
    ));
}

#[test]
fn the_3d_loop_starves_when_the_stereo_bench_looks_at_the_target() {
    // The resource conflict of the paper's Figure 6 is physical: 3D navigation needs the
    // bench forward-down; pointed at the target, the DTM ahead stops growing.
    let mut sim = Simulator::preset(Preset::Rough, 1);
    let (mut dtm, planner) = (Dtm::for_world(sim.world()), ArcPlanner::default());
    while sim.time() < 15.0 {
        assert!(
            tick_3d(&mut sim, &mut dtm, &planner),
            "forward-down 3D navigation works"
        );
        sim.step(DT).expect("valid step");
    }
    let target = sim.target_position().expect("the rough world has a target");
    let mut starved_at = None;
    while sim.time() < 45.0 && starved_at.is_none() {
        let pan = sim.true_pose().bearing_to(&target);
        sim.set_stereo_orientation(BenchOrientation::Towards { pan })
            .expect("finite");
        if !tick_3d(&mut sim, &mut dtm, &planner) {
            starved_at = Some(sim.time());
        }
        sim.step(DT).expect("valid step");
    }
    // Forward-down, not one decision failed (asserted above).
    assert!(starved_at.is_some(), "3DPath must run out of terrain model");
    assert_eq!(sim.collisions(), 0);
}

#[test]
fn mode_selection_drives_the_tour_in_both_modes_and_reaches_the_goal() {
    let mut sim = Simulator::preset(Preset::Tour, 5);
    let run = run_with_mode_selection(&mut sim, 400.0);
    assert!(
        run.reached(),
        "stopped {:.1} m from the goal at {:?}",
        sim.distance_to_goal(),
        sim.true_pose()
    );
    assert!(run.collisions().is_empty(), "{:?}", run.collisions());
    let zones: Vec<Zone> = run
        .trajectory
        .iter()
        .map(|p| sim.world().zone_at(&p.position()))
        .collect();
    let in_rough: Vec<Zone> = zones
        .iter()
        .zip(&run.modes)
        .filter(|(z, _)| **z == Zone::Rough)
        .map(|(_, m)| *m)
        .collect();
    let in_flat = zones
        .iter()
        .zip(&run.modes)
        .filter(|(z, _)| **z == Zone::Flat)
        .map(|(_, m)| *m);
    let rough_share =
        in_rough.iter().filter(|m| **m == Zone::Rough).count() as f64 / in_rough.len() as f64;
    assert!(rough_share > 0.95, "3D mode on rough ground {rough_share}");
    assert!(
        in_flat.clone().filter(|m| *m == Zone::Flat).count() > 100,
        "2D mode used on flat ground"
    );
}

#[test]
fn driving_blind_into_a_rock_is_a_reported_collision_and_stops_the_rover() {
    let mut sim = Simulator::preset(Preset::Reach, 1);
    let mut sim_big_steps = sim.clone();
    // The start faces +x at y = 10; rock 0 (radius 1 at (14, 10.2)) is straight ahead.
    let mut events = Vec::new();
    for _ in 0..200 {
        sim.command_velocity(VelocityCommand::new(1.0, 0.0))
            .expect("finite");
        events.extend(sim.step(DT).expect("valid").events);
    }
    let collisions: Vec<_> = events
        .iter()
        .filter(|e| matches!(e, SimEvent::Collision { .. }))
        .collect();
    assert!(
        matches!(
            collisions.first(),
            Some(SimEvent::Collision {
                collision: Collision::Rock { rock: 0 },
                ..
            })
        ),
        "{events:?}"
    );
    let rock = &sim.world().rocks[0];
    let gap = rock.distance_to(&sim.true_pose().position());
    assert!(
        gap >= sim.limits().radius && gap < sim.limits().radius + 0.1,
        "stopped {gap} m from the rock"
    );
    assert_eq!(sim.velocity(), VelocityCommand::STOP);
    // One huge step does not tunnel through the rock.
    sim_big_steps
        .follow_arc(MotionArc {
            speed: 1.0,
            curvature: 0.0,
            length: 30.0,
        })
        .expect("valid");
    let report = sim_big_steps.step(30.0).expect("valid");
    assert!(
        report
            .events
            .iter()
            .any(|e| matches!(e, SimEvent::Collision { .. }))
    );
    assert!(report.pose.x < 14.0);
}

#[test]
fn events_and_snapshots_serialise_for_traces() {
    let faults = FaultSchedule::new(vec![Fault::laser_down(0.0, Some(1.0))]).expect("valid");
    let mut sim = Simulator::new(Preset::Tour.build(1), faults, 1);
    let report = sim.step(DT).expect("valid");
    let json = serde_json::to_string(&report).expect("serialisable");
    assert!(
        json.contains("\"event\":\"fault\"") && json.contains("laser_down"),
        "{json}"
    );
    let back: StepReport = serde_json::from_str(&json).expect("round trip");
    assert_eq!(back, report);
    let snapshot = serde_json::to_value(sim.snapshot()).expect("serialisable");
    assert_eq!(snapshot["zone"], "flat");
    assert_eq!(snapshot["stereo"]["orientation"]["kind"], "forward_down");
    assert!(snapshot["target"].is_array());
}

#[test]
fn invalid_steps_are_refused_without_moving_anything() {
    let mut sim = Simulator::preset(Preset::Reach, 1);
    for dt in [f64::NAN, -0.1, f64::INFINITY, MAX_STEP + 1.0] {
        assert!(matches!(sim.step(dt), Err(SimError::InvalidStep { .. })));
    }
    assert_eq!(sim.time(), 0.0);
    assert_eq!(
        sim.command_velocity(VelocityCommand::new(f64::NAN, 0.0)),
        Err(ControlError::InvalidSetpoint)
    );
}

#[test]
fn a_fault_at_time_zero_is_reported_by_the_first_step_only() {
    let faults = FaultSchedule::new(vec![Fault::laser_down(0.0, None)]).expect("valid");
    let mut sim = Simulator::new(Preset::Reach.build(1), faults, 1);
    let first = sim.step(0.0).expect("valid").events;
    assert!(matches!(
        first.as_slice(),
        [SimEvent::Fault {
            transition: FaultTransition::Started { .. },
            ..
        }]
    ));
    assert!(sim.step(0.0).expect("valid").events.is_empty());
    assert!(sim.step(DT).expect("valid").events.is_empty());
}

#[test]
fn over_exposure_yields_the_stereo_error_for_its_duration() {
    let faults =
        FaultSchedule::new(vec![Fault::stereo_over_exposed(1.0, Some(2.0))]).expect("valid");
    let mut sim = Simulator::new(Preset::Rough.build(1), faults, 1);
    let mut log = Vec::new();
    while sim.time() < 4.0 {
        let ok = sim.stereo_acquire().is_ok();
        let detection = sim.detect_target();
        assert_eq!(ok, detection.is_ok());
        log.push((sim.time(), sim.stereo_acquire().map(|_| ())));
        let events = sim.step(DT).expect("valid").events;
        assert!(events.iter().all(|e| matches!(e, SimEvent::Fault { .. })));
    }
    for (t, result) in log {
        if (1.0..3.0).contains(&t) && (t - 1.0).abs() > 1e-9 && (t - 3.0).abs() > 1e-9 {
            assert!(
                matches!(result, Err(StereoError::OverExposed { .. })),
                "t={t}: {result:?}"
            );
        } else if !(0.99..=3.01).contains(&t) {
            assert_eq!(result, Ok(()), "t={t}");
        }
    }
}

#[test]
fn moderate_glare_can_be_compensated_by_the_exposure_but_blinding_glare_cannot() {
    let glare = Fault {
        at: 0.0,
        duration: None,
        kind: FaultKind::StereoOverExposed { glare: 3.0 },
    };
    let mut sim = Simulator::new(
        Preset::Rough.build(1),
        FaultSchedule::new(vec![glare]).expect("valid"),
        1,
    );
    assert!(matches!(
        sim.stereo_acquire(),
        Err(StereoError::OverExposed { .. })
    ));
    sim.set_stereo_exposure(0.3).expect("finite");
    assert!(sim.stereo_acquire().is_ok());
    let blind = FaultSchedule::new(vec![Fault::stereo_over_exposed(0.0, None)]).expect("valid");
    let mut sim = Simulator::new(Preset::Rough.build(1), blind, 1);
    sim.set_stereo_exposure(0.0).expect("finite");
    assert!(matches!(
        sim.stereo_acquire(),
        Err(StereoError::OverExposed { .. })
    ));
}

#[test]
fn laser_down_path_not_found_and_killed_agents_follow_the_schedule() {
    let faults = FaultSchedule::new(vec![
        Fault::laser_down(0.5, Some(1.0)),
        Fault::path_not_found(0.5, Some(1.0)),
        Fault::agent_killed(0.5, "2DMap"),
    ])
    .expect("valid");
    let mut sim = Simulator::new(Preset::Reach.build(1), faults, 1);
    let mut dtm = Dtm::for_world(sim.world());
    dtm.merge(&sim.stereo_acquire().expect("normal light"));
    let (pose, goal, planner) = (sim.true_pose(), sim.world().goal, ArcPlanner::default());
    assert!(sim.laser_scan().is_ok());
    assert!(sim.select_arc(&planner, &dtm, &pose, &goal).is_ok());
    assert!(sim.killed_agents().is_empty());
    let mut started = 0;
    while sim.time() < 0.95 {
        started += sim.step(DT).expect("valid").events.len();
    }
    assert_eq!(started, 3, "each fault's start is reported once");
    assert!(
        sim.step(0.0).expect("valid").events.is_empty(),
        "not again on a zero step"
    );
    assert_eq!(sim.laser_scan().map(|_| ()), Err(LaserError::Down));
    assert_eq!(
        sim.select_arc(&planner, &dtm, &pose, &goal),
        Err(PathError::NotFound)
    );
    assert_eq!(sim.killed_agents(), vec!["2DMap"]);
    while sim.time() < 1.65 {
        sim.step(DT).expect("valid");
    }
    assert!(sim.laser_scan().is_ok());
    assert!(sim.select_arc(&planner, &dtm, &pose, &goal).is_ok());
    assert_eq!(
        sim.killed_agents(),
        vec!["2DMap"],
        "a killed agent stays dead"
    );
}

#[test]
fn the_target_is_detected_only_when_in_the_stereo_field_of_view() {
    let mut world = Preset::Rough.build(1);
    // The static target is at (25, 15): 5.8 m away, 31° to the left of this pose.
    world.start = Pose::new(20.0, 12.0, 0.0);
    let mut sim = Simulator::new(world, FaultSchedule::default(), 1);
    assert_eq!(
        sim.detect_target(),
        Ok(None),
        "just outside the forward-down view"
    );
    let bearing = sim.true_pose().bearing_to(&Point2::new(25.0, 15.0));
    sim.set_stereo_orientation(BenchOrientation::Towards { pan: bearing })
        .expect("finite");
    let obs = sim.detect_target().expect("normal light").expect("in view");
    assert!(
        (obs.position() - Point2::new(25.0, 15.0)).norm() < 0.3,
        "{obs:?}"
    );
    sim.set_stereo_orientation(BenchOrientation::Towards { pan: bearing + 1.0 })
        .expect("finite");
    assert_eq!(sim.detect_target(), Ok(None));
    // A rock between the rover and the target hides it.
    let mut world = sim.world().clone();
    world
        .rocks
        .push(world::Rock::disc(Point2::new(22.5, 13.5), 0.5, 1.0));
    let mut hidden = Simulator::new(world, FaultSchedule::default(), 1);
    hidden
        .set_stereo_orientation(BenchOrientation::Towards { pan: bearing })
        .expect("finite");
    assert_eq!(hidden.detect_target(), Ok(None));
}

#[test]
fn tracking_keeps_a_moving_target_in_view_by_panning_the_bench() {
    let mut world = Preset::Tour.build(2);
    world.start = Pose::new(32.0, 30.0, 0.0);
    // Occlusion is tested above; here nothing may come between the rover and the target.
    world.rocks.clear();
    let mut sim = Simulator::new(world, FaultSchedule::default(), 2);
    let target = sim.target_position().expect("the tour has a target");
    let pan = sim.true_pose().bearing_to(&target);
    sim.set_stereo_orientation(BenchOrientation::Towards { pan })
        .expect("finite");
    let mut tracker = TargetTracker::new();
    let (mut seen, mut steps) = (0, 0);
    while sim.time() < 60.0 {
        let pose = sim.localise();
        if let Some(obs) = sim.detect_target().expect("normal light") {
            tracker.update(&obs);
            seen += 1;
        }
        if let Ok(pan) = tracker.pan_for(&pose, sim.time()) {
            sim.set_stereo_orientation(BenchOrientation::Towards { pan })
                .expect("finite");
        }
        // The rover turns slowly on the spot: the bench must compensate.
        sim.command_velocity(VelocityCommand::new(0.0, 0.2))
            .expect("finite");
        sim.step(DT).expect("valid");
        steps += 1;
    }
    assert!(seen as f64 > 0.95 * steps as f64, "seen {seen}/{steps}");
    let truth = sim.target_position().expect("target");
    let estimate = tracker.estimate_at(sim.time()).expect("tracked");
    assert!(
        (estimate - truth).norm() < 0.3,
        "estimate {estimate:?}, truth {truth:?}"
    );
    // With the bench back on the ground ahead, the target soon leaves the view.
    sim.set_stereo_orientation(BenchOrientation::ForwardDown)
        .expect("valid");
    assert_eq!(sim.detect_target(), Ok(None));
}

#[test]
fn the_same_seed_gives_the_same_trajectory_bit_for_bit_and_another_seed_another() {
    let bits = |seed: u64| {
        let mut sim = Simulator::preset(Preset::Tour, seed);
        run_with_mode_selection(&mut sim, 30.0)
            .trajectory
            .iter()
            .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.heading.to_bits()])
            .collect::<Vec<u64>>()
    };
    let first = bits(7);
    assert_eq!(first.len(), 3 * 300);
    assert_eq!(first, bits(7));
    assert_ne!(first, bits(8));
}
