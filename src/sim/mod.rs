//! The rover's functional layer, simulated: the modules of the paper's Figure 1
//! (`Sick`, `Segs`, `Avoid`, `Control`, `Stereo`, `DTM`, `3DPath`, `TravMap`, `Nav`,
//! `detectTarget`, `trackTarget`) over a synthetic world.
//!
//! Shape. [`Simulator`] is the robot and its surroundings: the world, the true state of
//! the rover and the target, the sensors' hardware state (stereo orientation and
//! exposure), the motion controller, the fault schedule, the seeded random streams and
//! the clock. The caller owns time: nothing moves until [`Simulator::step`], so a
//! mission can run on a virtual clock. The data-processing modules (the segment map,
//! `Avoid`, the DTM, `3DPath`, the traversability map and `Nav`, the target tracker)
//! are plain values the caller owns, fed with the sensor products the simulator hands
//! out; that way each agent's action implementation holds exactly the state of its
//! resource, and tests can close any loop by hand. Faults are applied where the real
//! failure would arise (the stereo sees the glare, the laser is down, `3DPath` finds
//! nothing), so the functional API reports them the way the robot's would.
//!
//! One tick of the paper's 2D loop (laser, `Segs`, `Avoid`, `Control`) at 10 Hz:
//!
//! ```
//! use roar_rover::sim::{Avoid, Preset, SegmentMap, Simulator};
//!
//! let mut sim = Simulator::preset(Preset::Reach, 42);
//! let (mut map, avoid) = (SegmentMap::new(), Avoid::default());
//! let goal = sim.world().goal;
//! for _ in 0..50 {
//!     let pose = sim.localise();
//!     if let Ok(scan) = sim.laser_scan() {
//!         map.merge_scan(&scan);
//!     }
//!     sim.command_velocity(avoid.command(&map, &pose, &goal))?;
//!     let report = sim.step(0.1)?;
//!     assert!(report.events.is_empty(), "no collision on the way");
//! }
//! assert!(sim.distance_to_goal() < 33.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Everything is deterministic: one seed, independent random streams per consumer,
//! no hash-map iteration, no wall clock. Each module documents its model and why its
//! simplifications leave the supervision layer something real to supervise.

pub mod control;
pub mod faults;
pub mod geometry;
pub mod grid;
pub mod nav2d;
pub mod nav3d;
pub mod random;
pub mod sensors;
pub mod target;
pub mod travmap;
pub mod world;

#[cfg(test)]
mod loops;
#[cfg(test)]
mod robustness;

pub use control::{ControlError, ControlMode, MotionController};
pub use faults::{Fault, FaultKind, FaultSchedule, FaultTransition};
pub use geometry::{MotionArc, Pose, VelocityCommand};
pub use nav2d::{Avoid, SegmentMap};
pub use nav3d::{ArcPlanner, Dtm, PathError};
pub use sensors::{
    BenchOrientation, DepthPatch, Laser2D, LaserError, LaserScan, Localiser, StereoBench,
    StereoError,
};
pub use target::{TargetObservation, TargetTracker, TrackError};
pub use travmap::{ModeDecision, ModeSelector, TravMap, Traversability};
pub use world::{Collision, Preset, RoverLimits, World, Zone};

use nalgebra::Point2;
use random::{SimRng, Stream};
use serde::{Deserialize, Serialize};
use std::fmt;
use target::Target;

/// Longest interval integrated in one go: collisions are checked at this granularity
/// whatever the caller's step.
pub const MAX_SUBSTEP: f64 = 0.05;
/// A rover stopped again after turning on the spot by more than this feels a new
/// place of the obstacle, rad.
const NEW_CONTACT_TURN: f64 = 0.3;
/// Longest step accepted by [`Simulator::step`], s.
pub const MAX_STEP: f64 = 60.0;

/// Something that happened during a step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum SimEvent {
    /// The rover was stopped short of an obstacle, a steep slope or the map's edge; the
    /// controller's setpoint was dropped.
    Collision {
        time: f64,
        collision: Collision,
        pose: Pose,
    },
    /// The arc the controller was following has been driven to its end.
    ArcCompleted { time: f64 },
    /// The rover came within the goal tolerance (reported once).
    GoalReached { time: f64 },
    Fault {
        time: f64,
        transition: FaultTransition,
    },
}

