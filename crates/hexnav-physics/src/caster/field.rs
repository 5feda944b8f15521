//! Rays against the height field: a max-height pyramid walked along the
//! ray, and the exact crossing of a cell's two triangles.
//!
//! The walk is over a parameter `t` along the ray's horizontal projection:
//! metres along a single ray, or horizontal metres for a fan of beams that
//! share one vertical plane (each beam then a height `z0 + dz t`).

use super::walk::{clip_box, inverse, Walker};
use super::RayHit;
use crate::ground::HeightField;

/// The walk starts on blocks of `2^START_LEVEL` cells a side: a beam from
/// near the ground would mostly open larger ones at once, and it climbs
/// from there where it finds the way clear.
const START_LEVEL: u32 = 4;

/// A beam handed the walk by a lower one that hit goes on from blocks of
/// `2^HANDOFF` cells: it is just above the ground there, but it may well
/// clear the next few cells.
const HANDOFF: u32 = 2;

/// A hit as the walk finds it: the parameter and the unit normal.
pub(super) type Found = Option<(f64, [f64; 3])>;

/// The height field and its max-height pyramid.
#[derive(Debug, Clone)]
pub(super) struct FieldCaster {
    rows: usize,
    cols: usize,
    spacing_m: f64,
    /// World `[x_min, y_min, x_max, y_max]`.
    bounds: [f64; 4],
    /// The highest sample.
    top_m: f64,
    /// Row-major, row 0 the lowest y (the field's own samples).
    heights: Vec<f32>,
    /// Level `l` holds, for each aligned block of `2^l x 2^l` cells, the
    /// highest sample of those cells: level 0 is per cell (the highest of
    /// its four corners), the last level one block over the whole field.
    /// All levels in one array; `levels[l]` is level `l`'s (start, cols).
    max: Vec<f32>,
    levels: Vec<(usize, usize)>,
}

/// One of a cell's two triangles, as the plane `z = p + sa a + sb b` over
/// the cell's own coordinates `a, b` in `[0, 1]` (along x and y).
#[derive(Debug, Clone, Copy)]
struct Plane {
    p: f64,
    sa: f64,
    sb: f64,
}

/// How a beam's part of the walk ends.
enum Outcome {
    /// It meets the field.
    Hit((f64, [f64; 3])),
    /// Its range, or the field's box, ends first.
    Ends,
    /// It leaves the field, or is above all of it and not coming down:
    /// so do the beams above it.
    Leaves,
}

/// A beam of the walk: its height `z0 + dz t`, and where it ends (its
/// range, or where it leaves the field's box).
#[derive(Debug, Clone, Copy)]
pub(super) struct Beam {
    pub z0: f64,
    pub dz: f64,
    /// `1 / dz` (0 where `dz` is 0).
    pub inv_dz: f64,
    pub end: f64,
}

impl Beam {
    fn new(z0: f64, dz: f64, end: f64) -> Self {
        let inv_dz = if dz == 0.0 { 0.0 } else { 1.0 / dz };
        Self {
            z0,
            dz,
            inv_dz,
            end,
        }
    }
}

impl FieldCaster {
    pub fn new(field: &HeightField) -> Self {
        let (rows, cols) = (field.rows(), field.cols());
        let heights = field.heights().to_vec();
        let mut max = Vec::with_capacity((rows - 1) * (cols - 1) * 4 / 3 + 64);
        for r in 0..rows - 1 {
            for c in 0..cols - 1 {
                let (lo, hi) = (r * cols + c, (r + 1) * cols + c);
                let m = heights[lo].max(heights[lo + 1]);
                max.push(m.max(heights[hi]).max(heights[hi + 1]));
            }
        }
        let mut levels = vec![(0, cols - 1)];
        let (mut n_rows, mut n_cols) = (rows - 1, cols - 1);
        while n_rows > 1 || n_cols > 1 {
            let start = levels.last().expect("level 0 is there").0;
            let (r2, c2) = (n_rows.div_ceil(2), n_cols.div_ceil(2));
            let next = max.len();
            max.resize(next + r2 * c2, f32::NEG_INFINITY);
            for r in 0..n_rows {
                for c in 0..n_cols {
                    let m = max[start + r * n_cols + c];
                    let up = &mut max[next + (r / 2) * c2 + c / 2];
                    *up = up.max(m);
                }
            }
            levels.push((next, c2));
            (n_rows, n_cols) = (r2, c2);
        }
        Self {
            rows,
            cols,
            spacing_m: field.spacing(),
            bounds: field.bounds(),
            top_m: f64::from(field.range().1),
            heights,
            max,
            levels,
        }
    }

