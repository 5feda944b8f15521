//! The ground of a physics world: a continuous height field plus boxes, in
//! the world frame (z up), with nothing aligned to any planning grid.
//!
//! # The height field
//! Samples on a regular lattice: `rows` along +y, `cols` along +x, `spacing_m`
//! apart, sample `(0, 0)` at `origin_m`. Between samples the surface is two
//! triangles per cell, split along the diagonal from the cell's lower-left
//! corner `(x0, y0)` to its upper-right `(x1, y1)`: exactly the triangles of
//! parry's `HeightField` as [`crate::world`] builds it (its default, not
//! zig-zag, subdivision, rotated so that its heights are world z), so what
//! the robot stands on, what the lidar sees and [`Ground::height_at`] are
//! one surface. Heights are any finite value (no rounding); there are no
//! holes: a ditch is deep ground.
//!
//! # Boxes
//! Walls, risers, kerbs and stones are boxes ([`Block`]) with a yaw about
//! z, standing on or sunk into the field. The ground's top at a point is
//! the highest of the field and every box over it.

use serde::{Deserialize, Serialize};

use crate::PhysicsError;

/// The largest height field [samples] (4096 x 4096: 82 m square at 0.02 m).
pub const MAX_SAMPLES: usize = 4096 * 4096;

/// A regular lattice of ground heights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeightField {
    rows: usize,
    cols: usize,
    spacing_m: f64,
    origin_m: [f64; 2],
    /// Row-major, row 0 the lowest y.
    heights: Vec<f32>,
}

impl HeightField {
    /// A field of `rows x cols` samples `spacing_m` apart, sample (0, 0) at
    /// `origin_m`, heights row-major from the lowest y. At least 2 x 2
    /// samples, all finite.
    pub fn new(
        rows: usize,
        cols: usize,
        spacing_m: f64,
        origin_m: [f64; 2],
        heights: Vec<f32>,
    ) -> Result<Self, PhysicsError> {
        if rows < 2 || cols < 2 || rows.saturating_mul(cols) > MAX_SAMPLES {
            return Err(PhysicsError::Ground(format!(
                "a height field needs 2 to {MAX_SAMPLES} samples, at least 2 a side, not {rows} x {cols}"
            )));
        }
        if heights.len() != rows * cols {
            return Err(PhysicsError::Ground(format!(
                "{} heights for {rows} x {cols} samples",
                heights.len()
            )));
        }
        if !(spacing_m.is_finite() && spacing_m > 0.0) {
            return Err(PhysicsError::Ground(format!(
                "sample spacing must be > 0, not {spacing_m}"
            )));
        }
        if !origin_m.iter().all(|v| v.is_finite()) {
            return Err(PhysicsError::Ground(format!(
                "origin must be finite, not {origin_m:?}"
            )));
        }
        if let Some(i) = heights.iter().position(|h| !h.is_finite()) {
            return Err(PhysicsError::Ground(format!(
                "height {} at sample ({}, {}) is not finite",
                heights[i],
                i / cols,
                i % cols
            )));
        }
        Ok(Self {
            rows,
            cols,
            spacing_m,
            origin_m,
            heights,
        })
    }

