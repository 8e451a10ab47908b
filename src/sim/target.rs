//! The target (the paper's `detectTarget` and `trackTarget`).
//!
//! Model. The target is a point-like beacon, 1 m tall, standing still or drifting at a
//! constant slow velocity inside a rectangle (it bounces off the edges). The stereo
//! bench detects it when it lies in the bench's current field of view with a clear line
//! of sight (rocks occlude it) and the images are correctly exposed; an observation is
//! a noisy range and bearing. The tracker is an alpha–beta filter over those
//! observations, and tells the bench where to pan to keep the target in view.
//!
//! Why it is good enough: what the supervision layer must handle is that tracking
//! *needs the stereo bench pointed at the target*, which conflicts with forward-down
//! navigation. Detection that depends on the bench's orientation and a tracker that
//! loses the target without observations reproduce exactly that. The target is not an
//! obstacle (it is a visual landmark); appearance is not modelled.

use super::geometry::Pose;
use super::random::{self, SimRng};
use super::sensors::FieldOfView;
use super::world::{Rect, World};
use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};
use std::fmt;

/// How a target starts and moves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetSpec {
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    /// The rectangle a moving target stays in; `None` lets it drift freely.
    pub region: Option<Rect>,
}

impl TargetSpec {
    pub fn fixed(at: Point2<f64>) -> Self {
        Self {
            x: at.x,
            y: at.y,
            vx: 0.0,
            vy: 0.0,
            region: None,
        }
    }

    pub fn moving(at: Point2<f64>, velocity: Vector2<f64>, region: Rect) -> Self {
        Self {
            x: at.x,
            y: at.y,
            vx: velocity.x,
            vy: velocity.y,
            region: Some(region),
        }
    }
}

/// The target's true state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    position: Point2<f64>,
    velocity: Vector2<f64>,
    region: Option<Rect>,
}

impl Target {
    pub fn new(spec: &TargetSpec) -> Self {
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        Self {
            position: Point2::new(finite(spec.x), finite(spec.y)),
            velocity: Vector2::new(finite(spec.vx), finite(spec.vy)),
            region: spec.region,
        }
    }

    pub fn position(&self) -> Point2<f64> {
        self.position
    }

    /// Moves the target for `dt` seconds, bouncing off its region's edges.
    pub fn step(&mut self, dt: f64) {
        self.position += self.velocity * dt;
        if let Some(r) = self.region {
            bounce(&mut self.position.x, &mut self.velocity.x, r.min_x, r.max_x);
            bounce(&mut self.position.y, &mut self.velocity.y, r.min_y, r.max_y);
        }
    }
}

fn bounce(pos: &mut f64, vel: &mut f64, lo: f64, hi: f64) {
    if *pos < lo {
        *pos = (2.0 * lo - *pos).min(hi);
        *vel = vel.abs();
    } else if *pos > hi {
        *pos = (2.0 * hi - *pos).max(lo);
        *vel = -vel.abs();
    }
}

/// One detection of the target by the stereo bench.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetObservation {
    pub time: f64,
    /// Measured distance from the rover, m.
    pub range: f64,
    /// Measured bearing relative to the rover's heading, rad.
    pub bearing: f64,
    /// The target's position in the world, from the measurement and the rover's pose
    /// estimate.
    pub x: f64,
    pub y: f64,
}

impl TargetObservation {
    pub fn position(&self) -> Point2<f64> {
        Point2::new(self.x, self.y)
    }
}

/// Range noise grows with distance, as stereo depth does.
const RANGE_SIGMA_PER_M: f64 = 0.01;
const BEARING_SIGMA: f64 = 0.005;

/// Looks for the target at `target` from the rover at `true_pose` (the truth decides
/// visibility) and reports it relative to `estimated_pose` (what the rover believes).
pub fn observe(
    world: &World,
    fov: &FieldOfView,
    true_pose: &Pose,
    estimated_pose: &Pose,
    target: &Point2<f64>,
    time: f64,
    rng: &mut SimRng,
) -> Option<TargetObservation> {
    if !fov.contains(true_pose, target) {
        return None;
    }
    let offset = target - true_pose.position();
    let range = offset.norm();
    let dir = offset / range.max(1e-9);
    let occluded = world.ray_cast(&true_pose.position(), &dir, range).is_some();
    if occluded {
        return None;
    }
    let range = range + random::gaussian(rng, RANGE_SIGMA_PER_M * range);
    let bearing = true_pose.bearing_to(target) + random::gaussian(rng, BEARING_SIGMA);
    let at = estimated_pose.project(range, bearing);
    Some(TargetObservation {
        time,
        range,
        bearing,
        x: at.x,
        y: at.y,
    })
}

