//! Bad input never panics and never hangs: random token soup, mutated golden files,
//! pathological nesting and broken encodings all go through the whole pipeline (lexer,
//! parser, checker) and come out as an answer, with diagnostics where they are due.
//!
//! The property tests use a fixed seed so that a failure reproduces, and case counts
//! that keep this file well under a minute in a debug build.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use roarc::diagnostics::{Code, render};
use roarc::driver::{self, CheckOutcome};

/// The default stack of a test thread: deep input must not need more.
const TEST_STACK: usize = 2 << 20;

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x0052_4f41_5221),
        failure_persistence: None,
        ..Config::default()
    }
}

/// Runs the whole pipeline on a thread with the default test stack, so that a stack
/// overflow shows up here exactly as it would for a user.
fn check_on_small_stack(bytes: Vec<u8>) -> CheckOutcome {
    std::thread::Builder::new()
        .stack_size(TEST_STACK)
        .spawn(move || driver::check_text("fuzz.roar", &bytes))
        .expect("spawn the checking thread")
        .join()
        .expect("the pipeline must not panic")
}

/// Every token of the language (LANGUAGE.md §2), and names of the paper's style.
const TOKENS: &[&str] = &[
    "agent",
    "task",
    "recipe",
    "struct",
    "newtype",
    "enum",
    "opaque",
    "action",
    "rules",
    "import",
    "make",
    "ensure",
    "wait",
    "assert",
    "abort",
    "let",
    "set",
    "fail",
    "true",
    "false",
    "none",
    "failure",
    "pre",
    "post",
    "body",
    "prefer",
    "end",
    "controllable",
    "readable",
    "private",
    "errors",
    "Pre",
    "Post",
    "Body",
    "bool",
    "int",
    "double",
    "string",
    "identifier",
    "{",
    "}",
    "{{",
    "}}",
    "(",
    ")",
    ";",
    ",",
    ":",
    "::",
    ".",
    "=",
    "==",
    "!=",
    "<",
    "<=",
    ">",
    ">=",
    "+",
    "-",
    "*",
    "/",
    "!",
    "&&",
    "||",
    "|-",
    "42",
    "0.5",
    "1.0e-3",
    "3e5",
    "\"stereo\"",
    "\"a\\\"b\"",
    "\"bad\\q\"",
    "\"open",
    "// comment\n",
    "/* c /* nested */ */",
    "/* open",
    "3DMap",
    "2DPath",
    "pos",
    "current",
    "goal",
    "threshold",
    "isEmpty",
    "lastMerged",
    "distance",
    "point",
    "dist",
    "x",
    "A",
    "B",
    "3DPath_reach_goal",
    "Path_not_found",
    "@",
    "#",
    "\u{e9}",
    "\n",
];

fn token_soup() -> impl Strategy<Value = String> {
    prop::collection::vec(prop::sample::select(TOKENS), 0..200).prop_map(|t| t.join(" "))
}

/// A realistic skeleton with holes filled by soup: gets past the first lines so that the
/// parser's recovery and the checker see broken input inside well-formed items.
fn soup_in_a_recipe() -> impl Strategy<Value = String> {
    (token_soup(), token_soup()).prop_map(|(pre, body)| {
        format!(
            "nav = agent {{ readable = {{ double threshold = 1.0; }} }}\n\
             go = task {{ post = {{{{threshold > 0.0}}}} }}\n\
             drive = recipe {{ Pre = {{{{ {pre} }}}} Post = {{{{threshold > 0.0}}}} body = {{ {body} }} }}\n"
        )
    })
}

fn golden_files() -> Vec<Vec<u8>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let mut files = Vec::new();
    for dir in ["ok", "err", "common"] {
        collect(&root.join(dir), &mut files);
    }
    files.sort();
    assert!(files.len() > 60, "the golden files are missing");
    files
        .iter()
        .map(|f| std::fs::read(f).expect("read a golden file"))
        .collect()
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("list a golden directory") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            collect(&path, out);
        } else if path.extension().is_some_and(|e| e == "roar") {
            out.push(path);
        }
    }
}

