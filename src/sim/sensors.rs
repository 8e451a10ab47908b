//! Sensors: the laser scanner (`Sick`, the `laser2D` agent), the stereo bench
//! (`Stereo`, with its orientation and exposure) and localisation (`pos`).
//!
//! Model. Every sensor measures the *true* world and reports relative to the rover's
//! *estimated* pose, so localisation error shows up in the maps as it would on the
//! robot. The laser casts horizontal rays against the rocks (it scans above the
//! terrain's mounds, which is why 2D navigation is unsafe in rough zones) with gaussian
//! range noise. The stereo bench samples the visible surface (ground or rock top) on a
//! polar grid of its field of view; its depth error grows with the square of the range.
//! Its image level is the scene's glare times the exposure setting; outside a band the
//! images are over- or under-exposed and no depth comes out at all. A panoramic view
//! (forward-down patches at five pan angles) serves the paper's `panoramicView`, the
//! way to re-perceive after `3DPath` fails. Localisation is the true pose plus small
//! white noise (no drift).
//!
//! Simplifications, and why they do not matter for supervision: no occlusion in the
//! stereo depth (the DTM sees behind rocks), no image processing, a bench that turns
//! (and sweeps a panorama) instantly. What the agents negotiate over (the bench's
//! orientation, its exposure, the availability of each sensor) is modelled
//! faithfully; the data are realistic enough that the maps and planners built on them
//! can fail and succeed for the paper's reasons.

use super::geometry::{Pose, wrap_angle};
use super::random::{self, SimRng};
use super::world::World;
use nalgebra::{Point2, Point3, Vector2};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};
use std::fmt;

/// A sensor's field of view: a sector around a bearing relative to the rover.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FieldOfView {
    /// Bearing of the sector's axis relative to the rover's heading.
    pub bearing: f64,
    pub half_angle: f64,
    pub min_range: f64,
    pub max_range: f64,
}

impl FieldOfView {
    /// Whether `p` lies in the sector seen from `pose`.
    pub fn contains(&self, pose: &Pose, p: &Point2<f64>) -> bool {
        let range = pose.distance_to(p);
        let off_axis = wrap_angle(pose.bearing_to(p) - self.bearing).abs();
        (self.min_range..=self.max_range).contains(&range) && off_axis <= self.half_angle
    }
}

/// A laser scan: ranges at evenly spaced bearings, `max_range` where nothing was hit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    pub time: f64,
    /// The rover's estimated pose when the scan was taken.
    pub pose: Pose,
    /// Bearing of the first beam, relative to the rover's heading.
    pub angle_min: f64,
    pub angle_step: f64,
    pub ranges: Vec<f64>,
    /// Nothing nearer than this is observed (the stereo's blind zone; 0 for the laser).
    pub min_range: f64,
    pub max_range: f64,
}

impl LaserScan {
    pub fn angle(&self, beam: usize) -> f64 {
        self.angle_min + beam as f64 * self.angle_step
    }

    /// The world points where beams hit something, in beam order.
    pub fn hits(&self) -> impl Iterator<Item = (usize, Point2<f64>)> + '_ {
        self.ranges
            .iter()
            .enumerate()
            .filter(|(_, r)| **r < self.max_range)
            .map(|(i, r)| (i, self.pose.project(*r, self.angle(i))))
    }

    /// The measured range of the beam nearest to the relative bearing `bearing`, if
    /// the bearing is inside the scan.
    pub fn range_towards(&self, bearing: f64) -> Option<f64> {
        if self.ranges.is_empty() || self.angle_step <= 0.0 {
            return None;
        }
        let i = (wrap_angle(bearing - self.angle_min) / self.angle_step).round();
        if i < 0.0 {
            return None;
        }
        self.ranges.get(i as usize).copied()
    }
}

/// Why the laser produced no scan.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LaserError {
    /// The scanner is down (an injected fault).
    Down,
}

impl fmt::Display for LaserError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LaserError::Down => write!(f, "the laser scanner is down"),
        }
    }
}

impl std::error::Error for LaserError {}

/// The `Sick` scanner: a horizontal half-plane scan.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Laser2D {
    /// Total angular width of the scan, centred ahead.
    pub fov: f64,
    pub beams: usize,
    pub max_range: f64,
    pub range_sigma: f64,
}

