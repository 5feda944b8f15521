//! Terrain for the hexapod: the terrain generator sized around the gaits'
//! climb limits, plus flights of stairs whose risers need the high-step gait.

use rand::Rng;

use super::terrain::{self, Terrain, TerrainOptions};
use crate::grid::Cell;

/// Hexapod training heights are in whole centimetres, as lidar maps usually are.
pub const HEXAPOD_QUANTUM_M: f32 = 0.01;

/// Generates an `m x m` hexapod world: varied terrain around the middle gait's
/// climb limit, with a staircase in about half of the maps.
pub fn generate(m: usize, rng: &mut impl Rng) -> Terrain {
    let mut t = terrain::generate(
        m,
        TerrainOptions {
            climb_m: 0.2,
            quantum_m: Some(HEXAPOD_QUANTUM_M),
        },
        rng,
    );
    if m >= 6 && rng.random_bool(0.5) {
        let riser = rng.random_range(0.05..0.32f32);
        let tread = rng.random_range(1..=3usize);
        let horizontal = rng.random_bool(0.5);
        let start = rng.random_range(0..m / 2);
        let (a, b) = {
            let x = rng.random_range(0..m);
            let y = rng.random_range(0..m);
            (x.min(y), x.max(y) + 1)
        };
        for along in start..m {
            let level = ((along - start) / tread) as f32 * riser;
            for across in a..b {
                let cell = if horizontal {
                    Cell::new(across, along)
                } else {
                    Cell::new(along, across)
                };
                if t.heights[cell].is_finite() {
                    let h = t.heights[cell] + level;
                    t.heights[cell] = (h / HEXAPOD_QUANTUM_M).round() * HEXAPOD_QUANTUM_M;
                }
            }
        }
    }
    t
}
