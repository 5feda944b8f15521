//! A coarse, conservative test of whether a robot like the hexapod could
//! plausibly walk from one point of a ground to another: the check every
//! scene passes before it is handed out, and what its time limit is
//! measured on.
//!
//! It is not the robot's truth (legs, motors and friction are: see the
//! crate's documentation) and nothing else reads it. On the field's own
//! lattice, with the boxes rasterised onto it:
//!
//! - an *edge* is a pair of neighbouring samples more than [`MAX_STEP_M`]
//!   apart in height (a wall, a deep ditch's side, a tall stone);
//! - a sample is *standable* if its slope is at most [`MAX_SLOPE_DEG`],
//!   where the slope along each axis is the smaller of the two one-sided
//!   differences over [`SLOPE_BASELINE_M`] (a riser's edge is flat on one
//!   side, so only true inclines count);
//! - a sample is *walkable* if it is standable and no edge lies within
//!   [`BODY_RADIUS_M`] of it (the body, 0.9 m across over its feet, fits);
//! - the robot moves between 8-neighbouring walkable samples whose heights
//!   differ by at most [`MAX_STEP_M`].

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::ground::{Block, Ground};

/// The largest height difference between neighbouring samples the check
/// lets the robot step [m] (the slow gait lifts its feet 0.3 m).
pub const MAX_STEP_M: f64 = 0.30;

/// The steepest incline the check lets the robot stand on [deg].
pub const MAX_SLOPE_DEG: f64 = 27.0;

/// How far the robot's centre keeps from an edge [m]: half of the 0.9 m
/// the body needs over its feet.
pub const BODY_RADIUS_M: f64 = 0.45;

/// The horizontal baseline slopes are measured over [m].
pub const SLOPE_BASELINE_M: f64 = 0.1;

/// The ground as the check sees it: one height per field sample (boxes
/// included) and whether the robot's centre may be there.
#[derive(Debug, Clone)]
pub struct Walkability {
    rows: usize,
    cols: usize,
    spacing: f64,
    origin: [f64; 2],
    heights: Vec<f64>,
    walkable: Vec<bool>,
}

impl Walkability {
    /// The check's view of `ground`.
    pub fn new(ground: &Ground) -> Self {
        let f = &ground.field;
        let (rows, cols) = (f.rows(), f.cols());
        let mut heights: Vec<f64> = f.heights().iter().map(|&h| h as f64).collect();
        let mut me = Self {
            rows,
            cols,
            spacing: f.spacing(),
            origin: f.origin(),
            heights: Vec::new(),
            walkable: Vec::new(),
        };
        for b in &ground.blocks {
            me.raster(&mut heights, b);
        }
        me.heights = heights;
        let blocked = me.near_edges();
        let standable = me.standable();
        me.walkable = (0..rows * cols)
            .map(|i| standable[i] && !blocked[i])
            .collect();
        me
    }

    fn raster(&self, heights: &mut [f64], b: &Block) {
        let (s, c) = b.yaw_rad.sin_cos();
        let [hx, hy, hz] = b.half_extents_m;
        let (ex, ey) = (c.abs() * hx + s.abs() * hy, s.abs() * hx + c.abs() * hy);
        let top = b.center_m[2] + hz;
        let to_index =
            |v: f64, o: f64, n: usize| ((v - o) / self.spacing).clamp(0.0, (n - 1) as f64);
        let c0 = to_index(b.center_m[0] - ex, self.origin[0], self.cols).floor() as usize;
        let c1 = to_index(b.center_m[0] + ex, self.origin[0], self.cols).ceil() as usize;
        let r0 = to_index(b.center_m[1] - ey, self.origin[1], self.rows).floor() as usize;
        let r1 = to_index(b.center_m[1] + ey, self.origin[1], self.rows).ceil() as usize;
        for r in r0..=r1 {
            for col in c0..=c1 {
                let [x, y] = self.position(r * self.cols + col);
                if b.top_at(x, y).is_some() {
                    let h = &mut heights[r * self.cols + col];
                    *h = h.max(top);
                }
            }
        }
    }

