//! The items of an agent: initial values, task conditions, recipe conditions and
//! bodies (LANGUAGE.md §5, §7, §8).
//!
//! Statement lists are walked by iteration; only expressions recurse. What later
//! analyses need from a recipe (the recipes it calls, the agents its constraints name,
//! whether its `Post` typed completely) is collected into [`CheckedRecipe`] on the way.

use roar_logic::names::nearest;

use crate::diagnostics::{Code, Diagnostic, Span};
use crate::model::{
    self, AgentId, ConstraintKind, Expr, ExprKind, LocalId, RecipeId, StmtKind, TaskId, Type,
};
use crate::syntax::ast;

use super::analysis::Edge;
use super::expr::{CallTarget, Cx, Place, Qualifier};
use super::{Checker, Global, Member};

/// A recipe as the body pass leaves it for `finish`.
pub(super) struct CheckedRecipe {
    /// `task = name`, resolved; `Some(None)` when the name did not resolve (reported).
    pub explicit_task: Option<Option<TaskId>>,
    pub pre: Vec<Expr>,
    pub post: Vec<Expr>,
    /// Every `Post` condition typed (else task matching would only add noise).
    pub post_complete: bool,
    pub body: Vec<model::Stmt>,
    pub end: Vec<model::Stmt>,
    pub locals: Vec<model::Local>,
    /// How many of `locals` are its task's parameters.
    pub params: usize,
    /// The recipes it calls, with where.
    pub calls: Vec<Edge>,
    /// The other agents its own constraints name, sorted, without duplicates.
    pub constrains: Vec<AgentId>,
}

/// A conjunction of conditions, and whether every one of them typed.
pub(super) struct Conditions {
    pub conds: Vec<Expr>,
    pub complete: bool,
}

/// Calls `f` on every agent whose variable `e` names, left to right.
pub(super) fn named_agents(e: &Expr, f: &mut impl FnMut(AgentId)) {
    e.walk(&mut |sub| {
        if let ExprKind::Var { agent, .. } = &sub.kind {
            f(*agent);
        }
    });
}

/// What a recipe's statements accumulate.
#[derive(Default)]
struct RecipeState {
    calls: Vec<Edge>,
    constrains: Vec<AgentId>,
}

impl<'a> Checker<'a> {
    /// Pass 3: every expression of every item.
    pub(super) fn check_items(&mut self) {
        for index in 0..self.agents.len() {
            let agent = AgentId::from_index(index);
            self.check_inits(agent);
            self.check_tasks(agent);
            self.check_recipes(agent);
        }
        for (agent, block) in self.rule_blocks.clone() {
            self.check_rules(agent, block);
        }
    }

    fn check_inits(&mut self, agent: AgentId) {
        for index in 0..self.agents[agent.index()].var_decls.len() {
            let decl = self.agents[agent.index()].var_decls[index];
            let (Some(init), Some(ty)) = (&decl.init, self.agents[agent.index()].var_types[index])
            else {
                continue;
            };
            let mut cx = Cx::new(Some(agent), Place::Init);
            let value = self.expect(&mut cx, init, ty);
            self.agents[agent.index()].model.vars[index].init = value;
        }
    }

    /// A condition block: each condition a `bool`, pure, seeing the locals of `cx`
    /// (a task's parameters, or none).
    fn conditions(&mut self, cx: &mut Cx, block: &ast::CondBlock) -> Conditions {
        let mut conds = Vec::with_capacity(block.conds.len());
        let mut complete = true;
        for cond in &block.conds {
            match self.expect(cx, cond, Type::Bool) {
                Some(c) => conds.push(c),
                None => complete = false,
            }
        }
        Conditions { conds, complete }
    }

    fn check_tasks(&mut self, agent: AgentId) {
        for index in 0..self.agents[agent.index()].task_decls.len() {
            let decl = self.agents[agent.index()].task_decls[index];
            let params = self.task_params(agent, decl);
            let condition = Place::Condition {
                failure_allowed: false,
            };
            let mut cx = Cx::new(Some(agent), condition);
            cx.locals = params.clone();
            let pre = self.conditions(&mut cx, &decl.pre);
            let post = self.conditions(&mut cx, &decl.post);
            if post.complete {
                self.unbound_params(decl, &params, &post.conds);
            }
            let info = &mut self.agents[agent.index()];
            info.task_post_complete.push(post.complete);
            info.task_params.push(params.clone());
            let task = &mut info.model.tasks[index];
            task.params = params.all;
            task.pre = pre.conds;
            task.post = post.conds;
        }
    }

