//! Planning by regression from the goal (backward chaining, as the paper's logic
//! layer), over the *literal fragment* of the planning semantics of [`super::plan`].
//!
//! # The fragment
//! A *literal* is an atom that gives one variable a value: `v == c`, `c == v`, `v`
//! (`v == true`) and `!v` (`v == false`), `c` a constant (not a NaN, no integer beyond
//! ±2^53, where `==` across `int` and `double` would stop being transitive). A query is
//! in the fragment when the logic has no rule, its facts are values only (no atom), the
//! goal is literals, and every *relevant* task (below) has literal pres and posts. On
//! the fragment the engine's semantics is the textbook one, which regression is exact
//! for: a state is a value per variable; a literal holds when the variable's value is
//! `==` to its constant; a task applies when its pre holds; its post sets the values
//! it names and keeps every other (the frame rule). Values `==` to one another are one
//! literal ([`LiteralIndex`]), so two different literals of a variable exclude each
//! other.
//!
//! Two rules of [`super::plan`] need no work here. *A task whose post already holds
//! is skipped*: such a step changes nothing, so a shortest plan never has one (drop it
//! and the plan is shorter), and a search that returns shortest plans never proposes
//! one. *A controllable that no task's post mentions may be assigned*: the assignment
//! is a step with no pre whose post is the literal.
//!
//! # Relevance
//! From the goal's literals, a task is relevant when its post contains a relevant
//! literal (through the index from literals to the tasks that post them, so other tasks
//! are never looked at), and its pre's literals are relevant in turn. Every step of a
//! shortest plan is relevant: the last one must make a goal literal true (otherwise the
//! goal held before it), and so on backwards through the regressed subgoals. A task
//! outside the fragment whose post mentions a relevant variable could change a relevant
//! literal in ways the fragment does not model (`goal == pos` makes `goal == 5` true
//! when `pos` is 5): the query then goes to the forward search. Tasks outside the
//! fragment that only touch other variables cannot: they are never needed, and they
//! stay out of the search.
//!
//! # Search
//! Iterative deepening (IDA*) over subgoals (sets of literals, one per variable at
//! most): a subgoal is regressed through a relevant task that makes one of its
//! literals true and makes none false, into `(subgoal − post) ∪ pre`. Pruning:
//! - *h_max*, computed once per query by a forward relaxed reachability from the
//!   initial values over the relevant tasks: the cost of a literal is 0 when it holds
//!   initially, else one more than the cheapest task that posts it counts for its
//!   costliest pre literal. A subgoal costs its costliest literal, a lower bound on the
//!   length of any plan reaching it (admissible), so depths below the goal's cost are
//!   never searched and a branch stops as soon as its cost exceeds the steps left. An
//!   infinite cost proves that no plan exists at any length.
//! - *Memoisation*: a subgoal proven unreachable within `r` steps is not searched again
//!   with `r` or fewer (across iterations too), in a table capped at [`MEMO_CAP`]
//!   entries (beyond it, subgoals are searched again: slower, never wrong).
//! - *Duplicates*: two steps that regress a subgoal into the same subgoal (two tasks
//!   with the same literals, or two orders of independent tasks reaching one subgoal)
//!   are searched once.
//!
//! Memory per query is bounded: the per-query tables are linear in the literals and
//! tasks of the agent, the search stack holds at most `max_depth` levels of children,
//! and the memo at most [`MEMO_CAP`] subgoals. Time is bounded by the node budget: a
//! node is one step tried on one subgoal.

use std::cell::RefCell;

use super::Logic;
use super::closure::FxMap;
use super::facts::Facts;
use super::plan::{NoPlan, NoPlanReason, Plan, PlanOptions, Search, Step, TaskId};
use super::term::{Symbol, TermId, Value};

mod literals;

pub(crate) use literals::{LiteralIndex, breaking_tasks};
use literals::{TaskKind, literal_of, same_value};

/// A literal's index in the [`LiteralIndex`] (or past it, for a literal only the goal
/// of one query names).
pub(crate) type LitId = u32;

/// Subgoals proven unreachable that one query remembers at most.
pub(crate) const MEMO_CAP: usize = 1 << 16;

/// A cost no plan within any depth bound reaches.
const INF: u32 = u32::MAX;

