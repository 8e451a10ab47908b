//! The logic domain in Rust: the spec's types as plain Rust types, each with its
//! conversion to and from the runtime's dynamic values, the `Domain` trait of pure
//! functions the user implements, and the bridge that lets the runtime's interpreter
//! call those functions by name (`runtime_domain`).
//!
//! Derives follow what a type holds: every type is `Clone + Debug + Default`; one
//! without an opaque value inside is also `PartialEq` and serde; one made only of
//! `Copy` parts is `Copy` (pure functions then take it by value, others by reference).
//! Serde is reached through the runtime's re-export (`#[serde(crate = ...)]`), so the
//! user's crate needs no serde of its own.
//! Opaque types wrap the runtime's `Opaque`, so the user's data rides along unseen.

use proc_macro2::TokenStream;
use quote::quote;

use super::{CodegenError, Gen};
use crate::model::{Type, TypeDef, TypeId, TypeKind};

impl Gen<'_> {
    pub(super) fn types(&self) -> Result<TokenStream, CodegenError> {
        let mut out = TokenStream::new();
        for (i, def) in self.model.types.iter().enumerate() {
            out.extend(self.type_def(TypeId::from_index(i), def)?);
        }
        Ok(out)
    }

    fn derives(&self, id: TypeId) -> TokenStream {
        let ty = Type::Named(id);
        let copy = if self.is_copy(ty) {
            quote!(Copy,)
        } else {
            quote!()
        };
        let plain = if self.is_plain(ty) {
            quote!(PartialEq, rt::serde::Serialize, rt::serde::Deserialize,)
        } else {
            quote!()
        };
        let serde_crate = if self.is_plain(ty) {
            self.serde_crate()
        } else {
            quote!()
        };
        // `identifier` (the runtime's `ConstraintId`) has no `Default`: such a struct
        // gets a written one (`manual_default`).
        let default = if self.has_identifier_field(id) {
            quote!()
        } else {
            quote!(Default,)
        };
        quote!(#[derive(Clone, #copy Debug, #default #plain)] #serde_crate)
    }

    /// `#[serde(crate = "::roar_runtime::serde")]`: serde's derives name the runtime's
    /// re-export instead of a serde of the user's crate.
    fn serde_crate(&self) -> TokenStream {
        let path = format!("{}::serde", self.runtime.text());
        quote!(#[serde(crate = #path)])
    }

    fn has_identifier_field(&self, id: TypeId) -> bool {
        matches!(&self.model.ty(id).kind, TypeKind::Struct { fields }
            if fields.iter().any(|f| f.ty == Type::Identifier))
    }

    /// The value a variable or field of type `ty` starts at without an initial value.
    pub(super) fn default_value(&self, ty: Type) -> Result<TokenStream, CodegenError> {
        if ty == Type::Identifier {
            return Ok(quote!(rt::ConstraintId(0)));
        }
        let t = self.rust_type(ty)?;
        Ok(quote!(<#t as Default>::default()))
    }

    fn manual_default(
        &self,
        id: TypeId,
        fields: &[crate::model::Field],
    ) -> Result<TokenStream, CodegenError> {
        if !self.has_identifier_field(id) {
            return Ok(quote!());
        }
        let name = &self.names.types[id.index()];
        let idents = &self.names.fields[id.index()];
        let values = fields
            .iter()
            .map(|f| self.default_value(f.ty))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(quote! {
            impl Default for #name {
                fn default() -> Self {
                    #name { #(#idents: #values,)* }
                }
            }
        })
    }

    fn type_def(&self, id: TypeId, def: &TypeDef) -> Result<TokenStream, CodegenError> {
        let name = &self.names.types[id.index()];
        let spec_name = &def.name;
        let kind = match &def.kind {
            TypeKind::Struct { .. } => "struct",
            TypeKind::Newtype { .. } => "newtype",
            TypeKind::Enum { .. } => "enum",
            TypeKind::Opaque => "opaque type",
        };
        let doc = self.doc("", def.span, &format!("{kind} `{spec_name}`"));
        Ok(match &def.kind {
            TypeKind::Struct { fields } => {
                let derives = self.derives(id);
                let idents = &self.names.fields[id.index()];
                let mut decls = Vec::new();
                for (f, field) in idents.iter().zip(fields) {
                    let ty = self.rust_type(field.ty)?;
                    let rename = serde_rename(self.is_plain(Type::Named(id)), &field.name, f);
                    let field_doc = self.doc("", field.span, &format!("field `{}`", field.name));
                    decls.push(quote!(#field_doc #rename pub #f: #ty));
                }
                let spec_fields = fields.iter().map(|f| &f.name);
                let spec_fields2 = spec_fields.clone();
                let default = self.manual_default(id, fields)?;
                quote! {
                    #doc
                    #derives
                    pub struct #name { #(#decls,)* }

                    #default

                    impl rt::spec::SpecValue for #name {
                        fn to_value(&self) -> rt::Value {
                            rt::Value::structure(#spec_name, &[#((#spec_fields, self.#idents.to_value())),*])
                        }
                        fn from_value(value: &rt::Value) -> Result<Self, rt::value::EvalError> {
                            rt::spec::check_struct(value, #spec_name)?;
                            Ok(#name {
                                #(#idents: rt::spec::SpecValue::from_value(value.field(#spec_fields2)?)?,)*
                            })
                        }
                    }
                }
            }
            TypeKind::Newtype { base } => {
                let derives = self.derives(id);
                let ordered = if self.is_plain(*base) {
                    quote!(#[derive(PartialOrd)])
                } else {
                    quote!()
                };
                let transparent = if self.is_plain(*base) {
                    quote!(#[serde(transparent)])
                } else {
                    quote!()
                };
                let base = self.rust_type(*base)?;
                quote! {
                    #doc
                    #derives
                    #ordered
                    #transparent
                    pub struct #name(pub #base);

                    impl rt::spec::SpecValue for #name {
                        fn to_value(&self) -> rt::Value {
                            self.0.to_value()
                        }
                        fn from_value(value: &rt::Value) -> Result<Self, rt::value::EvalError> {
                            rt::spec::SpecValue::from_value(value).map(#name)
                        }
                    }
                }
            }
            TypeKind::Enum { values } => {
                if values.is_empty() {
                    return Err(CodegenError::internal(
                        "an enum without values (the checker rejects it: E0408)",
                    ));
                }
                let idents = &self.names.variants[id.index()];
                let spec_values: Vec<&String> = values.iter().map(|v| &v.name).collect();
                let decls = idents
                    .iter()
                    .zip(values)
                    .enumerate()
                    .map(|(i, (v, value))| {
                        let default = if i == 0 { quote!(#[default]) } else { quote!() };
                        let rename = serde_rename(true, &value.name, v);
                        let doc = self.doc("", value.span, &format!("value `{}`", value.name));
                        quote!(#doc #default #rename #v)
                    });
                let serde_crate = self.serde_crate();
                quote! {
                    #doc
                    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, rt::serde::Serialize, rt::serde::Deserialize)]
                    #serde_crate
                    pub enum #name { #(#decls,)* }

                    impl rt::spec::SpecValue for #name {
                        fn to_value(&self) -> rt::Value {
                            let variant = match self { #(#name::#idents => #spec_values,)* };
                            rt::Value::enumeration(#spec_name, variant)
                        }
                        fn from_value(value: &rt::Value) -> Result<Self, rt::value::EvalError> {
                            match value {
                                rt::Value::Enum { ty, variant } if &**ty == #spec_name => match &**variant {
                                    #(#spec_values => Ok(#name::#idents),)*
                                    _ => Err(rt::spec::mismatch(#spec_name, value)),
                                },
                                _ => Err(rt::spec::mismatch(#spec_name, value)),
                            }
                        }
                    }
                }
            }
            TypeKind::Opaque => {
                let summary = format!(
                    " It carries any `Send + Sync` value of yours, which [`{name}::get`] gives \
                     back. Its default holds `()`."
                );
                let origin = self.origin(def.span, &format!("opaque type `{spec_name}`"));
                quote! {
                    #[doc = #origin]
                    #[doc = ""]
                    #[doc = #summary]
                    #[derive(Clone, Debug)]
                    pub struct #name(pub rt::Opaque);

                    impl #name {
                        pub fn new<T: ::std::any::Any + Send + Sync>(data: T) -> Self {
                            #name(rt::Opaque::new(#spec_name, data))
                        }

                        /// Your value, when it has type `T`.
                        pub fn get<T: ::std::any::Any>(&self) -> Option<&T> {
                            self.0.downcast_ref()
                        }
                    }

                    impl Default for #name {
                        fn default() -> Self {
                            #name::new(())
                        }
                    }

                    impl rt::spec::SpecValue for #name {
                        fn to_value(&self) -> rt::Value {
                            rt::Value::Opaque(self.0.clone())
                        }
                        fn from_value(value: &rt::Value) -> Result<Self, rt::value::EvalError> {
                            match value {
                                rt::Value::Opaque(o) if o.type_name() == #spec_name => Ok(#name(o.clone())),
                                _ => Err(rt::spec::mismatch(#spec_name, value)),
                            }
                        }
                    }
                }
            }
        })
    }

    /// A pure function parameter's type: by value when `Copy`, else by reference.
    fn param_type(&self, ty: Type) -> Result<TokenStream, CodegenError> {
        if self.by_value(ty) {
            return self.rust_type(ty);
        }
        if ty == Type::String {
            return Ok(quote!(&str));
        }
        let t = self.rust_type(ty)?;
        Ok(quote!(&#t))
    }

    pub(super) fn domain_trait(&self) -> Result<TokenStream, CodegenError> {
        let mut methods = Vec::new();
        for (i, f) in self.model.functions.iter().enumerate() {
            let name = &self.names.functions[i];
            let params = &self.names.function_params[i];
            let types = f
                .params
                .iter()
                .map(|p| self.param_type(p.ty))
                .collect::<Result<Vec<_>, _>>()?;
            let ret = self.rust_type(f.ret)?;
            let doc = self.doc("", f.span, &format!("function `{}`", f.name));
            methods.push(quote! {
                #doc
                fn #name(&self, #(#params: #types),*) -> #ret;
            });
        }
        Ok(quote! {
            /// The pure functions of the logic domain, written by you. They must be
            /// functions of their arguments: the reasoner calls them when it likes.
            pub trait Domain: Send + Sync + 'static {
                #(#methods)*
            }
        })
    }

    /// `spec_vocabulary`: the spec set's types and pure functions as the agents'
    /// descriptions give them (`rt::description::SpecVocabulary`), with one agent's
    /// variables and their declared types; none without an agent (nothing would call
    /// it).
    pub(super) fn vocabulary_fn(&self) -> TokenStream {
        if self.model.agents.is_empty() {
            return quote!();
        }
        let model = self.model;
        let types = model.types.iter().map(|t| {
            let name = &t.name;
            match &t.kind {
                TypeKind::Struct { fields } => {
                    let fields = fields.iter().map(|f| {
                        let (field, ty) = (&f.name, model.type_name(f.ty));
                        quote!((#field.into(), #ty.into()))
                    });
                    quote!(rt::description::TypeDescription::Struct {
                        name: #name.into(),
                        fields: Vec::from([#(#fields),*]),
                    })
                }
                TypeKind::Enum { values } => {
                    let values = values.iter().map(|v| &v.name);
                    quote!(rt::description::TypeDescription::Enum {
                        name: #name.into(),
                        variants: Vec::from([#(#values.into()),*]),
                    })
                }
                TypeKind::Newtype { base } => {
                    let base = model.type_name(*base);
                    quote!(rt::description::TypeDescription::Newtype {
                        name: #name.into(),
                        base: #base.into(),
                    })
                }
                TypeKind::Opaque => {
                    quote!(rt::description::TypeDescription::Opaque { name: #name.into() })
                }
            }
        });
        let functions = model.functions.iter().map(|f| {
            let (name, ret) = (&f.name, model.type_name(f.ret));
            let params = f.params.iter().map(|p| {
                let (param, ty) = (&p.name, model.type_name(p.ty));
                quote!((#param.into(), #ty.into()))
            });
            quote!(rt::description::FunctionDescription {
                name: #name.into(),
                params: Vec::from([#(#params),*]),
                ret: #ret.into(),
            })
        });
        quote! {
            /// The spec set's types and pure functions, and an agent's variables with
            /// their declared types: what the agent's description gives a client of a
            /// running system (the `roar` command line checks goals against it).
            fn spec_vocabulary(var_types: &[(&str, &str)]) -> rt::description::SpecVocabulary {
                rt::description::SpecVocabulary {
                    var_types: var_types
                        .iter()
                        .map(|(var, ty)| (var.to_string(), ty.to_string()))
                        .collect(),
                    types: Vec::from([#(#types),*]),
                    functions: Vec::from([#(#functions),*]),
                }
            }
        }
    }

    /// `runtime_domain`: the user's functions, callable by name on dynamic values.
    pub(super) fn runtime_domain(&self) -> Result<TokenStream, CodegenError> {
        let mut entries = Vec::new();
        for (i, f) in self.model.functions.iter().enumerate() {
            let name = &self.names.functions[i];
            let spec_name = &f.name;
            let arity = f.params.len();
            let slots: Vec<_> = (0..arity).map(|k| quote::format_ident!("a{k}")).collect();
            let mut args = Vec::new();
            for (slot, p) in slots.iter().zip(&f.params) {
                let ty = self.rust_type(p.ty)?;
                let value = quote!(rt::spec::arg::<#ty>(#slot)?);
                args.push(if self.by_value(p.ty) {
                    value
                } else {
                    quote!(&#value)
                });
            }
            entries.push(quote! {
                .with_function(#spec_name, {
                    let domain = ::std::sync::Arc::clone(domain);
                    move |args: &[rt::Value]| match args {
                        [#(#slots),*] => Ok(domain.#name(#(#args),*).to_value()),
                        _ => Err(rt::spec::arity(#spec_name, #arity, args.len())),
                    }
                })
            });
        }
        let param = if entries.is_empty() {
            quote!(_domain)
        } else {
            quote!(domain)
        };
        Ok(quote! {
            /// The domain's functions as the runtime's interpreter calls them.
            pub fn runtime_domain(#param: &::std::sync::Arc<impl Domain>) -> rt::Domain {
                rt::Domain::new() #(#entries)*
            }
        })
    }
}

/// `#[serde(rename = "lastMerged")]` when the Rust name differs from the spec's.
fn serde_rename(plain: bool, spec: &str, rust: &proc_macro2::Ident) -> TokenStream {
    let rust = rust.to_string();
    let rust = rust.strip_prefix("r#").unwrap_or(&rust);
    if plain && rust != spec {
        quote!(#[serde(rename = #spec)])
    } else {
        quote!()
    }
}
