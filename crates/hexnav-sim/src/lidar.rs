//! A spinning multi-beam lidar (VLP-16-like) cast against the simulator's
//! block [`Terrain`], returning `sensor_msgs/PointCloud2` in the Velodyne
//! driver's `PointXYZIRT` layout.
//!
//! # The model
//! [`LidarModel`] holds the sensor's parameters (beams, elevations, azimuth
//! step, rate, range limits, range noise), with VLP-16 defaults;
//! [`LidarModel::validate`] turns it into a [`Lidar`] with its direction
//! tables, or says which parameter is nonsense. Beams are evenly spaced in
//! elevation, ring 0 the lowest; azimuths run counter-clockwise about the
//! lidar's +z from its +x, `0, step, 2 step, ...` for one revolution. The
//! whole revolution is cast from one pose (no motion during a scan); each
//! point's `time` says when in the revolution it was fired.
//!
//! # Casting
//! The terrain is a union of columns: a cell with ground is solid from its
//! height down, a void (NaN) or anything outside the world is empty. A ray
//! enters the ground either through the vertical face of the cell it is
//! entering (its height there is below that cell's top: a taller cell, or a
//! cell with ground after a void or the world's edge) or through the top of
//! the cell it is in, where its height crosses the cell's. [`cast_ray`]
//! finds the first such entry exactly with a 2-D DDA (Amanatides & Woo)
//! over the cells the ray's horizontal projection crosses, visiting each
//! cell once. It stops at the ray's range, where the ray leaves the world
//! (a straight line never re-enters a rectangle), or when the ray is above
//! the highest ground and not descending. A line through a cell corner
//! (to 1e-12 of its distance) touches all four cells there, so a ray
//! exactly through the corner of a taller cell meets its vertical edge, as
//! with parry's inclusive edges. Without that, rounding would pick the side
//! such a ray passes on, and a lidar at a cell centre with an azimuth along
//! a diagonal sends whole columns of rays exactly through corners. A ray
//! with (almost) no horizontal component, less than 1e-12 of its length,
//! is cast against its own cell only. A ray that starts under the ground
//! hits at distance 0 with a zero normal (parry's convention for a ray
//! starting inside a solid).
//!
//! **The spinning fast path.** When the lidar's spin axis is vertical in
//! the world (body level, lidar upright), the beams of one azimuth share one
//! horizontal line. Parametrised by the horizontal distance `s`, beam `k`
//! is at height `z0 + s tan(e_k)`: a lower beam is below a higher one at
//! every `s`, so if the higher beam is in the ground at `s` so is the lower
//! one, and first-hit distances never decrease with elevation. The fast path
//! marches the cells of the line once, keeping the lowest beam not yet
//! resolved: in each cell it checks that beam, and after a hit (or once that
//! beam has run out of range) the next beam in the same cell; a beam that
//! does not hit in a cell means no higher beam does. A single ray is the
//! same march with one beam, so the fast path gives the same hits as casting
//! each ray ([`Raycaster::DdaPerRay`]; the tests compare whole scans); when
//! the lidar is tilted the scan falls back to casting each ray.
//!
//! **The reference.** [`TerrainMesh`] casts with parry3d against
//! [`Terrain::to_trimesh`], the same ground as triangles. parry's `solid`
//! flag has no effect on a 3-D `TriMesh` (triangles have no inside), so a
//! ray under the ground finds the next surface there; from above the ground
//! the two casters agree (see the tests: distances within 1e-4 m, the same
//! normals). The mesh is in `f32`, so its hits carry ~1e-6 m of rounding.
//!
//! # The cloud
//! Points are in the lidar frame, azimuth-major and by ring within an
//! azimuth, little-endian, `height` 1, `is_dense` (no NaN points: rays with
//! no return are left out). A point is kept when its range after noise is
//! within `[min_range_m, max_range_m]`; rays are cast a little further than
//! `max_range_m` (four noise sigmas) so that noise moves returns across the
//! limit both ways. Fields, as `velodyne_pointcloud::PointXYZIRT`:
//!
//! | field       | type      | offset |
//! |-------------|-----------|--------|
//! | `x` `y` `z` | `FLOAT32` | 0, 4, 8 |
//! | `intensity` | `FLOAT32` | 12     |
//! | `ring`      | `UINT16`  | 16     |
//! | `time`      | `FLOAT32` | 18     |
//!
//! `point_step` 22. `time` is seconds after the scan's stamp (the start of
//! the revolution): azimuth index / steps per revolution / rate. Intensity is
//! a Lambertian-like return, `100 |cos(incidence)| / (1 + 0.02 r)` with the
//! incidence angle between the ray and the surface normal and `r` the range
//! in metres: 100 for a surface faced head-on at the sensor, falling with
//! grazing angle and distance (there is no material in the terrain).
//!
//! Speed (`benches/lidar.rs`: one scan of 28,800 rays on a 200 x 200 cell
//! terrain, noise and the cloud included; one core of this 2-core machine,
//! medians measured while other builds ran): the fast path 3.0 ms
//! (9.7 M rays/s), the DDA one ray at a time 16 ms (1.8 M rays/s), parry
//! 33 ms (0.9 M rays/s). The march visits ~67 cells an azimuth there, the
//! rest (noise, intensity, the point bytes) is a quarter of the fast path.
//!
//! Pure: no I/O, no clock; noise comes from the caller's generator. Nothing
//! here panics on any input: a non-finite pose gives an empty cloud, a
//! malformed terrain (no cells, a non-positive resolution) no returns.

