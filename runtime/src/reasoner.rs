//! The agent's questions to its logic: does it hold, does it clash, how to reach it.
//!
//! This is the narrow seam between the actor and logic reasoning (DESIGN.md §3.1,
//! steps 1–3). It answers on the runtime's terms ([`Expr`]) with a deliberately
//! simple theory: structural matching of conjuncts against task post-conditions,
//! `v == c` bindings that later steps override, and clashes between bindings of one
//! variable. The logic engine (`crate::logic`, issue 3) is the richer replacement;
//! keeping every call behind these three functions makes the swap local.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;

use crate::expr::{BinOp, Domain, Expr, Scope, UnOp, VarRef};
use crate::model::{AgentModel, VarKind};
use crate::value::Value;

/// One step of a plan.
#[derive(Clone, Debug)]
pub enum Step {
    /// Run task `usize` of the model through one of its recipes.
    Task(usize),
    /// Assign a controllable variable directly.
    Assign(VarRef, Value),
}

impl PartialEq for Step {
    fn eq(&self, other: &Step) -> bool {
        match (self, other) {
            (Step::Task(a), Step::Task(b)) => a == b,
            (Step::Assign(v, a), Step::Assign(w, b)) => v == w && a.same(b),
            _ => false,
        }
    }
}

impl Step {
    pub fn describe(&self, model: &AgentModel) -> String {
        match self {
            Step::Task(t) => model
                .tasks
                .get(*t)
                .map(|t| t.name.to_string())
                .unwrap_or_default(),
            Step::Assign(v, value) => format!("set {} {}", v.var, value),
        }
    }
}

/// Bounds of the backward search.
const MAX_DEPTH: usize = 6;
const MAX_NODES: usize = 10_000;

/// Whether `a` and `b` cannot hold together; `Some(reason)` when they clash.
pub fn conflict(a: &Expr, b: &Expr) -> Option<String> {
    for x in a.conjuncts() {
        for y in b.conjuncts() {
            if let Some(reason) = clash(x, y) {
                return Some(reason);
            }
        }
    }
    None
}

fn clash(x: &Expr, y: &Expr) -> Option<String> {
    if let (Some((v, c)), Some((w, d))) = (x.as_binding(), y.as_binding())
        && v == w
        && c.try_eq(d) == Ok(false)
    {
        return Some(format!("`{v}` cannot be both {c} and {d}"));
    }
    let negation = |p: &Expr, q: &Expr| match p {
        Expr::Unary(UnOp::Not, inner) => **inner == *q,
        Expr::Binary(BinOp::Ne, a, b) => {
            *q == Expr::Binary(BinOp::Eq, a.clone(), b.clone())
                || *q == Expr::Binary(BinOp::Eq, b.clone(), a.clone())
        }
        _ => false,
    };
    (negation(x, y) || negation(y, x)).then(|| format!("`{x}` contradicts `{y}`"))
}

/// Why no plan was found.
#[derive(Clone, Debug, PartialEq)]
pub struct NoPlan {
    pub reasons: Vec<String>,
}

impl fmt::Display for NoPlan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.reasons.join("; "))
    }
}

/// The current values, overridden by the bindings that earlier plan steps make true.
struct Overlay<'a> {
    base: &'a dyn Scope,
    bindings: BTreeMap<VarRef, Value>,
}

impl Scope for Overlay<'_> {
    fn value(&self, var: &VarRef) -> Option<&Value> {
        self.bindings.get(var).or_else(|| self.base.value(var))
    }
}

struct Search<'a> {
    model: &'a AgentModel,
    domain: &'a Domain,
    excluded: &'a BTreeSet<usize>,
    depth_bound: usize,
    /// Whether the last pass was cut by the depth bound (deeper may succeed).
    bounded: bool,
    nodes: usize,
    reasons: Vec<String>,
}

#[derive(Clone)]
struct Partial<'a> {
    steps: Vec<Step>,
    made: Vec<&'a Expr>,
    bindings: BTreeMap<VarRef, Value>,
}