    /// The first hit of the unit ray within `t_max`
    /// ([`super::GroundCaster::cast_ray`] has the conventions).
    pub fn cast(&self, ray: ([f64; 3], [f64; 3], [f64; 3]), t_max: f64) -> Option<RayHit> {
        let (origin, dir, inv) = ray;
        let [x0, y0, x1, y1] = self.bounds;
        let lo = [x0, y0, f64::NEG_INFINITY];
        let hi = [x1, y1, self.top_m];
        let (t0, t1, face) = clip_box(ray, lo, hi, t_max)?;
        let walk = self.walker(origin, [dir[0], dir[1]], [inv[0], inv[1]], t0)?;
        let beam = Beam {
            z0: origin[2] + t0 * dir[2],
            dz: dir[2],
            inv_dz: inv[2],
            end: t1 - t0,
        };
        let mut hit = [None];
        if let Some(under) = self.under(&walk, &beam, face, [dir[0], dir[1]]) {
            hit[0] = Some(under);
        } else {
            self.march(walk, &[beam], &mut hit);
        }
        hit[0].map(|(t, normal)| RayHit {
            distance_m: t0 + t,
            normal,
        })
    }

    /// The first hits of a fan of beams from `origin` in the vertical plane
    /// of the unit horizontal `heading`: beam `k` rises `slopes[k]` metres
    /// a horizontal metre (ascending) and ends `ends[k]` horizontal metres
    /// out. Hits are in horizontal metres from the origin.
    pub fn cast_fan(
        &self,
        origin: [f64; 3],
        heading: [f64; 2],
        slopes: &[f64],
        ends: &[f64],
        hits: &mut [Found],
    ) {
        hits.fill(None);
        let [x0, y0, x1, y1] = self.bounds;
        let lo = [x0, y0, f64::NEG_INFINITY];
        let hi = [x1, y1, f64::INFINITY];
        let reach = ends.iter().fold(0.0f64, |m, &e| m.max(e));
        let dir = [heading[0], heading[1], 0.0];
        let inv = inverse(dir);
        let Some((s0, s1, face)) = clip_box((origin, dir, inv), lo, hi, reach) else {
            return;
        };
        let Some(walk) = self.walker(origin, heading, [inv[0], inv[1]], s0) else {
            return;
        };
        let mut beams = [Beam::new(0.0, 0.0, 0.0); super::MAX_FAN];
        let beams = &mut beams[..slopes.len().min(super::MAX_FAN)];
        let n = beams.len();
        let mut first = n;
        for (k, b) in beams.iter_mut().enumerate() {
            *b = Beam::new(origin[2] + s0 * slopes[k], slopes[k], ends[k].min(s1) - s0);
            if first == n && b.end >= 0.0 {
                match self.under(&walk, b, face, heading) {
                    Some(under) => hits[k] = Some(under),
                    None => first = k,
                }
            }
        }
        if first < n {
            self.march(walk, &beams[first..], &mut hits[first..n]);
        }
        for (t, _) in hits.iter_mut().flatten() {
            *t += s0;
        }
    }