use std::f64::consts::TAU;
use std::fmt;
use std::str::FromStr;

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use parry3d::math::Vector as ParryVector;
use parry3d::query::{Ray, RayCast};
use parry3d::shape::TriMesh;
use rand::Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::terrain::Terrain;
use hexnav_msgs::builtin_interfaces::Time;
use hexnav_msgs::sensor_msgs::{PointCloud2, PointField};
use hexnav_msgs::std_msgs::Header;

/// Most beams a model may have.
pub const MAX_BEAMS: u32 = 1024;

/// Most rays a scan may cast (2^24, about 16.8 million).
pub const MAX_RAYS_PER_SCAN: u64 = 1 << 24;

/// Bytes per point of the cloud ([`Lidar::scan`]).
pub const POINT_STEP: u32 = 22;

/// A ray whose horizontal component is below this fraction of its length
/// is cast as vertical (it moves less than 3e-11 m sideways in 30 m).
const VERTICAL_TOLERANCE: f64 = 1e-12;

/// The spin axis counts as vertical when its horizontal components are
/// within this of zero (a level pose built from a yaw is exactly vertical).
const UPRIGHT_TOLERANCE: f64 = 1e-12;

/// A line passing a cell corner within this fraction of its distance
/// (at least 1e-12 m) passes through the corner: it touches all four cells.
const CORNER_TOLERANCE: f64 = 1e-12;

/// How far past `max_range_m` rays are cast, in noise sigmas.
const NOISE_MARGIN_SIGMAS: f64 = 4.0;

/// Why a lidar model, a ray-caster name or a mesh cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LidarError {
    /// A parameter of the model is out of its range.
    #[error("lidar model: {field} = {value}, expected {expected}")]
    InvalidModel {
        /// The parameter, as named in [`LidarModel`].
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it should be.
        expected: &'static str,
    },
    /// The model asks for more rays a scan than [`MAX_RAYS_PER_SCAN`].
    #[error("lidar model: {rays} rays per scan (beams x azimuth steps), at most {max}")]
    TooManyRays {
        /// Beams times azimuth steps per revolution.
        rays: u64,
        /// [`MAX_RAYS_PER_SCAN`].
        max: u64,
    },
    /// A ray-caster name that is none of `dda`, `dda-per-ray`, `parry`.
    #[error("unknown ray caster '{0}', expected dda, dda-per-ray or parry")]
    UnknownRaycaster(String),
    /// The terrain has no ground to build a triangle mesh of.
    #[error("terrain: no ground to build a triangle mesh of")]
    NoGround,
}

/// A spinning multi-beam lidar's parameters, VLP-16 by default. Validate
/// with [`LidarModel::validate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LidarModel {
    /// Beams (rings), evenly spaced from `min_elevation_deg` (ring 0) to
    /// `max_elevation_deg`; one beam is at `min_elevation_deg`.
    pub beams: u32,
    /// Elevation of the lowest beam above the lidar's xy plane \[deg\].
    pub min_elevation_deg: f64,
    /// Elevation of the highest beam \[deg\].
    pub max_elevation_deg: f64,
    /// Azimuth between successive firings \[deg\]; a revolution has
    /// `360 / azimuth_step_deg` steps (rounded up unless within 1e-6 of a
    /// whole number).
    pub azimuth_step_deg: f64,
    /// Revolutions per second \[Hz\].
    pub rate_hz: f64,
    /// Shortest range returned \[m\].
    pub min_range_m: f64,
    /// Longest range returned \[m\].
    pub max_range_m: f64,
    /// Standard deviation of the Gaussian range noise \[m\].
    pub range_noise_m: f64,
}

impl Default for LidarModel {
    /// A Velodyne VLP-16 at 10 Hz: 16 beams over -15..+15 deg, 0.2 deg
    /// azimuth steps (1800 a revolution), 0.3-30 m, 2 cm noise.
    fn default() -> Self {
        Self {
            beams: 16,
            min_elevation_deg: -15.0,
            max_elevation_deg: 15.0,
            azimuth_step_deg: 0.2,
            rate_hz: 10.0,
            min_range_m: 0.3,
            max_range_m: 30.0,
            range_noise_m: 0.02,
        }
    }
}

