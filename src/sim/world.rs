//! The world: terrain, rocks, goal, and the rover's body.
//!
//! Model. The terrain is a height field on a 0.25 m grid: flat zones are a gentle tilt
//! plus a long-wavelength undulation (slopes of a few percent); rough zones
//! (axis-aligned rectangles) add random mounds and fine grain noise. Rocks are discs or
//! star-shaped polygons with a height; the laser sees them, the stereo sees them as
//! height steps. The rover is a disc on a unicycle (skid-steer) base whose speed limit
//! depends on the zone under it.
//!
//! Why it is good enough: the supervision layer needs the *reasons* the paper's rover
//! switches modes to exist in the world. Rough zones hold steep mounds that a 2D laser
//! (scanning above them) cannot see: crossing them safely needs the 3D loop, which is
//! the paper's rationale for two navigation modes. Rocks make 2D avoidance necessary
//! on flat ground. Driving into a rock, onto a too-steep slope or off the map is a
//! [`Collision`] the caller can assert on. No wheel–soil interaction, no 3D attitude:
//! the slope test at the rover's scale stands for tip-over.

use super::geometry::{Pose, Segment, ray_circle_hit};
use super::grid::{Grid, GridSpec};
use super::random::{self, SimRng, Stream};
use super::target::TargetSpec;
use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// Cell size of the terrain's height field.
pub const TERRAIN_RESOLUTION: f64 = 0.25;

/// An axis-aligned rectangle of the plane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    pub min_x: f64,
    pub min_y: f64,
    pub max_x: f64,
    pub max_y: f64,
}

impl Rect {
    pub fn new(min_x: f64, min_y: f64, max_x: f64, max_y: f64) -> Self {
        Self {
            min_x,
            min_y,
            max_x,
            max_y,
        }
    }

    pub fn contains(&self, p: &Point2<f64>) -> bool {
        (self.min_x..=self.max_x).contains(&p.x) && (self.min_y..=self.max_y).contains(&p.y)
    }

    pub fn area(&self) -> f64 {
        (self.max_x - self.min_x).max(0.0) * (self.max_y - self.min_y).max(0.0)
    }
}

/// The kind of ground: what the navigation mode selection must tell apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Zone {
    Flat,
    Rough,
}

/// The outline of a rock.
#[derive(Clone, Debug, PartialEq)]
pub enum RockShape {
    Disc {
        center: Point2<f64>,
        radius: f64,
    },
    /// A simple polygon, vertices in counter-clockwise order.
    Polygon {
        vertices: Vec<Point2<f64>>,
    },
}

/// An obstacle standing `height` metres above the ground.
#[derive(Clone, Debug, PartialEq)]
pub struct Rock {
    pub shape: RockShape,
    pub height: f64,
    /// Centre and radius of a circle containing the rock, for cheap rejection.
    bound_center: Point2<f64>,
    bound_radius: f64,
}

impl Rock {
    pub fn disc(center: Point2<f64>, radius: f64, height: f64) -> Self {
        let radius = radius.abs();
        Self {
            shape: RockShape::Disc { center, radius },
            height,
            bound_center: center,
            bound_radius: radius,
        }
    }

    /// A polygonal rock; fewer than three vertices make a point-like rock of radius 0.
    pub fn polygon(vertices: Vec<Point2<f64>>, height: f64) -> Self {
        let n = vertices.len().max(1) as f64;
        let sum = vertices
            .iter()
            .fold(Vector2::zeros(), |acc, v| acc + v.coords);
        let center = Point2::from(sum / n);
        let radius = vertices
            .iter()
            .map(|v| (v - center).norm())
            .fold(0.0, f64::max);
        Self {
            shape: RockShape::Polygon { vertices },
            height,
            bound_center: center,
            bound_radius: radius,
        }
    }

    pub fn center(&self) -> Point2<f64> {
        self.bound_center
    }

    /// The rock's outline as a polygon (a disc as a regular 24-gon), for drawing.
    pub fn outline(&self) -> Vec<Point2<f64>> {
        match &self.shape {
            RockShape::Disc { center, radius } => (0..24)
                .map(|i| {
                    let a = TAU * f64::from(i) / 24.0;
                    center + Vector2::new(a.cos(), a.sin()) * *radius
                })
                .collect(),
            RockShape::Polygon { vertices } => vertices.clone(),
        }
    }