/// One step of the search: a task, or the assignment that makes a literal true.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum StepRef {
    Task(u32),
    Assign(LitId),
}

/// A subgoal regressed through one step: its literals in the subgoal stack.
#[derive(Clone, Copy, Debug)]
struct Child {
    h: u32,
    step: StepRef,
    start: u32,
    len: u32,
}

/// A memoised subgoal: inline when short (the usual case), so that remembering one
/// allocates nothing.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum SubgoalKey {
    Inline(u8, [LitId; 7]),
    Heap(Box<[LitId]>),
}

impl SubgoalKey {
    fn new(lits: &[LitId]) -> SubgoalKey {
        if lits.len() <= 7 {
            let mut inline = [0; 7];
            inline[..lits.len()].copy_from_slice(lits);
            SubgoalKey::Inline(lits.len() as u8, inline)
        } else {
            SubgoalKey::Heap(lits.into())
        }
    }
}

const RELEVANT: u8 = 1;
const ASSIGNABLE: u8 = 2;
const EXCLUDED: u8 = 4;

/// Per literal, valid for the query whose stamp it carries.
#[derive(Clone, Copy, Debug, Default)]
struct LitSlot {
    stamp: u32,
    flags: u8,
    cost: u32,
}

/// Per task, valid for the query whose stamp it carries.
#[derive(Clone, Copy, Debug, Default)]
struct TaskSlot {
    stamp: u32,
    flags: u8,
    /// Pre literals not reached yet by the cost computation.
    missing: u32,
}

/// The buffers of a query, kept from query to query on each thread: a query then
/// allocates nothing but its plan, and its cost follows what it touches, not the size
/// of the agent (a slot is valid only when it carries the query's stamp).
#[derive(Default)]
struct Scratch {
    stamp: u32,
    lits: Vec<LitSlot>,
    tasks: Vec<TaskSlot>,
    /// Literals only this query's goal names (ids from the index's count on).
    local: Vec<(Symbol, Value)>,
    /// The relevant literals, in the order the walk from the goal found them.
    relevant: Vec<LitId>,
    relevant_tasks: Vec<u32>,
    /// The cost computation's queue.
    queue: Vec<LitId>,
    /// The search's subgoals, as a stack: a node's children sit above it.
    subgoals: Vec<LitId>,
    children: Vec<Child>,
    candidates: Vec<StepRef>,
    memo: FxMap<SubgoalKey, u32>,
    path: Vec<StepRef>,
}

impl Scratch {
    /// Starts a query over `lits` literals and `tasks` tasks.
    fn reset(&mut self, lits: usize, tasks: usize) {
        if self.stamp == u32::MAX {
            self.lits.clear();
            self.tasks.clear();
            self.stamp = 0;
        }
        self.stamp += 1;
        if self.lits.len() < lits {
            self.lits.resize(lits, LitSlot::default());
        }
        if self.tasks.len() < tasks {
            self.tasks.resize(tasks, TaskSlot::default());
        }
        self.local.clear();
        self.relevant.clear();
        self.relevant_tasks.clear();
        self.queue.clear();
        self.subgoals.clear();
        self.children.clear();
        self.candidates.clear();
        // A memo that grew large is given back rather than kept per thread.
        if self.memo.capacity() > 4096 {
            self.memo = FxMap::default();
        } else {
            self.memo.clear();
        }
        self.path.clear();
    }
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

enum Outcome {
    Found,
    NotFound,
    Budget,
}

/// One query's regression.
struct Regression<'q> {
    logic: &'q Logic,
    index: &'q LiteralIndex,
    s: &'q mut Scratch,
    nodes: usize,
    max_nodes: usize,
    /// Whether the current iteration cut a branch for want of depth.
    cut: bool,
}

