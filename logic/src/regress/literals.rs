//! The literals of an agent's tasks, indexed as the tasks are registered: what
//! regression reads instead of the terms (the fragment is the parent module's doc).
//! Kept apart from the search because it is built once per task and read by every
//! query, while the search is per query.

use super::super::Logic;
use super::super::plan::{Task, TaskId};
use super::super::term::{BinOp, Symbol, Term, TermId, TermStore, UnOp, Value};
use super::LitId;

/// How a task reads in the fragment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum TaskKind {
    /// Pre and post are literals.
    Literal,
    /// A pre or a post atom is no literal.
    NonLiteral,
    /// Its pre asks two values of one variable, or its post gives two: it never applies.
    Never,
}

/// A task's literals: `pre` then `post` literals from `start` in the flat list (each
/// sorted, without duplicates), so that reading a task is one look-up.
#[derive(Clone, Copy, Debug)]
pub(super) struct TaskEntry {
    pub(super) kind: TaskKind,
    pub(super) start: u32,
    pub(super) pre: u32,
    pub(super) post: u32,
}

/// The literals of an agent's tasks, built as the tasks are added: what regression
/// reads instead of the terms.
#[derive(Clone, Debug, Default)]
pub(crate) struct LiteralIndex {
    /// Per literal: its variable and its constant (the first written of its class).
    pub(super) lits: Vec<(Symbol, Value)>,
    /// Per variable (by symbol index): its literals.
    pub(super) by_var: Vec<Vec<LitId>>,
    /// Per variable (by symbol index): which tasks post over it.
    pub(super) vars: Vec<VarPosts>,
    /// Per task, in id order.
    pub(super) tasks: Vec<TaskEntry>,
    /// The literals of the tasks in the fragment, task after task.
    pub(super) task_lits: Vec<LitId>,
    /// Per literal: the tasks (in the fragment) whose post contains it.
    pub(super) achievers: Vec<Vec<TaskId>>,
    /// Per literal: the tasks (in the fragment) whose pre contains it.
    pub(super) consumers: Vec<Vec<TaskId>>,
}

/// Which tasks' posts mention a variable.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct VarPosts {
    /// Some task's post mentions it (so it is not assigned directly).
    pub(super) any: bool,
    /// Some task outside the fragment posts over it.
    pub(super) nonliteral: bool,
}

static TRUE: Value = Value::Bool(true);
static FALSE: Value = Value::Bool(false);

/// The variable and constant of a literal atom (see the module doc), or `None`.
pub(super) fn literal_of(store: &TermStore, atom: TermId) -> Option<(Symbol, &Value)> {
    let (var, value) = match store.get(atom)? {
        Term::Var(var) => (*var, &TRUE),
        Term::Unary(UnOp::Not, inner) => match store.get(*inner)? {
            Term::Var(var) => (*var, &FALSE),
            _ => return None,
        },
        Term::Binary(BinOp::Eq, a, b) => match (store.get(*a)?, store.get(*b)?) {
            (Term::Var(var), Term::Const(value)) | (Term::Const(value), Term::Var(var)) => {
                (*var, value)
            }
            _ => return None,
        },
        _ => return None,
    };
    plain(value).then_some((var, value))
}

/// The tasks whose post would make a protected literal false, for
/// [`Logic::plan_protecting`] to exclude: those whose posts are literals and give a
/// protected literal's variable another value. `None` when protection is no exclusion
/// of tasks: a protected atom that is not a literal, or over a controllable that may
/// be assigned (an assignment is no task). A task with a post that is not a literal
/// is not excluded: if it is relevant, the query is not in the fragment, and the
/// forward search checks every state it reaches.
pub(crate) fn breaking_tasks(logic: &Logic, protected: &[TermId]) -> Option<Vec<TaskId>> {
    let store = logic.terms();
    let mut out = Vec::new();
    for &atom in protected {
        let (var, value) = literal_of(store, atom)?;
        let producers = logic.producers_of(var);
        if logic.assignable(var) {
            return None;
        }
        for &id in producers {
            let Some(task) = logic.task(id) else {
                continue;
            };
            let post: Option<Vec<(Symbol, &Value)>> =
                task.post.iter().map(|&p| literal_of(store, p)).collect();
            let Some(post) = post else {
                continue;
            };
            let keeps = post.iter().all(|(v, c)| *v != var || same_value(c, value));
            if !keeps {
                out.push(id);
            }
        }
    }
    Some(out)
}

/// Whether `==` is an equivalence on values like this one (see the module doc).
fn plain(value: &Value) -> bool {
    match value {
        Value::Double(d) => !d.is_nan(),
        Value::Int(i) => i.unsigned_abs() <= 1 << 53,
        Value::Struct { fields, .. } => fields.iter().all(|(_, v)| plain(v)),
        Value::Opaque(_) => false,
        Value::Bool(_) | Value::Str(_) | Value::Enum { .. } => true,
    }
}

