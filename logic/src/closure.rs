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

use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::hash::{BuildHasherDefault, Hash, Hasher};
use std::mem::take;

use super::Logic;
use super::facts::Facts;
use super::ops;

mod buffers;
use super::query::Truth;
use super::term::{BinOp, Symbol, Term, TermId, UnOp, Value};
use buffers::Buffers;

/// FxHash: the keys here are small integers and short vectors of them; SipHash's
/// resistance to collisions chosen by an attacker buys nothing inside one query.
#[derive(Default, Clone, Copy)]
pub(crate) struct FxHasher(u64);

impl Hasher for FxHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            self.write_u64(u64::from(byte));
        }
    }

    fn write_u8(&mut self, i: u8) {
        self.write_u64(u64::from(i));
    }

    fn write_u32(&mut self, i: u32) {
        self.write_u64(u64::from(i));
    }

    fn write_usize(&mut self, i: usize) {
        self.write_u64(i as u64);
    }

    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

pub(crate) type FxMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;

/// A map that stays a vector scanned linearly while it is small: most closures have
/// a dozen nodes, and hashing their keys (values, argument lists) costs more than
/// comparing them.
#[derive(Clone, Debug)]
pub(crate) struct SmallMap<K, V> {
    small: Vec<(K, V)>,
    large: Option<FxMap<K, V>>,
}

impl<K, V> Default for SmallMap<K, V> {
    fn default() -> Self {
        SmallMap {
            small: Vec::new(),
            large: None,
        }
    }
}

impl<K: Eq + Hash, V> SmallMap<K, V> {
    const LINEAR: usize = 24;

    pub(crate) fn get(&self, key: &K) -> Option<&V> {
        match &self.large {
            Some(map) => map.get(key),
            None => self.small.iter().find(|(k, _)| k == key).map(|(_, v)| v),
        }
    }

    pub(crate) fn contains_key(&self, key: &K) -> bool {
        self.get(key).is_some()
    }

    /// Inserts a key that is not there yet.
    pub(crate) fn insert_new(&mut self, key: K, value: V) {
        if let Some(map) = &mut self.large {
            map.insert(key, value);
        } else if self.small.len() < Self::LINEAR {
            self.small.push((key, value));
        } else {
            let mut map: FxMap<K, V> = self.small.drain(..).collect();
            map.insert(key, value);
            self.large = Some(map);
        }
    }

    pub(crate) fn clear(&mut self) {
        self.small.clear();
        self.large = None;
    }

    /// A map over a recycled vector (cleared here).
    fn from_vec(mut small: Vec<(K, V)>) -> Self {
        small.clear();
        SmallMap { small, large: None }
    }

    /// Its vector, to recycle.
    fn take_vec(&mut self) -> Vec<(K, V)> {
        self.large = None;
        std::mem::take(&mut self.small)
    }
}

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

/// The arguments of a compound node: inline up to three (every operator and most
/// domain functions), so building and hashing a signature allocates nothing.
#[derive(Clone, Debug)]
pub(crate) enum Args {
    Inline(u8, [NodeId; 3]),
    Heap(Box<[NodeId]>),
}

impl Args {
    fn from_slice(ids: &[NodeId]) -> Args {
        if ids.len() <= 3 {
            let mut inline = [0; 3];
            inline[..ids.len()].copy_from_slice(ids);
            Args::Inline(ids.len() as u8, inline)
        } else {
            Args::Heap(ids.into())
        }
    }
}

impl std::ops::Deref for Args {
    type Target = [NodeId];

    fn deref(&self) -> &[NodeId] {
        match self {
            Args::Inline(len, inline) => &inline[..usize::from(*len)],
            Args::Heap(ids) => ids,
        }
    }
}

impl FromIterator<NodeId> for Args {
    fn from_iter<I: IntoIterator<Item = NodeId>>(iter: I) -> Args {
        let mut inline = [0; 3];
        let mut len = 0;
        let mut iter = iter.into_iter();
        for id in iter.by_ref() {
            if len == 3 {
                let mut heap = inline.to_vec();
                heap.push(id);
                heap.extend(iter);
                return Args::Heap(heap.into());
            }
            inline[len] = id;
            len += 1;
        }
        Args::Inline(len as u8, inline)
    }
}

