//! Rays against the boxes: a slab test in each box's frame, the boxes
//! bucketed in a uniform grid over their footprints so that a ray tests
//! only those along its way.

use super::field::Found;
use super::walk::{clip_box, inverse, Walker};
use super::RayHit;
use crate::ground::Block;

/// Up to this many boxes, a single ray tests each (most fail the cheap
/// test against the circle round their footprint) rather than walk the
/// buckets.
const FEW_BOXES: usize = 32;

/// The most buckets a side (the grid is about `2 sqrt(n)` a side for `n`
/// boxes).
const MAX_BUCKETS_A_SIDE: usize = 256;

/// One box, ready for the slab test.
#[derive(Debug, Clone, Copy)]
struct Slab {
    center: [f64; 3],
    half: [f64; 3],
    cos: f64,
    sin: f64,
    /// The square of the radius of the circle round its footprint.
    radius_sq: f64,
}

/// Where a line's horizontal projection crosses a box's footprint: its
/// parameter range, and the world normal of the side it enters by.
#[derive(Debug, Clone, Copy)]
struct Span {
    t_in: f64,
    t_out: f64,
    normal: [f64; 2],
}

/// The boxes and their buckets.
#[derive(Debug, Clone)]
pub(super) struct BoxCaster {
    slabs: Vec<Slab>,
    /// World corner of the grid `[x, y]` and its bucket size.
    corner: [f64; 2],
    bucket_m: f64,
    /// Buckets `[cols, rows]`.
    dims: [usize; 2],
    /// Lowest bottom and highest top of all boxes.
    z_range: [f64; 2],
    /// Bucket `i` holds boxes `items[starts[i]..starts[i + 1]]`.
    starts: Vec<u32>,
    items: Vec<u32>,
    /// Lowest bottom and highest top of the boxes in each bucket.
    bucket_z: Vec<[f64; 2]>,
}

impl Slab {
    fn new(b: &Block) -> Self {
        let (sin, cos) = b.yaw_rad.sin_cos();
        let [hx, hy, _] = b.half_extents_m;
        Self {
            center: b.center_m,
            half: b.half_extents_m,
            cos,
            sin,
            radius_sq: hx * hx + hy * hy,
        }
    }

    /// World `[x_min, y_min, x_max, y_max]` of the footprint.
    fn footprint(&self) -> [f64; 4] {
        let [hx, hy, _] = self.half;
        let ex = self.cos.abs() * hx + self.sin.abs() * hy;
        let ey = self.sin.abs() * hx + self.cos.abs() * hy;
        let [x, y, _] = self.center;
        [x - ex, y - ey, x + ex, y + ey]
    }

    /// The line `origin + t dir` (horizontal) over the footprint, by the
    /// slab test in the box's frame; a line that misses its circle is not
    /// tested further.
    #[inline]
    fn across(&self, origin: [f64; 2], dir: [f64; 2]) -> Option<Span> {
        let rel = [origin[0] - self.center[0], origin[1] - self.center[1]];
        let cross = rel[0] * dir[1] - rel[1] * dir[0];
        if cross * cross > self.radius_sq * (dir[0] * dir[0] + dir[1] * dir[1]) {
            return None;
        }
        let (c, s) = (self.cos, self.sin);
        let o = [c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]];
        let d = [c * dir[0] + s * dir[1], -s * dir[0] + c * dir[1]];
        let mut span = Span {
            t_in: f64::NEG_INFINITY,
            t_out: f64::INFINITY,
            normal: [0.0; 2],
        };
        for k in 0..2 {
            if d[k] == 0.0 {
                if o[k].abs() > self.half[k] || o[k].is_nan() {
                    return None;
                }
                continue;
            }
            let inv = 1.0 / d[k];
            let (a, b) = ((-self.half[k] - o[k]) * inv, (self.half[k] - o[k]) * inv);
            let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
            if lo > span.t_in {
                let n = -d[k].signum();
                span.t_in = lo;
                span.normal = if k == 0 {
                    [c * n, s * n]
                } else {
                    [-s * n, c * n]
                };
            }
            span.t_out = span.t_out.min(hi);
        }
        (span.t_in <= span.t_out).then_some(span)
    }

    /// The ray's entry into the box in `best` if it is nearer than `best`
    /// (and within `t_max`).
    #[inline]
    fn nearer(
        &self,
        (origin, dir, inv): ([f64; 3], [f64; 3], [f64; 3]),
        t_max: f64,
        best: &mut Found,
    ) {
        let limit = best.map_or(t_max, |(t, _)| t);
        let Some(span) = self.across([origin[0], origin[1]], [dir[0], dir[1]]) else {
            return;
        };
        if let Some(hit) = self.enter(&span, origin[2], (dir[2], inv[2]), limit) {
            if best.is_none_or(|(t, _)| hit.0 < t) {
                *best = Some(hit);
            }
        }
    }

    /// The line at height `z0 + dz t` (`inv_dz` the inverse of `dz`) over
    /// `span` into the box, within `t_max`: at 0 with no normal from
    /// inside (or on) the box, else the face it enters by.
    #[inline]
    fn enter(&self, span: &Span, z0: f64, (dz, inv_dz): (f64, f64), t_max: f64) -> Found {
        let (bottom, top) = (self.center[2] - self.half[2], self.center[2] + self.half[2]);
        let (mut near, mut far) = (span.t_in, span.t_out);
        let mut normal = [span.normal[0], span.normal[1], 0.0];
        if dz == 0.0 {
            if !(z0 >= bottom && z0 <= top) {
                return None;
            }
        } else {
            let (a, b) = ((bottom - z0) * inv_dz, (top - z0) * inv_dz);
            let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
            if lo > near {
                near = lo;
                normal = [0.0, 0.0, -dz.signum()];
            }
            far = far.min(hi);
        }
        if !(near <= far && far >= 0.0 && near <= t_max) {
            return None;
        }
        Some(if near < 0.0 {
            (0.0, [0.0; 3])
        } else {
            (near, normal)
        })
    }
}

