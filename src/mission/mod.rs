//! Missions: the scenarios of the paper run end to end on the generated agents, the
//! runtime and the simulated functional layer, on tokio's clock.
//!
//! Shape. [`run_mission`] is the operator and the world together. The world task steps
//! the simulator every [`TICK`] of tokio's clock and samples the rover; the operator
//! asks `pos` for a leg to the goal, `distance(goal, pos::current) < goalThreshold`
//! with the goal's point (pos's parametrised task `leg`), and asks
//! `targetPos` to track the target when the scenario says so. A navigation leg ends
//! when the mode changes (see `specs/pos.roar`): the operator then asks again, up to
//! [`MAX_LEGS`] times. Everything else the outcome says (recoveries, negotiations,
//! faults, the failure tree) is read back from the runtime's recorder and the
//! simulator, so the report and the tests see what really happened.
//!
//! The clock. `run_mission` must run on a paused tokio clock (a current-thread runtime
//! with `start_paused`, as [`run_mission_blocking`] builds, or `#[tokio::test(start_paused
//! = true)]`): the runtime then jumps from one timer to the next, and a mission takes
//! the time of its computations, not of its simulated minutes.
//!
//! Several processes. Zenoh needs a multi-thread runtime, where the clock cannot be
//! paused: a distributed mission ([`operate`] on a system whose agents are partly
//! elsewhere) runs on the real clock, sped up by [`MissionOptions::time_scale`]. Only
//! the world task and the operator's own delays are scaled: the world steps every
//! `TICK / time_scale` and every action works per tick, so the agents see simulated
//! time; the recorder's stamps are scaled back to simulated time at the end.
//! A mission watched live (the CLI's `--monitor`) runs on the real clock the same way,
//! every agent in one process.

pub mod active;
pub mod injected;
pub mod messages;
pub mod scenario;

use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use roar_runtime::record::{Event, Record};
use roar_runtime::{
    ConstraintId, ConstraintKind, Failure, FailureKind, Goal, LiveConstraint, MissionConstraint,
    System, Update,
};
use serde::Serialize;
use tokio::sync::watch;

use crate::agents::spec::{Point, functions, pos, target_pos};
use crate::agents::{Rover, TICK, with_functional_layer};
use crate::sim::{
    Fault, FaultKind, FaultSchedule, FaultTransition, Pose, SimEvent, Simulator, World, Zone,
};

pub use active::{ActiveRecipes, RecipesElsewhere};
pub use injected::{ActionFaultHit, INJECTED_PANIC, InjectedActions};
pub use messages::{MessageFaultCounts, ScheduledMessageFaults};
pub use scenario::{SCENARIO_NAMES, Scenario, scenario, scenarios};

/// How many times the operator asks again after a change of navigation mode.
pub const MAX_LEGS: usize = 12;
/// How many times the operator asks for the target, the first request included.
pub const MAX_TRACKING_REQUESTS: usize = 6;
/// How long the operator waits before asking for the target again, simulated seconds.
const TRACKING_RETRY: f64 = 5.0;
/// The world is sampled every this many ticks (0.5 s).
const SAMPLE_EVERY: u64 = 5;
/// Progress is reported every this many ticks (1 s).
const PROGRESS_EVERY: u64 = 10;

/// What the CLI's live line shows.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Progress {
    pub time: f64,
    pub distance_to_goal: f64,
    pub mode: String,
    pub strategy: String,
}

pub type ProgressFn = Arc<dyn Fn(&Progress) + Send + Sync>;

/// How to run a mission.
#[derive(Clone, Default)]
pub struct MissionOptions {
    /// Overrides the scenario's time limit, simulated seconds.
    pub time_limit: Option<f64>,
    /// Called every simulated second.
    pub progress: Option<ProgressFn>,
    /// Simulated seconds per second of tokio's clock (`None`: 1, the paused clock's
    /// natural rate; a distributed mission on the real clock uses more).
    pub time_scale: Option<f64>,
    /// When the system's recorder started (the origin of its stamps), if before the
    /// mission: the stamps are then moved to the mission's start, as on a paused
    /// clock where the mission starts with the system.
    pub recorder_started: Option<tokio::time::Instant>,
    /// The recipes of the agents of other processes, for the active strategy (see
    /// [`active`]).
    pub recipes_elsewhere: Option<RecipesElsewhere>,
    /// How long, on tokio's clock, the releases of the mission's end may take to land
    /// before what is still alive counts as leaked (`None`: [`RELEASES_LAND`]
    /// simulated seconds). Over a network, what a silent peer held is released only
    /// when its lease expires: a distributed robot waits that long.
    pub releases_land: Option<Duration>,
}

