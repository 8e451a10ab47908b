//! Fault campaigns (issue 16): seeded missions of every scenario under random faults
//! (`roar_rover::campaign`), each checked for the invariants a supervisor must keep
//! whatever goes wrong: it ends, by its time limit, with success or a failure tree;
//! nothing is left alive (constraints, recipe runs, tasks); every failure is explained
//! by a fault; no holding ensure contradicts its variable; the seed replays the record.
//!
//! `cargo test --release --test fault_campaign` runs [`RELEASE_MISSIONS`] missions;
//! a debug build (`cargo test --workspace`) runs [`DEBUG_MISSIONS`], the same code on
//! fewer seeds, so that CI stays in its time. The soak of 20,000 is `--ignored`. A case
//! that breaks an invariant prints its seed and the command that replays it alone.

mod common;

use std::time::Instant;

use roar_rover::agents::spec;
use roar_rover::campaign::{self, CaseReport, SPEC_ERRORS, Tally};
use roar_rover::mission::INJECTED_PANIC;

/// Missions of the campaign in a release build.
const RELEASE_MISSIONS: u64 = 500;
/// Missions of the campaign in a debug build: every scenario twice.
const DEBUG_MISSIONS: u64 = 16;
/// Missions of the soak.
const SOAK_MISSIONS: u64 = 20_000;

/// Injected panics are expected by the thousand: keep them out of the output, and
/// every other panic in it.
fn quiet_injected_panics() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .unwrap_or_default();
        if !message.starts_with(INJECTED_PANIC) {
            default(info);
        }
    }));
}

fn report_line(r: &CaseReport) -> String {
    format!(
        "seed {} ({}, faults {:?}): {:?}\n  violations: {:?}\n  replay: {}",
        r.seed,
        r.scenario.name,
        r.scenario.faults,
        r.ending,
        r.violations,
        r.replay_command()
    )
}

/// Runs cases `seeds`, each twice to check the replay (it doubles a case's cost, which
/// is affordable), prints the tally, and fails with every case that broke an invariant.
fn campaign(seeds: std::ops::Range<u64>) -> Tally {
    quiet_injected_panics();
    let began = Instant::now();
    let mut tally = Tally::default();
    let mut broken = Vec::new();
    for seed in seeds {
        let report = campaign::run_case(seed, true).expect("a runtime");
        tally.add(&report);
        if !report.violations.is_empty() {
            eprintln!("{}", report_line(&report));
            broken.push(report_line(&report));
        }
    }
    eprintln!(
        "{} missions in {:.1} s of wall time\n{}",
        tally.missions,
        began.elapsed().as_secs_f64(),
        serde_json::to_string_pretty(&tally).unwrap_or_default()
    );
    assert!(broken.is_empty(), "{}", broken.join("\n"));
    tally
}

#[test]
fn missions_under_random_faults_keep_every_invariant() {
    let missions = if cfg!(debug_assertions) {
        DEBUG_MISSIONS
    } else {
        RELEASE_MISSIONS
    };
    let tally = campaign(0..missions);
    assert_eq!(tally.missions as u64, missions);
    assert_eq!(
        tally.per_scenario.len(),
        roar_rover::mission::SCENARIO_NAMES.len(),
        "every scenario"
    );
}

#[test]
#[ignore = "the soak: 20,000 missions (`--release`, about 45 min)"]
fn soak_of_20000_missions_keeps_every_invariant() {
    campaign(RELEASE_MISSIONS..RELEASE_MISSIONS + SOAK_MISSIONS);
}

#[test]
#[ignore = "replays the case ROAR_FAULT_SEED names"]
fn replay_one_seed() {
    let seed = common::replayed_seed();
    quiet_injected_panics();
    let report = campaign::run_case(seed, true).expect("a runtime");
    if let Some(outcome) = &report.outcome {
        eprintln!("{}", outcome.failure.as_deref().unwrap_or("(no failure)"));
        eprintln!("action faults that hit: {:?}", outcome.action_faults);
    }
    assert!(report.violations.is_empty(), "{}", report_line(&report));
}

#[test]
fn the_same_seed_draws_the_same_faults_and_seeds_differ() {
    assert_eq!(campaign::case(7), campaign::case(7));
    let drawn: Vec<_> = (0..50).map(|s| campaign::case(s).faults).collect();
    let distinct: std::collections::BTreeSet<String> =
        drawn.iter().map(|f| format!("{f:?}")).collect();
    assert!(distinct.len() > 45, "{} distinct of 50", distinct.len());
    // Every kind of fault is drawn within a few hundred cases.
    let kinds: std::collections::BTreeSet<&str> = (0..300)
        .flat_map(|s| campaign::case(s).faults)
        .map(|f| campaign::kind_name(&f.kind))
        .collect();
    assert_eq!(kinds.len(), campaign::FAULT_KINDS.len(), "{kinds:?}");
}

