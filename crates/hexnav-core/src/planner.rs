//! Planning on one map: validate the request, run value iteration, roll out the
//! path. Failures are named as Nav2's planners name them.

use std::collections::BinaryHeap;

use super::dijkstra::Item;
use super::grid::{Cell, Grid};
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

/// Plans from `start` to `goal` as a classical grid planner does (Nav2's
/// NavFn: Dijkstra backward from the goal), over the moves `kernels` make
/// surely (an action whose most likely outcome other than staying, as
/// [`rollout`] follows it, has probability 1/2 or more), each at
/// `cost(cell, action, target)` (positive; infinite = never).
/// The value map holds `goal_reward` minus the cost to go, and the policy
/// the cheapest action, everywhere the goal can be reached from.
pub fn plan_shortest(
    kernels: &Kernels,
    start: Cell,
    goal: Cell,
    goal_reward: f32,
    cost: &dyn Fn(Cell, usize, Cell) -> f32,
) -> Result<Plan, CoreError> {
    check_request(kernels, start, goal)?;
    let dist = backward_costs(kernels, goal, cost);
    let (rows, cols) = (kernels.rows, kernels.cols);
    let worst = dist
        .iter()
        .map(|d| d.0)
        .filter(|d| d.is_finite())
        .fold(0.0f64, f64::max);
    let floor = goal_reward - (worst as f32 * 2.0 + 10.0);
    let mut values = Grid::filled(rows, cols, floor);
    let mut policy = Grid::filled(rows, cols, -1i8);
    for (i, &(d, a)) in dist.iter().enumerate() {
        if d.is_finite() {
            let c = Cell::new(i / cols, i % cols);
            values[c] = goal_reward - d as f32;
            policy[c] = a;
        }
    }
    let value_map = ValueMap {
        values,
        policy,
        floor,
        iterations: 1,
        backups: dist.iter().filter(|d| d.0.is_finite()).count(),
        converged: true,
    };
    if !value_map.reaches_goal(start) && start != goal {
        return Err(CoreError::NoPath { start, goal });
    }
    let path = rollout(kernels, &value_map, start, goal)?;
    Ok(Plan { value_map, path })
}

/// The sure move of action `a` from `c`: the outcome [`rollout`] would
/// follow (the most likely other state), when it has probability 1/2 or
/// more.
fn sure_move(kernels: &Kernels, c: Cell, a: usize) -> Option<Cell> {
    let (to, p) = crate::most_likely(
        kernels
            .outcomes(c, a)
            .into_iter()
            .filter(|&(to, _)| to != c && kernels.is_state(to))
            .map(|(to, p)| ((to, p), p)),
    )?;
    (p >= 0.5).then_some(to)
}

