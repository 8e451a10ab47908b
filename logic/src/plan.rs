//! Planning: the shortest sequence of tasks (and assignments of controllable
//! variables) after which a goal holds.
//!
//! # Semantics
//! A *state* is a [`Facts`]. A *step* is a task or the assignment of a controllable
//! variable. Step `s` is *applicable* in state `S` when
//! 1. (task) every atom of its pre holds in `S` ([`super::Truth::True`]);
//! 2. its effect does not already hold in `S` (a task whose post holds is skipped; an
//!    assignment `v := c` when `v == c` holds is skipped);
//! 3. the next state is consistent.
//!
//! The next state is `forget(S, W) + E`, where `E` is the effect (the task's post
//! atoms, or the value fact `v == c`), `W` the variables `E` mentions, and `forget`
//! removes every fact (value or atom) that mentions a variable of `W`. This is the
//! frame rule: the post is all that is known afterwards about the variables it
//! mentions, and facts over other variables are kept unchanged. So a post replaces the
//! facts it contradicts (they mention its variables), and never invalidates a fact it
//! does not talk about.
//!
//! ## When a controllable is assigned
//! LANGUAGE.md §5: a constraint on a controllable `v` "can be satisfied by assigning
//! `v` when no task says otherwise". The rule here: *a task says otherwise about `v`
//! when its post mentions `v`*. So the step `v := c` exists only for a controllable
//! `v` that no task's post mentions, for each constant `c` that the goal or a task's
//! pre asks of `v` (`v == c`, `c == v`, `v`, `!v`, `v != b` for a boolean `b`).
//! A post that mentions `v` is how the agent's author says `v` changes, and a
//! shortest plan must not bypass it: with `move` posting `goal == pos`, the goal
//! `pos == goal` (or `goal == pos`) plans the tasks that reach `move`, never
//! `goal := pos`, even though the assignment would be shorter. An assignment is always
//! to a constant, never to another variable's value, and the rule looks at the
//! variable only (not at the goal atom as written), so `c == v` and `v == c` are
//! planned alike. [`Logic::apply_step`] and [`Logic::replay`] still accept any
//! assignment: they check what a step does, the rule decides which steps a plan
//! offers ([`Logic::all_steps`] applies it too).
//!
//! The runtime's reasoner (`crate::reasoner`) adds one case before it calls the
//! planner: a goal conjunct `v == e` that a requester states on its own, with `e`
//! known now and reading none of the agent's own variables, is met by assigning `v`
//! unless a task's post is that very atom. That is how a mission sets an input such
//! as `loco::goal == 5`; `pos == goal` reads the agent's own `pos`, so it comes here.
//!
//! A parametrised task (a *template*, [`crate::ground`]) is never a step; its
//! instances, made by [`Logic::ground`] before planning, are ordinary tasks here.
//!
//! A *plan* is a sequence of applicable steps after which every goal atom holds. The
//! planner returns a shortest one, never using an excluded task, within a depth bound
//! and a node budget (a node is one step tried on one state or subgoal). A budget
//! that runs out is its own answer, [`NoPlanReason::BudgetExhausted`]: the search
//! stopped before it knew, which is no proof that no plan exists.
//!
//! ## Protected atoms
//! An agent that holds constraints for others plans with them protected
//! ([`Logic::plan_protecting`]): a plan is then a sequence of applicable steps after
//! which the goal holds and *in every state of which* each protected atom that holds
//! now still holds (a protected atom false now protects nothing). So a plan whose
//! steps would make a held constraint false, even for one step, is not a plan, and a
//! longer one that keeps it is chosen. Regression keeps this exact by excluding the
//! literal tasks that give a protected literal's variable another value (in the
//! literal fragment those are exactly the steps that falsify it, whatever the state);
//! a protected atom that is not a literal, or over a controllable that may be
//! assigned, goes to the forward search, which checks every state it builds.
//!
//! # Search: regression first, forward for the rest
//! Most agents' tasks give variables values (`isEmpty == false`, `heading ==
//! orientation::forward`), and so do most goals. On that *literal fragment* the planner
//! regresses from the goal, as the paper's logic layer (`crate::regress`: it starts
//! from the goal, only looks at the tasks that can contribute, and prunes with an
//! admissible h_max, memoised subgoals and duplicate subgoals; plans found that way
//! are [`Search::Regression`]). What cannot be regressed exactly there goes, whole,
//! to the forward search below ([`Search::Forward`]):
//! - the logic has rules (a rule can make an atom true that no task posts);
//! - the facts hold atoms, not only values (an atom can link variables);
//! - a goal atom is not a literal (`distance(a, b) < threshold`, `pos == goal`,
//!   `speed > 2`, `v != 3`);
//! - a task that is not excluded, with a pre or a post that is not a literal, posts
//!   over a variable the goal's regression needs (its post can change a needed
//!   literal in ways the fragment does not model: `goal == pos` makes `goal == 5`
//!   true when `pos` is 5). Such tasks over other variables are never needed, and
//!   the regression stays.
//!
//! So numeric and order conditions, domain functions, rules and non-literal posts keep
//! the forward search's semantics exactly; only its cost differs. Which plan is
//! returned among several shortest ones: regression tries, from the goal backwards, the
//! steps whose subgoal has the smallest h_max first, then tasks by id, then
//! assignments; the forward search tries, from each state, tasks whose post contains a
//! goal atom as written (by id), then the other tasks by id, then assignments.
//!
//! # Forward search
//! Breadth first over states, with states already seen pruned (the future of a state
//! does not depend on the path to it). Only *reached* steps are tried: starting from
//! the goal's variables, a task is reached when its post mentions a reached variable
//! (through an index from variables to tasks, so unrelated tasks are never looked
//! at); the variables of its pre and post are then reached, and so are the variables
//! of every current fact that mentions a reached variable. A step that is not reached
//! only mentions variables unrelated to the goal, so (for conditions whose variables
//! are linked only through facts, tasks and rules) it cannot change whether the goal
//! or a reached pre holds: the search stays exact while touching only what is reached.
//! For the same reason the search states carry only the facts over reached
//! variables, so a state's cost follows what is reached, not the agent's size.
//! Goal atoms whose own reach contains no step can never change; when one of them
//! does not hold, the answer is [`NoPlanReason::Unproducible`] without any search.
//! Memory is bounded by the node budget: each node keeps at most one state.
//!
//! Limits of exactness: variables are linked through facts, tasks and rules, not
//! through shared constants; so a domain function without evaluator applied to two
//! unrelated variables that happen to hold the same value (`f(a)`, `f(b)`, `a == b`
//! only because both are 3) may see the planner miss a link a forward search over
//! every task would use. The property tests (`tests/planner_props.rs`) check both
//! searches against a brute-force enumeration on random domains of value, equality and
//! order conditions, and regression alone on branching agents of literal tasks.

