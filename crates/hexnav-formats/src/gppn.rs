//! GPPN's 2-D maze datasets, as `generate_dataset.py` of *Gated Path Planning
//! Networks* (Lee et al., 2018) writes them.
//!
//! The file is an `np.savez_compressed` archive of nine positional arrays:
//!
//! | array | split | holds | shape |
//! | --- | --- | --- | --- |
//! | `arr_0`, `arr_3`, `arr_6` | train, valid, test | mazes, 1 = free, 0 = wall | `(N, m, m)` |
//! | `arr_1`, `arr_4`, `arr_7` | train, valid, test | one-hot goal maps | `(N, 1, m, m)` |
//! | `arr_2`, `arr_5`, `arr_8` | train, valid, test | one-hot optimal policies | `(N, A, 1, m, m)` |
//!
//! (all `float64` as written by GPPN; any numeric dtype is accepted). `A` is 4
//! for the NEWS mechanism, actions in GPPN's order N, E, W, S (N = row - 1,
//! E = col + 1), or 8 for Moore: N, E, W, S, NE, NW, SE, SW. The size-1 axis is
//! GPPN's orientation axis, which only its differential-drive mechanism (not
//! supported here) uses. GPPN's policy extraction sets exactly one action per
//! cell, walls and goal included; this parser checks that policy values are 0
//! or 1 but does not insist on exactly one per cell.
//!
//! A split may be empty (`N = 0`); NumPy then stores `(0, m, m)` or, for arrays
//! built from empty lists, `(0,)`. Any array with zero elements is accepted as
//! an empty split, provided all three arrays of that split are empty.

use hexnav_core::grid::{Cell, Grid};

use super::npy::NpyArray;
use super::npz::NpzArchive;
use super::FormatError;

/// The three splits in file order, with the index of their first array.
const SPLITS: [(&str, usize); 3] = [("train", 0), ("valid", 3), ("test", 6)];

/// One split (train, valid or test) of a GPPN dataset.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GppnSplit {
    /// Side length `m` of every maze (for an empty split: the dataset's `m`).
    pub size: usize,
    /// Number of actions `A`: 4 (NEWS) or 8 (Moore) (for an empty split: the dataset's `A`).
    pub num_actions: usize,
    /// The mazes, `m x m`, 1 = free, 0 = wall. Row 0 is GPPN's first row ("north").
    pub mazes: Vec<Grid<u8>>,
    /// The goal cell of each maze (always a free cell).
    pub goals: Vec<Cell>,
    /// For each maze, one `m x m` grid per action: 1 where that action is the
    /// (chosen) optimal one, else 0.
    pub opt_policies: Vec<Vec<Grid<u8>>>,
}

impl GppnSplit {
    /// Number of mazes.
    pub fn len(&self) -> usize {
        self.mazes.len()
    }

    /// True if the split has no mazes.
    pub fn is_empty(&self) -> bool {
        self.mazes.is_empty()
    }

    /// The first action marked optimal at `cell` of maze `maze`, if any.
    pub fn optimal_action(&self, maze: usize, cell: Cell) -> Option<usize> {
        self.opt_policies
            .get(maze)?
            .iter()
            .position(|g| g.get(cell) == Some(&1))
    }
}

/// A whole GPPN dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct GppnDataset {
    /// Training split (`arr_0..arr_2`).
    pub train: GppnSplit,
    /// Validation split (`arr_3..arr_5`).
    pub valid: GppnSplit,
    /// Test split (`arr_6..arr_8`).
    pub test: GppnSplit,
}

impl GppnDataset {
    /// Maze side length `m`, common to all splits.
    pub fn size(&self) -> usize {
        self.train.size
    }

    /// Number of actions `A` (4 = NEWS, 8 = Moore), common to all splits.
    pub fn num_actions(&self) -> usize {
        self.train.num_actions
    }

