//! The language's operators, in one place (LANGUAGE.md §8.1): their symbols and
//! precedence, and what each computes.
//!
//! Three evaluators meet here: the runtime's interpreter of terms, the logic engine's
//! ground evaluation, and the Rust that `roarc` compiles conditions and recipe bodies
//! to. Each used to carry its own copy of the rules, and they disagreed (wrapping
//! against checked integers, infinities kept against dropped), so one condition could
//! be false to one and unknown to another. Now they all call this module:
//!
//! - the typed functions (`int_add`, `double_div`, `double_lt`, [`and`], ...) each
//!   carry one rule; they are `#[inline]`, so generated code calls them on its typed
//!   values at the cost of the operation itself;
//! - the dynamic ones ([`binary`], [`unary`], [`comparison`]) dispatch on [`Value`]s
//!   and call the typed ones, so a rule is never written twice.
//!
//! An operator that has no value (an int overflow, a double that is not finite, a
//! division by zero, NaN compared, operands of the wrong type) answers an
//! [`EvalError`] that names the operation; what the caller then does with it (a
//! condition that does not hold, a term the engine leaves unknown, a recipe that
//! fails) is the caller's.

use std::cmp::Ordering;
use std::fmt;

use serde::{Deserialize, Serialize};

use crate::value::{EvalError, Value};

/// Binary operators (LANGUAGE.md §8), loosest first by [`BinOp::precedence`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
    And,
    Or,
}

impl BinOp {
    /// Every binary operator.
    pub const ALL: [BinOp; 12] = [
        BinOp::Add,
        BinOp::Sub,
        BinOp::Mul,
        BinOp::Div,
        BinOp::Eq,
        BinOp::Ne,
        BinOp::Lt,
        BinOp::Le,
        BinOp::Gt,
        BinOp::Ge,
        BinOp::And,
        BinOp::Or,
    ];

    /// The operator as written in a spec.
    pub fn as_str(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Eq => "==",
            BinOp::Ne => "!=",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::And => "&&",
            BinOp::Or => "||",
        }
    }

    /// How tightly the operator binds, from 1 (`||`) to 6 (`*` `/`); every binary
    /// operator is left-associative. Unary operators bind tighter
    /// ([`UnOp::PRECEDENCE`]), and calls and fields tighter still
    /// ([`POSTFIX_PRECEDENCE`]).
    pub fn precedence(self) -> u8 {
        match self {
            BinOp::Or => 1,
            BinOp::And => 2,
            BinOp::Eq | BinOp::Ne => 3,
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge => 4,
            BinOp::Add | BinOp::Sub => 5,
            BinOp::Mul | BinOp::Div => 6,
        }
    }

    /// `==`, `!=`, `<`, `<=`, `>`, `>=`: the operators that do not chain.
    pub fn is_comparison(self) -> bool {
        matches!(
            self,
            BinOp::Eq | BinOp::Ne | BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge
        )
    }

    /// `+`, `-`, `*`, `/`.
    pub fn is_arithmetic(self) -> bool {
        matches!(self, BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div)
    }
}

/// Unary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum UnOp {
    /// `-`
    Neg,
    /// `!`
    Not,
}

impl UnOp {
    /// Unary operators bind tighter than every binary one.
    pub const PRECEDENCE: u8 = 7;

    /// The operator as written in a spec.
    pub fn as_str(self) -> &'static str {
        match self {
            UnOp::Neg => "-",
            UnOp::Not => "!",
        }
    }
}

/// Calls, field access and qualification bind tightest.
pub const POSTFIX_PRECEDENCE: u8 = 8;

impl fmt::Display for BinOp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl fmt::Display for UnOp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// An operation on values, as an error names it: `9223372036854775807 + 1`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Operation {
    Unary(UnOp, Value),
    Binary(BinOp, Value, Value),
}

impl fmt::Display for Operation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Operation::Unary(op, a) => {
                let a = a.to_string();
                if a.starts_with('-') {
                    write!(f, "{op}({a})")
                } else {
                    write!(f, "{op}{a}")
                }
            }
            Operation::Binary(op, a, b) => write!(f, "{a} {op} {b}"),
        }
    }
}

// ----- the rules, on typed values -------------------------------------------------

#[cold]
fn int_error(op: BinOp, a: i64, b: i64) -> EvalError {
    let operation = Operation::Binary(op, Value::Int(a), Value::Int(b));
    if op == BinOp::Div && b == 0 {
        EvalError::DivisionByZero(operation)
    } else {
        EvalError::IntOverflow(operation)
    }
}

