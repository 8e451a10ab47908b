//! Parametrised tasks (LANGUAGE.md §7.6): templates, grounded by matching.
//!
//! A *template* is a task whose pre and post name parameters, written as holes
//! (`goto(p)`: pre `reachable(?p)`, post `distance(current, ?p) < tolerance`). It is
//! never a step itself. [`Logic::ground`] matches the atoms a query needs against the
//! templates' post atoms: a goal atom `distance(current, g) < tolerance` matches the
//! post atom above with `?p = g`, and the *instance* `goto(p = g)`, the template with
//! `?p` replaced by `g` in its pre and post, is registered as an ordinary task. The
//! planners (regression and forward) then see only ground tasks, so every property of
//! [`super::plan`] holds of instances unchanged; a plan's step names an instance, whose
//! [`Instance`] carries its template and its bindings ([`Logic::describe_step`] prints
//! `goto(p = point { x: 1.0, y: 2.0, z: 0.0 })`).
//!
//! What is matched: the goal's atoms, then the pres of the instances made from them
//! and of the ordinary tasks (so that a task whose pre needs `distance(current, home)
//! < tolerance` is reached through `goto(p = home)`), for at most
//! [`GROUNDING_ROUNDS`] rounds. Matching is structural on interned terms: a hole binds
//! the whole subterm at its place (a constant, a variable, any term), and a comparison
//! also matches its mirror (`a < b` matches `b > a`). A template's parameters are bound
//! together: each post atom may match one atom of the query, and an instance is made
//! for each consistent binding of every parameter. When nothing binds a parameter, no
//! instance is made: the template takes no part in the plan, and a goal that only it
//! could reach has no plan.
//!
//! Instances are kept (one per template and binding, made once) for the logic's
//! life, as the terms of the goals they were matched against are.

use super::Logic;
use super::closure::FxMap;
use super::plan::{Step, TaskError, TaskId};
use super::term::{BinOp, Symbol, Term, TermId, TermStore};

/// Rounds of matching from the goal through the pres (the planner's depth bound: a
/// plan never chains more tasks than this).
pub const GROUNDING_ROUNDS: usize = super::plan::PlanOptions::DEFAULT_MAX_DEPTH;

/// What makes a task an instance of a template.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Instance {
    /// The template it grounds.
    pub template: TaskId,
    /// Each parameter of the template (in declaration order) and the term bound to it.
    pub bindings: Vec<(Symbol, TermId)>,
}

/// The instances made so far, by template and bound terms.
#[derive(Clone, Debug, Default)]
pub(crate) struct Instances {
    made: FxMap<(TaskId, Vec<TermId>), TaskId>,
    /// Whether the ordinary tasks' pres were matched since the last task was added.
    pres_matched: bool,
}

impl Instances {
    /// A task or template was added: the pres must be matched again.
    pub(crate) fn task_added(&mut self) {
        self.pres_matched = false;
    }
}

/// Matches `pattern` (with holes) against the ground `term`, extending `env`;
/// `false` (with `env` as it was) when they do not match.
fn matches(
    store: &TermStore,
    pattern: TermId,
    term: TermId,
    env: &mut Vec<(Symbol, TermId)>,
) -> bool {
    let mark = env.len();
    let ok = match_at(store, pattern, term, env);
    if !ok {
        env.truncate(mark);
    }
    ok
}

fn match_at(
    store: &TermStore,
    pattern: TermId,
    term: TermId,
    env: &mut Vec<(Symbol, TermId)>,
) -> bool {
    if pattern == term {
        return true;
    }
    let (Some(p), Some(t)) = (store.get(pattern), store.get(term)) else {
        return false;
    };
    match (p, t) {
        (Term::Hole(hole), _) => match env.iter().find(|(h, _)| h == hole) {
            Some(&(_, bound)) => bound == term,
            None => {
                env.push((*hole, term));
                true
            }
        },
        (Term::App(f, args), Term::App(g, targs)) => {
            f == g
                && args.len() == targs.len()
                && args
                    .iter()
                    .zip(targs.iter())
                    .all(|(&a, &b)| match_at(store, a, b, env))
        }
        (Term::Field(a, x), Term::Field(b, y)) => x == y && match_at(store, *a, *b, env),
        (Term::Unary(o, a), Term::Unary(q, b)) => o == q && match_at(store, *a, *b, env),
        (Term::Binary(o, a, b), Term::Binary(q, c, d)) => {
            let mark = env.len();
            if o == q && match_at(store, *a, *c, env) && match_at(store, *b, *d, env) {
                return true;
            }
            env.truncate(mark);
            mirror(*o) == Some(*q) && match_at(store, *a, *d, env) && match_at(store, *b, *c, env)
        }
        _ => false,
    }
}

