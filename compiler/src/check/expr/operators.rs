//! Operators: the unary and binary operators typed (LANGUAGE.md §3, §7, §8), `failure`
//! tested, and numeric literals given the type their context expects.
//!
//! A literal has no type of its own until its context gives one: `0.5` compared with a
//! `dist`, `2 * 3` added to an `int` newtype. So a binary operator checks its typed side
//! first and hands its type to the other ([`Checker::operands`]), and a literal that got
//! the wrong type is retyped afterwards when it fits ([`retype_literal`]). `failure` is
//! an operand of `==` and `!=` only, against `none` or an error, and only in a recipe's
//! `Pre`: it is recognised here, before its operands are typed.

use crate::diagnostics::{Code, Diagnostic, Span};
use crate::model::{self, BinaryOp, Expr, ExprKind, Type, UnaryOp};
use crate::syntax::ast;
use roar_logic::names::nearest;

use super::super::{Checker, types};
use super::{Cx, Place, typed};

/// An expression made only of numeric literals and operators: it takes the type the
/// context expects (`0.5` where a `dist` is expected).
fn is_literal_tree(e: &ast::Expr) -> bool {
    match &e.kind {
        ast::ExprKind::Int(_) | ast::ExprKind::Double(_) => true,
        ast::ExprKind::Unary {
            op: ast::UnaryOp::Neg,
            operand,
            ..
        } => is_literal_tree(operand),
        ast::ExprKind::Binary { op, lhs, rhs, .. } if !op.is_comparison() => {
            is_literal_tree(lhs) && is_literal_tree(rhs)
        }
        _ => false,
    }
}

/// Whether a value is a literal (or literals under `-` and arithmetic) that may be
/// given type `to` instead of its own: then retypes it, and every literal under it.
pub(super) fn retype_literal(types: &[model::TypeDef], e: &mut Expr, to: Type) -> bool {
    fn fits(types: &[model::TypeDef], e: &Expr, to: Type) -> bool {
        match &e.kind {
            ExprKind::Int(_) => types::literal_fits(types, Type::Int, to),
            ExprKind::Double(_) => types::literal_fits(types, Type::Double, to),
            ExprKind::Unary {
                op: UnaryOp::Neg,
                operand,
            } => fits(types, operand, to),
            ExprKind::Binary {
                op: BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div,
                lhs,
                rhs,
            } => fits(types, lhs, to) && fits(types, rhs, to),
            _ => false,
        }
    }
    fn retype(e: &mut Expr, to: Type) {
        e.ty = to;
        match &mut e.kind {
            ExprKind::Unary { operand, .. } => retype(operand, to),
            ExprKind::Binary { lhs, rhs, .. } => {
                retype(lhs, to);
                retype(rhs, to);
            }
            _ => {}
        }
    }
    let ok = fits(types, e, to);
    if ok {
        retype(e, to);
    }
    ok
}

impl<'a> Checker<'a> {
    pub(super) fn unary(
        &mut self,
        cx: &mut Cx,
        op: ast::UnaryOp,
        op_span: Span,
        operand: &ast::Expr,
        expected: Option<Type>,
        span: Span,
    ) -> Option<Expr> {
        let value = match op {
            ast::UnaryOp::Not => {
                let value = self.expr(cx, operand, Some(Type::Bool))?;
                if value.ty != Type::Bool {
                    self.invalid_operand("!", value.ty, op_span, operand.span);
                    return None;
                }
                value
            }
            ast::UnaryOp::Neg => {
                let value = self.expr(cx, operand, expected)?;
                if !types::is_numeric(&self.types, value.ty) {
                    self.invalid_operand("-", value.ty, op_span, operand.span);
                    return None;
                }
                value
            }
        };
        let ty = value.ty;
        typed(
            ExprKind::Unary {
                op,
                operand: Box::new(value),
            },
            ty,
            span,
        )
    }

    /// E0507 unless `failure` may be read here.
    pub(super) fn failure_allowed(&mut self, cx: &Cx, span: Span) -> bool {
        if cx.place
            == (Place::Condition {
                failure_allowed: true,
            })
        {
            return true;
        }
        self.report(
            Diagnostic::new(
                Code::FailureOutsidePre,
                "`failure` used outside a recipe's `Pre`",
                span,
                "only a recipe's `Pre` can test the error context",
            )
            .with_hint("move this test into the `Pre` of a recipe"),
        );
        false
    }

