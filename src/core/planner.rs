//! Planning on one map: validate the request, run value iteration, roll out the
//! path. Failures are named as Nav2's planners name them.

use thiserror::Error;

use super::grid::Cell;
use super::kernels::Kernels;
use super::path::{rollout, Path, RolloutError};
use super::value_iteration::{value_iteration, ValueMap, ViOptions};

/// Why no plan came out (Nav2's planner error codes, in spirit).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    /// The start is not inside the grid.
    #[error("start {cell} is outside the {rows} x {cols} grid")]
    StartOutsideGrid {
        /// The start.
        cell: Cell,
        /// Grid rows.
        rows: usize,
        /// Grid columns.
        cols: usize,
    },
    /// The goal is not inside the grid.
    #[error("goal {cell} is outside the {rows} x {cols} grid")]
    GoalOutsideGrid {
        /// The goal.
        cell: Cell,
        /// Grid rows.
        rows: usize,
        /// Grid columns.
        cols: usize,
    },
    /// The start has no ground (a wall, a hole or unknown).
    #[error("start {0} is occupied (no ground there)")]
    StartOccupied(Cell),
    /// The goal has no ground.
    #[error("goal {0} is occupied (no ground there)")]
    GoalOccupied(Cell),
    /// Value iteration found no way from the start to the goal.
    #[error("no path from {start} to {goal}")]
    NoPath {
        /// The start.
        start: Cell,
        /// The goal.
        goal: Cell,
    },
    /// The policy could not be followed to the goal.
    #[error("path rollout failed: {0}")]
    Rollout(#[from] RolloutError),
}

/// A plan: the value map and policy over the whole grid, and the path.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Values and policy everywhere.
    pub value_map: ValueMap,
    /// The path from the start.
    pub path: Path,
}

/// Checks that `start` and `goal` are states of `kernels`.
pub fn check_request(kernels: &Kernels, start: Cell, goal: Cell) -> Result<(), PlanError> {
    let (rows, cols) = (kernels.rows, kernels.cols);
    if start.row >= rows || start.col >= cols {
        return Err(PlanError::StartOutsideGrid { cell: start, rows, cols });
    }
    if goal.row >= rows || goal.col >= cols {
        return Err(PlanError::GoalOutsideGrid { cell: goal, rows, cols });
    }
    if !kernels.is_state(start) {
        return Err(PlanError::StartOccupied(start));
    }
    if !kernels.is_state(goal) {
        return Err(PlanError::GoalOccupied(goal));
    }
    Ok(())
}

/// Plans from `start` to `goal` over `kernels`.
pub fn plan(
    kernels: &Kernels,
    start: Cell,
    goal: Cell,
    options: ViOptions,
    warm_start: Option<&super::grid::Grid<f32>>,
) -> Result<Plan, PlanError> {
    check_request(kernels, start, goal)?;
    let value_map = value_iteration(kernels, goal, options, warm_start);
    if !value_map.reaches_goal(start) && start != goal {
        return Err(PlanError::NoPath { start, goal });
    }
    let path = rollout(kernels, &value_map, start, goal)?;
    Ok(Plan { value_map, path })
}
