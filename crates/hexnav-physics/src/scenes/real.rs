//! Real terrain made into scenes: a point-cloud map ([`from_points`]) or a
//! height image ([`from_height_image`]), each a height field at its own
//! resolution (never blocks), inside walls, with a start and a goal drawn
//! from the seed.
//!
//! # From points
//! Each sample of a lattice at `spacing_m` (origin a random fraction of a
//! cell below the points' lowest x and y) takes:
//! - its *ground*: of the points within 1.5 samples of it, those no more
//!   than [`GROUND_BAND_M`] above the [`GROUND_PERCENTILE`] of their
//!   heights (a low percentile, not the lowest point, so a stray point under
//!   the surface does not dig a pit), averaged with weights falling with
//!   distance: tree crowns, overhangs and the upper parts of walls above
//!   that band do not count, and the surface is interpolated, not stepped;
//! - unless points stand over that ground in the robot's way: if at least
//!   [`OBSTACLE_POINTS`] of the sample's own points (the nearest-sample
//!   bin) are more than [`OBSTACLE_RISE_M`] above the ground but no more than [`CLEARANCE_M`],
//!   the sample is as high as the highest of those (trunks, posts and walls
//!   stand; a crown higher than the robot does not).
//!
//! Samples with no point near them are holes: filled ring by ring from the
//! outside in, each with the mean of its filled neighbours. Samples more
//! than [`KNOWN_RADIUS_M`] from any measured one are filled but never a
//! start or a goal.
//!
//! # From a height image
//! Pixel values 0..1 map to `z_min..z_max`; the image's top row is the
//! world's highest y. Invalid pixels (the mask's `false`, e.g. grid_map's
//! alpha below one half) are holes, filled as above (as grid_map's inpaint
//! filter does): filled ground, never a start or a goal. The filled image
//! is resampled bilinearly at [`FIELD_SPACING_M`], origin a random fraction
//! of a cell off the first pixel's centre.
//!
//! # Start and goal
//! Both on walkable ground ([`walk::Walkability`]) whose heights within
//! 0.45 m span at most [`FLAT_RELIEF_M`], measured (not filled), 4-12 m
//! apart and joined by a walkable route: a start drawn at random, then a
//! goal drawn from the farthest quarter of those it can reach.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::walk::{self, Walkability};
use super::{Family, Scene, FIELD_SPACING_M, WALL_HEIGHT_M};
use crate::ground::{Block, Ground, HeightField};
use crate::PhysicsError;

/// The share of nearby points below a sample's ground.
pub const GROUND_PERCENTILE: f64 = 0.10;

/// The layer above the low percentile that counts as ground [m].
pub const GROUND_BAND_M: f64 = 0.15;

/// Points this far above the ground [m] stand in the robot's way ...
pub const OBSTACLE_RISE_M: f64 = 0.2;

/// ... up to this far [m]; higher ones the robot passes under.
pub const CLEARANCE_M: f64 = 1.0;

/// At least this many of a sample's own points must stand in the robot's
/// way to make it an obstacle (a post or a wall is a column of points; a
/// lone one is a leaf or noise).
pub const OBSTACLE_POINTS: usize = 3;

/// Samples farther than this from a measured one are never a start or goal [m].
pub const KNOWN_RADIUS_M: f64 = 1.0;

/// The most the ground may vary within 0.45 m of a start or goal [m].
pub const FLAT_RELIEF_M: f64 = 0.06;

fn err(why: String) -> PhysicsError {
    PhysicsError::Scene(why)
}