impl MissionOptions {
    /// Simulated seconds per second of tokio's clock.
    pub fn scale(&self) -> f64 {
        self.time_scale.unwrap_or(1.0)
    }

    /// `simulated` seconds as a duration of tokio's clock.
    fn clock(&self, simulated: f64) -> Duration {
        // Capped so that adding it to an instant cannot overflow.
        const FAR: Duration = Duration::from_secs(365 * 24 * 3600);
        Duration::try_from_secs_f64((simulated / self.scale()).max(0.0)).map_or(FAR, |d| d.min(FAR))
    }
}

/// One sample of the rover's path.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PathSample {
    pub time: f64,
    pub pose: Pose,
    /// `flat` (2D navigation) or `rough` (3D), as `Nav` selected it.
    pub mode: String,
    /// pos's recipe and the map it runs on, e.g. `3DPath_reach_goal via 3DMap<-stereo`.
    pub strategy: String,
}

/// A fault starting or ending.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FaultEvent {
    pub time: f64,
    pub pose: Pose,
    pub transition: FaultTransition,
}

/// A recipe that failed and the one chosen in its place for the same task.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Recovery {
    pub time: f64,
    pub agent: String,
    pub task: String,
    pub failed: String,
    pub chosen: String,
    /// The error the failed recipe ended with (its first root cause).
    pub cause: String,
}

/// An agent asked, in a negotiation, to do without the constraint that blocks another.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Negotiation {
    pub time: f64,
    /// The agent whose constraint was blocked.
    pub blocked_agent: String,
    pub asked: String,
    /// The recipe it switched to, or `None` when it could not.
    pub switched_to: Option<String>,
}

/// Everything a mission did.
#[derive(Clone, Debug, Serialize)]
pub struct MissionOutcome {
    pub scenario: String,
    pub seed: u64,
    pub reached: bool,
    /// Simulated time at the end, s.
    pub sim_time: f64,
    /// Distance driven, m.
    pub distance: f64,
    /// True distance to the goal at the end, m.
    pub distance_to_goal: f64,
    pub collisions: usize,
    /// How many times the operator asked for the goal.
    pub legs: usize,
    /// The world the mission ran in (for the report's terrain).
    #[serde(skip)]
    pub world: World,
    pub samples: Vec<PathSample>,
    pub faults: Vec<FaultEvent>,
    pub recoveries: Vec<Recovery>,
    pub negotiations: Vec<Negotiation>,
    /// Whether the target was tracked until the end, when the scenario asked for it.
    pub target_tracked: Option<bool>,
    /// On failure, the failure tree as the runtime prints it.
    pub failure: Option<String>,
    /// The action faults of the schedule that hit a call (see [`injected`]).
    pub action_faults: Vec<ActionFaultHit>,
    /// The messages the schedule's message faults delayed or duplicated (see
    /// [`messages`]).
    pub message_faults: MessageFaultCounts,
    /// Constraints still alive once the mission released everything (should be none).
    pub leaked: Vec<LiveConstraint>,
    /// The runtime's recorder.
    pub records: Vec<Record>,
}

impl MissionOutcome {
    /// The recorder's events as JSON lines (what `--trace` writes).
    pub fn trace_json_lines(&self) -> String {
        trace_json_lines(&self.records)
    }

    /// Whether the mission did what was asked: the goal, and the target when asked.
    pub fn succeeded(&self) -> bool {
        self.reached && self.target_tracked != Some(false) && self.leaked.is_empty()
    }

    /// The strategies pos used, in order, without repetitions.
    pub fn strategies(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for s in &self.samples {
            if !s.strategy.is_empty() && out.last() != Some(&s.strategy) {
                out.push(s.strategy.clone());
            }
        }
        out
    }
}

