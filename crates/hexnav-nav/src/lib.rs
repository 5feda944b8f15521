//! The Navigator: point clouds, odometry, transforms and goals in; a rolling
//! height grid, CIN plans over it and triangle-gait commands out.
//!
//! Sans-IO: [`navigator::Navigator::handle`] takes a stamped input and
//! returns outputs; nothing here reads a clock, a file, a socket or an
//! environment variable. The live node, replay and the simulator are its
//! three callers. Its parameters ([`params`]) are read from a ROS 2
//! parameter file's text, with ROS names resolved by [`names`].

mod error;
pub mod gait;
pub mod height_grid;
pub mod names;
pub mod navigator;
pub mod params;
pub mod report;
pub mod transforms;

pub use error::NavError;
