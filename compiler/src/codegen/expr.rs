//! Expressions, twice: as runtime logic terms (`t::eq(t::var("loco", "pos"), ...)`), the
//! data the reasoner plans with and constraints travel as, and as typed Rust that
//! computes the same value (the compiled evaluators and the recipe bodies).
//!
//! Typed Rust is emitted with the precedence of each piece ([`Rust`]) so that
//! parentheses appear exactly where Rust needs them: rustc's `unused_parens` would flag
//! more, and fewer would change the meaning. The typed Rust carries no operator rule of
//! its own: arithmetic, the order and equality of doubles and the connectives call the
//! runtime's `rt::ops` (`rt::ops::int_add(a, b)`, `rt::ops::double_lt(x, y)`), the
//! functions the interpreter and the logic engine evaluate with, so the three agree by
//! construction (LANGUAGE.md §8.1). Only what has no choice in it stays plain Rust:
//! the order and equality of ints, and the equality of bools, strings and enums. The
//! [`Site`] says how a fallible piece is unwrapped where the expression stands.

use proc_macro2::{Literal, TokenStream};
use quote::{ToTokens, quote};

use super::{CodegenError, Gen};
use crate::model::{BinaryOp, Expr, ExprKind, Type, TypeKind, UnaryOp};

/// Rust precedence levels, loosest first, as far as generated code needs them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Prec {
    Or,
    And,
    Compare,
    Sum,
    Product,
    Prefix,
    /// Paths, literals, calls, method calls, fields, `?`.
    Postfix,
}

/// A piece of typed Rust and its precedence.
pub struct Rust {
    pub tokens: TokenStream,
    pub prec: Prec,
}

impl Rust {
    fn atom(tokens: TokenStream) -> Rust {
        Rust {
            tokens,
            prec: Prec::Postfix,
        }
    }

