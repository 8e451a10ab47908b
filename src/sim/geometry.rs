//! Planar geometry shared by every module of the simulator: poses, circular arcs,
//! segments and ray casting.
//!
//! The rover lives in a 2.5D world (a height field plus rocks), so nearly all reasoning
//! is planar; heights are looked up where needed. The types that cross the API
//! boundary (poses, arcs) are plain serialisable structs with `f64` fields, and
//! nalgebra points and vectors are used for the computations themselves (nalgebra is
//! built without its serde feature).

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Wraps an angle into `(-π, π]`; a non-finite angle becomes 0 so that a bad input
/// cannot poison a pose.
pub fn wrap_angle(angle: f64) -> f64 {
    if !angle.is_finite() {
        return 0.0;
    }
    let wrapped = angle.rem_euclid(TAU);
    if wrapped > PI { wrapped - TAU } else { wrapped }
}

/// The rover's (or a sensor's) position and heading in the world frame: x east, y
/// north, heading counter-clockwise from +x, in radians within `(-π, π]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub heading: f64,
}

impl Pose {
    pub fn new(x: f64, y: f64, heading: f64) -> Self {
        Self {
            x,
            y,
            heading: wrap_angle(heading),
        }
    }

    pub fn position(&self) -> Point2<f64> {
        Point2::new(self.x, self.y)
    }

    /// The unit vector the rover faces.
    pub fn direction(&self) -> Vector2<f64> {
        Vector2::new(self.heading.cos(), self.heading.sin())
    }

    pub fn distance_to(&self, point: &Point2<f64>) -> f64 {
        // Scalar arithmetic here and below: these run in every inner loop, and
        // nalgebra's operators are not inlined in debug builds (the tests' profile).
        (point.x - self.x).hypot(point.y - self.y)
    }

    /// Bearing of `point` relative to the heading, in `(-π, π]` (positive: to the left).
    pub fn bearing_to(&self, point: &Point2<f64>) -> f64 {
        wrap_angle((point.y - self.y).atan2(point.x - self.x) - self.heading)
    }

    /// The world point at `range` along the relative bearing `bearing`.
    pub fn project(&self, range: f64, bearing: f64) -> Point2<f64> {
        let a = self.heading + bearing;
        Point2::new(self.x + range * a.cos(), self.y + range * a.sin())
    }

    /// The pose after driving at speed `v` and turn rate `w` for `dt` seconds: exact
    /// integration of the unicycle model (a circular arc, or a segment when `w` is 0).
    pub fn advanced(&self, v: f64, w: f64, dt: f64) -> Pose {
        let dtheta = w * dt;
        let (x, y) = if w.abs() < 1e-9 {
            (
                self.x + v * dt * self.heading.cos(),
                self.y + v * dt * self.heading.sin(),
            )
        } else {
            let r = v / w;
            let h1 = self.heading + dtheta;
            (
                self.x + r * (h1.sin() - self.heading.sin()),
                self.y - r * (h1.cos() - self.heading.cos()),
            )
        };
        Pose::new(x, y, self.heading + dtheta)
    }
}

/// An elementary trajectory: drive at `speed` along a circle of signed `curvature`
/// (1/m, positive turns left, 0 is straight) for `length` metres. This is what the
/// paper's `3DPath` selects and what `Control` follows; `Avoid` reasons on the same
/// arcs so both navigation modes share one vocabulary.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotionArc {
    pub speed: f64,
    pub curvature: f64,
    pub length: f64,
}

impl MotionArc {
    /// The turn rate that goes with the arc's speed.
    pub fn turn_rate(&self) -> f64 {
        self.speed * self.curvature
    }

    /// The poses along the arc from `start`, every `step` metres, the end included
    /// (the start itself excluded).
    pub fn poses(&self, start: Pose, step: f64) -> impl Iterator<Item = Pose> + use<> {
        let step = if step.is_finite() && step > 1e-3 {
            step
        } else {
            0.25
        };
        let length = if self.length.is_finite() {
            self.length.max(0.0)
        } else {
            0.0
        };
        let count = (length / step).ceil() as usize;
        let curvature = self.curvature;
        (1..=count).map(move |i| {
            let s = (i as f64 * step).min(length);
            // Driving at unit speed for `s` seconds covers `s` metres of the arc.
            start.advanced(1.0, curvature, s)
        })
    }
}

/// A speed and a turn rate: the command `Avoid` produces and `Control` executes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VelocityCommand {
    /// Forward speed, m/s.
    pub v: f64,
    /// Turn rate, rad/s, positive to the left.
    pub w: f64,
}

impl VelocityCommand {
    pub const STOP: VelocityCommand = VelocityCommand { v: 0.0, w: 0.0 };

    pub fn new(v: f64, w: f64) -> Self {
        Self { v, w }
    }

    pub fn is_finite(&self) -> bool {
        self.v.is_finite() && self.w.is_finite()
    }
}

