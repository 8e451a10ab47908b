//! The checker: names resolved, types checked, the rules of LANGUAGE.md §1 and §3–§9
//! enforced, and a typed [`Model`](model::Model) built for the code generator.
//!
//! It runs in passes over the whole spec set, each building what the next one looks up,
//! so that no pass depends on the order of files or items:
//!
//! 1. `Checker::declare`: every agent, type and function gets its id, in declaration
//!    order, and its name enters the one namespace of the spec set (E0200, E0201, E0307).
//! 2. `Checker::resolve_signatures`: type names in struct fields, newtype bases,
//!    signatures and variable declarations; the members of each agent (variables,
//!    errors, actions, tasks, recipes) enter the agent's namespaces (E0302, E0307, E0405,
//!    E0406).
//! 3. `items`: every expression and statement is resolved and typed (`expr`, `body`),
//!    rule variables inferred by a fixpoint (`rules`).
//! 4. `finish`: recipes matched to tasks, recipe-call cycles, the warnings, and the
//!    model, assembled only when no error was reported.
//!
//! A name that fails to resolve is reported once and typed as the error type (`None` in
//! an `Option<Type>`): every check that meets it stays silent, so one mistake gives one
//! diagnostic. Lookups go through hash maps built once; "did you mean" scans the
//! candidates only on the error path. Everything that reaches output (ids, diagnostics,
//! the model) follows declaration order.

mod analysis;
mod body;
mod expr;
mod finish;
mod rules;
mod types;

#[cfg(test)]
mod tests;

use roar_logic::names::nearest;
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use crate::diagnostics::{Code, Diagnostic, Diagnostics, Span};
use crate::model::{
    self, ActionId, AgentId, ErrorId, FunctionId, RecipeId, TaskId, Type, TypeDef, TypeId,
    TypeKind, VarId, VarKind,
};
use crate::syntax::ast;

/// Checks a spec set. Reports every problem it finds into `sink`, and returns the typed
/// model only when the sink holds no error, its own or an earlier phase's (a tree with
/// `Error` nodes from parse recovery is checked, but gives no model); warnings do not
/// prevent it.
pub fn check(files: &[ast::File], sink: &mut Diagnostics) -> Option<model::Model> {
    let mut checker = Checker::default();
    checker.declare(files);
    checker.resolve_signatures();
    checker.check_items();
    let model = checker.finish();
    sink.extend(checker.diags);
    if sink.has_errors() { None } else { model }
}

/// Checks `goal`, a constraint asked from outside every agent (the `roar` command
/// line's `make` and `ensure`), against the spec set `files`: the rules of a `make` in
/// a recipe (a `bool` condition, pure, naming at least one agent variable, no private
/// one), every name qualified (`pos::goal`). Returns the model and the typed goal only
/// when `sink` holds no error.
pub fn check_goal(
    files: &[ast::File],
    goal: &ast::Expr,
    sink: &mut Diagnostics,
) -> Option<(model::Model, model::Expr)> {
    let mut checker = Checker::default();
    checker.declare(files);
    checker.resolve_signatures();
    checker.check_items();
    let mut cx = expr::Cx::new(
        None,
        expr::Place::Condition {
            failure_allowed: false,
        },
    );
    let typed = checker.expect(&mut cx, goal, Type::Bool);
    if let Some(typed) = &typed {
        let mut names_var = false;
        body::named_agents(typed, &mut |_| names_var = true);
        if !names_var {
            checker.report(
                Diagnostic::new(
                    Code::ConstraintWithoutTarget,
                    "a goal without a target",
                    goal.span,
                    "names no agent variable",
                )
                .with_hint(
                    "a goal asks an agent to make its variables satisfy it: name one (`B::x`)",
                ),
            );
        }
    }
    let model = checker.finish();
    sink.extend(checker.diags);
    if sink.has_errors() {
        None
    } else {
        Some((model?, typed?))
    }
}

/// A name of the spec set's one namespace.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Global {
    Type(TypeId),
    Function(FunctionId),
    Agent(AgentId),
}

/// What a name means inside an agent, apart from its callables.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Member {
    Var(VarId),
    Error(ErrorId),
}

/// What `f(...)` can name inside an agent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Callable {
    Action(ActionId),
    Recipe(RecipeId),
}

