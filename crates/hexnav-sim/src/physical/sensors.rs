//! The robot's sensors, from the physics state: odometry that drifts in x,
//! y, z and yaw with noisy attitude, the body's true pose, joint states and
//! the legs' transforms, and the messages they go out in.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;

use crate::hexapod::gauss;
use hexnav_msgs::builtin_interfaces::Time;
use hexnav_msgs::geometry_msgs::TransformStamped;
use hexnav_msgs::nav_msgs::Odometry;
use hexnav_msgs::sensor_msgs::JointState;
use hexnav_msgs::std_msgs::{Float32MultiArray, Header, MultiArrayDimension, MultiArrayLayout};
use hexnav_msgs::tf2_msgs::TFMessage;
use hexnav_nav::transforms::{pose_from_isometry, transform_from_isometry};
use hexnav_physics::robot::{RobotSpec, JOINT_NAMES, LEGS, LEG_NAMES};
use hexnav_physics::world::RobotState;

use super::types::PhysicalParams;

/// The body's true pose in the world.
pub fn world_from_base(s: &RobotState) -> Isometry3<f64> {
    let [x, y, z, w] = s.orientation;
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    Isometry3::from_parts(
        Translation3::new(s.position[0], s.position[1], s.position[2]),
        q,
    )
}

/// Odometry's error so far: a drift that grows with the distance walked.
#[derive(Debug, Clone, Default)]
pub struct Drift {
    offset: Vector3<f64>,
    yaw: f64,
    last_xy: Option<(f64, f64)>,
}

impl Drift {
    /// Odometry's pose of the base whose true pose is `truth` (in the odom
    /// frame): the drift grown by the distance walked since the last call,
    /// plus noise.
    pub fn odom_from_base(
        &mut self,
        truth: &Isometry3<f64>,
        p: &PhysicalParams,
        rng: &mut impl Rng,
    ) -> Isometry3<f64> {
        let t = truth.translation.vector;
        let walked = self.last_xy.map_or(0.0, |(x, y)| (t.x - x).hypot(t.y - y));
        self.last_xy = Some((t.x, t.y));
        self.offset.x += gauss(rng) * p.drift_per_m * walked;
        self.offset.y += gauss(rng) * p.drift_per_m * walked;
        self.offset.z += gauss(rng) * p.z_drift_per_m * walked;
        self.yaw += gauss(rng) * p.yaw_drift_per_m * walked;
        let noise = Vector3::new(gauss(rng), gauss(rng), gauss(rng)) * p.odom_noise_m;
        let tilt = UnitQuaternion::from_euler_angles(
            gauss(rng) * p.attitude_noise_rad,
            gauss(rng) * p.attitude_noise_rad,
            self.yaw,
        );
        Isometry3::from_parts(
            Translation3::from(t + self.offset + noise),
            tilt * truth.rotation,
        )
    }
}

/// An odometry message of `child` at `pose` in `frame`, the body's
/// velocity (world) turned into the body frame.
pub fn odometry(
    stamp: Time,
    frame: &str,
    child: &str,
    pose: &Isometry3<f64>,
    world_velocity: [f64; 3],
    world_rotation: &UnitQuaternion<f64>,
) -> Odometry {
    let mut m = Odometry {
        header: Header::new(stamp, frame),
        child_frame_id: child.to_owned(),
        ..Odometry::default()
    };
    m.pose.pose = pose_from_isometry(pose);
    let v = world_rotation.inverse() * Vector3::from(world_velocity);
    m.twist.twist.linear.x = v.x;
    m.twist.twist.linear.y = v.y;
    m.twist.twist.linear.z = v.z;
    crate::closed_loop::set_covariances(&mut m);
    m
}

/// A `/tf` message of transforms `(parent, child, pose)`, stamped `stamp`.
pub fn tf_message(stamp: Time, transforms: &[(&str, &str, Isometry3<f64>)]) -> TFMessage {
    TFMessage {
        transforms: transforms
            .iter()
            .map(|(parent, child, pose)| TransformStamped {
                header: Header::new(stamp, *parent),
                child_frame_id: (*child).to_owned(),
                transform: transform_from_isometry(pose),
            })
            .collect(),
    }
}

/// The name of leg `leg`'s joint `joint` (`fl_coxa_joint`, ...), as in the
/// URDF.
pub fn joint_name(leg: usize, joint: usize) -> String {
    format!("{}_{}_joint", LEG_NAMES[leg], JOINT_NAMES[joint])
}

