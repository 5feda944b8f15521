//! Batches as tensors: each maze's walls, goal, expert actions and masks,
//! and the neighbourhood geometry every batch shares.

use super::*;

/// A batch of mazes as tensors.
pub struct Batch {
    /// Mazes in the batch.
    pub b: usize,
    /// CIN: each cell's wall pattern, `b * m * m` (u32).
    pub codes: Tensor,
    /// 1 at free cells other than the goal, `b * m*m`.
    pub keep: Arc<Vec<f32>>,
    /// The goal reward at the goal, the floor at walls, 0 elsewhere, `b * m*m`.
    pub fixed: Arc<Vec<f32>>,
    /// VIN: free map and goal map, `(b, 2, m, m)`.
    pub image: Tensor,
    /// The expert action one-hot at labelled states, `(b * m*m, A)`.
    pub target: Tensor,
    /// Labelled states in the batch.
    pub labelled: usize,
}

/// What stays fixed across batches of one maze size.
pub struct Geometry {
    /// Maze side.
    pub m: usize,
    /// Actions.
    pub actions: usize,
    /// Patch side `F`.
    pub f: usize,
    /// For every cell and 3 x 3 patch slot, the index in `V` with one slot
    /// appended (`m*m` = outside), `m*m*9` (u32).
    pub neighbours: Tensor,
    /// `neighbours` as the fused backup reads it.
    pub neighbour_index: Arc<Vec<u32>>,
    /// The floor value.
    pub floor: f32,
    /// Per action `r_n * cost`.
    pub reward: Arc<Vec<f32>>,
    /// The goal reward.
    pub goal_reward: f32,
}

impl Geometry {
    /// The layout of `m x m` mazes under `mechanism`.
    pub fn new(m: usize, mechanism: Mechanism, device: &Device) -> candle_core::Result<Self> {
        let dynamics = Dynamics::maze(mechanism);
        let f = 2 * dynamics.actions.reach() + 1;
        if f != 3 {
            return Err(candle_core::Error::Msg(format!(
                "maze actions reach one cell, not {}",
                f / 2
            )));
        }
        let idx = crate::vin::neighbour_index(m, m);
        let vi = ViOptions::default();
        let reward: Vec<f32> = dynamics
            .actions
            .actions
            .iter()
            .map(|a| vi.living_cost * a.cost)
            .collect();
        let actions = reward.len();
        Ok(Self {
            m,
            actions,
            f,
            neighbours: Tensor::from_vec(idx.clone(), m * m * f * f, device)?,
            neighbour_index: Arc::new(idx),
            floor: training_floor(m, &vi),
            reward: Arc::new(reward),
            goal_reward: vi.goal_reward,
        })
    }

    /// The tensors of `mazes`.
    pub fn batch(&self, mazes: &[&LabelledMaze], device: &Device) -> candle_core::Result<Batch> {
        let (m, f, a_count) = (self.m, self.f, self.actions);
        let mm = m * m;
        let b = mazes.len();
        let r = (f / 2) as i64;
        let mut codes = Vec::with_capacity(b * mm);
        let mut keep = vec![0.0f32; b * mm];
        let mut fixed = vec![0.0f32; b * mm];
        let mut image = vec![0.0f32; b * 2 * mm];
        let mut target = vec![0.0f32; b * mm * a_count];
        let mut labelled = 0;
        for (bi, z) in mazes.iter().enumerate() {
            let free = z.free.as_slice();
            for i in 0..mm {
                let (row, col) = ((i / m) as i64, (i % m) as i64);
                let mut code = 0u32;
                let mut bit = 0;
                for dr in -r..=r {
                    for dc in -r..=r {
                        let (y, x) = (row + dr, col + dc);
                        if y >= 0
                            && x >= 0
                            && y < m as i64
                            && x < m as i64
                            && free[(y * m as i64 + x) as usize] != 0
                        {
                            code |= 1 << bit;
                        }
                        bit += 1;
                    }
                }
                codes.push(code);
                let o = bi * mm + i;
                let is_goal = i == z.goal.row * m + z.goal.col;
                if free[i] == 0 {
                    fixed[o] = self.floor;
                } else if is_goal {
                    fixed[o] = self.goal_reward;
                } else {
                    keep[o] = 1.0;
                }
                image[bi * 2 * mm + i] = f32::from(free[i] != 0);
                if is_goal {
                    image[bi * 2 * mm + mm + i] = 1.0;
                }
                if z.label[i] >= 0 {
                    target[o * a_count + z.label[i] as usize] = 1.0;
                    labelled += 1;
                }
            }
        }
        Ok(Batch {
            b,
            codes: Tensor::from_vec(codes, b * mm, device)?,
            keep: Arc::new(keep),
            fixed: Arc::new(fixed),
            image: Tensor::from_vec(image, (b, 2, m, m), device)?,
            target: Tensor::from_vec(target, (b * mm, a_count), device)?,
            labelled,
        })
    }
}
