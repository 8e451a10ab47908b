//! The agent's questions to the logic engine: does it clash, and how to reach it.
//!
//! This is the seam between the actor and [`crate::logic`] (docs/DESIGN.md, §3.1, steps
//! 2–3). Each agent owns one [`Reasoner`]: a [`Logic`] holding the agent's tasks (their
//! pre/post terms), its controllable variables and the domain's pure functions. The
//! runtime's terms ([`Expr`]) are interned into the engine's store on the way in;
//! every variable is named `agent::var`, so third-agent references are ordinary
//! variables whose values the agent knows through its subscriptions. Whether a goal
//! holds on known values is the interpreter's business ([`Expr::holds`]); the engine
//! answers consistency against the active constraints and plans from the values.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::sync::Arc;

use crate::constraint::ConstraintId;
use crate::expr::{BinOp, Domain, Expr, UnOp, VarRef};
use crate::failure::FailureKind;
use crate::logic::{
    self, FactOrigin, Facts, Logic, PlanOptions, Provenance, TaskId, TermId, Truth,
};
use crate::model::{AgentModel, VarKind};
use crate::value::Value;

/// One step of a plan.
#[derive(Clone, Debug)]
pub enum Step {
    /// Run task `usize` of the model through one of its recipes, its parameters bound
    /// to these terms (LANGUAGE.md §7.6; none for a task without parameters): what
    /// matching the goal against its post gave, evaluated when the step starts.
    Task(usize, Vec<(Arc<str>, Expr)>),
    /// Assign a controllable variable directly.
    Assign(VarRef, Value),
}

impl PartialEq for Step {
    fn eq(&self, other: &Step) -> bool {
        match (self, other) {
            (Step::Task(a, x), Step::Task(b, y)) => a == b && x == y,
            (Step::Assign(v, a), Step::Assign(w, b)) => v == w && a.same(b),
            _ => false,
        }
    }
}

impl Step {
    pub fn describe(&self, model: &AgentModel) -> String {
        match self {
            Step::Task(t, bindings) => {
                let name = model.tasks.get(*t).map(|t| &*t.name).unwrap_or_default();
                if bindings.is_empty() {
                    return name.to_string();
                }
                let bindings: Vec<String> = (bindings.iter())
                    .map(|(param, term)| format!("{param} = {term}"))
                    .collect();
                format!("{name}({})", bindings.join(", "))
            }
            Step::Assign(v, value) => format!("set {} {}", v.var, value),
        }
    }
}

/// Why no plan was found: none exists (the reasons say why), or the search was cut
/// short by the agent's budget, which proves nothing about the goal.
#[derive(Clone, Debug, PartialEq)]
pub enum NoPlan {
    None {
        reasons: Vec<String>,
    },
    BudgetExhausted {
        budget: usize,
        explored: usize,
    },
    /// Plans exist, but every one makes false the held constraint `with` (a conflict
    /// with it, docs/DESIGN.md, §3.1 step 3 and §5).
    Breaks {
        with: ConstraintId,
    },
}

impl NoPlan {
    /// The failure the constraint fails with.
    pub fn into_kind(self) -> FailureKind {
        match self {
            NoPlan::None { reasons } => FailureKind::Unsatisfiable { reasons },
            NoPlan::BudgetExhausted { budget, explored } => {
                FailureKind::PlannerBudgetExhausted { budget, explored }
            }
            // The agent names the constraint and its provenance when it has them.
            NoPlan::Breaks { with } => FailureKind::Unsatisfiable {
                reasons: vec![format!("every plan makes {with} false")],
            },
        }
    }
}

impl fmt::Display for NoPlan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.clone().into_kind())
    }
}

/// A clash between a new constraint and an active one.
#[derive(Clone, Debug, PartialEq)]
pub struct Clash {
    pub with: ConstraintId,
    pub reason: String,
}

/// One agent's logic: its tasks and controllables in an engine of its own.
pub struct Reasoner {
    logic: Logic,
    /// Model task index -> engine task id (`None`: a condition could not be expressed).
    tasks: Vec<Option<TaskId>>,
    agent: Arc<str>,
    controllables: BTreeSet<VarRef>,
    /// Every task post-condition, to know which atoms a task produces.
    posts: Vec<Expr>,
    domain: Domain,
    /// Interned goals of the active constraints (they are checked on every decision).
    active_terms: BTreeMap<ConstraintId, Option<TermId>>,
    /// The planner's node budget per decision (`AgentModel::planner_budget`).
    budget: usize,
    /// The conclusions of the rules without premise: true in every fact set.
    axioms: Vec<TermId>,
    /// Each task's name, pre-conditions and the variables its post reads, by model
    /// index: what "no plan" explains itself with.
    conditions: Vec<TaskConditions>,
    /// Whether a task of the agent has parameters (LANGUAGE.md §7.6).
    parametrised: bool,
}

