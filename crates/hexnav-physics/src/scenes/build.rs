//! What every generator builds with: smooth noise, the kept route, walls
//! and stones resolved against the ground, and the step from a layout in
//! its own frame to a [`Scene`] in the world's.
//!
//! A generator lays its world out in a *local* frame: the enclosure is the
//! rectangle `[0, size[0]] x [0, size[1]]`, the start usually near x = 0
//! and the goal near x = size[0]. [`Builder::finish`] then turns and shifts
//! the whole layout by a frame drawn from the seed, so no wall, riser or
//! corridor lies along the world's axes.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::noise::Noise;
use super::{walk, Family, Scene, FIELD_SPACING_M, WALL_HEIGHT_M};
use crate::ground::{Block, Ground, HeightField};
use crate::PhysicsError;

/// Half the width of the kept route's corridor [m]: nothing the robot
/// cannot climb comes closer to the route's centre line.
pub(super) const ROUTE_HALF_M: f64 = 0.8;

/// Nothing is placed within this distance of the start or the goal [m].
pub(super) const PAD_CLEAR_M: f64 = 1.2;

/// The ground within this radius of the start and goal is levelled [m],
/// blending back to the terrain by [`PAD_BLEND_M`].
const PAD_FLAT_M: f64 = 0.6;
const PAD_BLEND_M: f64 = 1.3;

/// The largest world extent the field may cover along x or y [m] (400
/// samples at 0.05 m, less a cell for the random origin).
const MAX_FIELD_SIDE_M: f64 = 19.9;

/// How far the field reaches beyond the enclosure's walls [m].
const FIELD_MARGIN_M: f64 = 0.3;

/// A height term in the local frame.
pub(super) type Relief = Box<dyn Fn(f64, f64) -> f64>;

/// The route a generator keeps open: a polyline from the start to the
/// goal whose corridor ([`ROUTE_HALF_M`] each side) holds nothing the
/// robot cannot climb.
#[derive(Debug, Clone, Default)]
pub(super) struct Route {
    pub points: Vec<[f64; 2]>,
}

impl Route {
    /// Through `points` in order.
    pub fn through(points: Vec<[f64; 2]>) -> Self {
        Self { points }
    }

    /// From `start` to `goal` by `turns` waypoints evenly spaced in x, each
    /// at a y drawn within `[margin, width - margin]`.
    pub fn wander(
        rng: &mut impl Rng,
        start: [f64; 2],
        goal: [f64; 2],
        width: f64,
        turns: usize,
    ) -> Self {
        let margin = 1.3f64.min(width / 2.0);
        let mut points = vec![start];
        for k in 1..=turns {
            let x = start[0] + (goal[0] - start[0]) * k as f64 / (turns + 1) as f64;
            points.push([x, rng.random_range(margin..=width - margin)]);
        }
        points.push(goal);
        Self { points }
    }