/// `records` as JSON lines (what `--trace` writes).
pub fn trace_json_lines(records: &[Record]) -> String {
    let mut out = String::new();
    for r in records {
        // A record is plain data: serialising it cannot fail.
        if let Ok(line) = serde_json::to_string(r) {
            out.push_str(&line);
            out.push('\n');
        }
    }
    out
}

/// Stamps `records` in simulated time: `late` after their origin is the mission's
/// start, and `scale` simulated seconds pass per second of the clock.
pub fn to_simulated_time(records: &mut [Record], late: Duration, scale: f64) {
    let late = u64::try_from(late.as_micros()).unwrap_or(u64::MAX);
    for r in records {
        r.at_us = (r.at_us.saturating_sub(late) as f64 * scale) as u64;
    }
}

/// Runs `scenario` with `seed` on a current-thread runtime with a paused clock.
pub fn run_mission_blocking(
    scenario: &Scenario,
    seed: u64,
    options: &MissionOptions,
) -> std::io::Result<MissionOutcome> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .start_paused(true)
        .build()?;
    Ok(runtime.block_on(run_mission(scenario, seed, options)))
}

/// What the world task and the operator share.
#[derive(Default)]
struct Log {
    samples: Vec<PathSample>,
    faults: Vec<FaultEvent>,
}

/// The simulated robot of `scenario` with `seed`: its world, faults and sensors.
pub fn new_rover(scenario: &Scenario, seed: u64) -> Result<Rover, String> {
    let world = scenario.preset.build(seed);
    let schedule = FaultSchedule::new(scenario.faults.clone())
        .map_err(|e| format!("invalid fault schedule: {e}"))?;
    Ok(Rover::new(Simulator::new(world, schedule, seed)))
}

/// Runs one mission (on a paused clock: see the module docs).
pub async fn run_mission(
    scenario: &Scenario,
    seed: u64,
    options: &MissionOptions,
) -> MissionOutcome {
    let rover = match new_rover(scenario, seed) {
        Ok(rover) => rover,
        Err(e) => return not_started(scenario, seed, e),
    };
    // Only a schedule with action faults goes through the injecting layer: the
    // others keep the direct calls (and the traces) they always had.
    let injected = scenario
        .faults
        .iter()
        .any(|f| f.kind.action_agent().is_some())
        .then(|| InjectedActions::new(&rover, &scenario.faults));
    let agents = match &injected {
        Some(injected) => injected.agents(&rover),
        None => with_functional_layer(&rover),
    };
    let message_faults = Arc::new(Mutex::new(MessageFaultCounts::default()));
    let system = match spawn_with_message_faults(agents, &scenario.faults, &rover, &message_faults)
    {
        Ok(system) => system,
        Err(e) => {
            let e = format!("the generated agents do not run: {e}");
            return not_started(scenario, seed, e);
        }
    };
    let mut outcome = operate(scenario, seed, options, &rover, &system).await;
    if let Some(injected) = injected {
        outcome.action_faults = injected.hits();
    }
    outcome.message_faults = *message_faults
        .lock()
        .unwrap_or_else(PoisonError::into_inner);
    outcome
}

/// Spawns `agents` on a new system, each agent a message fault of `faults` names
/// behind the runtime's message-fault forwarder ([`messages`]), the others as
/// `Agents::spawn` spawns them.
fn spawn_with_message_faults(
    agents: crate::agents::spec::Agents,
    faults: &[Fault],
    rover: &Rover,
    counts: &Arc<Mutex<MessageFaultCounts>>,
) -> Result<System, roar_runtime::model::ModelError> {
    let system = System::new(agents.domain);
    for model in agents.models {
        match ScheduledMessageFaults::of(&model.name, faults, rover, counts) {
            Some(faults) => system.spawn_with_message_faults(model, faults)?,
            None => system.spawn(model)?,
        }
    }
    Ok(system)
}

/// The outcome of a mission that could not start, for `failure`.
fn not_started(scenario: &Scenario, seed: u64, failure: String) -> MissionOutcome {
    let mut outcome = MissionOutcome::start(scenario, seed, scenario.preset.build(seed));
    outcome.failure = Some(failure);
    outcome
}

