//! The ROS 2 edge: the live node over DDS (`ros2-client` on RustDDS), and
//! the ROS conventions it leaves to the application.
//!
//! - [`args`] is pure: the `--ros-args` tail and the `ROS_*` environment
//!   (name resolution and remapping are `hexnav_nav::names`).
//! - [`parameters`]: every hexnav parameter as a ROS parameter, with the
//!   same validation a parameter file gets.
//! - [`dds`]: participants on the domain (loopback only when asked), QoS
//!   profiles, typed topics.
//! - [`lifecycle`]: the managed-node state machine (pure) and the
//!   `lifecycle_msgs` wire types.
//! - [`node`]: `hexnav run` — subscriptions, the Navigator on its own
//!   thread, publishers, one `tokio::select!` loop.
//! - [`peer`]: the other side of the wire for `hexnav play` and the
//!   tests (the stand-in robot, `hexnav sim --live`, uses [`dds`] alone).
//!
//! Our wire types are plain serde structs in `.msg` order: ros2-client
//! sends them as they are.

pub mod args;
pub mod dds;
pub mod lifecycle;
pub mod node;
pub mod parameters;
pub mod peer;

/// The system clock [ns since the Unix epoch], for stamps of messages made
/// here.
pub fn system_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}
