//! Smooth noise for hills and roughness: value noise with a quintic fade,
//! octaves of it, and scaling by the steepest slope it makes.

use rand::Rng;

use super::build::Relief;

/// Smooth value noise: random values on a square lattice, blended with a
/// quintic fade (slopes continuous), wrapping every 64 cells.
#[derive(Debug, Clone)]
pub(super) struct Noise {
    cell: f64,
    shift: [f64; 2],
    values: Vec<f64>,
}

const NOISE_N: usize = 64;

impl Noise {
    /// A layer of lattice cell `cell_m`, values in -1..1.
    pub fn new(rng: &mut impl Rng, cell_m: f64) -> Self {
        let values = (0..NOISE_N * NOISE_N)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let period = NOISE_N as f64 * cell_m;
        Self {
            cell: cell_m,
            shift: [rng.random_range(0.0..period), rng.random_range(0.0..period)],
            values,
        }
    }

    /// The noise at `(x, y)`, in -1..1.
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let (u, v) = (
            (x + self.shift[0]) / self.cell,
            (y + self.shift[1]) / self.cell,
        );
        let (i, j) = (u.floor(), v.floor());
        let fade = |t: f64| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
        let (a, b) = (fade(u - i), fade(v - j));
        let n = NOISE_N as i64;
        let at = |di: i64, dj: i64| {
            let ii = (i as i64 + di).rem_euclid(n) as usize;
            let jj = (j as i64 + dj).rem_euclid(n) as usize;
            self.values[jj * NOISE_N + ii]
        };
        let lo = at(0, 0) + a * (at(1, 0) - at(0, 0));
        let hi = at(0, 1) + a * (at(1, 1) - at(0, 1));
        lo + b * (hi - lo)
    }
}

/// Octaves of [`Noise`]: each half the cell of the one before, its
/// amplitude `gain` times as large.
#[derive(Debug, Clone)]
pub(super) struct Fbm {
    layers: Vec<(Noise, f64)>,
}

impl Fbm {
    /// `octaves` layers from cell `cell_m` down, amplitudes 1, gain, gain², ...
    pub fn new(rng: &mut impl Rng, octaves: usize, cell_m: f64, gain: f64) -> Self {
        let layers = (0..octaves)
            .map(|k| {
                let f = 0.5f64.powi(k as i32);
                (Noise::new(rng, cell_m * f), gain.powi(k as i32))
            })
            .collect();
        Self { layers }
    }

    /// The sum of the layers at `(x, y)`.
    pub fn at(&self, x: f64, y: f64) -> f64 {
        self.layers.iter().map(|(n, a)| a * n.at(x, y)).sum()
    }
}

/// The steepest gradient of `f` over `area` (`[x0, y0, x1, y1]`), by
/// central differences over 0.1 m on a 0.1 m lattice.
pub(super) fn max_gradient(f: &dyn Fn(f64, f64) -> f64, area: [f64; 4]) -> f64 {
    let (h, step) = (0.05, 0.1);
    let nx = ((area[2] - area[0]) / step).ceil() as usize;
    let ny = ((area[3] - area[1]) / step).ceil() as usize;
    let mut worst = 0.0f64;
    for j in 0..=ny {
        for i in 0..=nx {
            let (x, y) = (area[0] + i as f64 * step, area[1] + j as f64 * step);
            let gx = (f(x + h, y) - f(x - h, y)) / (2.0 * h);
            let gy = (f(x, y + h) - f(x, y - h)) / (2.0 * h);
            worst = worst.max(gx.hypot(gy));
        }
    }
    worst
}

/// `fbm` scaled so that its steepest slope over `area` is `max_deg`.
pub(super) fn hills_relief(fbm: Fbm, area: [f64; 4], max_deg: f64) -> Relief {
    let g = max_gradient(&|x, y| fbm.at(x, y), area).max(1e-9);
    let k = max_deg.to_radians().tan() / g;
    Box::new(move |x, y| k * fbm.at(x, y))
}
