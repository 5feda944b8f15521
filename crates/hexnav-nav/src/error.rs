//! The Navigator crate's one error type: parameters, ROS names, poses and
//! pose lookups that cannot be used.

use thiserror::Error;

/// Why a parameter, name or pose from outside cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum NavError {
    /// The parameter YAML does not parse or does not match the layout.
    #[error("parameter file: {0}")]
    ParamFile(String),
    /// The parameter file has no `ros__parameters` block for this node.
    #[error("parameter file has no `{node}: ros__parameters:` (nor `/**:`) block")]
    NoNodeBlock {
        /// The node name looked for.
        node: String,
    },
    /// A parameter value is out of range.
    #[error("parameter {name}: {problem}")]
    InvalidParam {
        /// Dotted parameter name, as `ros2 param` shows it.
        name: String,
        /// What is wrong.
        problem: String,
    },
    /// A name that is not a valid ROS 2 name.
    #[error("invalid ROS name {name:?}: {problem}")]
    BadName {
        /// The name.
        name: String,
        /// What is wrong.
        problem: &'static str,
    },
    /// NaN or infinite position or orientation.
    #[error("non-finite pose or transform")]
    NonFinitePose,
    /// A position farther from the frame's origin than any robot goes.
    #[error("position {value_m:e} m is beyond the sane range of +-{limit_m:e} m")]
    PositionOutOfRange {
        /// The offending coordinate [m].
        value_m: f64,
        /// [`crate::transforms::MAX_COORDINATE_M`].
        limit_m: f64,
    },
    /// A quaternion of (near) zero norm.
    #[error("quaternion of zero norm")]
    ZeroQuaternion,
    /// A pose looked up before any odometry came.
    #[error("no odometry yet")]
    NoOdometry,
    /// The stamp is before the oldest pose kept.
    #[error("stamp {stamp_ns} ns is before the oldest odometry ({oldest_ns} ns)")]
    StampTooOld {
        /// The stamp asked for.
        stamp_ns: u64,
        /// The oldest pose kept.
        oldest_ns: u64,
    },
    /// The stamp is later than the newest pose by more than the allowed hold.
    #[error("stamp {stamp_ns} ns is {ahead_ms:.0} ms after the newest odometry")]
    StampTooNew {
        /// The stamp asked for.
        stamp_ns: u64,
        /// How far ahead of the newest pose.
        ahead_ms: f64,
    },
}
