//! Following a policy from a start cell: the planned path, with loop and
//! dead-end detection.

use serde::Serialize;

use super::grid::Cell;
use super::kernels::Kernels;
use super::value_iteration::ValueMap;

/// A planned path: cells from start to goal and the action taken at each.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Path {
    /// Cells visited, start first, goal last.
    pub cells: Vec<Cell>,
    /// `actions[i]` leads from `cells[i]` to `cells[i + 1]`.
    pub actions: Vec<usize>,
}

/// Why a rollout did not reach the goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum RolloutError {
    /// The policy has no action at a cell (no way to the goal from there).
    #[error("dead end at {0}: no way to the goal from there")]
    DeadEnd(Cell),
    /// The policy's most likely outcome is to stay put.
    #[error("stuck at {0}: the chosen action most likely fails")]
    Stuck(Cell),
    /// The policy revisits a cell.
    #[error("loop at {0}")]
    Loop(Cell),
}

/// Follows the argmax policy from `start`, taking each action's most likely
/// outcome under the kernels, until the goal.
pub fn rollout(
    kernels: &Kernels,
    values: &ValueMap,
    start: Cell,
    goal: Cell,
) -> Result<Path, RolloutError> {
    let mut cells = vec![start];
    let mut actions = Vec::new();
    let mut visited = vec![false; kernels.rows * kernels.cols];
    let mut cur = start;
    visited[cur.row * kernels.cols + cur.col] = true;
    while cur != goal {
        let a = values.policy[cur];
        if a < 0 {
            return Err(RolloutError::DeadEnd(cur));
        }
        let a = a as usize;
        let next = super::most_likely(
            kernels
                .outcomes(cur, a)
                .into_iter()
                .filter(|&(c, _)| c == cur || kernels.is_state(c)),
        )
        .unwrap_or(cur);
        if next == cur {
            return Err(RolloutError::Stuck(cur));
        }
        let i = next.row * kernels.cols + next.col;
        if visited[i] {
            return Err(RolloutError::Loop(next));
        }
        visited[i] = true;
        actions.push(a);
        cells.push(next);
        cur = next;
    }
    Ok(Path { cells, actions })
}
