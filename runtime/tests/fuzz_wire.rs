//! Fuzzing the wire's decoders from outside (issue 16): the agents' transport envelope
//! and the action link's messages, as a process receives them from the network. Real
//! encoded messages (`tests/corpus/wire/`, the codec's samples: its unit tests keep the
//! corpus fresh) are mutated by bit flips, splices of another message and edits of
//! their JSON tokens, and decoded by `transport::decoding`, the same code as a
//! process's. Every input must be refused with a reason or accepted (no panic), within
//! a time and a memory bound (`compiler/tests/fuzzing/mod.rs`, shared with the
//! compiler's target); what is accepted must decode again, from what the process would
//! send of it, to the same bytes.
//!
//! proptest with a fixed seed rather than a coverage-guided fuzzer (cargo-fuzz needs a
//! nightly compiler); `ROAR_FUZZ_CASES` sets the number of inputs, the `--ignored` run
//! is long.

#[path = "../../compiler/tests/fuzzing/mod.rs"]
mod fuzzing;

use std::path::Path;
use std::time::Duration;

use fuzzing::{apply, edit};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use roar_runtime::transport::decoding;

/// Inputs of the bounded run (in `cargo test`), unless `ROAR_FUZZ_CASES` says.
const BOUNDED_CASES: u32 = 3_000;
/// Inputs of the long run (`--ignored`).
const LONG_CASES: u32 = 100_000;
/// No message may take longer to decode, on a loaded machine.
const TIME_BOUND: Duration = Duration::from_secs(2);
/// Nor grow the process's peak memory by more: a message is at most 1 MiB
/// (`MAX_MESSAGE_BYTES`), these are a few hundred bytes.
const MEMORY_BOUND: u64 = 16 << 20;

/// Which decoder a corpus message is for.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Agents,
    Action,
}

fn decode(kind: Kind, bytes: &[u8]) -> Result<Option<Vec<u8>>, String> {
    match kind {
        Kind::Agents => decoding::agents_message(bytes),
        Kind::Action => decoding::action_message(bytes),
    }
}

fn corpus() -> Vec<(Kind, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/wire");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("the wire corpus")
        .map(|e| e.expect("an entry").path())
        .collect();
    files.sort();
    let corpus: Vec<(Kind, Vec<u8>)> = files
        .iter()
        .map(|f| {
            let name = f.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            let kind = if name.starts_with("action") {
                Kind::Action
            } else {
                Kind::Agents
            };
            (kind, std::fs::read(f).expect("a corpus message"))
        })
        .collect();
    assert!(corpus.len() >= 10, "the wire corpus is missing");
    corpus
}

/// What the fuzz run saw: inputs accepted, the slowest and the hungriest.
#[derive(Debug, Default)]
struct Seen {
    accepted: usize,
    slowest: Duration,
    memory: u64,
}

/// Decodes one input under the bounds, and checks what is accepted re-decodes.
fn check(kind: Kind, bytes: Vec<u8>, seen: &mut Seen) -> Result<(), String> {
    let what = format!("{kind:?} message {:?}", String::from_utf8_lossy(&bytes));
    let input = bytes.clone();
    let (answer, took) = fuzzing::bounded(&what, TIME_BOUND, MEMORY_BOUND, move || {
        decode(kind, &input)
    });
    seen.slowest = seen.slowest.max(took.time);
    seen.memory = seen.memory.max(took.memory.unwrap_or(0));
    match answer {
        Ok(Some(again)) => {
            let twice = decode(kind, &again);
            if twice != Ok(Some(again.clone())) {
                return Err(format!(
                    "{what}: accepted, sent again as {:?}, then {twice:?}",
                    String::from_utf8_lossy(&again)
                ));
            }
            seen.accepted += 1;
        }
        Ok(None) => seen.accepted += 1,
        Err(_) => {}
    }
    Ok(())
}

/// Runs `count` mutated messages.
fn fuzz(count: u32) -> Seen {
    let corpus = corpus();
    let config = Config {
        cases: count,
        rng_seed: RngSeed::Fixed(0x0057_4952_4531),
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner = TestRunner::new(config);
    let strategy = (
        0..corpus.len(),
        0..corpus.len(),
        prop::collection::vec(edit(), 1..4),
    );
    let seen = std::cell::RefCell::new(Seen::default());
    let result = runner.run(&strategy, |(which, donor, edits)| {
        let (kind, mut bytes) = corpus[which].clone();
        for e in &edits {
            apply(&mut bytes, e, &corpus[donor].1);
        }
        check(kind, bytes, &mut seen.borrow_mut()).map_err(TestCaseError::fail)
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    seen.into_inner()
}

fn cases(default: u32) -> u32 {
    std::env::var("ROAR_FUZZ_CASES")
        .ok()
        .and_then(|n| n.parse().ok())
        .unwrap_or(default)
}

#[test]
fn the_corpus_is_accepted_and_re_encodes_to_itself() {
    for (kind, bytes) in corpus() {
        assert_eq!(decode(kind, &bytes), Ok(Some(bytes.clone())), "{kind:?}");
        // Each kind's decoder refuses the other's messages.
        let other = if kind == Kind::Agents {
            Kind::Action
        } else {
            Kind::Agents
        };
        assert!(
            decode(other, &bytes).is_err(),
            "{other:?} accepted a {kind:?} message"
        );
    }
}

#[test]
fn mutated_messages_are_refused_or_accepted_within_the_bounds() {
    let cases = cases(BOUNDED_CASES);
    let seen = fuzz(cases);
    eprintln!("{cases} mutated messages: {seen:?}");
    assert!(
        seen.accepted > 0,
        "no mutation kept a message valid: the edits reach only the parser"
    );
}

#[test]
#[ignore = "the long fuzz run: 100,000 messages (ROAR_FUZZ_CASES to change)"]
fn many_mutated_messages_are_refused_or_accepted_within_the_bounds() {
    let cases = cases(LONG_CASES);
    let seen = fuzz(cases);
    eprintln!("{cases} mutated messages: {seen:?}");
}
