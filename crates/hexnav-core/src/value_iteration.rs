//! The value-iteration module: `Q(s,a) = R(s,a) + gamma * sum_s' P(s'|s,a) V(s')`,
//! `V(s) = max_a Q(s,a)`, with a sparse reward (`r_p` at the absorbing goal, a
//! living cost `r_n` scaled by each action's cost elsewhere).
//!
//! Two schedules reach the same fixed point:
//! - [`Schedule::Jacobi`]: the paper's network, full synchronous sweeps up to `K`
//!   with early stop at `max |dV| < eps` — the reference.
//! - [`Schedule::Prioritised`]: asynchronous Bellman backups in order of
//!   decreasing value, re-evaluating only cells next to a changed one. Each
//!   backup solves the self-loop term exactly
//!   (`V = max_a (R + gamma * sum_{s' != s} P V(s')) / (1 - gamma P(s|s,a))`,
//!   the same fixed point), so under deterministic kernels every cell's value
//!   is set once and the schedule is Dijkstra's algorithm. Under stochastic
//!   kernels a cell may rise several times; every rise is passed on to the
//!   cells that depend on it, so when the queue empties no backup can raise
//!   a value.
//!
//! Cells the goal cannot be reached from hold a floor value worse than any path.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::grid::{Cell, Grid};
use super::kernels::{Kernels, NOT_A_STATE};

/// Sweep schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Schedule {
    /// Synchronous full sweeps (the paper's network).
    Jacobi,
    /// Value-ordered asynchronous backups of changed neighbourhoods.
    #[default]
    Prioritised,
}

/// Value-iteration settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViOptions {
    /// Reward at the goal, `r_p`.
    pub goal_reward: f32,
    /// Living cost per unit of action cost, `r_n` (negative).
    pub living_cost: f32,
    /// Discount. 1.0 by default: in f32, gamma < 1 makes distant cells tie.
    pub gamma: f32,
    /// Sweep cap `K` (for the prioritised schedule: `K x states` backups).
    pub max_sweeps: usize,
    /// Early stop once no value changes by more than this.
    pub eps: f32,
    /// Which schedule to run.
    pub schedule: Schedule,
}

impl Default for ViOptions {
    fn default() -> Self {
        Self {
            goal_reward: 10.0,
            living_cost: -0.5,
            gamma: 1.0,
            max_sweeps: 100_000,
            eps: 1e-3,
            schedule: Schedule::Prioritised,
        }
    }
}

/// The result of value iteration over a whole grid.
#[derive(Debug, Clone)]
pub struct ValueMap {
    /// `V(s)` per cell; non-states and cells with no way to the goal hold `floor`.
    pub values: Grid<f32>,
    /// `argmax_a Q(s,a)` per cell; -1 at the goal, non-states and unreachable cells.
    pub policy: Grid<i8>,
    /// The floor value.
    pub floor: f32,
    /// Sweeps (Jacobi) or backups / states, rounded up (prioritised).
    pub iterations: usize,
    /// Cell backups performed.
    pub backups: usize,
    /// False if the sweep cap stopped it before `eps` was reached.
    pub converged: bool,
}

impl ValueMap {
    /// True if the goal is reachable from `cell` under the kernels.
    pub fn reaches_goal(&self, cell: Cell) -> bool {
        self.values.get(cell).is_some_and(|&v| v > self.floor)
    }
}

#[derive(Clone, Copy, PartialEq)]
struct Entry(f32, u32);
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0).then(other.1.cmp(&self.1))
    }
}

struct Solver<'a> {
    k: &'a Kernels,
    /// Asked between backups: true = give up (a newer request came).
    stop: &'a dyn Fn() -> bool,
    stopped: std::cell::Cell<bool>,
    o: ViOptions,
    /// Per action: `living_cost * cost`.
    reward: Vec<f32>,
    /// Per kernel-action: `1 / (1 - gamma * p_self)`, or 0 if the action never moves.
    inv_move: Vec<f32>,
    floor: f32,
    goal: usize,
}

