//! What the grammar's actions call: tree building with its checks, and the turning of
//! lalrpop's errors into diagnostics.
//!
//! The actions in `grammar.lalrpop` stay one-liners that call into a [`Builder`], so that
//! the logic is ordinary, testable Rust. The builder
//! - bounds expression depth as the tree is built bottom-up (see [`Builder::expr`]): a
//!   node that would exceed [`MAX_EXPR_DEPTH`] becomes an `Error` that absorbs every
//!   enclosing expression, so a too-deep input is one E0103 and no deep tree ever
//!   exists (nothing to overflow the stack when it is dropped or walked);
//! - reports chained comparisons (E0102) as they are reduced;
//! - collects the fields of agents, tasks and recipes as written and assembles them in
//!   [`Builder::finish`], which reports unknown (E0104), duplicate (E0105) and missing
//!   (E0106) fields, and re-attaches fields that a stray `}` cut off from their recipe;
//! - keeps the error recoveries of lalrpop and names them in [`Builder::finish`], once
//!   the token positions are known, dropping the cascades of one mistake.

// The grammar hands over lists of boxed values (boxed to keep its stack small; see
// the grammar's header), unboxed here once into the tree.
#![allow(clippy::vec_box)]

use lalrpop_util::{ErrorRecovery, ParseError};

use super::ast::*;
use super::lexer::{Token, unescape};
use crate::diagnostics::{Code, Diagnostic, Span, closest};
use crate::source::FileId;

pub(crate) type Recovery<'s> = ErrorRecovery<usize, Token<'s>, ()>;

/// Where an error was recovered, for the wording of its message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Context {
    Item,
    Field,
    Declaration,
    Condition,
    Statement,
    Rule,
}

/// One entry of a file as parsed, before fields are assembled into items.
pub enum Top {
    Item(Box<Item>),
    /// `name = agent|task|recipe { fields }`.
    Fielded(Box<Fielded>),
    /// A field at item level (`body = {...}` after a stray `}`).
    Orphan(Box<RawField>),
    /// A lone `;`.
    Nothing,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldedKind {
    Agent,
    Task,
    Recipe,
}

/// `agent { ... }`, `task { ... }` or `recipe { ... }` with its fields as written.
pub struct FieldsOf {
    kind: FieldedKind,
    list: FieldList,
}

pub struct FieldList {
    fields: Vec<Box<RawField>>,
    close: Span,
}

pub struct Fielded {
    kind: FieldedKind,
    name: Ident,
    fields: Vec<Box<RawField>>,
    /// The `}` that closes the item.
    close: Span,
    span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum FieldKey {
    Pre,
    Post,
    Body,
    End,
    Prefer,
    Task,
    Controllable,
    Readable,
    Private,
    Errors,
    Unknown(Ident),
    /// A field the parser could not read (already reported).
    Error,
}

pub enum FieldValue {
    Cond(CondBlock),
    Block(Block),
    Decls(Decls),
    Int(i64),
    Name(Ident),
    None,
}

/// The content of `controllable = {...}` or `errors = {...}`: declarations or names.
pub enum Decls {
    Vars(Vec<VarDecl>, Span),
    Names(Vec<Ident>),
}

pub struct RawField {
    key: FieldKey,
    /// The key as written.
    key_span: Span,
    value: FieldValue,
    span: Span,
}

/// A field's value at item level, or an item named like a field.
pub enum OrItem<V> {
    Item(Box<FieldsOf>),
    Value(V),
}

impl<V> OrItem<V> {
    pub fn map(self, f: impl FnOnce(V) -> FieldValue) -> OrItem<FieldValue> {
        match self {
            OrItem::Item(item) => OrItem::Item(item),
            OrItem::Value(v) => OrItem::Value(f(v)),
        }
    }
}

impl FieldsOf {
    pub fn new(kind: FieldedKind, list: FieldList) -> Box<FieldsOf> {
        Box::new(FieldsOf { kind, list })
    }
}

impl FieldList {
    pub fn new(fields: Vec<Box<RawField>>, close: Span) -> FieldList {
        FieldList { fields, close }
    }
}

/// An operand of a comparison level, and whether it is itself a comparison at that
/// level (then another comparison operator would chain).
pub struct Chain {
    expr: Box<Expr>,
    state: ChainState,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum ChainState {
    Operand,
    Compared,
    /// Already reported as a chain.
    Chained,
}

impl Chain {
    pub fn operand(expr: Box<Expr>) -> Chain {
        Chain {
            expr,
            state: ChainState::Operand,
        }
    }

