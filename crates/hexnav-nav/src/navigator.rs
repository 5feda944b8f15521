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
use hexnav_core::actions::ActionSet;
use hexnav_core::capability::{CapabilityError, CapabilityModel};
use hexnav_core::env::CLIMB_TOLERANCE_M;
use hexnav_core::grid::{Cell, HeightMap};
use hexnav_core::kernels::{KernelOptions, Kernels, PatchCache, Symmetrise};
use hexnav_core::planner::{plan_until, PlanError};
use hexnav_core::value_iteration::{ValueMap, ViOptions};
use hexnav_msgs::builtin_interfaces::Time;
use hexnav_msgs::geometry_msgs::{Point, Pose, PoseStamped, Quaternion};
use hexnav_msgs::grid_map_msgs::{GridMap, GridMapInfo};
use hexnav_msgs::hexnav_msgs::{GaitPlan, NavigatorStatus};
use hexnav_msgs::nav_msgs::{Odometry, Path};
use hexnav_msgs::pointcloud::CloudLayout;
use hexnav_msgs::sensor_msgs::PointCloud2;
use hexnav_msgs::std_msgs::{Float32MultiArray, Header, MultiArrayDimension, MultiArrayLayout};
use hexnav_msgs::tf2_msgs::TFMessage;

/// With `grid.ground_from_odom`, the base must be this far inside a cell
/// for the cell to take the ground under it [m] (odometry noise at a
/// riser's edge would otherwise give the cell the other side's height).
const STAND_MARGIN_M: f64 = 0.03;

/// The robot counts as walking while its base moves this far within
/// `planner.stall_timeout_s` [m] (more than a slipping foot moves it).
const STALL_PROGRESS_M: f64 = 0.05;

/// True if a stall stepping from `from` to `to` with a gait climbing
/// `limit_m` proves the planning map wrong about `to`: the map knew both
/// cells (`unknown` false) and showed the step within the gait's limit.
pub fn stall_disproves_target(
    map: &HeightMap,
    unknown: &[bool],
    from: Cell,
    to: Cell,
    limit_m: f32,
) -> bool {
    let known = |c: Cell| map.contains(c) && !unknown[map.index(c)] && map[c].is_finite();
    known(from) && known(to) && (map[to] - map[from]).abs() <= limit_m + CLIMB_TOLERANCE_M
}

/// True if stepping from a known cell at `from_m` down into an unknown
/// cell guessed at `guess_m` (NaN = no guess) drops more than `limit_m`.
pub fn steps_off_ledge(from_m: f32, guess_m: f32, limit_m: f32) -> bool {
    guess_m.is_finite() && from_m - guess_m > limit_m + CLIMB_TOLERANCE_M
}

/// The global index (x, y) of `cell` in a window whose cell (0, 0) is
/// global `origin`.
fn global_cell(origin: (i64, i64), cell: Cell) -> (i64, i64) {
    (origin.0 + cell.col as i64, origin.1 + cell.row as i64)
}

/// The cell of global `(gx, gy)` in a `rows x cols` window whose cell
/// (0, 0) is global `origin`, if inside it.
fn window_cell(origin: (i64, i64), (gx, gy): (i64, i64), rows: usize, cols: usize) -> Option<Cell> {
    let (c, r) = (gx - origin.0, gy - origin.1);
    (c >= 0 && r >= 0 && (c as usize) < cols && (r as usize) < rows)
        .then(|| Cell::new(r as usize, c as usize))
}

/// The robot's progress along a plan since it last moved.
#[derive(Debug, Clone)]
struct Walking {
    /// When the window opened: the base was at `anchor` [ns].
    since_ns: u64,
    /// The last odometry seen [ns].
    last_ns: u64,
    /// Where the base was then (odom frame) [m].
    anchor: (f64, f64),
    /// The first steps commanded since.
    tried: Vec<TriedStep>,
}

/// A first step commanded while the robot did not move.
#[derive(Debug, Clone)]
struct TriedStep {
    /// Its global cell.
    from: (i64, i64),
    /// Its action.
    action: usize,
    /// For how long it was the step commanded [ns].
    commanded_ns: u64,
    /// The global target cell a stall on it proves the map wrong about.
    disproves: Option<(i64, i64)>,
    /// The global target cell, if the map did not know it (a stall on the
    /// high step into it refuses it).
    unknown_target: Option<(i64, i64)>,
}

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
    last_odom_ns: Option<u64>,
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