impl<'a> Solver<'a> {
    fn new(k: &'a Kernels, goal: Cell, o: ViOptions, stop: &'a dyn Fn() -> bool) -> Self {
        let reward: Vec<f32> = k.action_cost.iter().map(|c| o.living_cost * c).collect();
        let inv_move: Vec<f32> = k
            .p_self
            .iter()
            .map(|&p| {
                let m = 1.0 - o.gamma * p;
                if m > 1e-6 {
                    1.0 / m
                } else {
                    0.0
                }
            })
            .collect();
        // Below any real path: the dearest possible step (cost over the chance
        // of moving at all) taken once per state, twice over.
        let a_count = k.num_actions.max(1);
        let worst_step = inv_move
            .iter()
            .enumerate()
            .filter(|(_, &inv)| inv > 0.0)
            .map(|(ka, &inv)| reward[ka % a_count].abs() * inv)
            .fold(1.0f32, f32::max);
        let states = k.num_states().max(1) as f32;
        let floor = o.goal_reward - (worst_step.max(o.living_cost.abs()) * states * 2.0 + 10.0);
        Self {
            stop,
            stopped: std::cell::Cell::new(false),
            k,
            o,
            reward,
            inv_move,
            floor,
            goal: k.padded_index(goal),
        }
    }

    /// The self-loop-eliminated backup of padded cell `p`: its new value and
    /// the action that gives it (`usize::MAX` if no action moves).
    #[inline]
    fn best(&self, v: &[f32], p: usize) -> (f32, usize) {
        let k = self.k;
        let kid = k.kernel_of[p] as usize;
        let a_count = k.num_actions;
        let mut best = (self.floor, usize::MAX);
        for a in 0..a_count {
            let ka = kid * a_count + a;
            let inv = self.inv_move[ka];
            if inv == 0.0 {
                continue;
            }
            let q = self.eliminated(v, p, ka, a);
            if q > best.0 {
                best = (q, a);
            }
        }
        best
    }

    /// The self-loop-eliminated value of action `a` (kernel-action `ka`)
    /// at padded cell `p`: `(R + gamma * sum_{s' != p} P V(s')) / (1 - gamma P(p|p,a))`.
    #[inline]
    fn eliminated(&self, v: &[f32], p: usize, ka: usize, a: usize) -> f32 {
        let k = self.k;
        let mut acc = 0.0f32;
        for e in k.starts[ka] as usize..k.starts[ka + 1] as usize {
            acc += k.prob[e] * v[(p as isize + k.delta[e] as isize) as usize];
        }
        (self.reward[a] + self.o.gamma * acc) * self.inv_move[ka]
    }

    /// The self-loop-eliminated backup of padded cell `p`.
    #[inline]
    fn backup(&self, v: &[f32], p: usize) -> f32 {
        self.best(v, p).0
    }

    /// `Q(s,a)` including the self term, at the fixed point `v`.
    #[inline]
    fn q(&self, v: &[f32], p: usize, a: usize) -> f32 {
        let k = self.k;
        let ka = k.kernel_of[p] as usize * k.num_actions + a;
        let mut acc = k.p_self[ka] * v[p];
        for e in k.starts[ka] as usize..k.starts[ka + 1] as usize {
            acc += k.prob[e] * v[(p as isize + k.delta[e] as isize) as usize];
        }
        self.reward[a] + self.o.gamma * acc
    }

    /// Jacobi sweeps with the self term inside the sum (the paper's network).
    fn jacobi(&self, v: &mut Vec<f32>, states: &[usize]) -> (usize, usize, bool) {
        let mut next = v.clone();
        let mut sweeps = 0;
        let a_count = self.k.num_actions;
        while sweeps < self.o.max_sweeps {
            if (self.stop)() {
                self.stopped.set(true);
                return (sweeps, sweeps * states.len(), false);
            }
            sweeps += 1;
            let mut change = 0.0f32;
            for &p in states {
                if p == self.goal {
                    continue;
                }
                let mut best = self.floor;
                for a in 0..a_count {
                    let q = self.q(v, p, a);
                    if q > best {
                        best = q;
                    }
                }
                change = change.max((best - v[p]).abs());
                next[p] = best;
            }
            std::mem::swap(v, &mut next);
            if change < self.o.eps {
                return (sweeps, sweeps * states.len(), true);
            }
        }
        (sweeps, sweeps * states.len(), false)
    }

