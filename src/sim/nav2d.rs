//! 2D navigation: the obstacle map of segments (`Segs`, the `2DMap` agent) and
//! reactive obstacle avoidance (`Avoid`, the `2DPath` agent).
//!
//! Model. A scan (from the laser, or a pseudo-scan of the obstacles in a stereo depth
//! patch) is cut into clusters of consecutive hits and each cluster is fitted with
//! segments by split-and-merge. The map keeps segments in the world frame; merging a
//! scan first forgets the old segments the scan could see (they are either observed
//! again or gone), so the map stays small and follows the world, and segments that
//! drop out of view are kept for a while (`max_age`) so the rover remembers the rock
//! beside it while turning. Obstacles the rover *felt* (its safety stopped it against a
//! slope the laser sweeps over, see [`super::Contact`]) are kept apart: no scan can
//! show them gone, so they stay until they age out (`felt_max_age`) or the map is
//! cleared, as a costmap's bumper layer keeps its hits. `Avoid` scores arcs of a fan by progress towards the goal
//! and clearance from the segments, in the spirit of the dynamic window approach.
//!
//! Why it is good enough: it is a working 2D loop (the rover reaches goals among
//! rocks), cheap enough to run at 10 Hz in a debug build, and blind to what the paper's
//! 2D mode is blind to (terrain relief) until it bumps into it. It has no global planner: dead ends larger
//! than the rocks of the preset worlds can trap it, which the supervision layer may
//! then see as a navigation failure.

use super::geometry::{MotionArc, Pose, Segment, VelocityCommand};
use super::sensors::{DepthPatch, LaserScan};
use nalgebra::Point2;
use std::f64::consts::PI;

/// A segment of the map and when it was last observed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MappedSegment {
    pub segment: Segment,
    pub observed_at: f64,
}

/// Maximum distance of a hit from the segment fitted through its cluster.
const FIT_TOLERANCE: f64 = 0.06;
/// Half the width of the obstacle a contact leaves in the map. The safety stops the
/// rover when its centre would enter the steep place, so the obstacle stands for the
/// place ahead of the centre, which `Avoid` keeps its body clear of: a wide one would
/// close the gaps between mounds that the rover can drive through.
const FELT_HALF_WIDTH: f64 = 0.2;
/// How far ahead of the rover's centre a felt obstacle is placed: where its centre
/// stopped, plus its body's radius (`Avoid` keeps the body clear of obstacles).
const FELT_AHEAD: f64 = 0.45;

/// Stereo points this much above the ground nearer in their column are obstacles.
const STEREO_OBSTACLE_HEIGHT: f64 = 0.25;

/// Cuts the hits of a scan into segments.
pub fn extract_segments(scan: &LaserScan) -> Vec<Segment> {
    let mut segments = Vec::new();
    let mut cluster: Vec<Point2<f64>> = Vec::new();
    let mut last: Option<(usize, Point2<f64>, f64)> = None;
    for (beam, p) in scan.hits() {
        let range = scan.ranges[beam];
        if let Some((last_beam, last_p, last_range)) = last {
            // Neighbouring beams diverge with range: allow for that spacing.
            let gap = 0.3_f64.max(3.0 * last_range.max(range) * scan.angle_step.abs());
            if beam != last_beam + 1 || (p - last_p).norm() > gap {
                fit_cluster(&cluster, &mut segments);
                cluster.clear();
            }
        }
        cluster.push(p);
        last = Some((beam, p, range));
    }
    fit_cluster(&cluster, &mut segments);
    segments
}

/// Split-and-merge (iterative end-point fit) of an ordered run of points.
fn fit_cluster(points: &[Point2<f64>], out: &mut Vec<Segment>) {
    match points {
        [] => {}
        [p] => out.push(Segment::new(*p, *p)),
        _ => {
            let mut stack = vec![(0, points.len() - 1)];
            let mut pieces = Vec::new();
            while let Some((i, j)) = stack.pop() {
                let chord = Segment::new(points[i], points[j]);
                let worst = (i + 1..j)
                    .map(|k| (k, chord.distance_to(&points[k])))
                    .max_by(|a, b| a.1.total_cmp(&b.1));
                match worst {
                    Some((k, d)) if d > FIT_TOLERANCE => {
                        stack.push((k, j));
                        stack.push((i, k));
                    }
                    _ => pieces.push(chord),
                }
            }
            out.extend(pieces);
        }
    }
}

