//! `grid_map_msgs` (grid_map for ROS 2, Humble and later): multi-layer grid
//! maps such as elevation maps.

use serde::{Deserialize, Serialize};

use super::geometry_msgs::Pose;
use super::std_msgs::{Float32MultiArray, Header};

/// `grid_map_msgs/msg/GridMapInfo`: size, resolution and placement of a
/// [`GridMap`].
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GridMapInfo {
    /// Cell size (m/cell).
    pub resolution: f64,
    /// Extent along x (m).
    pub length_x: f64,
    /// Extent along y (m).
    pub length_y: f64,
    /// Pose of the map's centre in `header.frame_id`.
    pub pose: Pose,
}

ros_message!(
    GridMapInfo,
    "grid_map_msgs/msg/GridMapInfo",
    "\
# Resolution of the grid [m/cell].
float64 resolution

# Length in x-direction [m].
float64 length_x

# Length in y-direction [m].
float64 length_y

# Pose of the grid map center in the frame defined in `header` [m].
geometry_msgs/Pose pose
",
    [Pose]
);

/// `grid_map_msgs/msg/GridMap`: named layers of `f32` cells over one grid.
///
/// Each layer is a column-major matrix (grid_map's Eigen storage) whose
/// layout names the dimensions `column_index` and `row_index`; the data is a
/// circular buffer starting at (`outer_start_index`, `inner_start_index`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GridMap {
    /// Time and frame of the map.
    pub header: Header,
    /// Size, resolution and pose.
    pub info: GridMapInfo,
    /// Layer names, one per entry of `data`.
    pub layers: Vec<String>,
    /// The layers that must be valid for a cell to be valid (may be empty).
    pub basic_layers: Vec<String>,
    /// The layers' cells.
    pub data: Vec<Float32MultiArray>,
    /// Circular-buffer start along the outer (row) index.
    pub outer_start_index: u16,
    /// Circular-buffer start along the inner (column) index.
    pub inner_start_index: u16,
}

ros_message!(
    GridMap,
    "grid_map_msgs/msg/GridMap",
    "\
# Header (time and frame)
std_msgs/Header header

# Grid map header
GridMapInfo info

# Grid map layer names.
string[] layers

# Grid map basic layer names (optional). The basic layers
# determine which layers from `layers` need to be valid
# in order for a cell of the grid map to be valid.
string[] basic_layers

# Grid map data.
std_msgs/Float32MultiArray[] data

# Row start index (default 0).
uint16 outer_start_index

# Column start index (default 0).
uint16 inner_start_index
",
    [Header, GridMapInfo, Float32MultiArray]
);
