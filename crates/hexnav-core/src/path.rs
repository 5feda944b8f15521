//! Following a policy from a start cell: the planned path, with loop and
//! dead-end detection.

use serde::Serialize;

use crate::CoreError;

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

/// Follows the argmax policy from `start`, taking each action's most likely
/// outcome under the kernels other than staying put (an action that may
/// fail is tried again until it moves: value iteration priced that in),
/// until the goal.
pub fn rollout(
    kernels: &Kernels,
    values: &ValueMap,
    start: Cell,
    goal: Cell,
) -> Result<Path, CoreError> {
    let mut cells = vec![start];
    let mut actions = Vec::new();
    let mut visited = vec![false; kernels.rows * kernels.cols];
    let mut cur = start;
    visited[cur.row * kernels.cols + cur.col] = true;
    while cur != goal {
        let a = values.policy[cur];
        if a < 0 {
            return Err(CoreError::DeadEnd(cur));
        }
        let a = a as usize;
        let next = super::most_likely(
            kernels
                .outcomes(cur, a)
                .into_iter()
                .filter(|&(c, _)| c != cur && kernels.is_state(c)),
        )
        .unwrap_or(cur);
        if next == cur {
            return Err(CoreError::Stuck(cur));
        }
        let i = next.row * kernels.cols + next.col;
        if visited[i] {
            return Err(CoreError::Loop(next));
        }
        visited[i] = true;
        actions.push(a);
        cells.push(next);
        cur = next;
    }
    Ok(Path { cells, actions })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actions::Mechanism;
    use crate::env::{maze, Dynamics};
    use crate::planner::plan;
    use crate::value_iteration::ViOptions;

    /// A corridor whose every step moves with probability 0.4 (and slips
    /// in place otherwise): the path still leads along it to the goal,
    /// where taking the most likely outcome, staying, would call it stuck.
    #[test]
    fn an_action_that_may_fail_is_followed_where_it_moves() {
        let (mz, _) = maze::from_ascii("S....G\n").unwrap();
        let mut dynamics = Dynamics::maze(Mechanism::News);
        dynamics.slip = 0.6;
        let k = Kernels::from_dynamics(&mz.heights(), &dynamics);
        let east = dynamics
            .actions
            .actions
            .iter()
            .position(|a| (a.drow, a.dcol) == (0, 1))
            .unwrap();
        let mut outcomes = k.outcomes(Cell::new(0, 0), east);
        outcomes.sort_by(|a, b| a.1.total_cmp(&b.1));
        assert_eq!(outcomes.len(), 2);
        assert_eq!(outcomes[1].0, Cell::new(0, 0), "staying is the most likely");
        let p = plan(
            &k,
            Cell::new(0, 0),
            Cell::new(0, 5),
            ViOptions::default(),
            None,
        )
        .unwrap();
        let cells: Vec<Cell> = (0..6).map(|c| Cell::new(0, c)).collect();
        assert_eq!(p.path.cells, cells);
        assert!(p.path.actions.iter().all(|&a| a == east));
    }
}
