//! Expressions: names resolved and types checked in one walk (LANGUAGE.md §3, §5, §8).
//!
//! [`Checker::expr`] returns `None` for the error type: the problem has been reported,
//! and every enclosing check stays silent about it. An expected type flows down where
//! the context knows one (a parameter, the other side of a comparison, `bool` for a
//! condition): it is what lets a literal take a `double` or newtype type, a bare enum
//! value name the enum it belongs to, and a rule variable get its type. Recursion is on
//! expressions only, whose depth the syntax layer bounds.

use crate::diagnostics::{Code, Diagnostic, Span, closest};
use crate::model::{self, AgentId, BinaryOp, Expr, ExprKind, LocalId, Type, UnaryOp, VarKind};
use crate::syntax::ast;

use super::{Callable, Checker, Global, Member, types};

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
fn retype_literal(types: &[model::TypeDef], e: &mut Expr, to: Type) -> bool {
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
        if value.ty != want && !retype_literal(&self.types, &mut value, want) {
            self.mismatch(want, value.ty, e.span);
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

    fn unary(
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
    fn failure_allowed(&mut self, cx: &Cx, span: Span) -> bool {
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
        let value = self.expr(cx, other, Some(Type::Failure));
        let value = value?;
        if !matches!(value.kind, ExprKind::NoFailure | ExprKind::Error { .. }) {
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
    fn binary(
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

    fn field(
        &mut self,
        cx: &mut Cx,
        base: &ast::Expr,
        field: &ast::Ident,
        span: Span,
    ) -> Option<Expr> {
        let base = self.expr(cx, base, None)?;
        let fields = match base.ty {
            Type::Named(id) => match &self.types[id.index()].kind {
                model::TypeKind::Struct { fields } => Some(fields),
                _ => None,
            },
            _ => None,
        };
        let Some(fields) = fields else {
            let name = self.type_name(base.ty);
            self.report(
                Diagnostic::new(
                    Code::InvalidOperand,
                    format!("`{name}` has no fields"),
                    field.span,
                    "field access on a value that is not a struct",
                )
                .with_secondary(base.span, format!("this is `{name}`")),
            );
            return None;
        };
        let Some(index) = fields.iter().position(|f| f.name == field.name) else {
            let struct_name = self.type_name(base.ty);
            let best =
                closest(&field.name, fields.iter().map(|f| f.name.as_str())).map(|b| b.to_string());
            let mut d = Diagnostic::new(
                Code::UnknownStructField,
                format!("the struct `{struct_name}` has no field `{}`", field.name),
                field.span,
                "unknown field",
            );
            if let Some(best) = best {
                d = d.with_hint(format!("did you mean `{best}`?"));
            }
            self.report(d);
            return None;
        };
        let ty = fields[index].ty;
        let field = model::FieldId::from_index(index);
        if let Type::Named(id) = base.ty
            && self.broken.fields.contains(&(id, field))
        {
            return None;
        }
        typed(
            ExprKind::Field {
                base: Box::new(base),
                field,
            },
            ty,
            span,
        )
    }

    /// A value named by a path: a local, a variable, an error, an enum value, or in a
    /// rule a logic variable.
    fn path(&mut self, cx: &mut Cx, path: &ast::Path, expected: Option<Type>) -> Option<Expr> {
        let span = path.span;
        let name = path.name.name.as_str();
        let Some(qualifier) = &path.qualifier else {
            return self.bare_name(cx, path, expected);
        };
        match self.globals.get(qualifier.name.as_str()).copied() {
            Some(Global::Agent(agent)) => self.agent_member(cx, agent, path, expected),
            Some(Global::Type(ty)) => {
                let found = self
                    .enum_values
                    .get(name)
                    .and_then(|vs| vs.iter().find(|(t, _)| *t == ty).copied());
                if let Some((ty, value)) = found {
                    return typed(ExprKind::EnumValue { ty, value }, Type::Named(ty), span);
                }
                let def = &self.types[ty.index()];
                let d = match &def.kind {
                    model::TypeKind::Enum { values } => {
                        let best = closest(name, values.iter().map(|v| v.name.as_str()));
                        let d = Diagnostic::new(
                            Code::UnknownEnumValue,
                            format!("the enum `{}` has no value `{name}`", def.name),
                            path.name.span,
                            "unknown value",
                        )
                        .with_secondary(def.span, "enum declared here");
                        match best {
                            Some(best) => d.with_hint(format!("did you mean `{best}`?")),
                            None => d,
                        }
                    }
                    _ => Diagnostic::new(
                        Code::UnknownEnumValue,
                        format!("`{}` is not an enum: it has no values", def.name),
                        qualifier.span,
                        "not an enum",
                    ),
                };
                self.report(d);
                None
            }
            Some(Global::Function(_)) | None => {
                let candidates = self.agents.iter().map(|a| a.model.name.as_str()).chain(
                    self.types
                        .iter()
                        .filter(|t| matches!(t.kind, model::TypeKind::Enum { .. }))
                        .map(|t| t.name.as_str()),
                );
                let best = closest(&qualifier.name, candidates).map(str::to_string);
                let mut d = Diagnostic::new(
                    Code::UnknownAgent,
                    format!("unknown agent `{}`", qualifier.name),
                    qualifier.span,
                    "neither an agent nor an enum of this spec set",
                );
                if let Some(best) = best {
                    d = d.with_hint(format!("did you mean `{best}`?"));
                }
                self.report(d);
                None
            }
        }
    }

    /// `A::x` or `A::E`.
    fn agent_member(
        &mut self,
        cx: &mut Cx,
        agent: AgentId,
        path: &ast::Path,
        expected: Option<Type>,
    ) -> Option<Expr> {
        let name = path.name.name.as_str();
        let info = &self.agents[agent.index()];
        match info.members.get(name).copied() {
            Some(Member::Var(var)) => self.var_ref(cx, agent, var, path),
            Some(Member::Error(error)) => {
                typed(ExprKind::Error { agent, error }, Type::Failure, path.span)
            }
            None => {
                let best = closest(name, info.members.keys().copied()).map(str::to_string);
                let agent_name = info.model.name.clone();
                let (code, what) = if expected == Some(Type::Failure) {
                    (Code::UnknownError, "error")
                } else {
                    (Code::UnknownVariable, "variable")
                };
                let mut d = Diagnostic::new(
                    code,
                    format!("the agent `{agent_name}` has no {what} `{name}`"),
                    path.name.span,
                    format!("unknown {what}"),
                )
                .with_secondary(info.model.span, format!("`{agent_name}` declared here"));
                if let Some(best) = best {
                    d = d.with_hint(format!("did you mean `{agent_name}::{best}`?"));
                }
                self.report(d);
                None
            }
        }
    }

    /// A variable read: checks visibility (E0309), constants (E0407) and marks it read.
    fn var_ref(
        &mut self,
        cx: &mut Cx,
        agent: AgentId,
        var: model::VarId,
        path: &ast::Path,
    ) -> Option<Expr> {
        let info = &self.agents[agent.index()];
        let decl = &info.model.vars[var.index()];
        if decl.kind == VarKind::Private && cx.agent != Some(agent) {
            let d = Diagnostic::new(
                Code::PrivateVariable,
                format!("`{}::{}` is private", info.model.name, decl.name),
                path.span,
                "a private variable of another agent",
            )
            .with_secondary(decl.span, "declared private here")
            .with_hint(
                "only its own agent sees a private variable: make it `readable` to share it",
            );
            self.report(d);
            return None;
        }
        if cx.place == Place::Init {
            self.not_constant(path.span);
            return None;
        }
        let ty = info.var_types[var.index()];
        self.agents[agent.index()].var_read[var.index()] = true;
        typed(ExprKind::Var { agent, var }, ty?, path.span)
    }

    fn not_constant(&mut self, span: Span) {
        self.report(
            Diagnostic::new(
                Code::NonConstantInit,
                "an initial value must be a constant",
                span,
                "not a constant",
            )
            .with_hint("use literals, enum values, operators and pure functions of them"),
        );
    }

    fn bare_name(&mut self, cx: &mut Cx, path: &ast::Path, expected: Option<Type>) -> Option<Expr> {
        let name = path.name.name.as_str();
        let span = path.span;
        if let Some(&local) = cx.locals.visible.get(name) {
            cx.locals.read[local.index()] = true;
            let ty = cx.locals.types[local.index()]?;
            return typed(ExprKind::Local(local), ty, span);
        }
        if let Some(agent) = cx.agent {
            match self.agents[agent.index()].members.get(name).copied() {
                Some(Member::Var(var)) => return self.var_ref(cx, agent, var, path),
                Some(Member::Error(error)) => {
                    return typed(ExprKind::Error { agent, error }, Type::Failure, span);
                }
                None => {}
            }
        }
        if let Some(found) = self.enum_values.get(name) {
            let pick = match found.as_slice() {
                [one] => Some(*one),
                several => several
                    .iter()
                    .find(|(t, _)| expected == Some(Type::Named(*t)))
                    .copied(),
            };
            if let Some((ty, value)) = pick {
                return typed(ExprKind::EnumValue { ty, value }, Type::Named(ty), span);
            }
            let names: Vec<String> = found
                .iter()
                .map(|(t, _)| format!("`{}::{name}`", self.types[t.index()].name))
                .collect();
            self.report(
                Diagnostic::new(
                    Code::UnknownName,
                    format!("`{name}` is a value of several enums"),
                    span,
                    "ambiguous",
                )
                .with_hint(format!("qualify it: {}", names.join(" or "))),
            );
            return None;
        }
        if cx.place == Place::Rule {
            return self.rule_var(cx, path, expected);
        }
        if expected == Some(Type::Failure) {
            self.unknown_own_error(cx, path);
        } else {
            self.unknown_name(cx, path);
        }
        None
    }

    fn rule_var(&mut self, cx: &mut Cx, path: &ast::Path, expected: Option<Type>) -> Option<Expr> {
        let name = &path.name.name;
        let index = match cx.rule_vars.iter().position(|v| &v.name == name) {
            Some(index) => index,
            None => {
                cx.rule_vars.push(RuleVar {
                    name: name.clone(),
                    ty: None,
                    span: path.span,
                    reported: false,
                });
                cx.rule_vars.len() - 1
            }
        };
        let var = &mut cx.rule_vars[index];
        if var.ty.is_none() {
            var.ty = expected;
        }
        let Some(ty) = var.ty else {
            if !self.muted && !var.reported {
                var.reported = true;
                let d = Diagnostic::new(
                    Code::UntypedRuleVariable,
                    format!("the type of the rule variable `{name}` cannot be inferred"),
                    var.span,
                    "a logic variable of this rule",
                )
                .with_hint(
                    "use it as an argument of a function or compare it with a typed value; orders on numbers are builtin already",
                );
                self.report(d);
            }
            return None;
        };
        typed(ExprKind::Local(LocalId::from_index(index)), ty, path.span)
    }

    /// E0304 for a bare name where an error of the current agent is expected
    /// (`failure == Stuk`).
    fn unknown_own_error(&mut self, cx: &Cx, path: &ast::Path) {
        let name = path.name.name.as_str();
        let errors: Vec<&str> = cx.agent.map_or_else(Vec::new, |a| {
            let info = &self.agents[a.index()];
            info.model.errors.iter().map(|e| e.name.as_str()).collect()
        });
        let mut d = Diagnostic::new(
            Code::UnknownError,
            format!("unknown error `{name}`"),
            path.span,
            "not an error of this agent",
        );
        d = match closest(name, errors) {
            Some(best) => d.with_hint(format!("did you mean `{best}`?")),
            None => d.with_hint("another agent's error is written `A::E`"),
        };
        self.report(d);
    }

    fn unknown_name(&mut self, cx: &Cx, path: &ast::Path) {
        let name = path.name.name.as_str();
        let mut candidates: Vec<&str> = cx.locals.visible.keys().map(String::as_str).collect();
        if let Some(agent) = cx.agent {
            candidates.extend(self.agents[agent.index()].members.keys().copied());
        }
        candidates.extend(self.enum_values.keys().copied());
        candidates.sort_unstable();
        let mut hint = closest(name, candidates).map(|b| format!("did you mean `{b}`?"));
        if hint.is_none() {
            // Another agent's variable must be qualified.
            let owner = self.agents.iter().find(|a| {
                Some(&a.model.name) != cx.agent.map(|id| &self.agents[id.index()].model.name)
                    && matches!(a.members.get(name), Some(Member::Var(_)))
            });
            hint = owner.map(|a| {
                format!(
                    "to read the variable of `{0}`, write `{0}::{name}`",
                    a.model.name
                )
            });
        }
        let mut d = Diagnostic::new(
            Code::UnknownName,
            format!("unknown name `{name}`"),
            path.span,
            "not a variable, a local nor a constant in scope",
        );
        if let Some(hint) = hint {
            d = d.with_hint(hint);
        }
        self.report(d);
    }

    /// A call inside an expression: a pure function (an action or a recipe there is
    /// E0506; statements and `let` values go through [`Checker::call_target`]).
    pub(super) fn call(
        &mut self,
        cx: &mut Cx,
        callee: &ast::Path,
        args: &[ast::Expr],
        span: Span,
        stands_alone: bool,
    ) -> Option<Expr> {
        let Some(target) = self.resolve_callee(cx, callee) else {
            // Still check the arguments for what they may hide.
            for arg in args {
                self.expr(cx, arg, None);
            }
            return None;
        };
        self.call_target(cx, target, callee, args, span, stands_alone)
    }

    /// A resolved call. `stands_alone`: the call is a whole statement or a whole `let`
    /// value, the only places where an action may be called. A recipe call is never a
    /// value: statements handle it before coming here.
    pub(super) fn call_target(
        &mut self,
        cx: &mut Cx,
        target: CallTarget,
        callee: &ast::Path,
        args: &[ast::Expr],
        span: Span,
        stands_alone: bool,
    ) -> Option<Expr> {
        let broken = match target {
            CallTarget::Function(f) => self.broken.functions.contains(&f),
            CallTarget::Action(a, action) => self.broken.actions.contains(&(a, action)),
            CallTarget::Recipe(..) => false,
        };
        if broken {
            for arg in args {
                self.expr(cx, arg, None);
            }
            return None;
        }
        match target {
            CallTarget::Function(f) => {
                let function = &self.functions[f.index()];
                let (decl, ret) = (function.span, function.ret);
                let args = self.args(cx, callee, args, target, decl, span)?;
                typed(ExprKind::Call { function: f, args }, ret, span)
            }
            CallTarget::Action(agent, action) => {
                let what = &self.agents[agent.index()].model.actions[action.index()];
                let (decl, ret) = (what.span, what.ret);
                let allowed = stands_alone && !cx.place.is_pure();
                if !allowed {
                    self.impure_call("an action", callee, cx.place, decl);
                }
                let args = self.args(cx, callee, args, target, decl, span)?;
                if !allowed {
                    return None;
                }
                typed(
                    ExprKind::ActionCall {
                        agent,
                        action,
                        args,
                    },
                    ret,
                    span,
                )
            }
            CallTarget::Recipe(agent, recipe) => {
                let decl = self.agents[agent.index()].recipe_decls[recipe.index()]
                    .name
                    .span;
                self.impure_call("a recipe", callee, cx.place, decl);
                None
            }
        }
    }

    fn impure_call(&mut self, what: &str, callee: &ast::Path, place: Place, decl: Span) {
        let (message, hint) = if place.is_pure() {
            (
                format!("{what} called inside a condition"),
                "conditions and rules are pure: call only pure functions there",
            )
        } else {
            (
                format!("{what} called inside an expression"),
                "call it as a statement of the body, or as the value of a `let`",
            )
        };
        self.report(
            Diagnostic::new(
                Code::ActionInCondition,
                message,
                callee.span,
                what.to_string(),
            )
            .with_secondary(decl, "declared here")
            .with_hint(hint),
        );
    }

    /// The parameters of what a call names (a recipe takes none).
    fn params(&self, target: CallTarget) -> &[model::Param] {
        match target {
            CallTarget::Function(f) => &self.functions[f.index()].params,
            CallTarget::Action(agent, action) => {
                &self.agents[agent.index()].model.actions[action.index()].params
            }
            CallTarget::Recipe(..) => &[],
        }
    }

    /// The arguments of a call, each checked against its parameter's type (E0401 for a
    /// wrong count).
    fn args(
        &mut self,
        cx: &mut Cx,
        callee: &ast::Path,
        args: &[ast::Expr],
        target: CallTarget,
        decl: Span,
        span: Span,
    ) -> Option<Vec<Expr>> {
        let count = self.params(target).len();
        if args.len() != count {
            let plural = if count == 1 { "" } else { "s" };
            self.report(
                Diagnostic::new(
                    Code::WrongArity,
                    format!(
                        "`{}` takes {} argument{plural}, but {}",
                        callee.to_text(),
                        count,
                        given(args.len())
                    ),
                    span,
                    format!("expected {count} argument{plural}"),
                )
                .with_secondary(decl, "declared here"),
            );
            for arg in args {
                self.expr(cx, arg, None);
            }
            return None;
        }
        let mut typed_args = Vec::with_capacity(args.len());
        let mut ok = true;
        for (index, arg) in args.iter().enumerate() {
            // Looked up per argument: `expect` borrows `self` mutably, and copying the
            // types out first allocated on every call.
            let param = self.params(target)[index].ty;
            match self.expect(cx, arg, param) {
                Some(a) => typed_args.push(a),
                None => ok = false,
            }
        }
        ok.then_some(typed_args)
    }

    /// What a call names; reports E0301, E0303 and E0505 when it names nothing it may.
    pub(super) fn resolve_callee(&mut self, cx: &Cx, callee: &ast::Path) -> Option<CallTarget> {
        let name = callee.name.name.as_str();
        let agent = match &callee.qualifier {
            None => cx.agent,
            Some(q) => match self.globals.get(q.name.as_str()).copied() {
                Some(Global::Agent(a)) => Some(a),
                _ => {
                    let best = closest(&q.name, self.agents.iter().map(|a| a.model.name.as_str()))
                        .map(str::to_string);
                    let mut d = Diagnostic::new(
                        Code::UnknownAgent,
                        format!("unknown agent `{}`", q.name),
                        q.span,
                        "not an agent of this spec set",
                    );
                    if let Some(best) = best {
                        d = d.with_hint(format!("did you mean `{best}`?"));
                    }
                    self.report(d);
                    return None;
                }
            },
        };
        let own = callee.qualifier.is_none() || agent == cx.agent;
        if let Some(a) = agent {
            match self.agents[a.index()].callables.get(name).copied() {
                Some(Callable::Action(action)) if own => {
                    return Some(CallTarget::Action(a, action));
                }
                Some(Callable::Recipe(recipe)) if own => {
                    return Some(CallTarget::Recipe(a, recipe));
                }
                Some(Callable::Action(action)) => {
                    self.foreign_action(cx, callee, a, action);
                    return None;
                }
                Some(Callable::Recipe(recipe)) => {
                    let decl = self.agents[a.index()].recipe_decls[recipe.index()]
                        .name
                        .span;
                    self.report(
                        Diagnostic::new(
                            Code::UnknownFunction,
                            format!("`{}` is a recipe of another agent", callee.to_text()),
                            callee.span,
                            "not callable from here",
                        )
                        .with_secondary(decl, "declared here")
                        .with_hint("a recipe calls only recipes of its own agent; constrain the other agent instead"),
                    );
                    return None;
                }
                None => {}
            }
        }
        if callee.qualifier.is_none()
            && let Some(&Global::Function(f)) = self.globals.get(name)
        {
            return Some(CallTarget::Function(f));
        }
        if callee.qualifier.is_none() {
            // Another agent's action, named bare.
            let owner = self.agents.iter().enumerate().find_map(|(i, info)| {
                match info.callables.get(name) {
                    Some(Callable::Action(action)) if Some(AgentId::from_index(i)) != cx.agent => {
                        Some((AgentId::from_index(i), *action))
                    }
                    _ => None,
                }
            });
            if let Some((a, action)) = owner {
                self.foreign_action(cx, callee, a, action);
                return None;
            }
        }
        let mut candidates: Vec<&str> = Vec::new();
        if let Some(a) = agent {
            candidates.extend(self.agents[a.index()].callables.keys().copied());
        }
        if callee.qualifier.is_none() {
            candidates.extend(self.functions.iter().map(|f| f.name.as_str()));
        }
        candidates.sort_unstable();
        let best = closest(name, candidates).map(str::to_string);
        let mut d = Diagnostic::new(
            Code::UnknownFunction,
            format!("unknown function `{}`", callee.to_text()),
            callee.span,
            "not a function, an action nor a recipe in scope",
        );
        if let Some(best) = best {
            d = d.with_hint(format!("did you mean `{best}`?"));
        }
        self.report(d);
        None
    }

    fn foreign_action(
        &mut self,
        cx: &Cx,
        callee: &ast::Path,
        owner: AgentId,
        action: model::ActionId,
    ) {
        let info = &self.agents[owner.index()];
        let decl = info.model.actions[action.index()].span;
        let owner_name = info.model.name.clone();
        let here = cx.agent.map_or_else(
            || "this file".to_string(),
            |a| format!("`{}`", self.agents[a.index()].model.name),
        );
        self.report(
            Diagnostic::new(
                Code::ForeignAction,
                format!("`{}` is an action of `{owner_name}`, called from {here}", callee.name.name),
                callee.span,
                "an action of another agent",
            )
            .with_secondary(decl, format!("declared by `{owner_name}` here"))
            .with_hint(format!(
                "only `{owner_name}`'s recipes call its actions: constrain one of its variables instead"
            )),
        );
    }
}

/// What a call resolved to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum CallTarget {
    Function(model::FunctionId),
    Action(AgentId, model::ActionId),
    Recipe(AgentId, model::RecipeId),
}
