//! The simulator's one error type: worlds, lidar models and parameters that
//! cannot be used.

use hexnav_core::CoreError;
use hexnav_formats::FormatError;
use hexnav_physics::PhysicsError;
use thiserror::Error;

/// Why a world, a lidar or a simulation cannot be built.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SimError {
    // Worlds.
    /// Not one of [`WORLD_NAMES`](crate::world::WORLD_NAMES).
    #[error("unknown world '{0}' (worlds: {names})", names = crate::world::WORLD_NAMES.join(", "))]
    UnknownWorld(String),
    /// `real_map` needs the map file's bytes.
    #[error("world real_map needs the lidar map (.pcd)")]
    NeedsMap,
    /// The map file is not a usable PCD.
    #[error("the real map: {0}")]
    Map(#[from] FormatError),
    /// The map's points cannot be decoded, or span too much.
    #[error("the real map: {0}")]
    MapPoints(String),
    /// The map holds too few points.
    #[error("the real map holds no usable ground ({0} finite points)")]
    EmptyMap(usize),
    /// A terrain file cannot be read.
    #[error("{path}: {why}")]
    Read {
        /// The file.
        path: String,
        /// Why not.
        why: String,
    },
    /// A height image cannot be decoded.
    #[error("the height image: {0}")]
    Image(String),
    /// Real terrain cannot be made into a physics scene.
    #[error("real terrain: {0}")]
    Terrain(#[from] PhysicsError),
    /// A start or goal off the map, in a void or in an obstacle.
    #[error("{what} ({x:.2}, {y:.2}) {why}")]
    BadPoint {
        /// "start" or "goal".
        what: &'static str,
        /// x [m].
        x: f64,
        /// y [m].
        y: f64,
        /// Why it is unusable.
        why: String,
    },

    // Lidar models, ray casters and meshes.
    /// A parameter of the model is out of its range.
    #[error("lidar model: {field} = {value}, expected {expected}")]
    InvalidLidarModel {
        /// The parameter, as named in [`LidarModel`](crate::lidar::LidarModel).
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it should be.
        expected: &'static str,
    },
    /// The model asks for more rays a scan than [`MAX_RAYS_PER_SCAN`](crate::lidar::MAX_RAYS_PER_SCAN).
    #[error("lidar model: {rays} rays per scan (beams x azimuth steps), at most {max}")]
    TooManyRays {
        /// Beams times azimuth steps per revolution.
        rays: u64,
        /// [`MAX_RAYS_PER_SCAN`](crate::lidar::MAX_RAYS_PER_SCAN).
        max: u64,
    },
    /// A ray-caster name that is none of `dda`, `dda-per-ray`, `parry`.
    #[error("unknown ray caster '{0}', expected dda, dda-per-ray or parry")]
    UnknownRaycaster(String),
    /// The terrain has no ground to build a triangle mesh of.
    #[error("lidar mesh: the terrain has no ground to build a triangle mesh of")]
    NoGround,

    // Simulations.
    /// The capability weights do not fit the parameters.
    #[error(transparent)]
    Capability(#[from] CoreError),
    /// A simulation parameter is unusable.
    #[error("simulation parameter {0}")]
    Param(String),
}
