//! The node's parameters: one typed struct with its defaults in one place,
//! read from a ROS 2 parameter file (`hexnav: ros__parameters: ...`) and
//! checked by [`Params::validate`].
//!
//! `params/hexnav.yaml` holds every key with its default and unit; a file may
//! give any subset (missing keys keep their defaults, unknown keys are an
//! error, so a typo is never silently ignored).

use crate::NavError;
use serde::{Deserialize, Serialize};

/// Topic names (relative names are resolved against the node's namespace by
/// the live node; replay uses them as written).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Topics {
    /// Lidar point cloud (sensor_msgs/PointCloud2).
    pub points: String,
    /// Odometry (nav_msgs/Odometry).
    pub odom: String,
    /// Goal pose (geometry_msgs/PoseStamped, RViz "2D Goal Pose").
    pub goal: String,
    /// Transforms (tf2_msgs/TFMessage).
    pub tf: String,
    /// Static transforms (tf2_msgs/TFMessage).
    pub tf_static: String,
    /// Planned path (nav_msgs/Path).
    pub path: String,
    /// Triangle-gait commands (hexnav_msgs/GaitPlan).
    pub gait_plan: String,
    /// Height and value map (grid_map_msgs/GridMap).
    pub height_map: String,
    /// Navigator status (hexnav_msgs/NavigatorStatus).
    pub status: String,
    /// Velocity commands from the first gait command (geometry_msgs/Twist),
    /// for gait controllers that take velocities; empty = not published.
    pub cmd_vel: String,
}

impl Topics {
    /// The names as node `hexnav` in namespace `/` resolves them (`points`
    /// -> `/points`, `~/path` -> `/hexnav/path`): the topics of a bag that
    /// replay reads and the simulator records. The names are valid after
    /// [`Params::validate`].
    pub fn in_root_namespace(&self) -> Topics {
        self.map_names(|n| crate::names::resolve(n, "/", "hexnav"))
            .unwrap_or_else(|_| self.clone())
    }

    /// Every topic name mapped through `f` (a name resolution), the empty
    /// `cmd_vel` (off) kept empty.
    pub fn map_names<E>(&self, f: impl Fn(&str) -> Result<String, E>) -> Result<Topics, E> {
        Ok(Topics {
            points: f(&self.points)?,
            odom: f(&self.odom)?,
            goal: f(&self.goal)?,
            tf: f(&self.tf)?,
            tf_static: f(&self.tf_static)?,
            path: f(&self.path)?,
            gait_plan: f(&self.gait_plan)?,
            height_map: f(&self.height_map)?,
            status: f(&self.status)?,
            cmd_vel: if self.cmd_vel.is_empty() {
                String::new()
            } else {
                f(&self.cmd_vel)?
            },
        })
    }
}

impl Default for Topics {
    fn default() -> Self {
        Self {
            points: "points".into(),
            odom: "odom".into(),
            goal: "goal_pose".into(),
            tf: "/tf".into(),
            tf_static: "/tf_static".into(),
            path: "~/path".into(),
            gait_plan: "~/gait_plan".into(),
            height_map: "~/height_map".into(),
            status: "~/status".into(),
            cmd_vel: String::new(),
        }
    }
}

/// Coordinate frames (REP-105).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Frames {
    /// The world-fixed frame the grid and plans live in.
    pub odom: String,
    /// The robot body frame.
    pub base: String,
}

impl Default for Frames {
    fn default() -> Self {
        Self {
            odom: "odom".into(),
            base: "base_link".into(),
        }
    }
}

/// The rolling height grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridParams {
    /// Cells along x and y (the window is square) [cells].
    pub size_cells: usize,
    /// Cell edge [m].
    pub resolution_m: f64,
    /// Points a cell needs before its height counts as known [points].
    pub min_points: u32,
    /// Temporal fusion: a cell's mean weighs at most this many points, so
    /// newer clouds keep moving it (grid_map-style fusion) [points].
    pub max_fused_points: u32,
    /// The window recentres on the robot once it is this far from the centre [m].
    pub recentre_distance_m: f64,
    /// A cell's height: `mean` of its points (the paper's), or
    /// `visible_max`, its highest point no higher than the lowest lidar
    /// ray that passed over it (steps and walls do not bleed into the
    /// cells beside them).
    pub height_estimate: String,
    /// Cells the base has stood in take their ground from odometry (base z
    /// minus `planner.base_height_m`) instead of the lidar's points: the
    /// lidar barely sees the ground beside the body, and a riser's face
    /// points land in the cell before it.
    pub ground_from_odom: bool,
}

