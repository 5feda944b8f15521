//! The kernel layers: the rules that override the capability module's
//! outcomes on the planning map, as Nav2's costmap layers override a static
//! map. Each rule is one [`KernelLayer`], and they are asked in one declared
//! order ([`KernelLayers::new`]): the first layer with a verdict on a step
//! decides it, and a step no layer judges keeps the module's kernel.
//!
//! | layer | on when | verdict |
//! |---|---|---|
//! | [`StallMemory`] | always (empty while `planner.stall_timeout_s` is 0: no stalls) | a step that stalled here never succeeds |
//! | [`Inflation`] | always (closes nothing at `planner.inflation_m` 0) | no step enters a cell beside a wall |
//! | untraversable cells | `planner.kind` costmap | no step enters a cell past a traversability filter's critical value |
//! | [`RefusedCells`] | always (filled only with `planner.refuse_unknown_after_stall`) | no step enters an unknown cell the high step stalled into |
//! | [`LedgeGuesses`] | `planner.allow_unknown` (guesses only with `planner.drop_estimate_m` > 0) | no step from known ground down a guessed ledge |
//! | [`UnknownCells`] | `planner.allow_unknown` | only the high step crosses unknown cells |
//! | [`ClimbLimit`] | `planner.enforce_climb_limits` | no move beyond its gait's limit on the map |
//!
//! (Distrusted cells, `planner.distrust_after_stalls`, act on the planning
//! map before the module runs: see `planning_map`.)

use super::*;

/// True if a stall stepping from `from` to `to` with a gait climbing
/// `limit_m` proves the planning map wrong about `to`: the map knew both
/// cells (`unknown` false) and showed the step within the gait's limit.
pub fn stall_disproves_target(
    map: &HeightMap,
    unknown: &[bool],
    from: Cell,
    to: Cell,
    limit_m: f32,
) -> bool {
    let known = |c: Cell| map.contains(c) && !unknown[map.index(c)] && map[c].is_finite();
    known(from) && known(to) && (map[to] - map[from]).abs() <= limit_m + CLIMB_TOLERANCE_M
}

/// True if stepping from a known cell at `from_m` down into an unknown
/// cell guessed at `guess_m` (NaN = no guess) drops more than `limit_m`.
pub fn steps_off_ledge(from_m: f32, guess_m: f32, limit_m: f32) -> bool {
    guess_m.is_finite() && from_m - guess_m > limit_m + CLIMB_TOLERANCE_M
}

/// What a layer says of one step: `None` no verdict; `Some(None)` the step
/// never succeeds (the robot stays); `Some(Some((drow, dcol)))` it surely
/// moves by that offset.
pub(super) type Verdict = Option<Option<(i32, i32)>>;

/// A step: its action and the cell it aims at.
#[derive(Clone, Copy)]
pub(super) struct Step<'a> {
    /// The action.
    pub(super) action: &'a hexnav_core::actions::Action,
    /// Its target cell.
    pub(super) to: Cell,
}

/// One rule over the module's kernels.
pub(super) trait KernelLayer {
    /// True if some step from `c` may need this layer's verdict (the cells
    /// the overrides are computed for are those any layer selects).
    fn selects(&self, c: Cell) -> bool;
    /// True if the layer may judge some step from `c`.
    fn touches(&self, c: Cell) -> bool {
        self.selects(c)
    }
    /// A kernel shared by every cell whose every step this layer decides
    /// alike: the same key, the same new kernel (see
    /// `Kernels::override_outcomes_keyed`).
    fn shared(&self, _c: Cell) -> Option<u64> {
        None
    }
    /// Its verdict on action `a` from `c`, whose target is `step` (`None`
    /// off the window).
    fn verdict(&self, c: Cell, a: usize, step: Option<Step<'_>>) -> Verdict;
}

/// The window's cells as a flat mask, for the layers.
struct Mask<'a> {
    cells: &'a [bool],
    cols: usize,
}

impl Mask<'_> {
    fn at(&self, c: Cell) -> bool {
        self.cells[c.row * self.cols + c.col]
    }
}