struct TaskConditions {
    name: Arc<str>,
    pre: Vec<Expr>,
    post: Vec<Expr>,
    post_reads: Vec<VarRef>,
}

impl Reasoner {
    pub fn new(model: &AgentModel, domain: &Domain) -> Reasoner {
        let mut logic = Logic::new();
        for name in domain.names() {
            let (domain, fname) = (domain.clone(), name.clone());
            // An opaque result is no value the engine can reason with.
            logic.register_function(&name, move |args| {
                domain.call(&fname, args).ok().filter(|v| !v.has_opaque())
            });
        }
        for v in &model.variables {
            if v.kind == VarKind::Controllable {
                let symbol = logic
                    .terms_mut()
                    .symbol(&format!("{}::{}", model.name, v.name));
                logic.set_controllable(symbol);
            }
        }
        let controllables = model
            .variables
            .iter()
            .filter(|v| v.kind == VarKind::Controllable)
            .map(|v| VarRef {
                agent: model.name.clone(),
                var: v.name.clone(),
            })
            .collect();
        let posts = model
            .tasks
            .iter()
            .flat_map(|t| t.post.iter().map(|c| c.term.clone()))
            .collect();
        let mut reasoner = Reasoner {
            logic,
            tasks: Vec::new(),
            agent: model.name.clone(),
            controllables,
            posts,
            domain: domain.clone(),
            active_terms: BTreeMap::new(),
            budget: model.planner_budget,
            axioms: Vec::new(),
            conditions: model
                .tasks
                .iter()
                .map(|t| TaskConditions {
                    name: t.name.clone(),
                    pre: t.pre.iter().map(|c| c.term.clone()).collect(),
                    post: t.post.iter().map(|c| c.term.clone()).collect(),
                    post_reads: t.post.iter().flat_map(|c| c.term.reads()).collect(),
                })
                .collect(),
            parametrised: model.tasks.iter().any(|t| !t.params.is_empty()),
        };
        reasoner.add_rules(model);
        for task in &model.tasks {
            // A parametrised task's conditions hold its parameters as holes.
            let holes = !task.params.is_empty();
            let pre: Option<Vec<TermId>> = (task.pre.iter())
                .map(|c| reasoner.intern(&c.term, holes))
                .collect();
            let post: Option<Vec<TermId>> = (task.post.iter())
                .map(|c| reasoner.intern(&c.term, holes))
                .collect();
            let params: Vec<&str> = task.params.iter().map(|p| &**p).collect();
            let id = match (pre, post) {
                (Some(pre), Some(post)) if holes => (reasoner
                    .logic
                    .add_template(&task.name, &params, &pre, &post))
                .ok(),
                (Some(pre), Some(post)) => reasoner.logic.add_task(&task.name, &pre, &post).ok(),
                _ => None,
            };
            reasoner.tasks.push(id);
        }
        reasoner
    }

    /// The model's rules into the engine (LANGUAGE.md §6); a rule without premise
    /// states axioms. A rule the engine cannot represent (an opaque constant) is left
    /// out: `AgentModel::validate` has refused those it could not reason with.
    fn add_rules(&mut self, model: &AgentModel) {
        for rule in &model.rules {
            let premises: Option<Vec<TermId>> =
                rule.premises.iter().map(|e| self.rule_term(e)).collect();
            let conclusions: Option<Vec<TermId>> =
                rule.conclusions.iter().map(|e| self.rule_term(e)).collect();
            let (Some(premises), Some(conclusions)) = (premises, conclusions) else {
                continue;
            };
            if premises.is_empty() {
                self.axioms.extend(conclusions);
            } else {
                // Refused only for a hole no premise binds, which validation refuses.
                let _ = self.logic.add_rule(&rule.name, &premises, &conclusions);
            }
        }
    }