    /// A task's parameters as locals: each type resolved (E0302), each name given
    /// once (E0307) and none named like a variable of the agent (E0514), which the
    /// parameter would hide in the task's conditions and its recipes. A parameter
    /// reported is left out, so that its uses are unknown names no more than once.
    fn task_params(&mut self, agent: AgentId, decl: &ast::Task) -> super::expr::Locals {
        let mut locals = super::expr::Locals::default();
        for param in &decl.params {
            let ty = self.resolve_type(&param.ty);
            let name = param.name.name.as_str();
            if let Some(&first) = locals.visible.get(name) {
                let span = locals.all[first.index()].span;
                self.duplicate("parameter", &param.name, span);
                continue;
            }
            let info = &self.agents[agent.index()];
            if let Some(Member::Var(var)) = info.members.get(name) {
                let var = &info.model.vars[var.index()];
                let d = Diagnostic::new(
                    Code::ParameterShadowsVariable,
                    format!(
                        "the parameter `{name}` of task `{}` is named like a variable of `{}`",
                        decl.name.name, info.model.name
                    ),
                    param.name.span,
                    "hides the variable",
                )
                .with_secondary(var.span, "the variable declared here")
                .with_hint("give the parameter another name");
                self.report(d);
                continue;
            }
            let local = LocalId::from_index(locals.all.len());
            locals.all.push(model::Local {
                name: name.to_owned(),
                ty: ty.unwrap_or(Type::Bool),
                span: param.name.span,
            });
            locals.types.push(ty);
            // A parameter is an input of the recipes: never reported unread.
            locals.read.push(true);
            locals.visible.insert(name.to_owned(), local);
        }
        locals
    }

    /// E0513 for each parameter that no post-condition mentions where matching a goal
    /// against the post can bind it: an argument of a function, or a side of a
    /// comparison (`distance(current, p) < tolerance`, `target == p`). Elsewhere (`p.x
    /// < 1.0`, `-p > 0`, or nowhere) no goal atom gives the parameter a value.
    fn unbound_params(&mut self, decl: &ast::Task, params: &super::expr::Locals, post: &[Expr]) {
        let mut bound = vec![false; params.all.len()];
        let mut mark = |e: &Expr| {
            if let ExprKind::Local(l) = e.kind
                && let Some(slot) = bound.get_mut(l.index())
            {
                *slot = true;
            }
        };
        for cond in post {
            cond.walk(&mut |e| match &e.kind {
                ExprKind::Call { args, .. } => args.iter().for_each(&mut mark),
                ExprKind::Binary { op, lhs, rhs } if op.is_comparison() => {
                    mark(lhs);
                    mark(rhs);
                }
                _ => {}
            });
        }
        for (local, bound) in params.all.iter().zip(bound) {
            if bound {
                continue;
            }
            let d = Diagnostic::new(
                Code::ParameterNotBound,
                format!(
                    "the parameter `{}` of task `{}` is never bound by its post",
                    local.name, decl.name.name
                ),
                local.span,
                "no goal can give it a value",
            )
            .with_secondary(decl.post.span, "the post that should bind it")
            .with_hint(format!(
                "a goal binds a parameter by matching the post: write `{}` there as an argument of a function or a side of a comparison, as in `target == {}`",
                local.name, local.name
            ));
            self.report(d);
        }
    }

    fn check_recipes(&mut self, agent: AgentId) {
        for index in 0..self.agents[agent.index()].recipe_decls.len() {
            let decl = self.agents[agent.index()].recipe_decls[index];
            let checked = self.check_recipe(agent, decl);
            self.agents[agent.index()].recipes.push(Some(checked));
        }
    }