impl MissionOutcome {
    fn start(scenario: &Scenario, seed: u64, world: World) -> Self {
        MissionOutcome {
            scenario: scenario.name.to_string(),
            seed,
            reached: false,
            sim_time: 0.0,
            distance: 0.0,
            distance_to_goal: world.start.distance_to(&world.goal),
            collisions: 0,
            legs: 0,
            world,
            samples: Vec::new(),
            faults: Vec::new(),
            recoveries: Vec::new(),
            negotiations: Vec::new(),
            target_tracked: scenario.track_target_at.map(|_| false),
            failure: None,
            action_faults: Vec::new(),
            message_faults: MessageFaultCounts::default(),
            leaked: Vec::new(),
            records: Vec::new(),
        }
    }
}

/// The operator and the world task of `scenario` on `rover`, asking `system`: the
/// mission once the agents run (here, or partly in other processes).
pub async fn operate(
    scenario: &Scenario,
    seed: u64,
    options: &MissionOptions,
    rover: &Rover,
    system: &System,
) -> MissionOutcome {
    let began = tokio::time::Instant::now();
    let world = rover.lock().sim.world().clone();
    let time_limit = options.time_limit.unwrap_or(scenario.time_limit);
    let mut outcome = MissionOutcome::start(scenario, seed, world.clone());
    let log = Arc::new(Mutex::new(Log::default()));
    let active = ActiveRecipes::new(system.recorder().clone(), options.recipes_elsewhere.clone());
    let world_task = tokio::spawn(drive_world(
        rover.clone(),
        active,
        log.clone(),
        options.progress.clone(),
        options.clock(TICK),
    ));

    let goal = crate::agents::point(world.goal.x, world.goal.y);
    let mut legs = 0;
    let (done_tx, done_rx) = watch::channel(false);
    let reach = async {
        let result = reach_goal(system, rover, time_limit, options, goal, &mut legs).await;
        // Nobody listens once every tracking request ended: nothing to report.
        let _ = done_tx.send(true);
        result
    };
    let kills = kill_agents(system, &scenario.faults, options, done_rx.clone());
    let track = async {
        match scenario.track_target_at {
            Some(at) => Some(keep_tracking(system, at, options, done_rx).await),
            None => None,
        }
    };
    // `join!` polls in a fixed rotation: runs do not differ.
    let (result, tracking, ()) = tokio::join!(reach, track, kills);
    outcome.legs = legs;
    match result {
        Ok(()) => outcome.reached = true,
        Err(tree) => outcome.failure = Some(tree),
    }
    if scenario.track_target_at.is_some() {
        let tracked = system
            .value(&roar_runtime::VarRef::new("targetPos", "tracked"))
            .await;
        outcome.target_tracked = Some(tracked == Some(roar_runtime::Value::Bool(true)));
    }
    match tracking {
        Some(Ok(Some(held))) => held.release().await,
        Some(Err(f)) if outcome.failure.is_none() => {
            outcome.failure = Some(format!("tracking the target failed: {f}"));
        }
        _ => {}
    }
    // Let the releases reach every agent, then look for what is left: a release may
    // be in flight a while (a slow link, a silent peer's lease), so what is still
    // alive is looked at again at every tick, up to `releases_land`; what is alive
    // then has leaked.
    // So may a recipe run still ending (its teardown waits for the acknowledgements of
    // its own releases): the mission is over once none is left, but a stopped agent's.
    rover.next_tick().await;
    rover.next_tick().await;
    let land_by = tokio::time::Instant::now()
        + (options.releases_land).unwrap_or_else(|| options.clock(RELEASES_LAND));
    let stopped = stopped_agents(&scenario.faults);
    let settled = |leaked: &[LiveConstraint]| {
        leaked.is_empty() && open_recipe_runs(&system.recorder().records(), &stopped).is_empty()
    };
    outcome.leaked = system.live_constraints().await;
    while !settled(&outcome.leaked) && tokio::time::Instant::now() < land_by {
        rover.next_tick().await;
        outcome.leaked = system.live_constraints().await;
    }
    world_task.abort();

    let s = rover.lock();
    outcome.sim_time = s.sim.time();
    outcome.distance = s.sim.odometer();
    outcome.distance_to_goal = s.sim.distance_to_goal();
    outcome.collisions = s.sim.collisions();
    drop(s);
    let log = std::mem::take(&mut *log.lock().unwrap_or_else(PoisonError::into_inner));
    outcome.samples = log.samples;
    outcome.faults = log.faults;
    outcome.records = system.recorder().records();
    if let Some(origin) = options.recorder_started {
        let late = began.saturating_duration_since(origin);
        to_simulated_time(&mut outcome.records, late, options.scale());
    }
    outcome.recoveries = recoveries(&outcome.records);
    outcome.negotiations = negotiations(&outcome.records);
    outcome
}

