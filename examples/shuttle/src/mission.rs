//! One retrieval order, flown on the runtime's paused clock: the scenarios the example
//! runs and its tests assert.

use std::time::Duration;

use roar_runtime::{Failure, Record};

use crate::Shuttle;
use crate::spec::job;
use crate::world::{Faults, Slot, Warehouse};

/// The order: the tote of slot `A4` (4 m down the aisle, on the shelf at 1.2 m) to the
/// dock at the head of the aisle.
pub const SLOT: Slot = Slot {
    position: 4.0,
    height: 1.2,
};
pub const DOCK: f64 = 0.0;
pub const TOTE: &str = "A4";
/// The order's time limit, in simulated seconds.
pub const TIME_LIMIT: Duration = Duration::from_secs(120);

/// What may happen on the way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scenario {
    /// Nothing goes wrong.
    Nominal,
    /// A carton lies in the aisle 2 m from the dock: the carriage stops in front of
    /// it, and the rail recovers at walking pace (`failure == rail::Obstacle`).
    Obstacle,
    /// The mast jams at 0.6 m: nothing can lift the tote, and the order fails with a
    /// failure tree down to `lift::Jammed`.
    JammedMast,
    /// The carriage's controller hangs 1 m down the aisle: the drive falls silent, the
    /// rail's stall limit cancels it with `roar::timeout`, and the rail restarts it at
    /// walking pace (`failure == roar::timeout`).
    HungController,
}

impl Scenario {
    pub const ALL: [Scenario; 4] = [
        Scenario::Nominal,
        Scenario::Obstacle,
        Scenario::JammedMast,
        Scenario::HungController,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Scenario::Nominal => "nominal",
            Scenario::Obstacle => "obstacle",
            Scenario::JammedMast => "jammed-mast",
            Scenario::HungController => "hung-controller",
        }
    }

    fn faults(self) -> Faults {
        match self {
            Scenario::Nominal => Faults::default(),
            Scenario::Obstacle => Faults {
                obstacle_at: Some(2.0),
                ..Faults::default()
            },
            Scenario::JammedMast => Faults {
                mast_jams_above: Some(0.6),
                ..Faults::default()
            },
            Scenario::HungController => Faults {
                controller_hangs_at: Some(1.0),
                ..Faults::default()
            },
        }
    }
}

/// How an order ended.
#[derive(Debug)]
pub struct Outcome {
    /// `Err` holds the failure tree the job's constraint failed with.
    pub result: Result<(), OrderFailure>,
    /// The totes at the dock.
    pub delivered: Vec<String>,
    /// Simulated seconds from the order to its end.
    pub elapsed: f64,
    /// What the agents decided, in order (the runtime's timeline).
    pub timeline: String,
    /// The same decisions as the runtime's records (for a trace, a report, a monitor).
    pub records: Vec<Record>,
}

/// Why an order did not complete.
#[derive(Debug)]
pub enum OrderFailure {
    Failed(Failure),
    TimedOut,
}

/// Runs the order under `scenario`. Must be called on a paused tokio clock (a
/// `#[tokio::test(start_paused = true)]`, or [`run_blocking`]).
pub async fn run(scenario: Scenario) -> Outcome {
    let shuttle = Shuttle::new(Warehouse::new(
        [(TOTE.to_string(), SLOT)],
        DOCK,
        scenario.faults(),
    ));
    let system = shuttle
        .agents()
        .spawn()
        .expect("the generated models are valid");
    let began = tokio::time::Instant::now();
    let order = async {
        system.make(job::slot().eq(SLOT.position)).await?;
        system.make(job::shelf().eq(SLOT.height)).await?;
        system.make(job::dock().eq(DOCK)).await?;
        system.make(job::delivered().eq(true)).await
    };
    let result = match tokio::time::timeout(TIME_LIMIT, order).await {
        Ok(Ok(())) => Ok(()),
        Ok(Err(failure)) => Err(OrderFailure::Failed(failure)),
        Err(_) => Err(OrderFailure::TimedOut),
    };
    let elapsed = began.elapsed().as_secs_f64();
    let delivered = shuttle.world().delivered.clone();
    Outcome {
        result,
        delivered,
        elapsed,
        timeline: system.recorder().timeline(),
        records: system.recorder().records(),
    }
}

/// [`run`] on a runtime of its own with a paused clock.
pub fn run_blocking(scenario: Scenario) -> Outcome {
    tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .start_paused(true)
        .build()
        .expect("a current-thread runtime")
        .block_on(run(scenario))
}
