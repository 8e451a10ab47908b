//! Typed handles for goals built outside the agents (a mission, a test): a module per
//! agent with one function per variable others may name (`pos::current()`), the
//! domain's functions as terms (`functions::distance(a, b)`), each struct's fields
//! (`.fields().x`), and what the runtime's `roar_runtime::goal` needs to know of each
//! type: which compare (`Equatable`), which order and compute (`Numeric`), and the
//! numbers that stand for a numeric newtype (the language's literals, §3).
//!
//! The handles are the spec's names as Rust items, so a misspelt name, a private
//! variable or a type mismatch is a rustc error where the goal is written. Nested
//! modules reach the rest of the module through `super::` (the runtime through the
//! module's own alias, `super::rt`), so they work whatever the runtime path is.

use proc_macro2::TokenStream;
use quote::quote;

use super::{CodegenError, Gen};
use crate::model::{Type, TypeId, TypeKind, VarKind};

impl Gen<'_> {
    pub(super) fn goals(&self) -> Result<TokenStream, CodegenError> {
        let mut out = TokenStream::new();
        for i in 0..self.model.types.len() {
            out.extend(self.goal_type(TypeId::from_index(i))?);
        }
        out.extend(self.function_terms()?);
        for a in 0..self.model.agents.len() {
            out.extend(self.agent_handles(a)?);
        }
        Ok(out)
    }

    /// A type as written inside a nested module.
    fn outer_type(&self, ty: Type) -> Result<TokenStream, CodegenError> {
        Ok(match ty {
            Type::Named(id) => {
                let name = &self.names.types[id.index()];
                quote!(super::#name)
            }
            Type::Identifier => quote!(super::rt::ConstraintId),
            other => self.rust_type(other)?,
        })
    }

    /// The base number of a numeric type (`f64`, `i64`), if it is one.
    fn numeric_base(&self, ty: Type) -> Option<TokenStream> {
        match ty {
            Type::Int => Some(quote!(i64)),
            Type::Double => Some(quote!(f64)),
            Type::Named(id) => match &self.model.ty(id).kind {
                TypeKind::Newtype { base } => self.numeric_base(*base),
                _ => None,
            },
            _ => None,
        }
    }

    fn goal_type(&self, id: TypeId) -> Result<TokenStream, CodegenError> {
        let ty = Type::Named(id);
        let name = &self.names.types[id.index()];
        let mut out = TokenStream::new();
        if self.is_plain(ty) {
            out.extend(quote!(impl rt::goal::Equatable for #name {}));
        }
        if let Some(base) = self.numeric_base(ty) {
            out.extend(quote! {
                impl rt::goal::Numeric for #name {}

                /// A number stands for the newtype in a goal, as a literal does in the
                /// spec.
                impl rt::goal::IntoTerm<#name> for #base {
                    fn into_term(self) -> rt::goal::Term<#name> {
                        rt::goal::Term::from_value(self.to_value())
                    }
                }
            });
        }
        if let (TypeKind::Struct { fields }, Some(terms)) =
            (&self.model.ty(id).kind, &self.names.field_terms[id.index()])
        {
            let idents = &self.names.fields[id.index()];
            let spec_fields = fields.iter().map(|f| &f.name);
            let types = fields
                .iter()
                .map(|f| self.rust_type(f.ty))
                .collect::<Result<Vec<_>, _>>()?;
            let docs = fields.iter().map(|f| {
                self.doc(
                    "",
                    f.span,
                    &format!("field `{}` of `{}`", f.name, self.model.ty(id).name),
                )
            });
            let spec_name = &self.model.ty(id).name;
            let doc = self.doc(
                &format!(
                    " The terms of the fields of a `{spec_name}` term: `term.fields().{}`.",
                    idents.first().map(|f| f.to_string()).unwrap_or_default()
                ),
                self.model.ty(id).span,
                &format!("struct `{spec_name}`"),
            );
            out.extend(quote! {
                #doc
                #[derive(Clone, Debug)]
                pub struct #terms {
                    #(#docs pub #idents: rt::goal::Term<#types>,)*
                }

                impl rt::goal::HasFields for #name {
                    type Fields = #terms;
                    fn fields(term: rt::goal::Term<Self>) -> #terms {
                        #terms { #(#idents: term.clone().field(#spec_fields),)* }
                    }
                }
            });
        }
        Ok(out)
    }

    /// `functions`: each pure function as a term of its arguments' terms.
    fn function_terms(&self) -> Result<TokenStream, CodegenError> {
        if self.model.functions.is_empty() {
            return Ok(quote!());
        }
        let mut fns = Vec::new();
        for (i, f) in self.model.functions.iter().enumerate() {
            let name = &self.names.functions[i];
            let params = &self.names.function_params[i];
            let types = f
                .params
                .iter()
                .map(|p| self.outer_type(p.ty))
                .collect::<Result<Vec<_>, _>>()?;
            let ret = self.outer_type(f.ret)?;
            let spec_name = &f.name;
            let doc = self.doc(
                &format!(" `{spec_name}(..)` as a term of its arguments' terms."),
                f.span,
                &format!("function `{spec_name}`"),
            );
            fns.push(quote! {
                #doc
                pub fn #name(#(#params: impl super::rt::goal::IntoTerm<#types>),*)
                    -> super::rt::goal::Term<#ret> {
                    super::rt::goal::Term::call(
                        #spec_name,
                        vec![#(super::rt::goal::IntoTerm::into_term(#params).expr().clone()),*],
                    )
                }
            });
        }
        Ok(quote! {
            /// The domain's pure functions as terms, for typed goals:
            /// `functions::distance(pos::goal(), pos::current()).lt(1.0)`.
            pub mod functions {
                #(#fns)*
            }
        })
    }

    /// The module of an agent's handles: one function per controllable or readable
    /// variable (private ones have none: nothing outside the agent may name them).
    fn agent_handles(&self, a: usize) -> Result<TokenStream, CodegenError> {
        let agent = &self.model.agents[a];
        let (module, vars) = &self.names.handles[a];
        let mut fns = Vec::new();
        for (v, handle) in agent.vars.iter().zip(vars) {
            let Some(handle) = handle else { continue };
            let ty = self.outer_type(v.ty)?;
            let (agent_name, var_name) = (&agent.name, &v.name);
            let kind = match v.kind {
                VarKind::Controllable => "controllable",
                VarKind::Readable => "readable",
                VarKind::Private => "private",
            };
            let doc = self.doc(
                &format!(" `{agent_name}::{var_name}` as a term."),
                v.span,
                &format!("{kind} variable `{var_name}` of `{agent_name}`"),
            );
            fns.push(quote! {
                #doc
                pub fn #handle() -> super::rt::goal::Term<#ty> {
                    super::rt::goal::Term::var(#agent_name, #var_name)
                }
            });
        }
        if fns.is_empty() {
            return Ok(quote!());
        }
        let doc = self.doc(
            &format!(
                " Typed handles on the variables of `{}`, for goals built outside the agents.",
                agent.name
            ),
            agent.span,
            &format!("agent `{}`", agent.name),
        );
        Ok(quote! {
            #doc
            pub mod #module {
                #(#fns)*
            }
        })
    }
}
