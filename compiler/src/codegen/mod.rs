//! Code generation: from the checker's typed [`Model`] to one Rust module that runs on
//! `roar-runtime` (docs/DESIGN.md, §2).
//!
//! The generator builds tokens with `quote`, parses them into a `syn` file and prints
//! them with `prettyplease`, so the output is formatted and, because every input is
//! walked in declaration order and names are handed out deterministically
//! ([`names`]), byte-for-byte the same for the same specs. The header naming the
//! sources is added as text after formatting: `quote` drops comments, and an
//! `include!`d file may not start with `//!` or `#![..]` (docs/DESIGN.md, §9 trap 3).
//!
//! The module is laid out for its reader: the domain's types, the `Domain` trait of
//! pure functions, then per agent its error enum, its action trait, its model (each
//! condition as a logic term and as a compiled evaluator) and its recipe bodies, then
//! the constructor `agents(Implementations { .. })`, the remote forwarding of actions
//! (`Forwarded`, `dispatch`). The glue every spec set shares (conversions to the
//! runtime's values, variable reads) is the runtime's `roar_runtime::spec`, so a
//! generated file holds only what its specs say. The generator is split the same way:
//! `types.rs` (types and the domain), `agent.rs` (agents and the constructor),
//! `rules.rs` (the domain's rules in each agent's model), `remote.rs`, `expr.rs` (terms
//! and typed Rust); [`list`] names what it generates.
//!
//! Every public item's doc says which spec item it comes from and where (`From
//! `specs/pos.roar:12`, task `goto``), with the file named as the header names it: the
//! build names files relative to its crate, so the text is the same on every machine.
//!
//! The core does no IO: [`generate`] is a pure function; the CLI and the build API
//! write the result.

mod agent;
mod expr;
mod goals;
pub mod list;
pub mod names;
mod remote;
mod rules;
mod types;

use std::cell::RefCell;
use std::fmt;

use proc_macro2::{Ident, TokenStream};
use quote::quote;

use crate::diagnostics::Span;
use crate::model::{LocalId, Model, Type, TypeKind, VarKind};
use crate::source::SourceDb;
use names::{Namespace, ident, snake_case, upper_camel};

/// Why code could not be generated for a checked model: a construct the generator does
/// not support yet, or a model that breaks one of its documented invariants.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CodegenError {
    Unsupported(String),
    Internal(String),
}

impl CodegenError {
    fn unsupported(what: &str) -> Self {
        CodegenError::Unsupported(what.to_string())
    }

    fn internal(what: &str) -> Self {
        CodegenError::Internal(what.to_string())
    }
}

impl fmt::Display for CodegenError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CodegenError::Unsupported(what) => write!(f, "code generation does not support {what}"),
            CodegenError::Internal(what) => {
                write!(
                    f,
                    "internal error of the code generator: {what} (please report it)"
                )
            }
        }
    }
}

impl std::error::Error for CodegenError {}

/// How the generated file introduces itself and its items.
#[derive(Clone, Copy, Debug)]
pub struct Header<'a> {
    /// The spec files it comes from, in the order of their ids in `db`, as the header
    /// and the items' docs name them (relative paths keep the output the same on every
    /// machine).
    pub sources: &'a [String],
    /// The files' text, for the line each item's doc names.
    pub db: &'a SourceDb,
}

/// The crate path the generated code reaches the runtime by, when the user's crate
/// does not call it `roar_runtime` (a renamed dependency, a re-export).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RuntimePath(String);

impl RuntimePath {
    /// A path of plain segments (`::roar_runtime`, `crate::deps::roar`), or why not.
    pub fn parse(path: &str) -> Result<RuntimePath, String> {
        let parsed: syn::Path = syn::parse_str(path)
            .map_err(|e| format!("the runtime path `{path}` is not a Rust path: {e}"))?;
        if parsed
            .segments
            .iter()
            .any(|s| !matches!(s.arguments, syn::PathArguments::None))
        {
            return Err(format!(
                "the runtime path `{path}` names a crate or module, without generic arguments"
            ));
        }
        let segments: Vec<String> = parsed
            .segments
            .iter()
            .map(|s| s.ident.to_string())
            .collect();
        let leading = if parsed.leading_colon.is_some() {
            "::"
        } else {
            ""
        };
        Ok(RuntimePath(format!("{leading}{}", segments.join("::"))))
    }