/// A scene of the point-cloud map `points` (`[x, y, z]`, z up) as a height
/// field at `spacing_m`; `seed` draws the origin's offset, the start and
/// the goal.
pub fn from_points(
    name: &str,
    points: &[[f64; 3]],
    spacing_m: f64,
    seed: u64,
) -> Result<Scene, PhysicsError> {
    if !(spacing_m.is_finite() && (0.02..=1.0).contains(&spacing_m)) {
        return Err(err(format!("a spacing of {spacing_m} m (0.02-1 m)")));
    }
    let pts: Vec<[f64; 3]> = points
        .iter()
        .copied()
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .collect();
    if pts.len() < 100 {
        return Err(err(format!(
            "{} finite points: too few for terrain",
            pts.len()
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(Family::Real as u64);
    let lo = |k: usize| pts.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
    let hi = |k: usize| pts.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
    let s = spacing_m;
    let origin = [
        lo(0) - rng.random_range(0.0..s),
        lo(1) - rng.random_range(0.0..s),
    ];
    let (fc, fr) = (
        ((hi(0) - origin[0]) / s).ceil(),
        ((hi(1) - origin[1]) / s).ceil(),
    );
    if !(fc.is_finite() && fr.is_finite())
        || (fc + 1.0) * (fr + 1.0) > crate::ground::MAX_SAMPLES as f64
    {
        return Err(err(format!("{fc} x {fr} cells of {s} m: too many")));
    }
    let (cols, rows) = (fc as usize + 1, fr as usize + 1);
    let bins = Bins::new(&pts, origin, s, rows, cols);
    let mut heights: Vec<f64> = (0..rows * cols).map(|i| bins.estimate(i)).collect();
    let rings = fill_holes(&mut heights, rows, cols)?;
    let known: Vec<bool> = rings
        .iter()
        .map(|&k| k as f64 * s <= KNOWN_RADIUS_M)
        .collect();
    let field = HeightField::new(
        rows,
        cols,
        s,
        origin,
        heights.iter().map(|&h| h as f32).collect(),
    )?;
    finish(name, seed, field, &known, &mut rng)
}

/// Points binned by their nearest sample.
struct Bins<'a> {
    points: &'a [[f64; 3]],
    /// Point indices, grouped by sample.
    order: Vec<u32>,
    /// Where each sample's group starts in `order` (one more entry than
    /// samples).
    starts: Vec<u32>,
    origin: [f64; 2],
    spacing: f64,
    rows: usize,
    cols: usize,
}

impl<'a> Bins<'a> {
    fn new(
        points: &'a [[f64; 3]],
        origin: [f64; 2],
        spacing: f64,
        rows: usize,
        cols: usize,
    ) -> Self {
        let bin = |p: &[f64; 3]| {
            let c = (((p[0] - origin[0]) / spacing).round() as usize).min(cols - 1);
            let r = (((p[1] - origin[1]) / spacing).round() as usize).min(rows - 1);
            r * cols + c
        };
        let mut starts = vec![0u32; rows * cols + 1];
        for p in points {
            starts[bin(p) + 1] += 1;
        }
        for i in 0..rows * cols {
            starts[i + 1] += starts[i];
        }
        let mut fill = starts.clone();
        let mut order = vec![0u32; points.len()];
        for (k, p) in points.iter().enumerate() {
            let b = bin(p);
            order[fill[b] as usize] = k as u32;
            fill[b] += 1;
        }
        Self {
            points,
            order,
            starts,
            origin,
            spacing,
            rows,
            cols,
        }
    }

    fn of(&self, i: usize) -> impl Iterator<Item = &[f64; 3]> + '_ {
        let (a, b) = (self.starts[i] as usize, self.starts[i + 1] as usize);
        self.order[a..b].iter().map(|&k| &self.points[k as usize])
    }

    /// The height of sample `i` as the module documentation says; NaN if no
    /// point is near it.
    fn estimate(&self, i: usize) -> f64 {
        let (r, c) = ((i / self.cols) as isize, (i % self.cols) as isize);
        let centre = [
            self.origin[0] + c as f64 * self.spacing,
            self.origin[1] + r as f64 * self.spacing,
        ];
        let radius = 1.5 * self.spacing;
        let mut near = Vec::new();
        for dr in -1..=1 {
            for dc in -1..=1 {
                let (rr, cc) = (r + dr, c + dc);
                if rr < 0 || cc < 0 || rr as usize >= self.rows || cc as usize >= self.cols {
                    continue;
                }
                for p in self.of(rr as usize * self.cols + cc as usize) {
                    let d = (p[0] - centre[0]).hypot(p[1] - centre[1]);
                    if d <= radius {
                        near.push((p[2], d));
                    }
                }
            }
        }
        if near.is_empty() {
            return f64::NAN;
        }
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        let low = near[(GROUND_PERCENTILE * (near.len() - 1) as f64).floor() as usize].0;
        let (mut sum, mut weight) = (0.0, 0.0);
        for &(z, d) in near.iter().take_while(|(z, _)| *z <= low + GROUND_BAND_M) {
            let w = 1.0 / (d + 0.05 * self.spacing);
            sum += w * z;
            weight += w;
        }
        let ground = sum / weight;
        let band = ground + OBSTACLE_RISE_M..=ground + CLEARANCE_M;
        let (count, top) = self
            .of(i)
            .map(|p| p[2])
            .filter(|z| band.contains(z))
            .fold((0, ground), |(n, t), z| (n + 1, t.max(z)));
        if count >= OBSTACLE_POINTS {
            top
        } else {
            ground
        }
    }
}

/// Fills the NaN samples of a `rows x cols` lattice ring by ring from the
/// outside in, each with the mean of its already filled 8-neighbours.
/// Returns each sample's ring (0 for those already known).
fn fill_holes(h: &mut [f64], rows: usize, cols: usize) -> Result<Vec<u32>, PhysicsError> {
    let mut ring: Vec<u32> = h
        .iter()
        .map(|v| if v.is_finite() { 0 } else { u32::MAX })
        .collect();
    if ring.iter().all(|&k| k == u32::MAX) {
        return Err(err("no sample has a height".into()));
    }
    for k in 1.. {
        let mut fills = Vec::new();
        for i in (0..h.len()).filter(|&i| ring[i] == u32::MAX) {
            let (r, c) = ((i / cols) as isize, (i % cols) as isize);
            let (mut sum, mut n) = (0.0, 0);
            for dr in -1..=1isize {
                for dc in -1..=1isize {
                    let (rr, cc) = (r + dr, c + dc);
                    if rr < 0 || cc < 0 || rr as usize >= rows || cc as usize >= cols {
                        continue;
                    }
                    let j = rr as usize * cols + cc as usize;
                    if ring[j] < k {
                        sum += h[j];
                        n += 1;
                    }
                }
            }
            if n > 0 {
                fills.push((i, sum / n as f64));
            }
        }
        if fills.is_empty() {
            break;
        }
        for (i, v) in fills {
            h[i] = v;
            ring[i] = k;
        }
    }
    Ok(ring)
}

/// A scene of a height image: `heights` row-major from the image's top
/// row, values 0..1 mapping to `z_min..z_max`, `m_per_px` metres a pixel,
/// pixels where `valid` is false (if given) filled in; resampled at
/// [`FIELD_SPACING_M`]. `seed` draws the origin's offset, start and goal.
#[allow(clippy::too_many_arguments)]
pub fn from_height_image(
    name: &str,
    heights: &[f32],
    width: usize,
    height: usize,
    m_per_px: f64,
    z_min: f64,
    z_max: f64,
    valid: Option<&[bool]>,
    seed: u64,
) -> Result<Scene, PhysicsError> {
    let n = width.saturating_mul(height);
    if width < 2 || height < 2 || heights.len() != n || valid.is_some_and(|v| v.len() != n) {
        return Err(err(format!(
            "an image of {width} x {height} pixels needs {n} values (and mask entries)"
        )));
    }
    if !(m_per_px.is_finite() && m_per_px > 0.0 && z_min.is_finite() && z_max > z_min) {
        return Err(err(format!(
            "{m_per_px} m per pixel, heights {z_min}..{z_max} m"
        )));
    }
    if let Some(v) = heights.iter().find(|v| !(0.0..=1.0).contains(*v)) {
        return Err(err(format!("pixel value {v} is not in 0..1")));
    }
    let mut z: Vec<f64> = heights
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let ok = valid.is_none_or(|m| m[i]);
            if ok {
                z_min + v as f64 * (z_max - z_min)
            } else {
                f64::NAN
            }
        })
        .collect();
    let rings = fill_holes(&mut z, height, width)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(Family::Real as u64);
    let (s, m) = (FIELD_SPACING_M, m_per_px);
    let origin = [
        0.5 * m + rng.random_range(0.0..s),
        0.5 * m + rng.random_range(0.0..s),
    ];
    let extent = [
        (width as f64 - 0.5) * m - origin[0],
        (height as f64 - 0.5) * m - origin[1],
    ];
    // Pixel coordinates (column, row from the top) of a world point.
    let pixel = |x: f64, y: f64| {
        let fc = (x / m - 0.5).clamp(0.0, (width - 1) as f64);
        let fr = ((height as f64 - 0.5) - y / m).clamp(0.0, (height - 1) as f64);
        (fc, fr)
    };
    let at = |c: usize, r: usize| z[r * width + c];
    let field = HeightField::from_fn(origin, extent, s, |x, y| {
        let (fc, fr) = pixel(x, y);
        let (c0, r0) = (fc.floor() as usize, fr.floor() as usize);
        let (c1, r1) = ((c0 + 1).min(width - 1), (r0 + 1).min(height - 1));
        let (u, v) = (fc - c0 as f64, fr - r0 as f64);
        let top = at(c0, r0) + u * (at(c1, r0) - at(c0, r0));
        let bottom = at(c0, r1) + u * (at(c1, r1) - at(c0, r1));
        top + v * (bottom - top)
    })?;
    let known: Vec<bool> = (0..field.rows() * field.cols())
        .map(|i| {
            let x = origin[0] + (i % field.cols()) as f64 * s;
            let y = origin[1] + (i / field.cols()) as f64 * s;
            let (fc, fr) = pixel(x, y);
            rings[fr.round() as usize * width + fc.round() as usize] == 0
        })
        .collect();
    finish(name, seed, field, &known, &mut rng)
}

