//! DOC PLACEHOLDER

mod boxes;
mod fan;
mod field;
mod reference;
mod walk;

use crate::ground::Ground;
use fan::MAX_FAN;

pub use reference::{parry_height_field, ParryGround};

/// A direction component below this (of a unit direction) is taken as 0: it
/// moves the ray less than 1e-9 m sideways in a million metres.
const ZERO_COMPONENT: f64 = 1e-15;

/// Below this many rays a thread, [`GroundCaster::cast_many`] uses fewer
/// threads: starting one costs about as much as casting this many.
const MIN_RAYS_A_THREAD: usize = 512;

/// Where a ray first meets the ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Distance from the ray's origin along its direction \[m\].
    pub distance_m: f64,
    /// Unit surface normal in the world, facing the ray; zero if the ray
    /// started inside the ground.
    pub normal: [f64; 3],
}

/// A ground made ready for casting rays ([the module doc](self) has the
/// algorithm and the conventions).
#[derive(Debug, Clone)]
pub struct GroundCaster {
    field: field::FieldCaster,
    boxes: boxes::BoxCaster,
}

impl GroundCaster {
    /// The caster of `ground`: its field's max-height pyramid and its boxes
    /// bucketed. A box that [`Ground::validate`] would refuse (a non-finite
    /// value, a size not above 0) is left out.
    pub fn new(ground: &Ground) -> Self {
        let blocks: Vec<_> = ground
            .blocks
            .iter()
            .filter(|b| b.validate().is_ok())
            .copied()
            .collect();
        Self {
            field: field::FieldCaster::new(&ground.field),
            boxes: boxes::BoxCaster::new(&blocks),
        }
    }

    /// The first hit of the ray from `origin` along `dir` (any length but
    /// 0) within `max_range_m`; `None` if it hits nothing, or for a
    /// non-finite origin, a zero or non-finite direction, or a NaN or
    /// negative range.
    pub fn cast_ray(&self, origin: [f64; 3], dir: [f64; 3], max_range_m: f64) -> Option<RayHit> {
        let dir = unit_direction(dir)?;
        if !(origin.iter().all(|v| v.is_finite()) && max_range_m >= 0.0) {
            return None;
        }
        let ray = (origin, dir, walk::inverse(dir));
        let field = self.field.cast(ray, max_range_m);
        let limit = field.map_or(max_range_m, |h| h.distance_m);
        let hit = match self.boxes.cast(ray, limit) {
            Some(b) if field.is_none_or(|f| b.distance_m < f.distance_m) => Some(b),
            _ => field,
        };
        hit.filter(|h| h.distance_m.is_finite() && h.normal.iter().all(|v| v.is_finite()))
    }

    /// [`Self::cast_ray`] for each `(origin, dir)` of `rays`, into `out`
    /// (cleared first) in the same order, on up to `threads` threads (0 or
    /// 1: on this one; fewer for a small batch).
    pub fn cast_many(
        &self,
        rays: &[([f64; 3], [f64; 3])],
        max_range_m: f64,
        threads: usize,
        out: &mut Vec<Option<RayHit>>,
    ) {
        out.clear();
        out.resize(rays.len(), None);
        let threads = threads.clamp(1, rays.len().div_ceil(MIN_RAYS_A_THREAD).max(1));
        let cast = |rays: &[([f64; 3], [f64; 3])], out: &mut [Option<RayHit>]| {
            for (o, &(origin, dir)) in out.iter_mut().zip(rays) {
                *o = self.cast_ray(origin, dir, max_range_m);
            }
        };
        if threads == 1 {
            cast(rays, out);
            return;
        }
        let chunk = rays.len().div_ceil(threads);
        std::thread::scope(|scope| {
            let mut parts = rays.chunks(chunk).zip(out.chunks_mut(chunk));
            let mine = parts.next();
            for (r, o) in parts {
                scope.spawn(move || cast(r, o));
            }
            if let Some((r, o)) = mine {
                cast(r, o);
            }
        });
    }
}

/// `dir` scaled to unit length, its components below [`ZERO_COMPONENT`]
/// set to 0; `None` if it is zero or not finite.
fn unit_direction(dir: [f64; 3]) -> Option<[f64; 3]> {
    let m = dir.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(m.is_finite() && m > 0.0) || dir.iter().any(|v| v.is_nan()) {
        return None;
    }
    let d = dir.map(|v| v / m);
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    Some(d.map(|v| {
        let v = v / len;
        if v.abs() < ZERO_COMPONENT {
            0.0
        } else {
            v
        }
    }))
}

#[cfg(test)]
mod tests;
