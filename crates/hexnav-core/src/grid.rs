//! Grid types shared by every planner module.
//!
//! Grids are stored row-major. For the robot's own maps rows run along +y (as in
//! `nav_msgs/OccupancyGrid`); the benchmark environments use the GPPN convention
//! where "north" is row - 1. The grid itself does not care: it only stores cells.

use serde::Serialize;

/// A cell index `(row, col)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct Cell {
    /// Row index (0 = first row in memory).
    pub row: usize,
    /// Column index.
    pub col: usize,
}

impl Cell {
    /// A cell from its row and column.
    pub const fn new(row: usize, col: usize) -> Self {
        Self { row, col }
    }

    /// The cell `(row + drow, col + dcol)` if it lies inside a `rows x cols` grid.
    pub fn offset(self, drow: i32, dcol: i32, rows: usize, cols: usize) -> Option<Cell> {
        let r = self.row as i64 + drow as i64;
        let c = self.col as i64 + dcol as i64;
        (r >= 0 && c >= 0 && (r as usize) < rows && (c as usize) < cols)
            .then(|| Cell::new(r as usize, c as usize))
    }
}

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "(row {}, col {})", self.row, self.col)
    }
}

/// A dense row-major 2-D grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid<T> {
    rows: usize,
    cols: usize,
    data: Vec<T>,
}

impl<T: Clone> Grid<T> {
    /// A `rows x cols` grid with every cell set to `fill`.
    pub fn filled(rows: usize, cols: usize, fill: T) -> Self {
        Self {
            rows,
            cols,
            data: vec![fill; rows * cols],
        }
    }
}

impl<T> Grid<T> {
    /// Wraps row-major `data`; `None` if its length is not `rows * cols`.
    pub fn from_vec(rows: usize, cols: usize, data: Vec<T>) -> Option<Self> {
        (rows.checked_mul(cols) == Some(data.len())).then_some(Self { rows, cols, data })
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// True for a grid with no cells.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// True if `cell` lies inside the grid.
    pub fn contains(&self, cell: Cell) -> bool {
        cell.row < self.rows && cell.col < self.cols
    }

    /// Linear index of `cell` (row-major). The cell must be inside.
    pub fn index(&self, cell: Cell) -> usize {
        debug_assert!(self.contains(cell));
        cell.row * self.cols + cell.col
    }

    /// The cell at linear index `i`.
    pub fn cell(&self, i: usize) -> Cell {
        Cell::new(i / self.cols, i % self.cols)
    }

    /// The value at `cell`, or `None` outside the grid.
    pub fn get(&self, cell: Cell) -> Option<&T> {
        self.contains(cell).then(|| &self.data[self.index(cell)])
    }

    /// Mutable value at `cell`, or `None` outside the grid.
    pub fn get_mut(&mut self, cell: Cell) -> Option<&mut T> {
        if self.contains(cell) {
            let i = self.index(cell);
            Some(&mut self.data[i])
        } else {
            None
        }
    }

    /// The row-major cell values.
    pub fn as_slice(&self) -> &[T] {
        &self.data
    }

    /// The row-major cell values, mutable.
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        &mut self.data
    }

    /// Consumes the grid, returning its row-major values.
    pub fn into_vec(self) -> Vec<T> {
        self.data
    }

    /// A new grid of the same shape with `f` applied to every value.
    pub fn map<U>(&self, f: impl FnMut(&T) -> U) -> Grid<U> {
        Grid {
            rows: self.rows,
            cols: self.cols,
            data: self.data.iter().map(f).collect(),
        }
    }
}

impl<T> std::ops::Index<Cell> for Grid<T> {
    type Output = T;
    fn index(&self, cell: Cell) -> &T {
        &self.data[cell.row * self.cols + cell.col]
    }
}

impl<T> std::ops::IndexMut<Cell> for Grid<T> {
    fn index_mut(&mut self, cell: Cell) -> &mut T {
        &mut self.data[cell.row * self.cols + cell.col]
    }
}

/// A height map in metres; `NaN` marks a cell with no usable ground (a wall in a
/// maze, a hole in terrain, an unknown cell in a live map).
pub type HeightMap = Grid<f32>;

