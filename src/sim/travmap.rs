//! The traversability map (`TravMap`) and navigation mode selection (`Nav`).
//!
//! Model. A 0.5 m grid accumulates the heights of the stereo points that fall in each
//! cell (Welford mean and variance, and the extremes). A cell is an obstacle when its
//! heights span a rock-sized step, rough when their spread exceeds what sensor noise
//! and gentle slopes produce, flat otherwise, unknown with too few points. Only points
//! up to [`MAX_POINT_RANGE`] from the rover are used: farther stereo depth is too noisy
//! to tell grain from noise. `Nav` looks at the corridor from the rover towards the
//! goal and picks the rough mode (3D navigation) when enough of it is rough (rocks do
//! not count: the 2D mode avoids them), with
//! hysteresis so the mode does not chatter at a zone's edge.
//!
//! Why it is good enough: the decision the supervision layer cares about (flat or
//! rough ahead, and when it changes) comes from sensed data, arrives a few metres
//! before the zone's edge, and stops coming when the stereo bench looks elsewhere.

use super::geometry::Pose;
use super::grid::{Grid, GridSpec};
use super::sensors::DepthPatch;
use super::world::{World, Zone};
use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

/// Cell size, m.
pub const TRAVMAP_RESOLUTION: f64 = 0.5;
/// Farther stereo points are ignored, m.
pub const MAX_POINT_RANGE: f64 = 5.0;
/// Height spread (standard deviation) above which a cell is rough, m.
const ROUGH_SPREAD: f64 = 0.02;
/// Height span above which a cell holds an obstacle, m.
const OBSTACLE_SPAN: f64 = 0.3;
/// Points needed before a cell is classified.
const MIN_POINTS: u32 = 3;

/// The class of a cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Traversability {
    Unknown,
    Flat,
    Rough,
    Obstacle,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct TravCell {
    count: u32,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
}

impl TravCell {
    const EMPTY: TravCell = TravCell {
        count: 0,
        mean: 0.0,
        m2: 0.0,
        min: f64::INFINITY,
        max: f64::NEG_INFINITY,
    };

    fn add(&mut self, z: f64) {
        self.count = self.count.saturating_add(1);
        let delta = z - self.mean;
        self.mean += delta / f64::from(self.count);
        self.m2 += delta * (z - self.mean);
        self.min = self.min.min(z);
        self.max = self.max.max(z);
    }

    fn class(&self) -> Traversability {
        if self.count < MIN_POINTS {
            Traversability::Unknown
        } else if self.max - self.min > OBSTACLE_SPAN {
            Traversability::Obstacle
        } else if (self.m2 / f64::from(self.count)).sqrt() > ROUGH_SPREAD {
            Traversability::Rough
        } else {
            Traversability::Flat
        }
    }
}

/// The traversability map.
#[derive(Clone, Debug, PartialEq)]
pub struct TravMap {
    grid: Grid<TravCell>,
}

impl TravMap {
    pub fn new(width: f64, height: f64) -> Self {
        let spec = GridSpec::covering(Point2::origin(), width, height, TRAVMAP_RESOLUTION);
        Self {
            grid: Grid::filled(spec, TravCell::EMPTY),
        }
    }

    pub fn for_world(world: &World) -> Self {
        Self::new(world.width, world.height)
    }

    pub fn clear(&mut self) {
        self.grid.fill(TravCell::EMPTY);
    }

    pub fn spec(&self) -> &GridSpec {
        self.grid.spec()
    }

    /// Fuses the near part of a depth patch.
    pub fn merge(&mut self, patch: &DepthPatch) {
        let origin = patch.pose.position();
        for p in &patch.points {
            let xy = Point2::new(p.x, p.y);
            if !p.z.is_finite() || (xy.x - origin.x).hypot(xy.y - origin.y) > MAX_POINT_RANGE {
                continue;
            }
            if let Some(cell) = self.grid.at_mut(&xy) {
                cell.add(p.z);
            }
        }
    }

    pub fn class_at(&self, p: &Point2<f64>) -> Traversability {
        self.grid
            .at(p)
            .map_or(Traversability::Unknown, TravCell::class)
    }

    /// Every classified cell (for reports), row by row.
    pub fn classes(&self) -> impl Iterator<Item = (Point2<f64>, Traversability)> + '_ {
        let spec = *self.grid.spec();
        self.grid
            .iter()
            .map(move |(c, cell)| (spec.center_of(c), cell.class()))
            .filter(|(_, t)| *t != Traversability::Unknown)
    }
}

/// One decision of `Nav`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeDecision {
    /// The kind of ground ahead, hence the navigation mode: 2D on flat, 3D on rough.
    pub zone: Zone,
    /// Fraction of the known corridor cells (obstacles aside) that are rough.
    pub rough_fraction: f64,
    pub known_cells: usize,
    /// Whether this decision changed the mode.
    pub changed: bool,
}