    pub fn into_expr(self) -> Box<Expr> {
        self.expr
    }
}

pub struct Builder<'s> {
    file: FileId,
    text: &'s str,
    diagnostics: Vec<Diagnostic>,
    recoveries: Vec<(Recovery<'s>, Context)>,
}

impl<'s> Builder<'s> {
    pub fn new(file: FileId, text: &'s str) -> Builder<'s> {
        Builder {
            file,
            text,
            diagnostics: Vec::new(),
            recoveries: Vec::new(),
        }
    }

    pub fn span(&self, start: usize, end: usize) -> Span {
        Span::new(self.file, start, end)
    }

    fn slice(&self, span: Span) -> &'s str {
        self.text.get(span.range()).unwrap_or("")
    }

    pub fn ident(&self, start: usize, end: usize) -> Ident {
        Ident::new(
            self.text.get(start..end).unwrap_or(""),
            self.span(start, end),
        )
    }

    /// A string literal's value (escapes were reported by the lexer).
    pub fn string(&self, raw: &str) -> String {
        unescape(raw).0
    }

    pub fn item(&self, kind: ItemKind, start: usize, end: usize) -> Box<Item> {
        Box::new(Item {
            kind,
            span: self.span(start, end),
        })
    }

    pub fn import(&self, raw: &str, sl: usize, sr: usize, start: usize, end: usize) -> Box<Item> {
        let import = Import {
            path: self.string(raw),
            path_span: self.span(sl, sr),
        };
        self.item(ItemKind::Import(import), start, end)
    }

    pub fn stmt(&self, kind: StmtKind, start: usize, end: usize) -> Box<Stmt> {
        Box::new(Stmt {
            kind,
            span: self.span(start, end),
        })
    }

    pub fn block(&self, stmts: Vec<Stmt>, start: usize, end: usize) -> Box<Block> {
        Box::new(Block {
            key: None,
            stmts,
            span: self.span(start, end),
        })
    }

    pub fn cond_block(&self, conds: Vec<Expr>, start: usize, end: usize) -> Box<CondBlock> {
        Box::new(CondBlock {
            key: None,
            conds,
            span: self.span(start, end),
        })
    }

    pub fn rule(
        &self,
        label: Option<Ident>,
        premises: Vec<Expr>,
        conclusions: Vec<Expr>,
        start: usize,
        end: usize,
    ) -> Box<Rule> {
        Box::new(Rule {
            label,
            premises,
            conclusions,
            span: self.span(start, end),
        })
    }

    pub fn var_decl(
        &self,
        ty: &Ident,
        name: Ident,
        init: Option<Box<Expr>>,
        end: usize,
    ) -> VarDecl {
        VarDecl {
            span: self.span(ty.span.start as usize, end),
            ty: ty.clone(),
            name,
            init: init.map(|e| *e),
        }
    }

    /// Whether the parser had to recover from an error (then [`Builder::finish`] needs
    /// the token positions).
    pub fn has_recoveries(&self) -> bool {
        !self.recoveries.is_empty()
    }

    /// Keeps an error recovery to report in [`Builder::finish`], and returns `value`.
    pub fn recovered<T>(&mut self, recovery: Recovery<'s>, context: Context, value: T) -> T {
        self.recoveries.push((recovery, context));
        value
    }

    // -- expressions -------------------------------------------------------------

    /// An expression node, unless it would be deeper than [`MAX_EXPR_DEPTH`]: then an
    /// error node that absorbs its parents, reported once (E0103).
    pub fn expr(&mut self, kind: ExprKind, start: usize, end: usize) -> Box<Expr> {
        let span = self.span(start, end);
        let mut deepest = 0;
        let mut absorbed = false;
        for child in kind.children() {
            deepest = deepest.max(child.depth());
            absorbed |= child.is_too_deep();
        }
        if deepest < MAX_EXPR_DEPTH {
            return Box::new(Expr::with_depth(kind, span, deepest + 1));
        }
        if !absorbed {
            self.diagnostics.push(
                Diagnostic::new(
                    Code::NestingTooDeep,
                    format!("expression nested more than {MAX_EXPR_DEPTH} levels deep"),
                    span,
                    "this expression is too deep",
                )
                .with_hint("split it with `let`, or into several conditions"),
            );
        }
        // Dropping `kind` here is shallow: its children are at most MAX_EXPR_DEPTH deep.
        drop(kind);
        Box::new(Expr::too_deep(span))
    }

