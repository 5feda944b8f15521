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

/// A simulated run from above: the terrain's heights (grey ramp, black =
/// no ground), the last plan (cyan), the true trajectory (red), the start
/// (green) and the goal (magenta). Points are world `(x, y)` [m]; the
/// terrain's cell `(0, 0)` has its lower-left corner at `origin`; row 0 is
/// drawn at the bottom.
pub fn render_run(
    heights: &HeightMap,
    resolution_m: f64,
    origin: (f64, f64),
    trajectory: &[(f64, f64)],
    plan: &[(f64, f64)],
    goal: (f64, f64),
    scale: u32,
) -> RgbImage {
    let s = scale.max(1);
    let (rows, cols) = (heights.rows() as u32, heights.cols() as u32);
    let finite: Vec<f32> = heights
        .as_slice()
        .iter()
        .copied()
        .filter(|h| h.is_finite())
        .collect();
    let lo = finite.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = finite.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut img = RgbImage::from_pixel(cols * s, rows * s, Rgb([0, 0, 0]));
    for r in 0..rows {
        for c in 0..cols {
            let h = heights[Cell::new(r as usize, c as usize)];
            let px = if h.is_finite() {
                let t = (h - lo) / span;
                let g = (70.0 + 180.0 * t) as u8;
                Rgb([g, g, g])
            } else {
                Rgb([0, 0, 0])
            };
            for dy in 0..s {
                for dx in 0..s {
                    img.put_pixel(c * s + dx, (rows - 1 - r) * s + dy, px);
                }
            }
        }
    }
    let (w, h) = (cols * s, rows * s);
    let to_px = |(x, y): (f64, f64)| -> Option<(i64, i64)> {
        let px = (x - origin.0) / resolution_m * s as f64;
        let py = (y - origin.1) / resolution_m * s as f64;
        (px >= 0.0 && py >= 0.0 && px < w as f64 && py < h as f64)
            .then_some((px as i64, (h as f64 - 1.0 - py) as i64))
    };
    let dot = |img: &mut RgbImage, p: (f64, f64), radius: i64, colour: Rgb<u8>| {
        if let Some((cx, cy)) = to_px(p) {
            for dy in -radius..=radius {
                for dx in -radius..=radius {
                    let (x, y) = (cx + dx, cy + dy);
                    if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
                        img.put_pixel(x as u32, y as u32, colour);
                    }
                }
            }
        }
    };
    let line = |img: &mut RgbImage, pts: &[(f64, f64)], colour: Rgb<u8>| {
        for seg in pts.windows(2) {
            let (a, b) = (seg[0], seg[1]);
            let n = (((b.0 - a.0).hypot(b.1 - a.1) / resolution_m * s as f64) as usize).max(1);
            for i in 0..=n {
                let u = i as f64 / n as f64;
                dot(
                    img,
                    (a.0 + u * (b.0 - a.0), a.1 + u * (b.1 - a.1)),
                    0,
                    colour,
                );
            }
        }
    };
    line(&mut img, plan, Rgb([0, 200, 230]));
    line(&mut img, trajectory, Rgb([230, 30, 30]));
    let r = (s as i64 / 2).max(2);
    if let Some(&start) = trajectory.first() {
        dot(&mut img, start, r, Rgb([20, 200, 20]));
    }
    dot(&mut img, goal, r, Rgb([255, 0, 255]));
    img
}