impl Default for Laser2D {
    fn default() -> Self {
        Self {
            fov: PI,
            beams: 181,
            max_range: 20.0,
            range_sigma: 0.02,
        }
    }
}

impl Laser2D {
    pub fn scan(
        &self,
        world: &World,
        true_pose: &Pose,
        estimated: &Pose,
        time: f64,
        rng: &mut SimRng,
    ) -> LaserScan {
        let beams = self.beams.clamp(2, 4096);
        let angle_min = -self.fov / 2.0;
        let angle_step = self.fov / (beams - 1) as f64;
        let origin = true_pose.position();
        let mut hits = vec![f64::INFINITY; beams];
        // Cast each beam only against the rocks whose angular extent it crosses: a few
        // beams per rock instead of every rock for every beam.
        for rock in &world.rocks {
            let (d, r) = (
                true_pose.distance_to(&rock.center()),
                rock.bounding_radius(),
            );
            if d - r > self.max_range {
                continue;
            }
            let centre = true_pose.bearing_to(&rock.center());
            let half = if d <= r { PI } else { (r / d).asin() };
            for shift in [-TAU, 0.0, TAU] {
                let lo = ((centre + shift - half - angle_min) / angle_step)
                    .floor()
                    .max(0.0);
                let hi = ((centre + shift + half - angle_min) / angle_step).ceil();
                if hi < 0.0 || lo >= beams as f64 {
                    continue;
                }
                for (i, hit) in hits
                    .iter_mut()
                    .enumerate()
                    .take((hi as usize + 1).min(beams))
                    .skip(lo as usize)
                {
                    let a = true_pose.heading + angle_min + i as f64 * angle_step;
                    if let Some(t) = rock.ray_hit(&origin, &Vector2::new(a.cos(), a.sin())) {
                        *hit = hit.min(t);
                    }
                }
            }
        }
        let ranges = hits
            .into_iter()
            .map(|d| {
                if d <= self.max_range {
                    (d + random::gaussian(rng, self.range_sigma)).clamp(0.0, self.max_range - 1e-6)
                } else {
                    self.max_range
                }
            })
            .collect();
        LaserScan {
            time,
            pose: *estimated,
            angle_min,
            angle_step,
            ranges,
            min_range: 0.0,
            max_range: self.max_range,
        }
    }
}

/// Where the stereo bench looks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum BenchOrientation {
    /// Ahead and down at the ground: what 3D navigation and the traversability map need.
    ForwardDown,
    /// Towards the horizon at `pan` radians from the rover's heading: what tracking a
    /// target needs.
    Towards { pan: f64 },
}

/// Why the stereo bench produced no depth.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StereoError {
    /// Saturated images: the image level (glare × exposure) is above the usable band.
    OverExposed { level: f64 },
    /// Dark images: the image level is below the usable band.
    UnderExposed { level: f64 },
    /// A non-finite exposure or pan angle was requested; the setting is unchanged.
    InvalidSetting,
}

impl fmt::Display for StereoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StereoError::OverExposed { level } => {
                write!(f, "stereo images over-exposed (level {level:.2})")
            }
            StereoError::UnderExposed { level } => {
                write!(f, "stereo images under-exposed (level {level:.2})")
            }
            StereoError::InvalidSetting => write!(f, "invalid stereo bench setting"),
        }
    }
}

impl std::error::Error for StereoError {}

/// Exposure settings the bench accepts.
pub const MIN_EXPOSURE: f64 = 0.1;
pub const MAX_EXPOSURE: f64 = 2.0;
/// Image levels (glare × exposure) from which depth can be computed.
pub const USABLE_LEVELS: std::ops::RangeInclusive<f64> = 0.4..=1.6;

/// Pan angles of a panoramic view, besides straight ahead.
pub const PANORAMA_PANS: [f64; 4] = [-2.0 * PI / 3.0, -PI / 3.0, PI / 3.0, 2.0 * PI / 3.0];

/// The polar sampling of one orientation: bearings (columns) and ranges (rows).
#[derive(Clone, Copy, Debug)]
struct Sampling {
    half_angle: f64,
    columns: usize,
    min_range: f64,
    range_step: f64,
    rows: usize,
    /// How far a target can be recognised.
    detection_range: f64,
}