    /// The path as written in generated attributes: `::roar_runtime`.
    fn text(&self) -> &str {
        &self.0
    }

    fn tokens(&self) -> Result<TokenStream, CodegenError> {
        self.0
            .parse()
            .map_err(|e| CodegenError::Internal(format!("the runtime path: {e}")))
    }
}

impl Default for RuntimePath {
    fn default() -> Self {
        RuntimePath("::roar_runtime".into())
    }
}

/// The Rust module for `model`, formatted, header first, over the runtime at `runtime`.
pub fn generate(
    model: &Model,
    header: &Header,
    runtime: &RuntimePath,
) -> Result<String, CodegenError> {
    let generator = Gen::new(model, header, runtime)?;
    let tokens = generator.module()?;
    let file: syn::File = syn::parse2(tokens)
        .map_err(|e| CodegenError::Internal(format!("the generated tokens do not parse: {e}")))?;
    let mut out = header_text(header);
    out.push_str(&spaced(&prettyplease::unparse(&file)));
    Ok(out)
}

/// A blank line after every top-level item (prettyplease puts none), for the reader.
fn spaced(code: &str) -> String {
    let mut out = String::with_capacity(code.len() + code.len() / 20);
    let mut lines = code.lines().peekable();
    while let Some(line) = lines.next() {
        out.push_str(line);
        out.push('\n');
        let ends_item = !line.starts_with(' ') && (line.ends_with('}') || line.ends_with(';'));
        let next_is_item = lines
            .peek()
            .is_some_and(|next| !next.is_empty() && !next.starts_with(' '));
        if ends_item
            && next_is_item
            && !(line.starts_with("use ")
                && lines
                    .peek()
                    .is_some_and(|n| n.starts_with("use ") || n.starts_with("#[")))
        {
            out.push('\n');
        }
    }
    out
}

fn header_text(header: &Header) -> String {
    let mut out = String::from("// @generated by roarc: do not edit.\n");
    if header.sources.is_empty() {
        out.push_str("// Source: an empty spec set.\n");
    } else {
        out.push_str("// Sources:\n");
        for source in header.sources {
            out.push_str(&format!("//   {}\n", one_line(source)));
        }
    }
    out.push('\n');
    out
}

/// A newline in a path would end a comment: keep each mention of a file one line.
fn one_line(text: &str) -> String {
    text.chars()
        .map(|c| if c.is_control() { '?' } else { c })
        .collect()
}

/// Rust names of everything the module declares, decided once up front.
struct Names {
    /// Per [`crate::model::TypeId`].
    types: Vec<Ident>,
    /// Per struct type, its fields; empty for other types.
    fields: Vec<Vec<Ident>>,
    /// Per enum type, its values; empty for other types.
    variants: Vec<Vec<Ident>>,
    /// Per function, its `Domain` method.
    functions: Vec<Ident>,
    /// Per function, its parameters.
    function_params: Vec<Vec<Ident>>,
    /// The type parameter of `Implementations` for the domain.
    domain_impl: Ident,
    agents: Vec<AgentNames>,
    /// Per struct type, the struct of its fields' terms (`PointFields`); `None` for
    /// other types.
    field_terms: Vec<Option<Ident>>,
    /// Per agent, the module of its typed handles, and per variable its handle (`None`
    /// for a private variable: nothing outside the agent may name it).
    handles: Vec<(Ident, Vec<Option<Ident>>)>,
}

struct AgentNames {
    error: Ident,
    error_variants: Vec<Ident>,
    actions_trait: Ident,
    /// The typed context its actions receive, and per variable its getter and setter.
    context: Ident,
    context_methods: Vec<(Ident, Ident)>,
    actions: Vec<Ident>,
    action_params: Vec<Vec<Ident>>,
    model_fn: Ident,
    /// The field of `Implementations` for this agent's actions.
    param: Ident,
    /// Its type parameter.
    impl_type: Ident,
    recipes: Vec<Ident>,
    ends: Vec<Ident>,
    /// Per recipe, its locals.
    locals: Vec<Vec<Ident>>,
}