    pub fn bounding_radius(&self) -> f64 {
        self.bound_radius
    }

    fn edges(vertices: &[Point2<f64>]) -> impl Iterator<Item = Segment> + '_ {
        let n = vertices.len();
        (0..n).map(move |i| Segment::new(vertices[i], vertices[(i + 1) % n]))
    }

    pub fn contains(&self, p: &Point2<f64>) -> bool {
        let (dx, dy) = (p.x - self.bound_center.x, p.y - self.bound_center.y);
        if dx * dx + dy * dy > self.bound_radius * self.bound_radius {
            return false;
        }
        match &self.shape {
            RockShape::Disc { .. } => true,
            RockShape::Polygon { vertices } if vertices.len() >= 3 => {
                // Crossing-number test.
                Self::edges(vertices).fold(false, |inside, e| {
                    let crosses = (e.a.y > p.y) != (e.b.y > p.y)
                        && p.x < e.a.x + (p.y - e.a.y) * (e.b.x - e.a.x) / (e.b.y - e.a.y);
                    inside ^ crosses
                })
            }
            RockShape::Polygon { .. } => false,
        }
    }

    /// Distance from `p` to the rock (0 inside).
    pub fn distance_to(&self, p: &Point2<f64>) -> f64 {
        match &self.shape {
            RockShape::Disc { center, radius } => ((p - center).norm() - radius).max(0.0),
            RockShape::Polygon { vertices } => {
                if self.contains(p) {
                    return 0.0;
                }
                match vertices.len() {
                    0 => (p - self.bound_center).norm(),
                    1 => (p - vertices[0]).norm(),
                    _ => Self::edges(vertices)
                        .map(|e| e.distance_to(p))
                        .fold(f64::INFINITY, f64::min),
                }
            }
        }
    }

    /// Distance along the ray from `origin` in the unit direction `dir` to the rock.
    pub fn ray_hit(&self, origin: &Point2<f64>, dir: &Vector2<f64>) -> Option<f64> {
        ray_circle_hit(origin, dir, &self.bound_center, self.bound_radius)?;
        match &self.shape {
            RockShape::Disc { center, radius } => ray_circle_hit(origin, dir, center, *radius),
            RockShape::Polygon { vertices } => {
                if self.contains(origin) {
                    return Some(0.0);
                }
                Self::edges(vertices)
                    .filter_map(|e| e.ray_hit(origin, dir))
                    .reduce(f64::min)
            }
        }
    }
}

/// The ground: a height field and the rough zones it was built from.
#[derive(Clone, Debug, PartialEq)]
pub struct Terrain {
    elevation: Grid<f64>,
    rough_zones: Vec<Rect>,
}

/// Baseline over which slopes are measured: about the rover's wheelbase, so that
/// centimetre-scale grain does not count as a slope.
const SLOPE_BASELINE: f64 = 0.5;

impl Terrain {
    pub fn spec(&self) -> &GridSpec {
        self.elevation.spec()
    }

    pub fn rough_zones(&self) -> &[Rect] {
        &self.rough_zones
    }

    /// Ground height at `p` (bilinear, clamped at the map's edges).
    pub fn elevation_at(&self, p: &Point2<f64>) -> f64 {
        self.elevation.interpolate(p)
    }

    /// Slope magnitude (rise over run) at `p`, measured at the rover's scale.
    pub fn slope_at(&self, p: &Point2<f64>) -> f64 {
        let h = SLOPE_BASELINE;
        let e = |dx: f64, dy: f64| self.elevation_at(&Point2::new(p.x + dx, p.y + dy));
        let gx = (e(h, 0.0) - e(-h, 0.0)) / (2.0 * h);
        let gy = (e(0.0, h) - e(0.0, -h)) / (2.0 * h);
        gx.hypot(gy)
    }

    pub fn zone_at(&self, p: &Point2<f64>) -> Zone {
        if self.rough_zones.iter().any(|z| z.contains(p)) {
            Zone::Rough
        } else {
            Zone::Flat
        }
    }
}

