//! The vocabulary of a running system as `.roar` declarations, and a goal checked
//! against it by the compiler's front end.
//!
//! Why `.roar` text: the compiler checks spec sets, so the descriptions the system
//! publishes are rendered as the declarations they come from (its types, each agent
//! with its variables and errors), the goal is parsed as an expression of its own file,
//! and `roarc` checks it with the rules of a `make` in a recipe. One checker, the same
//! diagnostics (codes, spans, "did you mean") as `roarc check`. The typed goal then
//! becomes the runtime's term, which the system checks once more, as every goal that
//! comes from elsewhere.

use std::collections::BTreeSet;
use std::fmt::Write;

use roar_runtime::description::{AgentDescription, TypeDescription, VarKind};
use roar_runtime::expr::build;
use roar_runtime::{Expr, Value};
use roarc::driver::{GoalOutcome, check_goal_text};
use roarc::model::{self, ExprKind, Model, TypeKind};

/// The file name the goal's diagnostics give.
pub const GOAL_FILE: &str = "<goal>";

/// The descriptions as `.roar` files (a file holds one agent): the types, each once
/// (the first agent's), in `<system>/types.roar`, then each agent in
/// `<system>/<agent>.roar`. A variable without a type (an opaque value) is left out.
pub fn render(agents: &[AgentDescription]) -> Vec<(String, String)> {
    let mut types = String::new();
    let mut declared = BTreeSet::new();
    for ty in agents.iter().flat_map(|a| &a.types) {
        if !declared.insert(ty.name().to_string()) {
            continue;
        }
        let _ = match ty {
            TypeDescription::Struct { name, fields } => {
                let fields: Vec<String> = (fields.iter())
                    .map(|(field, ty)| format!("{ty} {field};"))
                    .collect();
                writeln!(types, "struct {name} {{ {} }}", fields.join(" "))
            }
            TypeDescription::Enum { name, variants } => {
                writeln!(types, "enum {name} {{ {} }};", variants.join(", "))
            }
            TypeDescription::Newtype { name, base } => writeln!(types, "newtype {name} {base};"),
            TypeDescription::Opaque { name } => writeln!(types, "opaque {name};"),
        };
    }
    let mut functions = BTreeSet::new();
    for f in agents.iter().flat_map(|a| &a.functions) {
        if functions.insert(f.name.clone()) {
            let params: Vec<String> = (f.params.iter())
                .map(|(name, ty)| format!("{ty} {name}"))
                .collect();
            let _ = writeln!(types, "{} {}({});", f.ret, f.name, params.join(", "));
        }
    }
    let mut files = vec![("<system>/types.roar".to_string(), types)];
    for agent in agents {
        let mut out = String::new();
        let _ = writeln!(out, "{} = agent {{", agent.name);
        for kind in [VarKind::Controllable, VarKind::Readable, VarKind::Private] {
            let vars: Vec<String> = (agent.variables.iter())
                .filter(|v| v.kind == kind)
                .filter_map(|v| Some(format!("{} {};", v.ty.as_ref()?, v.name)))
                .collect();
            if !vars.is_empty() {
                let _ = writeln!(out, "    {} = {{ {} }}", kind.section(), vars.join(" "));
            }
        }
        if !agent.errors.is_empty() {
            let _ = writeln!(out, "    errors = {{ {} }}", agent.errors.join(", "));
        }
        out.push_str("}\n");
        files.push((format!("<system>/{}.roar", agent.name), out));
    }
    files
}

/// `goal` parsed and checked against `agents`; the outcome holds the diagnostics.
pub fn check(agents: &[AgentDescription], goal: &str) -> GoalOutcome {
    check_goal_text(&render(agents), GOAL_FILE, goal)
}

