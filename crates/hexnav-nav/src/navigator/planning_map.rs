//! The planning map: the height grid as the planner sees it — the robot's
//! cell at the ground under the base, fills near the robot, the goal's cell
//! (clipped to the window) — and the conversions between window and global
//! cells that let memories outlive a shift of the window.

use super::*;

/// The global index (x, y) of `cell` in a window whose cell (0, 0) is
/// global `origin`.
pub(super) fn global_cell(origin: (i64, i64), cell: Cell) -> (i64, i64) {
    (origin.0 + cell.col as i64, origin.1 + cell.row as i64)
}

/// The cell of global `(gx, gy)` in a `rows x cols` window whose cell
/// (0, 0) is global `origin`, if inside it.
pub(super) fn window_cell(
    origin: (i64, i64),
    (gx, gy): (i64, i64),
    rows: usize,
    cols: usize,
) -> Option<Cell> {
    let (c, r) = (gx - origin.0, gy - origin.1);
    (c >= 0 && r >= 0 && (c as usize) < cols && (r as usize) < rows)
        .then(|| Cell::new(r as usize, c as usize))
}

/// The last plan's values as a warm start for a plan toward the same goal
/// cell (in global cells) after the window moved to `origin`: shifted by
/// the move, NaN (= start from the floor) where the window is new.
pub(super) fn shifted_values(
    old: &hexnav_core::grid::Grid<f32>,
    last_goal: Cell,
    last_origin: (i64, i64),
    goal_cell: Cell,
    origin: (i64, i64),
) -> Option<hexnav_core::grid::Grid<f32>> {
    let global = |c: Cell, o: (i64, i64)| (c.col as i64 + o.0, c.row as i64 + o.1);
    if global(last_goal, last_origin) != global(goal_cell, origin) {
        return None;
    }
    let (dc, dr) = (origin.0 - last_origin.0, origin.1 - last_origin.1);
    if (dc, dr) == (0, 0) {
        return Some(old.clone());
    }
    let (rows, cols) = (old.rows(), old.cols());
    let mut w = hexnav_core::grid::Grid::filled(rows, cols, f32::NAN);
    for r in 0..rows {
        let or = r as i64 + dr;
        if or < 0 || or >= rows as i64 {
            continue;
        }
        for c in 0..cols {
            let oc = c as i64 + dc;
            if oc >= 0 && oc < cols as i64 {
                w[Cell::new(r, c)] = old[Cell::new(or as usize, oc as usize)];
            }
        }
    }
    Some(w)
}

impl Navigator {
    /// The robot's cell. The body filter leaves the cells under the robot
    /// empty (the lidar never sees there), so its cell, and without
    /// `planner.allow_unknown` the unknown cells of the body's footprint,
    /// get the height of the ground under the base (the own cell once any
    /// cell of the window is known, the footprint once any cell around the
    /// robot is). A height of the robot's own cell further from
    /// the ground under the base than the highest step climbs is wrong (the
    /// robot stands there): a wall's face smeared into the cell by drift,
    /// seen from a cell boundary the base never stood well inside. It too
    /// takes the ground under the base.
    pub(super) fn start_cell(&self, map: &mut HeightMap, robot: &Isometry3<f64>) -> Option<Cell> {
        let grid = self.grid.as_ref()?;
        let v = robot.translation.vector;
        let cell = self.robot_cell(robot)?;
        let b = self.params.filters.body_box_m;
        let reach = [b[0], b[1], b[2], b[3]]
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let foot = (reach / grid.resolution()).ceil() as i32;
        let mut any_known = false;
        for radius in 1..=foot + 3 {
            let mut n = 0;
            for dr in -radius..=radius {
                for dc in -radius..=radius {
                    if dr.abs().max(dc.abs()) != radius {
                        continue;
                    }
                    if let Some(c) = cell.offset(dr, dc, map.rows(), map.cols()) {
                        if map[c].is_finite() {
                            n += 1;
                        }
                    }
                }
            }
            if n > 0 {
                any_known = true;
                break;
            }
        }
        // Nothing seen near the robot: the lidar's blind ring around the
        // body can be wider than the search. Once the window holds any
        // ground, the robot's own cell takes the ground under its base (it
        // stands there, as elevation_mapping initialises the cells under a
        // legged robot's feet); before, there is nothing to plan over.
        if !map[cell].is_finite() && !any_known && !map.as_slice().iter().any(|h| h.is_finite()) {
            return None;
        }
        let ground = self.ground_under(robot);
        if !map[cell].is_finite() {
            map[cell] = ground;
        }
        let far_off = (map[cell] - ground).abs() > self.actions.max_climb() + CLIMB_TOLERANCE_M;
        if self.params.planner.reset_start_ground && far_off {
            map[cell] = ground;
        }
        if any_known {
            // The feet stand on the ground under the base; the cells around
            // may be a corridor's walls.
            for dr in -foot..=foot {
                for dc in -foot..=foot {
                    if let Some(c) = cell.offset(dr, dc, map.rows(), map.cols()) {
                        let (x, y) = grid.cell_centre(c);
                        let local = robot.inverse() * nalgebra::Point3::new(x, y, v.z);
                        let inside = local.x >= b[0]
                            && local.x <= b[1]
                            && local.y >= b[2]
                            && local.y <= b[3];
                        // With `allow_unknown` only the robot's own cell:
                        // its neighbours stay unknown (the robot may stand
                        // on a bump), crossed on the high step.
                        let fill = c == cell || (inside && !self.params.planner.allow_unknown);
                        if fill && !map[c].is_finite() {
                            map[c] = ground;
                        }
                    }
                }
            }
        }
        Some(cell)
    }

