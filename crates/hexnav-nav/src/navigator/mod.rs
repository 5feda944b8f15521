//! The Navigator: the one door into the core. It takes stamped inputs (clouds,
//! odometry, transforms, goals, clock ticks) and returns what to publish
//! (path, gait plan, height map, status). It reads no clock, socket or file:
//! the live node, bag replay and the simulator all drive it the same way.
//!
//! ```text
//! cloud ──> odom_from_base(t) * base_from_lidar ──> filters ──> HeightGrid
//! goal / period / new data ──> height map ──> kernels (patch cache) ──> VI
//!     (warm start) ──> policy ──> path from the robot's cell ──> gait commands
//! ```

use nalgebra::Isometry3;

use super::gait;
use super::height_grid::{HeightEstimate, HeightGrid, RasterStats, Rasteriser};
use super::transforms::{
    isometry_from_pose, isometry_from_transform, isometry_from_xyz_rpy, pose_from_isometry, yaw,
    PoseHistory, TransformTree,
};
use crate::params::Params;
use crate::NavError;
use hexnav_core::actions::ActionSet;
use hexnav_core::capability::CapabilityModel;
use hexnav_core::env::CLIMB_TOLERANCE_M;
use hexnav_core::grid::{Cell, HeightMap};
use hexnav_core::kernels::{KernelOptions, Kernels, PatchCache, Symmetrise};
use hexnav_core::planner::plan_until;
use hexnav_core::value_iteration::{ValueMap, ViOptions};
use hexnav_core::CoreError;
use hexnav_msgs::builtin_interfaces::Time;
use hexnav_msgs::geometry_msgs::{Point, Pose, PoseStamped, Quaternion};
use hexnav_msgs::grid_map_msgs::{GridMap, GridMapInfo};
use hexnav_msgs::hexnav_msgs::{GaitPlan, NavigatorStatus};
use hexnav_msgs::nav_msgs::{Odometry, Path};
use hexnav_msgs::pointcloud::CloudLayout;
use hexnav_msgs::sensor_msgs::PointCloud2;
use hexnav_msgs::std_msgs::{Float32MultiArray, Header, MultiArrayDimension, MultiArrayLayout};
use hexnav_msgs::tf2_msgs::TFMessage;

mod costmap;
mod follower;
mod ingest;
mod layers;
mod planning_map;
mod progress;
mod publisher;
mod replan;

pub use layers::{stall_disproves_target, steps_off_ledge};
use planning_map::{global_cell, shifted_values, window_cell, PlanningMap};
use progress::Walking;

/// One input, borrowed from the caller.
#[derive(Debug, Clone, Copy)]
pub enum Input<'a> {
    /// A lidar cloud (frame: the lidar's).
    Cloud(&'a PointCloud2),
    /// Odometry: `odom_from_base`.
    Odometry(&'a Odometry),
    /// A new goal.
    Goal(&'a PoseStamped),
    /// Transforms from `/tf` (`is_static` false) or `/tf_static`.
    Transforms {
        /// The message.
        msg: &'a TFMessage,
        /// True for `/tf_static`.
        is_static: bool,
    },
    /// Nothing new; lets the Navigator notice stale inputs.
    Tick,
}

/// Why an input was skipped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SkipKind {
    /// A cloud whose layout or data cannot be decoded.
    BadCloud,
    /// A cloud older than the previous one.
    CloudStampBackwards,
    /// No odometry at the cloud's stamp.
    NoPoseForCloud,
    /// Odometry with NaN/Inf or a zero quaternion.
    BadOdometry,
    /// Odometry older than the previous one.
    OdometryStampBackwards,
    /// A transform with NaN/Inf or a zero quaternion.
    BadTransform,
    /// A goal with NaN/Inf, or in a frame with no transform to odom.
    BadGoal,
    /// A cloud of more points than `filters.max_cloud_points`.
    CloudTooLarge,
    /// A cloud with the stamp of one already fused (a duplicate).
    DuplicateCloud,
    /// A cloud stamped more than `timeouts.cloud_age_s` behind the clock.
    StaleCloud,
    /// A cloud in a frame with no transform to the base (and
    /// `lidar.from_params` off).
    NoTransformForCloud,
}

impl SkipKind {
    /// A short name for summaries.
    pub fn name(self) -> &'static str {
        match self {
            SkipKind::BadCloud => "bad point cloud",
            SkipKind::CloudStampBackwards => "cloud stamp went backwards",
            SkipKind::NoPoseForCloud => "no odometry at the cloud's stamp",
            SkipKind::BadOdometry => "bad odometry pose",
            SkipKind::OdometryStampBackwards => "odometry stamp went backwards",
            SkipKind::BadTransform => "bad transform",
            SkipKind::BadGoal => "unusable goal",
            SkipKind::CloudTooLarge => "cloud above the point cap",
            SkipKind::DuplicateCloud => "duplicate cloud",
            SkipKind::StaleCloud => "cloud too old",
            SkipKind::NoTransformForCloud => "no transform for the cloud's frame",
        }
    }
}

