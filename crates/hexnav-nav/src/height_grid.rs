//! The rolling height grid: a square window of cells in the odom frame that
//! follows the robot, stored as a circular buffer (as grid_map does) so a
//! shift clears only the strips that leave the window and copies nothing.
//!
//! A cell is addressed globally by `(ix, iy) = floor((x, y) / resolution)`;
//! the window holds `ix in origin_x .. origin_x + size` (same for y), and cell
//! `(ix, iy)` lives at buffer slot `(iy mod size) * size + (ix mod size)`.

use hexnav_core::grid::{Cell, Grid, HeightMap};

/// `floor` as an integer without a libm call (x86-64's baseline has no
/// SSE4.1 `roundsd`); saturates like `as` for huge or NaN inputs.
#[inline]
fn floor_i64(v: f64) -> i64 {
    let i = v as i64;
    i - ((i as f64) > v) as i64
}

/// How a cell's height is estimated from its points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeightEstimate {
    /// The mean of its points (the paper's choice). Points on the vertical
    /// faces of steps and walls pull a cell's mean toward its neighbour's.
    Mean,
    /// Its highest point, but no higher than the lowest lidar ray that
    /// passed over it (and no lower than its lowest point): the top of what
    /// stands there, with the face points of a neighbouring step or wall,
    /// which rays over the cell show to be above its ground, cut off.
    VisibleMax,
}

/// What a cell knows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellStats {
    /// Mean height of the points fused so far [m] (the paper's choice).
    pub mean: f32,
    /// Lowest point seen [m].
    pub min: f32,
    /// Highest point seen [m].
    pub max: f32,
    /// Points fused (capped at the fusion limit).
    pub count: u32,
    /// Stamp of the last point [ns].
    pub last_ns: u64,
    /// Lowest height at which a lidar ray passed over the cell without
    /// hitting it [m]: its ground is below that (+inf until a ray has).
    pub ceiling: f32,
    /// Ground under the robot's base while it stood here, from odometry
    /// [m] (NaN if it never did); overrides the points.
    pub stood: f32,
}

impl CellStats {
    const UNKNOWN: CellStats = CellStats {
        mean: f32::NAN,
        min: f32::INFINITY,
        max: f32::NEG_INFINITY,
        count: 0,
        last_ns: 0,
        ceiling: f32::INFINITY,
        stood: f32::NAN,
    };

    /// True once any point landed here.
    pub fn is_known(&self) -> bool {
        self.count > 0
    }
}

/// True if odom point `(x, y)` is at least `margin_m` inside the edges of
/// its `resolution_m` cell (odometry noise at an edge cannot move it over).
pub fn well_inside(x: f64, y: f64, resolution_m: f64, margin_m: f64) -> bool {
    let m = margin_m / resolution_m;
    let inner = |v: f64| {
        let f = v / resolution_m - (v / resolution_m).floor();
        f >= m && f <= 1.0 - m
    };
    inner(x) && inner(y)
}

/// The rolling window.
#[derive(Debug, Clone)]
pub struct HeightGrid {
    size: usize,
    resolution: f64,
    /// 1 / resolution: every world -> cell mapping multiplies by this.
    inv_resolution: f64,
    /// `origin mod size`: the buffer slot of the window's first cell.
    start: (usize, usize),
    /// `inv_count[n] = 1 / n` for the fusion weights.
    inv_count: Vec<f32>,
    max_fused: u32,
    origin: (i64, i64),
    cells: Vec<CellStats>,
}

impl HeightGrid {
    /// An unknown `size x size` window of `resolution_m` cells centred on
    /// `(x, y)`; a cell's mean weighs at most `max_fused` points.
    pub fn new(size: usize, resolution_m: f64, max_fused: u32, centre: (f64, f64)) -> Self {
        let mut grid = Self {
            size,
            resolution: resolution_m,
            inv_resolution: 1.0 / resolution_m,
            start: (0, 0),
            inv_count: (0..=max_fused.max(1))
                .map(|n| 1.0 / n.max(1) as f32)
                .collect(),
            max_fused: max_fused.max(1),
            origin: (0, 0),
            cells: vec![CellStats::UNKNOWN; size * size],
        };
        grid.set_origin(grid.origin_for(centre));
        grid
    }

