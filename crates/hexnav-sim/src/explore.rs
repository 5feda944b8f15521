//! Exploration walks: the physics robot driven one cell at a time by
//! chosen actions instead of the Navigator's plans, so that its walks show
//! what it can and cannot do, near its limits on purpose. The paper learns
//! its hexapod's capability this way.
//!
//! The Navigator still fuses the lidar and odometry (it has no goal, so it
//! plans nothing); at each step the explorer takes the map it would plan
//! on ([`Navigator::perceived_map`]), picks an action and hands the robot
//! a one-cell gait plan. Both go out as the Navigator's own would, on
//! `/hexnav/height_map` and `/hexnav/gait_plan`, so a walk's bag is cut
//! into transitions (perceived patch, action, the cell the robot ended in)
//! exactly as a navigation run's is (`hexnav train --from-bags`).
//!
//! # Choosing an action
//! A step's action is, in this order of trial:
//! - with probability `toward_goal`, the direction nearest the bearing to
//!   the scene's goal (so that a walk reaches the scene's features: its
//!   stairs, kerbs and slopes lie between start and goal), any gait;
//! - with probability `near_limit`, one of the actions whose height change
//!   on the perceived map lies within `near_limit` x its gait's foot lift
//!   of that lift (from half to one and a half lifts), if there is one:
//!   edges and risers, where capability is decided;
//! - otherwise any of the 24 actions.
//!
//! A step ends when the controller has walked it and odometry puts the
//! base well inside another cell (`enter_margin_m`, as the cutting of
//! walks into transitions counts a cell entered), or else after
//! `step_timeout_s`: a robot that stays (a foot stopped by a riser or a
//! wall, feet that slipped back) stands until then, so that its walk
//! records the stall. A walk ends at its time limit or when the robot
//! falls.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::closed_loop::{SimMessage, Stamped};
use crate::physical::PhysicalSim;
use crate::SimError;
use hexnav_msgs::builtin_interfaces::Time;
use hexnav_msgs::geometry_msgs::Pose;
use hexnav_msgs::grid_map_msgs::GridMap;
use hexnav_msgs::hexnav_msgs::GaitPlan;
use hexnav_msgs::nav_msgs::Odometry;
use hexnav_msgs::std_msgs::Header;
use hexnav_nav::gait::{commands, direction_yaw};
use hexnav_nav::height_grid::well_inside;
use hexnav_nav::navigator::Output;
use hexnav_nav::params::{GaitTable, Params};

/// How the explorer chooses.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExploreParams {
    /// Share of steps toward the scene's goal.
    pub toward_goal: f64,
    /// Share of the other steps that pick an action near its gait's limit.
    pub near_limit: f64,
    /// How near a move's height change must be to its gait's foot lift to
    /// count as near the limit, as a share of the lift.
    pub near_limit_share: f64,
    /// A step that has not put the robot in another cell after this long
    /// is given up [s]; longer than a stall takes to be recorded
    /// (`train --from-bags --cycle-s`: the action's cycles plus two).
    pub step_timeout_s: f64,
    /// A cell counts as entered once the base is this far inside it [m].
    pub enter_margin_m: f64,
}

impl Default for ExploreParams {
    fn default() -> Self {
        Self {
            toward_goal: 0.4,
            near_limit: 0.8,
            near_limit_share: 0.5,
            step_timeout_s: 6.0,
            enter_margin_m: 0.03,
        }
    }
}

/// What a walk did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ExploreStats {
    /// Steps commanded.
    pub steps: usize,
    /// Of them, toward the goal.
    pub toward_goal: usize,
    /// Of them, near a gait's limit.
    pub near_limit: usize,
    /// Steps given up after `step_timeout_s`.
    pub timed_out: usize,
    /// Decisions skipped: no perceived map yet.
    pub no_map: usize,
}

