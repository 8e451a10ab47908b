//! The runtime's structure, checked (ARCHITECTURE.md, "Invariants"): no module of
//! `runtime/src` imports a module that imports it back, directly or through others (the
//! module graph has no cycle). File sizes are checked for the whole workspace by the
//! root package's `tests/source_files.rs`.
//!
//! A module is a file: `lib.rs` is the crate root, `a/mod.rs` is `a`, `a/b.rs` is
//! `a::b`; inline modules (`mod tests { … }`) belong to their file. Module `m` imports
//! module `n` when a path in `m`'s code, in a `use` tree or in an expression, names `n`
//! or an item of it: `crate::n::…`, `super::…`, `self::…`, or a child module by its
//! name. `crate::logic` and `crate::value` are re-exports of another crate at the root,
//! not modules of `runtime/src`; any other item of the root (`crate::System`) is an
//! import of the root, which imports every module: so a module that uses a re-export
//! of the root instead of its home is caught too. Comments and literals are skipped.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// A module's path below the crate root (`[]` is the root itself).
type Module = Vec<String>;

#[derive(Clone, Debug, PartialEq)]
enum Token {
    Ident(String),
    PathSep,
    Open,
    Close,
    Semi,
    Comma,
    Other,
}

/// The tokens of Rust source, with their lines, comments and literals skipped.
///
/// proc-macro2 lexes the file (as a proc macro would see it), so comments, strings,
/// raw strings, chars and lifetimes are Rust's own; the scan below needs only names,
/// `::`, braces, `;` and `,`. Paths inside macro calls stay visible as tokens, which a
/// parse into syn's tree would hide.
fn tokens(src: &str) -> Vec<(Token, usize)> {
    use proc_macro2::{Delimiter, Spacing, TokenStream, TokenTree};
    fn flatten(stream: TokenStream, out: &mut Vec<(Token, usize)>) {
        let mut trees = stream.into_iter().peekable();
        while let Some(tree) = trees.next() {
            let line = tree.span().start().line;
            match tree {
                TokenTree::Ident(ident) => {
                    let name = ident.to_string();
                    let name = name.strip_prefix("r#").unwrap_or(&name).to_string();
                    out.push((Token::Ident(name), line));
                }
                TokenTree::Punct(p) if p.as_char() == ':' && p.spacing() == Spacing::Joint => {
                    if matches!(trees.peek(), Some(TokenTree::Punct(q)) if q.as_char() == ':') {
                        trees.next();
                        out.push((Token::PathSep, line));
                    } else {
                        out.push((Token::Other, line));
                    }
                }
                TokenTree::Punct(p) => out.push((
                    match p.as_char() {
                        ';' => Token::Semi,
                        ',' => Token::Comma,
                        _ => Token::Other,
                    },
                    line,
                )),
                TokenTree::Literal(_) => {}
                TokenTree::Group(group) => {
                    let (open, close) = match group.delimiter() {
                        Delimiter::Brace => (Some(Token::Open), Some(Token::Close)),
                        Delimiter::None => (None, None),
                        _ => (Some(Token::Other), Some(Token::Other)),
                    };
                    let end = group.span_close().start().line;
                    if let Some(open) = open {
                        out.push((open, line));
                    }
                    flatten(group.stream(), out);
                    if let Some(close) = close {
                        out.push((close, end));
                    }
                }
            }
        }
    }
    let stream: TokenStream = src
        .parse()
        .unwrap_or_else(|e| panic!("a runtime source does not lex as Rust: {e}"));
    let mut out = Vec::new();
    flatten(stream, &mut out);
    out
}