const FORWARD_DOWN: Sampling = Sampling {
    half_angle: PI / 6.0,
    columns: 21,
    min_range: 1.0,
    range_step: 0.25,
    rows: 21,
    detection_range: 8.0,
};

const TOWARDS: Sampling = Sampling {
    half_angle: 25.0 * PI / 180.0,
    columns: 11,
    min_range: 1.5,
    range_step: 0.75,
    rows: 19,
    detection_range: 20.0,
};

/// A stereo depth image: world points on a polar grid of the field of view, column by
/// column (increasing bearing), each column by increasing range.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthPatch {
    pub time: f64,
    /// The estimated pose the points were registered with.
    pub pose: Pose,
    pub orientation: BenchOrientation,
    /// Bearing of each column relative to the rover's heading.
    pub bearings: Vec<f64>,
    pub rows: usize,
    pub points: Vec<Point3<f64>>,
}

impl DepthPatch {
    pub fn columns(&self) -> usize {
        self.bearings.len()
    }

    /// The points of one column, nearest first.
    pub fn column(&self, col: usize) -> &[Point3<f64>] {
        let start = (col * self.rows).min(self.points.len());
        let end = (start + self.rows).min(self.points.len());
        &self.points[start..end]
    }

    /// A pseudo laser scan of the obstacles in the patch (how `Segs` uses stereo
    /// depth): in each column, the nearest point that stands more than `min_height`
    /// above the lowest point seen nearer in that column.
    pub fn obstacle_scan(&self, min_height: f64, max_range: f64) -> LaserScan {
        let origin = self.pose.position();
        let ranges = (0..self.columns())
            .map(|c| {
                let mut ground = f64::INFINITY;
                for p in self.column(c) {
                    if p.z - ground > min_height {
                        return (Point2::new(p.x, p.y) - origin)
                            .norm()
                            .min(max_range - 1e-6);
                    }
                    ground = ground.min(p.z);
                }
                max_range
            })
            .collect();
        let (angle_min, angle_step) = match self.bearings.as_slice() {
            [first, second, ..] => (*first, second - first),
            [first] => (*first, 0.0),
            [] => (0.0, 0.0),
        };
        let min_range = match self.orientation {
            BenchOrientation::ForwardDown => FORWARD_DOWN.min_range,
            BenchOrientation::Towards { .. } => TOWARDS.min_range,
        };
        LaserScan {
            time: self.time,
            pose: self.pose,
            angle_min,
            angle_step,
            ranges,
            min_range,
            max_range,
        }
    }
}

/// The stereo bench: its settings, and the acquisition of depth.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StereoBench {
    orientation: BenchOrientation,
    exposure: f64,
}

impl Default for StereoBench {
    fn default() -> Self {
        Self {
            orientation: BenchOrientation::ForwardDown,
            exposure: 1.0,
        }
    }
}

impl StereoBench {
    pub fn orientation(&self) -> BenchOrientation {
        self.orientation
    }

    /// Points the bench; a `Towards` pan is wrapped into `(-π, π]`.
    pub fn set_orientation(&mut self, orientation: BenchOrientation) -> Result<(), StereoError> {
        self.orientation = match orientation {
            BenchOrientation::Towards { pan } if !pan.is_finite() => {
                return Err(StereoError::InvalidSetting);
            }
            BenchOrientation::Towards { pan } => BenchOrientation::Towards {
                pan: wrap_angle(pan),
            },
            o => o,
        };
        Ok(())
    }

    pub fn exposure(&self) -> f64 {
        self.exposure
    }

    /// Sets the exposure, clamped to the bench's range; returns the value applied.
    pub fn set_exposure(&mut self, exposure: f64) -> Result<f64, StereoError> {
        if !exposure.is_finite() {
            return Err(StereoError::InvalidSetting);
        }
        self.exposure = exposure.clamp(MIN_EXPOSURE, MAX_EXPOSURE);
        Ok(self.exposure)
    }

    fn sampling(&self) -> (Sampling, f64) {
        match self.orientation {
            BenchOrientation::ForwardDown => (FORWARD_DOWN, 0.0),
            BenchOrientation::Towards { pan } => (TOWARDS, pan),
        }
    }

    /// The sector in which the bench produces depth and can recognise a target.
    pub fn field_of_view(&self) -> FieldOfView {
        let (s, pan) = self.sampling();
        FieldOfView {
            bearing: pan,
            half_angle: s.half_angle,
            min_range: s.min_range,
            max_range: s.detection_range,
        }
    }

