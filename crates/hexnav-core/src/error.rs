//! The core's one error type: weights that do not load or fit, and plans that
//! do not come out (named as Nav2's planners name their failures).

use thiserror::Error;

use crate::grid::Cell;

/// Why a core operation failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CoreError {
    /// The file is not a safetensors file.
    #[error("not a safetensors weight file: {0}")]
    WeightFormat(String),
    /// A required weight metadata key is missing or malformed.
    #[error("weight metadata: {key}: {problem}")]
    WeightMetadata {
        /// The key.
        key: String,
        /// What is wrong.
        problem: String,
    },
    /// A weight tensor is missing or has the wrong shape.
    #[error("weight tensor {name}: {problem}")]
    WeightTensor {
        /// Tensor name.
        name: String,
        /// What is wrong.
        problem: String,
    },
    /// The weights were trained for something else.
    #[error("weights were trained for {what} = {found}, but this run needs {expected}")]
    WeightMismatch {
        /// Which property.
        what: &'static str,
        /// What the file says.
        found: String,
        /// What is needed.
        expected: String,
    },
    /// The request was cancelled (a newer one replaced it) before it finished.
    #[error("planning was cancelled")]
    Cancelled,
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
    /// Following the policy: it has no action at a cell.
    #[error("path rollout failed: dead end at {0}: no way to the goal from there")]
    DeadEnd(Cell),
    /// Following the policy: its action never moves from there.
    #[error("path rollout failed: stuck at {0}: the chosen action never moves")]
    Stuck(Cell),
    /// Following the policy: it revisits a cell.
    #[error("path rollout failed: loop at {0}")]
    Loop(Cell),
}

impl CoreError {
    /// Whether the error is about weights (loading them, or their fit to the
    /// run) rather than about a plan.
    pub fn is_weights(&self) -> bool {
        matches!(
            self,
            CoreError::WeightFormat(_)
                | CoreError::WeightMetadata { .. }
                | CoreError::WeightTensor { .. }
                | CoreError::WeightMismatch { .. }
        )
    }
}