    /// Distance from `p` to the polyline [m].
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        self.points
            .windows(2)
            .map(|w| segment_distance(p, w[0], w[1]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether a disc of `radius` about `p` keeps out of the corridor.
    pub fn clear(&self, p: [f64; 2], radius: f64) -> bool {
        self.distance(p) >= ROUTE_HALF_M + radius
    }

    /// Where the polyline crosses the line through `p` along unit `dir`:
    /// the crossings' positions along the line (from `p`) and the sine of
    /// the angle there.
    pub fn crossings(&self, p: [f64; 2], dir: [f64; 2]) -> Vec<(f64, f64)> {
        let n = [-dir[1], dir[0]];
        let side = |q: [f64; 2]| (q[0] - p[0]) * n[0] + (q[1] - p[1]) * n[1];
        let mut out = Vec::new();
        for w in self.points.windows(2) {
            let (a, b) = (side(w[0]), side(w[1]));
            if a == b || a.signum() == b.signum() && a != 0.0 {
                continue;
            }
            let t = a / (a - b);
            let q = [
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ];
            let seg = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
            let len = seg[0].hypot(seg[1]).max(1e-12);
            let sin = ((seg[0] * n[0] + seg[1] * n[1]) / len).abs();
            out.push(((q[0] - p[0]) * dir[0] + (q[1] - p[1]) * dir[1], sin));
        }
        out
    }
}

fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

/// A rectangle's outline, sampled every 0.1 m: centre, yaw, half sizes.
pub(super) fn outline(centre: [f64; 2], yaw: f64, half: [f64; 2]) -> Vec<[f64; 2]> {
    let (s, c) = yaw.sin_cos();
    let at = |u: f64, v: f64| [centre[0] + c * u - s * v, centre[1] + s * u + c * v];
    let mut out = Vec::new();
    let n = |len: f64| ((2.0 * len / 0.1).ceil() as usize).max(1);
    for k in 0..=n(half[0]) {
        let u = -half[0] + 2.0 * half[0] * k as f64 / n(half[0]) as f64;
        out.push(at(u, -half[1]));
        out.push(at(u, half[1]));
    }
    for k in 0..=n(half[1]) {
        let v = -half[1] + 2.0 * half[1] * k as f64 / n(half[1]) as f64;
        out.push(at(-half[0], v));
        out.push(at(half[0], v));
    }
    out
}

/// A wall from `a` to `b` (local), standing [`WALL_HEIGHT_M`] above the
/// highest ground under it and sunk below the lowest.
#[derive(Debug, Clone, Copy)]
pub(super) struct Wall {
    pub a: [f64; 2],
    pub b: [f64; 2],
    pub thickness: f64,
}

/// A box standing on the ground: its top `height` above the ground at its
/// centre, its bottom below the lowest ground under its corners.
#[derive(Debug, Clone, Copy)]
pub(super) struct Stone {
    pub centre: [f64; 2],
    pub half: [f64; 2],
    pub yaw: f64,
    pub height: f64,
}

/// A layout in the local frame, on its way to a [`Scene`].
pub(super) struct Builder {
    /// The enclosure's inside, `[length along x, width along y]` [m].
    pub size: [f64; 2],
    relief: Vec<Relief>,
    /// Boxes at absolute heights (stair treads).
    pub blocks: Vec<Block>,
    pub stones: Vec<Stone>,
    pub walls: Vec<Wall>,
    pub route: Route,
    /// `(x, y, yaw)` in the local frame.
    pub start: [f64; 3],
    pub goal: [f64; 2],
    /// What was drawn, for the description.
    pub notes: Vec<String>,
    roughness: (Noise, f64),
    wall_thickness: f64,
}

impl Builder {
    /// An empty enclosure of `size` with fine roughness of `rough_m`
    /// amplitude (a few millimetres: no height is a whole centimetre).
    pub fn new(rng: &mut impl Rng, size: [f64; 2], rough_m: f64) -> Self {
        let cell = rng.random_range(0.3..0.7);
        Self {
            size,
            relief: Vec::new(),
            blocks: Vec::new(),
            stones: Vec::new(),
            walls: Vec::new(),
            route: Route::default(),
            start: [1.0, size[1] / 2.0, 0.0],
            goal: [size[0] - 1.0, size[1] / 2.0],
            notes: Vec::new(),
            roughness: (Noise::new(rng, cell), rough_m),
            wall_thickness: rng.random_range(0.2..0.35),
        }
    }

    /// Adds a height term.
    pub fn relief(&mut self, f: Relief) {
        self.relief.push(f);
    }

    /// The sum of the height terms at `(x, y)` (before levelling the pads).
    pub fn relief_at(&self, x: f64, y: f64) -> f64 {
        self.relief.iter().map(|f| f(x, y)).sum()
    }

    /// Sets the start and goal, the goal pulled towards the start if they
    /// are more than 11.8 m apart; the start faces along the route's first
    /// leg, give or take 0.4 rad.
    pub fn ends(&mut self, rng: &mut impl Rng, start: [f64; 2], goal: [f64; 2]) {
        let d = (goal[0] - start[0]).hypot(goal[1] - start[1]);
        let k = if d > 11.8 { 11.8 / d } else { 1.0 };
        self.goal = [
            start[0] + k * (goal[0] - start[0]),
            start[1] + k * (goal[1] - start[1]),
        ];
        self.start = [start[0], start[1], rng.random_range(-0.4..0.4)];
    }

    /// Sets the route (and turns the start to face its first leg).
    pub fn set_route(&mut self, route: Route) {
        if let [a, b, ..] = route.points[..] {
            self.start[2] += (b[1] - a[1]).atan2(b[0] - a[0]);
        }
        self.route = route;
    }

    /// Whether a disc of `radius` about `p` keeps clear of the start and
    /// goal pads, its centre inside the walls.
    pub fn clear_of_pads(&self, p: [f64; 2], radius: f64) -> bool {
        let far = |q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) >= PAD_CLEAR_M + radius;
        let inside = p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= self.size[0] && p[1] <= self.size[1];
        far([self.start[0], self.start[1]]) && far(self.goal) && inside
    }

    /// A wall from `a` to `b`.
    pub fn wall(&mut self, a: [f64; 2], b: [f64; 2], thickness: f64) {
        self.walls.push(Wall { a, b, thickness });
    }

    /// The enclosure: four walls just outside the inside rectangle,
    /// overlapping at the corners.
    fn enclose(&mut self) {
        let t = self.wall_thickness;
        let [l, w] = self.size;
        let (lo, hi) = (-t / 2.0, t / 2.0);
        self.wall([-t, lo], [l + t, lo], t);
        self.wall([-t, w + hi], [l + t, w + hi], t);
        self.wall([lo, -t], [lo, w + t], t);
        self.wall([l + hi, -t], [l + hi, w + t], t);
    }

    /// The finished scene, turned into a frame drawn from `rng`.
    pub fn finish(
        mut self,
        rng: &mut ChaCha8Rng,
        family: Family,
        seed: u64,
        what: &str,
    ) -> Result<Scene, PhysicsError> {
        self.enclose();
        let d = (self.goal[0] - self.start[0]).hypot(self.goal[1] - self.start[1]);
        if !(4.0..=12.0).contains(&d) {
            return Err(PhysicsError::Scene(format!(
                "{} seed {seed}: start and goal {d:.2} m apart, not 4-12",
                family.name()
            )));
        }
        let margin = self.wall_thickness + FIELD_MARGIN_M;
        let frame = Frame::draw(rng, self.size, margin);
        let surface = Surface::new(&self);
        let field = frame.field(rng, self.size, margin, &surface)?;
        let mut local = self.blocks.clone();
        local.extend(self.stones.iter().map(|s| surface.stone(s)));
        let resolved: Vec<Block> = self.walls.iter().map(|w| surface.wall(w, &local)).collect();
        local.extend(resolved);
        let blocks = local.iter().map(|b| frame.block(b)).collect();
        let ground = Ground {
            field,
            blocks,
            friction: 0.8,
        };
        ground.validate()?;
        let [sx, sy] = frame.point([self.start[0], self.start[1]]);
        let start = [sx, sy, wrap(self.start[2] + frame.yaw)];
        let mut description = what.to_string();
        for n in &self.notes {
            description.push_str("; ");
            description.push_str(n);
        }
        Scene::checked(
            format!("{}-{seed}", family.name()),
            family,
            seed,
            description,
            ground,
            start,
            frame.point(self.goal),
        )
    }
}

/// An angle in -pi..pi.
pub(super) fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let r = a.rem_euclid(tau);
    if r > std::f64::consts::PI {
        r - tau
    } else {
        r
    }
}