    /// Unknown cells within `planner.fill_unknown_m` of the robot get the
    /// height of the ground under it (base height minus
    /// `planner.base_height_m`), rounded like the map.
    pub(super) fn fill_near_robot(&self, map: &mut HeightMap, robot: &Isometry3<f64>) {
        let Some(grid) = self.grid.as_ref() else {
            return;
        };
        let p = &self.params.planner;
        let v = robot.translation.vector;
        let Some(centre) = grid.cell_of(v.x, v.y) else {
            return;
        };
        let ground = self.ground_under(robot);
        let reach = (p.fill_unknown_m / grid.resolution()).floor() as i32;
        let r2 = p.fill_unknown_m * p.fill_unknown_m;
        for dr in -reach..=reach {
            for dc in -reach..=reach {
                let Some(c) = centre.offset(dr, dc, map.rows(), map.cols()) else {
                    continue;
                };
                let (x, y) = grid.cell_centre(c);
                if map[c].is_nan() && (x - v.x).powi(2) + (y - v.y).powi(2) <= r2 {
                    map[c] = ground;
                }
            }
        }
    }

    /// The ground height under the robot (base height minus
    /// `planner.base_height_m`), rounded like the map.
    pub(super) fn ground_under(&self, robot: &Isometry3<f64>) -> f32 {
        let p = &self.params.planner;
        let q = p.height_quantum_m as f32;
        let ground = (robot.translation.vector.z - p.base_height_m) as f32;
        if q > 0.0 {
            (ground / q).round() * q
        } else {
            ground
        }
    }

    /// The goal cell: inside the window, or the nearest window cell; if that
    /// has no ground, the known cell nearest to the goal.
    pub(super) fn goal_cell(&self, map: &HeightMap, goal: Goal) -> Option<(Cell, bool, String)> {
        let grid = self.grid.as_ref()?;
        let (cell, clipped) = match grid.cell_of(goal.x, goal.y) {
            Some(c) => (c, false),
            None => (grid.nearest_cell(goal.x, goal.y), true),
        };
        let mut note = if clipped {
            format!(
                "goal ({:.2}, {:.2}) is outside the {:.0} m window: planning toward its nearest window cell",
                goal.x,
                goal.y,
                grid.size() as f64 * grid.resolution()
            )
        } else {
            String::new()
        };
        if map[cell].is_finite() {
            return Some((cell, clipped, note));
        }
        let best = (0..map.len())
            .map(|i| map.cell(i))
            .filter(|&c| map[c].is_finite())
            .min_by(|&a, &b| {
                let d = |c: Cell| {
                    let (x, y) = grid.cell_centre(c);
                    (x - goal.x).powi(2) + (y - goal.y).powi(2)
                };
                d(a).total_cmp(&d(b))
            })?;
        if !note.is_empty() {
            note.push_str("; ");
        }
        note.push_str("the goal cell has no ground data yet: planning to the nearest known cell");
        Some((best, clipped, note))
    }
}

