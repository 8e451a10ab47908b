//! The typed model of a spec set: what the checker produces and the code generator reads.
//!
//! The model is the contract between the front end and the back end, so it is shaped for
//! the reader, not for the checker: every name is resolved to an index, every expression
//! carries its type, and everything is kept in declaration order so that whatever is
//! generated from it is deterministic.
//!
//! # Invariants
//!
//! A [`Model`] exists only for a spec set that checked without error, and then:
//!
//! - No unresolved name survives: a reference is an index (`AgentId`, `VarId`, ...) into
//!   a vector of the model, always in bounds. Ids are positions in declaration order
//!   (files in the order given to the checker, then source order).
//! - Types are [`Type`] values: builtins, or [`Type::Named`] into [`Model::types`].
//!   Newtypes are over `bool`, `int`, `double`, `string` or another newtype (never a
//!   struct, an enum, an opaque type, `identifier` or `failure`), and no struct or
//!   newtype contains itself.
//! - Every [`Expr`] is well typed: its `ty` is the type of its value, operands of
//!   arithmetic have the node's type, a comparison is `bool`, a call's arguments have
//!   the parameters' types (an int literal where a `double` is expected is kept as an
//!   [`ExprKind::Int`] with `ty == Double`; a numeric literal where a numeric newtype is
//!   expected has the newtype as `ty`).
//! - Conditions (task `pre`/`post`, recipe `pre`/`post`, constraint and wait arguments,
//!   rule premises and conclusions) are `bool` and pure: no action call, no constraint
//!   primitive. [`ExprKind::Failure`] appears only in a recipe's `pre`, and only as the
//!   left operand of `==`/`!=` whose right operand is [`ExprKind::NoFailure`] or
//!   [`ExprKind::Error`] (`A::E != failure` is stored as `failure != A::E`).
//! - [`ExprKind::ActionCall`] appears only in recipe bodies and `end` blocks, as a
//!   statement or a `let` value, and names an action of the recipe's own agent.
//!   [`ExprKind::Constraint`] appears only as a whole statement or a whole `let` value.
//! - `LocalId` indexes [`Recipe::locals`] inside a recipe and [`Rule::vars`] inside a
//!   rule.
//! - [`Recipe::tasks`] is never empty; [`Recipe::constrains`] is sorted and has no
//!   duplicate and never holds the recipe's own agent.

use crate::diagnostics::Span;

macro_rules! index_types {
    ($($(#[$doc:meta])* $name:ident;)*) => {$(
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(pub u32);

        impl $name {
            /// The position in the vector this id indexes.
            pub fn index(self) -> usize {
                self.0 as usize
            }

            /// The id of position `index` (ids are `u32`: a spec set has fewer items).
            pub fn from_index(index: usize) -> Self {
                $name(index as u32)
            }
        }
    )*};
}

index_types! {
    /// An agent: index into [`Model::agents`].
    AgentId;
    /// A variable of an agent: index into [`Agent::vars`].
    VarId;
    /// A user type: index into [`Model::types`].
    TypeId;
    /// A pure function: index into [`Model::functions`].
    FunctionId;
    /// An action of an agent: index into [`Agent::actions`].
    ActionId;
    /// A task of an agent: index into [`Agent::tasks`].
    TaskId;
    /// A recipe of an agent: index into [`Agent::recipes`].
    RecipeId;
    /// An error of an agent: index into [`Agent::errors`].
    ErrorId;
    /// A local of a recipe ([`Recipe::locals`]) or a logic variable of a rule ([`Rule::vars`]).
    LocalId;
    /// A value of an enum: index into its [`TypeKind::Enum`] values.
    EnumValueId;
    /// A field of a struct: index into its [`TypeKind::Struct`] fields.
    FieldId;
}

/// The type of a value. Small and copyable: user types are ids.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Type {
    Bool,
    Int,
    Double,
    String,
    /// The handle that `ensure` and `assert` return, and that `abort` takes.
    Identifier,
    /// The type of `failure`, `none` and of errors `A::E`.
    Failure,
    Named(TypeId),
}

/// A whole checked spec set.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub types: Vec<TypeDef>,
    pub functions: Vec<Function>,
    pub rules: Vec<Rule>,
    pub agents: Vec<Agent>,
}

