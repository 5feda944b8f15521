//! Pictures of plans: the map, the value map and the path side by side (the
//! paper's Fig. 3), as an RGB image the command layer writes to PNG.

use image::{Rgb, RgbImage};

use crate::core::grid::{Cell, Grid, HeightMap};

/// A colour from a value in `[0, 1]` (a perceptual blue-green-yellow ramp).
fn ramp(t: f32) -> Rgb<u8> {
    const STOPS: [(f32, [f32; 3]); 5] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.25, [59.0, 82.0, 139.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [94.0, 201.0, 98.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let t = t.clamp(0.0, 1.0);
    for w in STOPS.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let u = (t - t0) / (t1 - t0);
            return Rgb([0, 1, 2].map(|i| (c0[i] + u * (c1[i] - c0[i])) as u8));
        }
    }
    Rgb([253, 231, 37])
}

fn panel(values: &Grid<f32>, valid: impl Fn(f32) -> bool) -> Grid<Rgb<u8>> {
    let finite: Vec<f32> = values
        .as_slice()
        .iter()
        .copied()
        .filter(|&v| valid(v))
        .collect();
    let lo = finite.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = finite.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let span = if hi > lo { hi - lo } else { 1.0 };
    values.map(|&v| {
        if valid(v) {
            ramp((v - lo) / span)
        } else {
            Rgb([0, 0, 0])
        }
    })
}

/// Options for [`render_plan`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Pixels per cell (at least 1).
    pub scale: u32,
    /// Draw row 0 at the bottom (maps with rows along +y), else at the top.
    pub row0_at_bottom: bool,
}

/// Draws three panels: heights (black = no ground), values (black = floor /
/// no way to the goal), and the path (red) over the map, start green, goal magenta.
pub fn render_plan(
    map: &HeightMap,
    values: &Grid<f32>,
    floor: f32,
    path: &[Cell],
    start: Cell,
    goal: Cell,
    options: RenderOptions,
) -> RgbImage {
    let s = options.scale.max(1);
    let (rows, cols) = (map.rows() as u32, map.cols() as u32);
    let gap = 4 * s.min(4);
    let mut img = RgbImage::from_pixel(3 * cols * s + 2 * gap, rows * s, Rgb([255, 255, 255]));
    let heights = panel(map, f32::is_finite);
    let value = panel(values, |v| v > floor && v.is_finite());
    let mut overlay = heights.map(|c| Rgb(c.0.map(|x| (x as u32 * 2 / 5 + 150) as u8)));
    for c in path {
        overlay[*c] = Rgb([230, 30, 30]);
    }
    overlay[start] = Rgb([20, 200, 20]);
    overlay[goal] = Rgb([255, 0, 255]);
    for (k, p) in [&heights, &value, &overlay].into_iter().enumerate() {
        let x0 = k as u32 * (cols * s + gap);
        for r in 0..rows {
            for c in 0..cols {
                let px = p[Cell::new(r as usize, c as usize)];
                let y = if options.row0_at_bottom {
                    rows - 1 - r
                } else {
                    r
                };
                for dy in 0..s {
                    for dx in 0..s {
                        img.put_pixel(x0 + c * s + dx, y * s + dy, px);
                    }
                }
            }
        }
    }
    img
}