    /// Interns a term; `None` for what the engine cannot represent (opaque constants,
    /// `failure` tests, a rule's logic variable outside its rule).
    fn term(&mut self, e: &Expr) -> Option<TermId> {
        self.intern(e, false)
    }

    /// Interns a term of a rule: its logic variables are the engine's holes.
    fn rule_term(&mut self, e: &Expr) -> Option<TermId> {
        self.intern(e, true)
    }

    /// Interns a term, its logic variables as holes when `holes` allows them.
    fn intern(&mut self, e: &Expr, holes: bool) -> Option<TermId> {
        let t = self.logic.terms_mut();
        Some(match e {
            // Opaque values are never reasoned about.
            Expr::Const(v) if v.has_opaque() => return None,
            Expr::Const(v) => t.constant(v.clone()),
            Expr::Var(r) => t.var(&r.to_string()),
            Expr::Call(f, args) => {
                let args: Option<Vec<TermId>> =
                    args.iter().map(|a| self.intern(a, holes)).collect();
                let args = args?;
                self.logic.terms_mut().app(f, &args)
            }
            Expr::Field(base, name) => {
                let base = self.intern(base, holes)?;
                self.logic.terms_mut().field(base, name)
            }
            Expr::Unary(op, a) => {
                let a = self.intern(a, holes)?;
                self.logic.terms_mut().unary(*op, a)
            }
            Expr::Binary(op, a, b) => {
                let (a, b) = (self.intern(a, holes)?, self.rule_term(b)?);
                self.logic.terms_mut().binary(*op, a, b)
            }
            // The engine has no struct constructor: a literal that reads no variable is
            // evaluated to its constant (`point { x = 2.0 * 3.0, ... }` after the
            // sender's snapshot); one over live variables is the interpreter's alone.
            Expr::Struct(..) => {
                if !e.reads().is_empty() {
                    return None;
                }
                let value = e.eval(&BTreeMap::new(), &self.domain).ok()?;
                if value.has_opaque() {
                    return None;
                }
                self.logic.terms_mut().constant(value)
            }
            Expr::Failure(_) => return None,
            Expr::Hole(name) if holes => t.hole(name),
            Expr::Hole(_) => return None,
        })
    }

    /// The interned goal of an active constraint, interned once for its lifetime.
    fn constraint_term(&mut self, id: ConstraintId, e: &Expr) -> Option<TermId> {
        if let Some(t) = self.active_terms.get(&id) {
            return *t;
        }
        let t = self.term(e);
        self.active_terms.insert(id, t);
        t
    }

    /// The constraint ended: its interned goal is no longer needed.
    pub fn forget(&mut self, id: ConstraintId) {
        self.active_terms.remove(&id);
    }

    /// An empty fact set but for the axioms of the rules.
    fn base_facts(&self) -> Facts {
        let mut facts = Facts::new();
        for &axiom in &self.axioms {
            facts.assert(axiom, Provenance::Query);
        }
        facts
    }

    /// The known values as facts.
    fn facts(&mut self, view: &BTreeMap<VarRef, Value>) -> Facts {
        let mut facts = self.base_facts();
        for (var, value) in view.iter().filter(|(_, value)| !value.has_opaque()) {
            let symbol = self.logic.terms_mut().symbol(&var.to_string());
            facts.set_value(symbol, value.clone(), Provenance::Query);
        }
        facts
    }

    /// `v == e` with `v` an own controllable, `e` known now (a constant, or a live
    /// reference to another agent's variable) and no task producing the atom: `v` is
    /// assigned directly (LANGUAGE.md §5, "when no task says otherwise").
    fn assignment(
        &mut self,
        atom: &Expr,
        view: &BTreeMap<VarRef, Value>,
    ) -> Option<(VarRef, Value)> {
        let Expr::Binary(BinOp::Eq, a, b) = atom else {
            return None;
        };
        let own = |e: &Expr| match e {
            Expr::Var(v) if self.controllables.contains(v) => Some(v.clone()),
            _ => None,
        };
        let (v, e) = match (own(a), own(b)) {
            (Some(v), _) => (v, &**b),
            (None, Some(v)) => (v, &**a),
            (None, None) => return None,
        };
        if e.reads().iter().any(|r| r.agent == self.agent) {
            return None;
        }
        let value = e.eval(view, &self.domain).ok()?;
        // A task whose post gives `v` this very value says how it gets there, whichever
        // way the post is written (`v == c`, `c == v`, a bare boolean `v` or `!v`).
        let produced_by_task = self.posts.iter().any(|post| {
            post == atom || post_value(post).is_some_and(|(pv, pc)| *pv == v && pc.same(&value))
        });
        if produced_by_task {
            return None;
        }
        // Nor does a parametrised task whose post the atom matches (LANGUAGE.md §7.6).
        // (Interned only for an agent with such tasks: others keep their store as it was.)
        let templated =
            self.parametrised && (self.term(atom)).is_some_and(|t| self.logic.template_posts(t));
        (!templated).then_some((v, value))
    }