impl BoxCaster {
    pub fn new(blocks: &[Block]) -> Self {
        let slabs: Vec<Slab> = blocks.iter().map(Slab::new).collect();
        let feet: Vec<[f64; 4]> = slabs.iter().map(Slab::footprint).collect();
        let mut ext = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut z_range = [f64::INFINITY, f64::NEG_INFINITY];
        for (f, s) in feet.iter().zip(&slabs) {
            ext = [
                ext[0].min(f[0]),
                ext[1].min(f[1]),
                ext[2].max(f[2]),
                ext[3].max(f[3]),
            ];
            z_range[0] = z_range[0].min(s.center[2] - s.half[2]);
            z_range[1] = z_range[1].max(s.center[2] + s.half[2]);
        }
        let side = (2.0 * (slabs.len() as f64).sqrt()).ceil().max(1.0);
        let side = (side as usize).min(MAX_BUCKETS_A_SIDE);
        let size = [ext[2] - ext[0], ext[3] - ext[1]];
        let bucket_m = (size[0].max(size[1]) / side as f64).max(1e-6);
        let dims = if slabs.is_empty() {
            [1, 1]
        } else {
            size.map(|s| ((s / bucket_m).ceil() as usize).clamp(1, MAX_BUCKETS_A_SIDE))
        };
        let mut caster = Self {
            slabs,
            corner: [ext[0], ext[1]],
            bucket_m,
            dims,
            z_range,
            starts: Vec::new(),
            items: Vec::new(),
            bucket_z: Vec::new(),
        };
        caster.fill(&feet);
        caster
    }

    /// The buckets each box's footprint overlaps.
    fn fill(&mut self, feet: &[[f64; 4]]) {
        let n = self.dims[0] * self.dims[1];
        let mut lists = vec![Vec::new(); n];
        let mut bucket_z = vec![[f64::INFINITY, f64::NEG_INFINITY]; n];
        let index = |v: f64, k: usize| {
            let i = ((v - self.corner[k]) / self.bucket_m).floor();
            (i.max(0.0) as usize).min(self.dims[k] - 1)
        };
        for (i, (f, s)) in feet.iter().zip(&self.slabs).enumerate() {
            for r in index(f[1], 1)..=index(f[3], 1) {
                for c in index(f[0], 0)..=index(f[2], 0) {
                    let b = r * self.dims[0] + c;
                    lists[b].push(i as u32);
                    let z = &mut bucket_z[b];
                    z[0] = z[0].min(s.center[2] - s.half[2]);
                    z[1] = z[1].max(s.center[2] + s.half[2]);
                }
            }
        }
        self.starts = Vec::with_capacity(n + 1);
        self.starts.push(0);
        for l in &lists {
            self.items.extend_from_slice(l);
            self.starts.push(self.items.len() as u32);
        }
        self.bucket_z = bucket_z;
    }

    /// The first box the unit ray hits within `t_max`: up to
    /// [`FEW_BOXES`] boxes, each tested; more, those in the buckets along
    /// the ray.
    pub fn cast(&self, ray: ([f64; 3], [f64; 3], [f64; 3]), t_max: f64) -> Option<RayHit> {
        let mut best = None;
        if self.slabs.len() <= FEW_BOXES {
            for slab in &self.slabs {
                slab.nearer(ray, t_max, &mut best);
            }
        } else {
            self.buckets(ray, [ray.1[2]; 2], t_max, |items, t_out| {
                for &i in items {
                    self.slabs[i as usize].nearer(ray, t_max, &mut best);
                }
                best.is_some_and(|(t, _)| t <= t_out)
            });
        }
        best.map(|(distance_m, normal)| RayHit { distance_m, normal })
    }

