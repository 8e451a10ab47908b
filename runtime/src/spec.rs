//! What generated code needs beside the model: the conversions between a spec's typed
//! values and the runtime's dynamic [`Value`]s, variable reads, how an evaluation error
//! is unwrapped in a body or an initial value, and the two halves of a remote action
//! call.
//!
//! Why here and not in each generated file: one trait [`SpecValue`] serves every spec
//! set, so the types of two spec sets in one crate convert alike, a fix reaches every
//! user at once, and generated files hold only what their specs say. It holds no
//! operator: generated code calls [`crate::ops`] for those, as the interpreter does.
//! A user rarely calls it by hand; [`SpecValue`] is what turns a generated type into a
//! [`Value`] (`point.to_value()`) and back.

use crate::constraint::ConstraintId;
use crate::context::{AgentError, RecipeContext};
use crate::expr::{Scope, VarRef};
use crate::failure::{Failure, FailureKind};
use crate::remote::{ActionCall, ActionFailure, ActionForwarder, unexpressible};
use crate::value::{EvalError, Value};

/// A spec type that the runtime carries as a dynamic [`Value`]: the builtin types here,
/// and every type a spec declares (its generated Rust type implements it).
pub trait SpecValue: Sized {
    fn to_value(&self) -> Value;
    fn from_value(value: &Value) -> Result<Self, EvalError>;
}

impl SpecValue for bool {
    fn to_value(&self) -> Value {
        Value::Bool(*self)
    }
    fn from_value(value: &Value) -> Result<Self, EvalError> {
        value.as_bool()
    }
}

impl SpecValue for i64 {
    fn to_value(&self) -> Value {
        Value::Int(*self)
    }
    fn from_value(value: &Value) -> Result<Self, EvalError> {
        match value {
            Value::Int(i) => Ok(*i),
            other => Err(mismatch("int", other)),
        }
    }
}

impl SpecValue for f64 {
    fn to_value(&self) -> Value {
        Value::Double(*self)
    }
    /// An int is accepted where a double is expected, as in the language.
    fn from_value(value: &Value) -> Result<Self, EvalError> {
        value.as_f64()
    }
}

impl SpecValue for String {
    fn to_value(&self) -> Value {
        Value::str(self)
    }
    fn from_value(value: &Value) -> Result<Self, EvalError> {
        match value {
            Value::Str(s) => Ok(s.to_string()),
            other => Err(mismatch("string", other)),
        }
    }
}

/// An `identifier` travels as its number.
impl SpecValue for ConstraintId {
    fn to_value(&self) -> Value {
        Value::Int(i64::try_from(self.0).unwrap_or(i64::MAX))
    }
    fn from_value(value: &Value) -> Result<Self, EvalError> {
        match value {
            Value::Int(i) => Ok(ConstraintId(u64::try_from(*i).unwrap_or(0))),
            other => Err(mismatch("identifier", other)),
        }
    }
}

/// The error of a value that is not of the spec type `expected`.
pub fn mismatch(expected: &str, found: &Value) -> EvalError {
    EvalError::TypeMismatch(format!("expected {expected}, found {found}"))
}

/// Fails unless `value` is a struct of the spec type `ty`.
pub fn check_struct(value: &Value, ty: &str) -> Result<(), EvalError> {
    match value {
        Value::Struct { ty: found, .. } if &**found == ty => Ok(()),
        other => Err(mismatch(ty, other)),
    }
}

/// A variable read by a compiled evaluator: unknown is an error, as for the interpreter.
pub fn read<T: SpecValue>(scope: &dyn Scope, var: &VarRef) -> Result<T, EvalError> {
    let value = scope
        .value(var)
        .ok_or_else(|| EvalError::NotKnown(var.to_string()))?;
    T::from_value(value)
}

/// A variable read by a recipe body: the last value its agent knows.
pub fn get<T: SpecValue>(ctx: &RecipeContext, agent: &str, var: &str) -> Result<T, Failure> {
    let var = VarRef::new(agent, var);
    let value = ctx
        .read(&var)
        .ok_or_else(|| EvalError::NotKnown(var.to_string()));
    lift(ctx, value.and_then(|v| T::from_value(&v)))
}

/// A parameter of the task a recipe body carries out (LANGUAGE.md §7.6), bound when
/// the step started. None (a recipe run for another task, or called inline from one)
/// or one of another type fails the recipe.
pub fn param<T: SpecValue>(ctx: &RecipeContext, name: &str) -> Result<T, Failure> {
    let value = ctx.param(name).ok_or_else(|| {
        EvalError::NotKnown(format!("the parameter `{name}` of task `{}`", ctx.task()))
    });
    lift(ctx, value.and_then(T::from_value))
}

/// An evaluation error in a body fails the recipe, as `RecipeContext::eval` does.
pub fn lift<T>(ctx: &RecipeContext, r: Result<T, EvalError>) -> Result<T, Failure> {
    r.map_err(|e| {
        ctx.failure(FailureKind::Unsatisfiable {
            reasons: vec![e.to_string()],
        })
    })
}

/// A constant initial value fails only where an operator has no value (an int
/// overflow, a division by zero, a double that is not finite); the variable then starts
/// at its type's default.
pub fn constant<T>(value: impl FnOnce() -> Result<T, EvalError>, default: T) -> T {
    value().unwrap_or(default)
}