impl LidarModel {
    /// Checks every parameter and builds the lidar's direction tables.
    ///
    /// Errors: no beams or more than [`MAX_BEAMS`]; an elevation outside
    /// -90..=90 deg or the lowest above the highest; an azimuth step outside
    /// (0, 360] deg; a rate that is not positive; a negative minimum range,
    /// a maximum not above it; negative noise; anything NaN or infinite;
    /// more than [`MAX_RAYS_PER_SCAN`] rays a scan.
    pub fn validate(&self) -> Result<Lidar, LidarError> {
        let invalid = |field, value: f64, expected| LidarError::InvalidModel {
            field,
            value,
            expected,
        };
        let finite_positive = |x: f64| x.is_finite() && x > 0.0;
        let finite_non_negative = |x: f64| x.is_finite() && x >= 0.0;
        if !(1..=MAX_BEAMS).contains(&self.beams) {
            return Err(invalid("beams", f64::from(self.beams), "1 ..= 1024"));
        }
        let elevation_range = -90.0..=90.0;
        if !elevation_range.contains(&self.min_elevation_deg) {
            return Err(invalid(
                "min_elevation_deg",
                self.min_elevation_deg,
                "within -90 ..= 90",
            ));
        }
        if !elevation_range.contains(&self.max_elevation_deg) {
            return Err(invalid(
                "max_elevation_deg",
                self.max_elevation_deg,
                "within -90 ..= 90",
            ));
        }
        if self.max_elevation_deg < self.min_elevation_deg {
            return Err(invalid(
                "max_elevation_deg",
                self.max_elevation_deg,
                "at least min_elevation_deg",
            ));
        }
        if !(finite_positive(self.azimuth_step_deg) && self.azimuth_step_deg <= 360.0) {
            return Err(invalid(
                "azimuth_step_deg",
                self.azimuth_step_deg,
                "in (0, 360]",
            ));
        }
        if !finite_positive(self.rate_hz) {
            return Err(invalid("rate_hz", self.rate_hz, "finite and > 0"));
        }
        if !finite_non_negative(self.min_range_m) {
            return Err(invalid("min_range_m", self.min_range_m, "finite and >= 0"));
        }
        if !(self.max_range_m.is_finite() && self.max_range_m > self.min_range_m) {
            return Err(invalid(
                "max_range_m",
                self.max_range_m,
                "finite and > min_range_m",
            ));
        }
        if !finite_non_negative(self.range_noise_m) {
            return Err(invalid(
                "range_noise_m",
                self.range_noise_m,
                "finite and >= 0",
            ));
        }
        let turns = 360.0 / self.azimuth_step_deg;
        let steps = if (turns - turns.round()).abs() < 1e-6 {
            turns.round()
        } else {
            turns.ceil()
        };
        // Saturating float-to-int conversion: a huge count fails below.
        let steps = steps as u64;
        let rays = steps.saturating_mul(u64::from(self.beams));
        if rays > MAX_RAYS_PER_SCAN {
            return Err(LidarError::TooManyRays {
                rays,
                max: MAX_RAYS_PER_SCAN,
            });
        }
        Ok(Lidar::new(*self, steps as usize))
    }

    /// The elevation of ring `beam` \[deg\] (ring 0 the lowest).
    pub fn elevation_deg(&self, beam: usize) -> f64 {
        if self.beams <= 1 {
            return self.min_elevation_deg;
        }
        let span = self.max_elevation_deg - self.min_elevation_deg;
        self.min_elevation_deg + span * beam as f64 / f64::from(self.beams - 1)
    }
}

/// Which ray caster a scan uses, by name: `dda` (the default), `dda-per-ray`
/// or `parry` (for the simulator's `--raycast`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RaycastMethod {
    /// The exact DDA, with the spinning fast path when the lidar is upright.
    #[default]
    Dda,
    /// The exact DDA, one ray at a time (the fast path's reference).
    DdaPerRay,
    /// parry3d against the terrain's triangle mesh (the independent
    /// reference; slower).
    Parry,
}

impl RaycastMethod {
    /// Every method, in the order of their names.
    pub const ALL: [RaycastMethod; 3] = [Self::Dda, Self::DdaPerRay, Self::Parry];

    /// The method's name: `dda`, `dda-per-ray` or `parry`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Dda => "dda",
            Self::DdaPerRay => "dda-per-ray",
            Self::Parry => "parry",
        }
    }
}

impl fmt::Display for RaycastMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for RaycastMethod {
    type Err = LidarError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| LidarError::UnknownRaycaster(s.to_owned()))
    }
}

/// A ray caster ready for one terrain.
#[derive(Debug, Clone)]
pub enum Raycaster {
    /// The exact DDA over the terrain's cells; a scan from an upright lidar
    /// takes the spinning fast path.
    Dda,
    /// The exact DDA, one ray at a time, however the lidar is posed.
    DdaPerRay,
    /// parry3d against the triangle mesh of the terrain it was built from.
    Parry(Box<TerrainMesh>),
}

impl Raycaster {
    /// The caster of a method for `terrain` (parry builds the terrain's
    /// mesh; fails only if it has no ground).
    pub fn new(method: RaycastMethod, terrain: &Terrain) -> Result<Self, LidarError> {
        Ok(match method {
            RaycastMethod::Dda => Self::Dda,
            RaycastMethod::DdaPerRay => Self::DdaPerRay,
            RaycastMethod::Parry => Self::Parry(Box::new(TerrainMesh::new(terrain)?)),
        })
    }

    /// The method of this caster.
    pub fn method(&self) -> RaycastMethod {
        match self {
            Self::Dda => RaycastMethod::Dda,
            Self::DdaPerRay => RaycastMethod::DdaPerRay,
            Self::Parry(_) => RaycastMethod::Parry,
        }
    }

    /// The first hit of one ray within `max_range_m` (see [`cast_ray`]);
    /// the parry caster ignores `terrain` and uses its mesh.
    pub fn cast_ray(
        &self,
        terrain: &Terrain,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        max_range_m: f64,
    ) -> Option<RayHit> {
        match self {
            Self::Dda | Self::DdaPerRay => cast_ray(terrain, origin, dir, max_range_m),
            Self::Parry(mesh) => mesh.cast_ray(origin, dir, max_range_m),
        }
    }
}

/// Where a ray first meets the ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Distance from the ray's origin along its direction \[m\].
    pub distance_m: f64,
    /// Unit surface normal in the world, facing the ray: `+z` for a cell
    /// top, `±x` / `±y` for a vertical face; zero if the ray started under
    /// the ground.
    pub normal: Vector3<f64>,
}

