//! Queries: `holds`, `consistent`, and the conflicts they report.
//!
//! A [`Knowledge`] is the closure of one fact set, built once and asked many
//! questions: the runtime builds one after a change of values and checks every
//! monitored constraint against it. A [`Conflict`] is self-contained (its text is
//! rendered when it is made) so that it can travel in a failure without the logic.

use std::fmt;

use super::Logic;
use super::closure::{Closure, Env, Inputs};
use super::facts::{FactId, FactOrigin, Facts, Provenance};
use super::ops;
use super::plan::{NoPlan, Plan, PlanOptions};
use super::term::{Symbol, TermId, Value};

/// Three-valued truth of a condition on a fact set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Truth {
    True,
    False,
    Unknown,
}

impl Truth {
    pub(crate) fn from_bool(b: bool) -> Truth {
        if b { Truth::True } else { Truth::False }
    }

    /// Kleene negation.
    pub fn negate(self) -> Truth {
        match self {
            Truth::True => Truth::False,
            Truth::False => Truth::True,
            Truth::Unknown => Truth::Unknown,
        }
    }

    /// Kleene conjunction, the language's `&&` ([`ops::and`]).
    pub fn and(self, other: Truth) -> Truth {
        Truth::of(ops::and(|| self.known(), || other.known()))
    }

    /// Kleene disjunction, the language's `||` ([`ops::or`]).
    pub fn or(self, other: Truth) -> Truth {
        Truth::of(ops::or(|| self.known(), || other.known()))
    }

    /// The truth as a boolean, when it is known.
    fn known(self) -> Result<bool, ()> {
        match self {
            Truth::True => Ok(true),
            Truth::False => Ok(false),
            Truth::Unknown => Err(()),
        }
    }

    /// A boolean that may be unknown, as a truth.
    fn of(known: Result<bool, ()>) -> Truth {
        known.map_or(Truth::Unknown, Truth::from_bool)
    }

    /// Whether this is [`Truth::True`].
    pub fn is_true(self) -> bool {
        self == Truth::True
    }
}

/// One of the facts that clash.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ClashingFact {
    pub provenance: Provenance,
    /// The variable, for a value fact.
    pub var: Option<Symbol>,
    /// The atom's handle, for an asserted atom.
    pub atom: Option<FactId>,
    /// The fact as written: `x == 7`.
    pub text: String,
}

/// A proof that some facts (and the condition under test) cannot hold together.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Conflict {
    /// The condition under test, when the conflict answers `consistent(facts, p)`.
    pub condition: Option<String>,
    /// A minimal set of facts that, with the condition, is inconsistent: removing any
    /// one of them removes the conflict.
    pub clashing: Vec<ClashingFact>,
    /// The contradiction the engine reached, in words.
    pub reason: String,
    /// Atoms the rules derived on the way, with the rule that derived each.
    pub derivations: Vec<String>,
}

impl Conflict {
    /// The runtime origins of the clashing facts, sorted, without duplicates.
    pub fn origins(&self) -> Vec<FactOrigin> {
        let mut origins: Vec<FactOrigin> = self
            .clashing
            .iter()
            .filter_map(|fact| match fact.provenance {
                Provenance::Asserted(origin) => Some(origin),
                _ => None,
            })
            .collect();
        origins.sort_unstable();
        origins.dedup();
        origins
    }
}

impl fmt::Display for Conflict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.condition {
            Some(condition) if self.clashing.is_empty() => {
                writeln!(f, "`{condition}` cannot hold on its own")?
            }
            Some(condition) => writeln!(f, "`{condition}` contradicts these facts:")?,
            None => writeln!(f, "these facts contradict each other:")?,
        }
        for (i, fact) in self.clashing.iter().enumerate() {
            let from = match fact.provenance {
                Provenance::Asserted(FactOrigin(origin)) => format!("origin {origin}"),
                Provenance::Task(task) => format!("post of task #{}", task.0),
                Provenance::Assignment => "assignment".to_owned(),
                Provenance::Query => "query".to_owned(),
            };
            writeln!(f, "  {}. {}    [{from}]", i + 1, fact.text)?;
        }
        if !self.derivations.is_empty() {
            writeln!(f, "  derived:")?;
            for derivation in &self.derivations {
                writeln!(f, "    {derivation}")?;
            }
        }
        write!(f, "  so: {}", self.reason)
    }
}

/// The reasoning over one fact set; see [`Logic::knowledge`].
pub struct Knowledge<'a> {
    logic: &'a Logic,
    facts: &'a Facts,
    closure: Closure<'a>,
}