    pub fn call(&mut self, callee: Path, args: Vec<Expr>, start: usize, end: usize) -> Box<Expr> {
        self.expr(ExprKind::Call { callee, args }, start, end)
    }

    #[allow(clippy::too_many_arguments)]
    pub fn binary(
        &mut self,
        op: BinaryOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
        op_start: usize,
        op_end: usize,
        start: usize,
        end: usize,
    ) -> Box<Expr> {
        let kind = ExprKind::Binary {
            op,
            op_span: self.span(op_start, op_end),
            lhs,
            rhs,
        };
        self.expr(kind, start, end)
    }

    /// `a < b`, and the E0102 of `a < b < c`: the chain becomes an error node.
    #[allow(clippy::too_many_arguments)]
    pub fn compare(
        &mut self,
        op: BinaryOp,
        lhs: Chain,
        rhs: Box<Expr>,
        op_start: usize,
        op_end: usize,
        start: usize,
        end: usize,
    ) -> Chain {
        match lhs.state {
            ChainState::Operand => Chain {
                expr: self.binary(op, lhs.expr, rhs, op_start, op_end, start, end),
                state: ChainState::Compared,
            },
            ChainState::Compared => {
                let first_op = match &lhs.expr.kind {
                    ExprKind::Binary { op_span, .. } => *op_span,
                    _ => lhs.expr.span,
                };
                let span = self.span(start, end);
                let op_span = self.span(op_start, op_end);
                let hint = match (&lhs.expr.kind, self.slice(rhs.span)) {
                    (ExprKind::Binary { rhs: middle, .. }, last) => format!(
                        "write `{} && {} {} {}`",
                        self.slice(lhs.expr.span),
                        self.slice(middle.span),
                        op.as_str(),
                        last
                    ),
                    _ => "join the comparisons with `&&`".to_string(),
                };
                self.diagnostics.push(
                    Diagnostic::new(
                        Code::ChainedComparison,
                        "comparison operators cannot be chained",
                        op_span,
                        "second comparison",
                    )
                    .with_secondary(first_op, "first comparison")
                    .with_hint(hint),
                );
                Chain {
                    expr: Box::new(Expr::error(span)),
                    state: ChainState::Chained,
                }
            }
            ChainState::Chained => Chain {
                expr: Box::new(Expr::error(self.span(start, end))),
                state: ChainState::Chained,
            },
        }
    }

    pub fn unary(
        &mut self,
        op: UnaryOp,
        operand: Box<Expr>,
        start: usize,
        op_end: usize,
        end: usize,
    ) -> Box<Expr> {
        let kind = ExprKind::Unary {
            op,
            op_span: self.span(start, op_end),
            operand,
        };
        self.expr(kind, start, end)
    }

    pub fn primitive(
        &mut self,
        primitive: Primitive,
        arg: Box<Expr>,
        start: usize,
        kw_end: usize,
        end: usize,
    ) -> Box<Expr> {
        let kind = ExprKind::Primitive {
            primitive,
            keyword: self.span(start, kw_end),
            arg,
        };
        self.expr(kind, start, end)
    }

    /// `(e)` leaves no node; `e`'s span grows to cover the parentheses.
    pub fn parenthesized(&self, mut e: Box<Expr>, start: usize, end: usize) -> Box<Expr> {
        e.span = self.span(start, end);
        e
    }

    // -- fields ------------------------------------------------------------------

    pub fn field(
        &self,
        key: FieldKey,
        start: usize,
        key_end: usize,
        value: FieldValue,
        end: usize,
    ) -> Box<RawField> {
        Box::new(RawField {
            key,
            key_span: self.span(start, key_end),
            value,
            span: self.span(start, end),
        })
    }

    pub fn prefer(
        &self,
        negative: bool,
        value: i64,
        start: usize,
        key_end: usize,
        end: usize,
    ) -> Box<RawField> {
        let value = if negative { -value } else { value };
        self.field(
            FieldKey::Prefer,
            start,
            key_end,
            FieldValue::Int(value),
            end,
        )
    }

    pub fn unknown_field(&self, name: Ident, start: usize, end: usize) -> Box<RawField> {
        let key_end = name.span.end as usize;
        self.field(
            FieldKey::Unknown(name),
            start,
            key_end,
            FieldValue::None,
            end,
        )
    }

