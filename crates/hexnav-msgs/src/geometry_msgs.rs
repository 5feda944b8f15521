//! `geometry_msgs`: points, orientations, poses, velocities and transforms.

use serde::{Deserialize, Serialize};
use serde_big_array::BigArray;

use super::std_msgs::Header;

/// `geometry_msgs/msg/Point`: a position in free space.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
    /// z coordinate.
    pub z: f64,
}

ros_message!(
    Point,
    "geometry_msgs/msg/Point",
    "\
# This contains the position of a point in free space
float64 x
float64 y
float64 z
",
    []
);

/// `geometry_msgs/msg/Quaternion`: an orientation. The default is the
/// identity, as the `.msg` defaults say (`w = 1`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
    /// w (scalar) component.
    pub w: f64,
}

ros_message!(
    Quaternion,
    "geometry_msgs/msg/Quaternion",
    "\
# This represents an orientation in free space in quaternion form.

float64 x 0
float64 y 0
float64 z 0
float64 w 1
",
    []
);

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion::identity()
    }
}

impl Quaternion {
    /// No rotation.
    pub const fn identity() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }

    /// A rotation by `yaw_rad` about +z (counter-clockwise seen from above).
    pub fn from_yaw(yaw_rad: f64) -> Self {
        let (sin, cos) = (0.5 * yaw_rad).sin_cos();
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: sin,
            w: cos,
        }
    }

    /// The rotation about +z of this orientation (ZYX Euler yaw), in `(-pi, pi)`.
    /// Needs no normalised quaternion.
    pub fn yaw(&self) -> f64 {
        let Quaternion { x, y, z, w } = *self;
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }
}

/// `geometry_msgs/msg/Pose`: a position and an orientation.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

ros_message!(
    Pose,
    "geometry_msgs/msg/Pose",
    "\
# A representation of pose in free space, composed of position and orientation.

Point position
Quaternion orientation
",
    [Point, Quaternion]
);

/// `geometry_msgs/msg/PoseStamped`: a pose with a frame and a time.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Time and frame of the pose.
    pub header: Header,
    /// The pose in `header.frame_id`.
    pub pose: Pose,
}

ros_message!(
    PoseStamped,
    "geometry_msgs/msg/PoseStamped",
    "\
# A Pose with reference coordinate frame and timestamp

std_msgs/Header header
Pose pose
",
    [Header, Pose]
);

/// `geometry_msgs/msg/PoseWithCovariance`: a pose with its 6x6 covariance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Row-major 6x6 covariance of (x, y, z, rotation about X, Y, Z).
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}

ros_message!(
    PoseWithCovariance,
    "geometry_msgs/msg/PoseWithCovariance",
    "\
# This represents a pose in free space with uncertainty.

Pose pose

# Row-major representation of the 6x6 covariance matrix
# The orientation parameters use a fixed-axis representation.
# In order, the parameters are:
# (x, y, z, rotation about X axis, rotation about Y axis, rotation about Z axis)
float64[36] covariance
",
    [Pose]
);

impl Default for PoseWithCovariance {
    fn default() -> Self {
        PoseWithCovariance {
            pose: Pose::default(),
            covariance: [0.0; 36],
        }
    }
}

/// `geometry_msgs/msg/Vector3`: a direction and magnitude in free space
/// (transforms rotate it but do not translate it).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

ros_message!(
    Vector3,
    "geometry_msgs/msg/Vector3",
    "\
# This represents a vector in free space.

# This is semantically different than a point.
# A vector is always anchored at the origin.
# When a transform is applied to a vector, only the rotational component is applied.

float64 x
float64 y
float64 z
",
    []
);

/// `geometry_msgs/msg/Twist`: linear and angular velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity (m/s).
    pub linear: Vector3,
    /// Angular velocity (rad/s).
    pub angular: Vector3,
}

ros_message!(
    Twist,
    "geometry_msgs/msg/Twist",
    "\
# This expresses velocity in free space broken into its linear and angular parts.

Vector3  linear
Vector3  angular
",
    [Vector3]
);

/// `geometry_msgs/msg/TwistWithCovariance`: a velocity with its 6x6
/// covariance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The velocity.
    pub twist: Twist,
    /// Row-major 6x6 covariance of (x, y, z, rotation about X, Y, Z).
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}

ros_message!(
    TwistWithCovariance,
    "geometry_msgs/msg/TwistWithCovariance",
    "\
# This expresses velocity in free space with uncertainty.

Twist twist

# Row-major representation of the 6x6 covariance matrix
# The orientation parameters use a fixed-axis representation.
# In order, the parameters are:
# (x, y, z, rotation about X axis, rotation about Y axis, rotation about Z axis)
float64[36] covariance
",
    [Twist]
);

impl Default for TwistWithCovariance {
    fn default() -> Self {
        TwistWithCovariance {
            twist: Twist::default(),
            covariance: [0.0; 36],
        }
    }
}

/// `geometry_msgs/msg/Transform`: a translation and a rotation.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Transform {
    /// Translation.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

ros_message!(
    Transform,
    "geometry_msgs/msg/Transform",
    "\
# This represents the transform between two coordinate frames in free space.

Vector3 translation
Quaternion rotation
",
    [Vector3, Quaternion]
);

/// `geometry_msgs/msg/TransformStamped`: the transform from `header.frame_id`
/// to `child_frame_id` at `header.stamp` (the pose of the child in the parent).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Time and parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child frame's pose in the parent frame.
    pub transform: Transform,
}

ros_message!(
    TransformStamped,
    "geometry_msgs/msg/TransformStamped",
    "\
# This expresses a transform from coordinate frame header.frame_id
# to the coordinate frame child_frame_id at the time of header.stamp
#
# This message is mostly used by the
# <a href=\"https://docs.ros.org/en/rolling/p/tf2/\">tf2</a> package.
# See its documentation for more information.
#
# The child_frame_id is necessary in addition to the frame_id
# in the Header to communicate the full reference for the transform
# in a self contained message.

# The frame id in the header is used as the reference frame of this transform.
std_msgs/Header header

# The frame id of the child frame to which this transform points.
string child_frame_id

# Translation and rotation in 3-dimensions of child_frame_id from header.frame_id.
Transform transform
",
    [Header, Transform]
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternion_default_is_identity() {
        assert_eq!(Quaternion::default(), Quaternion::identity());
        assert_eq!(Pose::default().orientation.w, 1.0);
    }

    #[test]
    fn yaw_round_trips() {
        for yaw in [-3.0, -1.0, 0.0, 0.5, 1.5, 3.1] {
            assert!(
                (Quaternion::from_yaw(yaw).yaw() - yaw).abs() < 1e-12,
                "{yaw}"
            );
        }
        let q = Quaternion::from_yaw(1.0);
        assert!((q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1.0).abs() < 1e-15);
    }
}
