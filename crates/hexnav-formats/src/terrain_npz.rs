//! Terrain height-map datasets: an `.npz` archive with the named arrays
//!
//! | key | holds | shape, dtype |
//! | --- | --- | --- |
//! | `heights` | height maps in metres, NaN = no ground | `(N, H, W)` float32 (float64 and integers accepted, converted) |
//! | `goals` | one goal cell per map, `(row, col)` | `(N, 2)` int64 (any integer dtype) |
//! | `max_climb` | largest climbable height step in metres | `()` float32, or `(1,)` |
//!
//! Maps are usually square (`H = W = m`) but rectangular ones are accepted.
//! Rows are stored as in the array: row 0 of each map is `heights[i, 0, :]`.

use hexnav_core::grid::{Cell, Grid, HeightMap};

use super::npy::height_values;
use super::npz::NpzArchive;
use super::FormatError;

/// A set of height maps with their goals and the robot's climb limit.
#[derive(Debug, Clone, PartialEq)]
pub struct TerrainDataset {
    /// The height maps (NaN or infinite = no ground), all the same size.
    pub maps: Vec<HeightMap>,
    /// The goal of each map: inside it and on finite ground.
    pub goals: Vec<Cell>,
    /// Largest height step the robot can climb, metres (finite, > 0).
    pub max_climb: f32,
}

impl TerrainDataset {
    /// Number of maps.
    pub fn len(&self) -> usize {
        self.maps.len()
    }

    /// True if there are no maps.
    pub fn is_empty(&self) -> bool {
        self.maps.is_empty()
    }
}

/// Parses a terrain dataset (`.npz` bytes) and validates it: `heights` is a
/// numeric (not bool) array of rank 3; `goals` is `(N, 2)` integers with the same `N`, each
/// inside its map and on a finite height; `max_climb` is a single finite value > 0.
///
/// `N = 0` is accepted (an empty dataset); its `goals` may then be any empty array.
pub fn parse_terrain_npz(bytes: &[u8]) -> Result<TerrainDataset, FormatError> {
    let mut npz = NpzArchive::new(bytes)?;
    let max_climb = read_max_climb(&mut npz)?;

    let heights = npz.read_required("heights", "height maps (N, H, W) float32")?;
    let (n, rows, cols) = match heights.shape.as_slice() {
        &[n, r, c] => (n, r, c),
        _ => {
            return Err(FormatError::Shape {
                array: "heights".to_owned(),
                expected: "3 dimensions (N, m, m)".to_owned(),
                found: heights.shape,
            })
        }
    };
    let goals_arr = npz.read_required("goals", "goal cells (N, 2) int64 (row, col)")?;
    if !(goals_arr.shape == [n, 2] || (n == 0 && goals_arr.is_empty())) {
        return Err(FormatError::Shape {
            array: "goals".to_owned(),
            expected: format!("shape [{n}, 2] (N, 2) with N = {n} from heights"),
            found: goals_arr.shape,
        });
    }
    let goal_values = goals_arr.to_i64_vec("goals")?;
    drop(goals_arr);

    let values = height_values(&heights, "heights")?;
    drop(heights);
    let per_map = rows.checked_mul(cols).ok_or_else(|| FormatError::Shape {
        array: "heights".to_owned(),
        expected: "maps of at most usize::MAX cells".into(),
        found: vec![n, rows, cols],
    })?;
    let mut maps = Vec::with_capacity(n);
    let mut goals = Vec::with_capacity(n);
    for i in 0..n {
        let slice = values.get(i * per_map..(i + 1) * per_map).unwrap_or(&[]);
        let map = Grid::from_vec(rows, cols, slice.to_vec()).ok_or_else(|| FormatError::Shape {
            array: "heights".to_owned(),
            expected: format!("{n} maps of {rows} x {cols}"),
            found: vec![n, rows, cols],
        })?;
        goals.push(goal_cell(
            i,
            (goal_values[2 * i], goal_values[2 * i + 1]),
            &map,
        )?);
        maps.push(map);
    }
    Ok(TerrainDataset {
        maps,
        goals,
        max_climb,
    })
}

/// The `max_climb` array: a single finite value > 0.
fn read_max_climb(npz: &mut NpzArchive<'_>) -> Result<f32, FormatError> {
    let climb = npz.read_required("max_climb", "max climb () float32")?;
    if !(climb.shape.is_empty() || climb.shape == [1]) {
        return Err(FormatError::Shape {
            array: "max_climb".to_owned(),
            expected: "a single value: shape () or (1,)".to_owned(),
            found: climb.shape,
        });
    }
    let max_climb = climb.iter_f64().next().unwrap_or(f64::NAN) as f32;
    if !(max_climb.is_finite() && max_climb > 0.0) {
        return Err(FormatError::InvalidValue {
            array: "max_climb".to_owned(),
            index: Vec::new(),
            expected: "a finite climb height > 0 (metres)".to_owned(),
            found: max_climb.to_string(),
        });
    }
    Ok(max_climb)
}