    /// What the engine alone concludes of `goal` from the known values, with no
    /// constraint: its ground evaluation, which answers as [`Expr::holds`] does where
    /// that has a value (`Unknown` where it fails, and for what the engine cannot
    /// represent). The agent asks the interpreter; this is the engine's side of the
    /// same question, to check that the two agree (LANGUAGE.md §8.1).
    pub fn holds(&mut self, view: &BTreeMap<VarRef, Value>, goal: &Expr) -> Truth {
        let Some(goal) = self.term(goal) else {
            return Truth::Unknown;
        };
        let facts = self.facts(view);
        self.logic.holds(&facts, goal)
    }

    /// The first active constraint that `goal` contradicts (docs/DESIGN.md, §3.1 step 2).
    pub fn conflict(&mut self, goal: &Expr, active: &[(ConstraintId, &Expr)]) -> Option<Clash> {
        let goal = self.term(goal)?;
        let mut facts = self.base_facts();
        for (id, e) in active {
            if let Some(atom) = self.constraint_term(*id, e) {
                facts.assert(atom, Provenance::Asserted(FactOrigin(id.0)));
            }
        }
        let conflict = self.logic.consistent(&facts, goal).err()?;
        let with = conflict.origins().first().map(|o| ConstraintId(o.0))?;
        Some(Clash {
            with,
            reason: proof(&conflict, with),
        })
    }

    /// A shortest plan for `goal` from the known values, without the excluded tasks,
    /// within the agent's planner budget, that makes none of the `held` constraints
    /// false (docs/DESIGN.md, §3.1 step 3). A budget that runs out is
    /// [`NoPlan::BudgetExhausted`]; plans that all break a held constraint are
    /// [`NoPlan::Breaks`], naming one they break; otherwise the reasons prove no plan
    /// exists.
    pub fn plan(
        &mut self,
        view: &BTreeMap<VarRef, Value>,
        goal: &Expr,
        excluded: &BTreeSet<usize>,
        held: &[(ConstraintId, &Expr)],
    ) -> Result<Vec<Step>, NoPlan> {
        let mut steps = Vec::new();
        let mut after = view.clone();
        let mut rest = Vec::new();
        for atom in goal.conjuncts() {
            match self.assignment(atom, view) {
                Some((var, value)) => {
                    after.insert(var.clone(), value.clone());
                    steps.push(Step::Assign(var, value));
                }
                None => rest.push(atom),
            }
        }
        if let Some(broken) = self.assignments_break_rules(view, &after, &steps) {
            return Err(broken);
        }
        if rest
            .iter()
            .all(|a| a.holds(&after, &self.domain) == Ok(true))
        {
            return Ok(steps);
        }
        let unexpressible = || NoPlan::None {
            reasons: vec![format!("`{goal}` cannot be reasoned about")],
        };
        let atoms: Option<Vec<TermId>> = rest.into_iter().map(|a| self.term(a)).collect();
        let atoms = atoms.ok_or_else(unexpressible)?;
        // The parametrised tasks this goal needs, grounded (LANGUAGE.md §7.6).
        self.logic.ground(&atoms);
        let facts = self.facts(&after);
        let options = PlanOptions {
            // A task that failed, parametrised or not, is excluded with its instances.
            excluded: (excluded.iter())
                .filter_map(|t| self.tasks.get(*t).copied().flatten())
                .flat_map(|id| std::iter::once(id).chain(self.logic.instances_of(id)))
                .collect(),
            max_nodes: self.budget,
            ..PlanOptions::default()
        };
        let protected: Vec<(ConstraintId, TermId)> = (held.iter())
            .filter_map(|(id, e)| Some((*id, self.constraint_term(*id, e)?)))
            .collect();
        let atoms_kept: Vec<TermId> = protected.iter().map(|(_, t)| *t).collect();
        let planned = self
            .logic
            .plan_protecting(&facts, &atoms, &atoms_kept, &options);
        let planned = match planned {
            Err(no) if no.budget_exhausted().is_none() && !protected.is_empty() => {
                match self.broken_by_every_plan(&facts, &atoms, &protected, &options) {
                    Some(with) => return Err(NoPlan::Breaks { with }),
                    None => Err(no),
                }
            }
            planned => planned,
        };
        let plan = planned.map_err(|no| {
            if let Some(budget) = no.budget_exhausted() {
                let explored = no.nodes;
                return NoPlan::BudgetExhausted { budget, explored };
            }
            let mut reasons = vec![no.to_string()];
            let failed: Vec<&str> = options
                .excluded
                .iter()
                .filter_map(|id| self.logic.task(*id).map(|t| t.name.as_str()))
                .collect();
            if !failed.is_empty() {
                reasons.push(format!("already failed: {}", failed.join(", ")));
            }
            reasons.extend(self.unmet_pres(view, goal, excluded));
            NoPlan::None { reasons }
        })?;
        steps.extend(plan.steps.iter().filter_map(|step| match step {
            logic::Step::Task(id) => self.model_step(*id),
            logic::Step::Assign { var, value } => {
                let name = self.logic.terms().name(*var);
                let (agent, var) = name.split_once("::").unwrap_or((&self.agent, name));
                Some(Step::Assign(VarRef::new(agent, var), value.clone()))
            }
        }));
        Ok(steps)
    }
}

