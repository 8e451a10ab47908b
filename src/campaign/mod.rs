//! Fault campaigns: seeded missions under random faults, and the invariants every one
//! of them must keep.
//!
//! Why it is shaped so. A scenario schedules one or two faults by hand; a campaign
//! draws more, at random instants and in any order, from one seed ([`draw_faults`],
//! on a ChaCha stream of its own, as the simulator draws its world), so that a failing
//! case is replayed by its seed alone: [`case`] gives the scenario and its faults,
//! [`run_case`] runs it on a fresh paused runtime (as the CLI runs a mission) and
//! checks it ([`invariants`]). The faults are the simulator's (a sensor blinded or
//! degraded for a while, the laser down, no path found), the mission's (an agent
//! stopped), the injecting action layer's (an action error of the spec, a panic, a
//! hang: [`crate::mission::injected`]) and the runtime's message faults (an agent's
//! messages delayed or delivered twice for a while: [`crate::mission::messages`]).
//! Nothing here is a test: the campaign test (`tests/fault_campaign.rs`) runs many
//! cases and the figures in BENCHMARKS.md come from its summary ([`Tally`]).

mod invariants;

use std::time::{Duration, Instant};

use rand::RngExt;
use serde::Serialize;

use crate::mission::{
    MessageFaultCounts, MissionOptions, MissionOutcome, SCENARIO_NAMES, Scenario, run_mission,
};
use crate::sim::faults::BLINDING_GLARE;
use crate::sim::random::{self, Stream, uniform};
use crate::sim::{Fault, FaultKind};

pub use invariants::{
    Violation, WORLD_ERRORS, equality_ensures_held, invariants, record_invariants, world_failures,
};

/// The spec errors of every agent with actions (`errors = {...}` in `specs/`): what an
/// injected action error may be. `tests/fault_campaign.rs` checks each against the
/// generated error enums.
pub const SPEC_ERRORS: [(&str, &[&str]); 11] = [
    ("2DMap", &["No_data"]),
    ("2DPath", &["Blocked"]),
    ("3DMap", &["No_data", "Incoherent"]),
    ("3DPath", &["Path_not_found", "No_map"]),
    ("control", &["Blocked"]),
    ("laser2D", &["Down"]),
    ("nav", &["No_map"]),
    ("pos", &["Lost"]),
    ("stereo", &["Overexposed", "Underexposed", "Bench_stuck"]),
    ("targetPos", &["Target_lost"]),
    ("travmap", &["No_data"]),
];

/// At most this many faults are drawn for one mission, on top of the scenario's.
pub const MAX_DRAWN_FAULTS: usize = 4;

/// At most this many message faults are drawn for one mission, on top of the others.
pub const MAX_DRAWN_MESSAGE_FAULTS: usize = 2;

/// The longest a message fault delays an agent's messages, simulated seconds: a
/// latency spike of several ticks, short against the recipes' own bounds, and
/// shorter than the mission waits for its last releases to land.
const MAX_MESSAGE_DELAY: f64 = 1.0;
const _: () = assert!(MAX_MESSAGE_DELAY < crate::mission::RELEASES_LAND);

/// Faults start no later than this, simulated seconds: most missions without faults
/// end within a minute, and a fault after the end hits nothing.
const LATEST_START: f64 = 45.0;

/// A glare the bench compensates by lowering its exposure (a degraded sensor).
const DEGRADING_GLARE: f64 = 3.0;

/// How long the mission may run past its time limit, simulated seconds, before the
/// campaign calls it hung: the operator's own timeout fires at the limit and releases.
pub const END_MARGIN: f64 = 5.0;

/// The kinds of fault a campaign draws, for the tally.
pub const FAULT_KINDS: [&str; 10] = [
    "action error",
    "action panic",
    "action hang",
    "stereo degraded",
    "stereo blinded",
    "laser down",
    "path not found",
    "agent killed",
    "messages delayed",
    "messages duplicated",
];

