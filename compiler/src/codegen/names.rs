//! Rust names for spec names.
//!
//! Spec names follow the paper (`3DMap`, `isEmpty`, `Path_not_found`) and may be Rust
//! keywords (`move`, `type`); Rust wants `UpperCamel` types and `snake_case` values. The
//! mapping converts the case, makes a name that starts with a digit valid by a leading
//! `_`, turns keywords into raw identifiers, and, because two spec names can map to one
//! Rust name (`3DPath_reach_goal` and `3dPath_reach_goal`), gives each namespace a
//! [`Namespace`] that hands out names in declaration order and suffixes a taken one
//! (`_2`, `_3`, ...). Same spec, same names: the output stays deterministic.

use std::collections::BTreeSet;

use proc_macro2::{Ident, Span};

/// Words Rust reserves: a spec name equal to one of them becomes `r#name`.
const KEYWORDS: &[&str] = &[
    "abstract", "as", "async", "await", "become", "box", "break", "const", "continue", "do", "dyn",
    "else", "enum", "extern", "false", "final", "fn", "for", "gen", "if", "impl", "in", "let",
    "loop", "macro", "match", "mod", "move", "mut", "override", "priv", "pub", "ref", "return",
    "static", "struct", "trait", "true", "try", "type", "typeof", "unsafe", "unsized", "use",
    "virtual", "where", "while", "yield",
];

/// Keywords that cannot be raw identifiers: they get a trailing `_` instead.
const NOT_RAW: &[&str] = &["self", "Self", "super", "crate", "_"];

/// `isEmpty` → `is_empty`, `3DPath_reach_goal` → `3dpath_reach_goal`, `Path_not_found`
/// → `path_not_found`. A capital starts a word unless it follows a capital or a digit,
/// so acronyms stay one word (`lastMerged3D` → `last_merged3d`).
pub fn snake_case(name: &str) -> String {
    let mut out = String::with_capacity(name.len() + 4);
    let mut prev: Option<char> = None;
    for c in name.chars() {
        if c.is_ascii_uppercase() {
            if prev.is_some_and(|p| p.is_ascii_lowercase()) {
                out.push('_');
            }
            out.push(c.to_ascii_lowercase());
        } else {
            out.push(c);
        }
        prev = Some(c);
    }
    out
}

/// `point` → `Point`, `Path_not_found` → `PathNotFound`, `3DMap` → `3DMap`: the first
/// letter of each `_`-separated word is capitalised, the rest kept.
pub fn upper_camel(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for word in name.split('_').filter(|w| !w.is_empty()) {
        let mut chars = word.chars();
        if let Some(first) = chars.next() {
            out.push(first.to_ascii_uppercase());
            out.extend(chars);
        }
    }
    if out.is_empty() {
        name.to_string()
    } else {
        out
    }
}

/// A valid Rust identifier for `name`: characters outside `[A-Za-z0-9_]` (which the
/// lexer never produces) become `_`, a leading digit gets a leading `_`, and an empty
/// name becomes `_unnamed`.
fn valid(name: &str) -> String {
    let mut out: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if out.is_empty() {
        out.push_str("_unnamed");
    } else if out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert(0, '_');
    }
    out
}

/// The identifier token for a name produced by this module.
pub fn ident(name: &str) -> Ident {
    match name.strip_prefix("r#") {
        Some(raw) => Ident::new_raw(raw, Span::call_site()),
        None => Ident::new(name, Span::call_site()),
    }
}

/// A set of Rust names in use, in one Rust namespace (a module's types, a struct's
/// fields, a function's locals).
#[derive(Clone, Debug, Default)]
pub struct Namespace {
    taken: BTreeSet<String>,
    /// `UpperCamel` names take a bare number as suffix (`Domain2`), others `_2`.
    camel: bool,
}

impl Namespace {
    /// A namespace where `reserved` (generated items, prelude names) are already taken.
    pub fn with_reserved(reserved: &[&str]) -> Self {
        Namespace {
            taken: reserved.iter().map(|s| s.to_string()).collect(),
            camel: false,
        }
    }

    /// A namespace of `UpperCamel` names (types, variants), where `Self` is taken.
    pub fn camel(reserved: &[&str]) -> Self {
        let mut ns = Namespace::with_reserved(reserved);
        ns.taken.insert("Self".to_string());
        ns.camel = true;
        ns
    }

    /// Claims the Rust name for `wanted` (already case-converted): valid, not a keyword
    /// problem, and not taken; a taken name gets the first free `_N` suffix.
    pub fn claim(&mut self, wanted: &str) -> String {
        let base = valid(wanted);
        let mut candidate = base.clone();
        let mut n = 2;
        while self.taken.contains(&candidate) {
            candidate = if self.camel {
                format!("{base}{n}")
            } else {
                format!("{base}_{n}")
            };
            n += 1;
        }
        self.taken.insert(candidate.clone());
        if NOT_RAW.contains(&candidate.as_str()) {
            let mut fixed = format!("{candidate}_");
            while self.taken.contains(&fixed) {
                fixed.push('_');
            }
            self.taken.insert(fixed.clone());
            return fixed;
        }
        if KEYWORDS.contains(&candidate.as_str()) {
            return format!("r#{candidate}");
        }
        candidate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn case_conversion_follows_rust_conventions() {
        assert_eq!(snake_case("isEmpty"), "is_empty");
        assert_eq!(snake_case("3DPath_reach_goal"), "3dpath_reach_goal");
        assert_eq!(snake_case("lastMerged"), "last_merged");
        assert_eq!(upper_camel("point"), "Point");
        assert_eq!(upper_camel("Path_not_found"), "PathNotFound");
        assert_eq!(upper_camel("3DMap"), "3DMap");
    }

    #[test]
    fn claimed_names_are_valid_identifiers_and_never_collide() {
        let mut types = Namespace::camel(&["Domain"]);
        assert_eq!(types.claim("Domain"), "Domain2");
        assert_eq!(types.claim("Self"), "Self2");
        let mut ns = Namespace::with_reserved(&[]);
        assert_eq!(ns.claim("3dpath_reach_goal"), "_3dpath_reach_goal");
        assert_eq!(ns.claim("3dpath_reach_goal"), "_3dpath_reach_goal_2");
        assert_eq!(ns.claim("move"), "r#move");
        assert_eq!(ns.claim("self"), "self_");
        for name in ["Domain2", "_3dpath_reach_goal", "r#move", "self_"] {
            let _ = ident(name);
        }
    }
}