/// The goal `(r, c)` of map `i`: a cell inside `map`, on finite ground.
fn goal_cell(i: usize, (r, c): (i64, i64), map: &HeightMap) -> Result<Cell, FormatError> {
    let (rows, cols) = (map.rows(), map.cols());
    let cell = match (usize::try_from(r), usize::try_from(c)) {
        (Ok(r), Ok(c)) if r < rows && c < cols => Cell::new(r, c),
        _ => {
            return Err(FormatError::InvalidValue {
                array: "goals".to_owned(),
                index: vec![i],
                expected: format!("a cell inside the {rows} x {cols} map"),
                found: format!("(row {r}, col {c})"),
            })
        }
    };
    let h = map[cell];
    if !h.is_finite() {
        return Err(FormatError::InvalidValue {
            array: "goals".to_owned(),
            index: vec![i],
            expected: "a goal on finite ground".to_owned(),
            found: format!("height {h} at {cell}"),
        });
    }
    Ok(cell)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::npy::tests::{npy_bytes, npy_f64, npy_i64};
    use crate::npy::write_npy_f32;
    use crate::npz::tests::make_zip;

    fn climb_f32(v: f32, shape: &str) -> Vec<u8> {
        npy_bytes(
            &format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape}, }}"),
            &v.to_le_bytes(),
        )
    }

    /// Two 3x4 maps with heights 0.1 * (row + col) and a hole at (0, 0) of map 1.
    fn heights() -> Vec<f32> {
        let mut h: Vec<f32> = (0..24)
            .map(|k| 0.1 * ((k % 12) / 4 + k % 4) as f32)
            .collect();
        h[12] = f32::NAN;
        h
    }

    fn zip(heights: Vec<u8>, goals: Vec<u8>, climb: Vec<u8>) -> Vec<u8> {
        make_zip(
            &[
                ("heights.npy", heights),
                ("goals.npy", goals),
                ("max_climb.npy", climb),
            ],
            true,
        )
    }

    fn good() -> Vec<u8> {
        zip(
            write_npy_f32(&[2, 3, 4], &heights()),
            npy_i64(&[2, 2], &[2, 3, 1, 1]),
            climb_f32(0.2, "()"),
        )
    }

    #[test]
    fn parses_a_valid_dataset() {
        let ds = parse_terrain_npz(&good()).unwrap();
        assert_eq!(ds.len(), 2);
        assert_eq!(ds.goals, vec![Cell::new(2, 3), Cell::new(1, 1)]);
        assert_eq!(ds.max_climb, 0.2);
        assert_eq!((ds.maps[0].rows(), ds.maps[0].cols()), (3, 4));
        assert!((ds.maps[0][Cell::new(2, 3)] - 0.5).abs() < 1e-6);
        assert!(ds.maps[1][Cell::new(0, 0)].is_nan());
    }

    #[test]
    fn accepts_f64_heights_shape_1_climb_and_int32_goals() {
        let h: Vec<f64> = heights().iter().map(|&x| f64::from(x)).collect();
        let goals: Vec<u8> = [2i32, 3, 1, 1]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let ds = parse_terrain_npz(&zip(
            npy_f64(&[2, 3, 4], &h),
            npy_bytes(
                "{'descr': '<i4', 'fortran_order': False, 'shape': (2, 2), }",
                &goals,
            ),
            climb_f32(0.3, "(1,)"),
        ))
        .unwrap();
        assert_eq!(ds.goals[0], Cell::new(2, 3));
        assert_eq!(ds.max_climb, 0.3);
        // Empty dataset with (0,) goals.
        let ds = parse_terrain_npz(&zip(
            write_npy_f32(&[0, 3, 4], &[]),
            npy_i64(&[0], &[]),
            climb_f32(0.3, "()"),
        ))
        .unwrap();
        assert!(ds.is_empty());
    }

    #[test]
    fn bad_inputs() {
        let h = || write_npy_f32(&[2, 3, 4], &heights());
        let g = || npy_i64(&[2, 2], &[2, 3, 1, 1]);
        let c = || climb_f32(0.2, "()");
        // Missing array.
        let only = make_zip(&[("heights.npy", h()), ("max_climb.npy", c())], false);
        assert!(matches!(
            parse_terrain_npz(&only),
            Err(FormatError::MissingArray { ref array, .. }) if array == "goals"
        ));
        // Wrong ranks / shapes.
        assert_eq!(
            parse_terrain_npz(&zip(write_npy_f32(&[5, 8], &[0.0; 40]), g(), c()))
                .unwrap_err()
                .to_string(),
            "heights: expected 3 dimensions (N, m, m), found shape [5, 8]"
        );
        assert_eq!(
            parse_terrain_npz(&zip(h(), npy_i64(&[3, 2], &[0; 6]), c()))
                .unwrap_err()
                .to_string(),
            "goals: expected shape [2, 2] (N, 2) with N = 2 from heights, found shape [3, 2]"
        );
        assert!(matches!(
            parse_terrain_npz(&zip(h(), g(), climb_f32(0.2, "(1, 1)"))),
            Err(FormatError::Shape { ref array, .. }) if array == "max_climb"
        ));
        // Wrong dtypes.
        let bools = npy_bytes(
            "{'descr': '|b1', 'fortran_order': False, 'shape': (2, 3, 4), }",
            &[1; 24],
        );
        assert!(matches!(
            parse_terrain_npz(&zip(bools, g(), c())),
            Err(FormatError::Dtype { ref array, .. }) if array == "heights"
        ));
        // Integer heights are converted.
        let ds = parse_terrain_npz(&zip(npy_i64(&[2, 3, 4], &[1; 24]), g(), c())).unwrap();
        assert_eq!(ds.maps[1][Cell::new(0, 0)], 1.0);
        assert!(matches!(
            parse_terrain_npz(&zip(h(), npy_f64(&[2, 2], &[2.0, 3.0, 1.0, 1.0]), c())),
            Err(FormatError::Dtype { ref array, .. }) if array == "goals"
        ));
        // Goal outside, negative, on a hole.
        assert_eq!(
            parse_terrain_npz(&zip(h(), npy_i64(&[2, 2], &[3, 0, 1, 1]), c()))
                .unwrap_err()
                .to_string(),
            "goals[0]: expected a cell inside the 3 x 4 map, found (row 3, col 0)"
        );
        assert!(matches!(
            parse_terrain_npz(&zip(h(), npy_i64(&[2, 2], &[0, 0, 1, -1]), c())),
            Err(FormatError::InvalidValue { ref index, .. }) if index == &vec![1]
        ));
        assert_eq!(
            parse_terrain_npz(&zip(h(), npy_i64(&[2, 2], &[0, 0, 0, 0]), c()))
                .unwrap_err()
                .to_string(),
            "goals[1]: expected a goal on finite ground, found height NaN at (row 0, col 0)"
        );
        // Bad climb values.
        for bad in [0.0f32, -1.0, f32::NAN, f32::INFINITY] {
            assert!(matches!(
                parse_terrain_npz(&zip(h(), g(), climb_f32(bad, "()"))),
                Err(FormatError::InvalidValue { ref array, .. }) if array == "max_climb"
            ));
        }
        assert_eq!(
            parse_terrain_npz(&zip(h(), g(), climb_f32(-1.0, "()")))
                .unwrap_err()
                .to_string(),
            "max_climb: expected a finite climb height > 0 (metres), found -1"
        );
        assert!(matches!(
            parse_terrain_npz(&zip(h(), g(), write_npy_f32(&[0], &[]))),
            Err(FormatError::Shape { .. })
        ));
    }

    #[test]
    fn fixture_terrain_8() {
        let ds =
            parse_terrain_npz(include_bytes!("../../../tests/fixtures/terrain_8.npz")).unwrap();
        assert_eq!(ds.len(), 3);
        assert_eq!(ds.max_climb, 0.25);
        assert_eq!(
            ds.goals,
            vec![Cell::new(6, 6), Cell::new(1, 1), Cell::new(4, 2)]
        );
        let holes: Vec<Vec<Cell>> = ds
            .maps
            .iter()
            .map(|m| {
                (0..m.len())
                    .filter(|&k| m.as_slice()[k].is_nan())
                    .map(|k| m.cell(k))
                    .collect()
            })
            .collect();
        assert_eq!(holes[0], vec![Cell::new(2, 3), Cell::new(2, 4)]);
        assert_eq!(
            holes[1],
            (1..7).map(|c| Cell::new(5, c)).collect::<Vec<_>>()
        );
        assert_eq!(holes[2], vec![Cell::new(0, 0), Cell::new(7, 7)]);
        // Every other cell: 0.1 * map + 0.05 * row + 0.01 * col, as float32.
        for (k, map) in ds.maps.iter().enumerate() {
            assert_eq!((map.rows(), map.cols()), (8, 8));
            for i in 0..map.len() {
                let c = map.cell(i);
                let h = map[c];
                if h.is_nan() {
                    continue;
                }
                let want = (0.1 * k as f64 + 0.05 * c.row as f64 + 0.01 * c.col as f64) as f32;
                assert_eq!(h, want, "map {k} {c}");
            }
        }
        assert_eq!(ds.maps[1][Cell::new(3, 4)], 0.29f32);
    }
}
