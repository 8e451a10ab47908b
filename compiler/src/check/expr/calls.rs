//! Calls: what `f(...)` names, whether it may be called where it stands, and its
//! arguments checked against the parameters (LANGUAGE.md §4, §7).
//!
//! Resolution ([`Checker::resolve_callee`]) is shared by calls inside expressions and by
//! the statements of a body, which handle recipe calls themselves; checking
//! ([`Checker::call_target`]) then knows whether the call stands alone, the only place an
//! action may be called. Calls are checked in place: a call's arguments are typed
//! against its parameters one by one, with no copy of the signature.

use roar_logic::names::nearest;

use crate::diagnostics::{Code, Diagnostic, Span};
use crate::model::{self, AgentId, Expr, ExprKind};
use crate::syntax::ast;

use super::super::{Callable, Checker, Global};
use super::{Cx, Place, Qualifier, given, typed};

impl<'a> Checker<'a> {
    /// A call inside an expression: a pure function (an action or a recipe there is
    /// E0506; statements and `let` values go through [`Checker::call_target`]).
    pub(in crate::check) fn call(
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
    pub(in crate::check) fn call_target(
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
    pub(in crate::check) fn resolve_callee(
        &mut self,
        cx: &Cx,
        callee: &ast::Path,
    ) -> Option<CallTarget> {
        let name = callee.name.name.as_str();
        let agent = match &callee.qualifier {
            None => cx.agent,
            Some(q) => match self.globals.get(q.name.as_str()).copied() {
                Some(Global::Agent(a)) => Some(a),
                _ => {
                    self.unknown_agent(q, Qualifier::Agent);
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
        let best = nearest(name, candidates).map(str::to_string);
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
pub(in crate::check) enum CallTarget {
    Function(model::FunctionId),
    Action(AgentId, model::ActionId),
    Recipe(AgentId, model::RecipeId),
}