/// One thing to publish, or a skipped input to count and report.
#[derive(Debug, Clone)]
pub enum Output {
    /// The planned path (nav_msgs/Path).
    Path(Path),
    /// The triangle-gait commands; empty = stop.
    GaitPlan(GaitPlan),
    /// Height, count and value layers (grid_map_msgs/GridMap).
    HeightMap(GridMap),
    /// What the Navigator is doing.
    Status(NavigatorStatus),
    /// An input that was skipped, and why.
    Skipped {
        /// The kind (for counting).
        kind: SkipKind,
        /// The detail.
        reason: String,
    },
}

/// Status states (`hexnav_msgs/NavigatorStatus`).
pub use hexnav_msgs::hexnav_msgs::NavigatorStatus as StatusMsg;

/// The goal, in the odom frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Goal {
    x: f64,
    y: f64,
    z: f64,
}

/// The last plan.
#[derive(Debug, Clone)]
pub struct CurrentPlan {
    /// Kernels it was planned over.
    pub kernels: Kernels,
    /// Values and policy over the window.
    pub value_map: ValueMap,
    /// The planning map (heights; with `planner.allow_unknown`, unknown
    /// cells hold the ground under the robot).
    pub map: HeightMap,
    /// Cells the planner did not know (published as NaN).
    pub unknown: Vec<bool>,
    /// Goal cell planned to.
    pub goal_cell: Cell,
    /// Window origin when planned (global cell index).
    pub origin: (i64, i64),
    /// Cells of the path last published (start first).
    pub path_cells: Vec<Cell>,
    /// Actions along it.
    pub path_actions: Vec<usize>,
    /// `now` when planned [ns].
    pub planned_ns: u64,
    /// Status reason (e.g. the goal was clipped).
    note: String,
    /// True if the goal was outside the window (planned toward its nearest cell).
    pub clipped: bool,
}

/// The Navigator's running counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Clouds fused into the grid.
    pub clouds: usize,
    /// Plans computed (value iteration runs).
    pub plans: usize,
    /// Path re-rollouts from an existing policy as the robot moved.
    pub follows: usize,
    /// Points fused, over all clouds.
    pub points_kept: usize,
    /// Points offered, over all clouds.
    pub points_seen: usize,
    /// Planned steps marked failing after a stall.
    pub stalls: usize,
    /// Plans given up because the cancel flag was raised.
    pub cancelled: usize,
    /// Times the stall memory was forgotten because it left no path.
    pub stall_resets: usize,
    /// Times the map was dropped for a jump of odometry or of the clock.
    pub resets: usize,
}

/// The sans-IO navigation core.
pub struct Navigator {
    params: Params,
    model: CapabilityModel,
    kernel_options: KernelOptions,
    /// `grid.height_estimate`, parsed.
    height_estimate: HeightEstimate,
    /// The hexapod actions of the grid resolution (offsets, gaits, limits).
    actions: ActionSet,
    vi: ViOptions,
    grid: Option<HeightGrid>,
    odom: PoseHistory,
    tree: TransformTree,
    base_from_lidar_default: Isometry3<f64>,
    goal: Option<Goal>,
    goal_changed: bool,
    cache: PatchCache,
    plan: Option<CurrentPlan>,
    last_cloud_ns: Option<u64>,
    last_cloud_stamp_ns: Option<u64>,
    /// Clouds skipped since the last one fused, and the latest skip's kind
    /// and reason (for the status: "all skipped because ...").
    clouds_skipped: (u32, Option<(SkipKind, String)>),
    last_odom_ns: Option<u64>,
    /// The newest `now` handed in [ns] (one much smaller is a clock jump).
    last_now_ns: Option<u64>,
    dirty: bool,
    state: u8,
    last_reason: String,
    stale_key: String,
    timer: Box<dyn Fn() -> u64 + Send>,
    /// Raised by the caller when a plan in flight is no longer wanted.
    cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    counters: Counters,
    /// The robot's progress along the plan (see [`Navigator::check_stall`]).
    walking: Option<Walking>,
    /// Steps that stalled: (global cell, action).
    failed: std::collections::BTreeSet<((i64, i64), usize)>,
    /// Global cells whose lidar height stalls proved wrong, and how many
    /// times (distrusted from `planner.distrust_after_stalls`).
    disproved: std::collections::BTreeMap<(i64, i64), u32>,
    /// Unknown global cells a high step into stalled: no step enters them
    /// while they stay unknown.
    refused: std::collections::BTreeSet<(i64, i64)>,
    last_raster: RasterStats,
}

