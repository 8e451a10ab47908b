//! Dynamic values: of agent variables, locals, constraint terms, and of the logic
//! engine's facts. One type for both, so the reasoner hands the agent's values to the
//! engine as they are, with no conversion.
//!
//! Generated code has typed Rust values; the runtime moves them between agents and
//! through the reasoner, so it needs one dynamic representation. Two families of
//! methods read it, one per kind of caller:
//!
//! - the engine's (`number`, `boolean`, `find_field`, `equals`, `compare`) answer
//!   `None` when the question has no answer, and never allocate;
//! - the interpreter's and generated code's (`as_f64`, `as_bool`, `field`) are the
//!   same questions with an [`EvalError`] that says why.
//!
//! What operators compute, the language's `==` and order included, is
//! [`crate::ops`]'s: `equals` and `compare` are its answers without the reason.
//!
//! `Opaque` carries user data (images, terrain models) that can be held and passed to
//! actions but never compared: comparing it is an evaluation error, not `false`, so a
//! constraint over an opaque value is rejected loudly instead of silently never
//! holding. It is the one variant the engine never sees: the reasoner turns no opaque
//! value into a fact or a constant, and `equals`/`compare` answer `None` for it. It
//! never crosses a process boundary either: serializing it is an error.
//!
//! Three equalities, for three jobs: `==` (and `Hash`) is exact and structural, so that
//! values can key tables (a double by its bits, an opaque value by identity);
//! [`Value::equals`] is the language's `==` ([`crate::ops::comparison`]), where
//! `3 == 3.0` and NaN equals nothing; [`Value::same`] is the identity of terms written
//! by people (`3` and `3.0` are the same constant, a NaN constant is itself).

use std::any::Any;
use std::cmp::Ordering;
use std::fmt;
use std::hash::{Hash, Hasher};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::ops::{self, Operation};

/// A user value the runtime carries without looking inside.
#[derive(Clone)]
pub struct Opaque {
    type_name: Arc<str>,
    data: Arc<dyn Any + Send + Sync>,
}

impl Opaque {
    pub fn new<T: Any + Send + Sync>(type_name: &str, data: T) -> Self {
        Opaque {
            type_name: type_name.into(),
            data: Arc::new(data),
        }
    }

    pub fn type_name(&self) -> &str {
        &self.type_name
    }

    /// The user's value, when it has type `T`.
    pub fn downcast_ref<T: Any>(&self) -> Option<&T> {
        self.data.downcast_ref()
    }

    /// Whether both are the very same user value (not a copy of it).
    fn is(&self, other: &Opaque) -> bool {
        Arc::ptr_eq(&self.data, &other.data)
    }
}

impl fmt::Debug for Opaque {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "<{}>", self.type_name)
    }
}

/// The value of a variable, a local or a constant in a term.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Value {
    Bool(bool),
    Int(i64),
    Double(f64),
    Str(Arc<str>),
    /// `mode::flat`: the enum's type and the variant.
    Enum {
        ty: Arc<str>,
        variant: Arc<str>,
    },
    /// A struct value, fields in declaration order.
    Struct {
        ty: Arc<str>,
        fields: Arc<[(Arc<str>, Value)]>,
    },
    /// Never crosses a process boundary: serializing it is an error.
    #[serde(skip)]
    Opaque(Opaque),
}

/// Why an expression could not be evaluated.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum EvalError {
    #[error("opaque value of type `{0}` cannot be compared")]
    OpaqueCompared(String),
    #[error("type mismatch: {0}")]
    TypeMismatch(String),
    #[error("unknown variable `{0}`")]
    UnknownVariable(String),
    #[error("value of `{0}` is not known yet")]
    NotKnown(String),
    #[error("unknown function `{0}`")]
    UnknownFunction(String),
    #[error("function `{name}` failed: {reason}")]
    FunctionFailed { name: String, reason: String },
    /// An int or double division by zero: `1 / 0`, `1.0 / 0.0`.
    #[error("division by zero: `{0}`")]
    DivisionByZero(Operation),
    /// An int result that does not fit 64 bits: `9223372036854775807 + 1`.
    #[error("`{0}` overflows a 64-bit int")]
    IntOverflow(Operation),
    /// A double result that is not a finite number: `1e308 * 10.0`, `-NaN`.
    #[error("`{0}` is not a finite number")]
    NotFinite(Operation),
    /// A comparison with a NaN operand: NaN is not a number, so it has neither
    /// equality nor order.
    #[error("`{0}` compares NaN, which is not a number")]
    NaNCompared(Operation),
    #[error("no field `{0}`")]
    NoField(String),
    /// A rule's logic variable outside its rule: it stands for any term, no value.
    #[error("`{0}` is a logic variable of a rule, it has no value")]
    LogicVariable(String),
}