/// Where the rover's safety stopped it (its tilt sensor or bumpers felt what its
/// exteroceptive sensors may have missed): the 2D map learns obstacles from these, as a
/// real rover's bumper layer does, since its laser sweeps a plane above the relief.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    pub time: f64,
    /// The true pose at the stop (the obstacle is ahead of it).
    pub pose: Pose,
    pub collision: Collision,
}

/// The outcome of one [`Simulator::step`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepReport {
    pub time: f64,
    pub pose: Pose,
    pub events: Vec<SimEvent>,
}

/// A step the simulator refuses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SimError {
    /// `dt` must be finite, non-negative and at most [`MAX_STEP`].
    InvalidStep { dt: f64 },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::InvalidStep { dt } => {
                write!(
                    f,
                    "invalid time step {dt} s (expected a finite value in [0, {MAX_STEP}])"
                )
            }
        }
    }
}

impl std::error::Error for SimError {}

/// The rover's state as a report or a trace records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub time: f64,
    pub pose: Pose,
    pub velocity: VelocityCommand,
    pub zone: Zone,
    pub odometer: f64,
    pub distance_to_goal: f64,
    pub stereo: StereoBench,
    pub control: ControlMode,
    /// The target's true position, if the world has one.
    pub target: Option<(f64, f64)>,
}

/// The simulated robot in its world. See the module documentation.
#[derive(Clone, Debug)]
pub struct Simulator {
    world: World,
    limits: RoverLimits,
    pose: Pose,
    velocity: VelocityCommand,
    odometer: f64,
    controller: MotionController,
    laser: Laser2D,
    stereo: StereoBench,
    localiser: Localiser,
    target: Option<Target>,
    faults: FaultSchedule,
    time: f64,
    laser_rng: SimRng,
    stereo_rng: SimRng,
    localisation_rng: SimRng,
    target_rng: SimRng,
    goal_reported: bool,
    /// Fault transitions up to this time have been reported (before 0 at first, so
    /// that faults starting at 0 are reported by the first step).
    faults_reported_until: f64,
    /// The pose of the last stop while the rover stays against what stopped it: a
    /// contact is reported once, unless the rover turned enough to feel another place.
    in_contact: Option<Pose>,
    contacts: Vec<Contact>,
}

impl Simulator {
    /// The rover at the world's start, at time 0, with default hardware.
    pub fn new(world: World, faults: FaultSchedule, seed: u64) -> Self {
        let target = world.target.as_ref().map(Target::new);
        Self {
            pose: world.start,
            world,
            limits: RoverLimits::default(),
            velocity: VelocityCommand::STOP,
            odometer: 0.0,
            controller: MotionController::new(),
            laser: Laser2D::default(),
            stereo: StereoBench::default(),
            localiser: Localiser::default(),
            target,
            faults,
            time: 0.0,
            laser_rng: random::stream(seed, Stream::Laser),
            stereo_rng: random::stream(seed, Stream::Stereo),
            localisation_rng: random::stream(seed, Stream::Localisation),
            target_rng: random::stream(seed, Stream::Target),
            goal_reported: false,
            faults_reported_until: -1.0,
            in_contact: None,
            contacts: Vec::new(),
        }
    }

