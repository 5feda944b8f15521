//! Environments with ground-truth dynamics: the labels for training and the
//! reference for scoring. Every environment is a height map (NaN = no ground)
//! plus an action set; a move succeeds iff its destination is inside the map,
//! has ground, and the height difference is within the action's climb limit.
//! Otherwise the agent stays where it is.

pub mod hexapod;
pub mod maze;
pub mod terrain;

use super::actions::{ActionSet, Mechanism};
use super::grid::{Cell, HeightMap};

/// Height differences within this of a climb limit count as climbable: heights
/// recorded in centimetres put many steps exactly at a limit, and f32
/// subtraction would otherwise decide them by rounding.
pub const CLIMB_TOLERANCE_M: f32 = 1e-5;

/// Ground-truth dynamics of one environment.
#[derive(Debug, Clone, PartialEq)]
pub struct Dynamics {
    /// The actions and their climb limits and costs.
    pub actions: ActionSet,
    /// Probability that a feasible move fails and the agent stays (0 = none).
    pub slip: f32,
}

impl Dynamics {
    /// Maze dynamics (GPPN): a move succeeds iff the destination is inside and free.
    pub fn maze(mechanism: Mechanism) -> Self {
        let actions = match mechanism {
            Mechanism::News => ActionSet::news(),
            _ => ActionSet::moore(),
        };
        Self { actions, slip: 0.0 }
    }

    /// Terrain dynamics: 8 Moore moves, one climb limit, unit cost.
    pub fn terrain(max_climb_m: f32) -> Self {
        Self {
            actions: ActionSet::moore_with_climb(max_climb_m),
            slip: 0.0,
        }
    }

    /// The hexapod: 8 directions x 3 gaits with per-gait climb limits and a cost
    /// in tripod cycles; `slip` is the chance a feasible cycle fails.
    pub fn hexapod(resolution_m: f32, slip: f32) -> Self {
        Self {
            actions: ActionSet::hexapod(resolution_m),
            slip,
        }
    }

    /// True if action `a` from `from` reaches its destination (ignoring slip).
    pub fn succeeds(&self, map: &HeightMap, from: Cell, a: usize) -> bool {
        let act = &self.actions.actions[a];
        let Some(to) = from.offset(act.drow, act.dcol, map.rows(), map.cols()) else {
            return false;
        };
        let (h0, h1) = (map[from], map[to]);
        h0.is_finite() && h1.is_finite() && (h1 - h0).abs() <= act.max_climb_m + CLIMB_TOLERANCE_M
    }

    /// Where action `a` from `from` ends when it does not slip.
    pub fn step(&self, map: &HeightMap, from: Cell, a: usize) -> Cell {
        if self.succeeds(map, from, a) {
            let act = &self.actions.actions[a];
            Cell::new(
                (from.row as i64 + act.drow as i64) as usize,
                (from.col as i64 + act.dcol as i64) as usize,
            )
        } else {
            from
        }
    }

    /// The true next-state distribution of action `a` at `from`, as
    /// `(destination, probability)` pairs (one or two entries).
    pub fn transition(&self, map: &HeightMap, from: Cell, a: usize) -> Vec<(Cell, f32)> {
        let to = self.step(map, from, a);
        if to == from || self.slip <= 0.0 {
            vec![(to, 1.0)]
        } else {
            vec![(to, 1.0 - self.slip), (from, self.slip)]
        }
    }

    /// The move's height change on `map` (destination minus start) [m];
    /// `None` when the destination is outside or either cell has no ground.
    pub fn climb(&self, map: &HeightMap, from: Cell, a: usize) -> Option<f32> {
        let act = &self.actions.actions[a];
        let to = from.offset(act.drow, act.dcol, map.rows(), map.cols())?;
        let dh = map[to] - map[from];
        dh.is_finite().then_some(dh)
    }

    /// How far the move's height difference is from the action's climb limit,
    /// relative to the limit (0 = exactly at the limit; used by the curriculum).
    /// `None` when the destination is outside or has no ground.
    pub fn margin(&self, map: &HeightMap, from: Cell, a: usize) -> Option<f32> {
        let act = &self.actions.actions[a];
        if !act.max_climb_m.is_finite() {
            return None;
        }
        let to = from.offset(act.drow, act.dcol, map.rows(), map.cols())?;
        let dh = (map[to] - map[from]).abs();
        dh.is_finite()
            .then(|| (dh - act.max_climb_m).abs() / act.max_climb_m)
    }
}