/// Type-namespace names the module uses itself or that would shadow the prelude.
const RESERVED_TYPES: &[&str] = &[
    // The module's own aliases and modules (agents' handle modules share the namespace).
    "rt",
    "t",
    "functions",
    "Agents",
    "Implementations",
    "AllActions",
    "Forwarded",
    "Domain",
    "Self",
    "Result",
    "Option",
    "Some",
    "None",
    "Ok",
    "Err",
    "String",
    "Vec",
    "Box",
    "Send",
    "Sync",
    "Sized",
    "Clone",
    "Copy",
    "Default",
    "Debug",
    "Eq",
    "PartialEq",
    "Ord",
    "PartialOrd",
    "Hash",
    "Fn",
    "FnMut",
    "FnOnce",
    "Drop",
    "Iterator",
    "Into",
    "From",
    "ToString",
    "Future",
    "Unpin",
];

/// Value-namespace names the module declares itself.
const RESERVED_VALUES: &[&str] = &["agents", "dispatch", "runtime_domain", "spec_vocabulary"];

/// Names a recipe body uses itself.
const RESERVED_LOCALS: &[&str] = &[
    "ctx", "acting", "domain", "actions", "scope", "t", "rt", "support",
];

impl Names {
    fn new(model: &Model) -> Names {
        let mut types_ns = Namespace::camel(RESERVED_TYPES);
        let mut values_ns = Namespace::with_reserved(RESERVED_VALUES);
        let types = model
            .types
            .iter()
            .map(|t| ident(&types_ns.claim(&upper_camel(&t.name))))
            .collect();
        let mut fields = Vec::new();
        let mut variants = Vec::new();
        for t in &model.types {
            let mut ns = Namespace::default();
            fields.push(match &t.kind {
                TypeKind::Struct { fields } => fields
                    .iter()
                    .map(|f| ident(&ns.claim(&snake_case(&f.name))))
                    .collect(),
                _ => Vec::new(),
            });
            let mut ns = Namespace::camel(&[]);
            variants.push(match &t.kind {
                TypeKind::Enum { values } => values
                    .iter()
                    .map(|v| ident(&ns.claim(&upper_camel(&v.name))))
                    .collect(),
                _ => Vec::new(),
            });
        }
        let mut fn_ns = Namespace::default();
        let functions = model
            .functions
            .iter()
            .map(|f| ident(&fn_ns.claim(&snake_case(&f.name))))
            .collect();
        let function_params = model.functions.iter().map(|f| params(&f.params)).collect();
        let mut params_ns = Namespace::with_reserved(&["domain"]);
        let agents = model
            .agents
            .iter()
            .map(|a| {
                let camel = upper_camel(&a.name);
                let snake = snake_case(&a.name);
                let mut error_ns = Namespace::camel(&[]);
                let mut action_ns = Namespace::default();
                AgentNames {
                    error: ident(&types_ns.claim(&format!("{camel}Error"))),
                    error_variants: a
                        .errors
                        .iter()
                        .map(|e| ident(&error_ns.claim(&upper_camel(&e.name))))
                        .collect(),
                    actions_trait: ident(&types_ns.claim(&format!("{camel}Actions"))),
                    context: ident(&types_ns.claim(&format!("{camel}Context"))),
                    context_methods: context_methods(&a.vars),
                    actions: a
                        .actions
                        .iter()
                        .map(|x| ident(&action_ns.claim(&snake_case(&x.name))))
                        .collect(),
                    action_params: a
                        .actions
                        .iter()
                        .map(|x| params_after(&x.params, &["self", "ctx"]))
                        .collect(),
                    model_fn: ident(&values_ns.claim(&format!("{snake}_model"))),
                    param: ident(&params_ns.claim(&snake)),
                    impl_type: ident(&types_ns.claim(&format!("{camel}Impl"))),
                    recipes: a
                        .recipes
                        .iter()
                        .map(|r| {
                            ident(&values_ns.claim(&format!("{snake}_{}", snake_case(&r.name))))
                        })
                        .collect(),
                    ends: a
                        .recipes
                        .iter()
                        .map(|r| {
                            ident(&values_ns.claim(&format!("{snake}_{}_end", snake_case(&r.name))))
                        })
                        .collect(),
                    locals: a
                        .recipes
                        .iter()
                        .map(|r| {
                            let mut ns = Namespace::with_reserved(RESERVED_LOCALS);
                            r.locals
                                .iter()
                                .map(|l| ident(&ns.claim(&snake_case(&l.name))))
                                .collect()
                        })
                        .collect(),
                }
            })
            .collect();
        let domain_impl = ident(&types_ns.claim("DomainImpl"));
        // Claimed last, so that the names above stay what they were before typed goals.
        let field_terms = model
            .types
            .iter()
            .map(|t| match t.kind {
                TypeKind::Struct { .. } => Some(ident(
                    &types_ns.claim(&format!("{}Fields", upper_camel(&t.name))),
                )),
                _ => None,
            })
            .collect();
        let handles = model
            .agents
            .iter()
            .map(|a| {
                let module = ident(&types_ns.claim(&snake_case(&a.name)));
                let mut ns = Namespace::default();
                let vars = a
                    .vars
                    .iter()
                    .map(|v| {
                        (v.kind != VarKind::Private).then(|| ident(&ns.claim(&snake_case(&v.name))))
                    })
                    .collect();
                (module, vars)
            })
            .collect();
        Names {
            types,
            fields,
            variants,
            functions,
            function_params,
            domain_impl,
            agents,
            field_terms,
            handles,
        }
    }
}