/// The 2D obstacle map.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentMap {
    segments: Vec<MappedSegment>,
    /// Obstacles felt by contact (see the module documentation).
    felt: Vec<MappedSegment>,
    last_merged: Option<Pose>,
    /// Segments not observed for this long are forgotten, s.
    pub max_age: f64,
    /// Segments farther than this from the last merge are forgotten, m.
    pub radius: f64,
    /// Felt obstacles are forgotten after this long, s.
    pub felt_max_age: f64,
}

impl Default for SegmentMap {
    fn default() -> Self {
        Self {
            segments: Vec::new(),
            felt: Vec::new(),
            last_merged: None,
            max_age: 20.0,
            radius: 25.0,
            felt_max_age: 120.0,
        }
    }
}

impl SegmentMap {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn clear(&mut self) {
        self.segments.clear();
        self.felt.clear();
        self.last_merged = None;
    }

    /// True when nothing was merged since the last clear (an empty but merged map, on
    /// open ground, is not empty in this sense).
    pub fn is_empty(&self) -> bool {
        self.last_merged.is_none()
    }

    /// Where the rover was at the last merge (the paper's `lastMerged`).
    pub fn last_merged(&self) -> Option<Pose> {
        self.last_merged
    }

    /// The segments seen by the sensors.
    pub fn segments(&self) -> &[MappedSegment] {
        &self.segments
    }

    /// The obstacles felt by contact.
    pub fn felt(&self) -> &[MappedSegment] {
        &self.felt
    }

    fn all(&self) -> impl Iterator<Item = &Segment> {
        self.segments.iter().chain(&self.felt).map(|s| &s.segment)
    }

    /// Records an obstacle felt at `time` right ahead of `pose` (where the rover thinks
    /// it is when its safety stopped it): a segment across its heading at its front.
    pub fn merge_contact(&mut self, pose: &Pose, time: f64) {
        let (sin, cos) = pose.heading.sin_cos();
        let (ahead, across) = (
            nalgebra::Vector2::new(cos, sin),
            nalgebra::Vector2::new(-sin, cos),
        );
        let centre = pose.position() + ahead * FELT_AHEAD;
        if !(centre.x.is_finite() && centre.y.is_finite() && time.is_finite()) {
            return;
        }
        self.felt.push(MappedSegment {
            segment: Segment::new(
                centre - across * FELT_HALF_WIDTH,
                centre + across * FELT_HALF_WIDTH,
            ),
            observed_at: time,
        });
    }

    /// Folds a scan into the map.
    pub fn merge_scan(&mut self, scan: &LaserScan) {
        self.segments.retain(|s| !observed_by(scan, &s.segment));
        let fresh = extract_segments(scan);
        self.segments
            .extend(fresh.into_iter().map(|segment| MappedSegment {
                segment,
                observed_at: scan.time,
            }));
        let (max_age, radius) = (self.max_age, self.radius);
        let origin = scan.pose.position();
        self.segments.retain(|s| {
            scan.time - s.observed_at <= max_age && s.segment.distance_to(&origin) <= radius
        });
        let felt_max_age = self.felt_max_age;
        self.felt.retain(|s| {
            scan.time - s.observed_at <= felt_max_age && s.segment.distance_to(&origin) <= radius
        });
        self.last_merged = Some(scan.pose);
    }

    /// Folds the obstacles of a stereo depth patch into the map.
    pub fn merge_depth(&mut self, patch: &DepthPatch) {
        let max_range = patch.column(0).last().map_or(6.0, |p| {
            (Point2::new(p.x, p.y) - patch.pose.position()).norm()
        });
        self.merge_scan(&patch.obstacle_scan(STEREO_OBSTACLE_HEIGHT, max_range + 0.1));
    }

    /// Distance from `p` to the nearest mapped obstacle (infinite on an empty map).
    pub fn clearance(&self, p: &Point2<f64>) -> f64 {
        clearance(self.all(), p)
    }

    /// The segments that come within `radius` of `p`.
    pub fn segments_near(&self, p: &Point2<f64>, radius: f64) -> Vec<Segment> {
        self.all()
            .filter(|s| s.distance_to(p) <= radius)
            .copied()
            .collect()
    }
}

fn clearance<'a>(segments: impl IntoIterator<Item = &'a Segment>, p: &Point2<f64>) -> f64 {
    segments
        .into_iter()
        .map(|s| s.distance_to(p))
        .fold(f64::INFINITY, f64::min)
}