/// Asks `targetPos` to track the target from `at` until `done`, and asks again, up to
/// [`MAX_TRACKING_REQUESTS`] times in all, when the tracking fails (a blinded bench
/// loses the target: once the bench streams again, the operator wants it back). Returns
/// the request still held when the mission ended, or the last failure.
async fn keep_tracking(
    system: &System,
    at: f64,
    options: &MissionOptions,
    mut done: watch::Receiver<bool>,
) -> Result<Option<MissionConstraint>, String> {
    let mut wait = at;
    let mut last_failure = String::new();
    for _ in 0..MAX_TRACKING_REQUESTS {
        tokio::select! {
            biased;
            _ = done.wait_for(|d| *d) => return Ok(None),
            () = tokio::time::sleep(options.clock(wait)) => {}
        }
        let asked = tokio::select! {
            biased;
            _ = done.wait_for(|d| *d) => return Ok(None),
            asked = system.ensure(tracked_goal()) => asked,
        };
        match asked {
            Ok(mut held) => loop {
                tokio::select! {
                    biased;
                    _ = done.wait_for(|d| *d) => return Ok(Some(held)),
                    update = held.next_update() => match update {
                        Some(Update::Failed(f)) => {
                            last_failure = f.to_string();
                            break;
                        }
                        Some(_) => {}
                        None => return Err("targetPos is down".to_string()),
                    },
                }
            },
            Err(f) => last_failure = f.to_string(),
        }
        wait = TRACKING_RETRY;
    }
    Err(last_failure)
}

/// Stops the agents that the scenario's faults kill, each at its time, as if its
/// process had died: what depends on it fails with *agent down* (docs/DESIGN.md, §6).
async fn kill_agents(
    system: &System,
    faults: &[Fault],
    options: &MissionOptions,
    mut done: watch::Receiver<bool>,
) {
    let mut kills: Vec<(f64, &str)> = faults
        .iter()
        .filter_map(|f| match &f.kind {
            FaultKind::AgentKilled { agent } => Some((f.at, agent.as_str())),
            _ => None,
        })
        .collect();
    kills.sort_by(|a, b| a.0.total_cmp(&b.0));
    let start = tokio::time::Instant::now();
    for (at, agent) in kills {
        let due = start + options.clock(at);
        tokio::select! {
            biased;
            _ = done.wait_for(|d| *d) => return,
            () = tokio::time::sleep_until(due) => {}
        }
        tracing::info!(agent, at, "fault: agent killed");
        system.stop(agent);
    }
}

/// The recipe runs `records` show chosen and not ended, as (agent, recipe), but those of
/// the agents in `stopped` (a stopped agent's runs end with it, unrecorded).
pub fn open_recipe_runs(records: &[Record], stopped: &[&str]) -> Vec<(String, String)> {
    let mut running: std::collections::BTreeMap<(&str, &str), usize> = Default::default();
    for r in records {
        match &r.event {
            Event::RecipeChosen { recipe, .. } => {
                *running.entry((&r.agent, recipe)).or_default() += 1;
            }
            Event::RecipeEnded { recipe, .. } => {
                if let Some(n) = running.get_mut(&(r.agent.as_str(), recipe.as_str())) {
                    *n = n.saturating_sub(1);
                }
            }
            _ => {}
        }
    }
    running
        .into_iter()
        .filter(|((agent, _), n)| *n > 0 && !stopped.contains(agent))
        .map(|((agent, recipe), _)| (agent.to_string(), recipe.to_string()))
        .collect()
}

/// The agents `faults` stop.
pub fn stopped_agents(faults: &[Fault]) -> Vec<&str> {
    faults
        .iter()
        .filter_map(|f| match &f.kind {
            FaultKind::AgentKilled { agent } => Some(agent.as_str()),
            _ => None,
        })
        .collect()
}

