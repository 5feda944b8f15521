//! The rapier3d world: the ground as fixed colliders and the hexapod as one
//! multibody (a free body with six chains of three revolute joints), its
//! joints driven by force-based position motors with a torque limit.
//!
//! Solver settings are the ones a measured first try found stable for a
//! walking hexapod: 240 Hz, 4 solver iterations, 2 internal PGS iterations;
//! at 120 Hz legs meeting a step lose it. The robot's links collide with
//! the ground only (not with each other); the body and every link can
//! touch it, so a body resting on the ground, a knee on a kerb or a shin
//! against a riser are all real contacts, counted by [`PhysicsWorld::state`].
//!
//! Frames: the world is z up; the height field is parry's (heights along
//! its y) rotated a quarter turn about x, its rows reversed so that its
//! triangles are [`crate::ground`]'s.

use rapier3d::glamx::EulerRot;
use rapier3d::parry::utils::Array2;
use rapier3d::prelude::*;

use crate::ground::Ground;
use crate::robot::{RobotSpec, LEGS};
use crate::PhysicsError;

type Quat = Rotation;

/// Physics steps per second.
pub const STEP_HZ: f64 = 240.0;

/// Two shapes closer than this touch [m]. rapier also keeps speculative
/// contacts a little apart; those are not touching.
pub const TOUCH_M: f32 = 1e-3;

/// The robot's pose and what touches what, after a step.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotState {
    /// Simulated time [s].
    pub time_s: f64,
    /// Body centre in the world [m].
    pub position: [f64; 3],
    /// Body orientation, quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
    /// Body roll, pitch, yaw (z-y-x Euler angles) [rad].
    pub rpy: [f64; 3],
    /// Body velocity in the world [m/s].
    pub linear_velocity: [f64; 3],
    /// Body angular velocity in the world [rad/s].
    pub angular_velocity: [f64; 3],
    /// Joint angles per leg `[gamma, theta1, theta2]` [rad].
    pub joints: [[f64; 3]; LEGS],
    /// Foot centres in the world [m].
    pub feet: [[f64; 3]; LEGS],
    /// Feet standing on the ground: touching it where it pushes them up
    /// (the contact normal, from the ground to the foot, within 60 degrees
    /// of up), so a foot against a riser's face or under its edge is not
    /// standing.
    pub contacts: [bool; LEGS],
    /// Feet touching the ground anywhere (a riser's face, a wall, an edge).
    pub foot_touches: [bool; LEGS],
    /// The body box touches the ground.
    pub body_contact: bool,
    /// A coxa, femur or tibia (not a foot) touches the ground.
    pub link_contact: bool,
}

impl RobotState {
    /// Angle between the body's z and the world's z [rad].
    pub fn tilt_rad(&self) -> f64 {
        let [x, y, _, _] = self.orientation;
        // z of the rotated z axis: 1 - 2 (x^2 + y^2).
        (1.0 - 2.0 * (x * x + y * y)).clamp(-1.0, 1.0).acos()
    }
}

struct Leg {
    joints: [MultibodyJointHandle; 3],
    links: [ColliderHandle; 3],
    foot: ColliderHandle,
    /// Joint angles at the multibody's zero coordinates (the standing pose).
    nominal: [f64; 3],
}

/// The ground and the robot in rapier.
pub struct PhysicsWorld {
    world: rapier3d::prelude::PhysicsWorld,
    spec: RobotSpec,
    body: RigidBodyHandle,
    body_collider: ColliderHandle,
    legs: Vec<Leg>,
    steps: u64,
}

fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

fn a3(v: Vec3) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

fn ground_colliders(
    w: &mut rapier3d::prelude::PhysicsWorld,
    ground: &Ground,
    groups: InteractionGroups,
) {
    let f = &ground.field;
    let (rows, cols) = (f.rows(), f.cols());
    let heights = Array2::from_fn(rows, cols, |i, j| f.sample(rows - 1 - i, j));
    let [x0, y0, x1, y1] = f.bounds();
    let scale = Vec3::new((x1 - x0) as f32, 1.0, (y1 - y0) as f32);
    let pose = Pose::from_parts(
        Vec3::new((0.5 * (x0 + x1)) as f32, (0.5 * (y0 + y1)) as f32, 0.0),
        Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
    );
    let friction = ground.friction as f32;
    w.insert_collider(
        ColliderBuilder::heightfield(heights, scale)
            .position(pose)
            .friction(friction)
            .collision_groups(groups),
        None,
    );
    for b in &ground.blocks {
        let [hx, hy, hz] = b.half_extents_m;
        let pose = Pose::from_parts(v3(b.center_m), Quat::from_rotation_z(b.yaw_rad as f32));
        w.insert_collider(
            ColliderBuilder::cuboid(hx as f32, hy as f32, hz as f32)
                .position(pose)
                .friction(friction)
                .collision_groups(groups),
            None,
        );
    }
}