/// The last plan's values as a warm start for a plan toward the same goal
/// cell (in global cells) after the window moved to `origin`: shifted by
/// the move, NaN (= start from the floor) where the window is new.
fn shifted_values(
    old: &hexnav_core::grid::Grid<f32>,
    last_goal: Cell,
    last_origin: (i64, i64),
    goal_cell: Cell,
    origin: (i64, i64),
) -> Option<hexnav_core::grid::Grid<f32>> {
    let global = |c: Cell, o: (i64, i64)| (c.col as i64 + o.0, c.row as i64 + o.1);
    if global(last_goal, last_origin) != global(goal_cell, origin) {
        return None;
    }
    let (dc, dr) = (origin.0 - last_origin.0, origin.1 - last_origin.1);
    if (dc, dr) == (0, 0) {
        return Some(old.clone());
    }
    let (rows, cols) = (old.rows(), old.cols());
    let mut w = hexnav_core::grid::Grid::filled(rows, cols, f32::NAN);
    for r in 0..rows {
        let or = r as i64 + dr;
        if or < 0 || or >= rows as i64 {
            continue;
        }
        for c in 0..cols {
            let oc = c as i64 + dc;
            if oc >= 0 && oc < cols as i64 {
                w[Cell::new(r, c)] = old[Cell::new(or as usize, oc as usize)];
            }
        }
    }
    Some(w)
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
    pub fn new(params: Params, model: CapabilityModel) -> Result<Self, CapabilityError> {
        let resolution = params.grid.resolution_m as f32;
        let actions = ActionSet::hexapod(resolution);
        model.check_compatible("hexapod", &actions, Some(resolution))?;
        if model.num_actions() != 8 * params.gaits.step_length_m.len() {
            return Err(CapabilityError::Mismatch {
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
            last_odom_ns: None,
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

    /// Feeds one input received at `now_ns` (the caller's clock: bag log
    /// time, ROS time or sim time) and returns what to publish.
    pub fn handle(&mut self, now_ns: u64, input: Input<'_>) -> Vec<Output> {
        let mut out = Vec::new();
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
            Input::Goal(msg) => self.on_goal(msg, &mut out),
            Input::Cloud(msg) => self.on_cloud(now_ns, msg, &mut out),
            Input::Tick => {}
        }
        self.step(now_ns, &mut out);
        out
    }

    fn on_odometry(&mut self, now_ns: u64, msg: &Odometry, out: &mut Vec<Output>) {
        let pose = match isometry_from_pose(&msg.pose.pose) {
            Ok(p) => p,
            Err(e) => {
                out.push(Output::Skipped {
                    kind: SkipKind::BadOdometry,
                    reason: e.to_string(),
                });
                return;
            }
        };
        let stamp = stamp_or(&msg.header.stamp, now_ns);
        if !self.odom.push(stamp, pose) {
            out.push(backwards(
                SkipKind::OdometryStampBackwards,
                stamp,
                "odometry",
            ));
            return;
        }
        self.last_odom_ns = Some(now_ns);
        let xy = (pose.translation.vector.x, pose.translation.vector.y);
        let g = &self.params.grid;
        match &mut self.grid {
            None => {
                self.grid = Some(HeightGrid::new(
                    g.size_cells,
                    g.resolution_m,
                    g.max_fused_points,
                    xy,
                ))
            }
            Some(grid) => {
                grid.recentre(xy, g.recentre_distance_m);
            }
        }
        if g.ground_from_odom {
            let ground = self.ground_under(&pose);
            if let Some(grid) = self.grid.as_mut() {
                grid.stand(xy.0, xy.1, ground, STAND_MARGIN_M);
            }
        }
    }

    fn on_goal(&mut self, msg: &PoseStamped, out: &mut Vec<Output>) {
        let frame = msg.header.frame_id.trim_start_matches('/');
        let odom_frame = self.params.frames.odom.trim_start_matches('/');
        let pose = match isometry_from_pose(&msg.pose) {
            Ok(p) => p,
            Err(e) => {
                out.push(Output::Skipped {
                    kind: SkipKind::BadGoal,
                    reason: e.to_string(),
                });
                return;
            }
        };
        let odom_from_frame = if frame.is_empty() || frame == odom_frame {
            Some(Isometry3::identity())
        } else if frame == self.params.frames.base.trim_start_matches('/') {
            self.odom.latest().map(|(_, p)| p)
        } else {
            self.tree.lookup(odom_frame, frame)
        };
        let Some(odom_from_frame) = odom_from_frame else {
            out.push(Output::Skipped {
                kind: SkipKind::BadGoal,
                reason: format!("no transform from goal frame '{frame}' to '{odom_frame}'"),
            });
            return;
        };
        let p = (odom_from_frame * pose).translation.vector;
        self.goal = Some(Goal {
            x: p.x,
            y: p.y,
            z: p.z,
        });
        self.goal_changed = true;
    }

    fn on_cloud(&mut self, now_ns: u64, msg: &PointCloud2, out: &mut Vec<Output>) {
        let stamp = stamp_or(&msg.header.stamp, now_ns);
        if self.last_cloud_stamp_ns.is_some_and(|last| stamp < last) {
            out.push(backwards(SkipKind::CloudStampBackwards, stamp, "cloud"));
            return;
        }
        let decoder = match CloudLayout::of(msg).decoder() {
            Ok(d) => d,
            Err(e) => {
                out.push(Output::Skipped {
                    kind: SkipKind::BadCloud,
                    reason: e.to_string(),
                });
                return;
            }
        };
        let hold = (self.params.timeouts.odom_s * 1e9) as u64;
        let odom_from_base = match self.odom.at(stamp, hold) {
            Ok(p) => p,
            Err(e) => {
                out.push(Output::Skipped {
                    kind: SkipKind::NoPoseForCloud,
                    reason: e.to_string(),
                });
                return;
            }
        };
        let lidar_frame = msg.header.frame_id.trim_start_matches('/');
        let base_frame = self.params.frames.base.trim_start_matches('/');
        let base_from_lidar = if lidar_frame == base_frame {
            Isometry3::identity()
        } else {
            self.tree
                .lookup(base_frame, lidar_frame)
                .unwrap_or(self.base_from_lidar_default)
        };
        let Some(grid) = self.grid.as_mut() else {
            return; // unreachable: odometry exists, so the grid does
        };
        let mut raster = Rasteriser::new(
            &odom_from_base,
            &base_from_lidar,
            &self.params.filters,
            stamp,
            grid,
        );
        if self.height_estimate == HeightEstimate::Mean {
            raster = raster.without_clearing();
        }
        let mut stats = RasterStats::default();
        decoder.for_each_point(|p| raster.add(grid, p, &mut stats));
        self.last_raster = stats;
        self.counters.clouds += 1;
        self.counters.points_kept += stats.kept;
        self.counters.points_seen += stats.points;
        self.last_cloud_ns = Some(now_ns);
        self.last_cloud_stamp_ns = Some(stamp);
        self.dirty = true;
    }

    fn header(&self, now_ns: u64) -> Header {
        Header {
            stamp: time(now_ns),
            frame_id: self.params.frames.odom.clone(),
        }
    }

    /// Staleness, arrival, replanning or following, after every input.
    fn step(&mut self, now_ns: u64, out: &mut Vec<Output>) {
        let Some(goal) = self.goal else {
            return;
        };
        let t = &self.params.timeouts;
        let age = |last: Option<u64>| last.map(|l| now_ns.saturating_sub(l) as f64 / 1e9);
        // Every stale input, each with its age; a status goes out when the
        // set of stale inputs changes, not on every message.
        let mut parts: Vec<(&str, String)> = Vec::new();
        match age(self.last_odom_ns) {
            None => parts.push(("odometry", "no odometry received".into())),
            Some(a) if a > t.odom_s => parts.push((
                "odometry",
                format!("no odometry for {a:.2} s (limit {} s)", t.odom_s),
            )),
            _ => {}
        }
        match age(self.last_cloud_ns) {
            None => parts.push(("cloud", "no point cloud received".into())),
            Some(a) if a > t.cloud_s => parts.push((
                "cloud",
                format!("no point cloud for {a:.2} s (limit {} s)", t.cloud_s),
            )),
            _ => {}
        }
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
    /// The node is going away: a stop (empty gait plan and path) and an
    /// idle status saying why, for the robot and the visualiser.
    pub fn shutdown(&mut self, now_ns: u64, reason: &str) -> Vec<Output> {
        let mut out = Vec::new();
        self.goal = None;
        self.plan = None;
        self.stop(now_ns, StatusMsg::IDLE, reason.to_string(), &mut out);
        out
    }

    fn stop(&mut self, now_ns: u64, state: u8, reason: String, out: &mut Vec<Output>) {
        let header = self.header(now_ns);
        out.push(Output::GaitPlan(GaitPlan {
            header: header.clone(),
            commands: Vec::new(),
            poses: Vec::new(),
        }));
        out.push(Output::Path(Path {
            header,
            poses: Vec::new(),
        }));
        self.state = state;
        self.last_reason = reason.clone();
        let status = self.status(now_ns, reason, 0.0, 0, None);
        out.push(Output::Status(status));
    }

    fn status(
        &self,
        now_ns: u64,
        reason: String,
        planning_ms: f32,
        iterations: u32,
        path: Option<(&[Cell], &[usize])>,
    ) -> NavigatorStatus {
        let goal = self
            .goal
            .map(|g| Point {
                x: g.x,
                y: g.y,
                z: g.z,
            })
            .unwrap_or_default();
        let distance = match (self.goal, self.odom.latest()) {
            (Some(g), Some((_, r))) => {
                let v = r.translation.vector;
                ((g.x - v.x).powi(2) + (g.y - v.y).powi(2)).sqrt() as f32
            }
            _ => f32::NAN,
        };
        let (path_cells, cycles) = match path {
            Some((cells, actions)) => {
                let res = self.params.grid.resolution_m;
                let cmds = gait::commands(actions, &self.params.gaits, res, 0.0);
                (cells.len() as u32, cmds.iter().map(|c| c.cycles).sum())
            }
            None => (0, 0),
        };
        NavigatorStatus {
            header: self.header(now_ns),
            state: self.state,
            reason,
            planning_time_ms: planning_ms,
            iterations,
            path_cells,
            distance_to_goal_m: distance,
            cycles_to_goal: cycles,
            goal,
        }
    }

    /// The robot's cell. The body filter leaves the cells under the robot
    /// empty (the lidar never sees there), so its cell, and without
    /// `planner.allow_unknown` the unknown cells of the body's footprint,
    /// get the height of the ground under the base (once any cell around
    /// the robot is known). A height of the robot's own cell further from
    /// the ground under the base than the highest step climbs is wrong (the
    /// robot stands there): a wall's face smeared into the cell by drift,
    /// seen from a cell boundary the base never stood well inside. It too
    /// takes the ground under the base.
    fn start_cell(&self, map: &mut HeightMap, robot: &Isometry3<f64>) -> Option<Cell> {
        let grid = self.grid.as_ref()?;
        let v = robot.translation.vector;
        let cell = grid.cell_of(v.x, v.y)?;
        let b = self.params.filters.body_box_m;
        let reach = [b[0], b[1], b[2], b[3]]
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let foot = (reach / grid.resolution()).ceil() as i32;
        let mut any_known = false;
        for radius in 1..=foot + 3 {
            let mut n = 0;
            for dr in -radius..=radius {
                for dc in -radius..=radius {
                    if dr.abs().max(dc.abs()) != radius {
                        continue;
                    }
                    if let Some(c) = cell.offset(dr, dc, map.rows(), map.cols()) {
                        if map[c].is_finite() {
                            n += 1;
                        }
                    }
                }
            }
            if n > 0 {
                any_known = true;
                break;
            }
        }
        if !map[cell].is_finite() && !any_known {
            return None;
        }
        let ground = self.ground_under(robot);
        if (map[cell] - ground).abs() > self.actions.max_climb() + CLIMB_TOLERANCE_M {
            map[cell] = ground;
        }
        if any_known {
            // The feet stand on the ground under the base; the cells around
            // may be a corridor's walls.
            for dr in -foot..=foot {
                for dc in -foot..=foot {
                    if let Some(c) = cell.offset(dr, dc, map.rows(), map.cols()) {
                        let (x, y) = grid.cell_centre(c);
                        let local = robot.inverse() * nalgebra::Point3::new(x, y, v.z);
                        let inside = local.x >= b[0]
                            && local.x <= b[1]
                            && local.y >= b[2]
                            && local.y <= b[3];
                        // With `allow_unknown` only the robot's own cell:
                        // its neighbours stay unknown (the robot may stand
                        // on a bump), crossed on the high step.
                        let fill = c == cell || (inside && !self.params.planner.allow_unknown);
                        if fill && !map[c].is_finite() {
                            map[c] = ground;
                        }
                    }
                }
            }
        }
        Some(cell)
    }

    /// Unknown cells within `planner.fill_unknown_m` of the robot get the
    /// height of the ground under it (base height minus
    /// `planner.base_height_m`), rounded like the map.
    fn fill_near_robot(&self, map: &mut HeightMap, robot: &Isometry3<f64>) {
        let Some(grid) = self.grid.as_ref() else {
            return;
        };
        let p = &self.params.planner;
        let v = robot.translation.vector;
        let Some(centre) = grid.cell_of(v.x, v.y) else {
            return;
        };
        let ground = self.ground_under(robot);
        let reach = (p.fill_unknown_m / grid.resolution()).floor() as i32;
        let r2 = p.fill_unknown_m * p.fill_unknown_m;
        for dr in -reach..=reach {
            for dc in -reach..=reach {
                let Some(c) = centre.offset(dr, dc, map.rows(), map.cols()) else {
                    continue;
                };
                let (x, y) = grid.cell_centre(c);
                if map[c].is_nan() && (x - v.x).powi(2) + (y - v.y).powi(2) <= r2 {
                    map[c] = ground;
                }
            }
        }
    }

    /// The ground height under the robot (base height minus
    /// `planner.base_height_m`), rounded like the map.
    fn ground_under(&self, robot: &Isometry3<f64>) -> f32 {
        let p = &self.params.planner;
        let q = p.height_quantum_m as f32;
        let ground = (robot.translation.vector.z - p.base_height_m) as f32;
        if q > 0.0 {
            (ground / q).round() * q
        } else {
            ground
        }
    }

    /// The goal cell: inside the window, or the nearest window cell; if that
    /// has no ground, the known cell nearest to the goal.
    fn goal_cell(&self, map: &HeightMap, goal: Goal) -> Option<(Cell, bool, String)> {
        let grid = self.grid.as_ref()?;
        let (cell, clipped) = match grid.cell_of(goal.x, goal.y) {
            Some(c) => (c, false),
            None => (grid.nearest_cell(goal.x, goal.y), true),
        };
        let mut note = if clipped {
            format!(
                "goal ({:.2}, {:.2}) is outside the {:.0} m window: planning toward its nearest window cell",
                goal.x,
                goal.y,
                grid.size() as f64 * grid.resolution()
            )
        } else {
            String::new()
        };
        if map[cell].is_finite() {
            return Some((cell, clipped, note));
        }
        let best = (0..map.len())
            .map(|i| map.cell(i))
            .filter(|&c| map[c].is_finite())
            .min_by(|&a, &b| {
                let d = |c: Cell| {
                    let (x, y) = grid.cell_centre(c);
                    (x - goal.x).powi(2) + (y - goal.y).powi(2)
                };
                d(a).total_cmp(&d(b))
            })?;
        if !note.is_empty() {
            note.push_str("; ");
        }
        note.push_str("the goal cell has no ground data yet: planning to the nearest known cell");
        Some((best, clipped, note))
    }

    fn replan(&mut self, now_ns: u64, goal: Goal, robot: &Isometry3<f64>, out: &mut Vec<Output>) {
        let t0 = (self.timer)();
        self.goal_changed = false;
        self.dirty = false;
        let Some(grid) = self.grid.as_ref() else {
            return;
        };
        let p = &self.params.planner;
        let mut map = grid.height_map(
            self.params.grid.min_points,
            p.height_quantum_m,
            self.height_estimate,
        );
        let origin = grid.origin();
        // Cells a stall proved wrong are unknown, unless the robot stood there.
        let after = self.params.planner.distrust_after_stalls;
        let distrusted = self
            .disproved
            .iter()
            .filter(|&(_, &n)| after > 0 && n >= after);
        for (&g, _) in distrusted {
            if let Some(cell) = window_cell(origin, g, map.rows(), map.cols()) {
                if !grid.at(cell).stood.is_finite() {
                    map[cell] = f32::NAN;
                }
            }
        }
        // The blind ring first, at the robot's feet, so the footprint fill
        // below cannot take a wall's height from a corridor's sides.
        self.fill_near_robot(&mut map, robot);
        let Some(start) = self.start_cell(&mut map, robot) else {
            self.plan = None;
            return self.stop(
                now_ns,
                StatusMsg::NO_PATH,
                "no ground data around the robot yet".into(),
                out,
            );
        };
        let layers = (p.inpaint_m / grid.resolution()).floor() as usize;
        hexnav_core::grid::inpaint_lowest(&mut map, layers);
        let unknown: Vec<bool> = map.as_slice().iter().map(|h| h.is_nan()).collect();
        // Guesses at the unseen feet of ledges: the lowest ground the robot
        // can reach through seen cells, near each unknown cell.
        let drops = if p.allow_unknown && p.drop_estimate_m > 0.0 {
            let climb = self.actions.max_climb();
            let reach = hexnav_core::grid::reachable_known(&map, start, climb + CLIMB_TOLERANCE_M);
            let radius = (p.drop_estimate_m / grid.resolution() + 1e-9).floor() as usize;
            let mut guesses = hexnav_core::grid::lowest_nearby(&map, &reach, radius);
            // Only near a step that stalled: the evidence of a ledge there
            // (elsewhere, the lower ground near an unseen cell is as often
            // the stairs the robot came up).
            let n = map.rows() as i64;
            let r = radius as i64;
            let mut near_stall = vec![false; map.len()];
            for &((gx, gy), _) in &self.failed {
                let (c, row) = (gx - origin.0, gy - origin.1);
                for rr in (row - r).max(0)..=(row + r).min(n - 1) {
                    for cc in (c - r).max(0)..=(c + r).min(n - 1) {
                        near_stall[(rr * n + cc) as usize] = true;
                    }
                }
            }
            for (g, near) in guesses.iter_mut().zip(&near_stall) {
                if !near {
                    *g = f32::NAN;
                }
            }
            guesses
        } else {
            Vec::new()
        };
        if p.allow_unknown {
            let ground = self.ground_under(robot);
            for h in map.as_mut_slice() {
                if h.is_nan() {
                    *h = ground;
                }
            }
        }
        let Some((goal_cell, clipped, note)) = self.goal_cell(&map, goal) else {
            self.plan = None;
            return self.stop(
                now_ns,
                StatusMsg::NO_PATH,
                "no ground data in the window".into(),
                out,
            );
        };
        // Unknown cells away from the window's edge have every action
        // overridden below (only the high step crosses them), so the module
        // is not asked about them.
        let edge = self.actions.reach();
        let (rows, cols) = (map.rows(), map.cols());
        let placeholder: Vec<bool> = if p.allow_unknown {
            (0..map.len())
                .map(|i| {
                    let (r, c) = (i / cols, i % cols);
                    unknown[i] && r >= edge && c >= edge && r + edge < rows && c + edge < cols
                })
                .collect()
        } else {
            Vec::new()
        };
        let mut kernels = Kernels::from_model_except(
            &map,
            &self.model,
            f32::INFINITY,
            self.kernel_options,
            &mut self.cache,
            &placeholder,
            if p.allow_unknown { &unknown } else { &[] },
        );
        self.override_kernels(&mut kernels, &map, &unknown, &drops, origin, goal_cell);
        let warm = self.plan.as_ref().and_then(|p| {
            shifted_values(
                &p.value_map.values,
                p.goal_cell,
                p.origin,
                goal_cell,
                origin,
            )
        });
        let cancel = self.cancel.clone();
        let stop = move || {
            cancel
                .as_ref()
                .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
        };
        if stop() {
            return self.cancelled();
        }
        self.counters.plans += 1;
        match plan_until(&kernels, start, goal_cell, self.vi, warm.as_ref(), &stop) {
            Err(PlanError::Cancelled) => {
                self.counters.plans -= 1;
                self.cancelled();
            }
            Ok(result) => {
                let ms = ((self.timer)().saturating_sub(t0)) as f32 / 1e6;
                let iterations = result.value_map.iterations as u32;
                let current = CurrentPlan {
                    kernels,
                    value_map: result.value_map,
                    map,
                    unknown,
                    goal_cell,
                    origin,
                    path_cells: result.path.cells,
                    path_actions: result.path.actions,
                    planned_ns: now_ns,
                    note,
                    clipped,
                };
                self.state = if clipped {
                    StatusMsg::GOAL_CLIPPED
                } else {
                    StatusMsg::FOLLOWING
                };
                self.publish_plan(now_ns, &current, robot, ms, iterations, true, out);
                self.plan = Some(current);
            }
            Err(PlanError::NoPath { .. })
                if self.params.planner.forget_stalls_on_no_path
                    && !(self.failed.is_empty()
                        && self.disproved.is_empty()
                        && self.refused.is_empty()) =>
            {
                // Recovery (as Nav2 clears its costmap): what the stalls
                // taught may be what walls the robot in (a step that failed
                // once on a foot's placement); forget it and plan again.
                self.failed.clear();
                self.disproved.clear();
                self.refused.clear();
                self.counters.stall_resets += 1;
                self.replan(now_ns, goal, robot, out);
            }
            Err(e) => {
                let reason = match e {
                    PlanError::NoPath { .. } => {
                        format!("no path to the goal through the current grid ({e})")
                    }
                    e => e.to_string(),
                };
                let ms = ((self.timer)().saturating_sub(t0)) as f32 / 1e6;
                self.plan = None;
                // The map still shows what the planner saw.
                out.push(Output::HeightMap(
                    self.grid_map(now_ns, &map, &unknown, None),
                ));
                self.stop(now_ns, StatusMsg::NO_PATH, reason, out);
                if let Some(Output::Status(s)) = out.last_mut() {
                    s.planning_time_ms = ms;
                }
            }
        }
    }

    /// A plan given up for a newer request: nothing published, the next
    /// input plans again.
    fn cancelled(&mut self) {
        self.counters.cancelled += 1;
        self.goal_changed = self.goal.is_some();
        self.dirty = true;
    }

    /// Unknown cells (and steps into them) only the high step crosses; steps
    /// that stalled do not happen; with `planner.enforce_climb_limits`, nor
    /// do moves the map shows beyond their gait's climb limit; nor steps
    /// from a known cell down into an unknown one whose guessed height
    /// (`drops`, NaN = none; empty = no guesses) lies beyond the gait's
    /// limit below it.
    #[allow(clippy::too_many_arguments)]
    fn override_kernels(
        &self,
        kernels: &mut Kernels,
        map: &HeightMap,
        unknown: &[bool],
        drops: &[f32],
        origin: (i64, i64),
        goal: Cell,
    ) {
        let actions = &self.actions;
        let (rows, cols) = (map.rows(), map.cols());
        let is_unknown = |c: Cell| unknown[c.row * cols + c.col];
        let failed: std::collections::BTreeSet<(Cell, usize)> = self
            .failed
            .iter()
            .filter_map(|&(g, a)| Some((window_cell(origin, g, rows, cols)?, a)))
            .collect();
        let high = 0;
        let enforce = self.params.planner.enforce_climb_limits;
        let lowest = actions
            .actions
            .iter()
            .map(|a| a.max_climb_m)
            .fold(f32::INFINITY, f32::min);
        let climb = actions.max_climb();
        // Inflation: cells too close to a wall for the body.
        let res = self.params.grid.resolution_m;
        let r = self.params.planner.inflation_m;
        let reach = (r / res).ceil() as i32;
        let mut inflated = vec![false; map.len()];
        if r > 0.0 {
            // The highest known cell within the square around each cell: a
            // cell with none above its own height plus the climb has no
            // wall near it (most cells), and skips the exact test below.
            let nearby_max = hexnav_core::grid::square_max(map, unknown, reach.max(0) as usize);
            for (i, flag) in inflated.iter_mut().enumerate() {
                let c = map.cell(i);
                let h = map[c];
                if unknown[i] || h.is_nan() || nearby_max[i] <= h + climb {
                    continue;
                }
                'cell: for dr in -reach..=reach {
                    for dc in -reach..=reach {
                        let Some(o) = c.offset(dr, dc, rows, cols) else {
                            continue;
                        };
                        let wall = map[o] > h + climb;
                        if is_unknown(c) || is_unknown(o) || !wall {
                            continue;
                        }
                        // Distance from c's centre to o's nearest point.
                        let gap = |d: i32| ((d.abs() as f64) - 0.5).max(0.0) * res;
                        if gap(dr).hypot(gap(dc)) < r {
                            *flag = true;
                            break 'cell;
                        }
                    }
                }
            }
        }
        let is_inflated = |c: Cell| inflated[c.row * cols + c.col] && c != goal;
        let allow_unknown = self.params.planner.allow_unknown;
        // Unknown cells a high step into stalled: entered by no step.
        let mut refused = vec![false; map.len()];
        for &g in &self.refused {
            if let Some(c) = window_cell(origin, g, rows, cols) {
                let i = c.row * cols + c.col;
                refused[i] = unknown[i];
            }
        }
        let is_refused = |c: Cell| refused[c.row * cols + c.col] && c != goal;
        // Cells whose 3 x 3 neighbourhood holds an unknown or inflated cell,
        // a failed step or (with enforce) a step beyond the lowest limit.
        let marked: Vec<bool> = (0..map.len())
            .map(|i| {
                let c = map.cell(i);
                (allow_unknown && unknown[i]) || is_inflated(c)
            })
            .collect();
        let mut cells = Vec::new();
        for i in 0..map.len() {
            let c = map.cell(i);
            let h = map[c];
            let mut select =
                !failed.is_empty() && failed.range((c, 0)..=(c, usize::MAX)).next().is_some();
            'near: for dr in -1..=1 {
                for dc in -1..=1 {
                    if select {
                        break 'near;
                    }
                    let Some(o) = c.offset(dr, dc, rows, cols) else {
                        continue;
                    };
                    select = marked[o.row * cols + o.col]
                        || (enforce && (map[o] - h).abs() > lowest + CLIMB_TOLERANCE_M);
                }
            }
            if select {
                cells.push(c);
            }
        }
        if cells.is_empty() {
            return;
        }
        // An unknown cell inside the window with no failed step and no
        // inflated neighbour: only the high step crosses it, whatever the
        // module said. They all share one kernel.
        let interior_unknown = |c: Cell| -> Option<u64> {
            let inside = c.row >= 1 && c.col >= 1 && c.row + 1 < rows && c.col + 1 < cols;
            if !(allow_unknown && inside && is_unknown(c)) {
                return None;
            }
            if !failed.is_empty() && failed.range((c, 0)..=(c, usize::MAX)).next().is_some() {
                return None;
            }
            let clear = (-1..=1).all(|dr| {
                (-1..=1).all(|dc| {
                    c.offset(dr, dc, rows, cols)
                        .is_some_and(|o| !is_inflated(o) && !is_refused(o))
                })
            });
            clear.then_some(0)
        };
        kernels.override_outcomes_keyed(&cells, interior_unknown, |c, a| {
            if failed.contains(&(c, a)) {
                return Some(None);
            }
            let act = actions.actions.get(a)?;
            let to = c.offset(act.drow, act.dcol, rows, cols)?;
            if is_inflated(to) || is_refused(to) {
                return Some(None);
            }
            let within = (map[to] - map[c]).abs() <= act.max_climb_m + CLIMB_TOLERANCE_M;
            if self.params.planner.allow_unknown && (is_unknown(c) || is_unknown(to)) {
                let guess = drops.get(to.row * cols + to.col).copied();
                let off_ledge = !is_unknown(c)
                    && guess.is_some_and(|g| steps_off_ledge(map[c], g, act.max_climb_m));
                if off_ledge {
                    Some(None)
                } else if act.gait == Some(high) {
                    Some(Some((act.drow, act.dcol)))
                } else {
                    Some(None)
                }
            } else if enforce && !within {
                Some(None)
            } else {
                None
            }
        });
    }

    /// While the robot walks a plan: if its base has not moved
    /// [`STALL_PROGRESS_M`] for `planner.stall_timeout_s`, the first steps
    /// it was commanded meanwhile for a tripod cycle or more (or, if none
    /// was, the longest commanded; cell and action, and the same direction
    /// with every gait that clears no more) are marked failing and the next
    /// step replans. Every step of the window is blamed, not only the last:
    /// a robot standing on a cell boundary flips between two cells' steps
    /// as odometry noise moves it across, and neither may ever be commanded
    /// for the whole timeout.
    fn check_stall(&mut self, now_ns: u64) {
        let timeout = self.params.planner.stall_timeout_s;
        if timeout <= 0.0
            || !(self.state == StatusMsg::FOLLOWING || self.state == StatusMsg::GOAL_CLIPPED)
        {
            self.walking = None;
            return;
        }
        let Some(plan) = self.plan.as_ref() else {
            self.walking = None;
            return;
        };
        let (Some(&cell), Some(&action)) = (plan.path_cells.first(), plan.path_actions.first())
        else {
            self.walking = None;
            return;
        };
        let Some((_, robot)) = self.odom.latest() else {
            return;
        };
        let v = robot.translation.vector;
        let at = (v.x, v.y);
        let walking = match self.walking.as_mut() {
            Some(w) if (at.0 - w.anchor.0).hypot(at.1 - w.anchor.1) < STALL_PROGRESS_M => w,
            _ => {
                // Progress (or a first plan): a new window from here.
                self.walking = Some(Walking {
                    since_ns: now_ns,
                    last_ns: now_ns,
                    anchor: at,
                    tried: Vec::new(),
                });
                return;
            }
        };
        let dt = now_ns.saturating_sub(walking.last_ns);
        walking.last_ns = now_ns;
        // The step commanded since the last odometry: the plan's first,
        // whichever cell odometry now puts the robot in.
        let global = global_cell(plan.origin, cell);
        // What a stall on it would prove, from the plan commanding it now.
        let (rows, cols) = (plan.map.rows(), plan.map.cols());
        let target = self
            .actions
            .actions
            .get(action)
            .and_then(|act| Some((act, cell.offset(act.drow, act.dcol, rows, cols)?)));
        let to_global = |t: Cell| global_cell(plan.origin, t);
        // The map said the step was within the gait's limit: a stall on it
        // proves the map wrong about the target.
        let disproves = target.and_then(|(act, t)| {
            stall_disproves_target(&plan.map, &plan.unknown, cell, t, act.max_climb_m)
                .then(|| to_global(t))
        });
        // An unseen target: a stall on the high step into it refuses it.
        let unknown_target =
            target.and_then(|(_, t)| plan.unknown[plan.map.index(t)].then(|| to_global(t)));
        match walking
            .tried
            .iter_mut()
            .find(|t| t.from == global && t.action == action)
        {
            Some(t) => {
                t.commanded_ns += dt;
                t.disproves = disproves;
                t.unknown_target = unknown_target;
            }
            None => walking.tried.push(TriedStep {
                from: global,
                action,
                commanded_ns: dt,
                disproves,
                unknown_target,
            }),
        }
        if (now_ns.saturating_sub(walking.since_ns) as f64) < timeout * 1e9 {
            return;
        }
        // Steps commanded for a tripod cycle or more; if the first step
        // changed so often that none was, the longest commanded.
        let longest = walking
            .tried
            .iter()
            .map(|t| t.commanded_ns)
            .max()
            .unwrap_or(0);
        let cycle_ns = ((self.params.gaits.cycle_s * 1e9) as u64).min(longest);
        let tried = std::mem::take(&mut walking.tried);
        self.walking = None;
        let mut blamed = false;
        for step in tried
            .iter()
            .filter(|t| t.commanded_ns > 0 && t.commanded_ns >= cycle_ns)
        {
            blamed = true;
            // A gait that clears no more than the one that stalled cannot
            // make that step either.
            if let Some(stalled) = self.actions.actions.get(step.action) {
                for (a, other) in self.actions.actions.iter().enumerate() {
                    if other.drow == stalled.drow
                        && other.dcol == stalled.dcol
                        && other.max_climb_m <= stalled.max_climb_m
                    {
                        self.failed.insert((step.from, a));
                    }
                }
            }
            self.failed.insert((step.from, step.action));
            if self.params.planner.distrust_after_stalls > 0 {
                if let Some(g) = step.disproves {
                    *self.disproved.entry(g).or_insert(0) += 1;
                }
            }
            if self.params.planner.refuse_unknown_after_stall {
                if let Some(g) = step.unknown_target {
                    self.refused.insert(g);
                }
            }
            self.counters.stalls += 1;
        }
        if blamed {
            self.dirty = true;
            // Replan now, whatever the period.
            if let Some(p) = self.plan.as_mut() {
                p.planned_ns = 0;
            }
        }
    }

    /// The robot moved to another cell: follow the existing policy from it.
    fn follow(&mut self, now_ns: u64, robot: &Isometry3<f64>, out: &mut Vec<Output>) {
        let (Some(grid), Some(plan)) = (self.grid.as_ref(), self.plan.as_ref()) else {
            return;
        };
        if grid.origin() != plan.origin {
            self.dirty = true; // the window moved: the next step replans
            return;
        }
        let v = robot.translation.vector;
        let Some(cell) = grid.cell_of(v.x, v.y) else {
            return;
        };
        if plan.path_cells.first() == Some(&cell) {
            return;
        }
        let rolled = if plan.kernels.is_state(cell) {
            hexnav_core::path::rollout(&plan.kernels, &plan.value_map, cell, plan.goal_cell).ok()
        } else {
            None
        };
        match (rolled, self.plan.take()) {
            (Some(path), Some(mut plan)) => {
                plan.path_cells = path.cells;
                plan.path_actions = path.actions;
                self.counters.follows += 1;
                self.publish_plan(now_ns, &plan, robot, 0.0, 0, false, out);
                self.plan = Some(plan);
            }
            (_, plan) => {
                self.plan = plan;
                self.dirty = true; // off the policy: replan on the next step
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn publish_plan(
        &mut self,
        now_ns: u64,
        plan: &CurrentPlan,
        robot: &Isometry3<f64>,
        planning_ms: f32,
        iterations: u32,
        with_map: bool,
        out: &mut Vec<Output>,
    ) {
        let Some(grid) = self.grid.as_ref() else {
            return;
        };
        let header = self.header(now_ns);
        let res = grid.resolution();
        let poses: Vec<Pose> = plan
            .path_cells
            .iter()
            .enumerate()
            .map(|(i, &c)| {
                let (x, y) = grid.cell_centre(c);
                let a = plan
                    .path_actions
                    .get(i)
                    .or(plan.path_actions.last())
                    .copied()
                    .unwrap_or(0);
                let z = plan.map[c];
                let iso = Isometry3::new(
                    nalgebra::Vector3::new(x, y, if z.is_finite() { z as f64 } else { 0.0 }),
                    nalgebra::Vector3::z() * gait::direction_yaw(a % 8),
                );
                pose_from_isometry(&iso)
            })
            .collect();
        let mut commands = gait::commands(&plan.path_actions, &self.params.gaits, res, yaw(robot));
        // The first command walks from where the base is to the centre of
        // its last cell, so the robot does not drift off the cell centres
        // the plan assumes (as a path tracker would).
        if let Some(first) = commands.first_mut() {
            let run = plan
                .path_actions
                .iter()
                .take_while(|&&a| Some(a) == plan.path_actions.first().copied())
                .count();
            if let Some(&end) = plan.path_cells.get(run) {
                let (x, y) = grid.cell_centre(end);
                let v = robot.translation.vector;
                let (dx, dy) = (x - v.x, y - v.y);
                let distance = dx.hypot(dy);
                let step = first.step_length_m as f64;
                if distance > 1e-3 && step > 0.0 {
                    first.direction_in_body_rad =
                        gait::wrap_angle(dy.atan2(dx) - yaw(robot)) as f32;
                    first.distance_m = distance as f32;
                    first.cycles = (distance / step - 1e-9).ceil().max(1.0) as u32;
                }
            }
        }
        out.push(Output::Path(Path {
            header: header.clone(),
            poses: poses
                .iter()
                .map(|p| PoseStamped {
                    header: header.clone(),
                    pose: *p,
                })
                .collect(),
        }));
        out.push(Output::GaitPlan(GaitPlan {
            header,
            commands,
            poses,
        }));
        if with_map {
            out.push(Output::HeightMap(self.grid_map(
                now_ns,
                &plan.map,
                &plan.unknown,
                Some((&plan.value_map, plan.goal_cell)),
            )));
        }
        self.last_reason = plan.note.clone();
        let status = self.status(
            now_ns,
            plan.note.clone(),
            planning_ms,
            iterations,
            Some((&plan.path_cells, &plan.path_actions)),
        );
        out.push(Output::Status(status));
    }

    /// The window as a grid_map message: layers `elevation` (the planning
    /// map's height, NaN where `unknown`), `count` (points) and `value` (V, NaN where no way to
    /// the goal), in grid_map's storage order (column-major, index (0, 0) at
    /// the +x +y corner).
    fn grid_map(
        &self,
        now_ns: u64,
        map: &HeightMap,
        unknown: &[bool],
        values: Option<(&ValueMap, Cell)>,
    ) -> GridMap {
        let Some(grid) = self.grid.as_ref() else {
            return GridMap::default();
        };
        let n = grid.size();
        let (cx, cy) = grid.centre();
        let counts = grid.counts();
        let layer = |f: &dyn Fn(Cell) -> f32| {
            let mut data = Vec::with_capacity(n * n);
            // grid_map index (i, j): i along -x, j along -y; column-major.
            for j in 0..n {
                for i in 0..n {
                    data.push(f(Cell::new(n - 1 - j, n - 1 - i)));
                }
            }
            Float32MultiArray {
                layout: MultiArrayLayout {
                    dim: vec![
                        MultiArrayDimension {
                            label: "column_index".into(),
                            size: n as u32,
                            stride: (n * n) as u32,
                        },
                        MultiArrayDimension {
                            label: "row_index".into(),
                            size: n as u32,
                            stride: n as u32,
                        },
                    ],
                    data_offset: 0,
                },
                data,
            }
        };
        let elevation = layer(&|c| {
            if unknown[c.row * map.cols() + c.col] {
                f32::NAN
            } else {
                map[c]
            }
        });
        let count = layer(&|c| counts[c] as f32);
        let value = layer(&|c| match values {
            Some((v, goal)) if v.reaches_goal(c) || c == goal => v.values[c],
            _ => f32::NAN,
        });
        let mut pose = Pose::default();
        pose.position.x = cx;
        pose.position.y = cy;
        pose.orientation = Quaternion::identity();
        GridMap {
            header: self.header(now_ns),
            info: GridMapInfo {
                resolution: grid.resolution(),
                length_x: n as f64 * grid.resolution(),
                length_y: n as f64 * grid.resolution(),
                pose,
            },
            layers: vec!["elevation".into(), "count".into(), "value".into()],
            basic_layers: vec!["elevation".into()],
            data: vec![elevation, count, value],
            outer_start_index: 0,
            inner_start_index: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexnav_core::grid::Grid;

    /// The robot's own cell: a lidar height further from the ground under
    /// the base than the highest step climbs is replaced by that ground; a
    /// nearer one (a kerb the base straddles) is kept.
    #[test]
    fn the_robots_cell_stands_at_the_ground_under_it_when_the_map_is_far_off() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("params/capability-hexapod.safetensors");
        let model = CapabilityModel::from_safetensors(&std::fs::read(path).unwrap()).unwrap();
        let mut nav = Navigator::new(Params::default(), model).unwrap();
        let robot = isometry_from_xyz_rpy([0.1, 0.1, 0.15], [0.0, 0.0, 0.0]);
        let mut odom = Odometry::default();
        odom.header.frame_id = "odom".into();
        odom.child_frame_id = "base_link".into();
        odom.pose.pose = pose_from_isometry(&robot);
        nav.handle(1_000_000_000, Input::Odometry(&odom));
        let n = nav.grid().expect("a grid from odometry").size();
        let cell = nav.grid().unwrap().cell_of(0.1, 0.1).unwrap();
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
