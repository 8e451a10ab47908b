//! The reasoning over one fact set: congruence closure, ground evaluation, order
//! bounds, clauses and rule saturation, built from scratch per fact set.
//!
//! Why from scratch: fact sets are small (an agent's values and constraints, a
//! planning state) and change by replacement (a new value retracts the old one), so a
//! rebuild of a few dozen nodes costs less than the bookkeeping of retraction in a
//! backtrackable union-find, and it keeps every query a pure function of its facts.
//!
//! Nodes are the closure's own hash-consed terms: a store term becomes a node, and so
//! does a rule's instantiated conclusion, which is never interned in the
//! [`TermStore`]: queries take the logic by shared reference and the store does not
//! grow with what is derived.
//!
//! This file builds a closure (interning, union-find, congruence, bounds, clauses);
//! what is asked of a built one lives beside it: `eval` (a term's class, value and
//! truth), `matching` (rule saturation and pattern matching), `text` (nodes as people
//! read them); `keys` and `buffers` are its data structures.

use std::cell::RefCell;
use std::fmt::Write as _;
use std::hash::Hash;
use std::mem::take;

use super::Logic;
use super::facts::Facts;
use super::ops;

mod buffers;
mod eval;
mod keys;
mod matching;
mod text;
use super::query::Truth;
use super::term::{BinOp, Symbol, Term, TermId, UnOp, Value};
use buffers::Buffers;
pub(crate) use keys::{Args, FxMap, SmallMap};

pub(crate) type NodeId = u32;

/// The operator of a compound node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum OpKey {
    App(Symbol),
    Field(Symbol),
    Bin(BinOp),
    Un(UnOp),
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum NodeKey {
    Var(Symbol),
    Const(Value),
    /// A term that names nothing known (a hole leaking into a fact): equal only to
    /// itself.
    Opaque(TermId),
    Op(OpKey, Args),
}

/// An atomic relation between two nodes, after normalisation (`a > b` is `b < a`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Rel {
    Eq,
    Ne,
    Lt,
    Le,
}

#[derive(Clone, Copy, Debug)]
struct Lit {
    rel: Rel,
    a: NodeId,
    b: NodeId,
}

/// Per node: union-find parent, value, and whether its compound value was computed
/// (so user functions run once).
#[derive(Clone, Debug)]
struct NodeState {
    parent: NodeId,
    evaluated: bool,
    value: Option<Value>,
}

/// A numeric bound: `value`, excluded when `strict`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Bound {
    value: f64,
    strict: bool,
}

/// The class and the value a term denotes in a closure, when known.
#[derive(Clone, Debug, Default)]
pub(crate) struct Resolved {
    pub(crate) class: Option<NodeId>,
    pub(crate) value: Option<Value>,
}

/// Bindings of a rule's holes.
pub(crate) type Env = Vec<(Symbol, Resolved)>;

fn env_get(env: &Env, hole: Symbol) -> Option<&Resolved> {
    env.iter().find(|(h, _)| *h == hole).map(|(_, r)| r)
}

/// What went wrong, for people.
#[derive(Clone, Debug)]
pub(crate) struct RawConflict {
    pub(crate) reason: String,
}

/// Which facts of a [`Facts`] a closure is built from.
pub(crate) struct Inputs<'a> {
    pub(crate) facts: &'a Facts,
    /// Value facts then atoms, in order; `None`: all.
    pub(crate) keep: Option<&'a [bool]>,
    /// Extra atoms with their polarity (the query's condition, or its negation).
    pub(crate) extra: &'a [(TermId, bool)],
}

/// A clause `s1 || s2 || …` of store terms with polarities.
#[derive(Clone, Debug)]
struct Clause {
    sides: Vec<(TermId, bool)>,
    done: bool,
}