    pub fn field_error(
        &mut self,
        recovery: Recovery<'s>,
        start: usize,
        end: usize,
    ) -> Box<RawField> {
        self.recoveries.push((recovery, Context::Field));
        self.field(FieldKey::Error, start, start, FieldValue::None, end)
    }

    pub fn fielded(&self, name: Ident, fields: FieldsOf, start: usize, end: usize) -> Top {
        let FieldsOf { kind, list } = fields;
        Top::Fielded(Box::new(Fielded {
            kind,
            name,
            fields: list.fields,
            close: list.close,
            span: self.span(start, end),
        }))
    }

    /// `pre = ...` at item level: an orphan field, or an item named `pre`.
    pub fn top_field(
        &self,
        key: FieldKey,
        start: usize,
        key_end: usize,
        value: OrItem<FieldValue>,
        end: usize,
    ) -> Top {
        match value {
            OrItem::Item(fields) => self.fielded(self.ident(start, key_end), *fields, start, end),
            OrItem::Value(value) => Top::Orphan(self.field(key, start, key_end, value, end)),
        }
    }

    pub fn item_error(&mut self, recovery: Recovery<'s>, start: usize, end: usize) -> Top {
        self.recoveries.push((recovery, Context::Item));
        Top::Item(self.item(ItemKind::Error, start, end))
    }

    // -- the end -----------------------------------------------------------------

    /// Assembles the items and returns them with every diagnostic of the parse.
    /// `token_starts` are the start offsets of the file's tokens, in order.
    pub fn finish(
        mut self,
        tops: Vec<Top>,
        token_starts: &[usize],
        eof_already_reported: bool,
    ) -> (Vec<Item>, Vec<Diagnostic>) {
        let items = self.assemble(tops);
        let recoveries = std::mem::take(&mut self.recoveries);
        self.report_recoveries(recoveries, token_starts, eof_already_reported);
        (items, self.diagnostics)
    }

    /// A parse that lalrpop could not recover from (only EOF in the middle of an item
    /// whose every state refuses an error, in practice never): report it, keep nothing.
    pub fn fatal(&mut self, error: ParseError<usize, Token<'s>, ()>) {
        let recovery = ErrorRecovery {
            error,
            dropped_tokens: Vec::new(),
        };
        self.recoveries.push((recovery, Context::Item));
    }

    fn assemble(&mut self, tops: Vec<Top>) -> Vec<Item> {
        let mut items = Vec::with_capacity(tops.len());
        let mut pending: Option<Box<Fielded>> = None;
        let mut cut_reported = false;
        for top in tops {
            match top {
                Top::Nothing => {}
                Top::Orphan(field) => match pending.as_mut() {
                    Some(owner) if allowed(owner.kind, &field.key) => {
                        if !cut_reported && !owner.fields.iter().any(|f| f.key == FieldKey::Error) {
                            self.report_cut(owner, &field);
                            cut_reported = true;
                        }
                        owner.span = owner.span.to(field.span);
                        owner.fields.push(field);
                    }
                    _ => self.report_orphan(&field),
                },
                other => {
                    if let Some(done) = pending.take() {
                        items.push(self.assemble_fielded(*done));
                    }
                    cut_reported = false;
                    match other {
                        Top::Item(item) => items.push(*item),
                        Top::Fielded(fielded) => pending = Some(fielded),
                        Top::Orphan(_) | Top::Nothing => {}
                    }
                }
            }
        }
        if let Some(done) = pending.take() {
            items.push(self.assemble_fielded(*done));
        }
        items
    }

    /// The printed Listing 2: `}` after `Post` closes the recipe, and `body = {...}`
    /// follows at item level.
    fn report_cut(&mut self, owner: &Fielded, field: &RawField) {
        let what = owner.kind.as_str();
        let key = self.slice(field.key_span);
        let message = format!(
            "this `}}` closes {what} `{}` before its `{key}`",
            owner.name.name
        );
        self.diagnostics.push(
            Diagnostic::new(
                Code::UnexpectedToken,
                message,
                owner.close,
                format!("{what} `{}` ends here", owner.name.name),
            )
            .with_secondary(
                field.key_span,
                format!("`{key}` is a field of {what} `{}`", owner.name.name),
            )
            .with_hint(format!(
                "remove this `}}`: the {what} ends after its last field"
            )),
        );
    }

