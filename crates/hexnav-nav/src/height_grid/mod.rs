//! The rolling height grid: a square window of cells in the odom frame that
//! follows the robot, stored as a circular buffer (as grid_map does) so a
//! shift clears only the strips that leave the window and copies nothing.
//!
//! A cell is addressed globally by `(ix, iy) = floor((x, y) / resolution)`;
//! the window holds `ix in origin_x .. origin_x + size` (same for y), and cell
//! `(ix, iy)` lives at buffer slot `(iy mod size) * size + (ix mod size)`.

use hexnav_core::grid::{Cell, Grid, HeightMap};

mod rasterise;

pub use rasterise::*;

/// `floor` as an integer without a libm call (x86-64's baseline has no
/// SSE4.1 `roundsd`), clamped to +-2^52; NaN gives 0 (callers that take
/// outside coordinates check finiteness first).
#[inline]
fn floor_i64(v: f64) -> i64 {
    // Clamped to +-2^52 (and NaN to 0) so that index arithmetic on it
    // cannot overflow: such a cell lies far off any window.
    const LIMIT: f64 = (1u64 << 52) as f64;
    let v = v.clamp(-LIMIT, LIMIT);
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
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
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
    fn huge_coordinates_land_off_the_window_without_overflow() {
        let mut g = HeightGrid::new(10, 0.2, 100, (0.0, 0.0));
        let huge = [-1e300, 1e300, f64::MAX, f64::MIN, -3.4e38, f64::NAN];
        for v in huge {
            assert!(!g.insert(v, 1e300, 1.0, 1), "{v}");
            assert!(g.cell_of(v, 0.0).is_none() || v.is_nan(), "{v}");
            let _ = g.nearest_cell(v, v);
        }
        assert!(!g.insert(f64::NAN, 0.0, 1.0, 1) && !g.insert(0.0, f64::NAN, 1.0, 1));
        assert_eq!(g.known(), 0);
        // A window moved out there (the Navigator's pose check keeps it
        // within 1e6 m) does not overflow either.
        for v in huge {
            g.recentre((v, -v), 1.0);
            let _ = g.insert(v, -v, 1.0, 1);
        }
    }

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
