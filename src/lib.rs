//! hexnav: ROS 2 navigation for hexapod robots with a Capability Iteration
//! Network planner. See ARCHITECTURE.md for the map of the crate.

pub mod core;
pub mod formats;
pub mod msgs;
pub mod render;
pub mod train;
