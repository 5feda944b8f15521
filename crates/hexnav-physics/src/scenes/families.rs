//! The generated families: hills, slopes, rubble, steps, ditches, walls
//! and a mixture of them. See the module documentation of [`super`] for
//! what each draws.

use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::build::{Builder, Route};
use super::earthworks;
use super::features::{self, StoneSpec, Zone};
use super::noise::{hills_relief, Fbm};

/// A room of `length x width` (drawn by the caller), with a start near its
/// west wall and a goal near its east wall at random y, and a wandering
/// route between them through `turns` waypoints.
fn room(rng: &mut ChaCha8Rng, size: [f64; 2], rough: f64, turns: usize) -> Builder {
    let mut b = Builder::new(rng, size, rough);
    let y = |rng: &mut ChaCha8Rng| rng.random_range(1.3..size[1] - 1.3);
    let start = [rng.random_range(1.0..1.5), y(rng)];
    let goal = [size[0] - rng.random_range(1.0..1.5), y(rng)];
    b.ends(rng, start, goal);
    let route = Route::wander(rng, start, b.goal, size[1], turns);
    b.set_route(route);
    b
}

/// Gentle hills over the whole room, steepest at `max_deg`.
fn gentle(b: &mut Builder, rng: &mut ChaCha8Rng, max_deg: f64) {
    let cell = rng.random_range(2.0..4.0);
    let fbm = Fbm::new(rng, 2, cell, 0.5);
    b.relief(hills_relief(fbm, [0.0, 0.0, b.size[0], b.size[1]], max_deg));
}

/// The flattest of `candidates` by the builder's relief, ties broken at
/// random.
fn flattest(b: &Builder, rng: &mut ChaCha8Rng, candidates: &[[f64; 2]]) -> Option<[f64; 2]> {
    let slope = |p: [f64; 2]| {
        let h = 0.3;
        let gx = b.relief_at(p[0] + h, p[1]) - b.relief_at(p[0] - h, p[1]);
        let gy = b.relief_at(p[0], p[1] + h) - b.relief_at(p[0], p[1] - h);
        gx.hypot(gy) / (2.0 * h)
    };
    candidates
        .iter()
        .map(|&p| (slope(p) + rng.random_range(0.0..0.02), p))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, p)| p)
}

/// Rolling hills: 3-5 octaves of smooth noise, steepest 12-24 deg.
pub(super) fn hills(rng: &mut ChaCha8Rng) -> (Builder, &'static str) {
    let size = [rng.random_range(10.0..16.0), rng.random_range(9.0..14.0)];
    let rough = rng.random_range(0.002..0.005);
    let mut b = Builder::new(rng, size, rough);
    let (octaves, cell, gain) = (
        rng.random_range(3..=5usize),
        rng.random_range(3.0..7.0),
        rng.random_range(0.4..0.6),
    );
    let steepest = rng.random_range(12.0..24.0);
    let fbm = Fbm::new(rng, octaves, cell, gain);
    b.relief(hills_relief(fbm, [0.0, 0.0, size[0], size[1]], steepest));
    let lattice: Vec<[f64; 2]> = (0..64)
        .flat_map(|i| (0..64).map(move |j| [1.3 + i as f64 * 0.25, 1.3 + j as f64 * 0.25]))
        .filter(|p| p[0] <= size[0] - 1.3 && p[1] <= size[1] - 1.3)
        .collect();
    let west: Vec<[f64; 2]> = lattice
        .iter()
        .copied()
        .filter(|p| p[0] < size[0] / 3.0)
        .collect();
    let start = flattest(&b, rng, &west).unwrap_or([1.3, size[1] / 2.0]);
    let east: Vec<[f64; 2]> = lattice
        .iter()
        .copied()
        .filter(|p| p[0] > 2.0 * size[0] / 3.0)
        .filter(|p| (4.2..=11.8).contains(&(p[0] - start[0]).hypot(p[1] - start[1])))
        .collect();
    let goal = flattest(&b, rng, &east).unwrap_or([size[0] - 1.3, size[1] / 2.0]);
    b.ends(rng, start, goal);
    b.set_route(Route::through(vec![start, b.goal]));
    b.notes.push(format!(
        "{:.1} x {:.1} m, {octaves} octaves from {cell:.2} m, gain {gain:.2}, steepest {steepest:.1} deg",
        size[0], size[1]
    ));
    (b, "rolling hills")
}

