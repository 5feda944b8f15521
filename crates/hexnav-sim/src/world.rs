//! The simulator's worlds: the paper's scenes (stairs, uneven ground, a U
//! turn, a narrow passage, a left turn), seeded random terrain, and a real
//! outdoor lidar map. Each is a block terrain at the planner's 0.2 m with a
//! start, a goal and a time limit. Heights are whole centimetres, as the
//! hexapod environment of the core trains on.

use crate::SimError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::terrain::Terrain;
use hexnav_core::dijkstra;
use hexnav_core::env::{hexapod, Dynamics};
use hexnav_core::grid::{Cell, Grid, HeightMap};
use hexnav_formats::pcd::parse_pcd;

/// Cell edge of every world [m]: the planner's.
pub const RESOLUTION_M: f64 = 0.2;

/// Height of walls [m]: above every gait's reach and the lidar.
pub const WALL_M: f32 = 1.2;

/// Seconds per tripod cycle the time limits assume (the hexapod's default).
pub const LIMIT_CYCLE_S: f64 = 0.5;

/// The world names `hexnav sim --world` takes.
pub const WORLD_NAMES: [&str; 7] = [
    "stairs",
    "uneven",
    "u_turn",
    "narrow",
    "left_turn",
    "random",
    "real_map",
];

/// A scene: its ground, where the robot starts, where it must go, and how
/// long it may take.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// The world's name.
    pub name: String,
    /// What it tests.
    pub description: String,
    /// The ground.
    pub terrain: Terrain,
    /// Start `(x, y, yaw)` [m, m, rad] in the world (= odom at t = 0) frame.
    pub start: (f64, f64, f64),
    /// Goal `(x, y)` [m].
    pub goal: (f64, f64),
    /// Time limit [s].
    pub time_limit_s: f64,
}

/// The hexapod's true dynamics on a world's cells: the core's hexapod
/// environment (8 directions x 3 gaits, per-gait climb limits, no slip).
pub fn true_dynamics() -> Dynamics {
    Dynamics::hexapod(RESOLUTION_M as f32, 0.0)
}

fn cm(h: f32) -> f32 {
    (h * 100.0).round() / 100.0
}

/// A `cols x rows` grid of ground at 0 with a wall all round.
fn walled(cols: usize, rows: usize) -> HeightMap {
    let mut h = Grid::filled(rows, cols, 0.0f32);
    for r in 0..rows {
        for c in 0..cols {
            if r == 0 || c == 0 || r == rows - 1 || c == cols - 1 {
                h[Cell::new(r, c)] = WALL_M;
            }
        }
    }
    h
}

fn fill(h: &mut HeightMap, cols: std::ops::Range<usize>, rows: std::ops::Range<usize>, v: f32) {
    for r in rows {
        for c in cols.clone() {
            h[Cell::new(r, c)] = v;
        }
    }
}

/// The centre of cell `(col, row)` [m] (worlds have their origin at 0, 0).
fn at(col: usize, row: usize) -> (f64, f64) {
    (
        (col as f64 + 0.5) * RESOLUTION_M,
        (row as f64 + 0.5) * RESOLUTION_M,
    )
}

impl World {
    /// The world called `name`; `seed` shapes `random`, `map_pcd` is the
    /// lidar map `real_map` is built from.
    pub fn named(name: &str, seed: u64, map_pcd: Option<&[u8]>) -> Result<Self, SimError> {
        match name {
            "stairs" => Ok(Self::stairs()),
            "uneven" => Ok(Self::uneven()),
            "u_turn" => Ok(Self::u_turn()),
            "narrow" => Ok(Self::narrow()),
            "left_turn" => Ok(Self::left_turn()),
            "random" => Ok(Self::random(seed)),
            "real_map" => Self::real_map(map_pcd.ok_or(SimError::NeedsMap)?),
            other => Err(SimError::UnknownWorld(other.to_string())),
        }
    }

    fn finish(
        name: &str,
        description: &str,
        heights: HeightMap,
        start: (f64, f64, f64),
        goal: (f64, f64),
    ) -> Self {
        let mut world = Self {
            name: name.into(),
            description: description.into(),
            terrain: Terrain::new(heights, RESOLUTION_M, (0.0, 0.0)),
            start,
            goal,
            time_limit_s: 0.0,
        };
        world.time_limit_s = world.default_time_limit();
        world
    }