    /// A field over `[x0, x0 + width] x [y0, y0 + depth]` with samples
    /// `spacing_m` apart (the extent rounded up to whole cells), each
    /// height `f(x, y)`.
    pub fn from_fn(
        origin_m: [f64; 2],
        size_m: [f64; 2],
        spacing_m: f64,
        f: impl Fn(f64, f64) -> f64,
    ) -> Result<Self, PhysicsError> {
        if !(spacing_m.is_finite() && spacing_m > 0.0 && size_m.iter().all(|s| s.is_finite())) {
            return Err(PhysicsError::Ground(format!(
                "a field of {size_m:?} m at {spacing_m} m"
            )));
        }
        let count = |s: f64| (s / spacing_m - 1e-9).ceil().max(1.0) as usize + 1;
        let (cols, rows) = (count(size_m[0]), count(size_m[1]));
        if rows.saturating_mul(cols) > MAX_SAMPLES {
            return Err(PhysicsError::Ground(format!(
                "{rows} x {cols} samples is more than {MAX_SAMPLES}"
            )));
        }
        let mut heights = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                let x = origin_m[0] + c as f64 * spacing_m;
                let y = origin_m[1] + r as f64 * spacing_m;
                heights.push(f(x, y) as f32);
            }
        }
        Self::new(rows, cols, spacing_m, origin_m, heights)
    }

    /// Samples along y.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Samples along x.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Distance between samples [m].
    pub fn spacing(&self) -> f64 {
        self.spacing_m
    }

    /// World `(x, y)` of sample (0, 0) [m].
    pub fn origin(&self) -> [f64; 2] {
        self.origin_m
    }

    /// World extent `[x_min, y_min, x_max, y_max]` [m].
    pub fn bounds(&self) -> [f64; 4] {
        let [x0, y0] = self.origin_m;
        [
            x0,
            y0,
            x0 + (self.cols - 1) as f64 * self.spacing_m,
            y0 + (self.rows - 1) as f64 * self.spacing_m,
        ]
    }

    /// The heights, row-major from the lowest y.
    pub fn heights(&self) -> &[f32] {
        &self.heights
    }

    /// The height of sample `(row, col)`.
    pub fn sample(&self, row: usize, col: usize) -> f32 {
        self.heights[row * self.cols + col]
    }

    /// Lowest and highest sample.
    pub fn range(&self) -> (f32, f32) {
        self.heights
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &h| {
                (lo.min(h), hi.max(h))
            })
    }

    /// The surface's height at `(x, y)` (on the two triangles of its cell),
    /// `None` outside the field.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        let [x0, y0, x1, y1] = self.bounds();
        if !(x >= x0 && x <= x1 && y >= y0 && y <= y1) {
            return None;
        }
        let fx = (x - x0) / self.spacing_m;
        let fy = (y - y0) / self.spacing_m;
        let c = (fx.floor() as usize).min(self.cols - 2);
        let r = (fy.floor() as usize).min(self.rows - 2);
        let (u, w) = (fx - c as f64, fy - r as f64);
        let h = |r: usize, c: usize| self.sample(r, c) as f64;
        let h00 = h(r, c);
        let h11 = h(r + 1, c + 1);
        Some(if u >= w {
            let h10 = h(r, c + 1);
            h00 + u * (h10 - h00) + w * (h11 - h10)
        } else {
            let h01 = h(r + 1, c);
            h00 + w * (h01 - h00) + u * (h11 - h01)
        })
    }
}

/// A box: a wall, a riser, a kerb or a stone.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Block {
    /// Centre in the world [m].
    pub center_m: [f64; 3],
    /// Half extents along the box's own x, y, z [m].
    pub half_extents_m: [f64; 3],
    /// Rotation about the world z [rad].
    pub yaw_rad: f64,
}

impl Block {
    /// An axis-aligned box from `min` to `max` corners.
    pub fn aabb(min: [f64; 3], max: [f64; 3]) -> Self {
        Self {
            center_m: [
                0.5 * (min[0] + max[0]),
                0.5 * (min[1] + max[1]),
                0.5 * (min[2] + max[2]),
            ],
            half_extents_m: [
                0.5 * (max[0] - min[0]).abs(),
                0.5 * (max[1] - min[1]).abs(),
                0.5 * (max[2] - min[2]).abs(),
            ],
            yaw_rad: 0.0,
        }
    }

    /// `(x, y)` in the box's own frame, centred on it.
    pub fn to_local(&self, x: f64, y: f64) -> (f64, f64) {
        let (dx, dy) = (x - self.center_m[0], y - self.center_m[1]);
        let (s, c) = self.yaw_rad.sin_cos();
        (c * dx + s * dy, -s * dx + c * dy)
    }

    /// The box's top if `(x, y)` is over it.
    pub fn top_at(&self, x: f64, y: f64) -> Option<f64> {
        let (lx, ly) = self.to_local(x, y);
        let [hx, hy, hz] = self.half_extents_m;
        (lx.abs() <= hx && ly.abs() <= hy).then_some(self.center_m[2] + hz)
    }

    pub(crate) fn validate(&self) -> Result<(), String> {
        let finite = self
            .center_m
            .iter()
            .chain(&self.half_extents_m)
            .chain(std::iter::once(&self.yaw_rad))
            .all(|v| v.is_finite());
        if !finite || self.half_extents_m.iter().any(|&h| h <= 0.0) {
            return Err(format!("a box needs finite values and sizes > 0: {self:?}"));
        }
        Ok(())
    }
}