/// What one scan did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ScanStats {
    /// Rays cast (0 for a non-finite pose).
    pub rays: usize,
    /// Rays that met the ground within the cast range.
    pub hits: usize,
    /// Points in the cloud (hits whose noisy range is within the limits).
    pub returns: usize,
    /// True if the spinning fast path cast the scan.
    pub spinning_fast_path: bool,
}

/// One beam of a fan that shares a horizontal line: the vertical component
/// of its unit direction and metres along the ray per horizontal metre.
#[derive(Debug, Clone, Copy)]
struct FanBeam {
    dz: f64,
    t_per_s: f64,
}

/// A validated [`LidarModel`] with its direction tables: the lidar that
/// scans.
#[derive(Debug, Clone)]
pub struct Lidar {
    model: LidarModel,
    /// Per ring, ascending: `(sin, cos)` of the elevation.
    elevations: Vec<(f64, f64)>,
    /// Per azimuth step: `(cos, sin)` of the azimuth.
    azimuths: Vec<(f64, f64)>,
    /// Per ring: the fan beam of an upright lidar.
    fan: Vec<FanBeam>,
    /// Rings `fan_rings` are not vertical (the others, at the ends, are).
    fan_rings: std::ops::Range<usize>,
}

impl Lidar {
    fn new(model: LidarModel, steps: usize) -> Self {
        let elevations: Vec<(f64, f64)> = (0..model.beams as usize)
            .map(|k| model.elevation_deg(k).to_radians().sin_cos())
            .collect();
        let azimuths = (0..steps)
            .map(|a| {
                let (sin, cos) = (a as f64 * model.azimuth_step_deg).to_radians().sin_cos();
                (cos, sin)
            })
            .collect();
        let fan = elevations
            .iter()
            .map(|&(sin, cos)| FanBeam {
                dz: sin,
                t_per_s: 1.0 / cos,
            })
            .collect();
        let slanted = |&(_, cos): &(f64, f64)| cos >= VERTICAL_TOLERANCE;
        let first = elevations.iter().position(slanted).unwrap_or(0);
        let last = elevations.iter().rposition(slanted).map_or(0, |k| k + 1);
        Self {
            model,
            elevations,
            azimuths,
            fan,
            fan_rings: first..last.max(first),
        }
    }

    /// The model this lidar was validated from.
    pub fn model(&self) -> &LidarModel {
        &self.model
    }

    /// Azimuth steps per revolution.
    pub fn steps_per_revolution(&self) -> usize {
        self.azimuths.len()
    }

    /// Rays per scan: beams x azimuth steps.
    pub fn rays_per_scan(&self) -> usize {
        self.azimuths.len() * self.elevations.len()
    }

    /// The unit direction of ring `beam` at azimuth step `step`, in the
    /// lidar frame; `None` outside the tables.
    pub fn direction(&self, step: usize, beam: usize) -> Option<Vector3<f64>> {
        let &(cos_a, sin_a) = self.azimuths.get(step)?;
        let &(sin_e, cos_e) = self.elevations.get(beam)?;
        Some(Vector3::new(cos_e * cos_a, cos_e * sin_a, sin_e))
    }

    /// One revolution with the DDA caster (the spinning fast path when the
    /// lidar is upright): the cloud in the lidar frame, stamped `stamp` (the
    /// start of the revolution) in `frame_id`. See the module docs for the
    /// layout; a non-finite pose gives an empty cloud.
    pub fn scan(
        &self,
        terrain: &Terrain,
        world_from_lidar: &Isometry3<f64>,
        stamp: Time,
        frame_id: &str,
        rng: &mut impl Rng,
    ) -> PointCloud2 {
        self.scan_with(
            &Raycaster::Dda,
            terrain,
            world_from_lidar,
            stamp,
            frame_id,
            rng,
        )
        .0
    }

    /// [`Lidar::scan`] with a chosen caster, and what the scan did. The
    /// same generator state gives the same noise whatever the caster.
    pub fn scan_with(
        &self,
        caster: &Raycaster,
        terrain: &Terrain,
        world_from_lidar: &Isometry3<f64>,
        stamp: Time,
        frame_id: &str,
        rng: &mut impl Rng,
    ) -> (PointCloud2, ScanStats) {
        let model = &self.model;
        let sigma_m = model.range_noise_m;
        let cast_range_m = model.max_range_m + NOISE_MARGIN_SIGMAS * sigma_m;
        let world_rot_lidar = rotation_matrix(world_from_lidar);
        let seconds_per_step = 1.0 / (self.azimuths.len() as f64 * model.rate_hz);
        let mut stats = ScanStats::default();
        let mut data = Vec::with_capacity(self.rays_per_scan() * POINT_STEP as usize);
        let mut noise = Gaussian::default();
        let fast_path = self.cast_each_step(
            caster,
            terrain,
            world_from_lidar,
            cast_range_m,
            |step, hits| {
                let time_s = (step as f64 * seconds_per_step) as f32;
                for (beam, hit) in hits.iter().enumerate() {
                    let Some(hit) = hit else { continue };
                    stats.hits += 1;
                    let range_m = if sigma_m > 0.0 {
                        hit.distance_m + sigma_m * noise.sample(rng)
                    } else {
                        hit.distance_m
                    };
                    if !(model.min_range_m..=model.max_range_m).contains(&range_m) {
                        continue;
                    }
                    let Some(dir_in_lidar) = self.direction(step, beam) else {
                        continue;
                    };
                    let cos_incidence = (world_rot_lidar * dir_in_lidar).dot(&hit.normal).abs();
                    let intensity = 100.0 * cos_incidence / (1.0 + 0.02 * range_m);
                    let point = dir_in_lidar * range_m;
                    let mut bytes = [0u8; POINT_STEP as usize];
                    for (i, v) in [point.x, point.y, point.z, intensity]
                        .into_iter()
                        .enumerate()
                    {
                        bytes[4 * i..4 * i + 4].copy_from_slice(&(v as f32).to_le_bytes());
                    }
                    // beam < MAX_BEAMS fits a u16.
                    bytes[16..18].copy_from_slice(&(beam as u16).to_le_bytes());
                    bytes[18..22].copy_from_slice(&time_s.to_le_bytes());
                    data.extend_from_slice(&bytes);
                    stats.returns += 1;
                }
            },
        );
        if let Some(fast_path) = fast_path {
            stats.rays = self.rays_per_scan();
            stats.spinning_fast_path = fast_path;
        }
        (velodyne_cloud(stamp, frame_id, data), stats)
    }