impl Default for GridParams {
    fn default() -> Self {
        Self {
            size_cells: 200,
            resolution_m: 0.2,
            min_points: 1,
            max_fused_points: 64,
            recentre_distance_m: 1.0,
            height_estimate: "visible_max".into(),
            ground_from_odom: true,
        }
    }
}

/// Which lidar points are kept.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Filters {
    /// Points closer to the lidar than this are dropped [m].
    pub min_range_m: f64,
    /// Points farther from the lidar than this are dropped [m].
    pub max_range_m: f64,
    /// The robot's own body, in the base frame: points inside
    /// `[x_min, x_max, y_min, y_max, z_min, z_max]` are dropped [m].
    pub body_box_m: [f64; 6],
    /// Points whose height relative to the base is outside `[low, high]`
    /// are dropped (overhangs, ceilings, deep holes) [m].
    pub height_band_m: [f64; 2],
    /// Clouds of more points than this (`width x height`) are skipped and
    /// counted, not fused: the node's work per cloud stays bounded
    /// [points].
    pub max_cloud_points: u64,
    /// Two consecutive odometry poses farther apart than this are a jump
    /// (a reset to the origin, a relocalisation), not a walk: the height
    /// map, the pose history and the plan are dropped and the robot stops
    /// until the map is rebuilt; 0 = never [m].
    pub odom_jump_m: f64,
}

impl Default for Filters {
    fn default() -> Self {
        Self {
            min_range_m: 0.3,
            max_range_m: 30.0,
            body_box_m: [-0.35, 0.35, -0.3, 0.3, -0.4, 0.3],
            height_band_m: [-3.0, 1.5],
            max_cloud_points: 1_000_000,
            odom_jump_m: 1.0,
        }
    }
}