    /// Three times the optimal time under the true dynamics (in tripod
    /// cycles of [`LIMIT_CYCLE_S`]) plus 30 s; 60 s if the goal is
    /// unreachable (the run then ends on "no path").
    pub fn default_time_limit(&self) -> f64 {
        match self.optimal_cycles() {
            Some(cycles) => 3.0 * cycles * LIMIT_CYCLE_S + 30.0,
            None => 60.0,
        }
    }

    /// Tripod cycles of the best path under the true dynamics, if any.
    /// (Cells whose centre the body's footprint does not fit count as
    /// having no ground: see [`body_heights`].)
    pub fn optimal_cycles(&self) -> Option<f64> {
        let t = &self.terrain;
        let goal = t.cell_of(self.goal.0, self.goal.1)?;
        let start = t.cell_of(self.start.0, self.start.1)?;
        let d = dijkstra::distances(&body_heights(t), &true_dynamics(), goal)[start];
        d.is_finite().then_some(d)
    }

    /// Checks that the start and goal are on the map, on ground, and not
    /// inside an obstacle (some neighbour can step onto them).
    pub fn validate(&self) -> Result<(), SimError> {
        for (what, (x, y)) in [("start", (self.start.0, self.start.1)), ("goal", self.goal)] {
            let bad = |why: String| SimError::BadPoint { what, x, y, why };
            if !(x.is_finite() && y.is_finite()) {
                return Err(bad("is not a finite point".into()));
            }
            let t = &self.terrain;
            let Some(cell) = t.cell_of(x, y) else {
                let (x0, y0, x1, y1) = t.bounds();
                return Err(bad(format!(
                    "is off the map (x {x0:.1}..{x1:.1}, y {y0:.1}..{y1:.1} m)"
                )));
            };
            if t.ground(cell).is_none() {
                return Err(bad("has no ground".into()));
            }
            if !enterable(t.heights(), cell) {
                return Err(bad(format!(
                    "is inside an obstacle (cell height {:.2} m, more than {OBSTACLE_RISE_M} m above the ground around it)",
                    t.heights()[cell]
                )));
            }
        }
        Ok(())
    }

    /// Stairs up and down in a walled corridor: risers of 0.10, 0.15, 0.20
    /// and 0.25 m up, a landing, the same down, so each gait's limit
    /// matters (0.10 is the long gait's limit, 0.20 the middle one's, 0.25
    /// needs the high step).
    pub fn stairs() -> Self {
        let (cols, rows) = (58, 12);
        let mut h = walled(cols, rows);
        let risers = [0.10f32, 0.15, 0.20, 0.25];
        let tread = 3;
        let mut level = 0.0f32;
        let mut col = 12;
        for r in risers {
            level = cm(level + r);
            fill(&mut h, col..col + tread, 1..rows - 1, level);
            col += tread;
        }
        // Landing, then down the same risers in reverse order.
        fill(&mut h, col..col + 6, 1..rows - 1, level);
        col += 6;
        let mut level = cm(risers.iter().sum::<f32>());
        for r in risers.iter().rev() {
            level = cm(level - r);
            fill(&mut h, col..col + tread, 1..rows - 1, level);
            col += tread;
        }
        Self::finish(
            "stairs",
            "a walled corridor with four risers up (0.10-0.25 m), a landing and four down",
            h,
            {
                let (x, y) = at(4, rows / 2);
                (x, y, 0.0)
            },
            at(cols - 6, rows / 2),
        )
    }

    /// Rough ground: cm-scale undulation, stones (some climbable with a
    /// high step, some not) and dips, between walls.
    pub fn uneven() -> Self {
        let (cols, rows) = (50, 24);
        let mut h = walled(cols, rows);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for r in 1..rows - 1 {
            for c in 1..cols - 1 {
                let (x, y) = (c as f32 * 0.2, r as f32 * 0.2);
                let wave = 0.04 * (x * 1.3).sin() * (y * 0.9).cos() + 0.03 * (x * 0.4 + y).sin();
                h[Cell::new(r, c)] = cm(wave + rng.random_range(-0.01..0.01f32));
            }
        }
        // Stones and dips, away from the start and goal.
        for _ in 0..40 {
            let c = rng.random_range(8..cols - 8);
            let r = rng.random_range(2..rows - 2);
            let size = rng.random_range(1..=3usize);
            let dh = if rng.random_bool(0.7) {
                rng.random_range(0.12..0.45f32)
            } else {
                -rng.random_range(0.12..0.3f32)
            };
            for rr in r..(r + size).min(rows - 1) {
                for cc in c..(c + size).min(cols - 1) {
                    let cell = Cell::new(rr, cc);
                    h[cell] = cm(h[cell] + dh);
                }
            }
        }
        let mut world = Self::finish(
            "uneven",
            "rough ground with stones (some need the high step, some block) and dips",
            h,
            {
                let (x, y) = at(3, rows / 2);
                (x, y, 0.0)
            },
            at(cols - 4, rows / 2),
        );
        ensure_reachable(&mut world);
        world
    }

