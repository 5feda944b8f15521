//! The simulator: worlds like the paper's, a spinning lidar cast against
//! their terrain, odometry with drift, and a hexapod that executes the
//! Navigator's gait commands cycle by cycle. Sans-IO like the core: it takes
//! a seed and returns stamped messages; the `hexnav sim` command records
//! them and draws the run.

pub mod closed_loop;
mod error;
pub mod explore;
pub mod hexapod;
pub mod lidar;
pub mod physical;
pub mod real_terrain;
pub mod record;
pub mod reference;
pub mod suite;
pub mod terrain;
pub mod world;

pub use error::SimError;
