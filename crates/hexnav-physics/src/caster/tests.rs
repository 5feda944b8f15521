//! The caster's tests: against parry on random grounds (hills, steps,
//! noise; yawed boxes), rays exactly along cell edges and diagonals and
//! through corners, straight down against [`Ground::height_at`], rays from
//! under the ground or beside the field, many rays at once, and inputs that
//! must not panic.

use std::f64::consts::PI;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::ground::{Block, HeightField};

/// Rays are cast this far.
pub(super) const RANGE_M: f64 = 30.0;

/// A field of `kind`: 0 rolling hills, 1 terraces of sharp steps, 2
/// random noise, 3 mostly flat with a few tall spikes.
pub(super) fn random_field(seed: u64, kind: u32, size: [usize; 2], spacing_m: f64) -> HeightField {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let origin = [rng.random_range(-3.0..1.0), rng.random_range(-2.0..2.0)];
    let [cols, rows] = size;
    let phase: [f64; 4] = std::array::from_fn(|_| rng.random_range(0.0..2.0 * PI));
    let mut heights = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            let (x, y) = (c as f64 * spacing_m, r as f64 * spacing_m);
            let hills = 0.3 * (1.1 * x + phase[0]).sin() * (0.7 * y + phase[1]).cos()
                + 0.15 * (2.3 * x + 1.9 * y + phase[2]).sin();
            let h = match kind {
                0 => hills,
                1 => (hills / 0.12).round() * 0.12 + 0.02 * (3.0 * y + phase[3]).sin(),
                2 => rng.random_range(-0.2..0.2),
                _ if rng.random_bool(0.01) => rng.random_range(0.3..1.5),
                _ => 0.0,
            };
            heights.push(h as f32);
        }
    }
    HeightField::new(rows, cols, spacing_m, origin, heights).expect("a valid field")
}

/// `n` yawed boxes over the field (some beyond its edge): stones, kerbs,
/// tall thin walls; standing on, sunk into or floating above the ground.
pub(super) fn random_blocks(rng: &mut impl Rng, field: &HeightField, n: usize) -> Vec<Block> {
    let [x0, y0, x1, y1] = field.bounds();
    (0..n)
        .map(|_| {
            let (x, y) = (
                rng.random_range(x0 - 0.5..x1 + 0.5),
                rng.random_range(y0 - 0.5..y1 + 0.5),
            );
            let base = field
                .height_at(x.clamp(x0, x1), y.clamp(y0, y1))
                .expect("clamped into the field");
            let half = match rng.random_range(0..3) {
                0 => [0.05, 0.3, rng.random_range(0.2..0.8)],
                1 => [rng.random_range(0.1..0.6), rng.random_range(0.1..0.6), 0.08],
                _ => [0.15, 0.15, 0.15].map(|v: f64| v * rng.random_range(0.3..2.0)),
            };
            let lift = rng.random_range(-0.6..1.2) * half[2];
            Block {
                center_m: [x, y, base + lift],
                half_extents_m: half,
                yaw_rad: rng.random_range(-PI..PI),
            }
        })
        .collect()
}

/// A random origin: mostly above the ground within the field (some in
/// boxes), sometimes beside the field at any height.
pub(super) fn random_origin(rng: &mut impl Rng, ground: &Ground) -> [f64; 3] {
    let [x0, y0, x1, y1] = ground.field.bounds();
    let top = ground.max_height();
    if rng.random_bool(0.15) {
        let x = rng.random_range(x0 - 3.0..x1 + 3.0);
        let y = if (x0..=x1).contains(&x) {
            [
                rng.random_range(y0 - 3.0..y0),
                rng.random_range(y1..y1 + 3.0),
            ][rng.random_range(0..2)]
        } else {
            rng.random_range(y0 - 3.0..y1 + 3.0)
        };
        return [x, y, rng.random_range(-1.0..top + 1.5)];
    }
    let (x, y) = (rng.random_range(x0..x1), rng.random_range(y0..y1));
    let floor = ground.field.height_at(x, y).expect("inside");
    [x, y, floor + rng.random_range(0.02..2.5)]
}