/// A wall box over the world rectangle `min..max` (x, y) standing
/// [`WALL_HEIGHT_M`] above the highest field sample under it.
fn edge_wall(field: &HeightField, min: [f64; 2], max: [f64; 2]) -> Block {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let step = field.spacing();
    let (nx, ny) = (
        ((max[0] - min[0]) / step).ceil() as usize,
        ((max[1] - min[1]) / step).ceil() as usize,
    );
    for i in 0..=nx {
        for j in 0..=ny {
            let x = (min[0] + i as f64 * step).min(max[0]);
            let y = (min[1] + j as f64 * step).min(max[1]);
            if let Some(h) = field.height_at(x, y) {
                lo = lo.min(h);
                hi = hi.max(h);
            }
        }
    }
    Block::aabb(
        [min[0], min[1], lo - 0.3],
        [max[0], max[1], hi + WALL_HEIGHT_M],
    )
}

/// The field inside four walls along its edges, a start and goal drawn as
/// the module documentation says.
fn finish(
    name: &str,
    seed: u64,
    field: HeightField,
    known: &[bool],
    rng: &mut ChaCha8Rng,
) -> Result<Scene, PhysicsError> {
    let [x0, y0, x1, y1] = field.bounds();
    let t = 0.3;
    let mut ground = Ground::new(field);
    for (min, max) in [
        ([x0, y0], [x1, y0 + t]),
        ([x0, y1 - t], [x1, y1]),
        ([x0, y0], [x0 + t, y1]),
        ([x1 - t, y0], [x1, y1]),
    ] {
        ground.blocks.push(edge_wall(&ground.field, min, max));
    }
    let w = Walkability::new(&ground);
    let (start, goal) = ends(&w, known, rng)?;
    let yaw = (goal[1] - start[1]).atan2(goal[0] - start[0]) + rng.random_range(-0.4..0.4);
    let (lo, hi) = ground.field.range();
    let f = &ground.field;
    let description = format!(
        "real terrain: {} x {} samples at {:.3} m, heights {lo:.2}..{hi:.2} m",
        f.cols(),
        f.rows(),
        f.spacing()
    );
    Scene::checked(
        name.to_string(),
        Family::Real,
        seed,
        description,
        ground,
        [start[0], start[1], super::build::wrap(yaw)],
        goal,
    )
}