/// The tally's name of a fault's kind.
pub fn kind_name(kind: &FaultKind) -> &'static str {
    match kind {
        FaultKind::ActionError { .. } => FAULT_KINDS[0],
        FaultKind::ActionPanic { .. } => FAULT_KINDS[1],
        FaultKind::ActionHang { .. } => FAULT_KINDS[2],
        FaultKind::StereoOverExposed { glare } if *glare < BLINDING_GLARE => FAULT_KINDS[3],
        FaultKind::StereoOverExposed { .. } => FAULT_KINDS[4],
        FaultKind::LaserDown => FAULT_KINDS[5],
        FaultKind::PathNotFound => FAULT_KINDS[6],
        FaultKind::AgentKilled { .. } => FAULT_KINDS[7],
        FaultKind::MessagesDelayed { .. } => FAULT_KINDS[8],
        FaultKind::MessagesDuplicated { .. } => FAULT_KINDS[9],
    }
}

/// The scenario of case `seed` (every scenario in turn) with its drawn faults added.
pub fn case(seed: u64) -> Scenario {
    let name = SCENARIO_NAMES[(seed % SCENARIO_NAMES.len() as u64) as usize];
    let mut scenario = crate::mission::scenario(name).unwrap_or_else(|| {
        // SCENARIO_NAMES lists exactly the scenarios `scenario` knows.
        unreachable!("scenario {name} is listed")
    });
    let drawn = draw_faults(&scenario, seed);
    let messages = draw_message_faults(&scenario, seed);
    scenario.faults.extend(drawn);
    scenario.faults.extend(messages);
    scenario
}

/// 0 to [`MAX_DRAWN_MESSAGE_FAULTS`] message faults for `scenario`, drawn from `seed`
/// on their own stream: each delays, or duplicates, the messages one agent receives
/// for a while.
pub fn draw_message_faults(scenario: &Scenario, seed: u64) -> Vec<Fault> {
    let mut rng = random::stream(seed, Stream::MessageFaults);
    let count = rng.random_range(0..=MAX_DRAWN_MESSAGE_FAULTS);
    let latest = LATEST_START.min(scenario.time_limit);
    (0..count)
        .map(|_| {
            // From the start: messages flow most while the agents plan and commit.
            let at = uniform(&mut rng, 0.0, latest);
            let duration = Some(uniform(&mut rng, 2.0, 20.0));
            let agent = SPEC_ERRORS[rng.random_range(0..SPEC_ERRORS.len())]
                .0
                .to_string();
            let kind = if rng.random_bool(0.5) {
                let delay = uniform(&mut rng, 0.05, MAX_MESSAGE_DELAY);
                FaultKind::MessagesDelayed { agent, delay }
            } else {
                FaultKind::MessagesDuplicated { agent }
            };
            Fault { at, duration, kind }
        })
        .collect()
}

/// 1 to [`MAX_DRAWN_FAULTS`] faults for `scenario`, drawn from `seed`.
pub fn draw_faults(scenario: &Scenario, seed: u64) -> Vec<Fault> {
    let mut rng = random::stream(seed, Stream::Faults);
    let count = rng.random_range(1..=MAX_DRAWN_FAULTS);
    let latest = LATEST_START.min(scenario.time_limit);
    (0..count)
        .map(|_| {
            let at = uniform(&mut rng, 1.0, latest);
            let for_a_while = |rng: &mut random::SimRng, lo, hi| Some(uniform(rng, lo, hi));
            let (agent, errors) = SPEC_ERRORS[rng.random_range(0..SPEC_ERRORS.len())];
            let agent = agent.to_string();
            let (duration, kind) = match rng.random_range(0..8u32) {
                0 => {
                    let error = errors[rng.random_range(0..errors.len())].to_string();
                    (None, FaultKind::ActionError { agent, error })
                }
                1 => (None, FaultKind::ActionPanic { agent }),
                2 => (None, FaultKind::ActionHang { agent }),
                3 => (
                    for_a_while(&mut rng, 2.0, 10.0),
                    FaultKind::StereoOverExposed {
                        glare: DEGRADING_GLARE,
                    },
                ),
                4 => (
                    for_a_while(&mut rng, 2.0, 15.0),
                    FaultKind::StereoOverExposed {
                        glare: BLINDING_GLARE,
                    },
                ),
                5 => (for_a_while(&mut rng, 2.0, 15.0), FaultKind::LaserDown),
                6 => (for_a_while(&mut rng, 0.5, 3.0), FaultKind::PathNotFound),
                _ => (None, FaultKind::AgentKilled { agent }),
            };
            Fault { at, duration, kind }
        })
        .collect()
}