/// A type declaration waiting for its names to be resolved.
#[derive(Clone, Copy)]
enum TypeDecl<'a> {
    Struct(&'a ast::Struct),
    Newtype(&'a ast::Newtype),
    Enum(&'a ast::Enum),
    Opaque,
}

/// Declarations with a type that did not resolve (reported once, at the type): what
/// uses them is checked without expectations and typed as the error type.
#[derive(Default)]
struct Broken {
    functions: HashSet<FunctionId>,
    actions: HashSet<(AgentId, ActionId)>,
    fields: HashSet<(TypeId, model::FieldId)>,
}

/// One agent while it is being checked.
struct AgentInfo<'a> {
    decl: &'a ast::Agent,
    /// Name, variables (types resolved, inits checked later), errors, actions; tasks
    /// and recipes are filled by the later passes.
    model: model::Agent,
    members: HashMap<&'a str, Member>,
    callables: HashMap<&'a str, Callable>,
    task_names: HashMap<&'a str, TaskId>,
    /// Declarations in the order of the model's vectors.
    var_decls: Vec<&'a ast::VarDecl>,
    /// The declared type of each variable; `None` when its type name did not resolve.
    var_types: Vec<Option<Type>>,
    action_decls: Vec<&'a ast::Function>,
    task_decls: Vec<&'a ast::Task>,
    recipe_decls: Vec<&'a ast::Recipe>,
    /// Per task: every post-condition typed (else matching recipes would be noise).
    task_post_complete: Vec<bool>,
    /// Per task: its parameters as the locals its conditions and recipes see.
    task_params: Vec<expr::Locals>,
    /// Whether anything reads the variable (for W0001).
    var_read: Vec<bool>,
    /// Per recipe, what the body pass found (filled by `check_items`).
    recipes: Vec<Option<body::CheckedRecipe>>,
}

#[derive(Default)]
struct Checker<'a> {
    diags: Vec<Diagnostic>,
    /// While inferring rule variables, passes run muted: only the last one reports.
    muted: bool,
    globals: HashMap<&'a str, Global>,
    types: Vec<TypeDef>,
    type_decls: Vec<TypeDecl<'a>>,
    /// A bare enum value: the enums that have a value of that name.
    enum_values: HashMap<&'a str, Vec<(TypeId, model::EnumValueId)>>,
    functions: Vec<model::Function>,
    function_decls: Vec<&'a ast::Function>,
    agents: Vec<AgentInfo<'a>>,
    /// Every rules block in declaration order, with its file's agent.
    rule_blocks: Vec<(Option<AgentId>, &'a ast::Rules)>,
    /// Per file (in order): the file's agent and its items to attach to it.
    file_items: Vec<(Option<AgentId>, &'a ast::File)>,
    rules: Vec<model::Rule>,
    /// Declarations whose types did not all resolve.
    broken: Broken,
    /// Rule labels are unique across the spec set.
    rule_labels: HashMap<&'a str, Span>,
}

impl<'a> Checker<'a> {
    fn report(&mut self, diagnostic: Diagnostic) {
        if !self.muted {
            self.diags.push(diagnostic);
        }
    }

    fn duplicate(&mut self, what: &str, name: &ast::Ident, first: Span) {
        self.report(
            Diagnostic::new(
                Code::DuplicateDeclaration,
                format!("the {what} `{}` is declared twice", name.name),
                name.span,
                "declared again here",
            )
            .with_secondary(first, "first declared here"),
        );
    }

    /// The span of a global's declaration, for "first declared here".
    fn global_span(&self, global: Global) -> Span {
        match global {
            Global::Type(id) => self.types[id.index()].span,
            Global::Function(id) => self.functions[id.index()].span,
            Global::Agent(id) => self.agents[id.index()].model.span,
        }
    }

    fn declare_global(&mut self, what: &str, name: &'a ast::Ident, global: Global) -> bool {
        if types::builtin_named(&name.name).is_some() {
            self.report(Diagnostic::new(
                Code::DuplicateDeclaration,
                format!(
                    "`{}` is a builtin type and cannot be declared again",
                    name.name
                ),
                name.span,
                "a builtin type",
            ));
            return false;
        }
        if name.name == model::RUNTIME_AGENT {
            // `roar::timeout` names the runtime's failure kinds: `roar` qualifies
            // nothing of a spec.
            self.report(
                Diagnostic::new(
                    Code::ReservedName,
                    format!("`{}` is reserved for the runtime", name.name),
                    name.span,
                    "a reserved name",
                )
                .with_hint(format!(
                    "`{}::timeout` and the like name the runtime's failure kinds: choose another name for this {what}",
                    name.name
                )),
            );
            return false;
        }
        if let Some(&first) = self.globals.get(name.name.as_str()) {
            let span = self.global_span(first);
            self.duplicate(what, name, span);
            return false;
        }
        self.globals.insert(&name.name, global);
        true
    }

    /// Pass 1: ids and names of agents, types and functions; which agent each file's
    /// tasks, recipes and actions belong to.
    fn declare(&mut self, files: &'a [ast::File]) {
        for file in files {
            let mut file_agent: Option<(AgentId, Span)> = None;
            for item in &file.items {
                match &item.kind {
                    ast::ItemKind::Agent(agent) => {
                        let id = AgentId::from_index(self.agents.len());
                        if let Some((_, first)) = file_agent {
                            self.report(
                                Diagnostic::new(
                                    Code::SecondAgent,
                                    "a file declares at most one agent",
                                    agent.name.span,
                                    "a second agent in this file",
                                )
                                .with_secondary(first, "the file's agent")
                                .with_hint(format!(
                                    "move `{}` to a file of its own",
                                    agent.name.name
                                )),
                            );
                        } else {
                            file_agent = Some((id, agent.name.span));
                        }
                        self.agents.push(AgentInfo::new(agent));
                        self.declare_global("agent", &agent.name, Global::Agent(id));
                    }
                    ast::ItemKind::Struct(s) => self.declare_type(&s.name, TypeDecl::Struct(s)),
                    ast::ItemKind::Newtype(n) => self.declare_type(&n.name, TypeDecl::Newtype(n)),
                    ast::ItemKind::Enum(e) => self.declare_type(&e.name, TypeDecl::Enum(e)),
                    ast::ItemKind::Opaque(o) => self.declare_type(&o.name, TypeDecl::Opaque),
                    ast::ItemKind::Function(f) => {
                        let id = FunctionId::from_index(self.functions.len());
                        self.functions.push(model::Function {
                            name: f.name.name.clone(),
                            span: f.name.span,
                            params: Vec::new(),
                            ret: Type::Bool,
                        });
                        self.function_decls.push(f);
                        self.declare_global("function", &f.name, Global::Function(id));
                    }
                    ast::ItemKind::Import(_)
                    | ast::ItemKind::Rules(_)
                    | ast::ItemKind::Action(_)
                    | ast::ItemKind::Task(_)
                    | ast::ItemKind::Recipe(_)
                    | ast::ItemKind::Error => {}
                }
            }
            self.file_items.push((file_agent.map(|(id, _)| id), file));
        }
    }

    fn declare_type(&mut self, name: &'a ast::Ident, decl: TypeDecl<'a>) {
        let id = TypeId::from_index(self.types.len());
        self.types.push(TypeDef {
            name: name.name.clone(),
            span: name.span,
            kind: TypeKind::Opaque,
        });
        self.type_decls.push(decl);
        self.declare_global("type", name, Global::Type(id));
    }

    /// The type a type name denotes, reporting E0302 when there is none.
    fn resolve_type(&mut self, name: &ast::Ident) -> Option<Type> {
        if let Some(builtin) = types::builtin_named(&name.name) {
            return Some(builtin);
        }
        if let Some(Global::Type(id)) = self.globals.get(name.name.as_str()) {
            return Some(Type::Named(*id));
        }
        let candidates = types::BUILTIN_TYPE_NAMES
            .into_iter()
            .chain(self.types.iter().map(|t| t.name.as_str()));
        let mut d = Diagnostic::new(
            Code::UnknownType,
            format!("unknown type `{}`", name.name),
            name.span,
            "not a type of this spec set",
        );
        if let Some(best) = nearest(&name.name, candidates) {
            d = d.with_hint(format!("did you mean `{best}`?"));
        }
        self.report(d);
        None
    }

    /// Pass 2: type names resolved everywhere a declaration names one; agents' members
    /// registered.
    fn resolve_signatures(&mut self) {
        self.resolve_type_decls();
        self.check_type_cycles();
        for index in 0..self.function_decls.len() {
            let decl = self.function_decls[index];
            let (params, ret, complete) = self.resolve_signature(decl);
            let function = &mut self.functions[index];
            function.params = params;
            function.ret = ret.unwrap_or(Type::Bool);
            if !complete {
                self.broken.functions.insert(FunctionId::from_index(index));
            }
        }
        for index in 0..self.agents.len() {
            self.declare_agent_members(AgentId::from_index(index));
        }
        let file_items = std::mem::take(&mut self.file_items);
        for &(agent, file) in &file_items {
            for item in &file.items {
                self.declare_agent_item(agent, item);
            }
        }
        self.file_items = file_items;
    }

    /// Parameters and result of a function or action, and whether every type in it
    /// resolved (a call of an incomplete one is checked silently: its errors are known).
    fn resolve_signature(
        &mut self,
        decl: &ast::Function,
    ) -> (Vec<model::Param>, Option<Type>, bool) {
        let ret = self.resolve_type(&decl.ret);
        let mut complete = ret.is_some();
        let params = decl
            .params
            .iter()
            .map(|p| {
                let ty = self.resolve_type(&p.ty);
                complete &= ty.is_some();
                model::Param {
                    name: p.name.as_ref().map_or_else(String::new, |n| n.name.clone()),
                    // An unresolved type was reported; `bool` holds its place.
                    ty: ty.unwrap_or(Type::Bool),
                    span: p.span,
                }
            })
            .collect();
        (params, ret, complete)
    }

    fn resolve_type_decls(&mut self) {
        for index in 0..self.type_decls.len() {
            let kind = match self.type_decls[index] {
                TypeDecl::Struct(s) => {
                    let mut fields: Vec<model::Field> = Vec::with_capacity(s.fields.len());
                    for f in &s.fields {
                        if let Some(first) = fields.iter().find(|g| g.name == f.name.name) {
                            let span = first.span;
                            self.duplicate("field", &f.name, span);
                            continue;
                        }
                        let ty = self.resolve_type(&f.ty);
                        if ty.is_none() {
                            let id = TypeId::from_index(index);
                            self.broken
                                .fields
                                .insert((id, model::FieldId::from_index(fields.len())));
                        }
                        fields.push(model::Field {
                            name: f.name.name.clone(),
                            ty: ty.unwrap_or(Type::Bool),
                            span: f.name.span,
                        });
                    }
                    TypeKind::Struct { fields }
                }
                TypeDecl::Newtype(n) => match self.resolve_type(&n.base) {
                    Some(base) => TypeKind::Newtype { base },
                    None => TypeKind::Newtype { base: Type::Double },
                },
                TypeDecl::Enum(e) => {
                    if e.variants.is_empty() {
                        self.report(empty_enum(e));
                    }
                    let id = TypeId::from_index(index);
                    let mut values: Vec<model::EnumValue> = Vec::new();
                    for v in &e.variants {
                        if let Some(first) = values.iter().find(|w| w.name == v.name) {
                            let span = first.span;
                            self.duplicate("enum value", v, span);
                            continue;
                        }
                        let value = model::EnumValueId::from_index(values.len());
                        self.enum_values
                            .entry(&v.name)
                            .or_default()
                            .push((id, value));
                        values.push(model::EnumValue {
                            name: v.name.clone(),
                            span: v.span,
                        });
                    }
                    TypeKind::Enum { values }
                }
                TypeDecl::Opaque => TypeKind::Opaque,
            };
            self.types[index].kind = kind;
        }
        for index in 0..self.type_decls.len() {
            if let TypeDecl::Newtype(n) = self.type_decls[index]
                && let TypeKind::Newtype { base } = self.types[index].kind
                && !types::valid_newtype_base(&self.types, base)
            {
                let found = types::type_name(&self.types, base);
                self.report(
                    Diagnostic::new(
                        Code::InvalidNewtypeBase,
                        format!("a newtype cannot be over `{found}`"),
                        n.base.span,
                        "not a scalar type",
                    )
                    .with_hint(
                        "a newtype's base is `bool`, `int`, `double`, `string` or another newtype",
                    ),
                );
            }
        }
    }

    /// E0405: a struct or newtype that contains itself through fields and bases. Each
    /// type is the start of at most one report: the walk stops at the first cycle back.
    fn check_type_cycles(&mut self) {
        let edges: Vec<Vec<analysis::Edge>> = (0..self.types.len())
            .map(|index| {
                let named = |ty: Type, span: Span| match ty {
                    Type::Named(id) => Some(analysis::Edge {
                        target: id.index(),
                        span,
                    }),
                    _ => None,
                };
                match (&self.types[index].kind, self.type_decls[index]) {
                    (TypeKind::Struct { fields }, _) => {
                        fields.iter().filter_map(|f| named(f.ty, f.span)).collect()
                    }
                    (TypeKind::Newtype { base }, TypeDecl::Newtype(n)) => {
                        named(*base, n.base.span).into_iter().collect()
                    }
                    _ => Vec::new(),
                }
            })
            .collect();
        for (from, edge) in analysis::back_edges(&edges) {
            let name = &self.types[from].name;
            let through = &self.types[edge.target].name;
            let message = if edge.target == from {
                format!("the type `{name}` contains itself")
            } else {
                format!("the type `{name}` contains itself through `{through}`")
            };
            let d = Diagnostic::new(Code::RecursiveType, message, edge.span, "recursive here")
                .with_secondary(
                    self.types[edge.target].span,
                    format!("`{through}` declared here"),
                )
                .with_hint("a value of a recursive type would be infinite: break the cycle");
            self.report(d);
        }
    }

    fn declare_agent_members(&mut self, id: AgentId) {
        let decl = self.agents[id.index()].decl;
        let sections = [
            (VarKind::Controllable, &decl.controllable),
            (VarKind::Readable, &decl.readable),
            (VarKind::Private, &decl.private),
        ];
        for (kind, section) in sections {
            for var in &section.vars {
                let ty = self.resolve_type(&var.ty);
                let agent = &mut self.agents[id.index()];
                let var_id = VarId::from_index(agent.model.vars.len());
                if let Some(first) = agent.member_span(&var.name.name) {
                    self.duplicate("variable", &var.name, first);
                    continue;
                }
                agent.members.insert(&var.name.name, Member::Var(var_id));
                agent.model.vars.push(model::Variable {
                    name: var.name.name.clone(),
                    span: var.name.span,
                    kind,
                    ty: ty.unwrap_or(Type::Bool),
                    init: None,
                });
                agent.var_decls.push(var);
                agent.var_read.push(false);
                agent.var_types.push(ty);
            }
        }
        for error in &decl.errors.errors {
            let agent = &mut self.agents[id.index()];
            if let Some(first) = agent.member_span(&error.name) {
                self.duplicate("error", error, first);
                continue;
            }
            let error_id = ErrorId::from_index(agent.model.errors.len());
            agent.members.insert(&error.name, Member::Error(error_id));
            agent.model.errors.push(model::ErrorDef {
                name: error.name.clone(),
                span: error.span,
            });
        }
    }

    /// Attaches a task, recipe, action or rules block to its file's agent.
    fn declare_agent_item(&mut self, agent: Option<AgentId>, item: &'a ast::Item) {
        let (what, name) = match &item.kind {
            ast::ItemKind::Action(f) => ("an action", &f.name),
            ast::ItemKind::Task(t) => ("a task", &t.name),
            ast::ItemKind::Recipe(r) => ("a recipe", &r.name),
            ast::ItemKind::Rules(rules) => {
                self.rule_blocks.push((agent, rules));
                return;
            }
            _ => return,
        };
        let Some(id) = agent else {
            self.report(
                Diagnostic::new(
                    Code::AgentItemOutsideAgent,
                    format!("{what} in a file without an agent"),
                    name.span,
                    format!("`{}` belongs to no agent", name.name),
                )
                .with_hint(
                    "tasks, recipes and actions belong to their file's agent: move it into the file that declares the agent",
                ),
            );
            return;
        };
        match &item.kind {
            ast::ItemKind::Action(f) => self.declare_action(id, f),
            ast::ItemKind::Task(t) => {
                let agent = &mut self.agents[id.index()];
                if let Some(&first) = agent.task_names.get(t.name.name.as_str()) {
                    let span = agent.model.tasks[first.index()].span;
                    self.duplicate("task", &t.name, span);
                    return;
                }
                let task_id = TaskId::from_index(agent.model.tasks.len());
                agent.task_names.insert(&t.name.name, task_id);
                agent.model.tasks.push(model::Task {
                    name: t.name.name.clone(),
                    span: t.name.span,
                    params: Vec::new(),
                    pre: Vec::new(),
                    post: Vec::new(),
                });
                agent.task_decls.push(t);
            }
            ast::ItemKind::Recipe(r) => {
                if let Some(first) = self.callable_clash(id, &r.name.name) {
                    self.duplicate("recipe", &r.name, first);
                    return;
                }
                let agent = &mut self.agents[id.index()];
                let recipe_id = RecipeId::from_index(agent.recipe_decls.len());
                agent
                    .callables
                    .insert(&r.name.name, Callable::Recipe(recipe_id));
                agent.recipe_decls.push(r);
            }
            _ => {}
        }
    }

    fn declare_action(&mut self, id: AgentId, f: &'a ast::Function) {
        if let Some(first) = self.callable_clash(id, &f.name.name) {
            self.duplicate("action", &f.name, first);
            return;
        }
        let (params, ret, complete) = self.resolve_signature(f);
        let agent = &mut self.agents[id.index()];
        let action_id = ActionId::from_index(agent.model.actions.len());
        if !complete {
            self.broken.actions.insert((id, action_id));
        }
        agent
            .callables
            .insert(&f.name.name, Callable::Action(action_id));
        agent.model.actions.push(model::Action {
            name: f.name.name.clone(),
            span: f.name.span,
            params,
            ret: ret.unwrap_or(Type::Bool),
        });
        agent.action_decls.push(f);
    }

    /// The declaration an action or recipe name would clash with: another action or
    /// recipe of the agent, or a pure function (calls name all three the same way).
    fn callable_clash(&self, id: AgentId, name: &str) -> Option<Span> {
        let agent = &self.agents[id.index()];
        match agent.callables.get(name) {
            Some(Callable::Action(a)) => return Some(agent.model.actions[a.index()].span),
            Some(Callable::Recipe(r)) => return Some(agent.recipe_decls[r.index()].name.span),
            None => {}
        }
        match self.globals.get(name) {
            Some(&Global::Function(f)) => Some(self.functions[f.index()].span),
            _ => None,
        }
    }
}

impl<'a> AgentInfo<'a> {
    fn new(decl: &'a ast::Agent) -> Self {
        AgentInfo {
            decl,
            model: model::Agent {
                name: decl.name.name.clone(),
                span: decl.name.span,
                vars: Vec::new(),
                errors: Vec::new(),
                actions: Vec::new(),
                tasks: Vec::new(),
                recipes: Vec::new(),
            },
            members: HashMap::default(),
            callables: HashMap::default(),
            task_names: HashMap::default(),
            var_decls: Vec::new(),
            var_types: Vec::new(),
            action_decls: Vec::new(),
            task_decls: Vec::new(),
            recipe_decls: Vec::new(),
            task_post_complete: Vec::new(),
            task_params: Vec::new(),
            var_read: Vec::new(),
            recipes: Vec::new(),
        }
    }

    fn member_span(&self, name: &str) -> Option<Span> {
        self.members.get(name).map(|m| match *m {
            Member::Var(v) => self.model.vars[v.index()].span,
            Member::Error(e) => self.model.errors[e.index()].span,
        })
    }
}

/// E0408: an enum is a closed set of values, and every variable starts at one, so an
/// enum without values could type nothing a spec can hold.
fn empty_enum(e: &ast::Enum) -> Diagnostic {
    Diagnostic::new(
        Code::EmptyEnum,
        format!("enum `{}` has no values", e.name.name),
        e.name.span,
        "an enum without values",
    )
    .with_hint(
        "give it at least one value (a variable of it starts at the first one); \
         a type whose values only Rust makes is `opaque`",
    )
}