    /// The splits with their names, in file order.
    pub fn splits(&self) -> [(&'static str, &GppnSplit); 3] {
        [
            ("train", &self.train),
            ("valid", &self.valid),
            ("test", &self.test),
        ]
    }
}

/// Parses a GPPN maze dataset (`.npz` bytes) and validates it: all nine arrays
/// present; consistent `N` and `m` within a split; the same `m` and `A` in all
/// non-empty splits; `A` in {4, 8}; maze, goal and policy values 0 or 1;
/// exactly one goal per map, on a free cell; at least one maze overall.
pub fn parse_gppn_npz(bytes: &[u8]) -> Result<GppnDataset, FormatError> {
    let mut npz = NpzArchive::new(bytes)?;
    // Report a missing array before spending time decoding the others.
    for (split, base) in SPLITS {
        for (k, what) in [
            "mazes (N, m, m)",
            "goal maps (N, 1, m, m)",
            "optimal policies (N, A, 1, m, m)",
        ]
        .iter()
        .enumerate()
        {
            let name = arr_name(base + k);
            if !npz.contains(&name) {
                return Err(FormatError::MissingArray {
                    array: name,
                    expected: format!("{split} {what}"),
                    found: npz.names().map(str::to_owned).collect(),
                });
            }
        }
    }

    let mut parsed = Vec::with_capacity(3);
    for (split, base) in SPLITS {
        parsed.push(parse_split(&mut npz, split, base)?);
    }

    // m and A must agree across the non-empty splits.
    let Some(first) = parsed.iter().find(|p| !p.split.is_empty()) else {
        return Err(FormatError::EmptyDataset {
            dataset: "GPPN dataset (arr_0, arr_3 and arr_6)".to_owned(),
        });
    };
    let (m, a, first_base) = (first.split.size, first.split.num_actions, first.base);
    for p in parsed.iter().filter(|p| !p.split.is_empty()) {
        if p.split.size != m {
            return Err(FormatError::Shape {
                array: arr_name(p.base),
                expected: format!(
                    "mazes of size m = {m} as in {} ({})",
                    split_of(first_base),
                    arr_name(first_base)
                ),
                found: p.maze_shape.clone(),
            });
        }
        if p.split.num_actions != a {
            return Err(FormatError::Shape {
                array: arr_name(p.base + 2),
                expected: format!(
                    "A = {a} actions as in {} ({})",
                    split_of(first_base),
                    arr_name(first_base + 2)
                ),
                found: p.policy_shape.clone(),
            });
        }
    }
    let mut splits = parsed.into_iter().map(|mut p| {
        p.split.size = m;
        p.split.num_actions = a;
        p.split
    });
    let (Some(train), Some(valid), Some(test)) = (splits.next(), splits.next(), splits.next())
    else {
        return Err(FormatError::EmptyDataset {
            dataset: "GPPN dataset".to_owned(),
        });
    };
    Ok(GppnDataset { train, valid, test })
}

/// `arr_<i>`.
fn arr_name(i: usize) -> String {
    format!("arr_{i}")
}

/// Name of the split whose first array is `arr_<base>`.
fn split_of(base: usize) -> &'static str {
    SPLITS
        .iter()
        .find(|(_, b)| *b == base)
        .map_or("?", |(s, _)| *s)
}

/// A split plus the raw shapes, kept for cross-split error messages.
struct ParsedSplit {
    split: GppnSplit,
    base: usize,
    maze_shape: Vec<usize>,
    policy_shape: Vec<usize>,
}

/// Reads and checks one split (`arr_<base>` to `arr_<base + 2>`): its mazes,
/// then the goals on them, then the optimal policies.
fn parse_split(
    npz: &mut NpzArchive<'_>,
    split: &str,
    base: usize,
) -> Result<ParsedSplit, FormatError> {
    let maze_name = arr_name(base);
    let mazes_arr = npz.read_required(&maze_name, &format!("{split} mazes (N, m, m)"))?;
    let maze_shape = mazes_arr.shape.clone();
    if mazes_arr.is_empty() {
        check_empty_split(npz, split, base)?;
        return Ok(ParsedSplit {
            split: GppnSplit::default(),
            base,
            maze_shape,
            policy_shape: Vec::new(),
        });
    }
    let (n, m) = match maze_shape.as_slice() {
        &[n, r, c] if r == c => (n, r),
        _ => {
            return Err(FormatError::Shape {
                array: maze_name,
                expected: "3 dimensions (N, m, m) with square mazes".to_owned(),
                found: maze_shape,
            })
        }
    };
    let mazes = binary_grids(&mazes_arr, &maze_name, m, "0 (wall) or 1 (free)")?;
    drop(mazes_arr);
    let goals = read_goals(npz, split, base, (n, m), &mazes)?;
    let policies = read_policies(npz, split, base, n, m)?;
    Ok(ParsedSplit {
        split: GppnSplit {
            size: m,
            num_actions: policies.num_actions,
            mazes,
            goals,
            opt_policies: policies.grids,
        },
        base,
        maze_shape,
        policy_shape: policies.shape,
    })
}