/// The height of the local layout: its terms, the pads levelled, the
/// roughness on top.
struct Surface<'a> {
    builder: &'a Builder,
    pads: Vec<([f64; 2], f64)>,
}

impl<'a> Surface<'a> {
    fn new(builder: &'a Builder) -> Self {
        let pads = [[builder.start[0], builder.start[1]], builder.goal]
            .into_iter()
            .map(|p| (p, builder.relief_at(p[0], p[1])))
            .collect();
        Self { builder, pads }
    }

    fn at(&self, x: f64, y: f64) -> f64 {
        let mut h = self.builder.relief_at(x, y);
        for &(p, level) in &self.pads {
            let d = (x - p[0]).hypot(y - p[1]);
            let t = ((PAD_BLEND_M - d) / (PAD_BLEND_M - PAD_FLAT_M)).clamp(0.0, 1.0);
            let w = t * t * (3.0 - 2.0 * t);
            h += w * (level - h);
        }
        let (noise, amp) = &self.builder.roughness;
        h + amp * noise.at(x, y)
    }

    fn stone(&self, s: &Stone) -> Block {
        let ground = self.at(s.centre[0], s.centre[1]);
        let low = outline(s.centre, s.yaw, s.half)
            .into_iter()
            .map(|p| self.at(p[0], p[1]))
            .fold(ground, f64::min);
        let (top, bottom) = (ground + s.height, low - 0.05);
        Block {
            center_m: [s.centre[0], s.centre[1], 0.5 * (top + bottom)],
            half_extents_m: [s.half[0], s.half[1], 0.5 * (top - bottom)],
            yaw_rad: s.yaw,
        }
    }