/// One edit of a file: positions are fractions of its length so that one strategy fits
/// files of every size.
#[derive(Clone, Debug)]
enum Mutation {
    Delete { at: f64, len: usize },
    Duplicate { at: f64, len: usize },
    Swap { a: f64, b: f64, len: usize },
    InsertToken { at: f64, token: &'static str },
    InsertBytes { at: f64, bytes: Vec<u8> },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let at = 0.0..1.0f64;
    prop_oneof![
        (at.clone(), 1..40usize).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (at.clone(), 1..80usize).prop_map(|(at, len)| Mutation::Duplicate { at, len }),
        (at.clone(), 0.0..1.0f64, 1..30usize).prop_map(|(a, b, len)| Mutation::Swap { a, b, len }),
        (at.clone(), prop::sample::select(TOKENS))
            .prop_map(|(at, token)| Mutation::InsertToken { at, token }),
        (at, prop::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(at, bytes)| Mutation::InsertBytes { at, bytes }),
    ]
}

fn position(text: &[u8], at: f64) -> usize {
    ((text.len() as f64) * at) as usize
}

fn apply(text: &mut Vec<u8>, m: &Mutation) {
    match m {
        Mutation::Delete { at, len } => {
            let start = position(text, *at);
            let end = (start + len).min(text.len());
            text.drain(start..end);
        }
        Mutation::Duplicate { at, len } => {
            let start = position(text, *at);
            let end = (start + len).min(text.len());
            let copy = text[start..end].to_vec();
            text.splice(end..end, copy);
        }
        Mutation::Swap { a, b, len } => {
            let (a, b) = (position(text, *a), position(text, *b));
            let (first, second) = (a.min(b), a.max(b));
            let len = (*len).min(second - first).min(text.len() - second);
            let (head, tail) = text.split_at_mut(second);
            head[first..first + len].swap_with_slice(&mut tail[..len]);
        }
        Mutation::InsertToken { at, token } => {
            let start = position(text, *at);
            text.splice(start..start, format!(" {token} ").into_bytes());
        }
        Mutation::InsertBytes { at, bytes } => {
            let start = position(text, *at);
            text.splice(start..start, bytes.iter().copied());
        }
    }
}

/// Whatever the input, every label points inside its file, on character boundaries, and
/// every diagnostic renders, for people and for tools.
fn assert_spans_inside(outcome: &CheckOutcome) {
    for d in &outcome.diagnostics {
        let text = render::to_string(&outcome.db, d);
        // The location line is codespan's: the fallback for a span outside its file has none.
        assert!(
            text.contains(d.code.as_str()) && text.contains("┌─"),
            "{text}"
        );
        let json: serde_json::Value = serde_json::from_str(&render::to_json(&outcome.db, d))
            .expect("a diagnostic renders as one JSON object");
        assert_eq!(json["code"], d.code.as_str());
        for label in std::iter::once(&d.primary).chain(&d.secondary) {
            let span = label.span;
            assert!((span.file as usize) < outcome.db.len(), "{d:?}");
            let text = &outcome.db.get(span.file).text;
            assert!(
                span.start <= span.end && text.get(span.range()).is_some(),
                "{d:?}"
            );
        }
    }
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn token_soup_never_panics(soup in token_soup()) {
        assert_spans_inside(&driver::check_text("soup.roar", soup.as_bytes()));
    }

    #[test]
    fn soup_inside_a_recipe_never_panics(spec in soup_in_a_recipe()) {
        let outcome = driver::check_text("soup.roar", spec.as_bytes());
        assert_spans_inside(&outcome);
    }
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn mutated_golden_files_never_panic(
        pick in any::<prop::sample::Index>(),
        mutations in prop::collection::vec(mutation(), 1..6),
    ) {
        thread_local!(static FILES: Vec<Vec<u8>> = golden_files());
        let mut text = FILES.with(|files| pick.get(files).clone());
        for m in &mutations {
            apply(&mut text, m);
        }
        assert_spans_inside(&driver::check_text("mutant.roar", &text));
    }
}

fn condition_spec(condition: &str) -> Vec<u8> {
    format!(
        "watchdog = agent {{ readable = {{ int beats = 0; }} }}\n\
         alive = task {{ post = {{{{ {condition} }}}} }}\n"
    )
    .into_bytes()
}

/// Deep input is either accepted or refused as too deep (E0103); the only other thing
/// the condition specs may draw is the warning that their task has no recipe.
fn assert_answer_or_too_deep(outcome: &CheckOutcome) {
    let codes: Vec<Code> = outcome.diagnostics.iter().map(|d| d.code).collect();
    assert!(
        codes
            .iter()
            .all(|c| matches!(c, Code::NestingTooDeep | Code::TaskWithoutRecipe)),
        "{codes:?}"
    );
}

#[test]
fn twenty_thousand_nested_parentheses_get_an_answer() {
    let n = 20_000;
    let condition = format!("{}beats > 0{}", "(".repeat(n), ")".repeat(n));
    assert_answer_or_too_deep(&check_on_small_stack(condition_spec(&condition)));
    // Parentheses around every operand nest the tree itself, and that is refused.
    let nested = format!("{}beats{}", "(beats + ".repeat(n), ")".repeat(n));
    let outcome = check_on_small_stack(condition_spec(&format!("{nested} > 0")));
    assert!(
        outcome
            .diagnostics
            .iter()
            .any(|d| d.code == Code::NestingTooDeep)
    );
    assert_answer_or_too_deep(&outcome);
}

#[test]
fn twenty_thousand_unclosed_parentheses_end() {
    let outcome = check_on_small_stack(condition_spec(&"(".repeat(20_000)));
    assert!(outcome.has_errors());
}

#[test]
fn an_expression_of_fifty_thousand_terms_gets_an_answer() {
    let sum = vec!["beats"; 50_000].join(" + ");
    assert_answer_or_too_deep(&check_on_small_stack(condition_spec(&format!("{sum} > 0"))));
    let conjunction = vec!["beats > 0"; 50_000].join(" && ");
    assert_answer_or_too_deep(&check_on_small_stack(condition_spec(&conjunction)));
}

#[test]
fn fifty_thousand_nested_negations_and_blocks_end() {
    let nots = format!("{}true", "!".repeat(50_000));
    assert!(check_on_small_stack(condition_spec(&nots)).has_errors());
    let blocks = format!("{}{}", "{".repeat(20_000), "}".repeat(20_000));
    assert!(check_on_small_stack(blocks.into_bytes()).has_errors());
}

#[test]
fn invalid_utf8_is_reported_at_the_first_bad_byte_and_the_rest_is_checked() {
    let mut bytes = b"// cam".to_vec();
    bytes.push(0xe9);
    bytes.extend_from_slice(b"ra\nstereo = agent { readable = { doubel gain = 1.0; } }\n");
    let outcome = check_on_small_stack(bytes);
    let first = &outcome.diagnostics[0];
    assert_eq!(
        (first.code, first.primary.span.start),
        (Code::InvalidUtf8, 6)
    );
    // The file is still checked past the bad byte.
    assert!(
        outcome
            .diagnostics
            .iter()
            .any(|d| d.code == Code::UnknownType)
    );
}

#[test]
fn nul_bytes_are_reported() {
    let outcome =
        check_on_small_stack(b"stereo = agent {\0 readable = { double gain; } }\n".to_vec());
    let nul = outcome
        .diagnostics
        .iter()
        .find(|d| d.code == Code::NulByte)
        .expect("E0002");
    assert_eq!(nul.primary.span.start, 16);
}

#[test]
fn arbitrary_bytes_never_panic() {
    // Every single byte value, alone and inside a spec, through the whole pipeline.
    for b in 0..=255u8 {
        check_on_small_stack(vec![b]);
        let mut spec = condition_spec("beats > 0");
        spec.insert(30, b);
        check_on_small_stack(spec);
    }
}
