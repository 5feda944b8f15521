//! `tf2_msgs`: the message on `/tf` and `/tf_static`.

use serde::{Deserialize, Serialize};

use super::geometry_msgs::TransformStamped;

/// `tf2_msgs/msg/TFMessage`: a batch of transforms.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TFMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

ros_message!(
    TFMessage,
    "tf2_msgs/msg/TFMessage",
    "\
geometry_msgs/TransformStamped[] transforms
",
    [TransformStamped]
);