    /// The wall's box: from 0.3 m below the lowest ground under it to
    /// [`WALL_HEIGHT_M`] above the highest ground or box top there.
    fn wall(&self, w: &Wall, blocks: &[Block]) -> Block {
        let (dx, dy) = (w.b[0] - w.a[0], w.b[1] - w.a[1]);
        let centre = [0.5 * (w.a[0] + w.b[0]), 0.5 * (w.a[1] + w.b[1])];
        let yaw = dy.atan2(dx);
        let half = [0.5 * dx.hypot(dy), 0.5 * w.thickness];
        let (s, c) = yaw.sin_cos();
        let (nu, nv) = (
            (2.0 * half[0] / 0.2).ceil() as usize,
            (2.0 * half[1] / 0.2).ceil() as usize,
        );
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..=nu {
            for j in 0..=nv {
                let u = -half[0] + 2.0 * half[0] * i as f64 / nu.max(1) as f64;
                let v = -half[1] + 2.0 * half[1] * j as f64 / nv.max(1) as f64;
                let (x, y) = (centre[0] + c * u - s * v, centre[1] + s * u + c * v);
                let g = self.at(x, y);
                let top = blocks
                    .iter()
                    .filter_map(|b| b.top_at(x, y))
                    .fold(g, f64::max);
                lo = lo.min(g);
                hi = hi.max(top);
            }
        }
        let (top, bottom) = (hi + WALL_HEIGHT_M, lo - 0.3);
        Block {
            center_m: [centre[0], centre[1], 0.5 * (top + bottom)],
            half_extents_m: [half[0], half[1], 0.5 * (top - bottom)],
            yaw_rad: yaw,
        }
    }
}

/// Where the local layout stands in the world: `world = R(yaw) local +
/// offset`.
struct Frame {
    yaw: f64,
    offset: [f64; 2],
}

