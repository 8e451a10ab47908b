//! Names: what a name in an expression denotes (LANGUAGE.md §3, §5, §6), and the
//! diagnostics of the names that denote nothing.
//!
//! A bare name is looked up nearest first: a local of the recipe, a member of the
//! current agent, an enum value (named by its enum when the context expects one), and in
//! a rule a logic variable; a qualified one `Q::x` by its qualifier, an agent or an enum.
//! Every unknown name gets its "did you mean" from [`nearest`], over the candidates of
//! the scope it was looked up in; the unknown agent is reported here alone
//! ([`Checker::unknown_agent`]), for calls and `set` too. Struct fields (`e.x`) are
//! names too, resolved against the struct's type.

use roar_logic::names::nearest;

use crate::diagnostics::{Code, Diagnostic, Span};
use crate::model::{self, AgentId, Expr, ExprKind, LocalId, Type, VarKind};
use crate::syntax::ast;

use super::super::{Checker, Global, Member};
use super::{Cx, Place, RuleVar, typed};

impl<'a> Checker<'a> {
    pub(super) fn field(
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
                nearest(&field.name, fields.iter().map(|f| f.name.as_str())).map(|b| b.to_string());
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

    /// `point { x = 1.0, y = 2.0, z = 0.0 }`: every field of the struct, each once, in
    /// any order (E0409 at the missing or repeated field, E0306 at an unknown one); the
    /// model holds the values in the struct's declaration order.
    pub(super) fn struct_literal(
        &mut self,
        cx: &mut Cx,
        ty: &ast::Ident,
        names: &[ast::Ident],
        values: &[ast::Expr],
        span: Span,
    ) -> Option<Expr> {
        let resolved = match self.globals.get(ty.name.as_str()).copied() {
            Some(Global::Type(id)) => Some(id),
            _ => {
                self.resolve_type(ty)?;
                None
            }
        };
        let fields = resolved.and_then(|id| match &self.types[id.index()].kind {
            model::TypeKind::Struct { fields } => Some((id, fields.clone())),
            _ => None,
        });
        let Some((id, fields)) = fields else {
            self.report(
                Diagnostic::new(
                    Code::StructLiteral,
                    format!(
                        "`{}` is not a struct: it has no literal with fields",
                        ty.name
                    ),
                    ty.span,
                    "not a struct",
                )
                .with_hint("a literal `T { f = e, ... }` builds a value of a struct `T`"),
            );
            for value in values {
                self.expr(cx, value, None);
            }
            return None;
        };
        let mut given: Vec<Option<(Span, Expr)>> = vec![None; fields.len()];
        let mut complete = true;
        // An unknown field is most often a misspelt one: it is the one report.
        let mut misspelt = false;
        for (name, value) in names.iter().zip(values) {
            let Some(index) = fields.iter().position(|f| f.name == name.name) else {
                let best =
                    nearest(&name.name, fields.iter().map(|f| f.name.as_str())).map(str::to_string);
                let mut d = Diagnostic::new(
                    Code::UnknownStructField,
                    format!("the struct `{}` has no field `{}`", ty.name, name.name),
                    name.span,
                    "unknown field",
                );
                if let Some(best) = best {
                    d = d.with_hint(format!("did you mean `{best}`?"));
                }
                self.report(d);
                self.expr(cx, value, None);
                complete = false;
                misspelt = true;
                continue;
            };
            if let Some((first, _)) = &given[index] {
                let first = *first;
                self.report(
                    Diagnostic::new(
                        Code::StructLiteral,
                        format!("the field `{}` is given twice", name.name),
                        name.span,
                        "given again here",
                    )
                    .with_secondary(first, "first given here")
                    .with_hint("give each field once"),
                );
                self.expr(cx, value, None);
                complete = false;
                continue;
            }
            let field = model::FieldId::from_index(index);
            if self.broken.fields.contains(&(id, field)) {
                self.expr(cx, value, None);
                complete = false;
                continue;
            }
            match self.expect(cx, value, fields[index].ty) {
                Some(v) => given[index] = Some((name.span, v)),
                None => complete = false,
            }
        }
        let missing: Vec<&model::Field> = fields
            .iter()
            .zip(&given)
            .filter(|(f, g)| g.is_none() && !names.iter().any(|n| n.name == f.name))
            .map(|(f, _)| f)
            .collect();
        if let Some(first) = missing.first().filter(|_| !misspelt) {
            let list: Vec<String> = missing.iter().map(|f| format!("`{}`", f.name)).collect();
            let (noun, verb) = if missing.len() == 1 {
                ("field", "is")
            } else {
                ("fields", "are")
            };
            self.report(
                Diagnostic::new(
                    Code::StructLiteral,
                    format!(
                        "the {noun} {} of `{}` {verb} missing",
                        list.join(", "),
                        ty.name
                    ),
                    span,
                    format!("no {}", list.join(", ")),
                )
                .with_secondary(first.span, "declared here")
                .with_hint("a struct literal gives every field of its struct"),
            );
            return None;
        }
        if !complete {
            return None;
        }
        let values = given
            .into_iter()
            .map(|g| g.map(|(_, v)| v))
            .collect::<Option<Vec<_>>>()?;
        typed(
            ExprKind::StructLit {
                ty: id,
                fields: values,
            },
            Type::Named(id),
            span,
        )
    }

    /// A value named by a path: a local, a variable, an error, an enum value, or in a
    /// rule a logic variable.
    pub(super) fn path(
        &mut self,
        cx: &mut Cx,
        path: &ast::Path,
        expected: Option<Type>,
    ) -> Option<Expr> {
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
                        let best = nearest(name, values.iter().map(|v| v.name.as_str()));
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
                self.unknown_agent(qualifier, Qualifier::AgentOrEnum);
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
                let best = nearest(name, info.members.keys().copied()).map(str::to_string);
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
        d = match nearest(name, errors) {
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
        let mut hint = nearest(name, candidates).map(|b| format!("did you mean `{b}`?"));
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

    /// E0301: a qualifier `Q::` that names no agent of the spec set (nor an enum, where
    /// it qualifies a value). The one place this diagnostic is built: calls, `set` and
    /// values all report it here, with the closest name that `Q::` could have meant.
    pub(in crate::check) fn unknown_agent(&mut self, qualifier: &ast::Ident, may_name: Qualifier) {
        let agents = self.agents.iter().map(|a| a.model.name.as_str());
        let enums = self
            .types
            .iter()
            .filter(|t| {
                may_name == Qualifier::AgentOrEnum && matches!(t.kind, model::TypeKind::Enum { .. })
            })
            .map(|t| t.name.as_str());
        let best = nearest(&qualifier.name, agents.chain(enums)).map(str::to_string);
        let label = match may_name {
            Qualifier::Agent => "not an agent of this spec set",
            Qualifier::AgentOrEnum => "neither an agent nor an enum of this spec set",
        };
        let mut d = Diagnostic::new(
            Code::UnknownAgent,
            format!("unknown agent `{}`", qualifier.name),
            qualifier.span,
            label,
        );
        if let Some(best) = best {
            d = d.with_hint(format!("did you mean `{best}`?"));
        }
        self.report(d);
    }
}

/// What the qualifier of `Q::x` may name where it is written: an agent (a call's
/// `A::f`, a `set`'s `A::v`) or, in a value, also an enum (`mode::flat`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(in crate::check) enum Qualifier {
    Agent,
    AgentOrEnum,
}