/// Parameter names of a function (`self` is taken by the method).
fn params(params: &[crate::model::Param]) -> Vec<Ident> {
    params_after(params, &["self"])
}

/// Parameter names after the `reserved` ones (an action's `self` and `ctx`).
fn params_after(params: &[crate::model::Param], reserved: &[&str]) -> Vec<Ident> {
    let mut ns = Namespace::with_reserved(reserved);
    params
        .iter()
        .map(|p| ident(&ns.claim(&snake_case(&p.name))))
        .collect()
}

/// Methods of `rt::ActionContext`, which the typed context derefs to: a variable's
/// getter or setter never hides one.
const ACTION_CONTEXT_METHODS: &[&str] = &[
    "agent",
    "set",
    "get",
    "values",
    "is_paused",
    "paused",
    "resumed",
    "state",
    "is_cancelled",
    "ended",
    "clone",
    "deref",
];

/// Per variable of an agent, in declaration order, its getter (`at`) and setter
/// (`set_at`) on the agent's typed action context.
fn context_methods(vars: &[crate::model::Variable]) -> Vec<(Ident, Ident)> {
    let mut ns = Namespace::with_reserved(ACTION_CONTEXT_METHODS);
    vars.iter()
        .map(|v| {
            let snake = snake_case(&v.name);
            let getter = ident(&ns.claim(&snake));
            let setter = ident(&ns.claim(&format!("set_{}", snake.trim_start_matches("r#"))));
            (getter, setter)
        })
        .collect()
}

/// The generator's state: the model, its Rust names, and the recipe being emitted
/// (whose locals the expressions refer to) or the rule (whose logic variables they
/// are).
struct Gen<'m> {
    model: &'m Model,
    header: &'m Header<'m>,
    runtime: &'m RuntimePath,
    names: Names,
    current_locals: RefCell<Vec<Ident>>,
    /// The logic variables of the rule being emitted; empty outside a rule.
    current_holes: RefCell<Vec<String>>,
}

/// While it lives, terms are a rule's ([`Gen::enter_rule`]).
struct InRule<'g>(&'g RefCell<Vec<String>>);

impl Drop for InRule<'_> {
    fn drop(&mut self) {
        self.0.borrow_mut().clear();
    }
}

impl<'m> Gen<'m> {
    fn new(
        model: &'m Model,
        header: &'m Header<'m>,
        runtime: &'m RuntimePath,
    ) -> Result<Self, CodegenError> {
        Ok(Gen {
            model,
            header,
            runtime,
            names: Names::new(model),
            current_locals: RefCell::new(Vec::new()),
            current_holes: RefCell::new(Vec::new()),
        })
    }