/// Navigation mode selection over a [`TravMap`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeSelector {
    current: Zone,
    /// Length of the corridor examined towards the goal, m.
    pub lookahead: f64,
    pub half_width: f64,
    /// Rough fraction at which flat mode switches to rough.
    pub enter_rough: f64,
    /// Rough fraction below which rough mode switches back to flat.
    pub leave_rough: f64,
    /// With fewer known cells the mode is kept.
    pub min_known: usize,
}

impl Default for ModeSelector {
    fn default() -> Self {
        Self {
            current: Zone::Flat,
            lookahead: 4.0,
            half_width: 1.0,
            enter_rough: 0.2,
            leave_rough: 0.05,
            min_known: 6,
        }
    }
}

impl ModeSelector {
    pub fn new(initial: Zone) -> Self {
        Self {
            current: initial,
            ..Self::default()
        }
    }

    pub fn current(&self) -> Zone {
        self.current
    }

    /// Classifies the corridor from `pose` towards `goal` and updates the mode.
    pub fn select(&mut self, map: &TravMap, pose: &Pose, goal: &Point2<f64>) -> ModeDecision {
        let here = pose.position();
        let to_goal = goal - here;
        let length = to_goal.norm().min(self.lookahead);
        let axis = if to_goal.norm() > 1e-6 {
            to_goal / to_goal.norm()
        } else {
            pose.direction()
        };
        let normal = Vector2::new(-axis.y, axis.x);
        let step = TRAVMAP_RESOLUTION;
        let (mut known, mut rough) = (0usize, 0usize);
        let mut s = 0.0;
        while s <= length {
            let mut t = -self.half_width;
            while t <= self.half_width + 1e-9 {
                // Rocks are obstacles, not rough ground: the 2D mode handles them.
                match map.class_at(&(here + axis * s + normal * t)) {
                    Traversability::Unknown | Traversability::Obstacle => {}
                    Traversability::Flat => known += 1,
                    Traversability::Rough => {
                        known += 1;
                        rough += 1;
                    }
                }
                t += step;
            }
            s += step;
        }
        let rough_fraction = if known > 0 {
            rough as f64 / known as f64
        } else {
            0.0
        };
        let before = self.current;
        if known >= self.min_known {
            self.current = match self.current {
                Zone::Flat if rough_fraction >= self.enter_rough => Zone::Rough,
                Zone::Rough if rough_fraction <= self.leave_rough => Zone::Flat,
                z => z,
            };
        }
        ModeDecision {
            zone: self.current,
            rough_fraction,
            known_cells: known,
            changed: before != self.current,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::random::{Stream, stream};
    use crate::sim::sensors::StereoBench;
    use crate::sim::world::Preset;

    fn map_seen_from(world: &World, poses: &[Pose]) -> TravMap {
        let mut map = TravMap::for_world(world);
        let mut rng = stream(9, Stream::Stereo);
        for pose in poses {
            let patch = StereoBench::default()
                .acquire(world, pose, pose, 1.0, 0.0, &mut rng)
                .expect("light");
            map.merge(&patch);
        }
        map
    }

    #[test]
    fn flat_ground_classifies_flat_and_rough_ground_rough() {
        for seed in 0..4 {
            let world = Preset::Rough.build(seed);
            let flat = map_seen_from(&world, &[Pose::new(1.0, 10.0, 0.0)]);
            let flat_cells: Vec<_> = flat.classes().collect();
            let rough_share = |cells: &[(Point2<f64>, Traversability)]| {
                cells
                    .iter()
                    .filter(|(_, t)| *t != Traversability::Flat)
                    .count() as f64
                    / cells.len() as f64
            };
            assert!(flat_cells.len() > 20);
            assert!(
                rough_share(&flat_cells) < 0.05,
                "seed {seed}: {}",
                rough_share(&flat_cells)
            );
            let rough = map_seen_from(
                &world,
                &[Pose::new(10.0, 5.0, 0.0), Pose::new(14.0, 15.0, 0.0)],
            );
            let rough_cells: Vec<_> = rough.classes().collect();
            assert!(
                rough_share(&rough_cells) > 0.4,
                "seed {seed}: {}",
                rough_share(&rough_cells)
            );
        }
    }

    #[test]
    fn nav_switches_to_rough_before_the_zone_and_back_after() {
        let world = Preset::Rough.build(3);
        let mut nav = ModeSelector::default();
        let goal = world.goal;
        let approach = map_seen_from(&world, &[Pose::new(4.0, 10.0, 0.0)]);
        let decision = nav.select(&approach, &Pose::new(4.0, 10.0, 0.0), &goal);
        assert_eq!(decision.zone, Zone::Rough, "{decision:?}");
        assert!(decision.changed);
        let leaving = map_seen_from(&world, &[Pose::new(23.5, 10.0, 0.0)]);
        let decision = nav.select(&leaving, &Pose::new(23.5, 10.0, 0.0), &goal);
        assert_eq!(decision.zone, Zone::Flat, "{decision:?}");
        let unknown = TravMap::for_world(&world);
        assert_eq!(
            nav.select(&unknown, &Pose::new(10.0, 10.0, 0.0), &goal)
                .zone,
            Zone::Flat,
            "kept"
        );
    }
}
