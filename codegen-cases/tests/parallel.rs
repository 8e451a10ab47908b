//! `parallel { … }` (LANGUAGE.md §7.5) from the user's side, on the paused clock: the
//! branches start at once and the block ends with the last of them; the first failure
//! cancels the others at its instant, fails the block with it, and the recovery recipe
//! sees it in the error context.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use roar_runtime::expr::build::{eq, val, var};
use roar_runtime::{System, Value, VarRef};
use tokio::time::Instant;

use roar_codegen_cases::codegen_parallel as spec;

struct NoDomain;
impl spec::Domain for NoDomain {}

/// What an action did: its name, its start and end, and whether it was cancelled.
#[derive(Clone, Debug, PartialEq)]
struct Span {
    action: &'static str,
    started: f64,
    ended: f64,
    cancelled: bool,
}

/// Actions that sleep for the seconds they are given (the lamp warms up in
/// `warm_up`), the probe breaking at its end when `probe_breaks`.
#[derive(Clone)]
struct Rig {
    start: Instant,
    warm_up: f64,
    probe_breaks: bool,
    log: Arc<Mutex<Vec<Span>>>,
}

/// Logs its action when dropped: on return, or on cancellation if never finished.
struct Logged {
    rig: Rig,
    span: Span,
}

impl Drop for Logged {
    fn drop(&mut self) {
        self.span.ended = self.rig.now();
        self.rig
            .log
            .lock()
            .expect("not poisoned")
            .push(self.span.clone());
    }
}

impl Rig {
    fn new(warm_up: f64, probe_breaks: bool) -> Rig {
        Rig {
            start: Instant::now(),
            warm_up,
            probe_breaks,
            log: Arc::default(),
        }
    }

    fn now(&self) -> f64 {
        (Instant::now() - self.start).as_secs_f64()
    }

    async fn work(&self, action: &'static str, seconds: f64) {
        let mut logged = Logged {
            rig: self.clone(),
            span: Span {
                action,
                started: self.now(),
                ended: 0.0,
                cancelled: true,
            },
        };
        tokio::time::sleep(Duration::from_secs_f64(seconds)).await;
        logged.span.cancelled = false;
    }

    fn log(&self) -> Vec<Span> {
        let mut log = self.log.lock().expect("not poisoned").clone();
        log.sort_by(|a, b| {
            (a.started, a.action)
                .partial_cmp(&(b.started, b.action))
                .expect("numbers")
        });
        log
    }
}

impl spec::InspectorActions for Rig {
    async fn scan(&self, seconds: f64) -> Result<bool, spec::InspectorError> {
        self.work("scan", seconds).await;
        Ok(true)
    }

    async fn probe(&self, seconds: f64) -> Result<bool, spec::InspectorError> {
        self.work("probe", seconds).await;
        if self.probe_breaks {
            Err(spec::InspectorError::ProbeBroken)
        } else {
            Ok(true)
        }
    }

    async fn light(&self, seconds: f64) -> Result<bool, spec::InspectorError> {
        self.work("light", seconds).await;
        Ok(true)
    }
}

impl spec::LampActions for Rig {
    async fn warm_up(&self) -> Result<bool, spec::LampError> {
        self.work("warm_up", self.warm_up).await;
        Ok(true)
    }
}

fn span(action: &'static str, started: f64, ended: f64, cancelled: bool) -> Span {
    Span {
        action,
        started,
        ended,
        cancelled,
    }
}

fn spawn(rig: &Rig) -> System {
    spec::agents(spec::Implementations {
        domain: NoDomain,
        inspector: rig.clone(),
        lamp: rig.clone(),
    })
    .spawn()
    .expect("valid models")
}

#[tokio::test(start_paused = true)]
async fn branches_start_at_once_and_the_block_ends_with_the_last() {
    let rig = Rig::new(0.5, false);
    let system = spawn(&rig);
    system
        .make(eq(var("inspector", "inspected"), val(true)))
        .await
        .expect("every branch succeeds");
    assert_eq!(
        rig.log(),
        [
            span("light", 0.0, 2.0, false),
            span("probe", 0.0, 1.0, false),
            span("scan", 0.0, 3.0, false),
            span("warm_up", 0.0, 0.5, false),
        ]
    );
    assert_eq!(rig.now(), 3.0, "the block ends with its longest branch");
    assert_eq!(
        system.value(&VarRef::new("lamp", "on")).await,
        Some(Value::Bool(true))
    );
}

#[tokio::test(start_paused = true)]
async fn the_first_failure_cancels_the_other_branches_and_is_recovered_from() {
    let rig = Rig::new(10.0, true);
    let system = spawn(&rig);
    system
        .make(eq(var("inspector", "inspected"), val(true)))
        .await
        .expect("one_by_one after the probe broke");
    // The probe fails at 1.0: the scan, the light and the lamp's warm-up (its make
    // withdrawn with the recipe) stop there; `one_by_one` scans from 1.0 to 2.0.
    assert_eq!(
        rig.log(),
        [
            span("light", 0.0, 1.0, true),
            span("probe", 0.0, 1.0, false),
            span("scan", 0.0, 1.0, true),
            span("warm_up", 0.0, 1.0, true),
            span("scan", 1.0, 2.0, false),
        ]
    );
    assert_eq!(
        system.value(&VarRef::new("lamp", "switched_off")).await,
        Some(Value::Bool(true)),
        "the lamp's recipe was cancelled and its `end` ran"
    );
    assert!(
        system
            .live_constraints()
            .await
            .iter()
            .all(|c| c.to != "lamp"),
        "nothing asked of the lamp is left"
    );
}
