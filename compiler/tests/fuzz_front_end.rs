//! Fuzzing the front end from outside (issue 16): real spec sets (the rover's `specs/`,
//! the shuttle's, every golden and codegen case of this crate), mutated by byte
//! flips, splices from another spec and token-level edits, go through the library's
//! whole pipeline: lexer, parser, checker, and the code generator on whatever checks.
//! Each input must get an answer (no panic), within a time bound (no hang) and a
//! memory bound (`fuzzing/mod.rs` says how it is measured, and holds the edits).
//!
//! Why proptest and not a coverage-guided fuzzer: cargo-fuzz needs a nightly compiler,
//! which this project does not build with; the corpus of real specs stands in for
//! coverage, mutations close to valid text reach the checker and the generator, where
//! random bytes stop at the lexer. The corpus is the specs the repository already
//! holds (read from where they live, never copied). A fixed seed makes a failure
//! reproduce; `ROAR_FUZZ_CASES` sets the number of inputs (CI's default is bounded,
//! the `--ignored` run is long). `robustness.rs` keeps the hand-written pathological
//! inputs (deep nesting, bad encodings).

mod fuzzing;

use std::path::{Path, PathBuf};
use std::time::Duration;

use fuzzing::{apply, edit};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use roarc::codegen::{self, Header, RuntimePath};
use roarc::driver;

/// Inputs of the bounded run (CI's, in `cargo test`), unless `ROAR_FUZZ_CASES` says.
const BOUNDED_CASES: u32 = 2_000;
/// Inputs of the long run (`--ignored`).
const LONG_CASES: u32 = 20_000;
/// No input may take longer, in a debug build on a loaded machine (the rover's spec
/// set, checked and generated, takes about 50 ms there).
const TIME_BOUND: Duration = Duration::from_secs(5);
/// No input may grow the process's peak memory by more (the rover's spec set, checked
/// and generated, about 10 MiB).
const MEMORY_BOUND: u64 = 64 << 20;

/// One spec set of the corpus: its files, each a path and its text.
#[derive(Clone, Debug)]
struct SpecSet {
    files: Vec<(PathBuf, Vec<u8>)>,
}

fn roar_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("list {}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "roar"))
        .collect();
    files.sort();
    files
}

fn subdirectories(dir: &Path) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("list {}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.is_dir() && p.file_name().is_some_and(|n| n != "snapshots"))
        .collect();
    dirs.sort();
    dirs
}

fn read(files: Vec<PathBuf>) -> SpecSet {
    SpecSet {
        files: files
            .into_iter()
            .map(|f| {
                let text =
                    std::fs::read(&f).unwrap_or_else(|e| panic!("read {}: {e}", f.display()));
                (f, text)
            })
            .collect(),
    }
}

/// The corpus: every spec set of the repository. A directory of cases holds single-file
/// sets and, in its subdirectories, multi-file ones.
fn corpus() -> Vec<SpecSet> {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let root = crate_dir.parent().expect("the workspace");
    let mut sets = vec![
        read(roar_files(&root.join("specs"))),
        read(roar_files(&root.join("examples/shuttle/specs"))),
    ];
    for cases in [
        "tests/golden/ok",
        "tests/golden/err",
        "tests/golden/common",
        "tests/codegen/cases",
    ] {
        let dir = crate_dir.join(cases);
        sets.extend(roar_files(&dir).into_iter().map(|f| read(vec![f])));
        for sub in subdirectories(&dir) {
            let files = roar_files(&sub);
            if !files.is_empty() {
                sets.push(read(files));
            }
            for deeper in subdirectories(&sub) {
                sets.extend(roar_files(&deeper).into_iter().map(|f| read(vec![f])));
            }
        }
    }
    sets.retain(|s| !s.files.is_empty());
    assert!(
        sets.len() > 100,
        "the corpus is missing: {} sets",
        sets.len()
    );
    sets
}

/// What the pipeline made of one input.
#[derive(Debug)]
struct Answer {
    diagnostics: usize,
    generated: Option<usize>,
}

/// The whole pipeline on `set`: check (from memory), and generate when it checks.
fn pipeline(set: SpecSet) -> Answer {
    let roots: Vec<PathBuf> = set.files.iter().map(|(p, _)| p.clone()).collect();
    let loader = move |path: &Path| -> std::io::Result<Vec<u8>> {
        set.files
            .iter()
            .find(|(p, _)| driver::normalize(p) == driver::normalize(path))
            .map(|(_, text)| text.clone())
            .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::NotFound, "not in the input"))
    };
    let outcome = driver::check_spec_set(&roots, &loader).expect("the roots are in memory");
    let generated = outcome.model.as_ref().map(|model| {
        let sources: Vec<String> = outcome
            .db
            .ids()
            .map(|id| outcome.db.get(id).name.clone())
            .collect();
        let header = Header {
            sources: &sources,
            db: &outcome.db,
        };
        // A model that checks must generate: an error here is the generator's bug.
        codegen::generate(model, &header, &RuntimePath::default())
            .unwrap_or_else(|e| panic!("a checked model does not generate: {e}"))
            .len()
    });
    Answer {
        diagnostics: outcome.diagnostics.len(),
        generated,
    }
}