/// The comparison that says the same with its sides swapped.
fn mirror(op: BinOp) -> Option<BinOp> {
    Some(match op {
        BinOp::Lt => BinOp::Gt,
        BinOp::Gt => BinOp::Lt,
        BinOp::Le => BinOp::Ge,
        BinOp::Ge => BinOp::Le,
        BinOp::Eq => BinOp::Eq,
        BinOp::Ne => BinOp::Ne,
        _ => return None,
    })
}

/// `term` with each hole of `env` replaced by its binding.
fn substitute(store: &mut TermStore, term: TermId, env: &[(Symbol, TermId)]) -> TermId {
    let Some(node) = store.get(term).cloned() else {
        return term;
    };
    match node {
        Term::Hole(hole) => env
            .iter()
            .find(|(h, _)| *h == hole)
            .map_or(term, |&(_, bound)| bound),
        Term::Const(_) | Term::Var(_) => term,
        Term::App(f, args) => {
            let args: Vec<TermId> = args.iter().map(|&a| substitute(store, a, env)).collect();
            store.intern(Term::App(f, args.into()))
        }
        Term::Field(base, field) => {
            let base = substitute(store, base, env);
            store.intern(Term::Field(base, field))
        }
        Term::Unary(op, a) => {
            let a = substitute(store, a, env);
            store.intern(Term::Unary(op, a))
        }
        Term::Binary(op, a, b) => {
            let (a, b) = (substitute(store, a, env), substitute(store, b, env));
            store.intern(Term::Binary(op, a, b))
        }
    }
}

/// Bindings of a template's post atoms against `atoms` that bind every parameter:
/// each post atom matches one atom or none, at least one matches, and the bindings
/// agree. (Posts and parameters are a handful: the product is small.)
fn bindings(
    store: &TermStore,
    params: &[Symbol],
    post: &[TermId],
    atoms: &[TermId],
) -> Vec<Vec<TermId>> {
    // Each partial binding, and whether a post atom matched yet.
    let mut partial: Vec<(Vec<(Symbol, TermId)>, bool)> = vec![(Vec::new(), false)];
    for &pattern in post {
        if !store.has_holes(pattern) {
            continue;
        }
        let mut next = Vec::new();
        for (env, matched) in &partial {
            next.push((env.clone(), *matched));
            for &atom in atoms {
                let mut env = env.clone();
                if matches(store, pattern, atom, &mut env) {
                    next.push((env, true));
                }
            }
        }
        partial = next;
    }
    let mut out: Vec<Vec<TermId>> = Vec::new();
    for (env, matched) in partial {
        if !matched {
            continue;
        }
        let bound: Option<Vec<TermId>> = params
            .iter()
            .map(|p| env.iter().find(|(h, _)| h == p).map(|&(_, t)| t))
            .collect();
        if let Some(bound) = bound
            && !out.contains(&bound)
        {
            out.push(bound);
        }
    }
    out
}

impl Logic {
    /// Registers a parametrised task: `params` name the holes its `pre` and `post` may
    /// hold (`store.hole("p")`), and each must appear in the post, where matching can
    /// bind it. A template is never a step: [`Logic::ground`] makes its instances.
    pub fn add_template(
        &mut self,
        name: &str,
        params: &[&str],
        pre: &[TermId],
        post: &[TermId],
    ) -> Result<TaskId, TaskError> {
        let params: Vec<Symbol> = params.iter().map(|p| self.terms.symbol(p)).collect();
        let id = TaskId(self.tasks.len() as u32);
        let task = super::plan::Task::template(&self.terms, id, name, &params, pre, post)?;
        self.literals.add_inert(&task);
        for &var in task.touched() {
            if let Err(at) = self.template_posted.binary_search(&var) {
                self.template_posted.insert(at, var);
            }
        }
        self.post_consistent.push(std::sync::OnceLock::new());
        self.tasks.push(task);
        self.instances.task_added();
        Ok(id)
    }