/// Where something hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Collision {
    /// Contact with rock number `rock` of [`World::rocks`].
    Rock { rock: usize },
    /// The ground under the rover is steeper than it can climb.
    Slope,
    /// The rover left the map.
    Boundary,
}

/// The rover's body and drive limits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RoverLimits {
    /// Radius of the disc the body fits in, m.
    pub radius: f64,
    pub max_speed_flat: f64,
    pub max_speed_rough: f64,
    pub max_reverse_speed: f64,
    pub max_turn_rate: f64,
    /// Linear acceleration limit, m/s².
    pub max_accel: f64,
    /// Angular acceleration limit, rad/s².
    pub max_turn_accel: f64,
    /// Steepest slope (rise over run) the rover may stand on.
    pub max_slope: f64,
}

impl Default for RoverLimits {
    fn default() -> Self {
        Self {
            radius: 0.4,
            max_speed_flat: 1.0,
            max_speed_rough: 0.35,
            max_reverse_speed: 0.2,
            max_turn_rate: 1.0,
            max_accel: 1.0,
            max_turn_accel: 2.0,
            max_slope: 0.5,
        }
    }
}

impl RoverLimits {
    /// The top forward speed on `zone`.
    pub fn max_speed(&self, zone: Zone) -> f64 {
        match zone {
            Zone::Flat => self.max_speed_flat,
            Zone::Rough => self.max_speed_rough,
        }
    }
}

/// Everything that does not move, the mission's start and goal, and the target.
#[derive(Clone, Debug, PartialEq)]
pub struct World {
    pub name: String,
    pub width: f64,
    pub height: f64,
    pub terrain: Terrain,
    pub rocks: Vec<Rock>,
    pub start: Pose,
    pub goal: Point2<f64>,
    /// The goal counts as reached within this distance.
    pub goal_tolerance: f64,
    pub target: Option<TargetSpec>,
}

impl World {
    pub fn contains(&self, p: &Point2<f64>) -> bool {
        p.x >= 0.0 && p.y >= 0.0 && p.x <= self.width && p.y <= self.height
    }

    pub fn zone_at(&self, p: &Point2<f64>) -> Zone {
        self.terrain.zone_at(p)
    }

    /// Height of the visible surface at `p`: the ground, or the top of a rock.
    pub fn surface_at(&self, p: &Point2<f64>) -> f64 {
        let ground = self.terrain.elevation_at(p);
        let rock = self
            .rocks
            .iter()
            .filter(|r| r.contains(p))
            .map(|r| r.height)
            .fold(0.0, f64::max);
        ground + rock
    }

    /// Distance from the unit-direction ray at `origin` to the first rock, if one lies
    /// within `max_range`.
    pub fn ray_cast(
        &self,
        origin: &Point2<f64>,
        dir: &Vector2<f64>,
        max_range: f64,
    ) -> Option<f64> {
        self.rocks
            .iter()
            .filter_map(|r| r.ray_hit(origin, dir))
            .filter(|&d| d <= max_range)
            .reduce(f64::min)
    }

    /// What a rover body of `radius` at `p` would hit, if anything.
    pub fn collision_at(&self, p: &Point2<f64>, radius: f64, max_slope: f64) -> Option<Collision> {
        if !self.contains(p) {
            return Some(Collision::Boundary);
        }
        if let Some(rock) = self.rocks.iter().position(|r| r.distance_to(p) < radius) {
            return Some(Collision::Rock { rock });
        }
        (self.terrain.slope_at(p) > max_slope).then_some(Collision::Slope)
    }

    pub fn goal_reached(&self, p: &Point2<f64>) -> bool {
        (p - self.goal).norm() <= self.goal_tolerance
    }
}

/// The named worlds of the mission scenarios, each generated from a seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// 40 m x 20 m of flat ground with rocks, one of them on the straight line to the
    /// goal.
    Reach,
    /// 30 m x 20 m: a rough band across the whole width between start and goal, a rock
    /// in it, and a static target beyond it.
    Rough,
    /// 50 m x 50 m: flat ground with rocks, a rough band, flat ground again, and a
    /// slowly moving target near the route.
    Tour,
}