/// The paths of a `use` tree starting at `tokens[i]` (after `use`), and the index of
/// its `;`.
fn use_tree(tokens: &[(Token, usize)], mut i: usize) -> (Vec<Vec<String>>, usize) {
    fn tree(
        tokens: &[(Token, usize)],
        i: &mut usize,
        prefix: &[String],
        out: &mut Vec<Vec<String>>,
    ) {
        let mut path = prefix.to_vec();
        loop {
            match tokens.get(*i).map(|t| &t.0) {
                Some(Token::Ident(name)) if name == "as" => {
                    // `x as y`: the alias names nothing more.
                    *i += 2;
                    out.push(path);
                    return;
                }
                Some(Token::Ident(name)) => {
                    if name != "self" || path.is_empty() {
                        path.push(name.clone());
                    }
                    *i += 1;
                }
                Some(Token::PathSep) => *i += 1,
                Some(Token::Open) => {
                    *i += 1;
                    loop {
                        match tokens.get(*i).map(|t| &t.0) {
                            Some(Token::Close) => {
                                *i += 1;
                                return;
                            }
                            Some(Token::Comma) => *i += 1,
                            None => return,
                            _ => tree(tokens, i, &path, out),
                        }
                    }
                }
                _ => {
                    // `*`, `,`, `}` or `;`: the path ends here.
                    if tokens.get(*i).map(|t| &t.0) == Some(&Token::Other) {
                        *i += 1;
                    }
                    out.push(path);
                    return;
                }
            }
        }
    }
    let mut out = Vec::new();
    tree(tokens, &mut i, &[], &mut out);
    while i < tokens.len() && tokens[i].0 != Token::Semi {
        i += 1;
    }
    (out, i)
}

/// The modules each module imports, with the line of the first reference.
fn imports(sources: &[(Module, String)]) -> BTreeMap<(Module, Module), usize> {
    let modules: BTreeSet<Module> = sources.iter().map(|(m, _)| m.clone()).collect();
    let root = sources.iter().find(|(m, _)| m.is_empty());
    // Names the root brings in from other crates (`pub use roar_logic as logic`).
    let mut external: BTreeSet<String> = BTreeSet::new();
    if let Some((_, src)) = root {
        let toks = tokens(src);
        for (i, (t, _)) in toks.iter().enumerate() {
            if *t == Token::Ident("use".into())
                && matches!(toks.get(i + 1), Some((Token::Ident(_), _)))
            {
                let (paths, _) = use_tree(&toks, i + 1);
                for p in paths {
                    let local = p.first().is_some_and(|f| {
                        ["crate", "self", "super"].contains(&f.as_str())
                            || modules.contains(&vec![f.clone()])
                    });
                    if !local && let Some(last) = p.last() {
                        external.insert(last.clone());
                    }
                }
                if let Some(Token::Ident(alias)) = toks
                    .iter()
                    .skip(i)
                    .take_while(|t| t.0 != Token::Semi)
                    .map(|t| &t.0)
                    .skip_while(|t| **t != Token::Ident("as".into()))
                    .nth(1)
                {
                    external.insert(alias.clone());
                }
            }
        }
    }
    let mut edges = BTreeMap::new();
    for (module, src) in sources {
        let toks = tokens(src);
        // Inline modules open in this file: (name, brace depth inside it).
        let mut inline: Vec<(String, usize)> = Vec::new();
        let mut depth = 0;
        let mut i = 0;
        while i < toks.len() {
            let (tok, line) = &toks[i];
            match tok {
                Token::Open => depth += 1,
                Token::Close => {
                    if inline.last().is_some_and(|(_, d)| *d == depth) {
                        inline.pop();
                    }
                    depth = depth
                        .checked_sub(1)
                        .unwrap_or_else(|| panic!("{}: unbalanced braces", name(module)));
                }
                Token::Ident(kw) if kw == "mod" => {
                    if let (Some((Token::Ident(name), _)), Some((Token::Open, _))) =
                        (toks.get(i + 1), toks.get(i + 2))
                    {
                        inline.push((name.clone(), depth + 1));
                    }
                }
                // `use` followed by a path (not `+ use<…>`, a capture list).
                Token::Ident(kw)
                    if kw == "use" && matches!(toks.get(i + 1), Some((Token::Ident(_), _))) =>
                {
                    let (paths, end) = use_tree(&toks, i + 1);
                    for p in paths {
                        if let Some(to) = resolve(&here(module, &inline), &p, &modules, &external) {
                            edges.entry((module.clone(), to)).or_insert(*line);
                        }
                    }
                    i = end;
                    continue;
                }
                Token::Ident(first)
                    if toks.get(i + 1).map(|t| &t.0) == Some(&Token::PathSep)
                        && (i == 0 || toks[i - 1].0 != Token::PathSep) =>
                {
                    let mut path = vec![first.clone()];
                    let mut j = i + 1;
                    while let (Some((Token::PathSep, _)), Some((Token::Ident(seg), _))) =
                        (toks.get(j), toks.get(j + 1))
                    {
                        path.push(seg.clone());
                        j += 2;
                    }
                    let mut child = here(module, &inline);
                    child.push(first.clone());
                    let relevant = ["crate", "self", "super"].contains(&first.as_str())
                        || modules.contains(&child);
                    if relevant
                        && let Some(to) =
                            resolve(&here(module, &inline), &path, &modules, &external)
                    {
                        edges.entry((module.clone(), to)).or_insert(*line);
                    }
                    i = j;
                    continue;
                }
                _ => {}
            }
            i += 1;
        }
    }
    edges.retain(|(from, to), _| from != to);
    edges
}

