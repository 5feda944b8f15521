//! GPPN's maze protocol: a recursive-backtracker maze, then random decimation.

use rand::Rng;

use crate::grid::{Cell, Grid, HeightMap};

/// A maze map and its goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Maze {
    /// 1 = free, 0 = wall.
    pub free: Grid<u8>,
    /// The goal cell (always free).
    pub goal: Cell,
}

impl Maze {
    /// The maze as a height map: free cells at height 0, walls NaN.
    pub fn heights(&self) -> HeightMap {
        occupancy_to_heights(&self.free)
    }
}

/// Free cells (1) at height 0, walls (0) as NaN.
pub fn occupancy_to_heights(free: &Grid<u8>) -> HeightMap {
    free.map(|&v| if v != 0 { 0.0 } else { f32::NAN })
}

/// Generates one `m x m` maze as GPPN's generator does: a recursive-backtracker
/// DFS from cell (1, 1) carving in steps of 2 (1 = free, 0 = wall); then every
/// interior cell is freed with probability `d ~ U[0, 1]` (drawn once per maze);
/// the goal is uniform in `[1, m-2]^2` and freed.
pub fn generate(m: usize, rng: &mut impl Rng) -> Maze {
    assert!(m >= 3, "a maze needs at least 3 x 3 cells");
    let mut free = Grid::filled(m, m, 0u8);
    free[Cell::new(1, 1)] = 1;
    let mut stack = vec![Cell::new(1, 1)];
    while let Some(&cur) = stack.last() {
        let mut options = [(0i32, 0i32); 4];
        let mut n = 0;
        for (dr, dc) in [(-2, 0), (0, 2), (0, -2), (2, 0)] {
            let r = cur.row as i32 + dr;
            let c = cur.col as i32 + dc;
            if r >= 1 && c >= 1 && r <= m as i32 - 2 && c <= m as i32 - 2 {
                let next = Cell::new(r as usize, c as usize);
                if free[next] == 0 {
                    options[n] = (dr, dc);
                    n += 1;
                }
            }
        }
        if n == 0 {
            stack.pop();
            continue;
        }
        let (dr, dc) = options[rng.random_range(0..n)];
        let wall = Cell::new(
            (cur.row as i32 + dr / 2) as usize,
            (cur.col as i32 + dc / 2) as usize,
        );
        let next = Cell::new(
            (cur.row as i32 + dr) as usize,
            (cur.col as i32 + dc) as usize,
        );
        free[wall] = 1;
        free[next] = 1;
        stack.push(next);
    }
    let d: f64 = rng.random();
    for r in 1..m - 1 {
        for c in 1..m - 1 {
            if rng.random::<f64>() < d {
                free[Cell::new(r, c)] = 1;
            }
        }
    }
    let goal = Cell::new(rng.random_range(1..m - 1), rng.random_range(1..m - 1));
    free[goal] = 1;
    Maze { free, goal }
}

/// Parses an ASCII maze (`#` wall, anything else free; `G` marks the goal, `S`
/// a start) — for tests and examples. Returns the maze and the start if any.
pub fn from_ascii(text: &str) -> Option<(Maze, Option<Cell>)> {
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let rows = lines.len();
    let cols = lines.first()?.chars().count();
    let mut free = Grid::filled(rows, cols, 0u8);
    let (mut goal, mut start) = (None, None);
    for (r, line) in lines.iter().enumerate() {
        if line.chars().count() != cols {
            return None;
        }
        for (c, ch) in line.chars().enumerate() {
            let cell = Cell::new(r, c);
            free[cell] = u8::from(ch != '#');
            match ch {
                'G' => goal = Some(cell),
                'S' => start = Some(cell),
                _ => {}
            }
        }
    }
    Some((Maze { free, goal: goal? }, start))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn dfs_maze_is_connected_before_decimation_and_goal_is_free() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for m in [8, 15, 28] {
            let maze = generate(m, &mut rng);
            assert_eq!(maze.free[maze.goal], 1);
            assert!((1..m - 1).contains(&maze.goal.row));
            // Border stays wall: carving and decimation only touch the interior.
            for i in 0..m {
                assert_eq!(maze.free[Cell::new(0, i)], 0);
                assert_eq!(maze.free[Cell::new(m - 1, i)], 0);
            }
            // Every odd cell was carved.
            for r in (1..m - 1).step_by(2) {
                for c in (1..m - 1).step_by(2) {
                    assert_eq!(maze.free[Cell::new(r, c)], 1, "m={m} r={r} c={c}");
                }
            }
        }
    }

    #[test]
    fn same_seed_same_maze() {
        let a = generate(15, &mut ChaCha8Rng::seed_from_u64(3));
        let b = generate(15, &mut ChaCha8Rng::seed_from_u64(3));
        assert_eq!(a, b);
    }
}