    /// Prioritised asynchronous backups starting from the cells in `heap`
    /// (each already holding its queued value). A popped cell's
    /// predecessors are found through its neighbourhood: every cell within
    /// the patch radius whose kernel has an action with an outcome at that
    /// offset (one bit mask per distinct kernel and offset, so the setup
    /// costs the distinct kernels, not the cells).
    fn prioritised(
        &self,
        v: &mut [f32],
        mut heap: BinaryHeap<Entry>,
        n_states: usize,
    ) -> (usize, bool) {
        let budget = self.o.max_sweeps.saturating_mul(n_states.max(1));
        let k = self.k;
        let a_count = k.num_actions.max(1);
        let PredecessorMasks {
            masks,
            deltas,
            offsets,
            words,
        } = self.predecessor_masks();

        // The value each cell is queued with (NaN = not queued): an entry is
        // current while it matches, even if the cell has since risen a little.
        let mut queued = vec![f32::NAN; v.len()];
        for e in heap.iter() {
            queued[e.1 as usize] = e.0;
        }
        let mut backups = 0usize;
        if (self.stop)() {
            self.stopped.set(true);
            return (backups, false);
        }
        let mut next_check = 4096usize;
        while let Some(Entry(val, p)) = heap.pop() {
            let p = p as usize;
            if val != queued[p] {
                continue; // superseded by a later entry
            }
            queued[p] = f32::NAN;
            // Values only rise, so only the actions with an outcome at p can
            // improve their state.
            for (o, &d) in deltas.iter().enumerate() {
                let s = (p as isize - d) as usize;
                let kid = k.kernel_of[s];
                if d == 0 || s == self.goal || kid == NOT_A_STATE {
                    continue;
                }
                let base = (kid as usize * offsets + o) * words;
                for w in 0..words {
                    let mut bits = masks[base + w];
                    while bits != 0 {
                        let a = w * 64 + bits.trailing_zeros() as usize;
                        bits &= bits - 1;
                        backups += 1;
                        let new = self.eliminated(v, s, kid as usize * a_count + a, a);
                        if new > v[s] {
                            v[s] = new;
                            // Queue unless already queued (that entry will
                            // pass the rise on when it is popped).
                            if queued[s].is_nan() || queued[s] < new - self.o.eps * 0.01 {
                                queued[s] = new;
                                heap.push(Entry(new, s as u32));
                            }
                        }
                    }
                }
            }
            if backups > budget {
                return (backups, false);
            }
            if backups >= next_check {
                next_check = backups + 4096;
                if (self.stop)() {
                    self.stopped.set(true);
                    return (backups, false);
                }
            }
        }
        // Every rise was passed on to the cells that depend on it, so no
        // backup can raise a value now: the fixed point, under stochastic
        // kernels as under deterministic ones.
        (backups, true)
    }

    /// For each distinct kernel and neighbourhood offset, the actions that
    /// can move there (actions that never move are left out).
    fn predecessor_masks(&self) -> PredecessorMasks {
        let k = self.k;
        let a_count = k.num_actions.max(1);
        let r = k.radius as isize;
        let side = 2 * k.radius + 1;
        let offsets = side * side;
        let pc = k.padded_cols() as isize;
        let words = a_count.div_ceil(64);
        let kernels = k.p_self.len() / a_count;
        let mut masks = vec![0u64; kernels * offsets * words];
        for kid in 0..kernels {
            for a in 0..a_count {
                let ka = kid * a_count + a;
                if self.inv_move[ka] == 0.0 {
                    continue;
                }
                for e in k.starts[ka] as usize..k.starts[ka + 1] as usize {
                    let d = k.delta[e] as isize;
                    let dr = (d + r).div_euclid(pc);
                    let dc = d - dr * pc;
                    let o = ((dr + r) * side as isize + dc + r) as usize;
                    masks[(kid * offsets + o) * words + a / 64] |= 1 << (a % 64);
                }
            }
        }
        let deltas = (0..offsets)
            .map(|o| ((o / side) as isize - r) * pc + (o % side) as isize - r)
            .collect();
        PredecessorMasks {
            masks,
            deltas,
            offsets,
            words,
        }
    }
}