impl PartialEq for Args {
    fn eq(&self, other: &Args) -> bool {
        **self == **other
    }
}

impl Eq for Args {}

impl Hash for Args {
    fn hash<H: Hasher>(&self, state: &mut H) {
        (**self).hash(state);
    }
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

    // ---- evaluation --------------------------------------------------------------

    /// The class and value of a term (store term, rule holes bound by `env`), without
    /// adding it to the closure.
    pub(crate) fn resolve(&self, term: TermId, env: &Env) -> Resolved {
        if let Some(&node) = self.term_nodes.get(&term) {
            let class = self.find(node);
            return Resolved {
                class: Some(class),
                value: self.state[class as usize].value.clone(),
            };
        }
        let store = self.logic.terms();
        let single: [TermId; 1];
        let pair: [TermId; 2];
        let (key_op, args): (OpKey, &[TermId]) = match store.get(term) {
            // A constant outside the closure: its value says all (bounds, equality).
            Some(Term::Const(value)) => {
                return Resolved {
                    class: None,
                    value: Some(value.clone()),
                };
            }
            Some(Term::Var(symbol)) => {
                let Some(node) = self.lookup(&NodeKey::Var(*symbol)) else {
                    let value = self
                        .loose
                        .binary_search_by_key(symbol, |(var, _)| *var)
                        .ok()
                        .map(|i| self.loose[i].1.clone());
                    return Resolved { class: None, value };
                };
                let class = self.find(node);
                return Resolved {
                    class: Some(class),
                    value: self.state[class as usize].value.clone(),
                };
            }
            Some(Term::Hole(hole)) => return env_get(env, *hole).cloned().unwrap_or_default(),
            None => return Resolved::default(),
            Some(Term::App(f, args)) => (OpKey::App(*f), &args[..]),
            Some(Term::Field(base, field)) => {
                single = [*base];
                (OpKey::Field(*field), &single[..])
            }
            Some(Term::Unary(op, a)) => {
                single = [*a];
                (OpKey::Un(*op), &single[..])
            }
            Some(Term::Binary(op, a, b)) => {
                pair = [*a, *b];
                (OpKey::Bin(*op), &pair[..])
            }
        };
        // Up to three operands (every operator, most domain functions) on the stack.
        let mut inline: [Resolved; 3] = Default::default();
        let mut heap: Vec<Resolved> = Vec::new();
        let resolved: &mut [Resolved] = if args.len() <= 3 {
            for (slot, &arg) in inline.iter_mut().zip(args) {
                *slot = self.resolve(arg, env);
            }
            &mut inline[..args.len()]
        } else {
            heap.extend(args.iter().map(|&arg| self.resolve(arg, env)));
            &mut heap
        };
        let roots: Option<Args> = resolved.iter().map(|r| r.class).collect();
        let class =
            roots.and_then(|roots| self.sig.get(&(key_op, roots)).map(|&node| self.find(node)));
        if let Some(class) = class
            && let Some(value) = &self.state[class as usize].value
        {
            return Resolved {
                class: Some(class),
                value: Some(value.clone()),
            };
        }
        let value = if let OpKey::Bin(connective @ (BinOp::And | BinOp::Or)) = key_op {
            let side = |i: usize| resolved.get(i).and_then(|r| r.value.as_ref());
            kleene(connective, side(0), side(1))
        } else {
            let values = resolved.iter_mut().map(|r| r.value.take());
            self.eval_known(key_op, args.len(), values).flatten()
        };
        Resolved { class, value }
    }