/// For a split whose mazes are empty: its goal maps and policies must be
/// empty too.
fn check_empty_split(
    npz: &mut NpzArchive<'_>,
    split: &str,
    base: usize,
) -> Result<(), FormatError> {
    for name in [arr_name(base + 1), arr_name(base + 2)] {
        let a = npz.read_required(&name, &format!("{split} split array"))?;
        if !a.is_empty() {
            return Err(FormatError::Shape {
                array: name,
                expected: format!(
                    "an empty array, since the {split} mazes ({}) are empty",
                    arr_name(base)
                ),
                found: a.shape,
            });
        }
    }
    Ok(())
}

/// The goal cell of each of the split's `n` mazes of `m x m`,
/// from its one-hot goal maps (`arr_<base + 1>`).
fn read_goals(
    npz: &mut NpzArchive<'_>,
    split: &str,
    base: usize,
    (n, m): (usize, usize),
    mazes: &[Grid<u8>],
) -> Result<Vec<Cell>, FormatError> {
    let (maze_name, goal_name) = (arr_name(base), arr_name(base + 1));
    let goals_arr = npz.read_required(&goal_name, &format!("{split} goal maps (N, 1, m, m)"))?;
    if goals_arr.shape != [n, 1, m, m] {
        return Err(FormatError::Shape {
            array: goal_name,
            expected: format!("shape [{n}, 1, {m}, {m}] (N, 1, m, m) matching {maze_name}"),
            found: goals_arr.shape,
        });
    }
    let goal_maps = binary_grids(&goals_arr, &goal_name, m, "0 or 1 (one-hot goal map)")?;
    drop(goals_arr);
    goal_maps
        .iter()
        .zip(mazes)
        .enumerate()
        .map(|(i, (goal_map, maze))| goal_cell(i, goal_map, maze, &goal_name, &maze_name))
        .collect()
}

/// The single goal cell of goal map `i`, which must be a free cell of its maze.
fn goal_cell(
    i: usize,
    goal_map: &Grid<u8>,
    maze: &Grid<u8>,
    goal_name: &str,
    maze_name: &str,
) -> Result<Cell, FormatError> {
    let mut ones = goal_map
        .as_slice()
        .iter()
        .enumerate()
        .filter(|(_, &v)| v == 1)
        .map(|(k, _)| goal_map.cell(k));
    let (Some(goal), None) = (ones.next(), ones.next()) else {
        let count = goal_map.as_slice().iter().filter(|&&v| v == 1).count();
        return Err(FormatError::InvalidValue {
            array: goal_name.to_owned(),
            index: vec![i],
            expected: "exactly one goal cell (value 1) per map".to_owned(),
            found: format!("{count} goal cells"),
        });
    };
    if maze.get(goal) != Some(&1) {
        return Err(FormatError::InvalidValue {
            array: goal_name.to_owned(),
            index: vec![i],
            expected: format!("the goal on a free cell of {maze_name}"),
            found: format!("goal at {goal}, which is a wall"),
        });
    }
    Ok(goal)
}

/// A split's optimal policies.
struct Policies {
    /// The array's shape, `[N, A, 1, m, m]`.
    shape: Vec<usize>,
    /// `A`: 4 or 8.
    num_actions: usize,
    /// For each maze, one `m x m` grid per action.
    grids: Vec<Vec<Grid<u8>>>,
}

