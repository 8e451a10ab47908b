//! The golden cases: `golden/ok` must check without error, `golden/err` with at least
//! one, together they must produce every diagnostic code, and each case's source and
//! rendered diagnostics are pinned by an insta snapshot in `golden/snapshots` (all under
//! `compiler/tests/`). The `ok` cases are also compiled against the runtime, and run, by
//! the workspace's test-only crate `codegen-cases/`.
//!
//! A case is a `.roar` file or a directory of them (a spec set of several files). Files
//! are loaded through an in-memory-style loader rooted at `golden/`, so that file names in
//! the snapshots are short and the same on every machine (`err/x.roar`,
//! `common/pos.roar`). Files of `golden/common` are the rover's agents that the cases
//! share and import; a snapshot names them (`(shared, imported)`) but does not repeat
//! their text.
//!
//! New or changed snapshots are blessed with `INSTA_UPDATE=always cargo test -p roarc
//! --test golden` (insta never writes them under `CI=true`), then reviewed.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use roarc::diagnostics::{Code, render};
use roarc::driver::{self, CheckOutcome, fs};

fn golden_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Expect {
    Ok,
    Err,
}

impl Expect {
    fn dir(self) -> &'static str {
        match self {
            Expect::Ok => "ok",
            Expect::Err => "err",
        }
    }
}

/// One case: its name (`err/two_agents`), what it must give, and its files relative to
/// the golden root.
struct Case {
    name: String,
    expect: Expect,
    files: Vec<PathBuf>,
}

fn cases() -> Vec<Case> {
    let root = golden_root();
    let mut cases = Vec::new();
    for expect in [Expect::Ok, Expect::Err] {
        let dir = root.join(expect.dir());
        let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
            .map(|entry| entry.expect("a directory entry").path())
            .filter(|p| p.is_dir() || p.extension().is_some_and(|e| e == "roar"))
            .collect();
        entries.sort();
        for entry in entries {
            let files = fs::collect_spec_files(std::slice::from_ref(&entry))
                .expect("the golden files are readable")
                .into_iter()
                .map(|f| {
                    f.strip_prefix(&root)
                        .expect("under the golden root")
                        .to_path_buf()
                })
                .collect();
            let stem = entry.file_stem().expect("a file name").to_string_lossy();
            cases.push(Case {
                name: format!("{}/{stem}", expect.dir()),
                expect,
                files,
            });
        }
    }
    cases
}

fn run(case: &Case) -> CheckOutcome {
    run_with(case, 1)
}

fn run_with(case: &Case, jobs: usize) -> CheckOutcome {
    let root = golden_root();
    let loader = |path: &Path| std::fs::read(root.join(path));
    driver::check_spec_set_with(&case.files, &loader, driver::CheckOptions { jobs })
        .unwrap_or_else(|e| panic!("case {}: {e}", case.name))
}

/// The snapshot body: every file of the case with its text, the common files it
/// imported by name, then every diagnostic rendered plain and the summary line.
fn snapshot(outcome: &CheckOutcome) -> String {
    let mut out = String::new();
    for id in outcome.db.ids() {
        let file = outcome.db.get(id);
        if file.name.starts_with("common/") {
            out.push_str(&format!("── {} (shared, imported) ──\n", file.name));
        } else {
            out.push_str(&format!("── {} ──\n{}", file.name, file.text));
            if !file.text.ends_with('\n') {
                out.push('\n');
            }
        }
    }
    out.push_str("── diagnostics ──\n");
    for d in &outcome.diagnostics {
        out.push_str(&render::to_string(&outcome.db, d));
    }
    match render::summary(outcome.error_count(), outcome.warning_count()) {
        Some(line) => out.push_str(&line),
        None => out.push_str("(none)"),
    }
    out.push('\n');
    visible_controls(&out)
}

/// NUL, CR and other control characters, and the invisible byte-order mark (the lexical
/// cases have all of them), written as escapes, so that snapshots stay text a reviewer
/// can read.
fn visible_controls(text: &str) -> String {
    text.chars()
        .map(|c| match c {
            '\n' | '\t' => c.to_string(),
            c if c.is_control() || c == '\u{feff}' => c.escape_unicode().to_string(),
            c => c.to_string(),
        })
        .collect()
}

#[test]
fn golden_cases() {
    let cases = cases();
    let mut wrong = Vec::new();
    let mut produced = BTreeSet::new();
    let mut outcomes = Vec::new();
    for case in &cases {
        let outcome = run(case);
        produced.extend(outcome.diagnostics.iter().map(|d| d.code));
        // The CLI parses on several threads: the outcome must not depend on it.
        let parallel = run_with(case, 3);
        if parallel.diagnostics != outcome.diagnostics {
            wrong.push(format!("{} differs when parsed on 3 threads", case.name));
        }
        match (case.expect, outcome.has_errors()) {
            (Expect::Ok, true) => wrong.push(format!("{} must check without error", case.name)),
            (Expect::Err, false) => wrong.push(format!("{} must give an error", case.name)),
            _ => {}
        }
        outcomes.push(outcome);
    }
    assert!(
        wrong.is_empty(),
        "golden cases with the wrong verdict:\n{}",
        wrong.join("\n")
    );

    let missing: Vec<&str> = Code::ALL
        .iter()
        .filter(|c| !produced.contains(c))
        .map(|c| c.as_str())
        .collect();
    assert!(
        missing.is_empty(),
        "codes that no golden case produces: {}",
        missing.join(", ")
    );
    let err_cases = cases.iter().filter(|c| c.expect == Expect::Err).count();
    assert!(err_cases >= 60, "only {err_cases} err cases");

    for (case, outcome) in cases.iter().zip(&outcomes) {
        insta::with_settings!({
            snapshot_path => "golden/snapshots",
            prepend_module_to_snapshot => false,
            omit_expression => true,
            description => format!("roarc check {}", case.name),
        }, {
            insta::assert_snapshot!(case.name.replace('/', "__"), snapshot(outcome));
        });
    }
}

/// The paper's Listing 2 as printed: the stray `}` after `Post` is the first thing
/// reported, exactly there.
#[test]
fn printed_listing2_is_rejected_at_the_stray_brace() {
    let case = cases()
        .into_iter()
        .find(|c| c.name == "err/listing2_as_printed")
        .expect("the printed Listing 2 is a golden case");
    let outcome = run(&case);
    let file = outcome.db.get(0);
    let before = "goalThreshold }}\n  ";
    let stray = file
        .text
        .find(&format!("{before}}}\n  body"))
        .expect("the printed layout")
        + before.len();
    let first = outcome.diagnostics.first().expect("a diagnostic");
    assert!(first.is_error());
    assert_eq!(
        (first.primary.span.file, first.primary.span.start as usize),
        (0, stray),
        "first diagnostic: {}",
        render::to_string(&outcome.db, first)
    );
    assert_eq!(file.line_col(stray), (20, 3));
}

/// Imports are loaded once, whatever the paths that lead to them.
#[test]
fn a_file_imported_by_several_paths_is_loaded_once() {
    let case = cases()
        .into_iter()
        .find(|c| c.name == "ok/imports_once")
        .expect("the imports_once case");
    let outcome = run(&case);
    let names: Vec<&str> = outcome
        .db
        .ids()
        .map(|id| outcome.db.get(id).name.as_str())
        .collect();
    let geo = names.iter().filter(|n| n.ends_with("geo.roar")).count();
    assert_eq!(geo, 1, "files loaded: {names:?}");
    assert!(!outcome.has_errors());
}
