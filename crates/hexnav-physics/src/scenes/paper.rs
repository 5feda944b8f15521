//! The paper's scenes (stairs, uneven ground, a U turn, a narrow passage,
//! a left turn) rebuilt as continuous geometry with their dimensions drawn
//! from the seed. See the module documentation of [`super`] for the ranges.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::build::{Builder, Route, PAD_CLEAR_M};
use super::features::{self, Across, StoneSpec, Zone};
use super::noise::{hills_relief, Fbm};
use super::FIT_GAP_M;
use crate::ground::Block;

/// Gentle undulation over the whole enclosure, steepest at `max_deg`.
fn undulate(b: &mut Builder, rng: &mut ChaCha8Rng, max_deg: f64) {
    let cell = rng.random_range(2.0..4.0);
    let fbm = Fbm::new(rng, 2, cell, 0.5);
    let area = [0.0, 0.0, b.size[0], b.size[1]];
    b.relief(hills_relief(fbm, area, max_deg));
}

/// The riser heights of a flight down from `top` to the floor: 2-7 risers
/// within 0.08..0.28 m that add up to `top`.
fn down_risers(rng: &mut ChaCha8Rng, top: f64) -> Vec<f64> {
    let least = ((top / 0.27).ceil() as usize).max(2);
    let most = ((top / 0.09).floor() as usize).clamp(least, 7);
    let n = rng.random_range(least..=most);
    for _ in 0..32 {
        let w: Vec<f64> = (0..n).map(|_| rng.random_range(0.6..1.4)).collect();
        let sum: f64 = w.iter().sum();
        let r: Vec<f64> = w.iter().map(|x| top * x / sum).collect();
        if r.iter().all(|h| (0.08..=0.28).contains(h)) {
            return r;
        }
    }
    vec![top / n as f64; n]
}

/// A stair tread: the corridor's full width (into its walls), faces at
/// `s0` and `s1` along the flight (skewed by `skew` from the corridor's
/// axis, starting where it crosses the corridor's centre line at `x0`), top
/// at `level`.
fn tread(s: [f64; 2], level: f64, x0: f64, width: f64, skew: f64) -> Block {
    let (sin, cos) = skew.sin_cos();
    let bottom = -0.4;
    Block {
        center_m: [
            x0 + 0.5 * (s[0] + s[1]) / cos,
            width / 2.0,
            0.5 * (level + bottom),
        ],
        half_extents_m: [
            0.5 * (s[1] - s[0]),
            (width / 2.0 + 0.4) / cos + 0.05 * sin.abs(),
            0.5 * (level - bottom),
        ],
        yaw_rad: skew,
    }
}

/// A flight of stairs along a corridor `width` wide: risers `up`, then
/// (if any) `down`; `treads` the depths between risers, `landing` the top's
/// (when the flight goes down again); the first riser's face crosses the
/// corridor's centre line at `x0`, every face skewed by `skew`.
struct Flight {
    up: Vec<f64>,
    down: Vec<f64>,
    treads: Vec<f64>,
    landing: f64,
    x0: f64,
    width: f64,
    skew: f64,
}

impl Flight {
    /// The treads' boxes in a corridor `length` long. Up: a tread after
    /// each riser but the last, then the landing (to the end wall if the
    /// flight does not go down); down: a tread after each riser but the
    /// last, which reaches the floor.
    fn treads(&self, length: f64) -> Vec<Block> {
        let mut out = Vec::new();
        let (mut s, mut level) = (0.0, 0.0);
        let mut depths = self.treads.iter().copied();
        let (sin, cos) = self.skew.sin_cos();
        for (i, r) in self.up.iter().enumerate() {
            level += r;
            let depth = if i + 1 < self.up.len() {
                depths.next().unwrap_or(0.3)
            } else if self.down.is_empty() {
                (length + 0.4 - self.x0) * cos + (self.width / 2.0 + 0.4) * sin.abs() - s
            } else {
                self.landing
            };
            out.push(tread([s, s + depth], level, self.x0, self.width, self.skew));
            s += depth;
        }
        for r in self.down.iter().take(self.down.len().saturating_sub(1)) {
            level -= r;
            let depth = depths.next().unwrap_or(0.3);
            out.push(tread([s, s + depth], level, self.x0, self.width, self.skew));
            s += depth;
        }
        out
    }
}

