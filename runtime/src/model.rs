//! The static model of an agent: what the code generator emits for each `.roar` agent.
//!
//! The model is plain data plus closures: variables with their kind and initial value;
//! tasks with pre/post [`Condition`]s; recipes with their `Pre`/`Post`, `prefer`,
//! declaration order (their index), the tasks they implement, the agents they
//! constrain, and a body (and optional `end`) as an async function over a
//! [`RecipeContext`](crate::context::RecipeContext). Actions are not part of the model:
//! the generated constructor captures the user's implementation in the recipe bodies
//! that call them. The domain's rules the agent reasons with are [`RuleDecl`]s.
//!
//! Tasks and recipes are identified by [`TaskId`] and [`RecipeId`], their indices in the
//! model. The recipe types ([`RecipeFn`]) are the context's, re-exported here: the model
//! imports the context, and the context sees the model only through the `RecipeBook`
//! it implements, so the two never import each other.
//!
//! ```
//! use roar_runtime::expr::build::*;
//! use roar_runtime::{AgentModel, RecipeContext, RecipeDecl, TaskDecl, recipe};
//!
//! let empty = |b: bool| eq(var("3DMap", "isEmpty"), val(b));
//! let map = AgentModel::new("3DMap")
//!     .controllable("isEmpty", false)
//!     .task(TaskDecl::new("clear").pre(empty(false)).post(empty(true)))
//!     .recipe(
//!         RecipeDecl::new(
//!             "clear_map",
//!             recipe(|ctx: RecipeContext| async move { ctx.set("isEmpty", true).await }),
//!         )
//!         .implements("clear"),
//!     );
//! assert!(map.validate().is_ok());
//! ```

use std::collections::BTreeSet;
use std::sync::Arc;

use crate::context::{Bindings, RecipeBook};
pub use crate::context::{RecipeFn, RecipeFuture, recipe};
use crate::description::{
    AgentDescription, RecipeDescription, SpecVocabulary, TaskDescription, VariableDescription,
};
use crate::expr::{Domain, Expr, Scope, VarRef};
use crate::value::{EvalError, Value};

/// A task of an agent's model: its index in [`AgentModel::tasks`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TaskId(pub usize);

/// A recipe of an agent's model: its index in [`AgentModel::recipes`], which is also
/// its declaration order (the last tie-breaker between recipes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RecipeId(pub usize);

pub use crate::description::VarKind;

#[derive(Clone, Debug)]
pub struct VariableDecl {
    pub name: Arc<str>,
    pub kind: VarKind,
    pub initial: Value,
}

/// A compiled evaluator: what generated code emits next to the term.
pub type Evaluator = Arc<dyn Fn(&dyn Scope, &Domain) -> Result<bool, EvalError> + Send + Sync>;

/// A condition: its logic term (for the reasoner) and, optionally, a compiled
/// evaluator (the fast path; it must agree with the term).
#[derive(Clone)]
pub struct Condition {
    pub term: Expr,
    pub eval: Option<Evaluator>,
}

impl Condition {
    pub fn compiled(
        term: Expr,
        eval: impl Fn(&dyn Scope, &Domain) -> Result<bool, EvalError> + Send + Sync + 'static,
    ) -> Self {
        Condition {
            term,
            eval: Some(Arc::new(eval)),
        }
    }

    pub fn holds(&self, scope: &dyn Scope, domain: &Domain) -> Result<bool, EvalError> {
        match &self.eval {
            Some(f) => f(scope, domain),
            None => self.term.holds(scope, domain),
        }
    }

    /// Whether it holds with a task's parameters bound (none: [`Condition::holds`]). A
    /// condition over parameters has no compiled evaluator: its term is read.
    pub fn holds_bound(
        &self,
        scope: &dyn Scope,
        domain: &Domain,
        bindings: &Bindings,
    ) -> Result<bool, EvalError> {
        if bindings.is_empty() {
            return self.holds(scope, domain);
        }
        self.term.bind(bindings).holds(scope, domain)
    }
}

impl From<Expr> for Condition {
    fn from(term: Expr) -> Self {
        Condition { term, eval: None }
    }
}

impl std::fmt::Debug for Condition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{{{}}}", self.term)
    }
}

#[derive(Clone, Debug)]
pub struct TaskDecl {
    pub name: Arc<str>,
    /// Its parameters (LANGUAGE.md §7.6), written [`Expr::Hole`] in its conditions and
    /// in those of its recipes, bound by matching a goal against the post; each
    /// recipe body reads them from its context ([`crate::RecipeContext::param`]).
    pub params: Vec<Arc<str>>,
    pub pre: Vec<Condition>,
    pub post: Vec<Condition>,
}

