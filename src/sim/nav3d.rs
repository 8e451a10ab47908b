//! 3D navigation: the digital terrain model (`DTM`, the `3DMap` agent) and arc
//! selection over it (`3DPath`).
//!
//! Model. The DTM is a 0.25 m grid in the world frame; each cell keeps the mean height
//! of the stereo points that fell in it (a running mean whose weight is capped, so the
//! model follows a changing view) and the spread of those heights. A cell is blocked
//! when its own spread or the height difference to a neighbour is a step the rover
//! cannot climb (rocks), or when the slope measured at the rover's scale is too steep
//! (mounds). `3DPath` evaluates a fan of arcs: an arc is rejected if the body, swept
//! along it, touches a blocked cell before `min_free` metres (it is cut at its first
//! blocked sample otherwise), or if too little of it is known; the survivors are scored
//! by progress towards the goal, slope, unknown cells and how much of them is free.
//! No survivor is the paper's `Path_not_found`.
//!
//! Why it is good enough: this is the structure of the paper's 3D loop (a terrain
//! model fused from stereo, an elementary arc chosen on it) with the failure it can
//! report. It is cheap (a few hundred cell lookups per decision) and sees what the
//! laser does not: mounds in rough zones.

use super::geometry::{MotionArc, Pose};
use super::grid::{CellIndex, Grid, GridSpec};
use super::sensors::DepthPatch;
use super::world::World;
use nalgebra::Point2;
use serde::{Deserialize, Serialize};
use std::fmt;

/// DTM cell size, m.
pub const DTM_RESOLUTION: f64 = 0.25;
/// Cap on the running mean's count: older points weigh at most 1/this.
const MEAN_WINDOW: u32 = 8;

#[derive(Clone, Copy, Debug, PartialEq)]
struct DtmCell {
    count: u32,
    mean: f64,
    min: f64,
    max: f64,
}

impl DtmCell {
    const UNKNOWN: DtmCell = DtmCell {
        count: 0,
        mean: 0.0,
        min: f64::INFINITY,
        max: f64::NEG_INFINITY,
    };

    fn add(&mut self, z: f64) {
        self.count = self.count.saturating_add(1);
        self.mean += (z - self.mean) / f64::from(self.count.min(MEAN_WINDOW));
        self.min = self.min.min(z);
        self.max = self.max.max(z);
    }

    fn known(&self) -> Option<f64> {
        (self.count > 0).then_some(self.mean)
    }
}

/// What the DTM says about a place.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum CellState {
    Unknown,
    Free { slope: f64 },
    Blocked,
}

/// The digital terrain model.
#[derive(Clone, Debug, PartialEq)]
pub struct Dtm {
    grid: Grid<DtmCell>,
    last_merged: Option<Pose>,
    known_cells: usize,
}

impl Dtm {
    /// An empty model covering `width` x `height` metres from the origin.
    pub fn new(width: f64, height: f64) -> Self {
        let spec = GridSpec::covering(Point2::origin(), width, height, DTM_RESOLUTION);
        Self {
            grid: Grid::filled(spec, DtmCell::UNKNOWN),
            last_merged: None,
            known_cells: 0,
        }
    }

    /// An empty model covering `world`.
    pub fn for_world(world: &World) -> Self {
        Self::new(world.width, world.height)
    }

    pub fn clear(&mut self) {
        self.grid.fill(DtmCell::UNKNOWN);
        self.last_merged = None;
        self.known_cells = 0;
    }

    /// True when nothing was merged since the last clear (the paper's `isEmpty`).
    pub fn is_empty(&self) -> bool {
        self.last_merged.is_none()
    }

    /// Where the rover was at the last merge (the paper's `lastMerged`).
    pub fn last_merged(&self) -> Option<Pose> {
        self.last_merged
    }

    pub fn known_cells(&self) -> usize {
        self.known_cells
    }

    /// Fuses a depth patch into the model.
    pub fn merge(&mut self, patch: &DepthPatch) {
        for p in &patch.points {
            if !p.z.is_finite() {
                continue;
            }
            if let Some(cell) = self.grid.at_mut(&Point2::new(p.x, p.y)) {
                if cell.count == 0 {
                    self.known_cells += 1;
                }
                cell.add(p.z);
            }
        }
        self.last_merged = Some(patch.pose);
    }

    /// The modelled ground height at `p`, if known.
    pub fn elevation(&self, p: &Point2<f64>) -> Option<f64> {
        self.grid.at(p).and_then(DtmCell::known)
    }

    fn height(&self, cell: Option<CellIndex>) -> Option<f64> {
        cell.and_then(|c| self.grid.get(c)).and_then(DtmCell::known)
    }

