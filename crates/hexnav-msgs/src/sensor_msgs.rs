//! `sensor_msgs`: point clouds.

use serde::{Deserialize, Serialize};

use super::std_msgs::Header;

/// `sensor_msgs/msg/PointField`: one named channel of the points in a
/// [`PointCloud2`].
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct PointField {
    /// Channel name, e.g. `x`, `y`, `z`, `intensity`, `rgb`.
    pub name: String,
    /// Byte offset of the channel from the start of a point.
    pub offset: u32,
    /// Element type, one of [`PointField::INT8`] ..= [`PointField::FLOAT64`].
    pub datatype: u8,
    /// Number of elements in the channel.
    pub count: u32,
}

ros_message!(
    PointField,
    "sensor_msgs/msg/PointField",
    "\
# This message holds the description of one point entry in the
# PointCloud2 message format.
uint8 INT8    = 1
uint8 UINT8   = 2
uint8 INT16   = 3
uint8 UINT16  = 4
uint8 INT32   = 5
uint8 UINT32  = 6
uint8 FLOAT32 = 7
uint8 FLOAT64 = 8

# Common PointField names are x, y, z, intensity, rgb, rgba
string name      # Name of field
uint32 offset    # Offset from start of point struct
uint8  datatype  # Datatype enumeration, see above
uint32 count     # How many elements in the field
",
    []
);

impl PointField {
    /// `datatype` of an `i8` channel.
    pub const INT8: u8 = 1;
    /// `datatype` of a `u8` channel.
    pub const UINT8: u8 = 2;
    /// `datatype` of an `i16` channel.
    pub const INT16: u8 = 3;
    /// `datatype` of a `u16` channel.
    pub const UINT16: u8 = 4;
    /// `datatype` of an `i32` channel.
    pub const INT32: u8 = 5;
    /// `datatype` of a `u32` channel.
    pub const UINT32: u8 = 6;
    /// `datatype` of an `f32` channel.
    pub const FLOAT32: u8 = 7;
    /// `datatype` of an `f64` channel.
    pub const FLOAT64: u8 = 8;

    /// Bytes per element of a `datatype`; `None` for values outside
    /// [`PointField::INT8`] ..= [`PointField::FLOAT64`].
    pub fn datatype_size(datatype: u8) -> Option<u32> {
        match datatype {
            Self::INT8 | Self::UINT8 => Some(1),
            Self::INT16 | Self::UINT16 => Some(2),
            Self::INT32 | Self::UINT32 | Self::FLOAT32 => Some(4),
            Self::FLOAT64 => Some(8),
            _ => None,
        }
    }
}

/// `sensor_msgs/msg/PointCloud2`: points as a binary blob laid out by
/// `fields`.
///
/// Nothing here checks that `data` fits the layout; a reader must check
/// `point_step`, `row_step`, the field offsets and `datatype`s itself.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct PointCloud2 {
    /// Acquisition time and sensor frame.
    pub header: Header,
    /// Rows (1 for an unordered cloud).
    pub height: u32,
    /// Points per row (all points for an unordered cloud).
    pub width: u32,
    /// The channels of a point.
    pub fields: Vec<PointField>,
    /// True if the channels are big-endian.
    pub is_bigendian: bool,
    /// Bytes per point.
    pub point_step: u32,
    /// Bytes per row.
    pub row_step: u32,
    /// The points, `row_step * height` bytes.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
    /// True if no point is invalid (NaN).
    pub is_dense: bool,
}

ros_message!(
    PointCloud2,
    "sensor_msgs/msg/PointCloud2",
    "\
# This message holds a collection of N-dimensional points, which may
# contain additional information such as normals, intensity, etc. The
# point data is stored as a binary blob, its layout described by the
# contents of the \"fields\" array.
#
# The point cloud data may be organized 2d (image-like) or 1d (unordered).
# Point clouds organized as 2d images may be produced by camera depth sensors
# such as stereo or time-of-flight.

# Time of sensor data acquisition, and the coordinate frame ID (for 3d points).
std_msgs/Header header

# 2D structure of the point cloud. If the cloud is unordered, height is
# 1 and width is the length of the point cloud.
uint32 height
uint32 width

# Describes the channels and their layout in the binary data blob.
PointField[] fields

bool    is_bigendian # Is this data bigendian?
uint32  point_step   # Length of a point in bytes
uint32  row_step     # Length of a row in bytes
uint8[] data         # Actual point data, size is (row_step*height)

bool is_dense        # True if there are no invalid points
",
    [Header, PointField]
);

/// `sensor_msgs/msg/JointState`: the state of a set of joints, by name.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp of the state; frame unused.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Joint positions [rad or m].
    pub position: Vec<f64>,
    /// Joint velocities [rad/s or m/s].
    pub velocity: Vec<f64>,
    /// Joint efforts [N m or N].
    pub effort: Vec<f64>,
}

ros_message!(
    JointState,
    "sensor_msgs/msg/JointState",
    "\
# This is a message that holds data to describe the state of a set of torque controlled joints.
#
# The state of each joint (revolute or prismatic) is defined by:
#  * the position of the joint (rad or m),
#  * the velocity of the joint (rad/s or m/s) and
#  * the effort that is applied in the joint (Nm or N).
#
# Each joint is uniquely identified by its name
# The header specifies the time at which the joint states were recorded. All the joint states
# in one message have to be recorded at the same time.
#
# This message consists of a multiple arrays, one for each part of the joint state.
# The goal is to make each of the fields optional. When e.g. your joints have no
# effort associated with them, you can leave the effort array empty.
#
# All arrays in this message should have the same size, or be empty.
# This is the only way to uniquely associate the joint name with the correct
# states.

std_msgs/Header header

string[] name
float64[] position
float64[] velocity
float64[] effort
",
    [Header]
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn datatype_sizes() {
        let sizes: Vec<Option<u32>> = (0..=9).map(PointField::datatype_size).collect();
        assert_eq!(
            sizes,
            [
                None,
                Some(1),
                Some(1),
                Some(2),
                Some(2),
                Some(4),
                Some(4),
                Some(4),
                Some(8),
                None
            ]
        );
    }
}
