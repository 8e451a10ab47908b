//! Fact sets: what an agent knows, each fact tagged with where it came from.
//!
//! Two kinds of facts, stored apart because they change at very different rates:
//! - *values*: `v == value` for a state variable `v`, one per variable. A sensor agent
//!   pushes them continuously, so [`Facts::set_value`] replaces the old value in place
//!   (a binary search in a sorted vector) and nothing else is touched: the reasoning
//!   over a fact set is built only when a query needs it.
//! - *atoms*: any other condition taken as true (an active constraint, a task's
//!   post-condition during planning, a derived fact), kept in assertion order.
//!
//! Each fact carries a [`Provenance`] so that a conflict can name the facts that clash
//! and the runtime can map them back to its constraints.

use super::term::{Symbol, TermId, TermStore, Value};

/// The runtime's tag on a fact: typically the id of the constraint that asserted it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct FactOrigin(pub u64);

/// A handle on one asserted atom of one [`Facts`], for [`Facts::retract`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct FactId(pub(crate) u32);

/// Where a fact comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Provenance {
    /// Asserted by the runtime with its own tag.
    Asserted(FactOrigin),
    /// The post-condition of a task, during planning.
    Task(super::plan::TaskId),
    /// The assignment of a controllable variable, during planning.
    Assignment,
    /// The condition under test in a query (`consistent(facts, p)`).
    Query,
}

/// A state variable's value.
#[derive(Clone, Debug, PartialEq)]
pub struct ValueFact {
    pub var: Symbol,
    pub value: Value,
    pub provenance: Provenance,
}

/// An atom taken as true.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AtomFact {
    pub id: FactId,
    pub atom: TermId,
    pub provenance: Provenance,
}

/// A set of facts: variable values and atoms.
#[derive(Clone, Debug, Default)]
pub struct Facts {
    /// Sorted by variable, one per variable.
    values: Vec<ValueFact>,
    /// In assertion order.
    atoms: Vec<AtomFact>,
    next_id: u32,
}

impl Facts {
    /// No facts.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets `var == value`, replacing the variable's previous value.
    pub fn set_value(&mut self, var: Symbol, value: Value, provenance: Provenance) {
        match self.values.binary_search_by_key(&var, |fact| fact.var) {
            Ok(i) => {
                let fact = &mut self.values[i];
                fact.value = value;
                fact.provenance = provenance;
            }
            Err(i) => self.values.insert(
                i,
                ValueFact {
                    var,
                    value,
                    provenance,
                },
            ),
        }
    }

    /// Forgets the value of `var`; returns it.
    pub fn clear_value(&mut self, var: Symbol) -> Option<Value> {
        let i = self
            .values
            .binary_search_by_key(&var, |fact| fact.var)
            .ok()?;
        Some(self.values.remove(i).value)
    }

    /// The value of `var`, when known.
    pub fn value(&self, var: Symbol) -> Option<&Value> {
        let i = self
            .values
            .binary_search_by_key(&var, |fact| fact.var)
            .ok()?;
        Some(&self.values[i].value)
    }

    /// The known values, sorted by variable.
    pub fn values(&self) -> &[ValueFact] {
        &self.values
    }

    /// Asserts an atom (a boolean term without rule holes).
    pub fn assert(&mut self, atom: TermId, provenance: Provenance) -> FactId {
        let id = FactId(self.next_id);
        self.next_id += 1;
        self.atoms.push(AtomFact {
            id,
            atom,
            provenance,
        });
        id
    }

    /// Retracts one asserted atom; `false` when it was not there.
    pub fn retract(&mut self, id: FactId) -> bool {
        let before = self.atoms.len();
        self.atoms.retain(|fact| fact.id != id);
        self.atoms.len() != before
    }

    /// Retracts every atom and value asserted with `origin`; returns how many.
    pub fn retract_origin(&mut self, origin: FactOrigin) -> usize {
        let before = self.atoms.len() + self.values.len();
        let asserted = Provenance::Asserted(origin);
        self.atoms.retain(|fact| fact.provenance != asserted);
        self.values.retain(|fact| fact.provenance != asserted);
        before - self.atoms.len() - self.values.len()
    }

    /// The asserted atoms, in assertion order.
    pub fn atoms(&self) -> &[AtomFact] {
        &self.atoms
    }

    /// Number of facts (values and atoms).
    pub fn len(&self) -> usize {
        self.values.len() + self.atoms.len()
    }

    /// Whether there is no fact.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty() && self.atoms.is_empty()
    }

    /// Removes every fact that mentions one of `vars` (sorted): the values of those
    /// variables and the atoms over them. This is the frame rule of planning.
    pub fn forget_vars(&mut self, store: &TermStore, vars: &[Symbol]) {
        if vars.is_empty() {
            return;
        }
        self.values
            .retain(|fact| vars.binary_search(&fact.var).is_err());
        let mut scratch = Vec::new();
        self.atoms.retain(|fact| {
            scratch.clear();
            store.collect_vars(fact.atom, &mut scratch);
            !scratch.iter().any(|var| vars.binary_search(var).is_ok())
        });
    }

    /// Whether every fact's variables are among `vars` (sorted).
    pub(crate) fn all_within(&self, store: &TermStore, vars: &[Symbol]) -> bool {
        let mut scratch = Vec::new();
        self.values
            .iter()
            .all(|fact| vars.binary_search(&fact.var).is_ok())
            && self.atoms.iter().all(|fact| {
                scratch.clear();
                store.collect_vars(fact.atom, &mut scratch);
                scratch.iter().all(|var| vars.binary_search(var).is_ok())
            })
    }

    /// The facts whose variables are all among `vars` (sorted), and those without
    /// variables.
    pub(crate) fn restricted_to(&self, store: &TermStore, vars: &[Symbol]) -> Facts {
        let values = self
            .values
            .iter()
            .filter(|fact| vars.binary_search(&fact.var).is_ok())
            .cloned()
            .collect();
        let mut scratch = Vec::new();
        let atoms = self
            .atoms
            .iter()
            .filter(|fact| {
                scratch.clear();
                store.collect_vars(fact.atom, &mut scratch);
                scratch.iter().all(|var| vars.binary_search(var).is_ok())
            })
            .copied()
            .collect();
        Facts {
            values,
            atoms,
            next_id: self.next_id,
        }
    }

    /// A key equal for two fact sets with the same values and the same atoms (in any
    /// order, whatever their provenance): planning's "state already seen".
    pub(crate) fn state_key(&self) -> StateKey {
        let values = self
            .values
            .iter()
            .map(|fact| (fact.var, fact.value.clone()))
            .collect();
        let mut atoms: Vec<TermId> = self.atoms.iter().map(|fact| fact.atom).collect();
        atoms.sort_unstable();
        atoms.dedup();
        StateKey { values, atoms }
    }
}

/// See [`Facts::state_key`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct StateKey {
    values: Vec<(Symbol, Value)>,
    atoms: Vec<TermId>,
}

impl std::hash::Hash for StateKey {
    /// Variables, atoms and scalar values only: hashing every field of every struct
    /// value would cost more than the rare collisions it avoids (equality is exact).
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        for (var, value) in &self.values {
            var.hash(state);
            match value {
                Value::Struct { .. } => 0u8.hash(state),
                scalar => scalar.hash(state),
            }
        }
        self.atoms.hash(state);
    }
}
