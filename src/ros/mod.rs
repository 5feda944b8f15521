//! The ROS 2 edge: the live node over DDS (`ros2-client` on RustDDS), and
//! the ROS conventions it leaves to the application.
//!
//! - [`args`] and [`names`] are pure: the `--ros-args` tail, the `ROS_*`
//!   environment, name resolution and remapping.
//! - [`parameters`]: every hexnav parameter as a ROS parameter, with the
//!   same validation a parameter file gets.
//! - [`dds`]: participants on the domain (loopback only when asked), QoS
//!   profiles, typed topics.
//! - [`node`]: `hexnav run` — subscriptions, the Navigator on its own
//!   thread, publishers, one `tokio::select!` loop.
//! - [`peer`]: the other side of the wire for the stand-in robot
//!   (`hexnav sim --live`), `hexnav play` and the tests.

pub mod args;
pub mod dds;
pub mod live_sim;
pub mod names;
pub mod node;
pub mod parameters;
pub mod peer;

/// Our wire types are plain serde structs in `.msg` order: ros2-client
/// sends them as they are.
macro_rules! dds_message {
    ($($ty:ty),* $(,)?) => {
        $(impl ros2_client::Message for $ty {})*
    };
}

dds_message!(
    crate::msgs::sensor_msgs::PointCloud2,
    crate::msgs::nav_msgs::Odometry,
    crate::msgs::nav_msgs::Path,
    crate::msgs::geometry_msgs::PoseStamped,
    crate::msgs::geometry_msgs::Twist,
    crate::msgs::tf2_msgs::TFMessage,
    crate::msgs::grid_map_msgs::GridMap,
    crate::msgs::hexnav_msgs::GaitPlan,
    crate::msgs::hexnav_msgs::NavigatorStatus,
    crate::msgs::rosgraph_msgs::Clock,
);

/// Nanoseconds since the Unix epoch (the ROS system clock).
pub fn system_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}