/// True if `test` holds for a cell of the 3 x 3 square around `c` (itself
/// included) inside the `rows x cols` window.
fn any_near(c: Cell, rows: usize, cols: usize, test: impl Fn(Cell) -> bool) -> bool {
    (-1..=1).any(|dr| (-1..=1).any(|dc| c.offset(dr, dc, rows, cols).is_some_and(&test)))
}

/// Steps that stalled (the progress checker's memory), in window cells.
pub(super) struct StallMemory {
    failed: std::collections::BTreeSet<(Cell, usize)>,
}

impl KernelLayer for StallMemory {
    fn selects(&self, c: Cell) -> bool {
        !self.failed.is_empty() && self.failed.range((c, 0)..=(c, usize::MAX)).next().is_some()
    }
    fn verdict(&self, c: Cell, a: usize, _step: Option<Step<'_>>) -> Verdict {
        self.failed.contains(&(c, a)).then_some(None)
    }
}

/// Cells no step may enter, as a flat window mask; the goal is never
/// closed.
pub(super) struct ClosedCells {
    flags: Vec<bool>,
    rows: usize,
    cols: usize,
    goal: Cell,
}

impl ClosedCells {
    fn at(&self, c: Cell) -> bool {
        self.flags[c.row * self.cols + c.col] && c != self.goal
    }

    /// True if a closed cell is in the 3 x 3 square around `c`.
    fn near(&self, c: Cell) -> bool {
        any_near(c, self.rows, self.cols, |o| self.at(o))
    }

    /// The verdict on a step into a closed cell.
    fn verdict(&self, step: Option<Step<'_>>) -> Verdict {
        step.filter(|s| self.at(s.to)).map(|_| None)
    }
}

impl KernelLayer for ClosedCells {
    fn selects(&self, c: Cell) -> bool {
        self.near(c)
    }
    fn verdict(&self, _c: Cell, _a: usize, step: Option<Step<'_>>) -> Verdict {
        ClosedCells::verdict(self, step)
    }
}

/// Cells whose centre is within `planner.inflation_m` of a wall (a cell
/// more than the highest step above them) or, with `planner.inflate_drops`,
/// of a drop (a cell more than the highest step below them: the feet reach
/// past the body's cell, and one set over a ditch's edge goes down it);
/// the goal is never inflated.
pub(super) struct Inflation(ClosedCells);

/// What closes a cell near it: walls, and drops too if `drops`.
#[derive(Debug, Clone, Copy)]
struct Obstacles {
    climb: f32,
    drops: bool,
}

impl Obstacles {
    /// True if a cell at `other` is an obstacle to one at `h`.
    fn blocks(self, h: f32, other: f32) -> bool {
        other > h + self.climb || (self.drops && other < h - self.climb)
    }
}

impl Inflation {
    fn new(
        map: &HeightMap,
        unknown: &[bool],
        goal: Cell,
        radius_m: f64,
        res: f64,
        obstacles: Obstacles,
    ) -> Self {
        let (rows, cols) = (map.rows(), map.cols());
        let reach = (radius_m / res).ceil() as i32;
        let mut inflated = vec![false; map.len()];
        if radius_m > 0.0 {
            // The highest known cell within the square around each cell: a
            // cell with none above its own height plus the climb has no
            // wall near it (most cells), and skips the exact test below.
            let r = reach.max(0) as usize;
            let nearby_max = hexnav_core::grid::square_max(map, unknown, r);
            let nearby_min = if obstacles.drops {
                hexnav_core::grid::square_min(map, unknown, r)
            } else {
                Vec::new()
            };
            for (i, flag) in inflated.iter_mut().enumerate() {
                let c = map.cell(i);
                let h = map[c];
                let low = nearby_min.get(i).copied().unwrap_or(h);
                let clear = !obstacles.blocks(h, nearby_max[i]) && !obstacles.blocks(h, low);
                if unknown[i] || h.is_nan() || clear {
                    continue;
                }
                *flag = near_wall(map, unknown, c, reach, radius_m, res, obstacles);
            }
        }
        Self(ClosedCells {
            flags: inflated,
            rows,
            cols,
            goal,
        })
    }