/// Which actions of which kernel reach which offset of the neighbourhood.
struct PredecessorMasks {
    /// `masks[(kernel * offsets + o) * words + w]`: bit `a` set when action
    /// `a` of that kernel can move to offset `o`.
    masks: Vec<u64>,
    /// The padded-index step of each offset.
    deltas: Vec<isize>,
    /// Offsets in the neighbourhood, `(2 radius + 1)^2`.
    offsets: usize,
    /// 64-bit words per action mask.
    words: usize,
}

/// Runs value iteration toward `goal` over `kernels`. `warm_start`, if given,
/// is a previous value map of the same shape to start from.
pub fn value_iteration(
    kernels: &Kernels,
    goal: Cell,
    options: ViOptions,
    warm_start: Option<&Grid<f32>>,
) -> ValueMap {
    value_iteration_until(kernels, goal, options, warm_start, &|| false).expect("never stopped")
}

/// [`value_iteration`] that asks `stop` every few thousand backups (and
/// every sweep) and gives up, returning `None`, once it says true: a
/// planner's cancel check for a request that a newer one replaced.
pub fn value_iteration_until(
    kernels: &Kernels,
    goal: Cell,
    options: ViOptions,
    warm_start: Option<&Grid<f32>>,
    stop: &dyn Fn() -> bool,
) -> Option<ValueMap> {
    let solver = Solver::new(kernels, goal, options, stop);
    let n = kernels.kernel_of.len();
    let states: Vec<usize> = (0..n)
        .filter(|&p| kernels.kernel_of[p] != NOT_A_STATE)
        .collect();
    let mut v = vec![solver.floor; n];
    let goal_p = solver.goal;
    let goal_is_state = kernels.is_state(goal);
    if let Some(w) = warm_start.filter(|w| w.rows() == kernels.rows && w.cols() == kernels.cols) {
        for &p in &states {
            let x = w[kernels.cell_of(p)];
            v[p] = if x.is_finite() {
                x.max(solver.floor)
            } else {
                solver.floor
            };
        }
    }
    if goal_is_state {
        v[goal_p] = options.goal_reward;
    }

    let (iterations, backups, converged) = if !goal_is_state {
        for &p in &states {
            v[p] = solver.floor;
        }
        (0, 0, true)
    } else {
        match options.schedule {
            Schedule::Jacobi => solver.jacobi(&mut v, &states),
            Schedule::Prioritised => {
                let heap = if warm_start.is_some() {
                    repair_warm_start(&solver, &mut v, &states)
                } else {
                    BinaryHeap::from(vec![Entry(options.goal_reward, goal_p as u32)])
                };
                let (backups, converged) = solver.prioritised(&mut v, heap, states.len());
                (backups.div_ceil(states.len().max(1)), backups, converged)
            }
        }
    };

    if solver.stopped.get() {
        return None;
    }
    // Policy: argmax_a Q(s,a) at the fixed point.
    let mut policy = Grid::filled(kernels.rows, kernels.cols, -1i8);
    let mut values = Grid::filled(kernels.rows, kernels.cols, solver.floor);
    for &p in &states {
        let cell = kernels.cell_of(p);
        values[cell] = v[p];
        if p == goal_p || v[p] <= solver.floor {
            continue;
        }
        // The action of the self-loop-eliminated backup: at the fixed point
        // the one whose Q (self term included) is V, and actions that never
        // move are not looked at.
        let (_, a) = solver.best(&v, p);
        policy[cell] = if a == usize::MAX { -1 } else { a as i8 };
    }
    Some(ValueMap {
        values,
        policy,
        floor: solver.floor,
        iterations,
        backups,
        converged,
    })
}