impl Preset {
    pub const ALL: [Preset; 3] = [Preset::Reach, Preset::Rough, Preset::Tour];

    pub fn name(self) -> &'static str {
        match self {
            Preset::Reach => "reach",
            Preset::Rough => "rough",
            Preset::Tour => "tour",
        }
    }

    pub fn from_name(name: &str) -> Option<Preset> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The world of this preset for `seed`: same seed, same world.
    pub fn build(self, seed: u64) -> World {
        let layout = match self {
            Preset::Reach => Layout {
                name: self.name(),
                width: 40.0,
                height: 20.0,
                start: Pose::new(3.0, 10.0, 0.0),
                goal: Point2::new(36.0, 10.0),
                rough_zones: vec![],
                fixed_rocks: vec![
                    Rock::disc(Point2::new(14.0, 10.2), 1.0, 0.6),
                    regular_polygon(Point2::new(25.0, 9.6), 1.2, 6, 0.8),
                ],
                random_rocks: 8,
                target: None,
            },
            Preset::Rough => Layout {
                name: self.name(),
                width: 30.0,
                height: 20.0,
                start: Pose::new(3.0, 10.0, 0.0),
                goal: Point2::new(27.0, 10.0),
                rough_zones: vec![Rect::new(7.0, 0.0, 23.0, 20.0)],
                fixed_rocks: vec![Rock::disc(Point2::new(15.0, 10.3), 0.7, 0.7)],
                random_rocks: 2,
                target: Some(TargetSpec::fixed(Point2::new(25.0, 15.0))),
            },
            Preset::Tour => Layout {
                name: self.name(),
                width: 50.0,
                height: 50.0,
                start: Pose::new(4.0, 25.0, 0.0),
                goal: Point2::new(46.0, 25.0),
                rough_zones: vec![Rect::new(18.0, 0.0, 31.0, 50.0)],
                fixed_rocks: vec![Rock::disc(Point2::new(11.0, 25.3), 0.9, 0.6)],
                random_rocks: 14,
                target: Some(TargetSpec::moving(
                    Point2::new(36.0, 36.0),
                    Vector2::new(0.06, -0.04),
                    Rect::new(33.0, 28.0, 45.0, 40.0),
                )),
            },
        };
        layout.generate(seed)
    }
}

/// A regular polygon rock (used for hand-placed rocks).
fn regular_polygon(center: Point2<f64>, radius: f64, sides: usize, height: f64) -> Rock {
    let sides = sides.max(3);
    let vertices = (0..sides)
        .map(|i| {
            let a = TAU * i as f64 / sides as f64;
            center + Vector2::new(a.cos(), a.sin()) * radius
        })
        .collect();
    Rock::polygon(vertices, height)
}

/// The recipe of a preset world: the fixed parts, and how much to draw at random.
struct Layout {
    name: &'static str,
    width: f64,
    height: f64,
    start: Pose,
    goal: Point2<f64>,
    rough_zones: Vec<Rect>,
    fixed_rocks: Vec<Rock>,
    random_rocks: usize,
    target: Option<TargetSpec>,
}

/// Rocks and mounds keep this far from the start and the goal.
const KEEP_OUT: f64 = 3.5;
/// Free space left between two rocks, so the rover (0.8 m wide) can pass anywhere.
const ROCK_GAP: f64 = 2.0;

impl Layout {
    fn generate(self, seed: u64) -> World {
        let mut rng = random::stream(seed, Stream::World);
        let spec = GridSpec::covering(
            Point2::origin(),
            self.width,
            self.height,
            TERRAIN_RESOLUTION,
        );
        let elevation = self.elevation(spec, &mut rng);
        let rocks = self.rocks(&mut rng);
        World {
            name: self.name.to_owned(),
            width: self.width,
            height: self.height,
            terrain: Terrain {
                elevation,
                rough_zones: self.rough_zones,
            },
            rocks,
            start: self.start,
            goal: self.goal,
            goal_tolerance: 0.6,
            target: self.target,
        }
    }

    fn near_start_or_goal(&self, p: &Point2<f64>, margin: f64) -> bool {
        self.start.distance_to(p) < margin || (p - self.goal).norm() < margin
    }

