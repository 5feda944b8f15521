//! Ground truth: Dijkstra backward from the goal over the
//! environment's true dynamics, with exactly the planner's transition rules.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::env::Dynamics;
use super::grid::{Cell, Grid, HeightMap};

/// Cost-to-go of every cell under the true dynamics (`INFINITY` = no way to the
/// goal). With slip, a move's expected cost is `cost / (1 - slip)`.
pub fn distances(map: &HeightMap, dynamics: &Dynamics, goal: Cell) -> Grid<f64> {
    let mut dist = Grid::filled(map.rows(), map.cols(), f64::INFINITY);
    if !super::grid::has_ground(map, goal) {
        return dist;
    }
    let scale = 1.0 / (1.0 - dynamics.slip.clamp(0.0, 0.999) as f64);
    // Reverse moves: s reaches u by action a iff s = u - offset(a) and a succeeds at s.
    let reverse: Vec<(i32, i32, usize, f64)> = dynamics
        .actions
        .actions
        .iter()
        .enumerate()
        .map(|(a, act)| (-act.drow, -act.dcol, a, act.cost as f64 * scale))
        .collect();
    dist[goal] = 0.0;
    let mut heap = BinaryHeap::new();
    heap.push(Item(0.0, goal));
    while let Some(Item(d, u)) = heap.pop() {
        if d > dist[u] {
            continue;
        }
        for &(dr, dc, a, cost) in &reverse {
            let Some(s) = u.offset(dr, dc, map.rows(), map.cols()) else {
                continue;
            };
            if !dynamics.succeeds(map, s, a) {
                continue;
            }
            let nd = d + cost;
            if nd < dist[s] {
                dist[s] = nd;
                heap.push(Item(nd, s));
            }
        }
    }
    dist
}

/// The actions that are optimal at `cell` (all of them within `1e-9` of the best).
pub fn optimal_actions(
    map: &HeightMap,
    dynamics: &Dynamics,
    dist: &Grid<f64>,
    cell: Cell,
) -> Vec<usize> {
    let scale = 1.0 / (1.0 - dynamics.slip.clamp(0.0, 0.999) as f64);
    let here = dist[cell];
    if !here.is_finite() || here == 0.0 {
        return Vec::new();
    }
    (0..dynamics.actions.len())
        .filter(|&a| {
            let to = dynamics.step(map, cell, a);
            to != cell
                && (dynamics.actions.actions[a].cost as f64 * scale + dist[to] - here).abs() < 1e-9
        })
        .collect()
}

/// A heap entry, smallest cost first (ties: smallest item first).
#[derive(Clone, Copy, PartialEq)]
pub(crate) struct Item<T>(pub(crate) f64, pub(crate) T);
impl<T: PartialEq + Ord> Eq for Item<T> {}
impl<T: PartialEq + Ord> PartialOrd for Item<T> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl<T: PartialEq + Ord> Ord for Item<T> {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .0
            .total_cmp(&self.0)
            .then_with(|| other.1.cmp(&self.1))
    }
}
