//! Every recorded decision is also a `tracing` event (docs/DESIGN.md, §7).
//!
//! Alone in its test binary: `tracing` caches per call site whether anyone listens,
//! and a test without a subscriber running in parallel would make that cache lie.

mod support;

use roar_runtime::expr::build::*;
use roar_runtime::{Domain, System};
use support::*;

/// A `tracing` writer that keeps what it is given.
#[derive(Clone, Default)]
struct Captured(std::sync::Arc<std::sync::Mutex<Vec<u8>>>);

impl std::io::Write for Captured {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        self.0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .extend_from_slice(bytes);
        Ok(bytes.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[tokio::test(start_paused = true)]
async fn every_recorded_decision_is_also_a_tracing_event() {
    let out = Captured::default();
    let writer = out.clone();
    let subscriber = tracing_subscriber::fmt()
        .with_writer(move || writer.clone())
        .with_ansi(false)
        .without_time()
        .finish();
    let _guard = tracing::subscriber::set_default(subscriber);
    let system = System::new(Domain::new());
    system.spawn(locomotion()).expect("valid model");
    system
        .make(eq(var("loco", "goal"), val(2)))
        .await
        .expect("assignable");
    system
        .make(eq(var("loco", "goal"), var("loco", "pos")))
        .await
        .expect("reachable");
    assert_no_leak(&system).await;
    let text = String::from_utf8_lossy(
        &out.0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner),
    )
    .to_string();
    let events: Vec<&str> = text.lines().filter(|l| l.contains(" roar: ")).collect();
    assert_eq!(events.len() as u64, system.recorder().len(), "{text}");
    // The goal is formatted for the subscriber although the log keeps the term.
    assert!(
        events
            .iter()
            .any(|l| l.contains("ConstraintSent") && l.contains("goal: \"loco::goal == 2\"")),
        "{text}"
    );
    for kind in [
        "ConstraintSent",
        "Planned",
        "RecipeChosen",
        "RecipeEnded",
        "VariableSet",
        "Succeeded",
    ] {
        assert!(
            events.iter().any(|l| l.contains(kind)),
            "no {kind} event in:\n{text}"
        );
    }
}
