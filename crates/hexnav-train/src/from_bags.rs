//! The paper's hexapod method on recordings: the capability module learns
//! from walks, not from the grid model. Each step of a recorded walk gives
//! one transition: the map hexnav planned on (`/hexnav/height_map`), the
//! cell the robot was in (`/odom`), the action it was commanded (the first
//! command of `/hexnav/gait_plan`), and the cell it actually went to, or
//! that it stayed.
//!
//! A step starts when the robot enters a cell (or a new plan changes its
//! action) and ends when it enters another cell: that cell is the outcome.
//! If it is still in its cell after the action's cycles plus a margin, the
//! outcome is "stayed", and the next step starts with the next plan (or
//! cell entered). A plan with another action for the robot's cell starts
//! the step again with that action.
//!
//! A fall (odometry's attitude tilted past [`FALL_TILT_RAD`]) ends the
//! cutting of a recording: the step that ended within [`FALL_WINDOW_NS`]
//! before it (a body falling off a riser crosses a cell before it has
//! tilted far), or else the step under way, counts as `fell` and is not
//! kept. A fall with the body resting upright on the ground shows no tilt
//! and is not seen.

use std::path::Path;
use std::rc::Rc;

use hexnav_bag::BagError;
use hexnav_bag::BagReader;
use hexnav_core::capability::PatchEncoding;
use hexnav_core::env::Dynamics;
use hexnav_core::grid::{Cell, Grid, HeightMap};
use hexnav_msgs::decode;
use hexnav_msgs::grid_map_msgs::GridMap;
use hexnav_msgs::hexnav_msgs::GaitPlan;
use hexnav_msgs::nav_msgs::Odometry;
use hexnav_nav::gait;
use hexnav_nav::height_grid::well_inside;
use hexnav_nav::params::Topics;

use super::supervised::Sample;

/// How recorded walks are cut into transitions.
#[derive(Debug, Clone, PartialEq)]
pub struct FromBagsOptions {
    /// The recording's topics (hexnav's defaults unless remapped).
    pub topics: Topics,
    /// Duration of one tripod cycle of the recorded robot [s].
    pub cycle_s: f64,
    /// Cycles past an action's own before the robot counts as stalled.
    pub stall_margin_cycles: f64,
    /// A cell change counts once the base is this far inside the new cell
    /// [m] (odometry noise at a cell edge is not a step).
    pub enter_margin_m: f64,
}

impl Default for FromBagsOptions {
    fn default() -> Self {
        Self {
            topics: Topics::default(),
            cycle_s: 0.5,
            stall_margin_cycles: 2.0,
            enter_margin_m: 0.03,
        }
    }
}

/// What was found in the recordings.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct FromBagsStats {
    /// Transitions where the robot entered the commanded cell.
    pub moved: usize,
    /// Transitions where it stayed (stalled).
    pub stayed: usize,
    /// Transitions where it entered another neighbour.
    pub other: usize,
    /// Steps cut short by a plan with another first step (restarted with
    /// the new action).
    pub replanned: usize,
    /// Steps that ended more than one cell away (a jump in odometry).
    pub jumped: usize,
    /// Steps from a cell outside the map or without a height.
    pub off_map: usize,
    /// Messages that did not decode (counted, skipped).
    pub bad_messages: usize,
    /// Height maps that could not be used (size, layout).
    pub bad_maps: usize,
    /// Steps that ended with the robot fallen (odometry's attitude tilted
    /// past [`FALL_TILT_RAD`]): not kept as samples (the module has no
    /// fallen state yet); the rest of that recording is not cut.
    pub fell: usize,
}

/// A robot tilted this far (roll and pitch together, from its odometry's
/// attitude) has fallen [rad]; the physics world ends a run there too.
pub const FALL_TILT_RAD: f64 = std::f64::consts::FRAC_PI_4;

impl FromBagsStats {
    /// All transitions kept.
    pub fn transitions(&self) -> usize {
        self.moved + self.stayed + self.other
    }

    fn add(&mut self, o: &FromBagsStats) {
        self.moved += o.moved;
        self.stayed += o.stayed;
        self.other += o.other;
        self.replanned += o.replanned;
        self.jumped += o.jumped;
        self.off_map += o.off_map;
        self.bad_messages += o.bad_messages;
        self.bad_maps += o.bad_maps;
        self.fell += o.fell;
    }
}