    fn check_recipe(&mut self, agent: AgentId, decl: &ast::Recipe) -> CheckedRecipe {
        let explicit_task = decl.task.as_ref().map(|name| self.task_named(agent, name));
        // `task = goto` sees the parameters of `goto` as locals, bound before it starts.
        let params = match explicit_task {
            Some(Some(task)) => self.agents[agent.index()].task_params[task.index()].clone(),
            _ => super::expr::Locals::default(),
        };
        let mut cx = Cx::new(
            Some(agent),
            Place::Condition {
                failure_allowed: true,
            },
        );
        cx.locals = params.clone();
        let pre = self.conditions(&mut cx, &decl.pre);
        cx.place = Place::Condition {
            failure_allowed: false,
        };
        let post = self.conditions(&mut cx, &decl.post);
        cx.place = Place::Body;
        let mut state = RecipeState::default();
        let body = self.block(&mut cx, &decl.body.stmts, &mut state);
        // The end block runs however the body ended, maybe before any `let` of it; the
        // parameters were bound before the body started.
        cx.locals.visible = params.visible.clone();
        let end = match &decl.end {
            Some(end) => self.block(&mut cx, &end.stmts, &mut state),
            None => Vec::new(),
        };
        self.unused_locals(&cx);
        state.constrains.sort_unstable();
        state.constrains.dedup();
        CheckedRecipe {
            explicit_task,
            pre: pre.conds,
            post: post.conds,
            post_complete: post.complete,
            body,
            end,
            locals: cx.locals.all,
            params: params.all.len(),
            calls: state.calls,
            constrains: state.constrains,
        }
    }

    /// `task = name`: E0308 when the agent has no such task.
    fn task_named(&mut self, agent: AgentId, name: &ast::Ident) -> Option<TaskId> {
        let info = &self.agents[agent.index()];
        if let Some(&id) = info.task_names.get(name.name.as_str()) {
            return Some(id);
        }
        let best = nearest(&name.name, info.model.tasks.iter().map(|t| t.name.as_str()));
        let mut d = Diagnostic::new(
            Code::UnknownTask,
            format!(
                "the agent `{}` has no task `{}`",
                info.model.name, name.name
            ),
            name.span,
            "unknown task",
        );
        if let Some(best) = best {
            d = d.with_hint(format!("did you mean `{best}`?"));
        }
        self.report(d);
        None
    }

    /// W0001 for the locals nothing reads (a name starting with `_` says it is meant).
    fn unused_locals(&mut self, cx: &Cx) {
        for (local, read) in cx.locals.all.iter().zip(&cx.locals.read) {
            if !read && !local.name.starts_with('_') {
                self.report(
                    Diagnostic::new(
                        Code::UnusedVariable,
                        format!("the local `{}` is never read", local.name),
                        local.span,
                        "never read",
                    )
                    .with_hint(format!(
                        "use the statement alone, or name it `_{}` if this is intended",
                        local.name
                    )),
                );
            }
        }
    }

    fn block(
        &mut self,
        cx: &mut Cx,
        stmts: &[ast::Stmt],
        state: &mut RecipeState,
    ) -> Vec<model::Stmt> {
        let mut out = Vec::with_capacity(stmts.len());
        for stmt in stmts {
            let kind = self.stmt(cx, stmt, state);
            let within = match &stmt.within {
                Some(w) => match self.within(cx, stmt, kind.as_ref(), w) {
                    Some(bound) => Some(bound),
                    None => continue,
                },
                None => None,
            };
            if let Some(kind) = kind {
                out.push(model::Stmt {
                    kind,
                    span: stmt.span,
                    within,
                });
            }
        }
        out
    }

    /// The `n` of `retry (n)`: an `int` (E0411 otherwise).
    fn retry_count(&mut self, cx: &mut Cx, count: &ast::Expr) -> Option<Expr> {
        let value = self.expr(cx, count, Some(Type::Int))?;
        if value.ty != Type::Int {
            let found = self.type_name(value.ty);
            self.report(
                Diagnostic::new(
                    Code::RetryCountNotInt,
                    format!("a `retry` count is an `int`, found `{found}`"),
                    count.span,
                    format!("this is `{found}`"),
                )
                .with_hint("`retry (n)` runs its block at most `n` times: write a whole number"),
            );
            return None;
        }
        Some(value)
    }