impl Regression<'_> {
    fn var_of(&self, lit: LitId) -> Symbol {
        match self.index.lits.get(lit as usize) {
            Some((var, _)) => *var,
            None => self.s.local[lit as usize - self.index.lits.len()].0,
        }
    }

    fn value_of(&self, lit: LitId) -> &Value {
        match self.index.lits.get(lit as usize) {
            Some((_, value)) => value,
            None => &self.s.local[lit as usize - self.index.lits.len()].1,
        }
    }

    fn lit(&self, lit: LitId) -> LitSlot {
        let slot = self.s.lits[lit as usize];
        if slot.stamp == self.s.stamp {
            slot
        } else {
            LitSlot {
                stamp: self.s.stamp,
                flags: 0,
                cost: INF,
            }
        }
    }

    fn lit_mut(&mut self, lit: LitId) -> &mut LitSlot {
        let stamp = self.s.stamp;
        let slot = &mut self.s.lits[lit as usize];
        if slot.stamp != stamp {
            *slot = LitSlot {
                stamp,
                flags: 0,
                cost: INF,
            };
        }
        slot
    }

    fn task_flags(&self, id: u32) -> u8 {
        let slot = self.s.tasks[id as usize];
        if slot.stamp == self.s.stamp {
            slot.flags
        } else {
            0
        }
    }

    fn task_mut(&mut self, id: u32) -> &mut TaskSlot {
        let stamp = self.s.stamp;
        let slot = &mut self.s.tasks[id as usize];
        if slot.stamp != stamp {
            *slot = TaskSlot {
                stamp,
                flags: 0,
                missing: 0,
            };
        }
        slot
    }

    fn cost(&self, lit: LitId) -> u32 {
        self.lit(lit).cost
    }

    /// The subgoal's h_max: its costliest literal.
    fn h(&self, start: usize, len: usize) -> u32 {
        self.s.subgoals[start..start + len]
            .iter()
            .map(|&lit| self.cost(lit))
            .max()
            .unwrap_or(0)
    }

    fn add_relevant(&mut self, lit: LitId) {
        let slot = self.lit_mut(lit);
        if slot.flags & RELEVANT == 0 {
            slot.flags |= RELEVANT;
            self.s.relevant.push(lit);
        }
    }

    /// Walks from the goal's literals (the first subgoal) to every relevant literal
    /// and task; `false` when a task outside the fragment posts over a relevant
    /// variable.
    fn mark_relevant(&mut self) -> bool {
        for i in 0..self.s.subgoals.len() {
            self.add_relevant(self.s.subgoals[i]);
        }
        let index = self.index;
        let mut next = 0;
        while let Some(&lit) = self.s.relevant.get(next) {
            next += 1;
            let var = self.var_of(lit);
            let posts = index.posts(var);
            if posts.nonliteral {
                let outside = self.logic.producers_of(var).iter().any(|&id| {
                    self.task_flags(id.0) & EXCLUDED == 0
                        && index.tasks[id.0 as usize].kind == TaskKind::NonLiteral
                });
                if outside {
                    return false;
                }
            }
            if !posts.any && self.logic.is_controllable(var) {
                self.lit_mut(lit).flags |= ASSIGNABLE;
            }
            for &id in index
                .achievers
                .get(lit as usize)
                .map_or(&[][..], Vec::as_slice)
            {
                let Some((pre, _)) = index.literal_task(id.0) else {
                    continue;
                };
                let slot = self.task_mut(id.0);
                if slot.flags != 0 {
                    continue;
                }
                slot.flags = RELEVANT;
                slot.missing = pre.len() as u32;
                self.s.relevant_tasks.push(id.0);
                for &p in pre.iter() {
                    self.add_relevant(p);
                }
            }
        }
        true
    }

    /// h_max of every relevant literal: a breadth-first walk from the literals that
    /// hold initially, where a task fires when its last pre literal is reached (costs
    /// are reached in order, so its cost is one more than its costliest pre's).
    fn compute_costs(&mut self, facts: &Facts) {
        let index = self.index;
        // The literals that hold initially: one look-up each, or, when they are many,
        // one pass over the values (a scan in order beats scattered searches).
        let values = facts.values();
        if self.s.relevant.len() * 4 < values.len() {
            for i in 0..self.s.relevant.len() {
                let lit = self.s.relevant[i];
                let holds = facts
                    .value(self.var_of(lit))
                    .is_some_and(|value| same_value(value, self.value_of(lit)));
                if holds {
                    self.lit_mut(lit).cost = 0;
                    self.s.queue.push(lit);
                }
            }
        } else {
            for fact in values {
                let lits = index.by_var.get(fact.var.index() as usize);
                for &lit in lits.map_or(&[][..], Vec::as_slice) {
                    self.initial(lit, &fact.value);
                }
            }
            for i in 0..self.s.local.len() {
                let lit = (index.lits.len() + i) as LitId;
                if let Some(value) = facts.value(self.s.local[i].0) {
                    self.initial(lit, value);
                }
            }
        }
        // Steps without pre: cost 1, after every literal of cost 0.
        for i in 0..self.s.relevant_tasks.len() {
            let id = self.s.relevant_tasks[i];
            if self.s.tasks[id as usize].missing == 0 {
                self.fire(id, 1);
            }
        }
        for i in 0..self.s.relevant.len() {
            let lit = self.s.relevant[i];
            let slot = self.lit_mut(lit);
            if slot.flags & ASSIGNABLE != 0 && slot.cost == INF {
                slot.cost = 1;
                self.s.queue.push(lit);
            }
        }
        let mut next = 0;
        while let Some(&lit) = self.s.queue.get(next) {
            next += 1;
            let cost = self.cost(lit);
            for &id in index
                .consumers
                .get(lit as usize)
                .map_or(&[][..], Vec::as_slice)
            {
                let stamp = self.s.stamp;
                let slot = &mut self.s.tasks[id.0 as usize];
                if slot.stamp != stamp || slot.flags != RELEVANT {
                    continue;
                }
                slot.missing -= 1;
                if slot.missing == 0 {
                    self.fire(id.0, cost + 1);
                }
            }
        }
    }

    /// Cost 0 for `lit` when it is relevant and `value` makes it true.
    fn initial(&mut self, lit: LitId, value: &Value) {
        let slot = self.lit(lit);
        if slot.flags & RELEVANT != 0 && slot.cost == INF && same_value(value, self.value_of(lit)) {
            self.lit_mut(lit).cost = 0;
            self.s.queue.push(lit);
        }
    }

    /// A task's post literals that are relevant and not reached yet get `cost`.
    fn fire(&mut self, id: u32, cost: u32) {
        let Some((_, post)) = self.index.literal_task(id) else {
            return;
        };
        for &lit in post.iter() {
            let slot = self.lit_mut(lit);
            if slot.flags & RELEVANT != 0 && slot.cost == INF {
                slot.cost = cost;
                self.s.queue.push(lit);
            }
        }
    }

    /// Regresses the subgoal at `start..start + len` through `step`, pushing the result
    /// on the subgoal stack; `false` (nothing pushed) when the step makes a literal of
    /// the subgoal false or asks a value the subgoal excludes.
    fn regress(&mut self, start: usize, len: usize, step: StepRef) -> bool {
        let assigned: [LitId; 1];
        let (pre, post): (&[LitId], &[LitId]) = match step {
            StepRef::Task(id) => match self.index.literal_task(id) {
                Some(lists) => lists,
                None => return false,
            },
            StepRef::Assign(lit) => {
                assigned = [lit];
                (&[], &assigned)
            }
        };
        let out = self.s.subgoals.len();
        for i in start..start + len {
            let lit = self.s.subgoals[i];
            if post.contains(&lit) {
                continue;
            }
            let var = self.var_of(lit);
            if post.iter().any(|&p| self.var_of(p) == var) {
                self.s.subgoals.truncate(out);
                return false;
            }
            self.s.subgoals.push(lit);
        }
        for &p in pre {
            let var = self.var_of(p);
            let mut present = false;
            for i in out..self.s.subgoals.len() {
                let lit = self.s.subgoals[i];
                if lit == p {
                    present = true;
                } else if self.var_of(lit) == var {
                    self.s.subgoals.truncate(out);
                    return false;
                }
            }
            if !present {
                self.s.subgoals.push(p);
            }
        }
        self.s.subgoals[out..].sort_unstable();
        true
    }

    fn search(&mut self, start: usize, len: usize, left: u32) -> Outcome {
        let h = self.h(start, len);
        if h == 0 {
            return Outcome::Found;
        }
        if h > left {
            if h != INF {
                self.cut = true;
            }
            return Outcome::NotFound;
        }
        // Below two steps left a subgoal costs less to search than to remember.
        let memoised = left >= 2;
        if memoised
            && let Some(&proven) = self
                .s
                .memo
                .get(&SubgoalKey::new(&self.s.subgoals[start..start + len]))
            && proven >= left
        {
            if proven != INF {
                self.cut = true;
            }
            return Outcome::NotFound;
        }
        let candidates = self.s.candidates.len();
        for i in start..start + len {
            let lit = self.s.subgoals[i];
            for &id in self
                .index
                .achievers
                .get(lit as usize)
                .map_or(&[][..], Vec::as_slice)
            {
                if self.task_flags(id.0) == RELEVANT {
                    self.s.candidates.push(StepRef::Task(id.0));
                }
            }
            if self.lit(lit).flags & ASSIGNABLE != 0 {
                self.s.candidates.push(StepRef::Assign(lit));
            }
        }
        self.s.candidates[candidates..].sort_unstable();
        let children = self.s.children.len();
        let subgoals = self.s.subgoals.len();
        // Whether this node's subtree cuts a branch for want of depth, its children's
        // pruning included (it decides what the memo may remember).
        let cut_before = std::mem::replace(&mut self.cut, false);
        let mut outcome = Outcome::NotFound;
        for i in candidates..self.s.candidates.len() {
            let step = self.s.candidates[i];
            if i > candidates && self.s.candidates[i - 1] == step {
                continue;
            }
            self.nodes += 1;
            if self.nodes > self.max_nodes {
                outcome = Outcome::Budget;
                break;
            }
            // A pre too costly for the steps left: the regressed subgoal, which holds
            // it, would be pruned; nothing is built.
            let pre_h = match step {
                StepRef::Task(id) => self.index.literal_task(id).map_or(INF, |(pre, _)| {
                    pre.iter().map(|&l| self.cost(l)).max().unwrap_or(0)
                }),
                StepRef::Assign(_) => 0,
            };
            if pre_h > left - 1 {
                self.cut |= pre_h != INF;
                continue;
            }
            let at = self.s.subgoals.len();
            if !self.regress(start, len, step) {
                continue;
            }
            let child_len = self.s.subgoals.len() - at;
            let h = self.h(at, child_len);
            if h > left - 1 {
                self.cut |= h != INF;
                self.s.subgoals.truncate(at);
                continue;
            }
            let regressed = &self.s.subgoals[at..];
            // The same subgoal through another step: searched once.
            let duplicate = self.s.children[children..].iter().any(|c| {
                &self.s.subgoals[c.start as usize..(c.start + c.len) as usize] == regressed
            });
            if duplicate {
                self.s.subgoals.truncate(at);
                continue;
            }
            self.s.children.push(Child {
                h,
                step,
                start: at as u32,
                len: child_len as u32,
            });
        }
        if !matches!(outcome, Outcome::Budget) {
            self.s.children[children..].sort_by_key(|c| (c.h, c.step));
            for i in children..self.s.children.len() {
                let child = self.s.children[i];
                match self.search(child.start as usize, child.len as usize, left - 1) {
                    Outcome::NotFound => {}
                    Outcome::Found => {
                        self.s.path.push(child.step);
                        outcome = Outcome::Found;
                        break;
                    }
                    Outcome::Budget => {
                        outcome = Outcome::Budget;
                        break;
                    }
                }
            }
            if matches!(outcome, Outcome::NotFound) && memoised && self.s.memo.len() < MEMO_CAP {
                let proven = if self.cut { left } else { INF };
                let key = SubgoalKey::new(&self.s.subgoals[start..start + len]);
                self.s.memo.insert(key, proven);
            }
        }
        self.cut |= cut_before;
        self.s.candidates.truncate(candidates);
        self.s.children.truncate(children);
        self.s.subgoals.truncate(subgoals);
        outcome
    }

    fn step(&self, step: StepRef) -> Step {
        match step {
            StepRef::Task(id) => Step::Task(TaskId(id)),
            StepRef::Assign(lit) => Step::Assign {
                var: self.var_of(lit),
                value: self.value_of(lit).clone(),
            },
        }
    }
}