/// A published map: planning heights (NaN unknown) and the global index of
/// its cell (0, 0).
#[derive(Debug, Clone)]
struct MapFrame {
    heights: HeightMap,
    origin: (i64, i64),
    resolution: f64,
}

impl MapFrame {
    /// The window of a hexnav `GridMap` (`elevation` layer, no circular
    /// offset); `None` if it is not one.
    fn of(msg: &GridMap) -> Option<Self> {
        let res = msg.info.resolution;
        if !(res.is_finite() && res > 0.0)
            || msg.outer_start_index != 0
            || msg.inner_start_index != 0
        {
            return None;
        }
        let n = (msg.info.length_x / res).round();
        if !(1.0..=4096.0).contains(&n) || (msg.info.length_y / res).round() != n {
            return None;
        }
        let n = n as usize;
        let layer = msg.layers.iter().position(|l| l == "elevation")?;
        let data = &msg.data.get(layer)?.data;
        if data.len() != n * n {
            return None;
        }
        let mut heights = Grid::filled(n, n, f32::NAN);
        // grid_map index (i, j): i along -x, j along -y, column-major.
        for j in 0..n {
            for i in 0..n {
                heights[Cell::new(n - 1 - j, n - 1 - i)] = data[j * n + i];
            }
        }
        let half = n as f64 * res / 2.0;
        let origin = (
            ((msg.info.pose.position.x - half) / res).round() as i64,
            ((msg.info.pose.position.y - half) / res).round() as i64,
        );
        Some(Self {
            heights,
            origin,
            resolution: res,
        })
    }

    fn local(&self, global: (i64, i64)) -> Option<Cell> {
        let (c, r) = (global.0 - self.origin.0, global.1 - self.origin.1);
        let n = self.heights.rows() as i64;
        (c >= 0 && r >= 0 && c < n && r < n).then(|| Cell::new(r as usize, c as usize))
    }
}

/// A step under way.
#[derive(Debug, Clone)]
struct Step {
    cell: (i64, i64),
    action: usize,
    start_ns: u64,
    /// The map that was current when it started.
    map: Rc<MapFrame>,
}

/// Cuts one recording into transitions, appending them to `out`.
pub fn collect_bag(
    path: &Path,
    encoding: &PatchEncoding,
    dynamics: &Dynamics,
    options: &FromBagsOptions,
    out: &mut Vec<Sample>,
) -> Result<FromBagsStats, BagError> {
    let reader = BagReader::open(path)?;
    let t = &options.topics.in_root_namespace();
    let mut cutter = Cutter::new(encoding, dynamics, options, out);
    for msg in reader.messages()? {
        let name = msg.topic.name.as_str();
        if name == t.height_map {
            cutter.on_height_map(&msg.data);
        } else if name == t.gait_plan {
            cutter.on_gait_plan(&msg.data, msg.log_time_ns);
        } else if name == t.odom {
            cutter.on_odom(&msg.data, msg.log_time_ns);
        }
    }
    Ok(cutter.stats)
}

/// The state of the walk through one recording: the current map, plan,
/// robot cell and step, and what was found so far.
struct Cutter<'a> {
    encoding: &'a PatchEncoding,
    dynamics: &'a Dynamics,
    options: &'a FromBagsOptions,
    out: &'a mut Vec<Sample>,
    stats: FromBagsStats,
    map: Option<Rc<MapFrame>>,
    /// The current plan's steps: global cell and action, start first.
    path: Vec<((i64, i64), usize)>,
    /// The cell the robot counts as in (entered past the margin).
    robot: Option<(i64, i64)>,
    /// The cell odometry last put the base in, without the entry margin.
    raw: Option<(i64, i64)>,
    step: Option<Step>,
    /// The robot fell: nothing after it is cut.
    fallen: bool,
    /// The last sample kept: when its step ended, and how.
    last_kept: Option<(u64, Kept)>,
}

/// How a kept step ended.
#[derive(Debug, Clone, Copy)]
enum Kept {
    Moved,
    Stayed,
    Other,
}

/// A fall this soon after a step ended is that step's [ns]: a body
/// falling off a riser crosses a cell before it has tilted far.
const FALL_WINDOW_NS: u64 = 1_000_000_000;