impl std::fmt::Debug for Navigator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Navigator")
            .field("state", &self.state)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

fn time(ns: u64) -> Time {
    Time::from_nanos(ns)
}

/// A skip for an input whose stamp went backwards.
fn backwards(kind: SkipKind, stamp_ns: u64, what: &str) -> Output {
    Output::Skipped {
        kind,
        reason: format!(
            "stamp {:.3} s is older than the previous {what}",
            stamp_ns as f64 / 1e9
        ),
    }
}

fn stamp_or(header_stamp: &Time, now_ns: u64) -> u64 {
    match header_stamp.to_nanos() {
        0 => now_ns,
        t => t,
    }
}

/// What the Navigator derives from its parameters: value-iteration and
/// kernel options, the height estimate.
fn derived(params: &Params) -> (ViOptions, KernelOptions, HeightEstimate) {
    let p = &params.planner;
    let vi = ViOptions {
        goal_reward: p.goal_reward as f32,
        living_cost: p.living_cost as f32,
        gamma: p.gamma as f32,
        max_sweeps: p.max_sweeps,
        eps: p.epsilon as f32,
        ..ViOptions::default()
    };
    let kernel_options = KernelOptions {
        prune_below: p.prune_below as f32,
        symmetrise: match p.symmetrise.as_str() {
            "all" => Symmetrise::All,
            "uncertain" => Symmetrise::Uncertain,
            _ => Symmetrise::Off,
        },
    };
    let height_estimate = if params.grid.height_estimate == "mean" {
        HeightEstimate::Mean
    } else {
        HeightEstimate::VisibleMax
    };
    (vi, kernel_options, height_estimate)
}

impl Navigator {
    /// A Navigator with `params` (validated) planning with the hexapod
    /// capability `model`, which must match the grid resolution and gait table.
    pub fn new(params: Params, model: CapabilityModel) -> Result<Self, CoreError> {
        let resolution = params.grid.resolution_m as f32;
        let actions = ActionSet::hexapod(resolution);
        model.check_compatible("hexapod", &actions, Some(resolution))?;
        if model.num_actions() != 8 * params.gaits.step_length_m.len() {
            return Err(CoreError::WeightMismatch {
                what: "gait count",
                found: (model.num_actions() / 8).to_string(),
                expected: params.gaits.step_length_m.len().to_string(),
            });
        }
        let (vi, kernel_options, height_estimate) = derived(&params);
        let keep = (params.timeouts.odom_s * 4.0).max(2.0);
        Ok(Self {
            base_from_lidar_default: isometry_from_xyz_rpy(
                params.lidar.xyz_m,
                params.lidar.rpy_rad,
            ),
            params,
            model,
            kernel_options,
            height_estimate,
            actions,
            vi,
            grid: None,
            odom: PoseHistory::new(keep),
            tree: TransformTree::new(),
            goal: None,
            goal_changed: false,
            cache: PatchCache::new(),
            plan: None,
            last_cloud_ns: None,
            last_cloud_stamp_ns: None,
            clouds_skipped: (0, None),
            last_odom_ns: None,
            last_now_ns: None,
            dirty: false,
            state: StatusMsg::IDLE,
            last_reason: String::new(),
            stale_key: String::new(),
            timer: Box::new(|| 0),
            cancel: None,
            counters: Counters::default(),
            walking: None,
            failed: std::collections::BTreeSet::new(),
            disproved: std::collections::BTreeMap::new(),
            refused: std::collections::BTreeSet::new(),
            last_raster: RasterStats::default(),
        })
    }

    /// Gives the Navigator a monotonic clock [ns] for measuring its own
    /// planning time (the status message reports it). Without one, planning
    /// times read 0.
    pub fn with_timer(mut self, timer: impl Fn() -> u64 + Send + 'static) -> Self {
        self.timer = Box::new(timer);
        self
    }

