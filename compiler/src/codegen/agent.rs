//! Per agent: its error enum, its action trait, its static model and its recipe bodies;
//! and the constructor that turns the user's implementations into runnable agents.
//!
//! A recipe body is an `async fn` over the runtime's `RecipeContext`, one statement per
//! spec statement (the table in `roar_runtime::context`). It takes the user's domain and
//! actions only when it uses them, so that no generated parameter is ever unused. Action
//! methods return `impl Future + Send`: recipe bodies run as tokio tasks, and the user
//! can still implement them with `async fn`.

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

use super::expr::{Prec, Site, as_result, calls_function, can_fail, reads};
use super::{CodegenError, Gen};
use crate::model::{
    Agent, AgentId, ConstraintKind, Expr, ExprKind, Recipe, Stmt, StmtKind, VarKind,
};

/// Lints that generated expressions may trip because the spec wrote them so
/// (`init == false`, `x + 0`, `goal == goal`, `while (true)`): the code mirrors the spec
/// on purpose.
fn spec_lints() -> TokenStream {
    quote!(#[allow(
        while_true,
        clippy::bool_comparison,
        clippy::eq_op,
        clippy::identity_op,
        clippy::nonminimal_bool
    )])
}

impl Gen<'_> {
    pub(super) fn agent(&self, id: AgentId) -> Result<TokenStream, CodegenError> {
        let agent = self.model.agent(id);
        let error = self.error_enum(id, agent);
        let actions = self.actions_trait(id, agent)?;
        let model = self.model_fn(id, agent)?;
        let mut recipes = Vec::new();
        for (r, recipe) in agent.recipes.iter().enumerate() {
            recipes.push(self.recipe_fns(id, r, recipe)?);
        }
        Ok(quote! { #error #actions #model #(#recipes)* })
    }

    fn has_error_enum(&self, agent: &Agent) -> bool {
        !agent.errors.is_empty() || !agent.actions.is_empty()
    }

    fn error_enum(&self, id: AgentId, agent: &Agent) -> TokenStream {
        if !self.has_error_enum(agent) {
            return quote!();
        }
        let names = &self.names.agents[id.index()];
        let name = &names.error;
        let variants = &names.error_variants;
        let spec: Vec<&String> = agent.errors.iter().map(|e| &e.name).collect();
        let full: Vec<String> = spec
            .iter()
            .map(|e| format!("{}::{e}", agent.name))
            .collect();
        // An agent without errors names none (`match` with one arm is a lint).
        let from_name = if spec.is_empty() {
            quote!(
                pub fn from_name(_name: &str) -> Option<Self> {
                    None
                }
            )
        } else {
            quote! {
                pub fn from_name(name: &str) -> Option<Self> {
                    match name {
                        #(#spec => Some(#name::#variants),)*
                        _ => None,
                    }
                }
            }
        };
        // An agent with actions and no error has an uninhabited enum: matching on it is
        // the whole body (`write_str(match *self {})` would be unreachable code).
        let (formatter, display) = if spec.is_empty() {
            (quote!(_f), quote!(match *self {}))
        } else {
            (
                quote!(f),
                quote!(f.write_str(match *self { #(#name::#variants => #full,)* })),
            )
        };
        let doc = self.doc(
            &format!(
                " The errors of `{}`, as its actions report them.",
                agent.name
            ),
            agent.span,
            &format!("agent `{}`", agent.name),
        );
        let variant_docs = agent
            .errors
            .iter()
            .map(|e| self.doc("", e.span, &format!("error `{}::{}`", agent.name, e.name)));
        quote! {
            #doc
            #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
            pub enum #name { #(#variant_docs #variants,)* }

            impl #name {
                /// The error's name in the spec, without the agent.
                pub fn name(&self) -> &'static str {
                    match *self { #(#name::#variants => #spec,)* }
                }

                /// The error the spec names `name` (without the agent), if there is one.
                #from_name
            }

            impl rt::AgentError for #name {
                fn name(&self) -> &str {
                    #name::name(self)
                }
            }

            impl ::std::fmt::Display for #name {
                fn fmt(&self, #formatter: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                    #display
                }
            }

            impl ::std::error::Error for #name {}
        }
    }

    fn actions_trait(&self, id: AgentId, agent: &Agent) -> Result<TokenStream, CodegenError> {
        if agent.actions.is_empty() {
            return Ok(quote!());
        }
        let names = &self.names.agents[id.index()];
        let (name, error) = (&names.actions_trait, &names.error);
        let mut methods = Vec::new();
        for (i, action) in agent.actions.iter().enumerate() {
            let method = &names.actions[i];
            let params = &names.action_params[i];
            let types = action
                .params
                .iter()
                .map(|p| self.rust_type(p.ty))
                .collect::<Result<Vec<_>, _>>()?;
            let ret = self.rust_type(action.ret)?;
            let doc = self.doc(
                "",
                action.span,
                &format!("action `{}` of `{}`", action.name, agent.name),
            );
            let context = &names.context;
            methods.push(quote! {
                #doc
                fn #method(&self, ctx: #context, #(#params: #types),*)
                    -> impl ::std::future::Future<Output = Result<#ret, #error>> + Send;
            });
        }
        let doc = self.doc(
            &format!(
                " The functional layer of `{}`: its actions, written by you. Each receives \
                 the agent's typed context (its variables, the call's pause and cancellation).",
                agent.name
            ),
            agent.span,
            &format!("agent `{}`", agent.name),
        );
        let context = self.action_context(id, agent)?;
        Ok(quote! {
            #context

            #doc
            pub trait #name: Send + Sync + 'static {
                #(#methods)*
            }
        })
    }

    /// The typed context of an agent's actions: a getter and a setter per variable
    /// over `rt::ActionContext`, which it derefs to (pause, cancellation).
    fn action_context(&self, id: AgentId, agent: &Agent) -> Result<TokenStream, CodegenError> {
        let names = &self.names.agents[id.index()];
        let context = &names.context;
        let mut methods = Vec::new();
        for (v, (getter, setter)) in agent.vars.iter().zip(&names.context_methods) {
            let ty = self.rust_type(v.ty)?;
            let name = &v.name;
            let what = format!("variable `{name}` of `{}`", agent.name);
            let get_doc = self.doc(&format!(" The current value of `{name}`."), v.span, &what);
            let set_doc = self.doc(
                &format!(
                    " `set {name} value`, as the calling recipe's body would: through its \
                     gate, with the same events."
                ),
                v.span,
                &what,
            );
            methods.push(quote! {
                #get_doc
                pub fn #getter(&self) -> Result<#ty, rt::value::EvalError> {
                    rt::spec::current(&self.0, #name)
                }

                #set_doc
                pub async fn #setter(&self, value: #ty) -> Result<(), rt::Failure> {
                    self.0.set(#name, value.to_value()).await
                }
            });
        }
        let doc = self.doc(
            &format!(
                " What an action of `{}` works with: its agent's variables, typed, and the \
                 call's pause and cancellation (`rt::ActionContext`, which it derefs to).",
                agent.name
            ),
            agent.span,
            &format!("agent `{}`", agent.name),
        );
        Ok(quote! {
            #doc
            #[derive(Clone)]
            pub struct #context(pub rt::ActionContext);

            impl ::std::ops::Deref for #context {
                type Target = rt::ActionContext;

                fn deref(&self) -> &rt::ActionContext {
                    &self.0
                }
            }

            impl #context {
                #(#methods)*
            }
        })
    }

    /// Whether anything in the agent's model needs the user's domain.
    fn model_uses_domain(&self, agent: &Agent) -> bool {
        let conds = agent.tasks.iter().flat_map(|t| t.pre.iter().chain(&t.post));
        let recipe_conds = agent
            .recipes
            .iter()
            .flat_map(|r| r.pre.iter().chain(&r.post));
        let inits = agent.vars.iter().filter_map(|v| v.init.as_ref());
        conds.chain(recipe_conds).chain(inits).any(calls_function)
            || agent
                .recipes
                .iter()
                .any(|r| self.block_uses(&r.body).0 || self.block_uses(&r.end).0)
    }

    /// Whether a block calls pure functions (outside terms) and actions.
    fn block_uses(&self, block: &[Stmt]) -> (bool, bool) {
        let (mut domain, mut actions) = (false, false);
        crate::model::each_stmt(block, &mut |stmt| {
            // Conditions of constraints and waits are terms: they need no domain.
            let values = match &stmt.kind {
                StmtKind::Constraint(_) | StmtKind::Wait(_) => stmt.within.iter().collect(),
                _ => stmt.exprs(),
            };
            for e in values {
                if let ExprKind::ActionCall { args, .. } = &e.kind {
                    actions = true;
                    domain |= args.iter().any(calls_function);
                } else if !matches!(e.kind, ExprKind::Constraint(_)) {
                    domain |= calls_function(e);
                }
            }
        });
        (domain, actions)
    }

    fn model_fn(&self, id: AgentId, agent: &Agent) -> Result<TokenStream, CodegenError> {
        let names = &self.names.agents[id.index()];
        let model_fn = &names.model_fn;
        let spec_name = &agent.name;
        let mut vars = Vec::new();
        for v in &agent.vars {
            let kind = match v.kind {
                VarKind::Controllable => quote!(Controllable),
                VarKind::Readable => quote!(Readable),
                VarKind::Private => quote!(Private),
            };
            let name = &v.name;
            let initial = match &v.init {
                Some(init) => {
                    let x = self.typed(init, Site::Constant)?;
                    if can_fail(&x.tokens) {
                        // An initial value without a value (an overflow, a division by
                        // zero) is the type's default, as if none were written.
                        let (x, default) = (as_result(x), self.default_value(v.ty)?);
                        quote!(rt::spec::constant(|| #x, #default).to_value())
                    } else {
                        let x = x.at(Prec::Postfix);
                        quote!(#x.to_value())
                    }
                }
                None => {
                    let value = self.default_value(v.ty)?;
                    quote!(#value.to_value())
                }
            };
            vars.push(quote!(.variable(#name, rt::VarKind::#kind, #initial)));
        }
        let mut tasks = Vec::new();
        for task in &agent.tasks {
            let name = &task.name;
            let params: Vec<String> = task.params.iter().map(|p| p.name.clone()).collect();
            let pre = task
                .pre
                .iter()
                .map(|c| self.condition_over(c, &params))
                .collect::<Result<Vec<_>, _>>()?;
            let post = task
                .post
                .iter()
                .map(|c| self.condition_over(c, &params))
                .collect::<Result<Vec<_>, _>>()?;
            tasks.push(quote!(
                .task(rt::TaskDecl::new(#name) #(.param(#params))* #(.pre(#pre))* #(.post(#post))*)
            ));
        }
        let mut recipes = Vec::new();
        for (r, recipe) in agent.recipes.iter().enumerate() {
            recipes.push(self.recipe_decl(id, r, recipe)?);
        }
        let rules = self.agent_rules(id)?;
        let errors = agent.errors.iter().map(|e| &e.name);
        let var_types = agent.vars.iter().map(|v| {
            let (var, ty) = (&v.name, self.model.type_name(v.ty));
            quote!((#var, #ty))
        });
        let uses_domain = self.model_uses_domain(agent);
        let domain_param = if uses_domain {
            quote!(domain: &::std::sync::Arc<impl Domain>,)
        } else {
            quote!()
        };
        let actions_param = if agent.actions.is_empty() {
            quote!()
        } else {
            let tr = &names.actions_trait;
            quote!(actions: &::std::sync::Arc<impl #tr>,)
        };
        let lints = spec_lints();
        let doc = self.doc(
            &format!(
                " The static model of `{spec_name}`, its recipes running on your implementations."
            ),
            agent.span,
            &format!("agent `{spec_name}`"),
        );
        Ok(quote! {
            #doc
            #lints
            pub fn #model_fn(#domain_param #actions_param) -> rt::AgentModel {
                rt::AgentModel::new(#spec_name)
                    #(#vars)*
                    #(#tasks)*
                    #(#recipes)*
                    #(#rules)*
                    #(.error(#errors))*
                    .declared(spec_vocabulary(&[#(#var_types),*]))
            }
        })
    }

    /// A condition of a task with parameters `params`, or of one of its recipes: one
    /// that reads a parameter is its term alone, the parameter a hole the runtime
    /// binds for each step (LANGUAGE.md §7.6); any other is [`Gen::condition`].
    fn condition_over(&self, c: &Expr, params: &[String]) -> Result<TokenStream, CodegenError> {
        let mut reads_param = false;
        c.walk(&mut |e| reads_param |= matches!(e.kind, ExprKind::Local(_)));
        if params.is_empty() || !reads_param {
            return self.condition(c);
        }
        let _holes = self.enter_rule(params.to_vec());
        self.term(c)
    }

    /// A condition: its term and its compiled evaluator.
    fn condition(&self, c: &Expr) -> Result<TokenStream, CodegenError> {
        let term = self.term(c)?;
        let mut vars = Vec::new();
        reads(c, &mut vars);
        let typed = self.typed(c, Site::Condition { vars: &vars })?;
        let result = as_result(typed);
        let captures = vars.iter().enumerate().map(|(i, (a, v))| {
            let slot = format_ident!("v{i}");
            let agent = self.model.agent(*a);
            let (a, v) = (&agent.name, &agent.var(*v).name);
            quote!(let #slot = rt::VarRef::new(#a, #v);)
        });
        let domain =
            calls_function(c).then(|| quote!(let domain = ::std::sync::Arc::clone(domain);));
        let scope = if vars.is_empty() && !uses_failure(c) {
            quote!(_scope)
        } else {
            quote!(scope)
        };
        let eval = quote!(move |#scope: &dyn rt::expr::Scope, _: &rt::Domain| #result);
        let captures: Vec<TokenStream> = domain.into_iter().chain(captures).collect();
        Ok(if captures.is_empty() {
            quote!(rt::Condition::compiled(#term, #eval))
        } else {
            quote!(rt::Condition::compiled(#term, { #(#captures)* #eval }))
        })
    }

    fn recipe_decl(
        &self,
        id: AgentId,
        r: usize,
        recipe: &Recipe,
    ) -> Result<TokenStream, CodegenError> {
        let names = &self.names.agents[id.index()];
        let agent = self.model.agent(id);
        let name = &recipe.name;
        let body = self.recipe_closure(&names.recipes[r], &recipe.body);
        let tasks = recipe.tasks.iter().map(|t| &agent.task(*t).name);
        let params: Vec<String> = (recipe.locals.iter().take(recipe.params))
            .map(|l| l.name.clone())
            .collect();
        let pre = recipe
            .pre
            .iter()
            .map(|c| self.condition_over(c, &params))
            .collect::<Result<Vec<_>, _>>()?;
        let post = recipe
            .post
            .iter()
            .map(|c| self.condition_over(c, &params))
            .collect::<Result<Vec<_>, _>>()?;
        let prefer = if recipe.prefer == 0 {
            quote!()
        } else {
            let p = recipe.prefer;
            quote!(.prefer(#p))
        };
        let constrains = recipe.constrains.iter().map(|a| &self.model.agent(*a).name);
        let end = if recipe.end.is_empty() {
            quote!()
        } else {
            let end = self.recipe_closure(&names.ends[r], &recipe.end);
            quote!(.end(#end))
        };
        Ok(quote! {
            .recipe(
                rt::RecipeDecl::new(#name, #body)
                    #(.implements(#tasks))*
                    #(.pre(#pre))*
                    #(.post(#post))*
                    #prefer
                    #(.constrains(#constrains))*
                    #end
            )
        })
    }

    /// `rt::recipe(...)` over the body function, handing it what it uses.
    fn recipe_closure(&self, f: &Ident, block: &[Stmt]) -> TokenStream {
        let (domain, actions) = self.block_uses(block);
        let mut captures = Vec::new();
        let mut args = Vec::new();
        if domain {
            captures.push(quote!(let domain = ::std::sync::Arc::clone(domain);));
            args.push(quote!(::std::sync::Arc::clone(&domain)));
        }
        if actions {
            captures.push(quote!(let actions = ::std::sync::Arc::clone(actions);));
            args.push(quote!(::std::sync::Arc::clone(&actions)));
        }
        let closure = quote!(move |ctx: rt::RecipeContext| #f(ctx, #(#args),*));
        if captures.is_empty() {
            quote!(rt::recipe(#closure))
        } else {
            quote!(rt::recipe({ #(#captures)* #closure }))
        }
    }

    fn recipe_fns(
        &self,
        id: AgentId,
        r: usize,
        recipe: &Recipe,
    ) -> Result<TokenStream, CodegenError> {
        let names = &self.names.agents[id.index()];
        *self.current_locals.borrow_mut() = names.locals[r].clone();
        let body = self.block_fn(
            id,
            &names.recipes[r],
            &recipe.body,
            &self.doc(
                " The body of the recipe.",
                recipe.span,
                &format!(
                    "recipe `{}` of `{}`",
                    recipe.name,
                    self.model.agent(id).name
                ),
            ),
            recipe,
        )?;
        let end = if recipe.end.is_empty() {
            quote!()
        } else {
            self.block_fn(
                id,
                &names.ends[r],
                &recipe.end,
                &self.doc(
                    " The `end` block of the recipe.",
                    recipe.span,
                    &format!(
                        "recipe `{}` of `{}`",
                        recipe.name,
                        self.model.agent(id).name
                    ),
                ),
                recipe,
            )?
        };
        self.current_locals.borrow_mut().clear();
        Ok(quote!(#body #end))
    }

    fn block_fn(
        &self,
        id: AgentId,
        f: &Ident,
        block: &[Stmt],
        doc: &TokenStream,
        recipe: &Recipe,
    ) -> Result<TokenStream, CodegenError> {
        let names = &self.names.agents[id.index()];
        let (uses_domain, uses_actions) = self.block_uses(block);
        let mut params = vec![quote!(ctx: rt::RecipeContext)];
        if uses_domain {
            params.push(quote!(domain: ::std::sync::Arc<impl Domain>));
        }
        if uses_actions {
            let tr = &names.actions_trait;
            params.push(quote!(actions: ::std::sync::Arc<impl #tr>));
        }
        let used = used_locals(block);
        let mut stmts = Vec::new();
        // The task's parameters the block reads, bound when the run started.
        for (index, param) in recipe.locals.iter().take(recipe.params).enumerate() {
            let local = crate::model::LocalId::from_index(index);
            if !used.contains(&local) {
                continue;
            }
            let name = self.local_name(local)?;
            let ty = self.rust_type(param.ty)?;
            let spec_name = &param.name;
            stmts.push(quote!(let #name: #ty = rt::spec::param::<#ty>(&ctx, #spec_name)?;));
        }
        let mut tail = quote!(Ok(()));
        for stmt in block {
            if let StmtKind::Fail(error) = &stmt.kind {
                let name = &self.model.agent(id).errors[error.index()].name;
                tail = quote!(Err(ctx.fail(#name)));
                // Whatever follows `fail` never runs: emitting it would be dead code.
                break;
            }
            stmts.push(self.stmt(id, stmt, recipe, &used)?);
        }
        let lints = spec_lints();
        Ok(quote! {
            #doc
            #lints
            async fn #f(#(#params),*) -> Result<(), rt::Failure> {
                #(#stmts)*
                #tail
            }
        })
    }

    fn stmt(
        &self,
        id: AgentId,
        stmt: &Stmt,
        recipe: &Recipe,
        used: &[crate::model::LocalId],
    ) -> Result<TokenStream, CodegenError> {
        let bound = match &stmt.within {
            Some(b) => Some(self.typed(b, Site::Body)?.tokens),
            None => None,
        };
        let bound = bound.as_ref();
        Ok(match &stmt.kind {
            StmtKind::Constraint(c) => {
                let term = self.term(&c.cond)?;
                match c.kind {
                    ConstraintKind::Make => awaited_stmt(quote!(ctx.make(#term)), bound),
                    ConstraintKind::Ensure => awaited_stmt(quote!(ctx.ensure(#term)), bound),
                    ConstraintKind::Assert => quote!(ctx.assert(#term).await?;),
                }
            }
            StmtKind::Wait(cond) => {
                let term = self.term(cond)?;
                awaited_stmt(quote!(ctx.wait(#term)), bound)
            }
            StmtKind::Abort(x) => {
                let x = self.typed(x, Site::Body)?.tokens;
                quote!(ctx.abort(#x).await;)
            }
            StmtKind::Let { local, value } => {
                let name = self.local_name(*local)?;
                let name = if used.contains(local) {
                    name
                } else {
                    format_ident!("_{}", name.to_string().trim_start_matches("r#"))
                };
                let value = self.value(value, bound)?;
                let ty = recipe
                    .locals
                    .get(local.index())
                    .map(|l| l.ty)
                    .ok_or_else(|| CodegenError::internal("an unknown local"))?;
                let ty = self.rust_type(ty)?;
                quote!(let #name: #ty = #value;)
            }
            StmtKind::Set { var, value } => {
                let agent = self.model.agent(id);
                let name = &agent.var(*var).name;
                // A local is converted in place: `to_value` borrows it.
                let value = if self.is_local_place(value) {
                    self.place_path(value)?
                } else {
                    self.typed(value, Site::Body)?.at(Prec::Postfix)
                };
                quote!(ctx.set(#name, #value.to_value()).await?;)
            }
            StmtKind::Call(e) => match &e.kind {
                ExprKind::ActionCall { .. } => awaited_stmt(self.action_call(e)?, bound),
                _ => {
                    let value = self.value(e, None)?;
                    quote!(#value;)
                }
            },
            StmtKind::RecipeCall(r) => {
                let agent = self.model.agent(id);
                let name = &agent.recipe(*r).name;
                match bound {
                    None => quote!(ctx.call_recipe(#name).await?;),
                    Some(b) => quote!(ctx.within(#b)?.call_recipe(#name).await?;),
                }
            }
            StmtKind::Fail(_) => {
                return Err(CodegenError::internal(
                    "`fail` reached the statement emitter",
                ));
            }
            StmtKind::If {
                cond,
                then,
                otherwise,
            } => {
                let test = self.typed(cond, Site::Body)?.tokens;
                // Rust takes no struct literal bare in an `if` condition.
                let test = if has_exterior_braces(&test) {
                    quote!((#test))
                } else {
                    test
                };
                let then = self.nested(id, then, recipe, used)?;
                match otherwise.as_slice() {
                    [] => quote!(if #test { #then }),
                    // `else if`, as written (clippy's `collapsible_else_if`).
                    [
                        inner @ Stmt {
                            kind: StmtKind::If { .. },
                            ..
                        },
                    ] => {
                        let inner = self.stmt(id, inner, recipe, used)?;
                        quote!(if #test { #then } else #inner)
                    }
                    _ => {
                        let otherwise = self.nested(id, otherwise, recipe, used)?;
                        quote!(if #test { #then } else { #otherwise })
                    }
                }
            }
            StmtKind::While { cond, body } => {
                let test = self.typed(cond, Site::Body)?.tokens;
                let test = if has_exterior_braces(&test) {
                    quote!((#test))
                } else {
                    test
                };
                let (stmts, failed) = self.nested_parts(id, body, recipe, used)?;
                // Every iteration ends at the pause and cancel point (none after a
                // `fail`: the loop never gets there).
                let end = match failed {
                    Some(name) => quote!(return Err(ctx.fail(#name));),
                    None => quote!(ctx.iteration().await?;),
                };
                let lp = quote!(while #test { #(#stmts)* #end });
                match bound {
                    None => lp,
                    Some(_) => bounded(lp, bound),
                }
            }
            StmtKind::Parallel(branches) => {
                let mut futures = Vec::with_capacity(branches.len());
                for branch in branches {
                    let branch =
                        self.block_future(id, std::slice::from_ref(branch), recipe, used)?;
                    futures.push(quote!(Box::pin(#branch) as rt::context::Branch<'_>));
                }
                awaited_stmt(quote!(ctx.parallel([#(#futures),*])), bound)
            }
            StmtKind::Retry { count, body } => {
                let n = self.typed(count, Site::Body)?.tokens;
                let attempt = self.block_future(id, body, recipe, used)?;
                bounded(
                    quote! {
                        let mut retry = ctx.retry(#n)?;
                        while let Some(attempt) = retry.next().await? {
                            let ctx = attempt.context();
                            retry.settle(attempt.run(#attempt).await)?;
                        }
                    },
                    bound,
                )
            }
        })
    }

    /// The statements of a nested block; a `fail` returns the recipe's failure, and
    /// what follows it in the block is not emitted (it would be dead code).
    fn nested(
        &self,
        id: AgentId,
        block: &[Stmt],
        recipe: &Recipe,
        used: &[crate::model::LocalId],
    ) -> Result<TokenStream, CodegenError> {
        let (stmts, failed) = self.nested_parts(id, block, recipe, used)?;
        let fail = failed.map(|name| quote!(return Err(ctx.fail(#name));));
        Ok(quote!(#(#stmts)* #fail))
    }

    /// A nested block as a future of its own, `async { ...; Ok(()) }`: what a loop
    /// repeats and a bound or a retry runs in a scope; a `fail` ends it with its error.
    fn block_future(
        &self,
        id: AgentId,
        block: &[Stmt],
        recipe: &Recipe,
        used: &[crate::model::LocalId],
    ) -> Result<TokenStream, CodegenError> {
        let (stmts, failed) = self.nested_parts(id, block, recipe, used)?;
        let tail = match failed {
            Some(name) => quote!(Err::<(), rt::Failure>(ctx.fail(#name))),
            None => quote!(Ok::<(), rt::Failure>(())),
        };
        Ok(quote!(async { #(#stmts)* #tail }))
    }

    /// The statements of a block up to a `fail`, and the error it fails with.
    fn nested_parts(
        &self,
        id: AgentId,
        block: &[Stmt],
        recipe: &Recipe,
        used: &[crate::model::LocalId],
    ) -> Result<(Vec<TokenStream>, Option<String>), CodegenError> {
        let mut out = Vec::new();
        for stmt in block {
            if let StmtKind::Fail(error) = &stmt.kind {
                let name = self.model.agent(id).errors[error.index()].name.clone();
                return Ok((out, Some(name)));
            }
            out.push(self.stmt(id, stmt, recipe, used)?);
        }
        Ok((out, None))
    }

    /// The value of a `let` or a call statement: a constraint, an action call or a
    /// pure expression; `bound`: its `within`.
    fn value(&self, e: &Expr, bound: Option<&TokenStream>) -> Result<TokenStream, CodegenError> {
        Ok(match &e.kind {
            ExprKind::Constraint(c) => {
                let term = self.term(&c.cond)?;
                match c.kind {
                    ConstraintKind::Make => {
                        awaited(quote!(ctx.make(#term)), bound, quote!(.is_ok()))
                    }
                    ConstraintKind::Ensure => awaited(quote!(ctx.ensure(#term)), bound, quote!(?)),
                    ConstraintKind::Assert => quote!(ctx.assert(#term).await?),
                }
            }
            ExprKind::ActionCall { .. } => awaited(self.action_call(e)?, bound, quote!(?)),
            _ => self.typed(e, Site::Body)?.tokens,
        })
    }

    /// `ctx.action(actions.f(args))`, the future of an action call.
    fn action_call(&self, e: &Expr) -> Result<TokenStream, CodegenError> {
        let ExprKind::ActionCall {
            agent,
            action,
            args,
        } = &e.kind
        else {
            return Err(CodegenError::internal("not an action call"));
        };
        let names = &self.names.agents[agent.index()];
        let (method, context) = (&names.actions[action.index()], &names.context);
        let args = args
            .iter()
            .map(|a| self.typed(a, Site::Body).map(|x| x.tokens))
            .collect::<Result<Vec<_>, _>>()?;
        // The arguments are evaluated once the gate lets the call start, and may fail
        // (a read, an operator): the closure returns a `Result`.
        Ok(quote!(ctx.action(|acting| Ok(actions.#method(#context(acting), #(#args),*)))))
    }

    /// `Agents`, `Implementations` (the user's implementations by name: a missing one
    /// does not compile, and no argument order is to be remembered) and `agents`.
    pub(super) fn constructor(&self) -> Result<TokenStream, CodegenError> {
        let domain_impl = &self.names.domain_impl;
        let mut params = vec![domain_impl.clone()];
        let mut generics = vec![quote!(#domain_impl: Domain)];
        let mut fields = Vec::new();
        let mut bindings = vec![quote!(domain)];
        let mut arcs = Vec::new();
        let mut models = Vec::new();
        for (i, agent) in self.model.agents.iter().enumerate() {
            let names = &self.names.agents[i];
            let model_fn = &names.model_fn;
            let mut args = Vec::new();
            if self.model_uses_domain(agent) {
                args.push(quote!(&domain));
            }
            if !agent.actions.is_empty() {
                let (param, tr, ty) = (&names.param, &names.actions_trait, &names.impl_type);
                params.push(ty.clone());
                generics.push(quote!(#ty: #tr));
                let doc = self.doc(
                    &format!(" The actions of `{}` ([`{tr}`]).", agent.name),
                    agent.span,
                    &format!("agent `{}`", agent.name),
                );
                fields.push(quote!(#doc pub #param: #ty));
                bindings.push(quote!(#param));
                arcs.push(quote!(let #param = ::std::sync::Arc::new(#param);));
                args.push(quote!(&#param));
            }
            models.push(quote!(#model_fn(#(#args),*)));
        }
        Ok(quote! {
            /// The agents of the spec set with their models, ready to be spawned.
            pub struct Agents {
                /// The pure functions, as the runtime's interpreter calls them.
                pub domain: rt::Domain,
                /// One model per agent, in declaration order.
                pub models: Vec<rt::AgentModel>,
            }

            impl Agents {
                /// Spawns every agent on a new system (call it inside a tokio runtime).
                pub fn spawn(self) -> Result<rt::System, rt::model::ModelError> {
                    let system = rt::System::new(self.domain);
                    for model in self.models {
                        system.spawn(model)?;
                    }
                    Ok(system)
                }
            }

            /// Your functional layer, by name: the logic domain's pure functions and the
            /// actions of every agent that has some. Every field must be given, so a
            /// missing implementation does not compile.
            pub struct Implementations<#(#generics),*> {
                /// The pure functions of the logic domain ([`Domain`]).
                pub domain: #domain_impl,
                #(#fields,)*
            }

            /// The agents of the spec set over your implementations.
            pub fn agents<#(#generics),*>(
                implementations: Implementations<#(#params),*>,
            ) -> Agents {
                let Implementations { #(#bindings),* } = implementations;
                let domain = ::std::sync::Arc::new(domain);
                #(#arcs)*
                Agents {
                    domain: runtime_domain(&domain),
                    models: vec![#(#models),*],
                }
            }
        })
    }
}

/// A statement's future awaited, then `rest` (`?`, `.is_ok()`): as is, or under its
/// `within` bound, in a block of its own where `ctx` is the bounded statement's context
/// (the bound is read first, on the recipe's context).
fn awaited(fut: TokenStream, bound: Option<&TokenStream>, rest: TokenStream) -> TokenStream {
    match bound {
        None => quote!(#fut.await #rest),
        Some(b) => quote!({
            let within = ctx.within(#b)?;
            let ctx = within.context();
            within.run(#fut).await #rest
        }),
    }
}

/// A statement's future awaited, its failure the body's: `fut.await?;`, or under its
/// `within` bound as [`awaited`] does, its value dropped.
fn awaited_stmt(fut: TokenStream, bound: Option<&TokenStream>) -> TokenStream {
    match bound {
        None => quote!(#fut.await?;),
        Some(b) => quote!({
            let within = ctx.within(#b)?;
            let ctx = within.context();
            within.run(#fut).await?;
        }),
    }
}

/// A loop as a statement: in a block of its own, or under its `within` bound, as a
/// future in the bound's scope.
fn bounded(stmt: TokenStream, bound: Option<&TokenStream>) -> TokenStream {
    match bound {
        None => quote!({ #stmt }),
        Some(b) => quote!({
            let within = ctx.within(#b)?;
            let ctx = within.context();
            within.run(async {
                #stmt
                Ok::<(), rt::Failure>(())
            })
            .await?;
        }),
    }
}

/// Whether Rust tokens hold a braced group outside any parentheses: a struct literal
/// that an `if` condition must parenthesise (and only then: rustc's `unused_parens`).
fn has_exterior_braces(tokens: &TokenStream) -> bool {
    tokens.clone().into_iter().any(|tree| {
        matches!(tree, proc_macro2::TokenTree::Group(g) if g.delimiter() == proc_macro2::Delimiter::Brace)
    })
}

/// Whether a condition tests the special variable `failure`.
fn uses_failure(e: &Expr) -> bool {
    match &e.kind {
        ExprKind::Failure => true,
        ExprKind::Unary { operand, .. } => uses_failure(operand),
        ExprKind::Binary { lhs, rhs, .. } => uses_failure(lhs) || uses_failure(rhs),
        _ => false,
    }
}

/// The locals a block reads.
fn used_locals(block: &[Stmt]) -> Vec<crate::model::LocalId> {
    let mut out = Vec::new();
    crate::model::each_stmt(block, &mut |stmt| {
        for e in stmt.exprs() {
            e.walk(&mut |sub| {
                if let ExprKind::Local(l) = &sub.kind {
                    out.push(*l);
                }
            });
        }
    });
    out
}
