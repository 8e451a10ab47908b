//! `roar-logic`: the logic engine of an agent: values, terms, facts, rules, consistency
//! and planning.
//!
//! docs/DESIGN.md, §3.1: on every constraint an agent decides, in microseconds, whether it
//! already holds, whether it contradicts a constraint it holds, and which sequence of
//! its tasks would make it true. This module is that decision, and nothing else: it
//! knows nothing of agents, messages or tokio. The runtime owns one [`Logic`] per agent
//! and one or more [`Facts`] (for instance the current values, and the active
//! constraints).
//!
//! # Shape
//! - [`ops`]: the language's operators, for the whole project: their symbols and
//!   precedence, and what they compute on values (the interpreter, this engine and
//!   generated code all call it).
//! - [`term`]: interned terms ([`TermId`] is a `u32`) built through [`TermStore`]'s
//!   constructors, which is what generated code calls.
//! - [`facts`]: fact sets. A variable's value is replaced in place
//!   ([`Facts::set_value`]); nothing is derived until a query asks.
//! - Reasoning (`closure`, private) is built per query over a fact set (values of
//!   variables no atom mentions stay plain look-ups outside it): a union-find
//!   with congruence closure for `==`, ground evaluation through the registered domain
//!   functions ([`Logic::register_function`]) and arithmetic, per-class numeric bounds
//!   and an order graph for `< <= > >=`, then bounded forward saturation of the
//!   domain's rules. [`Knowledge`] keeps one such closure to answer many queries.
//! - Queries: [`Logic::holds`] answers [`Truth`]; [`Logic::consistent`] answers
//!   `Ok` or a [`Conflict`] naming the facts that clash, with a readable proof.
//! - [`plan`]: shortest sequences of tasks ([`Logic::plan`]): by regression from the
//!   goal when its tasks and goal are literals (`regress`, private), by a forward
//!   search over states otherwise.
//! - [`ground`]: parametrised tasks, templates whose instances are made by matching
//!   the goal against their posts ([`Logic::ground`]) before planning.
//!
//! # Semantics of the builtin theory
//! - `==` is an equivalence and a congruence: from `x == y`, `f(x)` and `f(y)` are one
//!   class. A class holds at most one value; two different values are a conflict.
//! - A term whose arguments all have known values is evaluated (domain function,
//!   arithmetic, field access, comparison, by [`ops`]); its value joins its class. An
//!   operation that has no value there (an int overflow, a division by zero, a double
//!   that is not finite, NaN compared) leaves the term without one: unknown. `&&` and
//!   `||` are Kleene's: `a && b` is false once either side is false, the other known
//!   or not.
//! - `<`, `<=`, `>`, `>=` are strict and non-strict orders on numbers: bounds propagate
//!   along them (from `y < 9` and `z < y`, `z < 12`), a strict cycle (`h < h`) or a
//!   lower bound above an upper bound is a conflict. `!(a < b)` is `a >= b`.
//! - `||` is kept as a clause: it is a conflict when all its sides are false, and when
//!   all sides but one are false the remaining one is asserted.
//! - `holds(p)` is `True` when `p` evaluates to true on the closure, or (when rules or
//!   clauses are present) when adding `!p` is inconsistent; `False` symmetrically;
//!   `Unknown` otherwise. On an inconsistent fact set every query answers `Unknown`:
//!   ask [`Logic::check`] first.
//! - Not (yet) covered: `a <= b` and `b <= a` do not merge `a` and `b`; bounds are
//!   real-valued, so `n > 2 && n < 3` on an `int` is not seen as empty; no arithmetic
//!   reasoning on unknown terms (`x + 1 > x` is unknown).
//!
//! # Rules (LANGUAGE.md §6)
//! A rule `premises |- conclusions` has holes (logic variables) that match any class.
//! Forward, rules are saturated for a bounded number of rounds ([`Limits`]): a premise
//! with unbound holes is matched against the atoms of the closure (modulo equality of
//! their arguments), a premise whose holes are all bound is evaluated. A rule with no
//! conclusion makes its match a conflict. Backward, a query that the closure leaves
//! unknown is matched against each rule's conclusions and the premises, instantiated,
//! are evaluated on the closure (one step: longer chains come from the saturation).
//! Last, a query still unknown is refuted: it holds when its negation is inconsistent
//! with the facts, and is false when it is.
//!
//! # Planning semantics
//! See [`plan`]: states are fact sets; a task applies when its pre holds and its post
//! does not already hold; applying it forgets every fact that mentions a variable its
//! post mentions (the frame rule: facts over other variables are kept) and asserts the
//! post; the result must be consistent.

pub mod facts;
pub mod ground;
pub mod names;
pub mod ops;
pub mod plan;
pub mod term;
pub mod value;

mod closure;
mod protected;
mod query;
mod regress;
mod rules;