impl PhysicsWorld {
    /// `ground` with the robot standing at `start` (`x, y, yaw` in the
    /// world), its feet at the standing pose just above the ground.
    pub fn new(ground: &Ground, spec: RobotSpec, start: [f64; 3]) -> Result<Self, PhysicsError> {
        ground.validate()?;
        spec.validate()?;
        let [sx, sy, syaw] = start;
        let floor = ground
            .height_at(sx, sy)
            .ok_or_else(|| PhysicsError::Param(format!("start ({sx}, {sy}) is off the ground")))?;
        let mut w = rapier3d::prelude::PhysicsWorld::new();
        w.gravity = Vec3::new(0.0, 0.0, -9.81);
        let ip = &mut w.integration_parameters;
        ip.dt = (1.0 / STEP_HZ) as f32;
        ip.num_solver_iterations = 4;
        ip.num_internal_pgs_iterations = 2;
        ip.contact_clustering = false;
        let robot_groups =
            InteractionGroups::new(Group::GROUP_1, Group::GROUP_2, InteractionTestMode::And);
        let ground_groups =
            InteractionGroups::new(Group::GROUP_2, Group::GROUP_1, InteractionTestMode::And);
        ground_colliders(&mut w, ground, ground_groups);
        // Highest ground under the feet, so that no foot starts inside it.
        let under = (0..LEGS)
            .filter_map(|l| {
                let p = spec.nominal_foot(l);
                let (s, c) = syaw.sin_cos();
                ground.height_at(sx + c * p[0] - s * p[1], sy + s * p[0] + c * p[1])
            })
            .fold(floor, f64::max);
        let z = under + spec.standing_height() + 0.005;
        let body_pose = Pose::from_parts(v3([sx, sy, z]), Quat::from_rotation_z(syaw as f32));
        let [bx, by, bz] = spec.body_size_m;
        let (body, body_collider) = w.insert(
            RigidBodyBuilder::dynamic().pose(body_pose).can_sleep(false),
            ColliderBuilder::cuboid((bx / 2.0) as f32, (by / 2.0) as f32, (bz / 2.0) as f32)
                .mass(spec.body_mass_kg as f32)
                .friction(0.5)
                .collision_groups(robot_groups),
        );
        let mut legs = Vec::with_capacity(LEGS);
        for leg in 0..LEGS {
            legs.push(build_leg(
                &mut w,
                &spec,
                leg,
                body,
                body_pose,
                robot_groups,
            )?);
        }
        Ok(Self {
            world: w,
            spec,
            body,
            body_collider,
            legs,
            steps: 0,
        })
    }

    /// The robot's build.
    pub fn spec(&self) -> &RobotSpec {
        &self.spec
    }

    /// Sets every joint's target angle (`[gamma, theta1, theta2]` per leg)
    /// and advances one step of `1 / STEP_HZ` s.
    pub fn step(&mut self, targets: &[[f64; 3]; LEGS]) {
        let k = self.spec.motor_stiffness as f32;
        let c = self.spec.motor_damping as f32;
        for (leg, q) in self.legs.iter().zip(targets) {
            for ((&joint, angle), nominal) in leg.joints.iter().zip(q).zip(leg.nominal) {
                let Some((mb, link)) = self.world.multibody_joints.get_mut(joint) else {
                    continue;
                };
                if let Some(l) = mb.link_mut(link) {
                    let coord = (angle - nominal) as f32;
                    l.joint
                        .data
                        .set_motor_position(JointAxis::AngX, coord, k, c);
                }
            }
        }
        self.world.step();
        self.steps += 1;
    }

    /// Simulated time [s].
    pub fn time_s(&self) -> f64 {
        self.steps as f64 / STEP_HZ
    }

    /// True if rapier removed a body for a non-finite state.
    pub fn diverged(&self) -> bool {
        !self.world.quarantine().is_empty()
            || !self.world.bodies[self.body].translation().is_finite()
    }