fn cases(default: u32) -> u32 {
    std::env::var("ROAR_FUZZ_CASES")
        .ok()
        .and_then(|n| n.parse().ok())
        .unwrap_or(default)
}

/// Runs `count` mutated inputs; returns how many generated code, and the slowest and
/// hungriest input.
fn fuzz(count: u32) -> (usize, Duration, u64) {
    let corpus = corpus();
    let config = Config {
        cases: count,
        rng_seed: RngSeed::Fixed(0x0046_555a_5a31),
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner = TestRunner::new(config);
    let strategy = (
        0..corpus.len(),
        any::<prop::sample::Index>(),
        0..corpus.len(),
        prop::collection::vec(edit(), 1..3),
    );
    let stats = std::cell::RefCell::new((0usize, Duration::ZERO, 0u64));
    let result = runner.run(&strategy, |(which, file, donor, edits)| {
        let mut set = corpus[which].clone();
        let i = file.index(set.files.len());
        let donor = &corpus[donor].files[0].1;
        for e in &edits {
            apply(&mut set.files[i].1, e, donor);
        }
        let what = format!("{} after {edits:?}", set.files[i].0.display());
        let (answer, took) =
            fuzzing::bounded(&what, TIME_BOUND, MEMORY_BOUND, move || pipeline(set));
        let mut s = stats.borrow_mut();
        s.0 += usize::from(answer.generated.is_some());
        s.1 = s.1.max(took.time);
        s.2 = s.2.max(took.memory.unwrap_or(0));
        prop_assert!(
            answer.generated.is_some() || answer.diagnostics > 0,
            "{what}: neither code nor a diagnostic"
        );
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    stats.into_inner()
}

#[test]
fn every_spec_of_the_corpus_checks_and_generates_within_the_bounds() {
    // The unmutated corpus: the bounds hold with room for the mutated inputs.
    let corpus = corpus();
    let mut generated = Vec::new();
    for (i, set) in corpus.iter().enumerate() {
        let what = format!(
            "{:?}",
            set.files
                .iter()
                .map(|f| f.0.display().to_string())
                .collect::<Vec<_>>()
        );
        let set = set.clone();
        let (answer, took) =
            fuzzing::bounded(&what, TIME_BOUND, MEMORY_BOUND, move || pipeline(set));
        if answer.generated.is_some() {
            generated.push(i);
        }
        eprintln!("{what}: {answer:?} {took:?}");
    }
    // The rover's and the shuttle's, and most of the cases that are not errors.
    assert!(generated.starts_with(&[0, 1]), "{generated:?}");
    assert!(
        generated.len() > 20,
        "only {} spec sets of the corpus generate code",
        generated.len()
    );
}

#[test]
fn mutated_specs_get_an_answer_within_the_bounds() {
    let (generated, slowest, hungriest) = fuzz(cases(BOUNDED_CASES));
    eprintln!(
        "{generated} inputs reached the generator; slowest {slowest:?}, most memory {hungriest} bytes"
    );
    assert!(generated > 0, "no mutated input reached the generator");
}

#[test]
#[ignore = "the long fuzz run: 20,000 inputs (ROAR_FUZZ_CASES to change)"]
fn many_mutated_specs_get_an_answer_within_the_bounds() {
    let (generated, slowest, hungriest) = fuzz(cases(LONG_CASES));
    eprintln!(
        "{generated} inputs reached the generator; slowest {slowest:?}, most memory {hungriest} bytes"
    );
}

/// The bounds are real: an input past its time fails, and so does one that takes more
/// memory than its bound.
#[test]
#[should_panic(expected = "(a hang)")]
fn an_input_past_its_time_bound_fails() {
    fuzzing::bounded("a sleeper", Duration::from_millis(20), MEMORY_BOUND, || {
        std::thread::sleep(Duration::from_secs(2))
    });
}

#[cfg(target_os = "linux")]
#[test]
#[should_panic(expected = "bytes of memory, the bound is")]
fn an_input_past_its_memory_bound_fails() {
    fuzzing::bounded("a hog", TIME_BOUND, 16 << 20, || {
        let hog = vec![1u8; 64 << 20];
        hog.iter().map(|b| u64::from(*b)).sum::<u64>()
    });
}