/// The runtime's term for a goal the compiler typed.
pub fn term(model: &Model, e: &model::Expr) -> Result<Expr, String> {
    let terms = |es: &[model::Expr]| -> Result<Vec<Expr>, String> {
        es.iter().map(|e| term(model, e)).collect()
    };
    Ok(match &e.kind {
        ExprKind::Bool(b) => build::val(*b),
        ExprKind::Int(i) => build::val(*i),
        ExprKind::Double(d) => build::val(*d),
        ExprKind::Str(s) => build::val(Value::str(s)),
        ExprKind::Var { agent, var } => {
            let agent = model.agent(*agent);
            build::var(&agent.name, &agent.var(*var).name)
        }
        ExprKind::EnumValue { ty, value } => {
            let def = model.ty(*ty);
            let TypeKind::Enum { values } = &def.kind else {
                return Err(format!("`{}` is not an enum", def.name));
            };
            build::val(Value::enumeration(&def.name, &values[value.index()].name))
        }
        ExprKind::Field { base, field } => {
            let name = match base.ty {
                model::Type::Named(ty) => match &model.ty(ty).kind {
                    TypeKind::Struct { fields } => fields[field.index()].name.clone(),
                    _ => return Err("a field of what is not a struct".into()),
                },
                _ => return Err("a field of what is not a struct".into()),
            };
            build::field(term(model, base)?, &name)
        }
        ExprKind::Unary { op, operand } => Expr::Unary(*op, term(model, operand)?.into()),
        ExprKind::Binary { op, lhs, rhs } => {
            Expr::Binary(*op, term(model, lhs)?.into(), term(model, rhs)?.into())
        }
        ExprKind::Call { function, args } => {
            build::call(&model.functions[function.index()].name, terms(args)?)
        }
        ExprKind::StructLit { ty, fields } => {
            let def = model.ty(*ty);
            let TypeKind::Struct { fields: decls } = &def.kind else {
                return Err(format!("`{}` is not a struct", def.name));
            };
            let values = terms(fields)?;
            let named: Vec<(&str, Expr)> = (decls.iter().map(|d| d.name.as_str()))
                .zip(values)
                .collect();
            build::structure(&def.name, named)
        }
        _ => return Err("not something a goal may hold".into()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use roar_runtime::description::VariableDescription;

    fn pos() -> AgentDescription {
        let var = |name: &str, kind, ty: &str| VariableDescription {
            name: name.into(),
            kind,
            ty: Some(ty.into()),
            initial: None,
        };
        AgentDescription {
            name: "pos".into(),
            variables: vec![
                var("goal", VarKind::Controllable, "point"),
                var("current", VarKind::Readable, "point"),
                var("mode", VarKind::Readable, "terrain"),
                var("legs", VarKind::Private, "int"),
            ],
            tasks: Vec::new(),
            recipes: Vec::new(),
            errors: vec!["Lost".into()],
            functions: vec![roar_runtime::description::FunctionDescription {
                name: "distance".into(),
                params: vec![("a".into(), "point".into()), ("b".into(), "point".into())],
                ret: "dist".into(),
            }],
            types: vec![
                TypeDescription::Newtype {
                    name: "dist".into(),
                    base: "double".into(),
                },
                TypeDescription::Struct {
                    name: "point".into(),
                    fields: ["x", "y", "z"].map(|f| (f.into(), "double".into())).into(),
                },
                TypeDescription::Enum {
                    name: "terrain".into(),
                    variants: vec!["flat".into(), "rough".into()],
                },
            ],
        }
    }

    #[test]
    fn a_struct_literal_goal_becomes_the_runtimes_term() {
        let outcome = check(
            &[pos()],
            "pos::goal == point { x = 40.0, y = 0.0, z = 0.0 }",
        );
        assert!(!outcome.has_errors(), "{:?}", outcome.diagnostics);
        let (model, goal) = outcome.checked.expect("checked");
        let term = term(&model, &goal).expect("a goal");
        let at = [("x", 40.0), ("y", 0.0), ("z", 0.0)].map(|(f, v)| (f, Value::Double(v)));
        let point = build::val(Value::structure("point", &at));
        assert_eq!(term, build::eq(build::var("pos", "goal"), point));
    }

    #[test]
    fn a_typo_gets_the_compilers_did_you_mean_in_the_goal() {
        let mut nav = pos();
        nav.name = "nav".into();
        let outcome = check(&[pos(), nav], "pos::curent.x < nav::current.y");
        let errors: Vec<_> = outcome
            .diagnostics
            .iter()
            .filter(|d| d.is_error())
            .collect();
        assert_eq!(errors.len(), 1, "{errors:?}");
        let text = roarc::diagnostics::render::to_string(&outcome.db, errors[0]);
        assert!(text.contains("pos::current"), "{text}");
        assert!(text.contains(GOAL_FILE), "{text}");
    }

    #[test]
    fn a_private_variable_or_a_wrong_type_is_refused() {
        for goal in [
            "pos::legs == 2",
            "pos::mode == 3.0",
            "pos::mode == terrain::rough && 1",
        ] {
            assert!(check(&[pos()], goal).has_errors(), "{goal}");
        }
        assert!(!check(&[pos()], "pos::mode == terrain::rough").has_errors());
        let near = "distance(pos::goal, pos::current) < 1.0";
        assert!(
            !check(&[pos()], near).has_errors(),
            "a function, a newtype literal"
        );
        assert!(check(&[pos()], "distance(pos::goal, 2.0) < 1.0").has_errors());
    }
}
