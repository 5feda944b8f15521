//! GPPN's metrics: over every state from which the goal is reachable, follow the
//! argmax policy deterministically under the *true* dynamics; %Suc counts the
//! states that reach the goal, %Opt those that reach it at exactly the Dijkstra
//! cost. No step cap: a loop (including a move that fails) is a failure.

use serde::Serialize;

use super::env::Dynamics;
use super::grid::{Cell, Grid, HeightMap};

/// Counts for one map (or summed over many).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Score {
    /// States scored (free, not the goal, goal reachable).
    pub states: u64,
    /// States whose rollout reached the goal.
    pub success: u64,
    /// States whose rollout reached the goal at the optimal cost.
    pub optimal: u64,
}

impl Score {
    /// Adds another score.
    pub fn add(&mut self, other: Score) {
        self.states += other.states;
        self.success += other.success;
        self.optimal += other.optimal;
    }

    /// %Opt.
    pub fn pct_opt(&self) -> f64 {
        100.0 * self.optimal as f64 / self.states.max(1) as f64
    }

    /// %Suc.
    pub fn pct_suc(&self) -> f64 {
        100.0 * self.success as f64 / self.states.max(1) as f64
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Outcome {
    Unknown,
    OnStack,
    Fails,
    Reaches(f64),
}

/// Scores `policy` (-1 = no action) on `map` toward `goal` with ground-truth
/// distances `dist` from [`super::dijkstra::distances`]. With slip, the policy
/// is followed as if no move slipped and each move is charged its expected cost.
pub fn score_policy(
    map: &HeightMap,
    dynamics: &Dynamics,
    goal: Cell,
    policy: &Grid<i8>,
    dist: &Grid<f64>,
) -> Score {
    let n = map.len();
    // Expected cost of a move that slips with probability `slip` (as Dijkstra counts it).
    let scale = 1.0 / (1.0 - dynamics.slip.clamp(0.0, 0.999) as f64);
    let mut outcome = vec![Outcome::Unknown; n];
    outcome[map.index(goal)] = Outcome::Reaches(0.0);
    let mut score = Score::default();
    let mut stack: Vec<usize> = Vec::new();
    for start in 0..n {
        let cell = map.cell(start);
        if cell == goal || !dist[cell].is_finite() {
            continue;
        }
        // Walk until a known outcome, then unwind.
        let mut cur = start;
        let tail = loop {
            match outcome[cur] {
                Outcome::Unknown => {}
                Outcome::OnStack => break Outcome::Fails,
                known => break known,
            }
            outcome[cur] = Outcome::OnStack;
            stack.push(cur);
            let a = policy.as_slice()[cur];
            let c = map.cell(cur);
            if a < 0 || a as usize >= dynamics.actions.len() {
                break Outcome::Fails;
            }
            let next = dynamics.step(map, c, a as usize);
            if next == c {
                break Outcome::Fails;
            }
            cur = map.index(next);
        };
        let mut acc = tail;
        while let Some(p) = stack.pop() {
            acc = match acc {
                Outcome::Reaches(d) => {
                    let a = policy.as_slice()[p] as usize;
                    Outcome::Reaches(d + dynamics.actions.actions[a].cost as f64 * scale)
                }
                _ => Outcome::Fails,
            };
            outcome[p] = acc;
        }
        score.states += 1;
        if let Outcome::Reaches(d) = outcome[start] {
            score.success += 1;
            if (d - dist[cell]).abs() <= 1e-6 * dist[cell].max(1.0) {
                score.optimal += 1;
            }
        }
    }
    score
}