/// A random unit direction: uniform on the sphere, downward like a
/// lidar's beams, axis-aligned or diagonal in the horizontal, or (nearly)
/// vertical.
fn random_direction(rng: &mut impl Rng) -> [f64; 3] {
    let azimuth = rng.random_range(0.0..2.0 * PI);
    let elevation = match rng.random_range(0..10) {
        0..=3 => rng.random_range(-1.0f64..1.0).asin(),
        4..=6 => rng.random_range(-60f64..2.0).to_radians(),
        7 | 8 => {
            let e = rng.random_range(-40f64..10.0).to_radians();
            let a = f64::from(rng.random_range(0..8u8)) * PI / 4.0;
            return [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()];
        }
        _ => {
            let sideways = [0.0, 1e-15, 1e-9, 1e-6, 1e-3][rng.random_range(0..5)];
            let down = if rng.random_bool(0.8) { -1.0 } else { 1.0 };
            return [sideways * azimuth.cos(), sideways * azimuth.sin(), down];
        }
    };
    [
        elevation.cos() * azimuth.cos(),
        elevation.cos() * azimuth.sin(),
        elevation.sin(),
    ]
}

/// The ray rounded to `f32`, so that parry and the caster cast one ray.
fn as_f32(v: [f64; 3]) -> [f64; 3] {
    v.map(|v| f64::from(v as f32))
}

pub(super) fn unit(d: [f64; 3]) -> [f64; 3] {
    unit_direction(d).expect("a usable direction")
}

pub(super) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// How far two distances may differ: parry's `f32` rounding (~1e-6 m of
/// position) grows as `1 / cos` of the incidence on a grazing ray.
fn allowed_m(dir: [f64; 3], hit: &RayHit) -> f64 {
    1e-4f64.max(4e-6 / dot(unit(dir), hit.normal).abs())
}

/// The same answer: both miss, or both hit at distances within
/// [`allowed_m`] with normals within 1e-4 rad (both zero from inside).
pub(super) fn same(dir: [f64; 3], a: Option<RayHit>, b: Option<RayHit>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => {
            let dn = [0, 1, 2].map(|k| a.normal[k] - b.normal[k]);
            (a.distance_m - b.distance_m).abs() <= allowed_m(dir, &a) && dot(dn, dn).sqrt() < 1e-4
        }
        _ => false,
    }
}

/// The ray's origin moved 1e-5 m: up, down, or sideways in one of eight
/// directions off the lattice's lines (so into each face around a vertex).
pub(super) fn nudged(o: [f64; 3]) -> impl Iterator<Item = [f64; 3]> {
    (0..10).map(move |i| {
        let a = (20.0 + 45.0 * f64::from(i)).to_radians();
        let step = match i {
            8 => [0.0, 0.0, 1e-5],
            9 => [0.0, 0.0, -1e-5],
            _ => [1e-5 * a.cos(), 1e-5 * a.sin(), 0.0],
        };
        [0, 1, 2].map(|k| o[k] + step[k])
    })
}

/// A tie: within 1e-5 m of this ray ([`nudged`]) the caster gives parry's
/// answer, or parry the caster's. Where the first hit jumps (between two
/// surfaces, off a silhouette) or the normal does (on an edge between
/// faces), `f32` rounding can land on either side; and parry's
/// ray-triangle test is not watertight, so a ray exactly along a shared
/// edge can slip between its two triangles.
fn tie(
    caster: &GroundCaster,
    parry: &ParryGround,
    (o, d, range): ([f64; 3], [f64; 3], f64),
    ours: Option<RayHit>,
    theirs: Option<RayHit>,
) -> bool {
    nudged(o).any(|p| {
        same(d, caster.cast_ray(p, d, range), theirs)
            || same(d, ours, parry.cast_ray_on_every_triangle(p, d, range))
    })
}