    /// A block inside a statement: its locals are visible to the end of it only.
    fn nested_block(
        &mut self,
        cx: &mut Cx,
        stmts: &[ast::Stmt],
        state: &mut RecipeState,
    ) -> Vec<model::Stmt> {
        let outer = cx.locals.visible.clone();
        let block = self.block(cx, stmts, state);
        cx.locals.visible = outer;
        block
    }

    /// `s within b`: E0511 unless `s` waits for something, E0410 unless `b` is a
    /// `double`. `None` when either was reported.
    fn within(
        &mut self,
        cx: &mut Cx,
        stmt: &ast::Stmt,
        kind: Option<&StmtKind>,
        within: &ast::Within,
    ) -> Option<Expr> {
        let waits = |e: &Expr| match &e.kind {
            ExprKind::Constraint(c) => c.kind != ConstraintKind::Assert,
            ExprKind::ActionCall { .. } => true,
            _ => false,
        };
        let allowed = match kind {
            // Already reported: stay silent about the statement.
            None => true,
            Some(StmtKind::Constraint(c)) => c.kind != ConstraintKind::Assert,
            Some(
                StmtKind::Wait(_)
                | StmtKind::RecipeCall(_)
                | StmtKind::While { .. }
                | StmtKind::Retry { .. }
                | StmtKind::Parallel(_),
            ) => true,
            Some(StmtKind::Call(e) | StmtKind::Let { value: e, .. }) => waits(e),
            Some(
                StmtKind::Abort(_) | StmtKind::Set { .. } | StmtKind::Fail(_) | StmtKind::If { .. },
            ) => false,
        };
        let bound = self.within_bound(cx, &within.bound);
        if !allowed {
            self.report(
                Diagnostic::new(
                    Code::WithinNotAllowed,
                    "`within` bounds a statement that waits, and this one does not",
                    within.span,
                    "nothing to bound",
                )
                .with_secondary(stmt.span, "this statement ends at once")
                .with_hint(
                    "`within` follows a `make`, `ensure` or `wait`, an action call or a recipe call (bare or as the value of a `let`)",
                ),
            );
            return None;
        }
        bound
    }

    fn stmt(&mut self, cx: &mut Cx, stmt: &ast::Stmt, state: &mut RecipeState) -> Option<StmtKind> {
        match &stmt.kind {
            ast::StmtKind::Expr(e) => self.expr_stmt(cx, e, state),
            ast::StmtKind::Abort(e) => {
                let value = self.expr(cx, e, Some(Type::Identifier))?;
                if value.ty != Type::Identifier {
                    let found = self.type_name(value.ty);
                    self.report(
                        Diagnostic::new(
                            Code::AbortNonIdentifier,
                            format!("`abort` needs an `identifier`, found `{found}`"),
                            e.span,
                            format!("this is `{found}`"),
                        )
                        .with_hint("abort what `ensure` or `assert` returned: `let id = ensure(p)` then `abort id`"),
                    );
                    return None;
                }
                Some(StmtKind::Abort(value))
            }
            ast::StmtKind::Let { name, value } => self.let_stmt(cx, name, value, state),
            ast::StmtKind::Set { target, value } => self.set_stmt(cx, target, value),
            ast::StmtKind::Fail(path) => self.fail_stmt(cx, path).map(StmtKind::Fail),
            ast::StmtKind::If {
                cond,
                then,
                otherwise,
            } => {
                let cond = self.expect(cx, cond, Type::Bool);
                let then = self.nested_block(cx, then, state);
                let otherwise = self.nested_block(cx, otherwise, state);
                Some(StmtKind::If {
                    cond: cond?,
                    then,
                    otherwise,
                })
            }
            ast::StmtKind::While { cond, body } => {
                let cond = self.expect(cx, cond, Type::Bool);
                let body = self.nested_block(cx, body, state);
                Some(StmtKind::While { cond: cond?, body })
            }
            ast::StmtKind::Retry { count, body } => {
                let count = self.retry_count(cx, count);
                let body = self.nested_block(cx, body, state);
                Some(StmtKind::Retry {
                    count: count?,
                    body,
                })
            }
            ast::StmtKind::Parallel { keyword, branches } => {
                // Each branch a block of its own: a `let` in one is not seen by another.
                let mut checked = Vec::with_capacity(branches.len());
                for branch in branches {
                    checked.extend(self.nested_block(cx, std::slice::from_ref(branch), state));
                }
                if branches.is_empty() {
                    self.report(
                        Diagnostic::new(
                            Code::EmptyParallel,
                            "a `parallel` block without branches",
                            *keyword,
                            "nothing to run",
                        )
                        .with_hint(
                            "write one statement per branch: `parallel { make (p) wait (q) }`",
                        ),
                    );
                    return None;
                }
                (checked.len() == branches.len()).then_some(StmtKind::Parallel(checked))
            }
            ast::StmtKind::Error => None,
        }
    }

