//! hexnav's physics world: a world the planner does not know.
//!
//! Continuous terrain ([`ground`]: a height field finer than the planning
//! grid plus boxes, placed anywhere), a hexapod of rigid links, revolute
//! joints and torque-limited position motors in rapier3d ([`robot`],
//! [`world`]), and a triangle-gait controller ([`gait`]) that executes the
//! Navigator's `GaitCommand`s with leg inverse kinematics ([`robot`]), feet
//! that swing to the command's height and come down until they touch.
//!
//! [`scenes`] draws the worlds to walk: the paper's scenes rebuilt as
//! continuous geometry and generated families (hills, slopes, rubble,
//! steps, ditches, walls, a mixture), new per seed and aligned to no grid,
//! plus real terrain from a point-cloud map or a height image. (Each scene
//! is checked to have a route by a coarse rule of its own,
//! [`scenes::walk`], which nothing that moves the robot reads.)
//!
//! What the robot can climb is nowhere written as a rule: it is what legs,
//! motors and friction make of the ground. This crate depends on no part
//! of the planner (`tests/architecture.rs` holds it to `hexnav-msgs` alone),
//! so its truth cannot borrow the planner's dynamics or climb limits.
//!
//! Sans-IO: a world is built from values and stepped; nothing here reads a
//! clock or a file.

pub mod caster;
mod error;
pub mod ground;
pub mod scenes;

pub use error::PhysicsError;
pub mod gait;
pub mod hexapod;
pub mod robot;
pub mod urdf;
pub mod world;