impl Reasoner {
    /// The model's step for the engine's task `id`: an instance runs its template's
    /// task, with the terms it was matched with.
    fn model_step(&self, id: TaskId) -> Option<Step> {
        let task = self.logic.task(id)?;
        let (template, bound) = match &task.instance {
            Some(instance) => (instance.template, instance.bindings.as_slice()),
            None => (id, &[][..]),
        };
        let index = self.tasks.iter().position(|t| *t == Some(template))?;
        let store = self.logic.terms();
        let bindings: Option<Vec<(Arc<str>, Expr)>> = (bound.iter())
            .map(|&(param, term)| Some((store.name(param).into(), expr_of(store, term)?)))
            .collect();
        Some(Step::Task(index, bindings?))
    }
}

/// The runtime's term of an engine term without holes (what matching a goal bound a
/// parameter to): variables are named `agent::var` in the engine.
fn expr_of(store: &logic::TermStore, term: TermId) -> Option<Expr> {
    use logic::Term;
    let arc = |t: TermId| expr_of(store, t).map(Arc::new);
    Some(match store.get(term)? {
        Term::Const(value) => Expr::Const(value.clone()),
        Term::Var(symbol) => {
            let (agent, var) = store.name(*symbol).split_once("::")?;
            Expr::Var(VarRef::new(agent, var))
        }
        Term::App(f, args) => Expr::Call(
            store.name(*f).into(),
            args.iter()
                .map(|&a| expr_of(store, a))
                .collect::<Option<_>>()?,
        ),
        Term::Field(base, field) => Expr::Field(arc(*base)?, store.name(*field).into()),
        Term::Unary(op, a) => Expr::Unary(*op, arc(*a)?),
        Term::Binary(op, a, b) => Expr::Binary(*op, arc(*a)?, arc(*b)?),
        Term::Hole(_) => return None,
    })
}

/// The engine's proof of a clash with `with`, in one line: the contradiction (an
/// inconsistency rule names itself), the atoms the rules derived on the way, each
/// with its rule, and the other held constraints that take part.
fn proof(conflict: &logic::Conflict, with: ConstraintId) -> String {
    let mut out = conflict.reason.clone();
    if !conflict.derivations.is_empty() {
        out.push_str(&format!("; derived: {}", conflict.derivations.join(", ")));
    }
    let others: Vec<String> = conflict
        .clashing
        .iter()
        .filter_map(|fact| match fact.provenance {
            Provenance::Asserted(FactOrigin(origin)) if ConstraintId(origin) != with => {
                Some(format!("{} `{}`", ConstraintId(origin), fact.text))
            }
            _ => None,
        })
        .collect();
    if !others.is_empty() {
        out.push_str(&format!("; also held: {}", others.join(", ")));
    }
    out
}