#[derive(Clone, Debug)]
pub(crate) struct Closure<'l> {
    logic: &'l Logic,
    nodes: Vec<NodeKey>,
    /// Values of variables outside the union-find, sorted by variable.
    loose: Vec<(Symbol, Value)>,
    /// The compound nodes, the only ones congruence looks at.
    ops: Vec<NodeId>,
    /// Index of `nodes` once they outgrow a scan.
    node_ids: FxMap<NodeKey, NodeId>,
    term_nodes: SmallMap<TermId, NodeId>,
    /// Per node: union-find parent, value (meaningful at roots), evaluation done.
    state: Vec<NodeState>,
    lits: Vec<Lit>,
    applied_eqs: usize,
    lit_seen: SmallMap<(Rel, NodeId, NodeId), ()>,
    clauses: Vec<Clause>,
    /// Signatures of compound nodes over roots, canonical after `propagate`.
    sig: SmallMap<(OpKey, Args), NodeId>,
    /// Per root: bounds, order successors, members.
    /// Per root: lower and upper bounds.
    bounds: Vec<(Option<Bound>, Option<Bound>)>,
    /// Per node: its order successors (empty for most, and past the last node).
    succ: Vec<Vec<(NodeId, bool)>>,
    members: Vec<Vec<NodeId>>,
    diseqs: Vec<(NodeId, NodeId)>,
    /// The order edges between roots, rebuilt by each round of propagation.
    edges: Vec<(NodeId, NodeId, bool)>,
    /// The variables the atoms mention (scratch of `build`).
    mentioned: Vec<Symbol>,
    derived: Vec<String>,
    pub(crate) conflict: Option<RawConflict>,
    /// The box its vectors came in, to give them back in (see `buffers`).
    recycled: Option<Box<Buffers>>,
    /// Answers of `holds` already given on this closure (it never changes once built):
    /// planning asks the same pre and goal atoms of a state again and again.
    answers: RefCell<Vec<(TermId, Truth)>>,
}

