//! hexnav's physics world: a world the planner does not know.
//!
//! Continuous terrain ([`ground`]: a height field finer than the planning
//! grid plus boxes, placed anywhere), a hexapod of rigid links, revolute
//! joints and torque-limited position motors in rapier3d ([`robot`],
//! [`world`]), and a triangle-gait controller ([`gait`]) that executes the
//! Navigator's `GaitCommand`s with leg inverse kinematics ([`ik`]), feet
//! that swing to the command's height and come down until they touch.
//!
//! What the robot can climb is nowhere written as a rule: it is what legs,
//! motors and friction make of the ground. This crate depends on no part
//! of the planner (`tests/architecture.rs` holds it to `hexnav-msgs` alone),
//! so its truth cannot borrow the planner's dynamics or climb limits.
//!
//! Sans-IO: a world is built from values and stepped; nothing here reads a
//! clock or a file.

mod error;
pub mod ground;

pub use error::PhysicsError;
pub mod gait;
pub mod hexapod;
pub mod robot;
pub mod world;