use std::fmt;

use super::Logic;
use super::closure::{Closure, Inputs};
use super::facts::{Facts, Provenance};
use super::ground::Instance;
use super::query::{Conflict, holds_in};
use super::regress;

mod forward;
use super::term::{BinOp, Symbol, Term, TermId, TermStore, UnOp, Value};

/// A task's id, given by [`Logic::add_task`] in registration order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TaskId(pub u32);

/// A transition of the agent's logical state: `pre` must hold before, `post` holds
/// after.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Task {
    pub id: TaskId,
    pub name: String,
    pub pre: Vec<TermId>,
    pub post: Vec<TermId>,
    /// A template's parameters, the holes its pre and post may hold (empty for any
    /// other task): it is never a step, its instances are ([`crate::ground`]).
    pub params: Vec<Symbol>,
    /// For an instance of a template: which, and its bindings.
    pub instance: Option<Instance>,
    /// The variables the post mentions, sorted.
    touched: Vec<Symbol>,
    /// The variables the pre or the post mention, sorted.
    mentioned: Vec<Symbol>,
}

impl Task {
    pub(crate) fn new(
        store: &TermStore,
        id: TaskId,
        name: &str,
        pre: &[TermId],
        post: &[TermId],
    ) -> Result<Task, TaskError> {
        Task::template(store, id, name, &[], pre, post)
    }

    /// A task whose holes may be `params` (none: an ordinary task); each parameter
    /// must appear in the post.
    pub(crate) fn template(
        store: &TermStore,
        id: TaskId,
        name: &str,
        params: &[Symbol],
        pre: &[TermId],
        post: &[TermId],
    ) -> Result<Task, TaskError> {
        let task = name.to_owned();
        for &term in pre.iter().chain(post) {
            if store.get(term).is_none() {
                return Err(TaskError::ForeignTerm { task });
            }
            let mut holes = Vec::new();
            crate::rules::collect_holes(store, term, &mut holes);
            if holes.iter().any(|hole| !params.contains(hole)) {
                let condition = store.display(term).to_string();
                return Err(TaskError::LogicVariable { task, condition });
            }
        }
        let mut in_post = Vec::new();
        for &term in post {
            crate::rules::collect_holes(store, term, &mut in_post);
        }
        if let Some(&param) = params.iter().find(|p| !in_post.contains(p)) {
            let param = store.name(param).to_owned();
            return Err(TaskError::UnboundParameter { task, param });
        }
        let mut touched = Vec::new();
        for &term in post {
            store.collect_vars(term, &mut touched);
        }
        touched.sort_unstable();
        touched.dedup();
        let mut mentioned = touched.clone();
        for &term in pre {
            store.collect_vars(term, &mut mentioned);
        }
        mentioned.sort_unstable();
        mentioned.dedup();
        Ok(Task {
            id,
            name: task,
            pre: pre.to_vec(),
            post: post.to_vec(),
            params: params.to_vec(),
            instance: None,
            touched,
            mentioned,
        })
    }