/// A world's ground: the field, the boxes on it, and how grippy it is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ground {
    /// The height field.
    pub field: HeightField,
    /// Walls, risers, stones.
    pub blocks: Vec<Block>,
    /// Coulomb friction coefficient of the ground (feet and body meet it).
    pub friction: f64,
}

impl Ground {
    /// Ground of `field` alone, friction 0.8.
    pub fn new(field: HeightField) -> Self {
        Self {
            field,
            blocks: Vec::new(),
            friction: 0.8,
        }
    }

    /// The top of the ground at `(x, y)`: the highest of the field and the
    /// boxes over it; `None` outside the field.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        let base = self.field.height_at(x, y)?;
        Some(
            self.blocks
                .iter()
                .filter_map(|b| b.top_at(x, y))
                .fold(base, f64::max),
        )
    }

    /// The highest point of the ground [m].
    pub fn max_height(&self) -> f64 {
        let field = self.field.range().1 as f64;
        self.blocks
            .iter()
            .map(|b| b.center_m[2] + b.half_extents_m[2])
            .fold(field, f64::max)
    }

    /// A reason if the ground is unusable.
    pub fn validate(&self) -> Result<(), PhysicsError> {
        for b in &self.blocks {
            b.validate().map_err(PhysicsError::Ground)?;
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(PhysicsError::Ground(format!(
                "friction must be >= 0, not {}",
                self.friction
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heights_interpolate_on_the_two_triangles_of_a_cell() {
        // One cell: lower-left 0, lower-right 1, upper-left 2, upper-right 4.
        let f = HeightField::new(2, 2, 0.5, [1.0, 2.0], vec![0.0, 1.0, 2.0, 4.0]).unwrap();
        assert_eq!(f.height_at(1.0, 2.0), Some(0.0));
        assert_eq!(f.height_at(1.5, 2.0), Some(1.0));
        assert_eq!(f.height_at(1.0, 2.5), Some(2.0));
        assert_eq!(f.height_at(1.5, 2.5), Some(4.0));
        // The diagonal runs lower-left to upper-right: its midpoint is the
        // mean of those two corners, not of the other two.
        assert!((f.height_at(1.25, 2.25).unwrap() - 2.0).abs() < 1e-12);
        // Lower-right triangle: planar through (0,0)=0, (1,0)=1, (1,1)=4.
        assert!((f.height_at(1.4, 2.1).unwrap() - (0.8 + 0.2 * 3.0)).abs() < 1e-12);
        assert_eq!(f.height_at(0.99, 2.0), None);
        assert_eq!(f.height_at(1.2, 2.51), None);
    }

    #[test]
    fn from_fn_covers_the_extent_and_boxes_raise_the_top() {
        let f = HeightField::from_fn([-1.0, -1.0], [2.0, 1.0], 0.05, |x, y| 0.1 * x + y).unwrap();
        assert_eq!((f.cols(), f.rows()), (41, 21));
        assert!((f.height_at(0.33, -0.2).unwrap() - (0.033 - 0.2)).abs() < 1e-6);
        let mut g = Ground::new(f);
        g.blocks.push(Block {
            center_m: [0.0, -0.5, 0.1],
            half_extents_m: [0.2, 0.1, 0.1],
            yaw_rad: std::f64::consts::FRAC_PI_2,
        });
        // Rotated a quarter turn: 0.2 m along y, 0.1 m along x.
        assert_eq!(g.height_at(0.05, -0.65), Some(0.2));
        assert!(g.height_at(0.15, -0.5).unwrap() < 0.1);
        assert!((g.max_height() - 0.2).abs() < 1e-6);
        g.validate().unwrap();
    }

    #[test]
    fn bad_fields_are_refused_with_a_reason() {
        let e = HeightField::new(2, 2, 0.1, [0.0, 0.0], vec![0.0, f32::NAN, 0.0, 0.0]);
        assert!(e.unwrap_err().to_string().contains("(0, 1)"));
        assert!(HeightField::new(1, 5, 0.1, [0.0, 0.0], vec![0.0; 5]).is_err());
        assert!(HeightField::new(2, 2, 0.0, [0.0, 0.0], vec![0.0; 4]).is_err());
        assert!(HeightField::new(2, 2, 0.1, [0.0, 0.0], vec![0.0; 3]).is_err());
    }
}
