//! The rover's functional layer behind the agents generated from `specs/`: one
//! implementation of each generated action trait, over the simulator of [`crate::sim`].
//!
//! Shape. The simulator and the data-processing modules (the segment map, the DTM,
//! the traversability map, the target tracker...) live in one [`RoverState`] behind a
//! mutex, shared by the implementations: a real rover's modules share the robot the
//! same way. Time belongs to the mission: a world task steps the simulator every
//! [`TICK`] on tokio's clock and announces the tick to whoever waits for it, and every
//! long-running action (a sensor acquiring, a map merging, a planner planning) does one
//! step of its work per tick. Nothing sleeps on the wall clock, so a mission on a
//! paused clock takes the time of its computations only.
//!
//! Publishing. A generated action is an `async fn` of the spec's arguments; it cannot
//! reach its agent's variables. But a sensor's action runs for as long as the recipe
//! that called it, and its agent must publish what it measures meanwhile (`pos::current`
//! while the rover drives). So every recipe body runs inside a task-local scope holding
//! its [`RecipeContext`] (see [`with_functional_layer`]), and [`publish`] sets one of the
//! calling agent's variables through it, exactly as a `set` in the body would (same
//! gate, same events). The same scope records which recipe each agent is running, for
//! the mission's "active strategy".
//!
//! Several processes. When the action runs in the robot process on behalf of an agent
//! elsewhere (`crate::distributed`), there is no recipe context here: the call is run
//! in a [`PublishScope::Relay`] that sends each publication back to the caller, whose
//! forwarder publishes it in the caller's own recipe scope. Likewise the recipes run
//! elsewhere are noted as active through a [`RecipeLog`] that reaches the robot. In one
//! process neither indirection is taken: publishing is the `set` it always was.

mod actions;

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use roar_runtime::{AgentModel, Failure, RecipeContext, Value, model::RecipeFn};
use tokio::sync::Notify;

use crate::sim::{
    ArcPlanner, Avoid, DepthPatch, Dtm, LaserScan, ModeSelector, MotionArc, Pose, SegmentMap,
    Simulator, TargetTracker, TravMap, VelocityCommand, Zone,
};

pub use actions::{FunctionalLayer, point, terrain};

/// The generated agents of `specs/` (the checked-in copy is `generated/rover.rs`).
#[allow(dead_code, clippy::all)]
pub mod spec {
    include!(concat!(env!("OUT_DIR"), "/rover.rs"));
}

/// The period of the sensori-motor loops (10 Hz), s.
pub const TICK: f64 = 0.1;

/// A product of a sensor or a module, stamped with the tick it was produced at.
#[derive(Clone, Debug)]
pub struct Stamped<T> {
    pub tick: u64,
    pub value: T,
}

/// The robot: the simulator and the functional modules the agents' actions drive.
pub struct RoverState {
    pub sim: Simulator,
    /// The last localisation estimate (`pos::current`).
    pub estimate: Pose,
    pub dtm: Dtm,
    pub planner: ArcPlanner,
    pub segments: SegmentMap,
    pub avoid: Avoid,
    pub travmap: TravMap,
    pub nav: ModeSelector,
    pub tracker: TargetTracker,
    /// Where the operator designated the target, if there is one.
    pub designated_target: Option<nalgebra::Point2<f64>>,
    /// The bench follows the tracker (heading `target`) rather than looking ahead.
    pub bench_on_target: bool,
    pub depth: Option<Stamped<DepthPatch>>,
    pub scan: Option<Stamped<LaserScan>>,
    pub arc: Option<Stamped<MotionArc>>,
    pub command: Option<Stamped<VelocityCommand>>,
    /// The mode `Nav` selected last.
    pub mode: Zone,
    /// The recipes each agent is running, by agent, with the run's number.
    pub active: BTreeMap<String, Vec<(u64, String)>>,
    next_active: u64,
    pub tick: u64,
}

impl RoverState {
    fn new(sim: Simulator) -> Self {
        let world = sim.world().clone();
        let estimate = sim.true_pose();
        let designated_target = sim.target_position();
        RoverState {
            estimate,
            dtm: Dtm::for_world(&world),
            planner: ArcPlanner::default(),
            segments: SegmentMap::new(),
            avoid: Avoid::default(),
            travmap: TravMap::for_world(&world),
            nav: ModeSelector::default(),
            tracker: TargetTracker::new(),
            designated_target,
            bench_on_target: false,
            depth: None,
            scan: None,
            arc: None,
            command: None,
            mode: Zone::Flat,
            active: BTreeMap::new(),
            next_active: 0,
            tick: 0,
            sim,
        }
    }

    /// The recipes `agent` runs now, oldest first.
    pub fn active_recipes(&self, agent: &str) -> Vec<&str> {
        self.active
            .get(agent)
            .map(|runs| runs.iter().map(|(_, r)| r.as_str()).collect())
            .unwrap_or_default()
    }
}

/// A handle on the shared robot and its clock. Cheap to clone.
#[derive(Clone)]
pub struct Rover {
    state: Arc<Mutex<RoverState>>,
    /// Not a `watch` channel: its receivers wait on one of several notifiers chosen at
    /// random, so the actions would wake in a different order from run to run.
    ticks: Arc<Notify>,
}

impl Rover {
    pub fn new(sim: Simulator) -> Self {
        Rover {
            state: Arc::new(Mutex::new(RoverState::new(sim))),
            ticks: Arc::new(Notify::new()),
        }
    }

