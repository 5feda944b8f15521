//! The classical baseline (`planner.kind: costmap`): a traversability map
//! built from the planning map as elevation_mapping's traversability
//! filters build theirs (slope, step, roughness), planned over by Dijkstra
//! backward from the goal as Nav2's NavFn plans over its costmap.

use hexnav_core::grid::{Cell, HeightMap};
use nalgebra::{Matrix3, Vector3};

use crate::params::CostmapParams;

/// A cell no move may enter (past a critical value).
pub(super) const LETHAL: f32 = -1.0;

/// One known cell's filter values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Filters {
    /// Slope of the plane fitted to the window [rad].
    pub(super) slope_rad: f32,
    /// Largest height difference to a known cell of the window [m].
    pub(super) step_m: f32,
    /// RMS of the window's heights off that plane [m].
    pub(super) roughness_m: f32,
}

/// The filters at known cell `c` over the known cells within `reach`
/// cells whose centre lies within `radius_m` of its centre.
pub(super) fn filters(
    map: &HeightMap,
    unknown: &[bool],
    c: Cell,
    reach: i32,
    radius_m: f64,
    res: f64,
) -> Filters {
    let (rows, cols) = (map.rows(), map.cols());
    let h = map[c];
    let mut points: Vec<(f64, f64, f64)> = Vec::with_capacity(((2 * reach + 1) as usize).pow(2));
    let mut step = 0.0f32;
    for dr in -reach..=reach {
        for dc in -reach..=reach {
            let Some(o) = c.offset(dr, dc, rows, cols) else {
                continue;
            };
            let (x, y) = (dc as f64 * res, dr as f64 * res);
            if unknown[map.index(o)] || !map[o].is_finite() || x.hypot(y) > radius_m + 1e-9 {
                continue;
            }
            step = step.max((map[o] - h).abs());
            points.push((x, y, (map[o] - h) as f64));
        }
    }
    let (slope_rad, roughness_m) = plane_fit(&points).unwrap_or((0.0, 0.0));
    Filters {
        slope_rad: slope_rad as f32,
        step_m: step,
        roughness_m: roughness_m as f32,
    }
}

/// The slope [rad] of the least-squares plane `z = a x + b y + c` through
/// `points`, and the RMS of their heights off it; `None` below three points
/// or on a degenerate window.
fn plane_fit(points: &[(f64, f64, f64)]) -> Option<(f64, f64)> {
    if points.len() < 3 {
        return None;
    }
    let mut ata = Matrix3::zeros();
    let mut atz = Vector3::zeros();
    for &(x, y, z) in points {
        let row = Vector3::new(x, y, 1.0);
        ata += row * row.transpose();
        atz += row * z;
    }
    let coef = ata.lu().solve(&atz)?;
    let rss: f64 = points
        .iter()
        .map(|&(x, y, z)| (z - (coef.x * x + coef.y * y + coef.z)).powi(2))
        .sum();
    Some((
        coef.x.hypot(coef.y).atan(),
        (rss / points.len() as f64).sqrt(),
    ))
}

/// Traversability in [0, 1] of filter values, or [`LETHAL`] past a
/// critical value.
pub(super) fn score(f: Filters, p: &CostmapParams) -> f32 {
    let ratios = [
        f.slope_rad as f64 / p.critical_slope_rad,
        f.step_m as f64 / p.critical_step_m,
        f.roughness_m as f64 / p.critical_roughness_m,
    ];
    // A filter that could not be computed (a degenerate fit) closes the
    // cell too.
    if ratios.iter().any(|&r| r.is_nan() || r > 1.0 + 1e-6) {
        return LETHAL;
    }
    let penalty: f64 = ratios.iter().zip(p.weights).map(|(r, w)| r * w).sum();
    (1.0 - penalty).clamp(0.0, 1.0) as f32
}

/// Every cell's traversability, row-major: known cells scored by their
/// filters, unknown ones at `p.unknown_traversability`, cells with no
/// ground [`LETHAL`].
pub(super) fn traversability(
    map: &HeightMap,
    unknown: &[bool],
    res: f64,
    p: &CostmapParams,
) -> Vec<f32> {
    let reach = (p.window_radius_m / res + 1e-9).floor() as i32;
    (0..map.len())
        .map(|i| {
            let c = map.cell(i);
            if !map[c].is_finite() {
                LETHAL
            } else if unknown[i] {
                p.unknown_traversability as f32
            } else {
                score(filters(map, unknown, c, reach, p.window_radius_m, res), p)
            }
        })
        .collect()
}

/// A move's cost: its tripod cycles, dearer the less traversable the cell
/// it enters.
pub(super) fn move_cost(cycles: f32, traversability: f32, p: &CostmapParams) -> f32 {
    if traversability < 0.0 {
        return f32::INFINITY;
    }
    cycles * (1.0 + p.cost_scale as f32 * (1.0 - traversability))
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexnav_core::grid::Grid;

    fn filters_of(map: &HeightMap, c: Cell) -> Filters {
        let unknown = vec![false; map.len()];
        filters(map, &unknown, c, 1, 0.3, 0.2)
    }

    #[test]
    fn a_plane_has_its_slope_and_no_roughness() {
        // 0.1 m per 0.2 m cell along the columns: atan(0.5).
        let map = Grid::from_vec(5, 5, (0..25).map(|i| (i % 5) as f32 * 0.1).collect()).unwrap();
        let f = filters_of(&map, Cell::new(2, 2));
        assert!((f.slope_rad - 0.5f32.atan()).abs() < 1e-4, "{f:?}");
        assert!(f.roughness_m < 1e-4, "{f:?}");
        assert!((f.step_m - 0.1).abs() < 1e-6, "{f:?}");
    }

    #[test]
    fn a_stone_is_rough_and_a_wall_is_lethal() {
        let mut map = Grid::filled(5, 5, 0.0f32);
        map[Cell::new(2, 2)] = 0.08;
        let p = CostmapParams::default();
        let stone = filters_of(&map, Cell::new(2, 2));
        assert!(stone.roughness_m > 0.02, "{stone:?}");
        let t = score(stone, &p);
        assert!((0.0..1.0).contains(&t), "{t}");
        map[Cell::new(2, 3)] = 1.0;
        assert_eq!(score(filters_of(&map, Cell::new(2, 2)), &p), LETHAL);
        let flat = Grid::filled(5, 5, 0.0f32);
        assert_eq!(score(filters_of(&flat, Cell::new(2, 2)), &p), 1.0);
        let nan = Filters {
            slope_rad: f32::NAN,
            step_m: 0.0,
            roughness_m: 0.0,
        };
        assert_eq!(score(nan, &p), LETHAL);
    }

    #[test]
    fn unknown_cells_take_the_parameter_and_dearer_cells_cost_more() {
        let map = Grid::filled(3, 3, 0.0f32);
        let mut unknown = vec![false; 9];
        unknown[4] = true;
        let p = CostmapParams::default();
        let t = traversability(&map, &unknown, 0.2, &p);
        assert_eq!(t[4], 0.5);
        assert_eq!(t[0], 1.0);
        assert_eq!(move_cost(2.0, 1.0, &p), 2.0);
        assert_eq!(move_cost(2.0, 0.5, &p), 4.0);
        assert_eq!(move_cost(2.0, LETHAL, &p), f32::INFINITY);
    }
}
