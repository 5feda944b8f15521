//! Features placed on a layout: stones, bumps and walls with gaps, each
//! within a band of the room and clear of the start, the goal and (where
//! the robot could not climb it) the kept route.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::build::{outline, Builder, Route, PAD_CLEAR_M, ROUTE_HALF_M};

/// A band of the room across its whole width: `x0 <= x <= x1` (local).
#[derive(Debug, Clone, Copy)]
pub(super) struct Zone {
    pub x0: f64,
    pub x1: f64,
}

impl Zone {
    /// The whole room.
    pub fn all(b: &Builder) -> Self {
        Self {
            x0: 0.0,
            x1: b.size[0],
        }
    }

    /// The room between the start's pad and the goal's.
    pub fn between_ends(b: &Builder) -> Self {
        Self {
            x0: b.start[0] + PAD_CLEAR_M + 0.2,
            x1: b.goal[0] - PAD_CLEAR_M - 0.2,
        }
    }

    /// The band's length [m].
    pub fn len(&self) -> f64 {
        self.x1 - self.x0
    }

    /// `n` bands of equal length.
    pub fn split(&self, n: usize) -> Vec<Zone> {
        let step = self.len() / n.max(1) as f64;
        (0..n)
            .map(|k| Zone {
                x0: self.x0 + k as f64 * step,
                x1: self.x0 + (k + 1) as f64 * step,
            })
            .collect()
    }
}

/// A straight line across the room: through `centre` along unit `dir`
/// (near the y axis), `normal` pointing on along x, `reach` beyond the
/// side walls each way.
#[derive(Debug, Clone, Copy)]
pub(super) struct Across {
    pub centre: [f64; 2],
    pub dir: [f64; 2],
    pub normal: [f64; 2],
    pub reach: f64,
}

impl Across {
    /// The point `t` along the line.
    pub fn at(&self, t: f64) -> [f64; 2] {
        [
            self.centre[0] + t * self.dir[0],
            self.centre[1] + t * self.dir[1],
        ]
    }

    /// Signed distance of `p` from the line, positive along `normal`.
    pub fn side(&self, p: [f64; 2]) -> f64 {
        (p[0] - self.centre[0]) * self.normal[0] + (p[1] - self.centre[1]) * self.normal[1]
    }

    /// The line's yaw as a box's (its normal's direction).
    pub fn yaw(&self) -> f64 {
        self.normal[1].atan2(self.normal[0])
    }

    /// Where the route crosses the line: position along it, sine of the
    /// angle between them.
    pub fn crossings(&self, route: &Route) -> Vec<(f64, f64)> {
        route.crossings(self.centre, self.dir)
    }
}

/// Up to `count` lines across `zone`, one per equal sub-band, each turned
/// up to `max_yaw` from the y axis but never leaving its sub-band by more
/// than `half_thick` (the feature's half width along x, 0.15 m to spare).
pub(super) fn lines_across(
    rng: &mut ChaCha8Rng,
    zone: Zone,
    width: f64,
    count: usize,
    max_yaw: f64,
    half_thick: f64,
) -> Vec<Across> {
    let fit = (zone.len() / (2.0 * (half_thick + 0.15) + 0.3))
        .floor()
        .max(0.0) as usize;
    let count = count.min(fit);
    let half_w = width / 2.0 + 0.4;
    let mut out = Vec::new();
    for sub in zone.split(count) {
        let room = sub.len() / 2.0 - half_thick - 0.15;
        if room <= 0.0 {
            continue;
        }
        let limit = max_yaw.min((room / half_w).atan());
        let yaw = rng.random_range(-limit..=limit);
        let lean = half_w * yaw.tan().abs();
        let slack = (room - lean).max(0.0);
        let x = 0.5 * (sub.x0 + sub.x1) + rng.random_range(-slack..=slack);
        let (s, c) = yaw.sin_cos();
        out.push(Across {
            centre: [x, width / 2.0],
            dir: [-s, c],
            normal: [c, s],
            reach: half_w / c,
        });
    }
    out
}

/// Whether a rectangle's outline keeps `clear` from the route's centre
/// line.
pub(super) fn outline_clear(
    route: &Route,
    centre: [f64; 2],
    yaw: f64,
    half: [f64; 2],
    clear: f64,
) -> bool {
    outline(centre, yaw, half)
        .into_iter()
        .all(|p| route.distance(p) >= clear)
}

/// How stones are drawn.
#[derive(Debug, Clone, Copy)]
pub(super) struct StoneSpec {
    /// Stones per square metre of the band.
    pub per_m2: f64,
    /// Half sizes along the stone's own x and y [m].
    pub half: [f64; 2],
    /// Heights of ordinary stones [m].
    pub low: [f64; 2],
    /// Heights of tall stones [m] (kept off the route).
    pub tall: [f64; 2],
    /// The share of stones that are tall.
    pub tall_share: f64,
    /// The tallest stone on the route [m].
    pub route_max: f64,
    /// The share of stones drawn on the route that are kept.
    pub route_keep: f64,
}

/// Stones over `zone` as `spec` says; how many were placed.
pub(super) fn stones(b: &mut Builder, rng: &mut ChaCha8Rng, zone: Zone, spec: &StoneSpec) -> usize {
    let width = b.size[1];
    let n = (zone.len() * width * spec.per_m2).round() as usize;
    let mut placed = 0;
    for _ in 0..n {
        let half = [
            rng.random_range(spec.half[0]..spec.half[1]),
            rng.random_range(spec.half[0]..spec.half[1]),
        ];
        let centre = [
            rng.random_range(zone.x0..zone.x1),
            rng.random_range(0.0..width),
        ];
        let yaw = rng.random_range(0.0..std::f64::consts::PI);
        let tall = rng.random_bool(spec.tall_share);
        let mut height = if tall {
            rng.random_range(spec.tall[0]..spec.tall[1])
        } else {
            rng.random_range(spec.low[0]..spec.low[1])
        };
        let keep = rng.random_bool(spec.route_keep);
        let r = half[0].hypot(half[1]);
        if !b.clear_of_pads(centre, r) {
            continue;
        }
        if !b.route.clear(centre, r) {
            if !keep {
                continue;
            }
            height = height.min(spec.route_max);
        }
        b.stones.push(super::build::Stone {
            centre,
            half,
            yaw,
            height,
        });
        placed += 1;
    }
    placed
}

