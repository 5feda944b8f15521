//! Features cut into the ground itself: terrace edges (with kerbs on the
//! terraces), ditches, ridges of planar ramps, and a band of steeper hills.
//! Each keeps the route open as [`super`] describes.

use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::build::{outline, Builder, Stone, ROUTE_HALF_M};
use super::features::{lines_across, outline_clear, Across, Zone};
use super::noise::{max_gradient, Fbm};

/// The tallest terrace edge left without a half-height block [m].
const CLIMBABLE_EDGE_M: f64 = 0.27;

/// Up to `count` terrace edges across `zone`, each 0.06-0.45 m up (six in
/// ten) or down; an edge over [`CLIMBABLE_EDGE_M`] gets a block of about
/// half its height where the route meets it. Returns the edges (for
/// kerbs to keep off) and notes.
pub(super) fn terraces(
    b: &mut Builder,
    rng: &mut ChaCha8Rng,
    zone: Zone,
    count: usize,
) -> (Vec<Across>, Vec<String>) {
    let lines = lines_across(rng, zone, b.size[1], count, 15f64.to_radians(), 0.85);
    let base = b.relief_at(0.5 * (zone.x0 + zone.x1), b.size[1] / 2.0);
    let mut level = base;
    let mut edges = Vec::new();
    let mut notes = Vec::new();
    for line in lines {
        let mut d = rng.random_range(0.06..0.45) * if rng.random_bool(0.6) { 1.0 } else { -1.0 };
        if !(-0.8..=1.3).contains(&(level - base + d)) {
            d = -d;
        }
        level += d;
        edges.push((line, d));
        if d.abs() <= CLIMBABLE_EDGE_M {
            notes.push(format!("edge {d:+.3} m"));
            continue;
        }
        let share = rng.random_range(0.42..0.58);
        for (t, sin) in line.crossings(&b.route) {
            let depth = rng.random_range(0.45..0.8);
            let len = rng
                .random_range(1.3..2.2f64)
                .max(1.4 / sin.max(0.4))
                .min(3.5);
            // On the low side, reaching 0.1 m under the high side so no
            // sample between them is low.
            let toward = if d > 0.0 { -1.0 } else { 1.0 };
            let q = line.at(t);
            let off = toward * (depth / 2.0 - 0.1);
            b.stones.push(Stone {
                centre: [q[0] + off * line.normal[0], q[1] + off * line.normal[1]],
                half: [depth / 2.0, len / 2.0],
                yaw: line.yaw(),
                height: d.abs() * share,
            });
        }
        notes.push(format!(
            "edge {d:+.3} m with a block of {:.3} m",
            d.abs() * share
        ));
    }
    let lines: Vec<Across> = edges.iter().map(|e| e.0).collect();
    b.relief(Box::new(move |x, y| {
        edges
            .iter()
            .filter(|(l, _)| l.side([x, y]) > 0.0)
            .map(|(_, d)| d)
            .sum()
    }));
    (lines, notes)
}

/// Up to `count` kerbs over `zone`, each on one terrace (0.1 m off every
/// edge in `edges`), clear of the pads and of blocks already placed: 0.2-0.45
/// m wide, 0.8-3 m long; seven in ten 0.06-0.28 m tall, the rest 0.32-0.5 m
/// and off the route.
pub(super) fn kerbs(
    b: &mut Builder,
    rng: &mut ChaCha8Rng,
    zone: Zone,
    edges: &[Across],
    count: usize,
) -> usize {
    let mut placed = 0;
    for _ in 0..count * 8 {
        if placed == count {
            break;
        }
        let half: [f64; 2] = [rng.random_range(0.4..1.5), rng.random_range(0.1..0.225)];
        let centre = [
            rng.random_range(zone.x0..zone.x1),
            rng.random_range(0.0..b.size[1]),
        ];
        let yaw = rng.random_range(0.0..std::f64::consts::PI);
        let tall = rng.random_bool(0.3);
        let height = if tall {
            rng.random_range(0.32..0.5)
        } else {
            rng.random_range(0.06..0.28)
        };
        let r = half[0].hypot(half[1]);
        let ring = outline(centre, yaw, half);
        let one_terrace = edges.iter().all(|e| {
            let s = e.side(centre).signum();
            ring.iter().all(|&p| e.side(p) * s >= 0.1)
        });
        let apart = b.stones.iter().all(|s| {
            let d = (s.centre[0] - centre[0]).hypot(s.centre[1] - centre[1]);
            d >= r + s.half[0].hypot(s.half[1]) + 0.1
        });
        let off_route = !tall || outline_clear(&b.route, centre, yaw, half, ROUTE_HALF_M);
        if !(one_terrace && apart && off_route && b.clear_of_pads(centre, r)) {
            continue;
        }
        b.stones.push(Stone {
            centre,
            half,
            yaw,
            height,
        });
        placed += 1;
    }
    placed
}

