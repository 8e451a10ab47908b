//! `if (c) { … } else { … }` (LANGUAGE.md §7.3) from the user's side: the branch taken
//! depends on the values the recipe reads when it reaches the `if`, a `fail` in a
//! branch fails the recipe, and the `end` block branches too.

use std::sync::{Arc, Mutex};

use roar_runtime::expr::build::{eq, val, var};
use roar_runtime::{FailureKind, Value, VarRef};

use roar_codegen_cases::codegen_conditionals as spec;

struct NoDomain;
impl spec::Domain for NoDomain {}

/// Heats by `watts / 125` degrees from the temperature the test gives, or not at all
/// when broken; remembers the powers asked for.
#[derive(Clone)]
struct Radiator {
    from: f64,
    broken: bool,
    asked: Arc<Mutex<Vec<f64>>>,
}

impl spec::HeaterActions for Radiator {
    async fn heat(&self, watts: f64) -> Result<f64, spec::HeaterError> {
        self.asked.lock().expect("not poisoned").push(watts);
        Ok(if self.broken {
            self.from
        } else {
            self.from + watts / 125.0
        })
    }
}

/// Warms a room at `temperature`; the outcome, the powers asked for and the values of
/// `chosen`, `boosts`, `logged`.
async fn warm(
    temperature: f64,
    broken: bool,
) -> (Result<(), roar_runtime::Failure>, Vec<f64>, [Value; 3]) {
    let radiator = Radiator {
        from: temperature,
        broken,
        asked: Arc::default(),
    };
    let mut agents = spec::agents(spec::Implementations {
        domain: NoDomain,
        heater: radiator.clone(),
    });
    let decl = agents.models[0]
        .variables
        .iter_mut()
        .find(|v| &*v.name == "temperature")
        .expect("declared");
    decl.initial = Value::Double(temperature);
    let system = agents.spawn().expect("a valid model");
    let outcome = system.make(eq(var("heater", "warm"), val(true))).await;
    let mut values = Vec::new();
    for name in ["chosen", "boosts", "logged"] {
        let v = system.value(&VarRef::new("heater", name)).await;
        values.push(v.expect("a variable"));
    }
    let asked = radiator.asked.lock().expect("not poisoned").clone();
    (outcome, asked, values.try_into().expect("three values"))
}

fn chosen(mode: &str) -> Value {
    Value::enumeration("mode", mode)
}

#[tokio::test(start_paused = true)]
async fn each_branch_is_taken_on_the_values_read_at_the_if() {
    // 12 < 20 - 5: boost (+16), and the `end` block logs it.
    let (outcome, asked, values) = warm(12.0, false).await;
    outcome.expect("warm after a boost");
    assert_eq!(asked, [2000.0]);
    assert_eq!(values, [chosen("boost"), Value::Int(1), Value::Bool(true)]);
    // 17: the `else if` (eco, +4); no boost, nothing logged.
    let (outcome, asked, values) = warm(17.0, false).await;
    outcome.expect("warm after eco");
    assert_eq!(asked, [500.0]);
    assert_eq!(values, [chosen("eco"), Value::Int(0), Value::Bool(false)]);
    // 25: warm already, the `else`: no heating at all.
    let (outcome, asked, values) = warm(25.0, false).await;
    outcome.expect("warm without heating");
    assert!(asked.is_empty());
    assert_eq!(values, [chosen("off"), Value::Int(0), Value::Bool(false)]);
}

#[tokio::test(start_paused = true)]
async fn a_fail_in_a_branch_fails_the_recipe_with_its_error() {
    // Heated and no warmer: the second `if` fails with `Stuck`; the end block still
    // runs (and logs the boost).
    let (outcome, asked, values) = warm(12.0, true).await;
    let failure = outcome.expect_err("a stuck heater");
    assert!(
        failure.nodes().iter().any(|n| n.kind
            == FailureKind::ActionError {
                error: "heater::Stuck".into()
            }),
        "{failure}"
    );
    assert_eq!(asked, [2000.0]);
    assert_eq!(values, [chosen("boost"), Value::Int(1), Value::Bool(true)]);
}
