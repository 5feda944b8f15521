//! The exact DDA (Amanatides & Woo) over the block terrain's cells: one
//! ray ([`cast_ray`]), a vertical ray, and the march of a fan of beams that
//! share a horizontal line (the spinning fast path; one ray is a fan of
//! one).

use nalgebra::{Point3, Vector3};

use super::*;

/// A line passing a cell corner within this fraction of its distance
/// (at least 1e-12 m) passes through the corner: it touches all four cells.
const CORNER_TOLERANCE: f64 = 1e-12;

/// One beam of a fan that shares a horizontal line: the vertical component
/// of its unit direction and metres along the ray per horizontal metre.
#[derive(Debug, Clone, Copy)]
pub(super) struct FanBeam {
    pub(super) dz: f64,
    pub(super) t_per_s: f64,
}

/// The first hit of a ray on the terrain within `max_range_m`, by the exact
/// DDA (see the module docs). `dir` need not be unit; distances are along
/// the unit direction. `None` if nothing is hit, or for a non-finite origin,
/// a zero or non-finite direction, a NaN range, or a malformed terrain.
pub fn cast_ray(
    terrain: &Terrain,
    origin: &Point3<f64>,
    dir: &Vector3<f64>,
    max_range_m: f64,
) -> Option<RayHit> {
    TerrainView::of(terrain)?.cast_ray(origin, dir, max_range_m)
}

/// The terrain's cells as the DDA reads them.
#[derive(Debug, Clone, Copy)]
pub(super) struct TerrainView<'a> {
    heights: &'a [f32],
    rows: usize,
    cols: usize,
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
    resolution_m: f64,
    max_height_m: f64,
}

impl<'a> TerrainView<'a> {
    /// `None` for a terrain without cells or with a resolution or origin
    /// that is not finite and positive.
    pub(super) fn of(terrain: &'a Terrain) -> Option<Self> {
        let resolution_m = terrain.resolution();
        let (x0, y0, x1, y1) = terrain.bounds();
        let heights = terrain.heights().as_slice();
        let (rows, cols) = (terrain.rows(), terrain.cols());
        let usable = resolution_m.is_finite()
            && resolution_m > 0.0
            && [x0, y0, x1, y1].iter().all(|v| v.is_finite())
            && rows > 0
            && cols > 0
            && heights.len() == rows * cols;
        usable.then_some(Self {
            heights,
            rows,
            cols,
            x0,
            y0,
            x1,
            y1,
            resolution_m,
            max_height_m: f64::from(terrain.max_height()),
        })
    }

    /// The ground height of cell `(row, col)` (NaN for a void).
    fn height(&self, row: usize, col: usize) -> f32 {
        self.heights[row * self.cols + col]
    }

    /// The cell index along one axis of coordinate `v` from `lo`, clamped.
    fn index(&self, v: f64, lo: f64, n: usize) -> usize {
        // Saturating conversion; NaN becomes 0.
        let i = ((v - lo) / self.resolution_m).floor() as i64;
        i.clamp(0, n as i64 - 1) as usize
    }

    /// See [`cast_ray`].
    pub(super) fn cast_ray(
        &self,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        max_range_m: f64,
    ) -> Option<RayHit> {
        let d = usable_ray(origin, dir, max_range_m)?;
        let horizontal = d.x.hypot(d.y);
        if horizontal < VERTICAL_TOLERANCE {
            return self.cast_vertical(origin, d.z, max_range_m);
        }
        let beam = FanBeam {
            dz: d.z,
            t_per_s: 1.0 / horizontal,
        };
        let mut hit = [None];
        self.march_fan(
            origin,
            [d.x / horizontal, d.y / horizontal],
            &[beam],
            max_range_m,
            &mut hit,
        );
        hit[0]
    }

    /// A vertical ray (`dz` its sign) against the cell under its origin.
    pub(super) fn cast_vertical(
        &self,
        origin: &Point3<f64>,
        dz: f64,
        max_range_m: f64,
    ) -> Option<RayHit> {
        let inside =
            (self.x0..self.x1).contains(&origin.x) && (self.y0..self.y1).contains(&origin.y);
        if !inside {
            return None;
        }
        let col = self.index(origin.x, self.x0, self.cols);
        let row = self.index(origin.y, self.y0, self.rows);
        let h = f64::from(self.height(row, col));
        if !h.is_finite() {
            return None;
        }
        if origin.z < h {
            return Some(RayHit {
                distance_m: 0.0,
                normal: Vector3::zeros(),
            });
        }
        let distance_m = origin.z - h;
        (dz < 0.0 && distance_m <= max_range_m).then_some(RayHit {
            distance_m,
            normal: Vector3::z(),
        })
    }

