//! The syntax tree of a `.roar` file, exactly as written.
//!
//! The tree is shaped for the checker: plain enums, `Box<Expr>` and `Vec`s, a byte
//! [`Span`] on every node and on every identifier ([`Ident`]). It records what the user
//! wrote, not what it means: `x`, `A::x` and `mode::flat` are all [`Path`]s, a recipe
//! call `r()` is a [`ExprKind::Call`] like a function call, and the names of types are
//! bare [`Ident`]s; resolving them is the checker's job.
//!
//! What the parser has already settled, so that later phases need not:
//!
//! - **Fields.** The fields of agents, tasks and recipes (`controllable`, `pre`, `Body`,
//!   `prefer`, ...) are checked by the parser: an unknown field (E0104), a field given
//!   twice (E0105) and a missing required field (E0106) are reported there, and the
//!   items below hold one slot per field. A missing optional field is empty (`pre` of a
//!   task or recipe is `{}`, which is true); a duplicated list field (`controllable`,
//!   `errors`, ...) is appended, any other duplicate keeps the first one. Each slot
//!   keeps the span of the field's name as written, for the checker's messages.
//! - **Declarations with several names** (`double x, y, z;`, `int a = 1, b;`) are
//!   flattened: one [`VarDecl`] or [`StructField`] per name, sharing the type.
//! - **Parentheses** leave no node: `(a + b)` is the `Binary` node, its span including
//!   the parentheses.
//! - **Recovery.** Where the parser had to skip input it leaves an `Error` node
//!   ([`ItemKind::Error`], [`StmtKind::Error`], [`ExprKind::Error`]) and a diagnostic has
//!   been reported; later phases skip `Error` nodes silently.
//! - **Depth.** No expression is deeper than [`MAX_EXPR_DEPTH`] (a leaf has depth 1), so
//!   later phases may recurse on expressions freely, even on a small stack. A deeper
//!   expression was reported (E0103) and replaced by an `Error` node. Statements and
//!   items do not nest, so this bounds the whole tree.

use crate::diagnostics::Span;
use crate::source::FileId;

/// The deepest expression the tree may hold (a literal or a path has depth 1).
///
/// 256 is far beyond any hand-written condition, and keeps a recursive walk of the
/// deepest expression well under 1 MiB of stack even in a debug build.
pub const MAX_EXPR_DEPTH: u32 = 256;