    /// The variables its post mentions (sorted): the ones it may change.
    pub fn touched(&self) -> &[Symbol] {
        &self.touched
    }
}

/// Why a task was refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TaskError {
    #[error("task `{task}`: `{condition}` has a logic variable; task conditions must not")]
    LogicVariable { task: String, condition: String },
    #[error("task `{task}` uses a term of another store")]
    ForeignTerm { task: String },
    #[error(
        "task `{task}`: its post does not mention the parameter `{param}`, which no goal can then bind"
    )]
    UnboundParameter { task: String, param: String },
}

/// One step of a plan.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Step {
    /// Run a task.
    Task(TaskId),
    /// Assign a controllable variable (a builtin step, no task).
    Assign { var: Symbol, value: Value },
}

/// A plan: its steps in order, the nodes explored to find it, and the search that
/// found it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plan {
    pub steps: Vec<Step>,
    pub nodes: usize,
    pub search: Search,
}

/// Which search answered a query (see [`super::plan`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Search {
    /// Regression from the goal over the literal fragment (the common case).
    Regression,
    /// Breadth first over states, for what the fragment does not cover.
    Forward,
}

impl Plan {
    /// The tasks of the plan, in order (assignments left out).
    pub fn tasks(&self) -> Vec<TaskId> {
        self.steps
            .iter()
            .filter_map(|step| match step {
                Step::Task(id) => Some(*id),
                Step::Assign { .. } => None,
            })
            .collect()
    }
}

/// Bounds and exclusions of one planning request.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlanOptions {
    /// Longest plan considered.
    pub max_depth: usize,
    /// Steps tried at most.
    pub max_nodes: usize,
    /// Tasks never used (those that already failed for this goal).
    pub excluded: Vec<TaskId>,
}

impl PlanOptions {
    /// The default longest plan.
    pub const DEFAULT_MAX_DEPTH: usize = 8;
    /// The default node budget: the problems of `logic/BENCHMARKS.md` (1,000 tasks
    /// that branch) need at most a few hundred nodes by regression.
    pub const DEFAULT_MAX_NODES: usize = 20_000;
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            max_depth: Self::DEFAULT_MAX_DEPTH,
            max_nodes: Self::DEFAULT_MAX_NODES,
            excluded: Vec::new(),
        }
    }
}

/// No plan was returned, and why: either none exists within the bounds (the reasons
/// say which bound or which atoms), or the search ran out of budget first
/// ([`NoPlan::budget_exhausted`]), which proves nothing about the goal.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NoPlan {
    pub reasons: Vec<NoPlanReason>,
    /// Nodes explored before giving up.
    pub nodes: usize,
}

impl NoPlan {
    /// The budget, in nodes, that ran out before the search could decide; `None` when
    /// the search did decide that no plan exists within its bounds.
    pub fn budget_exhausted(&self) -> Option<usize> {
        self.reasons.iter().find_map(|reason| match reason {
            NoPlanReason::BudgetExhausted { nodes } => Some(*nodes),
            _ => None,
        })
    }
}

/// One reason for [`NoPlan`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum NoPlanReason {
    /// These goal atoms do not hold and no usable task or assignment can change them
    /// (their text alongside).
    Unproducible {
        atoms: Vec<TermId>,
        text: Vec<String>,
    },
    /// Every sequence of reached steps up to the depth bound was tried.
    DepthBound { max_depth: usize },
    /// The search stopped when its budget of `nodes` ran out, before it could find a
    /// plan or prove there is none: not a proof that no plan exists (a larger budget
    /// may find one).
    BudgetExhausted { nodes: usize },
    /// No plan exists at any length: the steps that could produce the goal never
    /// become applicable (every reachable state was explored, or the relaxed
    /// reachability of regression never reaches a goal literal).
    Exhausted,
    /// The current facts are inconsistent.
    Inconsistent(Conflict),
}

