//! The planning core: pure functions from values to values. Nothing here reads
//! a clock, a socket, a file or an environment variable.

pub mod actions;
pub mod capability;
pub mod dijkstra;
pub mod env;
pub mod grid;
pub mod kernels;
pub mod metrics;
pub mod path;
pub mod planner;
pub mod value_iteration;
