//! The Rust names generated for each spec item, for `roarc build --list`: what a user
//! writes in their crate without opening the generated file.
//!
//! It reads the same `Names` the generator emits, decided once for the whole module,
//! so the list cannot drift from the code.

use super::Names;
use crate::model::{Model, TypeKind};

/// One spec item and the Rust items generated for it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    /// How deep it sits: 0 for the domain and agents, 1 for what an agent holds.
    pub depth: usize,
    /// The item as the spec names it: `agent pos`, `action goto`.
    pub spec: String,
    /// The Rust paths, relative to the generated module.
    pub rust: Vec<String>,
}

/// Every spec item of `model` with its Rust names, in declaration order.
pub fn entries(model: &Model) -> Vec<Entry> {
    let names = Names::new(model);
    let top = |spec: String, rust: Vec<String>| Entry {
        depth: 0,
        spec,
        rust,
    };
    let inner = |spec: String, rust: Vec<String>| Entry {
        depth: 1,
        spec,
        rust,
    };
    let mut out = Vec::new();
    for (i, def) in model.types.iter().enumerate() {
        let ty = names.types[i].to_string();
        let kind = match &def.kind {
            TypeKind::Struct { .. } => "struct",
            TypeKind::Newtype { .. } => "newtype",
            TypeKind::Enum { .. } => "enum",
            TypeKind::Opaque => "opaque",
        };
        let mut rust = vec![ty.clone()];
        if let Some(terms) = &names.field_terms[i] {
            rust.push(terms.to_string());
        }
        out.push(top(format!("{kind} {}", def.name), rust));
        if let TypeKind::Struct { fields } = &def.kind {
            for (field, rust) in fields.iter().zip(&names.fields[i]) {
                out.push(inner(
                    format!("field {}", field.name),
                    vec![format!("{ty}::{rust}")],
                ));
            }
        }
        if let TypeKind::Enum { values } = &def.kind {
            for (value, rust) in values.iter().zip(&names.variants[i]) {
                out.push(inner(
                    format!("value {}", value.name),
                    vec![format!("{ty}::{rust}")],
                ));
            }
        }
    }
    for (f, rust) in model.functions.iter().zip(&names.functions) {
        out.push(top(
            format!("function {}", f.name),
            vec![format!("Domain::{rust}"), format!("functions::{rust}")],
        ));
    }
    let agents = model.agents.iter().zip(&names.agents).zip(&names.handles);
    for ((agent, n), (module, handles)) in agents {
        let mut rust = vec![n.model_fn.to_string()];
        if handles.iter().any(Option::is_some) {
            rust.push(format!("{module} (goal handles)"));
        }
        if !agent.actions.is_empty() {
            rust.push(n.actions_trait.to_string());
            rust.push(format!("Implementations::{}", n.param));
        }
        if !agent.errors.is_empty() || !agent.actions.is_empty() {
            rust.push(n.error.to_string());
        }
        out.push(top(format!("agent {}", agent.name), rust));
        for (v, handle) in agent.vars.iter().zip(handles) {
            let rust = match handle {
                Some(handle) => format!("{module}::{handle}()"),
                None => "(private: no handle)".to_string(),
            };
            out.push(inner(format!("variable {}", v.name), vec![rust]));
        }
        for (e, rust) in agent.errors.iter().zip(&n.error_variants) {
            out.push(inner(
                format!("error {}", e.name),
                vec![format!("{}::{rust}", n.error)],
            ));
        }
        for (a, rust) in agent.actions.iter().zip(&n.actions) {
            out.push(inner(
                format!("action {}", a.name),
                vec![format!("{}::{rust}", n.actions_trait)],
            ));
        }
        for (r, recipe) in agent.recipes.iter().enumerate() {
            let mut rust = vec![n.recipes[r].to_string()];
            if !recipe.end.is_empty() {
                rust.push(n.ends[r].to_string());
            }
            out.push(inner(format!("recipe {}", recipe.name), rust));
        }
    }
    out
}

/// The entries as text, one item a line: the spec item, then its Rust names.
pub fn to_text(entries: &[Entry]) -> String {
    let width = entries
        .iter()
        .map(|e| 2 * e.depth + e.spec.chars().count())
        .max()
        .unwrap_or(0);
    let mut out = String::new();
    for e in entries {
        let spec = format!("{}{}", "  ".repeat(e.depth), e.spec);
        out.push_str(&format!("{spec:<width$}  {}\n", e.rust.join(", ")));
    }
    out
}
