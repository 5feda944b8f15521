//! What the closed loop takes and gives: the simulation's parameters, why
//! a run cannot start, the stamped messages of a run, how it ended and its
//! summary.

use serde::{Deserialize, Serialize};

use crate::hexapod::{HexapodParams, HexapodStats};
use crate::lidar::{LidarModel, RaycastMethod};
use hexnav_msgs::geometry_msgs::PoseStamped;
use hexnav_msgs::nav_msgs::Odometry;
use hexnav_msgs::sensor_msgs::{JointState, PointCloud2};
use hexnav_msgs::std_msgs::Float32MultiArray;
use hexnav_msgs::tf2_msgs::TFMessage;
use hexnav_nav::navigator::{Input, Output};

/// Everything the simulation adds to the Navigator's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimParams {
    /// The robot.
    pub hexapod: HexapodParams,
    /// The lidar.
    pub lidar: LidarModel,
    /// Odometry (and /tf, ground truth) rate [Hz].
    pub odom_rate_hz: f64,
    /// Odometry position drift, standard deviation per metre walked [m/m].
    pub drift_per_m: f64,
    /// Odometry heading drift, standard deviation per metre walked [rad/m].
    pub yaw_drift_per_m: f64,
    /// Odometry position noise per message, standard deviation [m].
    pub odom_noise_m: f64,
    /// End a run this long after the Navigator last said "no path" with
    /// nothing else since [s].
    pub no_path_timeout_s: f64,
    /// How rays are cast (`dda`, the fast exact march, or `parry`, the
    /// reference).
    pub raycast: RaycastMethod,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            hexapod: HexapodParams::default(),
            lidar: LidarModel::default(),
            odom_rate_hz: 50.0,
            drift_per_m: 0.005,
            yaw_drift_per_m: 0.002,
            odom_noise_m: 0.002,
            no_path_timeout_s: 5.0,
            raycast: RaycastMethod::Dda,
        }
    }
}

/// One message of the run.
#[derive(Debug, Clone)]
pub enum SimMessage {
    /// `/points` (lidar frame).
    Cloud(PointCloud2),
    /// `/odom`.
    Odometry(Box<Odometry>),
    /// `/tf`: odom -> base_link.
    Tf(TFMessage),
    /// `/tf_static`: base_link -> lidar.
    TfStatic(TFMessage),
    /// `/goal_pose`.
    Goal(PoseStamped),
    /// `/sim/ground_truth`: world -> base_link.
    GroundTruth(Box<Odometry>),
    /// `/joint_states` (the physics world's robot).
    JointState(Box<JointState>),
    /// `/sim/foot_contacts`: 1 for each foot standing on the ground, 0 in
    /// the air (legs fl ml rl fr mr rr; the physics world's robot).
    FootContacts(Float32MultiArray),
    /// Something the Navigator published.
    Nav(Output),
}

impl SimMessage {
    /// The message as the Navigator's input (the ground truth, joint
    /// states and the Navigator's own outputs are not inputs).
    pub fn input(&self) -> Option<Input<'_>> {
        match self {
            SimMessage::Cloud(cloud) => Some(Input::Cloud(cloud)),
            SimMessage::Odometry(odom) => Some(Input::Odometry(odom)),
            SimMessage::Tf(tf) => Some(Input::Transforms {
                msg: tf,
                is_static: false,
            }),
            SimMessage::TfStatic(tf) => Some(Input::Transforms {
                msg: tf,
                is_static: true,
            }),
            SimMessage::Goal(goal) => Some(Input::Goal(goal)),
            SimMessage::GroundTruth(_)
            | SimMessage::JointState(_)
            | SimMessage::FootContacts(_)
            | SimMessage::Nav(_) => None,
        }
    }
}

/// A message and its bag log time.
#[derive(Debug, Clone)]
pub struct Stamped {
    /// Log time [ns].
    pub log_time_ns: u64,
    /// The message.
    pub message: SimMessage,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The Navigator reported the goal reached.
    Reached,
    /// The time limit passed first.
    TimeLimit,
    /// The Navigator found no path for `no_path_timeout_s`.
    NoPath,
}

/// What a run did.
#[derive(Debug, Clone, Serialize)]
pub struct SimSummary {
    /// The world.
    pub world: String,
    /// The seed.
    pub seed: u64,
    /// How it ended (`None` while running).
    pub outcome: Option<Outcome>,
    /// True if the goal was reached.
    pub reached: bool,
    /// Simulated time [s].
    pub sim_time_s: f64,
    /// The world's time limit [s].
    pub time_limit_s: f64,
    /// True distance from the goal at the end [m].
    pub distance_to_goal_m: f64,
    /// The robot's totals (distance walked, cycles, stalls, slips).
    pub robot: HexapodStats,
    /// Plans computed.
    pub replans: usize,
    /// Path updates from the policy as the robot moved.
    pub follows: usize,
    /// Clouds fused.
    pub clouds: usize,
    /// The Navigator's last status reason.
    pub final_reason: String,
    /// The Navigator's last state.
    pub final_state: String,
    /// Tripod cycles of the best path under the true dynamics.
    pub optimal_cycles: Option<f64>,
}

/// The block world's robot, described to the Navigator: a point on the
/// planner's grid, whose moves are the grid's own (no legs past its cell),
/// so it plans with the inflation its 0.6 m gaps were built for (0.28 m)
/// and walks each move with its own gait in the cell it is in. The
/// physics hexapod is the parameters' default robot (0.4 m, its feet's
/// reach 0.45 m, a 6 cm hysteresis on its cell).
pub fn describe_block_robot(nav: &mut hexnav_nav::params::Params) {
    nav.planner.inflation_m = BLOCK_ROBOT.inflation_m;
    nav.gaits.foot_reach_m = BLOCK_ROBOT.foot_reach_m;
    nav.planner.cell_hysteresis_m = BLOCK_ROBOT.cell_hysteresis_m;
    nav.planner.inflate_drops = BLOCK_ROBOT.inflate_drops;
}

/// [`describe_block_robot`]'s values.
pub struct BlockRobot {
    /// `planner.inflation_m` [m].
    pub inflation_m: f64,
    /// `gaits.foot_reach_m` [m].
    pub foot_reach_m: f64,
    /// `planner.cell_hysteresis_m` [m].
    pub cell_hysteresis_m: f64,
    /// `planner.inflate_drops`.
    pub inflate_drops: bool,
}

/// The block world's robot.
pub const BLOCK_ROBOT: BlockRobot = BlockRobot {
    inflation_m: 0.28,
    foot_reach_m: 0.0,
    cell_hysteresis_m: 0.0,
    inflate_drops: false,
};

/// The Navigator's default parameters for the block world's robot.
pub fn block_robot_params() -> hexnav_nav::params::Params {
    let mut p = hexnav_nav::params::Params::default();
    describe_block_robot(&mut p);
    p
}