    /// The truth of a boolean term (rule holes bound by `env`).
    pub(crate) fn truth(&self, term: TermId, env: &Env) -> Truth {
        let store = self.logic.terms();
        match store.get(term) {
            Some(Term::Unary(UnOp::Not, a)) => self.truth(*a, env).negate(),
            Some(Term::Binary(BinOp::And, a, b)) => self.truth(*a, env).and(self.truth(*b, env)),
            Some(Term::Binary(BinOp::Or, a, b)) => self.truth(*a, env).or(self.truth(*b, env)),
            Some(Term::Binary(op, a, b)) if op.is_comparison() => {
                let (rel, a, b) = normalise(*op, *a, *b, true);
                if a == b && !self.logic.terms().has_holes(a) {
                    // The same term: reflexivity, even for a term no fact mentions. Not
                    // for a value (NaN is not equal to itself), nor for a term whose
                    // evaluation failed (`1 / 0 == 1 / 0` has no value).
                    let same = self.resolve(a, env);
                    if same.value.is_none() && !self.evaluation_failed(a) {
                        return Truth::from_bool(matches!(rel, Rel::Eq | Rel::Le));
                    }
                    return self.relation(rel, &same, &same);
                }
                self.relation(rel, &self.resolve(a, env), &self.resolve(b, env))
            }
            Some(Term::Const(Value::Bool(b))) => Truth::from_bool(*b),
            Some(_) => {
                let resolved = self.resolve(term, env);
                if let Some(Value::Bool(b)) = resolved.value {
                    return Truth::from_bool(b);
                }
                Truth::Unknown
            }
            None => Truth::Unknown,
        }
    }

    /// Whether a term without a value reads only variables that have one: then its
    /// evaluation failed (LANGUAGE.md §8.1), it is not merely unknown yet.
    fn evaluation_failed(&self, term: TermId) -> bool {
        let mut vars = Vec::new();
        self.logic.terms().collect_vars(term, &mut vars);
        vars.iter().all(|&var| self.var_value(var).is_some())
    }

    /// The value of a state variable in this closure, when known.
    fn var_value(&self, var: Symbol) -> Option<&Value> {
        match self.lookup(&NodeKey::Var(var)) {
            Some(node) => self.state[self.find(node) as usize].value.as_ref(),
            None => self
                .loose
                .binary_search_by_key(&var, |(v, _)| *v)
                .ok()
                .map(|i| &self.loose[i].1),
        }
    }

    fn relation(&self, rel: Rel, a: &Resolved, b: &Resolved) -> Truth {
        match rel {
            Rel::Eq => self.equal(a, b),
            Rel::Ne => self.equal(a, b).negate(),
            Rel::Lt => self.less(a, b, true),
            Rel::Le => self.less(a, b, false),
        }
    }

    fn equal(&self, a: &Resolved, b: &Resolved) -> Truth {
        // Values first: a class whose value is NaN is not equal to itself.
        if let (Some(x), Some(y)) = (&a.value, &b.value) {
            return x.equals(y).map_or(Truth::Unknown, Truth::from_bool);
        }
        if a.class.is_some() && a.class == b.class {
            return Truth::True;
        }
        if let (Some(ca), Some(cb)) = (a.class, b.class)
            && self.diseqs.contains(&(ca.min(cb), ca.max(cb)))
        {
            return Truth::False;
        }
        if self.less(a, b, true) == Truth::True || self.less(b, a, true) == Truth::True {
            return Truth::False;
        }
        Truth::Unknown
    }

    fn bounds(&self, r: &Resolved) -> (Option<Bound>, Option<Bound>) {
        if let Some(number) = r.value.as_ref().and_then(bound_number) {
            let exact = Some(Bound {
                value: number,
                strict: false,
            });
            return (exact, exact);
        }
        match r.class {
            Some(class) => (
                self.bounds.get(class as usize).and_then(|b| b.0),
                self.bounds.get(class as usize).and_then(|b| b.1),
            ),
            None => (None, None),
        }
    }

    /// `a < b` (`strict`) or `a <= b`.
    fn less(&self, a: &Resolved, b: &Resolved, strict: bool) -> Truth {
        if let (Some(x), Some(y)) = (&a.value, &b.value) {
            return match x.compare(y) {
                Some(ordering) => Truth::from_bool(if strict {
                    ordering.is_lt()
                } else {
                    ordering.is_le()
                }),
                None => Truth::Unknown,
            };
        }
        if a.class.is_some() && a.class == b.class {
            return Truth::from_bool(!strict);
        }
        let (low_a, up_a) = self.bounds(a);
        let (low_b, up_b) = self.bounds(b);
        if let (Some(up), Some(low)) = (up_a, low_b) {
            let proved = if strict {
                up.value < low.value || (up.value == low.value && (up.strict || low.strict))
            } else {
                up.value <= low.value
            };
            if proved {
                return Truth::True;
            }
        }
        if let (Some(low), Some(up)) = (low_a, up_b) {
            // `a < b` is false when `a >= b`; `a <= b` is false when `a > b`.
            let refuted = if strict {
                low.value >= up.value
            } else {
                low.value > up.value || (low.value == up.value && (low.strict || up.strict))
            };
            if refuted {
                return Truth::False;
            }
        }
        if let (Some(ca), Some(cb)) = (a.class, b.class) {
            if let Some(path_strict) = self.path(ca, cb)
                && (path_strict || !strict)
            {
                return Truth::True;
            }
            if let Some(path_strict) = self.path(cb, ca)
                && (!strict || path_strict)
            {
                // b <= a refutes a < b; b < a refutes a <= b.
                return Truth::False;
            }
        }
        Truth::Unknown
    }