impl TaskDecl {
    pub fn new(name: &str) -> Self {
        TaskDecl {
            name: name.into(),
            params: Vec::new(),
            pre: Vec::new(),
            post: Vec::new(),
        }
    }
    /// A parameter, in order (`build::hole(name)` in the conditions).
    pub fn param(mut self, name: &str) -> Self {
        self.params.push(name.into());
        self
    }
    pub fn pre(mut self, c: impl Into<Condition>) -> Self {
        self.pre.push(c.into());
        self
    }
    pub fn post(mut self, c: impl Into<Condition>) -> Self {
        self.post.push(c.into());
        self
    }
}

impl TaskDecl {
    /// Why the task cannot be planned with: a hole that is none of its parameters, or
    /// a parameter its post does not mention (no goal could bind it).
    fn problem(&self) -> Option<String> {
        let holes = |conds: &[Condition]| -> Vec<Arc<str>> {
            conds.iter().flat_map(|c| c.term.holes()).collect()
        };
        let (pre, post) = (holes(&self.pre), holes(&self.post));
        if let Some(hole) = pre.iter().chain(&post).find(|h| !self.params.contains(h)) {
            return Some(format!("`{hole}` is no parameter of the task"));
        }
        let unbound = self.params.iter().find(|p| !post.contains(p))?;
        Some(format!(
            "its post does not mention the parameter `{unbound}`, which no goal can then bind"
        ))
    }
}

#[derive(Clone)]
pub struct RecipeDecl {
    pub name: Arc<str>,
    /// Explicit `task = name`; when empty, the tasks whose posts all appear in `post`.
    pub tasks: Vec<Arc<str>>,
    pub pre: Vec<Condition>,
    pub post: Vec<Condition>,
    pub prefer: i64,
    /// The agents its body constrains (from the spec, statically).
    pub constrains: Vec<Arc<str>>,
    pub body: RecipeFn,
    pub end: Option<RecipeFn>,
}

impl RecipeDecl {
    pub fn new(name: &str, body: RecipeFn) -> Self {
        RecipeDecl {
            name: name.into(),
            tasks: Vec::new(),
            pre: Vec::new(),
            post: Vec::new(),
            prefer: 0,
            constrains: Vec::new(),
            body,
            end: None,
        }
    }
    pub fn implements(mut self, task: &str) -> Self {
        self.tasks.push(task.into());
        self
    }
    pub fn pre(mut self, c: impl Into<Condition>) -> Self {
        self.pre.push(c.into());
        self
    }
    pub fn post(mut self, c: impl Into<Condition>) -> Self {
        self.post.push(c.into());
        self
    }
    pub fn prefer(mut self, prefer: i64) -> Self {
        self.prefer = prefer;
        self
    }
    pub fn constrains(mut self, agent: &str) -> Self {
        self.constrains.push(agent.into());
        self
    }
    pub fn end(mut self, end: RecipeFn) -> Self {
        self.end = Some(end);
        self
    }
}

impl std::fmt::Debug for RecipeDecl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecipeDecl")
            .field("name", &self.name)
            .field("tasks", &self.tasks)
            .field("pre", &self.pre)
            .field("prefer", &self.prefer)
            .field("constrains", &self.constrains)
            .finish_non_exhaustive()
    }
}

/// A rule of the domain (LANGUAGE.md §6): `premises |- conclusions`, its logic
/// variables written [`Expr::Hole`] (`build::hole("A")`). No conclusion: the premises
/// cannot all hold at once. No premise: the conclusions are axioms, true in every
/// state. The reasoner adds the rules of the agent's model to its logic, so holds,
/// consistency and planning reason with them.
#[derive(Clone, Debug)]
pub struct RuleDecl {
    pub name: Arc<str>,
    pub premises: Vec<Expr>,
    pub conclusions: Vec<Expr>,
}

impl RuleDecl {
    pub fn new(name: &str) -> Self {
        RuleDecl {
            name: name.into(),
            premises: Vec::new(),
            conclusions: Vec::new(),
        }
    }
    pub fn premise(mut self, e: Expr) -> Self {
        self.premises.push(e);
        self
    }
    pub fn conclusion(mut self, e: Expr) -> Self {
        self.conclusions.push(e);
        self
    }