impl Frame {
    /// A yaw drawn from the whole circle (folded towards the nearest axis
    /// until the turned enclosure fits the field's limit) and an offset
    /// that puts the enclosure's centre within a metre of the world origin.
    fn draw(rng: &mut impl Rng, size: [f64; 2], margin: f64) -> Self {
        let quarter = std::f64::consts::FRAC_PI_2;
        let mut yaw: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        for _ in 0..64 {
            let (s, c) = yaw.sin_cos();
            let (l, d) = (size[0] + 2.0 * margin, size[1] + 2.0 * margin);
            let w = l * c.abs() + d * s.abs();
            let h = l * s.abs() + d * c.abs();
            if w.max(h) <= MAX_FIELD_SIDE_M {
                break;
            }
            let axis = (yaw / quarter).round() * quarter;
            yaw = axis + 0.8 * (yaw - axis);
        }
        let (s, c) = yaw.sin_cos();
        let (hx, hy) = (size[0] / 2.0, size[1] / 2.0);
        let centre = [c * hx - s * hy, s * hx + c * hy];
        let offset = [
            rng.random_range(-1.0..1.0) - centre[0],
            rng.random_range(-1.0..1.0) - centre[1],
        ];
        Self { yaw, offset }
    }

    fn point(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        [
            c * p[0] - s * p[1] + self.offset[0],
            s * p[0] + c * p[1] + self.offset[1],
        ]
    }

    fn local(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        let (x, y) = (p[0] - self.offset[0], p[1] - self.offset[1]);
        [c * x + s * y, -s * x + c * y]
    }

    fn block(&self, b: &Block) -> Block {
        let [x, y] = self.point([b.center_m[0], b.center_m[1]]);
        Block {
            center_m: [x, y, b.center_m[2]],
            half_extents_m: b.half_extents_m,
            yaw_rad: wrap(b.yaw_rad + self.yaw),
        }
    }

    /// The world field over the turned enclosure plus `margin`, its origin
    /// a random fraction of a cell off.
    fn field(
        &self,
        rng: &mut impl Rng,
        size: [f64; 2],
        margin: f64,
        surface: &Surface,
    ) -> Result<HeightField, PhysicsError> {
        let corners = [
            [-margin, -margin],
            [size[0] + margin, -margin],
            [-margin, size[1] + margin],
            [size[0] + margin, size[1] + margin],
        ]
        .map(|p| self.point(p));
        let lo = |k: usize| corners.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
        let hi = |k: usize| {
            corners
                .iter()
                .map(|p| p[k])
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let s = FIELD_SPACING_M;
        let origin = [
            lo(0) - rng.random_range(0.0..s),
            lo(1) - rng.random_range(0.0..s),
        ];
        let extent = [hi(0) - origin[0], hi(1) - origin[1]];
        let field = HeightField::from_fn(origin, extent, s, |x, y| {
            let [u, v] = self.local([x, y]);
            surface.at(u, v)
        })?;
        if field.rows() > 400 || field.cols() > 400 {
            return Err(PhysicsError::Scene(format!(
                "a field of {} x {} samples (at most 400 x 400)",
                field.cols(),
                field.rows()
            )));
        }
        Ok(field)
    }
}

/// The scene's walkability verdict: the walking distance from start to
/// goal, or why there is none.
pub(super) fn route_check(
    ground: &Ground,
    start: [f64; 2],
    goal: [f64; 2],
) -> Result<f64, PhysicsError> {
    let w = walk::Walkability::new(ground);
    for (what, p) in [("start", start), ("goal", goal)] {
        if !w.walkable_at(p) {
            return Err(PhysicsError::Scene(format!(
                "the {what} ({:.2}, {:.2}) is not on walkable ground",
                p[0], p[1]
            )));
        }
    }
    let unwalkable = || PhysicsError::Scene("the start or goal is off the field".into());
    let dist = w.distances(start).ok_or_else(unwalkable)?;
    if w.reaches_border(&dist) {
        return Err(PhysicsError::Scene(
            "the walls leak: the field's border is reachable from the start".into(),
        ));
    }
    let g = w.index(goal).ok_or_else(unwalkable)?;
    if !dist[g].is_finite() {
        return Err(PhysicsError::Scene(format!(
            "no walkable route from ({:.2}, {:.2}) to ({:.2}, {:.2})",
            start[0], start[1], goal[0], goal[1]
        )));
    }
    Ok(dist[g])
}