    // ---- rules -------------------------------------------------------------------

    /// One round of forward saturation; returns how many atoms were derived.
    fn saturate(&mut self) -> usize {
        let logic = self.logic;
        let mut matches: Vec<(usize, Env)> = Vec::new();
        for (index, rule) in logic.rules().iter().enumerate() {
            let mut found = Vec::new();
            self.match_premises(&rule.premises, Env::new(), 0, &mut found);
            matches.extend(found.into_iter().map(|env| (index, env)));
        }
        let mut derived = 0;
        for (index, env) in matches {
            let rule = &logic.rules()[index];
            if rule.is_inconsistency() {
                let premises: Vec<String> = rule
                    .premises
                    .iter()
                    .map(|&p| self.pattern_text(p, &env))
                    .collect();
                self.set_conflict(format!(
                    "rule `{}` forbids {} together",
                    rule.name,
                    premises.join(", ")
                ));
                return derived;
            }
            for &conclusion in &rule.conclusions {
                if self.derived.len() >= logic.limits().max_derived {
                    return derived;
                }
                if self.add_pattern_atom(conclusion, &env, true) {
                    derived += 1;
                    let text = self.pattern_text(conclusion, &env);
                    self.derived.push(format!("{text}  (rule `{}`)", rule.name));
                }
            }
        }
        derived
    }

    const MAX_MATCHES: usize = 256;

    /// Every binding of the holes that makes all `premises` (from `index` on) true:
    /// unbound premises match the closure's atoms, bound ones are evaluated.
    pub(crate) fn match_premises(
        &self,
        premises: &[TermId],
        env: Env,
        index: usize,
        out: &mut Vec<Env>,
    ) {
        if out.len() >= Self::MAX_MATCHES {
            return;
        }
        let Some(&premise) = premises.get(index) else {
            out.push(env);
            return;
        };
        if self.pattern_bound(premise, &env) {
            if self.truth(premise, &env) == Truth::True {
                self.match_premises(premises, env, index + 1, out);
            }
            return;
        }
        let Some((rel, pa, pb)) = self.pattern_relation(premise) else {
            return;
        };
        for lit in &self.lits {
            if lit.rel != rel {
                continue;
            }
            let (a, b) = (self.find(lit.a), self.find(lit.b));
            let mut orientations = vec![(a, b)];
            if matches!(rel, Rel::Eq | Rel::Ne) && a != b {
                orientations.push((b, a));
            }
            for (a, b) in orientations {
                let mut first = Vec::new();
                self.match_class(pa, a, env.clone(), &mut first);
                for env in first {
                    let mut second = Vec::new();
                    self.match_class(pb, b, env, &mut second);
                    for env in second {
                        self.match_premises(premises, env, index + 1, out);
                    }
                }
            }
        }
    }

    /// A premise as a relation between two patterns.
    fn pattern_relation(&self, premise: TermId) -> Option<(Rel, TermId, TermId)> {
        let store = self.logic.terms();
        let mut polarity = true;
        let mut term = premise;
        while let Some(Term::Unary(UnOp::Not, inner)) = store.get(term) {
            polarity = !polarity;
            term = *inner;
        }
        match store.get(term)? {
            Term::Binary(op, a, b) if op.is_comparison() => Some(normalise(*op, *a, *b, polarity)),
            _ => None,
        }
    }

