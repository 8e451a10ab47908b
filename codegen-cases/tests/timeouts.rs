//! `within` and `failure == roar::timeout` (LANGUAGE.md §7.1, §7.2) from the user's
//! side, on the paused clock: each bound expires at its virtual instant, what the
//! bounded statement asked for is withdrawn, what held in time lives on, and the
//! recovery recipe is chosen after the timeout.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use roar_runtime::expr::build::{eq, val, var};
use roar_runtime::{FailureKind, Value, VarRef};
use tokio::time::Instant;

use roar_codegen_cases::codegen_timeouts as spec;

struct NoDomain;
impl spec::Domain for NoDomain {}

/// One call of an action: its argument, when it started and when it ended (returned
/// or was cancelled), in seconds since the mission started.
#[derive(Clone, Debug, PartialEq)]
struct Call {
    force: f64,
    started: f64,
    ended: f64,
    cancelled: bool,
}

/// A squeeze takes `force` seconds (the firm grasp is slow); the belt never spins up
/// (it is jammed). Every call is logged, a cancelled one when its future is dropped.
#[derive(Clone)]
struct Rig {
    start: Instant,
    calls: Arc<Mutex<Vec<Call>>>,
}

/// Logs its call when dropped: on return, or on cancellation if never disarmed.
struct Logged {
    rig: Rig,
    force: f64,
    started: f64,
    done: bool,
}

impl Drop for Logged {
    fn drop(&mut self) {
        let ended = self.rig.now();
        self.rig.calls.lock().expect("not poisoned").push(Call {
            force: self.force,
            started: self.started,
            ended,
            cancelled: !self.done,
        });
    }
}

impl Rig {
    fn new() -> Rig {
        Rig {
            start: Instant::now(),
            calls: Arc::default(),
        }
    }

    fn now(&self) -> f64 {
        (Instant::now() - self.start).as_secs_f64()
    }

    fn calls(&self) -> Vec<Call> {
        self.calls.lock().expect("not poisoned").clone()
    }
}

impl spec::GripperActions for Rig {
    async fn squeeze(&self, force: f64) -> Result<bool, spec::GripperError> {
        let mut log = Logged {
            rig: self.clone(),
            force,
            started: self.now(),
            done: false,
        };
        tokio::time::sleep(Duration::from_secs_f64(force)).await;
        log.done = true;
        Ok(true)
    }
}

impl spec::BeltActions for Rig {
    async fn spin(&self) -> Result<bool, spec::BeltError> {
        std::future::pending().await
    }
}

async fn value(system: &roar_runtime::System, agent: &str, var: &str) -> Option<Value> {
    system.value(&VarRef::new(agent, var)).await
}

#[tokio::test(start_paused = true)]
async fn an_action_past_its_bound_is_cancelled_and_the_timeout_recovery_runs() {
    let rig = Rig::new();
    let system = spec::agents(spec::Implementations {
        domain: NoDomain,
        belt: rig.clone(),
        gripper: rig.clone(),
    })
    .spawn()
    .expect("valid models");
    system
        .make(eq(var("gripper", "holding"), val(true)))
        .await
        .expect("the gentle grasp after the firm one timed out");
    // `squeeze(5.0) within 1.0` would take 4 s more: cancelled at 1.0; `gentle`
    // (`failure == roar::timeout`) starts then, and its squeeze takes 1 s within 4.
    assert_eq!(
        rig.calls(),
        [
            Call {
                force: 5.0,
                started: 0.0,
                ended: 1.0,
                cancelled: true
            },
            Call {
                force: 1.0,
                started: 1.0,
                ended: 2.0,
                cancelled: false
            },
        ]
    );
    assert_eq!(rig.now(), 2.0, "the mission ends with the gentle squeeze");
    assert_eq!(
        value(&system, "gripper", "firm_tries").await,
        Some(Value::Int(1))
    );
    assert_eq!(
        value(&system, "gripper", "gentle_tries").await,
        Some(Value::Int(1))
    );
}

#[tokio::test(start_paused = true)]
async fn a_bounded_make_is_withdrawn_an_ensure_held_in_time_lives_on_and_a_recipe_call_times_out() {
    let rig = Rig::new();
    let system = Arc::new(
        spec::agents(spec::Implementations {
            domain: NoDomain,
            belt: rig.clone(),
            gripper: rig.clone(),
        })
        .spawn()
        .expect("valid models"),
    );
    let mission = tokio::spawn({
        let system = system.clone();
        async move { system.make(eq(var("gripper", "fed"), val(true))).await }
    });
    // At 1.0: the make of `belt::running` gave up at 0.5 and was withdrawn, so the belt
    // stopped its recipe (its `end` ran); the ensure held at once and lives on.
    tokio::time::sleep(Duration::from_secs(1)).await;
    let live: Vec<String> = system
        .live_constraints()
        .await
        .into_iter()
        .filter(|c| c.from == "gripper")
        .map(|c| c.goal)
        .collect();
    assert_eq!(live, ["belt::powered == true"]);
    assert_eq!(
        value(&system, "belt", "stopped_spinning").await,
        Some(Value::Bool(true))
    );
    assert_eq!(
        value(&system, "gripper", "fed").await,
        Some(Value::Bool(false))
    );
    // `cool_down() within patience` waits for a belt that never runs: 2 s after 0.5.
    let failure = mission
        .await
        .expect("the mission task ends")
        .expect_err("the feeder times out");
    assert_eq!(
        rig.now(),
        2.5,
        "the recipe call's bound expired at 0.5 + 2.0"
    );
    assert!(
        failure
            .nodes()
            .iter()
            .any(|n| n.kind == FailureKind::Timeout && n.recipe.as_deref() == Some("start_belt")),
        "{failure}"
    );
    assert_eq!(
        value(&system, "gripper", "cooled").await,
        Some(Value::Bool(true)),
        "the called recipe's `end` block ran"
    );
    assert!(
        system.live_constraints().await.is_empty(),
        "nothing outlives the failed mission"
    );
}
