//! Rules of the domain (LANGUAGE.md §6): `premises |- conclusions`.
//!
//! A rule is data: its premises and conclusions are terms with holes. Checking it
//! once here (every hole of a conclusion is bound by a premise) is what lets the
//! closure instantiate conclusions without ever failing.

use super::term::{Symbol, Term, TermId, TermStore};

/// A rule's index in its [`super::Logic`], in order of addition.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RuleId(pub u32);

/// A rule `premises |- conclusions`; no conclusion: its premises cannot all hold.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rule {
    pub name: String,
    pub premises: Vec<TermId>,
    pub conclusions: Vec<TermId>,
}

/// Why a rule was refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RuleError {
    #[error("rule `{rule}` has no premise")]
    NoPremises { rule: String },
    #[error("rule `{rule}`: the logic variable `{hole}` of a conclusion appears in no premise")]
    UnboundHole { rule: String, hole: String },
    #[error("rule `{rule}` uses a term of another store")]
    ForeignTerm { rule: String },
}

impl Rule {
    pub(crate) fn new(
        store: &TermStore,
        name: &str,
        premises: &[TermId],
        conclusions: &[TermId],
    ) -> Result<Rule, RuleError> {
        let rule = name.to_owned();
        if premises.is_empty() {
            return Err(RuleError::NoPremises { rule });
        }
        if premises
            .iter()
            .chain(conclusions)
            .any(|&t| store.get(t).is_none())
        {
            return Err(RuleError::ForeignTerm { rule });
        }
        let mut bound = Vec::new();
        for &premise in premises {
            collect_holes(store, premise, &mut bound);
        }
        let mut needed = Vec::new();
        for &conclusion in conclusions {
            collect_holes(store, conclusion, &mut needed);
        }
        if let Some(hole) = needed.iter().find(|hole| !bound.contains(hole)) {
            return Err(RuleError::UnboundHole {
                rule,
                hole: store.name(*hole).to_owned(),
            });
        }
        Ok(Rule {
            name: rule,
            premises: premises.to_vec(),
            conclusions: conclusions.to_vec(),
        })
    }

    /// Whether the rule says its premises are inconsistent.
    pub fn is_inconsistency(&self) -> bool {
        self.conclusions.is_empty()
    }
}

pub(crate) fn collect_holes(store: &TermStore, id: TermId, out: &mut Vec<Symbol>) {
    match store.get(id) {
        Some(Term::Hole(symbol)) => {
            if !out.contains(symbol) {
                out.push(*symbol);
            }
        }
        Some(Term::App(_, args)) => args.iter().for_each(|&arg| collect_holes(store, arg, out)),
        Some(Term::Field(base, _)) | Some(Term::Unary(_, base)) => collect_holes(store, *base, out),
        Some(Term::Binary(_, a, b)) => {
            collect_holes(store, *a, out);
            collect_holes(store, *b, out);
        }
        Some(Term::Const(_)) | Some(Term::Var(_)) | None => {}
    }
}