/// Backward chaining from `goal` over the agent's tasks (DESIGN.md §3.1 step 3).
pub fn plan(
    model: &AgentModel,
    scope: &dyn Scope,
    domain: &Domain,
    goal: &Expr,
    excluded: &BTreeSet<usize>,
) -> Result<Vec<Step>, NoPlan> {
    let mut search = Search {
        model,
        domain,
        excluded,
        depth_bound: 0,
        bounded: false,
        nodes: 0,
        reasons: Vec::new(),
    };
    let atoms: Vec<&Expr> = goal.conjuncts();
    // Iterative deepening: the first bound that admits a plan gives a shallowest one.
    for bound in 1..=MAX_DEPTH {
        search.depth_bound = bound;
        search.reasons.clear();
        let mut partial = Partial {
            steps: Vec::new(),
            made: Vec::new(),
            bindings: BTreeMap::new(),
        };
        if search.achieve(&atoms, scope, &mut partial, 0) {
            return Ok(partial.steps);
        }
        if !search.bounded {
            break;
        }
        search.bounded = false;
    }
    let mut reasons = search.reasons;
    reasons.sort();
    reasons.dedup();
    Err(NoPlan { reasons })
}

impl<'a> Search<'a> {
    fn holds(&self, atom: &Expr, scope: &dyn Scope, partial: &Partial<'a>) -> bool {
        if partial.made.iter().any(|m| **m == *atom) {
            return true;
        }
        let overlay = Overlay {
            base: scope,
            bindings: partial.bindings.clone(),
        };
        atom.holds(&overlay, self.domain) == Ok(true)
    }