    /// Why the rule cannot be reasoned with, if it cannot: a logic variable of a
    /// conclusion that no premise binds would stand for anything at all.
    fn problem(&self) -> Option<String> {
        let bound: Vec<Arc<str>> = self.premises.iter().flat_map(Expr::holes).collect();
        let unbound = self
            .conclusions
            .iter()
            .flat_map(Expr::holes)
            .find(|hole| !bound.contains(hole))?;
        Some(format!(
            "the logic variable `{unbound}` of a conclusion appears in no premise"
        ))
    }
}

/// A model that cannot be run, found when the agent is spawned.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ModelError {
    #[error("agent `{agent}` declares variable `{var}` twice")]
    DuplicateVariable { agent: String, var: String },
    #[error("recipe `{recipe}` of `{agent}` implements unknown task `{task}`")]
    UnknownTask {
        agent: String,
        recipe: String,
        task: String,
    },
    #[error("recipe `{recipe}` of `{agent}` implements no task")]
    RecipeWithoutTask { agent: String, recipe: String },
    #[error("rule `{rule}` of `{agent}` cannot be reasoned with: {reason}")]
    BadRule {
        agent: String,
        rule: String,
        reason: String,
    },
    #[error("agent `{0}` is already running")]
    DuplicateAgent(String),
    #[error("task `{task}` of `{agent}`: {reason}")]
    BadTask {
        agent: String,
        task: String,
        reason: String,
    },
}

#[derive(Clone, Debug)]
pub struct AgentModel {
    pub name: Arc<str>,
    pub variables: Vec<VariableDecl>,
    pub tasks: Vec<TaskDecl>,
    pub recipes: Vec<RecipeDecl>,
    /// The domain's rules this agent reasons with (the code generator gives each agent
    /// the rules that name its vocabulary).
    pub rules: Vec<RuleDecl>,
    /// The planner's node budget for each decision of this agent (docs/DESIGN.md,
    /// §3.1 step 3): at most this many steps are tried on states or subgoals before
    /// the planner gives up. A budget that runs out fails the constraint with a kind
    /// of its own, [`FailureKind::PlannerBudgetExhausted`](crate::failure::FailureKind),
    /// never with "no plan": a plan may exist beyond it. Defaults to
    /// [`PlanOptions::DEFAULT_MAX_NODES`](crate::logic::PlanOptions::DEFAULT_MAX_NODES);
    /// set it with [`AgentModel::planner_budget()`].
    pub planner_budget: usize,
    /// How long a recipe's `end` block may run, on the runtime's clock, before it is
    /// cancelled and the recipe ends with a [`FailureKind::Timeout`](crate::failure::FailureKind)
    /// (docs/LANGUAGE.md, §7): an `end` block is cleanup that runs however the recipe
    /// ended, released or not, so one that never ends (an action of it that hangs)
    /// would hold the release of what the recipe served, and everything waiting for
    /// it, for ever. Defaults to [`AgentModel::DEFAULT_END_LIMIT`]; set it with
    /// [`AgentModel::end_limit()`].
    pub end_limit: std::time::Duration,
    /// How long an action that said it is alive ([`ActionContext::alive`](crate::ActionContext::alive))
    /// may then stay silent, while its recipe is not paused, before the call is
    /// cancelled and fails with a [`FailureKind::Timeout`](crate::failure::FailureKind)
    /// (docs/LANGUAGE.md, §7.1): a loop that drives hardware for as long as its
    /// recipe runs has no end to bound with `within`, but it does something at every
    /// step, and one that stops doing it (the hardware or its driver hung) is stuck
    /// even though nothing failed. Defaults to [`AgentModel::DEFAULT_STALL_LIMIT`];
    /// set it with [`AgentModel::stall_limit()`].
    pub stall_limit: std::time::Duration,
    /// The ways its actions can fail (the spec's `errors = { … }`), for its
    /// description.
    pub errors: Vec<Arc<str>>,
    /// The spec's declarations of its variables' types, its types and functions, for
    /// its description (generated code sets them; [`AgentModel::declared`]).
    pub vocabulary: Option<Arc<SpecVocabulary>>,
}

impl AgentModel {
    /// The default of [`AgentModel::end_limit`]: long for cleanup (a halt, a flag
    /// reset), short against a mission's minutes.
    pub const DEFAULT_END_LIMIT: std::time::Duration = std::time::Duration::from_secs(10);

    /// The default of [`AgentModel::stall_limit`]: many steps of a control loop (they
    /// run at a few hertz to a kilohertz), short against a mission's minutes.
    pub const DEFAULT_STALL_LIMIT: std::time::Duration = std::time::Duration::from_secs(5);