/// The CIN planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerParams {
    /// What turns the planning map into a plan: `cin` (the capability
    /// module's kernels and value iteration), `rule` (exact kernels of the
    /// rule `|dh| <= the gait's climb limit` on the map, no module, value
    /// iteration), `costmap` (a Nav2-style classical planner: the
    /// traversability filters of [`CostmapParams`] and Dijkstra over their
    /// cost, as NavFn plans). The kernel layers apply to all three.
    pub kind: String,
    /// Capability weights (safetensors), relative to the working directory;
    /// the default names the weights built into the `hexnav` binary, used
    /// when no file of that name is there.
    pub weights: String,
    /// Value-iteration sweep cap K [sweeps].
    pub max_sweeps: usize,
    /// Early stop once no value changes by more than this [value units].
    pub epsilon: f64,
    /// Discount (1.0: undiscounted; see the README on f32 and gamma < 1).
    pub gamma: f64,
    /// Reward at the goal, r_p.
    pub goal_reward: f64,
    /// Living cost per tripod cycle, r_n (negative).
    pub living_cost: f64,
    /// Drop kernel probabilities below this [probability].
    pub prune_below: f64,
    /// Average the capability module over the square's 8 symmetries:
    /// `off`, `uncertain` (only patches with an uncertain outcome) or `all`
    /// (8x the network time on new patches).
    pub symmetrise: String,
    /// Replan at most this often while data arrives; 0 = on every cloud [s].
    pub replan_period_s: f64,
    /// The goal counts as reached within this horizontal distance [m].
    pub goal_tolerance_m: f64,
    /// Heights are rounded to this before planning, as the capability
    /// module was trained (also makes unchanged patches hit the cache) [m].
    pub height_quantum_m: f64,
    /// Unknown cells within this of the robot are planned over at the
    /// height of the ground under it (as elevation_mapping initialises the
    /// area around a legged robot's feet): a lidar cannot see the ground
    /// close around itself, nor round a corner until it is there.
    /// 0 = plan over seen cells only [m].
    pub fill_unknown_m: f64,
    /// Height of the base frame above the ground under the feet [m].
    pub base_height_m: f64,
    /// Then unknown cells within this of known ground are planned over at
    /// the lowest known height next to them, layer by layer (the gaps
    /// between a sparse lidar's rings; walls do not spread into them).
    /// 0 = off [m].
    pub inpaint_m: f64,
    /// Plan over the cells still unknown after that as rough ground only
    /// the highest step crosses (slow but sure, as Nav2's `allow_unknown`
    /// plans through unknown space): a 16-beam lidar sees little far ahead
    /// and nothing of a step down until past it; the plan corrects itself
    /// as the cells are seen.
    pub allow_unknown: bool,
    /// With `allow_unknown`: a stall on the high step into an unknown cell
    /// refuses that cell to every step while it stays unknown (not only to
    /// the step that stalled), as a stall on seen ground distrusts its
    /// height: unseen ground the high step cannot enter from one side is
    /// most often a slope or a drop the body does not fit on from any.
    pub refuse_unknown_after_stall: bool,
    /// With `allow_unknown`: each unknown cell within this of a cell where
    /// a step stalled, and of ground the robot can reach through seen
    /// cells (moves within the highest step), is estimated at the lowest
    /// such ground, and a step from a known cell down into it by more
    /// than the gait's climb limit never succeeds (the unseen foot of a
    /// ledge the robot stands on, in the lidar's blind ring). The cell
    /// stays unknown otherwise: climbs into it and its neighbours' walls
    /// are not judged by the guess, and walls never spread into it.
    /// 0 = off [m].
    pub drop_estimate_m: f64,
    /// A move the planning map shows beyond its gait's climb limit never
    /// succeeds, whatever the capability module predicts: a safety net for
    /// the module's errors within a few centimetres of a limit.
    pub enforce_climb_limits: bool,
    /// A robot whose base has not moved 5 cm in this long while walking its
    /// plan has stalled (a step beyond its gait, or a body that did not
    /// fit): every first step it was commanded meanwhile for a tripod cycle
    /// or more is marked as failing at its cell, with the same direction's
    /// weaker gaits, and the Navigator replans without them (like Nav2's
    /// progress checker). 0 = never [s].
    pub stall_timeout_s: f64,
    /// The path's first cell stays the robot's cell while the base is
    /// within this distance outside it in a cell off the path, so that a
    /// base swaying across a cell border does not flip the plan between
    /// two cells' paths at every odometry message (a Schmitt trigger on
    /// the start cell; progress into the path's next cells is taken at
    /// once). 0 = the cell the base is in [m].
    pub cell_hysteresis_m: f64,
    /// A stall on a step whose cells the planning map shows within the
    /// gait's climb limit of each other proves the map wrong there; after
    /// this many such stalls into a cell, its lidar height is not trusted
    /// (it is planned as unknown until the robot stands in it). Odometry
    /// drift smears a ledge's top over the cell beyond its edge, which the
    /// ledge's own shadow keeps the lidar from correcting; one stall may
    /// also be the body or a slip. 0 = never [stalls].
    pub distrust_after_stalls: u32,
    /// When no path is left and stalls have marked steps failing (or cells
    /// distrusted or refused), forget them all and plan again, once per replan (as
    /// Nav2's recovery clears its costmap): a step that failed on a foot's
    /// placement may be the robot's only way out [bool].
    pub forget_stalls_on_no_path: bool,
    /// Cells whose centre is within this of a wall (a cell more than the
    /// highest step above them) cannot be entered: the body needs room, as
    /// Nav2's inflation layer keeps it [m].
    pub inflation_m: f64,
    /// Inflation closes the cells near a drop too (a cell more than the
    /// highest step below): the feet reach past the body's cell, and one
    /// set over a ditch's edge goes down it [bool].
    pub inflate_drops: bool,
    /// Cells steeper than this cannot be entered: the slope of a cell is
    /// taken along each axis as the gentler of its two one-sided height
    /// differences to its known neighbours (a riser on one side is a step,
    /// not a slope; on a ramp both sides agree), as the evaluation's
    /// reference path takes it. The physics robot's slope sweep puts its
    /// limit at 25 deg. 0 = off [deg].
    pub max_slope_deg: f64,
    /// The robot's own cell stands at the ground under the base (from
    /// odometry) when the map puts it farther from that than the highest
    /// step climbs: the lidar sees little of the ground under the body.
    pub reset_start_ground: bool,
    /// With `allow_unknown`: the capability module reads the unknown cells
    /// of a patch as level with its centre (else as the planning map fills
    /// them) [bool].
    pub unknown_reads_level: bool,
}

impl Default for PlannerParams {
    fn default() -> Self {
        Self {
            kind: "cin".into(),
            weights: "params/capability-hexapod.safetensors".into(),
            max_sweeps: 100_000,
            epsilon: 1e-3,
            gamma: 1.0,
            goal_reward: 10.0,
            living_cost: -0.5,
            prune_below: 0.02,
            symmetrise: "off".into(),
            replan_period_s: 1.0,
            goal_tolerance_m: 0.3,
            height_quantum_m: 0.01,
            fill_unknown_m: 0.0,
            base_height_m: 0.15,
            inpaint_m: 0.0,
            allow_unknown: true,
            refuse_unknown_after_stall: true,
            drop_estimate_m: 0.8,
            enforce_climb_limits: true,
            stall_timeout_s: 1.5,
            cell_hysteresis_m: 0.0,
            distrust_after_stalls: 1,
            forget_stalls_on_no_path: true,
            inflation_m: 0.28,
            inflate_drops: false,
            max_slope_deg: 0.0,
            reset_start_ground: true,
            unknown_reads_level: true,
        }
    }
}

