//! The rasteriser: a cloud into the grid — range, body-box and height-band
//! filters, the lidar -> odom transform, and a 2-D DDA along each ray that
//! lowers the ceilings of the cells it passes well inside of.

use super::*;

/// Counts from rasterising one cloud.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RasterStats {
    /// Finite points offered.
    pub points: usize,
    /// Points fused into the grid.
    pub kept: usize,
    /// Dropped: closer than the minimum or farther than the maximum range.
    pub out_of_range: usize,
    /// Dropped: inside the robot's body box.
    pub on_body: usize,
    /// Dropped: outside the height band around the robot.
    pub out_of_band: usize,
    /// Dropped: outside the window.
    pub outside_window: usize,
}

/// Point filters and the transform from the lidar into the window, set up
/// once per cloud. The hot loop runs in `f32` in window-cell units (the
/// window origin and the cell size are folded into the transform in `f64`),
/// so a point costs two small matrix products, three compares and a fuse.
#[derive(Debug, Clone, Copy)]
pub struct Rasteriser {
    /// Lidar -> (column, row) in cells from the window's first cell, and z
    /// in odom metres; row-major 3 x 4.
    cells_from_lidar: [[f32; 4]; 3],
    /// base_from_lidar, row-major 3 x 4.
    base_from_lidar: [[f32; 4]; 3],
    min_range_sq: f32,
    max_range_sq: f32,
    body_box: [f32; 6],
    /// Points farther than this from the lidar cannot be on the body.
    body_reach_sq: f32,
    /// Absolute z band in the odom frame.
    band: (f32, f32),
    /// Window size in cells, and the window it was set up for.
    size: f32,
    origin: (i64, i64),
    stamp_ns: u64,
    /// Lower the ceilings of the cells each kept point's ray passes over.
    clear: bool,
    /// Cell edge [m].
    resolution: f32,
}

/// How far before a point its ray stops lowering ceilings [m]: range noise
/// puts points a few centimetres beyond the surface the ray hit, and at a
/// grazing angle that last stretch runs inside the solid.
pub const CLEAR_MARGIN_M: f32 = 0.1;

/// Only rays to points within this of the lidar lower ceilings [m]: far
/// cells are seen again, closer, before the robot gets there.
pub const CLEAR_RANGE_M: f32 = 12.0;

/// A ray lowers a cell's ceiling only if the middle of its stretch over the
/// cell is at least this far inside the cell [m]: a ray grazing a wall's
/// face runs a hair inside the wall's cells under the smallest odometry
/// error, and would take the wall down.
pub const CLEAR_INNER_M: f32 = 0.03;

/// Rays lower no ceilings within this of the lidar [m]: the robot's own
/// cells, where odometry error can put the lidar inside a wall beside it.
pub const CLEAR_START_M: f32 = 0.5;

pub(super) fn matrix_3x4(m: &nalgebra::Matrix4<f64>) -> [[f32; 4]; 3] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)] as f32))
}

#[inline]
pub(super) fn apply(m: &[[f32; 4]; 3], p: [f32; 3]) -> [f32; 3] {
    std::array::from_fn(|r| m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3])
}

impl Rasteriser {
    /// Filters from the parameters (`height_band_m` is relative to the base
    /// origin's height in odom), for points fused into `grid` as it is now.
    pub fn new(
        odom_from_base: &nalgebra::Isometry3<f64>,
        base_from_lidar: &nalgebra::Isometry3<f64>,
        filters: &crate::params::Filters,
        stamp_ns: u64,
        grid: &HeightGrid,
    ) -> Self {
        let base_z = odom_from_base.translation.vector.z;
        let b = filters.body_box_m;
        let lidar = base_from_lidar.translation.vector;
        let mut reach = 0.0f64;
        for x in [b[0], b[1]] {
            for y in [b[2], b[3]] {
                for z in [b[4], b[5]] {
                    reach = reach.max(
                        ((x - lidar.x).powi(2) + (y - lidar.y).powi(2) + (z - lidar.z).powi(2))
                            .sqrt(),
                    );
                }
            }
        }
        // cells = S * (odom - origin_m): x, y scaled to cells, z kept.
        let inv = grid.inv_resolution;
        let origin_m = (
            grid.origin.0 as f64 * grid.resolution,
            grid.origin.1 as f64 * grid.resolution,
        );
        let mut m = (odom_from_base * base_from_lidar).to_homogeneous();
        m[(0, 3)] -= origin_m.0;
        m[(1, 3)] -= origin_m.1;
        for c in 0..4 {
            m[(0, c)] *= inv;
            m[(1, c)] *= inv;
        }
        Self {
            cells_from_lidar: matrix_3x4(&m),
            base_from_lidar: matrix_3x4(&base_from_lidar.to_homogeneous()),
            min_range_sq: (filters.min_range_m * filters.min_range_m) as f32,
            max_range_sq: (filters.max_range_m * filters.max_range_m) as f32,
            body_box: b.map(|v| v as f32),
            body_reach_sq: ((reach + 1e-3) * (reach + 1e-3)) as f32,
            band: (
                (base_z + filters.height_band_m[0]) as f32,
                (base_z + filters.height_band_m[1]) as f32,
            ),
            size: grid.size as f32,
            origin: grid.origin,
            stamp_ns,
            clear: true,
            resolution: grid.resolution as f32,
        }
    }