    pub fn new(name: &str) -> Self {
        AgentModel {
            name: name.into(),
            variables: Vec::new(),
            tasks: Vec::new(),
            recipes: Vec::new(),
            rules: Vec::new(),
            planner_budget: crate::logic::PlanOptions::DEFAULT_MAX_NODES,
            end_limit: Self::DEFAULT_END_LIMIT,
            stall_limit: Self::DEFAULT_STALL_LIMIT,
            errors: Vec::new(),
            vocabulary: None,
        }
    }

    /// The spec's own declarations (what generated code knows of its types and
    /// functions), which the description gives instead of the initial values' shapes.
    pub fn declared(mut self, vocabulary: SpecVocabulary) -> Self {
        self.vocabulary = Some(Arc::new(vocabulary));
        self
    }

    /// Declares one of the ways its actions can fail (shown in its description).
    pub fn error(mut self, name: &str) -> Self {
        self.errors.push(name.into());
        self
    }

    /// What a tool outside the process sees of this agent (`crate::description`):
    /// names, the types of the variables' initial values, conditions as terms print.
    pub fn description(&self) -> AgentDescription {
        let mut types = Vec::new();
        let declared = self.vocabulary.as_deref();
        let declared_type = |var: &str| {
            let var_types = declared.map(|d| d.var_types.as_slice()).unwrap_or_default();
            var_types
                .iter()
                .find(|(v, _)| v == var)
                .map(|(_, ty)| ty.clone())
        };
        let variables = (self.variables.iter())
            .map(|v| VariableDescription {
                name: v.name.to_string(),
                kind: v.kind,
                ty: declared_type(&v.name)
                    .or_else(|| crate::description::type_of(&v.initial, &mut types)),
                initial: (!v.initial.has_opaque()).then(|| v.initial.clone()),
            })
            .collect();
        if let Some(declared) = declared {
            types = declared.types.clone();
        }
        let texts = |cs: &[Condition]| cs.iter().map(|c| c.term.to_string()).collect();
        let names = |ns: &[Arc<str>]| ns.iter().map(|n| n.to_string()).collect();
        AgentDescription {
            name: self.name.to_string(),
            variables,
            tasks: (self.tasks.iter())
                .map(|t| TaskDescription {
                    name: t.name.to_string(),
                    pre: texts(&t.pre),
                    post: texts(&t.post),
                })
                .collect(),
            recipes: (self.recipes.iter())
                .map(|r| RecipeDescription {
                    name: r.name.to_string(),
                    tasks: names(&r.tasks),
                    pre: texts(&r.pre),
                    post: texts(&r.post),
                    prefer: r.prefer,
                    constrains: names(&r.constrains),
                })
                .collect(),
            errors: names(&self.errors),
            types,
            functions: declared.map(|d| d.functions.clone()).unwrap_or_default(),
        }
    }

    /// Sets the planner's node budget per decision (the field `planner_budget` says
    /// what it bounds): larger for an agent of many tasks that branch, smaller to
    /// bound the time a decision may take.
    pub fn planner_budget(mut self, nodes: usize) -> Self {
        self.planner_budget = nodes;
        self
    }

    /// Sets how long a recipe's `end` block may run before it is cancelled (the field
    /// `end_limit` says why it is bounded).
    pub fn end_limit(mut self, limit: std::time::Duration) -> Self {
        self.end_limit = limit;
        self
    }

    /// Sets how long an action that said it is alive may stay silent before it is
    /// cancelled (the field `stall_limit` says why).
    pub fn stall_limit(mut self, limit: std::time::Duration) -> Self {
        self.stall_limit = limit;
        self
    }

    pub fn variable(mut self, name: &str, kind: VarKind, initial: impl Into<Value>) -> Self {
        self.variables.push(VariableDecl {
            name: name.into(),
            kind,
            initial: initial.into(),
        });
        self
    }
    pub fn controllable(self, name: &str, initial: impl Into<Value>) -> Self {
        self.variable(name, VarKind::Controllable, initial)
    }
    pub fn readable(self, name: &str, initial: impl Into<Value>) -> Self {
        self.variable(name, VarKind::Readable, initial)
    }
    pub fn private(self, name: &str, initial: impl Into<Value>) -> Self {
        self.variable(name, VarKind::Private, initial)
    }
    pub fn task(mut self, task: TaskDecl) -> Self {
        self.tasks.push(task);
        self
    }
    pub fn recipe(mut self, recipe: RecipeDecl) -> Self {
        self.recipes.push(recipe);
        self
    }
    pub fn rule(mut self, rule: RuleDecl) -> Self {
        self.rules.push(rule);
        self
    }