/// `a + b` on ints: an error when the sum does not fit 64 bits.
#[inline]
pub fn int_add(a: i64, b: i64) -> Result<i64, EvalError> {
    a.checked_add(b).ok_or_else(|| int_error(BinOp::Add, a, b))
}

/// `a - b` on ints: an error when the difference does not fit 64 bits.
#[inline]
pub fn int_sub(a: i64, b: i64) -> Result<i64, EvalError> {
    a.checked_sub(b).ok_or_else(|| int_error(BinOp::Sub, a, b))
}

/// `a * b` on ints: an error when the product does not fit 64 bits.
#[inline]
pub fn int_mul(a: i64, b: i64) -> Result<i64, EvalError> {
    a.checked_mul(b).ok_or_else(|| int_error(BinOp::Mul, a, b))
}

/// `a / b` on ints, truncated toward zero: an error when `b` is zero, and for
/// `i64::MIN / -1`, whose quotient does not fit 64 bits.
#[inline]
pub fn int_div(a: i64, b: i64) -> Result<i64, EvalError> {
    a.checked_div(b).ok_or_else(|| int_error(BinOp::Div, a, b))
}

/// `-a` on ints: an error for `i64::MIN`, whose opposite does not fit 64 bits.
#[inline]
pub fn int_neg(a: i64) -> Result<i64, EvalError> {
    a.checked_neg()
        .ok_or_else(|| EvalError::IntOverflow(Operation::Unary(UnOp::Neg, Value::Int(a))))
}

#[cold]
fn double_error(op: BinOp, a: f64, b: f64) -> EvalError {
    let operation = Operation::Binary(op, Value::Double(a), Value::Double(b));
    if op.is_comparison() {
        EvalError::NaNCompared(operation)
    } else if op == BinOp::Div && b == 0.0 {
        EvalError::DivisionByZero(operation)
    } else {
        EvalError::NotFinite(operation)
    }
}

/// An IEEE 754 result, or an error when it is not a finite number: no expression
/// produces NaN or an infinity.
#[inline]
fn finite(op: BinOp, a: f64, b: f64, result: f64) -> Result<f64, EvalError> {
    if result.is_finite() {
        Ok(result)
    } else {
        Err(double_error(op, a, b))
    }
}

/// `a + b` on doubles (IEEE 754): an error when the sum is not finite.
#[inline]
pub fn double_add(a: f64, b: f64) -> Result<f64, EvalError> {
    finite(BinOp::Add, a, b, a + b)
}

/// `a - b` on doubles (IEEE 754): an error when the difference is not finite.
#[inline]
pub fn double_sub(a: f64, b: f64) -> Result<f64, EvalError> {
    finite(BinOp::Sub, a, b, a - b)
}

/// `a * b` on doubles (IEEE 754): an error when the product is not finite.
#[inline]
pub fn double_mul(a: f64, b: f64) -> Result<f64, EvalError> {
    finite(BinOp::Mul, a, b, a * b)
}

/// `a / b` on doubles (IEEE 754): an error when the quotient is not finite, which
/// includes every division by zero (`1.0 / 0.0`, `0.0 / 0.0`).
#[inline]
pub fn double_div(a: f64, b: f64) -> Result<f64, EvalError> {
    finite(BinOp::Div, a, b, a / b)
}

/// `-a` on doubles: an error when `a` is not finite (a NaN or an infinity an action
/// published), since the result would not be either.
#[inline]
pub fn double_neg(a: f64) -> Result<f64, EvalError> {
    if a.is_finite() {
        Ok(-a)
    } else {
        Err(EvalError::NotFinite(Operation::Unary(
            UnOp::Neg,
            Value::Double(a),
        )))
    }
}

/// The order of two doubles, or an error when one is NaN: it is not a number, so it
/// has neither equality nor order. `-0.0` and `0.0` are equal.
#[inline]
fn double_order(op: BinOp, a: f64, b: f64) -> Result<Ordering, EvalError> {
    double_order_of(a, b).ok_or_else(|| double_error(op, a, b))
}

/// `a == b` on doubles: `-0.0 == 0.0`; an error when one is NaN.
#[inline]
pub fn double_eq(a: f64, b: f64) -> Result<bool, EvalError> {
    double_order(BinOp::Eq, a, b).map(Ordering::is_eq)
}

/// `a != b` on doubles; an error when one is NaN.
#[inline]
pub fn double_ne(a: f64, b: f64) -> Result<bool, EvalError> {
    double_order(BinOp::Ne, a, b).map(Ordering::is_ne)
}