impl<'a> Cutter<'a> {
    fn new(
        encoding: &'a PatchEncoding,
        dynamics: &'a Dynamics,
        options: &'a FromBagsOptions,
        out: &'a mut Vec<Sample>,
    ) -> Self {
        Self {
            encoding,
            dynamics,
            options,
            out,
            stats: FromBagsStats::default(),
            map: None,
            path: Vec::new(),
            robot: None,
            raw: None,
            step: None,
            fallen: false,
            last_kept: None,
        }
    }

    /// A height map: the frame of the steps that start from now on.
    fn on_height_map(&mut self, data: &[u8]) {
        match decode::<GridMap>(data) {
            Ok(m) => match MapFrame::of(&m) {
                Some(frame) => self.map = Some(Rc::new(frame)),
                None => self.stats.bad_maps += 1,
            },
            Err(_) => self.stats.bad_messages += 1,
        }
    }

    /// A gait plan: the new path; the step under way goes on unless the
    /// plan gives its cell another action.
    fn on_gait_plan(&mut self, data: &[u8], now: u64) {
        let Ok(p) = decode::<GaitPlan>(data) else {
            self.stats.bad_messages += 1;
            return;
        };
        let num_actions = self.dynamics.actions.len();
        self.path = self
            .map
            .as_deref()
            .map_or(Vec::new(), |m| expand(&p, m.resolution, num_actions));
        let first = self.path.first().copied();
        if let Some(s) = self.step.take() {
            match first {
                Some(f) if f == (s.cell, s.action) => self.step = Some(s),
                // hexnav follows the cell odometry puts the robot in
                // at once; whether the robot entered it is odometry's
                // call (past the margin), so the step goes on.
                Some((cell, _)) if Some(cell) == self.raw && cell != s.cell => self.step = Some(s),
                // Another action for this cell: the step starts again
                // with it (the robot walks the newest plan).
                _ => self.stats.replanned += 1,
            }
        }
        if self.step.is_none() {
            self.restart(now);
        }
    }

    /// An odometry message: a cell entered ends the step under way, and so
    /// does a step that has taken too long.
    fn on_odom(&mut self, data: &[u8], now: u64) {
        let Ok(o) = decode::<Odometry>(data) else {
            self.stats.bad_messages += 1;
            return;
        };
        let Some(res) = self.map.as_ref().map(|m| m.resolution) else {
            return;
        };
        let (x, y) = (o.pose.pose.position.x, o.pose.pose.position.y);
        if !(x.is_finite() && y.is_finite()) {
            self.stats.bad_messages += 1;
            return;
        }
        if self.fallen {
            return;
        }
        let q = &o.pose.pose.orientation;
        let norm = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
        // The body's up axis against the world's: cos(tilt).
        let up = 1.0 - 2.0 * (q.x * q.x + q.y * q.y) / norm.max(1e-12);
        if norm > 0.0 && up < FALL_TILT_RAD.cos() {
            self.on_fell(now);
            return;
        }
        let cell = ((x / res).floor() as i64, (y / res).floor() as i64);
        self.raw = Some(cell);
        let entered = match self.robot {
            None => true,
            Some(r) => r != cell && well_inside(x, y, res, self.options.enter_margin_m),
        };
        if entered {
            self.on_entered(cell, now);
        } else if let Some(s) = self.step.take() {
            self.check_stall(s, now);
        }
    }

    /// The robot fell: the step under way, or one that ended within
    /// [`FALL_WINDOW_NS`], ended in the fall (its sample is taken back).
    fn on_fell(&mut self, now: u64) {
        self.fallen = true;
        let under_way = self.step.take().is_some();
        if let Some((at, kept)) = self.last_kept.take() {
            if now.saturating_sub(at) <= FALL_WINDOW_NS && self.out.pop().is_some() {
                match kept {
                    Kept::Moved => self.stats.moved -= 1,
                    Kept::Stayed => self.stats.stayed -= 1,
                    Kept::Other => self.stats.other -= 1,
                }
                self.stats.fell += 1;
                return;
            }
        }
        if under_way {
            self.stats.fell += 1;
        }
    }

