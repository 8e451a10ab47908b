//! Dynamic values of agent variables, locals and constraint terms.
//!
//! Generated code has typed Rust values; the runtime moves them between agents and
//! through the reasoner, so it needs one dynamic representation. `Opaque` carries user
//! data (images, terrain models) that can be held and passed to actions but never
//! compared: comparing it is an evaluation error, not `false`, so a constraint over an
//! opaque value is rejected loudly instead of silently never holding.

use std::any::Any;
use std::cmp::Ordering;
use std::fmt;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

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
    #[error("division by zero")]
    DivisionByZero,
    #[error("no field `{0}`")]
    NoField(String),
}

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

    pub fn as_bool(&self) -> Result<bool, EvalError> {
        match self {
            Value::Bool(b) => Ok(*b),
            other => Err(EvalError::TypeMismatch(format!(
                "expected bool, found {other}"
            ))),
        }
    }

    pub fn as_f64(&self) -> Result<f64, EvalError> {
        match self {
            Value::Int(i) => Ok(*i as f64),
            Value::Double(d) => Ok(*d),
            other => Err(EvalError::TypeMismatch(format!(
                "expected a number, found {other}"
            ))),
        }
    }

    pub fn field(&self, name: &str) -> Result<&Value, EvalError> {
        match self {
            Value::Struct { fields, .. } => fields
                .iter()
                .find(|(n, _)| &**n == name)
                .map(|(_, v)| v)
                .ok_or_else(|| EvalError::NoField(name.to_string())),
            other => Err(EvalError::TypeMismatch(format!("`.{name}` on {other}"))),
        }
    }

    /// Equality as the language defines it; an int literal equals the same double.
    pub fn try_eq(&self, other: &Value) -> Result<bool, EvalError> {
        use Value::*;
        Ok(match (self, other) {
            (Opaque(o), _) | (_, Opaque(o)) => {
                return Err(EvalError::OpaqueCompared(o.type_name().to_string()));
            }
            (Bool(a), Bool(b)) => a == b,
            (Int(a), Int(b)) => a == b,
            (Int(_) | Double(_), Int(_) | Double(_)) => self.as_f64()? == other.as_f64()?,
            (Str(a), Str(b)) => a == b,
            (
                Enum {
                    ty: t1,
                    variant: v1,
                },
                Enum {
                    ty: t2,
                    variant: v2,
                },
            ) => t1 == t2 && v1 == v2,
            (Struct { ty: t1, fields: f1 }, Struct { ty: t2, fields: f2 }) => {
                if t1 != t2 || f1.len() != f2.len() {
                    return Ok(false);
                }
                for ((n1, a), (n2, b)) in f1.iter().zip(f2.iter()) {
                    if n1 != n2 || !a.try_eq(b)? {
                        return Ok(false);
                    }
                }
                true
            }
            (a, b) => return Err(EvalError::TypeMismatch(format!("{a} == {b}"))),
        })
    }

    /// Order on numbers.
    pub fn try_cmp(&self, other: &Value) -> Result<Ordering, EvalError> {
        match (self, other) {
            (Value::Int(a), Value::Int(b)) => Ok(a.cmp(b)),
            _ => {
                let (a, b) = (self.as_f64()?, other.as_f64()?);
                a.partial_cmp(&b)
                    .ok_or_else(|| EvalError::TypeMismatch(format!("{a} and {b} are unordered")))
            }
        }
    }

    /// Structural identity, used to compare terms (opaque values by identity).
    pub fn same(&self, other: &Value) -> bool {
        match (self, other) {
            (Value::Opaque(a), Value::Opaque(b)) => Arc::ptr_eq(&a.data, &b.data),
            (Value::Double(a), Value::Double(b)) => a.to_bits() == b.to_bits(),
            _ => self.try_eq(other).unwrap_or(false),
        }
    }
}

/// Structural identity (see [`Value::same`]); the language's `==` is [`Value::try_eq`].
impl PartialEq for Value {
    fn eq(&self, other: &Value) -> bool {
        self.same(other)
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
        assert_eq!(Value::Int(3).try_eq(&Value::Double(3.0)), Ok(true));
        let o = Value::Opaque(Opaque::new("image", vec![1u8]));
        assert!(matches!(o.try_eq(&o), Err(EvalError::OpaqueCompared(_))));
        assert!(o.same(&o.clone()));
        assert!(Value::Int(1).try_eq(&Value::Bool(true)).is_err());
    }

    #[test]
    fn structs_compare_field_by_field_and_print_readably() {
        let p = Value::structure("point", &[("x", 1.0.into()), ("y", 2.0.into())]);
        let q = Value::structure("point", &[("x", 1.0.into()), ("y", 2.5.into())]);
        assert_eq!(p.try_eq(&q), Ok(false));
        assert_eq!(p.to_string(), "point { x: 1.0, y: 2.0 }");
        assert_eq!(p.field("y").and_then(Value::as_f64), Ok(2.0));
    }
}
