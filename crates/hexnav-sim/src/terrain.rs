//! A world's ground: a block height field. Square cells, each with a flat
//! top at its height and vertical faces where neighbours differ, as stairs,
//! kerbs and walls are. NaN cells have no ground (a void: rays pass, the
//! robot cannot enter). Cells line up with the Navigator's grid (the origin
//! is a whole number of cells), so the planner's cells and the world's are
//! the same cells, and the hexapod's true capability is the core's hexapod
//! environment on them.

use parry3d::math::Vector;
use parry3d::shape::TriMesh;

use hexnav_core::grid::{Cell, HeightMap};

/// How far below the lowest ground the faces around a void reach [m]
/// (deeper than any ray of the lidar can go).
pub const VOID_DEPTH_M: f32 = 50.0;

/// The ground of a world.
#[derive(Debug, Clone, PartialEq)]
pub struct Terrain {
    /// Cell heights [m], rows along +y, columns along +x; NaN = no ground.
    heights: HeightMap,
    /// Cell edge [m].
    resolution_m: f64,
    /// World `(x, y)` of the lower-left corner of cell (0, 0) [m].
    origin_m: (f64, f64),
    /// Highest and lowest ground.
    max_height: f32,
    min_height: f32,
}

impl Terrain {
    /// A terrain of `heights` with cell edge `resolution_m`, cell (0, 0)'s
    /// lower-left corner at `origin_m`.
    pub fn new(heights: HeightMap, resolution_m: f64, origin_m: (f64, f64)) -> Self {
        let finite = heights.as_slice().iter().copied().filter(|h| h.is_finite());
        let (min_height, max_height) = finite
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), h| {
                (lo.min(h), hi.max(h))
            });
        Self {
            heights,
            resolution_m,
            origin_m,
            max_height,
            min_height,
        }
    }

    /// The cell heights (rows along +y).
    pub fn heights(&self) -> &HeightMap {
        &self.heights
    }

    /// Cell edge [m].
    pub fn resolution(&self) -> f64 {
        self.resolution_m
    }

    /// World `(x, y)` of cell (0, 0)'s lower-left corner [m].
    pub fn origin(&self) -> (f64, f64) {
        self.origin_m
    }

    /// Rows (along y).
    pub fn rows(&self) -> usize {
        self.heights.rows()
    }

    /// Columns (along x).
    pub fn cols(&self) -> usize {
        self.heights.cols()
    }

    /// Highest ground [m] (-inf if there is none).
    pub fn max_height(&self) -> f32 {
        self.max_height
    }

    /// Lowest ground [m] (+inf if there is none).
    pub fn min_height(&self) -> f32 {
        self.min_height
    }

    /// World bounds `(x0, y0, x1, y1)` [m].
    pub fn bounds(&self) -> (f64, f64, f64, f64) {
        let (x0, y0) = self.origin_m;
        (
            x0,
            y0,
            x0 + self.cols() as f64 * self.resolution_m,
            y0 + self.rows() as f64 * self.resolution_m,
        )
    }

    /// The cell holding world point `(x, y)`, if inside.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<Cell> {
        let c = ((x - self.origin_m.0) / self.resolution_m).floor();
        let r = ((y - self.origin_m.1) / self.resolution_m).floor();
        (c >= 0.0 && r >= 0.0 && (c as usize) < self.cols() && (r as usize) < self.rows())
            .then(|| Cell::new(r as usize, c as usize))
    }

    /// The world `(x, y)` of a cell's centre [m].
    pub fn cell_centre(&self, cell: Cell) -> (f64, f64) {
        (
            self.origin_m.0 + (cell.col as f64 + 0.5) * self.resolution_m,
            self.origin_m.1 + (cell.row as f64 + 0.5) * self.resolution_m,
        )
    }

    /// The ground height at world point `(x, y)`, if there is ground.
    pub fn ground_at(&self, x: f64, y: f64) -> Option<f32> {
        let h = self.heights[self.cell_of(x, y)?];
        h.is_finite().then_some(h)
    }

    /// A cell's height if it is inside and has ground.
    pub fn ground(&self, cell: Cell) -> Option<f32> {
        self.heights.get(cell).copied().filter(|h| h.is_finite())
    }

    /// The same ground as a parry triangle mesh: two triangles per cell top
    /// and a vertical quad wherever two edge-adjacent cells differ in height;
    /// faces next to a void (or the world's edge) reach [`VOID_DEPTH_M`]
    /// below the lowest ground. The reference for ray casting.
    pub fn to_trimesh(&self) -> Option<TriMesh> {
        let (rows, cols) = (self.rows(), self.cols());
        let res = self.resolution_m as f32;
        let (ox, oy) = (self.origin_m.0 as f32, self.origin_m.1 as f32);
        let floor = self.min_height - VOID_DEPTH_M;
        let height = |r: i64, c: i64| -> f32 {
            if r < 0 || c < 0 || r >= rows as i64 || c >= cols as i64 {
                return f32::NAN;
            }
            self.heights[Cell::new(r as usize, c as usize)]
        };
        let mut vertices: Vec<Vector> = Vec::new();
        let mut indices: Vec<[u32; 3]> = Vec::new();
        let mut quad = |corners: [Vector; 4]| {
            let base = vertices.len() as u32;
            vertices.extend_from_slice(&corners);
            indices.push([base, base + 1, base + 2]);
            indices.push([base, base + 2, base + 3]);
        };
        for r in 0..rows as i64 {
            for c in 0..cols as i64 {
                let h = height(r, c);
                let (x0, y0) = (ox + c as f32 * res, oy + r as f32 * res);
                let (x1, y1) = (x0 + res, y0 + res);
                if h.is_finite() {
                    quad([
                        Vector::new(x0, y0, h),
                        Vector::new(x1, y0, h),
                        Vector::new(x1, y1, h),
                        Vector::new(x0, y1, h),
                    ]);
                }
                // The face on this cell's +x and +y edges (and, at the
                // world's low edges, on its -x and -y edges).
                let mut face = |other: f32, a: (f32, f32), b: (f32, f32)| {
                    let lo_other = if other.is_finite() { other } else { floor };
                    let lo_self = if h.is_finite() { h } else { floor };
                    let (lo, hi) = (lo_self.min(lo_other), lo_self.max(lo_other));
                    if hi > lo {
                        quad([
                            Vector::new(a.0, a.1, lo),
                            Vector::new(b.0, b.1, lo),
                            Vector::new(b.0, b.1, hi),
                            Vector::new(a.0, a.1, hi),
                        ]);
                    }
                };
                face(height(r, c + 1), (x1, y0), (x1, y1));
                face(height(r + 1, c), (x0, y1), (x1, y1));
                if c == 0 {
                    face(f32::NAN, (x0, y0), (x0, y1));
                }
                if r == 0 {
                    face(f32::NAN, (x0, y0), (x1, y0));
                }
            }
        }
        TriMesh::new(vertices, indices).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexnav_core::grid::Grid;

    #[test]
    fn cells_and_bounds() {
        let mut h = Grid::filled(3, 4, 0.0f32);
        h[Cell::new(1, 2)] = 0.5;
        h[Cell::new(0, 0)] = f32::NAN;
        let t = Terrain::new(h, 0.2, (-0.4, 1.0));
        let (x0, y0, x1, y1) = t.bounds();
        for (got, want) in [(x0, -0.4), (y0, 1.0), (x1, 0.4), (y1, 1.6)] {
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
        assert_eq!(t.cell_of(0.05, 1.25), Some(Cell::new(1, 2)));
        assert_eq!(t.ground_at(0.05, 1.25), Some(0.5));
        assert_eq!(t.ground_at(-0.35, 1.05), None, "void");
        assert_eq!(t.cell_of(-0.41, 1.1), None);
        let (x, y) = t.cell_centre(Cell::new(1, 2));
        assert!((x - 0.1).abs() < 1e-12 && (y - 1.3).abs() < 1e-12);
        assert_eq!((t.min_height(), t.max_height()), (0.0, 0.5));
        assert!(t.to_trimesh().is_some());
    }
}