    /// Gives the Navigator a cancel check: while `flag` is raised, a plan
    /// in flight stops at its next check (between backups of value
    /// iteration), publishes nothing, and the next input plans again. The
    /// caller lowers the flag before handing over the input that replaced
    /// the request (a new goal) or stops calling (shutdown).
    pub fn with_cancel(mut self, flag: std::sync::Arc<std::sync::atomic::AtomicBool>) -> Self {
        self.cancel = Some(flag);
        self
    }

    /// The parameters in use.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Changes the parameters of a running Navigator (a `ros2 param set`).
    /// The grid's size and resolution, the gait table, the weights and the
    /// topics and frames shape state built at start: a change to any of
    /// them is refused with the reason. Otherwise the next input replans
    /// with the new values (kernels cached under the old ones are dropped).
    pub fn set_params(&mut self, params: Params) -> Result<(), String> {
        params.validate().map_err(|e| e.to_string())?;
        let old = &self.params;
        for (what, same) in [
            (
                "grid.size_cells",
                old.grid.size_cells == params.grid.size_cells,
            ),
            (
                "grid.resolution_m",
                old.grid.resolution_m == params.grid.resolution_m,
            ),
            ("gaits", old.gaits == params.gaits),
            (
                "planner.weights",
                old.planner.weights == params.planner.weights,
            ),
            ("topics", old.topics == params.topics),
            ("frames", old.frames == params.frames),
        ] {
            if !same {
                return Err(format!("{what} cannot change while the Navigator runs"));
            }
        }
        let (vi, kernel_options, height_estimate) = derived(&params);
        if kernel_options != self.kernel_options {
            self.cache = PatchCache::new();
        }
        self.vi = vi;
        self.kernel_options = kernel_options;
        self.height_estimate = height_estimate;
        self.base_from_lidar_default =
            isometry_from_xyz_rpy(params.lidar.xyz_m, params.lidar.rpy_rad);
        self.params = params;
        self.goal_changed = self.goal.is_some();
        Ok(())
    }

    /// The height grid (after the first odometry).
    pub fn grid(&self) -> Option<&HeightGrid> {
        self.grid.as_ref()
    }

    /// The last plan.
    pub fn current_plan(&self) -> Option<&CurrentPlan> {
        self.plan.as_ref()
    }

    /// Running counters.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// What rasterising the last cloud kept and dropped.
    pub fn last_raster(&self) -> RasterStats {
        self.last_raster
    }

    /// The current status state (one of `NavigatorStatus`'s constants).
    pub fn state(&self) -> u8 {
        self.state
    }

    /// Takes a goal as [`Input::Goal`] does (checked; rejected with a
    /// status if unusable) without planning toward it: a newer goal is
    /// coming (the live node's batches plan only their last goal).
    pub fn offer_goal(&mut self, now_ns: u64, goal: &PoseStamped) -> Vec<Output> {
        let mut out = Vec::new();
        self.on_goal(now_ns, goal, &mut out);
        out
    }

    /// Feeds one input received at `now_ns` (the caller's clock: bag log
    /// time, ROS time or sim time) and returns what to publish.
    pub fn handle(&mut self, now_ns: u64, input: Input<'_>) -> Vec<Output> {
        let mut out = Vec::new();
        // A clock that went back further than the staleness limits (a bag
        // played in a loop); a smaller step back costs at most that long.
        let t = &self.params.timeouts;
        let tolerance_ns = (t.odom_s.min(t.cloud_s) * 1e9) as u64;
        match self.last_now_ns {
            Some(last) if now_ns.saturating_add(tolerance_ns) < last => {
                self.time_jumped(now_ns, last - now_ns, &mut out);
                self.last_now_ns = Some(now_ns);
            }
            Some(last) if now_ns < last => {}
            _ => self.last_now_ns = Some(now_ns),
        }
        match input {
            Input::Odometry(msg) => self.on_odometry(now_ns, msg, &mut out),
            Input::Transforms { msg, is_static } => {
                for t in &msg.transforms {
                    match isometry_from_transform(&t.transform) {
                        Ok(iso) => {
                            self.tree
                                .insert(&t.header.frame_id, &t.child_frame_id, iso, is_static)
                        }
                        Err(e) => out.push(Output::Skipped {
                            kind: SkipKind::BadTransform,
                            reason: format!("{} -> {}: {e}", t.header.frame_id, t.child_frame_id),
                        }),
                    }
                }
            }
            Input::Goal(msg) => self.on_goal(now_ns, msg, &mut out),
            Input::Cloud(msg) => {
                let (before, fused) = (out.len(), self.counters.clouds);
                self.on_cloud(now_ns, msg, &mut out);
                self.note_cloud(fused, before, &out);
            }
            Input::Tick => {}
        }
        self.step(now_ns, &mut out);
        out
    }