    /// Traversability of the place `p` for a rover that climbs at most `max_slope` and
    /// steps over at most `max_step` metres.
    pub fn state_at(&self, p: &Point2<f64>, max_slope: f64, max_step: f64) -> CellState {
        let spec = self.grid.spec();
        let Some(cell) = spec.cell_of(p) else {
            return CellState::Unknown;
        };
        let Some(here) = self.grid.get(cell).filter(|c| c.count > 0) else {
            return CellState::Unknown;
        };
        if here.max - here.min > max_step {
            return CellState::Blocked;
        }
        for (dc, dr) in [
            (-1, -1),
            (0, -1),
            (1, -1),
            (-1, 0),
            (1, 0),
            (-1, 1),
            (0, 1),
            (1, 1),
        ] {
            if self
                .height(spec.offset(cell, dc, dr))
                .is_some_and(|z| (z - here.mean).abs() > max_step)
            {
                return CellState::Blocked;
            }
        }
        // Slope over ±2 cells (the rover's scale), one-sided where a side is unknown.
        // A sample that is a step away (a rock) is left out: the step test blocks the
        // rock's own cells, and counting it here again would inflate every rock.
        let ground = |c| {
            self.height(c)
                .filter(|z| (z - here.mean).abs() <= 2.0 * max_step)
        };
        let gradient = |dc: isize, dr: isize| {
            let ahead = ground(spec.offset(cell, 2 * dc, 2 * dr));
            let behind = ground(spec.offset(cell, -2 * dc, -2 * dr));
            let run = 2.0 * spec.resolution();
            match (ahead, behind) {
                (Some(a), Some(b)) => (a - b) / (2.0 * run),
                (Some(a), None) => (a - here.mean) / run,
                (None, Some(b)) => (here.mean - b) / run,
                (None, None) => 0.0,
            }
        };
        let slope = gradient(1, 0).hypot(gradient(0, 1));
        if slope > max_slope {
            CellState::Blocked
        } else {
            CellState::Free { slope }
        }
    }
}

/// `3DPath`'s failure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PathError {
    /// No arc of the fan is safe and known enough (the paper's `Path_not_found`).
    NotFound,
}

impl fmt::Display for PathError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PathError::NotFound => write!(f, "3DPath: path not found"),
        }
    }
}

impl std::error::Error for PathError {}

/// Arc selection over a [`Dtm`].
#[derive(Clone, Debug, PartialEq)]
pub struct ArcPlanner {
    pub curvatures: Vec<f64>,
    /// Length over which each arc is checked, m.
    pub horizon: f64,
    /// Length of the arc handed to the controller: the rover re-plans before its end.
    pub commit: f64,
    pub speed: f64,
    pub rover_radius: f64,
    pub max_slope: f64,
    pub max_step: f64,
    /// Fraction of an arc's samples that must lie on known cells.
    pub min_known: f64,
    /// Free length an arc needs before its first blocked sample, m (more than
    /// `commit`, so the rover never commits to driving into a blocked cell).
    pub min_free: f64,
}

impl Default for ArcPlanner {
    fn default() -> Self {
        Self {
            curvatures: (-5..=5).map(|i| f64::from(i) * 0.2).collect(),
            horizon: 3.0,
            commit: 1.0,
            speed: 0.35,
            rover_radius: 0.4,
            max_slope: 0.45,
            max_step: 0.3,
            min_known: 0.5,
            min_free: 1.5,
        }
    }
}

/// Spacing of the samples along an arc, m.
const ARC_SAMPLING: f64 = 0.25;