/// The map the planner plans on, and where on it.
pub(super) struct PlanningMap {
    /// Heights [m]; unknown cells filled as the parameters say.
    pub(super) map: HeightMap,
    /// Cells the grid did not know (before the fills).
    pub(super) unknown: Vec<bool>,
    /// Guessed ledge feet near stalls (NaN = none; empty = no guesses).
    pub(super) drops: Vec<f32>,
    /// The window's global origin.
    pub(super) origin: (i64, i64),
    /// The robot's cell.
    pub(super) start: Cell,
    /// The goal's cell (clipped to the window).
    pub(super) goal_cell: Cell,
    /// True if the goal was clipped.
    pub(super) clipped: bool,
    /// What the clipping says.
    pub(super) note: String,
}

impl Navigator {
    /// The planning map for `goal` with the robot at `robot`: the height
    /// grid with distrusted cells unknown, the blind ring and the robot's
    /// cell filled, inpainted, unknown cells at the ground under the base
    /// (`allow_unknown`), and the ledge guesses. `None` without a grid; the
    /// reason for a stop when there is no start or goal cell.
    pub(super) fn planning_map(
        &self,
        goal: Goal,
        robot: &Isometry3<f64>,
    ) -> Option<Result<PlanningMap, &'static str>> {
        let grid = self.grid.as_ref()?;
        let p = &self.params.planner;
        let mut map = grid.height_map(
            self.params.grid.min_points,
            p.height_quantum_m,
            self.height_estimate,
        );
        let origin = grid.origin();
        // Cells a stall proved wrong are unknown, unless the robot stood there.
        let after = self.params.planner.distrust_after_stalls;
        let distrusted = self
            .disproved
            .iter()
            .filter(|&(_, &n)| after > 0 && n >= after);
        for (&g, _) in distrusted {
            if let Some(cell) = window_cell(origin, g, map.rows(), map.cols()) {
                if !grid.at(cell).stood.is_finite() {
                    map[cell] = f32::NAN;
                }
            }
        }
        // The blind ring first, at the robot's feet, so the footprint fill
        // below cannot take a wall's height from a corridor's sides.
        self.fill_near_robot(&mut map, robot);
        let Some(start) = self.start_cell(&mut map, robot) else {
            return Some(Err("no ground data around the robot yet"));
        };
        let layers = (p.inpaint_m / grid.resolution()).floor() as usize;
        hexnav_core::grid::inpaint_lowest(&mut map, layers);
        let unknown: Vec<bool> = map.as_slice().iter().map(|h| h.is_nan()).collect();
        let drops = self.ledge_guesses(&map, start, origin, grid.resolution());
        if p.allow_unknown {
            let ground = self.ground_under(robot);
            for h in map.as_mut_slice() {
                if h.is_nan() {
                    *h = ground;
                }
            }
        }
        let Some((goal_cell, clipped, note)) = self.goal_cell(&map, goal) else {
            return Some(Err("no ground data in the window"));
        };
        Some(Ok(PlanningMap {
            map,
            unknown,
            drops,
            origin,
            start,
            goal_cell,
            clipped,
            note,
        }))
    }

    /// Guesses at the unseen feet of ledges: the lowest ground the robot
    /// can reach from `start` through seen cells, near each unknown cell
    /// within `drop_estimate_m` of a stall (empty when off).
    fn ledge_guesses(
        &self,
        map: &HeightMap,
        start: Cell,
        origin: (i64, i64),
        resolution_m: f64,
    ) -> Vec<f32> {
        let p = &self.params.planner;
        if !(p.allow_unknown && p.drop_estimate_m > 0.0) {
            return Vec::new();
        }
        let climb = self.actions.max_climb();
        let reach = hexnav_core::grid::reachable_known(map, start, climb + CLIMB_TOLERANCE_M);
        let radius = (p.drop_estimate_m / resolution_m + 1e-9).floor() as usize;
        let mut guesses = hexnav_core::grid::lowest_nearby(map, &reach, radius);
        // Only near a step that stalled: the evidence of a ledge there
        // (elsewhere, the lower ground near an unseen cell is as often
        // the stairs the robot came up).
        let n = map.rows() as i64;
        let r = radius as i64;
        let mut near_stall = vec![false; map.len()];
        for &((gx, gy), _) in &self.failed {
            let (c, row) = (gx - origin.0, gy - origin.1);
            for rr in (row - r).max(0)..=(row + r).min(n - 1) {
                for cc in (c - r).max(0)..=(c + r).min(n - 1) {
                    near_stall[(rr * n + cc) as usize] = true;
                }
            }
        }
        for (g, near) in guesses.iter_mut().zip(&near_stall) {
            if !near {
                *g = f32::NAN;
            }
        }
        guesses
    }
}