/// Drives a [`PhysicalSim`] built without a goal (see
/// [`PhysicalSim::without_goal`]).
pub struct Explorer {
    params: ExploreParams,
    gaits: GaitTable,
    resolution_m: f64,
    frame: String,
    rng: ChaCha8Rng,
    /// The latest odometry (odom frame): what the robot knows of itself.
    odom: Option<Isometry3<f64>>,
    /// The cell the robot counts as in (entered past `enter_margin_m`).
    robot_cell: Option<(i64, i64)>,
    /// The scene's goal in the odom frame.
    goal: [f64; 2],
    /// When the step under way started, and from which cell.
    step_started_s: Option<f64>,
    step_cell: Option<(i64, i64)>,
    step_direction: usize,
    /// No map yet: the next look [s].
    retry_at_s: f64,
    stats: ExploreStats,
}

impl Explorer {
    /// An explorer for `sim`, whose Navigator runs with `nav` on the loop's
    /// thread (its map is read at each step).
    pub fn new(
        sim: &PhysicalSim,
        nav: &Params,
        params: ExploreParams,
        seed: u64,
    ) -> Result<Self, SimError> {
        if sim.navigator().is_none() {
            return Err(SimError::Param(
                "an exploration walk reads the Navigator's map: run it on the loop's thread (planning_thread off)".into(),
            ));
        }
        let [gx, gy] = sim.scene().goal;
        let g = sim.world_from_odom().inverse() * nalgebra::Point3::new(gx, gy, 0.0);
        Ok(Self {
            params,
            gaits: nav.gaits.clone(),
            resolution_m: nav.grid.resolution_m,
            frame: nav.frames.odom.clone(),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0xe8b1_0e5e),
            odom: None,
            robot_cell: None,
            goal: [g.x, g.y],
            step_started_s: None,
            step_cell: None,
            step_direction: 0,
            retry_at_s: 0.0,
            stats: ExploreStats::default(),
        })
    }

    /// What the walk has done so far.
    pub fn stats(&self) -> ExploreStats {
        self.stats
    }

    /// One physics step of the walk: the simulator's messages, then the
    /// perceived map and the plan when a new step starts.
    pub fn step(&mut self, sim: &mut PhysicalSim) -> Vec<Stamped> {
        let mut out = sim.step();
        for m in &out {
            if let SimMessage::Odometry(o) = &m.message {
                self.on_odometry(pose_of(o));
            }
        }
        let Some(odom) = self.odom else {
            return out;
        };
        let now_s = sim.time_s();
        let timed_out = self
            .step_started_s
            .is_some_and(|t| now_s - t > self.params.step_timeout_s);
        let Some(cell) = self.robot_cell else {
            return out;
        };
        // A diagonal step that ends in a side cell it passes has not
        // walked: it is timed out (and cut as a step elsewhere).
        let entered = match (self.step_cell, self.step_direction) {
            (None, _) => true,
            (Some(c), d) => c != cell && !is_side_cell(c, cell, d),
        };
        let walked = sim.robot().idle() && entered;
        if sim.outcome().is_some() || !(walked || timed_out) || now_s < self.retry_at_s {
            return out;
        }
        let now_ns = sim.log_time_ns();
        let Some(map) = sim.navigator().and_then(|n| n.perceived_map(now_ns)) else {
            self.stats.no_map += 1;
            // Look again in a cycle's time rather than at every step.
            self.retry_at_s = now_s + self.gaits.cycle_s;
            return out;
        };
        if timed_out {
            self.stats.timed_out += 1;
        }
        let plan = self.choose(&map, &odom, now_ns);
        sim.deliver(&Output::GaitPlan(plan.clone()));
        self.step_started_s = Some(now_s);
        self.step_cell = Some(cell);
        self.step_direction = plan.commands.first().map_or(0, |c| c.direction as usize);
        self.stats.steps += 1;
        for o in [Output::HeightMap(map), Output::GaitPlan(plan)] {
            out.push(Stamped {
                log_time_ns: now_ns + 5_000,
                message: SimMessage::Nav(o),
            });
        }
        out
    }

    /// Odometry: the robot's pose, and its cell once the base is well
    /// inside a new one (as the cutting of walks counts it).
    fn on_odometry(&mut self, pose: Isometry3<f64>) {
        let (res, t) = (self.resolution_m, pose.translation.vector);
        let cell = ((t.x / res).floor() as i64, (t.y / res).floor() as i64);
        let moved = self.robot_cell.is_some_and(|c| c != cell)
            && well_inside(t.x, t.y, res, self.params.enter_margin_m);
        if self.robot_cell.is_none() || moved {
            self.robot_cell = Some(cell);
        }
        self.odom = Some(pose);
    }

    /// A random action, near a gait's limit with probability `near_limit`
    /// when one is: `climbs` holds each direction's height change on the
    /// perceived map.
    fn random_action(&mut self, climbs: &[Option<f32>]) -> usize {
        let gaits = self.gaits.step_length_m.len();
        let near: Vec<usize> = (0..gaits * 8)
            .filter(|&a| {
                let lift = self.gaits.step_height_m[a / 8];
                climbs[a % 8].is_some_and(|dh| {
                    (f64::from(dh.abs()) - lift).abs() <= self.params.near_limit_share * lift
                })
            })
            .collect();
        if !near.is_empty() && self.rng.random_bool(self.params.near_limit) {
            self.stats.near_limit += 1;
            near[self.rng.random_range(0..near.len())]
        } else {
            self.rng.random_range(0..gaits * 8)
        }
    }

    /// The next step's one-cell plan from the robot's cell.
    fn choose(&mut self, map: &GridMap, odom: &Isometry3<f64>, now_ns: u64) -> GaitPlan {
        let res = self.resolution_m;
        let t = odom.translation.vector;
        let (cc, cr) = self.robot_cell.unwrap_or_default();
        let cell = (cc as f64, cr as f64);
        let centre = |(c, r): (f64, f64)| ((c + 0.5) * res, (r + 0.5) * res);
        let height = |c: (f64, f64)| {
            let (x, y) = centre(c);
            elevation_at(map, x, y)
        };
        let gaits = self.gaits.step_length_m.len();
        let target = |d: usize| {
            let (dx, dy) = OFFSETS[d];
            (cell.0 + dx, cell.1 + dy)
        };
        let h0 = height(cell);
        let action = if self.rng.random_bool(self.params.toward_goal) {
            self.stats.toward_goal += 1;
            let bearing = (self.goal[1] - t.y).atan2(self.goal[0] - t.x);
            let d = (0..8)
                .min_by(|&a, &b| {
                    let off =
                        |d: usize| hexnav_nav::gait::wrap_angle(direction_yaw(d) - bearing).abs();
                    off(a).total_cmp(&off(b))
                })
                .unwrap_or(0);
            self.rng.random_range(0..gaits) * 8 + d
        } else {
            let climbs: Vec<Option<f32>> = (0..8).map(|d| Some(height(target(d))? - h0?)).collect();
            self.random_action(&climbs)
        };
        let d = action % 8;
        let to = target(d);
        let yaw = odom.rotation.euler_angles().2;
        let mut cmds = commands(&[action], &self.gaits, res, yaw);
        // From where the base is to the target cell's centre, along the
        // direction (so the robot stays near cell centres).
        let (ux, uy) = (direction_yaw(d).cos(), direction_yaw(d).sin());
        let (cx, cy) = centre(to);
        let cell_len = res
            * if d % 2 == 1 {
                std::f64::consts::SQRT_2
            } else {
                1.0
            };
        let along = ((cx - t.x) * ux + (cy - t.y) * uy).clamp(0.5 * cell_len, 1.5 * cell_len);
        if let Some(c) = cmds.first_mut() {
            c.distance_m = along as f32;
        }
        let pose = |c: (f64, f64), h: Option<f32>| {
            let (x, y) = centre(c);
            let mut p = Pose::default();
            p.position.x = x;
            p.position.y = y;
            p.position.z = f64::from(h.unwrap_or(f32::NAN));
            p.orientation.w = 1.0;
            p
        };
        GaitPlan {
            header: Header::new(Time::from_nanos(now_ns), &self.frame),
            commands: cmds,
            poses: vec![pose(cell, h0), pose(to, height(to))],
        }
    }
}

