//! The simulated hexapod: executes the Navigator's gait commands one tripod
//! cycle at a time. A cycle moves the body one step length (the last of a
//! command only what is left) in the commanded direction relative to the
//! body, with a little seeded execution noise, if its true capability
//! allows: every cell boundary it crosses must be a move the core's hexapod
//! environment allows for that gait (destination has ground, height
//! difference within the gait's climb limit). Otherwise it stalls where it
//! is, and may slip a little within its cell. The body keeps a level,
//! omnidirectional stance (a hexapod walks any direction without turning);
//! its height follows the ground under it.

use std::f64::consts::PI;

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::terrain::Terrain;
use super::world::true_dynamics;
use hexnav_core::env::Dynamics;
use hexnav_core::grid::Cell;
use hexnav_msgs::hexnav_msgs::{GaitCommand, GaitPlan};

/// How the simulated hexapod moves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HexapodParams {
    /// Seconds per tripod cycle [s].
    pub cycle_s: f64,
    /// Base frame height above the ground under it [m].
    pub base_height_m: f64,
    /// Step length error, standard deviation relative to the step [1].
    pub step_noise: f64,
    /// Walking direction error per cycle, standard deviation [rad].
    pub heading_noise_rad: f64,
    /// Body yaw change per cycle, standard deviation [rad].
    pub yaw_noise_rad: f64,
    /// Chance that a stalled cycle slips [0..1].
    pub slip_probability: f64,
    /// Largest slip [m] (kept inside the cell).
    pub slip_m: f64,
    /// Radius of the body's footprint [m]: no cell under it may be a wall
    /// (more than the high step above the ground the body stands on) or a
    /// void.
    pub footprint_radius_m: f64,
}

impl Default for HexapodParams {
    fn default() -> Self {
        Self {
            cycle_s: 0.5,
            base_height_m: 0.15,
            step_noise: 0.03,
            heading_noise_rad: 0.03,
            yaw_noise_rad: 0.005,
            slip_probability: 0.3,
            slip_m: 0.03,
            footprint_radius_m: 0.2,
        }
    }
}

impl HexapodParams {
    /// A reason if a value is unusable.
    pub fn validate(&self) -> Result<(), String> {
        let nonneg = [
            ("step_noise", self.step_noise),
            ("heading_noise_rad", self.heading_noise_rad),
            ("yaw_noise_rad", self.yaw_noise_rad),
            ("slip_m", self.slip_m),
            ("base_height_m", self.base_height_m),
            ("footprint_radius_m", self.footprint_radius_m),
        ];
        if !(self.cycle_s.is_finite() && self.cycle_s > 0.0) {
            return Err(format!("cycle_s must be > 0, not {}", self.cycle_s));
        }
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be >= 0, not {v}"));
            }
        }
        if !(0.0..=1.0).contains(&self.slip_probability) {
            return Err(format!(
                "slip_probability must be in [0, 1], not {}",
                self.slip_probability
            ));
        }
        Ok(())
    }
}

/// A horizontal pose in the world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pose2 {
    /// x [m].
    pub x: f64,
    /// y [m].
    pub y: f64,
    /// Heading [rad].
    pub yaw: f64,
}

impl Pose2 {
    /// At the world's origin, heading +x.
    pub const ORIGIN: Pose2 = Pose2 {
        x: 0.0,
        y: 0.0,
        yaw: 0.0,
    };
}

/// One executed (or stalled) tripod cycle, for the summary and the tests.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CycleRecord {
    /// When it started [s].
    pub start_s: f64,
    /// Gait index.
    pub gait: u8,
    /// Where the body was.
    pub from: (f64, f64),
    /// Where it ended.
    pub to: (f64, f64),
    /// Where the command would have taken it.
    pub target: (f64, f64),
    /// False if the capability did not allow it (the body stayed).
    pub moved: bool,
    /// True if a stall slipped.
    pub slipped: bool,
}

/// A cycle in progress.
#[derive(Debug, Clone, Copy)]
struct Cycle {
    start_s: f64,
    from: Pose2,
    to: Pose2,
    record: CycleRecord,
}

/// Running totals.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct HexapodStats {
    /// Cycles walked.
    pub cycles: usize,
    /// Cycles the capability refused.
    pub stalls: usize,
    /// Stalls that slipped.
    pub slips: usize,
    /// Horizontal distance walked [m].
    pub distance_m: f64,
}