    fn expr_stmt(
        &mut self,
        cx: &mut Cx,
        e: &ast::Expr,
        state: &mut RecipeState,
    ) -> Option<StmtKind> {
        match &e.kind {
            ast::ExprKind::Primitive {
                primitive: ast::Primitive::Wait,
                arg,
                ..
            } => self.condition_arg(cx, arg).map(StmtKind::Wait),
            ast::ExprKind::Primitive { primitive, arg, .. } => self
                .constraint(cx, *primitive, arg, state)
                .map(StmtKind::Constraint),
            ast::ExprKind::Call { callee, args } => {
                let target = self.resolve_callee(cx, callee);
                match target {
                    Some(CallTarget::Recipe(_, recipe)) => {
                        self.recipe_call(cx, callee, recipe, args, e.span, state)
                    }
                    Some(target) => self
                        .call_target(cx, target, callee, args, e.span, true)
                        .map(StmtKind::Call),
                    None => {
                        for arg in args {
                            self.expr(cx, arg, None);
                        }
                        None
                    }
                }
            }
            // The grammar accepts no other expression as a statement; check it anyway.
            _ => {
                self.expr(cx, e, None);
                None
            }
        }
    }

    fn recipe_call(
        &mut self,
        cx: &mut Cx,
        callee: &ast::Path,
        recipe: RecipeId,
        args: &[ast::Expr],
        span: Span,
        state: &mut RecipeState,
    ) -> Option<StmtKind> {
        if !args.is_empty() {
            let decl = self.agents[cx.agent?.index()].recipe_decls[recipe.index()]
                .name
                .span;
            self.report(
                Diagnostic::new(
                    Code::WrongArity,
                    format!(
                        "the recipe `{}` takes no argument, but {}",
                        callee.name.name,
                        super::expr::given(args.len())
                    ),
                    span,
                    "expected no argument",
                )
                .with_secondary(decl, "declared here"),
            );
            return None;
        }
        state.calls.push(Edge {
            target: recipe.index(),
            span: callee.span,
        });
        Some(StmtKind::RecipeCall(recipe))
    }

    /// The argument of `wait`, `make`, `ensure` or `assert`: a pure `bool` condition.
    fn condition_arg(&mut self, cx: &mut Cx, arg: &ast::Expr) -> Option<Expr> {
        let saved = cx.place;
        cx.place = Place::Condition {
            failure_allowed: false,
        };
        let cond = self.expect(cx, arg, Type::Bool);
        cx.place = saved;
        cond
    }

    /// `make`, `ensure` or `assert`: its target computed as LANGUAGE.md §8 says.
    fn constraint(
        &mut self,
        cx: &mut Cx,
        primitive: ast::Primitive,
        arg: &ast::Expr,
        state: &mut RecipeState,
    ) -> Option<model::Constraint> {
        let kind = match primitive {
            ast::Primitive::Make => ConstraintKind::Make,
            ast::Primitive::Ensure => ConstraintKind::Ensure,
            ast::Primitive::Assert => ConstraintKind::Assert,
            ast::Primitive::Wait => return None,
        };
        let cond = self.condition_arg(cx, arg)?;
        let own = cx.agent;
        let mut names_var = false;
        let mut target = None;
        named_agents(&cond, &mut |agent| {
            names_var = true;
            if Some(agent) != own {
                target = target.or(Some(agent));
                state.constrains.push(agent);
            }
        });
        if !names_var {
            self.report(
                Diagnostic::new(
                    Code::ConstraintWithoutTarget,
                    format!("`{}` of a constraint without a target", primitive.as_str()),
                    arg.span,
                    "names no agent variable",
                )
                .with_hint(
                    "a constraint asks an agent to make its variables satisfy it: name one (`B::x`, or a variable of this agent); to wait for a condition, use `wait`",
                ),
            );
            return None;
        }
        Some(model::Constraint { kind, target, cond })
    }