    /// The noiseless first hit of every ray of one revolution within
    /// `max_range_m`, azimuth-major (`step * beams + beam`); `None` for every
    /// ray if the pose is not finite or the range NaN.
    pub fn cast_scan(
        &self,
        caster: &Raycaster,
        terrain: &Terrain,
        world_from_lidar: &Isometry3<f64>,
        max_range_m: f64,
    ) -> Vec<Option<RayHit>> {
        let mut all = Vec::with_capacity(self.rays_per_scan());
        let cast =
            self.cast_each_step(caster, terrain, world_from_lidar, max_range_m, |_, hits| {
                all.extend_from_slice(hits)
            });
        if cast.is_none() {
            all.resize(self.rays_per_scan(), None);
        }
        all
    }

    /// Casts every ray of a revolution, handing each azimuth step's hits
    /// (by ring) to `visit`. Returns whether the fast path ran, or `None`
    /// (and visits nothing) if the pose is not finite or the range NaN.
    fn cast_each_step(
        &self,
        caster: &Raycaster,
        terrain: &Terrain,
        world_from_lidar: &Isometry3<f64>,
        max_range_m: f64,
        mut visit: impl FnMut(usize, &[Option<RayHit>]),
    ) -> Option<bool> {
        let t = world_from_lidar.translation.vector;
        let q = world_from_lidar.rotation.quaternion();
        if max_range_m.is_nan() || !t.iter().chain(q.coords.iter()).all(|v| v.is_finite()) {
            return None;
        }
        let m = rotation_matrix(world_from_lidar);
        let origin = Point3::from(t);
        let view = TerrainView::of(terrain);
        let upright = m[(0, 2)].abs() <= UPRIGHT_TOLERANCE
            && m[(1, 2)].abs() <= UPRIGHT_TOLERANCE
            && m[(2, 2)] > 0.0;
        let fast_path = matches!(caster, Raycaster::Dda) && upright;
        let mut hits = vec![None; self.elevations.len()];
        for (step, &(cos_a, sin_a)) in self.azimuths.iter().enumerate() {
            hits.fill(None);
            match (fast_path, caster, &view) {
                (true, _, Some(view)) => {
                    let ux = m[(0, 0)] * cos_a + m[(0, 1)] * sin_a;
                    let uy = m[(1, 0)] * cos_a + m[(1, 1)] * sin_a;
                    let norm = ux.hypot(uy);
                    let rings = self.fan_rings.clone();
                    view.march_fan(
                        &origin,
                        [ux / norm, uy / norm],
                        &self.fan[rings.clone()],
                        max_range_m,
                        &mut hits[rings.clone()],
                    );
                    let vertical = (0..rings.start).chain(rings.end..self.elevations.len());
                    for beam in vertical {
                        let dz = self.elevations[beam].0.signum();
                        hits[beam] = view.cast_vertical(&origin, dz, max_range_m);
                    }
                }
                (_, Raycaster::Dda | Raycaster::DdaPerRay, Some(view)) => {
                    for (beam, hit) in hits.iter_mut().enumerate() {
                        let (sin_e, cos_e) = self.elevations[beam];
                        let dir = m * Vector3::new(cos_e * cos_a, cos_e * sin_a, sin_e);
                        *hit = view.cast_ray(&origin, &dir, max_range_m);
                    }
                }
                (_, Raycaster::Parry(mesh), _) => {
                    for (beam, hit) in hits.iter_mut().enumerate() {
                        let (sin_e, cos_e) = self.elevations[beam];
                        let dir = m * Vector3::new(cos_e * cos_a, cos_e * sin_a, sin_e);
                        *hit = mesh.cast_ray(&origin, &dir, max_range_m);
                    }
                }
                // A malformed terrain has no ground.
                (_, _, None) => {}
            }
            visit(step, &hits);
        }
        Some(fast_path)
    }
}

/// The rotation of a pose as a matrix.
fn rotation_matrix(iso: &Isometry3<f64>) -> Matrix3<f64> {
    iso.rotation.to_rotation_matrix().into_inner()
}

/// The fields of the Velodyne `PointXYZIRT` layout.
pub fn velodyne_fields() -> Vec<PointField> {
    let field = |name: &str, offset, datatype| PointField {
        name: name.to_owned(),
        offset,
        datatype,
        count: 1,
    };
    vec![
        field("x", 0, PointField::FLOAT32),
        field("y", 4, PointField::FLOAT32),
        field("z", 8, PointField::FLOAT32),
        field("intensity", 12, PointField::FLOAT32),
        field("ring", 16, PointField::UINT16),
        field("time", 18, PointField::FLOAT32),
    ]
}