    fn elevation(&self, spec: GridSpec, rng: &mut SimRng) -> Grid<f64> {
        // Flat ground: a tilt of at most 1 % and a 0.15 m undulation of ~25 m wavelength.
        let (tilt_x, tilt_y) = (
            random::uniform(rng, -0.01, 0.01),
            random::uniform(rng, -0.01, 0.01),
        );
        let (phase_x, phase_y) = (
            random::uniform(rng, 0.0, TAU),
            random::uniform(rng, 0.0, TAU),
        );
        let mut grid = Grid::filled(spec, 0.0);
        for row in 0..spec.rows() {
            for col in 0..spec.cols() {
                let cell = super::grid::CellIndex { col, row };
                let p = spec.center_of(cell);
                let base = tilt_x * p.x
                    + tilt_y * p.y
                    + 0.15
                        * (TAU * p.x / 25.0 + phase_x).sin()
                        * (TAU * p.y / 30.0 + phase_y).cos();
                if let Some(v) = grid.get_mut(cell) {
                    *v = base;
                }
            }
        }
        for zone in &self.rough_zones {
            self.add_mounds(&mut grid, zone, rng);
            // Grain: centimetre-scale noise that makes the zone measurably rough.
            for cell in spec.cells_in_box(
                Point2::new(zone.min_x, zone.min_y),
                Point2::new(zone.max_x, zone.max_y),
            ) {
                if let Some(v) = grid.get_mut(cell) {
                    *v += random::gaussian(rng, 0.04);
                }
            }
        }
        grid
    }

    /// Gaussian mounds of two kinds: gentle ones (one per 6 m², 0.1–0.35 m high,
    /// σ 0.6–1.2 m) that make the ground rough but drivable, and steep ones (one per
    /// 25 m², 0.5–0.8 m high, σ 0.4–0.6 m) that the rover must not drive onto.
    fn add_mounds(&self, grid: &mut Grid<f64>, zone: &Rect, rng: &mut SimRng) {
        let gentle = (zone.area() / 6.0) as usize;
        let steep = (zone.area() / 25.0) as usize;
        let kinds = [
            (gentle, (0.1, 0.35), (0.6, 1.2)),
            (steep, (0.5, 0.8), (0.4, 0.6)),
        ];
        for (count, (h_lo, h_hi), (s_lo, s_hi)) in kinds {
            for _ in 0..count {
                let c = Point2::new(
                    random::uniform(rng, zone.min_x, zone.max_x),
                    random::uniform(rng, zone.min_y, zone.max_y),
                );
                let h = random::uniform(rng, h_lo, h_hi);
                let sigma = random::uniform(rng, s_lo, s_hi);
                if !self.near_start_or_goal(&c, KEEP_OUT + 3.0 * sigma) {
                    add_mound(grid, c, h, sigma);
                }
            }
        }
    }

    fn rocks(&self, rng: &mut SimRng) -> Vec<Rock> {
        let mut rocks = self.fixed_rocks.clone();
        let mut attempts = self.random_rocks * 50;
        let mut placed = 0;
        while placed < self.random_rocks && attempts > 0 {
            attempts -= 1;
            let radius = random::uniform(rng, 0.3, 1.0);
            let c = Point2::new(
                random::uniform(rng, radius + 1.0, self.width - radius - 1.0),
                random::uniform(rng, radius + 1.0, self.height - radius - 1.0),
            );
            let clear = !self.near_start_or_goal(&c, KEEP_OUT + radius)
                && !self.rough_zones.iter().any(|z| z.contains(&c))
                && rocks
                    .iter()
                    .all(|r| (r.center() - c).norm() > r.bounding_radius() + radius + ROCK_GAP);
            if !clear {
                continue;
            }
            let height = random::uniform(rng, 0.5, 1.0);
            let rock = if coin_flip(rng) {
                Rock::disc(c, radius, height)
            } else {
                random_polygon(c, radius, height, rng)
            };
            rocks.push(rock);
            placed += 1;
        }
        rocks
    }
}

