//! The 2-D walk of a ray's horizontal projection over a grid's cells, by
//! whole aligned blocks of `2^level x 2^level` cells at a time.

/// A ray's horizontal projection in a grid's cell units, and the cell it
/// is in. `t` is metres along the ray from the point the walk started at.
#[derive(Debug, Clone, Copy)]
pub(super) struct Walker {
    x: Axis,
    y: Axis,
}

/// The walk along one axis.
#[derive(Debug, Clone, Copy)]
struct Axis {
    /// The start, in cells from the grid's corner.
    origin: f64,
    /// Cells per metre of ray.
    dir: f64,
    /// `1 / dir` (0 where `dir` is 0).
    inv: f64,
    /// The current cell.
    cell: i64,
    /// Cells along this axis.
    cells: i64,
}

impl Axis {
    fn new(origin: f64, dir: f64, inv: f64, cells: usize) -> Self {
        let cells = cells.max(1) as i64;
        let origin = origin.clamp(0.0, cells as f64);
        Self {
            origin,
            dir,
            inv,
            // Truncation is the floor: the origin is not below 0.
            cell: (origin as i64).clamp(0, cells - 1),
            cells,
        }
    }

    /// Where the ray leaves the current block of `2^level` cells.
    #[inline(always)]
    fn exit(&self, level: u32) -> f64 {
        let lo = (self.cell >> level) << level;
        if self.dir > 0.0 {
            ((lo + (1 << level)) as f64 - self.origin) * self.inv
        } else if self.dir < 0.0 {
            (lo as f64 - self.origin) * self.inv
        } else {
            f64::INFINITY
        }
    }

    /// Out of the current block of `2^level` cells: the next cell, and
    /// the edge crossed.
    #[inline(always)]
    fn stepped(&self, level: u32) -> (i64, i64) {
        let lo = (self.cell >> level) << level;
        if self.dir > 0.0 {
            (lo + (1 << level), lo + (1 << level))
        } else {
            (lo - 1, lo)
        }
    }

    /// The cell the ray is in at `t` (finite), kept inside the current
    /// block of `2^level` cells and never behind the current cell.
    #[inline(always)]
    fn followed(&self, level: u32, t: f64) -> i64 {
        let lo = (self.cell >> level) << level;
        let hi = (lo + (1 << level) - 1).min(self.cells - 1);
        // Truncation is the floor here: below 0 it is clamped anyway.
        let at = ((self.origin + t * self.dir) as i64).clamp(lo, hi);
        if self.dir > 0.0 {
            at.max(self.cell)
        } else {
            at.min(self.cell)
        }
    }
}

impl Walker {
    /// A walk from `origin` (in cells; clamped into the grid) along `dir`
    /// (`inv` its [`inverse`]) over a grid of `dims = [cols, rows]` cells,
    /// at least one a side.
    pub fn new(origin: [f64; 2], dir: [f64; 2], inv: [f64; 2], dims: [usize; 2]) -> Self {
        Self {
            x: Axis::new(origin[0], dir[0], inv[0], dims[0]),
            y: Axis::new(origin[1], dir[1], inv[1], dims[1]),
        }
    }

    /// The start in cells `[x, y]`.
    pub fn origin(&self) -> [f64; 2] {
        [self.x.origin, self.y.origin]
    }

    /// Cells per metre of ray `[x, y]`.
    pub fn dir(&self) -> [f64; 2] {
        [self.x.dir, self.y.dir]
    }

    /// The current cell `[col, row]`.
    #[inline(always)]
    pub fn cell(&self) -> [i64; 2] {
        [self.x.cell, self.y.cell]
    }

    /// Where the ray leaves the aligned block of `2^level` cells a side
    /// that holds the current cell, and across which axis (0 x, 1 y);
    /// infinity for a vertical ray.
    #[inline(always)]
    pub fn exit(&self, level: u32) -> (f64, usize) {
        let (tx, ty) = (self.x.exit(level), self.y.exit(level));
        if ty < tx {
            (ty, 1)
        } else {
            (tx, 0)
        }
    }

    /// Moves to where the ray is at `t` (finite, not beyond the block's
    /// exit), inside the current block of `2^level` cells.
    #[inline(always)]
    pub fn advance(&mut self, level: u32, t: f64) {
        (self.x.cell, self.y.cell) = (self.x.followed(level, t), self.y.followed(level, t));
    }

    /// Moves to the first cell past the block of [`Self::exit`], which the
    /// ray leaves at `t` across `axis`: `None` if that is off the grid,
    /// else the highest level whose block the ray now enters at its edge
    /// (the edge crossed is a multiple of `2^level`).
    ///
    /// The cell along `axis` steps out of the block; the other is where
    /// the ray is at `t`, kept inside the block and never behind the
    /// current cell, so each call moves the walk forward (it ends).
    #[inline(always)]
    pub fn leave(&mut self, level: u32, t: f64, axis: usize) -> Option<u32> {
        let ((sx, ex), (sy, ey)) = (self.x.stepped(level), self.y.stepped(level));
        let (fx, fy) = (self.x.followed(level, t), self.y.followed(level, t));
        let (x, y, edge, cell, cells) = if axis == 0 {
            (sx, fy, ex, sx, self.x.cells)
        } else {
            (fx, sy, ey, sy, self.y.cells)
        };
        (self.x.cell, self.y.cell) = (x, y);
        (cell >= 0 && cell < cells).then_some(edge.trailing_zeros())
    }
}

/// `1 / v` for each component, 0 where it is 0.
pub(super) fn inverse<const N: usize>(v: [f64; N]) -> [f64; N] {
    v.map(|v| if v == 0.0 { 0.0 } else { 1.0 / v })
}

/// Clips the ray `origin + t dir` (`inv` its [`inverse`]), `t` in `[0,
/// t_max]`, to the box `lo..hi` (a bound may be infinite): the `t` range
/// inside it and which face it enters through (0 x, 1 y, 2 z; 3 if it
/// starts inside). `None` if it misses.
pub(super) fn clip_box(
    (origin, dir, inv): ([f64; 3], [f64; 3], [f64; 3]),
    lo: [f64; 3],
    hi: [f64; 3],
    t_max: f64,
) -> Option<(f64, f64, usize)> {
    let (mut t0, mut t1, mut face) = (0.0f64, t_max, 3);
    for k in 0..3 {
        if dir[k] == 0.0 {
            if !(origin[k] >= lo[k] && origin[k] <= hi[k]) {
                return None;
            }
            continue;
        }
        let (a, b) = ((lo[k] - origin[k]) * inv[k], (hi[k] - origin[k]) * inv[k]);
        let (near, far) = if a <= b { (a, b) } else { (b, a) };
        if near > t0 {
            (t0, face) = (near, k);
        }
        if far < t1 {
            t1 = far;
        }
    }
    (t0 <= t1).then_some((t0, t1, face))
}