/// An unordered Velodyne cloud of `data` (whole points).
fn velodyne_cloud(stamp: Time, frame_id: &str, data: Vec<u8>) -> PointCloud2 {
    let width = u32::try_from(data.len() / POINT_STEP as usize).unwrap_or(u32::MAX);
    PointCloud2 {
        header: Header::new(stamp, frame_id),
        height: 1,
        width,
        fields: velodyne_fields(),
        is_bigendian: false,
        point_step: POINT_STEP,
        row_step: width.saturating_mul(POINT_STEP),
        data,
        is_dense: true,
    }
}

/// Standard normal samples by the Box-Muller transform (polar form), two
/// per pair of uniforms.
#[derive(Debug, Default)]
struct Gaussian {
    spare: Option<f64>,
}

impl Gaussian {
    fn sample(&mut self, rng: &mut impl Rng) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // Marsaglia's polar form (no trigonometry): a uniform point in the
        // unit disc, 79% of tries. A generator that never lands there (a
        // broken one) gets the trigonometric form from its last pair.
        let (mut u, mut v) = (0.0, 0.0);
        for _ in 0..64 {
            u = 2.0 * rng.random::<f64>() - 1.0;
            v = 2.0 * rng.random::<f64>() - 1.0;
            let r2 = u * u + v * v;
            if r2 > 0.0 && r2 < 1.0 {
                let f = (-2.0 * r2.ln() / r2).sqrt();
                self.spare = Some(v * f);
                return u * f;
            }
        }
        // u1 in (0, 1] keeps the logarithm finite.
        let radius = (-2.0 * (1.0 - (u + 1.0) / 2.0).max(f64::MIN_POSITIVE).ln()).sqrt();
        let (sin, cos) = (TAU * (v + 1.0) / 2.0).sin_cos();
        self.spare = Some(radius * sin);
        radius * cos
    }
}

/// The unit direction of a ray worth casting: `None` for a non-finite
/// origin, a zero or non-finite direction, or a NaN range.
fn usable_ray(origin: &Point3<f64>, dir: &Vector3<f64>, max_range_m: f64) -> Option<Vector3<f64>> {
    let norm = dir.norm();
    let usable = origin.iter().all(|v| v.is_finite())
        && norm.is_finite()
        && norm > 0.0
        && !max_range_m.is_nan();
    usable.then(|| dir / norm)
}

/// The first hit of a ray on the terrain within `max_range_m`, by the exact
/// DDA (see the module docs). `dir` need not be unit; distances are along
/// the unit direction. `None` if nothing is hit, or for a non-finite origin,
/// a zero or non-finite direction, a NaN range, or a malformed terrain.
pub fn cast_ray(
    terrain: &Terrain,
    origin: &Point3<f64>,
    dir: &Vector3<f64>,
    max_range_m: f64,
) -> Option<RayHit> {
    TerrainView::of(terrain)?.cast_ray(origin, dir, max_range_m)
}

/// The terrain's cells as the DDA reads them.
#[derive(Debug, Clone, Copy)]
struct TerrainView<'a> {
    heights: &'a [f32],
    rows: usize,
    cols: usize,
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
    resolution_m: f64,
    max_height_m: f64,
}

impl<'a> TerrainView<'a> {
    /// `None` for a terrain without cells or with a resolution or origin
    /// that is not finite and positive.
    fn of(terrain: &'a Terrain) -> Option<Self> {
        let resolution_m = terrain.resolution();
        let (x0, y0, x1, y1) = terrain.bounds();
        let heights = terrain.heights().as_slice();
        let (rows, cols) = (terrain.rows(), terrain.cols());
        let usable = resolution_m.is_finite()
            && resolution_m > 0.0
            && [x0, y0, x1, y1].iter().all(|v| v.is_finite())
            && rows > 0
            && cols > 0
            && heights.len() == rows * cols;
        usable.then_some(Self {
            heights,
            rows,
            cols,
            x0,
            y0,
            x1,
            y1,
            resolution_m,
            max_height_m: f64::from(terrain.max_height()),
        })
    }

    /// The ground height of cell `(row, col)` (NaN for a void).
    fn height(&self, row: usize, col: usize) -> f32 {
        self.heights[row * self.cols + col]
    }

    /// The cell index along one axis of coordinate `v` from `lo`, clamped.
    fn index(&self, v: f64, lo: f64, n: usize) -> usize {
        // Saturating conversion; NaN becomes 0.
        let i = ((v - lo) / self.resolution_m).floor() as i64;
        i.clamp(0, n as i64 - 1) as usize
    }

    /// See [`cast_ray`].
    fn cast_ray(
        &self,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        max_range_m: f64,
    ) -> Option<RayHit> {
        let d = usable_ray(origin, dir, max_range_m)?;
        let horizontal = d.x.hypot(d.y);
        if horizontal < VERTICAL_TOLERANCE {
            return self.cast_vertical(origin, d.z, max_range_m);
        }
        let beam = FanBeam {
            dz: d.z,
            t_per_s: 1.0 / horizontal,
        };
        let mut hit = [None];
        self.march_fan(
            origin,
            [d.x / horizontal, d.y / horizontal],
            &[beam],
            max_range_m,
            &mut hit,
        );
        hit[0]
    }

