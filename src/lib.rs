//! hexnav: ROS 2 navigation for hexapod robots with a Capability Iteration
//! Network planner. See ARCHITECTURE.md for the map of the crate.

pub mod bag;
pub mod core;
pub mod demo;
pub mod formats;
pub mod msgs;
pub mod params;
pub mod plot;
pub mod render;
pub mod replay;
pub mod ros;
pub mod sim;
pub mod train;
