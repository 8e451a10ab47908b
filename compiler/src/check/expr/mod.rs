//! Expressions: names resolved and types checked in one walk (LANGUAGE.md §3, §5, §8).
//!
//! [`Checker::expr`] returns `None` for the error type: the problem has been reported,
//! and every enclosing check stays silent about it. An expected type flows down where
//! the context knows one (a parameter, the other side of a comparison, `bool` for a
//! condition): it is what lets a literal take a `double` or newtype type, a bare enum
//! value name the enum it belongs to, and a rule variable get its type. Recursion is on
//! expressions only, whose depth the syntax layer bounds.
//!
//! The walk is one `match` ([`Checker::expr`], here, with what an expression may see:
//! [`Cx`], [`Place`]); each kind of node is checked where its job is, one `impl` block
//! per file: [`names`] says what a name denotes (locals, variables, errors, enum values,
//! rule variables, struct fields) and reports the unknown ones, [`operators`] types the
//! unary and binary operators and the literals that take their context's type, [`calls`]
//! resolves what a call names and checks its arguments.

mod calls;
mod names;
mod operators;

use crate::diagnostics::{Code, Diagnostic, Span};
use crate::model::{self, AgentId, Expr, ExprKind, LocalId, Type};
use crate::syntax::ast;

use super::{Checker, types};

pub(super) use calls::CallTarget;
pub(super) use names::Qualifier;

/// Where an expression stands, which decides what it may contain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Place {
    /// A variable's initial value: constants only.
    Init,
    /// A task or recipe condition, a constraint or `wait` argument: pure. `failure` is
    /// allowed only in a recipe's `Pre`.
    Condition { failure_allowed: bool },
    /// A rule's premise or conclusion: pure; unknown names are logic variables.
    Rule,
    /// A value in a recipe body (`let`, `set`, arguments, `abort`).
    Body,
}

impl Place {
    fn is_pure(self) -> bool {
        !matches!(self, Place::Body)
    }
}

/// A logic variable of the rule being checked.
#[derive(Clone, Debug)]
pub(super) struct RuleVar {
    pub name: String,
    pub ty: Option<Type>,
    pub span: Span,
    /// E0403 has been reported for it.
    pub reported: bool,
}

/// The locals of the recipe being checked.
#[derive(Clone, Debug, Default)]
pub(super) struct Locals {
    pub all: Vec<model::Local>,
    /// `None`: its value did not type, so its uses stay silent.
    pub types: Vec<Option<Type>>,
    pub read: Vec<bool>,
    /// The locals in scope at this point of the block, by name (no shadowing exists).
    pub visible: rustc_hash::FxHashMap<String, LocalId>,
}

/// What an expression may see.
pub(super) struct Cx {
    pub agent: Option<AgentId>,
    pub place: Place,
    pub locals: Locals,
    pub rule_vars: Vec<RuleVar>,
}

impl Cx {
    pub fn new(agent: Option<AgentId>, place: Place) -> Cx {
        Cx {
            agent,
            place,
            locals: Locals::default(),
            rule_vars: Vec::new(),
        }
    }
}

/// "1 was given", "2 were given": the count of arguments a call supplied.
pub(super) fn given(count: usize) -> String {
    let verb = if count == 1 { "was" } else { "were" };
    format!("{count} {verb} given")
}

fn typed(kind: ExprKind, ty: Type, span: Span) -> Option<Expr> {
    Some(Expr { kind, ty, span })
}

impl<'a> Checker<'a> {
    pub(super) fn type_name(&self, ty: Type) -> String {
        types::type_name(&self.types, ty)
    }

    /// E0400: `found` where `expected` was needed.
    pub(super) fn mismatch(&mut self, expected: Type, found: Type, span: Span) {
        let (expected, found) = (self.type_name(expected), self.type_name(found));
        self.report(Diagnostic::new(
            Code::TypeMismatch,
            format!("mismatched types: expected `{expected}`, found `{found}`"),
            span,
            format!("expected `{expected}`"),
        ));
    }