    /// Samples within [`BODY_RADIUS_M`] of an edge.
    fn near_edges(&self) -> Vec<bool> {
        let (rows, cols) = (self.rows, self.cols);
        let mut edge = vec![false; rows * cols];
        for r in 0..rows {
            for c in 0..cols {
                let h = self.heights[r * cols + c];
                for (dr, dc) in [(0, 1), (1, 0), (1, 1), (1, -1)] {
                    let Some(j) = self.neighbour(r, c, dr, dc) else {
                        continue;
                    };
                    if (self.heights[j] - h).abs() > MAX_STEP_M {
                        edge[r * cols + c] = true;
                        edge[j] = true;
                    }
                }
            }
        }
        let reach = (BODY_RADIUS_M / self.spacing).floor() as isize;
        let disc: Vec<(isize, isize)> = (-reach..=reach)
            .flat_map(|dr| (-reach..=reach).map(move |dc| (dr, dc)))
            .filter(|&(dr, dc)| ((dr * dr + dc * dc) as f64).sqrt() * self.spacing <= BODY_RADIUS_M)
            .collect();
        let mut blocked = vec![false; rows * cols];
        for i in (0..rows * cols).filter(|&i| edge[i]) {
            let (r, c) = (i / cols, i % cols);
            for &(dr, dc) in &disc {
                if let Some(j) = self.neighbour(r, c, dr, dc) {
                    blocked[j] = true;
                }
            }
        }
        blocked
    }

    fn standable(&self) -> Vec<bool> {
        let k = ((SLOPE_BASELINE_M / self.spacing).round() as isize).max(1);
        let run = k as f64 * self.spacing;
        let limit = MAX_SLOPE_DEG.to_radians().tan();
        let mut out = vec![false; self.rows * self.cols];
        for r in 0..self.rows {
            for c in 0..self.cols {
                let i = r * self.cols + c;
                let h = self.heights[i];
                let axis = |dr: isize, dc: isize| {
                    let a = self
                        .neighbour(r, c, dr * k, dc * k)
                        .map(|j| (self.heights[j] - h).abs());
                    let b = self
                        .neighbour(r, c, -dr * k, -dc * k)
                        .map(|j| (self.heights[j] - h).abs());
                    a.into_iter().chain(b).fold(f64::INFINITY, f64::min) / run
                };
                let (sx, sy) = (axis(0, 1), axis(1, 0));
                out[i] = sx.is_finite() && sy.is_finite() && sx.hypot(sy) <= limit;
            }
        }
        out
    }

    fn neighbour(&self, r: usize, c: usize, dr: isize, dc: isize) -> Option<usize> {
        let (r, c) = (r as isize + dr, c as isize + dc);
        (r >= 0 && c >= 0 && (r as usize) < self.rows && (c as usize) < self.cols)
            .then(|| r as usize * self.cols + c as usize)
    }

    /// Distance between samples [m].
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    /// Samples along y and along x.
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    /// The world `(x, y)` of sample `i` (row-major from the lowest y).
    pub fn position(&self, i: usize) -> [f64; 2] {
        [
            self.origin[0] + (i % self.cols) as f64 * self.spacing,
            self.origin[1] + (i / self.cols) as f64 * self.spacing,
        ]
    }

    /// The sample nearest `p`, if `p` is over the field.
    pub fn index(&self, p: [f64; 2]) -> Option<usize> {
        let c = ((p[0] - self.origin[0]) / self.spacing).round();
        let r = ((p[1] - self.origin[1]) / self.spacing).round();
        (c >= 0.0 && r >= 0.0 && (c as usize) < self.cols && (r as usize) < self.rows)
            .then(|| r as usize * self.cols + c as usize)
    }

    /// The height of sample `i`, boxes included [m].
    pub fn height(&self, i: usize) -> f64 {
        self.heights[i]
    }

    /// Whether the robot's centre may stand at sample `i`.
    pub fn walkable(&self, i: usize) -> bool {
        self.walkable[i]
    }

    /// Whether the robot's centre may stand at `p`.
    pub fn walkable_at(&self, p: [f64; 2]) -> bool {
        self.index(p).is_some_and(|i| self.walkable[i])
    }