    /// `From `specs/pos.roar:12`, task `goto`.`: where the spec item `what` of a
    /// generated item was written, for its doc.
    fn origin(&self, span: Span, what: &str) -> String {
        let file = self
            .header
            .sources
            .get(span.file as usize)
            .map_or("?", String::as_str);
        let line = if (span.file as usize) < self.header.db.len() {
            self.header
                .db
                .get(span.file)
                .line_col(span.start as usize)
                .0
        } else {
            0
        };
        format!(" From `{}:{line}`, {what}.", one_line(file))
    }

    /// The doc attributes of a generated item: what it is, then where it comes from.
    fn doc(&self, summary: &str, span: Span, what: &str) -> TokenStream {
        let origin = self.origin(span, what);
        if summary.is_empty() {
            return quote!(#[doc = #origin]);
        }
        quote! {
            #[doc = #summary]
            #[doc = ""]
            #[doc = #origin]
        }
    }

    fn local_name(&self, local: LocalId) -> Result<Ident, CodegenError> {
        self.current_locals
            .borrow()
            .get(local.index())
            .cloned()
            .ok_or_else(|| CodegenError::internal("a local outside its recipe"))
    }

    /// The logic variable `local` of the rule being emitted, if one is.
    fn hole_name(&self, local: LocalId) -> Option<String> {
        self.current_holes.borrow().get(local.index()).cloned()
    }

    /// Emits the terms of a rule whose logic variables are `holes` until the guard
    /// drops: its locals are those variables.
    fn enter_rule(&self, holes: Vec<String>) -> InRule<'_> {
        *self.current_holes.borrow_mut() = holes;
        InRule(&self.current_holes)
    }

    /// The Rust type of a spec type.
    fn rust_type(&self, ty: Type) -> Result<TokenStream, CodegenError> {
        Ok(match ty {
            Type::Bool => quote!(bool),
            Type::Int => quote!(i64),
            Type::Double => quote!(f64),
            Type::String => quote!(String),
            Type::Identifier => quote!(rt::ConstraintId),
            Type::Failure => return Err(CodegenError::unsupported("a value of type `failure`")),
            Type::Named(id) => {
                let name = &self.names.types[id.index()];
                quote!(#name)
            }
        })
    }

    /// Whether values of `ty` are `Copy` in Rust.
    fn is_copy(&self, ty: Type) -> bool {
        match ty {
            Type::Bool | Type::Int | Type::Double | Type::Identifier => true,
            Type::String | Type::Failure => false,
            Type::Named(id) => match &self.model.ty(id).kind {
                TypeKind::Enum { .. } => true,
                TypeKind::Newtype { base } => self.is_copy(*base),
                TypeKind::Struct { fields } => fields.iter().all(|f| self.is_copy(f.ty)),
                TypeKind::Opaque => false,
            },
        }
    }

    /// Whether a pure function takes `ty` by value (`Copy` types) or by reference.
    fn by_value(&self, ty: Type) -> bool {
        self.is_copy(ty)
    }

    /// Whether `ty` holds no opaque value, and so can be compared and serialized.
    fn is_plain(&self, ty: Type) -> bool {
        match ty {
            Type::Named(id) => match &self.model.ty(id).kind {
                TypeKind::Opaque => false,
                TypeKind::Struct { fields } => fields.iter().all(|f| self.is_plain(f.ty)),
                TypeKind::Newtype { base } => self.is_plain(*base),
                TypeKind::Enum { .. } => true,
            },
            _ => true,
        }
    }

    fn module(&self) -> Result<TokenStream, CodegenError> {
        let types = self.types()?;
        let domain = self.domain_trait()?;
        let runtime_domain = self.runtime_domain()?;
        let vocabulary = self.vocabulary_fn();
        let agents = (0..self.model.agents.len())
            .map(|a| self.agent(crate::model::AgentId::from_index(a)))
            .collect::<Result<Vec<_>, _>>()?;
        let constructor = self.constructor()?;
        let remote = self.remote()?;
        let goals = self.goals()?;
        let runtime = self.runtime.tokens()?;
        Ok(quote! {
            use #runtime as rt;
            #[allow(unused_imports)]
            use rt::expr::build as t;
            #[allow(unused_imports)]
            use rt::spec::SpecValue as _;

            #types
            #domain
            #(#agents)*
            #constructor
            #remote
            #runtime_domain
            #vocabulary
            #goals
        })
    }
}
