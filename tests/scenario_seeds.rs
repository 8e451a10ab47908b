//! Every scenario succeeds on seeds 1 to 4, not only on the seed its own test uses: the
//! worlds differ (rocks, mounds, the target's path), and what the paper's rover does
//! must not depend on one lucky draw. In particular the 2D fallbacks on rough ground
//! (Figures 5 and 6) cross mounds their laser sweeps over, by getting round the
//! slopes the rover felt (`sim::Contact`). On virtual time, each seed on a fresh paused
//! runtime, as the CLI runs it; one test per scenario so the harness spreads them.
//! (`agent-killed` is meant to fail: `tests/scenario_agent_killed.rs`.)

use roar_rover::mission::{MissionOptions, run_mission_blocking, scenario};

const SEEDS: std::ops::RangeInclusive<u64> = 1..=4;

fn succeeds_on_every_seed(name: &str) {
    let s = scenario(name).expect("a scenario");
    let options = MissionOptions::default();
    let failed: Vec<String> = SEEDS
        .filter_map(|seed| {
            let outcome = run_mission_blocking(&s, seed, &options).expect("a runtime");
            (!outcome.succeeded()).then(|| {
                format!(
                    "seed {seed}: {:.1} m to go after {:.1} s, {} collision(s), leaked {:?}, {}",
                    outcome.distance_to_goal,
                    outcome.sim_time,
                    outcome.collisions,
                    outcome.leaked,
                    outcome.failure.unwrap_or_default()
                )
            })
        })
        .collect();
    assert!(failed.is_empty(), "{name}:\n{}", failed.join("\n"));
}

#[test]
fn reach_succeeds_on_seeds_1_to_4() {
    succeeds_on_every_seed("reach");
}

#[test]
fn rough_succeeds_on_seeds_1_to_4() {
    succeeds_on_every_seed("rough");
}

#[test]
fn stereo_failure_succeeds_on_seeds_1_to_4() {
    succeeds_on_every_seed("stereo-failure");
}

#[test]
fn target_conflict_succeeds_on_seeds_1_to_4() {
    succeeds_on_every_seed("target-conflict");
}

#[test]
fn path_not_found_succeeds_on_seeds_1_to_4() {
    succeeds_on_every_seed("path-not-found");
}

#[test]
fn temporary_failure_succeeds_on_seeds_1_to_4() {
    succeeds_on_every_seed("temporary-failure");
}

#[test]
fn every_scenario_but_agent_killed_is_checked_here() {
    let names = roar_rover::mission::SCENARIO_NAMES;
    assert_eq!(names.len(), 8, "a new scenario: add its test here");
    assert!(names.contains(&"agent-killed"));
}

#[test]
fn tour_succeeds_on_seeds_1_to_4() {
    succeeds_on_every_seed("tour");
}