/// `a < b` on doubles; an error when one is NaN.
#[inline]
pub fn double_lt(a: f64, b: f64) -> Result<bool, EvalError> {
    double_order(BinOp::Lt, a, b).map(Ordering::is_lt)
}

/// `a <= b` on doubles; an error when one is NaN.
#[inline]
pub fn double_le(a: f64, b: f64) -> Result<bool, EvalError> {
    double_order(BinOp::Le, a, b).map(Ordering::is_le)
}

/// `a > b` on doubles; an error when one is NaN.
#[inline]
pub fn double_gt(a: f64, b: f64) -> Result<bool, EvalError> {
    double_order(BinOp::Gt, a, b).map(Ordering::is_gt)
}

/// `a >= b` on doubles; an error when one is NaN.
#[inline]
pub fn double_ge(a: f64, b: f64) -> Result<bool, EvalError> {
    double_order(BinOp::Ge, a, b).map(Ordering::is_ge)
}

/// `a && b`, Kleene's strong conjunction: false as soon as either side is false, even
/// when the other has no value; otherwise the first error. `b` is not evaluated when
/// `a` is false. Generic over the error so that a recipe body, whose errors are
/// already failures, uses the same rule.
#[inline]
pub fn and<E>(
    a: impl FnOnce() -> Result<bool, E>,
    b: impl FnOnce() -> Result<bool, E>,
) -> Result<bool, E> {
    match a() {
        Ok(false) => Ok(false),
        Ok(true) => b(),
        Err(e) => match b() {
            Ok(false) => Ok(false),
            _ => Err(e),
        },
    }
}

/// `a || b`, Kleene's strong disjunction: true as soon as either side is true, even
/// when the other has no value; otherwise the first error. `b` is not evaluated when
/// `a` is true.
#[inline]
pub fn or<E>(
    a: impl FnOnce() -> Result<bool, E>,
    b: impl FnOnce() -> Result<bool, E>,
) -> Result<bool, E> {
    match a() {
        Ok(true) => Ok(true),
        Ok(false) => b(),
        Err(e) => match b() {
            Ok(true) => Ok(true),
            _ => Err(e),
        },
    }
}

// ----- the same rules on values -----------------------------------------------------

/// `op a` on values.
pub fn unary(op: UnOp, a: &Value) -> Result<Value, EvalError> {
    match (op, a) {
        (UnOp::Not, a) => Ok(Value::Bool(!a.as_bool()?)),
        (UnOp::Neg, Value::Int(i)) => int_neg(*i).map(Value::Int),
        (UnOp::Neg, a) => double_neg(a.as_f64()?).map(Value::Double),
    }
}

/// `a op b` on values. For `&&` and `||` both sides are already values; an evaluator
/// that can fail on a side calls [`and`] and [`or`] instead.
pub fn binary(op: BinOp, a: &Value, b: &Value) -> Result<Value, EvalError> {
    match op {
        BinOp::And => and(|| a.as_bool(), || b.as_bool()).map(Value::Bool),
        BinOp::Or => or(|| a.as_bool(), || b.as_bool()).map(Value::Bool),
        BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div => arithmetic(op, a, b),
        _ => comparison(op, a, b).map(Value::Bool),
    }
}

/// `+ - * /`: int with int stays int; with a double, the int is converted to double.
fn arithmetic(op: BinOp, a: &Value, b: &Value) -> Result<Value, EvalError> {
    if let (Value::Int(x), Value::Int(y)) = (a, b) {
        let (x, y) = (*x, *y);
        return match op {
            BinOp::Add => int_add(x, y),
            BinOp::Sub => int_sub(x, y),
            BinOp::Mul => int_mul(x, y),
            _ => int_div(x, y),
        }
        .map(Value::Int);
    }
    let (x, y) = (a.as_f64()?, b.as_f64()?);
    match op {
        BinOp::Add => double_add(x, y),
        BinOp::Sub => double_sub(x, y),
        BinOp::Mul => double_mul(x, y),
        _ => double_div(x, y),
    }
    .map(Value::Double)
}

