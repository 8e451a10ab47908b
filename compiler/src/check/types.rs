//! What the type rules of LANGUAGE.md §3 and §8 ask of a type, in one place.
//!
//! The checker types each expression as `Option<Type>` (`None` is the error type that
//! silences follow-up errors); the questions below are asked of real types only. Every
//! walk over newtype bases or struct fields is bounded by the number of types, so a
//! recursive type (reported as E0405) cannot make them loop.

use crate::model::{Type, TypeDef, TypeKind};

/// The builtin type under a chain of newtypes (`dist` → `double`), or the type itself.
/// `None` for a newtype whose chain never reaches a builtin (a recursive newtype).
pub(super) fn builtin_base(types: &[TypeDef], mut ty: Type) -> Option<Type> {
    for _ in 0..=types.len() {
        match ty {
            Type::Named(id) => match types.get(id.index()).map(|d| &d.kind) {
                Some(TypeKind::Newtype { base }) => ty = *base,
                _ => return Some(ty),
            },
            builtin => return Some(builtin),
        }
    }
    None
}

/// `int`, `double`, or a newtype over one of them: what arithmetic and ordering accept.
pub(super) fn is_numeric(types: &[TypeDef], ty: Type) -> bool {
    matches!(builtin_base(types, ty), Some(Type::Int | Type::Double))
}

/// Whether a value of `ty` can be compared with `==`: not an opaque type, nor a struct
/// that holds one (LANGUAGE.md §3: opaque values are never compared).
pub(super) fn holds_opaque(types: &[TypeDef], ty: Type) -> bool {
    let mut pending = vec![ty];
    let mut seen = vec![false; types.len()];
    while let Some(ty) = pending.pop() {
        let Type::Named(id) = ty else { continue };
        let Some(def) = types.get(id.index()) else {
            continue;
        };
        if std::mem::replace(&mut seen[id.index()], true) {
            continue;
        }
        match &def.kind {
            TypeKind::Opaque => return true,
            TypeKind::Struct { fields } => pending.extend(fields.iter().map(|f| f.ty)),
            TypeKind::Newtype { base } => pending.push(*base),
            TypeKind::Enum { .. } => {}
        }
    }
    false
}

/// Whether a literal of type `literal` (`Int` or `Double`) may stand where `expected`
/// is: an int literal where a `double` is expected, and a numeric literal where a
/// numeric newtype over a compatible base is expected (§3). No other conversion exists.
pub(super) fn literal_fits(types: &[TypeDef], literal: Type, expected: Type) -> bool {
    if literal == expected {
        return true;
    }
    let base = if matches!(expected, Type::Named(_)) {
        builtin_base(types, expected)
    } else {
        Some(expected)
    };
    matches!(
        (literal, base),
        (Type::Int, Some(Type::Int | Type::Double)) | (Type::Double, Some(Type::Double))
    )
}

/// A base a newtype may have (E0406): a scalar builtin or another newtype. Structs,
/// enums and opaque types already are nominal, and `identifier`/`failure` are the
/// runtime's own handles, so a newtype over them would mean nothing new.
pub(super) fn valid_newtype_base(types: &[TypeDef], base: Type) -> bool {
    match base {
        Type::Bool | Type::Int | Type::Double | Type::String => true,
        Type::Identifier | Type::Failure => false,
        Type::Named(id) => matches!(
            types.get(id.index()).map(|d| &d.kind),
            Some(TypeKind::Newtype { .. })
        ),
    }
}

/// How a type is written in the source, for messages.
pub(super) fn type_name(types: &[TypeDef], ty: Type) -> String {
    match ty {
        Type::Bool => "bool".into(),
        Type::Int => "int".into(),
        Type::Double => "double".into(),
        Type::String => "string".into(),
        Type::Identifier => "identifier".into(),
        Type::Failure => "failure".into(),
        Type::Named(id) => types
            .get(id.index())
            .map_or_else(|| "?".into(), |d| d.name.clone()),
    }
}

/// The builtin type a type name denotes.
pub(super) fn builtin_named(name: &str) -> Option<Type> {
    Some(match name {
        "bool" => Type::Bool,
        "int" => Type::Int,
        "double" => Type::Double,
        "string" => Type::String,
        "identifier" => Type::Identifier,
        "failure" => Type::Failure,
        _ => return None,
    })
}

pub(super) const BUILTIN_TYPE_NAMES: [&str; 6] =
    ["bool", "int", "double", "string", "identifier", "failure"];