fn add_mound(grid: &mut Grid<f64>, c: Point2<f64>, h: f64, sigma: f64) {
    let spec = *grid.spec();
    let reach = Vector2::new(3.0 * sigma, 3.0 * sigma);
    for cell in spec.cells_in_box(c - reach, c + reach) {
        let d2 = (spec.center_of(cell) - c).norm_squared();
        if let Some(v) = grid.get_mut(cell) {
            *v += h * (-d2 / (2.0 * sigma * sigma)).exp();
        }
    }
}

fn coin_flip(rng: &mut SimRng) -> bool {
    random::uniform(rng, 0.0, 1.0) < 0.5
}

/// A star-shaped (hence simple) polygon: 5 to 7 vertices at increasing angles.
fn random_polygon(center: Point2<f64>, radius: f64, height: f64, rng: &mut SimRng) -> Rock {
    let sides = 5 + (random::uniform(rng, 0.0, 3.0) as usize).min(2);
    let vertices = (0..sides)
        .map(|i| {
            let a = TAU * (i as f64 + random::uniform(rng, -0.3, 0.3)) / sides as f64;
            let r = radius * random::uniform(rng, 0.7, 1.0);
            center + Vector2::new(a.cos(), a.sin()) * r
        })
        .collect();
    Rock::polygon(vertices, height)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_world_other_seed_other_world() {
        let a = Preset::Tour.build(3);
        assert_eq!(a, Preset::Tour.build(3));
        assert_ne!(a, Preset::Tour.build(4));
    }

    #[test]
    fn presets_round_trip_by_name() {
        for p in Preset::ALL {
            assert_eq!(Preset::from_name(p.name()), Some(p));
        }
        assert_eq!(Preset::from_name("moon"), None);
    }

    #[test]
    fn start_and_goal_are_free_in_every_preset() {
        let limits = RoverLimits::default();
        for seed in 0..5 {
            for p in Preset::ALL {
                let w = p.build(seed);
                assert_eq!(
                    w.collision_at(&w.start.position(), limits.radius, limits.max_slope),
                    None
                );
                assert_eq!(
                    w.collision_at(&w.goal, limits.radius, limits.max_slope),
                    None
                );
            }
        }
    }

    #[test]
    fn rough_zones_are_rough_and_flat_zones_flat() {
        let w = Preset::Rough.build(11);
        let steep = |x0: f64, x1: f64| {
            let mut count = 0;
            let mut total = 0;
            let mut x = x0;
            while x < x1 {
                let mut y = 1.0;
                while y < 19.0 {
                    total += 1;
                    count += usize::from(w.terrain.slope_at(&Point2::new(x, y)) > 0.5);
                    y += 0.5;
                }
                x += 0.5;
            }
            count as f64 / total as f64
        };
        assert_eq!(steep(0.5, 6.0), 0.0, "flat ground has no hazard");
        let rough = steep(8.0, 22.0);
        assert!(
            rough > 0.02 && rough < 0.4,
            "rough zone hazard fraction {rough}"
        );
        assert_eq!(w.zone_at(&Point2::new(10.0, 3.0)), Zone::Rough);
        assert_eq!(w.zone_at(&Point2::new(3.0, 3.0)), Zone::Flat);
    }

    #[test]
    fn rocks_block_rays_and_bodies() {
        let rock = regular_polygon(Point2::new(5.0, 0.0), 1.0, 4, 0.5);
        let hit = rock.ray_hit(&Point2::origin(), &Vector2::new(1.0, 0.0));
        assert!((hit.unwrap_or(f64::NAN) - 4.0).abs() < 1e-9);
        assert!(rock.contains(&Point2::new(5.2, 0.1)));
        assert!(!rock.contains(&Point2::new(5.9, 0.9)));
        assert!((rock.distance_to(&Point2::new(7.0, 0.0)) - 1.0).abs() < 1e-9);
        let w = Preset::Reach.build(1);
        assert_eq!(
            w.collision_at(&Point2::new(14.0, 10.2), 0.4, 0.5),
            Some(Collision::Rock { rock: 0 })
        );
        assert_eq!(
            w.collision_at(&Point2::new(-1.0, 3.0), 0.4, 0.5),
            Some(Collision::Boundary)
        );
        assert!(
            w.surface_at(&Point2::new(14.0, 10.2))
                > w.terrain.elevation_at(&Point2::new(14.0, 10.2)) + 0.5
        );
    }
}
