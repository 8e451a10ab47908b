//! The static constraint graph of a spec set: which agent's recipes constrain which
//! agent, as Graphviz DOT.
//!
//! It is read off the checked model ([`crate::model::Recipe::constrains`]), so it shows
//! what the specs *can* ask at run time, not what a run did (the runtime's recorder
//! rebuilds that). Nodes are agents in declaration order; one edge per (from, to) pair,
//! labelled with the recipes that make it, so the text is deterministic and diffable.

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::model::{AgentId, Model};

/// The graph as DOT text.
pub fn to_dot(model: &Model) -> String {
    let mut out = String::from("digraph constraints {\n    rankdir=TB;\n    node [shape=box];\n");
    for agent in &model.agents {
        let _ = writeln!(out, "    {};", quoted(&agent.name));
    }
    // (from, to) -> recipes, sorted by ids: declaration order.
    let mut edges: BTreeMap<(AgentId, AgentId), Vec<&str>> = BTreeMap::new();
    for (i, agent) in model.agents.iter().enumerate() {
        for recipe in &agent.recipes {
            for &to in &recipe.constrains {
                edges
                    .entry((AgentId::from_index(i), to))
                    .or_default()
                    .push(&recipe.name);
            }
        }
    }
    for ((from, to), recipes) in edges {
        let _ = writeln!(
            out,
            "    {} -> {} [label={}];",
            quoted(&model.agent(from).name),
            quoted(&model.agent(to).name),
            quoted(&recipes.join("\\n")),
        );
    }
    out.push_str("}\n");
    out
}

/// A DOT string literal (names like `3DMap` are not DOT identifiers).
fn quoted(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}