    fn report_orphan(&mut self, field: &RawField) {
        let key = self.slice(field.key_span);
        let owners = match field.key {
            FieldKey::Pre | FieldKey::Post => "a task or a recipe",
            FieldKey::Body | FieldKey::End | FieldKey::Prefer | FieldKey::Task => "a recipe",
            _ => "an agent",
        };
        self.diagnostics.push(Diagnostic::new(
            Code::UnexpectedToken,
            format!("`{key}` is a field of {owners}, not an item"),
            field.key_span,
            format!("`{key}` outside of {owners}"),
        ));
    }

    fn assemble_fielded(&mut self, fielded: Fielded) -> Item {
        let Fielded {
            kind,
            name,
            fields,
            span,
            ..
        } = fielded;
        let mut slots = Slots::default();
        for field in fields {
            self.place(kind, &name, &mut slots, *field);
        }
        let item_kind = match kind {
            FieldedKind::Agent => ItemKind::Agent(Agent {
                name,
                controllable: slots.controllable,
                readable: slots.readable,
                private: slots.private,
                errors: slots.errors,
            }),
            FieldedKind::Task => {
                if slots.post.is_none() {
                    self.report_missing(kind, &name, "post");
                }
                ItemKind::Task(Task {
                    pre: slots.pre.unwrap_or_else(|| CondBlock::absent(name.span)),
                    post: slots.post.unwrap_or_else(|| CondBlock::absent(name.span)),
                    name,
                })
            }
            FieldedKind::Recipe => {
                if slots.post.is_none() && slots.task.is_none() {
                    self.report_missing(kind, &name, "Post");
                }
                if slots.body.is_none() {
                    self.report_missing(kind, &name, "body");
                }
                ItemKind::Recipe(Recipe {
                    task: slots.task,
                    pre: slots.pre.unwrap_or_else(|| CondBlock::absent(name.span)),
                    post: slots.post.unwrap_or_else(|| CondBlock::absent(name.span)),
                    prefer: slots.prefer,
                    body: slots.body.unwrap_or_else(|| Block::absent(name.span)),
                    end: slots.end,
                    name,
                })
            }
        };
        Item {
            kind: item_kind,
            span,
        }
    }

    fn report_missing(&mut self, kind: FieldedKind, name: &Ident, field: &str) {
        let what = kind.as_str();
        let hint = match field {
            "Post" => "add `Post = {{ ... }}`, or name the task with `task = name`".to_string(),
            "post" => "add `post = {{ ... }}`: what holds after the task".to_string(),
            _ => format!("add `{field} = {{ ... }}`"),
        };
        self.diagnostics.push(
            Diagnostic::new(
                Code::MissingField,
                format!("{what} `{}` has no `{field}`", name.name),
                name.span,
                format!("`{field}` missing"),
            )
            .with_hint(hint),
        );
    }

    fn place(&mut self, kind: FieldedKind, owner: &Ident, slots: &mut Slots, field: RawField) {
        let RawField {
            key,
            key_span,
            value,
            span,
        } = field;
        if key == FieldKey::Error {
            return;
        }
        if !allowed(kind, &key) {
            self.report_unknown(kind, owner, key_span);
            return;
        }
        let seen = slots.seen.iter().find(|(k, _)| *k == key).map(|(_, s)| *s);
        if let Some(first) = seen {
            let written = self.slice(key_span);
            let appendable = matches!(
                key,
                FieldKey::Controllable | FieldKey::Readable | FieldKey::Private | FieldKey::Errors
            );
            let hint = if appendable {
                "its entries are kept; write them in one field"
            } else {
                "this one is ignored; keep one"
            };
            self.diagnostics.push(
                Diagnostic::new(
                    Code::DuplicateField,
                    format!(
                        "field `{written}` given twice in {} `{}`",
                        kind.as_str(),
                        owner.name
                    ),
                    key_span,
                    "given again here",
                )
                .with_secondary(first, "first given here")
                .with_hint(hint),
            );
            if !appendable {
                return;
            }
        } else {
            slots.seen.push((key.clone(), key_span));
        }
        match (key, value) {
            (FieldKey::Pre, FieldValue::Cond(mut c)) => {
                c.key = Some(key_span);
                slots.pre = Some(c);
            }
            (FieldKey::Post, FieldValue::Cond(mut c)) => {
                c.key = Some(key_span);
                slots.post = Some(c);
            }
            (FieldKey::Body, FieldValue::Block(mut b)) => {
                b.key = Some(key_span);
                slots.body = Some(b);
            }
            (FieldKey::End, FieldValue::Block(mut b)) => {
                b.key = Some(key_span);
                slots.end = Some(b);
            }
            (FieldKey::Prefer, FieldValue::Int(value)) => {
                let value_span = Span {
                    start: key_span.end,
                    ..span
                };
                slots.prefer = Some(Prefer {
                    value,
                    span: self.trim_value(value_span),
                });
            }
            (FieldKey::Task, FieldValue::Name(n)) => slots.task = Some(n),
            (FieldKey::Errors, FieldValue::Decls(d)) => {
                slots.errors.key.get_or_insert(key_span);
                self.error_names(d, &mut slots.errors.errors);
            }
            (
                key @ (FieldKey::Controllable | FieldKey::Readable | FieldKey::Private),
                FieldValue::Decls(d),
            ) => {
                let section = match key {
                    FieldKey::Controllable => &mut slots.controllable,
                    FieldKey::Readable => &mut slots.readable,
                    _ => &mut slots.private,
                };
                section.key.get_or_insert(key_span);
                let written = self.slice(key_span);
                self.variables(written, d, &mut section.vars);
            }
            // The grammar pairs each key with its value's shape.
            _ => {}
        }
    }

