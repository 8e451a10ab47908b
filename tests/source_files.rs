//! No source file of the workspace is over 1,000 lines (ARCHITECTURE.md, invariants):
//! a file that grows past it is split by job, as `agent/` or `closure/` were. Tests,
//! fixtures and generated code are exempt: they are read a case at a time.

use std::path::{Path, PathBuf};

const MAX_LINES: usize = 1000;

/// The folders whose `.rs` files are source: every crate's `src/`, and the examples.
const SOURCE_ROOTS: &[&str] = &[
    "src",
    "compiler/src",
    "logic/src",
    "runtime/src",
    "codegen-cases/src",
    "examples",
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name();
        let is_test = name == "tests" || name == "tests.rs" || name == "target";
        if path.is_dir() && !is_test {
            rust_files(&path, out);
        } else if !is_test && path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn no_source_file_is_over_1000_lines() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in SOURCE_ROOTS {
        rust_files(&root.join(dir), &mut files);
    }
    assert!(
        files.iter().any(|f| f.ends_with("runtime/src/lib.rs")),
        "the walk must find the crates' sources"
    );
    let long: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let lines = std::fs::read_to_string(f).ok()?.lines().count();
            (lines > MAX_LINES).then(|| format!("{}: {lines} lines", f.display()))
        })
        .collect();
    assert!(long.is_empty(), "split these files by job: {long:#?}");
}