use std::collections::BTreeMap;
use std::fmt;
use std::sync::{Arc, OnceLock};

pub use facts::{AtomFact, FactId, FactOrigin, Facts, Provenance, ValueFact};
pub use plan::{
    NoPlan, NoPlanReason, Plan, PlanOptions, ReplayError, Search, Step, StepError, Task, TaskError,
    TaskId,
};
pub use query::{ClashingFact, Conflict, Knowledge, Truth};
pub use rules::{Rule, RuleError, RuleId};
pub use term::{BinOp, Symbol, Term, TermDisplay, TermId, TermStore, UnOp, Value};

/// The evaluator of a domain function: given the argument values, its result, or `None`
/// when it is not defined there (the term then stays unknown).
pub type FunctionEval = Arc<dyn Fn(&[Value]) -> Option<Value> + Send + Sync>;

/// Bounds that keep every query in microseconds whatever the rules.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Rounds of forward saturation of the rules per closure.
    pub saturation_rounds: usize,
    /// Atoms that saturation may derive per closure.
    pub max_derived: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            saturation_rounds: 4,
            max_derived: 512,
        }
    }
}

/// One agent's logic: its terms, the domain's functions and rules, its tasks and
/// controllable variables.
#[derive(Clone, Default)]
pub struct Logic {
    terms: TermStore,
    functions: BTreeMap<Symbol, FunctionEval>,
    rules: Vec<Rule>,
    tasks: Vec<Task>,
    /// Controllable variables, sorted.
    controllable: Vec<Symbol>,
    /// For each variable, the tasks whose post mentions it (in registration order):
    /// planning reaches tasks through this index, never by scanning all of them.
    /// (By symbol index: symbols are dense.)
    producers: Vec<Vec<TaskId>>,
    /// The `(variable, value)` pairs the tasks' pres ask for, in registration order
    /// without duplicates: the candidate assignments of controllable variables.
    pre_asked: Vec<(Symbol, Value)>,
    /// The tasks' literals, what planning by regression reads.
    literals: regress::LiteralIndex,
    /// The instances of the parametrised tasks made so far ([`ground`]).
    instances: ground::Instances,
    /// The variables a template's post mentions, sorted: a task says how they change
    /// (so they are never assigned directly), though a template is no producer.
    template_posted: Vec<Symbol>,
    /// Per task: whether its post can hold on its own (a pure function of the logic,
    /// worked out once when planning first asks; forgotten when functions or rules
    /// change).
    post_consistent: Vec<OnceLock<bool>>,
    limits: Limits,
}

impl fmt::Debug for Logic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Logic")
            .field("terms", &self.terms.len())
            .field("functions", &self.functions.len())
            .field("rules", &self.rules.len())
            .field("tasks", &self.tasks.len())
            .finish()
    }
}

impl Logic {
    /// An empty logic: no functions, rules or tasks.
    pub fn new() -> Self {
        Self::default()
    }

    /// The terms, to read and print them.
    pub fn terms(&self) -> &TermStore {
        &self.terms
    }

    /// The terms, to build them.
    pub fn terms_mut(&mut self) -> &mut TermStore {
        &mut self.terms
    }

    /// The reasoning bounds.
    pub fn limits(&self) -> Limits {
        self.limits
    }

    /// Changes the reasoning bounds.
    pub fn set_limits(&mut self, limits: Limits) {
        self.limits = limits;
        self.forget_derived();
    }

    /// Registers (or replaces) the evaluator of the domain function `name`.
    pub fn register_function(
        &mut self,
        name: &str,
        eval: impl Fn(&[Value]) -> Option<Value> + Send + Sync + 'static,
    ) -> Symbol {
        let symbol = self.terms.symbol(name);
        self.functions.insert(symbol, Arc::new(eval));
        self.forget_derived();
        symbol
    }

    /// What was worked out from the functions, rules and limits, now changed.
    fn forget_derived(&mut self) {
        self.post_consistent.fill_with(OnceLock::new);
    }

    /// Whether task `id`'s post atoms, on their own, are consistent.
    pub(crate) fn post_consistent(&self, id: TaskId) -> bool {
        let Some(task) = self.task(id) else {
            return false;
        };
        *self.post_consistent[id.0 as usize].get_or_init(|| {
            let mut post = Facts::new();
            for &atom in &task.post {
                post.assert(atom, Provenance::Task(id));
            }
            self.knowledge(&post).is_consistent()
        })
    }

    pub(crate) fn function(&self, symbol: Symbol) -> Option<&FunctionEval> {
        self.functions.get(&symbol)
    }

    /// Adds a rule `premises |- conclusions`; an empty `conclusions` makes an
    /// inconsistency rule. Holes are the rule's logic variables.
    pub fn add_rule(
        &mut self,
        name: &str,
        premises: &[TermId],
        conclusions: &[TermId],
    ) -> Result<RuleId, RuleError> {
        let rule = rules::Rule::new(&self.terms, name, premises, conclusions)?;
        let id = RuleId(self.rules.len() as u32);
        self.rules.push(rule);
        self.forget_derived();
        Ok(id)
    }