    fn achieve(
        &mut self,
        atoms: &[&'a Expr],
        scope: &dyn Scope,
        partial: &mut Partial<'a>,
        depth: usize,
    ) -> bool {
        for atom in atoms {
            if self.holds(atom, scope, partial) {
                continue;
            }
            if !self.achieve_one(atom, scope, partial, depth) {
                return false;
            }
        }
        // Later steps may have undone an earlier atom (a binding overridden).
        atoms.iter().all(|a| self.holds(a, scope, partial))
    }

    /// `v == e` with `v` an own controllable and `e` known now (a constant, or a live
    /// reference to another agent's variable): assign `v` directly.
    fn assignment(
        &self,
        atom: &Expr,
        scope: &dyn Scope,
        partial: &Partial<'a>,
    ) -> Option<(VarRef, Value)> {
        let Expr::Binary(BinOp::Eq, a, b) = atom else {
            return None;
        };
        // A task that makes the atom true says how it is done (LANGUAGE.md §5).
        if self
            .model
            .tasks
            .iter()
            .any(|t| t.post.iter().any(|p| p.term == *atom))
        {
            return None;
        }
        let own = |e: &Expr| match e {
            Expr::Var(v)
                if *v.agent == *self.model.name
                    && self.model.var_kind(&v.var) == Some(VarKind::Controllable) =>
            {
                Some(v.clone())
            }
            _ => None,
        };
        let (v, e) = match (own(a), own(b)) {
            (Some(v), _) => (v, &**b),
            (None, Some(v)) => (v, &**a),
            (None, None) => return None,
        };
        if e.reads().contains(&v) {
            return None;
        }
        let overlay = Overlay {
            base: scope,
            bindings: partial.bindings.clone(),
        };
        e.eval(&overlay, self.domain).ok().map(|value| (v, value))
    }

    fn achieve_one(
        &mut self,
        atom: &'a Expr,
        scope: &dyn Scope,
        partial: &mut Partial<'a>,
        depth: usize,
    ) -> bool {
        if depth >= self.depth_bound {
            self.bounded = true;
            return false;
        }
        if self.nodes >= MAX_NODES {
            self.reasons
                .push(format!("search budget of {MAX_NODES} nodes exhausted"));
            return false;
        }
        let model = self.model;
        for (t, task) in model.tasks.iter().enumerate() {
            if !task.post.iter().any(|p| p.term == *atom) {
                continue;
            }
            if self.excluded.contains(&t) {
                self.reasons
                    .push(format!("task {} already failed", task.name));
                continue;
            }
            self.nodes += 1;
            let saved = partial.clone();
            let pres: Vec<&'a Expr> = task.pre.iter().map(|c| &c.term).collect();
            if self.achieve(&pres, scope, partial, depth + 1) {
                partial.steps.push(Step::Task(t));
                for p in &task.post {
                    if let Some((v, c)) = p.term.as_binding() {
                        partial.bindings.insert(v.clone(), c.clone());
                    }
                    partial.made.retain(|m| conflict(m, &p.term).is_none());
                    partial.made.push(&p.term);
                }
                return true;
            }
            *partial = saved;
        }
        if let Some((v, c)) = self.assignment(atom, scope, partial) {
            partial.steps.push(Step::Assign(v.clone(), c.clone()));
            partial.bindings.insert(v, c);
            partial.made.retain(|m| conflict(m, atom).is_none());
            partial.made.push(atom);
            return true;
        }
        self.reasons
            .push(format!("no task of {} makes `{atom}` true", model.name));
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::build::*;
    use crate::model::TaskDecl;

    fn map_model() -> AgentModel {
        let empty = |b: bool| eq(var("3DMap", "isEmpty"), val(b));
        let near = lt(var("3DMap", "lastMerged"), val(1));
        AgentModel::new("3DMap")
            .controllable("isEmpty", true)
            .readable("lastMerged", 10)
            .task(TaskDecl::new("clear").pre(empty(false)).post(empty(true)))
            .task(
                TaskDecl::new("merge")
                    .pre(empty(false))
                    .post(empty(false))
                    .post(near.clone()),
            )
            .task(
                TaskDecl::new("panoramicView")
                    .pre(empty(true))
                    .post(empty(false))
                    .post(near),
            )
    }

    fn scope(empty: bool) -> BTreeMap<VarRef, Value> {
        let mut s = BTreeMap::new();
        s.insert(VarRef::new("3DMap", "isEmpty"), Value::Bool(empty));
        s.insert(VarRef::new("3DMap", "lastMerged"), Value::Int(10));
        s
    }

    #[test]
    fn plans_listing_1() {
        let m = map_model();
        let d = Domain::new();
        let near = lt(var("3DMap", "lastMerged"), val(1));
        let none = BTreeSet::new();
        assert_eq!(
            plan(&m, &scope(true), &d, &near, &none),
            Ok(vec![Step::Task(2)])
        );
        assert_eq!(
            plan(&m, &scope(false), &d, &near, &none),
            Ok(vec![Step::Task(1)])
        );
        let empty = eq(var("3DMap", "isEmpty"), val(true));
        assert_eq!(
            plan(&m, &scope(false), &d, &empty, &none),
            Ok(vec![Step::Task(0)])
        );
        assert_eq!(plan(&m, &scope(true), &d, &empty, &none), Ok(vec![]));
        // Without merge, a non-empty map is cleared first, then viewed.
        let no_merge = BTreeSet::from([1]);
        assert_eq!(
            plan(&m, &scope(false), &d, &near, &no_merge),
            Ok(vec![Step::Task(0), Step::Task(2)])
        );
    }

    #[test]
    fn assigns_controllables_and_explains_failures() {
        let m = AgentModel::new("a").controllable("x", 0).readable("y", 0);
        let d = Domain::new();
        let s = BTreeMap::new();
        let goal = eq(var("a", "x"), val(3));
        assert_eq!(
            plan(&m, &s, &d, &goal, &BTreeSet::new()),
            Ok(vec![Step::Assign(VarRef::new("a", "x"), Value::Int(3))])
        );
        let err =
            plan(&m, &s, &d, &eq(var("a", "y"), val(3)), &BTreeSet::new()).expect_err("readable");
        assert_eq!(
            err.reasons,
            vec!["no task of a makes `a::y == 3` true".to_string()]
        );
    }

    #[test]
    fn bindings_of_one_variable_clash() {
        let fwd = eq(
            var("stereo", "orientation"),
            val(Value::enumeration("o", "forward")),
        );
        let tgt = eq(
            var("stereo", "orientation"),
            val(Value::enumeration("o", "target")),
        );
        assert!(conflict(&fwd, &tgt).is_some());
        assert!(conflict(&fwd, &fwd).is_none());
        assert!(conflict(&not(fwd.clone()), &fwd).is_some());
    }
}