/// The robot.
#[derive(Debug, Clone)]
pub struct Hexapod {
    params: HexapodParams,
    dynamics: Dynamics,
    /// The highest gait's climb limit: higher cells are walls to the body.
    high_climb_m: f32,
    pose: Pose2,
    commands: Vec<GaitCommand>,
    /// Index of the command being walked and the distance left on it.
    command: usize,
    left_m: f64,
    cycle: Option<Cycle>,
    stats: HexapodStats,
}

impl Hexapod {
    /// A hexapod standing at `start`.
    pub fn new(params: HexapodParams, start: Pose2) -> Self {
        let dynamics = true_dynamics();
        let high_climb_m = dynamics.actions.max_climb();
        Self {
            params,
            dynamics,
            high_climb_m,
            pose: start,
            commands: Vec::new(),
            command: 0,
            left_m: 0.0,
            cycle: None,
            stats: HexapodStats::default(),
        }
    }

    /// Its parameters.
    pub fn params(&self) -> &HexapodParams {
        &self.params
    }

    /// Running totals.
    pub fn stats(&self) -> HexapodStats {
        self.stats
    }

    /// True while a cycle is under way or commands are left.
    pub fn is_walking(&self) -> bool {
        self.cycle.is_some() || self.command < self.commands.len()
    }

    /// Takes a new plan: the cycle under way finishes, then the plan's
    /// first command starts. An empty plan stops after the cycle.
    pub fn set_plan(&mut self, plan: &GaitPlan) {
        self.commands = plan.commands.clone();
        self.command = 0;
        self.left_m = self.commands.first().map_or(0.0, |c| c.distance_m as f64);
    }

    /// The body's pose at `t_s` (between cycle ends, interpolated along the
    /// cycle under way).
    pub fn pose_at(&self, t_s: f64) -> Pose2 {
        match &self.cycle {
            Some(c) => {
                let u = ((t_s - c.start_s) / self.params.cycle_s).clamp(0.0, 1.0);
                Pose2 {
                    x: c.from.x + u * (c.to.x - c.from.x),
                    y: c.from.y + u * (c.to.y - c.from.y),
                    yaw: c.from.yaw + u * (c.to.yaw - c.from.yaw),
                }
            }
            None => self.pose,
        }
    }

    /// The base frame's height at `t_s`: the ground under the body plus
    /// the base height (the last ground it stood on over a void).
    pub fn base_z(&self, terrain: &Terrain, t_s: f64) -> f64 {
        let p = self.pose_at(t_s);
        let ground = terrain
            .ground_at(p.x, p.y)
            .or_else(|| terrain.ground_at(self.pose.x, self.pose.y))
            .unwrap_or(0.0);
        ground as f64 + self.params.base_height_m
    }

    /// Runs the robot up to `t_s`: finishes cycles that end by then and
    /// starts the next ones. Returns the cycles finished.
    pub fn advance(&mut self, t_s: f64, terrain: &Terrain, rng: &mut impl Rng) -> Vec<CycleRecord> {
        let mut done = Vec::new();
        loop {
            if let Some(c) = self.cycle {
                if t_s < c.start_s + self.params.cycle_s {
                    break;
                }
                self.pose = c.to;
                self.cycle = None;
                done.push(c.record);
                let start = c.start_s + self.params.cycle_s;
                if !self.start_cycle(start, terrain, rng) {
                    break;
                }
            } else if !self.start_cycle(t_s, terrain, rng) {
                break;
            }
        }
        done
    }