/// The module a line of `module` is in, inside the inline modules open there.
fn here(module: &Module, inline: &[(String, usize)]) -> Module {
    let mut m = module.clone();
    m.extend(inline.iter().map(|(n, _)| n.clone()));
    m
}

/// The module (file) that `path`, written in module `here`, names; `None` for another
/// crate's.
fn resolve(
    here: &Module,
    path: &[String],
    modules: &BTreeSet<Module>,
    external: &BTreeSet<String>,
) -> Option<Module> {
    let mut full: Module = match path.first()?.as_str() {
        "crate" => Vec::new(),
        _ => here.clone(),
    };
    let mut rest = path;
    match path[0].as_str() {
        "crate" | "self" => rest = &path[1..],
        "super" => {
            while rest.first().is_some_and(|s| s == "super") {
                full.pop();
                rest = &rest[1..];
            }
        }
        first => {
            let mut child = here.clone();
            child.push(first.to_string());
            if !modules.contains(&child) {
                // A path from another crate (`std::…`, `tokio::…`).
                return None;
            }
        }
    }
    full.extend(rest.iter().cloned());
    let found = (0..=full.len())
        .rev()
        .map(|n| full[..n].to_vec())
        .find(|m| modules.contains(m))?;
    if found.is_empty() && full.first().is_some_and(|f| external.contains(f)) {
        return None;
    }
    Some(found)
}

/// Every cycle of the import graph, as module paths, one per strongly connected set.
fn cycles(edges: &BTreeMap<(Module, Module), usize>) -> Vec<Vec<Module>> {
    let mut next: BTreeMap<&Module, Vec<&Module>> = BTreeMap::new();
    for (from, to) in edges.keys() {
        next.entry(from).or_default().push(to);
    }
    let reaches = |from: &Module, to: &Module| -> Option<Vec<Module>> {
        // A shortest path from `from` to `to` (breadth first).
        let mut came: BTreeMap<&Module, &Module> = BTreeMap::new();
        let mut frontier = vec![from];
        while !frontier.is_empty() {
            let mut more = Vec::new();
            for m in frontier {
                for n in next.get(m).into_iter().flatten() {
                    if *n == to {
                        let mut path = vec![to.clone(), m.clone()];
                        let mut at = m;
                        while at != from {
                            at = came[at];
                            path.push(at.clone());
                        }
                        path.reverse();
                        return Some(path);
                    }
                    if !came.contains_key(n) && *n != from {
                        came.insert(n, m);
                        more.push(*n);
                    }
                }
            }
            frontier = more;
        }
        None
    };
    let mut seen: BTreeSet<Module> = BTreeSet::new();
    let mut out = Vec::new();
    for (from, to) in edges.keys() {
        if seen.contains(from) {
            continue;
        }
        if let Some(back) = reaches(to, from) {
            let mut cycle = vec![from.clone()];
            cycle.extend(back);
            seen.extend(cycle.iter().cloned());
            out.push(cycle);
        }
    }
    out
}