/// A trench: along `line` from `span[0]` to `span[1]`, `half_width` either
/// side of it, `depth` deep.
#[derive(Debug, Clone, Copy)]
struct Ditch {
    line: Across,
    span: [f64; 2],
    half_width: f64,
    depth: f64,
}

/// The span along `line` of a trench too deep to cross: from one side wall
/// to just short of the route (outline 0.8 m off its centre line), at least
/// 1.5 m long, on a side drawn from `rng`; `None` if neither side has room.
fn short_of_route(
    rng: &mut ChaCha8Rng,
    b: &Builder,
    line: &Across,
    half_width: f64,
) -> Option<[f64; 2]> {
    let ts: Vec<f64> = line.crossings(&b.route).iter().map(|c| c.0).collect();
    let lo = ts.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ts.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut sides = [true, false];
    sides.shuffle(rng);
    for low_side in sides {
        let mut span = if low_side {
            [-line.reach, lo - ROUTE_HALF_M - half_width]
        } else {
            [hi + ROUTE_HALF_M + half_width, line.reach]
        };
        for _ in 0..30 {
            let inside = span[1].min(b.size[1] / 2.0) - span[0].max(-b.size[1] / 2.0);
            if inside < 1.5 {
                break;
            }
            let mid = line.at(0.5 * (span[0] + span[1]));
            let half = [half_width, 0.5 * (span[1] - span[0])];
            if outline_clear(&b.route, mid, line.yaw(), half, ROUTE_HALF_M) {
                return Some(span);
            }
            if low_side {
                span[1] -= 0.1;
            } else {
                span[0] += 0.1;
            }
        }
    }
    None
}

/// Up to `count` trenches across `zone`: half crossable (0.3-1.4 m wide,
/// 0.06-0.22 m deep, wall to wall), half not (0.5-1.6 m wide, 0.35-0.8 m
/// deep, from a wall to short of the route). Notes for each.
pub(super) fn ditches(
    b: &mut Builder,
    rng: &mut ChaCha8Rng,
    zone: Zone,
    count: usize,
) -> Vec<String> {
    let lines = lines_across(rng, zone, b.size[1], count, 15f64.to_radians(), 0.8);
    let mut list = Vec::new();
    let mut notes = Vec::new();
    for line in lines {
        let deep = rng.random_bool(0.5);
        let (w, d) = if deep {
            (rng.random_range(0.5..1.6), rng.random_range(0.35..0.8))
        } else {
            (rng.random_range(0.3..1.4), rng.random_range(0.06..0.22))
        };
        let span = if deep {
            short_of_route(rng, b, &line, w / 2.0)
        } else {
            Some([-line.reach, line.reach])
        };
        // A deep trench with no room beside the route becomes a shallow one.
        let (span, w, d) = match span {
            Some(s) => (s, w, d),
            None => (
                [-line.reach, line.reach],
                w.min(1.0),
                rng.random_range(0.06..0.22),
            ),
        };
        notes.push(format!(
            "{} {w:.2} m wide, {d:.3} m deep",
            if span[1] - span[0] < 2.0 * line.reach - 1e-9 {
                "trench to go round"
            } else {
                "trench"
            }
        ));
        list.push(Ditch {
            line,
            span,
            half_width: w / 2.0,
            depth: d,
        });
    }
    b.relief(Box::new(move |x, y| {
        list.iter()
            .filter(|c| {
                let p = [x - c.line.centre[0], y - c.line.centre[1]];
                let along = p[0] * c.line.dir[0] + p[1] * c.line.dir[1];
                c.line.side([x, y]).abs() <= c.half_width
                    && along >= c.span[0]
                    && along <= c.span[1]
            })
            .map(|c| -c.depth)
            .sum()
    }));
    notes
}

/// A lane of a ridge: `y0 <= y < y1`, ramps up at `up` and down at `down`
/// [rad].
#[derive(Debug, Clone, Copy)]
struct Lane {
    y0: f64,
    y1: f64,
    up: f64,
    down: f64,
}