    pub fn var_kind(&self, name: &str) -> Option<VarKind> {
        self.variables
            .iter()
            .find(|v| &*v.name == name)
            .map(|v| v.kind)
    }

    pub fn task_id(&self, name: &str) -> Option<TaskId> {
        self.tasks.iter().position(|t| &*t.name == name).map(TaskId)
    }

    /// The task `t` (an id of this model).
    pub fn task_decl(&self, t: TaskId) -> &TaskDecl {
        &self.tasks[t.0]
    }

    /// The recipe `r` (an id of this model).
    pub fn recipe_decl(&self, r: RecipeId) -> &RecipeDecl {
        &self.recipes[r.0]
    }

    pub fn task_ids(&self) -> impl Iterator<Item = TaskId> + use<> {
        (0..self.tasks.len()).map(TaskId)
    }

    /// Whether recipe `r` implements task `t` (explicitly, or by its `Post`).
    pub fn implements(&self, r: RecipeId, t: TaskId) -> bool {
        let (Some(recipe), Some(task)) = (self.recipes.get(r.0), self.tasks.get(t.0)) else {
            return false;
        };
        if !recipe.tasks.is_empty() {
            return recipe.tasks.contains(&task.name);
        }
        !task.post.is_empty()
            && task
                .post
                .iter()
                .all(|p| recipe.post.iter().any(|q| q.term == p.term))
    }

    /// The recipes of task `t`, in declaration order.
    pub fn recipes_of(&self, t: TaskId) -> Vec<RecipeId> {
        (0..self.recipes.len())
            .map(RecipeId)
            .filter(|&r| self.implements(r, t))
            .collect()
    }

    /// Tasks every recipe of which constrains one of `avoid` (so a task without
    /// recipes too): a plan that must not lead to those agents cannot use them.
    pub fn unavoidable_tasks(&self, avoid: &BTreeSet<String>) -> Vec<TaskId> {
        if avoid.is_empty() {
            return Vec::new();
        }
        self.task_ids()
            .filter(|&t| {
                self.recipes_of(t).iter().all(|&r| {
                    self.recipe_decl(r)
                        .constrains
                        .iter()
                        .any(|a| avoid.contains(&**a))
                })
            })
            .collect()
    }

    /// The other agents' variables that the tasks (pre and post) and the recipes
    /// (`Pre`) read, in order, each once: what planning and recipe choice evaluate
    /// besides the agent's own variables.
    pub fn remote_reads(&self) -> Vec<VarRef> {
        let conditions = self
            .tasks
            .iter()
            .flat_map(|t| t.pre.iter().chain(&t.post))
            .chain(self.recipes.iter().flat_map(|r| r.pre.iter()));
        let mut out: Vec<VarRef> = Vec::new();
        for read in conditions.flat_map(|c| c.term.reads()) {
            if read.agent != self.name && !out.contains(&read) {
                out.push(read);
            }
        }
        out
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        let agent = self.name.to_string();
        for (i, v) in self.variables.iter().enumerate() {
            if self.variables[..i].iter().any(|w| w.name == v.name) {
                return Err(ModelError::DuplicateVariable {
                    agent,
                    var: v.name.to_string(),
                });
            }
        }
        for rule in &self.rules {
            if let Some(reason) = rule.problem() {
                return Err(ModelError::BadRule {
                    agent,
                    rule: rule.name.to_string(),
                    reason,
                });
            }
        }
        for task in &self.tasks {
            if let Some(reason) = task.problem() {
                return Err(ModelError::BadTask {
                    agent,
                    task: task.name.to_string(),
                    reason,
                });
            }
        }
        for (r, recipe) in self.recipes.iter().enumerate() {
            for t in &recipe.tasks {
                if self.task_id(t).is_none() {
                    return Err(ModelError::UnknownTask {
                        agent,
                        recipe: recipe.name.to_string(),
                        task: t.to_string(),
                    });
                }
            }
            if !self.task_ids().any(|t| self.implements(RecipeId(r), t)) {
                return Err(ModelError::RecipeWithoutTask {
                    agent,
                    recipe: recipe.name.to_string(),
                });
            }
        }
        Ok(())
    }
}

impl RecipeBook for AgentModel {
    fn has_variable(&self, name: &str) -> bool {
        self.var_kind(name).is_some()
    }

    fn recipe_named(&self, name: &str) -> Option<(RecipeFn, Option<RecipeFn>)> {
        let recipe = self.recipes.iter().find(|r| &*r.name == name)?;
        Some((recipe.body.clone(), recipe.end.clone()))
    }

    fn stall_limit(&self) -> std::time::Duration {
        self.stall_limit
    }
}
