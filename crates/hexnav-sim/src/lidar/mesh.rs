//! The parry3d reference caster: rays against the terrain's triangle mesh
//! in `f32`.

use crate::SimError;
use std::fmt;

use nalgebra::{Point3, Vector3};
use parry3d::math::Vector as ParryVector;
use parry3d::query::{Ray, RayCast};
use parry3d::shape::TriMesh;

use super::*;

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
    pub fn new(terrain: &Terrain) -> Result<Self, SimError> {
        terrain
            .to_trimesh()
            .map(|mesh| Self { mesh })
            .ok_or(SimError::NoGround)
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