    fn set_origin(&mut self, origin: (i64, i64)) {
        let n = self.size as i64;
        self.origin = origin;
        self.start = (
            origin.0.rem_euclid(n) as usize,
            origin.1.rem_euclid(n) as usize,
        );
    }

    /// Cells per side.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Cell edge [m].
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Global index of the window's first cell (lowest x and y).
    pub fn origin(&self) -> (i64, i64) {
        self.origin
    }

    /// Odom coordinates of the window centre.
    pub fn centre(&self) -> (f64, f64) {
        let half = self.size as f64 / 2.0;
        (
            (self.origin.0 as f64 + half) * self.resolution,
            (self.origin.1 as f64 + half) * self.resolution,
        )
    }

    fn origin_for(&self, (x, y): (f64, f64)) -> (i64, i64) {
        let half = (self.size / 2) as i64;
        (
            floor_i64(x * self.inv_resolution) - half,
            floor_i64(y * self.inv_resolution) - half,
        )
    }

    /// Moves the window so `(x, y)` is at its centre if it is farther than
    /// `threshold_m` from it. Cells that leave are forgotten; cells that stay
    /// keep their slot. Returns true if the window moved.
    pub fn recentre(&mut self, (x, y): (f64, f64), threshold_m: f64) -> bool {
        if !(x.is_finite() && y.is_finite()) {
            return false;
        }
        let (cx, cy) = self.centre();
        if (x - cx).abs() <= threshold_m && (y - cy).abs() <= threshold_m {
            return false;
        }
        let new = self.origin_for((x, y));
        if new == self.origin {
            return false;
        }
        let n = self.size as i64;
        let (dx, dy) = (new.0 - self.origin.0, new.1 - self.origin.1);
        if dx.abs() >= n || dy.abs() >= n {
            self.cells.fill(CellStats::UNKNOWN);
        } else {
            // Columns (global ix) in the old window but not the new one.
            let gone_x: Vec<i64> = if dx > 0 {
                (self.origin.0..self.origin.0 + dx).collect()
            } else {
                (new.0 + n..self.origin.0 + n).collect()
            };
            for ix in gone_x {
                let c = ix.rem_euclid(n) as usize;
                for r in 0..self.size {
                    self.cells[r * self.size + c] = CellStats::UNKNOWN;
                }
            }
            let gone_y: Vec<i64> = if dy > 0 {
                (self.origin.1..self.origin.1 + dy).collect()
            } else {
                (new.1 + n..self.origin.1 + n).collect()
            };
            for iy in gone_y {
                let r = iy.rem_euclid(n) as usize;
                self.cells[r * self.size..(r + 1) * self.size].fill(CellStats::UNKNOWN);
            }
        }
        self.set_origin(new);
        true
    }

    /// The buffer slot of odom point `(x, y)`, if inside the window.
    #[inline]
    fn slot(&self, x: f64, y: f64) -> Option<usize> {
        let rx = floor_i64(x * self.inv_resolution) - self.origin.0;
        let ry = floor_i64(y * self.inv_resolution) - self.origin.1;
        let n = self.size as i64;
        if rx < 0 || ry < 0 || rx >= n || ry >= n {
            return None;
        }
        // rem_euclid without a division: start + r < 2n.
        let wrap = |s: usize, r: i64| {
            let v = s + r as usize;
            if v >= self.size {
                v - self.size
            } else {
                v
            }
        };
        Some(wrap(self.start.1, ry) * self.size + wrap(self.start.0, rx))
    }

    /// Fuses one point (odom frame). Returns false if it is outside the window.
    #[inline]
    pub fn insert(&mut self, x: f64, y: f64, z: f32, stamp_ns: u64) -> bool {
        let Some(s) = self.slot(x, y) else {
            return false;
        };
        self.fuse_slot(s, z, stamp_ns);
        true
    }