    /// A vertical ray (`dz` its sign) against the cell under its origin.
    fn cast_vertical(&self, origin: &Point3<f64>, dz: f64, max_range_m: f64) -> Option<RayHit> {
        let inside =
            (self.x0..self.x1).contains(&origin.x) && (self.y0..self.y1).contains(&origin.y);
        if !inside {
            return None;
        }
        let col = self.index(origin.x, self.x0, self.cols);
        let row = self.index(origin.y, self.y0, self.rows);
        let h = f64::from(self.height(row, col));
        if !h.is_finite() {
            return None;
        }
        if origin.z < h {
            return Some(RayHit {
                distance_m: 0.0,
                normal: Vector3::zeros(),
            });
        }
        let distance_m = origin.z - h;
        (dz < 0.0 && distance_m <= max_range_m).then_some(RayHit {
            distance_m,
            normal: Vector3::z(),
        })
    }

    /// Casts a fan of beams that share the horizontal unit direction `u`
    /// from `origin`, sorted by ascending slope (`dz * t_per_s`), writing
    /// each beam's first hit within `max_range_m` into `hits` (left `None`
    /// for a miss). One beam is [`cast_ray`]; many are the fast path.
    fn march_fan(
        &self,
        origin: &Point3<f64>,
        u: [f64; 2],
        beams: &[FanBeam],
        max_range_m: f64,
        hits: &mut [Option<RayHit>],
    ) {
        let n = beams.len().min(hits.len());
        // The horizontal distance the farthest-reaching beam covers.
        let reach_s = beams[..n]
            .iter()
            .map(|b| max_range_m / b.t_per_s)
            .fold(0.0f64, f64::max);
        // Clip the line to the world: s in [s_lo, s_hi]; the normal of the
        // face a ray entering from outside crosses (zero if it starts inside).
        let (mut s_lo, mut s_hi) = (0.0f64, reach_s);
        let mut entry_normal = Vector3::zeros();
        let axes = [
            (origin.x, u[0], self.x0, self.x1, Vector3::x()),
            (origin.y, u[1], self.y0, self.y1, Vector3::y()),
        ];
        for (o, du, lo, hi, axis) in axes {
            if du == 0.0 {
                if !(lo..hi).contains(&o) {
                    return;
                }
                continue;
            }
            let (a, b) = ((lo - o) / du, (hi - o) / du);
            let (near, far) = if a <= b { (a, b) } else { (b, a) };
            if near > s_lo {
                s_lo = near;
                entry_normal = -axis * du.signum();
            }
            s_hi = s_hi.min(far);
        }
        // (Neither is NaN: `min`, `max` and `>` skip NaNs.)
        if s_lo > s_hi || n == 0 {
            return;
        }
        let res = self.resolution_m;
        let mut col = self.index(origin.x + s_lo * u[0], self.x0, self.cols);
        let mut row = self.index(origin.y + s_lo * u[1], self.y0, self.rows);
        // The s at which the line crosses the next cell edge along an axis:
        // from each edge's own coordinate (no error builds up along the
        // line), by a reciprocal (no division on the march's critical path);
        // infinite along an axis the line does not move on. Nothing below is
        // NaN, so plain comparisons stand for min and max.
        let axis_edge = |o: f64, du: f64, lo: f64| {
            let (inv, ahead, never) = if du == 0.0 {
                (0.0, 0, f64::INFINITY)
            } else {
                (1.0 / du, usize::from(du > 0.0), 0.0)
            };
            move |i: usize| (lo + (i + ahead) as f64 * res - o) * inv + never
        };
        let (edge_x, edge_y) = (
            axis_edge(origin.x, u[0], self.x0),
            axis_edge(origin.y, u[1], self.y0),
        );
        // Steps as wrapping additions: below 0 wraps past the world too.
        let (dcol, drow) = (
            if u[0] > 0.0 { 1 } else { usize::MAX },
            if u[1] > 0.0 { 1 } else { usize::MAX },
        );
        let mut fan = Fan {
            beams: &beams[..n],
            hits: &mut hits[..n],
            z0: origin.z,
            max_range_m,
            max_height_m: self.max_height_m,
            normals: [
                entry_normal,
                -Vector3::x() * u[0].signum(),
                -Vector3::y() * u[1].signum(),
            ],
            next: 0,
        };
        let mut entry = Entry::Start;
        let mut s_in = s_lo;
        // The lowest unresolved beam, kept at hand: most cells only need
        // the test whether it meets the ground in them (then `Fan::cell`
        // resolves it and any beams above it that do too).
        let mut lowest = fan.beams[0];
        loop {
            let (next_x, next_y) = (edge_x(col), edge_y(row));
            let nearer = lesser(next_x, next_y);
            let s_out = greater(lesser(nearer, s_hi), s_in);
            // `Fan::cell`'s test for the lowest beam, the same expressions
            // (a NaN height, a void, fails it).
            let h = self.height(row, col);
            let ground = f64::from(h);
            let z_in = fan.z0 + s_in * lowest.t_per_s * lowest.dz;
            let z_out = fan.z0 + s_out * lowest.t_per_s * lowest.dz;
            if z_in < ground || (lowest.dz < 0.0 && z_out <= ground) {
                if fan.cell(h, s_in, s_out, entry) {
                    return;
                }
                let Some(&b) = fan.beams.get(fan.next) else {
                    return;
                };
                lowest = b;
            } else if lowest.dz >= 0.0 && z_out > fan.max_height_m {
                // Rising above all the ground: every beam left does.
                return;
            }
            if s_out >= s_hi {
                return;
            }
            s_in = greater(nearer, s_in);
            if (next_x - next_y).abs() <= CORNER_TOLERANCE * greater(nearer, 1.0) {
                // Through a cell corner: the two cells beside the diagonal
                // step touch the line there; check both, then step across.
                let (beside_col, beside_row) = (col.wrapping_add(dcol), row.wrapping_add(drow));
                if beside_col < self.cols
                    && fan.cell(self.height(row, beside_col), s_in, s_in, Entry::X)
                {
                    return;
                }
                if beside_row < self.rows
                    && fan.cell(self.height(beside_row, col), s_in, s_in, Entry::Y)
                {
                    return;
                }
                let Some(&b) = fan.beams.get(fan.next) else {
                    return;
                };
                lowest = b;
                (col, row, entry) = (beside_col, beside_row, Entry::X);
            } else if next_x < next_y {
                col = col.wrapping_add(dcol);
                entry = Entry::X;
            } else {
                row = row.wrapping_add(drow);
                entry = Entry::Y;
            }
            if col >= self.cols || row >= self.rows {
                return;
            }
        }
    }
}