/// The classical baseline's traversability map (`planner.kind: costmap`),
/// as elevation_mapping's traversability filters build one: each known
/// cell's slope and roughness from a plane fitted to the cells within
/// `window_radius_m`, and its step (the largest height difference to them).
/// A cell past any critical value cannot be entered; otherwise its
/// traversability is `1 - sum(weight * value / critical)`, and a move into
/// it costs its tripod cycles times `1 + cost_scale * (1 - traversability)`.
/// The critical values were chosen on the physics world's train seeds
/// (README, "Planners side by side").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CostmapParams {
    /// The filters' window around a cell [m].
    pub window_radius_m: f64,
    /// Slope beyond which a cell cannot be entered [rad].
    pub critical_slope_rad: f64,
    /// Step beyond which a cell cannot be entered [m].
    pub critical_step_m: f64,
    /// Roughness (residual RMS of the plane) beyond which a cell cannot
    /// be entered [m].
    pub critical_roughness_m: f64,
    /// The filters' weights: slope, step, roughness [1].
    pub weights: [f64; 3],
    /// How much a move into the least traversable cell costs over one
    /// into flat ground [1].
    pub cost_scale: f64,
    /// Traversability of unknown cells planned over (`allow_unknown`) [1].
    pub unknown_traversability: f64,
}

impl Default for CostmapParams {
    fn default() -> Self {
        Self {
            window_radius_m: 0.3,
            critical_slope_rad: 0.7,
            critical_step_m: 0.4,
            critical_roughness_m: 0.15,
            weights: [0.2, 0.6, 0.2],
            cost_scale: 2.0,
            unknown_traversability: 0.5,
        }
    }
}

/// When inputs count as stale.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Timeouts {
    /// Odometry older than this (behind the newest input) stops the robot [s].
    pub odom_s: f64,
    /// No cloud for this long stops the robot [s].
    pub cloud_s: f64,
    /// The live node's watchdog: a batch of inputs (a plan) running longer
    /// than this publishes a stop and its plan is given up [s].
    pub plan_s: f64,
    /// A cloud whose stamp is this far behind the clock is too old to plan
    /// on: it is skipped and counted (a delayed link; with `cloud_s` the
    /// robot stops); 0 = no check (a recording played on wall time) [s].
    pub cloud_age_s: f64,
}

impl Default for Timeouts {
    fn default() -> Self {
        Self {
            odom_s: 0.5,
            cloud_s: 1.0,
            plan_s: 2.0,
            cloud_age_s: 1.0,
        }
    }
}

/// The triangle gaits, one entry per gait, in the order the capability
/// weights use (index = `GaitCommand.gait`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GaitTable {
    /// Horizontal distance per tripod cycle [m].
    pub step_length_m: Vec<f64>,
    /// Foot lift [m].
    pub step_height_m: Vec<f64>,
    /// Body rise per cycle [m].
    pub rise_m: Vec<f64>,
    /// Duration of one tripod cycle [s] (turns a command into a velocity
    /// on `topics.cmd_vel`; a step commanded this long in a stall is blamed
    /// for it).
    pub cycle_s: f64,
    /// How far the feet step ahead of the body's centre along the path
    /// [m]. Each move is walked with the highest-lifting gait of the
    /// moves ahead whose step lies within this reach of the body during
    /// it, so the front feet already lift for a riser the body reaches
    /// only cells later (the path starts at the robot's cell: a riser
    /// already passed is not in it). 0: each move with its own gait.
    pub foot_reach_m: f64,
}

impl Default for GaitTable {
    fn default() -> Self {
        // The paper's gaits (hexnav_core::actions::HEXAPOD_GAITS).
        Self {
            step_length_m: vec![0.1, 0.2, 0.3],
            step_height_m: vec![0.3, 0.2, 0.1],
            rise_m: vec![0.3, 0.2, 0.1],
            cycle_s: 0.5,
            foot_reach_m: 0.0,
        }
    }
}

/// `base_from_lidar` when no transform arrives on `/tf_static` or `/tf`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LidarExtrinsic {
    /// Lidar origin in the base frame [m].
    pub xyz_m: [f64; 3],
    /// Lidar orientation in the base frame: roll, pitch, yaw [rad].
    pub rpy_rad: [f64; 3],
    /// Use `xyz_m` and `rpy_rad` when no transform from the cloud's frame
    /// to the base arrives; off, such a cloud is skipped and counted (a
    /// wrong mounting would put every height off).
    pub from_params: bool,
}