    /// The span of `= 2` without the `=` and blanks: the number as written.
    fn trim_value(&self, span: Span) -> Span {
        let text = self.slice(span);
        let skip = text
            .find(|c: char| c == '-' || c.is_ascii_digit())
            .unwrap_or(0);
        Span {
            start: span.start + skip as u32,
            ..span
        }
    }

    fn error_names(&mut self, decls: Decls, into: &mut Vec<Ident>) {
        match decls {
            Decls::Names(names) => into.extend(names),
            Decls::Vars(vars, span) => {
                self.diagnostics.push(
                    Diagnostic::new(
                        Code::UnexpectedToken,
                        "`errors` lists names, not declarations",
                        vars.first().map_or(span, |v| v.span),
                        "a declaration",
                    )
                    .with_hint(
                        "separate the error names with `,`: `errors = { No_data, Incoherent }`",
                    ),
                );
            }
        }
    }

    fn variables(&mut self, field: &str, decls: Decls, into: &mut Vec<VarDecl>) {
        match decls {
            Decls::Vars(vars, _) => into.extend(vars),
            Decls::Names(names) => {
                if let Some(first) = names.first() {
                    self.diagnostics.push(
                        Diagnostic::new(
                            Code::UnexpectedToken,
                            format!("`{field}` declares variables: each needs a type"),
                            first.span,
                            "a name without a type",
                        )
                        .with_hint(format!("write `type {} [= value];`", first.name)),
                    );
                }
            }
        }
    }

    fn report_unknown(&mut self, kind: FieldedKind, owner: &Ident, key_span: Span) {
        let written = self.slice(key_span);
        let fields = kind.fields();
        let lower = written.to_ascii_lowercase();
        let mut diagnostic = Diagnostic::new(
            Code::UnknownField,
            format!(
                "{} `{}` has no field `{written}`",
                kind.as_str(),
                owner.name
            ),
            key_span,
            "unknown field",
        );
        diagnostic = match closest(&lower, fields.iter().copied()) {
            Some(best) => diagnostic.with_hint(format!("did you mean `{best}`?")),
            None => diagnostic.with_note(format!(
                "the fields of {} are {}",
                kind.plural(),
                list(fields)
            )),
        };
        self.diagnostics.push(diagnostic);
    }