impl Model {
    pub fn ty(&self, id: TypeId) -> &TypeDef {
        &self.types[id.index()]
    }

    pub fn agent(&self, id: AgentId) -> &Agent {
        &self.agents[id.index()]
    }

    pub fn function(&self, id: FunctionId) -> &Function {
        &self.functions[id.index()]
    }

    /// The agent called `name`, if any.
    pub fn agent_named(&self, name: &str) -> Option<AgentId> {
        self.agents
            .iter()
            .position(|a| a.name == name)
            .map(AgentId::from_index)
    }

    /// How a type is written in the source (`dist`, `double`).
    pub fn type_name(&self, ty: Type) -> &str {
        match ty {
            Type::Bool => "bool",
            Type::Int => "int",
            Type::Double => "double",
            Type::String => "string",
            Type::Identifier => "identifier",
            Type::Failure => "failure",
            Type::Named(id) => &self.types[id.index()].name,
        }
    }
}

/// A user type of the logic domain.
#[derive(Clone, Debug, PartialEq)]
pub struct TypeDef {
    pub name: String,
    pub span: Span,
    pub kind: TypeKind,
}

#[derive(Clone, Debug, PartialEq)]
pub enum TypeKind {
    Struct {
        fields: Vec<Field>,
    },
    /// A distinct nominal type over `base` (see the module invariants for which bases).
    Newtype {
        base: Type,
    },
    Enum {
        values: Vec<EnumValue>,
    },
    /// Defined in Rust by the user; never compared.
    Opaque,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub name: String,
    pub ty: Type,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct EnumValue {
    pub name: String,
    pub span: Span,
}

/// A parameter of a function or an action.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub name: String,
    pub ty: Type,
    pub span: Span,
}

/// A pure function of the logic domain, implemented in Rust by the user.
#[derive(Clone, Debug, PartialEq)]
pub struct Function {
    pub name: String,
    pub span: Span,
    pub params: Vec<Param>,
    pub ret: Type,
}

/// A rule of the logic domain: `label: premises |- conclusions`.
#[derive(Clone, Debug, PartialEq)]
pub struct Rule {
    pub label: Option<String>,
    pub span: Span,
    /// The agent of the file the rule is written in: its bare variable names resolve
    /// to that agent's variables.
    pub agent: Option<AgentId>,
    /// The rule's logic variables, in order of first appearance, with inferred types.
    pub vars: Vec<LogicVar>,
    pub premises: Vec<Expr>,
    /// Empty: the premises cannot all hold at once.
    pub conclusions: Vec<Expr>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LogicVar {
    pub name: String,
    pub ty: Type,
    /// Its first appearance.
    pub span: Span,
}

/// One resource agent.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Agent {
    pub name: String,
    pub span: Span,
    pub vars: Vec<Variable>,
    pub errors: Vec<ErrorDef>,
    pub actions: Vec<Action>,
    pub tasks: Vec<Task>,
    pub recipes: Vec<Recipe>,
}

impl Agent {
    pub fn var(&self, id: VarId) -> &Variable {
        &self.vars[id.index()]
    }

    pub fn task(&self, id: TaskId) -> &Task {
        &self.tasks[id.index()]
    }