    /// Whether every hole of a pattern is bound.
    fn pattern_bound(&self, pattern: TermId, env: &Env) -> bool {
        let mut holes = Vec::new();
        super::rules::collect_holes(self.logic.terms(), pattern, &mut holes);
        holes.iter().all(|&hole| env_get(env, hole).is_some())
    }

    /// Matches a pattern against the members of a class (modulo equality).
    fn match_class(&self, pattern: TermId, class: NodeId, env: Env, out: &mut Vec<Env>) {
        let store = self.logic.terms();
        let class = self.find(class);
        let class_value = self.state.get(class as usize).and_then(|s| s.value.clone());
        match store.get(pattern) {
            Some(Term::Hole(hole)) => match env_get(&env, *hole) {
                Some(bound) => {
                    let same_class = bound.class == Some(class);
                    let same_value = matches!((&bound.value, &class_value),
                        (Some(x), Some(y)) if x.equals(y) == Some(true));
                    if same_class || same_value {
                        out.push(env);
                    }
                }
                None => {
                    let mut env = env;
                    env.push((
                        *hole,
                        Resolved {
                            class: Some(class),
                            value: class_value,
                        },
                    ));
                    out.push(env);
                }
            },
            Some(Term::Const(value))
                if class_value.is_some_and(|known| known.equals(value) == Some(true)) =>
            {
                out.push(env);
            }
            Some(Term::Const(_)) => {}
            Some(Term::Var(symbol)) => {
                if let Some(node) = self.lookup(&NodeKey::Var(*symbol))
                    && self.find(node) == class
                {
                    out.push(env);
                }
            }
            Some(term) => {
                let (op, args): (OpKey, Vec<TermId>) = match term {
                    Term::App(f, args) => (OpKey::App(*f), args.to_vec()),
                    Term::Field(base, field) => (OpKey::Field(*field), vec![*base]),
                    Term::Unary(op, a) => (OpKey::Un(*op), vec![*a]),
                    Term::Binary(op, a, b) => (OpKey::Bin(*op), vec![*a, *b]),
                    _ => return,
                };
                let Some(members) = self.members.get(class as usize) else {
                    return;
                };
                for &member in members {
                    let NodeKey::Op(member_op, member_args) = &self.nodes[member as usize] else {
                        continue;
                    };
                    if *member_op != op || member_args.len() != args.len() {
                        continue;
                    }
                    let mut envs = vec![env.clone()];
                    for (&pattern_arg, &node_arg) in args.iter().zip(member_args.iter()) {
                        let mut next = Vec::new();
                        for env in envs {
                            self.match_class(pattern_arg, node_arg, env, &mut next);
                        }
                        envs = next;
                    }
                    out.extend(envs);
                }
            }
            None => {}
        }
    }

    /// Matches a rule conclusion against a query term (backward chaining): holes bind
    /// to what the query's subterms denote.
    pub(crate) fn match_query(&self, pattern: TermId, query: TermId, env: Env, out: &mut Vec<Env>) {
        let store = self.logic.terms();
        match (store.get(pattern), store.get(query)) {
            (Some(Term::Hole(hole)), _) => {
                let resolved = self.resolve(query, &Env::new());
                match env_get(&env, *hole) {
                    Some(bound) => {
                        if self.equal(bound, &resolved) == Truth::True {
                            out.push(env);
                        }
                    }
                    None => {
                        let mut env = env;
                        env.push((*hole, resolved));
                        out.push(env);
                    }
                }
            }
            (Some(Term::App(f, pargs)), Some(Term::App(g, qargs)))
                if f == g && pargs.len() == qargs.len() =>
            {
                self.match_args(pargs, qargs, env, out);
            }
            (Some(Term::Binary(op, pa, pb)), Some(Term::Binary(oq, qa, qb))) if op == oq => {
                self.match_args(&[*pa, *pb], &[*qa, *qb], env, out);
            }
            (Some(Term::Unary(op, pa)), Some(Term::Unary(oq, qa))) if op == oq => {
                self.match_query(*pa, *qa, env, out);
            }
            (Some(Term::Field(pa, pf)), Some(Term::Field(qa, qf))) if pf == qf => {
                self.match_query(*pa, *qa, env, out);
            }
            _ => {
                let (p, q) = (
                    self.resolve(pattern, &env),
                    self.resolve(query, &Env::new()),
                );
                if self.equal(&p, &q) == Truth::True {
                    out.push(env);
                }
            }
        }
    }