impl fmt::Display for NoPlan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(nodes) = self.budget_exhausted() {
            // Not "no plan": the search stopped before it knew.
            let unit = if nodes == 1 { "node" } else { "nodes" };
            return write!(
                f,
                "the planner's budget of {nodes} {unit} was exhausted before it found a \
                 plan or proved there is none"
            );
        }
        write!(f, "no plan ({} nodes explored)", self.nodes)?;
        for reason in &self.reasons {
            match reason {
                NoPlanReason::Unproducible { text, .. } => {
                    write!(f, "; no task can make true: {}", text.join(", "))?
                }
                NoPlanReason::DepthBound { max_depth } => {
                    write!(f, "; none within {max_depth} steps")?
                }
                NoPlanReason::BudgetExhausted { .. } => {}
                NoPlanReason::Exhausted => {
                    write!(f, "; every reachable state explored, the tasks never apply")?
                }
                NoPlanReason::Inconsistent(conflict) => write!(f, "; {conflict}")?,
            }
        }
        Ok(())
    }
}

/// Why a step does not apply.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StepError {
    UnknownTask(TaskId),
    /// A parametrised task is no step: its instances are ([`Logic::ground`]).
    Template(TaskId),
    /// This pre atom does not hold.
    PreNotHolding(TermId),
    /// The step's effect already holds (skipped by the planner).
    AlreadyHolds,
    /// The next state would be inconsistent.
    Inconsistent(Conflict),
}

/// Why a replayed plan is not valid.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReplayError {
    Step { index: usize, error: StepError },
    GoalNotReached { atoms: Vec<TermId> },
}

impl Logic {
    /// A shortest plan after which every atom of `goal` holds; see [`super::plan`].
    pub fn plan(
        &self,
        facts: &Facts,
        goal: &[TermId],
        options: &PlanOptions,
    ) -> Result<Plan, NoPlan> {
        if let Some(answer) = regress::plan(self, facts, goal, options) {
            return answer;
        }
        self.plan_forward_only(facts, goal, options)
    }