/// A straight segment of the plane (an obstacle edge of the 2D map, a polygon side).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub a: Point2<f64>,
    pub b: Point2<f64>,
}

impl Segment {
    pub fn new(a: Point2<f64>, b: Point2<f64>) -> Self {
        Self { a, b }
    }

    pub fn length(&self) -> f64 {
        (self.b - self.a).norm()
    }

    pub fn midpoint(&self) -> Point2<f64> {
        Point2::from((self.a.coords + self.b.coords) * 0.5)
    }

    /// Euclidean distance from `p` to the closest point of the segment.
    pub fn distance_to(&self, p: &Point2<f64>) -> f64 {
        let c = self.closest_point(p);
        (p.x - c.x).hypot(p.y - c.y)
    }

    /// The point of the segment nearest to `p`.
    pub fn closest_point(&self, p: &Point2<f64>) -> Point2<f64> {
        let (abx, aby) = (self.b.x - self.a.x, self.b.y - self.a.y);
        let (apx, apy) = (p.x - self.a.x, p.y - self.a.y);
        let len2 = abx * abx + aby * aby;
        let t = if len2 < 1e-18 {
            0.0
        } else {
            ((apx * abx + apy * aby) / len2).clamp(0.0, 1.0)
        };
        Point2::new(self.a.x + abx * t, self.a.y + aby * t)
    }

    /// Distance along the ray `origin + t·dir` (`dir` a unit vector) to the segment,
    /// if the ray crosses it.
    pub fn ray_hit(&self, origin: &Point2<f64>, dir: &Vector2<f64>) -> Option<f64> {
        let (ex, ey) = (self.b.x - self.a.x, self.b.y - self.a.y);
        let denom = dir.x * ey - dir.y * ex;
        if denom.abs() < 1e-12 {
            return None;
        }
        let (aox, aoy) = (self.a.x - origin.x, self.a.y - origin.y);
        let t = (aox * ey - aoy * ex) / denom;
        let u = (aox * dir.y - aoy * dir.x) / denom;
        (t >= 0.0 && (0.0..=1.0).contains(&u)).then_some(t)
    }
}

/// The z component of the cross product of two plane vectors.
pub fn cross(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Distance along the ray `origin + t·dir` (`dir` a unit vector) to the circle, if the
/// ray meets it; a ray starting inside hits at 0.
pub fn ray_circle_hit(
    origin: &Point2<f64>,
    dir: &Vector2<f64>,
    center: &Point2<f64>,
    radius: f64,
) -> Option<f64> {
    let (ocx, ocy) = (origin.x - center.x, origin.y - center.y);
    let c = ocx * ocx + ocy * ocy - radius * radius;
    if c <= 0.0 {
        return Some(0.0);
    }
    let b = ocx * dir.x + ocy * dir.y;
    let disc = b * b - c;
    if disc < 0.0 || b > 0.0 {
        return None;
    }
    Some(-b - disc.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_wrap_into_half_open_interval() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-12);
        assert_eq!(wrap_angle(f64::NAN), 0.0);
    }

    #[test]
    fn unicycle_quarter_circle_ends_where_geometry_says() {
        // Radius 2 m, quarter turn to the left from the origin facing +x.
        let end = Pose::new(0.0, 0.0, 0.0).advanced(1.0, 0.5, PI);
        assert!((end.x - 2.0).abs() < 1e-9 && (end.y - 2.0).abs() < 1e-9);
        assert!((end.heading - PI / 2.0).abs() < 1e-9);
    }

    #[test]
    fn arc_samples_cover_its_length() {
        let arc = MotionArc {
            speed: 0.5,
            curvature: 0.0,
            length: 1.0,
        };
        let poses: Vec<Pose> = arc.poses(Pose::new(1.0, 1.0, 0.0), 0.25).collect();
        assert_eq!(poses.len(), 4);
        assert!((poses[3].x - 2.0).abs() < 1e-12);
    }

    #[test]
    fn rays_hit_segments_and_circles_at_the_right_distance() {
        let origin = Point2::new(0.0, 0.0);
        let dir = Vector2::new(1.0, 0.0);
        let wall = Segment::new(Point2::new(3.0, -1.0), Point2::new(3.0, 1.0));
        assert!((wall.ray_hit(&origin, &dir).unwrap_or(f64::NAN) - 3.0).abs() < 1e-12);
        assert_eq!(wall.ray_hit(&origin, &-dir), None);
        let hit = ray_circle_hit(&origin, &dir, &Point2::new(5.0, 0.0), 1.0);
        assert!((hit.unwrap_or(f64::NAN) - 4.0).abs() < 1e-12);
        assert_eq!(
            ray_circle_hit(&origin, &-dir, &Point2::new(5.0, 0.0), 1.0),
            None
        );
        assert!((wall.distance_to(&Point2::new(4.0, 3.0)) - 5f64.sqrt()).abs() < 1e-12);
    }
}