impl Default for LidarExtrinsic {
    fn default() -> Self {
        Self {
            xyz_m: [0.0, 0.0, 0.3],
            rpy_rad: [0.0, 0.0, 0.0],
            from_params: false,
        }
    }
}

/// Every parameter of the node.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Topic names.
    pub topics: Topics,
    /// Frames.
    pub frames: Frames,
    /// The height grid.
    pub grid: GridParams,
    /// Point filters.
    pub filters: Filters,
    /// The planner.
    pub planner: PlannerParams,
    /// The classical baseline's traversability map.
    pub costmap: CostmapParams,
    /// Staleness limits.
    pub timeouts: Timeouts,
    /// The gait table.
    pub gaits: GaitTable,
    /// Fallback lidar mounting.
    pub lidar: LidarExtrinsic,
}

mod ros_file;
mod validate;

use validate::invalid;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_file_is_the_defaults() {
        let text = include_str!("../../../../params/hexnav.yaml");
        assert_eq!(
            Params::from_ros_yaml(text, "hexnav").unwrap(),
            Params::default()
        );
    }

    #[test]
    fn partial_file_overrides_and_wildcard_applies() {
        let text = "/**:\n  ros__parameters:\n    grid:\n      size_cells: 100\nhexnav:\n  ros__parameters:\n    planner:\n      gamma: 0.99\n";
        let p = Params::from_ros_yaml(text, "hexnav").unwrap();
        assert_eq!(p.grid.size_cells, 100);
        assert_eq!(p.planner.gamma, 0.99);
        assert_eq!(p.grid.resolution_m, 0.2);
    }

    #[test]
    fn bad_values_are_refused_with_the_parameter_name() {
        for (yaml, name) in [
            ("grid: {resolution_m: -1}", "grid.resolution_m"),
            ("planner: {gamma: 1.5}", "planner.gamma"),
            ("planner: {living_cost: 0.5}", "planner.living_cost"),
            (
                "planner: {drop_estimate_m: -0.2}",
                "planner.drop_estimate_m",
            ),
            ("topics: {points: 'a b'}", "topics.points"),
            ("filters: {min_range_m: 40}", "filters.min_range_m"),
            (
                "gaits: {step_length_m: [0.1], step_height_m: [0.3, 0.2], rise_m: [0.3]}",
                "gaits",
            ),
            // Upper bounds: a huge value would allocate or loop without end.
            (
                "grid: {max_fused_points: 4294967295}",
                "grid.max_fused_points",
            ),
            ("planner: {inflation_m: 2.5}", "planner.inflation_m"),
            ("planner: {fill_unknown_m: 41}", "planner.fill_unknown_m"),
            ("planner: {max_slope_deg: 91}", "planner.max_slope_deg"),
            ("planner: {max_sweeps: 100000000}", "planner.max_sweeps"),
            ("timeouts: {odom_s: 1e300}", "timeouts.odom_s"),
            ("lidar: {xyz_m: [0, 0, 1e9]}", "lidar"),
            ("gaits: {foot_reach_m: 1e9}", "gaits.foot_reach_m"),
        ] {
            let text = format!("hexnav:\n  ros__parameters: {{{yaml}}}\n");
            match Params::from_ros_yaml(&text, "hexnav") {
                Err(NavError::InvalidParam { name: n, .. }) => assert_eq!(n, name, "{yaml}"),
                other => panic!("{yaml}: {other:?}"),
            }
        }
        let over = Params::from_ros_yaml_with(
            "hexnav:\n  ros__parameters: {}\n",
            "hexnav",
            &[
                ("grid.size_cells".into(), "64".into()),
                ("topics.points".into(), "/velodyne_points".into()),
            ],
        )
        .unwrap();
        assert_eq!(
            (over.grid.size_cells, over.topics.points.as_str()),
            (64, "/velodyne_points")
        );
        assert!(Params::from_ros_yaml_with(
            "hexnav:\n  ros__parameters: {}\n",
            "hexnav",
            &[("grid.size_cell".into(), "64".into())]
        )
        .is_err());
        let typo = "hexnav:\n  ros__parameters:\n    grid: {size_cell: 3}\n";
        assert!(matches!(
            Params::from_ros_yaml(typo, "hexnav"),
            Err(NavError::ParamFile(_))
        ));
        assert!(matches!(
            Params::from_ros_yaml("other:\n  ros__parameters: {}\n", "hexnav"),
            Err(NavError::NoNodeBlock { .. })
        ));
    }
}