    /// The rules, in order of addition.
    pub fn rules(&self) -> &[Rule] {
        &self.rules
    }

    /// Registers a task; ids are given in registration order (`TaskId(0)`, `1`, …).
    pub fn add_task(
        &mut self,
        name: &str,
        pre: &[TermId],
        post: &[TermId],
    ) -> Result<TaskId, TaskError> {
        let id = TaskId(self.tasks.len() as u32);
        let task = Task::new(&self.terms, id, name, pre, post)?;
        for &var in task.touched() {
            let slot = var.index() as usize;
            if self.producers.len() <= slot {
                self.producers.resize_with(slot + 1, Vec::new);
            }
            self.producers[slot].push(id);
        }
        let mut asked = Vec::new();
        for &atom in &task.pre {
            plan::asked_values(&self.terms, atom, true, &mut asked);
        }
        for pair in asked {
            if !self.pre_asked.contains(&pair) {
                self.pre_asked.push(pair);
            }
        }
        self.literals.add_task(&self.terms, &task);
        self.post_consistent.push(OnceLock::new());
        self.tasks.push(task);
        self.instances.task_added();
        Ok(id)
    }

    /// A task by id.
    pub fn task(&self, id: TaskId) -> Option<&Task> {
        self.tasks.get(id.0 as usize)
    }

    /// All tasks, in registration order.
    pub fn tasks(&self) -> &[Task] {
        &self.tasks
    }

    pub(crate) fn pre_asked(&self) -> &[(Symbol, Value)] {
        &self.pre_asked
    }

    /// Whether planning may assign `var` directly: a controllable that no task's post,
    /// nor any template's, mentions (LANGUAGE.md §5, "when no task says otherwise").
    pub(crate) fn assignable(&self, var: Symbol) -> bool {
        self.is_controllable(var)
            && self.producers_of(var).is_empty()
            && self.template_posted.binary_search(&var).is_err()
    }

    pub(crate) fn producers_of(&self, var: Symbol) -> &[TaskId] {
        self.producers
            .get(var.index() as usize)
            .map_or(&[], Vec::as_slice)
    }

    /// Whether some task's post gives `var` a value of its own (`var == c`,
    /// `c == var`, `var`, `!var`, `var != b` for a boolean `b`), whichever way the
    /// post is written. The runtime asks it before assigning a controllable that a
    /// requester set to a value: a task that sets `var` says how it changes, a post
    /// that only relates `var` to other variables (`goal == pos`) reads it as an input.
    pub fn task_sets_value_of(&self, var: Symbol) -> bool {
        let mut asked = Vec::new();
        self.producers_of(var).iter().any(|&id| {
            self.task(id).is_some_and(|task| {
                task.post.iter().any(|&atom| {
                    asked.clear();
                    plan::asked_values(&self.terms, atom, true, &mut asked);
                    asked.iter().any(|(v, _)| *v == var)
                })
            })
        })
    }

    /// Declares `var` controllable: planning may assign it directly, as a builtin
    /// step, when no task's post mentions it (LANGUAGE.md §5: "when no task says
    /// otherwise").
    pub fn set_controllable(&mut self, var: Symbol) {
        if let Err(i) = self.controllable.binary_search(&var) {
            self.controllable.insert(i, var);
        }
    }

    /// Whether `var` was declared controllable.
    pub fn is_controllable(&self, var: Symbol) -> bool {
        self.controllable.binary_search(&var).is_ok()
    }

    /// The reasoning over `facts`, to answer several queries for the price of one
    /// closure.
    pub fn knowledge<'a>(&'a self, facts: &'a Facts) -> Knowledge<'a> {
        Knowledge::new(self, facts)
    }

    /// Whether `p` holds on `facts`: true, false or unknown.
    pub fn holds(&self, facts: &Facts, p: TermId) -> Truth {
        self.knowledge(facts).holds(p)
    }

    /// Whether `p` can be added to `facts` without contradiction; otherwise the
    /// facts that clash with it (a minimal set) and why.
    pub fn consistent(&self, facts: &Facts, p: TermId) -> Result<(), Conflict> {
        query::consistent(self, facts, p)
    }

    /// Whether `facts` alone are consistent.
    pub fn check(&self, facts: &Facts) -> Result<(), Conflict> {
        match self.knowledge(facts).conflict() {
            Some(conflict) => Err(conflict),
            None => Ok(()),
        }
    }

    /// The value of a term on `facts`, when the facts determine it.
    pub fn evaluate(&self, facts: &Facts, term: TermId) -> Option<Value> {
        self.knowledge(facts).value_of(term)
    }
}