/// Whether the scan saw the place of `segment`: its midpoint lies within the scan's
/// sector and not behind what the beam towards it hit.
fn observed_by(scan: &LaserScan, segment: &Segment) -> bool {
    let m = segment.midpoint();
    let d = scan.pose.distance_to(&m);
    let bearing = scan.pose.bearing_to(&m);
    let span_end = scan.angle_min + scan.angle_step * scan.ranges.len().saturating_sub(1) as f64;
    let inside = bearing >= scan.angle_min.min(span_end) && bearing <= scan.angle_min.max(span_end);
    if !inside || d < scan.min_range || d >= scan.max_range {
        return false;
    }
    scan.range_towards(bearing).is_some_and(|r| r >= d - 0.2)
}

/// Reactive avoidance towards a goal over a [`SegmentMap`].
#[derive(Clone, Debug, PartialEq)]
pub struct Avoid {
    /// The fan of arcs considered, 1/m.
    pub curvatures: Vec<f64>,
    /// How far ahead each arc is checked, m.
    pub horizon: f64,
    pub rover_radius: f64,
    /// Free space required around the body along an arc, m.
    pub safety_margin: f64,
    pub max_speed: f64,
    pub max_turn_rate: f64,
}

impl Default for Avoid {
    fn default() -> Self {
        Self {
            curvatures: (-6..=6).map(|i| f64::from(i) * 0.2).collect(),
            horizon: 2.5,
            rover_radius: 0.4,
            safety_margin: 0.25,
            max_speed: 1.0,
            max_turn_rate: 0.8,
        }
    }
}

/// Goals further off the heading than this are turned to in place.
const TURN_IN_PLACE_BEARING: f64 = 100.0 * PI / 180.0;

impl Avoid {
    /// The command that makes progress towards `goal` while keeping clear of the map's
    /// obstacles; a turn in place when no arc is free, or when the goal is behind and
    /// some arc would be free once facing it (else the rover goes on along the
    /// obstacle: turning to a blocked goal and away again would never end).
    pub fn command(&self, map: &SegmentMap, pose: &Pose, goal: &Point2<f64>) -> VelocityCommand {
        let bearing = pose.bearing_to(goal);
        let distance = pose.distance_to(goal);
        if !(bearing.is_finite() && distance.is_finite()) {
            return VelocityCommand::STOP;
        }
        // Only the segments an arc can reach matter.
        let nearby = map.segments_near(&pose.position(), self.horizon + self.rover_radius + 2.0);
        if bearing.abs() > TURN_IN_PLACE_BEARING {
            let facing = Pose::new(pose.x, pose.y, pose.heading + bearing);
            if self.best_arc(&nearby, &facing, goal, distance).is_some() {
                return VelocityCommand::new(0.0, self.max_turn_rate.copysign(bearing));
            }
        }
        match self.best_arc(&nearby, pose, goal, distance) {
            Some((curvature, clearance)) => {
                let room = (0.3 + clearance.min(1.0)).min(1.0);
                let arrival = (0.8 * distance).max(0.15);
                let v = (self.max_speed * room / (1.0 + curvature.abs())).min(arrival);
                let w = (v * curvature).clamp(-self.max_turn_rate, self.max_turn_rate);
                VelocityCommand::new(v, w)
            }
            None => self.turn_away(&nearby, pose, bearing),
        }
    }