/// The split's optimal policies (`arr_<base + 2>`, `N x A x 1 x m x m`).
fn read_policies(
    npz: &mut NpzArchive<'_>,
    split: &str,
    base: usize,
    n: usize,
    m: usize,
) -> Result<Policies, FormatError> {
    let (maze_name, policy_name) = (arr_name(base), arr_name(base + 2));
    let policy_arr = npz.read_required(
        &policy_name,
        &format!("{split} optimal policies (N, A, 1, m, m)"),
    )?;
    let policy_shape = policy_arr.shape.clone();
    let a = match policy_shape.as_slice() {
        &[pn, a, 1, r, c] if pn == n && r == m && c == m && (a == 4 || a == 8) => a,
        _ => {
            return Err(FormatError::Shape {
                array: policy_name,
                expected: format!(
                    "shape [{n}, A, 1, {m}, {m}] (N, A, 1, m, m) matching {maze_name}, with A = 4 (NEWS) or 8 (Moore)"
                ),
                found: policy_shape,
            })
        }
    };
    let policy_grids = binary_grids(&policy_arr, &policy_name, m, "0 or 1 (one-hot policy)")?;
    drop(policy_arr);
    let mut opt_policies = Vec::with_capacity(n);
    let mut grids = policy_grids.into_iter();
    for _ in 0..n {
        opt_policies.push(grids.by_ref().take(a).collect::<Vec<_>>());
    }
    Ok(Policies {
        shape: policy_shape,
        num_actions: a,
        grids: opt_policies,
    })
}

