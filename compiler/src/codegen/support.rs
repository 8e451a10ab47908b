//! The `support` module every generated file carries: conversions between the spec's
//! types and the runtime's dynamic [`Value`]s, variable reads, and how an evaluation
//! error is unwrapped in a body or an initial value.
//!
//! It is emitted into each generated file rather than shipped by the runtime so that a
//! generated module depends only on the runtime's public API. It holds no operator:
//! generated code calls the runtime's `rt::ops` for those, as the interpreter does.
//!
//! [`Value`]: https://docs.rs/roar-runtime (the runtime's `value::Value`)

use proc_macro2::TokenStream;
use quote::quote;

/// The tokens of `pub mod support { ... }`.
pub fn module() -> TokenStream {
    quote! {
        /// Glue between the typed spec and the runtime's dynamic values; used by the code
        /// above, rarely needed by hand.
        #[allow(dead_code)]
        pub mod support {
            use ::roar_runtime as rt;
            use rt::value::{EvalError, Value};

            /// A spec type that the runtime carries as a dynamic [`Value`].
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
            impl SpecValue for rt::ConstraintId {
                fn to_value(&self) -> Value {
                    Value::Int(i64::try_from(self.0).unwrap_or(i64::MAX))
                }
                fn from_value(value: &Value) -> Result<Self, EvalError> {
                    match value {
                        Value::Int(i) => Ok(rt::ConstraintId(u64::try_from(*i).unwrap_or(0))),
                        other => Err(mismatch("identifier", other)),
                    }
                }
            }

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

            /// A variable read by a compiled evaluator: unknown is an error, as for the
            /// interpreter.
            pub fn read<T: SpecValue>(
                scope: &dyn rt::expr::Scope,
                var: &rt::VarRef,
            ) -> Result<T, EvalError> {
                let value = scope.value(var).ok_or_else(|| EvalError::NotKnown(var.to_string()))?;
                T::from_value(value)
            }

            /// A variable read by a recipe body: the last value its agent knows.
            pub fn get<T: SpecValue>(
                ctx: &rt::RecipeContext,
                agent: &str,
                var: &str,
            ) -> Result<T, rt::Failure> {
                let var = rt::VarRef::new(agent, var);
                let value = ctx
                    .read(&var)
                    .ok_or_else(|| EvalError::NotKnown(var.to_string()));
                lift(ctx, value.and_then(|v| T::from_value(&v)))
            }

            /// An evaluation error in a body fails the recipe, as the runtime's
            /// `RecipeContext::eval` does.
            pub fn lift<T>(ctx: &rt::RecipeContext, r: Result<T, EvalError>) -> Result<T, rt::Failure> {
                r.map_err(|e| ctx.failure(rt::FailureKind::Unsatisfiable { reasons: vec![e.to_string()] }))
            }

            /// A constant initial value fails only where an operator has no value (an
            /// int overflow, a division by zero, a double that is not finite); the
            /// variable then starts at its type's default.
            pub fn constant<T>(value: impl FnOnce() -> Result<T, EvalError>, default: T) -> T {
                value().unwrap_or(default)
            }

            /// An argument of a pure function called by the runtime's interpreter.
            pub fn arg<T: SpecValue>(value: &Value) -> Result<T, String> {
                T::from_value(value).map_err(|e| e.to_string())
            }

            pub fn arity(function: &str, expected: usize, found: usize) -> String {
                format!("`{function}` takes {expected} argument(s), {found} given")
            }

            /// A variable an action reads through its context: unknown is an error.
            pub fn current<T: SpecValue>(ctx: &rt::ActionContext, var: &str) -> Result<T, EvalError> {
                let value = ctx
                    .get(var)
                    .ok_or_else(|| EvalError::NotKnown(format!("{}::{var}", ctx.agent())))?;
                T::from_value(&value)
            }

            /// Runs an action where the functional layer lives and reads the answer as
            /// the action's result; what it sets there is set here through `ctx`. What
            /// the spec's errors cannot express ends the action
            /// (`rt::remote::unexpressible`).
            pub async fn forward<F, T, E>(
                forwarder: F,
                ctx: rt::ActionContext,
                call: rt::remote::ActionCall,
                error: fn(&str) -> Option<E>,
            ) -> Result<T, E>
            where
                F: rt::remote::ActionForwarder,
                T: SpecValue,
            {
                use rt::remote::ActionFailure;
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
                rt::remote::unexpressible(&name, &failure)
            }

            /// A remote call has as many arguments as its action has parameters.
            pub fn remote_arity(
                call: &rt::remote::ActionCall,
                expected: usize,
            ) -> Result<(), rt::remote::ActionFailure> {
                if call.args.len() == expected {
                    Ok(())
                } else {
                    let what = arity(&format!("{}.{}", call.agent, call.action), expected, call.args.len());
                    Err(rt::remote::ActionFailure::BadCall(what))
                }
            }

            /// Argument `index` of a remote call, as its parameter's type.
            pub fn remote_arg<T: SpecValue>(
                call: &rt::remote::ActionCall,
                index: usize,
            ) -> Result<T, rt::remote::ActionFailure> {
                let bad = |what: String| {
                    rt::remote::ActionFailure::BadCall(format!(
                        "argument {} of `{}.{}`: {what}",
                        index + 1,
                        call.agent,
                        call.action
                    ))
                };
                let value = call.args.get(index).ok_or_else(|| bad("missing".to_string()))?;
                T::from_value(value).map_err(|e| bad(e.to_string()))
            }

            /// The answer to a remote call: the result as a value, or the spec error by
            /// its name.
            pub fn remote_answer<T: SpecValue, E: rt::AgentError>(
                result: Result<T, E>,
            ) -> Result<Value, rt::remote::ActionFailure> {
                result
                    .map(|value| value.to_value())
                    .map_err(|e| rt::remote::ActionFailure::Spec(e.name().to_string()))
            }

            /// A remote call to no action of this spec set.
            pub fn no_such_action(
                call: &rt::remote::ActionCall,
                agents: &[&str],
            ) -> rt::remote::ActionFailure {
                let what = if agents.contains(&call.agent.as_str()) {
                    format!("agent `{}` has no action `{}`", call.agent, call.action)
                } else {
                    format!("no agent `{}` with actions in this spec set", call.agent)
                };
                rt::remote::ActionFailure::BadCall(what)
            }
        }
    }
}