/// A start and goal as the module documentation says.
fn ends(
    w: &Walkability,
    known: &[bool],
    rng: &mut ChaCha8Rng,
) -> Result<([f64; 2], [f64; 2]), PhysicsError> {
    let (rows, cols) = w.shape();
    let spacing = w.spacing();
    let stride = ((0.5 / spacing).round() as usize).max(1);
    let reach = (walk::BODY_RADIUS_M / spacing).floor() as isize;
    let flat = |i: usize| {
        let (r, c) = ((i / cols) as isize, (i % cols) as isize);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for dr in -reach..=reach {
            for dc in -reach..=reach {
                let (rr, cc) = (r + dr, c + dc);
                if rr < 0 || cc < 0 || rr as usize >= rows || cc as usize >= cols {
                    return false;
                }
                let h = w.height(rr as usize * cols + cc as usize);
                lo = lo.min(h);
                hi = hi.max(h);
            }
        }
        hi - lo <= FLAT_RELIEF_M
    };
    let candidates: Vec<usize> = (0..rows)
        .step_by(stride)
        .flat_map(|r| (0..cols).step_by(stride).map(move |c| r * cols + c))
        .filter(|&i| known[i] && w.walkable(i) && flat(i))
        .collect();
    if candidates.len() < 2 {
        return Err(err(format!(
            "{} flat walkable places: too few for a start and a goal",
            candidates.len()
        )));
    }
    for _ in 0..40 {
        let s = candidates[rng.random_range(0..candidates.len())];
        let from = w.position(s);
        // Candidates are walkable; a point off the field is skipped all the same.
        let Some(dist) = w.distances(from) else {
            continue;
        };
        let apart = |i: usize| {
            let p = w.position(i);
            (p[0] - from[0]).hypot(p[1] - from[1])
        };
        let mut far: Vec<usize> = candidates
            .iter()
            .copied()
            .filter(|&i| dist[i].is_finite() && (4.0..=12.0).contains(&apart(i)))
            .collect();
        if far.is_empty() {
            continue;
        }
        far.sort_by(|&a, &b| apart(b).total_cmp(&apart(a)));
        let top = far.len().div_ceil(4);
        let g = far[rng.random_range(0..top)];
        return Ok((from, w.position(g)));
    }
    Err(err(
        "no two flat walkable places 4-12 m apart joined by a walkable route".into(),
    ))
}
