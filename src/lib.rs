//! hexnav: ROS 2 navigation for hexapod robots with a Capability Iteration
//! Network planner.
//!
//! This package is the `hexnav` command line. Its library is the workspace's
//! front door: each layer crate under `crates/` is re-exported under its
//! short name (`hexnav::core` is `hexnav_core`, ...), beside the few parts
//! that compose layers no crate below may join (the synthetic demo bag, the
//! pictures, the simulator as a robot over DDS) and the files built into the
//! binary ([`bundled`]). ARCHITECTURE.md has the
//! crate graph.

pub use hexnav_bag as bag;
pub use hexnav_core as core;
#[cfg(any(feature = "sim", feature = "train"))]
pub use hexnav_formats as formats;
pub use hexnav_msgs as msgs;
pub use hexnav_nav as nav;
#[cfg(feature = "sim")]
pub use hexnav_physics as physics;
pub use hexnav_replay as replay;
#[cfg(feature = "node")]
pub use hexnav_ros as ros;
#[cfg(feature = "sim")]
pub use hexnav_sim as sim;
#[cfg(feature = "train")]
pub use hexnav_train as train;

pub mod bundled;
pub mod demo;
#[cfg(all(feature = "node", feature = "sim"))]
pub mod live_sim;
#[cfg(feature = "train")]
pub mod plot;
#[cfg(any(feature = "sim", feature = "train"))]
pub mod render;