impl Reasoner {
    /// Direct assignments are steps too: with rules, the values they leave must be
    /// consistent, as the state after any task must (an inconsistency rule forbids
    /// `open` and `locked` together: locking an open arm is no plan). Values that are
    /// inconsistent already are not the assignments' doing, and are not checked.
    fn assignments_break_rules(
        &mut self,
        before: &BTreeMap<VarRef, Value>,
        after: &BTreeMap<VarRef, Value>,
        steps: &[Step],
    ) -> Option<NoPlan> {
        if steps.is_empty() || self.logic.rules().is_empty() {
            return None;
        }
        let after_facts = self.facts(after);
        let conflict = self.logic.check(&after_facts).err()?;
        let before_facts = self.facts(before);
        if self.logic.check(&before_facts).is_err() {
            return None;
        }
        let steps: Vec<String> = steps
            .iter()
            .map(|s| match s {
                Step::Assign(var, value) => format!("set {var} {value}"),
                Step::Task(t, _) => format!("task #{t}"),
            })
            .collect();
        Some(NoPlan::None {
            reasons: vec![format!(
                "{} would break: {}",
                steps.join(", "),
                conflict.reason
            )],
        })
    }
}

impl Reasoner {
    /// No plan keeps every held constraint: when a plan exists without them, the first
    /// held constraint that alone leaves no plan (or the first, when only several
    /// together do); `None` when there is no plan at all.
    fn broken_by_every_plan(
        &self,
        facts: &Facts,
        goal: &[TermId],
        protected: &[(ConstraintId, TermId)],
        options: &PlanOptions,
    ) -> Option<ConstraintId> {
        self.logic.plan(facts, goal, options).ok()?;
        let alone_blocks = |atom: TermId| {
            (self.logic.plan_protecting(facts, goal, &[atom], options))
                .is_err_and(|no| no.budget_exhausted().is_none())
        };
        (protected.iter())
            .find(|(_, atom)| alone_blocks(*atom))
            .or(protected.first())
            .map(|(id, _)| *id)
    }

    /// Why the tasks that could lead to `goal` cannot run now: each pre of theirs that
    /// does not hold on the known values, with the values it reads ("task `grasp`
    /// needs `reachable(arm::target)`, which is false (arm::target = 12)"), unless a
    /// leading task posts it. A task leads to the goal when its post reads a variable
    /// the goal reads, or one that a pre of such a task reads, and so on; the excluded
    /// tasks already failed and are left out. At most [`UNMET_PRES_SHOWN`] are listed, the rest counted.
    fn unmet_pres(
        &self,
        view: &BTreeMap<VarRef, Value>,
        goal: &Expr,
        excluded: &BTreeSet<usize>,
    ) -> Vec<String> {
        let mut wanted: BTreeSet<VarRef> = goal.reads().into_iter().collect();
        let mut leads = vec![false; self.conditions.len()];
        loop {
            let mut grown = false;
            for (t, task) in self.conditions.iter().enumerate() {
                if leads[t] || excluded.contains(&t) {
                    continue;
                }
                if task.post_reads.iter().any(|v| wanted.contains(v)) {
                    leads[t] = true;
                    grown = true;
                    wanted.extend(task.pre.iter().flat_map(Expr::reads));
                }
            }
            if !grown {
                break;
            }
        }
        let leading = || (self.conditions.iter().enumerate()).filter(|(t, _)| leads[*t]);
        // A pre that a leading task posts as it is written is a step of a longer plan,
        // not why there is none.
        let posted = |pre: &Expr| leading().any(|(_, task)| task.post.contains(pre));
        let mut out = Vec::new();
        for (_, task) in leading() {
            for pre in task.pre.iter().filter(|pre| !posted(pre)) {
                let truth = match pre.holds(view, &self.domain) {
                    Ok(true) => continue,
                    Ok(false) => "false".to_string(),
                    Err(e) => format!("not known ({e})"),
                };
                let values: Vec<String> = pre
                    .reads()
                    .iter()
                    .map(|v| match view.get(v) {
                        Some(value) => format!("{v} = {value}"),
                        None => format!("{v} not known"),
                    })
                    .collect();
                let values = if values.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", values.join(", "))
                };
                out.push(format!(
                    "task `{}` needs `{pre}`, which is {truth}{values}",
                    task.name
                ));
            }
        }
        if out.len() > UNMET_PRES_SHOWN {
            let more = out.len() - UNMET_PRES_SHOWN;
            out.truncate(UNMET_PRES_SHOWN);
            out.push(format!("and {more} more pre-conditions that do not hold"));
        }
        out
    }
}