    /// A corridor that doubles back around a long wall.
    pub fn u_turn() -> Self {
        let (cols, rows) = (46, 20);
        let mut h = walled(cols, rows);
        // The dividing wall, open at the east end.
        fill(&mut h, 0..cols - 8, 9..11, WALL_M);
        Self::finish(
            "u_turn",
            "a corridor that doubles back around a wall",
            h,
            {
                let (x, y) = at(3, 4);
                (x, y, 0.0)
            },
            at(3, 15),
        )
    }

    /// An open area cut by a wall with one passage 0.8 m wide and 2 m long,
    /// barely wider than the 0.6 m body.
    pub fn narrow() -> Self {
        let (cols, rows) = (40, 30);
        let mut h = walled(cols, rows);
        fill(&mut h, 18..28, 0..rows, WALL_M);
        fill(&mut h, 18..28, 20..24, 0.0);
        Self::finish(
            "narrow",
            "a wall with one passage 0.8 m wide and 2 m long, off to one side",
            h,
            {
                let (x, y) = at(4, 6);
                (x, y, 0.0)
            },
            at(cols - 5, 6),
        )
    }

    /// An L-shaped corridor: east, then left (north).
    pub fn left_turn() -> Self {
        let (cols, rows) = (36, 36);
        let mut h = Grid::filled(rows, cols, WALL_M);
        // East leg (rows 1..7), north leg (cols 27..35).
        fill(&mut h, 1..cols - 1, 1..8, 0.0);
        fill(&mut h, cols - 9..cols - 1, 1..rows - 1, 0.0);
        Self::finish(
            "left_turn",
            "an L-shaped corridor: east, then a left turn north",
            h,
            {
                let (x, y) = at(3, 4);
                (x, y, 0.0)
            },
            at(cols - 5, rows - 4),
        )
    }

    /// Seeded mixed terrain from the core's hexapod generator (hills,
    /// terraces, walls with gaps, stairs), 12 m square, with a start and
    /// goal far apart on the same reachable ground.
    pub fn random(seed: u64) -> Self {
        let m = 60;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x005e_ed0f_4a11);
        let t = hexapod::generate(m, &mut rng);
        let mut h = t.heights;
        // A wall all round, so the lidar sees the edge.
        for r in 0..m {
            for c in 0..m {
                if r == 0 || c == 0 || r == m - 1 || c == m - 1 {
                    h[Cell::new(r, c)] = WALL_M;
                }
            }
        }
        let mut world = Self::finish(
            "random",
            "seeded mixed terrain: hills, terraces, walls with gaps, stairs",
            h,
            (0.0, 0.0, 0.0),
            (0.0, 0.0),
        );
        let (start, goal) = far_pair(&world.terrain, &mut rng);
        world.start = (start.0, start.1, 0.0);
        world.goal = goal;
        world.time_limit_s = world.default_time_limit();
        world
    }

    /// The real outdoor lidar map (a binary or ASCII `.pcd`), rasterised at
    /// 0.2 m into mean point height per cell; cells without points are
    /// voids, small holes (no more than two cells from ground on opposite
    /// sides) are filled as the ground around them. The start and goal are
    /// the farthest-apart pair of cells the hexapod can travel between
    /// within 12 m of the map's centre.
    pub fn real_map(pcd: &[u8]) -> Result<Self, SimError> {
        let cloud = parse_pcd(pcd)?;
        let mut points = Vec::new();
        cloud
            .layout()
            .for_each_point(|p| points.push(p))
            .map_err(|e| SimError::MapPoints(e.to_string()))?;
        if points.len() < 100 {
            return Err(SimError::EmptyMap(points.len()));
        }
        let res = RESOLUTION_M as f32;
        let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        for p in &points {
            x0 = x0.min(p[0]);
            y0 = y0.min(p[1]);
            x1 = x1.max(p[0]);
            y1 = y1.max(p[1]);
        }
        let (fx, fy) = ((x0 / res).floor(), (y0 / res).floor());
        // Spans checked as floats first: a far point would saturate the
        // cast (and overflow the + 1).
        let (span_x, span_y) = ((x1 / res).floor() - fx, (y1 / res).floor() - fy);
        if !(span_x.is_finite() && span_y.is_finite() && span_x < 2000.0 && span_y < 2000.0) {
            return Err(SimError::MapPoints(format!(
                "the map spans {:.0} x {:.0} m; at most 2000 x 2000 cells of 0.2 m",
                x1 - x0,
                y1 - y0
            )));
        }
        let (cols, rows) = (span_x as usize + 1, span_y as usize + 1);
        let mut sum = Grid::filled(rows, cols, 0.0f64);
        let mut count = Grid::filled(rows, cols, 0u32);
        for p in &points {
            let c = ((p[0] / res).floor() - fx) as usize;
            let r = ((p[1] / res).floor() - fy) as usize;
            let cell = Cell::new(r.min(rows - 1), c.min(cols - 1));
            sum[cell] += p[2] as f64;
            count[cell] += 1;
        }
        let mut h = Grid::filled(rows, cols, f32::NAN);
        for i in 0..h.len() {
            let cell = h.cell(i);
            if count[cell] > 0 {
                h[cell] = cm((sum[cell] / count[cell] as f64) as f32);
            }
        }
        fill_small_holes(&mut h);
        // World coordinates: the map's own, shifted to a whole number of cells.
        let origin = (fx as f64 * RESOLUTION_M, fy as f64 * RESOLUTION_M);
        let terrain = Terrain::new(h, RESOLUTION_M, origin);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (start, goal) = far_pair_within(&terrain, 12.0, &mut rng);
        let mut world = Self {
            name: "real_map".into(),
            description: "the real outdoor lidar map of hdl_localization (map2.pcd), rasterised"
                .into(),
            terrain,
            start: (start.0, start.1, 0.0),
            goal,
            time_limit_s: 0.0,
        };
        world.time_limit_s = world.default_time_limit();
        Ok(world)
    }
}