    /// Fuses one point into window column `rx`, row `ry` (both < size).
    #[inline]
    fn fuse_local(&mut self, rx: usize, ry: usize, z: f32, stamp_ns: u64) {
        let slot = self.local_slot(rx, ry);
        self.fuse_slot(slot, z, stamp_ns);
    }

    /// The buffer slot of window column `rx`, row `ry` (both < size).
    #[inline]
    fn local_slot(&self, rx: usize, ry: usize) -> usize {
        let wrap = |s: usize, r: usize| {
            let v = s + r;
            if v >= self.size {
                v - self.size
            } else {
                v
            }
        };
        wrap(self.start.1, ry) * self.size + wrap(self.start.0, rx)
    }

    #[inline]
    fn fuse_slot(&mut self, s: usize, z: f32, stamp_ns: u64) {
        let c = &mut self.cells[s];
        // A running mean; past the cap, new points keep their weight, so the
        // mean follows a changed surface. (1 / count from a table: no divide.)
        if c.count < self.max_fused {
            c.count += 1;
        }
        let w = self.inv_count[c.count as usize];
        c.mean = if c.count == 1 {
            z
        } else {
            c.mean + (z - c.mean) * w
        };
        c.min = c.min.min(z);
        c.max = c.max.max(z);
        c.last_ns = stamp_ns;
    }

    /// Records that the robot's base stands at odom `(x, y)` over ground at
    /// `ground` [m]: the cell it is in takes that height, unless the base is
    /// within `margin_m` of the cell's edge (odometry noise could put it in
    /// the neighbour). Returns true if a cell was set.
    pub fn stand(&mut self, x: f64, y: f64, ground: f32, margin_m: f64) -> bool {
        if !ground.is_finite() {
            return false;
        }
        if !well_inside(x, y, self.resolution, margin_m) {
            return false;
        }
        let Some(s) = self.slot(x, y) else {
            return false;
        };
        self.cells[s].stood = ground;
        true
    }

    /// Lowers the ceiling of window column `rx`, row `ry` (both < size) to
    /// `z`, if that is lower and `inside()` says the ray counts there.
    #[inline]
    fn lower_ceiling_local(&mut self, rx: usize, ry: usize, z: f32, inside: impl FnOnce() -> bool) {
        let slot = self.local_slot(rx, ry);
        let c = &mut self.cells[slot];
        if z < c.ceiling && inside() {
            c.ceiling = z;
        }
    }

    /// The cell at window row `row` (along +y) and column `col` (along +x).
    pub fn at(&self, cell: Cell) -> &CellStats {
        let n = self.size as i64;
        let ix = (self.origin.0 + cell.col as i64).rem_euclid(n) as usize;
        let iy = (self.origin.1 + cell.row as i64).rem_euclid(n) as usize;
        &self.cells[iy * self.size + ix]
    }