    /// The walk over the cells from where the ray is at `t0`.
    fn walker(&self, origin: [f64; 3], dir: [f64; 2], inv: [f64; 2], t0: f64) -> Option<Walker> {
        let [x0, y0, _, _] = self.bounds;
        let s = self.spacing_m;
        let at = [origin[0] + t0 * dir[0], origin[1] + t0 * dir[1]];
        at.iter().all(|v| v.is_finite()).then(|| {
            Walker::new(
                [(at[0] - x0) / s, (at[1] - y0) / s],
                [dir[0] / s, dir[1] / s],
                [inv[0] * s, inv[1] * s],
                [self.cols - 1, self.rows - 1],
            )
        })
    }

    /// A beam whose entry into the field's box is under the surface: from
    /// inside (`face` 3), the hit is at once with no normal; through a side
    /// (`face` 0 or 1), the side is a wall.
    fn under(&self, walk: &Walker, beam: &Beam, face: usize, dir: [f64; 2]) -> Found {
        let [c, r] = walk.cell();
        let [u, v] = walk.origin();
        let (a, b) = (u - c as f64, v - r as f64);
        let plane = self.plane(r as usize, c as usize, a >= b);
        if beam.z0 >= plane.p + plane.sa * a + plane.sb * b || face == 2 {
            return None;
        }
        let normal = match face {
            0 => [-dir[0].signum(), 0.0, 0.0],
            1 => [0.0, -dir[1].signum(), 0.0],
            _ => [0.0; 3],
        };
        Some((0.0, normal))
    }

    /// The walk along and down the pyramid for `beams` (ascending), the
    /// lowest unresolved one leading: a block it passes wholly above, so
    /// do all above it, is stepped over; in one it may touch, it is first
    /// moved on to where it comes down to the block's highest sample (it
    /// meets nothing before), then the block is opened or, a cell, has its
    /// triangles crossed. A beam that hits, or ends, hands the walk to the
    /// next one where it is: a higher beam is above a lower one all along,
    /// so it cannot have met the ground earlier. A step out of a block
    /// climbs one level where it crosses an edge of the block above too.
    fn march(&self, mut walk: Walker, beams: &[Beam], hits: &mut [Found]) {
        let top = (self.levels.len() - 1) as u32;
        let mut at = (top.min(START_LEVEL), 0.0f64);
        for (k, b) in beams.iter().enumerate() {
            if b.dz >= 0.0 && b.z0 + b.dz * at.1 > self.top_m {
                // Above all ground and not coming down, as are those above.
                return;
            }
            if at.1 > b.end || b.end.is_nan() {
                continue;
            }
            match self.follow(&mut walk, b, &mut at) {
                Outcome::Hit(hit) => {
                    hits[k] = Some(hit);
                    at.0 = top.min(HANDOFF);
                }
                Outcome::Ends => {}
                Outcome::Leaves => return,
            }
        }
    }

    /// [`Self::march`] for one beam from `at` (the level and `t` the walk
    /// is at), to its hit, its end, or off the field (or, rising, above
    /// all of it); `at` moved to where it stopped.
    #[inline(always)]
    fn follow(&self, walk: &mut Walker, b: &Beam, at: &mut (u32, f64)) -> Outcome {
        let top = (self.levels.len() - 1) as u32;
        let (mut level, mut t) = *at;
        let outcome = loop {
            let (t_exit, axis) = walk.exit(level);
            let t_out = t_exit.min(b.end);
            let z_low = b.z0 + b.dz * if b.dz < 0.0 { t_out } else { t };
            let [c, r] = walk.cell();
            let (start, cols) = self.levels[level as usize];
            let block = start + (r >> level) as usize * cols + (c >> level) as usize;
            let block_max = f64::from(self.max[block]);
            if z_low <= block_max {
                // A falling beam meets nothing in the block before it is
                // down to the block's highest sample.
                let t_top = (block_max - b.z0) * b.inv_dz;
                if b.dz < 0.0 && t_top > t {
                    t = t_top;
                    if level > 0 {
                        walk.advance(level, t);
                    }
                }
                if level > 0 {
                    level -= 1;
                    continue;
                }
                if let Some(hit) = self.cross_cell(walk, b, r as usize, c as usize, t, t_out) {
                    break Outcome::Hit(hit);
                }
            }
            if t_exit >= b.end || t_exit.is_nan() {
                break Outcome::Ends;
            }
            let Some(up) = walk.leave(level, t_exit, axis) else {
                break Outcome::Leaves;
            };
            t = t.max(t_exit);
            level = up.min(level + 1).min(top);
            if b.dz >= 0.0 && b.z0 + b.dz * t > self.top_m {
                break Outcome::Leaves;
            }
        };
        *at = (level, t);
        outcome
    }