    fn match_args(&self, patterns: &[TermId], queries: &[TermId], env: Env, out: &mut Vec<Env>) {
        let mut envs = vec![env];
        for (&pattern, &query) in patterns.iter().zip(queries) {
            let mut next = Vec::new();
            for env in envs {
                self.match_query(pattern, query, env, &mut next);
            }
            envs = next;
        }
        out.extend(envs);
    }

    // ---- text ----------------------------------------------------------------------

    pub(crate) fn node_text(&self, node: NodeId) -> String {
        let mut out = String::new();
        self.write_node(node, &mut out, 0);
        out
    }

    fn write_node(&self, node: NodeId, out: &mut String, depth: usize) {
        let store = self.logic.terms();
        let Some(key) = self.nodes.get(node as usize) else {
            return;
        };
        if depth > 8 {
            out.push('…');
            return;
        }
        match key {
            NodeKey::Var(symbol) => out.push_str(store.name(*symbol)),
            NodeKey::Const(value) => {
                let _ = write!(out, "{value}");
            }
            NodeKey::Opaque(term) => {
                let _ = write!(out, "{}", store.display(*term));
            }
            NodeKey::Op(OpKey::App(f), args) => {
                out.push_str(store.name(*f));
                out.push('(');
                for (i, &arg) in args.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    self.write_node(arg, out, depth + 1);
                }
                out.push(')');
            }
            NodeKey::Op(OpKey::Field(field), args) => {
                if let Some(&base) = args.first() {
                    self.write_node(base, out, depth + 1);
                }
                out.push('.');
                out.push_str(store.name(*field));
            }
            NodeKey::Op(OpKey::Un(op), args) => {
                out.push_str(op.as_str());
                out.push('(');
                if let Some(&a) = args.first() {
                    self.write_node(a, out, depth + 1);
                }
                out.push(')');
            }
            NodeKey::Op(OpKey::Bin(op), args) => {
                out.push('(');
                if let [a, b] = **args {
                    self.write_node(a, out, depth + 1);
                    let _ = write!(out, " {} ", op.as_str());
                    self.write_node(b, out, depth + 1);
                }
                out.push(')');
            }
        }
    }

    /// A rule pattern printed with its holes replaced by what they are bound to.
    fn pattern_text(&self, pattern: TermId, env: &Env) -> String {
        let store = self.logic.terms();
        match store.get(pattern) {
            Some(Term::Hole(hole)) => match env_get(env, *hole) {
                Some(Resolved {
                    class: Some(class), ..
                }) => self.representative_text(*class),
                Some(Resolved {
                    value: Some(value), ..
                }) => value.to_string(),
                _ => store.name(*hole).to_owned(),
            },
            Some(Term::App(f, args)) => {
                let args: Vec<String> = args.iter().map(|&a| self.pattern_text(a, env)).collect();
                format!("{}({})", store.name(*f), args.join(", "))
            }
            Some(Term::Field(base, field)) => {
                format!("{}.{}", self.pattern_text(*base, env), store.name(*field))
            }
            Some(Term::Unary(op, a)) => format!("{op}({})", self.pattern_text(*a, env)),
            Some(Term::Binary(op, a, b)) => format!(
                "{} {} {}",
                self.pattern_text(*a, env),
                op.as_str(),
                self.pattern_text(*b, env)
            ),
            Some(Term::Const(_)) | Some(Term::Var(_)) | None => store.display(pattern).to_string(),
        }
    }

    /// The simplest member of a class, to name it: a variable, else a constant, else
    /// the first member.
    fn representative_text(&self, class: NodeId) -> String {
        let members = self
            .members
            .get(class as usize)
            .map_or(&[][..], Vec::as_slice);
        let pick = members
            .iter()
            .find(|&&m| matches!(self.nodes[m as usize], NodeKey::Var(_)))
            .or_else(|| {
                members
                    .iter()
                    .find(|&&m| matches!(self.nodes[m as usize], NodeKey::Const(_)))
            })
            .or(members.first())
            .copied()
            .unwrap_or(class);
        self.node_text(pick)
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