/// Stairs up (and, six times in ten, down again) along a walled corridor.
pub(super) fn stairs(rng: &mut ChaCha8Rng) -> (Builder, &'static str) {
    let width = rng.random_range(2.4..3.6);
    let skew: f64 = rng.random_range(-0.26..0.26);
    let up: Vec<f64> = (0..rng.random_range(3..=6usize))
        .map(|_| rng.random_range(0.08..=0.28))
        .collect();
    let top: f64 = up.iter().sum();
    let down = if rng.random_bool(0.6) {
        down_risers(rng, top)
    } else {
        Vec::new()
    };
    let mut treads: Vec<f64> = (0..up.len() - 1 + down.len().saturating_sub(1))
        .map(|_| rng.random_range(0.3..0.9))
        .collect();
    let mut landing = rng.random_range(1.0..2.2);
    let x_start = rng.random_range(1.0..1.4);
    let lean = 0.5 * width * skew.tan().abs();
    let x_flight = x_start + PAD_CLEAR_M + 0.2 + lean + rng.random_range(0.0..0.6);
    let (goal_gap, end_gap) = (rng.random_range(1.0..1.6), rng.random_range(1.0..1.4));
    // The goal past the flight's last face (or on the landing), pulled in by
    // shallower treads if it would be more than 11.8 m from the start.
    let goal_x = |treads: &[f64], landing: f64| {
        let run: f64 = treads.iter().sum::<f64>() + if down.is_empty() { 0.0 } else { landing };
        x_flight + run / skew.cos() + lean + goal_gap
    };
    for _ in 0..40 {
        if goal_x(&treads, landing) - x_start <= 11.8 {
            break;
        }
        treads.iter_mut().for_each(|t| *t = (*t * 0.93).max(0.3));
        landing = (landing * 0.93).max(1.0);
    }
    // At least 4.2 m from the start (a short flight's goal goes further on).
    let x_goal = goal_x(&treads, landing).max(x_start + 4.2 + rng.random_range(0.0..0.5));
    let length = x_goal + end_gap;
    let rough = rng.random_range(0.002..0.004);
    let mut b = Builder::new(rng, [length, width], rough);
    let jitter = |rng: &mut ChaCha8Rng| width / 2.0 + rng.random_range(-0.25..0.25);
    let (ys, yg) = (jitter(rng), jitter(rng));
    b.ends(rng, [x_start, ys], [x_goal, yg]);
    b.set_route(Route::through(vec![[x_start, ys], b.goal]));
    let flight = Flight {
        up,
        down,
        treads,
        landing,
        x0: x_flight,
        width,
        skew,
    };
    b.blocks = flight.treads(length);
    let (up, down) = (&flight.up, &flight.down);
    let list = |v: &[f64]| {
        v.iter()
            .map(|h| format!("{h:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    b.notes.push(format!("risers up {} m", list(up)));
    if !down.is_empty() {
        b.notes.push(format!("risers down {} m", list(down)));
    }
    b.notes.push(format!(
        "corridor {width:.2} m wide, flight skewed {:.1} deg, landing {landing:.2} m",
        skew.to_degrees()
    ));
    (b, "stairs up (and down) a walled corridor")
}

/// Undulating ground with bumps, dips and stones, some too tall to climb.
pub(super) fn uneven(rng: &mut ChaCha8Rng) -> (Builder, &'static str) {
    let size = [rng.random_range(10.0..14.5), rng.random_range(5.5..9.0)];
    let rough = rng.random_range(0.003..0.008);
    let mut b = Builder::new(rng, size, rough);
    let y = |rng: &mut ChaCha8Rng| rng.random_range(1.5..size[1] - 1.5);
    let start = [rng.random_range(1.1..1.6), y(rng)];
    let goal = [size[0] - rng.random_range(1.1..1.6), y(rng)];
    b.ends(rng, start, goal);
    let turns = rng.random_range(1..=3);
    let route = Route::wander(rng, start, b.goal, size[1], turns);
    b.set_route(route);
    let slope = rng.random_range(3.0..8.0);
    undulate(&mut b, rng, slope);
    let zone = Zone::all(&b);
    let bumps = rng.random_range(10..=30);
    features::bumps(&mut b, rng, zone, bumps, [0.04, 0.22], [0.25, 0.8]);
    let spec = StoneSpec {
        per_m2: rng.random_range(0.3..0.6),
        half: [0.06, 0.35],
        low: [0.04, 0.26],
        tall: [0.3, 0.5],
        tall_share: 0.3,
        route_max: 0.16,
        route_keep: 1.0,
    };
    let stones = features::stones(&mut b, rng, zone, &spec);
    b.notes.push(format!(
        "{:.1} x {:.1} m, undulation up to {slope:.1} deg, {bumps} bumps and dips, {stones} stones",
        size[0], size[1]
    ));
    (b, "uneven ground: undulation, bumps, dips and stones")
}

/// A room split by a wall open at its far end: the goal is back round it.
pub(super) fn u_turn(rng: &mut ChaCha8Rng) -> (Builder, &'static str) {
    let size = [rng.random_range(8.5..14.0), rng.random_range(5.2..7.5)];
    let rough = rng.random_range(0.003..0.008);
    let mut b = Builder::new(rng, size, rough);
    let thick = rng.random_range(0.15..0.35);
    let y_wall = size[1] / 2.0 + rng.random_range(-0.4..0.4);
    let gap = rng.random_range(1.4..2.4);
    let low = 0.5 * (y_wall - thick / 2.0);
    let high = 0.5 * (y_wall + thick / 2.0 + size[1]);
    let jitter = |rng: &mut ChaCha8Rng| rng.random_range(-0.2..0.2);
    let start = [rng.random_range(1.0..1.5), low + jitter(rng)];
    let mut goal = [
        rng.random_range(1.0..size[0] - gap - 1.5),
        high + jitter(rng),
    ];
    let dy = goal[1] - start[1];
    if (goal[0] - start[0]).hypot(dy) < 4.2 {
        goal[0] = start[0] + (4.2f64.powi(2) - dy * dy).max(0.0).sqrt() + 0.1;
    }
    b.ends(rng, start, goal);
    let turn = size[0] - gap / 2.0;
    b.set_route(Route::through(vec![
        start,
        [turn, low],
        [turn, high],
        b.goal,
    ]));
    b.wall([-0.4, y_wall], [size[0] - gap, y_wall], thick);
    undulate(&mut b, rng, 3.0);
    b.notes.push(format!(
        "{:.1} x {:.1} m, dividing wall {thick:.2} m thick, open {gap:.2} m at the far end",
        size[0], size[1]
    ));
    (
        b,
        "a room split by a wall: the goal is back round its far end",
    )
}

/// A wall across the room with one passage (maybe too narrow) and maybe
/// a way round one end.
pub(super) fn narrow(rng: &mut ChaCha8Rng) -> (Builder, &'static str) {
    let size = [rng.random_range(9.5..13.5), rng.random_range(6.0..9.5)];
    let rough = rng.random_range(0.003..0.008);
    let mut b = Builder::new(rng, size, rough);
    let y = |rng: &mut ChaCha8Rng| rng.random_range(1.2..size[1] - 1.2);
    let start = [rng.random_range(1.0..1.6), y(rng)];
    let goal = [size[0] - rng.random_range(1.0..1.6), y(rng)];
    b.ends(rng, start, goal);
    let thick = rng.random_range(0.3..2.0);
    let lo = start[0] + PAD_CLEAR_M + 0.3 + thick / 2.0;
    let hi = b.goal[0] - PAD_CLEAR_M - 0.3 - thick / 2.0;
    let x_wall = rng.random_range(lo..hi.max(lo + 0.01));
    let width = rng.random_range(0.6..1.6);
    let around = width < FIT_GAP_M || rng.random_bool(0.35);
    // The way round: at the low or the high end of the wall.
    let round = rng.random_range(1.3..2.2);
    let round_low = rng.random_bool(0.5);
    let (y0, y1) = if !around {
        (0.0, size[1])
    } else if round_low {
        (round, size[1])
    } else {
        (0.0, size[1] - round)
    };
    let y_pass = rng.random_range(y0 + 0.6 + width / 2.0..y1 - 0.6 - width / 2.0);
    let mid = size[1] / 2.0;
    let mut cuts = vec![(y_pass - width / 2.0 - mid, y_pass + width / 2.0 - mid)];
    if around {
        cuts.push(if round_low {
            (-mid - 1.0, round - mid)
        } else {
            (mid - round, mid + 1.0)
        });
    }
    let line = Across {
        centre: [x_wall, mid],
        dir: [0.0, 1.0],
        normal: [1.0, 0.0],
        reach: mid + 0.4,
    };
    features::wall_with_gaps(&mut b, &line, thick, [-line.reach, line.reach], &cuts);
    let y_way = if width >= FIT_GAP_M {
        y_pass
    } else if round_low {
        round / 2.0
    } else {
        size[1] - round / 2.0
    };
    let before = [x_wall - thick / 2.0 - 0.9, y_way];
    let after = [x_wall + thick / 2.0 + 0.9, y_way];
    b.set_route(Route::through(vec![start, before, after, b.goal]));
    undulate(&mut b, rng, 3.0);
    b.notes.push(format!(
        "passage {width:.2} m wide and {thick:.2} m long{}",
        if around {
            format!(", a way round {round:.2} m wide")
        } else {
            String::new()
        }
    ));
    (
        b,
        "a wall with one passage, maybe too narrow, and maybe a way round",
    )
}

/// An L of corridors: east, then north round a solid block.
pub(super) fn left_turn(rng: &mut ChaCha8Rng) -> (Builder, &'static str) {
    let size = [rng.random_range(6.0..10.0), rng.random_range(6.0..10.0)];
    let (east, north) = (rng.random_range(1.5..2.6), rng.random_range(1.5..2.6));
    let rough = rng.random_range(0.003..0.008);
    let mut b = Builder::new(rng, size, rough);
    let jitter = |rng: &mut ChaCha8Rng| rng.random_range(-0.15..0.15);
    let start = [rng.random_range(1.0..1.5), east / 2.0 + jitter(rng)];
    let corner = [size[0] - north / 2.0, east / 2.0];
    let far = size[1] - rng.random_range(1.0..1.5);
    // Pull the goal down the north leg if it is too far from the start.
    let mut goal = [corner[0] + jitter(rng), far];
    while (goal[0] - start[0]).hypot(goal[1] - start[1]) > 11.8 && goal[1] > east + 1.3 {
        goal[1] -= 0.1;
    }
    b.ends(rng, start, goal);
    b.set_route(Route::through(vec![start, corner, b.goal]));
    let mid = 0.5 * (east + size[1] + 0.4);
    b.wall([-0.4, mid], [size[0] - north, mid], size[1] + 0.4 - east);
    undulate(&mut b, rng, 3.0);
    b.notes.push(format!(
        "east leg {:.1} m x {east:.2} m, north leg {:.1} m x {north:.2} m",
        size[0], size[1]
    ));
    (b, "an L of corridors: east, then a left turn north")
}