    /// Starts the next cycle at `start_s`, if a command is left.
    fn start_cycle(&mut self, start_s: f64, terrain: &Terrain, rng: &mut impl Rng) -> bool {
        while self.command < self.commands.len() && self.left_m <= 1e-6 {
            self.command += 1;
            self.left_m = self
                .commands
                .get(self.command)
                .map_or(0.0, |c| c.distance_m as f64);
        }
        let Some(cmd) = self.commands.get(self.command) else {
            return false;
        };
        let p = &self.params;
        let step = (cmd.step_length_m as f64).min(self.left_m);
        if !(step.is_finite() && step > 0.0 && (cmd.direction_in_body_rad as f64).is_finite()) {
            // An unusable command: skip it.
            self.left_m = 0.0;
            return self.command + 1 < self.commands.len();
        }
        self.left_m -= step;
        let heading =
            self.pose.yaw + cmd.direction_in_body_rad as f64 + gauss(rng) * p.heading_noise_rad;
        let length = step * (1.0 + gauss(rng) * p.step_noise);
        let from = self.pose;
        let target = Pose2 {
            x: from.x + length * heading.cos(),
            y: from.y + length * heading.sin(),
            yaw: from.yaw + gauss(rng) * p.yaw_noise_rad,
        };
        let moved = self.allowed(terrain, (from.x, from.y), (target.x, target.y), cmd.gait);
        let mut record = CycleRecord {
            start_s,
            gait: cmd.gait,
            from: (from.x, from.y),
            to: (target.x, target.y),
            target: (target.x, target.y),
            moved,
            slipped: false,
        };
        let to = if moved {
            self.stats.distance_m += (target.x - from.x).hypot(target.y - from.y);
            target
        } else {
            self.stats.stalls += 1;
            let mut to = Pose2 {
                yaw: target.yaw,
                ..from
            };
            if rng.random_bool(p.slip_probability) {
                let a = rng.random_range(-PI..PI);
                let d = rng.random_range(0.0..=p.slip_m);
                let (x, y) = (from.x + d * a.cos(), from.y + d * a.sin());
                if terrain.cell_of(x, y) == terrain.cell_of(from.x, from.y) {
                    to.x = x;
                    to.y = y;
                    record.slipped = true;
                    self.stats.slips += 1;
                }
            }
            record.to = (to.x, to.y);
            to
        };
        self.stats.cycles += 1;
        self.cycle = Some(Cycle {
            start_s,
            from,
            to,
            record,
        });
        true
    }

    /// True if walking from `a` to `b` with `gait` is within the true
    /// capability: every cell boundary crossed is an allowed move of the
    /// core's hexapod environment, and the footprint fits at `b`.
    pub fn allowed(&self, terrain: &Terrain, a: (f64, f64), b: (f64, f64), gait: u8) -> bool {
        self.steps_allowed(terrain, a, b, gait) && self.footprint_fits(terrain, b)
    }

    /// True if no cell within the footprint radius of `p` is a void or
    /// more than the high step's climb above the ground at `p`.
    pub fn footprint_fits(&self, terrain: &Terrain, p: (f64, f64)) -> bool {
        let Some(ground) = terrain.ground_at(p.0, p.1) else {
            return false;
        };
        let r = self.params.footprint_radius_m;
        if r <= 0.0 {
            return true;
        }
        let high = self.high_climb_m;
        let res = terrain.resolution();
        let n = (r / res).ceil() as i64 + 1;
        let Some(centre) = terrain.cell_of(p.0, p.1) else {
            return false;
        };
        for dr in -n..=n {
            for dc in -n..=n {
                let (row, col) = (centre.row as i64 + dr, centre.col as i64 + dc);
                // The cell's nearest point to p.
                let (ox, oy) = terrain.origin();
                let (x0, y0) = (ox + col as f64 * res, oy + row as f64 * res);
                let nx = p.0.clamp(x0, x0 + res);
                let ny = p.1.clamp(y0, y0 + res);
                if (nx - p.0).hypot(ny - p.1) > r {
                    continue;
                }
                if row < 0 || col < 0 {
                    return false;
                }
                match terrain.ground(Cell::new(row as usize, col as usize)) {
                    Some(h) if h <= ground + high + hexnav_core::env::CLIMB_TOLERANCE_M => {}
                    _ => return false,
                }
            }
        }
        true
    }

    fn steps_allowed(&self, terrain: &Terrain, a: (f64, f64), b: (f64, f64), gait: u8) -> bool {
        match crossed_cells(terrain, a, b) {
            Some(cells) => cells.windows(2).all(|w| {
                let (from, to) = (w[0], w[1]);
                let (dr, dc) = (
                    to.row as i32 - from.row as i32,
                    to.col as i32 - from.col as i32,
                );
                self.dynamics
                    .actions
                    .actions
                    .iter()
                    .position(|act| {
                        act.drow == dr && act.dcol == dc && act.gait == Some(gait as usize)
                    })
                    .is_some_and(|action| self.dynamics.succeeds(terrain.heights(), from, action))
            }),
            None => false,
        }
    }
}

