//! Labelled maze sets: GPPN mazes with Dijkstra's optimal actions, one
//! expert action per state with ties broken at random.

use super::*;

/// One maze with its expert labels.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledMaze {
    /// 1 = free, 0 = wall.
    pub free: Grid<u8>,
    /// The goal.
    pub goal: Cell,
    /// Per cell (row-major): the expert's action, or -1 (wall, goal, unreachable).
    pub label: Vec<i8>,
    /// Per cell: bit `a` set if action `a` is optimal there.
    pub optimal: Vec<u8>,
    /// Per cell: steps to the goal under the true dynamics (`u32::MAX` if none).
    pub distance: Vec<u32>,
}

/// Square mazes of one size, labelled.
#[derive(Debug, Clone, PartialEq)]
pub struct MazeSet {
    /// The side.
    pub size: usize,
    /// The maze action set.
    pub mechanism: Mechanism,
    /// The mazes.
    pub mazes: Vec<LabelledMaze>,
}

impl MazeSet {
    /// `n` fresh `m x m` mazes from the core's GPPN generator.
    pub fn generate(mechanism: Mechanism, m: usize, n: usize, rng: &mut ChaCha8Rng) -> Self {
        let mazes = (0..n)
            .map(|_| {
                let mz = maze::generate(m, rng);
                label(mechanism, mz.free, mz.goal, rng)
            })
            .collect();
        Self {
            size: m,
            mechanism,
            mazes,
        }
    }

    /// Labels given mazes (a GPPN dataset's split): `(free, goal)` pairs, all `m x m`.
    pub fn from_mazes(
        mechanism: Mechanism,
        m: usize,
        mazes: impl IntoIterator<Item = (Grid<u8>, Cell)>,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let mazes = mazes
            .into_iter()
            .map(|(free, goal)| label(mechanism, free, goal, rng))
            .collect();
        Self {
            size: m,
            mechanism,
            mazes,
        }
    }

    /// Labelled states (free, not the goal, goal reachable).
    pub fn states(&self) -> usize {
        self.mazes
            .iter()
            .map(|z| z.label.iter().filter(|&&l| l >= 0).count())
            .sum()
    }

    /// Share of labelled states within `k - 1` steps of the goal: the ones a
    /// `k`-step planner can tell the way from.
    pub fn share_within(&self, k: usize) -> f64 {
        let (mut within, mut all) = (0usize, 0usize);
        for z in &self.mazes {
            for (l, d) in z.label.iter().zip(&z.distance) {
                if *l >= 0 {
                    all += 1;
                    within += usize::from((*d as usize) < k);
                }
            }
        }
        within as f64 / all.max(1) as f64
    }
}

pub(super) fn label(
    mechanism: Mechanism,
    free: Grid<u8>,
    goal: Cell,
    rng: &mut ChaCha8Rng,
) -> LabelledMaze {
    let dynamics = Dynamics::maze(mechanism);
    let heights = maze::occupancy_to_heights(&free);
    let dist = dijkstra::distances(&heights, &dynamics, goal);
    let n = free.len();
    let mut label = vec![-1i8; n];
    let mut optimal = vec![0u8; n];
    let mut distance = vec![u32::MAX; n];
    for i in 0..n {
        let cell = free.cell(i);
        if dist[cell].is_finite() {
            distance[i] = dist[cell].round() as u32;
        }
        let best = dijkstra::optimal_actions(&heights, &dynamics, &dist, cell);
        if best.is_empty() {
            continue;
        }
        for &a in &best {
            optimal[i] |= 1 << a;
        }
        label[i] = best[rng.random_range(0..best.len())] as i8;
    }
    LabelledMaze {
        free,
        goal,
        label,
        optimal,
        distance,
    }
}

/// The value walls and unreached cells hold while training on `m x m`
/// mazes: below any path (the goal reward less a step's cost per cell, twice).
pub fn training_floor(m: usize, vi: &ViOptions) -> f32 {
    vi.goal_reward - (vi.living_cost.abs() * (m * m) as f32 * 2.0 + 10.0)
}