    /// Checks the image level under `glare` (1 in normal light).
    pub fn check_exposure(&self, glare: f64) -> Result<(), StereoError> {
        let level = glare * self.exposure;
        if level > *USABLE_LEVELS.end() || level.is_nan() {
            Err(StereoError::OverExposed { level })
        } else if level < *USABLE_LEVELS.start() {
            Err(StereoError::UnderExposed { level })
        } else {
            Ok(())
        }
    }

    /// Acquires a depth patch, or fails on a bad exposure.
    pub fn acquire(
        &self,
        world: &World,
        true_pose: &Pose,
        estimated: &Pose,
        glare: f64,
        time: f64,
        rng: &mut SimRng,
    ) -> Result<DepthPatch, StereoError> {
        self.check_exposure(glare)?;
        let (s, pan) = self.sampling();
        Ok(self.sample(s, pan, world, true_pose, estimated, time, rng))
    }

    /// A panoramic view (the paper's `panoramicView`): forward-down patches with the
    /// bench panned to each of [`PANORAMA_PANS`] and straight ahead, the ground all
    /// around the rover but behind it. The sweep is instantaneous and the bench ends
    /// in the orientation it started in.
    pub fn acquire_panorama(
        &self,
        world: &World,
        true_pose: &Pose,
        estimated: &Pose,
        glare: f64,
        time: f64,
        rng: &mut SimRng,
    ) -> Result<Vec<DepthPatch>, StereoError> {
        self.check_exposure(glare)?;
        let pans = PANORAMA_PANS.iter().copied().chain([0.0]);
        Ok(pans
            .map(|pan| self.sample(FORWARD_DOWN, pan, world, true_pose, estimated, time, rng))
            .collect())
    }

    #[allow(clippy::too_many_arguments)] // the sampling and the three views of the scene
    fn sample(
        &self,
        s: Sampling,
        pan: f64,
        world: &World,
        true_pose: &Pose,
        estimated: &Pose,
        time: f64,
        rng: &mut SimRng,
    ) -> DepthPatch {
        let step = 2.0 * s.half_angle / (s.columns - 1) as f64;
        let bearings: Vec<f64> = (0..s.columns)
            .map(|c| pan - s.half_angle + c as f64 * step)
            .collect();
        let mut points = Vec::with_capacity(s.columns * s.rows);
        for &b in &bearings {
            // One direction per column, for the truth and for the estimate: the
            // trigonometry is the acquisition's main cost.
            let (sin_t, cos_t) = (true_pose.heading + b).sin_cos();
            let (sin_e, cos_e) = (estimated.heading + b).sin_cos();
            for r in 0..s.rows {
                let range = s.min_range + r as f64 * s.range_step;
                let truth = Point2::new(true_pose.x + range * cos_t, true_pose.y + range * sin_t);
                let z_sigma = 0.003 + 0.0003 * range * range;
                let (z_noise, range_noise) = random::gaussian_pair(rng);
                let z = world.surface_at(&truth) + z_sigma * z_noise;
                let measured = range + 2.0 * z_sigma * range_noise;
                points.push(Point3::new(
                    estimated.x + measured * cos_e,
                    estimated.y + measured * sin_e,
                    z,
                ));
            }
        }
        DepthPatch {
            time,
            pose: *estimated,
            orientation: self.orientation,
            bearings,
            rows: s.rows,
            points,
        }
    }
}

/// Localisation (`pos::current`): the true pose with small white noise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Localiser {
    pub position_sigma: f64,
    pub heading_sigma: f64,
}

impl Default for Localiser {
    fn default() -> Self {
        Self {
            position_sigma: 0.02,
            heading_sigma: 0.005,
        }
    }
}