    /// The robot, locked. Never held across an `.await`.
    pub fn lock(&self) -> MutexGuard<'_, RoverState> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Advances the world by [`TICK`] and localises the rover (the localisation module
    /// runs whoever listens).
    pub fn step(&self) -> Result<crate::sim::StepReport, crate::sim::SimError> {
        let mut s = self.lock();
        let report = s.sim.step(TICK)?;
        s.estimate = s.sim.localise();
        Ok(report)
    }

    /// Announces that the world advanced to `tick`.
    pub fn announce(&self, tick: u64) {
        self.lock().tick = tick;
        self.ticks.notify_waiters();
    }

    /// Waits for the next tick of the world; the tick number.
    pub async fn next_tick(&self) -> u64 {
        self.ticks.notified().await;
        self.lock().tick
    }
}

/// Where the publications of the actions running in a task go.
#[derive(Clone)]
pub enum PublishScope {
    /// The calling recipe's own agent: a publication is a `set`.
    Recipe(RecipeContext),
    /// A caller in another process: a publication is handed to the relay, which sends
    /// it there (it cannot fail here; a caller gone cancels the call anyway).
    Relay(PublishRelay),
}

/// Sends one publication (variable, value) to where the calling agent runs.
pub type PublishRelay = Arc<dyn Fn(&str, Value) + Send + Sync>;

tokio::task_local! {
    static PUBLISH: PublishScope;
}

/// Sets one of the calling agent's variables from inside one of its actions.
///
/// Outside a recipe (an action called by hand) there is no agent to publish to and
/// this does nothing.
pub async fn publish(var: &str, value: impl Into<Value>) -> Result<(), Failure> {
    match PUBLISH.try_with(PublishScope::clone) {
        Ok(PublishScope::Recipe(ctx)) => ctx.set(var, value).await,
        Ok(PublishScope::Relay(relay)) => {
            relay(var, value.into());
            Ok(())
        }
        Err(_) => Ok(()),
    }
}

/// Runs `work` (an action called from another process) with its publications handed
/// to `relay`.
pub async fn with_publish_relay<T>(relay: PublishRelay, work: impl Future<Output = T>) -> T {
    PUBLISH.scope(PublishScope::Relay(relay), work).await
}

/// Notes which recipes each agent is running, for the mission's "active strategy".
pub trait RecipeLog: Send + Sync + 'static {
    /// `agent` started `recipe`: the number of this run.
    fn started(&self, agent: &str, recipe: &str) -> u64;
    /// Run `run` of `agent` ended (or was cancelled).
    fn ended(&self, agent: &str, run: u64);
}

impl RecipeLog for Rover {
    fn started(&self, agent: &str, recipe: &str) -> u64 {
        let mut state = self.lock();
        state.next_active += 1;
        let run = state.next_active;
        state
            .active
            .entry(agent.to_string())
            .or_default()
            .push((run, recipe.to_string()));
        run
    }

    fn ended(&self, agent: &str, run: u64) {
        let mut state = self.lock();
        if let Some(runs) = state.active.get_mut(agent) {
            runs.retain(|(id, _)| *id != run);
            if runs.is_empty() {
                state.active.remove(agent);
            }
        }
    }
}

/// The agents of `specs/` over this functional layer, ready to be spawned: every
/// recipe body and `end` block runs in the publishing scope (module docs).
pub fn with_functional_layer(rover: &Rover) -> spec::Agents {
    let layer = FunctionalLayer::new(rover.clone());
    let agents = spec::agents(spec::Implementations {
        domain: layer.clone(),
        _2dmap: layer.clone(),
        _2dpath: layer.clone(),
        _3dmap: layer.clone(),
        _3dpath: layer.clone(),
        control: layer.clone(),
        laser2d: layer.clone(),
        nav: layer.clone(),
        pos: layer.clone(),
        stereo: layer.clone(),
        target_pos: layer.clone(),
        travmap: layer,
    });
    in_publishing_scope(agents, Arc::new(rover.clone()))
}

/// `agents` with every recipe body and `end` block run in the publishing scope, and
/// every body noted in `log` while it runs.
pub fn in_publishing_scope(mut agents: spec::Agents, log: Arc<dyn RecipeLog>) -> spec::Agents {
    for model in &mut agents.models {
        scope_recipes(model, &log);
    }
    agents
}

fn scope_recipes(model: &mut AgentModel, log: &Arc<dyn RecipeLog>) {
    for recipe in &mut model.recipes {
        recipe.body = scoped(recipe.body.clone(), Some(log.clone()));
        recipe.end = recipe.end.clone().map(|end| scoped(end, None));
    }
}

/// `f` run in the publishing scope; with `log`, also noted as its agent's active
/// recipe while it runs.
fn scoped(f: RecipeFn, log: Option<Arc<dyn RecipeLog>>) -> RecipeFn {
    Arc::new(move |ctx: RecipeContext| {
        let body = f(ctx.clone());
        let active = log
            .clone()
            .map(|log| ActiveRecipe::start(log, ctx.agent(), ctx.recipe()));
        Box::pin(PUBLISH.scope(PublishScope::Recipe(ctx), async move {
            let _active = active;
            body.await
        }))
    })
}

/// Notes a recipe as running from its start until it is dropped (ended or cancelled).
struct ActiveRecipe {
    log: Arc<dyn RecipeLog>,
    agent: String,
    run: u64,
}

impl ActiveRecipe {
    fn start(log: Arc<dyn RecipeLog>, agent: &str, recipe: &str) -> Self {
        let run = log.started(agent, recipe);
        ActiveRecipe {
            log,
            agent: agent.to_string(),
            run,
        }
    }
}

impl Drop for ActiveRecipe {
    fn drop(&mut self) {
        self.log.ended(&self.agent, self.run);
    }
}