#[test]
fn the_spec_errors_injected_are_the_generated_ones() {
    for (agent, errors) in SPEC_ERRORS {
        for error in errors {
            let known = match agent {
                "2DMap" => spec::_2DMapError::from_name(error).is_some(),
                "2DPath" => spec::_2DPathError::from_name(error).is_some(),
                "3DMap" => spec::_3DMapError::from_name(error).is_some(),
                "3DPath" => spec::_3DPathError::from_name(error).is_some(),
                "control" => spec::ControlError::from_name(error).is_some(),
                "laser2D" => spec::Laser2DError::from_name(error).is_some(),
                "nav" => spec::NavError::from_name(error).is_some(),
                "pos" => spec::PosError::from_name(error).is_some(),
                "stereo" => spec::StereoError::from_name(error).is_some(),
                "targetPos" => spec::TargetPosError::from_name(error).is_some(),
                "travmap" => spec::TravmapError::from_name(error).is_some(),
                _ => false,
            };
            assert!(known, "{agent}::{error} is not an error of the spec");
        }
    }
}

/// The seeds that broke an invariant once, each with what it found; they run in every
/// build.
fn keeps_every_invariant(seed: u64) {
    quiet_injected_panics();
    let report = campaign::run_case(seed, true).expect("a runtime");
    assert!(report.violations.is_empty(), "{}", report_line(&report));
}

/// stereo stopped at 34.7 s, then targetPos ensured `stereo::heading`: the runtime
/// refused it as naming an *unknown agent* instead of failing it with *agent down*
/// (fixed in the runtime's directory: a stopped agent's names still check).
#[test]
fn seed_7_a_constraint_on_a_stopped_agent_fails_with_agent_down() {
    keeps_every_invariant(7);
}

/// Found by the soak: a stereo action hung while targetPos waited for the bench, and
/// the operator, at the mission's end, dropped its `ensure` of the target still
/// pending: the constraint and everything serving it stayed alive (fixed in the
/// runtime: a mission constraint dropped unreleased is released).
#[test]
fn seed_1903_a_pending_tracking_request_dropped_at_the_end_is_released() {
    keeps_every_invariant(1903);
}

/// The same leak with the tracking request holding: hangs of pos and 3DPath, laser2D
/// down.
#[test]
fn seed_5247_a_holding_tracking_request_at_the_end_is_released() {
    keeps_every_invariant(5247);
}

/// Found by the soak: the same leak, with a panic of pos's action at 35 s while
/// targetPos held the bench.
#[test]
fn seed_9191_a_tracking_request_held_when_pos_panics_is_released() {
    keeps_every_invariant(9191);
}

/// Found by the soak: control's arcs follower hangs at 16.3 s on rough ground (the
/// mission runs to its time limit, nothing bounding it), and the operator's release at
/// the limit cancels control's recipe, whose `end` block calls `halt()`, which hangs
/// too: the release waited for the `end` block for ever (fixed in the runtime: an `end`
/// block is bounded by its agent's end limit; and control's specs bound `halt()`).
#[test]
fn seed_11937_a_halt_that_hangs_in_an_end_block_does_not_hold_the_release() {
    keeps_every_invariant(11937);
}

/// The message faults reach the agents they name: pos's messages held half a second
/// while the mission starts (when they flow: constraints, updates, values), and the
/// updates and values 2DPath receives delivered twice, change what the record says
/// and when, and the mission still reaches its goal.
#[test]
fn delayed_and_duplicated_messages_reach_the_agent_and_the_mission_goes_on() {
    use roar_rover::sim::{Fault, FaultKind};
    let plain = roar_rover::mission::scenario("reach").expect("a scenario");
    let mut disturbed = plain.clone();
    disturbed.faults = vec![
        Fault {
            at: 0.0,
            duration: Some(10.0),
            kind: FaultKind::MessagesDelayed {
                agent: "pos".into(),
                delay: 0.5,
            },
        },
        Fault {
            at: 0.0,
            duration: Some(30.0),
            kind: FaultKind::MessagesDuplicated {
                agent: "2DPath".into(),
            },
        },
    ];
    let run = |s| {
        roar_rover::mission::run_mission_blocking(s, 1, &Default::default()).expect("a runtime")
    };
    let (before, after) = (run(&plain), run(&disturbed));
    assert!(
        before.succeeded() && after.succeeded(),
        "{:?}",
        after.failure
    );
    assert_eq!(before.message_faults, Default::default());
    assert!(
        after.message_faults.delayed > 0,
        "{:?}",
        after.message_faults
    );
    assert!(
        after.message_faults.duplicated > 0,
        "{:?}",
        after.message_faults
    );
    assert_ne!(before.trace_json_lines(), after.trace_json_lines());
    let report = campaign::run_case(0, false).expect("a runtime");
    assert!(report.violations.is_empty(), "{}", report_line(&report));
}

/// Found by the soak: travmap's messages delayed (0.28 s) when the mission ended: the
/// release of its ensure on stereo was still in flight when the mission looked for
/// what was left, and read as a leak; and a delay held each message after the one
/// before instead of after its arrival (fixed: the runtime's forwarder delays each
/// message from its arrival; the mission waits for the releases to land, up to
/// `RELEASES_LAND`).
#[test]
fn seed_1864_a_release_still_on_a_slow_link_at_the_end_lands() {
    keeps_every_invariant(1864);
}

/// The same with pos stopped at 18.7 s and travmap's messages held 0.47 s.
#[test]
fn seed_3726_a_release_on_a_slow_link_after_pos_stopped_lands() {
    keeps_every_invariant(3726);
}