impl ArcPlanner {
    /// The best safe arc from `pose` towards `goal`.
    pub fn select(
        &self,
        dtm: &Dtm,
        pose: &Pose,
        goal: &Point2<f64>,
    ) -> Result<MotionArc, PathError> {
        let distance = pose.distance_to(goal);
        if !distance.is_finite() || dtm.is_empty() {
            return Err(PathError::NotFound);
        }
        let horizon = self.horizon.min(distance + 0.5).max(ARC_SAMPLING);
        let max_curvature = self
            .curvatures
            .iter()
            .fold(0.0_f64, |m, c| m.max(c.abs()))
            .max(1e-9);
        self.curvatures
            .iter()
            .filter_map(|&curvature| {
                let arc = MotionArc {
                    speed: self.speed,
                    curvature,
                    length: horizon,
                };
                self.score(dtm, pose, goal, &arc)
                    .map(|score| (score, curvature))
            })
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, curvature)| MotionArc {
                speed: self.speed * (1.0 - 0.4 * curvature.abs() / max_curvature),
                curvature,
                length: self.commit.min(distance),
            })
            .ok_or(PathError::NotFound)
    }

    /// The arc's score, or `None` when it is blocked too early or too unknown. The
    /// arc is followed up to its first blocked sample; cells under the rover's current
    /// footprint do not count (it stands on them, and no arc could avoid them).
    fn score(&self, dtm: &Dtm, pose: &Pose, goal: &Point2<f64>, arc: &MotionArc) -> Option<f64> {
        let distance = pose.distance_to(goal);
        let here = pose.position();
        let footprint = self.rover_radius + DTM_RESOLUTION;
        let blocked = |q: &Point2<f64>| {
            (q.x - here.x).hypot(q.y - here.y) >= footprint
                && dtm.state_at(q, self.max_slope, self.max_step) == CellState::Blocked
        };
        let (mut samples, mut known, mut slope_sum, mut closest) = (0usize, 0usize, 0.0, distance);
        let mut free_length = 0.0;
        for (i, p) in arc.poses(*pose, ARC_SAMPLING).enumerate() {
            // The body's left, right and front edges, and its centre.
            let (sin, cos) = p.heading.sin_cos();
            let r = self.rover_radius;
            let probes = [
                Point2::new(p.x, p.y),
                Point2::new(p.x - r * sin, p.y + r * cos),
                Point2::new(p.x + r * sin, p.y - r * cos),
                Point2::new(p.x + r * cos, p.y + r * sin),
            ];
            if probes.iter().any(blocked) {
                break;
            }
            let centre = probes[0];
            free_length = ((i + 1) as f64 * ARC_SAMPLING).min(arc.length);
            samples += 1;
            if let CellState::Free { slope } = dtm.state_at(&centre, self.max_slope, self.max_step)
            {
                known += 1;
                slope_sum += slope;
            }
            closest = closest.min(p.distance_to(goal));
        }
        let known_fraction = known as f64 / samples.max(1) as f64;
        if free_length < self.min_free.min(arc.length) - 1e-9 || known_fraction < self.min_known {
            return None;
        }
        let mean_slope = slope_sum / known.max(1) as f64;
        Some(
            (distance - closest) / arc.length
                - 0.5 * mean_slope / self.max_slope
                - 0.3 * (1.0 - known_fraction)
                - 0.2 * (1.0 - free_length / arc.length)
                - 0.02 * arc.curvature.abs(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::random::{Stream, stream};
    use crate::sim::sensors::StereoBench;
    use crate::sim::world::Preset;

    fn dtm_seen_from(world: &World, pose: Pose) -> Dtm {
        let mut dtm = Dtm::for_world(world);
        let patch = StereoBench::default()
            .acquire(
                world,
                &pose,
                &pose,
                1.0,
                0.0,
                &mut stream(5, Stream::Stereo),
            )
            .expect("normal light");
        dtm.merge(&patch);
        dtm
    }

    #[test]
    fn flat_ground_is_free_and_a_rock_is_blocked() {
        let world = Preset::Reach.build(1);
        let dtm = dtm_seen_from(&world, Pose::new(10.5, 10.2, 0.0));
        assert!(matches!(
            dtm.state_at(&Point2::new(12.0, 10.2), 0.4, 0.2),
            CellState::Free { .. }
        ));
        // Rock 0: a disc of radius 1 at (14, 10.2), 0.6 m tall.
        assert_eq!(
            dtm.state_at(&Point2::new(13.0, 10.2), 0.4, 0.2),
            CellState::Blocked
        );
        assert_eq!(
            dtm.state_at(&Point2::new(30.0, 10.2), 0.4, 0.2),
            CellState::Unknown
        );
    }

    #[test]
    fn planner_turns_away_from_a_rock_and_fails_on_an_empty_map() {
        let world = Preset::Reach.build(1);
        // Rock 0's edge is 3 m ahead: in view, and far enough to turn.
        let pose = Pose::new(10.0, 10.2, 0.0);
        let dtm = dtm_seen_from(&world, pose);
        let arc = ArcPlanner::default()
            .select(&dtm, &pose, &Point2::new(20.0, 10.2))
            .expect("a way around");
        assert!(arc.curvature.abs() >= 0.2, "{arc:?}");
        let empty = Dtm::for_world(&world);
        assert_eq!(
            ArcPlanner::default().select(&empty, &pose, &world.goal),
            Err(PathError::NotFound)
        );
    }

    #[test]
    fn clearing_empties_the_model() {
        let world = Preset::Reach.build(1);
        let mut dtm = dtm_seen_from(&world, world.start);
        assert!(!dtm.is_empty() && dtm.known_cells() > 100);
        dtm.clear();
        assert!(dtm.is_empty() && dtm.known_cells() == 0);
        assert_eq!(dtm.elevation(&Point2::new(5.0, 10.0)), None);
    }
}