/// Fills unknown (NaN) cells up to `layers` 8-connected steps from known
/// ones, one layer at a time: each takes the lowest height among its known
/// neighbours of the layers before. Gaps between ground take the ground's
/// height, and a wall beside a gap does not spread into it. Returns how
/// many cells were filled.
pub fn inpaint_lowest(map: &mut HeightMap, layers: usize) -> usize {
    let (rows, cols) = (map.rows(), map.cols());
    let mut filled = 0;
    for _ in 0..layers {
        let mut layer: Vec<(Cell, f32)> = Vec::new();
        for i in 0..map.len() {
            let c = map.cell(i);
            if !map[c].is_nan() {
                continue;
            }
            let mut lowest = f32::INFINITY;
            for dr in -1..=1 {
                for dc in -1..=1 {
                    if let Some(n) = c.offset(dr, dc, rows, cols) {
                        if map[n].is_finite() {
                            lowest = lowest.min(map[n]);
                        }
                    }
                }
            }
            if lowest.is_finite() {
                layer.push((c, lowest));
            }
        }
        if layer.is_empty() {
            break;
        }
        filled += layer.len();
        for (c, h) in layer {
            map[c] = h;
        }
    }
    filled
}

/// The known cells (finite) connected to `start` by 8-connected moves
/// that climb or drop no more than `max_step_m`: the ground the robot can
/// reach through what it has seen (a wall's top or far side is not in it).
pub fn reachable_known(map: &HeightMap, start: Cell, max_step_m: f32) -> Vec<bool> {
    let (rows, cols) = (map.rows(), map.cols());
    let mut seen = vec![false; map.len()];
    if !map.contains(start) || !map[start].is_finite() {
        return seen;
    }
    let mut stack = vec![start];
    seen[map.index(start)] = true;
    while let Some(c) = stack.pop() {
        for dr in -1..=1 {
            for dc in -1..=1 {
                let Some(n) = c.offset(dr, dc, rows, cols) else {
                    continue;
                };
                let i = map.index(n);
                if !seen[i] && map[n].is_finite() && (map[n] - map[c]).abs() <= max_step_m {
                    seen[i] = true;
                    stack.push(n);
                }
            }
        }
    }
    seen
}

/// For every unknown (NaN) cell, the lowest height among the `sources`
/// cells within `radius` cells (Chebyshev) of it; NaN where there is none
/// (and for known cells). A pessimistic guess at an unseen cell next to
/// ground: it may lie as low as the lowest ground around it.
pub fn lowest_nearby(map: &HeightMap, sources: &[bool], radius: usize) -> Vec<f32> {
    let lowest = square_fold(map, sources, radius, f32::INFINITY, f32::min);
    map.as_slice()
        .iter()
        .zip(lowest)
        .map(|(h, l)| {
            if h.is_nan() && l.is_finite() {
                l
            } else {
                f32::NAN
            }
        })
        .collect()
}

/// For every cell, the highest height among the cells within `radius` cells
/// (Chebyshev) that `exclude` does not flag; -inf where there is none.
pub fn square_max(map: &HeightMap, exclude: &[bool], radius: usize) -> Vec<f32> {
    let include: Vec<bool> = exclude.iter().map(|&e| !e).collect();
    square_fold(map, &include, radius, f32::NEG_INFINITY, f32::max)
}

/// For every cell, the lowest height among the cells within `radius` cells
/// (Chebyshev) that `exclude` does not flag; +inf where there is none.
pub fn square_min(map: &HeightMap, exclude: &[bool], radius: usize) -> Vec<f32> {
    let include: Vec<bool> = exclude.iter().map(|&e| !e).collect();
    square_fold(map, &include, radius, f32::INFINITY, f32::min)
}

/// `fold` over the heights of the `include`d cells in the square of
/// `radius` around every cell, from `init`: a row pass, then columns.
fn square_fold(
    map: &HeightMap,
    include: &[bool],
    radius: usize,
    init: f32,
    fold: fn(f32, f32) -> f32,
) -> Vec<f32> {
    let (rows, cols) = (map.rows(), map.cols());
    let heights = map.as_slice();
    let mut along_rows = vec![init; map.len()];
    for row in 0..rows {
        for col in 0..cols {
            let lo = col.saturating_sub(radius);
            let hi = (col + radius).min(cols - 1);
            let mut acc = init;
            let span = row * cols + lo..=row * cols + hi;
            for (&h, &inc) in heights[span.clone()].iter().zip(&include[span]) {
                if inc {
                    acc = fold(acc, h);
                }
            }
            along_rows[row * cols + col] = acc;
        }
    }
    let mut out = vec![init; map.len()];
    for row in 0..rows {
        let lo = row.saturating_sub(radius);
        let hi = (row + radius).min(rows - 1);
        for col in 0..cols {
            out[row * cols + col] = (lo..=hi)
                .map(|rr| along_rows[rr * cols + col])
                .fold(init, fold);
        }
    }
    out
}