    /// An expression that must have type `want` (a condition must be `bool`, an argument
    /// its parameter's type); `None` when it has not (reported) or did not type.
    pub(super) fn expect(&mut self, cx: &mut Cx, e: &ast::Expr, want: Type) -> Option<Expr> {
        let mut value = self.expr(cx, e, Some(want))?;
        if value.ty != want && !operators::retype_literal(&self.types, &mut value, want) {
            self.mismatch(want, value.ty, e.span);
            return None;
        }
        Some(value)
    }

    /// The bound of `within b`: a `double` (an int literal converts), E0410 otherwise.
    pub(super) fn within_bound(&mut self, cx: &mut Cx, e: &ast::Expr) -> Option<Expr> {
        let mut value = self.expr(cx, e, Some(Type::Double))?;
        if value.ty != Type::Double
            && !operators::retype_literal(&self.types, &mut value, Type::Double)
        {
            let found = self.type_name(value.ty);
            self.report(
                Diagnostic::new(
                    Code::WithinNotDouble,
                    format!("a `within` bound is a `double` in seconds, found `{found}`"),
                    e.span,
                    format!("this is `{found}`"),
                )
                .with_hint("write the bound in seconds, e.g. `within 2.5`"),
            );
            return None;
        }
        Some(value)
    }

    /// Resolves and types one expression. `expected` is a hint, not a check: callers
    /// that need a type use [`Checker::expect`].
    pub(super) fn expr(
        &mut self,
        cx: &mut Cx,
        e: &ast::Expr,
        expected: Option<Type>,
    ) -> Option<Expr> {
        let span = e.span;
        match &e.kind {
            ast::ExprKind::Bool(b) => typed(ExprKind::Bool(*b), Type::Bool, span),
            ast::ExprKind::Int(i) => {
                let ty = expected
                    .filter(|&t| types::literal_fits(&self.types, Type::Int, t))
                    .unwrap_or(Type::Int);
                typed(ExprKind::Int(*i), ty, span)
            }
            ast::ExprKind::Double(d) => {
                let ty = expected
                    .filter(|&t| types::literal_fits(&self.types, Type::Double, t))
                    .unwrap_or(Type::Double);
                typed(ExprKind::Double(*d), ty, span)
            }
            ast::ExprKind::Str(s) => typed(ExprKind::Str(s.clone()), Type::String, span),
            ast::ExprKind::None => typed(ExprKind::NoFailure, Type::Failure, span),
            ast::ExprKind::Failure => {
                // Binary `==`/`!=` handle the tests `failure` is for; anywhere else it is
                // out of place.
                if self.failure_allowed(cx, span) {
                    self.report(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            "`failure` is only tested against `none` or an error",
                            span,
                            "`failure` used as a value",
                        )
                        .with_hint("write `failure == none` or `failure == A::E`"),
                    );
                }
                None
            }
            ast::ExprKind::Path(path) => self.path(cx, path, expected),
            ast::ExprKind::Field { base, field } => self.field(cx, base, field, span),
            ast::ExprKind::Call { callee, args } => self.call(cx, callee, args, span, false),
            ast::ExprKind::StructLit { ty, names, values } => {
                self.struct_literal(cx, ty, names, values, span)
            }
            ast::ExprKind::Unary {
                op,
                op_span,
                operand,
            } => self.unary(cx, *op, *op_span, operand, expected, span),
            ast::ExprKind::Binary {
                op,
                op_span,
                lhs,
                rhs,
            } => self.binary(cx, *op, *op_span, lhs, rhs, expected, span),
            ast::ExprKind::Primitive {
                primitive,
                keyword,
                arg,
            } => {
                let place = if cx.place.is_pure() {
                    "a condition"
                } else {
                    "an expression"
                };
                self.report(
                    Diagnostic::new(
                        Code::PrimitiveInExpression,
                        format!("`{}` used inside {place}", primitive.as_str()),
                        *keyword,
                        "a recipe primitive",
                    )
                    .with_hint(format!(
                        "`{}` is a statement of a recipe body (or the value of a `let`)",
                        primitive.as_str()
                    )),
                );
                // Still look inside, for the errors it may hide.
                let saved = cx.place;
                cx.place = Place::Condition {
                    failure_allowed: false,
                };
                self.expr(cx, arg, Some(Type::Bool));
                cx.place = saved;
                None
            }
            ast::ExprKind::Error => None,
        }
    }
}
