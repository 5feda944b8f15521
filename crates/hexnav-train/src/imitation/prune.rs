//! The pruning threshold an end-to-end CIN is exported with, chosen on the
//! validation split.

use super::*;

/// The pruning thresholds [`calibrate_prune`] tries.
pub const PRUNE_CANDIDATES: [f32; 7] = [0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4];

/// The metadata key of the calibrated threshold in CIN's weight file.
pub const PRUNE_KEY: &str = "planning_prune_below";

/// Chooses the kernel pruning threshold the planner should use with an end
/// to end module: for every candidate, the core planner (pruned kernels,
/// value iteration to convergence) on the validation mazes, scored with
/// GPPN's %Opt; the smallest threshold with the best score wins (the search
/// stops at the first perfect score). Returns it and every tried
/// candidate's %Opt.
///
/// Imitation only asks that `argmax Q` be right after `K` steps, so the
/// module's most likely outcomes are the real moves but its small
/// probabilities are free to be anything that ranks actions well after `K`
/// steps; planned to convergence those tails mislead. The threshold is a
/// planning setting chosen on validation data, like any hyperparameter.
pub fn calibrate_prune(model: &CapabilityModel, valid: &MazeSet) -> (f32, Vec<(f32, f64)>) {
    use hexnav_core::kernels::{KernelOptions, Kernels, PatchCache};
    use hexnav_core::metrics::{score_policy, Score};
    use hexnav_core::value_iteration::value_iteration;
    let dynamics = Dynamics::maze(valid.mechanism);
    let mut scores = Vec::new();
    for &prune in &PRUNE_CANDIDATES {
        let options = KernelOptions {
            prune_below: prune,
            ..KernelOptions::default()
        };
        let mut cache = PatchCache::new();
        let mut score = Score::default();
        for z in &valid.mazes {
            let heights = maze::occupancy_to_heights(&z.free);
            let kernels = Kernels::from_model(&heights, model, 1.0, options, &mut cache);
            let values = value_iteration(&kernels, z.goal, ViOptions::default(), None);
            let dist = dijkstra::distances(&heights, &dynamics, z.goal);
            score.add(score_policy(
                &heights,
                &dynamics,
                z.goal,
                &values.policy,
                &dist,
            ));
        }
        let pct = score.pct_opt();
        scores.push((prune, pct));
        if pct >= 100.0 {
            // No larger threshold can score higher, and the smallest wins.
            break;
        }
    }
    let best = scores.iter().map(|s| s.1).fold(f64::NEG_INFINITY, f64::max);
    let chosen = scores
        .iter()
        .find(|s| s.1 >= best)
        .map_or(PRUNE_CANDIDATES[0], |s| s.0);
    (chosen, scores)
}
