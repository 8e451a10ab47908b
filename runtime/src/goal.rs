//! Typed goals: the terms a mission builds from the handles generated for each agent
//! (`pos::current()`, `functions::distance(..)`), so that rustc checks their names and
//! types as the compiler checks a spec's.
//!
//! A [`Term<T>`] is an [`Expr`] that stands for a value of the spec type `T`; a
//! [`Goal`] is a `Term<bool>`, and only a goal converts into the `Expr` that
//! [`crate::System::make`], `ensure` and `constrain` take. The operators follow the
//! language's type rules (docs/LANGUAGE.md, §8): `eq`/`ne` on two terms of one
//! [`Equatable`] type (not an opaque one), `lt`/`le`/`gt`/`ge` and `+ - * /`, unary
//! `-` on one [`Numeric`] type, `and`/`or` and `!` on goals (Rust's `==` and `&&` cannot
//! build a term, so those are methods); the other side of an operator is anything that is
//! [`IntoTerm`] of the same type: a term, a constant of the type, and, for a numeric
//! newtype, a number of its base (the language's literals). What a term computes is
//! the interpreter's and the engine's, as for any `Expr`: this module only types.
//!
//! The generated module names every variable, field and function; the constructors
//! here ([`Term::var`], [`Term::call`], [`Term::field`], [`Term::from_value`]) are what
//! it calls, and check no name themselves.

use std::fmt;
use std::marker::PhantomData;
use std::ops;

use crate::constraint::ConstraintId;
use crate::expr::{Expr, build};
use crate::spec::SpecValue;
use crate::value::Value;

/// A term of the spec type `T`.
pub struct Term<T> {
    expr: Expr,
    ty: PhantomData<fn() -> T>,
}

/// A term of type `bool`: what the mission asks the agents for.
pub type Goal = Term<bool>;

impl<T> Clone for Term<T> {
    fn clone(&self) -> Self {
        Term::from_expr(self.expr.clone())
    }
}

impl<T> fmt::Debug for Term<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Term({})", self.expr)
    }
}

/// The term as the spec would write it: `pos::goal == pos::current`.
impl<T> fmt::Display for Term<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.expr, f)
    }
}

/// Only a goal is a constraint: a term of another type does not convert.
impl From<Goal> for Expr {
    fn from(goal: Goal) -> Expr {
        goal.expr
    }
}

impl<T> Term<T> {
    fn from_expr(expr: Expr) -> Self {
        Term {
            expr,
            ty: PhantomData,
        }
    }

    /// Variable `name` of `agent`, of type `T` (generated handles call it).
    pub fn var(agent: &str, name: &str) -> Self {
        Term::from_expr(build::var(agent, name))
    }

    /// The domain function `function` on `args`, returning a `T` (generated handles
    /// call it).
    pub fn call(function: &str, args: Vec<Expr>) -> Self {
        Term::from_expr(build::call(function, args))
    }

    /// A constant of type `T` given as a runtime value (generated literal conversions
    /// call it).
    pub fn from_value(value: Value) -> Self {
        Term::from_expr(build::val(value))
    }

    /// Field `name` of this struct term, of type `F` (generated field handles call it).
    pub fn field<F>(self, name: &str) -> Term<F> {
        Term::from_expr(build::field(self.expr, name))
    }

    /// The untyped term.
    pub fn expr(&self) -> &Expr {
        &self.expr
    }

    /// The typed terms of this struct's fields: `pos::current().fields().x`.
    pub fn fields(self) -> T::Fields
    where
        T: HasFields,
    {
        T::fields(self)
    }

    /// `self == other`.
    pub fn eq(self, other: impl IntoTerm<T>) -> Goal
    where
        T: Equatable,
    {
        self.binary(other, build::eq)
    }

    /// `self != other`.
    pub fn ne(self, other: impl IntoTerm<T>) -> Goal
    where
        T: Equatable,
    {
        self.binary(other, build::ne)
    }

    /// `self < other`.
    pub fn lt(self, other: impl IntoTerm<T>) -> Goal
    where
        T: Numeric,
    {
        self.binary(other, build::lt)
    }

    /// `self <= other`.
    pub fn le(self, other: impl IntoTerm<T>) -> Goal
    where
        T: Numeric,
    {
        self.binary(other, build::le)
    }

    /// `self > other`.
    pub fn gt(self, other: impl IntoTerm<T>) -> Goal
    where
        T: Numeric,
    {
        self.binary(other, build::gt)
    }