/// One or two ridges of planar ramps, the route's lane gentle, the others
/// steep, on a room tilted 0-4 deg.
pub(super) fn slopes(rng: &mut ChaCha8Rng) -> (Builder, &'static str) {
    let size = [rng.random_range(11.0..16.0), rng.random_range(6.5..10.0)];
    let rough = rng.random_range(0.001..0.003);
    let mut b = Builder::new(rng, size, rough);
    let y = |rng: &mut ChaCha8Rng| rng.random_range(1.3..size[1] - 1.3);
    let start = [rng.random_range(1.0..1.5), y(rng)];
    let goal = [size[0] - rng.random_range(1.0..1.5), y(rng)];
    b.ends(rng, start, goal);
    let count = if size[0] > 13.5 && rng.random_bool(0.6) {
        2
    } else {
        1
    };
    let bands = Zone::between_ends(&b).split(count);
    let lanes: Vec<f64> = bands.iter().map(|_| y(rng)).collect();
    let mut points = vec![start];
    for (z, &ly) in bands.iter().zip(&lanes) {
        points.extend([[z.x0, ly], [z.x1, ly]]);
    }
    points.push(b.goal);
    b.set_route(Route::through(points));
    for (z, &ly) in bands.iter().zip(&lanes) {
        let note = earthworks::ridge(&mut b, rng, *z, [ly, ly]);
        b.notes.push(note);
    }
    let tilt = rng.random_range(0.0..4.0f64);
    let dir = rng.random_range(0.0..std::f64::consts::TAU);
    let (t, (s, c)) = (tilt.to_radians().tan(), dir.sin_cos());
    let centre = [size[0] / 2.0, size[1] / 2.0];
    b.relief(Box::new(move |x, y| {
        t * (c * (x - centre[0]) + s * (y - centre[1]))
    }));
    b.notes.push(format!("tilted {tilt:.1} deg"));
    (
        b,
        "ridges of planar ramps: the route's lane gentle, others too steep",
    )
}

/// Dense stones on gentle ground; low and sparse on the route.
pub(super) fn rubble(rng: &mut ChaCha8Rng) -> (Builder, &'static str) {
    let size = [rng.random_range(9.0..14.0), rng.random_range(6.0..10.0)];
    let (rough, turns) = (rng.random_range(0.003..0.008), rng.random_range(1..=3));
    let mut b = room(rng, size, rough, turns);
    let slope = rng.random_range(2.0..6.0);
    gentle(&mut b, rng, slope);
    let zone = Zone::all(&b);
    let n = rng.random_range(15..=40);
    let bumps = features::bumps(&mut b, rng, zone, n, [0.03, 0.15], [0.2, 0.6]);
    let spec = StoneSpec {
        per_m2: rng.random_range(1.5..3.0),
        half: [0.05, 0.4],
        low: [0.03, 0.25],
        tall: [0.28, 0.55],
        tall_share: 0.25,
        route_max: 0.14,
        route_keep: 0.5,
    };
    let stones = features::stones(&mut b, rng, zone, &spec);
    b.notes.push(format!(
        "{:.1} x {:.1} m, {stones} stones ({:.2} per m2), {bumps} bumps",
        size[0], size[1], spec.per_m2
    ));
    (b, "rubble: dense stones, low and sparse on the route")
}

/// Terrace edges across the room and kerbs on the terraces.
pub(super) fn steps(rng: &mut ChaCha8Rng) -> (Builder, &'static str) {
    let size = [rng.random_range(10.0..15.0), rng.random_range(6.0..10.0)];
    let (rough, turns) = (rng.random_range(0.003..0.008), rng.random_range(1..=2));
    let mut b = room(rng, size, rough, turns);
    gentle(&mut b, rng, 3.0);
    let zone = Zone::between_ends(&b);
    let n = rng.random_range(3..=6);
    let (edges, notes) = earthworks::terraces(&mut b, rng, zone, n);
    b.notes.extend(notes);
    let k = rng.random_range(3..=8);
    let all = Zone::all(&b);
    let kerbs = earthworks::kerbs(&mut b, rng, all, &edges, k);
    b.notes.push(format!("{kerbs} kerbs"));
    (b, "steps: terrace edges and kerbs, some too tall to climb")
}

/// Trenches across the room, some to cross, some to go round.
pub(super) fn ditches(rng: &mut ChaCha8Rng) -> (Builder, &'static str) {
    let size = [rng.random_range(10.0..15.0), rng.random_range(6.0..10.0)];
    let (rough, turns) = (rng.random_range(0.003..0.008), rng.random_range(1..=3));
    let mut b = room(rng, size, rough, turns);
    gentle(&mut b, rng, 3.0);
    let zone = Zone::between_ends(&b);
    let n = rng.random_range(3..=5);
    let notes = earthworks::ditches(&mut b, rng, zone, n);
    b.notes.extend(notes);
    (b, "ditches: trenches to cross and trenches to go round")
}

