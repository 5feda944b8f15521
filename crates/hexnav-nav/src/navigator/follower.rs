//! The follower: as the robot moves, the current policy gives the path from
//! its cell without replanning.

use super::*;

impl Navigator {
    /// The robot moved to another cell: follow the existing policy from it.
    pub(super) fn follow(&mut self, now_ns: u64, robot: &Isometry3<f64>, out: &mut Vec<Output>) {
        let (Some(grid), Some(plan)) = (self.grid.as_ref(), self.plan.as_ref()) else {
            return;
        };
        if grid.origin() != plan.origin {
            self.dirty = true; // the window moved: the next step replans
            return;
        }
        let Some(cell) = self.robot_cell(robot) else {
            return;
        };
        if plan.path_cells.first() == Some(&cell) {
            return;
        }
        let rolled = if plan.kernels.is_state(cell) {
            hexnav_core::path::rollout(&plan.kernels, &plan.value_map, cell, plan.goal_cell).ok()
        } else {
            None
        };
        match (rolled, self.plan.take()) {
            (Some(path), Some(mut plan)) => {
                plan.path_cells = path.cells;
                plan.path_actions = path.actions;
                self.counters.follows += 1;
                self.publish_plan(now_ns, &plan, robot, 0.0, 0, false, out);
                self.plan = Some(plan);
            }
            (_, plan) => {
                self.plan = plan;
                self.dirty = true; // off the policy: replan on the next step
            }
        }
    }

    /// The robot's cell: the one its base is in, except that the current
    /// path's first cell is kept while the base is within
    /// `planner.cell_hysteresis_m` outside it and in a cell off the path
    /// (progress into the path's next cells is taken at once).
    pub(super) fn robot_cell(&self, robot: &Isometry3<f64>) -> Option<Cell> {
        let grid = self.grid.as_ref()?;
        let v = robot.translation.vector;
        let cell = grid.cell_of(v.x, v.y)?;
        let margin = self.params.planner.cell_hysteresis_m;
        let Some(plan) = self.plan.as_ref().filter(|p| p.origin == grid.origin()) else {
            return Some(cell);
        };
        let Some(&held) = plan.path_cells.first() else {
            return Some(cell);
        };
        if margin <= 0.0 || held == cell || plan.path_cells.contains(&cell) {
            return Some(cell);
        }
        let (x, y) = grid.cell_centre(held);
        let half = 0.5 * grid.resolution() + margin;
        let inside = (v.x - x).abs() <= half && (v.y - y).abs() <= half;
        Some(if inside { held } else { cell })
    }
}
