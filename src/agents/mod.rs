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
//! Publishing. A sensor's action runs for as long as the recipe that called it, and
//! its agent must publish what it measures meanwhile (`pos::current` while the rover
//! drives): every action receives its agent's typed context (`PosContext`), whose
//! setters assign the agent's variables exactly as a `set` in the recipe body would
//! (same gate, same events), here or, when the action runs in the robot process on
//! behalf of an agent elsewhere, relayed back to it by the runtime's action link.

mod actions;

use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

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
            tick: 0,
            sim,
        }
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

/// The agents of `specs/` over this functional layer, ready to be spawned.
pub fn with_functional_layer(rover: &Rover) -> spec::Agents {
    let layer = FunctionalLayer::new(rover.clone());
    spec::agents(spec::Implementations {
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
    })
}

/// The agents of `specs/` whose every action goes through `forwarder` (to another
/// process, or a layer that injects faults), with the functional layer's pure
/// functions as their domain.
pub fn with_forwarded_actions<F>(rover: Rover, forwarder: F) -> spec::Agents
where
    F: roar_runtime::remote::ActionForwarder + Clone,
{
    let f = spec::Forwarded(forwarder);
    spec::agents(spec::Implementations {
        domain: FunctionalLayer::new(rover),
        _2dmap: f.clone(),
        _2dpath: f.clone(),
        _3dmap: f.clone(),
        _3dpath: f.clone(),
        control: f.clone(),
        laser2d: f.clone(),
        nav: f.clone(),
        pos: f.clone(),
        stereo: f.clone(),
        target_pos: f.clone(),
        travmap: f,
    })
}