/// How a mission ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum Ending {
    /// The goal reached (and the target tracked when asked).
    Succeeded,
    /// A failure tree from the runtime.
    Failed,
    /// The operator's time limit (it released everything then).
    TimeLimit,
    /// Still running [`END_MARGIN`] after the limit: an invariant violation.
    Hung,
}

/// One case run and checked.
#[derive(Debug)]
pub struct CaseReport {
    pub seed: u64,
    pub scenario: Scenario,
    pub ending: Ending,
    /// `None` when the mission hung.
    pub outcome: Option<MissionOutcome>,
    pub violations: Vec<Violation>,
    /// Wall-clock time of the run (and its replay), on whatever machine runs it.
    pub wall: Duration,
    /// The longest time a failed recipe's task waited for the next recipe, simulated s.
    pub slowest_recovery: Option<f64>,
}

impl CaseReport {
    /// How to replay this case alone.
    pub fn replay_command(&self) -> String {
        replay_command(self.seed)
    }
}

/// The command that replays case `seed` alone.
pub fn replay_command(seed: u64) -> String {
    format!(
        "ROAR_FAULT_SEED={seed} cargo test --release --test fault_campaign \
         replay_one_seed -- --ignored --nocapture"
    )
}

/// What one run on a fresh runtime gives: the outcome (None: hung) and the tasks still
/// alive on that runtime once the mission's system was dropped.
struct Run {
    outcome: Option<MissionOutcome>,
    tasks_left: usize,
}

/// Runs `scenario` with `seed` on a fresh current-thread runtime with a paused clock.
fn run_once(scenario: &Scenario, seed: u64) -> std::io::Result<Run> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .start_paused(true)
        .build()?;
    Ok(runtime.block_on(async {
        let limit = Duration::from_secs_f64(scenario.time_limit + END_MARGIN);
        let options = MissionOptions::default();
        let outcome = tokio::time::timeout(limit, run_mission(scenario, seed, &options))
            .await
            .ok();
        Run {
            outcome,
            tasks_left: tasks_left_after_drop().await,
        }
    }))
}

/// The tasks alive on this runtime once it has run what is ready: the mission's system
/// and robot are dropped by then, so none should be (an aborted task ends when next
/// polled, hence the turns).
async fn tasks_left_after_drop() -> usize {
    let alive = || {
        tokio::runtime::Handle::current()
            .metrics()
            .num_alive_tasks()
    };
    for _ in 0..1000 {
        if alive() == 0 {
            break;
        }
        tokio::task::yield_now().await;
    }
    alive()
}