    /// True if `c` touches the ground (closer than [`TOUCH_M`]) where the
    /// ground pushes it up with at least `min_up` of the contact normal
    /// (`None`: in any direction).
    fn touching_with(&self, c: ColliderHandle, min_up: Option<f32>) -> bool {
        self.world.contact_pairs_with(c).any(|p| {
            // The manifold's normal points from collider 1 to collider 2:
            // from the ground to `c` is its own sign when `c` is second.
            let sign = if p.collider2 == c { 1.0 } else { -1.0 };
            p.solver_manifolds().iter().any(|m| {
                min_up.is_none_or(|up| sign * m.data.normal.z >= up)
                    && m.data.solver_contacts.iter().any(|s| s.dist < TOUCH_M)
            })
        })
    }

    fn touching(&self, c: ColliderHandle) -> bool {
        self.touching_with(c, None)
    }

    /// True if `c` touches the ground where its surface faces up.
    fn standing_on(&self, c: ColliderHandle) -> bool {
        self.touching_with(c, Some(0.5))
    }

    /// The robot now.
    pub fn state(&self) -> RobotState {
        let rb = &self.world.bodies[self.body];
        let q = *rb.rotation();
        let (yaw, pitch, roll) = q.to_euler(EulerRot::ZYX);
        let mut joints = [[0.0; 3]; LEGS];
        let mut feet = [[0.0; 3]; LEGS];
        let mut contacts = [false; LEGS];
        let mut foot_touches = [false; LEGS];
        let mut link_contact = false;
        for (l, leg) in self.legs.iter().enumerate() {
            for (i, &joint) in leg.joints.iter().enumerate() {
                if let Some((mb, link)) = self.world.multibody_joints.get(joint) {
                    if let Some(link_ref) = mb.link(link) {
                        joints[l][i] = link_ref.joint().coords()[3] as f64 + leg.nominal[i];
                    }
                }
            }
            feet[l] = a3(self.world.colliders[leg.foot].translation());
            contacts[l] = self.standing_on(leg.foot);
            foot_touches[l] = contacts[l] || self.touching(leg.foot);
            link_contact |= leg.links.iter().any(|&c| self.touching(c));
        }
        RobotState {
            time_s: self.time_s(),
            position: a3(rb.translation()),
            orientation: [q.x as f64, q.y as f64, q.z as f64, q.w as f64],
            rpy: [roll as f64, pitch as f64, yaw as f64],
            linear_velocity: a3(rb.linvel()),
            angular_velocity: a3(rb.angvel()),
            joints,
            feet,
            contacts,
            foot_touches,
            body_contact: self.touching(self.body_collider),
            link_contact,
        }
    }
}

fn revolute(
    spec: &RobotSpec,
    joint: usize,
    anchor: Vec3,
    nominal: Quat,
    axis: Quat,
    q0: f64,
) -> GenericJoint {
    let [lo, hi] = spec.joint_limits_rad[joint];
    GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
        .local_frame1(Pose::from_parts(anchor, nominal * axis))
        .local_frame2(Pose::from_rotation(axis))
        .limits(JointAxis::AngX, [(lo - q0) as f32, (hi - q0) as f32])
        .motor_model(JointAxis::AngX, MotorModel::ForceBased)
        .motor_position(
            JointAxis::AngX,
            0.0,
            spec.motor_stiffness as f32,
            spec.motor_damping as f32,
        )
        .motor_max_force(JointAxis::AngX, spec.motor_max_torque_nm as f32)
        .contacts_enabled(false)
        .build()
}