/// The terrain's heights with the cells the body cannot stand on (its
/// footprint, `HexapodParams::default().footprint_radius_m` about the
/// cell centre, would overlap a wall or a void) set to NaN.
pub fn body_heights(t: &Terrain) -> HeightMap {
    let robot = super::hexapod::Hexapod::new(
        super::hexapod::HexapodParams::default(),
        super::hexapod::Pose2::ORIGIN,
    );
    let mut h = t.heights().clone();
    for i in 0..h.len() {
        let c = h.cell(i);
        if h[c].is_finite() && !robot.footprint_fits(t, t.cell_centre(c)) {
            h[c] = f32::NAN;
        }
    }
    h
}

/// Height above the lowest ground within [`OBSTACLE_RADIUS_CELLS`] that
/// makes a cell an obstacle [m]: two high steps (walls are 1.2 m).
pub const OBSTACLE_RISE_M: f32 = 0.6;

/// See [`OBSTACLE_RISE_M`].
pub const OBSTACLE_RADIUS_CELLS: i32 = 5;

/// False for the top of a wall or pillar: a cell more than
/// [`OBSTACLE_RISE_M`] above the lowest ground within 1 m.
fn enterable(h: &HeightMap, cell: Cell) -> bool {
    let r = OBSTACLE_RADIUS_CELLS;
    let mut lowest = h[cell];
    for dr in -r..=r {
        for dc in -r..=r {
            if let Some(c) = cell.offset(dr, dc, h.rows(), h.cols()) {
                if h[c].is_finite() {
                    lowest = lowest.min(h[c]);
                }
            }
        }
    }
    h[cell] - lowest <= OBSTACLE_RISE_M
}

/// Lowers the stones on the straight line from start to goal until the
/// goal is reachable (a guard for the fixed `uneven` layout).
fn ensure_reachable(world: &mut World) {
    let mut heights = world.terrain.heights().clone();
    let mut tries = 0;
    while world.optimal_cycles().is_none() && tries < 200 {
        tries += 1;
        let (sx, sy, _) = world.start;
        let (gx, gy) = world.goal;
        let steps = 200;
        for i in 0..=steps {
            let u = i as f64 / steps as f64;
            let (x, y) = (sx + u * (gx - sx), sy + u * (gy - sy));
            if let Some(c) = world.terrain.cell_of(x, y) {
                heights[c] = cm(heights[c] * 0.5);
            }
        }
        world.terrain = Terrain::new(heights.clone(), RESOLUTION_M, world.terrain.origin());
    }
    world.time_limit_s = world.default_time_limit();
}

