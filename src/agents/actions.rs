//! The actions of every agent of `specs/`, over the shared [`RoverState`].
//!
//! A long-running action does one step of its module's work per tick (see the parent
//! module) and returns only on a failure, reported as one of its agent's spec errors;
//! the recipe that called it cancels it when it ends. Short actions (rotate the bench,
//! clear the DTM, take a panoramic view) act at once.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use roar_runtime::{ActionContext, Failure};

use super::spec::{
    _2DMapActions, _2DMapContext, _2DMapError, _2DPathActions, _2DPathContext, _2DPathError,
    _3DMapActions, _3DMapContext, _3DMapError, _3DPathActions, _3DPathContext, _3DPathError,
    ControlActions, ControlContext, ControlError, Dist, Domain, Laser2DActions, Laser2DContext,
    Laser2DError, NavActions, NavContext, NavError, Orientation, Point, PosActions, PosContext,
    PosError, StereoActions, StereoContext, StereoError, TargetPosActions, TargetPosContext,
    TargetPosError, Terrain, TravmapActions, TravmapContext, TravmapError,
};
use super::{Rover, RoverState, Stamped};
use crate::sim::{BenchOrientation, LaserError, PathError, Pose, StereoError as BenchError, Zone};

/// Ticks without an arc before 3DPath reports `Path_not_found` (1 s).
const PATH_PATIENCE: u32 = 10;
/// Ticks the laser may stay down before laser2D gives up (10 s).
const LASER_PATIENCE: u32 = 100;
/// Consecutive unusable frames the adaptive exposure tolerates.
const EXPOSURE_PATIENCE: u32 = 5;
/// A planner output older than this many ticks is not followed any more.
const COMMAND_LIFETIME: u64 = 5;
/// The exposure of the bench in normal light.
const NOMINAL_EXPOSURE: f64 = 1.0;
/// The image level the exposure control aims at (the usable band is 0.4 to 1.6).
const TARGET_LEVEL: f64 = 1.0;

/// The user's side of every generated trait. Cheap to clone.
#[derive(Clone)]
pub struct FunctionalLayer {
    rover: Rover,
    /// How many `track_target` actions run now (targetPos's tracking), shared by every
    /// clone: pos's 2D strategy that gave the bench to the target watches it.
    tracking: Arc<AtomicUsize>,
}

/// Counts a running `track_target` for as long as it lives, cancelled or not.
struct Tracking(Arc<AtomicUsize>);

impl Tracking {
    fn start(count: &Arc<AtomicUsize>) -> Self {
        count.fetch_add(1, Ordering::SeqCst);
        Tracking(count.clone())
    }
}

impl Drop for Tracking {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

impl FunctionalLayer {
    pub fn new(rover: Rover) -> Self {
        FunctionalLayer {
            rover,
            tracking: Arc::default(),
        }
    }

