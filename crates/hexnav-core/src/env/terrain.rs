//! Varied terrain: hills, terraces, steps, walls with gaps and holes.

use rand::Rng;

use crate::grid::{Cell, Grid, HeightMap};

/// A terrain map and its goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Terrain {
    /// Heights in metres; NaN = no ground.
    pub heights: HeightMap,
    /// The goal cell (always has ground).
    pub goal: Cell,
}

/// How the generator shapes terrain; heights scale with `climb_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerrainOptions {
    /// The reference climb limit; features are sized around it so that some
    /// height differences are climbable and some are not.
    pub climb_m: f32,
    /// Heights are rounded to multiples of this (`None` = continuous).
    pub quantum_m: Option<f32>,
}

/// The benchmark's height quantum relative to the climb limit: 2 cm at a
/// 0.25 m limit. The limit then falls midway between two height steps
/// (0.24 m climbs, 0.26 m does not), so every move is 4% of the limit or more
/// from it. With continuous heights some moves lie arbitrarily close to the
/// limit, and a planner whose limit is off by 1e-4 relative already loses
/// optimality on 100 x 100 maps (see the README): no learned threshold is
/// that exact, so the benchmark, like a height map stored in 2 cm steps, is
/// quantised.
pub const BENCHMARK_QUANTUM: f32 = 0.08;

impl TerrainOptions {
    /// The benchmark generator for limit `climb_m`: quantised heights.
    pub fn benchmark(climb_m: f32) -> Self {
        Self {
            climb_m,
            quantum_m: Some(climb_m * BENCHMARK_QUANTUM),
        }
    }

    /// Continuous heights.
    pub fn continuous(climb_m: f32) -> Self {
        Self {
            climb_m,
            quantum_m: None,
        }
    }
}

impl Default for TerrainOptions {
    fn default() -> Self {
        Self::benchmark(0.25)
    }
}

fn quantise(h: &mut [f32], quantum_m: Option<f32>) {
    if let Some(q) = quantum_m.filter(|q| *q > 0.0) {
        for v in h.iter_mut().filter(|v| v.is_finite()) {
            *v = (*v / q).round() * q;
        }
    }
}

/// Generates one `m x m` terrain map with a random mix of hills, terraces,
/// raised steps, walls with gaps and holes, and a goal on ground.
pub fn generate(m: usize, options: TerrainOptions, rng: &mut impl Rng) -> Terrain {
    let c = options.climb_m;
    let mut h = vec![0.0f32; m * m];
    add_hills(&mut h, m, c, rng);
    // Terraces: quantise the hills into flat levels.
    if rng.random_bool(0.35) {
        let level = rng.random_range(0.4..2.0) * c;
        for v in &mut h {
            *v = (*v / level).round() * level;
        }
    }
    add_steps(&mut h, m, c, rng);
    add_walls(&mut h, m, c, rng);
    add_holes(&mut h, m, rng);
    quantise(&mut h, options.quantum_m);
    with_goal_on_ground(h, m, rng)
}

/// Smooth hills: a few Gaussian bumps and dips whose slopes straddle the
/// limit `c`.
fn add_hills(h: &mut [f32], m: usize, c: f32, rng: &mut impl Rng) {
    let mf = m as f32;
    let hills = rng.random_range(0..=(2 + m / 6).min(12));
    for _ in 0..hills {
        let (cr, cc) = (rng.random_range(0.0..mf), rng.random_range(0.0..mf));
        let sigma = rng.random_range(1.5..(mf / 3.0).max(2.0));
        // Peak slope of a Gaussian is ~0.61 A / sigma per cell.
        let slope = rng.random_range(0.2..2.0) * c;
        let amp = slope * sigma / 0.61 * if rng.random_bool(0.3) { -1.0 } else { 1.0 };
        for r in 0..m {
            for col in 0..m {
                let d2 = (r as f32 - cr).powi(2) + (col as f32 - cc).powi(2);
                h[r * m + col] += amp * (-d2 / (2.0 * sigma * sigma)).exp();
            }
        }
    }
}

/// Raised or sunken rectangular steps.
fn add_steps(h: &mut [f32], m: usize, c: f32, rng: &mut impl Rng) {
    let steps = rng.random_range(0..=(1 + m / 5).min(10));
    for _ in 0..steps {
        let (r0, c0) = (rng.random_range(0..m), rng.random_range(0..m));
        let (hr, wc) = (
            rng.random_range(1..=(m / 3).max(1)),
            rng.random_range(1..=(m / 3).max(1)),
        );
        let dh = rng.random_range(0.2..2.5) * c * if rng.random_bool(0.3) { -1.0 } else { 1.0 };
        for r in r0..(r0 + hr).min(m) {
            for col in c0..(c0 + wc).min(m) {
                h[r * m + col] += dh;
            }
        }
    }
}