/// Converts an array whose trailing two axes are `m x m` into 0/1 grids,
/// refusing any value other than exactly 0 or 1.
fn binary_grids(
    array: &NpyArray,
    name: &str,
    m: usize,
    expected: &str,
) -> Result<Vec<Grid<u8>>, FormatError> {
    let mut values = Vec::with_capacity(array.len());
    for (i, v) in array.iter_f64().enumerate() {
        values.push(if v == 0.0 {
            0u8
        } else if v == 1.0 {
            1u8
        } else {
            return Err(FormatError::InvalidValue {
                array: name.to_owned(),
                index: array.unravel(i),
                expected: expected.to_owned(),
                found: v.to_string(),
            });
        });
    }
    let cells = m * m;
    if cells == 0 || values.len() % cells != 0 {
        return Err(FormatError::Shape {
            array: name.to_owned(),
            expected: format!("trailing {m} x {m} maps"),
            found: array.shape.clone(),
        });
    }
    values
        .chunks_exact(cells)
        .map(|c| {
            Grid::from_vec(m, m, c.to_vec()).ok_or_else(|| FormatError::Shape {
                array: name.to_owned(),
                expected: format!("trailing {m} x {m} maps"),
                found: array.shape.clone(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::npy::tests::{npy_bytes, npy_f64};
    use crate::npz::tests::make_zip;

    /// A named float64 array for building test archives.
    #[derive(Clone)]
    struct Arr {
        shape: Vec<usize>,
        data: Vec<f64>,
    }

    /// A valid split: `n` all-free `m x m` mazes except a wall at (0, 0), goal
    /// of maze i at (1, 1 + i % (m - 1)), policy "action 0" everywhere.
    fn split(n: usize, m: usize, a: usize) -> [Arr; 3] {
        let mut mazes = vec![1.0; n * m * m];
        let mut goals = vec![0.0; n * m * m];
        let mut pols = vec![0.0; n * a * m * m];
        for i in 0..n {
            mazes[i * m * m] = 0.0;
            goals[i * m * m + m + 1 + i % (m - 1)] = 1.0;
            for k in 0..m * m {
                pols[i * a * m * m + k] = 1.0;
            }
        }
        [
            Arr {
                shape: vec![n, m, m],
                data: mazes,
            },
            Arr {
                shape: vec![n, 1, m, m],
                data: goals,
            },
            Arr {
                shape: vec![n, a, 1, m, m],
                data: pols,
            },
        ]
    }

    fn to_zip(arrays: &[Arr]) -> Vec<u8> {
        let members: Vec<(String, Vec<u8>)> = arrays
            .iter()
            .enumerate()
            .map(|(i, a)| (format!("arr_{i}.npy"), npy_f64(&a.shape, &a.data)))
            .collect();
        let refs: Vec<(&str, Vec<u8>)> = members
            .iter()
            .map(|(n, b)| (n.as_str(), b.clone()))
            .collect();
        make_zip(&refs, true)
    }

    fn dataset(sizes: [usize; 3], m: usize, a: usize) -> Vec<Arr> {
        sizes.iter().flat_map(|&n| split(n, m, a)).collect()
    }

    #[test]
    fn parses_a_valid_dataset() {
        let ds = parse_gppn_npz(&to_zip(&dataset([3, 1, 2], 5, 4))).unwrap();
        assert_eq!(ds.size(), 5);
        assert_eq!(ds.num_actions(), 4);
        assert_eq!(ds.train.len(), 3);
        assert_eq!(ds.valid.len(), 1);
        assert_eq!(ds.test.len(), 2);
        assert_eq!(ds.train.goals[2], Cell::new(1, 3));
        assert_eq!(ds.train.mazes[0][Cell::new(0, 0)], 0);
        assert_eq!(ds.train.mazes[0][Cell::new(4, 4)], 1);
        assert_eq!(ds.train.opt_policies[1].len(), 4);
        assert_eq!(ds.train.optimal_action(1, Cell::new(2, 2)), Some(0));
        assert_eq!(ds.train.optimal_action(9, Cell::new(2, 2)), None);
        assert_eq!(ds.splits()[2].0, "test");
    }

    #[test]
    fn moore_and_empty_splits() {
        let mut arrays = dataset([2, 0, 1], 4, 8);
        // Valid split written as (0,) arrays, as NumPy does for empty lists.
        for a in &mut arrays[3..6] {
            a.shape = vec![0];
        }
        let ds = parse_gppn_npz(&to_zip(&arrays)).unwrap();
        assert_eq!(ds.num_actions(), 8);
        assert!(ds.valid.is_empty());
        assert_eq!(ds.valid.size, 4);
        assert_eq!(ds.valid.num_actions, 8);
        assert_eq!(ds.test.len(), 1);
        // Only the train split non-empty, (0, m, m)-shaped empties.
        let ds = parse_gppn_npz(&to_zip(&dataset([1, 0, 0], 4, 4))).unwrap();
        assert_eq!(ds.test.size, 4);
        // Empty splits may carry a different m: it is not checked.
        let mut arrays = dataset([1, 0, 0], 4, 4);
        arrays[3].shape = vec![0, 9, 9];
        assert!(parse_gppn_npz(&to_zip(&arrays)).is_ok());
    }

    #[test]
    fn missing_and_empty() {
        let arrays = dataset([1, 1, 1], 4, 4);
        let e = parse_gppn_npz(&to_zip(&arrays[..8])).unwrap_err();
        assert!(matches!(
            e,
            FormatError::MissingArray { ref array, ref expected, ref found }
                if array == "arr_8" && expected == "test optimal policies (N, A, 1, m, m)" && found.len() == 8
        ));
        let e = parse_gppn_npz(&to_zip(&dataset([0, 0, 0], 4, 4))).unwrap_err();
        assert!(matches!(e, FormatError::EmptyDataset { .. }));
        // Named keys instead of positional ones.
        let zip = make_zip(&[("mazes.npy", npy_f64(&[1, 2, 2], &[1.0; 4]))], true);
        assert!(matches!(
            parse_gppn_npz(&zip),
            Err(FormatError::MissingArray { ref array, .. }) if array == "arr_0"
        ));
        assert!(matches!(
            parse_gppn_npz(b"nope"),
            Err(FormatError::Zip { .. })
        ));
    }

    #[test]
    fn bad_shapes() {
        let mut arrays = dataset([2, 1, 1], 4, 4);
        arrays[0] = Arr {
            shape: vec![5, 8],
            data: vec![1.0; 40],
        };
        assert_eq!(
            parse_gppn_npz(&to_zip(&arrays)).unwrap_err().to_string(),
            "arr_0: expected 3 dimensions (N, m, m) with square mazes, found shape [5, 8]"
        );
        let mut arrays = dataset([2, 1, 1], 4, 4);
        arrays[0] = Arr {
            shape: vec![2, 4, 2],
            data: vec![1.0; 16],
        };
        assert!(matches!(
            parse_gppn_npz(&to_zip(&arrays)),
            Err(FormatError::Shape { ref array, .. }) if array == "arr_0"
        ));
        // Goal maps for a different N.
        let mut arrays = dataset([2, 1, 1], 4, 4);
        arrays[1] = split(3, 4, 4)[1].clone();
        assert_eq!(
            parse_gppn_npz(&to_zip(&arrays)).unwrap_err().to_string(),
            "arr_1: expected shape [2, 1, 4, 4] (N, 1, m, m) matching arr_0, found shape [3, 1, 4, 4]"
        );
        // Five actions.
        let mut arrays = dataset([2, 1, 1], 4, 4);
        arrays[5] = split(1, 4, 5)[2].clone();
        assert!(matches!(
            parse_gppn_npz(&to_zip(&arrays)),
            Err(FormatError::Shape { ref array, ref found, .. }) if array == "arr_5" && found == &vec![1, 5, 1, 4, 4]
        ));
        // Diff-drive style orientation axis of 4.
        let mut arrays = dataset([1, 1, 1], 4, 4);
        arrays[2] = Arr {
            shape: vec![1, 3, 4, 4, 4],
            data: vec![0.0; 192],
        };
        assert!(matches!(
            parse_gppn_npz(&to_zip(&arrays)),
            Err(FormatError::Shape { ref array, .. }) if array == "arr_2"
        ));
        // Valid split with different m.
        let mut arrays = dataset([2, 1, 1], 4, 4);
        arrays[3..6].clone_from_slice(&split(1, 6, 4));
        assert_eq!(
            parse_gppn_npz(&to_zip(&arrays)).unwrap_err().to_string(),
            "arr_3: expected mazes of size m = 4 as in train (arr_0), found shape [1, 6, 6]"
        );
        // Test split with a different A.
        let mut arrays = dataset([2, 1, 1], 4, 4);
        arrays[6..9].clone_from_slice(&split(1, 4, 8));
        assert!(matches!(
            parse_gppn_npz(&to_zip(&arrays)),
            Err(FormatError::Shape { ref array, ref expected, .. })
                if array == "arr_8" && expected.starts_with("A = 4 actions")
        ));
        // Empty mazes but non-empty goals.
        let mut arrays = dataset([1, 0, 1], 4, 4);
        arrays[4] = split(1, 4, 4)[1].clone();
        assert!(matches!(
            parse_gppn_npz(&to_zip(&arrays)),
            Err(FormatError::Shape { ref array, .. }) if array == "arr_4"
        ));
    }

    #[test]
    fn bad_values() {
        let mut arrays = dataset([3, 1, 1], 5, 4);
        arrays[0].data[2 * 25 + 3 * 5 + 4] = 0.5;
        assert_eq!(
            parse_gppn_npz(&to_zip(&arrays)).unwrap_err(),
            FormatError::InvalidValue {
                array: "arr_0".into(),
                index: vec![2, 3, 4],
                expected: "0 (wall) or 1 (free)".into(),
                found: "0.5".into()
            }
        );
        let mut arrays = dataset([3, 1, 1], 5, 4);
        arrays[6].data[7] = f64::NAN;
        assert!(matches!(
            parse_gppn_npz(&to_zip(&arrays)),
            Err(FormatError::InvalidValue { ref array, ref found, .. }) if array == "arr_6" && found == "NaN"
        ));
        // Two goals in map 1 of the train split.
        let mut arrays = dataset([3, 1, 1], 5, 4);
        arrays[1].data[25 + 20] = 1.0;
        assert_eq!(
            parse_gppn_npz(&to_zip(&arrays)).unwrap_err().to_string(),
            "arr_1[1]: expected exactly one goal cell (value 1) per map, found 2 goal cells"
        );
        // No goal.
        let mut arrays = dataset([1, 1, 1], 5, 4);
        arrays[4].data = vec![0.0; 25];
        assert!(matches!(
            parse_gppn_npz(&to_zip(&arrays)),
            Err(FormatError::InvalidValue { ref array, ref found, .. }) if array == "arr_4" && found == "0 goal cells"
        ));
        // Goal on a wall: move test maze 0's goal to the wall at (0, 0).
        let mut arrays = dataset([1, 1, 1], 5, 4);
        arrays[7].data = vec![0.0; 25];
        arrays[7].data[0] = 1.0;
        assert_eq!(
            parse_gppn_npz(&to_zip(&arrays)).unwrap_err().to_string(),
            "arr_7[0]: expected the goal on a free cell of arr_6, found goal at (row 0, col 0), which is a wall"
        );
        // Policy value 2.
        let mut arrays = dataset([1, 1, 1], 5, 4);
        arrays[2].data[30] = 2.0;
        assert!(matches!(
            parse_gppn_npz(&to_zip(&arrays)),
            Err(FormatError::InvalidValue { ref array, ref index, .. }) if array == "arr_2" && index == &vec![0, 1, 0, 1, 0]
        ));
    }

    #[test]
    fn other_dtypes_are_accepted() {
        let arrays = dataset([1, 1, 1], 3, 4);
        let mut members: Vec<(String, Vec<u8>)> = Vec::new();
        for (i, a) in arrays.iter().enumerate() {
            let bytes: Vec<u8> = a.data.iter().map(|&v| v as u8).collect();
            let shape = a.shape.iter().map(|d| format!("{d}, ")).collect::<String>();
            members.push((
                format!("arr_{i}.npy"),
                npy_bytes(
                    &format!("{{'descr': '|u1', 'fortran_order': False, 'shape': ({shape}), }}"),
                    &bytes,
                ),
            ));
        }
        let refs: Vec<(&str, Vec<u8>)> = members
            .iter()
            .map(|(n, b)| (n.as_str(), b.clone()))
            .collect();
        let ds = parse_gppn_npz(&make_zip(&refs, false)).unwrap();
        assert_eq!(ds.train.goals[0], Cell::new(1, 1));
    }

    // ---- fixtures written by tests/fixtures/make_npz_fixtures.py ----

    /// NEWS moves in GPPN order as (drow, dcol).
    const NEWS: [(i32, i32); 4] = [(-1, 0), (0, 1), (0, -1), (1, 0)];
    /// Moore moves in GPPN order as (drow, dcol).
    const MOORE: [(i32, i32); 8] = [
        (-1, 0),
        (0, 1),
        (0, -1),
        (1, 0),
        (-1, 1),
        (-1, -1),
        (1, 1),
        (1, -1),
    ];

    /// BFS distances to `goal` (moves into walls or off the map stay put, as in GPPN).
    fn distances(maze: &Grid<u8>, goal: Cell, moves: &[(i32, i32)]) -> Grid<u32> {
        let mut dist = Grid::filled(maze.rows(), maze.cols(), u32::MAX);
        dist[goal] = 0;
        let mut queue = std::collections::VecDeque::from([goal]);
        while let Some(c) = queue.pop_front() {
            for &(dr, dc) in moves {
                // Predecessor p with p + move = c.
                let Some(p) = c.offset(-dr, -dc, maze.rows(), maze.cols()) else {
                    continue;
                };
                if maze[p] == 1 && dist[p] == u32::MAX {
                    dist[p] = dist[c] + 1;
                    queue.push_back(p);
                }
            }
        }
        dist
    }

    /// Every reachable free non-goal cell's chosen action must step to a
    /// neighbour one closer to the goal.
    fn check_policies_optimal(split: &GppnSplit, moves: &[(i32, i32)]) {
        for i in 0..split.len() {
            let maze = &split.mazes[i];
            let dist = distances(maze, split.goals[i], moves);
            for k in 0..maze.len() {
                let c = maze.cell(k);
                // Exactly one action per cell, as GPPN writes.
                let ones = split.opt_policies[i].iter().filter(|g| g[c] == 1).count();
                assert_eq!(ones, 1, "maze {i} cell {c}");
                if maze[c] == 0 || dist[c] == 0 || dist[c] == u32::MAX {
                    continue;
                }
                let a = split.optimal_action(i, c).unwrap();
                let (dr, dc) = moves[a];
                let next = c
                    .offset(dr, dc, maze.rows(), maze.cols())
                    .filter(|&n| maze[n] == 1)
                    .unwrap_or(c);
                assert_eq!(dist[next] + 1, dist[c], "maze {i} cell {c} action {a}");
            }
        }
    }

    // Values printed by make_npz_fixtures.py (seeds 20240601 and 4242).
    const FIXTURE_NEWS_TRAIN_GOALS: [(usize, usize); 2] = [(4, 3), (3, 1)];
    const FIXTURE_NEWS_VALID_GOALS: [(usize, usize); 1] = [(2, 3)];
    const FIXTURE_NEWS_TEST_GOALS: [(usize, usize); 3] = [(2, 3), (3, 3), (2, 6)];
    const FIXTURE_NEWS_TRAIN0_ROW1: [u8; 8] = [0, 1, 1, 1, 1, 1, 1, 1];
    const FIXTURE_MOORE_TRAIN_GOALS: [(usize, usize); 2] = [(6, 4), (1, 2)];
    const FIXTURE_MOORE_TEST_GOALS: [(usize, usize); 1] = [(4, 5)];

    #[test]
    fn fixture_gppn_news_8() {
        let ds = parse_gppn_npz(include_bytes!("../../../tests/fixtures/gppn_news_8.npz")).unwrap();
        assert_eq!(ds.size(), 8);
        assert_eq!(ds.num_actions(), 4);
        assert_eq!((ds.train.len(), ds.valid.len(), ds.test.len()), (2, 1, 3));
        assert_eq!(
            ds.train.goals,
            FIXTURE_NEWS_TRAIN_GOALS.map(|(r, c)| Cell::new(r, c))
        );
        assert_eq!(
            ds.valid.goals,
            FIXTURE_NEWS_VALID_GOALS.map(|(r, c)| Cell::new(r, c))
        );
        assert_eq!(
            ds.test.goals,
            FIXTURE_NEWS_TEST_GOALS.map(|(r, c)| Cell::new(r, c))
        );
        let row: Vec<u8> = (0..8).map(|c| ds.train.mazes[0][Cell::new(1, c)]).collect();
        assert_eq!(row, FIXTURE_NEWS_TRAIN0_ROW1);
        let row: Vec<u8> = (0..8).map(|c| ds.test.mazes[0][Cell::new(1, c)]).collect();
        assert_eq!(row, [0, 1, 1, 1, 0, 1, 1, 1]);
        // The border the generator leaves: row 0 and column 0 are walls.
        for split in [&ds.train, &ds.valid, &ds.test] {
            for maze in &split.mazes {
                assert!((0..8).all(|k| maze[Cell::new(0, k)] == 0 && maze[Cell::new(k, 0)] == 0));
            }
            check_policies_optimal(split, &NEWS);
        }
    }

    #[test]
    fn fixture_gppn_empty_valid() {
        let ds = parse_gppn_npz(include_bytes!(
            "../../../tests/fixtures/gppn_empty_valid.npz"
        ))
        .unwrap();
        assert_eq!(ds.size(), 8);
        assert_eq!(ds.num_actions(), 8);
        assert_eq!((ds.train.len(), ds.valid.len(), ds.test.len()), (2, 0, 1));
        assert_eq!(
            ds.train.goals,
            FIXTURE_MOORE_TRAIN_GOALS.map(|(r, c)| Cell::new(r, c))
        );
        assert_eq!(
            ds.test.goals,
            FIXTURE_MOORE_TEST_GOALS.map(|(r, c)| Cell::new(r, c))
        );
        for split in [&ds.train, &ds.test] {
            check_policies_optimal(split, &MOORE);
        }
    }
}