impl Localiser {
    pub fn estimate(&self, true_pose: &Pose, rng: &mut SimRng) -> Pose {
        Pose::new(
            true_pose.x + random::gaussian(rng, self.position_sigma),
            true_pose.y + random::gaussian(rng, self.position_sigma),
            true_pose.heading + random::gaussian(rng, self.heading_sigma),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::random::{Stream, stream};
    use crate::sim::world::Preset;

    #[test]
    fn laser_sees_the_rock_ahead_at_its_distance() {
        let world = Preset::Reach.build(1);
        let pose = Pose::new(10.0, 10.2, 0.0);
        let scan =
            Laser2D::default().scan(&world, &pose, &pose, 0.0, &mut stream(1, Stream::Laser));
        // Rock 0 is a disc of radius 1 at (14, 10.2): the middle beam hits at 3 m.
        let ahead = scan.range_towards(0.0).expect("ahead is in the scan");
        assert!((ahead - 3.0).abs() < 0.1, "{ahead}");
        let hit = scan
            .hits()
            .find(|(i, _)| *i == 90)
            .map(|(_, p)| p)
            .expect("hit");
        assert!((hit.x - 13.0).abs() < 0.1);
    }

    #[test]
    fn laser_matches_a_brute_force_ray_cast_all_around() {
        let world = Preset::Tour.build(4);
        let laser = Laser2D {
            fov: 1.9 * PI,
            beams: 361,
            max_range: 20.0,
            range_sigma: 0.0,
        };
        for pose in [
            world.start,
            Pose::new(30.0, 30.0, 2.5),
            Pose::new(40.0, 12.0, -3.0),
        ] {
            let scan = laser.scan(&world, &pose, &pose, 0.0, &mut stream(1, Stream::Laser));
            for (i, range) in scan.ranges.iter().enumerate() {
                let a = pose.heading + scan.angle(i);
                let brute = world.ray_cast(&pose.position(), &Vector2::new(a.cos(), a.sin()), 20.0);
                let expected = brute.map_or(20.0, |d| d.min(20.0 - 1e-6));
                assert!(
                    (range - expected).abs() < 1e-9,
                    "beam {i}: {range} vs {expected}"
                );
            }
        }
    }

    #[test]
    fn exposure_band_decides_over_and_under_exposure() {
        let mut bench = StereoBench::default();
        assert_eq!(bench.check_exposure(1.0), Ok(()));
        assert!(matches!(
            bench.check_exposure(4.0),
            Err(StereoError::OverExposed { .. })
        ));
        assert_eq!(bench.set_exposure(0.3), Ok(0.3));
        assert_eq!(bench.check_exposure(4.0), Ok(()));
        assert!(matches!(
            bench.check_exposure(1.0),
            Err(StereoError::UnderExposed { .. })
        ));
        assert_eq!(
            bench.set_exposure(f64::NAN),
            Err(StereoError::InvalidSetting)
        );
        assert_eq!(bench.set_exposure(50.0), Ok(MAX_EXPOSURE));
    }

    #[test]
    fn forward_down_depth_lies_on_the_ground_ahead() {
        let world = Preset::Reach.build(2);
        let pose = world.start;
        let patch = StereoBench::default()
            .acquire(
                &world,
                &pose,
                &pose,
                1.0,
                0.0,
                &mut stream(2, Stream::Stereo),
            )
            .expect("normal light");
        assert_eq!(patch.points.len(), 21 * 21);
        for p in &patch.points {
            let xy = Point2::new(p.x, p.y);
            assert!(
                FieldOfView {
                    bearing: 0.0,
                    half_angle: 0.53,
                    min_range: 0.9,
                    max_range: 6.1
                }
                .contains(&pose, &xy)
            );
            assert!((p.z - world.terrain.elevation_at(&xy)).abs() < 0.1);
        }
    }

    #[test]
    fn stereo_obstacle_scan_finds_a_rock() {
        let world = Preset::Reach.build(1);
        let pose = Pose::new(10.5, 10.2, 0.0);
        let patch = StereoBench::default()
            .acquire(
                &world,
                &pose,
                &pose,
                1.0,
                0.0,
                &mut stream(1, Stream::Stereo),
            )
            .expect("normal light");
        let scan = patch.obstacle_scan(0.25, 6.0);
        let ahead = scan.range_towards(0.0).expect("ahead");
        assert!((ahead - 2.5).abs() < 0.3, "{ahead}");
        let pan = StereoBench {
            orientation: BenchOrientation::Towards { pan: 2.0 },
            exposure: 1.0,
        };
        assert!(pan.field_of_view().contains(&pose, &pose.project(5.0, 2.1)));
        assert!(!pan.field_of_view().contains(&pose, &pose.project(5.0, 0.0)));
    }
}