    /// `failure == none`, `failure != A::E` (either way round): the one use of
    /// `failure`, kept in the model with `failure` on the left.
    fn failure_test(
        &mut self,
        cx: &mut Cx,
        op: BinaryOp,
        failure: Span,
        other: &ast::Expr,
        span: Span,
    ) -> Option<Expr> {
        let allowed = self.failure_allowed(cx, failure);
        let value = match &other.kind {
            ast::ExprKind::Path(path)
                if path
                    .qualifier
                    .as_ref()
                    .is_some_and(|q| q.name == model::RUNTIME_AGENT) =>
            {
                self.runtime_failure(path)
            }
            _ => self.expr(cx, other, Some(Type::Failure)),
        };
        let value = value?;
        if !matches!(
            value.kind,
            ExprKind::NoFailure | ExprKind::Error { .. } | ExprKind::RuntimeFailure(_)
        ) {
            let found = self.type_name(value.ty);
            self.report(
                Diagnostic::new(
                    Code::TypeMismatch,
                    "`failure` is only tested against `none` or an error",
                    other.span,
                    format!("expected `none` or an error `A::E`, found `{found}`"),
                )
                .with_secondary(failure, "the task's error context"),
            );
            return None;
        }
        if !allowed {
            return None;
        }
        let lhs = Expr {
            kind: ExprKind::Failure,
            ty: Type::Failure,
            span: failure,
        };
        typed(
            ExprKind::Binary {
                op,
                lhs: Box::new(lhs),
                rhs: Box::new(value),
            },
            Type::Bool,
            span,
        )
    }

    /// `roar::timeout`: one of the runtime's failure kinds (E0312 otherwise).
    fn runtime_failure(&mut self, path: &ast::Path) -> Option<Expr> {
        let name = path.name.name.as_str();
        if let Some(kind) = model::RuntimeFailure::named(name) {
            return typed(ExprKind::RuntimeFailure(kind), Type::Failure, path.span);
        }
        let kinds = model::RuntimeFailure::ALL.map(|k| k.name());
        let listed: Vec<String> = kinds.iter().map(|k| format!("`roar::{k}`")).collect();
        let mut d = Diagnostic::new(
            Code::UnknownFailureKind,
            format!("the runtime has no failure kind `roar::{name}`"),
            path.name.span,
            "unknown failure kind",
        );
        d = match nearest(name, kinds.iter().copied()) {
            Some(best) => d.with_hint(format!("did you mean `roar::{best}`?")),
            None => d.with_hint(format!("the runtime's kinds are {}", listed.join(", "))),
        };
        self.report(d);
        None
    }

    fn bool_operand(
        &mut self,
        cx: &mut Cx,
        op: &str,
        op_span: Span,
        operand: &ast::Expr,
    ) -> Option<Expr> {
        let value = self.expr(cx, operand, Some(Type::Bool))?;
        if value.ty != Type::Bool {
            self.invalid_operand(op, value.ty, op_span, operand.span);
            return None;
        }
        Some(value)
    }

    fn opaque_comparison(&mut self, ty: Type, op_span: Span) {
        let name = self.type_name(ty);
        self.report(
            Diagnostic::new(
                Code::OpaqueComparison,
                format!("values of `{name}` cannot be compared"),
                op_span,
                format!("`{name}` is opaque, or holds an opaque value"),
            )
            .with_hint("compare what a pure function computes from it instead"),
        );
    }