    /// The first point in `[ta, tb]` where the beam meets the triangles of
    /// cell `(r, c)`: the interval split where the beam crosses the cell's
    /// diagonal, and on each part the beam's height above that triangle's
    /// plane (linear in `t`) checked for a change of sign.
    fn cross_cell(
        &self,
        walk: &Walker,
        beam: &Beam,
        r: usize,
        c: usize,
        ta: f64,
        tb: f64,
    ) -> Found {
        let [u, v] = walk.origin();
        let [du, dv] = walk.dir();
        let (a0, b0) = (u - c as f64, v - r as f64);
        // Above the diagonal (a < b) is the upper-left triangle.
        let (ga, gb) = (a0 - b0 + ta * (du - dv), a0 - b0 + tb * (du - dv));
        let mut parts = [(ta, tb, ga >= 0.0 && !(ga == 0.0 && gb < 0.0)); 2];
        let mut n = 1;
        if (ga > 0.0 && gb < 0.0) || (ga < 0.0 && gb > 0.0) {
            let td = ta + (tb - ta) * (ga / (ga - gb));
            parts = [(ta, td, ga > 0.0), (td, tb, gb > 0.0)];
            n = 2;
        }
        for &(t0, t1, lower_right) in &parts[..n] {
            let pl = self.plane(r, c, lower_right);
            let above = |t: f64| {
                beam.z0 + t * beam.dz - (pl.p + pl.sa * (a0 + t * du) + pl.sb * (b0 + t * dv))
            };
            let (f0, f1) = (above(t0), above(t1));
            let hit = if f0 <= 0.0 {
                t0
            } else if f1 <= 0.0 {
                t0 + (t1 - t0) * (f0 / (f0 - f1))
            } else {
                continue;
            };
            return Some((hit, self.normal(&pl, [du, dv, beam.dz])));
        }
        None
    }

    /// The plane of cell `(r, c)`'s lower-right (`a >= b`) or upper-left
    /// triangle, as [`HeightField::height_at`] interpolates.
    #[inline]
    fn plane(&self, r: usize, c: usize, lower_right: bool) -> Plane {
        let h = |r: usize, c: usize| f64::from(self.heights[r * self.cols + c]);
        let (h00, h11) = (h(r, c), h(r + 1, c + 1));
        if lower_right {
            let h10 = h(r, c + 1);
            Plane {
                p: h00,
                sa: h10 - h00,
                sb: h11 - h10,
            }
        } else {
            let h01 = h(r + 1, c);
            Plane {
                p: h00,
                sa: h11 - h01,
                sb: h01 - h00,
            }
        }
    }

    /// The unit normal of a plane, facing a beam that moves `[du, dv]`
    /// cells and `dz` metres up a unit of `t`.
    fn normal(&self, pl: &Plane, [du, dv, dz]: [f64; 3]) -> [f64; 3] {
        let s = self.spacing_m;
        let n = [-pl.sa / s, -pl.sb / s, 1.0];
        let len = (n[0] * n[0] + n[1] * n[1] + 1.0).sqrt();
        let facing = n[0] * du * s + n[1] * dv * s + dz;
        let sign = if facing > 0.0 { -1.0 } else { 1.0 } / len;
        n.map(|v| v * sign)
    }
}