    /// The window cell (row along +y, column along +x) holding odom point `(x, y)`.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<Cell> {
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        let ix = floor_i64(x * self.inv_resolution) - self.origin.0;
        let iy = floor_i64(y * self.inv_resolution) - self.origin.1;
        let n = self.size as i64;
        (ix >= 0 && iy >= 0 && ix < n && iy < n).then(|| Cell::new(iy as usize, ix as usize))
    }

    /// The window cell nearest to odom point `(x, y)` (clamped to the window).
    pub fn nearest_cell(&self, x: f64, y: f64) -> Cell {
        let n = self.size as i64 - 1;
        let ix = (floor_i64(x * self.inv_resolution) - self.origin.0).clamp(0, n);
        let iy = (floor_i64(y * self.inv_resolution) - self.origin.1).clamp(0, n);
        Cell::new(iy as usize, ix as usize)
    }

    /// Odom coordinates of a window cell's centre.
    pub fn cell_centre(&self, cell: Cell) -> (f64, f64) {
        (
            (self.origin.0 as f64 + cell.col as f64 + 0.5) * self.resolution,
            (self.origin.1 as f64 + cell.row as f64 + 0.5) * self.resolution,
        )
    }

    /// The window as a planning map (row 0 = lowest y): the ground of cells
    /// the robot stood in, else the height of cells
    /// with at least `min_points` points by `estimate`, rounded to
    /// `quantum_m` (0 = not rounded); NaN elsewhere.
    pub fn height_map(
        &self,
        min_points: u32,
        quantum_m: f64,
        estimate: HeightEstimate,
    ) -> HeightMap {
        let mut map = Grid::filled(self.size, self.size, f32::NAN);
        let q = quantum_m as f32;
        for row in 0..self.size {
            for col in 0..self.size {
                let c = self.at(Cell::new(row, col));
                if c.stood.is_finite() {
                    map[Cell::new(row, col)] = if q > 0.0 {
                        (c.stood / q).round() * q
                    } else {
                        c.stood
                    };
                } else if c.count >= min_points.max(1) {
                    let h = match estimate {
                        HeightEstimate::Mean => c.mean,
                        HeightEstimate::VisibleMax => c.ceiling.clamp(c.min, c.max),
                    };
                    map[Cell::new(row, col)] = if q > 0.0 { (h / q).round() * q } else { h };
                }
            }
        }
        map
    }

    /// Point counts in window order.
    pub fn counts(&self) -> Grid<u32> {
        let mut g = Grid::filled(self.size, self.size, 0u32);
        for row in 0..self.size {
            for col in 0..self.size {
                g[Cell::new(row, col)] = self.at(Cell::new(row, col)).count;
            }
        }
        g
    }

    /// Number of known cells.
    pub fn known(&self) -> usize {
        self.cells.iter().filter(|c| c.is_known()).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_land_in_their_cells_and_fuse_by_mean() {
        let mut g = HeightGrid::new(10, 0.5, 100, (0.0, 0.0));
        assert_eq!(g.origin(), (-5, -5));
        assert!(g.insert(0.1, 0.1, 1.0, 1));
        assert!(g.insert(0.2, 0.4, 2.0, 2));
        assert!(!g.insert(3.0, 0.0, 1.0, 3), "outside the window");
        let cell = g.cell_of(0.1, 0.1).unwrap();
        assert_eq!(cell, Cell::new(5, 5));
        let c = g.at(cell);
        assert_eq!(
            (c.mean, c.min, c.max, c.count, c.last_ns),
            (1.5, 1.0, 2.0, 2, 2)
        );
        assert_eq!(g.cell_centre(cell), (0.25, 0.25));
        let map = g.height_map(1, 0.0, HeightEstimate::Mean);
        assert_eq!(map[cell], 1.5);
        assert!(map[Cell::new(0, 0)].is_nan(), "unknown stays unknown");
        assert!(g.height_map(3, 0.0, HeightEstimate::Mean)[cell].is_nan());
    }

    #[test]
    fn fusion_cap_lets_the_mean_follow_a_changed_surface() {
        let mut g = HeightGrid::new(4, 1.0, 4, (0.0, 0.0));
        for _ in 0..100 {
            g.insert(0.5, 0.5, 0.0, 0);
        }
        for _ in 0..40 {
            g.insert(0.5, 0.5, 1.0, 0);
        }
        let c = g.at(g.cell_of(0.5, 0.5).unwrap());
        assert!(c.mean > 0.99, "{}", c.mean);
    }

    /// Shifting keeps what stays in the window and forgets what leaves,
    /// exactly as a window rebuilt from scratch would.
    #[test]
    fn recentring_keeps_overlap_and_clears_the_rest() {
        let pts: Vec<(f64, f64)> = (0..400)
            .map(|i| {
                (
                    ((i * 37) % 97) as f64 * 0.1 - 4.8,
                    ((i * 61) % 89) as f64 * 0.1 - 4.4,
                )
            })
            .collect();
        for (mx, my) in [
            (1.3, 0.0),
            (-2.1, 3.3),
            (0.0, -0.7),
            (25.0, 25.0),
            (-0.4, -4.9),
        ] {
            let mut rolled = HeightGrid::new(20, 0.5, 10, (0.0, 0.0));
            for (i, &(x, y)) in pts.iter().enumerate() {
                rolled.insert(x, y, i as f32, 0);
            }
            assert!(rolled.recentre((mx, my), 0.0));
            let mut fresh = HeightGrid::new(20, 0.5, 10, (mx, my));
            for (i, &(x, y)) in pts.iter().enumerate() {
                fresh.insert(x, y, i as f32, 0);
            }
            assert_eq!(rolled.origin(), fresh.origin());
            for r in 0..20 {
                for c in 0..20 {
                    let (a, b) = (rolled.at(Cell::new(r, c)), fresh.at(Cell::new(r, c)));
                    assert_eq!(a.count, b.count, "({mx},{my}) cell {r},{c}");
                    assert!(a.mean == b.mean || (a.mean.is_nan() && b.mean.is_nan()));
                }
            }
        }
    }

    /// The f32 cell-unit fast path puts points where the f64 odom path says,
    /// and each filter drops what it should.
    #[test]
    fn rasteriser_fuses_where_the_odom_transform_says_and_filters() {
        use crate::transforms::isometry_from_xyz_rpy;
        let filters = crate::params::Filters::default();
        let odom_from_base = isometry_from_xyz_rpy([103.7, -51.2, 0.4], [0.0, 0.0, 0.7]);
        let base_from_lidar = isometry_from_xyz_rpy([0.1, 0.0, 0.3], [0.02, 0.05, 0.3]);
        let odom_from_lidar = odom_from_base * base_from_lidar;
        let centre = (
            odom_from_base.translation.vector.x,
            odom_from_base.translation.vector.y,
        );
        let mut grid = HeightGrid::new(100, 0.2, 64, centre);
        let raster = Rasteriser::new(&odom_from_base, &base_from_lidar, &filters, 7, &grid);
        let mut stats = RasterStats::default();
        let mut expected = std::collections::HashMap::new();
        for i in 0..4000 {
            let a = i as f32 * 0.37;
            let r = 0.5 + (i % 97) as f32 * 0.3;
            let p = [r * a.cos(), r * a.sin(), -0.7 + (i % 13) as f32 * 0.01];
            raster.add(&mut grid, p, &mut stats);
            let o = odom_from_lidar * nalgebra::Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            if let Some(c) = grid.cell_of(o.x, o.y) {
                let fx = o.x / 0.2 - (o.x / 0.2).floor();
                let fy = o.y / 0.2 - (o.y / 0.2).floor();
                if fx > 1e-3 && fx < 1.0 - 1e-3 && fy > 1e-3 && fy < 1.0 - 1e-3 {
                    *expected.entry(c).or_insert(0u32) += 1;
                }
            }
        }
        assert_eq!(stats.points, 4000);
        assert!(stats.kept > 1000 && stats.outside_window > 100, "{stats:?}");
        for (cell, n) in expected {
            assert!(grid.at(cell).count >= n.min(64), "{cell:?}");
        }
        // Filters: too close, on the body, above the band.
        let mut s = RasterStats::default();
        raster.add(&mut grid, [0.1, 0.0, 0.0], &mut s);
        raster.add(&mut grid, [0.0, 0.0, -0.35], &mut s);
        raster.add(&mut grid, [3.0, 0.0, 2.5], &mut s);
        raster.add(&mut grid, [f32::NAN, 0.0, 0.0], &mut s);
        assert_eq!(
            (s.out_of_range, s.on_body, s.out_of_band),
            (1, 1, 1),
            "{s:?}"
        );
        assert_eq!(s.kept, 0);
    }

    #[test]
    fn nearest_cell_clamps_to_the_window() {
        let g = HeightGrid::new(10, 1.0, 1, (0.0, 0.0));
        assert_eq!(g.nearest_cell(100.0, -100.0), Cell::new(0, 9));
        assert_eq!(g.cell_of(100.0, 0.0), None);
    }
}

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

fn matrix_3x4(m: &nalgebra::Matrix4<f64>) -> [[f32; 4]; 3] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)] as f32))
}

#[inline]
fn apply(m: &[[f32; 4]; 3], p: [f32; 3]) -> [f32; 3] {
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
