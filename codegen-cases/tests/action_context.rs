//! What an action receives (`compiler/tests/codegen/cases/action_context.roar`): a
//! thermometer's long-running `sample` publishes its readings through its typed
//! context, exactly as a `set` in its recipe would (a `wait` on them wakes, the mission
//! reads them), reads its agent's values back, and sees its call cancelled when the
//! recipe that runs it is released (the future is dropped, and what the action handed
//! its context to learns it).

use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use roar_codegen_cases::codegen_action_context as spec;
use roar_runtime::action::CallState;
use roar_runtime::expr::build::{eq, val, var};
use roar_runtime::{System, Value, VarRef};
use spec::{ThermometerActions, ThermometerContext, ThermometerError};

struct NoFunctions;

impl spec::Domain for NoFunctions {}

/// A probe warming by 4 degrees a sample from 18; it tells `ended` how each call ended.
#[derive(Clone, Default)]
struct Probe {
    ended: Arc<Mutex<Vec<CallState>>>,
}

impl ThermometerActions for Probe {
    async fn sample(&self, ctx: ThermometerContext, period: f64) -> Result<bool, ThermometerError> {
        // What a driver would hand the context to: it outlives the action's future.
        let ended = self.ended.clone();
        let watcher = ctx.clone();
        tokio::spawn(async move {
            let how = watcher.ended().await;
            ended
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .push(how);
        });
        loop {
            tokio::time::sleep(Duration::from_secs_f64(period)).await;
            let samples = ctx.samples().map_err(|_| ThermometerError::ProbeBroken)?;
            let celsius = 18.0 + 4.0 * samples as f64;
            let published = ctx
                .set_celsius(celsius)
                .await
                .and(ctx.set_samples(samples + 1).await);
            published.map_err(|_| ThermometerError::ProbeBroken)?;
        }
    }
}

async fn value(system: &System, name: &str) -> Option<Value> {
    system.value(&VarRef::new("thermometer", name)).await
}

#[tokio::test(start_paused = true)]
async fn an_action_publishes_its_readings_through_its_context_and_a_wait_on_them_wakes() {
    let system = spec::agents(spec::Implementations {
        domain: NoFunctions,
        thermometer: Probe::default(),
    })
    .spawn()
    .expect("a valid model");
    // wait_warm ensures sampling (watch runs `sample`) and waits for 30 degrees.
    tokio::time::timeout(
        Duration::from_secs(60),
        system.make(eq(var("thermometer", "warm"), val(true))),
    )
    .await
    .expect("the readings reach the wait")
    .expect("warm");
    let celsius = value(&system, "celsius").await;
    let samples = value(&system, "samples").await;
    assert_eq!(celsius, Some(Value::Double(30.0)), "18 + 4 * 3");
    assert_eq!(
        samples,
        Some(Value::Int(4)),
        "each sample read the count back"
    );
}

#[tokio::test(start_paused = true)]
async fn releasing_the_recipe_cancels_its_long_action_which_publishes_no_more() {
    let probe = Probe::default();
    let system = spec::agents(spec::Implementations {
        domain: NoFunctions,
        thermometer: probe.clone(),
    })
    .spawn()
    .expect("a valid model");
    let sampling = system
        .ensure(eq(var("thermometer", "sampling"), val(true)))
        .await
        .expect("watch runs");
    tokio::time::sleep(Duration::from_secs(2)).await;
    let before = value(&system, "samples").await;
    assert!(
        matches!(before, Some(Value::Int(n)) if n >= 3),
        "sampling every half second: {before:?}"
    );
    assert!(
        probe
            .ended
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .is_empty()
    );
    sampling.release().await;
    tokio::time::sleep(Duration::from_secs(2)).await;
    assert_eq!(
        *probe.ended.lock().unwrap_or_else(PoisonError::into_inner),
        [CallState::Cancelled],
        "the call's watcher learnt it was cancelled"
    );
    let after = value(&system, "samples").await;
    tokio::time::sleep(Duration::from_secs(2)).await;
    assert_eq!(
        value(&system, "samples").await,
        after,
        "no reading after the cancel"
    );
    assert_eq!(
        value(&system, "sampling").await,
        Some(Value::Bool(false)),
        "the end block ran"
    );
}