    #[cfg(test)]
    fn at(&self, c: Cell) -> bool {
        self.0.at(c)
    }
}

/// True if an obstacle (a known cell more than the climb above known `c`,
/// or below it with drops) has a point within `radius_m` of `c`'s centre.
fn near_wall(
    map: &HeightMap,
    unknown: &[bool],
    c: Cell,
    reach: i32,
    radius_m: f64,
    res: f64,
    obstacles: Obstacles,
) -> bool {
    let (rows, cols) = (map.rows(), map.cols());
    let h = map[c];
    for dr in -reach..=reach {
        for dc in -reach..=reach {
            let Some(o) = c.offset(dr, dc, rows, cols) else {
                continue;
            };
            let wall = obstacles.blocks(h, map[o]);
            if unknown[map.index(c)] || unknown[map.index(o)] || !wall {
                continue;
            }
            // Distance from c's centre to o's nearest point.
            let gap = |d: i32| ((d.abs() as f64) - 0.5).max(0.0) * res;
            if gap(dr).hypot(gap(dc)) < radius_m {
                return true;
            }
        }
    }
    false
}

/// Known cells steeper than `max_slope_deg` (0 = none): along each axis
/// the gentler of the cell's two one-sided height differences to its known
/// neighbours over `res` (a riser on one side is a step, not a slope; on a
/// ramp both sides agree), combined over the two axes.
fn steep_cells(map: &HeightMap, unknown: &[bool], max_slope_deg: f64, res: f64) -> Vec<bool> {
    let mut steep = vec![false; map.len()];
    if max_slope_deg <= 0.0 {
        return steep;
    }
    let (rows, cols) = (map.rows(), map.cols());
    let tan = max_slope_deg.to_radians().tan() as f32;
    let res = res as f32;
    let known = |c: Option<Cell>| c.filter(|&o| !unknown[map.index(o)] && map[o].is_finite());
    for (i, flag) in steep.iter_mut().enumerate() {
        let c = map.cell(i);
        let h = map[c];
        if unknown[i] || !h.is_finite() {
            continue;
        }
        // The gentler one-sided gradient along (dr, dc); 0 with no known
        // neighbour that way.
        let gentle = |dr: i32, dc: i32| {
            let before = known(c.offset(-dr, -dc, rows, cols)).map(|o| (h - map[o]) / res);
            let after = known(c.offset(dr, dc, rows, cols)).map(|o| (map[o] - h) / res);
            [before, after]
                .into_iter()
                .flatten()
                .min_by(|a, b| a.abs().total_cmp(&b.abs()))
                .unwrap_or(0.0)
        };
        *flag = gentle(0, 1).hypot(gentle(1, 0)) > tan;
    }
    steep
}

/// Unknown cells a high step into stalled (while they stay unknown; the
/// goal is never refused).
pub(super) struct RefusedCells(ClosedCells);

impl KernelLayer for RefusedCells {
    fn selects(&self, _c: Cell) -> bool {
        // Refused cells are unknown: the unknown-cell layer selects them.
        false
    }
    fn touches(&self, c: Cell) -> bool {
        self.0.near(c)
    }
    fn verdict(&self, _c: Cell, _a: usize, step: Option<Step<'_>>) -> Verdict {
        self.0.verdict(step)
    }
}

/// Guessed heights of unseen ledge feet near stalls (`drops`, NaN = none):
/// a step from known ground down into one, beyond its gait's limit, never
/// succeeds.
pub(super) struct LedgeGuesses<'a> {
    map: &'a HeightMap,
    unknown: Mask<'a>,
    drops: &'a [f32],
}

impl KernelLayer for LedgeGuesses<'_> {
    fn selects(&self, _c: Cell) -> bool {
        // Guesses lie in unknown cells: the unknown-cell layer selects them.
        false
    }
    fn touches(&self, c: Cell) -> bool {
        !self.unknown.at(c)
    }
    fn verdict(&self, c: Cell, _a: usize, step: Option<Step<'_>>) -> Verdict {
        let s = step?;
        if self.unknown.at(c) || !self.unknown.at(s.to) {
            return None;
        }
        let guess = self
            .drops
            .get(s.to.row * self.unknown.cols + s.to.col)
            .copied();
        guess
            .is_some_and(|g| steps_off_ledge(self.map[c], g, s.action.max_climb_m))
            .then_some(None)
    }
}