    pub fn recipe(&self, id: RecipeId) -> &Recipe {
        &self.recipes[id.index()]
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum VarKind {
    Controllable,
    Readable,
    Private,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    pub name: String,
    pub span: Span,
    pub kind: VarKind,
    pub ty: Type,
    /// A constant expression (literals, enum values, operators and pure function calls
    /// over them), or `None` for the type's default.
    pub init: Option<Expr>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ErrorDef {
    pub name: String,
    pub span: Span,
}

/// An action of the agent's functional layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Action {
    pub name: String,
    pub span: Span,
    pub params: Vec<Param>,
    pub ret: Type,
}

/// A transition of the agent's logical state. Conditions are conjunctions.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    pub name: String,
    pub span: Span,
    /// `task(point p)`: its parameters, in order. In `pre` and `post` a parameter is
    /// [`ExprKind::Local`] with its index here; the logic layer binds it by matching
    /// a goal against the post (LANGUAGE.md §7.6).
    pub params: Vec<Local>,
    pub pre: Vec<Expr>,
    pub post: Vec<Expr>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Recipe {
    pub name: String,
    pub span: Span,
    /// The tasks it implements, in declaration order; never empty.
    pub tasks: Vec<TaskId>,
    /// Whether `tasks` comes from `task = name` rather than from matching posts.
    pub explicit_task: bool,
    pub pre: Vec<Expr>,
    pub post: Vec<Expr>,
    /// Default 0; the higher wins a tie.
    pub prefer: i64,
    pub body: Vec<Stmt>,
    pub end: Vec<Stmt>,
    /// Every local of `body` and `end`: first the parameters of the task it names
    /// with `task = name` (`params` of them, bound when the recipe starts, read-only),
    /// then the `let`s in order.
    pub locals: Vec<Local>,
    /// How many of `locals` are its task's parameters.
    pub params: usize,
    /// The other agents whose variables its constraints name (directly or through the
    /// recipes it calls), sorted by id.
    pub constrains: Vec<AgentId>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Local {
    pub name: String,
    pub ty: Type,
    pub span: Span,
}

/// A statement of a recipe body or `end` block.
#[derive(Clone, Debug, PartialEq)]
pub struct Stmt {
    pub kind: StmtKind,
    pub span: Span,
    /// `within b`: a `double` in seconds; only on a statement that waits (a `make`, an
    /// `ensure`, a `wait`, an action call or a recipe call, bare or as a `let` value).
    pub within: Option<Expr>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum StmtKind {
    /// `make (p)`, `ensure (p)`, `assert (p)` as a statement.
    Constraint(Constraint),
    /// `wait (p)`: `p` is a condition.
    Wait(Expr),
    /// `abort x`: `x` is an `identifier`.
    Abort(Expr),
    /// `let x e`: `value` may be a constraint or an action call.
    Let { local: LocalId, value: Expr },
    /// `set v e` on a variable of the recipe's own agent.
    Set { var: VarId, value: Expr },
    /// A call of a pure function or of an action of the agent, as a statement.
    Call(Expr),
    /// `r()`: run a recipe of the same agent inline.
    RecipeCall(RecipeId),
    /// `fail(E)`: end the recipe with the agent's error `E`.
    Fail(ErrorId),
    /// `if (c) { then } else { otherwise }`: `c` read on the values at that point.
    If {
        cond: Expr,
        then: Vec<Stmt>,
        otherwise: Vec<Stmt>,
    },
    /// `while (c) { body }`: `c` read before each iteration.
    While { cond: Expr, body: Vec<Stmt> },
    /// `retry (n) { body }`: `n` an `int`, read once.
    Retry { count: Expr, body: Vec<Stmt> },
    /// `parallel { s1 s2 ... }`: each statement a branch, never empty.
    Parallel(Vec<Stmt>),
}

impl Stmt {
    /// The blocks nested in this statement, in order.
    pub fn blocks(&self) -> Vec<&[Stmt]> {
        match &self.kind {
            StmtKind::If {
                then, otherwise, ..
            } => vec![then, otherwise],
            StmtKind::While { body, .. }
            | StmtKind::Retry { body, .. }
            | StmtKind::Parallel(body) => vec![body],
            _ => Vec::new(),
        }
    }

    /// The expressions this statement reads itself (its nested blocks aside), its
    /// `within` bound included.
    pub fn exprs(&self) -> Vec<&Expr> {
        let mut out: Vec<&Expr> = self.within.iter().collect();
        match &self.kind {
            StmtKind::Constraint(c) => out.push(&c.cond),
            StmtKind::Wait(e) | StmtKind::Abort(e) | StmtKind::Call(e) => out.push(e),
            StmtKind::Let { value, .. } | StmtKind::Set { value, .. } => out.push(value),
            StmtKind::If { cond, .. }
            | StmtKind::While { cond, .. }
            | StmtKind::Retry { count: cond, .. } => out.push(cond),
            StmtKind::RecipeCall(_) | StmtKind::Fail(_) | StmtKind::Parallel(_) => {}
        }
        out
    }
}

/// Calls `f` on every statement of `block` and of the blocks nested in it, outer first.
pub fn each_stmt<'a>(block: &'a [Stmt], f: &mut impl FnMut(&'a Stmt)) {
    for stmt in block {
        f(stmt);
        for inner in stmt.blocks() {
            each_stmt(inner, f);
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ConstraintKind {
    /// Evaluates to `bool`.
    Make,
    /// Evaluates to an `identifier`.
    Ensure,
    /// Evaluates to an `identifier`.
    Assert,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    pub kind: ConstraintKind,
    /// The first agent other than the recipe's own named in `cond`, left to right;
    /// `None`: a sub-goal of the agent itself.
    pub target: Option<AgentId>,
    pub cond: Expr,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub ty: Type,
    pub span: Span,
}

/// The operators are the syntax's: one set of operators, one place.
pub use crate::syntax::ast::{BinaryOp, UnaryOp};

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    Bool(bool),
    Int(i64),
    Double(f64),
    Str(String),
    Var {
        agent: AgentId,
        var: VarId,
    },
    Local(LocalId),
    EnumValue {
        ty: TypeId,
        value: EnumValueId,
    },
    /// `base.field` on a struct.
    Field {
        base: Box<Expr>,
        field: FieldId,
    },
    Unary {
        op: UnaryOp,
        operand: Box<Expr>,
    },
    Binary {
        op: BinaryOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    Call {
        function: FunctionId,
        args: Vec<Expr>,
    },
    /// `point { x = 1.0, ... }`: one value per field, in the struct's declaration order.
    StructLit {
        ty: TypeId,
        fields: Vec<Expr>,
    },
    ActionCall {
        agent: AgentId,
        action: ActionId,
        args: Vec<Expr>,
    },
    /// The special variable of a recipe's `Pre`: the task's error context.
    Failure,
    /// `none`: no failure.
    NoFailure,
    /// `A::E`.
    Error {
        agent: AgentId,
        error: ErrorId,
    },
    /// `roar::timeout`: a failure kind of the runtime, of type `failure`.
    RuntimeFailure(RuntimeFailure),
    Constraint(Box<Constraint>),
}

impl Expr {
    /// Calls `f` on this expression and every expression inside it, parents first and
    /// left to right: the one walk that analyses which only look for a kind of node
    /// (variables, locals, functions) are written over.
    pub fn walk<'e>(&'e self, f: &mut impl FnMut(&'e Expr)) {
        f(self);
        match &self.kind {
            ExprKind::Field { base, .. } => base.walk(f),
            ExprKind::Unary { operand, .. } => operand.walk(f),
            ExprKind::Binary { lhs, rhs, .. } => {
                lhs.walk(f);
                rhs.walk(f);
            }
            ExprKind::Call { args, .. }
            | ExprKind::ActionCall { args, .. }
            | ExprKind::StructLit { fields: args, .. } => args.iter().for_each(|a| a.walk(f)),
            ExprKind::Constraint(c) => c.cond.walk(f),
            ExprKind::Bool(_)
            | ExprKind::Int(_)
            | ExprKind::Double(_)
            | ExprKind::Str(_)
            | ExprKind::Local(_)
            | ExprKind::Var { .. }
            | ExprKind::EnumValue { .. }
            | ExprKind::Failure
            | ExprKind::NoFailure
            | ExprKind::Error { .. }
            | ExprKind::RuntimeFailure(_) => {}
        }
    }

    /// Equality of meaning, spans aside: the test by which a task's post "appears among"
    /// a recipe's `Post`. Doubles compare by bits, so `0.5` equals `0.5` and nothing else.
    pub fn same_as(&self, other: &Expr) -> bool {
        use ExprKind as K;
        if self.ty != other.ty {
            return false;
        }
        match (&self.kind, &other.kind) {
            (K::Double(a), K::Double(b)) => a.to_bits() == b.to_bits(),
            (K::Field { base: a, field: f }, K::Field { base: b, field: g }) => {
                f == g && a.same_as(b)
            }
            (K::Unary { op: o, operand: a }, K::Unary { op: p, operand: b }) => {
                o == p && a.same_as(b)
            }
            (
                K::Binary {
                    op: o,
                    lhs: a,
                    rhs: b,
                },
                K::Binary {
                    op: p,
                    lhs: c,
                    rhs: d,
                },
            ) => o == p && a.same_as(c) && b.same_as(d),
            (
                K::Call {
                    function: f,
                    args: a,
                },
                K::Call {
                    function: g,
                    args: b,
                },
            ) => f == g && all_same(a, b),
            (K::StructLit { ty: s, fields: a }, K::StructLit { ty: t, fields: b }) => {
                s == t && all_same(a, b)
            }
            (
                K::ActionCall {
                    agent: x,
                    action: f,
                    args: a,
                },
                K::ActionCall {
                    agent: y,
                    action: g,
                    args: b,
                },
            ) => x == y && f == g && all_same(a, b),
            (K::Constraint(a), K::Constraint(b)) => {
                a.kind == b.kind && a.target == b.target && a.cond.same_as(&b.cond)
            }
            (a, b) => a == b,
        }
    }

    /// A hash of [`Expr::same_as`]'s notion of equality: equal expressions have equal
    /// fingerprints. Lets task matching find candidates by lookup instead of by scan.
    pub fn fingerprint(&self) -> u64 {
        use std::hash::Hasher;
        let mut hasher = rustc_hash::FxHasher::default();
        self.hash_meaning(&mut hasher);
        hasher.finish()
    }

    fn hash_meaning<H: std::hash::Hasher>(&self, h: &mut H) {
        use ExprKind as K;
        use std::hash::Hash;
        self.ty.hash(h);
        std::mem::discriminant(&self.kind).hash(h);
        match &self.kind {
            K::Bool(b) => b.hash(h),
            K::Int(i) => i.hash(h),
            K::Double(d) => d.to_bits().hash(h),
            K::Str(s) => s.hash(h),
            K::Var { agent, var } => (agent, var).hash(h),
            K::Local(l) => l.hash(h),
            K::EnumValue { ty, value } => (ty, value).hash(h),
            K::Field { base, field } => {
                field.hash(h);
                base.hash_meaning(h);
            }
            K::Unary { op, operand } => {
                op.hash(h);
                operand.hash_meaning(h);
            }
            K::Binary { op, lhs, rhs } => {
                op.hash(h);
                lhs.hash_meaning(h);
                rhs.hash_meaning(h);
            }
            K::Call { function, args } => {
                function.hash(h);
                args.iter().for_each(|a| a.hash_meaning(h));
            }
            K::StructLit { ty, fields } => {
                ty.hash(h);
                fields.iter().for_each(|a| a.hash_meaning(h));
            }
            K::ActionCall {
                agent,
                action,
                args,
            } => {
                (agent, action).hash(h);
                args.iter().for_each(|a| a.hash_meaning(h));
            }
            K::Failure | K::NoFailure => {}
            K::RuntimeFailure(kind) => kind.hash(h),
            K::Error { agent, error } => (agent, error).hash(h),
            K::Constraint(c) => {
                c.kind.hash(h);
                c.target.hash(h);
                c.cond.hash_meaning(h);
            }
        }
    }
}

/// The failure kinds of the runtime that a recipe's `Pre` may test, under the reserved
/// agent name `roar` (`failure == roar::timeout`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RuntimeFailure {
    /// A statement's `within` bound expired.
    Timeout,
    /// A constraint was refused for a conflict no negotiation could lift.
    Conflict,
    /// An agent a constraint depends on is down.
    AgentDown,
    /// No plan, or no recipe left for a task.
    NoPlan,
    /// A recipe ended without its task's post-conditions.
    PostNotReached,
    /// The recipe's code panicked.
    Panic,
}

impl RuntimeFailure {
    pub const ALL: [RuntimeFailure; 6] = [
        RuntimeFailure::Timeout,
        RuntimeFailure::Conflict,
        RuntimeFailure::AgentDown,
        RuntimeFailure::NoPlan,
        RuntimeFailure::PostNotReached,
        RuntimeFailure::Panic,
    ];

    /// The name after `roar::`.
    pub fn name(self) -> &'static str {
        match self {
            RuntimeFailure::Timeout => "timeout",
            RuntimeFailure::Conflict => "conflict",
            RuntimeFailure::AgentDown => "agent_down",
            RuntimeFailure::NoPlan => "no_plan",
            RuntimeFailure::PostNotReached => "post_not_reached",
            RuntimeFailure::Panic => "panic",
        }
    }

    pub fn named(name: &str) -> Option<RuntimeFailure> {
        RuntimeFailure::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// The reserved agent name of the runtime's failure kinds.
pub const RUNTIME_AGENT: &str = "roar";

fn all_same(a: &[Expr], b: &[Expr]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.same_as(y))
}