    /// A preset world built from `seed`, without faults.
    pub fn preset(preset: Preset, seed: u64) -> Self {
        Self::new(preset.build(seed), FaultSchedule::default(), seed)
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    pub fn limits(&self) -> &RoverLimits {
        &self.limits
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// Ground truth (for reports and tests; agents use [`Simulator::localise`]).
    pub fn true_pose(&self) -> Pose {
        self.pose
    }

    pub fn velocity(&self) -> VelocityCommand {
        self.velocity
    }

    /// Distance driven so far, m.
    pub fn odometer(&self) -> f64 {
        self.odometer
    }

    /// The kind of ground under the rover.
    pub fn zone(&self) -> Zone {
        self.world.zone_at(&self.pose.position())
    }

    pub fn distance_to_goal(&self) -> f64 {
        self.pose.distance_to(&self.world.goal)
    }

    pub fn goal_reached(&self) -> bool {
        self.world.goal_reached(&self.pose.position())
    }

    /// Number of collisions so far.
    pub fn collisions(&self) -> usize {
        self.contacts.len()
    }

    /// Every stop by the rover's safety so far, oldest first (one per contact, however
    /// long the rover stays against the obstacle).
    pub fn contacts(&self) -> &[Contact] {
        &self.contacts
    }

    pub fn faults(&self) -> &FaultSchedule {
        &self.faults
    }

    /// The agents an injected fault has killed by now.
    pub fn killed_agents(&self) -> Vec<&str> {
        self.faults.killed_agents(self.time)
    }

    /// The target's true position (for reports and tests).
    pub fn target_position(&self) -> Option<Point2<f64>> {
        self.target.as_ref().map(Target::position)
    }

    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            time: self.time,
            pose: self.pose,
            velocity: self.velocity,
            zone: self.zone(),
            odometer: self.odometer,
            distance_to_goal: self.distance_to_goal(),
            stereo: self.stereo,
            control: self.controller.mode(),
            target: self.target_position().map(|p| (p.x, p.y)),
        }
    }

    /// The localisation estimate of the rover's pose (`pos::current`).
    pub fn localise(&mut self) -> Pose {
        self.localiser
            .estimate(&self.pose, &mut self.localisation_rng)
    }

    /// A laser scan, registered with the pose estimate of the moment.
    pub fn laser_scan(&mut self) -> Result<LaserScan, LaserError> {
        if self.faults.laser_down(self.time) {
            return Err(LaserError::Down);
        }
        let estimated = self.localiser.estimate(&self.pose, &mut self.laser_rng);
        Ok(self.laser.scan(
            &self.world,
            &self.pose,
            &estimated,
            self.time,
            &mut self.laser_rng,
        ))
    }

    pub fn stereo(&self) -> &StereoBench {
        &self.stereo
    }

    pub fn set_stereo_orientation(
        &mut self,
        orientation: BenchOrientation,
    ) -> Result<(), StereoError> {
        self.stereo.set_orientation(orientation)
    }

    /// Sets the exposure (clamped to the bench's range); returns the value applied.
    pub fn set_stereo_exposure(&mut self, exposure: f64) -> Result<f64, StereoError> {
        self.stereo.set_exposure(exposure)
    }

    /// A stereo depth patch, or the exposure error of the moment.
    pub fn stereo_acquire(&mut self) -> Result<DepthPatch, StereoError> {
        let glare = self.faults.glare(self.time);
        let estimated = self.localiser.estimate(&self.pose, &mut self.stereo_rng);
        self.stereo.acquire(
            &self.world,
            &self.pose,
            &estimated,
            glare,
            self.time,
            &mut self.stereo_rng,
        )
    }

    /// A panoramic view of the ground around the rover (see
    /// [`StereoBench::acquire_panorama`]), or the exposure error of the moment.
    pub fn stereo_panorama(&mut self) -> Result<Vec<DepthPatch>, StereoError> {
        let glare = self.faults.glare(self.time);
        let estimated = self.localiser.estimate(&self.pose, &mut self.stereo_rng);
        self.stereo.acquire_panorama(
            &self.world,
            &self.pose,
            &estimated,
            glare,
            self.time,
            &mut self.stereo_rng,
        )
    }

    /// Whether an injected fault has killed `agent` by now.
    pub fn is_agent_killed(&self, agent: &str) -> bool {
        self.faults.is_agent_killed(agent, self.time)
    }

    /// Looks for the target in the stereo images (`detectTarget`): `Ok(None)` when it is
    /// not in view, the exposure error when there are no usable images.
    pub fn detect_target(&mut self) -> Result<Option<TargetObservation>, StereoError> {
        self.stereo.check_exposure(self.faults.glare(self.time))?;
        let Some(position) = self.target_position() else {
            return Ok(None);
        };
        let estimated = self.localiser.estimate(&self.pose, &mut self.target_rng);
        let fov = self.stereo.field_of_view();
        Ok(target::observe(
            &self.world,
            &fov,
            &self.pose,
            &estimated,
            &position,
            self.time,
            &mut self.target_rng,
        ))
    }