/// Unknown cells: crossed on the high step only, whatever the module said.
pub(super) struct UnknownCells<'a> {
    unknown: Mask<'a>,
    rows: usize,
    high: usize,
}

impl KernelLayer for UnknownCells<'_> {
    fn selects(&self, c: Cell) -> bool {
        any_near(c, self.rows, self.unknown.cols, |o| self.unknown.at(o))
    }
    fn shared(&self, c: Cell) -> Option<u64> {
        let (rows, cols) = (self.rows, self.unknown.cols);
        let inside = c.row >= 1 && c.col >= 1 && c.row + 1 < rows && c.col + 1 < cols;
        (inside && self.unknown.at(c)).then_some(0)
    }
    fn verdict(&self, c: Cell, _a: usize, step: Option<Step<'_>>) -> Verdict {
        let s = step?;
        if !(self.unknown.at(c) || self.unknown.at(s.to)) {
            return None;
        }
        Some((s.action.gait == Some(self.high)).then_some((s.action.drow, s.action.dcol)))
    }
}

/// Moves the planning map shows beyond their gait's climb limit.
pub(super) struct ClimbLimit<'a> {
    map: &'a HeightMap,
    lowest: f32,
}

impl KernelLayer for ClimbLimit<'_> {
    fn selects(&self, c: Cell) -> bool {
        let h = self.map[c];
        let (rows, cols) = (self.map.rows(), self.map.cols());
        any_near(c, rows, cols, |o| {
            (self.map[o] - h).abs() > self.lowest + CLIMB_TOLERANCE_M
        })
    }
    fn verdict(&self, c: Cell, _a: usize, step: Option<Step<'_>>) -> Verdict {
        let s = step?;
        let within =
            (self.map[s.to] - self.map[c]).abs() <= s.action.max_climb_m + CLIMB_TOLERANCE_M;
        (!within).then_some(None)
    }
}

/// The planning map, as the layers see it.
pub(super) struct LayerInput<'a> {
    /// Heights (unknown cells filled, when `allow_unknown`).
    pub(super) map: &'a HeightMap,
    /// Cells the map did not know.
    pub(super) unknown: &'a [bool],
    /// Guessed ledge feet (NaN = none; empty = no guesses).
    pub(super) drops: &'a [f32],
    /// The window's global origin.
    pub(super) origin: (i64, i64),
    /// The goal's cell.
    pub(super) goal: Cell,
    /// Cells no step may enter (the costmap's untraversable cells; empty =
    /// none).
    pub(super) closed: &'a [bool],
}

/// The enabled layers, in their order.
pub(super) struct KernelLayers<'a> {
    layers: Vec<Box<dyn KernelLayer + 'a>>,
    actions: &'a ActionSet,
    rows: usize,
    cols: usize,
}

impl<'a> KernelLayers<'a> {
    /// The layers the parameters switch on, in the declared order.
    pub(super) fn new(nav: &'a Navigator, input: &LayerInput<'a>) -> Self {
        let p = &nav.params.planner;
        let map = input.map;
        let (rows, cols) = (map.rows(), map.cols());
        let window = |g| window_cell(input.origin, g, rows, cols);
        let mut layers: Vec<Box<dyn KernelLayer + 'a>> = Vec::new();
        let failed = nav
            .failed
            .iter()
            .filter_map(|&(g, a)| Some((window(g)?, a)))
            .collect();
        layers.push(Box::new(StallMemory { failed }));
        layers.extend(Self::room(nav, input));
        if !input.closed.is_empty() {
            layers.push(Box::new(ClosedCells {
                flags: input.closed.to_vec(),
                rows,
                cols,
                goal: input.goal,
            }));
        }
        let mut refused = vec![false; map.len()];
        for &g in &nav.refused {
            if let Some(c) = window(g) {
                let i = c.row * cols + c.col;
                refused[i] = input.unknown[i];
            }
        }
        layers.push(Box::new(RefusedCells(ClosedCells {
            flags: refused,
            rows,
            cols,
            goal: input.goal,
        })));
        let unknown = || Mask {
            cells: input.unknown,
            cols,
        };
        if p.allow_unknown {
            layers.push(Box::new(LedgeGuesses {
                map,
                unknown: unknown(),
                drops: input.drops,
            }));
            layers.push(Box::new(UnknownCells {
                unknown: unknown(),
                rows,
                high: 0,
            }));
        }
        if p.enforce_climb_limits {
            let lowest = nav
                .actions
                .actions
                .iter()
                .map(|a| a.max_climb_m)
                .fold(f32::INFINITY, f32::min);
            layers.push(Box::new(ClimbLimit { map, lowest }));
        }
        Self {
            layers,
            actions: &nav.actions,
            rows,
            cols,
        }
    }