    /// Casts a fan of beams that share the horizontal unit direction `u`
    /// from `origin`, sorted by ascending slope (`dz * t_per_s`), writing
    /// each beam's first hit within `max_range_m` into `hits` (left `None`
    /// for a miss). One beam is [`cast_ray`]; many are the fast path.
    pub(super) fn march_fan(
        &self,
        origin: &Point3<f64>,
        u: [f64; 2],
        beams: &[FanBeam],
        max_range_m: f64,
        hits: &mut [Option<RayHit>],
    ) {
        let n = beams.len().min(hits.len());
        // The horizontal distance the farthest-reaching beam covers.
        let reach_s = beams[..n]
            .iter()
            .map(|b| max_range_m / b.t_per_s)
            .fold(0.0f64, f64::max);
        let Some((s_lo, s_hi, entry_normal)) = self.clip(origin, u, reach_s) else {
            return;
        };
        // (Neither is NaN: `min`, `max` and `>` skip NaNs.)
        if s_lo > s_hi || n == 0 {
            return;
        }
        let mut fan = Fan {
            beams: &beams[..n],
            hits: &mut hits[..n],
            z0: origin.z,
            max_range_m,
            max_height_m: self.max_height_m,
            normals: [
                entry_normal,
                -Vector3::x() * u[0].signum(),
                -Vector3::y() * u[1].signum(),
            ],
            next: 0,
        };
        self.march(&mut fan, origin, u, s_lo, s_hi);
    }

    /// Clips the line from `origin` along `u` to the world: `s` in
    /// `[s_lo, s_hi]`, `s_hi` at most `reach_s`, and the normal of the face
    /// a ray entering from outside crosses (zero if it starts inside).
    /// `None` for a line along an axis outside the world.
    fn clip(
        &self,
        origin: &Point3<f64>,
        u: [f64; 2],
        reach_s: f64,
    ) -> Option<(f64, f64, Vector3<f64>)> {
        let (mut s_lo, mut s_hi) = (0.0f64, reach_s);
        let mut entry_normal = Vector3::zeros();
        let axes = [
            (origin.x, u[0], self.x0, self.x1, Vector3::x()),
            (origin.y, u[1], self.y0, self.y1, Vector3::y()),
        ];
        for (o, du, lo, hi, axis) in axes {
            if du == 0.0 {
                if !(lo..hi).contains(&o) {
                    return None;
                }
                continue;
            }
            let (a, b) = ((lo - o) / du, (hi - o) / du);
            let (near, far) = if a <= b { (a, b) } else { (b, a) };
            if near > s_lo {
                s_lo = near;
                entry_normal = -axis * du.signum();
            }
            s_hi = s_hi.min(far);
        }
        Some((s_lo, s_hi, entry_normal))
    }

    /// Marches the cells the line from `origin` along `u` crosses from
    /// `s_lo` to `s_hi` (within the world), resolving `fan`'s beams cell by
    /// cell until the fan is done or the line leaves the world.
    fn march(&self, fan: &mut Fan<'_>, origin: &Point3<f64>, u: [f64; 2], s_lo: f64, s_hi: f64) {
        // Nothing below is NaN, so plain comparisons stand for min and max.
        let res = self.resolution_m;
        let mut col = self.index(origin.x + s_lo * u[0], self.x0, self.cols);
        let mut row = self.index(origin.y + s_lo * u[1], self.y0, self.rows);
        let (edge_x, edge_y) = (
            axis_edge(origin.x, u[0], self.x0, res),
            axis_edge(origin.y, u[1], self.y0, res),
        );
        // Steps as wrapping additions: below 0 wraps past the world too.
        let (dcol, drow) = (
            if u[0] > 0.0 { 1 } else { usize::MAX },
            if u[1] > 0.0 { 1 } else { usize::MAX },
        );
        let mut entry = Entry::Start;
        let mut s_in = s_lo;
        // The lowest unresolved beam, kept at hand: most cells only need
        // the test whether it meets the ground in them (then `Fan::cell`
        // resolves it and any beams above it that do too).
        let mut lowest = fan.beams[0];
        loop {
            let (next_x, next_y) = (edge_x(col), edge_y(row));
            let nearer = lesser(next_x, next_y);
            let s_out = greater(lesser(nearer, s_hi), s_in);
            // `Fan::cell`'s test for the lowest beam, the same expressions
            // (a NaN height, a void, fails it).
            let h = self.height(row, col);
            let ground = f64::from(h);
            let z_in = fan.z0 + s_in * lowest.t_per_s * lowest.dz;
            let z_out = fan.z0 + s_out * lowest.t_per_s * lowest.dz;
            if z_in < ground || (lowest.dz < 0.0 && z_out <= ground) {
                if fan.cell(h, s_in, s_out, entry) {
                    return;
                }
                let Some(&b) = fan.beams.get(fan.next) else {
                    return;
                };
                lowest = b;
            } else if lowest.dz >= 0.0 && z_out > fan.max_height_m {
                // Rising above all the ground: every beam left does.
                return;
            }
            if s_out >= s_hi {
                return;
            }
            s_in = greater(nearer, s_in);
            if (next_x - next_y).abs() <= CORNER_TOLERANCE * greater(nearer, 1.0) {
                // Through a cell corner: the two cells beside the diagonal
                // step touch the line there; check both, then step across.
                let (beside_col, beside_row) = (col.wrapping_add(dcol), row.wrapping_add(drow));
                if self.corner(fan, (row, col), (beside_row, beside_col), s_in) {
                    return;
                }
                let Some(&b) = fan.beams.get(fan.next) else {
                    return;
                };
                lowest = b;
                (col, row, entry) = (beside_col, beside_row, Entry::X);
            } else if next_x < next_y {
                col = col.wrapping_add(dcol);
                entry = Entry::X;
            } else {
                row = row.wrapping_add(drow);
                entry = Entry::Y;
            }
            if col >= self.cols || row >= self.rows {
                return;
            }
        }
    }

