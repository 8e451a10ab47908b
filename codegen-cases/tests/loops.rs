//! `while` and `retry` (LANGUAGE.md §7.4) from the user's side, on the paused clock: a
//! loop runs while its condition holds on the values of each iteration, a retried
//! block stops at its first success or after `n` attempts with the last failure, and a
//! bounded loop is cancelled at its virtual deadline.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use roar_runtime::expr::build::{eq, val, var};
use roar_runtime::{FailureKind, System, Value, VarRef};
use tokio::time::Instant;

use roar_codegen_cases::codegen_loops as spec;

struct NoDomain;
impl spec::Domain for NoDomain {}

/// A tank that loses what is drained, a gripper that holds from its `holds_on`-th
/// grasp (never when 0), a sensor that takes 0.15 s a sample.
#[derive(Clone, Default)]
struct Rig {
    level: Arc<Mutex<f64>>,
    holds_on: usize,
    grasps: Arc<AtomicUsize>,
    samples_ended: Arc<Mutex<Vec<f64>>>,
    start: Option<Instant>,
}

impl spec::PickerActions for Rig {
    async fn drain(&self, litres: f64) -> Result<f64, spec::PickerError> {
        let mut level = self.level.lock().expect("not poisoned");
        *level = (*level - litres).max(0.0);
        Ok(*level)
    }

    async fn grasp(&self) -> Result<bool, spec::PickerError> {
        let n = self.grasps.fetch_add(1, Ordering::SeqCst) + 1;
        Ok(self.holds_on != 0 && n >= self.holds_on)
    }

    async fn sample(&self) -> Result<f64, spec::PickerError> {
        tokio::time::sleep(Duration::from_millis(150)).await;
        let start = self.start.expect("the test starts the clock");
        let at = (Instant::now() - start).as_secs_f64();
        self.samples_ended.lock().expect("not poisoned").push(at);
        Ok(at)
    }
}

fn spawn(rig: &Rig) -> System {
    spec::agents(spec::Implementations {
        domain: NoDomain,
        picker: rig.clone(),
    })
    .spawn()
    .expect("a valid model")
}

async fn int(system: &System, name: &str) -> Option<Value> {
    system.value(&VarRef::new("picker", name)).await
}

#[tokio::test(start_paused = true)]
async fn a_while_loop_runs_while_its_condition_holds_on_each_iterations_values() {
    let rig = Rig {
        level: Arc::new(Mutex::new(3.0)),
        ..Rig::default()
    };
    let system = spawn(&rig);
    system
        .make(eq(var("picker", "drained"), val(true)))
        .await
        .expect("the tank drains");
    // 3.0 > 0.5, 2.0 > 0.5, 1.0 > 0.5, then 0.0: three iterations.
    assert_eq!(int(&system, "drains").await, Some(Value::Int(3)));
    assert_eq!(
        system.value(&VarRef::new("picker", "level")).await,
        Some(Value::Double(0.0))
    );
}

#[tokio::test(start_paused = true)]
async fn a_retried_block_stops_at_its_first_success() {
    let rig = Rig {
        holds_on: 3,
        ..Rig::default()
    };
    let system = spawn(&rig);
    system
        .make(eq(var("picker", "picked"), val(true)))
        .await
        .expect("the third grasp holds");
    assert_eq!(rig.grasps.load(Ordering::SeqCst), 3);
    assert_eq!(int(&system, "grasps").await, Some(Value::Int(3)));
}

#[tokio::test(start_paused = true)]
async fn a_retried_block_stops_after_n_attempts_with_the_last_failure() {
    let rig = Rig::default();
    let system = spawn(&rig);
    let failure = system
        .make(eq(var("picker", "picked"), val(true)))
        .await
        .expect_err("no grasp ever holds");
    // `max_tries` is 3: three attempts, not one more, and the recipe fails with the
    // last attempt's `fail(Slipped)`.
    assert_eq!(rig.grasps.load(Ordering::SeqCst), 3);
    assert_eq!(int(&system, "grasps").await, Some(Value::Int(3)));
    assert!(
        failure.nodes().iter().any(|n| n.kind
            == FailureKind::ActionError {
                error: "picker::Slipped".into()
            }
            && n.recipe.as_deref() == Some("grab")),
        "{failure}"
    );
}

#[tokio::test(start_paused = true)]
async fn a_bounded_loop_is_cancelled_at_its_deadline_and_the_timeout_recovered() {
    let rig = Rig {
        start: Some(Instant::now()),
        ..Rig::default()
    };
    let system = spawn(&rig);
    system
        .make(eq(var("picker", "sampled"), val(true)))
        .await
        .expect("enough samples after the timeout");
    // Samples end every 0.15 s: six within the second, the seventh cancelled at 1.0.
    let ended = rig.samples_ended.lock().expect("not poisoned").clone();
    let expected = [0.15, 0.3, 0.45, 0.6, 0.75, 0.9];
    assert_eq!(ended.len(), expected.len(), "{ended:?}");
    for (got, want) in ended.iter().zip(expected) {
        assert!((got - want).abs() < 1e-9, "{ended:?}");
    }
    assert_eq!(int(&system, "samples").await, Some(Value::Int(6)));
    let start = rig.start.expect("started");
    assert_eq!(
        Instant::now() - start,
        Duration::from_secs(1),
        "the recovery ends at the deadline"
    );
}