    fn report_recoveries(
        &mut self,
        recoveries: Vec<(Recovery<'s>, Context)>,
        token_starts: &[usize],
        eof_already_reported: bool,
    ) {
        let index_of = |offset: usize| token_starts.partition_point(|&s| s < offset);
        // A mistake often derails the next few tokens too: as yacc does, stay silent
        // until three tokens have been read since the last recovery.
        let mut quiet_until = 0usize;
        let mut last_eof = false;
        for (recovery, context) in recoveries {
            let ErrorRecovery {
                error,
                dropped_tokens,
            } = recovery;
            let (at, diagnostic) = match error {
                ParseError::UnrecognizedToken { token, expected } => {
                    let at = index_of(token.0);
                    let d = match token.1 {
                        // A lexical error: the lexer has said it.
                        Token::Error => None,
                        _ => Some(self.unexpected(token, &expected, context)),
                    };
                    (at, d)
                }
                ParseError::UnrecognizedEof { location, expected } => {
                    let d = if eof_already_reported || last_eof {
                        None
                    } else {
                        Some(self.unexpected_eof(location, &expected))
                    };
                    last_eof = true;
                    (token_starts.len(), d)
                }
                _ => (token_starts.len(), None),
            };
            let resume = dropped_tokens
                .last()
                .map_or(at, |(s, _, _)| index_of(*s) + 1);
            if let Some(d) = diagnostic
                && at >= quiet_until
            {
                self.diagnostics.push(d);
            }
            quiet_until = quiet_until.max(resume + 3);
        }
    }

    fn unexpected(
        &self,
        token: (usize, Token<'s>, usize),
        expected: &[String],
        context: Context,
    ) -> Diagnostic {
        let span = self.span(token.0, token.2);
        let found = describe_found(&token.1, self.slice(span));
        let wanted = describe_expected(expected);
        let mut d = Diagnostic::new(
            Code::UnexpectedToken,
            format!("expected {wanted}, found {found}"),
            span,
            format!("expected {wanted}"),
        );
        if let Token::Ident(written) = token.1
            && let Some(keyword) = closest(written, quoted_words(expected))
        {
            d = d.with_hint(format!("did you mean `{keyword}`?"));
        } else if context == Context::Statement && matches!(token.1, Token::RParen) {
            d = d.with_hint("this `)` closes nothing: remove it");
        } else if context == Context::Rule && expected.iter().any(|e| e == "\";\"") {
            d = d.with_hint("each rule ends with `;`");
        }
        d
    }

    fn unexpected_eof(&self, location: usize, expected: &[String]) -> Diagnostic {
        let end = self.text.len();
        let start = location.min(end);
        let wanted = describe_expected(expected);
        Diagnostic::new(
            Code::UnexpectedEof,
            format!("unexpected end of file: expected {wanted}"),
            self.span(start, end),
            "the file ends here",
        )
    }
}

#[derive(Default)]
struct Slots {
    seen: Vec<(FieldKey, Span)>,
    pre: Option<CondBlock>,
    post: Option<CondBlock>,
    body: Option<Block>,
    end: Option<Block>,
    prefer: Option<Prefer>,
    task: Option<Ident>,
    controllable: VarSection,
    readable: VarSection,
    private: VarSection,
    errors: ErrorSection,
}

impl FieldedKind {
    fn as_str(self) -> &'static str {
        match self {
            FieldedKind::Agent => "agent",
            FieldedKind::Task => "task",
            FieldedKind::Recipe => "recipe",
        }
    }

    fn plural(self) -> &'static str {
        match self {
            FieldedKind::Agent => "an agent",
            FieldedKind::Task => "a task",
            FieldedKind::Recipe => "a recipe",
        }
    }

