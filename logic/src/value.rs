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
//! - the interpreter's and generated code's (`as_f64`, `as_bool`, `field`, `try_eq`,
//!   `try_cmp`) are the same questions with an [`EvalError`] that says why.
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
//! [`Value::equals`] / [`Value::try_eq`] are the language's `==`, where `3 == 3.0`;
//! [`Value::same`] is the identity of terms written by people (`3` and `3.0` are the
//! same constant).

use std::any::Any;
use std::cmp::Ordering;
use std::fmt;
use std::hash::{Hash, Hasher};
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
    #[error("division by zero")]
    DivisionByZero,
    #[error("no field `{0}`")]
    NoField(String),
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

    /// The language's `==`: numbers compare by value across `int` and `double`; other
    /// values structurally. `None` when the two cannot be compared (a bool and a
    /// string, an opaque value).
    pub fn equals(&self, other: &Value) -> Option<bool> {
        match (self, other) {
            (Value::Int(a), Value::Int(b)) => Some(a == b),
            (a, b) if a.number().is_some() && b.number().is_some() => {
                Some(a.number() == b.number())
            }
            // Exact equality is the language's for these.
            (Value::Bool(_), Value::Bool(_))
            | (Value::Str(_), Value::Str(_))
            | (Value::Enum { .. }, Value::Enum { .. }) => Some(self == other),
            (Value::Struct { ty: ta, fields: fa }, Value::Struct { ty: tb, fields: fb }) => {
                if ta != tb || fa.len() != fb.len() {
                    return Some(false);
                }
                let mut all = true;
                for ((na, va), (nb, vb)) in fa.iter().zip(fb.iter()) {
                    if na != nb {
                        return Some(false);
                    }
                    all &= va.equals(vb)?;
                }
                Some(all)
            }
            _ => None,
        }
    }

    /// Numeric order; `None` unless both are numbers (and not NaN).
    pub fn compare(&self, other: &Value) -> Option<Ordering> {
        if let (Value::Int(a), Value::Int(b)) = (self, other) {
            return Some(a.cmp(b));
        }
        self.number()?.partial_cmp(&other.number()?)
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

    /// The language's `==` ([`Value::equals`]), or why the two cannot be compared.
    pub fn try_eq(&self, other: &Value) -> Result<bool, EvalError> {
        self.equals(other).ok_or_else(|| match (self, other) {
            (Value::Opaque(o), _) | (_, Value::Opaque(o)) => {
                EvalError::OpaqueCompared(o.type_name().to_string())
            }
            (a, b) => EvalError::TypeMismatch(format!("{a} == {b}")),
        })
    }

    /// Order on numbers ([`Value::compare`]), or why there is none.
    pub fn try_cmp(&self, other: &Value) -> Result<Ordering, EvalError> {
        self.compare(other).ok_or_else(|| {
            let (a, b) = (self.as_f64(), other.as_f64());
            match (a, b) {
                (Err(e), _) | (_, Err(e)) => e,
                (Ok(a), Ok(b)) => EvalError::TypeMismatch(format!("{a} and {b} are unordered")),
            }
        })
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
        assert_eq!(Value::Int(3).try_eq(&Value::Double(3.0)), Ok(true));
        assert_ne!(Value::Int(3), Value::Double(3.0), "`==` is exact");
        assert!(Value::Int(3).same(&Value::Double(3.0)));
        let o = Value::Opaque(Opaque::new("image", vec![1u8]));
        assert!(matches!(o.try_eq(&o), Err(EvalError::OpaqueCompared(_))));
        assert_eq!(o.equals(&o), None);
        assert!(o.same(&o.clone()));
        assert_eq!(o, o.clone(), "the same user value");
        assert_ne!(o, Value::Opaque(Opaque::new("image", vec![1u8])), "a copy");
        assert!(Value::Int(1).try_eq(&Value::Bool(true)).is_err());
        assert!(matches!(
            Value::Bool(true).try_cmp(&Value::Int(1)),
            Err(EvalError::TypeMismatch(m)) if m == "expected a number, found true"
        ));
    }

    #[test]
    fn structs_compare_field_by_field_and_print_readably() {
        let p = Value::structure("point", &[("x", 1.0.into()), ("y", 2.0.into())]);
        let q = Value::structure("point", &[("x", 1.0.into()), ("y", 2.5.into())]);
        assert_eq!(p.try_eq(&q), Ok(false));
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