// ----- building, and the engine's questions (no answer: `None`) ------------------

impl Value {
    pub fn str(s: &str) -> Value {
        Value::Str(s.into())
    }

    pub fn enumeration(ty: &str, variant: &str) -> Value {
        Value::Enum {
            ty: ty.into(),
            variant: variant.into(),
        }
    }

    /// A struct value with its fields in declaration order.
    pub fn structure(ty: &str, fields: &[(&str, Value)]) -> Value {
        let fields: Vec<(Arc<str>, Value)> = fields
            .iter()
            .map(|(n, v)| (Arc::<str>::from(*n), v.clone()))
            .collect();
        Value::Struct {
            ty: ty.into(),
            fields: fields.into(),
        }
    }

    /// Whether the value is, or holds in a field, an opaque value: one the engine
    /// never reasons about.
    pub fn has_opaque(&self) -> bool {
        match self {
            Value::Opaque(_) => true,
            Value::Struct { fields, .. } => fields.iter().any(|(_, v)| v.has_opaque()),
            _ => false,
        }
    }

    /// The value as a number, when it is one (`int` or `double`).
    pub fn number(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Double(d) => Some(*d),
            _ => None,
        }
    }

    /// The value as a boolean, when it is one.
    pub fn boolean(&self) -> Option<bool> {
        match self {
            Value::Bool(b) => Some(*b),
            _ => None,
        }
    }

    /// A struct field by name.
    pub fn find_field(&self, name: &str) -> Option<&Value> {
        match self {
            Value::Struct { fields, .. } => fields
                .iter()
                .find(|(field, _)| &**field == name)
                .map(|(_, value)| value),
            _ => None,
        }
    }

    /// The language's `==` ([`ops::comparison`]), `None` when the two cannot be
    /// compared (a bool and a string, an opaque value, NaN).
    pub fn equals(&self, other: &Value) -> Option<bool> {
        ops::equality(self, other).ok()
    }

    /// The language's order on numbers ([`ops::comparison`]), `None` unless both are
    /// numbers other than NaN.
    pub fn compare(&self, other: &Value) -> Option<Ordering> {
        ops::order(self, other).ok()
    }

    /// The identity of constants in terms: opaque values by identity, doubles by their
    /// bits, everything else as the language's `==` (so `3` and `3.0` are the same).
    pub fn same(&self, other: &Value) -> bool {
        match (self, other) {
            (Value::Opaque(a), Value::Opaque(b)) => a.is(b),
            (Value::Double(a), Value::Double(b)) => a.to_bits() == b.to_bits(),
            _ => self.equals(other).unwrap_or(false),
        }
    }
}

// ----- the interpreter's questions (no answer: why) ------------------------------

impl Value {
    fn mismatch(&self, expected: &str) -> EvalError {
        EvalError::TypeMismatch(format!("expected {expected}, found {self}"))
    }

    pub fn as_bool(&self) -> Result<bool, EvalError> {
        self.boolean().ok_or_else(|| self.mismatch("bool"))
    }

    pub fn as_f64(&self) -> Result<f64, EvalError> {
        self.number().ok_or_else(|| self.mismatch("a number"))
    }

    pub fn field(&self, name: &str) -> Result<&Value, EvalError> {
        match self {
            Value::Struct { .. } => self
                .find_field(name)
                .ok_or_else(|| EvalError::NoField(name.to_string())),
            other => Err(EvalError::TypeMismatch(format!("`.{name}` on {other}"))),
        }
    }
}

/// Exact and structural (see the module doc); the language's `==` is
/// [`Value::equals`].
impl PartialEq for Value {
    fn eq(&self, other: &Value) -> bool {
        match (self, other) {
            (Value::Bool(a), Value::Bool(b)) => a == b,
            (Value::Int(a), Value::Int(b)) => a == b,
            (Value::Double(a), Value::Double(b)) => a.to_bits() == b.to_bits(),
            (Value::Str(a), Value::Str(b)) => a == b,
            (
                Value::Enum {
                    ty: ta,
                    variant: va,
                },
                Value::Enum {
                    ty: tb,
                    variant: vb,
                },
            ) => ta == tb && va == vb,
            (Value::Struct { ty: ta, fields: fa }, Value::Struct { ty: tb, fields: fb }) => {
                ta == tb && fa == fb
            }
            (Value::Opaque(a), Value::Opaque(b)) => a.is(b),
            _ => false,
        }
    }
}