/// Why the tracker has no position to give.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TrackError {
    /// Never observed since the last reset.
    NoTrack,
    /// No observation for too long: the estimate is no longer trusted.
    Lost { last_seen: f64 },
}

impl fmt::Display for TrackError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrackError::NoTrack => write!(f, "the target has not been detected"),
            TrackError::Lost { last_seen } => {
                write!(f, "target lost (last seen at t={last_seen:.1} s)")
            }
        }
    }
}

impl std::error::Error for TrackError {}

#[derive(Clone, Copy, Debug, PartialEq)]
struct TrackState {
    position: Point2<f64>,
    velocity: Vector2<f64>,
    time: f64,
}

/// An alpha–beta filter on the target's position (`trackTarget`).
#[derive(Clone, Debug, PartialEq)]
pub struct TargetTracker {
    state: Option<TrackState>,
    alpha: f64,
    beta: f64,
    /// Seconds without observation after which the track is lost.
    pub lost_after: f64,
}

impl Default for TargetTracker {
    fn default() -> Self {
        Self {
            state: None,
            alpha: 0.5,
            beta: 0.1,
            lost_after: 3.0,
        }
    }
}

impl TargetTracker {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Folds an observation into the estimate; stale or non-finite ones are ignored.
    pub fn update(&mut self, obs: &TargetObservation) {
        let z = obs.position();
        if !(z.x.is_finite() && z.y.is_finite() && obs.time.is_finite()) {
            return;
        }
        self.state = Some(match self.state {
            None => TrackState {
                position: z,
                velocity: Vector2::zeros(),
                time: obs.time,
            },
            Some(s) if obs.time - s.time > self.lost_after => TrackState {
                position: z,
                velocity: Vector2::zeros(),
                time: obs.time,
            },
            Some(s) => {
                let dt = obs.time - s.time;
                if dt <= 1e-6 {
                    return;
                }
                let predicted = s.position + s.velocity * dt;
                let residual = z - predicted;
                TrackState {
                    position: predicted + residual * self.alpha,
                    velocity: s.velocity + residual * (self.beta / dt),
                    time: obs.time,
                }
            }
        });
    }

    /// The predicted target position at `time`.
    pub fn estimate_at(&self, time: f64) -> Result<Point2<f64>, TrackError> {
        let s = self.state.ok_or(TrackError::NoTrack)?;
        if time - s.time > self.lost_after {
            return Err(TrackError::Lost { last_seen: s.time });
        }
        Ok(s.position + s.velocity * (time - s.time).max(0.0))
    }

    /// The bench pan angle (relative to the rover's heading) that centres the target.
    pub fn pan_for(&self, pose: &Pose, time: f64) -> Result<f64, TrackError> {
        Ok(pose.bearing_to(&self.estimate_at(time)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_moving_target_stays_in_its_region() {
        let region = Rect::new(0.0, 0.0, 2.0, 2.0);
        let mut t = Target::new(&TargetSpec::moving(
            Point2::new(1.0, 1.0),
            Vector2::new(0.7, 0.3),
            region,
        ));
        for _ in 0..1000 {
            t.step(0.1);
            assert!(region.contains(&t.position()), "{:?}", t.position());
        }
    }

    #[test]
    fn tracker_converges_on_a_drifting_target_and_loses_it_without_data() {
        let mut tracker = TargetTracker::new();
        assert_eq!(tracker.estimate_at(0.0), Err(TrackError::NoTrack));
        for i in 0..50 {
            let t = i as f64 * 0.1;
            let obs = TargetObservation {
                time: t,
                range: 0.0,
                bearing: 0.0,
                x: 5.0 + 0.2 * t,
                y: 3.0,
            };
            tracker.update(&obs);
        }
        let p = tracker.estimate_at(5.0).expect("tracked");
        assert!(
            (p.x - 6.0).abs() < 0.05 && (p.y - 3.0).abs() < 1e-9,
            "{p:?}"
        );
        let pan = tracker
            .pan_for(&Pose::new(6.0, 0.0, 0.0), 5.0)
            .expect("tracked");
        assert!((pan - std::f64::consts::FRAC_PI_2).abs() < 0.02);
        assert_eq!(
            tracker.estimate_at(9.0),
            Err(TrackError::Lost { last_seen: 4.9 })
        );
    }
}