/// Makes a warm-start value map a valid lower bound for the prioritised
/// schedule, and queues only what can change: every cell whose value is
/// higher than its backup (an overestimate, e.g. an obstacle appeared), and
/// every cell whose best action depends on one, is reset to the floor; then
/// the reset cells and those whose backup beats their value are backed up
/// and queued. Cells already at their backup stay out of the queue: their
/// values do not move, so nothing that depends on them has to be looked at
/// again (a replan on a window that changed a little touches a little).
fn repair_warm_start(solver: &Solver<'_>, v: &mut [f32], states: &[usize]) -> BinaryHeap<Entry> {
    let k = solver.k;
    let tol = solver.o.eps.max(1e-4) * 4.0;
    let n = v.len();
    // Dependents (reverse edges of each cell's best action), as pairs
    // (outcome cell, cell) sorted into one flat array below.
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    let mut invalid: Vec<usize> = Vec::new();
    let mut improvable: Vec<usize> = Vec::new();
    for &p in states {
        if p == solver.goal {
            continue;
        }
        let (b, a) = solver.best(v, p);
        if v[p] > solver.floor {
            if b < v[p] - tol || a == usize::MAX {
                invalid.push(p);
                continue;
            }
            let ka = k.kernel_of[p] as usize * k.num_actions + a;
            for e in k.starts[ka] as usize..k.starts[ka + 1] as usize {
                let s = (p as isize + k.delta[e] as isize) as usize;
                pairs.push((s as u32, p as u32));
            }
        }
        if b > v[p] {
            improvable.push(p);
        }
    }
    let mut start = vec![0u32; n + 1];
    for &(s, _) in &pairs {
        start[s as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut dependents = vec![0u32; pairs.len()];
    for &(s, p) in &pairs {
        dependents[fill[s as usize] as usize] = p;
        fill[s as usize] += 1;
    }
    drop((pairs, fill));

    let mut seeds = Vec::new();
    let mut stack = invalid;
    while let Some(p) = stack.pop() {
        if v[p] <= solver.floor {
            continue;
        }
        v[p] = solver.floor;
        seeds.push(p);
        let deps = &dependents[start[p] as usize..start[p + 1] as usize];
        stack.extend(deps.iter().map(|&d| d as usize));
    }
    // Resetting only lowers values, so a cell that was not improvable
    // before is not now; the reset cells and the improvable ones are
    // backed up again on the repaired values and queued if they rise.
    seeds.extend(improvable);
    let mut heap = BinaryHeap::with_capacity(seeds.len());
    for p in seeds {
        let b = solver.backup(v, p);
        if b > v[p] {
            v[p] = b;
            heap.push(Entry(b, p as u32));
        }
    }
    heap
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actions::Mechanism;
    use crate::env::{maze, Dynamics};

    #[test]
    fn a_stop_check_that_says_stop_gives_up_and_one_that_never_does_changes_nothing() {
        let (mz, _) = maze::from_ascii("S...\n.##.\n...G\n").unwrap();
        let k = Kernels::from_dynamics(&mz.heights(), &Dynamics::maze(Mechanism::News));
        for schedule in [Schedule::Prioritised, Schedule::Jacobi] {
            let o = ViOptions {
                schedule,
                ..ViOptions::default()
            };
            assert!(value_iteration_until(&k, mz.goal, o, None, &|| true).is_none());
            let a = value_iteration(&k, mz.goal, o, None);
            let b = value_iteration_until(&k, mz.goal, o, None, &|| false).unwrap();
            assert_eq!(a.values.as_slice(), b.values.as_slice());
            assert_eq!(a.policy.as_slice(), b.policy.as_slice());
        }
    }
}
