//! Planning on one map: validate the request, run value iteration, roll out the
//! path. Failures are named as Nav2's planners name them.

use super::grid::Cell;
use super::kernels::Kernels;
use super::path::{rollout, Path};
use super::value_iteration::{value_iteration_until, ValueMap, ViOptions};
use super::CoreError;

/// A plan: the value map and policy over the whole grid, and the path.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Values and policy everywhere.
    pub value_map: ValueMap,
    /// The path from the start.
    pub path: Path,
}

/// Checks that `start` and `goal` are states of `kernels`.
pub fn check_request(kernels: &Kernels, start: Cell, goal: Cell) -> Result<(), CoreError> {
    let (rows, cols) = (kernels.rows, kernels.cols);
    if start.row >= rows || start.col >= cols {
        return Err(CoreError::StartOutsideGrid {
            cell: start,
            rows,
            cols,
        });
    }
    if goal.row >= rows || goal.col >= cols {
        return Err(CoreError::GoalOutsideGrid {
            cell: goal,
            rows,
            cols,
        });
    }
    if !kernels.is_state(start) {
        return Err(CoreError::StartOccupied(start));
    }
    if !kernels.is_state(goal) {
        return Err(CoreError::GoalOccupied(goal));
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
) -> Result<Plan, CoreError> {
    plan_until(kernels, start, goal, options, warm_start, &|| false)
}

/// [`plan`] with a cancel check: `CoreError::Cancelled` once `stop` says
/// true during value iteration.
pub fn plan_until(
    kernels: &Kernels,
    start: Cell,
    goal: Cell,
    options: ViOptions,
    warm_start: Option<&super::grid::Grid<f32>>,
    stop: &dyn Fn() -> bool,
) -> Result<Plan, CoreError> {
    check_request(kernels, start, goal)?;
    let value_map = value_iteration_until(kernels, goal, options, warm_start, stop)
        .ok_or(CoreError::Cancelled)?;
    if !value_map.reaches_goal(start) && start != goal {
        return Err(CoreError::NoPath { start, goal });
    }
    let path = rollout(kernels, &value_map, start, goal)?;
    Ok(Plan { value_map, path })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actions::Mechanism;
    use crate::env::{maze, Dynamics};

    /// Plans on an ASCII maze (`#` wall, `S` start, `G` goal) with exact
    /// kernels and renders the path with `*`.
    fn check(text: &str, mechanism: Mechanism, expect: &str) {
        let (mz, start) = maze::from_ascii(text).expect("valid ASCII maze");
        let kernels = Kernels::from_dynamics(&mz.heights(), &Dynamics::maze(mechanism));
        let plan = plan(
            &kernels,
            start.expect("an S"),
            mz.goal,
            ViOptions::default(),
            None,
        )
        .expect("a plan");
        let mut rows: Vec<Vec<char>> = text
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .map(|l| l.chars().collect())
            .collect();
        for c in &plan.path.cells[1..plan.path.cells.len() - 1] {
            rows[c.row][c.col] = '*';
        }
        let got: Vec<String> = rows.into_iter().map(|r| r.into_iter().collect()).collect();
        let want: Vec<&str> = expect
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect();
        assert_eq!(got, want, "\n{}", got.join("\n"));
    }

    #[test]
    fn news_path_goes_around_the_wall() {
        check(
            "
            #######
            #S#...#
            #.#.#.#
            #...#G#
            #######",
            Mechanism::News,
            "
            #######
            #S#***#
            #*#*#*#
            #***#G#
            #######",
        );
    }

    #[test]
    fn moore_cuts_the_corner_news_cannot() {
        check(
            "
            #####
            #S###
            ##.G#
            #####",
            Mechanism::Moore,
            "
            #####
            #S###
            ##*G#
            #####",
        );
    }

    #[test]
    fn occupied_and_outside_requests_are_named() {
        let (mz, _) = maze::from_ascii("####\n#SG#\n####").unwrap();
        let k = Kernels::from_dynamics(&mz.heights(), &Dynamics::maze(Mechanism::News));
        let o = ViOptions::default();
        assert_eq!(
            plan(&k, Cell::new(0, 0), mz.goal, o, None).unwrap_err(),
            CoreError::StartOccupied(Cell::new(0, 0))
        );
        assert!(matches!(
            plan(&k, Cell::new(1, 1), Cell::new(9, 9), o, None).unwrap_err(),
            CoreError::GoalOutsideGrid { .. }
        ));
    }
}
