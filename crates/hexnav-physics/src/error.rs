//! What can go wrong building or running a physics world.

/// Why a physics world cannot be built or run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhysicsError {
    /// The ground is unusable (a field too small or too large, a non-finite
    /// height, a box of no size).
    #[error("ground: {0}")]
    Ground(String),
    /// A robot, controller or world parameter is unusable.
    #[error("parameter: {0}")]
    Param(String),
    /// A scene cannot be made from its inputs.
    #[error("scene: {0}")]
    Scene(String),
}