    /// The free arc of the fan that best trades progress towards `goal` for clearance,
    /// as its curvature and the clearance along it.
    fn best_arc(
        &self,
        nearby: &[Segment],
        pose: &Pose,
        goal: &Point2<f64>,
        distance: f64,
    ) -> Option<(f64, f64)> {
        let here = clearance(nearby, &pose.position()) - self.rover_radius;
        let required = self.safety_margin.min(here) - 1e-3;
        let length = self.horizon.min(distance + 0.3).max(0.5);
        self.curvatures
            .iter()
            .filter_map(|&curvature| {
                let arc = MotionArc {
                    speed: self.max_speed,
                    curvature,
                    length,
                };
                let mut free = f64::INFINITY;
                let mut closest = distance;
                for p in arc.poses(*pose, 0.2) {
                    free = free.min(clearance(nearby, &p.position()) - self.rover_radius);
                    closest = closest.min(p.distance_to(goal));
                }
                (free >= required).then(|| {
                    let score = (distance - closest) / length + 0.3 * free.min(2.0) / 2.0
                        - 0.05 * curvature.abs();
                    (score, curvature, free)
                })
            })
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, curvature, free)| (curvature, free))
    }

    /// Boxed in: turn on the spot away from the nearest obstacle, so that the fan
    /// opens onto free space (turning towards the goal would undo it at the next tick).
    fn turn_away(&self, nearby: &[Segment], pose: &Pose, goal_bearing: f64) -> VelocityCommand {
        let here = pose.position();
        let nearest = nearby
            .iter()
            .map(|s| s.closest_point(&here))
            .min_by(|a, b| {
                (a - here)
                    .norm_squared()
                    .total_cmp(&(b - here).norm_squared())
            });
        let turn = match nearest {
            Some(obstacle) => -pose.bearing_to(&obstacle),
            None => goal_bearing,
        };
        VelocityCommand::new(0.0, self.max_turn_rate.copysign(turn))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::random::{Stream, stream};
    use crate::sim::sensors::Laser2D;
    use crate::sim::world::Preset;

    fn straight_scan(ranges: Vec<f64>) -> LaserScan {
        let n = ranges.len();
        LaserScan {
            time: 0.0,
            pose: Pose::new(0.0, 0.0, 0.0),
            angle_min: -PI / 2.0,
            angle_step: PI / (n - 1) as f64,
            ranges,
            min_range: 0.0,
            max_range: 20.0,
        }
    }

    #[test]
    fn a_wall_becomes_one_segment() {
        // A wall at x = 2 seen by the beams within ±45°.
        let n = 181;
        let ranges = (0..n)
            .map(|i| {
                let a = -PI / 2.0 + i as f64 * PI / 180.0;
                if a.abs() <= PI / 4.0 {
                    2.0 / a.cos()
                } else {
                    20.0
                }
            })
            .collect();
        let segments = extract_segments(&straight_scan(ranges));
        assert_eq!(segments.len(), 1, "{segments:?}");
        let s = segments[0];
        assert!((s.a.x - 2.0).abs() < 1e-6 && (s.b.x - 2.0).abs() < 1e-6);
        assert!((s.length() - 4.0).abs() < 0.05);
    }

    #[test]
    fn map_forgets_what_the_scan_shows_is_gone() {
        let mut map = SegmentMap::new();
        assert!(map.is_empty());
        let mut ranges = vec![20.0; 181];
        for r in ranges.iter_mut().take(95).skip(85) {
            *r = 5.0;
        }
        map.merge_scan(&straight_scan(ranges));
        assert!(!map.segments().is_empty());
        assert!(map.clearance(&Point2::new(5.0, 0.0)) < 0.2);
        map.merge_scan(&straight_scan(vec![20.0; 181]));
        assert!(map.segments().is_empty());
        assert!(!map.is_empty(), "merged, though nothing is in view");
    }

    #[test]
    fn a_felt_obstacle_stays_through_scans_that_see_past_it_until_it_ages_out() {
        let mut map = SegmentMap::new();
        let pose = Pose::new(0.0, 0.0, 0.0);
        map.merge_contact(&pose, 1.0);
        assert_eq!(map.felt().len(), 1);
        // Right ahead of the rover's front, across its heading.
        assert!(map.clearance(&Point2::new(FELT_AHEAD, 0.0)) < 1e-9);
        assert!((map.clearance(&Point2::origin()) - FELT_AHEAD).abs() < 1e-9);
        // The laser sweeps over the slope: a scan seeing nothing does not clear it.
        let mut scan = straight_scan(vec![20.0; 181]);
        scan.time = 2.0;
        map.merge_scan(&scan);
        assert_eq!(map.felt().len(), 1);
        // A goal straight ahead: Avoid does not drive into it.
        let cmd = Avoid::default().command(&map, &pose, &Point2::new(5.0, 0.0));
        assert!(cmd.v < 1e-9, "{cmd:?}");
        scan.time = 1.0 + map.felt_max_age + 0.1;
        map.merge_scan(&scan);
        assert!(map.felt().is_empty());
        map.merge_contact(&Pose::new(f64::NAN, 0.0, 0.0), 1.0);
        assert!(map.felt().is_empty(), "a non-finite pose is no obstacle");
    }

    #[test]
    fn avoid_steers_around_a_rock_and_stops_turning_when_clear() {
        let world = Preset::Reach.build(1);
        let pose = Pose::new(11.0, 10.2, 0.0);
        let scan =
            Laser2D::default().scan(&world, &pose, &pose, 0.0, &mut stream(1, Stream::Laser));
        let mut map = SegmentMap::new();
        map.merge_scan(&scan);
        let goal = Point2::new(20.0, 10.2);
        let cmd = Avoid::default().command(&map, &pose, &goal);
        assert!(
            cmd.w.abs() > 0.05 && cmd.v > 0.0,
            "must turn around rock 0: {cmd:?}"
        );
        let open = Avoid::default().command(&SegmentMap::new(), &pose, &goal);
        assert!(open.w.abs() < 1e-9 && open.v > 0.5, "{open:?}");
        let behind = Avoid::default().command(&map, &pose, &Point2::new(0.0, 10.0));
        assert_eq!(behind.v, 0.0);
    }
}