    /// The tokens, parenthesised if they bind looser than `min`.
    pub fn at(&self, min: Prec) -> TokenStream {
        let t = &self.tokens;
        if self.prec < min {
            quote!((#t))
        } else {
            t.clone()
        }
    }
}

/// Where a typed expression is evaluated, which says how variables are read and how a
/// fallible piece is unwrapped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Site<'a> {
    /// A compiled evaluator: `scope` is in hand, errors are `EvalError`s, and
    /// `vars[i]` is the captured `VarRef` called `v{i}`.
    Condition {
        vars: &'a [(crate::model::AgentId, crate::model::VarId)],
    },
    /// A recipe body: `ctx` is in hand, errors are `Failure`s.
    Body,
    /// A variable's initial value: no variable can be read; errors are `EvalError`s,
    /// and an initial value that has none is its type's default (`rt::spec::constant`).
    Constant,
}

impl Site<'_> {
    /// `fallible`, a `Result<_, EvalError>`, unwrapped where the expression stands.
    fn unwrap(&self, fallible: TokenStream) -> Rust {
        match self {
            Site::Condition { .. } | Site::Constant => Rust::atom(quote!(#fallible?)),
            Site::Body => Rust::atom(quote!(rt::spec::lift(&ctx, #fallible)?)),
        }
    }

    /// The error type of a fallible piece here, once unwrapped.
    fn error_type(&self) -> TokenStream {
        match self {
            Site::Condition { .. } | Site::Constant => quote!(rt::value::EvalError),
            Site::Body => quote!(rt::Failure),
        }
    }
}

/// The tokens of a `Result` of `r`'s value: `r` without its last `?` when it ends with
/// one (so `Ok(x?)` is never written, clippy's `needless_question_mark`), else `Ok(r)`.
pub(super) fn as_result(r: Rust) -> TokenStream {
    let tokens: Vec<proc_macro2::TokenTree> = r.tokens.clone().into_iter().collect();
    match tokens.split_last() {
        Some((proc_macro2::TokenTree::Punct(p), rest))
            if p.as_char() == '?' && r.prec == Prec::Postfix =>
        {
            rest.iter().cloned().collect()
        }
        _ => {
            let t = r.tokens;
            quote!(Ok(#t))
        }
    }
}

/// Whether typed Rust can fail: whether it holds a `?` (a variable read, an operator
/// of `rt::ops`). Its tokens are all the code generator's, so no other `?` occurs.
pub(super) fn can_fail(tokens: &TokenStream) -> bool {
    tokens.clone().into_iter().any(|tree| match tree {
        proc_macro2::TokenTree::Punct(p) => p.as_char() == '?',
        proc_macro2::TokenTree::Group(g) => can_fail(&g.stream()),
        _ => false,
    })
}

/// What an expression is made of, for the base of a newtype.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Base {
    Bool,
    Int,
    Double,
    Other,
}

impl Gen<'_> {
    fn base(&self, ty: Type) -> Base {
        match ty {
            Type::Bool => Base::Bool,
            Type::Int => Base::Int,
            Type::Double => Base::Double,
            Type::Named(id) => match &self.model.ty(id).kind {
                TypeKind::Newtype { base } => self.base(*base),
                _ => Base::Other,
            },
            _ => Base::Other,
        }
    }

    /// The newtypes wrapping `ty`'s base value, outermost first.
    fn newtype_layers(&self, mut ty: Type) -> Vec<crate::model::TypeId> {
        let mut layers = Vec::new();
        while let Type::Named(id) = ty {
            match &self.model.ty(id).kind {
                TypeKind::Newtype { base } => {
                    layers.push(id);
                    ty = *base;
                }
                _ => break,
            }
        }
        layers
    }

    /// `x` of type `ty` as its base value: `x.0.0` for a newtype over a newtype.
    fn unwrap_newtypes(&self, x: Rust, ty: Type) -> Rust {
        let layers = self.newtype_layers(ty);
        if layers.is_empty() {
            return x;
        }
        let mut tokens = x.at(Prec::Postfix);
        for _ in layers {
            tokens = quote!(#tokens.0);
        }
        Rust::atom(tokens)
    }

    /// A base value wrapped into `ty`'s newtypes: `Dist(x)`.
    fn wrap_newtypes(&self, x: Rust, ty: Type) -> Rust {
        let mut x = x;
        for id in self.newtype_layers(ty).into_iter().rev() {
            let name = &self.names.types[id.index()];
            let inner = &x.tokens;
            x = Rust::atom(quote!(#name(#inner)));
        }
        x
    }

    fn int_literal(&self, i: i64) -> Rust {
        if i >= 0 {
            Rust::atom(Literal::i64_suffixed(i).into_token_stream())
        } else if i == i64::MIN {
            Rust::atom(quote!(i64::MIN))
        } else {
            let lit = Literal::i64_suffixed(-i);
            Rust {
                tokens: quote!(-#lit),
                prec: Prec::Prefix,
            }
        }
    }

    fn double_literal(&self, d: f64) -> Rust {
        if d.is_nan() {
            Rust::atom(quote!(f64::NAN))
        } else if d.is_infinite() {
            if d > 0.0 {
                Rust::atom(quote!(f64::INFINITY))
            } else {
                Rust::atom(quote!(f64::NEG_INFINITY))
            }
        } else if d.is_sign_negative() {
            // `-0.0` included: it is a value of its own (`1.0 / -0.0` names it).
            let lit = Literal::f64_suffixed(-d);
            Rust {
                tokens: quote!(-#lit),
                prec: Prec::Prefix,
            }
        } else {
            Rust::atom(Literal::f64_suffixed(d.abs()).into_token_stream())
        }
    }

    /// The typed Rust of `e`: an owned value of `e`'s Rust type.
    pub fn typed(&self, e: &Expr, site: Site<'_>) -> Result<Rust, CodegenError> {
        use ExprKind as K;
        Ok(match &e.kind {
            K::Bool(b) => Rust::atom(quote!(#b)),
            K::Int(_) | K::Double(_) => self.wrap_newtypes(self.base_value(e, site)?, e.ty),
            K::Str(s) => self.wrap_newtypes(Rust::atom(quote!(String::from(#s))), e.ty),
            K::Var { agent, var } => {
                let ty = self.rust_type(e.ty)?;
                match site {
                    Site::Condition { vars } => {
                        let i =
                            vars.iter()
                                .position(|v| *v == (*agent, *var))
                                .ok_or_else(|| {
                                    CodegenError::internal(
                                        "a condition reads a variable it did not capture",
                                    )
                                })?;
                        let v = quote::format_ident!("v{i}");
                        Rust::atom(quote!(rt::spec::read::<#ty>(scope, &#v)?))
                    }
                    Site::Body => {
                        let a = &self.model.agent(*agent).name;
                        let v = &self.model.agent(*agent).var(*var).name;
                        Rust::atom(quote!(rt::spec::get::<#ty>(&ctx, #a, #v)?))
                    }
                    Site::Constant => {
                        return Err(CodegenError::unsupported(
                            "an initial value that reads a variable",
                        ));
                    }
                }
            }
            K::Local(_) => self.place(e)?,
            K::Field { .. } if self.is_local_place(e) => self.place(e)?,
            K::Field { base, field } => {
                // A field of a temporary: moving it out is free.
                let f = self.field_name(base.ty, *field)?;
                let base = self.typed(base, site)?.at(Prec::Postfix);
                Rust::atom(quote!(#base.#f))
            }
            K::EnumValue { ty, value } => {
                let t = &self.names.types[ty.index()];
                let v = &self.names.variants[ty.index()][value.index()];
                Rust::atom(quote!(#t::#v))
            }
            K::Unary { op, operand } => self.unary(*op, operand, e.ty, site)?,
            K::Binary { op, lhs, rhs } => self.binary(*op, lhs, rhs, e.ty, site)?,
            K::Call { function, args } => {
                let f = &self.names.functions[function.index()];
                let params = &self.model.function(*function).params;
                let mut out = Vec::with_capacity(args.len());
                for (arg, param) in args.iter().zip(params) {
                    let value = self.typed(arg, site)?;
                    out.push(if self.by_value(param.ty) {
                        value.tokens
                    } else {
                        let t = value.at(Prec::Prefix);
                        quote!(&#t)
                    });
                }
                Rust::atom(quote!(domain.#f(#(#out),*)))
            }
            K::StructLit { ty, fields } => {
                let name = &self.names.types[ty.index()];
                let mut out = Vec::with_capacity(fields.len());
                for (i, value) in fields.iter().enumerate() {
                    let f = self.field_name(e.ty, crate::model::FieldId::from_index(i))?;
                    let value = self.typed(value, site)?.tokens;
                    out.push(quote!(#f: #value));
                }
                Rust::atom(quote!(#name { #(#out),* }))
            }
            K::ActionCall { .. } | K::Constraint(_) => {
                return Err(CodegenError::internal(
                    "an action call or a constraint inside an expression",
                ));
            }
            K::Failure | K::NoFailure | K::Error { .. } | K::RuntimeFailure(_) => match site {
                Site::Condition { .. } => {
                    return Err(CodegenError::internal("`failure` outside a comparison"));
                }
                _ => return Err(CodegenError::internal("`failure` outside a recipe's `Pre`")),
            },
        })
    }

    /// A local or a field of one: read in place, cloned unless the type is `Copy`.
    fn place(&self, e: &Expr) -> Result<Rust, CodegenError> {
        let tokens = self.place_path(e)?;
        Ok(if self.is_copy(e.ty) {
            Rust::atom(tokens)
        } else {
            Rust::atom(quote!(#tokens.clone()))
        })
    }

    /// The path of a local place: `frame`, `p.start.x`.
    pub(super) fn place_path(&self, e: &Expr) -> Result<TokenStream, CodegenError> {
        match &e.kind {
            ExprKind::Local(l) => {
                let local = self.local_name(*l)?;
                Ok(quote!(#local))
            }
            ExprKind::Field { base, field } => {
                let f = self.field_name(base.ty, *field)?;
                let base = self.place_path(base)?;
                Ok(quote!(#base.#f))
            }
            _ => Err(CodegenError::internal("not a place")),
        }
    }

    fn field_name(
        &self,
        ty: Type,
        field: crate::model::FieldId,
    ) -> Result<&proc_macro2::Ident, CodegenError> {
        let Type::Named(id) = ty else {
            return Err(CodegenError::internal(
                "a field of a value that is not a struct",
            ));
        };
        self.names
            .fields
            .get(id.index())
            .and_then(|fs| fs.get(field.index()))
            .ok_or_else(|| CodegenError::internal("an unknown field"))
    }

    fn unary(
        &self,
        op: UnaryOp,
        operand: &Expr,
        ty: Type,
        site: Site<'_>,
    ) -> Result<Rust, CodegenError> {
        Ok(match op {
            UnaryOp::Not => {
                let t = self.typed(operand, site)?.at(Prec::Prefix);
                Rust {
                    tokens: quote!(!#t),
                    prec: Prec::Prefix,
                }
            }
            UnaryOp::Neg => self.wrap_newtypes(self.negation(operand, ty, site)?, ty),
        })
    }

    /// `-e` as a base value. A literal is negated here (`-1` is the literal `-1i64`):
    /// the largest literal is `i64::MAX`, whose opposite is an int, and a finite
    /// double's is finite.
    fn negation(&self, operand: &Expr, ty: Type, site: Site<'_>) -> Result<Rust, CodegenError> {
        let base = self.base(ty);
        match (&operand.kind, base) {
            (ExprKind::Int(i), Base::Int) if *i != i64::MIN => return Ok(self.int_literal(-i)),
            (ExprKind::Int(i), Base::Double) => return Ok(self.double_literal(-(*i as f64))),
            (ExprKind::Double(d), _) => return Ok(self.double_literal(-d)),
            _ => {}
        }
        let x = self.base_value(operand, site)?.tokens;
        Ok(match base {
            Base::Int => site.unwrap(quote!(rt::ops::int_neg(#x))),
            _ => site.unwrap(quote!(rt::ops::double_neg(#x))),
        })
    }

    /// `e` as its base value (`f64` for a `dist`), computed without building the
    /// newtype when `e` is a literal or arithmetic: `a.0 + b.0`, not `Dist(a.0 + b.0).0`.
    fn base_value(&self, e: &Expr, site: Site<'_>) -> Result<Rust, CodegenError> {
        use BinaryOp as B;
        match &e.kind {
            ExprKind::Int(i) => Ok(match self.base(e.ty) {
                Base::Double => self.double_literal(*i as f64),
                _ => self.int_literal(*i),
            }),
            ExprKind::Double(d) => Ok(self.double_literal(*d)),
            ExprKind::Binary {
                op: op @ (B::Add | B::Sub | B::Mul | B::Div),
                lhs,
                rhs,
            } => self.arithmetic(*op, lhs, rhs, e.ty, site),
            ExprKind::Unary {
                op: UnaryOp::Neg,
                operand,
            } => self.negation(operand, e.ty, site),
            _ => Ok(self.unwrap_newtypes(self.typed(e, site)?, e.ty)),
        }
    }

    fn binary(
        &self,
        op: BinaryOp,
        lhs: &Expr,
        rhs: &Expr,
        ty: Type,
        site: Site<'_>,
    ) -> Result<Rust, CodegenError> {
        use BinaryOp as B;
        if let Some(failure) = self.failure_test(op, lhs, rhs)? {
            return Ok(failure);
        }
        Ok(match op {
            B::Or | B::And => {
                let (a, b) = (self.typed(lhs, site)?, self.typed(rhs, site)?);
                if can_fail(&a.tokens) || can_fail(&b.tokens) {
                    // Kleene's connectives: a side decides however the other fails.
                    let f = if op == B::Or { quote!(or) } else { quote!(and) };
                    let e = site.error_type();
                    let (a, b) = (as_result(a), as_result(b));
                    Rust::atom(quote!(rt::ops::#f::<#e>(|| #a, || #b)?))
                } else {
                    // No side can fail: Kleene's connectives are Rust's.
                    let (p, sym) = if op == B::Or {
                        (Prec::Or, quote!(||))
                    } else {
                        (Prec::And, quote!(&&))
                    };
                    let (x, y) = (a.at(p), b.at(next(p)));
                    Rust {
                        tokens: quote!(#x #sym #y),
                        prec: p,
                    }
                }
            }
            B::Eq | B::Ne if self.base(lhs.ty) == Base::Double => {
                let (x, y) = (self.base_value(lhs, site)?, self.base_value(rhs, site)?);
                let f = if op == B::Eq {
                    quote!(double_eq)
                } else {
                    quote!(double_ne)
                };
                let (x, y) = (x.tokens, y.tokens);
                site.unwrap(quote!(rt::ops::#f(#x, #y)))
            }
            B::Eq | B::Ne if self.is_struct(lhs.ty) && self.holds_double(lhs.ty) => {
                // Field by field as values: a double field has the equality of doubles
                // (NaN equals nothing), which Rust's derived `==` does not.
                let (a, b) = (self.typed(lhs, site)?, self.typed(rhs, site)?);
                let (x, y) = (a.at(Prec::Postfix), b.at(Prec::Postfix));
                let o = if op == B::Eq { quote!(Eq) } else { quote!(Ne) };
                site.unwrap(quote!(rt::ops::comparison(
                    rt::ops::BinOp::#o,
                    &#x.to_value(),
                    &#y.to_value()
                )))
            }
            B::Eq | B::Ne => {
                let (a, b) = (self.typed(lhs, site)?, self.typed(rhs, site)?);
                // A string literal compares as `&str`: no `String` built to be compared.
                let operand = |e: &Expr, r: &Rust| match &e.kind {
                    ExprKind::Str(s) if e.ty == Type::String => quote!(#s),
                    _ => r.at(Prec::Sum),
                };
                let (x, y) = (operand(lhs, &a), operand(rhs, &b));
                let sym = if op == B::Eq { quote!(==) } else { quote!(!=) };
                Rust {
                    tokens: quote!(#x #sym #y),
                    prec: Prec::Compare,
                }
            }
            B::Lt | B::Le | B::Gt | B::Ge => {
                let (x, y) = (self.base_value(lhs, site)?, self.base_value(rhs, site)?);
                if self.base(lhs.ty) == Base::Double {
                    let f = match op {
                        B::Lt => quote!(double_lt),
                        B::Le => quote!(double_le),
                        B::Gt => quote!(double_gt),
                        _ => quote!(double_ge),
                    };
                    let (x, y) = (x.tokens, y.tokens);
                    site.unwrap(quote!(rt::ops::#f(#x, #y)))
                } else {
                    let sym = match op {
                        B::Lt => quote!(<),
                        B::Le => quote!(<=),
                        B::Gt => quote!(>),
                        _ => quote!(>=),
                    };
                    let (x, y) = (x.at(Prec::Sum), y.at(Prec::Sum));
                    Rust {
                        tokens: quote!(#x #sym #y),
                        prec: Prec::Compare,
                    }
                }
            }
            B::Add | B::Sub | B::Mul | B::Div => {
                self.wrap_newtypes(self.arithmetic(op, lhs, rhs, ty, site)?, ty)
            }
        })
    }

    fn is_struct(&self, ty: Type) -> bool {
        matches!(ty, Type::Named(id) if matches!(self.model.ty(id).kind, TypeKind::Struct { .. }))
    }

    /// Whether a value of `ty` holds a double, in a field or under a newtype.
    fn holds_double(&self, ty: Type) -> bool {
        match ty {
            Type::Double => true,
            Type::Named(id) => match &self.model.ty(id).kind {
                TypeKind::Newtype { base } => self.holds_double(*base),
                TypeKind::Struct { fields } => fields.iter().any(|f| self.holds_double(f.ty)),
                _ => false,
            },
            _ => false,
        }
    }

    /// Arithmetic on base values, by `rt::ops` (checked ints, finite doubles).
    fn arithmetic(
        &self,
        op: BinaryOp,
        lhs: &Expr,
        rhs: &Expr,
        ty: Type,
        site: Site<'_>,
    ) -> Result<Rust, CodegenError> {
        use BinaryOp as B;
        let (x, y) = (self.base_value(lhs, site)?, self.base_value(rhs, site)?);
        let f = match (self.base(ty) == Base::Int, op) {
            (true, B::Add) => quote!(int_add),
            (true, B::Sub) => quote!(int_sub),
            (true, B::Mul) => quote!(int_mul),
            (true, _) => quote!(int_div),
            (false, B::Add) => quote!(double_add),
            (false, B::Sub) => quote!(double_sub),
            (false, B::Mul) => quote!(double_mul),
            (false, _) => quote!(double_div),
        };
        let (x, y) = (x.tokens, y.tokens);
        Ok(site.unwrap(quote!(rt::ops::#f(#x, #y))))
    }

    /// `failure == none`, `failure != A::E`: a question to the scope's error context.
    fn failure_test(
        &self,
        op: BinaryOp,
        lhs: &Expr,
        rhs: &Expr,
    ) -> Result<Option<Rust>, CodegenError> {
        let other = match (&lhs.kind, &rhs.kind) {
            (ExprKind::Failure, other) | (other, ExprKind::Failure) => other,
            _ => return Ok(None),
        };
        let error = match other {
            ExprKind::NoFailure => quote!(None),
            ExprKind::Error { agent, error } => {
                let name = self.error_path(*agent, *error);
                quote!(Some(#name))
            }
            ExprKind::RuntimeFailure(kind) => {
                let name = runtime_failure_path(*kind);
                quote!(Some(#name))
            }
            _ => {
                return Err(CodegenError::internal(
                    "`failure` compared with something else",
                ));
            }
        };
        let test = quote!(scope.failure_is(#error));
        Ok(Some(match op {
            BinaryOp::Eq => Rust::atom(test),
            BinaryOp::Ne => Rust {
                tokens: quote!(!#test),
                prec: Prec::Prefix,
            },
            _ => {
                return Err(CodegenError::internal(
                    "`failure` under an operator other than == and !=",
                ));
            }
        }))
    }

    /// `3DPath::Path_not_found`, the name an error has in error contexts.
    pub fn error_path(&self, agent: crate::model::AgentId, error: crate::model::ErrorId) -> String {
        let agent = self.model.agent(agent);
        format!("{}::{}", agent.name, agent.errors[error.index()].name)
    }

    /// The logic term of `e`, of type `rt::Expr`.
    pub fn term(&self, e: &Expr) -> Result<TokenStream, CodegenError> {
        use ExprKind as K;
        Ok(match &e.kind {
            K::Bool(b) => quote!(t::val(#b)),
            K::Int(i) => {
                let value = match self.base(e.ty) {
                    Base::Double => self.double_literal(*i as f64),
                    _ => self.int_literal(*i),
                };
                let v = value.tokens;
                quote!(t::val(#v))
            }
            K::Double(d) => {
                let v = self.double_literal(*d).tokens;
                quote!(t::val(#v))
            }
            K::Str(s) => quote!(t::val(#s)),
            K::Var { agent, var } => {
                let a = &self.model.agent(*agent).name;
                let v = &self.model.agent(*agent).var(*var).name;
                quote!(t::var(#a, #v))
            }
            K::Local(l) if let Some(name) = self.hole_name(*l) => quote!(t::hole(#name)),
            K::Local(_) | K::Field { .. } if self.is_local_place(e) => {
                let path = self.place_path(e)?;
                quote!(t::val(#path.to_value()))
            }
            K::Field { base, field } => {
                let Type::Named(id) = base.ty else {
                    return Err(CodegenError::internal(
                        "a field of a value that is not a struct",
                    ));
                };
                let name = match &self.model.ty(id).kind {
                    TypeKind::Struct { fields } => fields
                        .get(field.index())
                        .map(|f| f.name.clone())
                        .ok_or_else(|| CodegenError::internal("an unknown field"))?,
                    _ => {
                        return Err(CodegenError::internal(
                            "a field of a value that is not a struct",
                        ));
                    }
                };
                let base = self.term(base)?;
                quote!(t::field(#base, #name))
            }
            K::Local(_) => return Err(CodegenError::internal("a local outside a recipe")),
            K::EnumValue { ty, value } => {
                let (ty_name, value_name) = match &self.model.ty(*ty).kind {
                    TypeKind::Enum { values } => (
                        self.model.ty(*ty).name.clone(),
                        values
                            .get(value.index())
                            .map(|v| v.name.clone())
                            .ok_or_else(|| CodegenError::internal("an unknown enum value"))?,
                    ),
                    _ => {
                        return Err(CodegenError::internal(
                            "an enum value of a type that is no enum",
                        ));
                    }
                };
                quote!(t::val(rt::Value::enumeration(#ty_name, #value_name)))
            }
            K::Unary { op, operand } => {
                let x = self.term(operand)?;
                match op {
                    UnaryOp::Not => quote!(t::not(#x)),
                    UnaryOp::Neg => quote!(t::neg(#x)),
                }
            }
            K::Binary { op, lhs, rhs } => {
                if let Some(failure) = self.failure_term(*op, lhs, rhs)? {
                    return Ok(failure);
                }
                let (x, y) = (self.term(lhs)?, self.term(rhs)?);
                let f = match op {
                    BinaryOp::Or => quote!(or),
                    BinaryOp::And => quote!(and),
                    BinaryOp::Eq => quote!(eq),
                    BinaryOp::Ne => quote!(ne),
                    BinaryOp::Lt => quote!(lt),
                    BinaryOp::Le => quote!(le),
                    BinaryOp::Gt => quote!(gt),
                    BinaryOp::Ge => quote!(ge),
                    BinaryOp::Add => quote!(add),
                    BinaryOp::Sub => quote!(sub),
                    BinaryOp::Mul => quote!(mul),
                    BinaryOp::Div => quote!(div),
                };
                quote!(t::#f(#x, #y))
            }
            K::Call { function, args } => {
                let name = &self.model.function(*function).name;
                let args = args
                    .iter()
                    .map(|a| self.term(a))
                    .collect::<Result<Vec<_>, _>>()?;
                quote!(t::call(#name, vec![#(#args),*]))
            }
            K::StructLit { ty, fields } => {
                let def = self.model.ty(*ty);
                let TypeKind::Struct { fields: decls } = &def.kind else {
                    return Err(CodegenError::internal(
                        "a literal of a type that is no struct",
                    ));
                };
                let ty_name = &def.name;
                let names = decls.iter().map(|f| &f.name);
                let values = fields
                    .iter()
                    .map(|a| self.term(a))
                    .collect::<Result<Vec<_>, _>>()?;
                quote!(t::structure(#ty_name, vec![#((#names, #values)),*]))
            }
            K::ActionCall { .. } | K::Constraint(_) => {
                return Err(CodegenError::internal(
                    "an action call or a constraint inside a term",
                ));
            }
            K::Failure | K::NoFailure | K::Error { .. } | K::RuntimeFailure(_) => {
                return Err(CodegenError::internal("`failure` outside a comparison"));
            }
        })
    }

    fn failure_term(
        &self,
        op: BinaryOp,
        lhs: &Expr,
        rhs: &Expr,
    ) -> Result<Option<TokenStream>, CodegenError> {
        let other = match (&lhs.kind, &rhs.kind) {
            (ExprKind::Failure, other) | (other, ExprKind::Failure) => other,
            _ => return Ok(None),
        };
        let test = match other {
            ExprKind::NoFailure => quote!(t::no_failure()),
            ExprKind::Error { agent, error } => {
                let name = self.error_path(*agent, *error);
                quote!(t::failure_is(#name))
            }
            ExprKind::RuntimeFailure(kind) => {
                let name = runtime_failure_path(*kind);
                quote!(t::failure_is(#name))
            }
            _ => {
                return Err(CodegenError::internal(
                    "`failure` compared with something else",
                ));
            }
        };
        Ok(Some(match op {
            BinaryOp::Eq => test,
            BinaryOp::Ne => quote!(t::not(#test)),
            _ => {
                return Err(CodegenError::internal(
                    "`failure` under an operator other than == and !=",
                ));
            }
        }))
    }

    /// A local, or a field path over one: a constant in a term, snapshotted by the body.
    /// (In a rule, a local is a logic variable: no place.)
    pub(super) fn is_local_place(&self, e: &Expr) -> bool {
        match &e.kind {
            ExprKind::Local(_) => self.current_holes.borrow().is_empty(),
            ExprKind::Field { base, .. } => self.is_local_place(base),
            _ => false,
        }
    }
}

/// `roar::timeout`: how error contexts name a failure kind of the runtime.
fn runtime_failure_path(kind: crate::model::RuntimeFailure) -> String {
    format!("{}::{}", crate::model::RUNTIME_AGENT, kind.name())
}

/// The precedence one step tighter, for right operands of left-associative operators.
fn next(p: Prec) -> Prec {
    match p {
        Prec::Or => Prec::And,
        Prec::And => Prec::Compare,
        Prec::Compare => Prec::Sum,
        Prec::Sum => Prec::Product,
        Prec::Product => Prec::Prefix,
        Prec::Prefix | Prec::Postfix => Prec::Postfix,
    }
}

/// Every variable `e` reads, in order of first appearance, each once.
pub fn reads(e: &Expr, out: &mut Vec<(crate::model::AgentId, crate::model::VarId)>) {
    use ExprKind as K;
    match &e.kind {
        K::Var { agent, var } if !out.contains(&(*agent, *var)) => out.push((*agent, *var)),
        K::Field { base, .. } => reads(base, out),
        K::Unary { operand, .. } => reads(operand, out),
        K::Binary { lhs, rhs, .. } => {
            reads(lhs, out);
            reads(rhs, out);
        }
        K::Call { args, .. } | K::ActionCall { args, .. } => {
            args.iter().for_each(|a| reads(a, out))
        }
        K::StructLit { fields, .. } => fields.iter().for_each(|a| reads(a, out)),
        K::Constraint(c) => reads(&c.cond, out),
        _ => {}
    }
}

/// Whether `e` calls a pure function (and so needs the user's domain).
pub fn calls_function(e: &Expr) -> bool {
    use ExprKind as K;
    match &e.kind {
        K::Call { .. } => true,
        K::Field { base, .. } => calls_function(base),
        K::Unary { operand, .. } => calls_function(operand),
        K::Binary { lhs, rhs, .. } => calls_function(lhs) || calls_function(rhs),
        K::ActionCall { args, .. } => args.iter().any(calls_function),
        K::StructLit { fields, .. } => fields.iter().any(calls_function),
        _ => false,
    }
}