    /// The robot entered `cell`: the step under way ends there (unless
    /// `cell` is the side cell a diagonal step passes) and the next starts.
    fn on_entered(&mut self, cell: (i64, i64), now: u64) {
        self.robot = Some(cell);
        if let Some(s) = self.step.take() {
            let act = &self.dynamics.actions.actions[s.action];
            let (dc, dr) = (cell.0 - s.cell.0, cell.1 - s.cell.1);
            let (ac, ar) = (act.dcol as i64, act.drow as i64);
            // A diagonal step passes a side cell on its way.
            let side = ac != 0 && ar != 0 && ((dc, dr) == (ac, 0) || (dc, dr) == (0, ar));
            if side {
                self.step = Some(s);
                return;
            }
            self.finish(s, cell, now);
        }
        self.restart(now);
    }

    /// Step `s` still in its cell at `now`: past the action's cycles plus
    /// the margin it ends as "stayed", else it goes on.
    fn check_stall(&mut self, s: Step, now: u64) {
        let cycle_s = self.options.cycle_s;
        let act = &self.dynamics.actions.actions[s.action];
        let limit_s = (act.cost as f64).ceil().max(1.0) * cycle_s
            + self.options.stall_margin_cycles * cycle_s;
        if now.saturating_sub(s.start_ns) as f64 / 1e9 > limit_s {
            let cell = self.robot.unwrap_or(s.cell);
            self.finish(s, cell, now);
            // The next step waits for a new plan or a cell entered: the
            // same command still walking is the same stall, not another.
        } else {
            self.step = Some(s);
        }
    }

    /// The next step, from the robot's cell on the current plan, if any.
    fn restart(&mut self, now: u64) {
        self.step = start(&self.path, self.robot, now, &self.map);
    }

    /// Step `step` ended in global cell `to`: counts it, and keeps it as a
    /// sample unless it jumped or left the map.
    fn finish(&mut self, step: Step, to: (i64, i64), now: u64) {
        let (dc, dr) = (to.0 - step.cell.0, to.1 - step.cell.1);
        if dc.abs() > 1 || dr.abs() > 1 {
            self.stats.jumped += 1;
            self.last_kept = None;
            return;
        }
        let frame = &step.map;
        let (Some(from), Some(dest)) = (frame.local(step.cell), frame.local(to)) else {
            self.stats.off_map += 1;
            self.last_kept = None;
            return;
        };
        if !frame.heights[from].is_finite() {
            self.stats.off_map += 1;
            self.last_kept = None;
            return;
        }
        let act = &self.dynamics.actions.actions[step.action];
        let kept = if to == step.cell {
            self.stats.stayed += 1;
            Kept::Stayed
        } else if (dc, dr) == (act.dcol as i64, act.drow as i64) {
            self.stats.moved += 1;
            Kept::Moved
        } else {
            self.stats.other += 1;
            Kept::Other
        };
        self.last_kept = Some((now, kept));
        let encoding = self.encoding;
        let mut input = vec![0.0; encoding.input_len()];
        encoding.encode(&frame.heights, from, &mut input);
        self.out.push(Sample {
            input,
            action: step.action,
            label: encoding.index_of(from, dest),
            margin: self
                .dynamics
                .margin(&frame.heights, from, step.action)
                .unwrap_or(f32::INFINITY),
            climb_m: self
                .dynamics
                .climb(&frame.heights, from, step.action)
                .unwrap_or(f32::NAN),
        });
    }
}

/// A plan as (global cell, action) per path cell, its commands expanded
/// back into one action per move.
fn expand(plan: &GaitPlan, res: f64, num_actions: usize) -> Vec<((i64, i64), usize)> {
    let Some(actions) = gait::plan_actions(plan, res) else {
        return Vec::new();
    };
    if actions.iter().any(|&a| a >= num_actions) {
        return Vec::new();
    }
    plan.poses
        .iter()
        .zip(actions)
        .map(|(p, a)| {
            let cell = (
                (p.position.x / res).floor() as i64,
                (p.position.y / res).floor() as i64,
            );
            (cell, a)
        })
        .collect()
}

/// A step starts when the robot is in a cell of the plan: that cell's action.
fn start(
    path: &[((i64, i64), usize)],
    robot: Option<(i64, i64)>,
    now: u64,
    map: &Option<Rc<MapFrame>>,
) -> Option<Step> {
    let robot = robot?;
    let &(cell, action) = path.iter().find(|(c, _)| *c == robot)?;
    let map = map.clone()?;
    Some(Step {
        cell,
        action,
        start_ns: now,
        map,
    })
}