    fn let_stmt(
        &mut self,
        cx: &mut Cx,
        name: &ast::Ident,
        value: &ast::Expr,
        state: &mut RecipeState,
    ) -> Option<StmtKind> {
        let shadowed_local = cx.locals.visible.get(name.name.as_str()).copied();
        let shadowed = match shadowed_local {
            Some(local) => Some((cx.locals.all[local.index()].span, "local")),
            None => cx.agent.and_then(|agent| {
                let info = &self.agents[agent.index()];
                match info.members.get(name.name.as_str()) {
                    Some(Member::Var(var)) => Some((info.model.vars[var.index()].span, "variable")),
                    _ => None,
                }
            }),
        };
        if let Some((span, what)) = shadowed {
            self.report(
                Diagnostic::new(
                    Code::LetShadowing,
                    format!("`let {}` shadows a {what}", name.name),
                    name.span,
                    format!("shadows the {what}"),
                )
                .with_secondary(span, format!("the {what} declared here"))
                .with_hint("give the local another name"),
            );
        }
        let value = self.let_value(cx, value, state);
        let local = LocalId::from_index(cx.locals.all.len());
        cx.locals.all.push(model::Local {
            name: name.name.clone(),
            ty: value.as_ref().map_or(Type::Bool, |v| v.ty),
            span: name.span,
        });
        cx.locals.types.push(value.as_ref().map(|v| v.ty));
        // A shadowing `let` or a value in error was reported: the local counts as read,
        // so that one mistake gives one report (and a shadowing name keeps its meaning).
        cx.locals.read.push(shadowed.is_some() || value.is_none());
        if shadowed.is_none() {
            cx.locals.visible.insert(name.name.clone(), local);
        }
        Some(StmtKind::Let {
            local,
            value: value?,
        })
    }

    /// The value of a `let`: an expression, a constraint or an action call.
    fn let_value(
        &mut self,
        cx: &mut Cx,
        value: &ast::Expr,
        state: &mut RecipeState,
    ) -> Option<Expr> {
        match &value.kind {
            ast::ExprKind::Primitive {
                primitive: ast::Primitive::Wait,
                keyword,
                arg,
            } => {
                self.report(
                    Diagnostic::new(
                        Code::PrimitiveInExpression,
                        "`wait` has no value",
                        *keyword,
                        "used as the value of a `let`",
                    )
                    .with_hint("write `wait (p)` as a statement of its own"),
                );
                self.condition_arg(cx, arg);
                None
            }
            ast::ExprKind::Primitive { primitive, arg, .. } => {
                let constraint = self.constraint(cx, *primitive, arg, state)?;
                let ty = match constraint.kind {
                    ConstraintKind::Make => Type::Bool,
                    ConstraintKind::Ensure | ConstraintKind::Assert => Type::Identifier,
                };
                Some(Expr {
                    kind: ExprKind::Constraint(Box::new(constraint)),
                    ty,
                    span: value.span,
                })
            }
            ast::ExprKind::Call { callee, args } => self.call(cx, callee, args, value.span, true),
            _ => self.expr(cx, value, None),
        }
    }

    fn set_stmt(&mut self, cx: &mut Cx, target: &ast::Path, value: &ast::Expr) -> Option<StmtKind> {
        let var = self.set_target(cx, target);
        let Some((agent, var)) = var else {
            self.expr(cx, value, None);
            return None;
        };
        let ty = self.agents[agent.index()].var_types[var.index()];
        let value = match ty {
            Some(ty) => self.expect(cx, value, ty)?,
            None => {
                self.expr(cx, value, None);
                return None;
            }
        };
        Some(StmtKind::Set { var, value })
    }