    fn invalid_operand(&mut self, op: &str, ty: Type, op_span: Span, operand: Span) {
        let name = self.type_name(ty);
        let needs = match op {
            "&&" | "||" | "!" => "`bool`",
            _ => "numbers (`int`, `double` or a newtype over one)",
        };
        self.report(
            Diagnostic::new(
                Code::InvalidOperand,
                format!("`{op}` cannot be applied to `{name}`"),
                op_span,
                format!("`{op}` needs {needs}"),
            )
            .with_secondary(operand, format!("this is `{name}`")),
        );
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn binary(
        &mut self,
        cx: &mut Cx,
        op: ast::BinaryOp,
        op_span: Span,
        lhs: &ast::Expr,
        rhs: &ast::Expr,
        expected: Option<Type>,
        span: Span,
    ) -> Option<Expr> {
        use ast::BinaryOp as B;
        if matches!(op, B::And | B::Or) {
            let l = self.bool_operand(cx, op.as_str(), op_span, lhs);
            let r = self.bool_operand(cx, op.as_str(), op_span, rhs);
            let (l, r) = (l?, r?);
            return typed(
                ExprKind::Binary {
                    op,
                    lhs: Box::new(l),
                    rhs: Box::new(r),
                },
                Type::Bool,
                span,
            );
        }
        if matches!(op, B::Eq | B::Ne) {
            match (&lhs.kind, &rhs.kind) {
                (ast::ExprKind::Failure, _) => {
                    return self.failure_test(cx, op, lhs.span, rhs, span);
                }
                (_, ast::ExprKind::Failure) => {
                    return self.failure_test(cx, op, rhs.span, lhs, span);
                }
                _ => {}
            }
        }
        let arithmetic = !op.is_comparison();
        // An arithmetic result of the expected type needs operands of that type; a
        // comparison says nothing about its operands.
        let outer = if arithmetic { expected } else { None };
        let (l, r) = self.operands(cx, lhs, rhs, outer);
        let (mut l, mut r) = (l?, r?);
        if matches!(op, B::Eq | B::Ne) {
            // Any type may be tested for equality (opaque ones are refused below).
        } else if let Some((bad, span)) = [(&l, lhs.span), (&r, rhs.span)]
            .into_iter()
            .find(|(e, _)| !types::is_numeric(&self.types, e.ty))
            .map(|(e, span)| (e.ty, span))
        {
            if types::holds_opaque(&self.types, bad) && op.is_comparison() {
                self.opaque_comparison(bad, op_span);
            } else {
                self.invalid_operand(op.as_str(), bad, op_span, span);
            }
            return None;
        }
        if l.ty != r.ty
            && !retype_literal(&self.types, &mut r, l.ty)
            && !retype_literal(&self.types, &mut l, r.ty)
        {
            let (lt, rt) = (self.type_name(l.ty), self.type_name(r.ty));
            let mut d = Diagnostic::new(
                Code::TypeMismatch,
                format!(
                    "mismatched types: `{}` needs two values of the same type",
                    op.as_str()
                ),
                rhs.span,
                format!("expected `{lt}`, found `{rt}`"),
            )
            .with_secondary(lhs.span, format!("this is `{lt}`"));
            if types::builtin_base(&self.types, l.ty) == types::builtin_base(&self.types, r.ty) {
                d = d.with_note("a newtype is not its base type: only literals convert");
            }
            self.report(d);
            return None;
        }
        let ty = l.ty;
        if matches!(op, B::Eq | B::Ne) && types::holds_opaque(&self.types, ty) {
            self.opaque_comparison(ty, op_span);
            return None;
        }
        let result = if op.is_comparison() { Type::Bool } else { ty };
        typed(
            ExprKind::Binary {
                op,
                lhs: Box::new(l),
                rhs: Box::new(r),
            },
            result,
            span,
        )
    }

    /// Both operands of a binary operator, the typed side first so that a literal or a
    /// rule variable on the other side gets its type from it.
    fn operands(
        &mut self,
        cx: &mut Cx,
        lhs: &ast::Expr,
        rhs: &ast::Expr,
        outer: Option<Type>,
    ) -> (Option<Expr>, Option<Expr>) {
        if is_literal_tree(lhs) && !is_literal_tree(rhs) {
            let r = self.expr(cx, rhs, outer);
            let l = self.expr(cx, lhs, r.as_ref().map(|r| r.ty).or(outer));
            return (l, r);
        }
        let mut l = self.expr(cx, lhs, outer);
        let r = self.expr(cx, rhs, l.as_ref().map(|l| l.ty).or(outer));
        if l.is_none() && cx.place == Place::Rule && self.is_untyped_rule_var(cx, lhs) {
            l = self.expr(cx, lhs, r.as_ref().map(|r| r.ty));
        }
        (l, r)
    }

    fn is_untyped_rule_var(&self, cx: &Cx, e: &ast::Expr) -> bool {
        match &e.kind {
            ast::ExprKind::Path(p) if p.qualifier.is_none() => cx
                .rule_vars
                .iter()
                .any(|v| v.name == p.name.name && v.ty.is_none()),
            _ => false,
        }
    }
}