fn name(m: &Module) -> String {
    if m.is_empty() {
        "lib".to_string()
    } else {
        m.join("::")
    }
}

/// The modules of `runtime/src`, with their text.
fn runtime_sources() -> Vec<(Module, String, String)> {
    fn walk(dir: &Path, prefix: &Module, out: &mut Vec<(Module, String, String)>) {
        let mut entries: Vec<_> = std::fs::read_dir(dir)
            .expect("runtime/src is readable")
            .map(|e| e.expect("a directory entry").path())
            .collect();
        entries.sort();
        for path in entries {
            let stem = path
                .file_stem()
                .and_then(|s| s.to_str())
                .expect("a UTF-8 file name")
                .to_string();
            if path.is_dir() {
                let mut m = prefix.clone();
                m.push(stem);
                walk(&path, &m, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let mut m = prefix.clone();
                if !(stem == "mod" || (prefix.is_empty() && stem == "lib")) {
                    m.push(stem);
                }
                let text = std::fs::read_to_string(&path).expect("a readable source");
                out.push((m, path.display().to_string(), text));
            }
        }
    }
    let mut out = Vec::new();
    walk(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("src"),
        &Vec::new(),
        &mut out,
    );
    out
}

#[test]
fn no_module_of_the_runtime_imports_one_that_imports_it_back() {
    let sources: Vec<(Module, String)> = runtime_sources()
        .into_iter()
        .map(|(m, _, text)| (m, text))
        .collect();
    assert!(sources.len() > 10, "runtime/src has its modules");
    let edges = imports(&sources);
    // The check sees what it must: a few imports every version of the runtime has.
    for (from, to) in [
        ("lib", "system"),
        ("system", "model"),
        ("context", "constraint"),
    ] {
        let m = |s: &str| -> Module {
            if s == "lib" {
                Vec::new()
            } else {
                s.split("::").map(String::from).collect()
            }
        };
        assert!(
            edges.contains_key(&(m(from), m(to))),
            "{from} imports {to}: the scan missed it"
        );
    }
    let found = cycles(&edges);
    let described: Vec<String> = found
        .iter()
        .map(|cycle| {
            let steps: Vec<String> = cycle
                .windows(2)
                .map(|w| {
                    let line = edges[&(w[0].clone(), w[1].clone())];
                    format!("{} (line {line}) imports {}", name(&w[0]), name(&w[1]))
                })
                .collect();
            steps.join(", ")
        })
        .collect();
    assert!(
        found.is_empty(),
        "import cycles in runtime/src:\n{}",
        described.join("\n")
    );
}

/// The scan itself, on sources made up for it: what it must see, and what it must not.
#[test]
fn the_scan_finds_imports_in_use_trees_and_paths_and_skips_comments_and_strings() {
    let m = |s: &str| -> Module { s.split("::").map(String::from).collect() };
    let sources = vec![
        (
            Vec::new(),
            "mod a; mod b; mod c; pub use roar_logic as logic; pub use a::X;".to_string(),
        ),
        (
            m("a"),
            "use crate::{b::{self, Y}, logic::Z};\n// use crate::c;\nfn f() { let s = \"crate::c::W\"; }"
                .to_string(),
        ),
        (m("b"), "fn g() -> super::c::T { todo() }".to_string()),
        (
            m("c"),
            "#[cfg(test)] mod tests { use super::*; }\nfn h() { crate::a::f(); }".to_string(),
        ),
    ];
    let edges = imports(&sources);
    let pairs: BTreeSet<(String, String)> = edges
        .keys()
        .map(|(from, to)| (name(from), name(to)))
        .collect();
    let expected: BTreeSet<(String, String)> = [("lib", "a"), ("a", "b"), ("b", "c"), ("c", "a")]
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    assert_eq!(pairs, expected);
    let found = cycles(&edges);
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(
        found[0].iter().map(name).collect::<Vec<_>>(),
        vec!["a", "b", "c", "a"]
    );
}
