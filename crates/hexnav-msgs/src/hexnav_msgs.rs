//! `hexnav_msgs`: hexnav's own messages. The definitions are the `.msg` files
//! in the crate's `msg/` folder, included verbatim; `tests/msgs.rs` holds the
//! structs here to them field by field.

use serde::{Deserialize, Serialize};

use super::geometry_msgs::{Point, Pose};
use super::std_msgs::Header;

/// `hexnav_msgs/msg/GaitCommand`: walk `cycles` tripod cycles of one triangle
/// gait in one of the planner's eight grid directions.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GaitCommand {
    /// Grid direction, one of the `DIRECTION_*` constants (index 0..7).
    pub direction: u8,
    /// Triangle gait: index into the planner's gait table (index).
    pub gait: u8,
    /// Walking direction in the body frame, counter-clockwise from body +x (rad).
    pub direction_in_body_rad: f32,
    /// Horizontal distance per tripod cycle (m).
    pub step_length_m: f32,
    /// How high a swinging foot lifts (m).
    pub step_height_m: f32,
    /// How far the body rises during a cycle (m).
    pub rise_m: f32,
    /// Tripod cycles to walk.
    pub cycles: u32,
    /// Horizontal distance the command covers (m).
    pub distance_m: f32,
}

ros_message!(
    GaitCommand,
    "hexnav_msgs/msg/GaitCommand",
    include_str!("../../../msg/GaitCommand.msg"),
    []
);

impl GaitCommand {
    /// Direction index of +x of the grid frame (east).
    pub const DIRECTION_E: u8 = 0;
    /// Direction index of +x +y (north-east).
    pub const DIRECTION_NE: u8 = 1;
    /// Direction index of +y (north).
    pub const DIRECTION_N: u8 = 2;
    /// Direction index of -x +y (north-west).
    pub const DIRECTION_NW: u8 = 3;
    /// Direction index of -x (west).
    pub const DIRECTION_W: u8 = 4;
    /// Direction index of -x -y (south-west).
    pub const DIRECTION_SW: u8 = 5;
    /// Direction index of -y (south).
    pub const DIRECTION_S: u8 = 6;
    /// Direction index of +x -y (south-east).
    pub const DIRECTION_SE: u8 = 7;
}

/// `hexnav_msgs/msg/GaitPlan`: the gait commands from the robot's cell to the
/// goal and the poses they pass through.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GaitPlan {
    /// Stamp of the inputs the plan was made from; frame of `poses`.
    pub header: Header,
    /// Walking commands in execution order.
    pub commands: Vec<GaitCommand>,
    /// Planned poses in `header.frame_id`, one per path cell, start to goal.
    pub poses: Vec<Pose>,
}

ros_message!(
    GaitPlan,
    "hexnav_msgs/msg/GaitPlan",
    include_str!("../../../msg/GaitPlan.msg"),
    [Header, GaitCommand, Pose]
);

/// `hexnav_msgs/msg/NavigatorStatus`: what the navigator is doing and how its
/// last plan went.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct NavigatorStatus {
    /// Stamp of the inputs the state is based on; frame of `goal`.
    pub header: Header,
    /// One of the state constants ([`NavigatorStatus::IDLE`], ...).
    pub state: u8,
    /// Human-readable detail for the state, empty if none.
    pub reason: String,
    /// Time the last plan took (ms).
    pub planning_time_ms: f32,
    /// Value-iteration sweeps of the last plan (prioritised schedule: backups
    /// per state).
    pub iterations: u32,
    /// Cells on the planned path, start and goal included; 0 without a plan.
    pub path_cells: u32,
    /// Straight-line horizontal distance from the robot to the goal; NaN
    /// without a goal (m).
    pub distance_to_goal_m: f32,
    /// Tripod cycles the plan needs to reach the goal; 0 without a plan.
    pub cycles_to_goal: u32,
    /// The goal planned toward, in `header.frame_id` (the clipped goal when
    /// [`NavigatorStatus::GOAL_CLIPPED`]) (m).
    pub goal: Point,
}

ros_message!(
    NavigatorStatus,
    "hexnav_msgs/msg/NavigatorStatus",
    include_str!("../../../msg/NavigatorStatus.msg"),
    [Header, Point]
);

impl NavigatorStatus {
    /// No goal.
    pub const IDLE: u8 = 0;
    /// Planning toward the goal.
    pub const PLANNING: u8 = 1;
    /// A plan exists and is being followed.
    pub const FOLLOWING: u8 = 2;
    /// The robot is at the goal.
    pub const REACHED: u8 = 3;
    /// No path to the goal through the current grid.
    pub const NO_PATH: u8 = 4;
    /// The point cloud or odometry is too old to plan on.
    pub const STALE_INPUT: u8 = 5;
    /// Goal outside the window: planning toward the nearest window cell.
    pub const GOAL_CLIPPED: u8 = 6;
    /// The planner failed (panicked, or a plan overran `timeouts.plan_s`):
    /// the robot was sent a stop.
    pub const FAULT: u8 = 7;

    /// The name of a `state` value ("unknown" for a value not listed).
    pub fn state_name(state: u8) -> &'static str {
        match state {
            Self::IDLE => "idle",
            Self::PLANNING => "planning",
            Self::FOLLOWING => "following",
            Self::REACHED => "reached",
            Self::NO_PATH => "no path",
            Self::STALE_INPUT => "stale input",
            Self::GOAL_CLIPPED => "goal clipped",
            Self::FAULT => "fault",
            _ => "unknown",
        }
    }
}