impl<'l> Closure<'l> {
    pub(crate) fn build(logic: &'l Logic, inputs: &Inputs<'_>) -> Closure<'l> {
        let mut buffers = Buffers::take();
        let mut closure = Closure {
            logic,
            nodes: take(&mut buffers.nodes),
            loose: take(&mut buffers.loose),
            ops: take(&mut buffers.ops),
            node_ids: FxMap::default(),
            term_nodes: SmallMap::from_vec(take(&mut buffers.term_nodes)),
            state: take(&mut buffers.state),
            lits: take(&mut buffers.lits),
            applied_eqs: 0,
            lit_seen: SmallMap::from_vec(take(&mut buffers.lit_seen)),
            clauses: Vec::new(),
            sig: SmallMap::from_vec(take(&mut buffers.sig)),
            bounds: take(&mut buffers.bounds),
            succ: take(&mut buffers.succ),
            members: Vec::new(),
            diseqs: take(&mut buffers.diseqs),
            edges: take(&mut buffers.edges),
            mentioned: take(&mut buffers.mentioned),
            recycled: Some(buffers),
            derived: Vec::new(),
            conflict: None,
            answers: RefCell::new(Vec::new()),
        };
        let expected = 2 * inputs.facts.len() + 4 * inputs.extra.len() + 8;
        closure.nodes.reserve(expected);
        closure.state.reserve(expected);
        closure
            .lits
            .reserve(inputs.facts.len() + inputs.extra.len());
        let keep = |i: usize| {
            inputs
                .keep
                .is_none_or(|keep| keep.get(i).copied().unwrap_or(true))
        };
        let values = inputs.facts.values();
        // A value whose variable no atom mentions cannot take part in any equality,
        // order or clause: it stays a plain look-up, outside the union-find. Rules
        // match values as atoms, so with rules every value enters.
        let mut mentioned = std::mem::take(&mut closure.mentioned);
        let atoms_and_values =
            !values.is_empty() && (!inputs.facts.atoms().is_empty() || !inputs.extra.is_empty());
        if logic.rules().is_empty() && atoms_and_values {
            let store = logic.terms();
            for (i, fact) in inputs.facts.atoms().iter().enumerate() {
                if keep(values.len() + i) {
                    store.collect_vars(fact.atom, &mut mentioned);
                }
            }
            for &(atom, _) in inputs.extra {
                store.collect_vars(atom, &mut mentioned);
            }
            mentioned.sort_unstable();
            mentioned.dedup();
        }
        for (i, fact) in values.iter().enumerate() {
            if !keep(i) {
                continue;
            }
            if logic.rules().is_empty() && mentioned.binary_search(&fact.var).is_err() {
                closure.loose.push((fact.var, fact.value.clone()));
                continue;
            }
            let var = closure.intern(NodeKey::Var(fact.var));
            if matches!(fact.value, Value::Struct { .. }) {
                // Hashing a struct to share its node costs more than it brings:
                // two variables with equal structs still compare equal by value.
                closure.set_value(var, fact.value.clone());
            } else {
                let value = closure.intern(NodeKey::Const(fact.value.clone()));
                closure.push_lit(Rel::Eq, var, value);
            }
        }
        closure.mentioned = mentioned;
        for (i, fact) in inputs.facts.atoms().iter().enumerate() {
            if keep(values.len() + i) {
                closure.add_atom(fact.atom, true);
            }
        }
        for &(atom, polarity) in inputs.extra {
            closure.add_atom(atom, polarity);
        }
        closure.propagate();
        if !logic.rules().is_empty() {
            for _ in 0..logic.limits().saturation_rounds {
                if closure.conflict.is_some() || closure.saturate() == 0 {
                    break;
                }
                closure.propagate();
            }
        }
        closure
    }

    /// What `holds` answered for `p` on this closure before, if it was asked.
    pub(crate) fn answer(&self, p: TermId) -> Option<Truth> {
        let answers = self.answers.borrow();
        answers
            .iter()
            .find(|(q, _)| *q == p)
            .map(|(_, truth)| *truth)
    }

    /// Remembers what `holds` answered for `p` (a few per closure: a short list).
    pub(crate) fn remember(&self, p: TermId, truth: Truth) {
        let mut answers = self.answers.borrow_mut();
        if answers.len() < 32 {
            answers.push((p, truth));
        }
    }

    /// The derivations made by rules, for proofs.
    pub(crate) fn derivations(&self) -> &[String] {
        &self.derived
    }

    pub(crate) fn has_clauses(&self) -> bool {
        !self.clauses.is_empty()
    }

    // ---- nodes and union-find -------------------------------------------------

    /// Nodes up to which look-ups scan `nodes` instead of hashing keys.
    const SCANNED_NODES: usize = 24;

    fn lookup(&self, key: &NodeKey) -> Option<NodeId> {
        if self.nodes.len() <= Self::SCANNED_NODES {
            return self
                .nodes
                .iter()
                .position(|node| node == key)
                .map(|i| i as NodeId);
        }
        self.node_ids.get(key).copied()
    }

    fn intern(&mut self, key: NodeKey) -> NodeId {
        if let Some(id) = self.lookup(&key) {
            return id;
        }
        let id = self.nodes.len() as NodeId;
        let value = match &key {
            NodeKey::Const(value) => Some(value.clone()),
            _ => None,
        };
        if matches!(key, NodeKey::Op(..)) {
            self.ops.push(id);
        }
        if self.nodes.len() < Self::SCANNED_NODES {
            self.nodes.push(key);
        } else {
            if self.node_ids.is_empty() {
                for (i, node) in self.nodes.iter().enumerate() {
                    self.node_ids.insert(node.clone(), i as NodeId);
                }
            }
            self.nodes.push(key.clone());
            self.node_ids.insert(key, id);
        }
        self.state.push(NodeState {
            parent: id,
            evaluated: false,
            value,
        });
        id
    }

    fn find(&self, mut node: NodeId) -> NodeId {
        while let Some(&NodeState { parent, .. }) = self.state.get(node as usize) {
            if parent == node {
                break;
            }
            node = parent;
        }
        node
    }

    fn find_compress(&mut self, node: NodeId) -> NodeId {
        let root = self.find(node);
        let mut current = node;
        while current != root {
            let next = self.state[current as usize].parent;
            self.state[current as usize].parent = root;
            current = next;
        }
        root
    }

    fn set_conflict(&mut self, reason: String) {
        if self.conflict.is_none() {
            self.conflict = Some(RawConflict { reason });
        }
    }

    /// Merges the classes of `a` and `b`; `true` when they were apart.
    fn union(&mut self, a: NodeId, b: NodeId) -> bool {
        let ra = self.find_compress(a);
        let rb = self.find_compress(b);
        if ra == rb {
            return false;
        }
        // The smaller id stays the root: roots are then stable across rebuilds.
        let (root, child) = if ra < rb { (ra, rb) } else { (rb, ra) };
        let child_value = self.state[child as usize].value.take();
        match (&self.state[root as usize].value, child_value) {
            (Some(kept), Some(other)) if kept.equals(&other) != Some(true) => {
                let (value_a, value_b) = if ra == root {
                    (kept, &other)
                } else {
                    (&other, kept)
                };
                let reason = format!(
                    "`{}` is {value_a} and `{}` is {value_b}, yet they must be equal",
                    self.node_text(a),
                    self.node_text(b),
                );
                self.set_conflict(reason);
            }
            (None, Some(other)) => self.state[root as usize].value = Some(other),
            _ => {}
        }
        self.state[child as usize].parent = root;
        true
    }

    // ---- terms to nodes --------------------------------------------------------

    fn node_of_term(&mut self, term: TermId) -> NodeId {
        if let Some(&node) = self.term_nodes.get(&term) {
            return node;
        }
        // The store outlives `self`'s borrow: its terms are read without copies.
        let logic: &'l Logic = self.logic;
        let store = logic.terms();
        let key = match store.get(term) {
            Some(Term::Const(value)) => NodeKey::Const(value.clone()),
            Some(Term::Var(symbol)) => NodeKey::Var(*symbol),
            Some(Term::Hole(_)) | None => NodeKey::Opaque(term),
            Some(Term::App(f, args)) => {
                let f = *f;
                let nodes = args.iter().map(|&arg| self.node_of_term(arg)).collect();
                NodeKey::Op(OpKey::App(f), nodes)
            }
            Some(Term::Field(base, field)) => {
                let (base, field) = (*base, *field);
                NodeKey::Op(
                    OpKey::Field(field),
                    Args::from_slice(&[self.node_of_term(base)]),
                )
            }
            Some(Term::Unary(op, a)) => {
                let (op, a) = (*op, *a);
                NodeKey::Op(OpKey::Un(op), Args::from_slice(&[self.node_of_term(a)]))
            }
            Some(Term::Binary(op, a, b)) => {
                let (op, a, b) = (*op, *a, *b);
                let nodes = Args::from_slice(&[self.node_of_term(a), self.node_of_term(b)]);
                NodeKey::Op(OpKey::Bin(op), nodes)
            }
        };
        let node = self.intern(key);
        self.term_nodes.insert_new(term, node);
        node
    }

    /// The node of a rule pattern under bindings.
    fn node_of_pattern(&mut self, pattern: TermId, env: &Env) -> NodeId {
        let logic: &'l Logic = self.logic;
        let store = logic.terms();
        match store.get(pattern) {
            Some(Term::Hole(hole)) => match env_get(env, *hole) {
                Some(Resolved {
                    class: Some(class), ..
                }) => *class,
                Some(Resolved {
                    value: Some(value), ..
                }) => {
                    let value = value.clone();
                    self.intern(NodeKey::Const(value))
                }
                _ => self.intern(NodeKey::Opaque(pattern)),
            },
            Some(Term::App(f, args)) => {
                let f = *f;
                let nodes = args
                    .iter()
                    .map(|&arg| self.node_of_pattern(arg, env))
                    .collect();
                self.intern(NodeKey::Op(OpKey::App(f), nodes))
            }
            Some(Term::Field(base, field)) => {
                let (base, field) = (*base, *field);
                let base = self.node_of_pattern(base, env);
                self.intern(NodeKey::Op(OpKey::Field(field), Args::from_slice(&[base])))
            }
            Some(Term::Unary(op, a)) => {
                let (op, a) = (*op, *a);
                let a = self.node_of_pattern(a, env);
                self.intern(NodeKey::Op(OpKey::Un(op), Args::from_slice(&[a])))
            }
            Some(Term::Binary(op, a, b)) => {
                let (op, a, b) = (*op, *a, *b);
                let a = self.node_of_pattern(a, env);
                let b = self.node_of_pattern(b, env);
                self.intern(NodeKey::Op(OpKey::Bin(op), Args::from_slice(&[a, b])))
            }
            Some(Term::Const(_)) | Some(Term::Var(_)) | None => self.node_of_term(pattern),
        }
    }

    fn push_lit(&mut self, rel: Rel, a: NodeId, b: NodeId) -> bool {
        let key = (rel, self.find(a), self.find(b));
        if self.lit_seen.contains_key(&key) {
            return false;
        }
        self.lit_seen.insert_new(key, ());
        self.lits.push(Lit { rel, a, b });
        true
    }

    /// Adds a store atom as true (`polarity`) or false.
    fn add_atom(&mut self, atom: TermId, polarity: bool) {
        let store = self.logic.terms();
        match store.get(atom) {
            Some(Term::Unary(UnOp::Not, a)) => self.add_atom(*a, !polarity),
            Some(Term::Binary(BinOp::And, a, b)) if polarity => {
                let (a, b) = (*a, *b);
                self.add_atom(a, true);
                self.add_atom(b, true);
            }
            Some(Term::Binary(BinOp::Or, a, b)) if !polarity => {
                let (a, b) = (*a, *b);
                self.add_atom(a, false);
                self.add_atom(b, false);
            }
            Some(Term::Binary(BinOp::Or, a, b)) => {
                let sides = vec![(*a, true), (*b, true)];
                self.clauses.push(Clause { sides, done: false });
            }
            Some(Term::Binary(BinOp::And, a, b)) => {
                let sides = vec![(*a, false), (*b, false)];
                self.clauses.push(Clause { sides, done: false });
            }
            Some(Term::Binary(op, a, b)) if op.is_comparison() => {
                let (op, a, b) = (*op, *a, *b);
                let (rel, a, b) = normalise(op, a, b, polarity);
                let (a, b) = (self.node_of_term(a), self.node_of_term(b));
                self.push_lit(rel, a, b);
            }
            Some(Term::Const(Value::Bool(b))) => {
                if *b != polarity {
                    self.set_conflict("`false` is asserted".to_owned());
                }
            }
            Some(_) => {
                let node = self.node_of_term(atom);
                let truth = self.intern(NodeKey::Const(Value::Bool(polarity)));
                self.push_lit(Rel::Eq, node, truth);
            }
            None => self.set_conflict(format!("term #{} is not of this logic", atom.index())),
        }
    }

    /// Adds a rule conclusion under bindings; `true` when it is new.
    fn add_pattern_atom(&mut self, pattern: TermId, env: &Env, polarity: bool) -> bool {
        let store = self.logic.terms();
        match store.get(pattern) {
            Some(Term::Unary(UnOp::Not, a)) => self.add_pattern_atom(*a, env, !polarity),
            Some(Term::Binary(BinOp::And, a, b)) if polarity => {
                let (a, b) = (*a, *b);
                let first = self.add_pattern_atom(a, env, true);
                self.add_pattern_atom(b, env, true) || first
            }
            Some(Term::Binary(op, a, b)) if op.is_comparison() => {
                let (rel, a, b) = normalise(*op, *a, *b, polarity);
                let (a, b) = (self.node_of_pattern(a, env), self.node_of_pattern(b, env));
                self.push_lit(rel, a, b)
            }
            _ => {
                let node = self.node_of_pattern(pattern, env);
                let truth = self.intern(NodeKey::Const(Value::Bool(polarity)));
                self.push_lit(Rel::Eq, node, truth)
            }
        }
    }

    // ---- propagation -----------------------------------------------------------

    fn propagate(&mut self) {
        // Each round: equalities, congruence and evaluation to a fixpoint, then the
        // order and disequality checks; only clauses can add atoms and ask for
        // another round.
        for _ in 0..64 {
            while self.applied_eqs < self.lits.len() {
                let lit = self.lits[self.applied_eqs];
                self.applied_eqs += 1;
                if lit.rel == Rel::Eq {
                    self.union(lit.a, lit.b);
                }
            }
            self.congruence();
            if self.conflict.is_some() {
                return;
            }
            self.finalise_classes();
            self.check_order();
            self.check_disequalities();
            if self.conflict.is_some() {
                return;
            }
            let added = self.propagate_clauses();
            if self.conflict.is_some() || (!added && self.applied_eqs == self.lits.len()) {
                return;
            }
        }
    }

    /// Congruence and ground evaluation to a fixpoint; `true` when a class changed.
    fn congruence(&mut self) -> bool {
        if self.ops.is_empty() {
            return false;
        }
        let mut any = false;
        loop {
            let mut changed = false;
            self.sig.clear();
            for i in 0..self.ops.len() {
                let node = self.ops[i];
                let NodeKey::Op(op, args) = &self.nodes[node as usize] else {
                    continue;
                };
                let op = *op;
                let roots: Args = args.iter().map(|&arg| self.find(arg)).collect();
                if !self.state[node as usize].evaluated {
                    if let OpKey::Bin(connective @ (BinOp::And | BinOp::Or)) = op {
                        // Kleene: one side may decide before the other has a value.
                        let side = |i: usize| {
                            let root = *roots.get(i)?;
                            self.state[root as usize].value.as_ref()
                        };
                        if let Some(result) = kleene(connective, side(0), side(1)) {
                            self.state[node as usize].evaluated = true;
                            changed |= self.set_value(node, result);
                        }
                    } else {
                        let values = roots
                            .iter()
                            .map(|&root| self.state[root as usize].value.clone());
                        if let Some(result) = self.eval_known(op, roots.len(), values) {
                            self.state[node as usize].evaluated = true;
                            if let Some(result) = result {
                                changed |= self.set_value(node, result);
                            }
                        }
                    }
                }
                let key = (op, roots);
                let other = match self.sig.get(&key) {
                    Some(&other) => other,
                    None => {
                        self.sig.insert_new(key, node);
                        node
                    }
                };
                changed |= self.union(other, node);
                if self.conflict.is_some() {
                    return true;
                }
            }
            any |= changed;
            if !changed {
                return any;
            }
        }
    }

    fn set_value(&mut self, node: NodeId, value: Value) -> bool {
        let root = self.find_compress(node);
        match &self.state[root as usize].value {
            None => {
                self.state[root as usize].value = Some(value);
                true
            }
            Some(known) => {
                if known.equals(&value) != Some(true) {
                    let reason = format!(
                        "`{}` evaluates to {value}, yet it must be {known}",
                        self.node_text(node)
                    );
                    self.set_conflict(reason);
                }
                false
            }
        }
    }

    /// `op` evaluated on `len` operand values, gathered without allocating for up to
    /// three (every operator and most domain functions): `None` when an operand is
    /// unknown, `Some(None)` when `op` is not defined there.
    fn eval_known(
        &self,
        op: OpKey,
        len: usize,
        mut values: impl Iterator<Item = Option<Value>>,
    ) -> Option<Option<Value>> {
        if len <= 3 {
            let mut inline = [Value::Bool(false), Value::Bool(false), Value::Bool(false)];
            for slot in &mut inline[..len] {
                *slot = values.next()??;
            }
            return Some(self.eval_op(op, &inline[..len]));
        }
        let gathered: Vec<Value> = values.collect::<Option<_>>()?;
        Some(self.eval_op(op, &gathered))
    }

    /// Ground evaluation: an operation without a value (an overflow, a division by
    /// zero, a function that refuses) leaves the node without one, that is unknown.
    fn eval_op(&self, op: OpKey, values: &[Value]) -> Option<Value> {
        match op {
            OpKey::App(f) => (self.logic.function(f)?)(values),
            OpKey::Field(field) => values
                .first()?
                .find_field(self.logic.terms().name(field))
                .cloned(),
            OpKey::Un(op) => ops::unary(op, values.first()?).ok(),
            OpKey::Bin(op) => {
                let [a, b] = values else { return None };
                ops::binary(op, a, b).ok()
            }
        }
    }

    /// Rebuilds per-root tables: members, order edges and bounds, disequalities.
    fn finalise_classes(&mut self) {
        let n = self.nodes.len();
        for node in 0..n as NodeId {
            self.find_compress(node);
        }
        if !self.logic.rules().is_empty() {
            // Members serve rule matching only.
            self.members = vec![Vec::new(); n];
            for node in 0..n as NodeId {
                let root = self.find(node);
                self.members[root as usize].push(node);
            }
        }
        self.succ.iter_mut().for_each(Vec::clear);
        self.diseqs.clear();
        self.edges.clear();
        for lit in &self.lits {
            let (a, b) = (self.find(lit.a), self.find(lit.b));
            match lit.rel {
                Rel::Lt | Rel::Le => self.edges.push((a, b, lit.rel == Rel::Lt)),
                Rel::Ne => self.diseqs.push((a.min(b), a.max(b))),
                Rel::Eq => {}
            }
        }
        if !self.edges.is_empty() && self.succ.len() < n {
            self.succ.resize_with(n, Vec::new);
        }
        for &(a, b, strict) in &self.edges {
            self.succ[a as usize].push((b, strict));
        }
        let edges = std::mem::take(&mut self.edges);
        self.bounds.clear();
        self.bounds.resize(n, (None, None));
        for root in 0..n {
            if let Some(number) = self.state[root].value.as_ref().and_then(bound_number) {
                let exact = Some(Bound {
                    value: number,
                    strict: false,
                });
                self.bounds[root].0 = exact;
                self.bounds[root].1 = exact;
            }
        }
        // Bellman-Ford: bounds only come from constants, so they settle within as
        // many rounds as there are edges.
        for _ in 0..=edges.len() {
            let mut changed = false;
            for &(a, b, strict) in &edges {
                if let Some(up) = self.bounds[b as usize].1 {
                    let candidate = Bound {
                        value: up.value,
                        strict: up.strict || strict,
                    };
                    if tighter_upper(candidate, self.bounds[a as usize].1) {
                        self.bounds[a as usize].1 = Some(candidate);
                        changed = true;
                    }
                }
                if let Some(low) = self.bounds[a as usize].0 {
                    let candidate = Bound {
                        value: low.value,
                        strict: low.strict || strict,
                    };
                    if tighter_lower(candidate, self.bounds[b as usize].0) {
                        self.bounds[b as usize].0 = Some(candidate);
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        self.edges = edges;
    }

    fn check_order(&mut self) {
        for root in 0..self.nodes.len() {
            if let (Some(low), Some(up)) = (self.bounds[root].0, self.bounds[root].1)
                && (low.value > up.value || (low.value == up.value && (low.strict || up.strict)))
            {
                {
                    let reason = format!(
                        "`{}` would be {} {} and {} {}",
                        self.node_text(root as NodeId),
                        if low.strict { "above" } else { "at least" },
                        number_text(low.value),
                        if up.strict { "below" } else { "at most" },
                        number_text(up.value),
                    );
                    self.set_conflict(reason);
                    return;
                }
            }
        }
        for root in 0..self.succ.len() as NodeId {
            for i in 0..self.succ[root as usize].len() {
                let (next, strict) = self.succ[root as usize][i];
                if strict && self.path(next, root).is_some() {
                    let reason = format!(
                        "`{}` would be below itself (a cycle of `<` through `{}`)",
                        self.node_text(root),
                        self.node_text(next)
                    );
                    self.set_conflict(reason);
                    return;
                }
            }
        }
    }

    fn check_disequalities(&mut self) {
        for i in 0..self.diseqs.len() {
            let (a, b) = self.diseqs[i];
            let same_value = match (&self.state[a as usize].value, &self.state[b as usize].value) {
                (Some(x), Some(y)) => x.equals(y) == Some(true),
                _ => false,
            };
            if a == b || same_value {
                let reason = format!(
                    "`{}` and `{}` are equal, yet they must differ",
                    self.node_text(a),
                    self.node_text(b)
                );
                self.set_conflict(reason);
                return;
            }
        }
    }

    fn propagate_clauses(&mut self) -> bool {
        let mut changed = false;
        for i in 0..self.clauses.len() {
            if self.clauses[i].done {
                continue;
            }
            let sides = self.clauses[i].sides.clone();
            let truths: Vec<Truth> = sides
                .iter()
                .map(|&(term, polarity)| {
                    let truth = self.truth(term, &Env::new());
                    if polarity { truth } else { truth.negate() }
                })
                .collect();
            if truths.contains(&Truth::True) {
                self.clauses[i].done = true;
            } else if truths.iter().all(|&t| t == Truth::False) {
                let text: Vec<String> = sides
                    .iter()
                    .map(|&(term, polarity)| {
                        let term = self.logic.terms().display(term).to_string();
                        if polarity { term } else { format!("!({term})") }
                    })
                    .collect();
                self.set_conflict(format!("none of {} holds", text.join(" || ")));
                return changed;
            } else if truths.iter().filter(|&&t| t == Truth::Unknown).count() == 1 {
                let Some(k) = truths.iter().position(|&t| t == Truth::Unknown) else {
                    continue;
                };
                self.clauses[i].done = true;
                let (term, polarity) = sides[k];
                self.add_atom(term, polarity);
                changed = true;
            }
        }
        changed
    }

    /// A path along the order graph from `from` to `to` (roots): `Some(strict)`, where
    /// `strict` says whether some path has a strict edge.
    fn path(&self, from: NodeId, to: NodeId) -> Option<bool> {
        // Most nodes have no order edge out: no walk, no allocation.
        if self
            .succ
            .get(from as usize)
            .is_none_or(|edges| edges.is_empty())
        {
            return None;
        }
        // States: (node, strict so far); each visited at most twice.
        let n = self.nodes.len();
        let mut seen = vec![[false; 2]; n];
        let mut stack = vec![(from, false)];
        let mut found: Option<bool> = None;
        while let Some((node, strict)) = stack.pop() {
            let slot = &mut seen[node as usize][usize::from(strict)];
            if *slot {
                continue;
            }
            *slot = true;
            for &(next, edge_strict) in &self.succ[node as usize] {
                let strict = strict || edge_strict;
                if next == to {
                    if strict {
                        return Some(true);
                    }
                    found = Some(false);
                }
                stack.push((next, strict));
            }
        }
        found
    }
}

/// Normalises `a op b` (negated unless `polarity`) to a relation: `>` and `>=` swap
/// their operands, negation flips `==`/`!=` and `<`/`>=`.
fn normalise(op: BinOp, a: TermId, b: TermId, polarity: bool) -> (Rel, TermId, TermId) {
    let op = if polarity {
        op
    } else {
        match op {
            BinOp::Eq => BinOp::Ne,
            BinOp::Ne => BinOp::Eq,
            BinOp::Lt => BinOp::Ge,
            BinOp::Le => BinOp::Gt,
            BinOp::Gt => BinOp::Le,
            BinOp::Ge => BinOp::Lt,
            other => other,
        }
    };
    match op {
        BinOp::Eq => (Rel::Eq, a, b),
        BinOp::Ne => (Rel::Ne, a, b),
        BinOp::Lt => (Rel::Lt, a, b),
        BinOp::Le => (Rel::Le, a, b),
        BinOp::Gt => (Rel::Lt, b, a),
        _ => (Rel::Le, b, a),
    }
}

fn tighter_upper(candidate: Bound, current: Option<Bound>) -> bool {
    match current {
        None => true,
        Some(current) => {
            candidate.value < current.value
                || (candidate.value == current.value && candidate.strict && !current.strict)
        }
    }
}

fn tighter_lower(candidate: Bound, current: Option<Bound>) -> bool {
    match current {
        None => true,
        Some(current) => {
            candidate.value > current.value
                || (candidate.value == current.value && candidate.strict && !current.strict)
        }
    }
}

fn number_text(value: f64) -> String {
    if value.fract() == 0.0 && value.abs() < 1e15 {
        format!("{}", value as i64)
    } else {
        format!("{value}")
    }
}

/// `&&` or `||` on sides that may have no value (Kleene's, [`ops::and`]): a value as
/// soon as one side decides it.
fn kleene(op: BinOp, a: Option<&Value>, b: Option<&Value>) -> Option<Value> {
    let side = |v: Option<&Value>| v.and_then(Value::boolean).ok_or(());
    let result = match op {
        BinOp::Or => ops::or(|| side(a), || side(b)),
        _ => ops::and(|| side(a), || side(b)),
    };
    result.ok().map(Value::Bool)
}

/// A value as a numeric bound: NaN bounds nothing (no comparison with it has a value).
fn bound_number(value: &Value) -> Option<f64> {
    value.number().filter(|n| !n.is_nan())
}