/// The name of leg `leg`'s link `i` (0 coxa, 1 femur, 2 tibia, 3 foot).
pub fn link_name(leg: usize, i: usize) -> String {
    let part = ["coxa", "femur", "tibia", "foot"][i];
    format!("{}_{part}_link", LEG_NAMES[leg])
}

/// `/joint_states`: every joint's angle, and its speed since `previous`
/// (`dt` seconds before).
pub fn joint_state(
    stamp: Time,
    s: &RobotState,
    previous: Option<&[[f64; 3]; LEGS]>,
    dt: f64,
) -> JointState {
    let mut m = JointState {
        header: Header::new(stamp, ""),
        ..JointState::default()
    };
    for leg in 0..LEGS {
        for j in 0..3 {
            m.name.push(joint_name(leg, j));
            m.position.push(s.joints[leg][j]);
            m.velocity
                .push(previous.map_or(0.0, |p| (s.joints[leg][j] - p[leg][j]) / dt));
        }
    }
    m
}

/// `/sim/foot_contacts`: 1.0 for each foot standing on the ground, in leg
/// order (the layout's one dimension is labelled with the legs' names).
pub fn foot_contacts(s: &RobotState) -> Float32MultiArray {
    Float32MultiArray {
        layout: MultiArrayLayout {
            dim: vec![MultiArrayDimension {
                label: LEG_NAMES.join(" "),
                size: LEGS as u32,
                stride: LEGS as u32,
            }],
            data_offset: 0,
        },
        data: s
            .contacts
            .iter()
            .map(|&c| if c { 1.0 } else { 0.0 })
            .collect(),
    }
}

/// The legs' links as `/tf` transforms from `base`, as the URDF's joints
/// place them at the current joint angles (what robot_state_publisher
/// would publish).
pub fn leg_transforms(
    spec: &RobotSpec,
    s: &RobotState,
    base: &str,
) -> Vec<(String, String, Isometry3<f64>)> {
    let [coxa, femur, tibia] = spec.link_lengths_m;
    let mut out = Vec::with_capacity(LEGS * 4);
    for leg in 0..LEGS {
        let ([mx, my], yaw) = spec.mount(leg);
        let [gamma, theta1, theta2] = s.joints[leg];
        let y_axis = Vector3::y_axis();
        let parts = [
            (
                base.to_owned(),
                Isometry3::from_parts(
                    Translation3::new(mx, my, 0.0),
                    UnitQuaternion::from_euler_angles(0.0, 0.0, yaw + gamma),
                ),
            ),
            (
                link_name(leg, 0),
                Isometry3::from_parts(
                    Translation3::new(coxa, 0.0, 0.0),
                    UnitQuaternion::from_axis_angle(&y_axis, theta1),
                ),
            ),
            (
                link_name(leg, 1),
                Isometry3::from_parts(
                    Translation3::new(femur, 0.0, 0.0),
                    UnitQuaternion::from_axis_angle(&y_axis, theta2),
                ),
            ),
            (link_name(leg, 2), Isometry3::translation(tibia, 0.0, 0.0)),
        ];
        for (i, (parent, pose)) in parts.into_iter().enumerate() {
            out.push((parent, link_name(leg, i), pose));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_leg_transforms_put_each_foot_where_the_kinematics_do() {
        let spec = RobotSpec::default();
        let mut s = hexnav_physics::world::RobotState {
            time_s: 0.0,
            position: [0.0; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
            rpy: [0.0; 3],
            linear_velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
            joints: [[0.0; 3]; LEGS],
            feet: [[0.0; 3]; LEGS],
            contacts: [false; LEGS],
            foot_touches: [false; LEGS],
            body_contact: false,
            link_contact: false,
        };
        for leg in 0..LEGS {
            s.joints[leg] = [0.1 * leg as f64 - 0.2, -0.3 + 0.05 * leg as f64, 1.7];
        }
        let tfs = leg_transforms(&spec, &s, "base_link");
        for leg in 0..LEGS {
            let chain: Isometry3<f64> = tfs[leg * 4..leg * 4 + 4]
                .iter()
                .fold(Isometry3::identity(), |acc, (_, _, p)| acc * p);
            let foot = chain.translation.vector;
            let want = spec.leg_fk(leg, s.joints[leg]);
            for i in 0..3 {
                assert!(
                    (foot[i] - want[i]).abs() < 1e-12,
                    "leg {leg}: {foot:?} vs {want:?}"
                );
            }
        }
    }
}
