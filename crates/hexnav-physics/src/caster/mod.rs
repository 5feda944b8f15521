//! Rays cast against a [`Ground`]: the first point where a ray meets the
//! height field's triangles or a box, exactly, and fast enough for a
//! spinning lidar (28,800 rays a scan at 10 Hz).
//!
//! # Conventions
//! A ray is an origin and a direction of any length but 0 (scaled to unit
//! length; a component below 1e-15 of it is taken as 0) cast to
//! `max_range_m`; the hit ([`RayHit`]) is its distance along the ray and
//! the unit normal of the surface there, facing the ray. The field's
//! surface is the two triangles of each cell that [`HeightField::height_at`]
//! interpolates (split lower-left to upper-right), and the ground is solid
//! beneath it, within the field's extent only: beside the field there is
//! nothing but boxes. So a ray that starts under the surface hits at
//! distance 0 with a zero normal (parry's convention for a ray from inside
//! a solid), as does one from inside (or on) a box; a ray from beside the
//! field that reaches its edge under the surface meets the field's side as
//! a vertical wall (normal `-x`, `+x`, `-y` or `+y`). A ray that starts on
//! the surface hits it at 0. Edges and corners are inclusive: a ray that
//! grazes a ridge or a box's edge hits it. A non-finite origin, a zero or
//! non-finite direction, or a NaN or negative range gives `None`; nothing
//! here panics on any input, and a hit is always finite.
//!
//! # The field
//! [`GroundCaster::new`] builds a max-height pyramid: level 0 holds each
//! cell's highest corner, level `l` the highest of each aligned block of
//! `2^l x 2^l` cells, up to one block over the whole field. A ray is
//! clipped to the field's box (its extent, up to its highest sample) and
//! its horizontal projection walked over the blocks it crosses (a 2-D DDA,
//! Amanatides & Woo, by whole blocks): a block the ray passes wholly above
//! is stepped over; in one it may touch the ray is first moved on to where
//! it comes down to the block's highest sample (nothing is hit before
//! that), then the block is opened a level down, or, a cell, has its two
//! triangles crossed exactly: the ray's stretch over the cell is split
//! where it crosses the diagonal, and on each part its height above that
//! triangle's plane, linear along the ray, is checked for a change of sign
//! (the root is the hit). The surface is continuous, so a ray cannot slip
//! between two cells or two triangles, whatever the rounding at their
//! shared edge. The walk starts on blocks of 16 cells and climbs a level
//! where a step crosses the edge of the block above too, so open ground
//! goes by in large blocks and a ray near the ground steps cell by cell.
//! Each step of the walk moves forward (the cell along the stepped axis
//! leaves the block; the other is where the ray is, kept inside it and
//! never behind), so it always ends.
//!
//! # The boxes
//! A box is a slab test in its own frame: the horizontal part (two slabs,
//! after a cheap test against the circle round its footprint) and the
//! vertical one. The boxes are bucketed in a uniform grid over their
//! footprints (about `2 sqrt(n)` buckets a side for `n` boxes, each with
//! the lowest bottom and highest top of its boxes); a ray walks the buckets
//! along it, skipping those it passes above or below, until its nearest
//! hit is behind it, but among 32 boxes or fewer a ray alone simply tests
//! each (most fail the circle). The boxes are cast only up to the field's
//! hit; a box wins a tie with the field only if strictly nearer.
//!
//! **The spinning fast path.** A lidar whose spin axis is vertical casts,
//! at each azimuth, beams in one vertical plane from one origin
//! ([`GroundCaster::cast_fan`], and a whole revolution with
//! [`GroundCaster::cast_scan`]). Parametrised by the horizontal distance
//! `s`, beam `k` is at height `z0 + s tan(e_k)`: a lower beam is below a
//! higher one at every `s > 0`, so where a higher beam is under the
//! field's surface the lower one is too, and had met it earlier. The fan
//! walks the field once for all its beams (ascending): the lowest
//! unresolved beam leads, and when it hits, or runs out of range, the next
//! goes on from where it was (from blocks of 4 cells). That holds for the
//! field, whose solid is a column under a continuous surface, but not for
//! a box, under which a lower beam can pass; so each beam meets the boxes
//! on its own, the horizontal part of each box's slab test done once for
//! the fan. A fan gives what casting each beam alone gives (the tests
//! compare them to 1e-9 m); beams out of order, or steeper than 85
//! degrees, are cast one at a time.
//!
//! # The reference
//! [`ParryGround`] is the same ground as parry3d's shapes, in `f32`: the
//! field as a `HeightField` ([`parry_height_field`]: its rows reversed,
//! scaled to the field's extent, turned +90 degrees about x and centred on
//! the field's middle, as [`crate::ground`] says) and a `Cuboid` per box
//! at its pose, each cast (`solid`) and the nearest kept. The tests cast
//! thousands of random rays (from above the ground, from inside boxes, from
//! beside the field; uniform, downward, axis-aligned and diagonal, near
//! vertical) over random fields (smooth hills, terraces of sharp steps,
//! random noise, sparse spikes; a one-cell and a one-row field) with yawed
//! boxes (3 to 150, on, in and above the ground, some beyond its edge), and
//! rays exactly along cell edges and diagonals and through lattice points.
//! Distances must agree within `max(1e-4 m, 4e-6 m / cos(incidence))`
//! (parry's `f32` rounding, ~1e-6 m of position, grows on a grazing ray)
//! and normals within 1e-4 rad; away from grazing (cosine above 0.02) the
//! worst difference found is 5e-6 m. parry's walk over its cells is not
//! watertight: it starts in the wrong cell when a ray from beside the field
//! enters it and the entry point rounds outside, and a ray exactly along a
//! shared edge can slip between parry's two triangles there. Where the two
//! disagree, parry's own triangles, each cast, decide; they side with the
//! caster for 2 of 18,000 random rays and 996 of 6,000 along the lattice,
//! all such misses of parry's walk. What still disagrees must be a
//! tie: within 1e-5 m of the ray (its origin moved up, down, or sideways in
//! eight directions) the caster gives parry's answer, or parry the
//! caster's: a ray on an edge between two faces (either normal is right:
//! 501 of the lattice rays) or one that a ridge or a box's edge decides (7
//! of them). A ray entering under the field's edge is compared with parry
//! up to the edge (parry has no side there) and must then meet the wall.
//! Straight down, the hit is [`Ground::height_at`] to 1e-9 m.
//!
//! # Speed
//! `benches/caster.rs`: one VLP-16-like scan (16 beams, -15..+15 degrees,
//! 1800 azimuths: 28,800 rays to 30 m) from 0.5 m above a 12 m x 12 m field
//! at 0.05 m (rolling hills, 58,081 samples) with 20 yawed boxes; 11,997
//! hits, as parry finds. Criterion medians on a 2-core machine, shared
//! with other builds while it ran (the two-thread figures had rather more
//! than one core, not two; runs under heavier load were up to half as slow
//! again):
//!
//! | caster | 1 thread | 2 threads |
//! |---|---|---|
//! | fans (`cast_scan`) | 3.5 ms (8.2 M rays/s) | 2.2 ms |
//! | each ray (`cast_many`) | 6.3 ms (4.6 M rays/s) | 4.5 ms |
//! | parry, each ray against each shape | 41 ms (0.7 M rays/s) | |
//!
//! Most of a fan's time is the field's walk: some 70 steps an azimuth
//! (the low beams skim the hills for metres before they come down), each
//! ~15-20 ns. A ray cast alone walks from its own start and meets its
//! boxes on its own (a third of its time with these 20 boxes), so the
//! lidar, whose beams come in fans, should cast them as fans.
//!
//! # The files
//! `field.rs` holds the pyramid, the walk and the cells' triangles;
//! `boxes.rs` the slab test and the buckets; `walk.rs` the 2-D walk by
//! blocks and the clip to a box; `fan.rs` the spinning fast path;
//! `reference.rs` the parry reference; `tests.rs` and `fan/tests.rs` the
//! tests.

mod boxes;
mod fan;
mod field;
mod reference;
mod walk;

use crate::ground::Ground;
#[cfg(doc)]
use crate::ground::HeightField;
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