/// Cost to go and the cheapest action (-1 at the goal and where there is
/// none) of every cell, row-major.
fn backward_costs(
    kernels: &Kernels,
    goal: Cell,
    cost: &dyn Fn(Cell, usize, Cell) -> f32,
) -> Vec<(f64, i8)> {
    let (rows, cols) = (kernels.rows, kernels.cols);
    // Reverse edges, grouped by their target: (from, action, cost).
    let mut edges: Vec<(u32, u32, u8, f32)> = Vec::new();
    for i in 0..rows * cols {
        let c = Cell::new(i / cols, i % cols);
        if !kernels.is_state(c) {
            continue;
        }
        for a in 0..kernels.num_actions {
            let Some(to) = sure_move(kernels, c, a) else {
                continue;
            };
            let w = cost(c, a, to);
            if w.is_finite() && w > 0.0 {
                edges.push(((to.row * cols + to.col) as u32, i as u32, a as u8, w));
            }
        }
    }
    edges.sort_unstable_by_key(|e| e.0);
    let mut start = vec![0usize; rows * cols + 1];
    for e in &edges {
        start[e.0 as usize + 1] += 1;
    }
    for i in 0..rows * cols {
        start[i + 1] += start[i];
    }
    let mut dist = vec![(f64::INFINITY, -1i8); rows * cols];
    let g = goal.row * cols + goal.col;
    dist[g].0 = 0.0;
    let mut heap = BinaryHeap::new();
    heap.push(Item(0.0, g));
    while let Some(Item(d, u)) = heap.pop() {
        if d > dist[u].0 {
            continue;
        }
        for &(_, from, a, w) in &edges[start[u]..start[u + 1]] {
            let nd = d + w as f64;
            let s = from as usize;
            if nd < dist[s].0 {
                dist[s] = (nd, a as i8);
                heap.push(Item(nd, s));
            }
        }
    }
    dist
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

    /// On hexapod terrain with exact kernels, the classical planner's cost
    /// to go is the ground truth's (Dijkstra over the true dynamics), and
    /// its path walks the cheapest actions to the goal.
    #[test]
    fn the_shortest_path_planner_costs_what_the_ground_truth_does() {
        use crate::env::hexapod::generate;
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let t = generate(24, &mut rng);
        let dynamics = Dynamics::hexapod(0.2, 0.0);
        let k = Kernels::from_dynamics(&t.heights, &dynamics);
        let truth = crate::dijkstra::distances(&t.heights, &dynamics, t.goal);
        let unit = |_: Cell, a: usize, _: Cell| dynamics.actions.actions[a].cost;
        let start = (0..t.heights.len())
            .map(|i| t.heights.cell(i))
            .filter(|&c| truth[c].is_finite() && c != t.goal)
            .max_by(|a, b| truth[*a].total_cmp(&truth[*b]))
            .expect("a cell that reaches the goal");
        let p = plan_shortest(&k, start, t.goal, 10.0, &unit).expect("a plan");
        let mut checked = 0;
        for i in 0..t.heights.len() {
            let c = t.heights.cell(i);
            assert_eq!(
                p.value_map.reaches_goal(c) || c == t.goal,
                truth[c].is_finite(),
                "{c:?}"
            );
            if truth[c].is_finite() {
                let got = 10.0 - p.value_map.values[c] as f64;
                assert!(
                    (got - truth[c]).abs() < 1e-3,
                    "{c:?}: {got} vs {}",
                    truth[c]
                );
                checked += 1;
            }
        }
        assert!(checked > 100);
        let walked: f64 = p
            .path
            .actions
            .iter()
            .map(|&a| unit(start, a, start) as f64)
            .sum();
        assert!(
            (walked - truth[start]).abs() < 1e-3,
            "{walked} vs {}",
            truth[start]
        );
        assert_eq!(p.path.cells.last(), Some(&t.goal));
    }

    /// A cell made dear is walked around when a way round is cheaper, and
    /// walked through when not.
    #[test]
    fn a_dear_cell_is_walked_around() {
        let (mz, start) = maze::from_ascii("#####\n#...#\n#S.G#\n#####").unwrap();
        let k = Kernels::from_dynamics(&mz.heights(), &Dynamics::maze(Mechanism::News));
        let start = start.unwrap();
        let dear = Cell::new(2, 2);
        let cost = |price: f32| {
            move |_: Cell, _: usize, to: Cell| {
                if to == dear {
                    price
                } else {
                    1.0
                }
            }
        };
        let through = plan_shortest(&k, start, mz.goal, 10.0, &cost(1.5)).unwrap();
        assert!(through.path.cells.contains(&dear));
        let round = plan_shortest(&k, start, mz.goal, 10.0, &cost(5.0)).unwrap();
        assert!(!round.path.cells.contains(&dear));
        assert_eq!(round.path.cells.len(), 5);
        assert!(matches!(
            plan_shortest(&k, start, mz.goal, 10.0, &|_, _, _| f32::INFINITY),
            Err(CoreError::NoPath { .. })
        ));
    }
}