/// How long, simulated seconds, the releases of a mission's end may take to reach
/// every agent before what is still alive counts as leaked: longer than any message
/// delay a campaign injects, short against a mission.
pub const RELEASES_LAND: f64 = 3.0;

/// What the operator asks of `targetPos`.
pub fn tracked_goal() -> Goal {
    target_pos::tracked().eq(true)
}

/// A leg of `pos` to `goal`: `distance(goal, pos::current) < pos::goalThreshold`, the
/// post of its task `leg(point p)` with the point for `p`.
pub fn goal_reached(goal: Point) -> Goal {
    functions::distance(goal, pos::current()).lt(pos::goal_threshold())
}

/// Asks pos for the goal, leg after leg, until it holds, a real failure, or the limit.
async fn reach_goal(
    system: &System,
    rover: &Rover,
    time_limit: f64,
    options: &MissionOptions,
    goal: Point,
    legs: &mut usize,
) -> Result<(), String> {
    loop {
        *legs += 1;
        let remaining = time_limit - rover.lock().sim.time();
        if remaining <= 0.0 {
            return Err(format!("time limit of {time_limit} s reached"));
        }
        let mut request = system
            .constrain(ConstraintKind::Make, goal_reached(goal))
            .map_err(|f| f.to_string())?;
        let answer = tokio::time::timeout(options.clock(remaining), async {
            loop {
                match request.next_update().await {
                    Some(Update::Succeeded) => return Ok(()),
                    Some(Update::Failed(f)) => return Err(Some(f)),
                    Some(_) => {}
                    None => return Err(None),
                }
            }
        })
        .await;
        match answer {
            Ok(Ok(())) => return Ok(()),
            Ok(Err(Some(f))) if is_mode_handover(&f) && *legs < MAX_LEGS => {}
            Ok(Err(Some(f))) => return Err(f.to_string()),
            Ok(Err(None)) => return Err("pos is down".to_string()),
            Err(_) => {
                request.release().await;
                return Err(format!("time limit of {time_limit} s reached"));
            }
        }
    }
}

/// A leg that ended because the navigation mode changed (see `specs/pos.roar`).
fn is_mode_handover(f: &Failure) -> bool {
    f.nodes()
        .iter()
        .any(|n| n.agent == "pos" && matches!(n.kind, FailureKind::PostConditionNotReached { .. }))
}

/// Steps the world every tick, samples it, and reports progress.
/// `period`: one [`TICK`] on tokio's clock.
async fn drive_world(
    rover: Rover,
    mut active: ActiveRecipes,
    log: Arc<Mutex<Log>>,
    progress: Option<ProgressFn>,
    period: Duration,
) {
    let mut tick = 0u64;
    loop {
        tokio::time::sleep(period).await;
        tick += 1;
        let Ok(report) = rover.step() else {
            return;
        };
        active.update();
        let sample = PathSample {
            time: report.time,
            pose: report.pose,
            mode: zone_name(rover.lock().mode).to_string(),
            strategy: active.strategy(),
        };
        {
            let mut log = log.lock().unwrap_or_else(PoisonError::into_inner);
            for e in &report.events {
                if let SimEvent::Fault { time, transition } = e {
                    log.faults.push(FaultEvent {
                        time: *time,
                        pose: report.pose,
                        transition: transition.clone(),
                    });
                }
            }
            if tick.is_multiple_of(SAMPLE_EVERY) {
                log.samples.push(sample.clone());
            }
        }
        if tick.is_multiple_of(PROGRESS_EVERY)
            && let Some(progress) = &progress
        {
            let distance_to_goal = rover.lock().sim.distance_to_goal();
            progress(&Progress {
                time: sample.time,
                distance_to_goal,
                mode: sample.mode,
                strategy: sample.strategy,
            });
        }
        rover.announce(tick);
    }
}

fn zone_name(zone: Zone) -> &'static str {
    match zone {
        Zone::Flat => "flat",
        Zone::Rough => "rough",
    }
}