    /// Runs `step` on the robot at every tick until it returns a result, saying at
    /// every step that the action is alive (a loop that stops stepping, its driver
    /// hung, is then cancelled by its agent's stall limit).
    async fn every_tick<T>(
        &self,
        ctx: &ActionContext,
        mut step: impl FnMut(&mut RoverState) -> Option<T>,
    ) -> T {
        loop {
            self.rover.next_tick().await;
            ctx.alive();
            if let Some(out) = step(&mut self.rover.lock()) {
                return out;
            }
        }
    }
}

/// A spec point on the ground plane.
pub fn point(x: f64, y: f64) -> Point {
    Point { x, y, z: 0.0 }
}

fn ground(p: &Point) -> nalgebra::Point2<f64> {
    nalgebra::Point2::new(p.x, p.y)
}

fn pose_point(pose: &Pose) -> Point {
    point(pose.x, pose.y)
}

pub fn terrain(zone: Zone) -> Terrain {
    match zone {
        Zone::Flat => Terrain::Flat,
        Zone::Rough => Terrain::Rough,
    }
}

/// A publication refused means the agent is going down: report it as `error`.
fn published<E>(r: Result<(), Failure>, error: E) -> Result<(), E> {
    r.map_err(|_| error)
}

/// The pure functions of the logic domain.
impl Domain for FunctionalLayer {
    fn distance(&self, a: Point, b: Point) -> Dist {
        Dist(((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt())
    }
}

impl FunctionalLayer {
    /// Publishes `pos::current` and `pos::mode` at every tick until the rover is within
    /// `within` of `goal`, or the mode is no longer `keep`.
    async fn localise(
        &self,
        ctx: &PosContext,
        goal: Point,
        within: Dist,
        keep: Option<Terrain>,
        until_untracked: bool,
    ) -> Result<bool, PosError> {
        let mut mode = None;
        let mut tracked_before = false;
        loop {
            self.rover.next_tick().await;
            ctx.alive();
            let (estimate, zone) = {
                let s = self.rover.lock();
                (s.estimate, terrain(s.mode))
            };
            let current = pose_point(&estimate);
            published(ctx.set_current(current).await, PosError::Lost)?;
            if mode != Some(zone) {
                mode = Some(zone);
                published(ctx.set_mode(zone).await, PosError::Lost)?;
            }
            if self.distance(goal, current) < within || keep.is_some_and(|k| k != zone) {
                return Ok(true);
            }
            if until_untracked {
                let tracked = self.tracking.load(Ordering::SeqCst) > 0;
                if tracked_before && !tracked {
                    return Ok(true);
                }
                tracked_before |= tracked;
            }
        }
    }
}

impl PosActions for FunctionalLayer {
    async fn localise_in(
        &self,
        ctx: PosContext,
        goal: Point,
        within: Dist,
        keep: Terrain,
    ) -> Result<bool, PosError> {
        self.localise(&ctx, goal, within, Some(keep), false).await
    }

    async fn localise_to(
        &self,
        ctx: PosContext,
        goal: Point,
        within: Dist,
    ) -> Result<bool, PosError> {
        self.localise(&ctx, goal, within, None, false).await
    }

    async fn localise_giving_way(
        &self,
        ctx: PosContext,
        goal: Point,
        within: Dist,
    ) -> Result<bool, PosError> {
        self.localise(&ctx, goal, within, None, true).await
    }
}

impl NavActions for FunctionalLayer {
    /// `Nav`: the mode of the corridor towards the goal, from the traversability map.
    async fn select_mode(&self, ctx: NavContext) -> Result<bool, NavError> {
        let mut mode = None;
        loop {
            self.rover.next_tick().await;
            ctx.alive();
            let zone = {
                let mut s = self.rover.lock();
                let goal = s.sim.world().goal;
                let estimate = s.estimate;
                let state = &mut *s;
                let decision = state.nav.select(&state.travmap, &estimate, &goal);
                state.mode = decision.zone;
                decision.zone
            };
            if mode != Some(zone) {
                mode = Some(zone);
                published(ctx.set_mode(terrain(zone)).await, NavError::NoMap)?;
            }
        }
    }
}

/// The newest depth patch not seen yet by a consumer that saw `seen`.
fn new_depth(s: &RoverState, seen: &mut u64) -> Option<crate::sim::DepthPatch> {
    let d = s.depth.as_ref().filter(|d| d.tick > *seen)?;
    *seen = d.tick;
    Some(d.value.clone())
}

impl TravmapActions for FunctionalLayer {
    async fn merge_travmap(&self, ctx: TravmapContext) -> Result<bool, TravmapError> {
        let mut seen = 0;
        self.every_tick(&ctx, |s| {
            if let Some(patch) = new_depth(s, &mut seen) {
                s.travmap.merge(&patch);
            }
            None
        })
        .await
    }

    async fn keep_travmap(&self, _ctx: TravmapContext) -> Result<bool, TravmapError> {
        std::future::pending().await
    }
}

impl _3DMapActions for FunctionalLayer {
    async fn clear_dtm(&self, _ctx: _3DMapContext) -> Result<bool, _3DMapError> {
        self.rover.lock().dtm.clear();
        Ok(true)
    }

    async fn panorama(&self, _ctx: _3DMapContext) -> Result<Point, _3DMapError> {
        let mut s = self.rover.lock();
        let patches = s.sim.stereo_panorama().map_err(|_| _3DMapError::NoData)?;
        for patch in &patches {
            s.dtm.merge(patch);
            s.travmap.merge(patch);
        }
        Ok(pose_point(&s.estimate))
    }

    async fn merge_dtm(&self, ctx: _3DMapContext) -> Result<bool, _3DMapError> {
        let mut seen = 0;
        self.every_tick(&ctx, |s| {
            if let Some(patch) = new_depth(s, &mut seen)
                && !s.bench_on_target
            {
                s.dtm.merge(&patch);
            }
            None
        })
        .await
    }
}

impl _3DPathActions for FunctionalLayer {
    /// `3DPath`: an arc towards the goal at every tick; `Path_not_found` after a second
    /// without one.
    async fn select_arcs(&self, ctx: _3DPathContext, towards: Point) -> Result<bool, _3DPathError> {
        let goal = ground(&towards);
        let mut misses = 0;
        self.every_tick(&ctx, |s| {
            match s.sim.select_arc(&s.planner, &s.dtm, &s.estimate, &goal) {
                Ok(arc) => {
                    misses = 0;
                    s.arc = Some(Stamped {
                        tick: s.tick,
                        value: arc,
                    });
                }
                Err(PathError::NotFound) => {
                    misses += 1;
                    s.arc = None;
                    if misses >= PATH_PATIENCE {
                        return Some(Err(_3DPathError::PathNotFound));
                    }
                }
            }
            None
        })
        .await
    }
}

/// Folds the contacts since the `felt` first into the segment map, at the pose the
/// rover thinks it is at (it stopped there: the estimate of the moment is the stop's).
fn merge_new_contacts(s: &mut RoverState, felt: &mut usize) {
    let state = &mut *s;
    for contact in state.sim.contacts().get(*felt..).unwrap_or_default() {
        state.segments.merge_contact(&state.estimate, contact.time);
    }
    *felt = state.sim.contacts().len();
}

impl FunctionalLayer {
    /// How many contacts the simulator has reported so far: a map starts from there.
    fn contacts_so_far(&self) -> usize {
        self.rover.lock().sim.contacts().len()
    }
}

impl _2DMapActions for FunctionalLayer {
    async fn merge_depth_segments(&self, ctx: _2DMapContext) -> Result<bool, _2DMapError> {
        let mut seen = 0;
        let mut felt = self.contacts_so_far();
        self.every_tick(&ctx, |s| {
            merge_new_contacts(s, &mut felt);
            if let Some(patch) = new_depth(s, &mut seen)
                && !s.bench_on_target
            {
                s.segments.merge_depth(&patch);
            }
            None
        })
        .await
    }

    async fn merge_scan_segments(&self, ctx: _2DMapContext) -> Result<bool, _2DMapError> {
        let mut seen = 0;
        let mut felt = self.contacts_so_far();
        self.every_tick(&ctx, |s| {
            merge_new_contacts(s, &mut felt);
            if let Some(scan) = s.scan.as_ref().filter(|d| d.tick > seen) {
                seen = scan.tick;
                let scan = scan.value.clone();
                s.segments.merge_scan(&scan);
            }
            None
        })
        .await
    }
}

impl _2DPathActions for FunctionalLayer {
    /// `Avoid`: a velocity command towards the goal over the segment map, every tick.
    async fn avoid(&self, ctx: _2DPathContext, towards: Point) -> Result<bool, _2DPathError> {
        let goal = ground(&towards);
        self.every_tick(&ctx, |s| {
            let command = s.avoid.command(&s.segments, &s.estimate, &goal);
            s.command = Some(Stamped {
                tick: s.tick,
                value: command,
            });
            None
        })
        .await
    }
}

impl ControlActions for FunctionalLayer {
    async fn follow_arcs(&self, ctx: ControlContext) -> Result<bool, ControlError> {
        let mut applied = 0;
        self.every_tick(&ctx, |s| {
            match s.arc.clone() {
                Some(arc) if arc.tick > applied => {
                    applied = arc.tick;
                    if s.sim.follow_arc(arc.value).is_err() {
                        s.sim.stop();
                    }
                }
                Some(arc) if s.tick <= arc.tick + COMMAND_LIFETIME => {}
                _ => s.sim.stop(),
            }
            None
        })
        .await
    }

    async fn follow_avoidance(&self, ctx: ControlContext) -> Result<bool, ControlError> {
        self.every_tick(&ctx, |s| {
            match s.command {
                Some(Stamped { tick, value }) if s.tick <= tick + COMMAND_LIFETIME => {
                    if s.sim.command_velocity(value).is_err() {
                        s.sim.stop();
                    }
                }
                _ => s.sim.stop(),
            }
            None
        })
        .await
    }

    async fn halt(&self, _ctx: ControlContext) -> Result<bool, ControlError> {
        self.rover.lock().sim.stop();
        Ok(true)
    }
}

/// Where the bench should look to see the target: the tracker's estimate, else where
/// the operator designated it.
fn target_pan(s: &RoverState) -> Option<f64> {
    let time = s.sim.time();
    s.tracker
        .pan_for(&s.estimate, time)
        .ok()
        .or_else(|| s.designated_target.map(|t| s.estimate.bearing_to(&t)))
}

impl StereoActions for FunctionalLayer {
    async fn rotate(&self, _ctx: StereoContext, towards: Orientation) -> Result<bool, StereoError> {
        let mut s = self.rover.lock();
        let orientation = match towards {
            Orientation::Forward => BenchOrientation::ForwardDown,
            Orientation::Target => BenchOrientation::Towards {
                pan: target_pan(&s).unwrap_or(0.0),
            },
        };
        s.bench_on_target = towards == Orientation::Target;
        s.sim
            .set_stereo_orientation(orientation)
            .map_err(|_| StereoError::BenchStuck)?;
        Ok(true)
    }

    /// Depth at every tick. Fixed exposure fails on the first unusable frame;
    /// `adaptive` exposure re-aims at every frame and fails only when it cannot keep up.
    async fn acquire(&self, ctx: StereoContext, adaptive: bool) -> Result<bool, StereoError> {
        if !adaptive {
            let mut s = self.rover.lock();
            s.sim
                .set_stereo_exposure(NOMINAL_EXPOSURE)
                .map_err(|_| StereoError::BenchStuck)?;
        }
        let mut unusable = 0;
        self.every_tick(&ctx, |s| {
            if s.bench_on_target
                && let Some(pan) = target_pan(s)
            {
                // A non-finite pan is refused and the bench keeps its orientation.
                let _ = s
                    .sim
                    .set_stereo_orientation(BenchOrientation::Towards { pan });
            }
            match s.sim.stereo_acquire() {
                Ok(patch) => {
                    unusable = 0;
                    s.depth = Some(Stamped {
                        tick: s.tick,
                        value: patch,
                    });
                    None
                }
                Err(e) if adaptive => {
                    unusable += 1;
                    re_aim_exposure(s, &e);
                    (unusable >= EXPOSURE_PATIENCE).then(|| Err(exposure_error(&e)))
                }
                Err(e) => Some(Err(exposure_error(&e))),
            }
        })
        .await
    }

    /// Aims the exposure at the light of the moment over a few frames.
    async fn expose(&self, ctx: StereoContext) -> Result<f64, StereoError> {
        let mut attempts = 0;
        self.every_tick(&ctx, |s| match s.sim.stereo_acquire() {
            Ok(_) => Some(Ok(s.sim.stereo().exposure())),
            Err(e) => {
                attempts += 1;
                re_aim_exposure(s, &e);
                (attempts >= EXPOSURE_PATIENCE).then(|| Err(exposure_error(&e)))
            }
        })
        .await
    }
}

fn exposure_error(e: &BenchError) -> StereoError {
    match e {
        BenchError::OverExposed { .. } => StereoError::Overexposed,
        BenchError::UnderExposed { .. } => StereoError::Underexposed,
        BenchError::InvalidSetting => StereoError::BenchStuck,
    }
}

/// The exposure that brings the last frame's level to [`TARGET_LEVEL`].
fn re_aim_exposure(s: &mut RoverState, e: &BenchError) {
    let level = match e {
        BenchError::OverExposed { level } | BenchError::UnderExposed { level } => *level,
        BenchError::InvalidSetting => return,
    };
    let exposure = s.sim.stereo().exposure();
    if level.is_finite() && level > 0.0 {
        // Clamped to the bench's range by the simulator.
        let _ = s.sim.set_stereo_exposure(exposure * TARGET_LEVEL / level);
    }
}

impl Laser2DActions for FunctionalLayer {
    /// Scans at every tick. While the device is down it reports `scanning == false`
    /// (a temporary failure for whoever ensured it) and waits for it to come back.
    async fn sweep(&self, ctx: Laser2DContext) -> Result<bool, Laser2DError> {
        let (mut down_for, mut scanning) = (0, true);
        loop {
            self.rover.next_tick().await;
            ctx.alive();
            let up = {
                let mut s = self.rover.lock();
                match s.sim.laser_scan() {
                    Ok(scan) => {
                        s.scan = Some(Stamped {
                            tick: s.tick,
                            value: scan,
                        });
                        true
                    }
                    Err(LaserError::Down) => false,
                }
            };
            down_for = if up { 0 } else { down_for + 1 };
            if down_for >= LASER_PATIENCE {
                return Err(Laser2DError::Down);
            }
            if up != scanning {
                scanning = up;
                published(ctx.set_scanning(up).await, Laser2DError::Down)?;
            }
        }
    }
}

impl TargetPosActions for FunctionalLayer {
    /// `detectTarget` and `trackTarget`: folds every detection into the tracker and
    /// publishes the estimate.
    async fn track_target(&self, ctx: TargetPosContext) -> Result<bool, TargetPosError> {
        let _tracking = Tracking::start(&self.tracking);
        loop {
            self.rover.next_tick().await;
            ctx.alive();
            let estimate = {
                let mut s = self.rover.lock();
                match s.sim.detect_target() {
                    Ok(Some(obs)) => {
                        s.tracker.update(&obs);
                        let time = s.sim.time();
                        s.tracker.estimate_at(time).ok()
                    }
                    _ => None,
                }
            };
            if let Some(p) = estimate {
                published(
                    ctx.set_estimate(point(p.x, p.y)).await,
                    TargetPosError::TargetLost,
                )?;
            }
        }
    }
}