/// A name as written, with its span.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// One parsed `.roar` file.
#[derive(Clone, Debug, PartialEq)]
pub struct File {
    pub file: FileId,
    pub items: Vec<Item>,
    /// The whole file.
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    pub kind: ItemKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ItemKind {
    /// `import "relative/path.roar";`
    Import(Import),
    /// `3DMap = agent { controllable = {...} readable = {...} private = {...} errors = {...} }`
    Agent(Agent),
    /// `struct point { double x, y, z; };`
    Struct(Struct),
    /// `newtype dist double;`
    Newtype(Newtype),
    /// `enum mode { flat, rough };`
    Enum(Enum),
    /// `opaque image;`
    Opaque(Opaque),
    /// `dist distance(point A, point B);`: a pure function.
    Function(Function),
    /// `action path plan(point from, point to);`
    Action(Function),
    /// `rules { label: premises |- conclusions; ... }`
    Rules(Rules),
    /// `merge = task { pre = {...} post = {...} }`
    Task(Task),
    /// `3DPath_reach_goal = recipe { Pre = ... Post = ... body = ... }`
    Recipe(Recipe),
    /// Input the parser could not make sense of (already reported).
    Error,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Import {
    /// The path as written, escapes resolved.
    pub path: String,
    /// The string literal, quotes included.
    pub path_span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Agent {
    pub name: Ident,
    pub controllable: VarSection,
    pub readable: VarSection,
    pub private: VarSection,
    pub errors: ErrorSection,
}

/// The variables of one visibility of an agent (`controllable = { ... }`).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct VarSection {
    /// The field name as written (`controllable`), `None` when the field is absent.
    pub key: Option<Span>,
    pub vars: Vec<VarDecl>,
}

/// `type name [= init]`, one per declared name.
#[derive(Clone, Debug, PartialEq)]
pub struct VarDecl {
    pub ty: Ident,
    pub name: Ident,
    pub init: Option<Expr>,
    /// From the type to the end of this name's initialiser.
    pub span: Span,
}

/// `errors = { No_data, Incoherent }`
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ErrorSection {
    pub key: Option<Span>,
    pub errors: Vec<Ident>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Struct {
    pub name: Ident,
    pub fields: Vec<StructField>,
}

/// `double x` of `struct point { double x, y, z; }`, one per name.
#[derive(Clone, Debug, PartialEq)]
pub struct StructField {
    pub ty: Ident,
    pub name: Ident,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Newtype {
    pub name: Ident,
    pub base: Ident,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Enum {
    pub name: Ident,
    pub variants: Vec<Ident>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Opaque {
    pub name: Ident,
}

/// The signature of a pure function or an action: `ret name(type A, type B)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Function {
    pub ret: Ident,
    pub name: Ident,
    pub params: Vec<Param>,
}

/// `point A`; the name may be left out (`dist distance(point, point)`).
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub ty: Ident,
    pub name: Option<Ident>,
    pub span: Span,
}

/// `point p`: a parameter of a task, bound when a goal is matched against its post.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskParam {
    pub ty: Ident,
    pub name: Ident,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Rules {
    pub rules: Vec<Rule>,
}

/// `label: p1, p2 |- c1, c2;`. No conclusion means the premises are inconsistent;
/// no premise makes the conclusions axioms.
#[derive(Clone, Debug, PartialEq)]
pub struct Rule {
    pub label: Option<Ident>,
    pub premises: Vec<Expr>,
    pub conclusions: Vec<Expr>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    pub name: Ident,
    /// `task(point p) { ... }`: its parameters, in order; empty for `task { ... }`.
    pub params: Vec<TaskParam>,
    /// Optional: absent means `{}` (true).
    pub pre: CondBlock,
    /// Required (E0106 when absent, and then empty).
    pub post: CondBlock,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Recipe {
    pub name: Ident,
    /// `task = name`: the task this recipe implements, named explicitly.
    pub task: Option<Ident>,
    /// `Pre`: optional, absent means `{}` (true).
    pub pre: CondBlock,
    /// `Post`: required unless `task = name` is given.
    pub post: CondBlock,
    /// `prefer = 2`: optional, the default is 0.
    pub prefer: Option<Prefer>,
    /// `body`: required (E0106 when absent, and then empty).
    pub body: Block,
    /// `end`: optional; runs however the body ends.
    pub end: Option<Block>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Prefer {
    pub value: i64,
    /// The number as written.
    pub span: Span,
}

/// `{ {c1} {c2} ... }`: the conjunction of its conditions; `{}` is true.
#[derive(Clone, Debug, PartialEq)]
pub struct CondBlock {
    /// The field name as written (`pre`, `Post`), `None` when the field is absent.
    pub key: Option<Span>,
    pub conds: Vec<Expr>,
    /// The braces, or the item's name when the field is absent.
    pub span: Span,
}

/// `{ stmt stmt ... }`
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    /// The field name as written (`body`, `end`), `None` when the field is absent.
    pub key: Option<Span>,
    pub stmts: Vec<Stmt>,
    /// The braces, or the item's name when the field is absent.
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Stmt {
    pub kind: StmtKind,
    pub span: Span,
    /// `within b`: the bound in seconds, and the span of `within b`. The parser takes
    /// it after any statement; the checker says which statements can take one.
    pub within: Option<Within>,
}

/// `within b` after a statement.
#[derive(Clone, Debug, PartialEq)]
pub struct Within {
    pub bound: Expr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum StmtKind {
    /// An expression used as a statement: `make(p)`, `ensure(p)`, `wait(p)`,
    /// `assert(p)`, a call `f(a, b)` or a recipe call `r()`. The grammar accepts only
    /// those forms as statements.
    Expr(Expr),
    /// `abort x` or `abort(x)`.
    Abort(Expr),
    /// `let x e` or `let x = e`.
    Let { name: Ident, value: Expr },
    /// `set v e` (or `set v = e`). The target is a path so that `set B::v e` parses and
    /// the checker can say why it is wrong (E0500).
    Set { target: Path, value: Expr },
    /// `fail(E)` or `fail(A::E)`.
    Fail(Path),
    /// `if (c) { ... } else { ... }`; `else if` is an `If` alone in `otherwise`, and a
    /// missing `else` an empty one.
    If {
        cond: Expr,
        then: Vec<Stmt>,
        otherwise: Vec<Stmt>,
    },
    /// `while (c) { ... }`.
    While { cond: Expr, body: Vec<Stmt> },
    /// `retry (n) { ... }`.
    Retry { count: Expr, body: Vec<Stmt> },
    /// `parallel { s1 s2 ... }`: one branch per statement; `span` is the keyword.
    Parallel { keyword: Span, branches: Vec<Stmt> },
    /// Input the parser could not make sense of (already reported).
    Error,
}

/// `x`, `A::x`, `mode::flat`, `A::E`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Path {
    /// `A` of `A::x`.
    pub qualifier: Option<Ident>,
    pub name: Ident,
    pub span: Span,
}

/// An expression. Build one with [`Expr::new`], which keeps its depth.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
    depth: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    Bool(bool),
    Int(i64),
    Double(f64),
    /// Escapes resolved.
    Str(String),
    /// `none`, the value of `failure` when no failure happened.
    None,
    /// `failure`, the special variable of a recipe's `Pre`.
    Failure,
    Path(Path),
    /// `p.x`
    Field {
        base: Box<Expr>,
        field: Ident,
    },
    /// `f(a, b)`, `A::f(a)`, `r()`.
    Call {
        callee: Path,
        args: Vec<Expr>,
    },
    Unary {
        op: UnaryOp,
        op_span: Span,
        operand: Box<Expr>,
    },
    Binary {
        op: BinaryOp,
        op_span: Span,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    /// `point { x = 1.0, y = 2.0, z = 0.0 }`: a struct value, its fields as written
    /// (`names[i] = values[i]`, in the order written; the checker matches them to the
    /// struct's fields).
    StructLit {
        ty: Ident,
        names: Vec<Ident>,
        values: Vec<Expr>,
    },
    /// `make(p)`, `ensure(p)`, `wait(p)`, `assert(p)`: expressions, because
    /// `let ok = make(p)` and `let id = ensure(p)` are legal.
    Primitive {
        primitive: Primitive,
        keyword: Span,
        arg: Box<Expr>,
    },
    /// Input the parser could not make sense of, or an expression nested deeper than
    /// [`MAX_EXPR_DEPTH`] (already reported).
    Error,
}

/// The operators are the language's, defined once for the compiler, the runtime and
/// the logic engine (with their symbols, precedence and what they compute).
pub use roar_logic::ops::{BinOp as BinaryOp, UnOp as UnaryOp};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Primitive {
    Make,
    Ensure,
    Wait,
    Assert,
}

impl Expr {
    /// An expression node; its depth is one more than its deepest child's.
    pub fn new(kind: ExprKind, span: Span) -> Expr {
        let depth = 1 + kind.children().map(|c| c.depth).max().unwrap_or(0);
        Expr { kind, span, depth }
    }

    /// A node whose depth the caller has computed from its children (the parse state,
    /// which walks them anyway to bound the depth).
    pub(crate) fn with_depth(kind: ExprKind, span: Span, depth: u32) -> Expr {
        Expr { kind, span, depth }
    }

    /// An [`ExprKind::Error`] node.
    pub fn error(span: Span) -> Expr {
        Expr::new(ExprKind::Error, span)
    }

    /// A leaf has depth 1. Never more than [`MAX_EXPR_DEPTH`] in a parsed tree.
    pub fn depth(&self) -> u32 {
        self.depth
    }

    pub fn is_error(&self) -> bool {
        matches!(self.kind, ExprKind::Error)
    }

    /// The parser's stand-in for a too-deep expression: an error that claims the
    /// maximal depth, so that every expression built on it is too deep as well and
    /// collapses into it: the problem is reported once, and the tree stays bounded.
    pub(crate) fn too_deep(span: Span) -> Expr {
        Expr {
            kind: ExprKind::Error,
            span,
            depth: MAX_EXPR_DEPTH,
        }
    }

    pub(crate) fn is_too_deep(&self) -> bool {
        self.is_error() && self.depth == MAX_EXPR_DEPTH
    }
}

impl ExprKind {
    /// The direct sub-expressions, left to right.
    pub fn children(&self) -> impl Iterator<Item = &Expr> {
        let (one, two, many): (Option<&Expr>, Option<&Expr>, &[Expr]) = match self {
            ExprKind::Field { base, .. } => (Some(base), None, &[]),
            ExprKind::Unary { operand, .. } => (Some(operand), None, &[]),
            ExprKind::Primitive { arg, .. } => (Some(arg), None, &[]),
            ExprKind::Binary { lhs, rhs, .. } => (Some(lhs), Some(rhs), &[]),
            ExprKind::Call { args, .. } => (None, None, args),
            ExprKind::StructLit { values, .. } => (None, None, values),
            ExprKind::Bool(_)
            | ExprKind::Int(_)
            | ExprKind::Double(_)
            | ExprKind::Str(_)
            | ExprKind::None
            | ExprKind::Failure
            | ExprKind::Path(_)
            | ExprKind::Error => (None, None, &[]),
        };
        one.into_iter().chain(two).chain(many)
    }
}

impl Primitive {
    pub fn as_str(self) -> &'static str {
        match self {
            Primitive::Make => "make",
            Primitive::Ensure => "ensure",
            Primitive::Wait => "wait",
            Primitive::Assert => "assert",
        }
    }
}

impl Ident {
    pub fn new(name: impl Into<String>, span: Span) -> Ident {
        Ident {
            name: name.into(),
            span,
        }
    }

    pub fn as_str(&self) -> &str {
        &self.name
    }
}

impl Path {
    /// `A::x` as written.
    pub fn to_text(&self) -> String {
        match &self.qualifier {
            Some(q) => format!("{}::{}", q.name, self.name.name),
            None => self.name.name.clone(),
        }
    }
}

impl CondBlock {
    /// The block of an absent field: empty (true), located at `at`.
    pub fn absent(at: Span) -> CondBlock {
        CondBlock {
            key: None,
            conds: Vec::new(),
            span: at,
        }
    }
}

impl Block {
    /// The block of an absent field: empty, located at `at`.
    pub fn absent(at: Span) -> Block {
        Block {
            key: None,
            stmts: Vec::new(),
            span: at,
        }
    }
}