/// `== != < <= > >=` on values (any other operator is a type mismatch): equality
/// by value (numbers across int and double, structs field by field), order on
/// numbers only.
pub fn comparison(op: BinOp, a: &Value, b: &Value) -> Result<bool, EvalError> {
    let refused = |refusal: Refusal<'_>| refusal.error(op, a, b);
    match op {
        BinOp::Eq => equality(a, b).map_err(refused),
        BinOp::Ne => equality(a, b).map(|same| !same).map_err(refused),
        BinOp::Lt => order(a, b).map(Ordering::is_lt).map_err(refused),
        BinOp::Le => order(a, b).map(Ordering::is_le).map_err(refused),
        BinOp::Gt => order(a, b).map(Ordering::is_gt).map_err(refused),
        BinOp::Ge => order(a, b).map(Ordering::is_ge).map_err(refused),
        _ => Err(EvalError::TypeMismatch(format!(
            "`{op}` is not a comparison"
        ))),
    }
}

/// Why two values have no equality or no order, before it is worded: the logic engine
/// asks these questions on every merge of its classes and must not allocate for them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Refusal<'a> {
    /// An opaque value, of that type, is never compared.
    Opaque(&'a str),
    /// A NaN double: the two doubles compared (an int converted).
    NotANumber(f64, f64),
    /// Values of kinds that do not compare (a bool and a string; a string ordered).
    Mismatch,
}

impl Refusal<'_> {
    #[cold]
    fn error(self, op: BinOp, a: &Value, b: &Value) -> EvalError {
        match self {
            Refusal::Opaque(ty) => EvalError::OpaqueCompared(ty.to_owned()),
            // The doubles compared, as the typed `double_eq` names them: an int
            // converted, the very fields of two structs.
            Refusal::NotANumber(x, y) => double_error(op, x, y),
            Refusal::Mismatch if op == BinOp::Eq || op == BinOp::Ne => {
                EvalError::TypeMismatch(format!("{a} {op} {b}"))
            }
            // An order: say which operand is not a number.
            Refusal::Mismatch => match (a.as_f64(), b.as_f64()) {
                (Err(e), _) | (_, Err(e)) => e,
                (Ok(_), Ok(_)) => EvalError::TypeMismatch(format!("{a} {op} {b}")),
            },
        }
    }
}

/// The language's `==`: numbers by value across `int` and `double` (an int against a
/// double is converted to double, `-0.0 == 0.0`, NaN has no equality), structs field
/// by field, other values exactly. An opaque value is never compared.
pub(crate) fn equality<'a>(a: &'a Value, b: &'a Value) -> Result<bool, Refusal<'a>> {
    match (a, b) {
        (Value::Int(x), Value::Int(y)) => Ok(x == y),
        (Value::Int(_) | Value::Double(_), Value::Int(_) | Value::Double(_)) => {
            let (x, y) = numbers(a, b)?;
            double_order_of(x, y)
                .map(Ordering::is_eq)
                .ok_or(Refusal::NotANumber(x, y))
        }
        (Value::Bool(x), Value::Bool(y)) => Ok(x == y),
        (Value::Str(x), Value::Str(y)) => Ok(x == y),
        (Value::Enum { .. }, Value::Enum { .. }) => Ok(a == b),
        (Value::Struct { ty: ta, fields: fa }, Value::Struct { ty: tb, fields: fb }) => {
            if ta != tb || fa.len() != fb.len() {
                return Ok(false);
            }
            let mut all = true;
            for ((na, va), (nb, vb)) in fa.iter().zip(fb.iter()) {
                if na != nb {
                    return Ok(false);
                }
                all &= equality(va, vb)?;
            }
            Ok(all)
        }
        (Value::Opaque(o), _) | (_, Value::Opaque(o)) => Err(Refusal::Opaque(o.type_name())),
        _ => Err(Refusal::Mismatch),
    }
}

/// The language's order: on numbers only (ints exactly, an int against a double
/// converted to double, NaN unordered).
pub(crate) fn order<'a>(a: &'a Value, b: &'a Value) -> Result<Ordering, Refusal<'a>> {
    if let (Value::Int(x), Value::Int(y)) = (a, b) {
        return Ok(x.cmp(y));
    }
    let (x, y) = numbers(a, b)?;
    double_order_of(x, y).ok_or(Refusal::NotANumber(x, y))
}

/// Two numbers as doubles: an int against a double is converted to double.
fn numbers(a: &Value, b: &Value) -> Result<(f64, f64), Refusal<'static>> {
    match (a.number(), b.number()) {
        (Some(x), Some(y)) => Ok((x, y)),
        _ => Err(Refusal::Mismatch),
    }
}

/// The one order of doubles: IEEE 754's, in which `-0.0 == 0.0` and NaN is unordered.
#[inline]
fn double_order_of(a: f64, b: f64) -> Option<Ordering> {
    a.partial_cmp(&b)
}
