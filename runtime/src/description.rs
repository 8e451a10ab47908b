//! What an agent is, as a tool outside its process sees it: [`AgentDescription`], the
//! serialisable description a connected system publishes of each of its agents (its
//! variables with their types and visibility, its tasks, recipes and errors, and the
//! types its variables' values have).
//!
//! Why it is data of its own, and not the model: an [`AgentModel`](crate::AgentModel)
//! holds closures (recipe bodies, compiled evaluators) that cannot cross a process, and a
//! client (the `roar` command line, a monitor) needs names and types, not code. The
//! model builds its description ([`AgentModel::description`](crate::AgentModel)); this
//! module only says what a description holds, so that the directory and the transport
//! carry it without importing the model.
//!
//! Types: a generated model declares its spec's own ([`SpecVocabulary`]: each
//! variable's declared type, the spec set's types with every enum value, its newtypes,
//! opaque types and pure functions). A hand-made model declares none, and its
//! description gives the types of the variables' initial values, as the runtime knows
//! them (their shapes, as `schema` checks goals with): `bool`, `int`, `double`,
//! `string`, a struct with its fields, an enum with the variants seen; a variable whose
//! value is opaque has no type then (`ty: None`).

use serde::{Deserialize, Serialize};

use crate::value::Value;

/// Who may see and constrain a variable (docs/LANGUAGE.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VarKind {
    Controllable,
    Readable,
    Private,
}

impl VarKind {
    /// The section of an agent declaration that declares it (`readable = { … }`).
    pub fn section(self) -> &'static str {
        match self {
            VarKind::Controllable => "controllable",
            VarKind::Readable => "readable",
            VarKind::Private => "private",
        }
    }
}

/// One agent, as its system publishes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentDescription {
    pub name: String,
    pub variables: Vec<VariableDescription>,
    pub tasks: Vec<TaskDescription>,
    pub recipes: Vec<RecipeDescription>,
    /// The ways its actions can fail (`errors = { … }`).
    pub errors: Vec<String>,
    /// The types its variables use: the spec set's, or for a hand-made model the
    /// struct and enum types its variables' values have, each once, in the order the
    /// variables first use them (a struct after the types of its fields).
    pub types: Vec<TypeDescription>,
    /// The domain's pure functions, with their signatures (a generated model's).
    pub functions: Vec<FunctionDescription>,
}

/// A pure function of the domain (docs/LANGUAGE.md §4).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FunctionDescription {
    pub name: String,
    /// Each parameter's name and the name of its type.
    pub params: Vec<(String, String)>,
    pub ret: String,
}

/// What generated code declares of its spec beside the model (docs/LANGUAGE.md §3, §4),
/// for the description: [`crate::AgentModel::declared`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SpecVocabulary {
    /// Each variable of the agent and the name of its declared type.
    pub var_types: Vec<(String, String)>,
    /// The spec set's types, in declaration order.
    pub types: Vec<TypeDescription>,
    pub functions: Vec<FunctionDescription>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VariableDescription {
    pub name: String,
    pub kind: VarKind,
    /// The name of its type (`double`, `point`); `None` for an opaque value.
    pub ty: Option<String>,
    /// Its initial value; `None` for an opaque one.
    pub initial: Option<Value>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskDescription {
    pub name: String,
    /// Its pre- and post-conditions, as terms print.
    pub pre: Vec<String>,
    pub post: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecipeDescription {
    pub name: String,
    /// The tasks it names (`task = …`); empty when it implements them by its `Post`.
    pub tasks: Vec<String>,
    pub pre: Vec<String>,
    pub post: Vec<String>,
    pub prefer: i64,
    /// The agents its body constrains.
    pub constrains: Vec<String>,
}

/// A type of the values of an agent's variables.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TypeDescription {
    /// Its fields, in order, each with the name of its type.
    Struct {
        name: String,
        fields: Vec<(String, String)>,
    },
    /// Its values (for a hand-made model, those of the values seen).
    Enum { name: String, variants: Vec<String> },
    /// A distinct type over `base` (`newtype dist double;`).
    Newtype { name: String, base: String },
    /// A type whose values come from Rust, never compared nor sent.
    Opaque { name: String },
}

impl TypeDescription {
    pub fn name(&self) -> &str {
        match self {
            TypeDescription::Struct { name, .. }
            | TypeDescription::Enum { name, .. }
            | TypeDescription::Newtype { name, .. }
            | TypeDescription::Opaque { name } => name,
        }
    }
}

/// The name of the type of `value`, adding the struct and enum types it uses to
/// `types` (each once; an enum gains the variant seen). `None` for an opaque value, or
/// a struct holding one.
pub(crate) fn type_of(value: &Value, types: &mut Vec<TypeDescription>) -> Option<String> {
    Some(match value {
        Value::Bool(_) => "bool".into(),
        Value::Int(_) => "int".into(),
        Value::Double(_) => "double".into(),
        Value::Str(_) => "string".into(),
        Value::Enum { ty, variant } => {
            let known = types.iter_mut().find(|t| t.name() == &**ty);
            match known {
                Some(TypeDescription::Enum { variants, .. }) => {
                    if !variants.iter().any(|v| v == &**variant) {
                        variants.push(variant.to_string());
                    }
                }
                Some(_) => return None,
                None => types.push(TypeDescription::Enum {
                    name: ty.to_string(),
                    variants: vec![variant.to_string()],
                }),
            }
            ty.to_string()
        }
        Value::Struct { ty, fields } => {
            let fields = fields
                .iter()
                .map(|(name, v)| Some((name.to_string(), type_of(v, types)?)))
                .collect::<Option<Vec<_>>>()?;
            if !types.iter().any(|t| t.name() == &**ty) {
                types.push(TypeDescription::Struct {
                    name: ty.to_string(),
                    fields,
                });
            }
            ty.to_string()
        }
        Value::Opaque(_) => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_struct_brings_its_fields_types_first_and_an_enum_gathers_its_variants() {
        let mut types = Vec::new();
        let at = |x: f64| {
            Value::structure(
                "point",
                &[("x", Value::Double(x)), ("y", Value::Double(0.0))],
            )
        };
        assert_eq!(type_of(&at(1.0), &mut types).as_deref(), Some("point"));
        assert_eq!(type_of(&at(2.0), &mut types).as_deref(), Some("point"));
        let mode = |v: &str| Value::enumeration("mode", v);
        type_of(&mode("flat"), &mut types);
        type_of(&mode("rough"), &mut types);
        type_of(&mode("flat"), &mut types);
        assert_eq!(
            types,
            vec![
                TypeDescription::Struct {
                    name: "point".into(),
                    fields: vec![("x".into(), "double".into()), ("y".into(), "double".into())],
                },
                TypeDescription::Enum {
                    name: "mode".into(),
                    variants: vec!["flat".into(), "rough".into()],
                },
            ]
        );
    }
}
