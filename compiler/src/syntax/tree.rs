//! Tree building: what the grammar's actions call to make the nodes of the AST.
//!
//! The actions in `grammar.lalrpop` stay one-liners that call into the [`ParseState`]
//! of the file being parsed, so that the logic is ordinary, testable Rust. The state's
//! work is split by job, one `impl` block per file: here the nodes and the two checks
//! made as they are built; [`super::fields`] the fields of agents, tasks and recipes,
//! gathered as written and assembled at the end; [`super::error`] lalrpop's recoveries,
//! kept as they happen and named at the end, when the token positions are known.
//!
//! Checked as the tree is built, bottom-up:
//! - expression depth (see [`ParseState::expr`]): a node that would exceed
//!   [`MAX_EXPR_DEPTH`] becomes an `Error` that absorbs every enclosing expression, so a
//!   too-deep input is one E0103 and no deep tree ever exists (nothing to overflow the
//!   stack when it is dropped or walked);
//! - chained comparisons (E0102), as they are reduced.

use super::ast::*;
use super::error::{Context, Recovery};
use super::fields::Top;
use super::lexer::unescape;
use crate::diagnostics::{Code, Diagnostic, Span};
use crate::source::FileId;

/// What the grammar's actions share while one file is parsed: its text, the
/// diagnostics reported so far, and the recoveries still to be named.
pub struct ParseState<'s> {
    file: FileId,
    pub(super) text: &'s str,
    pub(super) diagnostics: Vec<Diagnostic>,
    pub(super) recoveries: Vec<(Recovery<'s>, Context)>,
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

impl<'s> ParseState<'s> {
    pub fn new(file: FileId, text: &'s str) -> ParseState<'s> {
        ParseState {
            file,
            text,
            diagnostics: Vec::new(),
            recoveries: Vec::new(),
        }
    }

    pub fn span(&self, start: usize, end: usize) -> Span {
        Span::new(self.file, start, end)
    }

    pub(super) fn slice(&self, span: Span) -> &'s str {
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
            within: None,
        })
    }

    /// `s within b`: the statement spans its bound too.
    pub fn within(&self, mut stmt: Box<Stmt>, bound: Expr, start: usize, end: usize) -> Box<Stmt> {
        stmt.span = self.span(stmt.span.start as usize, end);
        stmt.within = Some(Within {
            bound,
            span: self.span(start, end),
        });
        stmt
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

    /// `point { x = 1.0, ... }`: the fields as written, checked by the checker.
    pub fn struct_literal(
        &mut self,
        ty: Ident,
        fields: Vec<(Ident, Box<Expr>)>,
        start: usize,
        end: usize,
    ) -> Box<Expr> {
        let (names, values) = fields.into_iter().map(|(n, v)| (n, *v)).unzip();
        self.expr(ExprKind::StructLit { ty, names, values }, start, end)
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
}