/// Runs case `seed` and checks its invariants; with `replay`, runs it a second time
/// and checks that the record is the same.
pub fn run_case(seed: u64, replay: bool) -> std::io::Result<CaseReport> {
    let scenario = case(seed);
    let began = Instant::now();
    let first = run_once(&scenario, seed)?;
    let again = if replay {
        Some(run_once(&scenario, seed)?)
    } else {
        None
    };
    let wall = began.elapsed();
    let mut violations = Vec::new();
    if first.tasks_left > 0 {
        violations.push(Violation::TasksOutliveTheMission(first.tasks_left));
    }
    let Some(outcome) = first.outcome else {
        violations.push(Violation::Hung);
        return Ok(CaseReport {
            seed,
            scenario,
            ending: Ending::Hung,
            outcome: None,
            violations,
            wall,
            slowest_recovery: None,
        });
    };
    violations.extend(invariants(
        &scenario,
        &outcome,
        again.as_ref().map(|r| r.outcome.as_ref()),
    ));
    let ending = if outcome.succeeded() {
        Ending::Succeeded
    } else if outcome
        .failure
        .as_deref()
        .is_some_and(|f| f.starts_with("time limit"))
    {
        Ending::TimeLimit
    } else {
        Ending::Failed
    };
    let slowest_recovery = invariants::slowest_recovery(&outcome.records);
    Ok(CaseReport {
        seed,
        scenario,
        ending,
        outcome: Some(outcome),
        violations,
        wall,
        slowest_recovery,
    })
}

/// The figures of a campaign.
#[derive(Debug, Default, Serialize)]
pub struct Tally {
    pub missions: usize,
    /// Missions per scenario.
    pub per_scenario: std::collections::BTreeMap<String, usize>,
    /// Faults scheduled, by [`kind_name`] (the scenario's own under their kind too).
    pub scheduled: std::collections::BTreeMap<&'static str, usize>,
    /// Action faults that hit a call, by kind.
    pub action_hits: std::collections::BTreeMap<&'static str, usize>,
    /// Messages the message faults delayed, and asked to duplicate.
    pub messages: MessageFaultCounts,
    pub endings: std::collections::BTreeMap<String, usize>,
    /// Missions that ran to their time limit after an injected hang hit a call: the
    /// hung call was cut (by its agent's stall limit, or a `within`), but the recovery
    /// that followed did not end in time.
    pub time_limit_after_hang: usize,
    pub violations: usize,
    /// Holding ensures checked against their variable (`agent::var == value`).
    pub ensures_checked: usize,
    /// Root causes of failures that are the world's own ([`WORLD_ERRORS`]), not a fault.
    pub world_failures: usize,
    /// The seeds with a violation.
    pub failing_seeds: Vec<u64>,
    /// The slowest recovery (simulated s) and its seed.
    pub slowest_recovery: Option<(f64, u64)>,
    /// The longest mission in simulated time, and its seed.
    pub longest_mission: Option<(f64, u64)>,
}

impl Tally {
    pub fn add(&mut self, report: &CaseReport) {
        self.missions += 1;
        *self
            .per_scenario
            .entry(report.scenario.name.to_string())
            .or_default() += 1;
        for f in &report.scenario.faults {
            *self.scheduled.entry(kind_name(&f.kind)).or_default() += 1;
        }
        if let Some(outcome) = &report.outcome {
            self.ensures_checked += equality_ensures_held(&outcome.records);
            self.world_failures += world_failures(&outcome.records);
            self.messages += outcome.message_faults;
            for hit in &outcome.action_faults {
                *self.action_hits.entry(kind_name(&hit.kind)).or_default() += 1;
            }
            if self
                .longest_mission
                .is_none_or(|(t, _)| outcome.sim_time > t)
            {
                self.longest_mission = Some((outcome.sim_time, report.seed));
            }
        }
        *self
            .endings
            .entry(format!("{:?}", report.ending))
            .or_default() += 1;
        let hung = report.outcome.as_ref().is_some_and(|o| {
            o.action_faults
                .iter()
                .any(|h| matches!(h.kind, FaultKind::ActionHang { .. }))
        });
        if report.ending == Ending::TimeLimit && hung {
            self.time_limit_after_hang += 1;
        }
        if !report.violations.is_empty() {
            self.violations += report.violations.len();
            self.failing_seeds.push(report.seed);
        }
        if let Some(r) = report.slowest_recovery
            && self.slowest_recovery.is_none_or(|(t, _)| r > t)
        {
            self.slowest_recovery = Some((r, report.seed));
        }
    }
}