/// The lanes of a ridge across a room `width` wide whose route crosses
/// within `route` (y range): a gentle lane (`gentle`-20 deg, `gentle` at
/// least 8) over the route and 0.8-1.2 m either side, the rest cut into
/// lanes at least 1.5 m wide of 18-35 deg, one of them (most times) 30-35
/// deg.
fn lanes(rng: &mut ChaCha8Rng, width: f64, route: [f64; 2], gentle: f64) -> Vec<Lane> {
    let deg = |rng: &mut ChaCha8Rng, lo: f64, hi: f64| rng.random_range(lo..hi).to_radians();
    let mut g0 = (route[0] - rng.random_range(0.8..1.2)).max(0.0);
    let mut g1 = (route[1] + rng.random_range(0.8..1.2)).min(width);
    if g0 < 1.5 {
        g0 = 0.0;
    }
    if width - g1 < 1.5 {
        g1 = width;
    }
    let mut out = vec![Lane {
        y0: g0,
        y1: g1,
        up: deg(rng, gentle, 20.0),
        down: deg(rng, gentle, 20.0),
    }];
    for (a, b) in [(0.0, g0), (g1, width)] {
        if b - a < 1.5 {
            continue;
        }
        let k = ((b - a) / 1.5).floor().min(2.0) as usize;
        let k = rng.random_range(1..=k);
        let step = (b - a) / k as f64;
        for i in 0..k {
            out.push(Lane {
                y0: a + i as f64 * step,
                y1: a + (i + 1) as f64 * step,
                up: deg(rng, 18.0, 35.0),
                down: deg(rng, 18.0, 35.0),
            });
        }
    }
    if out.len() > 1 && rng.random_bool(0.85) {
        let i = rng.random_range(1..out.len());
        out[i].up = deg(rng, 30.0, 35.0);
    }
    out.sort_by(|a, b| a.y0.total_cmp(&b.y0));
    out
}

/// A ridge across `zone`: lanes of planar ramps (see [`lanes`]) up to a
/// plateau 0.6-2 m long and down again, 0.35-1.0 m high (in a short band
/// the gentle lane is steeper so that 0.35 m fits; lower if even 19 deg
/// does not). A note of the lanes.
pub(super) fn ridge(b: &mut Builder, rng: &mut ChaCha8Rng, zone: Zone, route: [f64; 2]) -> String {
    let plateau = rng.random_range(0.6..2.0f64).min(zone.len() / 4.0);
    let run = (zone.len() - plateau - 0.2).max(0.1);
    let gentle = (2.0 * 0.35 / run).atan().to_degrees().clamp(8.0, 19.0);
    let lanes = lanes(rng, b.size[1], route, gentle);
    let cot = |a: f64| 1.0 / a.tan();
    let longest = lanes
        .iter()
        .map(|l| cot(l.up) + cot(l.down))
        .fold(0.0, f64::max);
    let height = rng
        .random_range(0.35..1.0f64)
        .min((zone.len() - plateau - 0.2) / longest)
        .max(0.05);
    let mid = 0.5 * (zone.x0 + zone.x1);
    let (top0, top1) = (mid - plateau / 2.0, mid + plateau / 2.0);
    let list: Vec<String> = lanes
        .iter()
        .map(|l| format!("{:.1}/{:.1}", l.up.to_degrees(), l.down.to_degrees()))
        .collect();
    b.relief(Box::new(move |x, y| {
        let Some(l) = lanes
            .iter()
            .find(|l| y >= l.y0 && y < l.y1)
            .or(lanes.last())
        else {
            return 0.0;
        };
        if x < top0 {
            (height - (top0 - x) * l.up.tan()).max(0.0)
        } else if x <= top1 {
            height
        } else {
            (height - (x - top1) * l.down.tan()).max(0.0)
        }
    }));
    format!(
        "ridge {height:.2} m high, lanes up/down {} deg",
        list.join(", ")
    )
}

/// Hills over `zone` only (fading in and out over 1.5 m at its ends),
/// their steepest slope `max_deg`.
pub(super) fn hill_band(b: &mut Builder, rng: &mut ChaCha8Rng, zone: Zone, max_deg: f64) {
    let cell = rng.random_range(2.5..4.5);
    let fbm = Fbm::new(rng, 3, cell, 0.5);
    let (x0, x1) = (zone.x0, zone.x1);
    let f = move |x: f64, y: f64| {
        let t = ((x - x0).min(x1 - x) / 1.5).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t) * fbm.at(x, y)
    };
    let g = max_gradient(&f, [x0, 0.0, x1, b.size[1]]).max(1e-9);
    let k = max_deg.to_radians().tan() / g;
    b.relief(Box::new(move |x, y| k * f(x, y)));
}