/// Fills void cells with ground on both sides within two cells (along a row
/// or a column) with the mean of those two: holes the mapping lidar missed.
fn fill_small_holes(h: &mut HeightMap) {
    let src = h.clone();
    for i in 0..src.len() {
        let cell = src.cell(i);
        if src[cell].is_finite() {
            continue;
        }
        let mut found = Vec::new();
        for (dr, dc) in [(0i32, 1i32), (1, 0)] {
            let side = |sign: i32| {
                (1..=2).find_map(|k| {
                    cell.offset(sign * k * dr, sign * k * dc, src.rows(), src.cols())
                        .map(|c| src[c])
                        .filter(|v| v.is_finite())
                })
            };
            if let (Some(a), Some(b)) = (side(1), side(-1)) {
                found.push((a + b) / 2.0);
            }
        }
        if !found.is_empty() {
            h[cell] = cm(found.iter().sum::<f32>() / found.len() as f32);
        }
    }
}

/// A far-apart start and goal on the same reachable ground: from a random
/// ground cell, the reachable cell farthest (in cycles) from it, and from
/// that, the farthest again.
fn far_pair(t: &Terrain, rng: &mut impl Rng) -> ((f64, f64), (f64, f64)) {
    far_pair_within(t, f64::INFINITY, rng)
}

fn far_pair_within(t: &Terrain, radius_m: f64, rng: &mut impl Rng) -> ((f64, f64), (f64, f64)) {
    let body = body_heights(t);
    let h = &body;
    let (x0, y0, x1, y1) = t.bounds();
    let centre = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let near = |c: Cell| {
        let (x, y) = t.cell_centre(c);
        (x - centre.0).hypot(y - centre.1) <= radius_m
    };
    let candidates: Vec<Cell> = (0..h.len())
        .map(|i| h.cell(i))
        .filter(|&c| h[c].is_finite() && near(c) && enterable(t.heights(), c))
        .collect();
    if candidates.is_empty() {
        let c = t.cell_centre(Cell::new(h.rows() / 2, h.cols() / 2));
        return (c, c);
    }
    let dynamics = true_dynamics();
    let farthest = |from: Cell| -> Cell {
        let d = dijkstra::distances(h, &dynamics, from);
        candidates
            .iter()
            .copied()
            .filter(|&c| d[c].is_finite())
            .max_by(|&a, &b| d[a].total_cmp(&d[b]))
            .unwrap_or(from)
    };
    let seed = candidates[rng.random_range(0..candidates.len())];
    let a = farthest(seed);
    let b = farthest(a);
    (t.cell_centre(b), t.cell_centre(a))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_named_world_is_valid_and_reachable() {
        for name in WORLD_NAMES.iter().filter(|n| **n != "real_map") {
            let w = World::named(name, 1, None).unwrap();
            w.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
            let cycles = w
                .optimal_cycles()
                .unwrap_or_else(|| panic!("{name} unreachable"));
            assert!(cycles > 5.0, "{name}: {cycles}");
            assert!(w.time_limit_s > cycles * LIMIT_CYCLE_S);
        }
        assert!(matches!(
            World::named("moon", 0, None),
            Err(SimError::UnknownWorld(_))
        ));
        assert!(matches!(
            World::named("real_map", 0, None),
            Err(SimError::NeedsMap)
        ));
    }

    #[test]
    fn stairs_risers_need_each_gait() {
        let w = World::stairs();
        let h = w.terrain.heights();
        let row = h.rows() / 2;
        let mut risers: Vec<f32> = (1..h.cols())
            .map(|c| cm(h[Cell::new(row, c)] - h[Cell::new(row, c - 1)]))
            .filter(|d| d.abs() > 0.0 && d.abs() < WALL_M / 2.0)
            .collect();
        assert_eq!(risers.len(), 8, "{risers:?}");
        risers.truncate(4);
        assert_eq!(risers, [0.10, 0.15, 0.20, 0.25]);
    }

    #[test]
    fn bad_start_or_goal_is_refused() {
        let mut w = World::narrow();
        w.goal = (100.0, 0.5);
        assert!(w
            .validate()
            .unwrap_err()
            .to_string()
            .contains("off the map"));
        let mut w = World::narrow();
        w.goal = (4.5, 1.0); // inside the dividing wall
        assert!(w.validate().unwrap_err().to_string().contains("obstacle"));
    }
}