    /// The variable `set` assigns: one of the agent's own (E0500, E0510, E0310).
    fn set_target(&mut self, cx: &Cx, target: &ast::Path) -> Option<(AgentId, model::VarId)> {
        let own = cx.agent?;
        let text = target.to_text();
        if let Some(q) = &target.qualifier {
            match self.globals.get(q.name.as_str()).copied() {
                Some(Global::Agent(a)) if a == own => {}
                Some(Global::Agent(_)) => {
                    self.report(
                        Diagnostic::new(
                            Code::SetForeignVariable,
                            format!("`set` on `{text}`, a variable of another agent"),
                            target.span,
                            "not a variable of this agent",
                        )
                        .with_hint(format!(
                            "agents never write each other's variables: constrain it, e.g. `make({text} == ...)`"
                        )),
                    );
                    return None;
                }
                Some(Global::Type(_)) => {
                    self.cannot_assign(target, "an enum value");
                    return None;
                }
                _ => {
                    self.unknown_agent(q, Qualifier::Agent);
                    return None;
                }
            }
        } else if let Some(&local) = cx.locals.visible.get(target.name.name.as_str()) {
            let decl = cx.locals.all[local.index()].span;
            self.report(
                Diagnostic::new(
                    Code::SetForeignVariable,
                    format!("`set` on `{text}`, a local"),
                    target.span,
                    "a local, not a variable of the agent",
                )
                .with_secondary(decl, "the local declared here")
                .with_hint(
                    "a local keeps the value of its `let`: `set` one of the agent's variables, or use a constraint",
                ),
            );
            return None;
        }
        let info = &self.agents[own.index()];
        match info.members.get(target.name.name.as_str()).copied() {
            Some(Member::Var(var)) => Some((own, var)),
            Some(Member::Error(_)) => {
                self.cannot_assign(target, "an error");
                None
            }
            None if target.qualifier.is_none()
                && self.enum_values.contains_key(target.name.name.as_str()) =>
            {
                self.cannot_assign(target, "an enum value");
                None
            }
            None => {
                let vars = info.model.vars.iter().map(|v| v.name.as_str());
                let best = nearest(&target.name.name, vars).map(str::to_string);
                let mut d = Diagnostic::new(
                    Code::UnknownVariable,
                    format!(
                        "the agent `{}` has no variable `{}`",
                        info.model.name, target.name.name
                    ),
                    target.name.span,
                    "unknown variable",
                );
                if let Some(best) = best {
                    d = d.with_hint(format!("did you mean `{best}`?"));
                }
                self.report(d);
                None
            }
        }
    }

    fn cannot_assign(&mut self, target: &ast::Path, what: &str) {
        self.report(Diagnostic::new(
            Code::SetReadOnly,
            format!("`{}` is {what}: it cannot be assigned", target.to_text()),
            target.span,
            "not a variable",
        ));
    }

    /// `fail(E)`: one of the agent's own errors (E0304).
    fn fail_stmt(&mut self, cx: &Cx, path: &ast::Path) -> Option<model::ErrorId> {
        let own = cx.agent?;
        let info = &self.agents[own.index()];
        let foreign = path
            .qualifier
            .as_ref()
            .is_some_and(|q| q.name != info.model.name);
        if !foreign && let Some(Member::Error(e)) = info.members.get(path.name.name.as_str()) {
            return Some(*e);
        }
        let errors = info.model.errors.iter().map(|e| e.name.as_str());
        let best = nearest(&path.name.name, errors).map(str::to_string);
        let message = if foreign {
            format!(
                "`fail` takes an error of `{}`, not `{}`",
                info.model.name,
                path.to_text()
            )
        } else {
            format!(
                "the agent `{}` has no error `{}`",
                info.model.name, path.name.name
            )
        };
        let mut d = Diagnostic::new(
            Code::UnknownError,
            message,
            path.span,
            "not an error of this agent",
        )
        .with_secondary(info.model.span, "the agent declared here");
        d = match best {
            Some(best) => d.with_hint(format!("did you mean `{best}`?")),
            None => d.with_hint("declare it in the agent's `errors`"),
        };
        self.report(d);
        None
    }
}