    /// Walking distance [m] from `from` to every sample (8-neighbour moves
    /// on the lattice, infinite where unreachable); `None` if `from` is not
    /// walkable.
    pub fn distances(&self, from: [f64; 2]) -> Option<Vec<f64>> {
        let s = self.index(from).filter(|&i| self.walkable[i])?;
        let mut dist = vec![f64::INFINITY; self.rows * self.cols];
        let mut heap = BinaryHeap::new();
        dist[s] = 0.0;
        heap.push(Open(0.0, s));
        let diagonal = self.spacing * std::f64::consts::SQRT_2;
        while let Some(Open(d, i)) = heap.pop() {
            if d > dist[i] {
                continue;
            }
            let (r, c) = (i / self.cols, i % self.cols);
            for dr in -1..=1isize {
                for dc in -1..=1isize {
                    let Some(j) = self.neighbour(r, c, dr, dc).filter(|&j| j != i) else {
                        continue;
                    };
                    if !self.walkable[j] || (self.heights[j] - self.heights[i]).abs() > MAX_STEP_M {
                        continue;
                    }
                    let step = if dr != 0 && dc != 0 {
                        diagonal
                    } else {
                        self.spacing
                    };
                    if d + step < dist[j] {
                        dist[j] = d + step;
                        heap.push(Open(d + step, j));
                    }
                }
            }
        }
        Some(dist)
    }

    /// The walking distance from `from` to `to` [m], if there is a way.
    pub fn route_length(&self, from: [f64; 2], to: [f64; 2]) -> Option<f64> {
        let dist = self.distances(from)?;
        let g = self.index(to).filter(|&i| self.walkable[i])?;
        dist[g].is_finite().then_some(dist[g])
    }

    /// Whether any sample on the field's border is reachable in `dist` (a
    /// world whose walls leak).
    pub fn reaches_border(&self, dist: &[f64]) -> bool {
        (0..self.rows * self.cols).any(|i| {
            let (r, c) = (i / self.cols, i % self.cols);
            let border = r == 0 || c == 0 || r == self.rows - 1 || c == self.cols - 1;
            border && dist[i].is_finite()
        })
    }
}

/// A heap entry ordered by least distance first.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Open(f64, usize);

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ground::HeightField;

    fn flat(size: f64) -> Ground {
        Ground::new(HeightField::from_fn([0.0, 0.0], [size, size], 0.05, |_, _| 0.0).unwrap())
    }

    #[test]
    fn a_wall_with_a_gap_lets_the_robot_through_only_if_the_gap_is_wide() {
        for (gap, through) in [(1.2, true), (0.7, false)] {
            let mut g = flat(6.0);
            // A wall across x = 3 with a gap centred on y = 3.
            g.blocks
                .push(Block::aabb([2.9, -1.0, 0.0], [3.1, 3.0 - gap / 2.0, 1.2]));
            g.blocks
                .push(Block::aabb([2.9, 3.0 + gap / 2.0, 0.0], [3.1, 7.0, 1.2]));
            let w = Walkability::new(&g);
            let d = w.route_length([1.0, 3.0], [5.0, 3.0]);
            assert_eq!(d.is_some(), through, "gap {gap}: {d:?}");
            if let Some(d) = d {
                assert!((3.99..4.3).contains(&d), "{d}");
            }
        }
    }

    #[test]
    fn risers_are_climbable_slopes_too_steep_are_not() {
        // A riser of 0.25 m at x = 3: climbable.
        let mut g = flat(6.0);
        g.blocks
            .push(Block::aabb([3.0, -1.0, -0.5], [7.0, 7.0, 0.25]));
        assert!(Walkability::new(&g)
            .route_length([1.0, 3.0], [5.0, 3.0])
            .is_some());
        // A riser of 0.35 m: not.
        g.blocks[0].center_m[2] += 0.1;
        assert!(Walkability::new(&g)
            .route_length([1.0, 3.0], [5.0, 3.0])
            .is_none());
        // A 20 degree incline is walkable, a 35 degree one is not.
        for (deg, ok) in [(20.0f64, true), (35.0, false)] {
            let t = deg.to_radians().tan();
            let f = HeightField::from_fn([0.0, 0.0], [6.0, 6.0], 0.05, |x, _| t * x).unwrap();
            let w = Walkability::new(&Ground::new(f));
            assert_eq!(w.walkable_at([3.0, 3.0]), ok, "{deg}");
        }
    }
}