/// The most unmet pre-conditions a "no plan" lists.
const UNMET_PRES_SHOWN: usize = 8;

/// The value a post-condition gives one variable, if it is of that simple form.
fn post_value(post: &Expr) -> Option<(&VarRef, Value)> {
    match post {
        Expr::Var(v) => Some((v, Value::Bool(true))),
        Expr::Unary(UnOp::Not, inner) => match &**inner {
            Expr::Var(v) => Some((v, Value::Bool(false))),
            _ => None,
        },
        Expr::Binary(BinOp::Eq, a, b) => match (&**a, &**b) {
            (Expr::Var(v), Expr::Const(c)) | (Expr::Const(c), Expr::Var(v)) => Some((v, c.clone())),
            _ => None,
        },
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::build::*;
    use crate::model::TaskDecl;

    fn empty(b: bool) -> Expr {
        eq(var("3DMap", "isEmpty"), val(b))
    }

    fn near() -> Expr {
        lt(var("3DMap", "lastMerged"), val(1))
    }

    /// Listing 1's 3DMap.
    fn map_model() -> AgentModel {
        AgentModel::new("3DMap")
            .controllable("isEmpty", true)
            .readable("lastMerged", 10)
            .controllable("mode", 0)
            .task(TaskDecl::new("clear").pre(empty(false)).post(empty(true)))
            .task(
                TaskDecl::new("merge")
                    .pre(empty(false))
                    .post(empty(false))
                    .post(near()),
            )
            .task(
                TaskDecl::new("panoramicView")
                    .pre(empty(true))
                    .post(empty(false))
                    .post(near()),
            )
    }

    fn view(is_empty: bool) -> BTreeMap<VarRef, Value> {
        BTreeMap::from([
            (VarRef::new("3DMap", "isEmpty"), Value::Bool(is_empty)),
            (VarRef::new("3DMap", "lastMerged"), Value::Int(10)),
            (VarRef::new("3DMap", "mode"), Value::Int(0)),
            (VarRef::new("pos", "mode"), Value::Int(4)),
        ])
    }

    #[test]
    fn plans_listing_1_through_the_engine() {
        let mut r = Reasoner::new(&map_model(), &Domain::new());
        let none = BTreeSet::new();
        assert_eq!(
            r.plan(&view(true), &near(), &none, &[]),
            Ok(vec![Step::Task(2, vec![])])
        );
        assert_eq!(
            r.plan(&view(false), &near(), &none, &[]),
            Ok(vec![Step::Task(1, vec![])])
        );
        assert_eq!(
            r.plan(&view(false), &empty(true), &none, &[]),
            Ok(vec![Step::Task(0, vec![])])
        );
        assert_eq!(r.plan(&view(true), &empty(true), &none, &[]), Ok(vec![]));
        let err = r
            .plan(&view(true), &near(), &BTreeSet::from([1, 2]), &[])
            .expect_err("excluded");
        assert!(
            err.to_string()
                .contains("already failed: merge, panoramicView"),
            "{err}"
        );
    }

    #[test]
    fn assigns_controllables_from_constants_and_live_values() {
        let mut r = Reasoner::new(&map_model(), &Domain::new());
        let mode = VarRef::new("3DMap", "mode");
        let goal = eq(var("3DMap", "mode"), val(3));
        assert_eq!(
            r.plan(&view(true), &goal, &BTreeSet::new(), &[]),
            Ok(vec![Step::Assign(mode.clone(), Value::Int(3))])
        );
        let follow = eq(var("3DMap", "mode"), var("pos", "mode"));
        assert_eq!(
            r.plan(&view(true), &follow, &BTreeSet::new(), &[]),
            Ok(vec![Step::Assign(mode, Value::Int(4))])
        );
    }

    #[test]
    fn a_clash_names_the_active_constraint() {
        let mut r = Reasoner::new(&map_model(), &Domain::new());
        let (a, b) = (empty(true), eq(var("3DMap", "mode"), val(1)));
        let active = [(ConstraintId(7), &a), (ConstraintId(8), &b)];
        assert_eq!(
            r.conflict(&empty(false), &active).map(|c| c.with),
            Some(ConstraintId(7))
        );
        assert_eq!(r.conflict(&eq(var("3DMap", "mode"), val(1)), &active), None);
    }
}