    /// Runs `3DPath` on the rover: the planner's choice, or `Path_not_found` (also while
    /// an injected fault says so).
    pub fn select_arc(
        &self,
        planner: &ArcPlanner,
        dtm: &Dtm,
        pose: &Pose,
        goal: &Point2<f64>,
    ) -> Result<MotionArc, PathError> {
        if self.faults.path_not_found(self.time) {
            return Err(PathError::NotFound);
        }
        planner.select(dtm, pose, goal)
    }

    pub fn controller(&self) -> &MotionController {
        &self.controller
    }

    /// Gives `Control` a velocity setpoint (renew it faster than the command timeout).
    pub fn command_velocity(&mut self, command: VelocityCommand) -> Result<(), ControlError> {
        self.controller.set_velocity(command, self.time)
    }

    /// Gives `Control` an arc to follow.
    pub fn follow_arc(&mut self, arc: MotionArc) -> Result<(), ControlError> {
        self.controller.follow_arc(arc)
    }

    pub fn stop(&mut self) {
        self.controller.stop();
    }

    /// Advances the world by `dt` seconds.
    pub fn step(&mut self, dt: f64) -> Result<StepReport, SimError> {
        if !(dt.is_finite() && (0.0..=MAX_STEP).contains(&dt)) {
            return Err(SimError::InvalidStep { dt });
        }
        let substeps = ((dt / MAX_SUBSTEP).ceil() as usize).max(1);
        let h = dt / substeps as f64;
        let mut events = Vec::new();
        for _ in 0..substeps {
            self.substep(h, &mut events);
        }
        events.extend(
            self.faults
                .transitions(self.faults_reported_until, self.time)
                .into_iter()
                .map(|transition| SimEvent::Fault {
                    time: self.time,
                    transition,
                }),
        );
        self.faults_reported_until = self.time;
        if !self.goal_reported && self.goal_reached() {
            self.goal_reported = true;
            events.push(SimEvent::GoalReached { time: self.time });
        }
        for event in &events {
            tracing::info!(time = self.time, event = ?event, "simulation event");
        }
        Ok(StepReport {
            time: self.time,
            pose: self.pose,
            events,
        })
    }

    fn substep(&mut self, h: f64, events: &mut Vec<SimEvent>) {
        if let Some(target) = &mut self.target {
            target.step(h);
        }
        let wanted = self.controller.setpoint(self.time);
        let zone = self.zone();
        let velocity = control::drive(&self.limits, zone, self.velocity, wanted, h);
        let next = self.pose.advanced(velocity.v, velocity.w, h);
        let moved = (next.position() - self.pose.position()).norm();
        let blocked = (moved > 1e-12)
            .then(|| {
                self.world
                    .collision_at(&next.position(), self.limits.radius, self.limits.max_slope)
            })
            .flatten();
        self.time += h;
        match blocked {
            Some(collision) => {
                self.velocity = VelocityCommand::STOP;
                self.controller.stop();
                let felt_before = self.in_contact.is_some_and(|at| {
                    geometry::wrap_angle(at.heading - self.pose.heading).abs() < NEW_CONTACT_TURN
                });
                if !felt_before {
                    self.contacts.push(Contact {
                        time: self.time,
                        pose: self.pose,
                        collision,
                    });
                    events.push(SimEvent::Collision {
                        time: self.time,
                        collision,
                        pose: self.pose,
                    });
                }
                self.in_contact = Some(self.pose);
            }
            None => {
                self.pose = next;
                self.velocity = velocity;
                self.odometer += moved;
                if moved > 1e-12 {
                    self.in_contact = None;
                }
                if self.controller.advance(moved) {
                    events.push(SimEvent::ArcCompleted { time: self.time });
                }
            }
        }
    }
}