    /// Staleness, arrival, replanning or following, after every input.
    fn step(&mut self, now_ns: u64, out: &mut Vec<Output>) {
        let Some(goal) = self.goal else {
            return;
        };
        let parts = self.stale_inputs(now_ns);
        if !parts.is_empty() {
            let key: Vec<&str> = parts.iter().map(|(k, _)| *k).collect();
            let key = key.join("+");
            if self.state != StatusMsg::STALE_INPUT || self.stale_key != key {
                self.stale_key = key;
                let reason = parts
                    .into_iter()
                    .map(|(_, r)| r)
                    .collect::<Vec<_>>()
                    .join("; ");
                self.stop(now_ns, StatusMsg::STALE_INPUT, reason, out);
            }
            return;
        }
        let Some((_, robot)) = self.odom.latest() else {
            return;
        };
        let r = robot.translation.vector;
        let distance = ((goal.x - r.x).powi(2) + (goal.y - r.y).powi(2)).sqrt();
        if distance <= self.params.planner.goal_tolerance_m && !self.goal_changed {
            if self.state != StatusMsg::REACHED {
                self.stop(
                    now_ns,
                    StatusMsg::REACHED,
                    format!("{distance:.2} m from the goal"),
                    out,
                );
            }
            return;
        }
        if distance <= self.params.planner.goal_tolerance_m {
            self.goal_changed = false;
            self.stop(
                now_ns,
                StatusMsg::REACHED,
                format!("{distance:.2} m from the goal"),
                out,
            );
            return;
        }
        self.check_stall(now_ns);
        let period_ns = (self.params.planner.replan_period_s * 1e9) as u64;
        let due = match &self.plan {
            None => self.dirty,
            Some(p) => self.dirty && now_ns.saturating_sub(p.planned_ns) >= period_ns,
        };
        if self.goal_changed || due || (self.state == StatusMsg::STALE_INPUT && self.dirty) {
            self.replan(now_ns, goal, &robot, out);
        } else if self.state == StatusMsg::FOLLOWING || self.state == StatusMsg::GOAL_CLIPPED {
            self.follow(now_ns, &robot, out);
        }
    }

    /// Publishes an empty plan (stop) and a status.
    /// The node is going away (or pausing): a stop (empty gait plan and
    /// path) and an idle status saying why, for the robot and the
    /// visualiser. Goal, plan and pose history go (odometry that resumes
    /// after a pause is not a jump).
    pub fn shutdown(&mut self, now_ns: u64, reason: &str) -> Vec<Output> {
        let mut out = Vec::new();
        self.goal = None;
        self.plan = None;
        self.odom.clear();
        self.stop(now_ns, StatusMsg::IDLE, reason.to_string(), &mut out);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexnav_core::grid::Grid;

    /// A Navigator with the default parameters whose odometry puts the
    /// base at (0.1, 0.1, `z`): it, the base's pose, the window's edge and
    /// the base's cell.
    fn standing_at(z: f64) -> (Navigator, Isometry3<f64>, usize, Cell) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../params/capability-hexapod.safetensors");
        let model = CapabilityModel::from_safetensors(&std::fs::read(path).unwrap()).unwrap();
        let mut nav = Navigator::new(Params::default(), model).unwrap();
        let robot = isometry_from_xyz_rpy([0.1, 0.1, z], [0.0, 0.0, 0.0]);
        let mut odom = Odometry::default();
        odom.header.frame_id = "odom".into();
        odom.child_frame_id = "base_link".into();
        odom.pose.pose = pose_from_isometry(&robot);
        nav.handle(1_000_000_000, Input::Odometry(&odom));
        let n = nav.grid().expect("a grid from odometry").size();
        let cell = nav.grid().unwrap().cell_of(0.1, 0.1).unwrap();
        (nav, robot, n, cell)
    }