/// Every recipe that failed and the one chosen after it for the same constraint.
///
/// Pairing by the constraint served, not by agent and task alone: a new request for the
/// same task (the operator asking again, another agent's constraint) is no recovery.
fn recoveries(records: &[Record]) -> Vec<Recovery> {
    struct Running {
        agent: String,
        task: String,
        recipe: String,
        serving: Option<ConstraintId>,
    }
    struct Failed {
        agent: String,
        task: String,
        recipe: String,
        serving: Option<ConstraintId>,
        cause: String,
    }
    let mut running: Vec<Running> = Vec::new();
    let mut failed: Vec<Failed> = Vec::new();
    let mut out = Vec::new();
    for r in records {
        match &r.event {
            Event::RecipeEnded {
                task,
                recipe,
                failure,
            } => {
                let Some(i) = running
                    .iter()
                    .position(|x| x.agent == r.agent && x.task == *task && x.recipe == *recipe)
                else {
                    continue;
                };
                let ended = running.remove(i);
                match failure {
                    // A mode handover ends a leg without reaching the goal; it is no failure.
                    Some(f) if matches!(f.kind, FailureKind::PostConditionNotReached { .. }) => {}
                    Some(f) => failed.push(Failed {
                        agent: ended.agent,
                        task: ended.task,
                        recipe: ended.recipe,
                        serving: ended.serving,
                        cause: f
                            .root_causes()
                            .first()
                            .map(|c| format!("{}: {}", c.agent, c.kind))
                            .unwrap_or_default(),
                    }),
                    None => {}
                }
            }
            Event::RecipeChosen {
                serving,
                task,
                recipe,
                ..
            } => {
                if let Some(i) = failed
                    .iter()
                    .position(|f| f.agent == r.agent && f.task == *task && f.serving == *serving)
                {
                    let f = failed.remove(i);
                    out.push(Recovery {
                        time: seconds(r.at_us),
                        agent: f.agent,
                        task: f.task,
                        failed: f.recipe,
                        chosen: recipe.clone(),
                        cause: f.cause,
                    });
                }
                running.push(Running {
                    agent: r.agent.clone(),
                    task: task.clone(),
                    recipe: recipe.clone(),
                    serving: *serving,
                });
            }
            _ => {}
        }
    }
    out
}

fn negotiations(records: &[Record]) -> Vec<Negotiation> {
    records
        .iter()
        .filter_map(|r| match &r.event {
            Event::NegotiationAnswered {
                asked, switched_to, ..
            } => Some(Negotiation {
                time: seconds(r.at_us),
                blocked_agent: r.agent.clone(),
                asked: asked.clone(),
                switched_to: switched_to.clone(),
            }),
            _ => None,
        })
        .collect()
}

fn seconds(at_us: u64) -> f64 {
    at_us as f64 / 1e6
}

impl MissionOutcome {
    /// The recipes `agent` chose, in order.
    pub fn chosen(&self, agent: &str) -> Vec<String> {
        self.records
            .iter()
            .filter(|r| r.agent == agent)
            .filter_map(|r| match &r.event {
                Event::RecipeChosen { recipe, .. } => Some(recipe.clone()),
                _ => None,
            })
            .collect()
    }

    /// The life cycle of every constraint sent with exactly this goal text, in order.
    pub fn states_of_goal(&self, goal: &str) -> Vec<Vec<roar_runtime::LifeState>> {
        let ids: Vec<_> = self
            .records
            .iter()
            .filter_map(|r| match &r.event {
                Event::ConstraintSent { id, goal: g, .. } if g == goal => Some(*id),
                _ => None,
            })
            .collect();
        let mut out: Vec<Vec<roar_runtime::LifeState>> = Vec::new();
        for id in ids {
            let states = self
                .records
                .iter()
                .filter_map(|r| match &r.event {
                    Event::Transition { id: i, state, .. } if *i == id => Some(*state),
                    _ => None,
                })
                .collect();
            // A constraint retried after a negotiation is sent twice with one id.
            if !out.is_empty() && out.last() == Some(&states) {
                continue;
            }
            out.push(states);
        }
        out
    }

    /// The path sample nearest to `time`.
    pub fn sample_at(&self, time: f64) -> Option<&PathSample> {
        self.samples
            .iter()
            .min_by(|a, b| (a.time - time).abs().total_cmp(&(b.time - time).abs()))
    }
}