/// An argument of a pure function called by the runtime's interpreter.
pub fn arg<T: SpecValue>(value: &Value) -> Result<T, String> {
    T::from_value(value).map_err(|e| e.to_string())
}

/// The error of a call with the wrong number of arguments.
pub fn arity(function: &str, expected: usize, found: usize) -> String {
    format!("`{function}` takes {expected} argument(s), {found} given")
}

/// A variable an action reads through its context: unknown is an error.
pub fn current<T: SpecValue>(
    ctx: &crate::action::ActionContext,
    var: &str,
) -> Result<T, EvalError> {
    let value = ctx
        .get(var)
        .ok_or_else(|| EvalError::NotKnown(format!("{}::{var}", ctx.agent())))?;
    T::from_value(&value)
}

/// Runs an action where the functional layer lives and reads the answer as the
/// action's result; what it sets there is set here through `ctx`. What the spec's
/// errors cannot express ends the action ([`unexpressible`]).
pub async fn forward<F, T, E>(
    forwarder: F,
    ctx: crate::action::ActionContext,
    call: ActionCall,
    error: fn(&str) -> Option<E>,
) -> Result<T, E>
where
    F: ActionForwarder,
    T: SpecValue,
{
    let name = format!("{}.{}", call.agent, call.action);
    let agent = call.agent.clone();
    let failure = match forwarder.call(call, ctx).await {
        Ok(value) => match T::from_value(&value) {
            Ok(result) => return Ok(result),
            Err(e) => ActionFailure::BadCall(format!("the answer {value}: {e}")),
        },
        Err(ActionFailure::Spec(spec)) => match error(&spec) {
            Some(e) => return Err(e),
            None => ActionFailure::BadCall(format!("`{spec}` is not an error of `{agent}`")),
        },
        Err(other) => other,
    };
    unexpressible(&name, &failure)
}

/// A remote call has as many arguments as its action has parameters.
pub fn remote_arity(call: &ActionCall, expected: usize) -> Result<(), ActionFailure> {
    if call.args.len() == expected {
        Ok(())
    } else {
        let what = arity(
            &format!("{}.{}", call.agent, call.action),
            expected,
            call.args.len(),
        );
        Err(ActionFailure::BadCall(what))
    }
}

/// Argument `index` of a remote call, as its parameter's type.
pub fn remote_arg<T: SpecValue>(call: &ActionCall, index: usize) -> Result<T, ActionFailure> {
    let bad = |what: String| {
        ActionFailure::BadCall(format!(
            "argument {} of `{}.{}`: {what}",
            index + 1,
            call.agent,
            call.action
        ))
    };
    let value = call
        .args
        .get(index)
        .ok_or_else(|| bad("missing".to_string()))?;
    T::from_value(value).map_err(|e| bad(e.to_string()))
}

/// The answer to a remote call: the result as a value, or the spec error by its name.
pub fn remote_answer<T: SpecValue, E: AgentError>(
    result: Result<T, E>,
) -> Result<Value, ActionFailure> {
    result
        .map(|value| value.to_value())
        .map_err(|e| ActionFailure::Spec(e.name().to_string()))
}

/// A remote call to no action of this spec set (`agents`: those that have actions).
pub fn no_such_action(call: &ActionCall, agents: &[&str]) -> ActionFailure {
    let what = if agents.contains(&call.agent.as_str()) {
        format!("agent `{}` has no action `{}`", call.agent, call.action)
    } else {
        format!("no agent `{}` with actions in this spec set", call.agent)
    };
    ActionFailure::BadCall(what)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_values_round_trip_and_a_wrong_kind_is_a_mismatch() {
        assert_eq!(bool::from_value(&true.to_value()), Ok(true));
        assert_eq!(i64::from_value(&(-3i64).to_value()), Ok(-3));
        assert_eq!(
            f64::from_value(&Value::Int(2)),
            Ok(2.0),
            "an int is a double"
        );
        assert_eq!(
            String::from_value(&"a".to_string().to_value()),
            Ok("a".into())
        );
        assert_eq!(
            ConstraintId::from_value(&ConstraintId(7).to_value()),
            Ok(ConstraintId(7))
        );
        let err = i64::from_value(&Value::Double(1.5)).expect_err("not an int");
        assert!(err.to_string().contains("expected int"), "{err}");
        assert!(check_struct(&Value::Int(1), "point").is_err());
    }

    #[test]
    fn a_remote_call_of_the_wrong_shape_is_a_bad_call() {
        let call = ActionCall::new("arm", "reach", vec![Value::Bool(true)]);
        assert!(remote_arity(&call, 1).is_ok());
        let Err(ActionFailure::BadCall(what)) = remote_arity(&call, 2) else {
            panic!("a wrong arity is refused")
        };
        assert_eq!(what, "`arm.reach` takes 2 argument(s), 1 given");
        let Err(ActionFailure::BadCall(what)) = remote_arg::<f64>(&call, 0) else {
            panic!("a wrong type is refused")
        };
        assert!(what.starts_with("argument 1 of `arm.reach`"), "{what}");
        let ActionFailure::BadCall(what) = no_such_action(&call, &["nav"]) else {
            panic!("a bad call")
        };
        assert_eq!(what, "no agent `arm` with actions in this spec set");
    }
}