/// Walls across the room with gaps of random width.
pub(super) fn walls(rng: &mut ChaCha8Rng) -> (Builder, &'static str) {
    let size = [rng.random_range(10.0..15.0), rng.random_range(6.0..10.0)];
    let (rough, turns) = (rng.random_range(0.003..0.008), rng.random_range(1..=3));
    let mut b = room(rng, size, rough, turns);
    gentle(&mut b, rng, 3.0);
    let zone = Zone::between_ends(&b);
    let n = rng.random_range(2..=4);
    let notes = features::wall_lines(&mut b, rng, zone, n);
    b.notes.extend(notes);
    (b, "walls with gaps, some too narrow to pass")
}

/// What a band of `mixed` holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Band {
    Rubble,
    Steps,
    Ditches,
    Walls,
    Ridge,
    Hills,
}

/// Bands of several features along one route on gentle hills.
pub(super) fn mixed(rng: &mut ChaCha8Rng) -> (Builder, &'static str) {
    let size = [rng.random_range(13.0..16.0), rng.random_range(7.0..11.0)];
    let rough = rng.random_range(0.003..0.008);
    let mut b = Builder::new(rng, size, rough);
    let y = |rng: &mut ChaCha8Rng| rng.random_range(1.3..size[1] - 1.3);
    let start = [rng.random_range(1.0..1.5), y(rng)];
    let goal = [size[0] - rng.random_range(1.0..1.5), y(rng)];
    b.ends(rng, start, goal);
    let zone = Zone::between_ends(&b);
    let k = rng
        .random_range(3..=4usize)
        .min((zone.len() / 2.2).floor() as usize)
        .max(1);
    let mut kinds = [
        Band::Rubble,
        Band::Steps,
        Band::Ditches,
        Band::Walls,
        Band::Ridge,
        Band::Hills,
    ];
    kinds.shuffle(rng);
    let bands = zone.split(k);
    // The route: through each band boundary at a y of its own (straight
    // across a ridge, whose gentle lane it keeps to).
    let mut ys = vec![y(rng)];
    for kind in kinds.iter().take(bands.len()) {
        let last = ys[ys.len() - 1];
        ys.push(if *kind == Band::Ridge { last } else { y(rng) });
    }
    let mut points = vec![start, [bands[0].x0, ys[0]]];
    for (z, &yb) in bands.iter().zip(&ys[1..]) {
        points.push([z.x1, yb]);
    }
    points.push(b.goal);
    b.set_route(Route::through(points));
    let slope = rng.random_range(3.0..5.0);
    gentle(&mut b, rng, slope);
    for (i, (z, kind)) in bands.iter().zip(kinds).enumerate() {
        band(&mut b, rng, *z, kind, [ys[i], ys[i + 1]]);
    }
    (
        b,
        "a mixture: bands of rubble, steps, ditches, walls, ramps and hills",
    )
}

/// Fills band `z` of `mixed` with `kind`; the route enters and leaves it
/// at `ys`.
fn band(b: &mut Builder, rng: &mut ChaCha8Rng, z: Zone, kind: Band, ys: [f64; 2]) {
    let at = format!("x {:.1}-{:.1} m", z.x0, z.x1);
    match kind {
        Band::Rubble => {
            features::bumps(b, rng, z, 8, [0.03, 0.15], [0.2, 0.6]);
            let spec = StoneSpec {
                per_m2: rng.random_range(1.2..2.4),
                half: [0.05, 0.35],
                low: [0.03, 0.22],
                tall: [0.28, 0.5],
                tall_share: 0.25,
                route_max: 0.14,
                route_keep: 0.5,
            };
            let n = features::stones(b, rng, z, &spec);
            b.notes.push(format!("{at}: rubble of {n} stones"));
        }
        Band::Steps => {
            let (edges, notes) = earthworks::terraces(b, rng, z, 2);
            let kerbs = earthworks::kerbs(b, rng, z, &edges, 2);
            b.notes
                .push(format!("{at}: {}, {kerbs} kerbs", notes.join(", ")));
        }
        Band::Ditches => {
            let notes = earthworks::ditches(b, rng, z, 2);
            b.notes.push(format!("{at}: {}", notes.join(", ")));
        }
        Band::Walls => {
            let notes = features::wall_lines(b, rng, z, 2);
            b.notes.push(format!("{at}: {}", notes.join(", ")));
        }
        Band::Ridge => {
            let note = earthworks::ridge(b, rng, z, [ys[0].min(ys[1]), ys[0].max(ys[1])]);
            b.notes.push(format!("{at}: {note}"));
        }
        Band::Hills => {
            let steepest = rng.random_range(10.0..18.0);
            earthworks::hill_band(b, rng, z, steepest);
            b.notes.push(format!("{at}: hills up to {steepest:.1} deg"));
        }
    }
}
