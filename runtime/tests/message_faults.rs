//! Messages delayed or delivered twice (`roar_runtime::faults`), as a network may: the
//! paper's Figure 4 (a temporary failure, repaired while what depends on it waits)
//! still ends as it should, with nothing left behind, and a delay is a real delay.

mod support;

use std::time::Duration;

use roar_runtime::System;
use roar_runtime::faults::{MessageFault, MessageFaults};
use support::*;

const STEP: Duration = Duration::from_millis(10);

/// Every message delayed by `delay`, each `every`-th one that can be delivered twice.
struct Every {
    delay: Duration,
    every: usize,
    seen: usize,
}

impl MessageFaults for Every {
    fn next(&mut self, _agent: &str, _kind: &'static str) -> MessageFault {
        self.seen += 1;
        MessageFault {
            delay: self.delay,
            duplicate: self.every > 0 && self.seen.is_multiple_of(self.every),
        }
    }
}

fn faults(delay: Duration, every: usize) -> Every {
    Every {
        delay,
        every,
        seen: 0,
    }
}

#[tokio::test(start_paused = true)]
async fn figure_4_ends_the_same_with_every_message_delayed_and_some_delivered_twice() {
    let system = System::new(roar_runtime::Domain::new());
    for a in figure4_agents(STEP) {
        system
            .spawn_with_message_faults(a, faults(Duration::from_millis(3), 2))
            .expect("valid model");
    }
    let (mission, glitch) = tokio::join!(system.make(is_true("nav", "done")), async {
        tokio::time::sleep(Duration::from_millis(35)).await;
        system.make(is_true("map", "glitch")).await
    });
    mission.expect("nav gets done");
    glitch.expect("glitch is controllable");
    assert_no_leak(&system).await;
}

#[tokio::test(start_paused = true)]
async fn a_delayed_agent_answers_that_much_later() {
    let quick = System::new(roar_runtime::Domain::new());
    let slow = System::new(roar_runtime::Domain::new());
    for a in figure4_agents(STEP) {
        quick.spawn(a).expect("valid model");
    }
    for a in figure4_agents(STEP) {
        slow.spawn_with_message_faults(a, faults(Duration::from_millis(100), 0))
            .expect("valid model");
    }
    let took = |system: System| async move {
        let start = tokio::time::Instant::now();
        system.make(is_true("nav", "done")).await.expect("done");
        start.elapsed()
    };
    let (fast, delayed) = (took(quick).await, took(slow).await);
    assert!(
        delayed >= fast + Duration::from_millis(100),
        "{fast:?} then {delayed:?}"
    );
}

/// A delay is a latency, not a rate: twenty reads sent at once to an agent whose
/// messages are each held 100 ms are all answered about 100 ms later, not one every
/// 100 ms (two seconds for the last).
#[tokio::test(start_paused = true)]
async fn messages_arriving_together_are_each_delayed_once_not_one_after_the_other() {
    let system = std::sync::Arc::new(System::new(roar_runtime::Domain::new()));
    let lamp = roar_runtime::AgentModel::new("lamp").controllable("on", false);
    system
        .spawn_with_message_faults(lamp, faults(Duration::from_millis(100), 0))
        .expect("valid model");
    let on = roar_runtime::VarRef::new("lamp", "on");
    let start = tokio::time::Instant::now();
    let mut reads = tokio::task::JoinSet::new();
    for _ in 0..20 {
        let (system, on) = (system.clone(), on.clone());
        reads.spawn(async move { system.value(&on).await });
    }
    let values = reads.join_all().await;
    assert_eq!(values.len(), 20);
    assert!(
        values
            .iter()
            .all(|v| *v == Some(roar_runtime::Value::Bool(false)))
    );
    let took = start.elapsed();
    assert!(
        (Duration::from_millis(100)..Duration::from_millis(150)).contains(&took),
        "{took:?}"
    );
}