/// Walls with gaps: straight runs far above the limit, with 1-2 openings.
fn add_walls(h: &mut [f32], m: usize, c: f32, rng: &mut impl Rng) {
    let walls = rng.random_range(0..=(m / 10).min(4));
    for _ in 0..walls {
        let horizontal = rng.random_bool(0.5);
        let at = rng.random_range(0..m);
        let (a, b) = {
            let x = rng.random_range(0..m);
            let y = rng.random_range(0..m);
            (x.min(y), x.max(y) + 1)
        };
        let gaps: Vec<usize> = (0..rng.random_range(1..=2))
            .map(|_| rng.random_range(a..b))
            .collect();
        let gap_width = rng.random_range(1..=2);
        for i in a..b {
            if gaps.iter().any(|&g| i >= g && i < g + gap_width) {
                continue;
            }
            let idx = if horizontal { at * m + i } else { i * m + at };
            h[idx] += 8.0 * c;
        }
    }
}

/// Holes: round patches with no ground.
fn add_holes(h: &mut [f32], m: usize, rng: &mut impl Rng) {
    let mf = m as f32;
    let holes = rng.random_range(0..=(m / 8).min(6));
    for _ in 0..holes {
        let (cr, cc) = (rng.random_range(0..m) as f32, rng.random_range(0..m) as f32);
        let rad = rng.random_range(0.5..(mf / 8.0).max(1.0));
        for r in 0..m {
            for col in 0..m {
                if (r as f32 - cr).powi(2) + (col as f32 - cc).powi(2) <= rad * rad {
                    h[r * m + col] = f32::NAN;
                }
            }
        }
    }
}

/// The terrain with a goal on ground (if the holes ate everything, one cell
/// is restored).
fn with_goal_on_ground(mut h: Vec<f32>, m: usize, rng: &mut impl Rng) -> Terrain {
    let ground: Vec<usize> = (0..m * m).filter(|&i| h[i].is_finite()).collect();
    let goal_index = if ground.is_empty() {
        let i = rng.random_range(0..m * m);
        h[i] = 0.0;
        i
    } else {
        ground[rng.random_range(0..ground.len())]
    };
    let heights = Grid::from_vec(m, m, h).expect("m*m heights");
    Terrain {
        goal: heights.cell(goal_index),
        heights,
    }
}

/// A "hard" training map for the curriculum's last stage: gentle ground with
/// many raised platforms whose edges are within a few percent of `limit_m`
/// (log-uniformly closer), above or below it. Random walks on it visit the
/// height differences where the capability boundary lies.
pub fn generate_near_limit(
    m: usize,
    limits_m: &[f32],
    quantum_m: Option<f32>,
    rng: &mut impl Rng,
) -> HeightMap {
    let mut h = vec![0.0f32; m * m];
    let base_slope = 0.05 * limits_m.iter().copied().fold(f32::INFINITY, f32::min);
    let (gr, gc) = (
        rng.random_range(-1.0..1.0) * base_slope,
        rng.random_range(-1.0..1.0) * base_slope,
    );
    for r in 0..m {
        for c in 0..m {
            h[r * m + c] = gr * r as f32 + gc * c as f32;
        }
    }
    let platforms = rng.random_range(m / 2..=m);
    for _ in 0..platforms {
        let limit = limits_m[rng.random_range(0..limits_m.len())];
        // |relative offset| log-uniform in [1e-4, 0.3], either side of the limit.
        let u = 10f32.powf(rng.random_range(-4.0..-0.52));
        let dh = limit * (1.0 + if rng.random_bool(0.5) { u } else { -u });
        let (r0, c0) = (rng.random_range(0..m), rng.random_range(0..m));
        let (hr, wc) = (
            rng.random_range(1..=(m / 3).max(1)),
            rng.random_range(1..=(m / 3).max(1)),
        );
        let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        for r in r0..(r0 + hr).min(m) {
            for c in c0..(c0 + wc).min(m) {
                h[r * m + c] += sign * dh;
            }
        }
    }
    quantise(&mut h, quantum_m);
    Grid::from_vec(m, m, h).expect("m*m heights")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Dynamics;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn terrain_mixes_climbable_and_blocked_moves() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let dynamics = Dynamics::terrain(0.25);
        let (mut ok, mut blocked) = (0, 0);
        for _ in 0..20 {
            let t = generate(28, TerrainOptions::default(), &mut rng);
            assert!(t.heights[t.goal].is_finite());
            for i in 0..t.heights.len() {
                let cell = t.heights.cell(i);
                for a in 0..8 {
                    if dynamics.succeeds(&t.heights, cell, a) {
                        ok += 1;
                    } else {
                        blocked += 1;
                    }
                }
            }
        }
        assert!(ok > blocked, "mostly walkable: {ok} vs {blocked}");
        assert!(
            blocked * 20 > ok,
            "but with real obstacles: {ok} vs {blocked}"
        );
    }
}