/// Where a ray from beside the field enters the field's extent under its
/// surface (the caster meets a wall there, parry passes under), if it does.
fn enters_under_the_side(field: &HeightField, o: [f64; 3], d: [f64; 3]) -> Option<f64> {
    let [x0, y0, x1, y1] = field.bounds();
    if (x0..=x1).contains(&o[0]) && (y0..=y1).contains(&o[1]) {
        return None;
    }
    let (lo, hi) = ([x0, y0], [x1, y1]);
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for k in 0..2 {
        if d[k] == 0.0 {
            if !(lo[k]..=hi[k]).contains(&o[k]) {
                return None;
            }
            continue;
        }
        let (a, b) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    let at = [0, 1, 2].map(|k| o[k] + t0 * d[k]);
    let h = field.height_at(at[0].clamp(x0, x1), at[1].clamp(y0, y1))?;
    (t0 <= t1 && at[2] < h).then_some(t0)
}

/// What comparing with parry found.
#[derive(Debug, Default)]
struct Tally {
    rays: usize,
    hits: usize,
    box_hits: usize,
    ties: usize,
    normal_ties: usize,
    parry_misses: usize,
    walls: usize,
    max_error_m: f64,
}

/// Casts `(origin, dir)` with both and checks they agree (or tie).
fn compare(
    ground: &Ground,
    caster: &GroundCaster,
    parry: &ParryGround,
    o: [f64; 3],
    d: [f64; 3],
    t: &mut Tally,
) {
    let (o, d) = (as_f32(o), as_f32(d));
    let u = unit(d);
    let mut range = RANGE_M;
    if let Some(wall) = enters_under_the_side(&ground.field, o, u) {
        // Checked up to just short of the wall, then the wall itself.
        range = RANGE_M.min(wall - 1e-6);
        let full = caster.cast_ray(o, d, RANGE_M);
        let short = caster.cast_ray(o, d, range);
        if short.is_none() && wall <= RANGE_M {
            let w = full.expect("the field's side is a wall");
            assert!(
                (w.distance_m - wall).abs() < 1e-9,
                "{o:?} {d:?}: {w:?} wall at {wall}"
            );
            assert!(
                w.normal[2] == 0.0 && dot(w.normal, u) < -0.0,
                "{o:?} {d:?}: {w:?}"
            );
            t.walls += 1;
        }
    }
    let ours = caster.cast_ray(o, d, range);
    let theirs = parry.cast_ray(o, d, range);
    t.rays += 1;
    if let Some(h) = ours {
        t.hits += 1;
        let p = [0, 1, 2].map(|k| o[k] + h.distance_m * u[k]);
        let above = ground
            .field
            .height_at(p[0], p[1])
            .is_none_or(|z| p[2] > z + 1e-6);
        t.box_hits += usize::from(above);
    }
    if same(d, ours, theirs) {
        if let (Some(a), Some(b)) = (ours, theirs) {
            if dot(u, a.normal).abs() > 0.02 {
                t.max_error_m = t.max_error_m.max((a.distance_m - b.distance_m).abs());
            }
        }
        return;
    }
    // parry's walk over its cells is not watertight (below): its own
    // triangles, every one cast, decide.
    let every = parry.cast_ray_on_every_triangle(o, d, range);
    if same(d, ours, every) {
        t.parry_misses += 1;
        return;
    }
    assert!(
        tie(caster, parry, (o, d, range), ours, every),
        "{o:?} {d:?}: caster {ours:?} parry {theirs:?}, on every triangle {every:?}"
    );
    match (ours, every) {
        (Some(a), Some(b)) if (a.distance_m - b.distance_m).abs() <= allowed_m(d, &a) => {
            t.normal_ties += 1
        }
        _ => t.ties += 1,
    }
}

#[test]
fn the_caster_agrees_with_parry_on_random_grounds() {
    let fields = [
        random_field(1, 0, [90, 70], 0.05),
        random_field(2, 1, [60, 80], 0.1),
        random_field(3, 2, [50, 50], 0.08),
        random_field(4, 3, [70, 60], 0.1),
        random_field(5, 0, [300, 2], 0.05),
        random_field(6, 2, [2, 2], 0.5),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut tally = Tally::default();
    for (i, field) in fields.into_iter().enumerate() {
        let mut ground = Ground::new(field);
        let n = [12, 30, 5, 150, 8, 3][i];
        ground.blocks = random_blocks(&mut rng, &ground.field, n);
        let (caster, parry) = (GroundCaster::new(&ground), ParryGround::new(&ground));
        for _ in 0..3000 {
            let (o, d) = (random_origin(&mut rng, &ground), random_direction(&mut rng));
            compare(&ground, &caster, &parry, o, d, &mut tally);
        }
    }
    let t = &tally;
    println!("{t:?}");
    assert!(t.max_error_m <= 1e-4, "{t:?}");
    // Not vacuous: hits and misses, on boxes and on the field, some walls.
    assert!(t.hits > t.rays / 4 && t.hits < t.rays * 9 / 10, "{t:?}");
    assert!(t.box_hits > t.hits / 20 && t.box_hits < t.hits / 2, "{t:?}");
    assert!(t.walls > 20, "{t:?}");
    // Ties are rare: rays within 1e-5 m of a jump in what they hit.
    assert!(t.ties <= t.rays / 200, "{t:?}");
}

/// A field on a power-of-two lattice, so that its sample points, edges and
/// diagonals are exact in `f32` and `f64`.
fn lattice_ground(kind: u32) -> Ground {
    let mut f = random_field(10 + u64::from(kind), kind, [48, 40], 0.125);
    f = HeightField::new(
        f.rows(),
        f.cols(),
        0.125,
        [-2.0, -1.5],
        f.heights().to_vec(),
    )
    .expect("valid");
    Ground::new(f)
}

#[test]
fn rays_along_edges_and_diagonals_and_through_corners_agree_with_parry() {
    let mut tally = Tally::default();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for kind in 0..4 {
        let ground = lattice_ground(kind);
        let (caster, parry) = (GroundCaster::new(&ground), ParryGround::new(&ground));
        let top = ground.max_height();
        for _ in 0..1500 {
            // From a lattice point (or a point on a lattice line) above
            // the ground, along an edge, a diagonal or an anti-diagonal,
            // or straight down onto the lattice point.
            let (c, r) = (rng.random_range(0..48), rng.random_range(0..40));
            let [x, y] = [-2.0 + 0.125 * f64::from(c), -1.5 + 0.125 * f64::from(r)];
            let along_line = if rng.random_bool(0.3) { 0.0625 } else { 0.0 };
            let o = [
                x + along_line,
                y,
                top + rng.random_range(0.0..1.0f64).round() * 0.5,
            ];
            let (h, v) = [(1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, -1.0), (0.0, 0.0)]
                [rng.random_range(0..5)];
            let (sh, sv) = (
                if rng.random_bool(0.5) { h } else { -h },
                if rng.random_bool(0.5) { v } else { -v },
            );
            let down = -[0.125, 0.25, 0.5, 1.0, 4.0][rng.random_range(0..5)];
            let d = if (h, v) == (0.0, 0.0) {
                [0.0, 0.0, -1.0]
            } else {
                [sh, sv, down]
            };
            compare(&ground, &caster, &parry, o, d, &mut tally);
        }
    }
    let t = &tally;
    println!("{t:?}");
    assert!(t.max_error_m <= 1e-4, "{t:?}");
    assert!(t.hits > t.rays / 2, "{t:?}");
    // Hits on edges, where the normal is either face's, are common here;
    // a jump in distance is not.
    assert!(t.normal_ties > t.rays / 50, "{t:?}");
    assert!(t.ties <= t.rays / 100, "{t:?}");
}

#[test]
fn straight_down_meets_the_top_of_the_ground() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for kind in 0..4 {
        let mut ground = Ground::new(random_field(30 + u64::from(kind), kind, [64, 48], 0.1));
        ground.blocks = random_blocks(&mut rng, &ground.field, 25);
        let caster = GroundCaster::new(&ground);
        let [x0, y0, x1, y1] = ground.field.bounds();
        let z = ground.max_height() + 1.0;
        let mut on_boxes = 0;
        for i in 0..2000 {
            let (mut x, mut y) = (rng.random_range(x0..x1), rng.random_range(y0..y1));
            if i % 4 == 0 {
                // Onto a sample, or onto an edge between two.
                x = x0 + ((x - x0) / 0.1).round() * 0.1;
                y = if i % 8 == 0 {
                    y0 + ((y - y0) / 0.1).round() * 0.1
                } else {
                    y
                };
            }
            let top = ground.height_at(x, y).expect("inside");
            on_boxes += usize::from(top > ground.field.height_at(x, y).expect("inside"));
            let hit = caster
                .cast_ray([x, y, z], [0.0, 0.0, -1.0], 30.0)
                .expect("ground below");
            assert!(
                (z - hit.distance_m - top).abs() < 1e-9,
                "({x}, {y}): {hit:?} top {top}"
            );
            assert!(hit.normal[2] > 0.0 && (dot(hit.normal, hit.normal) - 1.0).abs() < 1e-12);
        }
        assert!(on_boxes > 50, "{on_boxes}");
    }
}

#[test]
fn under_the_ground_a_ray_hits_at_once_and_beside_the_field_it_meets_a_wall() {
    let field = HeightField::from_fn([0.0, 0.0], [2.0, 1.0], 0.1, |x, y| 0.2 + 0.1 * x - 0.05 * y)
        .expect("valid");
    let mut ground = Ground::new(field);
    ground
        .blocks
        .push(Block::aabb([3.0, 0.0, 0.0], [3.5, 0.5, 1.0]));
    let caster = GroundCaster::new(&ground);
    let inside = RayHit {
        distance_m: 0.0,
        normal: [0.0; 3],
    };
    // Under the field, whichever way the ray goes; inside the box.
    for d in [[0.0, 0.0, 1.0], [1.0, 0.3, -0.2], [0.0, 0.0, -1.0]] {
        assert_eq!(caster.cast_ray([1.0, 0.5, 0.2], d, 30.0), Some(inside));
        assert_eq!(caster.cast_ray([3.2, 0.2, 0.5], d, 30.0), Some(inside));
    }
    // From beside the field, below its edge: its side is a wall.
    let hit = caster
        .cast_ray([-1.0, 0.5, 0.0], [1.0, 0.0, 0.0], 30.0)
        .expect("the side");
    assert!(
        (hit.distance_m - 1.0).abs() < 1e-12 && hit.normal == [-1.0, 0.0, 0.0],
        "{hit:?}"
    );
    let hit = caster
        .cast_ray([1.0, 3.0, 0.0], [0.0, -1.0, 0.0], 30.0)
        .expect("the side");
    assert!(
        (hit.distance_m - 2.0).abs() < 1e-12 && hit.normal == [0.0, 1.0, 0.0],
        "{hit:?}"
    );
    // Above the edge it goes on to the surface; the field is not infinite.
    let hit = caster
        .cast_ray([-1.0, 0.5, 0.3], [1.0, 0.0, -0.1], 30.0)
        .expect("the top");
    assert!(hit.normal[2] > 0.9, "{hit:?}");
    assert_eq!(
        caster.cast_ray([-0.5, 0.5, 5.0], [0.0, 0.0, -1.0], 30.0),
        None
    );
    assert_eq!(
        caster.cast_ray([2.5, 0.5, 0.0], [1.0, 0.0, -0.5], 30.0),
        None
    );
    // The box beside the field, and the range.
    let hit = caster
        .cast_ray([5.0, 0.25, 0.5], [-1.0, 0.0, 0.0], 30.0)
        .expect("the box");
    assert!(
        (hit.distance_m - 1.5).abs() < 1e-12 && hit.normal == [1.0, 0.0, 0.0],
        "{hit:?}"
    );
    assert_eq!(
        caster.cast_ray([5.0, 0.25, 0.5], [-1.0, 0.0, 0.0], 1.4),
        None
    );
    assert!(caster
        .cast_ray([5.0, 0.25, 0.5], [-1.0, 0.0, 0.0], 1.5)
        .is_some());
}

#[test]
fn unusable_rays_and_extreme_values_return_none_or_a_finite_hit() {
    let mut ground = Ground::new(random_field(40, 1, [30, 30], 0.1));
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    ground.blocks = random_blocks(&mut rng, &ground.field, 10);
    ground.blocks.push(Block {
        center_m: [f64::NAN, 0.0, 0.0],
        half_extents_m: [1.0; 3],
        yaw_rad: 0.0,
    });
    let caster = GroundCaster::new(&ground);
    let (o, d) = ([0.0, 0.0, 3.0], [0.1, 0.0, -1.0]);
    assert!(caster.cast_ray(o, d, 30.0).is_some());
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    for (o, d, r) in [
        ([nan, 0.0, 3.0], d, 30.0),
        ([inf, 0.0, 3.0], d, 30.0),
        (o, [0.0, 0.0, 0.0], 30.0),
        (o, [nan, 0.0, -1.0], 30.0),
        (o, [inf, 0.0, -1.0], 30.0),
        (o, d, nan),
        (o, d, -1.0),
    ] {
        assert_eq!(caster.cast_ray(o, d, r), None, "{o:?} {d:?} {r}");
    }
    // Huge and tiny values are cast (no panic, finite answers).
    let big = [1e300, -1e300, 1e-300, 5e-324, f64::MAX, -f64::MAX];
    for _ in 0..3000 {
        let pick = |rng: &mut ChaCha8Rng| {
            if rng.random_bool(0.5) {
                big[rng.random_range(0..big.len())]
            } else {
                rng.random_range(-3.0..3.0)
            }
        };
        let o = [0; 3].map(|_| pick(&mut rng));
        let d = [0; 3].map(|_| pick(&mut rng));
        let r = [30.0, inf, 1e300, 0.0][rng.random_range(0..4)];
        if let Some(h) = caster.cast_ray(o, d, r) {
            assert!(
                h.distance_m >= 0.0 && h.distance_m <= r,
                "{o:?} {d:?}: {h:?}"
            );
        }
    }
    // A long direction is as good as a unit one.
    assert_eq!(
        caster.cast_ray(o, [1e300, 0.0, -1e301], 30.0),
        caster.cast_ray(o, [0.1, 0.0, -1.0], 30.0)
    );
}

#[test]
fn many_rays_on_threads_are_each_cast_as_one() {
    let mut ground = Ground::new(random_field(50, 0, [120, 120], 0.05));
    let mut rng = ChaCha8Rng::seed_from_u64(51);
    ground.blocks = random_blocks(&mut rng, &ground.field, 20);
    let caster = GroundCaster::new(&ground);
    let rays: Vec<_> = (0..5000)
        .map(|_| (random_origin(&mut rng, &ground), random_direction(&mut rng)))
        .collect();
    let one: Vec<_> = rays
        .iter()
        .map(|&(o, d)| caster.cast_ray(o, d, RANGE_M))
        .collect();
    assert!(one.iter().filter(|h| h.is_some()).count() > 1000);
    let mut out = vec![None; 3];
    for threads in [0, 1, 2, 3, 64] {
        caster.cast_many(&rays, RANGE_M, threads, &mut out);
        assert_eq!(out, one, "{threads} threads");
    }
    caster.cast_many(&rays[..7], RANGE_M, 4, &mut out);
    assert_eq!(out, one[..7]);
    caster.cast_many(&[], RANGE_M, 4, &mut out);
    assert!(out.is_empty());
}