    /// `self >= other`.
    pub fn ge(self, other: impl IntoTerm<T>) -> Goal
    where
        T: Numeric,
    {
        self.binary(other, build::ge)
    }

    fn binary<R>(self, other: impl IntoTerm<T>, op: fn(Expr, Expr) -> Expr) -> Term<R> {
        Term::from_expr(op(self.expr, other.into_term().expr))
    }
}

impl Goal {
    /// `self && other`.
    pub fn and(self, other: impl IntoTerm<bool>) -> Goal {
        self.binary(other, build::and)
    }

    /// `self || other`.
    pub fn or(self, other: impl IntoTerm<bool>) -> Goal {
        self.binary(other, build::or)
    }
}

/// `!goal`.
impl ops::Not for Goal {
    type Output = Goal;
    fn not(self) -> Goal {
        Term::from_expr(build::not(self.expr))
    }
}

/// `-term`.
impl<T: Numeric> ops::Neg for Term<T> {
    type Output = Term<T>;
    fn neg(self) -> Term<T> {
        Term::from_expr(build::neg(self.expr))
    }
}

macro_rules! arithmetic {
    ($($trait:ident $method:ident $build:ident $doc:literal),* $(,)?) => {$(
        #[doc = $doc]
        impl<T: Numeric, R: IntoTerm<T>> ops::$trait<R> for Term<T> {
            type Output = Term<T>;
            fn $method(self, other: R) -> Term<T> {
                self.binary(other, build::$build)
            }
        }
    )*};
}

arithmetic!(
    Add add add "`term + other`.",
    Sub sub sub "`term - other`.",
    Mul mul mul "`term * other`.",
    Div div div "`term / other`.",
);

/// What may stand on the other side of an operator on a `Term<T>`: a term of `T`, or a
/// constant.
pub trait IntoTerm<T> {
    fn into_term(self) -> Term<T>;
}

impl<T> IntoTerm<T> for Term<T> {
    fn into_term(self) -> Term<T> {
        self
    }
}

impl<T> IntoTerm<T> for &Term<T> {
    fn into_term(self) -> Term<T> {
        self.clone()
    }
}

/// A constant of the type.
impl<T: SpecValue> IntoTerm<T> for T {
    fn into_term(self) -> Term<T> {
        Term::from_value(self.to_value())
    }
}

impl<T: SpecValue> IntoTerm<T> for &T {
    fn into_term(self) -> Term<T> {
        Term::from_value(self.to_value())
    }
}

impl IntoTerm<String> for &str {
    fn into_term(self) -> Term<String> {
        Term::from_value(Value::str(self))
    }
}

/// A type whose values `==` and `!=` compare: every spec type but an opaque one and a
/// struct that holds one (docs/LANGUAGE.md, §10, "Operators").
pub trait Equatable {}

/// A type that orders and computes: `int`, `double` and the newtypes over them.
pub trait Numeric: Equatable {}

/// A struct type, whose terms have a term per field.
pub trait HasFields: Sized {
    /// The terms of the fields, one public field each.
    type Fields;
    fn fields(term: Term<Self>) -> Self::Fields;
}

impl Equatable for bool {}
impl Equatable for i64 {}
impl Equatable for f64 {}
impl Equatable for String {}
impl Equatable for ConstraintId {}
impl Numeric for i64 {}
impl Numeric for f64 {}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use crate::expr::{Domain, VarRef};

    #[test]
    fn a_goal_is_the_term_the_spec_would_write_and_evaluates_as_it() {
        let x: Term<f64> = Term::var("pos", "x");
        let busy: Goal = Term::var("pos", "busy");
        let goal = (x.clone() + 1.0).lt(x.clone() * 2.0).and(!busy).or(false);
        assert_eq!(
            goal.to_string(),
            "pos::x + 1.0 < pos::x * 2.0 && !pos::busy || false"
        );
        let mut scope = BTreeMap::new();
        scope.insert(VarRef::new("pos", "x"), Value::Double(3.0));
        scope.insert(VarRef::new("pos", "busy"), Value::Bool(false));
        let expr = Expr::from(goal);
        assert_eq!(expr.holds(&scope, &Domain::new()), Ok(true));
        let note: Term<String> = Term::var("pos", "note");
        assert_eq!(note.eq("steep").to_string(), r#"pos::note == "steep""#);
    }
}