    /// The cells the body has no room in: inflation around walls (and
    /// drops), and steep cells when `planner.max_slope_deg` is on.
    fn room(nav: &Navigator, input: &LayerInput<'a>) -> Vec<Box<dyn KernelLayer + 'a>> {
        let p = &nav.params.planner;
        let map = input.map;
        let res = nav.params.grid.resolution_m;
        let obstacles = Obstacles {
            climb: nav.actions.max_climb(),
            drops: p.inflate_drops,
        };
        let inflation = Inflation::new(
            map,
            input.unknown,
            input.goal,
            p.inflation_m,
            res,
            obstacles,
        );
        // Its closed cells are the layer.
        let mut layers: Vec<Box<dyn KernelLayer + 'a>> = vec![Box::new(inflation.0)];
        if p.max_slope_deg > 0.0 {
            layers.push(Box::new(ClosedCells {
                flags: steep_cells(map, input.unknown, p.max_slope_deg, res),
                rows: map.rows(),
                cols: map.cols(),
                goal: input.goal,
            }));
        }
        layers
    }

    /// The cells some layer selects.
    fn cells(&self) -> Vec<Cell> {
        let (rows, cols) = (self.rows, self.cols);
        (0..rows * cols)
            .map(|i| Cell::new(i / cols, i % cols))
            .filter(|&c| self.layers.iter().any(|l| l.selects(c)))
            .collect()
    }

    /// The shared kernel of `c`: that of the first layer deciding every
    /// step from it, if no layer before it judges any.
    fn shared(&self, c: Cell) -> Option<u64> {
        for layer in &self.layers {
            if let Some(key) = layer.shared(c) {
                return Some(key);
            }
            if layer.touches(c) {
                return None;
            }
        }
        None
    }

    /// The first verdict on action `a` from `c`.
    fn verdict(&self, c: Cell, a: usize) -> Verdict {
        let step = self.actions.actions.get(a).and_then(|action| {
            let to = c.offset(action.drow, action.dcol, self.rows, self.cols)?;
            Some(Step { action, to })
        });
        self.layers.iter().find_map(|l| l.verdict(c, a, step))
    }

    /// Applies the layers to `kernels`.
    pub(super) fn apply(&self, kernels: &mut Kernels) {
        let cells = self.cells();
        if cells.is_empty() {
            return;
        }
        kernels.override_outcomes_keyed(&cells, |c| self.shared(c), |c, a| self.verdict(c, a));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexnav_core::grid::Grid;

    /// A map from rows of text, the first row at the top (highest row
    /// index): `.` ground at 0, `#` a 1 m wall, `s` a 0.25 m step, `?`
    /// unknown (NaN).
    fn map(text: &[&str]) -> (HeightMap, Vec<bool>) {
        let rows = text.len();
        let cols = text[0].len();
        let mut m = Grid::filled(rows, cols, 0.0f32);
        for (i, line) in text.iter().enumerate() {
            for (col, ch) in line.chars().enumerate() {
                m[Cell::new(rows - 1 - i, col)] = match ch {
                    '#' => 1.0,
                    's' => 0.25,
                    'd' => -0.25,
                    'v' => -0.5,
                    '?' => f32::NAN,
                    _ => 0.0,
                };
            }
        }
        let unknown = m.as_slice().iter().map(|h| h.is_nan()).collect();
        (m, unknown)
    }

    fn actions() -> ActionSet {
        ActionSet::hexapod(0.2)
    }

    /// The action of `gait` toward +x (east).
    fn east(actions: &ActionSet, gait: usize) -> (usize, Step<'_>, Cell) {
        let a = gait * 8;
        let from = Cell::new(1, 1);
        let action = &actions.actions[a];
        assert_eq!((action.drow, action.dcol), (0, 1));
        (
            a,
            Step {
                action,
                to: Cell::new(1, 2),
            },
            from,
        )
    }

    #[test]
    fn inflation_closes_cells_beside_a_wall_except_the_goal() {
        let (m, unknown) = map(&["....#", "....#", "....#"]);
        let walls = Obstacles {
            climb: 0.3,
            drops: false,
        };
        let layer = Inflation::new(&m, &unknown, Cell::new(0, 3), 0.28, 0.2, walls);
        // Beside the wall, within 0.28 m of it: closed, but for the goal.
        assert!(layer.at(Cell::new(1, 3)));
        assert!(!layer.at(Cell::new(0, 3)));
        // Two cells off (0.3 m from its face): open.
        assert!(!layer.at(Cell::new(1, 2)));
        assert!(
            !layer.at(Cell::new(1, 4)),
            "the wall itself is not inflated"
        );
        let actions = actions();
        let a = &actions.actions[0];
        let into = Step {
            action: a,
            to: Cell::new(1, 3),
        };
        let closed = &layer.0;
        assert_eq!(
            KernelLayer::verdict(closed, Cell::new(1, 2), 0, Some(into)),
            Some(None)
        );
        assert!(closed.selects(Cell::new(2, 2)) && !closed.selects(Cell::new(1, 0)));
        // Off: nothing is closed.
        let off = Inflation::new(&m, &unknown, Cell::new(0, 3), 0.0, 0.2, walls);
        assert!((0..m.len()).all(|i| !off.at(m.cell(i))));
    }

    #[test]
    fn a_ramp_steeper_than_the_limit_is_closed_and_a_riser_is_not() {
        // Columns 0-2 flat, then a ramp rising `rise` per 0.2 m cell over
        // columns 3-7, then flat; a second map has one 0.25 m riser.
        let ramp = |rise: f32| {
            let mut m = Grid::filled(3, 12, 0.0f32);
            for r in 0..3 {
                for c in 0..12 {
                    m[Cell::new(r, c)] = rise * (c.clamp(2, 7) - 2) as f32;
                }
            }
            m
        };
        let none = vec![false; 36];
        // 30 deg: tan = 0.577, 0.115 m a cell. 20 deg: 0.073 m a cell.
        let steep = steep_cells(&ramp(0.115), &none, 25.0, 0.2);
        let closed: Vec<usize> = (0..12).filter(|&c| steep[12 + c]).collect();
        assert_eq!(closed, vec![3, 4, 5, 6], "the ramp's inside, not its ends");
        assert!(steep_cells(&ramp(0.073), &none, 25.0, 0.2)
            .iter()
            .all(|s| !s));
        assert!(steep_cells(&ramp(0.115), &none, 0.0, 0.2)
            .iter()
            .all(|s| !s));
        let (riser, unknown) = map(&[".....ssssss", ".....ssssss"]);
        let flags = steep_cells(&riser, &unknown, 25.0, 0.2);
        assert!(flags.iter().all(|s| !s), "a riser is a step, not a slope");
        // A cell with no known neighbour along an axis is level along it.
        let (holes, unknown) = map(&["?s?"]);
        assert!(!steep_cells(&holes, &unknown, 25.0, 0.2)[1]);
    }

    #[test]
    fn with_drops_inflation_closes_cells_beside_a_ditch_too() {
        // A ditch ('v', 0.5 m deep) down the east side; a step down of
        // 0.25 m ('d') is within the climb and closes nothing.
        let (m, unknown) = map(&["d...v", "....v", "....v"]);
        let goal = Cell::new(0, 0);
        let walls = Obstacles {
            climb: 0.3,
            drops: false,
        };
        let layer = Inflation::new(&m, &unknown, goal, 0.28, 0.2, walls);
        assert!(!layer.at(Cell::new(1, 3)), "walls only: a ditch is no wall");
        let drops = Obstacles {
            drops: true,
            ..walls
        };
        let layer = Inflation::new(&m, &unknown, goal, 0.28, 0.2, drops);
        assert!(layer.at(Cell::new(1, 3)) && layer.at(Cell::new(2, 3)));
        assert!(!layer.at(Cell::new(1, 2)), "0.3 m from the edge: open");
        assert!(!layer.at(Cell::new(2, 1)), "beside the shallow step: open");
        // The ditch's floor has the rim beside it as a wall, either way.
        assert!(layer.at(Cell::new(1, 4)));
    }

    #[test]
    fn unknown_cells_are_crossed_on_the_high_step_only() {
        let (m, unknown) = map(&["....", "..?.", "...."]);
        let layer = UnknownCells {
            unknown: Mask {
                cells: &unknown,
                cols: 4,
            },
            rows: 3,
            high: 0,
        };
        let actions = actions();
        let (a, step, from) = east(&actions, 0);
        assert_eq!(layer.verdict(from, a, Some(step)), Some(Some((0, 1))));
        let (a, step, from) = east(&actions, 2);
        assert_eq!(layer.verdict(from, a, Some(step)), Some(None));
        // Known to known: no verdict.
        let known = Step {
            action: step.action,
            to: Cell::new(0, 2),
        };
        assert_eq!(layer.verdict(Cell::new(0, 1), a, Some(known)), None);
        // An inside unknown cell shares one kernel; a known one does not.
        assert_eq!(layer.shared(Cell::new(1, 2)), Some(0));
        assert_eq!(layer.shared(Cell::new(1, 1)), None);
        assert!(m[Cell::new(1, 2)].is_nan());
    }

    #[test]
    fn the_climb_limit_refuses_each_gait_what_it_cannot_climb() {
        let (m, _) = map(&["....", ".s..", "...."]);
        // From the 0.25 m step at (1, 1) east down to the ground at (1, 2).
        let layer = ClimbLimit {
            map: &m,
            lowest: 0.1,
        };
        let actions = actions();
        for gait in 0..3 {
            let (a, step, from) = east(&actions, gait);
            let beyond = 0.25 > step.action.max_climb_m + CLIMB_TOLERANCE_M;
            let want = beyond.then_some(None);
            assert_eq!(layer.verdict(from, a, Some(step)), want, "gait {gait}");
        }
        assert!(layer.selects(Cell::new(0, 0)) && !layer.selects(Cell::new(0, 3)));
    }

    #[test]
    fn a_stall_remembered_decides_before_the_unknown_cells() {
        let (_, unknown) = map(&["....", "..?.", "...."]);
        let actions = actions();
        let (a, step, from) = east(&actions, 0);
        let memory = StallMemory {
            failed: [(from, a)].into_iter().collect(),
        };
        let unknown_layer = UnknownCells {
            unknown: Mask {
                cells: &unknown,
                cols: 4,
            },
            rows: 3,
            high: 0,
        };
        let layers = KernelLayers {
            layers: vec![Box::new(memory), Box::new(unknown_layer)],
            actions: &actions,
            rows: 3,
            cols: 4,
        };
        // The high step into the unknown cell stalled here: it fails,
        // though the unknown-cell layer alone would let it move.
        assert_eq!(layers.verdict(from, a,), Some(None));
        assert_eq!(step.to, Cell::new(1, 2));
        // Other steps keep the unknown-cell verdicts.
        assert_eq!(layers.verdict(Cell::new(1, 1), 8), Some(None), "a low step");
        assert_eq!(layers.verdict(Cell::new(0, 1), 0), None, "known to known");
        // The cell with the stall shares no kernel; the unknown cell does.
        assert_eq!(layers.shared(from), None);
        assert_eq!(layers.shared(Cell::new(1, 2)), Some(0));
    }
}