    /// [`Logic::plan`] on a closure already built over `facts`.
    pub(crate) fn plan_from<'l>(
        &'l self,
        facts: &Facts,
        root: &Closure<'l>,
        goal: &[TermId],
        options: &PlanOptions,
    ) -> Result<Plan, NoPlan> {
        if let Some(answer) = regress::plan(self, facts, goal, options) {
            return answer;
        }
        self.plan_forward(facts, root, goal, &[], options)
    }

    /// The state after `step`, or why it does not apply (see [`super::plan`]).
    pub fn apply_step(&self, facts: &Facts, step: &Step) -> Result<Facts, StepError> {
        let closure = Closure::build(
            self,
            &Inputs {
                facts,
                keep: None,
                extra: &[],
            },
        );
        let successor = self.successor(&closure, facts, step, &[])?;
        if let Some(conflict) = self.knowledge(&successor).conflict() {
            return Err(StepError::Inconsistent(conflict));
        }
        Ok(successor)
    }

    /// Replays `steps` from `facts` and checks the goal at the end; the final state.
    pub fn replay(
        &self,
        facts: &Facts,
        steps: &[Step],
        goal: &[TermId],
    ) -> Result<Facts, ReplayError> {
        let mut state = facts.clone();
        for (index, step) in steps.iter().enumerate() {
            state = self
                .apply_step(&state, step)
                .map_err(|error| ReplayError::Step { index, error })?;
        }
        let knowledge = self.knowledge(&state);
        let atoms: Vec<TermId> = goal
            .iter()
            .copied()
            .filter(|&atom| !knowledge.holds(atom).is_true())
            .collect();
        drop(knowledge);
        if atoms.is_empty() {
            Ok(state)
        } else {
            Err(ReplayError::GoalNotReached { atoms })
        }
    }

    /// Every step the semantics allows for `goal`, reached or not: the non-excluded
    /// tasks, then the assignments asked by the goal or by any task's pre. A
    /// brute-force search over these is the reference the planner is tested against.
    pub fn all_steps(&self, goal: &[TermId], excluded: &[TaskId]) -> Vec<Step> {
        let mut steps: Vec<Step> = self
            .tasks()
            .iter()
            .filter(|task| !excluded.contains(&task.id) && task.params.is_empty())
            .map(|task| Step::Task(task.id))
            .collect();
        steps.extend(self.assignments(goal, |_| true));
        steps
    }

    /// The state after `step` from `facts` (whose closure is `closure`), or why it does
    /// not apply; `known_false`: atoms known not to hold on `facts`.
    fn successor(
        &self,
        closure: &Closure<'_>,
        facts: &Facts,
        step: &Step,
        known_false: &[TermId],
    ) -> Result<Facts, StepError> {
        self.applicable(closure, facts, step, known_false)?;
        Ok(self.next_state(facts, step))
    }

    /// Whether `step` applies on `facts` (pre holds, effect not already holding),
    /// before the next state is checked for consistency.
    fn applicable(
        &self,
        closure: &Closure<'_>,
        facts: &Facts,
        step: &Step,
        known_false: &[TermId],
    ) -> Result<(), StepError> {
        match step {
            Step::Task(id) => {
                let task = self.task(*id).ok_or(StepError::UnknownTask(*id))?;
                if !task.params.is_empty() {
                    return Err(StepError::Template(*id));
                }
                if let Some(&atom) = task
                    .pre
                    .iter()
                    .find(|&&atom| !holds_in(self, facts, closure, atom).is_true())
                {
                    return Err(StepError::PreNotHolding(atom));
                }
                let holds = |atom: &TermId| {
                    !known_false.contains(atom) && holds_in(self, facts, closure, *atom).is_true()
                };
                if task.post.iter().all(holds) {
                    return Err(StepError::AlreadyHolds);
                }
                Ok(())
            }
            Step::Assign { var, value } => {
                if facts
                    .value(*var)
                    .is_some_and(|known| known.equals(value) == Some(true))
                {
                    return Err(StepError::AlreadyHolds);
                }
                Ok(())
            }
        }
    }

    /// The state after a step that applies (the frame rule, see [`super::plan`]).
    fn next_state(&self, facts: &Facts, step: &Step) -> Facts {
        let mut next = facts.clone();
        match step {
            Step::Task(id) => {
                let Some(task) = self.task(*id) else {
                    return next;
                };
                next.forget_vars(self.terms(), &task.touched);
                for &atom in &task.post {
                    next.assert(atom, Provenance::Task(*id));
                }
            }
            Step::Assign { var, value } => {
                next.forget_vars(self.terms(), &[*var]);
                next.set_value(*var, value.clone(), Provenance::Assignment);
            }
        }
        next
    }

    /// The assignments of controllable variables that no task's post mentions, to
    /// the values asked by the goal or by any task's pre (whether reached or not, so
    /// that the candidates depend on the variable only), in a deterministic order.
    fn assignments(&self, goal: &[TermId], reached: impl Fn(Symbol) -> bool) -> Vec<Step> {
        let mut steps: Vec<Step> = Vec::new();
        if self.controllable.is_empty() {
            return steps;
        }
        let mut found: Vec<(Symbol, Value)> = Vec::new();
        for &condition in goal {
            asked_values(self.terms(), condition, true, &mut found);
        }
        let asked = found.iter().chain(self.pre_asked());
        for (var, value) in asked {
            if self.assignable(*var) && reached(*var) {
                let step = Step::Assign {
                    var: *var,
                    value: value.clone(),
                };
                if !steps.contains(&step) {
                    steps.push(step);
                }
            }
        }
        steps
    }
}

/// The `(variable, value)` pairs a condition asks for: `v == c`, `c == v`, `v`, `!v`,
/// `v != b` for a boolean `b`, through conjunctions.
pub(crate) fn asked_values(
    store: &TermStore,
    condition: TermId,
    polarity: bool,
    out: &mut Vec<(Symbol, Value)>,
) {
    match store.get(condition) {
        Some(Term::Var(var)) => out.push((*var, Value::Bool(polarity))),
        Some(Term::Unary(UnOp::Not, a)) => asked_values(store, *a, !polarity, out),
        Some(Term::Binary(BinOp::And, a, b)) if polarity => {
            asked_values(store, *a, true, out);
            asked_values(store, *b, true, out);
        }
        Some(Term::Binary(op @ (BinOp::Eq | BinOp::Ne), a, b)) => {
            let equal = (*op == BinOp::Eq) == polarity;
            let pair = match (store.get(*a), store.get(*b)) {
                (Some(Term::Var(var)), Some(Term::Const(value)))
                | (Some(Term::Const(value)), Some(Term::Var(var))) => Some((*var, value)),
                _ => None,
            };
            match pair {
                Some((var, value)) if equal => out.push((var, value.clone())),
                Some((var, Value::Bool(b))) => out.push((var, Value::Bool(!b))),
                _ => {}
            }
        }
        _ => {}
    }
}