    /// Makes the instances of the templates that the atoms `goal` needs (the module
    /// doc), and returns those it made; a logic without templates does nothing.
    pub fn ground(&mut self, goal: &[TermId]) -> Vec<TaskId> {
        let templates: Vec<TaskId> = (self.tasks.iter())
            .filter(|t| !t.params.is_empty())
            .map(|t| t.id)
            .collect();
        let mut made = Vec::new();
        if templates.is_empty() {
            return made;
        }
        let mut atoms: Vec<TermId> = goal.to_vec();
        if !self.instances.pres_matched {
            for task in self.tasks.iter().filter(|t| t.params.is_empty()) {
                atoms.extend_from_slice(&task.pre);
            }
            self.instances.pres_matched = true;
        }
        for _round in 0..GROUNDING_ROUNDS {
            let mut next = Vec::new();
            for &template in &templates {
                let task = &self.tasks[template.0 as usize];
                let (params, post) = (task.params.clone(), task.post.clone());
                for bound in bindings(&self.terms, &params, &post, &atoms) {
                    let key = (template, bound);
                    if self.instances.made.contains_key(&key) {
                        continue;
                    }
                    let env: Vec<(Symbol, TermId)> =
                        params.iter().copied().zip(key.1.iter().copied()).collect();
                    let Ok(id) = self.instantiate(template, env) else {
                        continue;
                    };
                    self.instances.made.insert(key, id);
                    made.push(id);
                    next.extend_from_slice(&self.tasks[id.0 as usize].pre);
                }
            }
            if next.is_empty() {
                break;
            }
            atoms = next;
        }
        made
    }

    /// Registers `template` with its holes bound by `env` as an ordinary task.
    fn instantiate(
        &mut self,
        template: TaskId,
        env: Vec<(Symbol, TermId)>,
    ) -> Result<TaskId, TaskError> {
        let task = &self.tasks[template.0 as usize];
        let (name, pre, post) = (task.name.clone(), task.pre.clone(), task.post.clone());
        let pre: Vec<TermId> = pre
            .iter()
            .map(|&a| substitute(&mut self.terms, a, &env))
            .collect();
        let post: Vec<TermId> = (post.iter())
            .map(|&a| substitute(&mut self.terms, a, &env))
            .collect();
        let id = self.add_task(&name, &pre, &post)?;
        self.tasks[id.0 as usize].instance = Some(Instance {
            template,
            bindings: env,
        });
        Ok(id)
    }

    /// Whether matching `atom` against a template's post binds every parameter: a
    /// goal atom that a parametrised task reaches (the runtime then plans it rather
    /// than assigning the controllable it names).
    pub fn template_posts(&self, atom: TermId) -> bool {
        (self.tasks.iter().filter(|t| !t.params.is_empty()))
            .any(|t| !bindings(&self.terms, &t.params, &t.post, &[atom]).is_empty())
    }

    /// The instances made of `template` so far, in the order they were made.
    pub fn instances_of(&self, template: TaskId) -> Vec<TaskId> {
        (self.tasks.iter())
            .filter(|t| t.instance.as_ref().is_some_and(|i| i.template == template))
            .map(|t| t.id)
            .collect()
    }

    /// A step as people read it: a task by name, an instance with its bindings
    /// (`goto(p = point { x: 1.0, y: 2.0, z: 0.0 })`, or the bound term when it is no
    /// value yet: `goto(p = arm::target)`), an assignment as `v := c`.
    pub fn describe_step(&self, step: &Step) -> String {
        match step {
            Step::Task(id) => match self.task(*id) {
                None => format!("task #{}", id.0),
                Some(task) => match &task.instance {
                    None => task.name.clone(),
                    Some(instance) => {
                        let bindings: Vec<String> = (instance.bindings.iter())
                            .map(|&(param, term)| {
                                format!("{} = {}", self.terms.name(param), self.terms.display(term))
                            })
                            .collect();
                        format!("{}({})", task.name, bindings.join(", "))
                    }
                },
            },
            Step::Assign { var, value } => format!("{} := {value}", self.terms.name(*var)),
        }
    }
}