    /// Without ray clearing (ceilings stay as they are).
    pub fn without_clearing(mut self) -> Self {
        self.clear = false;
        self
    }

    /// Walks the ray from the lidar to `end` (window cells, odom z) over
    /// the cells before the one it ends in, lowering each one's ceiling to
    /// the lowest height of the ray above it (2-D DDA).
    #[inline]
    fn lower_ceilings(&self, grid: &mut HeightGrid, end: [f32; 3]) {
        let m = &self.cells_from_lidar;
        let (x0, y0, z0) = (m[0][3], m[1][3], m[2][3]);
        if !(x0 >= 0.0 && y0 >= 0.0 && x0 < self.size && y0 < self.size) {
            return;
        }
        let (dx, dy, dz) = (end[0] - x0, end[1] - y0, end[2] - z0);
        let res = self.resolution;
        let length_m = ((dx * res).powi(2) + (dy * res).powi(2) + dz * dz).sqrt();
        if length_m > CLEAR_RANGE_M {
            return;
        }
        let t_stop = 1.0 - CLEAR_MARGIN_M / length_m.max(1e-6);
        let t_start = CLEAR_START_M / length_m.max(1e-6);
        if t_stop <= t_start {
            return;
        }
        let (mut ix, mut iy) = (x0 as i64, y0 as i64);
        let (ex, ey) = (end[0] as i64, end[1] as i64);
        let step_x: i64 = if dx > 0.0 { 1 } else { -1 };
        let step_y: i64 = if dy > 0.0 { 1 } else { -1 };
        // Ray parameter t in [0, 1] at the next x / y boundary, and per cell.
        let inv = |d: f32| {
            if d.abs() > 1e-9 {
                1.0 / d.abs()
            } else {
                f32::INFINITY
            }
        };
        let (dtx, dty) = (inv(dx), inv(dy));
        let frac = |p: f32, i: i64, step: i64| {
            if step > 0 {
                (i + 1) as f32 - p
            } else {
                p - i as f32
            }
        };
        let mut tx = frac(x0, ix, step_x) * dtx;
        let mut ty = frac(y0, iy, step_y) * dty;
        let mut t_in = 0.0f32;
        let n = self.size as i64;
        let inner = CLEAR_INNER_M / res;
        let outer = 1.0 - inner;
        // At most one step per cell boundary between the two ends.
        let steps = (ex - ix).abs() + (ey - iy).abs();
        for _ in 0..steps {
            if t_in >= t_stop {
                break;
            }
            let t_out = tx.min(ty).min(t_stop);
            // The ray's lowest height over this cell.
            let z = z0 + dz * if dz < 0.0 { t_out } else { t_in };
            if t_out > t_start && ix >= 0 && iy >= 0 && ix < n && iy < n {
                // Most rays pass above a ceiling already lowered: only a
                // lower one pays for the inside check.
                grid.lower_ceiling_local(ix as usize, iy as usize, z, || {
                    let t_mid = 0.5 * (t_in + t_out);
                    let (fx, fy) = (x0 + dx * t_mid - ix as f32, y0 + dy * t_mid - iy as f32);
                    fx >= inner && fx <= outer && fy >= inner && fy <= outer
                });
            }
            if tx < ty {
                ix += step_x;
                tx += dtx;
            } else {
                iy += step_y;
                ty += dty;
            }
            t_in = t_out;
            if ix == ex && iy == ey {
                break;
            }
        }
    }

    /// Filters one point (lidar frame) and fuses it into `grid`, which must
    /// be the grid this was set up for, not moved since (else nothing is
    /// fused).
    #[inline]
    pub fn add(&self, grid: &mut HeightGrid, p: [f32; 3], stats: &mut RasterStats) {
        stats.points += 1;
        let r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
        if r2 < self.min_range_sq || r2 > self.max_range_sq {
            stats.out_of_range += 1;
            return;
        }
        if r2 <= self.body_reach_sq {
            let b = apply(&self.base_from_lidar, p);
            let bb = &self.body_box;
            if b[0] >= bb[0]
                && b[0] <= bb[1]
                && b[1] >= bb[2]
                && b[1] <= bb[3]
                && b[2] >= bb[4]
                && b[2] <= bb[5]
            {
                stats.on_body += 1;
                return;
            }
        }
        let [cx, cy, z] = apply(&self.cells_from_lidar, p);
        if z < self.band.0 || z > self.band.1 {
            stats.out_of_band += 1;
            return;
        }
        // Also false for NaN; cx, cy >= 0 so `as` truncation is floor.
        if cx >= 0.0 && cy >= 0.0 && cx < self.size && cy < self.size && grid.origin == self.origin
        {
            grid.fuse_local(cx as usize, cy as usize, z, self.stamp_ns);
            stats.kept += 1;
            if self.clear {
                self.lower_ceilings(grid, [cx, cy, z]);
            }
        } else {
            stats.outside_window += 1;
        }
    }
}
