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
//!
//! # The files
//! `model.rs` holds the model, its validation and the validated lidar's
//! direction tables; `scan.rs` a revolution cast and turned into a cloud
//! (noise, intensity); `raycaster.rs` the choice of caster; `dda.rs` the
//! exact DDA and the spinning fast path; `mesh.rs` the parry reference;
//! `cloud.rs` the `PointXYZIRT` layout and the cloud's bytes; `tests.rs`
//! the tests.

mod cloud;
mod dda;
mod mesh;
mod model;
mod raycaster;
mod scan;
mod sweep;

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};

use super::terrain::Terrain;
use hexnav_msgs::builtin_interfaces::Time;
use hexnav_msgs::sensor_msgs::{PointCloud2, PointField};

pub use cloud::{velodyne_fields, POINT_STEP};
pub use dda::cast_ray;
pub use mesh::TerrainMesh;
pub use model::{Lidar, LidarModel, MAX_BEAMS, MAX_RAYS_PER_SCAN};
pub use raycaster::{RaycastMethod, Raycaster};
pub use scan::ScanStats;

/// A ray whose horizontal component is below this fraction of its length
/// is cast as vertical (it moves less than 3e-11 m sideways in 30 m).
const VERTICAL_TOLERANCE: f64 = 1e-12;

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

/// The rotation of a pose as a matrix.
fn rotation_matrix(iso: &Isometry3<f64>) -> Matrix3<f64> {
    iso.rotation.to_rotation_matrix().into_inner()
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

#[cfg(test)]
mod tests;