    /// Checks the two cells beside a diagonal step from `(row, col)` to
    /// `beside` (each may be outside the world), which the line touches at
    /// the corner `s`: the one across x, then the one across y. True once
    /// the fan is done.
    fn corner(
        &self,
        fan: &mut Fan<'_>,
        (row, col): (usize, usize),
        (beside_row, beside_col): (usize, usize),
        s: f64,
    ) -> bool {
        (beside_col < self.cols && fan.cell(self.height(row, beside_col), s, s, Entry::X))
            || (beside_row < self.rows && fan.cell(self.height(beside_row, col), s, s, Entry::Y))
    }
}

/// The `s` at which a line from `o` moving `du` per unit of `s` along one
/// axis (cells of `res` from `lo`) crosses the next cell edge after cell
/// `i`: from each edge's own coordinate (no error builds up along the
/// line), by a reciprocal (no division on the march's critical path);
/// infinite along an axis the line does not move on.
fn axis_edge(o: f64, du: f64, lo: f64, res: f64) -> impl Fn(usize) -> f64 {
    let (inv, ahead, never) = if du == 0.0 {
        (0.0, 0, f64::INFINITY)
    } else {
        (1.0 / du, usize::from(du > 0.0), 0.0)
    };
    move |i: usize| (lo + (i + ahead) as f64 * res - o) * inv + never
}

/// The smaller of two numbers that are not NaN.
#[inline]
fn lesser(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// The larger of two numbers that are not NaN.
#[inline]
fn greater(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// How the line entered a cell: the first cell (from the origin, or from
/// outside the world), or across an edge along x or y.
#[derive(Debug, Clone, Copy)]
enum Entry {
    Start = 0,
    X = 1,
    Y = 2,
}

/// The beams of a fan being resolved cell by cell along their line, the
/// lowest first.
struct Fan<'a> {
    /// By ascending slope.
    beams: &'a [FanBeam],
    /// Each beam's hit, once resolved; as long as `beams`.
    hits: &'a mut [Option<RayHit>],
    /// The origin's height \[m\].
    z0: f64,
    max_range_m: f64,
    /// The highest ground \[m\].
    max_height_m: f64,
    /// The normal of the face crossed, by [`Entry`].
    normals: [Vector3<f64>; 3],
    /// The lowest beam not yet resolved.
    next: usize,
}

impl Fan<'_> {
    /// Resolves what can be resolved in a cell of ground height `h` (NaN:
    /// none) that the line crosses from `s_in` to `s_out`, entered as
    /// `entry` says. True once the fan is done: every beam resolved, or the
    /// lowest unresolved one rising above the highest ground.
    fn cell(&mut self, h: f32, s_in: f64, s_out: f64, entry: Entry) -> bool {
        if h.is_finite() {
            let h = f64::from(h);
            while let Some(&b) = self.beams.get(self.next) {
                let t_in = s_in * b.t_per_s;
                let t_out = s_out * b.t_per_s;
                let hit = if self.z0 + t_in * b.dz < h {
                    // Under this cell's top on entering it: its face (or,
                    // in the first cell, under the ground from the start).
                    Some((t_in, self.normals[entry as usize]))
                } else if b.dz < 0.0 && self.z0 + t_out * b.dz <= h {
                    // Down through the top inside the cell.
                    let t = greater(lesser((self.z0 - h) / -b.dz, t_out), t_in);
                    Some((t, Vector3::z()))
                } else {
                    None
                };
                match hit {
                    Some((distance_m, normal)) => {
                        if distance_m <= self.max_range_m {
                            self.hits[self.next] = Some(RayHit { distance_m, normal });
                        }
                        self.next += 1;
                    }
                    // Out of range in this cell: a miss; try the next beam.
                    None if t_out >= self.max_range_m => self.next += 1,
                    // No hit here: none for the beams above either.
                    None => break,
                }
            }
        }
        self.beams
            .get(self.next)
            .is_none_or(|b| b.dz >= 0.0 && self.z0 + s_out * b.t_per_s * b.dz > self.max_height_m)
    }
}