/// Cuts every recording into transitions.
pub fn collect(
    bags: &[impl AsRef<Path>],
    encoding: &PatchEncoding,
    dynamics: &Dynamics,
    options: &FromBagsOptions,
) -> Result<(Vec<Sample>, FromBagsStats), BagError> {
    let mut samples = Vec::new();
    let mut stats = FromBagsStats::default();
    for bag in bags {
        let s = collect_bag(bag.as_ref(), encoding, dynamics, options, &mut samples)?;
        stats.add(&s);
    }
    Ok((samples, stats))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::supervised::{setup, TrainEnv};
    use hexnav_msgs::encode;
    use hexnav_msgs::geometry_msgs::Pose;
    use hexnav_msgs::std_msgs::Float32MultiArray;
    use hexnav_nav::params::GaitTable;

    const S: u64 = 1_000_000_000;

    /// A cutter fed by hand: a flat 10 x 10 map over 0..2 m, a one-cell
    /// east plan on the long gait from cell (2, 2), then odometry.
    struct Feed {
        samples: Vec<Sample>,
        stats: FromBagsStats,
    }

    fn odom(x: f64, tilt_deg: f64) -> Vec<u8> {
        let mut o = Odometry::default();
        o.pose.pose.position.x = x;
        o.pose.pose.position.y = 0.5;
        let half = tilt_deg.to_radians() / 2.0;
        o.pose.pose.orientation.x = half.sin();
        o.pose.pose.orientation.w = half.cos();
        encode(&o)
    }

    fn feed(odometry: &[(u64, f64, f64)]) -> Feed {
        let (dynamics, encoding, _) = setup(TrainEnv::Hexapod {
            resolution_m: 0.2,
            slip: 0.0,
        });
        let options = FromBagsOptions::default();
        let mut samples = Vec::new();
        let mut cutter = Cutter::new(&encoding, &dynamics, &options, &mut samples);
        let mut map = GridMap::default();
        map.info.resolution = 0.2;
        map.info.length_x = 2.0;
        map.info.length_y = 2.0;
        map.info.pose.position.x = 1.0;
        map.info.pose.position.y = 1.0;
        map.layers = vec!["elevation".into()];
        map.data = vec![Float32MultiArray {
            data: vec![0.0; 100],
            ..Default::default()
        }];
        cutter.on_height_map(&encode(&map));
        cutter.on_odom(&odom(0.5, 0.0), 0);
        let pose = |x: f64| {
            let mut p = Pose::default();
            p.position.x = x;
            p.position.y = 0.5;
            p
        };
        let plan = GaitPlan {
            commands: gait::commands(&[16], &GaitTable::default(), 0.2, 0.0),
            poses: vec![pose(0.5), pose(0.7)],
            ..Default::default()
        };
        cutter.on_gait_plan(&encode(&plan), S / 100);
        for &(t, x, tilt) in odometry {
            cutter.on_odom(&odom(x, tilt), t);
        }
        let stats = cutter.stats;
        Feed { samples, stats }
    }

    #[test]
    fn a_step_is_kept_as_moved() {
        let f = feed(&[(S / 2, 0.75, 0.0), (2 * S, 0.75, 0.0)]);
        assert_eq!((f.stats.moved, f.stats.fell, f.samples.len()), (1, 0, 1));
    }

    #[test]
    fn a_fall_just_after_a_step_takes_the_step_back() {
        // The body crosses into the next cell as it tips.
        let f = feed(&[(S / 2, 0.75, 20.0), (S, 0.8, 50.0), (2 * S, 0.8, 80.0)]);
        assert_eq!((f.stats.moved, f.stats.fell, f.samples.len()), (0, 1, 0));
    }

    #[test]
    fn a_fall_long_after_a_step_leaves_it_kept() {
        let f = feed(&[(S / 2, 0.75, 0.0), (3 * S, 0.75, 60.0)]);
        assert_eq!((f.stats.moved, f.stats.fell, f.samples.len()), (1, 0, 1));
    }

    #[test]
    fn a_stall_is_one_stayed_however_long_the_robot_stands() {
        let odometry: Vec<(u64, f64, f64)> = (1..=40).map(|k| (k * S / 4, 0.5, 0.0)).collect();
        let f = feed(&odometry);
        assert_eq!((f.stats.stayed, f.samples.len()), (1, 1), "{:?}", f.stats);
    }
}
