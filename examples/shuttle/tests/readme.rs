//! The README's "Using roarc in your own crate" shows this crate's three files as they
//! are: the section is tested by this test, so it cannot drift from a crate that builds
//! and runs.

use std::path::Path;

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn the_readme_section_holds_this_crates_cargo_toml_build_rs_and_main_rs() {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = read(&here.join("../../README.md"));
    let section = readme
        .split("\n## Using roarc in your own crate\n")
        .nth(1)
        .expect("README.md has the section")
        .split("\n## ")
        .next()
        .unwrap_or_default();
    for (file, fence) in [
        ("Cargo.toml", "```toml\n"),
        ("build.rs", "```rust\n"),
        ("src/main.rs", "```rust\n"),
    ] {
        let text = read(&here.join(file));
        let block = format!("{fence}{text}```");
        assert!(
            section.contains(&block),
            "the section shows examples/shuttle/{file} as it is; expected the block:\n{block}"
        );
    }
}