impl Eq for Value {}

impl Hash for Value {
    fn hash<H: Hasher>(&self, state: &mut H) {
        std::mem::discriminant(self).hash(state);
        match self {
            Value::Bool(b) => b.hash(state),
            Value::Int(i) => i.hash(state),
            Value::Double(d) => d.to_bits().hash(state),
            Value::Str(s) => s.hash(state),
            Value::Enum { ty, variant } => {
                ty.hash(state);
                variant.hash(state);
            }
            Value::Struct { ty, fields } => {
                ty.hash(state);
                fields.hash(state);
            }
            Value::Opaque(o) => Arc::as_ptr(&o.data).cast::<()>().hash(state),
        }
    }
}

impl From<bool> for Value {
    fn from(b: bool) -> Self {
        Value::Bool(b)
    }
}
impl From<i64> for Value {
    fn from(i: i64) -> Self {
        Value::Int(i)
    }
}
impl From<f64> for Value {
    fn from(d: f64) -> Self {
        Value::Double(d)
    }
}
impl From<&str> for Value {
    fn from(s: &str) -> Self {
        Value::str(s)
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Bool(b) => write!(f, "{b}"),
            Value::Int(i) => write!(f, "{i}"),
            // `{:?}` keeps the `.0` of a whole double, so `3.0` reads as a double.
            Value::Double(d) => write!(f, "{d:?}"),
            Value::Str(s) => write!(f, "{s:?}"),
            Value::Enum { ty, variant } => write!(f, "{ty}::{variant}"),
            Value::Struct { ty, fields } => {
                write!(f, "{ty} {{")?;
                for (i, (n, v)) in fields.iter().enumerate() {
                    let sep = if i == 0 { " " } else { ", " };
                    write!(f, "{sep}{n}: {v}")?;
                }
                write!(f, " }}")
            }
            Value::Opaque(o) => write!(f, "{o:?}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn int_literal_equals_double_and_opaque_is_never_compared() {
        assert_eq!(Value::Int(3).equals(&Value::Double(3.0)), Some(true));
        assert_ne!(Value::Int(3), Value::Double(3.0), "`==` is exact");
        assert!(Value::Int(3).same(&Value::Double(3.0)));
        let o = Value::Opaque(Opaque::new("image", vec![1u8]));
        assert!(matches!(
            ops::comparison(ops::BinOp::Eq, &o, &o),
            Err(EvalError::OpaqueCompared(_))
        ));
        assert_eq!(o.equals(&o), None);
        assert!(o.same(&o.clone()));
        assert_eq!(o, o.clone(), "the same user value");
        assert_ne!(o, Value::Opaque(Opaque::new("image", vec![1u8])), "a copy");
        assert_eq!(Value::Int(1).equals(&Value::Bool(true)), None);
        assert!(matches!(
            ops::comparison(ops::BinOp::Lt, &Value::Bool(true), &Value::Int(1)),
            Err(EvalError::TypeMismatch(m)) if m == "expected a number, found true"
        ));
        let nan = Value::Double(f64::NAN);
        assert_eq!(
            nan.equals(&nan),
            None,
            "NaN equals nothing, itself included"
        );
        assert!(nan.same(&nan), "but a NaN constant is itself");
    }

    #[test]
    fn structs_compare_field_by_field_and_print_readably() {
        let p = Value::structure("point", &[("x", 1.0.into()), ("y", 2.0.into())]);
        let q = Value::structure("point", &[("x", 1.0.into()), ("y", 2.5.into())]);
        assert_eq!(p.equals(&q), Some(false));
        assert_eq!(p.to_string(), "point { x: 1.0, y: 2.0 }");
        assert_eq!(p.field("y").and_then(Value::as_f64), Ok(2.0));
        assert_eq!(p.find_field("z"), None);
        assert_eq!(p.field("z"), Err(EvalError::NoField("z".into())));
    }

    #[test]
    fn serialization_refuses_opaque_values() {
        let p = Value::structure("point", &[("x", Value::Int(1)), ("tag", "a".into())]);
        let text = serde_json::to_string(&p).expect("plain data serializes");
        let back: Value = serde_json::from_str(&text).expect("and reads back");
        assert_eq!(back, p);
        let o = Value::structure(
            "frame",
            &[("image", Value::Opaque(Opaque::new("image", 0u8)))],
        );
        assert!(serde_json::to_string(&o).is_err());
    }
}
