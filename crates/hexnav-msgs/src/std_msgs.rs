//! `std_msgs`: the standard header and the float multi-array `grid_map` uses.

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Time;

/// `std_msgs/msg/Header`: when and in which frame the data of a message is.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Header {
    /// Acquisition time of the data.
    pub stamp: Time,
    /// The coordinate frame the data is in.
    pub frame_id: String,
}

ros_message!(
    Header,
    "std_msgs/msg/Header",
    "\
# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
",
    [Time]
);

impl Header {
    /// A header with the given stamp and frame.
    pub fn new(stamp: Time, frame_id: impl Into<String>) -> Self {
        Header {
            stamp,
            frame_id: frame_id.into(),
        }
    }
}

/// `std_msgs/msg/MultiArrayDimension`: one dimension of a multi-array.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Name of the dimension.
    pub label: String,
    /// Number of elements along it.
    pub size: u32,
    /// Elements spanned by one step of the dimension above it (for the
    /// outermost: the whole array).
    pub stride: u32,
}

ros_message!(
    MultiArrayDimension,
    "std_msgs/msg/MultiArrayDimension",
    "\
string label   # label of given dimension
uint32 size    # size of given dimension (in type units)
uint32 stride  # stride of given dimension
",
    []
);

/// `std_msgs/msg/MultiArrayLayout`: the dimensions of a multi-array, outermost
/// first.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// Dimensions, outermost first.
    pub dim: Vec<MultiArrayDimension>,
    /// Elements to skip at the front of the data.
    pub data_offset: u32,
}

ros_message!(
    MultiArrayLayout,
    "std_msgs/msg/MultiArrayLayout",
    "\
# The multiarray declares a generic multi-dimensional array of a
# particular data type.  Dimensions are ordered from outer most
# to inner most.
#
# Accessors should ALWAYS be written in terms of dimension stride
# and specified outer-most dimension first.
#
# multiarray(i,j,k) = data[data_offset + dim_stride[1]*i + dim_stride[2]*j + k]
#
# A standard, 3-channel 640x480 image with interleaved color channels
# would be specified as:
#
# dim[0].label  = \"height\"
# dim[0].size   = 480
# dim[0].stride = 3*640*480 = 921600  (note dim[0] stride is just size of image)
# dim[1].label  = \"width\"
# dim[1].size   = 640
# dim[1].stride = 3*640 = 1920
# dim[2].label  = \"channel\"
# dim[2].size   = 3
# dim[2].stride = 3
#
# multiarray(i,j,k) refers to the ith row, jth column, and kth channel.

MultiArrayDimension[] dim # Array of dimension properties
uint32 data_offset        # padding elements at front of data
",
    [MultiArrayDimension]
);

/// `std_msgs/msg/Float32MultiArray`: a multi-dimensional `f32` array.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Float32MultiArray {
    /// How `data` is laid out.
    pub layout: MultiArrayLayout,
    /// The elements.
    pub data: Vec<f32>,
}

ros_message!(
    Float32MultiArray,
    "std_msgs/msg/Float32MultiArray",
    "\
# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

# Please look at the MultiArrayLayout message definition for
# documentation on all multiarrays.

MultiArrayLayout  layout        # specification of data layout
float32[]         data          # array of data
",
    [MultiArrayLayout]
);