pub(super) fn same_value(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Bool(a), Value::Bool(b)) => a == b,
        _ => a.equals(b) == Some(true),
    }
}

impl LiteralIndex {
    pub(super) fn find(&self, var: Symbol, value: &Value) -> Option<LitId> {
        let lits = self.by_var.get(var.index() as usize)?;
        lits.iter()
            .copied()
            .find(|&lit| same_value(&self.lits[lit as usize].1, value))
    }

    fn intern(&mut self, var: Symbol, value: &Value) -> LitId {
        if let Some(lit) = self.find(var, value) {
            return lit;
        }
        let lit = self.lits.len() as LitId;
        self.lits.push((var, value.clone()));
        self.achievers.push(Vec::new());
        self.consumers.push(Vec::new());
        let slot = var.index() as usize;
        if self.by_var.len() <= slot {
            self.by_var.resize_with(slot + 1, Vec::new);
        }
        self.by_var[slot].push(lit);
        lit
    }

    /// Indexes a template just registered: it is no step, but its post says how the
    /// variables it mentions change (they are not assigned directly).
    pub(crate) fn add_inert(&mut self, task: &Task) {
        debug_assert_eq!(task.id.0 as usize, self.tasks.len());
        for &var in task.touched() {
            let slot = var.index() as usize;
            if self.vars.len() <= slot {
                self.vars.resize(slot + 1, VarPosts::default());
            }
            self.vars[slot].any = true;
        }
        self.tasks.push(TaskEntry {
            kind: TaskKind::Never,
            start: 0,
            pre: 0,
            post: 0,
        });
    }

    /// Indexes the task just registered (ids come in order).
    pub(crate) fn add_task(&mut self, store: &TermStore, task: &Task) {
        debug_assert_eq!(task.id.0 as usize, self.tasks.len());
        let literals = |atoms: &[TermId]| -> Option<Vec<(Symbol, &Value)>> {
            atoms.iter().map(|&atom| literal_of(store, atom)).collect()
        };
        let (pre, post) = (literals(&task.pre), literals(&task.post));
        let nonliteral = pre.is_none() || post.is_none();
        for &var in task.touched() {
            let slot = var.index() as usize;
            if self.vars.len() <= slot {
                self.vars.resize(slot + 1, VarPosts::default());
            }
            self.vars[slot].any = true;
            self.vars[slot].nonliteral |= nonliteral;
        }
        let entry = |kind| TaskEntry {
            kind,
            start: 0,
            pre: 0,
            post: 0,
        };
        let (Some(pre), Some(post)) = (pre, post) else {
            self.tasks.push(entry(TaskKind::NonLiteral));
            return;
        };
        let mut intern_all = |pairs: Vec<(Symbol, &Value)>| -> Option<Vec<LitId>> {
            let mut ids: Vec<LitId> = pairs
                .into_iter()
                .map(|(var, value)| self.intern(var, value))
                .collect();
            ids.sort_unstable();
            ids.dedup();
            // Two literals of one variable: never all true at once.
            let consistent = ids.iter().enumerate().all(|(i, &a)| {
                ids[i + 1..]
                    .iter()
                    .all(|&b| self.lits[a as usize].0 != self.lits[b as usize].0)
            });
            consistent.then_some(ids)
        };
        let (pre, post) = (intern_all(pre), intern_all(post));
        let (Some(pre), Some(post)) = (pre, post) else {
            self.tasks.push(entry(TaskKind::Never));
            return;
        };
        for &lit in &pre {
            self.consumers[lit as usize].push(task.id);
        }
        for &lit in &post {
            self.achievers[lit as usize].push(task.id);
        }
        self.tasks.push(TaskEntry {
            kind: TaskKind::Literal,
            start: self.task_lits.len() as u32,
            pre: pre.len() as u32,
            post: post.len() as u32,
        });
        self.task_lits.extend(pre);
        self.task_lits.extend(post);
    }

    /// The pre and post literals of a task in the fragment.
    pub(super) fn literal_task(&self, id: u32) -> Option<(&[LitId], &[LitId])> {
        let entry = self.tasks[id as usize];
        if entry.kind != TaskKind::Literal {
            return None;
        }
        let (start, pre) = (entry.start as usize, entry.pre as usize);
        let lits = &self.task_lits[start..start + pre + entry.post as usize];
        Some(lits.split_at(pre))
    }

    pub(super) fn posts(&self, var: Symbol) -> VarPosts {
        self.vars
            .get(var.index() as usize)
            .copied()
            .unwrap_or_default()
    }
}