impl<'a> Knowledge<'a> {
    pub(crate) fn new(logic: &'a Logic, facts: &'a Facts) -> Knowledge<'a> {
        let closure = Closure::build(
            logic,
            &Inputs {
                facts,
                keep: None,
                extra: &[],
            },
        );
        Knowledge {
            logic,
            facts,
            closure,
        }
    }

    /// Whether the facts are consistent.
    pub fn is_consistent(&self) -> bool {
        self.closure.conflict.is_none()
    }

    /// The facts' own conflict, minimised, when they are inconsistent.
    pub fn conflict(&self) -> Option<Conflict> {
        self.closure.conflict.as_ref()?;
        Some(explain(self.logic, self.facts, None))
    }

    /// Whether `p` holds: true, false or unknown (always unknown on inconsistent facts).
    pub fn holds(&self, p: TermId) -> Truth {
        holds_in(self.logic, self.facts, &self.closure, p)
    }

    /// [`Logic::plan`] from these facts, reusing this closure for the first state.
    pub fn plan(&self, goal: &[TermId], options: &PlanOptions) -> Result<Plan, NoPlan> {
        self.logic
            .plan_from(self.facts, &self.closure, goal, options)
    }

    /// Whether every condition holds.
    pub fn holds_all(&self, conditions: &[TermId]) -> bool {
        conditions.iter().all(|&p| self.holds(p) == Truth::True)
    }

    /// The value of a term, when the facts determine it.
    pub fn value_of(&self, term: TermId) -> Option<Value> {
        self.closure.resolve(term, &Env::new()).value
    }

    /// Whether `p` can be added without contradiction; else a minimal conflict.
    pub fn consistent_with(&self, p: TermId) -> Result<(), Conflict> {
        if self.closure.conflict.is_none() && !self.inconsistent_with(p, true) {
            return Ok(());
        }
        Err(explain(self.logic, self.facts, Some(p)))
    }

    fn inconsistent_with(&self, p: TermId, polarity: bool) -> bool {
        inconsistent_with(self.logic, self.facts, p, polarity)
    }
}

/// `holds` on a closure already built over `facts`.
pub(crate) fn holds_in(logic: &Logic, facts: &Facts, closure: &Closure<'_>, p: TermId) -> Truth {
    if closure.conflict.is_some() {
        return Truth::Unknown;
    }
    if let Some(truth) = closure.answer(p) {
        return truth;
    }
    let truth = decide(logic, facts, closure, p);
    closure.remember(p, truth);
    truth
}

fn decide(logic: &Logic, facts: &Facts, closure: &Closure<'_>, p: TermId) -> Truth {
    let truth = closure.truth(p, &Env::new());
    if truth != Truth::Unknown {
        return truth;
    }
    let has_rules = !logic.rules().is_empty();
    if has_rules && backward(logic, closure, p) {
        return Truth::True;
    }
    if has_rules || closure.has_clauses() {
        if inconsistent_with(logic, facts, p, false) {
            return Truth::True;
        }
        if inconsistent_with(logic, facts, p, true) {
            return Truth::False;
        }
    }
    Truth::Unknown
}

fn inconsistent_with(logic: &Logic, facts: &Facts, p: TermId, polarity: bool) -> bool {
    let extra = [(p, polarity)];
    let inputs = Inputs {
        facts,
        keep: None,
        extra: &extra,
    };
    Closure::build(logic, &inputs).conflict.is_some()
}

/// One step of backward chaining: a rule whose conclusion matches `p` and whose
/// premises, instantiated, hold.
fn backward(logic: &Logic, closure: &Closure<'_>, p: TermId) -> bool {
    for rule in logic.rules() {
        for &conclusion in &rule.conclusions {
            let mut envs = Vec::new();
            closure.match_query(conclusion, p, Env::new(), &mut envs);
            for env in envs {
                let mut found = Vec::new();
                closure.match_premises(&rule.premises, env, 0, &mut found);
                if !found.is_empty() {
                    return true;
                }
            }
        }
    }
    false
}

/// `consistent(facts, p)` with a single closure on the path without conflict.
pub(crate) fn consistent(logic: &Logic, facts: &Facts, p: TermId) -> Result<(), Conflict> {
    let extra = [(p, true)];
    let inputs = Inputs {
        facts,
        keep: None,
        extra: &extra,
    };
    if Closure::build(logic, &inputs).conflict.is_none() {
        return Ok(());
    }
    Err(explain(logic, facts, Some(p)))
}

/// Minimises the facts that clash (with `p`, when given) by deletion: a fact stays
/// only if the conflict disappears without it. Linear in closures, and conflicts are
/// the rare path.
pub(crate) fn explain(logic: &Logic, facts: &Facts, p: Option<TermId>) -> Conflict {
    let extra: Vec<(TermId, bool)> = p.map(|p| (p, true)).into_iter().collect();
    let n = facts.values().len() + facts.atoms().len();
    let mut keep = vec![true; n];
    for i in 0..n {
        keep[i] = false;
        let inputs = Inputs {
            facts,
            keep: Some(&keep),
            extra: &extra,
        };
        if Closure::build(logic, &inputs).conflict.is_none() {
            keep[i] = true;
        }
    }
    let inputs = Inputs {
        facts,
        keep: Some(&keep),
        extra: &extra,
    };
    let closure = Closure::build(logic, &inputs);
    let store = logic.terms();
    let mut clashing = Vec::new();
    for (i, fact) in facts.values().iter().enumerate() {
        if keep[i] {
            clashing.push(ClashingFact {
                provenance: fact.provenance,
                var: Some(fact.var),
                atom: None,
                text: format!("{} == {}", store.name(fact.var), fact.value),
            });
        }
    }
    let offset = facts.values().len();
    for (i, fact) in facts.atoms().iter().enumerate() {
        if keep[offset + i] {
            clashing.push(ClashingFact {
                provenance: fact.provenance,
                var: None,
                atom: Some(fact.id),
                text: store.display(fact.atom).to_string(),
            });
        }
    }
    let reason = closure.conflict.as_ref().map_or_else(
        || "the facts are inconsistent only together with the rules' bounded saturation".to_owned(),
        |raw| raw.reason.clone(),
    );
    Conflict {
        condition: p.map(|p| store.display(p).to_string()),
        clashing,
        reason,
        derivations: closure.derivations().to_vec(),
    }
}
