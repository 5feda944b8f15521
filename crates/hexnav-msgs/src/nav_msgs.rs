//! `nav_msgs`: odometry, paths and occupancy grids.

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Time;
use super::geometry_msgs::{Pose, PoseStamped, PoseWithCovariance, TwistWithCovariance};
use super::std_msgs::Header;

/// `nav_msgs/msg/Odometry`: an estimate of pose (in `header.frame_id`) and
/// velocity (in `child_frame_id`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    /// Time and the frame of `pose` (e.g. `odom`).
    pub header: Header,
    /// The frame `pose` locates and `twist` is given in (e.g. `base_link`).
    pub child_frame_id: String,
    /// Pose of `child_frame_id` in `header.frame_id`.
    pub pose: PoseWithCovariance,
    /// Velocity in `child_frame_id`.
    pub twist: TwistWithCovariance,
}

ros_message!(
    Odometry,
    "nav_msgs/msg/Odometry",
    "\
# This represents an estimate of a position and velocity in free space.
# The pose in this message should be specified in the coordinate frame given by header.frame_id
# The twist in this message should be specified in the coordinate frame given by the child_frame_id

# Includes the frame id of the pose parent.
std_msgs/Header header

# Frame id the pose points to. The twist is in this coordinate frame.
string child_frame_id

# Estimated pose that is typically relative to a fixed world frame.
geometry_msgs/PoseWithCovariance pose

# Estimated linear and angular velocity relative to child_frame_id.
geometry_msgs/TwistWithCovariance twist
",
    [Header, PoseWithCovariance, TwistWithCovariance]
);

/// `nav_msgs/msg/Path`: poses for a robot to follow.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Path {
    /// Time and frame of the path.
    pub header: Header,
    /// The poses, in order.
    pub poses: Vec<PoseStamped>,
}

ros_message!(
    Path,
    "nav_msgs/msg/Path",
    "\
# An array of poses that represents a Path for a robot to follow.

# Indicates the frame_id of the path.
std_msgs/Header header

# Array of poses to follow.
geometry_msgs/PoseStamped[] poses
",
    [Header, PoseStamped]
);

/// `nav_msgs/msg/MapMetaData`: size, resolution and placement of an
/// [`OccupancyGrid`].
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MapMetaData {
    /// When the map was loaded.
    pub map_load_time: Time,
    /// Cell size (m/cell).
    pub resolution: f32,
    /// Columns (cells).
    pub width: u32,
    /// Rows (cells).
    pub height: u32,
    /// Pose of the corner of cell (0, 0) (the map's lower left corner).
    pub origin: Pose,
}

ros_message!(
    MapMetaData,
    "nav_msgs/msg/MapMetaData",
    "\
# This hold basic information about the characteristics of the OccupancyGrid

# The time at which the map was loaded
builtin_interfaces/Time map_load_time

# The map resolution [m/cell]
float32 resolution

# Map width [cells]
uint32 width

# Map height [cells]
uint32 height

# The origin of the map [m, m, rad].  This is the real-world pose of the
# bottom left corner of cell (0,0) in the map.
geometry_msgs/Pose origin
",
    [Time, Pose]
);

/// `nav_msgs/msg/OccupancyGrid`: a 2-D grid of occupancy values.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OccupancyGrid {
    /// Time and frame of the map.
    pub header: Header,
    /// Size, resolution and origin.
    pub info: MapMetaData,
    /// Row-major cells starting at (0, 0), x fastest: 0 free, 100 occupied,
    /// -1 unknown (by convention).
    #[serde(with = "super::int8_sequence")]
    pub data: Vec<i8>,
}

ros_message!(
    OccupancyGrid,
    "nav_msgs/msg/OccupancyGrid",
    "\
# This represents a 2-D grid map
std_msgs/Header header

# MetaData for the map
MapMetaData info

# The map data, in row-major order, starting with (0,0).
# Cell (1, 0) will be listed second, representing the next cell in the x direction.
# Cell (0, 1) will be at the index equal to info.width, followed by (1, 1).
# The values inside are application dependent, but frequently,
# 0 represents unoccupied, 100 represents definitely occupied, and
# -1 represents unknown.
int8[] data
",
    [Header, MapMetaData]
);
