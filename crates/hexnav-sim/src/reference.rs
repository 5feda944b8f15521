//! The shortest path a robot that knew the true terrain could walk: the
//! `l_opt` of SPL (success weighted by path length).
//!
//! # How
//! The true ground (height field and boxes, [`Ground::height_at`]) is
//! sampled on a 0.1 m lattice. Dijkstra runs over its 8-connected cells
//! (edge length 0.1 m or 0.14 m) from the start to any cell within the
//! goal tolerance. A move is allowed when
//! - the height difference between the two cells is at most
//!   [`Abilities::max_step_m`] (a riser the robot was measured to climb),
//! - the destination's slope (along x and y, the gentler of the two
//!   one-sided differences over 0.2 m, so that a riser's edge is not a
//!   slope) is at most [`Abilities::max_slope_deg`], and
//! - nothing within [`Abilities::clearance_m`] of the destination's centre
//!   stands more than `max_step_m` above it (walls, boxes too high to step
//!   on, the scene's fence).
//!
//! The abilities are the robot's, measured in the physics world (the
//! riser and slope sweeps of `hexnav-physics`' tests, see the README), not
//! the planner's climb limits. The model is deliberately generous — a
//! flight of risers each within reach is taken as walkable, a narrow gap
//! as passable if the body's centre keeps its clearance — so `l_opt` is a
//! lower bound on what any planner could walk (SPL, if anything, is
//! strict): a run is not credited with a path the reference missed.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use hexnav_physics::ground::Ground;

/// What the robot was measured to manage.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Abilities {
    /// Highest riser any gait climbs [m].
    pub max_step_m: f64,
    /// Steepest slope it walks up [deg].
    pub max_slope_deg: f64,
    /// Distance from the body's centre to anything it cannot step on [m].
    pub clearance_m: f64,
}

impl Default for Abilities {
    /// The default robot, measured in the physics world's riser and slope
    /// sweeps: climbs 0.28 m risers with the slow gait (0.30 m tips it), walks
    /// 20 deg slopes at 67% of its commanded pace and 30 deg at 47% (25 deg
    /// taken as its limit), and is 0.40 m from its centre to its feet's
    /// outer reach sideways.
    fn default() -> Self {
        Self {
            max_step_m: 0.28,
            max_slope_deg: 25.0,
            clearance_m: 0.4,
        }
    }
}

/// Lattice spacing [m].
pub const SPACING_M: f64 = 0.1;

#[derive(Clone, Copy, PartialEq)]
struct Entry(f64, usize);

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(self.1.cmp(&other.1))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

struct Lattice {
    x0: f64,
    y0: f64,
    cols: usize,
    rows: usize,
    h: Vec<f64>,
}

impl Lattice {
    fn of(ground: &Ground) -> Self {
        let [x0, y0, x1, y1] = ground.field.bounds();
        let cols = ((x1 - x0) / SPACING_M).floor() as usize;
        let rows = ((y1 - y0) / SPACING_M).floor() as usize;
        let mut h = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                let (x, y) = (
                    x0 + (c as f64 + 0.5) * SPACING_M,
                    y0 + (r as f64 + 0.5) * SPACING_M,
                );
                h.push(ground.height_at(x, y).unwrap_or(f64::INFINITY));
            }
        }
        Self {
            x0,
            y0,
            cols,
            rows,
            h,
        }
    }

    fn cell(&self, x: f64, y: f64) -> Option<usize> {
        let c = ((x - self.x0) / SPACING_M).floor();
        let r = ((y - self.y0) / SPACING_M).floor();
        (c >= 0.0 && r >= 0.0 && (c as usize) < self.cols && (r as usize) < self.rows)
            .then(|| r as usize * self.cols + c as usize)
    }

    fn centre(&self, i: usize) -> (f64, f64) {
        let (r, c) = (i / self.cols, i % self.cols);
        (
            self.x0 + (c as f64 + 0.5) * SPACING_M,
            self.y0 + (r as f64 + 0.5) * SPACING_M,
        )
    }

    /// Whether the body may stand with its centre on cell `i`.
    fn standable(&self, i: usize, ab: &Abilities) -> bool {
        let (r, c) = ((i / self.cols) as i64, (i % self.cols) as i64);
        let here = self.h[i];
        let reach = (ab.clearance_m / SPACING_M).ceil() as i64;
        let tan = ab.max_slope_deg.to_radians().tan();
        let at = |dr: i64, dc: i64| {
            let (rr, cc) = (r + dr, c + dc);
            (rr >= 0 && cc >= 0 && (rr as usize) < self.rows && (cc as usize) < self.cols)
                .then(|| self.h[rr as usize * self.cols + cc as usize])
        };
        // Slope: of the two one-sided differences over 0.2 m along each
        // axis, the gentler (a step on one side is a riser, not a slope;
        // on a ramp both sides agree).
        let grad = |a: Option<f64>, b: Option<f64>| {
            let sides = [a.map(|a| (here - a) / 0.2), b.map(|b| (b - here) / 0.2)];
            sides
                .into_iter()
                .flatten()
                .min_by(|x, y| x.abs().total_cmp(&y.abs()))
                .unwrap_or(0.0)
        };
        let (gx, gy) = (grad(at(0, -2), at(0, 2)), grad(at(-2, 0), at(2, 0)));
        if !here.is_finite() || gx.hypot(gy) > tan {
            return false;
        }
        for dr in -reach..=reach {
            for dc in -reach..=reach {
                if ((dr * dr + dc * dc) as f64).sqrt() * SPACING_M > ab.clearance_m {
                    continue;
                }
                match at(dr, dc) {
                    Some(h) if h <= here + ab.max_step_m => {}
                    _ => return false,
                }
            }
        }
        true
    }
}