/// Two boundary crossings closer than this along the segment [m] count as
/// one diagonal move through the corner.
const CORNER_M: f64 = 0.02;

/// The cells a straight walk from `a` to `b` passes through, each an
/// 8-neighbour of the last (crossings within [`CORNER_M`] of a corner are
/// one diagonal move). `None` if it leaves the world.
pub fn crossed_cells(terrain: &Terrain, a: (f64, f64), b: (f64, f64)) -> Option<Vec<Cell>> {
    let start = terrain.cell_of(a.0, a.1)?;
    terrain.cell_of(b.0, b.1)?;
    let res = terrain.resolution();
    let (ox, oy) = terrain.origin();
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx.hypot(dy);
    // Crossing parameters along x and y boundaries.
    let mut events: Vec<(f64, i32, i32)> = Vec::new();
    let mut axis = |p0: f64, d: f64, o: f64, is_x: bool| {
        if d.abs() < 1e-12 {
            return;
        }
        let i0 = ((p0 - o) / res).floor();
        let i1 = ((p0 + d - o) / res).floor();
        let (step, mut i) = if d > 0.0 { (1.0, i0 + 1.0) } else { (-1.0, i0) };
        let n = (i1 - i0).abs() as usize;
        for _ in 0..n {
            let t = (o + i * res - p0) / d;
            let s = if d > 0.0 { 1 } else { -1 };
            events.push((t, if is_x { s } else { 0 }, if is_x { 0 } else { s }));
            i += step;
        }
    };
    axis(a.0, dx, ox, true);
    axis(a.1, dy, oy, false);
    events.sort_by(|p, q| p.0.total_cmp(&q.0));
    let mut cells = vec![start];
    let (mut row, mut col) = (start.row as i64, start.col as i64);
    let mut i = 0;
    while i < events.len() {
        let (t, mut sx, mut sy) = events[i];
        let mut j = i + 1;
        while j < events.len() && (events[j].0 - t) * len < CORNER_M {
            sx += events[j].1;
            sy += events[j].2;
            j += 1;
        }
        col += sx.signum() as i64;
        row += sy.signum() as i64;
        if row < 0 || col < 0 || row as usize >= terrain.rows() || col as usize >= terrain.cols() {
            return None;
        }
        cells.push(Cell::new(row as usize, col as usize));
        i = j;
    }
    Some(cells)
}

