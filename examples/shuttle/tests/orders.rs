//! The shuttle's orders end to end, from the user's side: the generated agents over the
//! simulated warehouse, on the paused clock.

use roar_runtime::{Failure, FailureKind};
use warehouse_shuttle::mission::{self, OrderFailure, Scenario, TOTE};

/// Every action error in a failure tree, as `agent::Error`.
fn action_errors(failure: &Failure, out: &mut Vec<String>) {
    if let FailureKind::ActionError { error } = &failure.kind {
        out.push(error.clone());
    }
    for cause in &failure.causes {
        action_errors(cause, out);
    }
}

/// The order completed with the tote at the dock.
fn assert_delivered(outcome: &mission::Outcome) {
    assert!(
        outcome.result.is_ok(),
        "{:?}\n{}",
        outcome.result,
        outcome.timeline
    );
    assert_eq!(outcome.delivered, [TOTE]);
}

#[tokio::test(start_paused = true)]
async fn the_nominal_order_brings_the_tote_to_the_dock_after_a_negotiation_for_the_mast() {
    let outcome = mission::run(Scenario::Nominal).await;
    assert_delivered(&outcome);
    // The fork needed the mast the driving rail kept stowed: the rail gave it up by
    // switching to holding still with the mast up, and the pick went on.
    assert!(
        outcome.timeline.contains("hold_unstowed"),
        "the rail switched recipes:\n{}",
        outcome.timeline
    );
    // 4 m out and back at 1 m/s, the mast up and down at 0.5 m/s, two fork strokes of
    // 2 s: about 17 s of work.
    assert!(
        (12.0..40.0).contains(&outcome.elapsed),
        "{} s\n{}",
        outcome.elapsed,
        outcome.timeline
    );
}

#[tokio::test(start_paused = true)]
async fn an_obstacle_in_the_aisle_is_passed_at_walking_pace_and_the_order_completes() {
    let outcome = mission::run(Scenario::Obstacle).await;
    assert_delivered(&outcome);
    assert!(
        outcome.timeline.contains("rail::Obstacle"),
        "the obstacle is in the record:\n{}",
        outcome.timeline
    );
    assert!(
        outcome.timeline.contains("creep_past_obstacle"),
        "the recovery recipe ran:\n{}",
        outcome.timeline
    );
}

#[tokio::test(start_paused = true)]
async fn a_jammed_mast_fails_the_order_with_a_tree_down_to_the_jam() {
    let outcome = mission::run(Scenario::JammedMast).await;
    let Err(OrderFailure::Failed(tree)) = &outcome.result else {
        panic!(
            "the order fails: {:?}\n{}",
            outcome.result, outcome.timeline
        )
    };
    let mut errors = Vec::new();
    action_errors(tree, &mut errors);
    assert!(
        errors.iter().any(|e| e == "lift::Jammed"),
        "the tree reaches the jam: {tree}"
    );
    assert!(outcome.delivered.is_empty());
}

#[tokio::test(start_paused = true)]
async fn a_drive_whose_controller_hangs_is_cancelled_at_the_stall_limit_and_restarted() {
    let outcome = mission::run(Scenario::HungController).await;
    assert_delivered(&outcome);
    // The hung drive failed with a timeout (nothing else failed it), and the rail's
    // recovery for a timeout drove on.
    assert!(
        outcome.timeline.contains("timeout"),
        "the timeout is in the record:\n{}",
        outcome.timeline
    );
    assert!(
        outcome.timeline.contains("restart_drive"),
        "the recovery recipe ran:\n{}",
        outcome.timeline
    );
    // The hang costs the stall limit (5 s) and the rest of the way out at walking
    // pace, not the order's time limit.
    let nominal = mission::run(Scenario::Nominal).await;
    let lost = outcome.elapsed - nominal.elapsed;
    assert!(
        (5.0..30.0).contains(&lost),
        "{lost} s lost\n{}",
        outcome.timeline
    );
}