/// The length of the shortest feasible path from `start` to within
/// `tolerance_m` of `goal` [m], `None` if the reference finds none.
pub fn shortest_feasible_path(
    ground: &Ground,
    start: [f64; 2],
    goal: [f64; 2],
    tolerance_m: f64,
    abilities: &Abilities,
) -> Option<f64> {
    let lattice = Lattice::of(ground);
    let from = lattice.cell(start[0], start[1])?;
    let n = lattice.h.len();
    let mut standable: Vec<Option<bool>> = vec![None; n];
    let mut dist = vec![f64::INFINITY; n];
    let mut heap = BinaryHeap::new();
    dist[from] = 0.0;
    heap.push(Entry(0.0, from));
    let cols = lattice.cols as i64;
    while let Some(Entry(d, i)) = heap.pop() {
        if d > dist[i] {
            continue;
        }
        let (x, y) = lattice.centre(i);
        if (x - goal[0]).hypot(y - goal[1]) <= tolerance_m {
            return Some(d);
        }
        let (r, c) = ((i as i64) / cols, (i as i64) % cols);
        for (dr, dc) in [
            (0, 1),
            (1, 1),
            (1, 0),
            (1, -1),
            (0, -1),
            (-1, -1),
            (-1, 0),
            (-1, 1),
        ] {
            let (rr, cc) = (r + dr, c + dc);
            if rr < 0 || cc < 0 || rr >= lattice.rows as i64 || cc >= cols {
                continue;
            }
            let j = (rr * cols + cc) as usize;
            if (lattice.h[j] - lattice.h[i]).abs() > abilities.max_step_m {
                continue;
            }
            let ok = *standable[j].get_or_insert_with(|| lattice.standable(j, abilities));
            if !ok {
                continue;
            }
            let nd = d + SPACING_M * ((dr * dr + dc * dc) as f64).sqrt();
            if nd < dist[j] {
                dist[j] = nd;
                heap.push(Entry(nd, j));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexnav_physics::ground::{Block, HeightField};

    fn flat() -> Ground {
        Ground::new(HeightField::from_fn([0.0, 0.0], [8.0, 4.0], 0.05, |_, _| 0.0).unwrap())
    }

    #[test]
    fn on_flat_ground_the_path_is_nearly_straight() {
        let l = shortest_feasible_path(&flat(), [1.0, 2.0], [7.0, 2.0], 0.3, &Abilities::default())
            .unwrap();
        assert!(l > 5.6 && l < 5.8, "{l}");
    }

    #[test]
    fn a_wall_is_walked_round_and_a_closed_one_has_no_path() {
        let mut g = flat();
        g.blocks.push(Block::aabb([3.9, 0.0, 0.0], [4.1, 3.0, 1.0]));
        let ab = Abilities::default();
        let l = shortest_feasible_path(&g, [1.0, 1.0], [7.0, 1.0], 0.3, &ab).unwrap();
        assert!(l > 7.0, "{l}");
        g.blocks.push(Block::aabb([3.9, 3.0, 0.0], [4.1, 4.0, 1.0]));
        assert_eq!(
            shortest_feasible_path(&g, [1.0, 1.0], [7.0, 1.0], 0.3, &ab),
            None
        );
        // A slope within the robot's ability is walked; a 35 deg ramp is not.
        let ramp = |deg: f64| {
            let tan = deg.to_radians().tan();
            Ground::new(
                HeightField::from_fn([0.0, 0.0], [8.0, 4.0], 0.05, move |x, _| {
                    (x - 3.0).clamp(0.0, 2.0) * tan
                })
                .unwrap(),
            )
        };
        assert!(shortest_feasible_path(&ramp(15.0), [1.0, 2.0], [7.0, 2.0], 0.3, &ab).is_some());
        assert_eq!(
            shortest_feasible_path(&ramp(35.0), [1.0, 2.0], [7.0, 2.0], 0.3, &ab),
            None
        );
        // A riser within reach is climbed; one beyond it is not.
        let mut g = flat();
        g.blocks
            .push(Block::aabb([4.0, 0.0, -0.5], [8.0, 4.0, 0.2]));
        assert!(shortest_feasible_path(&g, [1.0, 2.0], [7.0, 2.0], 0.3, &ab).is_some());
        let mut g = flat();
        g.blocks
            .push(Block::aabb([4.0, 0.0, -0.5], [8.0, 4.0, 0.35]));
        assert_eq!(
            shortest_feasible_path(&g, [1.0, 2.0], [7.0, 2.0], 0.3, &ab),
            None
        );
    }
}