/// Up to `count` smooth bumps (seven in ten) and dips over `zone`, heights
/// and radii (twice their Gaussian's sigma) within the ranges given; on the
/// route at most 0.08 m and no steeper than 15 deg.
pub(super) fn bumps(
    b: &mut Builder,
    rng: &mut ChaCha8Rng,
    zone: Zone,
    count: usize,
    height: [f64; 2],
    radius: [f64; 2],
) -> usize {
    let mut list: Vec<([f64; 2], f64, f64)> = Vec::new();
    for _ in 0..count {
        let sigma = 0.5 * rng.random_range(radius[0]..radius[1]);
        let centre = [
            rng.random_range(zone.x0..zone.x1),
            rng.random_range(0.0..b.size[1]),
        ];
        let sign = if rng.random_bool(0.7) { 1.0 } else { -1.0 };
        let mut h = rng.random_range(height[0]..height[1]);
        if !b.clear_of_pads(centre, 3.0 * sigma) {
            continue;
        }
        if b.route.distance(centre) < ROUTE_HALF_M + 3.0 * sigma {
            h = h.min(0.08).min(0.44 * sigma);
        }
        list.push((centre, sigma, sign * h));
    }
    let placed = list.len();
    b.relief(Box::new(move |x, y| {
        list.iter()
            .map(|&(c, s, h)| {
                let (dx, dy) = (x - c[0], y - c[1]);
                let d2 = dx * dx + dy * dy;
                if d2 > 9.0 * s * s {
                    0.0
                } else {
                    h * (-0.5 * d2 / (s * s)).exp()
                }
            })
            .sum()
    }));
    placed
}

/// Walls along `line` between `span` (positions along it), cut by `gaps`
/// (intervals along it); pieces shorter than 5 cm are left out.
pub(super) fn wall_with_gaps(
    b: &mut Builder,
    line: &Across,
    thick: f64,
    span: [f64; 2],
    gaps: &[(f64, f64)],
) {
    for (t0, t1) in pieces(span, gaps) {
        b.wall(line.at(t0), line.at(t1), thick);
    }
}

/// `span` less `gaps`, as sorted intervals at least 5 cm long.
fn pieces(span: [f64; 2], gaps: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut gaps: Vec<(f64, f64)> = gaps.to_vec();
    gaps.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = Vec::new();
    let mut at = span[0];
    for (g0, g1) in gaps {
        if g0 > at {
            out.push((at, g0.min(span[1])));
        }
        at = at.max(g1);
    }
    if at < span[1] {
        out.push((at, span[1]));
    }
    out.retain(|(a, b)| b - a >= 0.05);
    out
}

/// Up to `count` walls across `zone`, 0.12-0.4 m thick, each with a
/// passable gap where the route crosses it and 0-2 more of 0.4-1.6 m
/// elsewhere; the gaps' widths as notes.
pub(super) fn wall_lines(
    b: &mut Builder,
    rng: &mut ChaCha8Rng,
    zone: Zone,
    count: usize,
) -> Vec<String> {
    let lines = lines_across(rng, zone, b.size[1], count, 20f64.to_radians(), 0.2);
    let mut notes = Vec::new();
    for line in lines {
        let thick = rng.random_range(0.12..0.4);
        let mut gaps = Vec::new();
        for (t, sin) in line.crossings(&b.route) {
            let need = (0.65 + thick / 2.0) / sin.max(0.3);
            let half = rng.random_range(0.6..1.1f64).max(need);
            let off = rng.random_range(-0.15..0.15);
            gaps.push((t + off - half, t + off + half));
        }
        for _ in 0..rng.random_range(0..=2) {
            let w = rng.random_range(0.4..1.6);
            let t = rng.random_range(-b.size[1] / 2.0..b.size[1] / 2.0);
            gaps.push((t - w / 2.0, t + w / 2.0));
        }
        let walls = pieces([-line.reach, line.reach], &gaps);
        let clear = walls.iter().all(|&(t0, t1)| {
            let centre = line.at(0.5 * (t0 + t1));
            let half = [0.5 * (t1 - t0), thick / 2.0];
            let yaw = line.dir[1].atan2(line.dir[0]);
            outline_clear(&b.route, centre, yaw, half, 0.65)
        });
        if !clear {
            continue;
        }
        wall_with_gaps(b, &line, thick, [-line.reach, line.reach], &gaps);
        let widths: Vec<String> = gaps.iter().map(|g| format!("{:.2}", g.1 - g.0)).collect();
        notes.push(format!(
            "wall {thick:.2} m thick at {:.1} deg, gaps {} m",
            line.yaw().to_degrees(),
            widths.join(", ")
        ));
    }
    notes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_leave_out_the_gaps() {
        let p = pieces([-5.0, 5.0], &[(1.0, 2.0), (-6.0, -4.0), (1.5, 3.0)]);
        assert_eq!(p, vec![(-4.0, 1.0), (3.0, 5.0)]);
        assert!(pieces([0.0, 1.0], &[(-1.0, 0.97)]).is_empty());
    }
}
