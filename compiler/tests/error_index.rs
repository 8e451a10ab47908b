//! `docs/DIAGNOSTICS.md` is the error index: one `### CODE: title` entry per code of the
//! table, in table order, with the table's title. This keeps the two from drifting.

use roarc::diagnostics::Code;

#[test]
fn the_error_index_has_one_entry_per_code_in_table_order() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/DIAGNOSTICS.md");
    let text = std::fs::read_to_string(path).expect("docs/DIAGNOSTICS.md");
    let entries: Vec<String> = text
        .lines()
        .filter_map(|l| l.strip_prefix("### "))
        .map(str::to_string)
        .collect();
    let expected: Vec<String> = Code::ALL
        .iter()
        .map(|c| format!("{}: {}", c.as_str(), c.title()))
        .collect();
    assert_eq!(entries, expected);
}
