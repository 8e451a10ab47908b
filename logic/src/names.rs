//! The nearest name, for "did you mean" hints: one rule for the compiler's diagnostics
//! and the runtime's refusals of a misspelt agent, variable or field, so that both
//! suggest the same name for the same typo.

/// The candidate closest to `name` by edit distance (Damerau-Levenshtein: a swap of two
/// letters is one edit), ties to the smallest in byte order; `None` when nothing is
/// close enough to be a plausible typo: at most one edit per three characters (at
/// least one), or the same name in another case. `name` itself is never suggested.
pub fn nearest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (name.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .filter(|c| *c != name)
        .map(|c| (strsim::damerau_levenshtein(name, c), c))
        .filter(|(d, c)| *d <= limit || c.eq_ignore_ascii_case(name))
        .min_by(|a, b| a.0.cmp(&b.0).then_with(|| a.1.cmp(b.1)))
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::nearest;

    #[test]
    fn suggests_a_plausible_typo_and_nothing_far() {
        let vars = ["holding", "open", "stage"];
        assert_eq!(nearest("holdng", vars), Some("holding"));
        assert_eq!(nearest("stgae", vars), Some("stage"), "a swap is one edit");
        assert_eq!(nearest("HOLDING", vars), Some("holding"), "another case");
        assert_eq!(nearest("speed", vars), None, "too far to be a typo");
        assert_eq!(nearest("open", vars), None, "the name itself");
        assert_eq!(nearest("ab", ["ac", "ab"]), Some("ac"));
        assert_eq!(nearest("x", ["b", "a"]), Some("a"), "ties by byte order");
    }
}
