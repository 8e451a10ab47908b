//! Same seed, same mission: byte-identical traces. Another seed, another world and
//! another path. Each mission runs on a fresh paused runtime, as the CLI runs it: the
//! order in which tokio wakes the tasks due at one instant depends on the timer wheel's
//! history, so only a fresh runtime replays a mission exactly.

use roar_rover::mission::{MissionOptions, run_mission_blocking, scenario};

#[test]
fn the_same_seed_gives_the_same_trace_and_another_seed_another_path() {
    let s = scenario("rough").expect("a scenario");
    let options = MissionOptions::default();
    let run = |seed| run_mission_blocking(&s, seed, &options).expect("a runtime");
    let first = run(7);
    let again = run(7);
    assert!(first.reached && again.reached);
    assert_eq!(first.trace_json_lines(), again.trace_json_lines());
    assert_eq!(first.samples, again.samples);

    let other = run(2);
    assert!(other.reached);
    assert_ne!(first.samples, other.samples);
}

/// The tour on a seed where the 2D fallback bumps into mounds: contacts, the felt
/// obstacles, the negotiation and the recoveries replay the same.
#[test]
fn the_tour_with_contacts_and_negotiations_replays_byte_for_byte() {
    let s = scenario("tour").expect("a scenario");
    let options = MissionOptions::default();
    let run = || run_mission_blocking(&s, 2, &options).expect("a runtime");
    let (first, again) = (run(), run());
    assert!(first.succeeded(), "{:?}", first.failure);
    assert!(
        first.collisions > 0,
        "seed 2 drives into a slope it cannot see"
    );
    assert!(!first.negotiations.is_empty());
    assert_eq!(first.trace_json_lines(), again.trace_json_lines());
    assert_eq!(first.samples, again.samples);
    assert_eq!(first.collisions, again.collisions);
}