    fn fields(self) -> &'static [&'static str] {
        match self {
            FieldedKind::Agent => &["controllable", "readable", "private", "errors"],
            FieldedKind::Task => &["pre", "post"],
            FieldedKind::Recipe => &["task", "pre", "post", "prefer", "body", "end"],
        }
    }
}

fn allowed(kind: FieldedKind, key: &FieldKey) -> bool {
    match kind {
        FieldedKind::Agent => matches!(
            key,
            FieldKey::Controllable | FieldKey::Readable | FieldKey::Private | FieldKey::Errors
        ),
        FieldedKind::Task => matches!(key, FieldKey::Pre | FieldKey::Post),
        FieldedKind::Recipe => matches!(
            key,
            FieldKey::Task
                | FieldKey::Pre
                | FieldKey::Post
                | FieldKey::Prefer
                | FieldKey::Body
                | FieldKey::End
        ),
    }
}

/// `` `a`, `b` or `c` ``
fn list(items: &[&str]) -> String {
    let quoted: Vec<String> = items.iter().map(|i| format!("`{i}`")).collect();
    join_or(&quoted)
}

fn join_or(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

fn describe_found(token: &Token<'_>, written: &str) -> String {
    match token {
        Token::Ident(_) => format!("name `{written}`"),
        Token::Int(_) | Token::Double(_) => format!("number `{written}`"),
        Token::Str(_) => "a string".to_string(),
        _ => format!("`{written}`"),
    }
}

/// The keywords among lalrpop's expected terminals (`"recipe"`, not `Ident`), for "did
/// you mean" on a misspelt one.
fn quoted_words(expected: &[String]) -> impl Iterator<Item = &str> {
    expected
        .iter()
        .filter_map(|e| e.strip_prefix('"')?.strip_suffix('"'))
        .filter(|e| e.chars().all(|c| c.is_ascii_alphabetic()))
}

/// Groups of terminals that read better as one word in "expected ..." messages,
/// tried in order; a group is used when all its `required` terminals are expected, and
/// then it absorbs its `members`.
struct Group {
    name: &'static str,
    required: &'static [&'static str],
    members: &'static [&'static str],
}

const NAMES: &[&str] = &[
    "Ident",
    "pre",
    "post",
    "body",
    "end",
    "prefer",
    "controllable",
    "readable",
    "private",
    "errors",
    "Task",
];

const GROUPS: &[Group] = &[
    Group {
        name: "an item",
        required: &["struct", "enum", "rules", "Ident"],
        members: &[
            "struct",
            "newtype",
            "enum",
            "opaque",
            "action",
            "rules",
            "import",
            "Ident",
            "pre",
            "post",
            "body",
            "end",
            "prefer",
            "controllable",
            "readable",
            "private",
            "errors",
            "Task",
            ";",
        ],
    },
    Group {
        name: "a statement",
        required: &["let", "set", "abort"],
        members: &[
            "let",
            "set",
            "abort",
            "fail",
            "make",
            "ensure",
            "wait",
            "assert",
            "Ident",
            "pre",
            "post",
            "body",
            "end",
            "prefer",
            "controllable",
            "readable",
            "private",
            "errors",
            "Task",
        ],
    },
    Group {
        name: "a field",
        required: &["pre", "body", "controllable", "task", "Ident"],
        members: &[
            "pre",
            "post",
            "body",
            "end",
            "prefer",
            "controllable",
            "readable",
            "private",
            "errors",
            "Task",
            "task",
            "Ident",
        ],
    },
    Group {
        name: "an expression",
        required: &["Int", "(", "!", "Ident"],
        members: &[
            "Ident",
            "pre",
            "post",
            "body",
            "end",
            "prefer",
            "controllable",
            "readable",
            "private",
            "errors",
            "Task",
            "Int",
            "Double",
            "Str",
            "true",
            "false",
            "none",
            "failure",
            "(",
            "-",
            "!",
            "make",
            "ensure",
            "wait",
            "assert",
            "LexError",
        ],
    },
    Group {
        name: "an operator",
        // After a complete expression LR(1) often expects only the loosest operator:
        // `||` alone stands for all of them.
        required: &["||"],
        members: &[
            "+", "-", "*", "/", "<", "<=", ">", ">=", "==", "!=", "&&", "||", ".",
        ],
    },
    Group {
        name: "a name",
        required: &["Ident"],
        members: NAMES,
    },
];

/// lalrpop's expected terminals as words: `` `}`, `;` or a statement ``.
fn describe_expected(expected: &[String]) -> String {
    let mut left: Vec<&str> = expected
        .iter()
        .map(|e| {
            e.strip_prefix('"')
                .and_then(|e| e.strip_suffix('"'))
                .unwrap_or(e)
        })
        .filter(|e| *e != "LexError")
        .collect();
    // `::` only ever extends a name already written: not worth listing beside others.
    if left.len() > 1 {
        left.retain(|e| *e != "::");
    }
    let mut groups = Vec::new();
    for group in GROUPS {
        if group.required.iter().all(|r| left.contains(r)) {
            left.retain(|e| !group.members.contains(e));
            groups.push(group.name.to_string());
        }
    }
    let mut words: Vec<String> = left
        .iter()
        .map(|e| match *e {
            "Int" => "an integer".to_string(),
            "Double" => "a number".to_string(),
            "Str" => "a string".to_string(),
            other => format!("`{other}`"),
        })
        .collect();
    words.extend(groups);
    if words.is_empty() {
        return "something else".to_string();
    }
    join_or(&words)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expected_terminals_read_as_words() {
        let expected: Vec<String> = [
            "\"}\"",
            "\";\"",
            "\"let\"",
            "\"set\"",
            "\"abort\"",
            "\"fail\"",
            "Ident",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        assert_eq!(describe_expected(&expected), "`}`, `;` or a statement");
        assert_eq!(describe_expected(&["\")\"".to_string()]), "`)`");
        assert_eq!(
            describe_expected(&["Ident".to_string(), "\"(\"".to_string()]),
            "`(` or a name"
        );
    }
}