/// A shortest plan by regression, or `None` when the query is outside the fragment
/// (the module doc); the forward search answers it then.
pub(crate) fn plan(
    logic: &Logic,
    facts: &Facts,
    goal: &[TermId],
    options: &PlanOptions,
) -> Option<Result<Plan, NoPlan>> {
    if !logic.rules().is_empty() || !facts.atoms().is_empty() {
        return None;
    }
    SCRATCH.with(|scratch| match scratch.try_borrow_mut() {
        Ok(mut scratch) => plan_with(logic, facts, goal, options, &mut scratch),
        // Re-entered on this thread (a domain function that plans): buffers of its own.
        Err(_) => plan_with(logic, facts, goal, options, &mut Scratch::default()),
    })
}

fn plan_with(
    logic: &Logic,
    facts: &Facts,
    goal: &[TermId],
    options: &PlanOptions,
    scratch: &mut Scratch,
) -> Option<Result<Plan, NoPlan>> {
    let index = &logic.literals;
    let store = logic.terms();
    scratch.reset(index.lits.len() + goal.len(), index.tasks.len());
    for &atom in goal {
        let (var, value) = literal_of(store, atom)?;
        let lit = match index.find(var, value) {
            Some(lit) => lit,
            None => {
                let base = index.lits.len();
                let local = &mut scratch.local;
                match local
                    .iter()
                    .position(|(v, c)| *v == var && same_value(c, value))
                {
                    Some(at) => (base + at) as LitId,
                    None => {
                        local.push((var, value.clone()));
                        (base + local.len() - 1) as LitId
                    }
                }
            }
        };
        if !scratch.subgoals.contains(&lit) {
            scratch.subgoals.push(lit);
        }
    }
    scratch.subgoals.sort_unstable();
    let goal_len = scratch.subgoals.len();
    let mut search = Regression {
        logic,
        index,
        s: scratch,
        nodes: 0,
        max_nodes: options.max_nodes,
        cut: false,
    };
    for id in &options.excluded {
        if (id.0 as usize) < index.tasks.len() {
            search.task_mut(id.0).flags = EXCLUDED;
        }
    }
    if !search.mark_relevant() {
        return None;
    }
    search.compute_costs(facts);
    let h = search.h(0, goal_len);
    if h == 0 {
        return Some(Ok(Plan {
            steps: Vec::new(),
            nodes: 0,
            search: Search::Regression,
        }));
    }
    let no_plan = |reason, nodes| {
        Some(Err(NoPlan {
            reasons: vec![reason],
            nodes,
        }))
    };
    // As the forward search: a goal atom that does not hold, over a variable that no
    // usable step changes.
    let unproducible = |atom: TermId| {
        literal_of(store, atom).is_some_and(|(var, value)| {
            let holds = facts
                .value(var)
                .is_some_and(|known| same_value(known, value));
            let assignable = !index.posts(var).any && logic.is_controllable(var);
            !holds
                && !assignable
                && logic
                    .producers_of(var)
                    .iter()
                    .all(|id| search.task_flags(id.0) & EXCLUDED != 0)
        })
    };
    // Only a goal literal of infinite cost can be unproducible.
    if h == INF && goal.iter().any(|&atom| unproducible(atom)) {
        let atoms: Vec<TermId> = goal.iter().copied().filter(|&a| unproducible(a)).collect();
        let text = atoms
            .iter()
            .map(|&atom| store.display(atom).to_string())
            .collect();
        return no_plan(NoPlanReason::Unproducible { atoms, text }, 0);
    }
    if h == INF {
        return no_plan(NoPlanReason::Exhausted, 0);
    }
    for bound in h..=options.max_depth as u32 {
        search.cut = false;
        match search.search(0, goal_len, bound) {
            Outcome::Found => {
                let steps = search
                    .s
                    .path
                    .iter()
                    .map(|&step| search.step(step))
                    .collect();
                return Some(Ok(Plan {
                    steps,
                    nodes: search.nodes,
                    search: Search::Regression,
                }));
            }
            Outcome::Budget => {
                let nodes = options.max_nodes;
                return no_plan(NoPlanReason::BudgetExhausted { nodes }, nodes);
            }
            Outcome::NotFound if !search.cut => {
                return no_plan(NoPlanReason::Exhausted, search.nodes);
            }
            Outcome::NotFound => {}
        }
    }
    let reason = NoPlanReason::DepthBound {
        max_depth: options.max_depth,
    };
    no_plan(reason, search.nodes)
}