    /// The robot's own cell: a lidar height further from the ground under
    /// the base than the highest step climbs is replaced by that ground; a
    /// nearer one (a kerb the base straddles) is kept.
    #[test]
    fn the_robots_cell_stands_at_the_ground_under_it_when_the_map_is_far_off() {
        let (mut nav, robot, n, cell) = standing_at(0.15);
        for (lidar, expected) in [(0.9f32, 0.0f32), (-0.5, 0.0), (0.2, 0.2), (0.0, 0.0)] {
            let mut map = Grid::filled(n, n, 0.0f32);
            map[cell] = lidar;
            assert_eq!(nav.start_cell(&mut map, &robot), Some(cell));
            assert!(
                (map[cell] - expected).abs() < 1e-6,
                "{lidar}: {}",
                map[cell]
            );
        }
        // Switched off (the ablation's switch), the lidar's height stays.
        nav.params.planner.reset_start_ground = false;
        let mut map = Grid::filled(n, n, 0.0f32);
        map[cell] = 0.9;
        assert_eq!(nav.start_cell(&mut map, &robot), Some(cell));
        assert_eq!(map[cell], 0.9);
    }

    /// A robot whose lidar has seen nothing within its blind ring (its own
    /// cell and every cell within a metre unknown) still starts once the
    /// window holds any ground: its own cell takes the ground under its
    /// base. An empty window gives no start.
    #[test]
    fn a_robot_in_its_lidars_blind_ring_still_has_a_start() {
        // Base over ground at 0.1 m (planner.base_height_m above it).
        let base = 0.1 + Params::default().planner.base_height_m;
        let (nav, robot, n, cell) = standing_at(base);
        let mut map = Grid::filled(n, n, f32::NAN);
        assert_eq!(nav.start_cell(&mut map, &robot), None);
        // Ground seen 2.6 m away only.
        let far = cell.offset(13, 0, n, n).unwrap();
        map[far] = 0.0;
        assert_eq!(nav.start_cell(&mut map, &robot), Some(cell));
        assert!((map[cell] - 0.1).abs() < 1e-6, "{}", map[cell]);
    }

    #[test]
    fn a_warm_start_follows_the_window_and_needs_the_same_goal() {
        let mut old = Grid::filled(4, 5, 0.0f32);
        for r in 0..4 {
            for c in 0..5 {
                old[Cell::new(r, c)] = (10 * r + c) as f32;
            }
        }
        let goal = Cell::new(2, 3);
        // Same window: as it was.
        let same = shifted_values(&old, goal, (7, 9), goal, (7, 9)).unwrap();
        assert_eq!(same.as_slice(), old.as_slice());
        // The window moved one cell +x and two +y: the goal is one column
        // left and two rows down in it, values follow their global cells.
        let moved = shifted_values(&old, goal, (7, 9), Cell::new(0, 2), (8, 11)).unwrap();
        assert_eq!(moved[Cell::new(0, 2)], old[goal]);
        assert_eq!(moved[Cell::new(1, 0)], old[Cell::new(3, 1)]);
        assert!(
            moved[Cell::new(2, 0)].is_nan(),
            "new rows start from the floor"
        );
        assert!(
            moved[Cell::new(0, 4)].is_nan(),
            "new columns start from the floor"
        );
        // Another goal: no warm start.
        assert!(shifted_values(&old, goal, (7, 9), Cell::new(0, 0), (8, 11)).is_none());
    }

    #[test]
    fn a_stall_disproves_only_a_known_target_within_the_limit() {
        // from 0.4 | to 0.38 (a ledge's top smeared past its edge) | 0.0 | unknown
        let map = Grid::from_vec(1, 4, vec![0.4, 0.38, 0.0, 0.4]).unwrap();
        let unknown = [false, false, false, true];
        let (a, b, c, d) = (
            Cell::new(0, 0),
            Cell::new(0, 1),
            Cell::new(0, 2),
            Cell::new(0, 3),
        );
        assert!(stall_disproves_target(&map, &unknown, a, b, 0.1));
        // The map showed the step beyond the gait: the stall agrees with it.
        assert!(!stall_disproves_target(&map, &unknown, b, c, 0.3));
        assert!(stall_disproves_target(&map, &unknown, b, c, 0.38));
        // Unknown cells were not claimed.
        assert!(!stall_disproves_target(&map, &unknown, a, d, 0.3));
    }

    #[test]
    fn only_a_drop_beyond_the_limit_steps_off_a_ledge() {
        assert!(steps_off_ledge(0.4, 0.0, 0.3));
        assert!(!steps_off_ledge(0.4, 0.1, 0.3), "0.3 m down: the high step");
        assert!(
            !steps_off_ledge(0.0, 1.2, 0.3),
            "a climb is not judged by the guess"
        );
        assert!(!steps_off_ledge(0.4, f32::NAN, 0.1), "no guess");
    }
}