/// A standard normal sample (Box-Muller).
pub fn gauss(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{World, RESOLUTION_M};
    use hexnav_core::grid::Grid;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A cell-to-neighbour walk is allowed exactly when the core's hexapod
    /// environment allows that action: the sim's truth is the training truth.
    #[test]
    fn capability_agrees_with_the_core_environment() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut h = Grid::filled(12, 12, 0.0f32);
        for i in 0..h.len() {
            let c = h.cell(i);
            h[c] = (rng.random_range(0..40) as f32) / 100.0;
            if rng.random_bool(0.05) {
                h[c] = f32::NAN;
            }
        }
        let terrain = Terrain::new(h, RESOLUTION_M, (0.0, 0.0));
        let robot = Hexapod::new(HexapodParams::default(), Pose2::ORIGIN);
        let dynamics = true_dynamics();
        let mut checked = 0;
        for i in 0..terrain.heights().len() {
            let from = terrain.heights().cell(i);
            if terrain.ground(from).is_none() {
                continue;
            }
            for (a, act) in dynamics.actions.actions.iter().enumerate() {
                let (x, y) = terrain.cell_centre(from);
                let to = (
                    x + act.dcol as f64 * RESOLUTION_M,
                    y + act.drow as f64 * RESOLUTION_M,
                );
                let want = dynamics.succeeds(terrain.heights(), from, a);
                let got = robot.steps_allowed(&terrain, (x, y), to, act.gait.unwrap() as u8);
                assert_eq!(got, want, "{from} action {}", act.name);
                checked += 1;
            }
        }
        assert!(checked > 2500);
    }

    #[test]
    fn a_long_step_checks_every_cell_it_crosses() {
        let mut h = Grid::filled(1, 6, 0.0f32);
        h[Cell::new(0, 2)] = 0.5; // a thin wall
        let t = Terrain::new(h, 0.2, (0.0, 0.0));
        let robot = Hexapod::new(HexapodParams::default(), Pose2::ORIGIN);
        // 0.38 -> 0.62 jumps over nothing: it crosses the wall cell.
        assert_eq!(
            crossed_cells(&t, (0.38, 0.1), (0.62, 0.1)).unwrap(),
            [Cell::new(0, 1), Cell::new(0, 2), Cell::new(0, 3)]
        );
        assert!(!robot.steps_allowed(&t, (0.38, 0.1), (0.62, 0.1), 0));
        assert!(robot.steps_allowed(&t, (0.02, 0.1), (0.32, 0.1), 2));
    }

    #[test]
    fn the_footprint_keeps_clear_of_walls_voids_and_the_edge() {
        let mut h = Grid::filled(5, 8, 0.0f32);
        for r in 0..5 {
            h[Cell::new(r, 2)] = 1.0; // a wall
        }
        h[Cell::new(0, 7)] = f32::NAN;
        let t = Terrain::new(h, 0.2, (0.0, 0.0));
        let robot = Hexapod::new(HexapodParams::default(), Pose2::ORIGIN);
        assert!(robot.footprint_fits(&t, (1.1, 0.5)));
        assert!(
            !robot.footprint_fits(&t, (0.75, 0.5)),
            "0.15 m from the wall"
        );
        assert!(
            !robot.footprint_fits(&t, (1.5, 0.5)),
            "0.1 m from the map's edge"
        );
        assert!(
            !robot.footprint_fits(&t, (1.3, 0.3)),
            "over the void's corner"
        );
        // A step the high gait climbs is not a wall.
        let mut h = Grid::filled(5, 8, 0.0f32);
        for r in 0..5 {
            h[Cell::new(r, 2)] = 0.25;
        }
        let t = Terrain::new(h, 0.2, (0.0, 0.0));
        assert!(robot.footprint_fits(&t, (0.75, 0.5)));
    }

    #[test]
    fn walks_a_plan_and_stalls_at_a_riser_too_high_for_the_gait() {
        let w = World::stairs();
        let start = Pose2 {
            x: w.start.0,
            y: w.start.1,
            yaw: 0.0,
        };
        let quiet = HexapodParams {
            step_noise: 0.0,
            heading_noise_rad: 0.0,
            yaw_noise_rad: 0.0,
            slip_probability: 0.0,
            ..HexapodParams::default()
        };
        let mut robot = Hexapod::new(quiet, start);
        let cmd = |gait: u8, len: f32, distance: f32| GaitCommand {
            direction: 0,
            gait,
            direction_in_body_rad: 0.0,
            step_length_m: len,
            step_height_m: 0.1,
            rise_m: 0.1,
            cycles: (distance / len).ceil() as u32,
            distance_m: distance,
        };
        // 1.5 m east on the long gait: 5 cycles, no stall on the flat.
        robot.set_plan(&GaitPlan {
            commands: vec![cmd(2, 0.3, 1.5)],
            ..GaitPlan::default()
        });
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut t = 0.0;
        let mut records = Vec::new();
        while robot.is_walking() && t < 20.0 {
            t += 0.02;
            records.extend(robot.advance(t, &w.terrain, &mut rng));
        }
        assert_eq!(records.len(), 5);
        assert!(records.iter().all(|r| r.moved));
        assert!((robot.pose_at(t).x - (start.x + 1.5)).abs() < 1e-9);
        // Now 2 m more: the first riser (0.10 m) is fine on the long gait,
        // the second (0.15 m total 0.25) is not.
        robot.set_plan(&GaitPlan {
            commands: vec![cmd(2, 0.3, 3.0)],
            ..GaitPlan::default()
        });
        records.clear();
        while robot.is_walking() && t < 40.0 {
            t += 0.02;
            records.extend(robot.advance(t, &w.terrain, &mut rng));
        }
        assert!(records.iter().any(|r| !r.moved), "{records:?}");
        let x = robot.pose_at(t).x;
        let first_riser_x = 12.0 * 0.2;
        let second_riser_x = 15.0 * 0.2;
        assert!(x > first_riser_x && x < second_riser_x, "{x}");
        assert_eq!(
            robot.stats().stalls,
            records.iter().filter(|r| !r.moved).count()
        );
    }
}
