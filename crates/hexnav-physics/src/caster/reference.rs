//! The parry3d reference: the same ground as parry's `HeightField` and
//! `Cuboid`s at their poses, each cast in `f32` and the nearest hit kept.

use std::f32::consts::FRAC_PI_2;
use std::fmt;

use rapier3d::parry::math::{Pose, Rotation, Vector};
use rapier3d::parry::query::{Ray, RayCast, RayIntersection};
use rapier3d::parry::shape::{Cuboid, HeightField as ParryField};
use rapier3d::parry::utils::Array2;

use super::{unit_direction, RayHit};
use crate::ground::{Ground, HeightField};

/// The ground as parry shapes: the reference [`super::GroundCaster`] is
/// measured against, and slow (every box is cast, the field by parry's
/// own walk over its cells).
#[derive(Clone)]
pub struct ParryGround {
    field: ParryField,
    field_pose: Pose,
    boxes: Vec<(Cuboid, Pose)>,
}

impl fmt::Debug for ParryGround {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ParryGround")
            .field("cells", &(self.field.nrows(), self.field.ncols()))
            .field("boxes", &self.boxes.len())
            .finish()
    }
}

/// `field` as parry's `HeightField` and its pose in the world.
///
/// parry's rows advance along its local z and its heights are its local y;
/// turned +90 degrees about x, local y becomes world z and local z world
/// -y, so its rows are the field's in reverse. Its cells then split along
/// the field's lower-left to upper-right diagonal (parry's default
/// subdivision). parry centres the field on its local origin, so the pose
/// puts that at the middle of the field's extent.
pub fn parry_height_field(field: &HeightField) -> (ParryField, Pose) {
    let (rows, cols) = (field.rows(), field.cols());
    // Array2 is column-major: element (i, j) at i + j * rows.
    let mut data = Vec::with_capacity(rows * cols);
    for c in 0..cols {
        for i in 0..rows {
            data.push(field.sample(rows - 1 - i, c));
        }
    }
    let [x0, y0, x1, y1] = field.bounds();
    let scale = Vector::new((x1 - x0) as f32, 1.0, (y1 - y0) as f32);
    let shape = ParryField::new(Array2::new(rows, cols, data), scale);
    let centre = Vector::new((0.5 * (x0 + x1)) as f32, (0.5 * (y0 + y1)) as f32, 0.0);
    (
        shape,
        Pose::from_parts(centre, Rotation::from_rotation_x(FRAC_PI_2)),
    )
}

impl ParryGround {
    /// The field ([`parry_height_field`]) and a cuboid for each box that
    /// [`Ground::validate`] would accept.
    pub fn new(ground: &Ground) -> Self {
        let (field, field_pose) = parry_height_field(&ground.field);
        let boxes = ground
            .blocks
            .iter()
            .filter(|b| b.validate().is_ok())
            .map(|b| {
                let [hx, hy, hz] = b.half_extents_m.map(|v| v as f32);
                let [x, y, z] = b.center_m.map(|v| v as f32);
                let rot = Rotation::from_rotation_z(b.yaw_rad as f32);
                (
                    Cuboid::new(Vector::new(hx, hy, hz)),
                    Pose::from_parts(Vector::new(x, y, z), rot),
                )
            })
            .collect();
        Self {
            field,
            field_pose,
            boxes,
        }
    }

    /// The nearest hit of the ray on any shape within `max_range_m`, by
    /// parry in `f32` (`solid`: a ray from inside a box hits at once with a
    /// zero normal; the field is a surface, hit from either side); `None`
    /// for the rays [`super::GroundCaster::cast_ray`] refuses.
    pub fn cast_ray(&self, origin: [f64; 3], dir: [f64; 3], max_range_m: f64) -> Option<RayHit> {
        let d = unit_direction(dir)?;
        if !(origin.iter().all(|v| v.is_finite()) && max_range_m >= 0.0) {
            return None;
        }
        let (ray, max_toi) = parry_ray(origin, d, max_range_m);
        let shapes = std::iter::once((&self.field as &dyn RayCast, &self.field_pose))
            .chain(self.boxes.iter().map(|(c, p)| (c as &dyn RayCast, p)));
        nearest(shapes.filter_map(|(s, pose)| s.cast_ray_and_get_normal(pose, &ray, max_toi, true)))
    }

    /// [`Self::cast_ray`] with the field cast as every one of its
    /// triangles (parry's own, from its `triangles_at`), not by parry's
    /// walk over its cells: slow, and watertight where that walk is not.
    #[cfg(test)]
    pub(super) fn cast_ray_on_every_triangle(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        max_range_m: f64,
    ) -> Option<RayHit> {
        let (ray, max_toi) = parry_ray(origin, unit_direction(dir)?, max_range_m);
        let local = ray.inverse_transform_by(&self.field_pose);
        let mut hits = Vec::new();
        for i in 0..self.field.nrows() {
            for j in 0..self.field.ncols() {
                let (a, b) = self.field.triangles_at(i, j);
                hits.extend(
                    [a, b]
                        .into_iter()
                        .flatten()
                        .filter_map(|t| t.cast_local_ray_and_get_normal(&local, max_toi, true))
                        .map(|hit| hit.transform_by(&self.field_pose)),
                );
            }
        }
        for (c, pose) in &self.boxes {
            hits.extend(c.cast_ray_and_get_normal(pose, &ray, max_toi, true));
        }
        nearest(hits.into_iter())
    }
}

/// The ray and range in parry's `f32`.
fn parry_ray(origin: [f64; 3], dir: [f64; 3], max_range_m: f64) -> (Ray, f32) {
    let f = |v: [f64; 3]| Vector::new(v[0] as f32, v[1] as f32, v[2] as f32);
    (
        Ray::new(f(origin), f(dir)),
        (max_range_m as f32).min(f32::MAX),
    )
}

/// The nearest of parry's hits.
fn nearest(hits: impl Iterator<Item = RayIntersection>) -> Option<RayHit> {
    hits.min_by(|a, b| a.time_of_impact.total_cmp(&b.time_of_impact))
        .map(|hit| RayHit {
            distance_m: f64::from(hit.time_of_impact),
            normal: [hit.normal.x, hit.normal.y, hit.normal.z].map(f64::from),
        })
}