/// Grid offsets (columns, rows) of the eight directions (0 = +x,
/// counter-clockwise).
const OFFSETS: [(f64, f64); 8] = [
    (1.0, 0.0),
    (1.0, 1.0),
    (0.0, 1.0),
    (-1.0, 1.0),
    (-1.0, 0.0),
    (-1.0, -1.0),
    (0.0, -1.0),
    (1.0, -1.0),
];

/// True if `cell` is a side cell a diagonal step in direction `d` from
/// `from` passes (one of its two components only).
fn is_side_cell(from: (i64, i64), cell: (i64, i64), d: usize) -> bool {
    let (dx, dy) = OFFSETS[d % 8];
    let (dx, dy) = (dx as i64, dy as i64);
    let (cx, cy) = (cell.0 - from.0, cell.1 - from.1);
    dx != 0 && dy != 0 && ((cx, cy) == (dx, 0) || (cx, cy) == (0, dy))
}

fn pose_of(o: &Odometry) -> Isometry3<f64> {
    let (p, q) = (&o.pose.pose.position, &o.pose.pose.orientation);
    Isometry3::from_parts(
        Translation3::new(p.x, p.y, p.z),
        UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z)),
    )
}

/// The `elevation` layer of a hexnav height map at odom `(x, y)`; `None`
/// outside the window or where unknown.
pub fn elevation_at(map: &GridMap, x: f64, y: f64) -> Option<f32> {
    let res = map.info.resolution;
    let n = (map.info.length_x / res).round() as i64;
    let layer = map.layers.iter().position(|l| l == "elevation")?;
    let data = &map.data.get(layer)?.data;
    let half = n as f64 * res / 2.0;
    let col = ((x - (map.info.pose.position.x - half)) / res).floor() as i64;
    let row = ((y - (map.info.pose.position.y - half)) / res).floor() as i64;
    if !(0..n).contains(&col) || !(0..n).contains(&row) {
        return None;
    }
    // grid_map storage: index (i, j), i along -x, j along -y, column-major.
    let (i, j) = (n - 1 - col, n - 1 - row);
    let h = *data.get((j * n + i) as usize)?;
    h.is_finite().then_some(h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexnav_msgs::std_msgs::Float32MultiArray;

    #[test]
    fn a_diagonals_side_cells_are_its_two_components() {
        // Direction 1 is north-east: (+1, +1).
        assert!(is_side_cell((0, 0), (1, 0), 1));
        assert!(is_side_cell((0, 0), (0, 1), 1));
        assert!(!is_side_cell((0, 0), (1, 1), 1));
        assert!(!is_side_cell((0, 0), (1, 0), 0), "east has no side cells");
    }

    #[test]
    fn the_elevation_is_read_in_grid_maps_storage_order() {
        // A 4 x 4 window over odom 0..0.8 m: cell (row, col) holds 10 row + col.
        let n = 4;
        let mut map = GridMap::default();
        map.info.resolution = 0.2;
        map.info.length_x = 0.8;
        map.info.length_y = 0.8;
        map.info.pose.position.x = 0.4;
        map.info.pose.position.y = 0.4;
        map.layers = vec!["elevation".into()];
        let mut data = Vec::new();
        // grid_map index (i, j): i along -x, j along -y, column-major.
        for j in 0..n {
            for i in 0..n {
                let (row, col) = (n - 1 - j, n - 1 - i);
                data.push((10 * row + col) as f32);
            }
        }
        map.data = vec![Float32MultiArray {
            data,
            ..Default::default()
        }];
        assert_eq!(elevation_at(&map, 0.1, 0.1), Some(0.0));
        assert_eq!(elevation_at(&map, 0.7, 0.1), Some(3.0));
        assert_eq!(elevation_at(&map, 0.1, 0.5), Some(20.0));
        assert_eq!(elevation_at(&map, 0.9, 0.1), None);
    }
}