fn build_leg(
    w: &mut rapier3d::prelude::PhysicsWorld,
    spec: &RobotSpec,
    leg: usize,
    body: RigidBodyHandle,
    body_pose: Pose,
    groups: InteractionGroups,
) -> Result<Leg, PhysicsError> {
    let nominal = spec
        .leg_ik(leg, spec.nominal_foot(leg))
        .ok_or_else(|| PhysicsError::Param("robot: standing foot out of reach".into()))?;
    let ([mx, my], yaw) = spec.mount(leg);
    let [coxa, femur, tibia] = spec.link_lengths_m.map(|v| v as f32);
    let [mc, mf, mt] = spec.link_masses_kg.map(|v| v as f32);
    let [rc, rf, rt] = spec.link_radii_m.map(|v| v as f32);
    let foot_r = spec.foot_radius_m as f32;
    let rot_yaw = Quat::from_rotation_z(yaw as f32);
    let rot_femur = Quat::from_rotation_y(nominal[1] as f32);
    let rot_tibia = Quat::from_rotation_y(nominal[2] as f32);
    let mount = Vec3::new(mx as f32, my as f32, 0.0);
    let coxa_pose = body_pose * Pose::from_parts(mount, rot_yaw);
    let femur_pose = coxa_pose * Pose::from_parts(Vec3::new(coxa, 0.0, 0.0), rot_femur);
    let tibia_pose = femur_pose * Pose::from_parts(Vec3::new(femur, 0.0, 0.0), rot_tibia);
    let link = |w: &mut rapier3d::prelude::PhysicsWorld, pose: Pose, len: f32, r: f32, m: f32| {
        w.insert(
            RigidBodyBuilder::dynamic().pose(pose).can_sleep(false),
            ColliderBuilder::capsule_from_endpoints(Vec3::ZERO, Vec3::new(len, 0.0, 0.0), r)
                .mass(m)
                .friction(0.5)
                .collision_groups(groups),
        )
    };
    let (coxa_b, coxa_c) = link(w, coxa_pose, coxa, rc, mc);
    let (femur_b, femur_c) = link(w, femur_pose, femur, rf, mf);
    let (tibia_b, tibia_c) = link(w, tibia_pose, tibia - foot_r, rt, mt);
    let foot = w.insert_collider(
        ColliderBuilder::ball(foot_r)
            .translation(Vec3::new(tibia, 0.0, 0.0))
            .mass(spec.foot_mass_kg as f32)
            .friction(spec.foot_friction as f32)
            .collision_groups(groups),
        Some(tibia_b),
    );
    let axis_z = Quat::from_rotation_y(-std::f32::consts::FRAC_PI_2); // x -> z
    let axis_y = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2); // x -> y
    let joints = [
        revolute(spec, 0, mount, rot_yaw, axis_z, nominal[0]),
        revolute(
            spec,
            1,
            Vec3::new(coxa, 0.0, 0.0),
            rot_femur,
            axis_y,
            nominal[1],
        ),
        revolute(
            spec,
            2,
            Vec3::new(femur, 0.0, 0.0),
            rot_tibia,
            axis_y,
            nominal[2],
        ),
    ];
    let pairs = [(body, coxa_b), (coxa_b, femur_b), (femur_b, tibia_b)];
    let mut handles = Vec::with_capacity(3);
    for (j, (a, b)) in joints.into_iter().zip(pairs) {
        let h = w
            .insert_multibody_joint(a, b, j)
            .ok_or_else(|| PhysicsError::Param("robot: a leg joint closes a loop".into()))?;
        handles.push(h);
    }
    Ok(Leg {
        joints: [handles[0], handles[1], handles[2]],
        links: [coxa_c, femur_c, tibia_c],
        foot,
        nominal,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ground::HeightField;

    /// Balls dropped on the height field come to rest on the surface that
    /// `Ground::height_at` describes.
    #[test]
    fn the_collider_is_the_grounds_surface() {
        let field = HeightField::from_fn([-2.03, -1.97], [4.0, 4.0], 0.05, |x, y| {
            0.04 * (2.3 * x).sin() * (1.7 * y).cos() + 0.1 * x - 0.07 * y
        })
        .unwrap();
        let ground = Ground::new(field);
        let mut w = rapier3d::prelude::PhysicsWorld::new();
        w.gravity = Vec3::new(0.0, 0.0, -9.81);
        let all = InteractionGroups::all();
        ground_colliders(&mut w, &ground, all);
        let points = [
            (0.31, -0.52),
            (-1.2, 0.77),
            (1.41, 1.13),
            (0.0, 0.0),
            (-0.66, -1.4),
        ];
        let r = 0.02;
        let balls: Vec<_> = points
            .iter()
            .map(|&(x, y)| {
                let z = ground.height_at(x, y).unwrap() + 0.05;
                w.insert(
                    RigidBodyBuilder::dynamic()
                        .translation(v3([x, y, z]))
                        .lock_rotations(),
                    ColliderBuilder::ball(r as f32).friction(1.0),
                )
                .0
            })
            .collect();
        for _ in 0..480 {
            w.step();
        }
        for b in balls {
            let p = a3(w.bodies[b].translation());
            let under = ground.height_at(p[0], p[1]).unwrap();
            let gap = p[2] - under;
            println!("ball at {p:?}: {gap:.5} m over the ground");
            assert!(
                gap > r * 0.95 && gap < r * 1.1,
                "ball at {p:?}: {gap} m over the ground"
            );
        }
    }
}
