//! Choosing a ray caster: the method by name (`dda`, `dda-per-ray`,
//! `parry`) and the caster built from it for one terrain.

use crate::SimError;
use std::fmt;
use std::str::FromStr;

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::*;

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
    type Err = SimError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| SimError::UnknownRaycaster(s.to_owned()))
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
    pub fn new(method: RaycastMethod, terrain: &Terrain) -> Result<Self, SimError> {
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
