//! The rover's agents split over three processes on loopback, over Zenoh
//! (`--transport zenoh`): the `stereo-failure` scenario ends as in one process, and a
//! process killed mid-mission is an *agent down* that ends the mission cleanly (the
//! specs have no recipe for driving on rough ground without 3DPath).
//!
//! The processes are `tests/common/processes.rs`'s: every child is killed when its guard
//! drops, every wait is bounded, and nothing leaves loopback.
#![cfg(feature = "zenoh")]

mod common;

use std::process::ExitStatus;
use std::time::Duration;

use common::processes::Mission;
use roar_runtime::record::Event;

/// How long one whole mission may take, real time.
const MISSION_DEADLINE: Duration = Duration::from_secs(60);

#[test]
fn stereo_failure_across_three_processes_ends_as_in_one() {
    let mut m = Mission::start(
        "stereo-failure",
        "stereo-failure",
        "pos,nav,control",
        &[
            ("maps", "3DMap,2DMap,stereo,laser2D,travmap"),
            ("paths", "3DPath,2DPath,targetPos"),
        ],
    );
    let status = m.robot.wait_exit(MISSION_DEADLINE);
    let stdout = m.robot.stdout();
    let others: Vec<Option<ExitStatus>> = m
        .others
        .iter_mut()
        .map(|o| o.wait_exit(Duration::from_secs(10)))
        .collect();
    let logs = m.logs();
    assert_eq!(status.and_then(|s| s.code()), Some(0), "{stdout}\n{logs}");
    for status in &others {
        assert_eq!(status.and_then(|s| s.code()), Some(0), "{logs}");
    }
    // As in one process (tests/scenario_stereo_failure.rs): the goal, one fault, pos
    // from the 3D strategy on stereo to the 2D one on laser2D, stereo's over-exposure
    // the cause.
    assert!(
        stdout.starts_with("mission succeeded: goal reached"),
        "{stdout}"
    );
    assert!(stdout.contains("1 fault transition(s)"), "{stdout}");
    let strategies = stdout
        .lines()
        .find(|l| l.starts_with("strategies:"))
        .unwrap_or_default();
    let on_stereo = strategies.find("3DPath_reach_goal via 3DMap<-stereo");
    let on_laser = strategies.find("2DPath_reach_goal_without_stereo via 2DMap<-laser2D");
    assert!(
        matches!((on_stereo, on_laser), (Some(a), Some(b)) if a < b),
        "{stdout}"
    );
    assert!(
        stdout.contains("pos: 3DPath_reach_goal failed, 2DPath_reach_goal_without_stereo chosen"),
        "{stdout}"
    );

    // pos (robot process) sends 2DMap its constraint with stereo in the error context;
    // 2DMap (maps process) says why it did not take stereo.
    let robot = m.records("robot");
    let avoid = robot.iter().find_map(|r| match &r.event {
        Event::ConstraintSent { to, avoid, .. } if to == "2DMap" && !avoid.is_empty() => {
            Some(avoid.clone())
        }
        _ => None,
    });
    assert_eq!(avoid, Some(vec!["stereo".to_string()]));
    let cause = robot.iter().find_map(|r| match &r.event {
        Event::RecipeEnded {
            recipe,
            failure: Some(f),
            ..
        } if r.agent == "pos" && recipe == "3DPath_reach_goal" => Some(f.to_string()),
        _ => None,
    });
    assert!(
        cause
            .as_deref()
            .is_some_and(|c| c.contains("stereo::Overexposed")),
        "{cause:?}"
    );
    let maps = m.records("maps");
    let on_laser = maps.iter().find(|r| {
        matches!(&r.event, Event::RecipeChosen { recipe, .. }
            if r.agent == "2DMap" && recipe == "segments_from_laser")
    });
    let why_not_stereo = on_laser.and_then(|r| match &r.event {
        Event::RecipeChosen { rejected, .. } => Some(rejected.clone()),
        _ => None,
    });
    // Every process stamps its records in the mission's simulated time: the switch
    // comes after the fault (30 s), a few seconds late over the wire at 10x.
    let at = on_laser.map_or(0.0, |r| r.at_us as f64 / 1e6);
    assert!((30.0..45.0).contains(&at), "2DMap on laser2D at {at} s");
    assert_eq!(
        why_not_stereo,
        Some(vec![(
            "segments_from_stereo".to_string(),
            "constrains failing agent stereo".to_string()
        )])
    );
}

#[test]
fn a_process_killed_mid_mission_is_an_agent_down_and_the_mission_ends_cleanly() {
    let mut m = Mission::start(
        "killed",
        "rough",
        "pos,nav,control,2DPath,targetPos",
        &[
            ("maps", "3DMap,2DMap,stereo,laser2D,travmap"),
            ("3dpath", "3DPath"),
        ],
    );
    // Mid-mission: pos drives on 3DPath's arcs over the rough band.
    let driving = m.robot.wait_line(MISSION_DEADLINE, |l| {
        l.contains("strategy 3DPath_reach_goal via 3DMap<-stereo")
    });
    assert!(driving, "{}", m.logs());
    if let Err(e) = m.others[1].child.kill() {
        panic!("cannot kill the 3DPath process: {e}");
    }
    let status = m.robot.wait_exit(MISSION_DEADLINE);
    let stdout = m.robot.stdout();
    let maps = m.others[0].wait_exit(Duration::from_secs(10));
    let logs = m.logs();
    assert!(status.is_some(), "the robot process ends\n{logs}");
    assert!(
        maps.is_some(),
        "the maps process ends with the mission\n{logs}"
    );
    // What depended on 3DPath learnt it is down.
    let robot = m.records("robot");
    let down = robot.iter().any(|r| match &r.event {
        Event::RecipeEnded {
            failure: Some(f), ..
        } => f.to_string().contains("agent `3DPath` is down"),
        _ => false,
    });
    assert!(down, "{stdout}\n{logs}");
    // No recipe of pos goes on without 3DPath on rough ground (their Pre name other
    // failures): the mission fails at once, with the cause in its tree, and the other
    // process hears that it ended.
    assert_eq!(status.and_then(|s| s.code()), Some(1), "{stdout}\n{logs}");
    assert!(
        stdout.starts_with("mission FAILED: goal not reached"),
        "{stdout}"
    );
    let tree = stdout.split("failure tree:").nth(1).unwrap_or_default();
    assert!(tree.contains("3DPath: agent `3DPath` is down"), "{stdout}");
    assert!(
        tree.contains("no recipe left for task reach_goal"),
        "{stdout}"
    );
    assert_eq!(maps.and_then(|s| s.code()), Some(1), "{logs}");
    assert!(logs.contains("the mission ended: mission FAILED"), "{logs}");
}