    /// For a fan of beams in the vertical plane of the unit horizontal
    /// `heading` (beam `k` rising `slopes[k]` a horizontal metre,
    /// ascending), the first box each meets before `bounds[k]` horizontal
    /// metres (a hit there already, `hits[k]`, or its end): `bounds` and
    /// `hits` updated.
    pub fn cast_fan(
        &self,
        origin: [f64; 3],
        heading: [f64; 2],
        slopes: &[f64],
        bounds: &mut [f64],
        hits: &mut [Found],
    ) {
        let (Some(&low), Some(&high)) = (slopes.first(), slopes.last()) else {
            return;
        };
        let reach = bounds.iter().fold(0.0f64, |m, &b| m.max(b));
        let mut inv_slopes = [0.0; super::MAX_FAN];
        for (i, &m) in inv_slopes.iter_mut().zip(slopes) {
            *i = if m == 0.0 { 0.0 } else { 1.0 / m };
        }
        let dir = [heading[0], heading[1], 0.0];
        let line = (origin, dir, inverse(dir));
        self.buckets(line, [low, high], reach, |items, t_out| {
            for &i in items {
                let slab = &self.slabs[i as usize];
                let Some(span) = slab.across([origin[0], origin[1]], heading) else {
                    continue;
                };
                for (k, &m) in slopes.iter().enumerate() {
                    if span.t_in > bounds[k] {
                        continue;
                    }
                    if let Some(hit) = slab.enter(&span, origin[2], (m, inv_slopes[k]), bounds[k]) {
                        if hits[k].is_none() || hit.0 < bounds[k] {
                            (bounds[k], hits[k]) = (hit.0, Some(hit));
                        }
                    }
                }
            }
            bounds.iter().all(|&b| b <= t_out)
        });
    }

    /// Visits the buckets along the line `origin + t dir` (its horizontal
    /// part; `inv` its inverse), `t` in `[0, t_max]`, in
    /// order, with the boxes in each and where the line leaves it, until
    /// `visit` says it is done. Above it rise lines of slopes (metres up a
    /// unit of `t`) from `slopes[0]` to `slopes[1]`: a bucket all of them
    /// pass above or below is not visited.
    fn buckets(
        &self,
        (origin, dir, inv): ([f64; 3], [f64; 3], [f64; 3]),
        slopes: [f64; 2],
        t_max: f64,
        mut visit: impl FnMut(&[u32], f64) -> bool,
    ) {
        if self.slabs.is_empty() {
            return;
        }
        let [x0, y0] = self.corner;
        let b = self.bucket_m;
        let one = slopes[0] == slopes[1];
        let (z_lo, z_hi) = if one {
            (self.z_range[0], self.z_range[1])
        } else {
            (f64::NEG_INFINITY, f64::INFINITY)
        };
        let lo = [x0, y0, z_lo];
        let hi = [
            x0 + self.dims[0] as f64 * b,
            y0 + self.dims[1] as f64 * b,
            z_hi,
        ];
        let dz = if one { slopes[0] } else { 0.0 };
        let line = (
            origin,
            [dir[0], dir[1], dz],
            [inv[0], inv[1], inverse([dz])[0]],
        );
        let Some((t0, t1, _)) = clip_box(line, lo, hi, t_max) else {
            return;
        };
        let at = [0, 1].map(|k| (origin[k] + t0 * dir[k] - self.corner[k]) / b);
        if !at.iter().all(|v| v.is_finite()) {
            return;
        }
        let mut walk = Walker::new(
            at,
            [dir[0] / b, dir[1] / b],
            [inv[0] * b, inv[1] * b],
            self.dims,
        );
        let mut t = t0;
        loop {
            let (t_exit, axis) = walk.exit(0);
            let t_out = (t0 + t_exit).min(t1);
            let low = origin[2] + (slopes[0] * t).min(slopes[0] * t_out);
            let high = origin[2] + (slopes[1] * t).max(slopes[1] * t_out);
            let [c, r] = walk.cell();
            let i = r as usize * self.dims[0] + c as usize;
            let [zlo, zhi] = self.bucket_z[i];
            let items = &self.items[self.starts[i] as usize..self.starts[i + 1] as usize];
            if high >= zlo && low <= zhi && visit(items, t_out) {
                return;
            }
            if t0 + t_exit >= t1 || t_exit.is_nan() || walk.leave(0, t_exit, axis).is_none() {
                return;
            }
            t = t.max(t0 + t_exit);
        }
    }
}