/// True if the height map has ground at `cell` (inside and finite).
pub fn has_ground(map: &HeightMap, cell: Cell) -> bool {
    map.get(cell).is_some_and(|h| h.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inpainting_takes_the_lowest_neighbour_layer_by_layer() {
        // ground 0 | gap | wall 1 | gap ... : the gap next to the wall
        // takes the ground, not the wall.
        let mut m = Grid::from_vec(
            1,
            7,
            vec![0.0, f32::NAN, 1.0, f32::NAN, f32::NAN, f32::NAN, 0.5],
        )
        .unwrap();
        assert_eq!(inpaint_lowest(&mut m, 1), 3);
        assert_eq!(m.as_slice()[1], 0.0);
        assert_eq!(m.as_slice()[3], 1.0);
        assert!(m.as_slice()[4].is_nan());
        assert_eq!(m.as_slice()[5], 0.5);
        assert_eq!(inpaint_lowest(&mut m, 5), 1);
        assert_eq!(m.as_slice()[4], 0.5);
        let mut none = Grid::filled(2, 2, f32::NAN);
        assert_eq!(inpaint_lowest(&mut none, 3), 0);
    }

    #[test]
    fn unseen_cells_are_estimated_from_reachable_ground_only() {
        // Row 0: ground 0 | ledge 0.25 | ledge 0.45 | gap | gap | ground 0.1.
        // Row 1: ground 0 | wall 1.2 | gap | gap | gap | ground 0.1.
        let n = f32::NAN;
        let m = Grid::from_vec(
            2,
            6,
            vec![0.0, 0.25, 0.45, n, n, 0.1, 0.0, 1.2, n, n, n, 0.1],
        )
        .unwrap();
        let reach = reachable_known(&m, Cell::new(0, 0), 0.3);
        // The ledges climb 0.25 then 0.2; the wall and the far ground
        // (only across the gap) are not reachable.
        assert_eq!(
            reach,
            [true, true, true, false, false, false, true, false, false, false, false, false]
        );
        let est = lowest_nearby(&m, &reach, 1);
        assert!(est[0].is_nan() && est[7].is_nan(), "known cells: none");
        // Beside the 0.45 ledge only: 0.45; beside the wall and both
        // ledges: the lower ledge, never the wall's 1.2.
        assert_eq!((est[3], est[9]), (0.45, 0.45));
        assert_eq!(est[8], 0.25);
        assert!(est[4].is_nan(), "the far ground is not reachable");
        assert_eq!(lowest_nearby(&m, &reach, 3)[4], 0.25);
        assert_eq!(lowest_nearby(&m, &reach, 4)[4], 0.0);
        assert!(reachable_known(&m, Cell::new(0, 3), 0.3)
            .iter()
            .all(|&r| !r));
    }

    #[test]
    fn square_max_is_the_highest_included_cell_within_the_radius() {
        let m = Grid::from_vec(3, 4, (0..12).map(|i| i as f32).collect()).unwrap();
        let mut exclude = vec![false; 12];
        let all = square_max(&m, &exclude, 1);
        // Cell (0, 0) sees rows 0-1, columns 0-1; (1, 1) sees everything
        // up to column 2; the corner (2, 3) its own 2 x 2.
        assert_eq!((all[0], all[5], all[11]), (5.0, 10.0, 11.0));
        exclude[11] = true;
        exclude[10] = true;
        let some = square_max(&m, &exclude, 1);
        assert_eq!((some[5], some[11]), (9.0, 7.0));
        assert_eq!(square_max(&m, &exclude, 0)[11], f32::NEG_INFINITY);
        assert_eq!(square_max(&m, &exclude, 5)[0], 9.0);
    }
}