/// The smaller of two numbers that are not NaN.
#[inline]
fn lesser(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// The larger of two numbers that are not NaN.
#[inline]
fn greater(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// How the line entered a cell: the first cell (from the origin, or from
/// outside the world), or across an edge along x or y.
#[derive(Debug, Clone, Copy)]
enum Entry {
    Start = 0,
    X = 1,
    Y = 2,
}

/// The beams of a fan being resolved cell by cell along their line, the
/// lowest first.
struct Fan<'a> {
    /// By ascending slope.
    beams: &'a [FanBeam],
    /// Each beam's hit, once resolved; as long as `beams`.
    hits: &'a mut [Option<RayHit>],
    /// The origin's height \[m\].
    z0: f64,
    max_range_m: f64,
    /// The highest ground \[m\].
    max_height_m: f64,
    /// The normal of the face crossed, by [`Entry`].
    normals: [Vector3<f64>; 3],
    /// The lowest beam not yet resolved.
    next: usize,
}

impl Fan<'_> {
    /// Resolves what can be resolved in a cell of ground height `h` (NaN:
    /// none) that the line crosses from `s_in` to `s_out`, entered as
    /// `entry` says. True once the fan is done: every beam resolved, or the
    /// lowest unresolved one rising above the highest ground.
    fn cell(&mut self, h: f32, s_in: f64, s_out: f64, entry: Entry) -> bool {
        if h.is_finite() {
            let h = f64::from(h);
            while let Some(&b) = self.beams.get(self.next) {
                let t_in = s_in * b.t_per_s;
                let t_out = s_out * b.t_per_s;
                let hit = if self.z0 + t_in * b.dz < h {
                    // Under this cell's top on entering it: its face (or,
                    // in the first cell, under the ground from the start).
                    Some((t_in, self.normals[entry as usize]))
                } else if b.dz < 0.0 && self.z0 + t_out * b.dz <= h {
                    // Down through the top inside the cell.
                    let t = greater(lesser((self.z0 - h) / -b.dz, t_out), t_in);
                    Some((t, Vector3::z()))
                } else {
                    None
                };
                match hit {
                    Some((distance_m, normal)) => {
                        if distance_m <= self.max_range_m {
                            self.hits[self.next] = Some(RayHit { distance_m, normal });
                        }
                        self.next += 1;
                    }
                    // Out of range in this cell: a miss; try the next beam.
                    None if t_out >= self.max_range_m => self.next += 1,
                    // No hit here: none for the beams above either.
                    None => break,
                }
            }
        }
        self.beams
            .get(self.next)
            .is_none_or(|b| b.dz >= 0.0 && self.z0 + s_out * b.t_per_s * b.dz > self.max_height_m)
    }
}

/// The parry3d reference: the terrain's triangle mesh
/// ([`Terrain::to_trimesh`]).
#[derive(Clone)]
pub struct TerrainMesh {
    mesh: TriMesh,
}

impl fmt::Debug for TerrainMesh {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("TerrainMesh")
            .field("triangles", &self.mesh.indices().len())
            .finish()
    }
}

impl TerrainMesh {
    /// The mesh of `terrain`; fails if it has no ground.
    pub fn new(terrain: &Terrain) -> Result<Self, LidarError> {
        terrain
            .to_trimesh()
            .map(|mesh| Self { mesh })
            .ok_or(LidarError::NoGround)
    }

    /// The first hit of a ray within `max_range_m` (`dir` need not be
    /// unit), by parry in `f32`; `None` for a non-finite origin, a zero or
    /// non-finite direction or a NaN range. The normal faces the ray.
    pub fn cast_ray(
        &self,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        max_range_m: f64,
    ) -> Option<RayHit> {
        let d = usable_ray(origin, dir, max_range_m)?;
        let ray = Ray::new(
            ParryVector::new(origin.x as f32, origin.y as f32, origin.z as f32),
            ParryVector::new(d.x as f32, d.y as f32, d.z as f32),
        );
        let max_toi = (max_range_m as f32).min(f32::MAX);
        // `solid` does not matter for a 3-D TriMesh: triangles have no inside.
        let hit = self
            .mesh
            .cast_local_ray_and_get_normal(&ray, max_toi, true)?;
        let n = hit.normal;
        Some(RayHit {
            distance_m: f64::from(hit.time_of_impact),
            normal: Vector3::new(f64::from(n.x), f64::from(n.y), f64::from(n.z)),
        })
    }
}

#[cfg(test)]
mod tests;
